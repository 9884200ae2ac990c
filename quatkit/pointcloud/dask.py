"""The point-cloud transforms on dask arrays, and files through a dask.distributed cluster.

Needs the optional ``dask`` package (``pip install 'quatkit[dask]'``); it is imported only
when a function here is called. Arrays are chunked along the points (one chunk spans
the 3 coordinates); each chunk runs the serial, GIL-free kernel, so dask's threads and
worker processes run in parallel. Results equal the in-memory
:func:`quatkit.pointcloud.transform_points` bit for bit, centroids included.
"""

from __future__ import annotations

import math
import os

import numpy as np

from ._transform import CENTROID_BLOCK, CentroidSum, block_terms, make_plan

__all__ = [
    "transform_points",
    "transform_normals",
    "centroid",
    "count_nonfinite",
    "from_npy",
    "rotate_npy_file",
]

F64 = np.dtype(np.float64)


def _da():
    try:
        import dask.array as da
    except ModuleNotFoundError:
        raise ModuleNotFoundError(
            "quatkit.dask needs the optional 'dask' package: pip install 'quatkit[dask]'"
        ) from None
    return da


def _points(x, name: str):
    da = _da()
    if not isinstance(x, da.Array):
        x = da.asarray(x)
    if x.ndim != 2 or x.shape[1] != 3:
        raise ValueError(f"Expected `{name}` to have shape (n, 3), got {x.shape}.")
    if x.dtype.kind not in "biuf":
        raise TypeError(f"Expected `{name}` to hold real numbers, got dtype {x.dtype}.")
    if len(x.chunks[1]) != 1:
        x = x.rechunk({1: 3})
    return x


def _out_dtype(dt: np.dtype) -> np.dtype:
    return np.dtype(dt.type) if dt.kind == "f" and dt.itemsize in (4, 8) else F64


def _points_block(block, plan, dt):
    out = np.empty(block.shape, dt)
    plan.points(np.asarray(block), out, parallel=False)
    return out


def _normals_block(block, plan, dt):
    out = np.empty(block.shape, dt)
    plan.normals(np.asarray(block), out, parallel=False)
    return out


def transform_points(points, rotation, *, translate=None, about="origin"):
    """Lazy ``R (p - c) + c + t`` of a dask array of points (NaN/inf kept).

    Parameters
    ----------
    points : dask.array.Array or array_like, shape (n, 3)
    rotation : array_like, shape (4,)
        One quaternion ``(x, y, z, w)``.
    translate : array_like, shape (3,), optional
    about : {"origin", "centroid"} or array_like, shape (3,)
        ``"centroid"`` computes it now (one pass over ``points``).

    Returns
    -------
    dask.array.Array, shape (n, 3)

    Examples
    --------
    >>> import dask.array as da, quatkit as qk
    >>> x = da.from_array(np.array([[1.0, 0, 0], [0, 1, 0]]), chunks=(1, 3))
    >>> q = qk.from_axis_angle([0, 0, 1], 90, degrees=True)
    >>> np.round(transform_points(x, q).compute(), 12)
    array([[ 0.,  1.,  0.],
           [-1.,  0.,  0.]])
    """
    x = _points(points, "points")
    plan = make_plan(rotation, translate, about, centroid=lambda: centroid(x))
    dt = _out_dtype(x.dtype)
    return x.map_blocks(_points_block, plan, dt, dtype=dt, meta=np.empty((0, 3), dt))


def transform_normals(normals, rotation):
    """Lazy rotation of a dask array of normals (never translated nor pivoted).

    Examples
    --------
    >>> import dask.array as da, quatkit as qk
    >>> x = da.from_array(np.array([[1.0, 0, 0]]))
    >>> q = qk.from_axis_angle([0, 0, 1], 90, degrees=True)
    >>> np.round(transform_normals(x, q).compute(), 12)
    array([[0., 1., 0.]])
    """
    x = _points(normals, "normals")
    plan = make_plan(rotation)
    dt = _out_dtype(x.dtype)
    return x.map_blocks(_normals_block, plan, dt, dtype=dt, meta=np.empty((0, 3), dt))


def _terms_block(block):
    b = np.asarray(block)
    k = math.ceil(b.shape[0] / CENTROID_BLOCK)
    return np.array([block_terms(b[i * CENTROID_BLOCK : (i + 1) * CENTROID_BLOCK])
                     for i in range(k)]).reshape(k, 7)  # fmt: skip


def _aligned(x):
    """``x`` with every chunk but the last a multiple of the centroid block."""
    sizes = x.chunks[0]
    if all(s % CENTROID_BLOCK == 0 for s in sizes[:-1]):
        return x
    step = max(CENTROID_BLOCK, (max(sizes) // CENTROID_BLOCK) * CENTROID_BLOCK)
    return x.rechunk({0: step})


def centroid(points, scheduler=None) -> np.ndarray:
    """Float64 centroid of the finite points of a dask array (computed now).

    The same bits as :func:`quatkit.pointcloud.centroid` of the whole array.

    Examples
    --------
    >>> import dask.array as da
    >>> centroid(da.from_array(np.array([[0.0, 0, 0], [2, 4, 6]]), chunks=(1, 3)))
    array([1., 2., 3.])
    """
    x = _aligned(_points(points, "points"))
    nb = tuple(math.ceil(s / CENTROID_BLOCK) for s in x.chunks[0])
    terms = x.map_blocks(_terms_block, dtype=F64, chunks=(nb, (7,)), meta=np.empty((0, 7)))
    acc = CentroidSum()
    acc.add_block_terms(terms.compute(scheduler=scheduler))
    return acc.result()


def count_nonfinite(points) -> int:
    """How many points have a NaN or inf coordinate (computed now)."""
    da = _da()
    x = _points(points, "points")
    return int((~da.isfinite(x).all(axis=1)).sum().compute())


class _NpyReader:
    """Picklable lazy view of an (n, 3) .npy: each task maps only the rows it reads."""

    def __init__(self, path: str, arr):
        self.path, self.offset = path, arr.offset
        self.shape, self.dtype, self.fortran = arr.shape, arr.dtype, arr.fortran
        self.ndim = 2

    def __getitem__(self, key):
        mm = np.memmap(self.path, self.dtype, "r", self.offset, self.shape,
                       order="F" if self.fortran else "C")  # fmt: skip
        try:
            return np.array(mm[key])
        finally:
            del mm


def _npy_header(path: str):
    from ._npy import NpyArray

    with open(path, "rb") as f:
        arr = NpyArray(f, repr(path), os.path.getsize(path))
    arr.as_points()
    if arr.dtype.names:
        raise ValueError(f"{path!r}: record arrays are not supported on a dask cluster.")
    return arr


def from_npy(path, chunk_size: int = 1 << 20):
    """A dask array over an (n, 3) .npy file, read lazily by the workers.

    The header is checked here (object arrays and truncated files are refused); the
    workers need the same path on a shared file system.

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "p.npy"); np.save(p, np.zeros((5, 3)))
    >>> from_npy(p, chunk_size=2).chunks
    ((2, 2, 1), (3,))
    """
    da = _da()
    from dask.base import tokenize

    path = os.path.abspath(os.fspath(path))
    arr = _npy_header(path)
    st = os.stat(path)
    name = "quatkit-npy-" + tokenize(path, st.st_mtime_ns, st.st_size, int(chunk_size))
    return da.from_array(_NpyReader(path, arr), chunks=(int(chunk_size), 3), asarray=True,
                         meta=np.empty((0, 3), arr.dtype), name=name)  # fmt: skip


def _write_block(block, plan, path, offset, dt, block_info=None):
    start = block_info[0]["array-location"][0][0]
    out = np.empty(block.shape, dt)
    bad = plan.points(np.asarray(block), out, parallel=False)
    with open(path, "r+b") as f:
        f.seek(offset + start * 3 * dt.itemsize)
        f.write(out.data)
    return np.array([bad], np.int64)


def rotate_npy_file(
    input,
    output,
    rotation,
    *,
    translate=None,
    about="origin",
    chunk_size: int = 1 << 20,
    dtype=None,
    force: bool = False,
    client=None,
):
    """Transform an (n, 3) .npy into another on a dask cluster (workers read and write
    the files directly: they need the same paths). Returns ``(points, nonfinite, plan)``.
    """  # fmt: skip
    from ._files import atomic_output, check_paths

    input, output = os.path.abspath(os.fspath(input)), os.path.abspath(os.fspath(output))
    check_paths(input, output, force)
    x = from_npy(input, chunk_size)
    plan = make_plan(rotation, translate, about,
                     centroid=lambda: centroid(x, scheduler=client))  # fmt: skip
    dt = np.dtype(dtype) if dtype is not None else _out_dtype(x.dtype)
    n = x.shape[0]
    with atomic_output(output, force) as tmp:
        with open(tmp, "wb") as f:
            np.lib.format.write_array_header_1_0(
                f, {"descr": np.lib.format.dtype_to_descr(dt), "fortran_order": False,
                    "shape": (n, 3)})  # fmt: skip
            offset = f.tell()
            f.truncate(offset + n * 3 * dt.itemsize)
        if n:
            counts = x.map_blocks(_write_block, plan, tmp, offset, dt, dtype=np.int64,
                                  chunks=((1,) * len(x.chunks[0]),), drop_axis=1,
                                  meta=np.empty(0, np.int64))  # fmt: skip
            total = counts.sum()
            bad = int(client.compute(total).result() if client is not None else total.compute())
        else:
            bad = 0
    return n, bad, plan

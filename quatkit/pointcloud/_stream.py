"""Rotate a point-cloud file into another, chunk by chunk, never holding the whole file."""

from __future__ import annotations

import os
import time
from concurrent.futures import ThreadPoolExecutor, wait
from dataclasses import dataclass

import numpy as np

from .._validate import as_bool, as_optional_bool
from ._base import F64
from ._files import Progress, atomic_output, check_paths, format_of
from ._options import PLY_FORMATS
from ._transform import DEFAULT_CHUNK, CentroidSum, make_plan

# While one thread writes a chunk, the kernel transforms the next. On two cores the
# serial kernel is faster there than the threaded one (the writer needs a core of its
# own: measured with benchmarks/bench_pointcloud.py); with four or more cores there is
# room for both.
PIPELINE_PARALLEL = (os.cpu_count() or 1) >= 4


@dataclass(frozen=True)
class RotateSummary:
    """What :func:`rotate_file` did."""

    input: str
    output: str
    points: int
    nonfinite: int
    about: str
    pivot: tuple
    translate: tuple
    seconds: float
    bytes_in: int
    bytes_out: int

    def __str__(self) -> str:
        s = max(self.seconds, 1e-9)
        piv = ", ".join(f"{v:.6g}" for v in self.pivot)
        moved = ", ".join(f"{v:.6g}" for v in self.translate)
        return (
            f"rotated {self.points:,} points about the {self.about} ({piv}), translated by "
            f"({moved}); {self.nonfinite:,} with NaN/inf kept as is; {self.seconds:.3f} s, "
            f"{self.points / s / 1e6:.2f} M points/s, {self.bytes_in / s / 1e6:.0f} MB/s read: "
            f"{self.input} -> {self.output}"
        )


def _open_source(fmt: str, path: str):
    if fmt == "npy":
        from ._npy import NpySource as cls
    elif fmt == "npz":
        from ._npy import NpzSource as cls
    elif fmt == "text":
        from ._text import TextSource as cls
    elif fmt == "ply":
        from ._ply import PlySource as cls
    else:
        from ._las import LasSource as cls
    return cls(path)


def _open_sink(fmt: str, tmp: str, output: str, src, coord, plan, ply_format):
    if src.extras and fmt != src.family:
        raise ValueError(
            f"{src.path!r} carries {src.extras}, which a {fmt} file cannot hold; write a "
            f"{src.family} file instead (nothing is dropped silently)."
        )
    if fmt == "npy":
        from ._npy import NpySink

        return NpySink(tmp, src, coord)
    if fmt == "npz":
        from ._npy import NpzSink

        return NpzSink(tmp, src, coord)
    if fmt == "text":
        from ._text import TextSink

        if src.family == "text":
            src.strict = False
        return TextSink(tmp, src, coord, output.lower().endswith(".csv"))
    if fmt == "ply":
        from ._ply import PlySink

        return PlySink(tmp, src, coord, ply_format)
    from ._las import LasSink

    return LasSink(tmp, src, plan, output.lower().endswith(".laz"))


def _coord(dtype) -> np.dtype | None:
    if dtype is None:
        return None
    try:
        dt = np.dtype(dtype)
    except TypeError:
        dt = None
    if dt not in (np.dtype(np.float32), F64):
        raise ValueError(f"Expected `dtype` to be float32 or float64, got {dtype!r}.")
    return dt


def _chunk(chunk_size) -> int:
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, (int, np.integer)):
        raise TypeError(f"Expected `chunk_size` to be an int, got {type(chunk_size).__name__}.")
    if chunk_size < 1:
        raise ValueError(f"Expected `chunk_size` to be at least 1, got {chunk_size}.")
    return int(chunk_size)


def source_centroid(src, chunk: int) -> np.ndarray:
    """First pass: the float64 centroid of every finite point of ``src``."""
    acc = CentroidSum()
    for p in src.point_chunks(chunk):
        acc.add(p)
    return acc.result()


def rotate_file(
    input,
    output,
    rotation,
    *,
    translate=None,
    about="origin",
    chunk_size: int = DEFAULT_CHUNK,
    dtype=None,
    force: bool = False,
    ply_format: str | None = None,
    progress: bool | None = None,
    client=None,
) -> RotateSummary:
    """Transform every point of a file and write the result to another file.

    Streams in chunks of ``chunk_size`` points (peak memory bounded by the chunk, not
    the file); the result equals transforming the whole cloud at once. The output is
    written to a temporary file next to ``output`` and moved into place only when
    complete; the input is opened read-only.

    Parameters
    ----------
    input, output : str or os.PathLike
        ``.npy``, ``.npz``, ``.csv``/``.xyz``/``.txt``, ``.ply``, ``.las``/``.laz``
        (by extension). Anything beyond positions and normals (PLY properties and
        elements, LAS records, extra columns or arrays) needs an output of the same kind.
    rotation : array_like, shape (4,)
        One quaternion ``(x, y, z, w)``.
    translate : array_like, shape (3,), optional
    about : {"origin", "centroid"} or array_like, shape (3,)
        Pivot; ``"centroid"`` costs a first pass over the file (float64 sum).
    chunk_size : int
        Points per chunk.
    dtype : {None, "float32", "float64"}
        Type of the output positions (default: the input's; integers give float64).
        Normals keep their float type. Arithmetic is float64 in every case.
    force : bool
        Overwrite an existing output.
    ply_format : {None, "ascii", "binary_little_endian", "binary_big_endian"}
        PLY output encoding (default: the input's, or binary little endian).
    progress : bool, optional
        Draw a progress bar (default: only when stdout is a terminal).
    client : dask.distributed.Client, optional
        Run the transform on a dask cluster (see :mod:`quatkit.dask`). ``.npy`` to
        ``.npy`` is read and written by the workers themselves (they need the same paths,
        e.g. a shared file system); other formats are read and written here and the
        chunks are transformed on the workers.

    Returns
    -------
    RotateSummary

    Examples
    --------
    >>> import os, tempfile, quatkit as qk
    >>> d = tempfile.mkdtemp()
    >>> np.save(os.path.join(d, "in.npy"), np.array([[1.0, 0, 0]]))
    >>> s = rotate_file(os.path.join(d, "in.npy"), os.path.join(d, "out.npy"),
    ...                 qk.from_axis_angle([0, 0, 1], 90, degrees=True))
    >>> s.points, np.round(np.load(os.path.join(d, "out.npy")), 12)
    (1, array([[0., 1., 0.]]))
    """
    t0 = time.perf_counter()
    input, output = os.fspath(input), os.fspath(output)
    force = as_bool(force, "force")
    progress = as_optional_bool(progress, "progress")
    chunk = _chunk(chunk_size)
    coord = _coord(dtype)
    fin, fout = format_of(input, "input"), format_of(output, "output")
    if ply_format is not None and (fout != "ply" or ply_format not in PLY_FORMATS):
        raise ValueError(
            f"Expected `ply_format` to be one of {PLY_FORMATS} with a .ply output, "
            f"got {ply_format!r} for {output!r}."
        )
    if fout == "las" and coord is not None:
        raise ValueError("`dtype` does not apply to LAS output (coordinates are scaled ints).")
    check_paths(input, output, force)
    if client is not None and fin == fout == "npy":
        from . import dask as qdask

        res = qdask.rotate_npy_file(
            input, output, rotation, translate=translate, about=about,
            chunk_size=chunk, dtype=coord, force=force, client=client,
        )  # fmt: skip
        return _summary(input, output, res[0], res[1], res[2], t0)
    with _open_source(fin, input) as src:
        if src.extras is None and fout != src.family and hasattr(src, "strict"):
            src.strict = True
        plan = make_plan(rotation, translate, about, centroid=lambda: source_centroid(src, chunk))
        coord = coord or src.coord_dtype
        if src.count is None and fout != "text":
            src.count_points()  # a header up front needs the count: one more pass
        bar = Progress(src.count, progress)
        with atomic_output(output, force) as tmp:
            sink = _open_sink(fout, tmp, output, src, coord, plan, ply_format)
            try:
                n, bad = _run(src, sink, plan, chunk, bar, client)
            except BaseException:
                _quiet_close(sink)
                raise
            sink.close()
        bar.close()
    return _summary(input, output, n, bad, plan, t0)


def _quiet_close(sink) -> None:
    try:
        sink.close()
    except Exception:
        pass


def _summary(input, output, n, bad, plan, t0) -> RotateSummary:
    return RotateSummary(
        input, output, int(n), int(bad), plan.about, tuple(plan.pivot.tolist()),
        tuple(plan.translate.tolist()), time.perf_counter() - t0,
        os.path.getsize(input), os.path.getsize(output),
    )  # fmt: skip


def _result(fut):
    """``fut.result()``, waited for by short sleeps. ``Future.result`` blocks in
    ``Condition.wait``, and a Ctrl-C landing just as that releases its lock leaves the
    lock released: the KeyboardInterrupt then surfaces as "RuntimeError: cannot release
    un-acquired lock" (exit status 1, not 130). A sleep is interrupted cleanly."""
    while not fut.done():
        time.sleep(0.0005)
    return fut.result()


def _run(src, sink, plan, chunk: int, bar: Progress, client) -> tuple[int, int]:
    """Transform every block; each write runs in a thread while the next block is read
    and transformed (at most one write in flight, so two buffers suffice)."""
    n = bad = 0
    pending = None
    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="quatkit-write") as pool:
        try:
            for b in src.blocks(chunk):
                if b.points is not None or b.normals is not None:
                    if pending is not None and not sink.overlap:
                        pending, _ = None, _result(pending)
                    pd, nd = sink.targets(b)
                    if client is not None:
                        bad += _remote(client, plan, b, pd, nd)
                    else:
                        if b.points is not None:
                            bad += plan.points(b.points, pd, PIPELINE_PARALLEL)
                        if b.normals is not None:
                            plan.normals(b.normals, nd, PIPELINE_PARALLEL)
                    if b.points is not None:
                        n += b.points.shape[0]
                        bar.advance(b.points.shape[0])
                if pending is not None:
                    _result(pending)
                pending = pool.submit(sink.write, b)
            if pending is not None:
                pending, _ = None, _result(pending)
        except BaseException:
            if pending is not None:
                wait([pending])  # let the file settle before it is closed and removed
            raise
    return n, bad


def apply_block(plan, pts, nrm, pdt, ndt):
    """Worker side of :func:`_remote`: the serial (nogil) kernels, fresh outputs."""
    po = no = None
    bad = 0
    if pts is not None:
        po = np.empty(pts.shape, pdt)
        bad = plan.points(pts, po, parallel=False)
    if nrm is not None:
        no = np.empty(nrm.shape, ndt)
        plan.normals(nrm, no, parallel=False)
    return po, no, bad


def _remote(client, plan, b, pd, nd) -> int:
    pts = None if b.points is None else np.ascontiguousarray(b.points)
    nrm = None if b.normals is None else np.ascontiguousarray(b.normals)
    fut = client.submit(
        apply_block, plan, pts, nrm, None if pd is None else pd.dtype,
        None if nd is None else nd.dtype, pure=False,
    )  # fmt: skip
    po, no, bad = fut.result()
    if po is not None:
        pd[...] = po
    if no is not None:
        nd[...] = no
    return int(bad)

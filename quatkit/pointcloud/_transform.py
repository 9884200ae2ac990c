"""A rigid transform of points: rotation, optional translation, pivot.

``p' = R (p - c) + c + t`` for points and ``n' = R n`` for normals, with ``R`` the matrix
of one quaternion (built once), ``c`` the pivot and ``t`` the translation. Arithmetic is
float64 whatever the storage dtype, and every point is computed on its own, so the result
does not depend on how the points are split into chunks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._dispatch import rows, stream
from .._kernels import rotation as _k
from .._validate import F64, as_float, as_last, prepare_out, raise_bad_quat, readonly, shape_text
from ._options import DEFAULT_CHUNK

__all__ = [
    "Plan",
    "make_plan",
    "transform_points",
    "transform_normals",
    "centroid",
    "CentroidSum",
    "DEFAULT_CHUNK",
]

# The centroid is summed in blocks of this many points, aligned to the point index, so
# its bits do not depend on the chunk size nor on the order blocks are visited in.
CENTROID_BLOCK = 1 << 16


@dataclass(frozen=True)
class Plan:
    """A ready-to-apply transform (picklable, so it can travel to dask workers).

    ``matrix`` is float64 (3, 3); ``shift_in`` (the pivot) is subtracted before the
    rotation and ``shift_out`` (pivot + translation) added after; either may be None.
    """

    matrix: np.ndarray
    shift_in: np.ndarray | None
    shift_out: np.ndarray | None
    about: str
    pivot: np.ndarray
    translate: np.ndarray

    def points(self, src: np.ndarray, dst: np.ndarray, parallel=True) -> int:
        """Transform ``src`` (n, 3) into ``dst`` (n, 3) in one pass; returns the
        non-finite count.

        ``dst`` may be ``src`` itself. Each point is computed in float64 and rounded
        once to ``dst``'s dtype.
        """
        n = src.shape[0]
        if n == 0:
            return 0
        c, d = self.shift_in, self.shift_out
        shift = c is not None or d is not None
        c3 = _k.NO_SHIFT if c is None else tuple(float(x) for x in c)
        d3 = _k.NO_SHIFT if d is None else tuple(float(x) for x in d)
        # ``src`` as a read-only view, whether it is one (a memory-mapped file) or not:
        # one kernel specialisation for both
        # plain stores on worker threads: no serial kernel is compiled for streaming,
        # and the streaming probe never runs beside other work
        nt = stream(dst, (src,)) if parallel else None
        return int(
            rows(
                _k.rotate_one,
                n,
                (readonly(src),),
                dst,
                nt,
                lead=(self.matrix, c3, d3, shift),
                threads=parallel,
            )
        )

    def normals(self, src: np.ndarray, dst: np.ndarray, parallel=True) -> int:
        """Rotate normals ``src`` (n, 3) into ``dst`` (never shifted)."""
        n = src.shape[0]
        if n == 0:
            return 0
        z = _k.NO_SHIFT
        # plain stores on worker threads: no serial kernel is compiled for streaming,
        # and the streaming probe never runs beside other work
        nt = stream(dst, (src,)) if parallel else None
        return int(
            rows(
                _k.rotate_one, n, (readonly(src),), dst, nt, lead=(self.matrix, z, z, False),
                threads=parallel,
            )
        )


def _vec3(x, name: str) -> np.ndarray:
    a = as_float(x, name)
    if a.shape != (3,):
        raise ValueError(f"Expected `{name}` to have shape (3,), got {shape_text(a.shape)}.")
    a = a.astype(F64)
    if not np.isfinite(a).all():
        raise ValueError(f"Expected `{name}` to be finite, got {a.tolist()}.")
    return a


def rotation_matrix(rotation) -> np.ndarray:
    """The float64 3×3 matrix of one quaternion ``(x, y, z, w)`` (``q/‖q‖``)."""
    from ..rotation import to_matrix

    q = as_last(rotation, 4, "rotation")
    if q.shape != (4,):
        raise ValueError(
            f"Expected `rotation` to be one quaternion of shape (4,), got {shape_text(q.shape)}."
        )
    q = q.astype(F64)
    n2 = float(q @ q)
    if not (np.isfinite(q).all() and 0.0 < n2 < math.inf):
        raise_bad_quat(q.reshape(1, 4), "rotation")
    return np.ascontiguousarray(to_matrix(q))


def make_plan(rotation, translate=None, about="origin", centroid=None) -> Plan:
    """Validate a transform and prepare it.

    ``about`` is ``"origin"``, ``"centroid"`` or a point ``(x, y, z)``; ``centroid`` is a
    zero-argument callable returning the centroid, called only for ``about="centroid"``.
    """
    m = rotation_matrix(rotation)
    t = None if translate is None else _vec3(translate, "translate")
    if isinstance(about, str):
        if about == "origin":
            kind, c = "origin", None
        elif about == "centroid":
            if centroid is None:
                raise ValueError("`about='centroid'` needs the points to compute a centroid.")
            kind, c = "centroid", _vec3(centroid(), "centroid")
        else:
            raise ValueError(
                f"Expected `about` to be 'origin', 'centroid' or a point (x, y, z), got {about!r}."
            )
    else:
        kind, c = "point", _vec3(about, "about")
    if c is not None and not c.any():
        c = None  # pivot at the origin: skip the shift (same numbers, one pass less)
    if c is None:
        d = t
    else:
        d = c + t if t is not None else c
    pivot = np.zeros(3) if c is None else c
    return Plan(m, c, d, kind, pivot, np.zeros(3) if t is None else t)


class CentroidSum:
    """Exact-order centroid of a stream of points (NaN/inf rows skipped), in float64.

    Points are summed in blocks of ``CENTROID_BLOCK`` rows counted from the first point,
    each block relative to its first finite point (so large offsets such as UTM
    coordinates lose no digits); block totals are added with Shewchuk's exact summation.
    Feeding the same points in any chunking gives the same bits.
    """

    def __init__(self) -> None:
        self._carry: list[np.ndarray] = []
        self._ncarry = 0
        self.count = 0
        self._partials: list[list[float]] = [[], [], []]

    def add(self, points: np.ndarray) -> None:
        n = points.shape[0]
        i = 0
        if self._ncarry:
            take = min(CENTROID_BLOCK - self._ncarry, n)
            self._carry.append(np.array(points[:take], F64))
            self._ncarry += take
            i = take
            if self._ncarry == CENTROID_BLOCK:
                self._block(np.concatenate(self._carry))
                self._carry, self._ncarry = [], 0
        while n - i >= CENTROID_BLOCK:
            self._block(points[i : i + CENTROID_BLOCK])
            i += CENTROID_BLOCK
        if i < n:
            self._carry.append(np.array(points[i:], F64))
            self._ncarry += n - i

    def add_block_terms(self, terms: np.ndarray) -> None:
        """Add precomputed rows ``(count, ref_x, ref_y, ref_z, sum_x, sum_y, sum_z)``."""
        for row in terms:
            self._add_terms(row)

    def result(self) -> np.ndarray:
        if self._ncarry:
            self._block(np.concatenate(self._carry))
            self._carry, self._ncarry = [], 0
        if self.count == 0:
            raise ValueError("Cannot compute a centroid: the input has no finite points.")
        return np.array([math.fsum(p) / self.count for p in self._partials])

    def _block(self, block: np.ndarray) -> None:
        self._add_terms(block_terms(block))

    def _add_terms(self, row) -> None:
        k = int(row[0])
        if k == 0:
            return
        self.count += k
        for j in range(3):
            _grow(self._partials[j], k * float(row[1 + j]))
            _grow(self._partials[j], float(row[4 + j]))


def block_terms(block: np.ndarray) -> np.ndarray:
    """``(count, ref, sum of (p - ref))`` of one centroid block, float64 (7,)."""
    b = np.asarray(block, F64)
    ok = np.isfinite(b).all(axis=1)
    k = int(np.count_nonzero(ok))
    out = np.zeros(7)
    if k == 0:
        return out
    ref = b[int(np.argmax(ok))].copy()
    diff = b - ref
    if k != b.shape[0]:
        diff[~ok] = 0.0
    out[0] = k
    out[1:4] = ref
    out[4:7] = diff.sum(axis=0)
    return out


def _grow(partials: list[float], x: float) -> None:
    # Shewchuk's algorithm (as in the ``msum`` recipe behind math.fsum): keeps the exact
    # sum as a list of non-overlapping floats.
    i = 0
    for y in partials:
        if abs(x) < abs(y):
            x, y = y, x
        hi = x + y
        lo = y - (hi - x)
        if lo:
            partials[i] = lo
            i += 1
        x = hi
    partials[i:] = [x]


def _as_points(points, name: str) -> np.ndarray:
    a = as_last(points, 3, name)
    return a if a.ndim == 2 else a.reshape(-1, 3)


def centroid(points) -> np.ndarray:
    """Centroid of points ``(..., 3)`` in float64, skipping points with NaN or inf.

    Summed in fixed blocks with an exact final sum, so it is the same number whether the
    points are given at once, streamed from a file in any chunk size, or spread over a
    dask array.

    Parameters
    ----------
    points : array_like, shape (..., 3)

    Returns
    -------
    ndarray, shape (3,), float64

    Examples
    --------
    >>> centroid([[0.0, 0, 0], [2, 4, 6], [np.nan, 0, 0]])
    array([1., 2., 3.])
    """
    acc = CentroidSum()
    acc.add(_as_points(points, "points"))
    return acc.result()


def transform_points(points, rotation, *, translate=None, about="origin", out=None) -> np.ndarray:
    """Rotate points about a pivot, then translate: ``R (p - c) + c + t``.

    Unlike :func:`quatkit.rotate`, NaN and inf coordinates are allowed: such points stay
    non-finite and the others are transformed normally.

    Parameters
    ----------
    points : array_like, shape (..., 3)
        float32 stays float32 (computed in float64, rounded once); ints become float64.
    rotation : array_like, shape (4,)
        One quaternion ``(x, y, z, w)`` from any constructor (``quatkit.from_euler``, ...).
    translate : array_like, shape (3,), optional
    about : {"origin", "centroid"} or array_like, shape (3,)
        Pivot ``c``; the centroid is computed in float64 over the finite points.
    out : ndarray, shape (..., 3), optional
        May be ``points`` itself.

    Returns
    -------
    ndarray, shape (..., 3)

    Examples
    --------
    >>> import quatkit as qk
    >>> q = qk.from_axis_angle([0, 0, 1], 90, degrees=True)
    >>> np.round(transform_points([[2.0, 0, 0]], q, about=[1, 0, 0], translate=[0, 0, 5]), 12)
    array([[1., 1., 5.]])
    """
    a = as_last(points, 3, "points")
    flat = a if a.ndim == 2 else a.reshape(-1, 3)
    plan = make_plan(rotation, translate, about, centroid=lambda: centroid(flat))
    o, fo = prepare_out(out, a.shape[:-1], (3,), a.dtype, (a,))
    target = fo if fo is not None else np.empty(flat.shape, a.dtype)
    plan.points(flat, target)
    if fo is None:
        o[...] = target.reshape(o.shape)
    return o


def transform_normals(normals, rotation, *, out=None) -> np.ndarray:
    """Rotate normals (directions: never translated nor pivoted).

    Parameters
    ----------
    normals : array_like, shape (..., 3)
    rotation : array_like, shape (4,)
    out : ndarray, shape (..., 3), optional

    Returns
    -------
    ndarray, shape (..., 3)

    Examples
    --------
    >>> import quatkit as qk
    >>> q = qk.from_axis_angle([0, 0, 1], 90, degrees=True)
    >>> np.round(transform_normals([[1.0, 0, 0]], q), 12)
    array([[0., 1., 0.]])
    """
    a = as_last(normals, 3, "normals")
    flat = a if a.ndim == 2 else a.reshape(-1, 3)
    plan = make_plan(rotation)
    o, fo = prepare_out(out, a.shape[:-1], (3,), a.dtype, (a,))
    target = fo if fo is not None else np.empty(flat.shape, a.dtype)
    plan.normals(flat, target)
    if fo is None:
        o[...] = target.reshape(o.shape)
    return o

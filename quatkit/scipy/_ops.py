"""Kernel calls of the scipy-compatible layer: float64 arrays in, arrays out.

Unlike quatkit's functional API these do not refuse NaN or infinite input (scipy
propagates NaN); the classes check what scipy checks before calling them. Every batch
kernel is called through :func:`_run`.
"""

from __future__ import annotations

import numpy as np

from .._dispatch import rows, run, stream
from .._kernels import algebra as _ka
from .._kernels import algebra as _km
from .._kernels import euler as _kd
from .._kernels import euler as _ke
from .._kernels import rotation as _kp
from .._kernels import rotation as _kr
from .._kernels.scipy import rotation as _kc
from .._pool import empty
from .._validate import readonly

F64 = np.dtype(np.float64)
_EMPTY_U8 = np.empty(0, np.uint8)


def _rows(a: np.ndarray, k: int) -> np.ndarray:
    return a.reshape(-1, k)


def unary(kernel, a: np.ndarray, k: int, tail: tuple, *extra):
    """``kernel(a as (n, k), out as (n, *tail), *extra)``; returns ``(out, count)``."""
    out = empty(a.shape[:-1] + tail, F64)
    n = a.size // k
    if n == 0:
        return out, 0
    return out, run(kernel, n, a.reshape(n, k), out.reshape((n,) + tail), *extra)


def normalize(q: np.ndarray) -> np.ndarray:
    """``q / ‖q‖`` of a float64 ``(..., 4)`` array; scipy's error for a zero (or NaN)
    norm."""
    out = empty(q.shape, F64)
    n = out.size >> 2
    if n and run(_kc.normalize_rows, n, _rows(q, 4), _rows(out, 4)):
        raise ValueError("Found zero norm quaternions in `quat`.")
    return out


def broadcast_pair(a: np.ndarray, b: np.ndarray, ka: int, kb: int):
    """2-D views of ``a (..., ka)`` and ``b (..., kb)`` for a row-broadcasting kernel and
    the broadcast batch shape, or None when the batch shapes do not broadcast."""
    sa, sb = a.shape[:-1], b.shape[:-1]
    try:
        bshape = np.broadcast_shapes(sa, sb)
    except ValueError:
        return None
    n = int(np.prod(bshape))
    a2 = _rows(a, ka) if sa == bshape or a.size == ka else None
    b2 = _rows(b, kb) if sb == bshape or b.size == kb else None
    if a2 is None:  # a general broadcast (rare): materialise
        a2 = np.ascontiguousarray(np.broadcast_to(a, bshape + (ka,))).reshape(-1, ka)
    if b2 is None:
        b2 = np.ascontiguousarray(np.broadcast_to(b, bshape + (kb,))).reshape(-1, kb)
    return a2, b2, bshape, n


def compose(a: np.ndarray, b: np.ndarray):
    """Normalised ``a ⊗ b`` with broadcasting, or None when the shapes do not
    broadcast."""
    if a.shape == b.shape:  # the common case without the broadcasting machinery
        out = empty(a.shape, F64)
        n = a.size >> 2
        a2, b2 = a.reshape(n, 4), b.reshape(n, 4)
    else:
        bp = broadcast_pair(a, b, 4, 4)
        if bp is None:
            return None
        a2, b2, bshape, n = bp
        out = empty(bshape + (4,), F64)
    if n:
        o2 = out.reshape(n, 4)
        rows(_kc.compose, n, (a2, b2), o2, stream(o2, (a2, b2)))
    return out


def apply(q: np.ndarray, v: np.ndarray, inverse: bool):
    """Rotate ``v (..., 3)`` by unit ``q (..., 4)`` with broadcasting, or None when the
    shapes do not broadcast."""
    if q.ndim == 1:  # one rotation: through its matrix for many vectors
        out = empty(v.shape, F64)
        n = out.size // 3
        if n < 16:
            if n:
                sign = -1.0 if inverse else 1.0
                rows(_kr.rotate_paired, n, (q.reshape(1, 4), _rows(v, 3)), _rows(out, 3), sign)
            return out
        m = np.empty((1, 3, 3), F64)
        run(_kr.to_matrix, 1, q.reshape(1, 4), m, None)
        m = np.ascontiguousarray(m[0].T) if inverse else m[0]
        o2 = _rows(out, 3)
        z = _kr.NO_SHIFT
        vr = readonly(_rows(v, 3))
        rows(_kr.rotate_one, n, (vr,), o2, stream(o2, (v,)), lead=(m, z, z, False))
        return out
    bp = broadcast_pair(q, v, 4, 3)
    if bp is None:
        return None
    q2, v2, bshape, n = bp
    out = empty(bshape + (3,), F64)
    if n == 0:
        return out
    rows(_kr.rotate_paired, n, (q2, v2), _rows(out, 3), -1.0 if inverse else 1.0)
    return out


def to_matrix(q: np.ndarray) -> np.ndarray:
    """Matrices of unit quaternions with scipy's formula."""
    out = empty(q.shape[:-1] + (3, 3), F64)
    n = out.size // 9
    if n:
        qf = q.reshape(-1) if q.flags.c_contiguous else np.ascontiguousarray(q).reshape(-1)
        of = out.reshape(-1)
        run(_kc.to_matrix_unit, n, qf, of, stream(of, (qf,), n))
    return out


def from_matrix(m: np.ndarray, assume_valid: bool) -> np.ndarray:
    """Quaternions of ``(..., 3, 3)`` matrices: scipy's determinant error, and matrices
    that are not orthogonal (to 1e-12) replaced by the nearest rotation (SVD)."""
    bshape = m.shape[:-2]
    out = empty(bshape + (4,), F64)
    n = out.size >> 2
    if n == 0:
        return out
    m2 = m.reshape(n, 3, 3)
    o2 = _rows(out, 4)
    if assume_valid:
        rows(_kr.from_matrix, n, (m2,), o2, _EMPTY_U8, False, 1e-12)
        return out
    flags = np.empty(n, np.uint8)  # the checking kernels write every flag
    if rows(_kr.from_matrix, n, (m2,), o2, flags, True, 1e-12):
        neg = np.flatnonzero(flags == 2)
        if len(neg):
            i = int(neg[0])
            raise ValueError(
                "Non-positive determinant (left-handed or null coordinate frame) in "
                f"rotation matrix {i}: {m2[i]}."
            )
        fix = np.flatnonzero(flags != 0)
        u, _, vt = np.linalg.svd(m2[fix])  # NaN matrices: numpy's LinAlgError, as scipy
        sub = empty((len(fix), 4), F64)
        rows(_kr.from_matrix, len(fix), (u @ vt,), sub, _EMPTY_U8, False, 1e-12)
        o2[fix] = sub
    return out


def from_rotvec(rv: np.ndarray, scale: float) -> np.ndarray:
    return unary(_kr.from_rotvec, rv, 3, (4,), scale)[0]


def to_rotvec(q: np.ndarray, scale: float) -> np.ndarray:
    return unary(_kc.to_rotvec, q, 4, (3,), scale)[0]


def from_mrp(p: np.ndarray) -> np.ndarray:
    return unary(_kp.from_mrp, p, 3, (4,))[0]


def to_mrp(q: np.ndarray) -> np.ndarray:
    return unary(_kp.to_mrp, q, 4, (3,))[0]


def canonical(q: np.ndarray) -> np.ndarray:
    return unary(_ka.canonical, q, 4, (4,))[0]


def inv(q: np.ndarray) -> np.ndarray:
    return unary(_kc.inverse_unit, q, 4, (4,))[0]


def magnitude(q: np.ndarray) -> np.ndarray:
    return unary(_kc.magnitude, q, 4, ())[0]


def power(q: np.ndarray, p: float) -> np.ndarray:
    return unary(_kc.power_rotvec, q, 4, (4,), p)[0]


def from_euler(angles: np.ndarray, axes: np.ndarray, intrinsic: bool, scale: float):
    k = angles.shape[-1]
    out = empty(angles.shape[:-1] + (4,), F64)
    n = out.size >> 2
    if n:
        a = angles.reshape(-1, k)
        kernel, result = _ke.from_euler_kernel(a, out)
        # the axes as quatkit.from_euler passes them (a writable int64 array): one
        # kernel specialisation serves both layers
        run(kernel, n, a, np.array(axes, np.int64), intrinsic, scale, result)
    return out


def to_euler(q: np.ndarray, order: tuple, extrinsic: bool, scale: float):
    """Euler angles ``(..., 3)`` and the count of gimbal-locked elements."""
    bshape = q.shape[:-1]
    out = empty(bshape + (3,), F64)
    g = empty(bshape, np.uint8)
    n = g.size
    if n == 0:
        return out, 0
    q2 = _rows(q, 4)
    qk = q2.reshape(-1) if q2.flags.c_contiguous else q2
    i, j, k = order
    _, locked = run(_ke.to_euler, n, qk, i, j, k, extrinsic, scale, out.reshape(-1),
                     g.reshape(-1))  # fmt: skip
    return out, locked


def from_davenport(axes: np.ndarray, angles: np.ndarray, extrinsic: bool, scale: float):
    """``axes`` unit ``(na, k, 3)`` with ``na`` 1 or ``n``, ``angles`` ``(n, k)``."""
    n = angles.shape[0]
    out = empty((n, 4), F64)
    if n:
        run(_kd.from_davenport, n, axes, angles, extrinsic, scale, out)
    return out


def to_davenport(q: np.ndarray, axes: np.ndarray, extrinsic: bool, scale: float):
    """``q`` ``(n, 4)``, unit ``axes`` ``(na, 3, 3)``; angles ``(n, 3)`` and the count of
    gimbal-locked elements."""
    n = q.shape[0]
    out = empty((n, 3), F64)
    if n == 0:
        return out, 0
    return out, run(_kd.to_davenport, n, q, axes, extrinsic, scale, out)


def outer_mean(q3: np.ndarray, w2, count: int) -> np.ndarray:
    """``(G, 4, 4)``: ``Σ w q qᵀ / count`` over the middle axis of ``q3`` ``(G, M, 4)``;
    ``w2`` ``(G, M)`` or None."""
    g, m = q3.shape[0], q3.shape[1]
    nc = max(1, -(-m // _km.MEAN_CHUNK))
    part = empty((g, nc, 10), F64)
    weighted = w2 is not None
    w = w2 if weighted else np.empty((1, 1), F64)
    run(_km.outer_sums, g * m, q3, w, weighted, part)
    s = part.sum(axis=1) / count
    idx = np.array([[0, 1, 2, 3], [1, 4, 5, 6], [2, 5, 7, 8], [3, 6, 8, 9]])
    return s[:, idx]


def slerp_table(times: np.ndarray):
    """``(table, inv_h)`` for :func:`slerp`: 4 buckets per key interval on average,
    ``table[b]`` = how many key times are below the start of bucket ``b``."""
    nb = 4 * len(times)
    span = times[-1] - times[0]
    inv_h = nb / span if span > 0 else 0.0
    edges = times[0] + np.arange(nb + 1) / inv_h if inv_h else np.full(nb + 1, times[0])
    return np.searchsorted(times, edges, side="left").astype(np.int64), float(inv_h)


def slerp(times, keys, rotvecs, table, t: np.ndarray):
    """scipy's Slerp evaluation at 1-D ``t``; returns ``(quats, count outside)``."""
    n = t.shape[0]
    out = empty((n, 4), F64)
    if n == 0:
        return out, 0
    return out, run(_kc.slerp_keys, n, times, keys, rotvecs, table[0], table[1], t, out)

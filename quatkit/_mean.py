"""The weighted mean of rotations and their comparison to a tolerance."""

from __future__ import annotations

import numpy as np

from ._kernels import algebra as _ka
from ._kernels import mean as _km
from ._validate import as_float, as_quat, batch_shape, flat, raise_bad_quat, raise_nonfinite

__all__ = ["mean", "approx_equal"]

_F64 = np.dtype(np.float64)
# the 10 distinct entries of a symmetric 4×4 matrix, as the kernel stores them
_SYM = np.array([[0, 1, 2, 3], [1, 4, 5, 6], [2, 5, 7, 8], [3, 6, 8, 9]])


def _run(kernel, n, *args):
    return kernel.pick(n)(*args)


def _axes(axis, nd: int, bshape: tuple) -> tuple:
    if axis is None:
        return tuple(range(nd))
    if isinstance(axis, (int, np.integer)) and not isinstance(axis, bool):
        axis = (int(axis),)
    if not isinstance(axis, tuple):
        raise ValueError("`axis` must be None, int, or tuple of ints.")
    if axis != () and (min(axis) < -nd or max(axis) > nd - 1):
        raise ValueError(f"axis {axis} is out of bounds for rotation with shape {bshape}.")
    return tuple(sorted(set(a % nd for a in axis))) if nd else ()


def _weights(weights, bshape: tuple, scipy_1d: bool) -> np.ndarray:
    w = np.asarray(weights, dtype=_F64)
    if scipy_1d:  # scipy's wording for a 1-D batch
        if w.ndim != 1:
            raise ValueError(f"Expected `weights` to be 1 dimensional, got {w.shape}.")
        if w.shape[0] != bshape[0]:
            raise ValueError(
                "Expected `weights` to have number of values equal to number of rotations, "
                f"got {w.shape[0]} values and {bshape[0]} rotations."
            )
    if (w < 0).any():
        raise ValueError("`weights` must be non-negative.")
    try:
        return np.broadcast_to(w, bshape)
    except ValueError:
        raise ValueError(
            f"Expected `weights` to be broadcastable to rotation shape, got shape {w.shape} "
            f"for {bshape} rotations."
        ) from None


def _mean(q: np.ndarray, weights, axis, strict: bool = False) -> np.ndarray:
    """float64 mean quaternions of float64 unit ``q`` over ``axis`` (scipy's rules)."""
    bshape = q.shape[:-1]
    nd = len(bshape)
    if q.size == 0 or (nd and bshape[0] == 0):
        raise ValueError("Mean of an empty rotation set is undefined.")
    axes = _axes(axis, nd, bshape)
    w = None if weights is None else _weights(weights, bshape, nd == 1)
    keep = tuple(i for i in range(nd) if i not in axes)
    order = keep + axes
    qm = np.moveaxis(q, order, tuple(range(nd))) if nd else q
    kshape = qm.shape[: len(keep)]
    g = int(np.prod(kshape))
    m = int(np.prod(qm.shape[len(keep) : nd]))
    q3 = qm.reshape(g, m, 4)
    w2 = None if w is None else np.moveaxis(w, order, tuple(range(nd))).reshape(g, m)
    if w2 is not None:
        w2 = np.ascontiguousarray(w2)
    nc = max(1, -(-m // _km.CHUNK))
    part = np.empty((g, nc, 10), _F64)
    _run(
        _km.outer_sums, g * m, q3, w2 if w2 is not None else np.empty((1, 1)), w2 is not None, part
    )
    k = (part.sum(axis=1) / max(m, 1))[:, _SYM]
    if strict and not np.isfinite(k).all():
        raise_nonfinite(q, "q")
    _, v = np.linalg.eigh(k)
    return np.ascontiguousarray(v[..., -1]).reshape(kshape + (4,))


def mean(q, weights=None, axis=None) -> np.ndarray:
    """The weighted chordal L2 mean of rotations (scipy's ``Rotation.mean``).

    The unit quaternion maximising ``Σ wᵢ (qᵢ·m)²``: the eigenvector of the largest
    eigenvalue of ``Σ wᵢ qᵢ qᵢᵀ`` (Markley et al., "Averaging quaternions", 2007). It
    does not depend on the signs of the ``qᵢ``; its own sign is arbitrary.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Rotations (normalised here; zero, NaN and inf are refused).
    weights : array_like, optional
        Non-negative, broadcastable to the batch shape of ``q``.
    axis : None, int or tuple of int
        Batch axes to average over (default: all).

    Returns
    -------
    ndarray, shape (kept batch axes) + (4,)

    Examples
    --------
    >>> q = from_euler('z', [-10.0, 10.0], degrees=True)
    >>> m = mean(q)
    >>> np.round(to_euler(m * np.sign(m[3]), 'xyz', degrees=True), 9)
    array([0., 0., 0.])
    """
    qa = as_quat(q, "q")
    dt = qa.dtype
    q64 = qa.astype(_F64, copy=False)
    n2 = np.einsum("...i,...i->...", q64, q64)
    if not (np.isfinite(n2).all() and (n2 > 0).all()):
        raise_bad_quat(qa, "q")
    if weights is not None:
        w = as_float(weights, "weights")
        if not np.isfinite(w).all():
            raise_nonfinite(w, "weights", core=0)
    return _mean(q64 / np.sqrt(n2)[..., None], weights, axis).astype(dt, copy=False)


def approx_equal(a, b, atol=None, degrees: bool = False) -> np.ndarray:
    """Whether the rotations ``a`` and ``b`` are within ``atol`` of each other (the angle
    of the rotation between them, sign-insensitive; scipy's ``approx_equal``).

    Parameters
    ----------
    a, b : array_like, shape (..., 4)
        Broadcast against each other.
    atol : float, optional
        Radians, or degrees with ``degrees=True``; default 1e-8 rad.

    Examples
    --------
    >>> bool(approx_equal([0.0, 0, 0, 1], [0.0, 0, 0, -1]))
    True
    """
    qa = as_quat(a, "a")
    qb = as_quat(b, "b")
    if atol is None:
        atol = 1e-8
    elif degrees:
        atol = float(atol) * np.pi / 180
    bshape = batch_shape((qa, 1, "a"), (qb, 1, "b"))
    dt = np.result_type(qa.dtype, qb.dtype)
    out = np.empty(bshape, dt)
    n = out.size
    if n and _run(
        _ka.angle_between, n, flat(qa, bshape, dt), flat(qb, bshape, dt), out.reshape(-1)
    ):
        raise_bad_quat(qa, "a")
        raise_bad_quat(qb, "b")
    r = out < atol
    return r[()] if r.ndim == 0 else r

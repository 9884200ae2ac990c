"""Quaternion algebra on ``(..., 4)`` arrays, components (x, y, z, w)."""

from __future__ import annotations

import numpy as np

from ._dispatch import run, run_binary, run_unary, scalarize
from ._kernels import algebra as _k
from ._pool import empty
from ._validate import (
    F32,
    F64,
    as_float,
    as_quat,
    batch_shape,
    flat,
    raise_bad_quat,
    raise_nonfinite,
)

__all__ = [
    "identity",
    "random",
    "multiply",
    "conjugate",
    "inverse",
    "norm",
    "normalize",
    "dot",
    "exp",
    "log",
    "power",
    "angle",
    "angle_between",
    "canonical",
    "is_unit",
    "mean",
    "approx_equal",
]

_ROT = "a rotation"


def _float_dtype(dtype, name: str = "dtype") -> np.dtype:
    dt = np.dtype(dtype)
    if dt != F32 and dt != F64:
        raise TypeError(f"Expected `{name}` to be float32 or float64, got {dt}.")
    return F64 if dt == F64 else F32


def _shape(shape, name: str) -> tuple:
    if shape is None:
        return ()
    if isinstance(shape, (int, np.integer)):
        shape = (int(shape),)
    try:
        shape = tuple(int(s) for s in shape)
    except TypeError:
        raise TypeError(
            f"Expected `{name}` to be an int or a tuple of ints, got {shape!r}."
        ) from None
    if any(s < 0 for s in shape):
        raise ValueError(f"Expected `{name}` to have no negative sizes, got {shape}.")
    return shape


def identity(shape=(), dtype=np.float64) -> np.ndarray:
    """Identity rotations ``(0, 0, 0, 1)``.

    Parameters
    ----------
    shape : int or tuple of int
        Batch shape; the result has shape ``shape + (4,)``.
    dtype : float32 or float64

    Examples
    --------
    >>> identity(2)
    array([[0., 0., 0., 1.],
           [0., 0., 0., 1.]])
    """
    q = np.zeros(_shape(shape, "shape") + (4,), _float_dtype(dtype))
    q[..., 3] = 1.0
    return q


def random(n=None, rng=None, dtype=np.float64) -> np.ndarray:
    """Rotations drawn uniformly from SO(3) (normalised 4-D Gaussians, Shoemake 1992).

    Parameters
    ----------
    n : None, int or tuple of int
        Batch shape; None gives a single ``(4,)`` quaternion.
    rng : None, int or numpy.random.Generator
        Seed or generator.
    dtype : float32 or float64

    Examples
    --------
    >>> q = random(3, rng=0)
    >>> q.shape, bool(np.allclose(norm(q), 1))
    ((3, 4), True)
    """
    shape = _shape(n, "n")
    dt = _float_dtype(dtype)
    gen = np.random.default_rng(rng)
    q = gen.standard_normal(shape + (4,))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    return q.astype(dt, copy=False)


def multiply(a, b, out=None) -> np.ndarray:
    """Hamilton product ``a ⊗ b``: the rotation "``b``, then ``a``" (scipy's ``Ra * Rb``).

    Parameters
    ----------
    a, b : array_like, shape (..., 4)
        Broadcast against each other over the leading axes.
    out : ndarray, optional
        Where to write the result (may be ``a`` or ``b`` itself).

    Examples
    --------
    >>> i = np.array([1.0, 0, 0, 0]); j = np.array([0, 1.0, 0, 0])
    >>> multiply(i, j)  # i j = k
    array([0., 0., 1., 0.])
    """
    return run_binary(_k.multiply, a, b, out, ("a", "b"), (4, 4), (4,), None)


def conjugate(q, out=None) -> np.ndarray:
    """``(−x, −y, −z, w)``; for a unit quaternion, the inverse rotation.

    Examples
    --------
    >>> conjugate([1.0, 2, 3, 4])
    array([-1., -2., -3.,  4.])
    """
    return run_unary(_k.conjugate, q, out, "q", 4, (4,), None)


def inverse(q, out=None) -> np.ndarray:
    """Multiplicative inverse ``q* / ‖q‖²`` (zero quaternions are refused).

    Examples
    --------
    >>> inverse([0.0, 0, 0, 2])
    array([-0. , -0. , -0. ,  0.5])
    """
    return run_unary(_k.inverse, q, out, "q", 4, (4,), "an inverse")


def norm(q) -> np.ndarray:
    """Euclidean norm ``‖q‖`` (not squared), shape ``(...)``.

    Examples
    --------
    >>> float(norm([0.0, 0, 3, 4]))
    5.0
    """
    return scalarize(run_unary(_k.norm, q, None, "q", 4, (), None))


def normalize(q, out=None) -> np.ndarray:
    """``q / ‖q‖``. Use it against the rounding creep of long products.

    Examples
    --------
    >>> normalize([0.0, 0, 3, 4])
    array([0. , 0. , 0.6, 0.8])
    """
    return run_unary(_k.normalize, q, out, "q", 4, (4,), "normalisation")


def dot(a, b) -> np.ndarray:
    """4-D dot product of ``a`` and ``b`` (``|dot|`` = cos of half the angle between
    unit rotations).

    Examples
    --------
    >>> float(dot([0.0, 0, 0, 1], [0.0, 0, 1, 0]))
    0.0
    """
    return scalarize(run_binary(_k.dot, a, b, None, ("a", "b"), (4, 4), (), None))


def exp(q) -> np.ndarray:
    """Quaternion exponential ``e^w (cos‖v‖, sin‖v‖ v/‖v‖)`` (no unit assumption).

    Examples
    --------
    >>> np.round(exp([0.0, 0, np.pi / 4, 0]), 6)
    array([0.      , 0.      , 0.707107, 0.707107])
    """
    return run_unary(_k.exp, q, None, "q", 4, (4,), None)


def log(q) -> np.ndarray:
    """Quaternion logarithm ``(v/‖v‖ · atan2(‖v‖, w), ln‖q‖)``.

    For a unit quaternion the vector part is half the rotation vector. A negative real
    quaternion has no defined axis; the x axis is used.

    Examples
    --------
    >>> np.round(log([0.0, 0, np.sqrt(0.5), np.sqrt(0.5)]), 6)
    array([0.      , 0.      , 0.785398, 0.      ])
    """
    return run_unary(_k.log, q, None, "q", 4, (4,), "a logarithm")


def power(q, t) -> np.ndarray:
    """``q**t = exp(t log q)``; ``t`` broadcasts against the batch shape of ``q``.

    For a unit quaternion this scales the rotation angle by ``t`` about the same axis.
    It is the power of the quaternion, so ``q`` and ``-q`` give different rotations for
    non-integer ``t``; scipy's ``r ** t`` (the shortest way) is ``power(canonical(q), t)``.

    Examples
    --------
    >>> q = np.array([0.0, 0, 1, 0])          # 180° about z
    >>> np.round(power(q, 0.5), 6)           # 90° about z
    array([0.      , 0.      , 0.707107, 0.707107])
    """
    return run_binary(_k.power, q, t, None, ("q", "t"), (4, 0), (4,), "a power")


def angle(q) -> np.ndarray:
    """Rotation angle of ``q/‖q‖`` in radians, in ``[0, π]`` (scipy's ``magnitude``).

    Examples
    --------
    >>> float(angle([0.0, 0, 1, 0]))
    3.141592653589793
    """
    return scalarize(run_unary(_k.angle, q, None, "q", 4, (), _ROT))


def angle_between(a, b) -> np.ndarray:
    """Angle in ``[0, π]`` of the rotation taking ``a`` to ``b`` (the geodesic distance
    on SO(3)), insensitive to the signs of ``a`` and ``b``.

    Examples
    --------
    >>> float(angle_between([0.0, 0, 0, 1], [0.0, 0, 0, -1]))
    0.0
    """
    return scalarize(run_binary(_k.angle_between, a, b, None, ("a", "b"), (4, 4), (), _ROT))


def canonical(q) -> np.ndarray:
    """The sign of ``q`` with ``w > 0`` (ties at ``w = 0`` broken on x, y, z as scipy does).

    Examples
    --------
    >>> canonical([0.0, 0, 1, -1])
    array([-0., -0., -1.,  1.])
    """
    return run_unary(_k.canonical, q, None, "q", 4, (4,), None)


def is_unit(q, atol: float | None = None) -> np.ndarray:
    """Whether ``|‖q‖ − 1| ≤ atol`` (default 1e-12 for float64, 1e-6 for float32).

    Examples
    --------
    >>> bool(is_unit([0.0, 0, 0, 1]))
    True
    """
    qa = as_quat(q, "q")
    if atol is None:
        atol = 1e-6 if qa.dtype == F32 else 1e-12
    elif not np.isscalar(atol) or not atol >= 0:
        raise ValueError(f"Expected `atol` to be a non-negative number, got {atol!r}.")
    n = run_unary(_k.norm, qa, None, "q", 4, (), None)
    return scalarize(np.abs(n - 1.0) <= atol)


def _warmup(dtype: np.dtype, n: int) -> None:
    """Call every function here once (``quatkit warmup``: compile for ``dtype``, the
    serial variants for small ``n``, the threaded ones from the threshold on)."""
    q = random(n, rng=0, dtype=dtype)
    p = random(n, rng=1, dtype=dtype)
    from ._kernels import threads

    threads.warm()  # the thread-id kernel of the dispatch layer's contention check
    multiply(q, p)
    multiply(q[:1], p)  # a broadcast operand: the 2-D kernel, threaded at size
    conjugate(q)
    inverse(q)
    norm(q)
    normalize(q)
    dot(q, p)
    exp(q)
    log(q)
    power(q, np.full(n, 0.5, dtype))
    power(q[:1], np.full(n, 0.5, dtype))
    angle(q)
    angle_between(q, p)
    canonical(q)


# ---------------------------------------------------------------- mean of rotations
# The weighted mean of rotations and their comparison to a tolerance.
_F64 = np.dtype(np.float64)
# the 10 distinct entries of a symmetric 4×4 matrix, as the kernel stores them
_SYM = np.array([[0, 1, 2, 3], [1, 4, 5, 6], [2, 5, 7, 8], [3, 6, 8, 9]])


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
    nc = max(1, -(-m // _k.MEAN_CHUNK))
    part = empty((g, nc, 10), _F64)
    run(_k.outer_sums, g * m, q3, w2 if w2 is not None else np.empty((1, 1)), w2 is not None, part)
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
    >>> from quatkit import from_euler, to_euler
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
    out = empty(bshape, dt)
    n = out.size
    if n and run(_k.angle_between, n, flat(qa, bshape, dt), flat(qb, bshape, dt), out.reshape(-1)):
        raise_bad_quat(qa, "a")
        raise_bad_quat(qb, "b")
    r = out < atol
    return r[()] if r.ndim == 0 else r

"""Rigid transforms (rotation + translation) as plain arrays.

A rigid transform is a pair ``(q, t)``: a quaternion ``q`` of shape ``(..., 4)``
(x, y, z, w) and a translation ``t`` of shape ``(..., 3)``. It maps a point ``v`` to
``rotate(q, v) + t`` (rotate first, then translate), the same as the 4×4 matrix
``[[R(q), t], [0, 0, 0, 1]]`` and as scipy's ``RigidTransform.from_components(t, r)``.
``compose(a, b)`` applies ``b`` first, then ``a`` (``A @ B`` of matrices).

Every function here validates its input (shapes, real dtypes, NaN/inf, zero-norm
quaternions: a ``ValueError`` or ``TypeError`` naming the argument), broadcasts batch
shapes, and returns new arrays. Quaternions in are taken as ``q / ‖q‖``; quaternions out
are unit. Results are float64 unless every array input is float32.

Other representations: 4×4 matrices (:func:`to_matrix`, :func:`from_matrix`),
exponential coordinates ``(ω, v)`` of shape ``(..., 6)`` (:func:`to_exp_coords`,
:func:`from_exp_coords`; ``ω`` is the rotation vector) and unit dual quaternions of
shape ``(..., 8)``, real part first (:func:`to_dual_quat`, :func:`from_dual_quat`,
:func:`normalize_dual_quat`). Fractional powers (screw interpolation): :func:`power`.

Examples
--------
>>> import numpy as np
>>> from quatkit import rigid
>>> qz90 = np.array([0.0, 0.0, np.sqrt(0.5), np.sqrt(0.5)])
>>> q, t = rigid.compose(qz90, [1.0, 0, 0], [0.0, 0, 0, 1], [0.0, 2, 0])
>>> np.round(t, 12)
array([-1.,  0.,  0.])
>>> np.round(rigid.apply(qz90, [1.0, 0, 0], [1.0, 0, 0]), 12)
array([1., 1., 0.])
"""

from __future__ import annotations

import numpy as np

from ._dispatch import rows, run
from ._kernels import rigid as _k
from ._pool import empty
from ._validate import F32, F64, as_float, as_last, raise_nonfinite, readonly, shape_text

__all__ = [
    "compose",
    "inverse",
    "apply",
    "to_matrix",
    "from_matrix",
    "to_exp_coords",
    "from_exp_coords",
    "to_dual_quat",
    "from_dual_quat",
    "normalize_dual_quat",
    "power",
]

# Below this many points one transform goes through the paired kernel: building its
# matrix first costs more than it saves.
_ONE_MIN = 16




# ---------------------------------------------------------------------------------------
# unchecked helpers: float64 or float32 arrays of the right core shapes, unit quaternions.
# ``quatkit.scipy.RigidTransform`` calls these directly (it follows scipy's NaN rules).


def _rows(a: np.ndarray, bshape: tuple, core: int) -> np.ndarray:
    """``a`` broadcast to ``bshape`` as a read-only 2-D ``(n or 1, core)`` array (a single
    element stays one row: the kernels broadcast it). Read-only however it came (a
    broadcast view is, the caller's array may not be): one kernel specialisation for
    both."""
    if a.shape[:-1] == bshape:
        return readonly(a.reshape(-1, core))
    if a.size == core:
        return readonly(a.reshape(1, core))
    return readonly(np.broadcast_to(a, bshape + (core,)).reshape(-1, core))


def _bshape(*shapes: tuple) -> tuple:
    """``np.broadcast_shapes`` with the cheap cases first (equal shapes, single
    elements): a one-element call spends most of its time in such bookkeeping."""
    first = shapes[0]
    out = first
    for s in shapes[1:]:
        if s == out or not s:
            continue
        if not out:
            out = s
            continue
        return np.broadcast_shapes(*shapes)
    return out


def _dtype(*arrays) -> np.dtype:
    dt = arrays[0].dtype
    for a in arrays[1:]:
        if a.dtype != dt:
            return np.result_type(*arrays)
    return dt


def _n(bshape: tuple) -> int:
    n = 1
    for s in bshape:
        n *= s
    return n


def _compose(q1, t1, q2, t2):
    bshape = _bshape(q1.shape[:-1], t1.shape[:-1], q2.shape[:-1], t2.shape[:-1])
    n = _n(bshape)
    dt = _dtype(q1, t1, q2, t2)
    qo = empty(bshape + (4,), dt)
    to = empty(bshape + (3,), dt)
    if n:
        run(
            _k.compose, n, _rows(q1, bshape, 4), _rows(t1, bshape, 3), _rows(q2, bshape, 4),
            _rows(t2, bshape, 3), qo.reshape(-1, 4), to.reshape(-1, 3),
        )  # fmt: skip
    return qo, to


def _inverse(q, t):
    qo = empty(q.shape, q.dtype)
    to = empty(t.shape, t.dtype)
    n = q.size // 4
    if n:
        run(_k.inverse, n, readonly(q.reshape(-1, 4)), readonly(t.reshape(-1, 3)),
            qo.reshape(-1, 4), to.reshape(-1, 3))  # fmt: skip
    return qo, to


def _apply(q, t, v, inverse=False):
    """Broadcast apply; ``q`` and ``t`` share one batch shape."""
    bshape = _bshape(q.shape[:-1], v.shape[:-1])
    n = _n(bshape)
    dt = _dtype(q, t, v)
    out = empty(bshape + (3,), dt)
    if n == 0:
        return out
    if q.size == 4 and n >= _ONE_MIN:
        qq = q.reshape(4).astype(F64)
        m = _matrix3(qq)
        tt = t.reshape(3).astype(F64)
        zero = np.zeros(3)
        if inverse:
            m, c, d = np.ascontiguousarray(m.T), tt, zero
        else:
            c, d = zero, tt
        rows(_k.apply_one, n, (_rows(v, bshape, 3),), out.reshape(-1, 3), lead=(m, c, d))
        return out
    ins = (_rows(q, bshape, 4), _rows(t, bshape, 3), _rows(v, bshape, 3))
    rows(_k.apply_paired, n, ins, out.reshape(-1, 3), bool(inverse))
    return out


def _matrix3(q: np.ndarray) -> np.ndarray:
    m = np.empty((1, 4, 4))
    run(_k.to_matrix, 1, readonly(q.reshape(1, 4)), readonly(np.zeros((1, 3))), m)
    return np.ascontiguousarray(m[0, :3, :3])


def _to_matrix(q, t):
    out = empty(q.shape[:-1] + (4, 4), _dtype(q, t))
    n = q.size // 4
    if n:
        # read-only views however the pair came (a broadcast copy or the caller's
        # arrays): one kernel specialisation per precision
        qr, tr = readonly(q.reshape(-1, 4)), readonly(t.reshape(-1, 3))
        run(_k.to_matrix, n, qr, tr, out.reshape(-1, 4, 4))
    return out


def _from_exp_coords(xi):
    qo = empty(xi.shape[:-1] + (4,), xi.dtype)
    to = empty(xi.shape[:-1] + (3,), xi.dtype)
    n = qo.size // 4
    if n:
        run(_k.from_exp_coords, n, xi.reshape(-1, 6), qo.reshape(-1, 4), to.reshape(-1, 3))
    return qo, to


def _to_exp_coords(q, t):
    out = empty(q.shape[:-1] + (6,), _dtype(q, t))
    n = q.size // 4
    if n:
        qr, tr = readonly(q.reshape(-1, 4)), readonly(t.reshape(-1, 3))
        run(_k.to_exp_coords, n, qr, tr, out.reshape(-1, 6))
    return out


def _to_dual_quat(q, t, scalar_first=False):
    out = empty(q.shape[:-1] + (8,), _dtype(q, t))
    n = q.size // 4
    if n:
        run(_k.to_dual_quat, n, readonly(q.reshape(-1, 4)), readonly(t.reshape(-1, 3)),
            out.reshape(-1, 8), bool(scalar_first))  # fmt: skip
    return out


def _from_dual_quat(dq, scalar_first=False):
    qo = empty(dq.shape[:-1] + (4,), dq.dtype)
    to = empty(dq.shape[:-1] + (3,), dq.dtype)
    n = qo.size // 4
    if n:
        run(_k.from_dual_quat, n, dq.reshape(-1, 8), qo.reshape(-1, 4), to.reshape(-1, 3),
             bool(scalar_first))  # fmt: skip
    return qo, to


def _normalize_dual_quat(dq, scalar_first=False):
    out = empty(dq.shape, dq.dtype)
    n = dq.size // 8
    if n:
        run(_k.normalize_dual_quat, n, dq.reshape(-1, 8), out.reshape(-1, 8),
             bool(scalar_first))  # fmt: skip
    return out


def _power(q, t, n: float):
    if n == 0:
        qo = np.zeros(q.shape, q.dtype)
        qo[..., 3] = 1.0
        return qo, np.zeros(t.shape, t.dtype)
    if n == -1:
        return _inverse(q, t)
    if n == 1:
        return q.copy(), t.copy()
    xi = _to_exp_coords(q, t)
    xi *= n
    return _from_exp_coords(xi)


# ---------------------------------------------------------------------------------------
# checks


def _unit(q, name: str) -> np.ndarray:
    """``q / ‖q‖`` after the NaN/inf and zero-norm checks."""
    a = as_last(q, 4, name)
    n2 = np.einsum("...i,...i->...", a, a, dtype=F64)
    if not np.isfinite(n2).all():
        raise_nonfinite(a, name)
        raise ValueError(f"`{name}` contains quaternions whose norm overflows.")
    zero = n2 == 0
    if zero.any():
        idx = np.argwhere(zero.reshape(zero.shape or (1,)))
        first = tuple(int(i) for i in idx[0]) if zero.ndim else ()
        first = first[0] if len(first) == 1 else first
        raise ValueError(
            f"`{name}` contains {int(zero.sum())} zero-norm quaternion(s) (first at index "
            f"{first}); a rotation needs a non-zero quaternion."
        )
    return (a / np.sqrt(n2)[..., None].astype(a.dtype)).astype(a.dtype, copy=False)


def _finite(x, k: int, name: str) -> np.ndarray:
    a = as_last(x, k, name)
    if not np.isfinite(a).all():
        raise_nonfinite(a, name)
    return a


def _pair(q, t, qname: str = "q", tname: str = "t"):
    qa = _unit(q, qname)
    ta = _finite(t, 3, tname)
    try:
        bshape = np.broadcast_shapes(qa.shape[:-1], ta.shape[:-1])
    except ValueError:
        raise ValueError(
            f"Could not broadcast the batch shapes of `{qname}` {shape_text(qa.shape)}, "
            f"`{tname}` {shape_text(ta.shape)} together."
        ) from None
    dt = F32 if qa.dtype == F32 and ta.dtype == F32 else F64
    qa = np.ascontiguousarray(np.broadcast_to(qa, bshape + (4,)), dt)
    ta = np.ascontiguousarray(np.broadcast_to(ta, bshape + (3,)), dt)
    return qa, ta


# ---------------------------------------------------------------------------------------
# public functions


def compose(q1, t1, q2, t2) -> tuple[np.ndarray, np.ndarray]:
    """Compose rigid transforms: ``(q1, t1) ∘ (q2, t2)`` applies the second, then the first.

    Parameters
    ----------
    q1, q2 : array_like, shape (..., 4)
        Rotations of the two transforms (x, y, z, w).
    t1, t2 : array_like, shape (..., 3)
        Their translations. All four batch shapes broadcast.

    Returns
    -------
    q : ndarray, shape (..., 4)
        ``q1 ⊗ q2``, unit.
    t : ndarray, shape (..., 3)
        ``t1 + rotate(q1, t2)``.

    Examples
    --------
    >>> q, t = compose([0.0, 0, 0, 1], [1.0, 0, 0], [0.0, 0, 0, 1], [0.0, 2, 0])
    >>> t
    array([1., 2., 0.])
    """
    a, b = _pair(q1, t1, "q1", "t1")
    c, d = _pair(q2, t2, "q2", "t2")
    try:
        np.broadcast_shapes(a.shape[:-1], c.shape[:-1])
    except ValueError:
        raise ValueError(
            f"Could not broadcast the batch shapes of `q1` {shape_text(a.shape)}, "
            f"`q2` {shape_text(c.shape)} together."
        ) from None
    return _compose(a, b, c, d)


def inverse(q, t) -> tuple[np.ndarray, np.ndarray]:
    """Inverse transforms: ``(q*, −rotate(q*, t))``.

    Examples
    --------
    >>> q, t = inverse([0.0, 0, 0, 1], [1.0, 2, 3])
    >>> t
    array([-1., -2., -3.])
    """
    return _inverse(*_pair(q, t))


def apply(q, t, v, inverse: bool = False) -> np.ndarray:
    """Apply transforms to points: ``rotate(q, v) + t``.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Rotations.
    t : array_like, shape (..., 3)
        Translations.
    v : array_like, shape (..., 3)
        Points; their batch shape broadcasts with the transforms'. One transform with
        many points is applied through its 3×3 matrix, never copied per point.
    inverse : bool
        Apply the inverse transform instead: ``rotate(q*, v − t)``.

    Returns
    -------
    ndarray, shape (..., 3)

    Examples
    --------
    >>> apply([0.0, 0, 0, 1], [1.0, 2, 3], [[1.0, 0, 0], [0, 1, 0]])
    array([[2., 2., 3.],
           [1., 3., 3.]])
    """
    if not isinstance(inverse, (bool, np.bool_)):
        raise TypeError(f"Expected `inverse` to be a bool, got {type(inverse).__name__}.")
    qa, ta = _pair(q, t)
    va = _finite(v, 3, "v")
    try:
        np.broadcast_shapes(qa.shape[:-1], va.shape[:-1])
    except ValueError:
        raise ValueError(
            f"Could not broadcast the batch shapes of `q` {shape_text(qa.shape)}, "
            f"`v` {shape_text(va.shape)} together."
        ) from None
    if va.dtype != qa.dtype:
        va = va.astype(F64)
        qa, ta = qa.astype(F64), ta.astype(F64)
    return _apply(qa, ta, va, inverse)


def to_matrix(q, t) -> np.ndarray:
    """4×4 homogeneous matrices ``[[R(q), t], [0, 0, 0, 1]]``.

    Examples
    --------
    >>> to_matrix([0.0, 0, 0, 1], [1.0, 2, 3])[:3, 3]
    array([1., 2., 3.])
    """
    return _to_matrix(*_pair(q, t))


def from_matrix(m, assume_valid: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Rigid transforms of 4×4 matrices ``[[R, t], [0, 0, 0, 1]]``.

    The last row must be exactly ``[0, 0, 0, 1]``. ``R`` goes through
    :func:`quatkit.from_matrix` (``assume_valid`` as there: by default a matrix that is
    not orthogonal is replaced by the nearest rotation matrix, a left-handed one is an
    error).

    Returns
    -------
    q : ndarray, shape (..., 4)
    t : ndarray, shape (..., 3)

    Examples
    --------
    >>> q, t = from_matrix([[1.0, 0, 0, 1], [0, 1, 0, 2], [0, 0, 1, 3], [0, 0, 0, 1]])
    >>> q, t
    (array([0., 0., 0., 1.]), array([1., 2., 3.]))
    """
    from . import from_matrix as _rot_from_matrix

    a = as_float(m, "m")
    if a.ndim < 2 or a.shape[-2:] != (4, 4):
        raise ValueError(f"Expected `m` to have shape (..., 4, 4), got {shape_text(a.shape)}.")
    bad = ~(a[..., 3, :] == np.array([0.0, 0.0, 0.0, 1.0], a.dtype)).all(axis=-1)
    if bad.any():
        idx = np.argwhere(bad.reshape(bad.shape or (1,)))
        first = tuple(int(i) for i in idx[0]) if bad.ndim else ()
        first = first[0] if len(first) == 1 else first
        raise ValueError(
            f"Expected the last row of every matrix in `m` to be exactly [0, 0, 0, 1]; "
            f"{int(bad.sum())} are not (first at index {first})."
        )
    t = _finite(np.ascontiguousarray(a[..., :3, 3]), 3, "m")
    q = _rot_from_matrix(a[..., :3, :3], assume_valid=assume_valid)
    return np.ascontiguousarray(q), t


def to_exp_coords(q, t) -> np.ndarray:
    """Exponential coordinates ``(ω, v)`` of transforms (the logarithm of SE(3)).

    ``ω`` is the rotation vector (angle in [0, π]); ``v`` is such that
    :func:`from_exp_coords` gives the transform back: ``t = V(ω) v`` with
    ``V = I + (1 − cos θ)/θ² S + (θ − sin θ)/θ³ S²``.

    Returns
    -------
    ndarray, shape (..., 6)

    Examples
    --------
    >>> to_exp_coords([0.0, 0, 0, 1], [1.0, 2, 3])
    array([0., 0., 0., 1., 2., 3.])
    """
    return _to_exp_coords(*_pair(q, t))


def from_exp_coords(xi) -> tuple[np.ndarray, np.ndarray]:
    """Transforms of exponential coordinates ``(ω, v)``, shape ``(..., 6)``: the matrix
    exponential of the twist ``[[S(ω), v], [0, 0]]``.

    Examples
    --------
    >>> q, t = from_exp_coords([0.0, 0, 0, 4, 5, 6])
    >>> t
    array([4., 5., 6.])
    """
    a = _finite(xi, 6, "xi")
    return _from_exp_coords(np.ascontiguousarray(a))


def to_dual_quat(q, t, scalar_first: bool = False) -> np.ndarray:
    """Unit dual quaternions ``(r, d)`` of transforms: ``r = q``, ``d = ½ (t, 0) ⊗ q``.

    Parameters
    ----------
    scalar_first : bool
        Write each half as (w, x, y, z) instead of (x, y, z, w).

    Returns
    -------
    ndarray, shape (..., 8)
        Real part in the first four components, dual part in the last four.

    Examples
    --------
    >>> to_dual_quat([0.0, 0, 0, 1], [2.0, 0, 0])
    array([0., 0., 0., 1., 1., 0., 0., 0.])
    """
    return _to_dual_quat(*_pair(q, t), bool(scalar_first))


def _dual(dq) -> np.ndarray:
    return np.ascontiguousarray(_finite(dq, 8, "dq"))


def from_dual_quat(dq, scalar_first: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Transforms of dual quaternions, normalised first as :func:`normalize_dual_quat`
    does (a zero real part is taken as the identity rotation).

    Examples
    --------
    >>> q, t = from_dual_quat([0.0, 0, 0, 1, 1, 0, 0, 0])
    >>> t
    array([2., 0., 0.])
    """
    return _from_dual_quat(_dual(dq), bool(scalar_first))


def normalize_dual_quat(dq, scalar_first: bool = False) -> np.ndarray:
    """Nearest unit dual quaternions: the real part divided by its norm (the identity
    when that is zero), the dual part divided by the same norm and made orthogonal to
    the real part.

    Examples
    --------
    >>> normalize_dual_quat([0.0, 0, 0, 2, 1, 0, 0, 1])
    array([0. , 0. , 0. , 1. , 0.5, 0. , 0. , 0. ])
    """
    return _normalize_dual_quat(_dual(dq), bool(scalar_first))


def power(q, t, n: float) -> tuple[np.ndarray, np.ndarray]:
    """Transforms raised to the real power ``n``: ``from_exp_coords(n · to_exp_coords)``
    (screw motion; ``n = 0.5`` is the half-way transform). ``n = 0``, ``1`` and ``−1``
    give the identity, a copy and the inverse exactly.

    Examples
    --------
    >>> q, t = power([0.0, 0, 0, 1], [2.0, 4, 6], 0.5)
    >>> t
    array([1., 2., 3.])
    """
    nn = float(n)
    if not np.isfinite(nn):
        raise ValueError(f"Expected `n` to be finite, got {n!r}.")
    return _power(*_pair(q, t), nn)


def _warmup(dtype: np.dtype, n: int) -> None:
    """Call every function once (``quatkit warmup`` compiles their kernels)."""
    rng = np.random.default_rng(0)
    q = rng.normal(size=(n, 4)).astype(dtype)
    t = rng.normal(size=(n, 3)).astype(dtype)
    v = rng.normal(size=(max(n, _ONE_MIN), 3)).astype(dtype)
    compose(q, t, q, t)
    for inv in (False, True):
        apply(q, t, v[:n], inverse=inv)
        apply(q[0], t[0], v, inverse=inv)
    inverse(q, t)
    from_matrix(to_matrix(q, t))
    from_exp_coords(to_exp_coords(q, t))
    for sf in (False, True):
        dq = to_dual_quat(q, t, scalar_first=sf)
        from_dual_quat(dq, scalar_first=sf)
        normalize_dual_quat(dq, scalar_first=sf)
    power(q, t, 0.5)

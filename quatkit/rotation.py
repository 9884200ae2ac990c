"""Rotating vectors and converting between rotation representations."""

from __future__ import annotations

import math
import sys

import numpy as np

from ._dispatch import (
    fast_pair,
    flat_rows,
    rows,
    rows2,
    run,
    run_binary,
    run_unary,
    small_rows,
    stream,
)
from ._kernels import rotation as _k
from ._kernels._jit import PARALLEL_THRESHOLD
from ._pool import empty
from ._validate import (
    F32,
    as_bool,
    as_last,
    as_matrix,
    as_quat,
    batch_shape,
    common_dtype,
    finish_out,
    first_bad,
    flat,
    prepare_out,
    raise_bad_quat,
    raise_nonfinite,
    raise_zero_length,
    readonly,
)

__all__ = [
    "rotate",
    "from_axis_angle",
    "to_axis_angle",
    "from_rotvec",
    "to_rotvec",
    "from_matrix",
    "to_matrix",
    "from_two_vectors",
    "from_wxyz",
    "to_wxyz",
    "from_scipy",
    "to_scipy",
    "from_mrp",
    "to_mrp",
]

_DEG = math.pi / 180.0
_rotate_rows = rows2(_k.rotate_paired)


_rotate_small, _SMALL = small_rows(_k.rotate_paired)  # the one-element path, as decided there
# Below this many vectors a single quaternion goes through the paired kernel: building
# its matrix first costs more than it saves.
_ONE_MIN = 16
_ONE_TWIN = _k.rotate_one.flat  # for _dispatch.flat_rows


def _deg(degrees) -> float:
    return _DEG if as_bool(degrees, "degrees") else 1.0


def rotate(q, v, out=None, inverse: bool = False) -> np.ndarray:
    """Rotate vectors: the vector part of ``q ⊗ (v, 0) ⊗ q⁻¹``.

    Same as ``Rotation.from_quat(q).apply(v)``: a non-unit ``q`` rotates by ``q/‖q‖``
    (no scaling).

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Rotations (x, y, z, w).
    v : array_like, shape (..., 3)
        Vectors; the batch shapes of ``q`` and ``v`` broadcast. One quaternion with many
        vectors is never copied per vector.
    out : ndarray, optional
        Result buffer of the broadcast shape ``(..., 3)``; may be ``v`` itself.
    inverse : bool
        Rotate by ``q⁻¹`` instead.

    Returns
    -------
    ndarray, shape (..., 3)

    Examples
    --------
    >>> qz90 = [0.0, 0.0, np.sqrt(0.5), np.sqrt(0.5)]
    >>> np.round(rotate(qz90, [1.0, 0, 0]), 12)
    array([0., 1., 0.])
    """
    if inverse is not False and inverse is not True:
        inverse = as_bool(inverse, "inverse")
    # the cheap path for plain ndarrays (one quaternion with many vectors goes the
    # matrix way)
    if out is None:
        fp = fast_pair(q, v, 4, 3, 3)
        if fp is not None:
            q2, v2, o, o2, n = fp
            if q2 is not q and n >= _ONE_MIN:  # one quaternion, many vectors
                vf = v2.flags
                qf = q.flags
                small = n < PARALLEL_THRESHOLD and qf.c_contiguous and qf.writeable
                if small and vf.c_contiguous and vf.writeable:
                    # matrix and rotation in one serial call (one specialisation:
                    # contiguous writable inputs; the result is a new array)
                    bad = _k.rotate_one_small(q, inverse, v2.reshape(-1), o2.reshape(-1))
                    if bad:
                        if bad < 0:
                            raise_bad_quat(q, "q")
                        raise_nonfinite(v, "v")
                        raise ValueError("`q` or `v` contains invalid values.")  # pragma: no cover
                    return o
                _rotate(q, v2, o2, n, True, inverse, q, v)  # q: its 4 values
            elif n and (
                _rotate_small(q2, v2, o2, -1.0 if inverse else 1.0)
                if n < _SMALL
                else _rotate_rows(n, q2, v2, o2, -1.0 if inverse else 1.0)
            ):
                raise_bad_quat(q, "q")  # raises when q is the bad one; named in the
                raise_nonfinite(v, "v")  # caller's shapes, as on every other path
            return o
    qa = as_quat(q, "q")
    va = as_last(v, 3, "v")
    bshape = batch_shape((qa, 1, "q"), (va, 1, "v"))
    dt = common_dtype(qa, va)
    o, fo = prepare_out(out, bshape, (3,), dt, (qa, va))
    n = o.size // 3
    if n == 0:
        return o
    target = fo if fo is not None else empty((n, 3), dt)
    one = qa.ndim == 1 and n >= _ONE_MIN
    q2 = qa if one else flat(qa, bshape, dt)
    _rotate(q2, flat(va, bshape, dt), target, n, one, inverse, qa, va)
    return finish_out(o, fo, target)


def _rotate(q, v, out, n: int, one: bool, inverse: bool, qr=None, vr=None) -> None:
    """Rotate the (n, 3) ``v`` into ``out``: by the single quaternion ``q`` (any shape
    holding 4 values) through its matrix when ``one``, else pairwise (``q`` (n or 1, 4)).
    Errors name indices in ``qr`` / ``vr`` (the caller's arrays) when given."""
    qr = q if qr is None else qr
    vr = v if vr is None else vr
    if one:
        m = _one_matrix(q, out.dtype, qr)
        if inverse:  # C order, as without inverse: one kernel specialisation for both
            m = np.ascontiguousarray(m.T)
        z = _k.NO_SHIFT
        st = stream(out, (v,))
        lead = (m, z, z, False)
        # ``v`` read-only, as the point-cloud paths pass it: one specialisation for both
        if n >= _ONE_TWIN.min_rows and v.flags.c_contiguous and out.flags.c_contiguous:
            # rows, written out for the common call (~1 us of a 7 us call at 10**3)
            bad = flat_rows(_ONE_TWIN, n, 1, (readonly(v.ravel()),), out.ravel(), (st,), lead)
        else:
            bad = rows(_k.rotate_one, n, (readonly(v),), out, st, lead=lead)
        if bad:
            raise_nonfinite(vr, "v")
        return
    sign = -1.0 if inverse else 1.0
    # in place (out is v): into a separate result first, which the flat kernel needs
    # (its row-by-row pass reads the vectors of the rows it left again)
    target = empty(out.shape, out.dtype) if np.may_share_memory(out, v) else out
    if _rotate_rows(n, q, v, target, sign):  # the kernels rescale tiny/huge norms
        raise_bad_quat(qr, "q")  # raises when a quaternion is the bad element
        raise_nonfinite(vr, "v")
    if target is not out:
        out[...] = target


def _one_matrix(q: np.ndarray, dt, qr=None) -> np.ndarray:
    """The (3, 3) matrix of the one quaternion ``q`` (4 values), of dtype ``dt``
    (:func:`quatkit._kernels.rotation.one_matrix`: norms far from 1 rescaled exactly).
    A bad ``q`` is named in the shape of ``qr``, the caller's array."""
    m = np.empty((3, 3), dt)
    if _k.one_matrix(q if q.shape == (4,) else q.reshape(4), m):
        raise_bad_quat(q if qr is None else qr, "q")
    return m


def from_axis_angle(axis, angle, degrees: bool = False) -> np.ndarray:
    """Rotation by ``angle`` about ``axis`` (right-hand rule): ``(n̂ sin θ/2, cos θ/2)``.

    Parameters
    ----------
    axis : array_like, shape (..., 3)
        Axes, normalised here (a zero axis is refused).
    angle : array_like, shape (...)
        Angles, broadcast against the batch shape of ``axis``.
    degrees : bool

    Examples
    --------
    >>> np.round(from_axis_angle([0, 0, 1], 90, degrees=True), 6)
    array([0.      , 0.      , 0.707107, 0.707107])
    """

    def report(ax, an):
        raise_nonfinite(an, "angle", core=0)
        raise_zero_length(ax, "axis", "axis/axes", "a rotation needs a direction")

    return run_binary(
        _k.from_axis_angle,
        axis,
        angle,
        None,
        ("axis", "angle"),
        (3, 0),
        (4,),
        None,
        (_deg(degrees),),
        report,
    )


def to_axis_angle(q, degrees: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Unit axis ``(..., 3)`` and angle ``(...)`` in ``[0, π]`` of ``q/‖q‖``.

    The identity has no axis; ``(1, 0, 0)`` is returned for it.

    Examples
    --------
    >>> axis, ang = to_axis_angle([0.0, 0, 1, 0])
    >>> axis, float(ang)
    (array([0., 0., 1.]), 3.141592653589793)
    """
    qa = as_quat(q, "q")
    scale = 1.0 / _deg(degrees)
    bshape = qa.shape[:-1]
    axis = empty(bshape + (3,), qa.dtype)
    ang = empty(bshape, qa.dtype)
    n = ang.size
    if n:
        if rows(_k.to_axis_angle, n, (qa.reshape(-1, 4),), axis.reshape(-1, 3), ang.reshape(-1),
                scale):  # fmt: skip
            raise_bad_quat(qa, "q")
    return axis, (ang[()] if ang.ndim == 0 else ang)


def from_rotvec(rotvec, degrees: bool = False) -> np.ndarray:
    """Rotation from a rotation vector (axis × angle), as scipy's ``from_rotvec``.

    Examples
    --------
    >>> np.round(from_rotvec([0, 0, np.pi]), 12)
    array([0., 0., 1., 0.])
    """
    return run_unary(_k.from_rotvec, rotvec, None, "rotvec", 3, (4,), None, (_deg(degrees),))


def to_rotvec(q, degrees: bool = False) -> np.ndarray:
    """Rotation vector of ``q/‖q‖`` (angle in ``[0, π]``), as scipy's ``as_rotvec``.

    Examples
    --------
    >>> np.round(to_rotvec([0.0, 0, 1, 0]), 12)
    array([0.        , 0.        , 3.14159265])
    """
    return run_unary(_k.to_rotvec, q, None, "q", 4, (3,), "a rotation", (1.0 / _deg(degrees),))


def to_matrix(q, out=None) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` of ``q/‖q‖``, as scipy's ``as_matrix``.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Rotations (x, y, z, w).
    out : ndarray, optional
        Result buffer of shape ``(..., 3, 3)`` and ``q``'s dtype. Reusing one across calls
        saves the cost of a fresh result's first touch, which for large batches is a
        large part of the call: ``python benchmarks/bench_threshold.py --stream``.

    Examples
    --------
    >>> np.round(to_matrix([0.0, 0, np.sqrt(0.5), np.sqrt(0.5)]), 12)
    array([[ 0., -1.,  0.],
           [ 1.,  0.,  0.],
           [ 0.,  0.,  1.]])
    """
    qa = as_quat(q, "q")
    o, fo = prepare_out(out, qa.shape[:-1], (3, 3), qa.dtype, (qa,))
    n = qa.size // 4
    if n:
        target = fo if fo is not None else empty((n, 3, 3), qa.dtype)
        if rows(_k.to_matrix, n, (qa.reshape(-1, 4),), target, stream(target, (qa,))):
            raise_bad_quat(qa, "q")
        finish_out(o, fo, target)
    return o


def from_matrix(matrix, assume_valid: bool = False) -> np.ndarray:
    """Quaternions from rotation matrices ``(..., 3, 3)``, as scipy's ``from_matrix``.

    A matrix that is not orthogonal (Gram matrix off the identity by more than 1e-12
    for float64, 1e-6 for float32) is first replaced by the nearest rotation matrix in
    the Frobenius norm (``U Vᵀ`` of its SVD, as scipy does). A determinant ≤ 0
    (reflection or singular frame) is refused. ``assume_valid=True`` skips every check:
    only for matrices known to be rotations.

    Examples
    --------
    >>> np.round(from_matrix(np.diag([1.0, -1, -1])), 12)
    array([1., 0., 0., 0.])
    """
    m = as_matrix(matrix, "matrix")
    bshape = m.shape[:-2]
    dt = m.dtype
    o = empty(bshape + (4,), dt)
    n = o.size // 4
    if n == 0:
        return o
    m2 = m.reshape(-1, 3, 3)
    o2 = o.reshape(-1, 4)
    atol = 1e-6 if dt == F32 else 1e-12
    if as_bool(assume_valid, "assume_valid"):
        rows(_k.from_matrix, n, (m2,), o2, np.empty(0, np.uint8), False, atol)
        return o
    flags = np.empty(n, np.uint8)  # the checking kernels write every flag
    if rows(_k.from_matrix, n, (m2,), o2, flags, True, atol):
        if (flags == 1).any():
            raise_nonfinite(m, "matrix", core=2)
        count, first = first_bad(flags.reshape(bshape) == 2)
        if count:
            raise ValueError(
                f"Expected `matrix` to have a positive determinant (a right-handed "
                f"rotation), got {count} matrix/matrices with determinant <= 0 "
                f"(first at index {first})."
            )
        fix = np.flatnonzero(flags == 3)
        u, _, vt = np.linalg.svd(m2[fix].astype(np.float64))
        proj = (u @ vt).astype(dt)
        sub = empty((len(fix), 4), dt)
        rows(_k.from_matrix, len(fix), (proj,), sub, np.empty(0, np.uint8), False, atol)
        o2[fix] = sub
    return o


def from_two_vectors(u, v) -> np.ndarray:
    """The minimal-arc rotation taking the direction of ``u`` to that of ``v``.

    Batched over the broadcast leading axes. Antiparallel pairs get a 180° rotation
    about an axis perpendicular to ``u``; zero-length vectors are refused.

    Examples
    --------
    >>> q = from_two_vectors([1.0, 0, 0], [0.0, 2, 0])
    >>> np.round(rotate(q, [1.0, 0, 0]), 12)
    array([0., 1., 0.])
    """

    def report(ua, va):
        raise_zero_length(ua, "u", "vector(s)", "a direction is needed")
        raise_zero_length(va, "v", "vector(s)", "a direction is needed")

    return run_binary(
        _k.from_two_vectors, u, v, None, ("u", "v"), (3, 3), (4,), None, report=report
    )


def from_wxyz(q) -> np.ndarray:
    """Reorder ``(w, x, y, z)`` input to quatkit's ``(x, y, z, w)``.

    Examples
    --------
    >>> from_wxyz([1.0, 2, 3, 4])
    array([2., 3., 4., 1.])
    """
    qa = as_last(q, 4, "q")
    return np.concatenate((qa[..., 1:], qa[..., :1]), axis=-1)


def to_wxyz(q) -> np.ndarray:
    """Reorder quatkit's ``(x, y, z, w)`` to ``(w, x, y, z)``.

    Examples
    --------
    >>> to_wxyz([2.0, 3, 4, 1])
    array([1., 2., 3., 4.])
    """
    qa = as_quat(q, "q")
    return np.concatenate((qa[..., 3:], qa[..., :3]), axis=-1)


def from_scipy(rotation) -> np.ndarray:
    """Quaternions ``(x, y, z, w)`` of a ``scipy.spatial.transform.Rotation`` (or of a
    :class:`quatkit.scipy.Rotation`).

    Examples
    --------
    >>> from scipy.spatial.transform import Rotation
    >>> from_scipy(Rotation.identity())
    array([0., 0., 0., 1.])
    """
    from scipy.spatial.transform._rotation import Rotation

    if not isinstance(rotation, (Rotation, _compat_rotation())):
        raise TypeError(
            f"Expected `rotation` to be a scipy Rotation, got {type(rotation).__name__}."
        )
    return np.asarray(rotation.as_quat())


def to_scipy(q):
    """A ``scipy.spatial.transform.Rotation`` holding ``q`` (scipy normalises it); ``q``
    may also be a :class:`quatkit.scipy.Rotation`.

    Examples
    --------
    >>> to_scipy([0.0, 0, 0, 1]).as_rotvec()
    array([0., 0., 0.])
    """
    from scipy.spatial.transform._rotation import Rotation

    if isinstance(q, _compat_rotation()):
        return q.to_scipy()
    qa = as_quat(q, "q")
    if qa.size:
        _check_rotations(qa)
    return Rotation.from_quat(qa)


def _check_rotations(qa: np.ndarray) -> None:
    n2 = np.einsum("...i,...i->...", qa, qa)
    if not (np.isfinite(n2).all() and (n2 > 0).all()):
        raise_bad_quat(qa, "q")


def _warmup(dtype: np.dtype, n: int) -> None:
    """Call every kernel-backed function here once (see :func:`quatkit.algebra._warmup`)."""
    q = np.random.default_rng(0).standard_normal((n, 4)).astype(dtype)
    v = np.ones((n, 3), dtype)
    rotate(q, v)
    rotate(q[0], v)
    rotate(q[:1], v)  # a batch of one quaternion broadcast: the 2-D paired kernel
    from_matrix(to_matrix(q))
    from_rotvec(to_rotvec(q))
    axis, ang = to_axis_angle(q)
    from_axis_angle(axis, ang)
    from_axis_angle(axis[:1], ang)  # a broadcast axis: the 2-D kernel, threaded at size
    from_two_vectors(v, v[::-1].copy())


def _compat_rotation() -> tuple:
    """``(quatkit.scipy.Rotation,)`` once that module is loaded, else ``()``: an object
    cannot be one before, and ``from_scipy`` need not import it."""
    mod = sys.modules.get("quatkit.scipy._rotation")
    return (mod.Rotation,) if mod is not None else ()


# ---------------------------------------------------------------- modified Rodrigues parameters
# Modified Rodrigues parameters (MRP): ``p = v / (1 + w)`` for the quaternion sign with
# ``w ≥ 0``, so ``|p| ≤ 1`` (the shadow set is never returned); as scipy's
# ``from_mrp`` / ``as_mrp``.
def from_mrp(mrp) -> np.ndarray:
    """Unit quaternions ``(..., 4)`` from modified Rodrigues parameters ``(..., 3)``:
    ``q = (2 p, 1 − |p|²) / (1 + |p|²)``.

    Parameters
    ----------
    mrp : array_like, shape (..., 3)
        Finite (NaN and inf are refused); float32 stays float32.

    Examples
    --------
    >>> np.round(from_mrp([0.0, 0, 1]), 12)   # |p| = 1: 180°
    array([0., 0., 1., 0.])
    """
    p = as_last(mrp, 3, "mrp")
    out = empty(p.shape[:-1] + (4,), p.dtype)
    n = out.size // 4
    if n and run(_k.from_mrp, n, p.reshape(-1, 3), out.reshape(-1, 4)):
        raise_nonfinite(p, "mrp")
    return out


def to_mrp(q) -> np.ndarray:
    """Modified Rodrigues parameters ``(..., 3)`` of ``q/‖q‖``, norm ≤ 1.

    Examples
    --------
    >>> np.round(to_mrp([0.0, 0, np.sin(np.pi / 4), np.cos(np.pi / 4)]), 12)
    array([0.        , 0.        , 0.41421356])
    """
    qa = as_quat(q, "q")
    out = empty(qa.shape[:-1] + (3,), qa.dtype)
    n = out.size // 3
    if n and run(_k.to_mrp, n, qa.reshape(-1, 4), out.reshape(-1, 3)):
        raise_bad_quat(qa, "q")
    return out

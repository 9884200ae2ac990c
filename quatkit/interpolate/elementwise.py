"""Element-wise interpolation (slerp, nlerp, squad) and key-sequence helpers
(squad control points, sign unflipping)."""

from __future__ import annotations

import math

import numpy as np

from .._dispatch import flat_rows, rows, run
from .._kernels.interpolate import elementwise as _k
from .._pool import MIN_BYTES, empty
from .._validate import (
    F32,
    F64,
    as_float,
    as_quat,
    batch_shape,
    check_increasing,
    common_dtype,
    finish_out,
    number_dtype,
    prepare_out,
    raise_bad_quat,
    raise_beyond,
    raise_first_bad,
    raise_nonfinite,
    shape_text,
)

__all__ = ["slerp", "nlerp", "squad", "squad_controls", "unflip"]


# The serial/parallel threshold is measured on the cheapest kernels (a few ns per
# element). Interpolation costs about 10 (slerp) to 100 (squad, control points) times as
# much per element, so its kernels go parallel on batches that much smaller.
COST_SLERP = 8
COST_HEAVY = 32
# below this many elements no result of the cheap path (a float64 quaternion, 32 bytes,
# each) reaches the pool's size: np.empty straight away, without the pool's call
_POOL_ROWS = MIN_BYTES // 32


def spread(a: np.ndarray, bshape: tuple, dt: np.dtype, core: int) -> np.ndarray:
    """``a`` broadcast to the batch shape ``bshape`` as an ``(n,) + core shape`` view: zero
    strides where broadcast, a copy only when the broadcast cannot be flattened."""
    if a.dtype != dt:
        a = a.astype(dt)
    cs = a.shape[a.ndim - core :]
    if a.shape[: a.ndim - core] != bshape:
        a = np.broadcast_to(a, bshape + cs)
    return a.reshape((-1,) + cs)


def _lerp(kernel, q0, q1, t, out, need: str) -> np.ndarray:
    o = _lerp_fast(kernel, q0, q1, t) if out is None else None
    if o is not None:
        return o
    a = as_quat(q0, "q0")
    b = as_quat(q1, "q1")
    tt = as_float(t, "t")
    dt = common_dtype(a, b)  # the quaternions set the precision, t follows
    bshape = batch_shape((a, 1, "q0"), (b, 1, "q1"), (tt, 0, "t"))
    o, fo = prepare_out(out, bshape, (4,), dt, (a, b))
    n = math.prod(bshape)
    if n == 0:
        return o
    # in place (out is q0 or q1): the flat kernels' second pass, the exact path for
    # the elements the first one flagged, reads the inputs after the first pass wrote
    # the result, so the result goes to a temporary first
    inplace = fo is not None and (np.may_share_memory(fo, a) or np.may_share_memory(fo, b))
    target = fo if fo is not None and not inplace else empty((n, 4), dt)
    a2 = spread(a, bshape, dt, 1)
    b2 = spread(b, bshape, dt, 1)
    t2 = spread(tt, bshape, dt, 0)
    if a2.flags.c_contiguous and b2.flags.c_contiguous and not t2.flags.c_contiguous:
        t2 = np.ascontiguousarray(t2)  # a broadcast t: full batches still take the flat form
    flags = empty((n,), np.int8)
    code = rows(kernel, n, (a2, b2, t2), target, flags, cost=COST_SLERP)
    bad = _redo(kernel, code, a2, b2, t2, target, flags)
    if bad:
        raise_first_bad(((a, "q0", 4), (b, "q1", 4), (tt, "t", 0)), need)
        raise_beyond(tt, dt, "t")
    if inplace:
        fo[...] = target
    return finish_out(o, fo, target)


def _redo(kernel, code: int, a, b, t, out, flags) -> int:
    """The bad count from ``code``, what ``kernel`` returned, after running the exact
    path for the elements its flat twin flagged (``code >= REDO``: the flat twin ran,
    so every array is a full C-contiguous batch)."""
    if code < _k.REDO:
        return code
    redo = _k.slerp_redo if kernel is _k.slerp_strided else _k.nlerp_redo
    n = t.shape[0]
    run(redo, n, a.reshape(-1), b.reshape(-1), t, out.reshape(-1), flags, cost=COST_SLERP,
        parts=n // _k.CHUNK)  # fmt: skip
    return code % _k.REDO


_F32_MAX = float(np.finfo(np.float32).max)


def _batch_t(t, n: int, dt, batch: bool):
    """``t`` of a cheap path as a C-contiguous ``(n,)`` array of ``dt``: for a ``batch``
    of ``n`` the array itself when it is one already, else one number
    (:func:`~quatkit._validate.number_dtype`) repeated, in ``dt`` as the general path
    rounds it; None for anything else (an array ``t`` with one quaternion each broadcasts
    the result to its shape: the general path's; a number beyond float32's range with
    float32 quaternions: the general path refuses it, warning once about the cast)."""
    if batch and type(t) is np.ndarray and t.dtype is dt and t.shape == (n,) and (
        t.flags.c_contiguous
    ):
        return t
    if number_dtype(t) is None:  # (other precisions reach dt through float64 there)
        return None
    if dt is F32 and not abs(float(t)) <= _F32_MAX:
        return None
    return np.full(n, t, dt)


def _quat_batch(qs: tuple, t):
    """``(n, shape, dtype, t)`` for a cheap path's inputs: quaternion ndarrays ``qs`` of
    one float dtype and one shape, ``(n, 4)`` or one quaternion ``(4,)`` (n = 1), all
    C-contiguous, and ``t`` as :func:`_batch_t` takes it (as an ``(n,)`` array); None for
    anything else."""
    q = qs[0]
    if type(q) is not np.ndarray:
        return None
    dt = q.dtype
    if dt is not F64 and dt is not F32:
        return None
    s = q.shape
    for x in qs:
        if type(x) is not np.ndarray or x.dtype is not dt or x.shape != s:
            return None
        if not x.flags.c_contiguous:
            return None
    if len(s) == 2 and s[1] == 4:
        n = s[0]
    elif s == (4,):  # one quaternion each: the result (4,)
        n = 1
    else:
        return None
    tt = _batch_t(t, n, dt, len(s) == 2)
    return None if tt is None else (n, s, dt, tt)


def _lerp_fast(kernel, q0, q1, t):
    """The common calls without broadcasting: two C-contiguous ``(n, 4)`` ndarrays of one
    float dtype, or two single quaternions ``(4,)``, with ``t`` an ``(n,)`` array of that
    dtype or one number (:func:`_batch_t`); None for anything else, and for input the
    kernels refuse (the general path then names it). The general path spends most of a
    small call in NumPy's broadcasting helpers (three ``broadcast_to``): a frame loop's
    ``slerp(a, b, 0.3)`` of two quaternions took 12.7 us that way and takes 4.2 us here,
    10**3 pairs at one ``t`` 32.5 against 17.5 us (AMD EPYC Zen 3, float64)."""
    b = _quat_batch((q0, q1), t)
    if b is None:
        return None
    n, s, dt, tt = b
    small = n < _POOL_ROWS
    o = (np.empty if small else empty)(s, dt)
    if n == 0:
        return o
    flags = (np.empty if small else empty)((n,), np.int8)
    # rows, written out: every input is a full C-contiguous batch (each Python step is
    # ~0.05 us of an 8 us call at 10**3 elements); the twins have no streamed form
    code = flat_rows(kernel.flat, n, COST_SLERP, (q0.ravel(), q1.ravel(), tt), o.ravel(), (flags,))
    if code and _redo(kernel, code, q0, q1, tt, o, flags):
        return None  # bad input: the general path names it
    return o


def slerp(q0, q1, t, out: np.ndarray | None = None) -> np.ndarray:
    """Spherical linear interpolation ``q0 (q0⁻¹ q1)ᵗ`` between rotations.

    The shortest way: ``q1`` is negated when ``q0·q1 < 0`` (the same rotation), so the
    result turns by at most 180°. Computed as ``sin((1-t)θ)/sin θ · q0 + sin(tθ)/sin θ · q1``
    with the angle θ taken from chord lengths, which keeps full accuracy down to identical
    inputs (no switch to lerp, no NaN). ``t = 0`` and ``t = 1`` give ``q0`` and ``±q1``
    exactly (bit for bit); ``t`` outside [0, 1] extrapolates along the same great circle
    (the rotation keeps turning at the same rate about the same axis). Inputs that are not
    unit to rounding are normalised first; the result is unit to rounding.

    Parameters
    ----------
    q0, q1 : array_like, shape (..., 4)
        Rotations (x, y, z, w) at ``t = 0`` and ``t = 1``.
    t : array_like, shape (...)
        Interpolation parameter; broadcasts against the batch shapes of ``q0`` and ``q1``
        (a scalar, one value per pair, or many values for one pair).
    out : ndarray, optional
        Result buffer of the broadcast shape ``(..., 4)``; may be ``q0`` or ``q1``.

    Returns
    -------
    ndarray, shape (..., 4)
        In the precision of ``q0`` and ``q1`` (float32 stays float32 whatever ``t`` is).

    Examples
    --------
    >>> qz90 = [0.0, 0.0, np.sqrt(0.5), np.sqrt(0.5)]
    >>> np.round(slerp([0.0, 0, 0, 1], qz90, 0.5), 6)         # 45° about z
    array([0.      , 0.      , 0.382683, 0.92388 ])
    >>> slerp([0.0, 0, 0, 1], qz90, np.linspace(0, 1, 5)).shape
    (5, 4)
    """
    return _lerp(_k.slerp_strided, q0, q1, t, out, "slerp")


def nlerp(q0, q1, t, out: np.ndarray | None = None) -> np.ndarray:
    """Normalised linear interpolation ``((1-t) q0 + t q1) / ‖·‖``, shortest way.

    Cheaper than :func:`slerp` and on the same great circle, but not at constant speed.
    Same shortest-path rule, normalisation of inputs and exact end points as :func:`slerp`.

    Parameters
    ----------
    q0, q1 : array_like, shape (..., 4)
        Rotations (x, y, z, w) at ``t = 0`` and ``t = 1``.
    t : array_like, shape (...)
        Broadcasts against the batch shapes of ``q0`` and ``q1``.
    out : ndarray, optional
        Result buffer of the broadcast shape ``(..., 4)``; may be ``q0`` or ``q1``.

    Returns
    -------
    ndarray, shape (..., 4)

    Examples
    --------
    >>> qz90 = [0.0, 0.0, np.sqrt(0.5), np.sqrt(0.5)]
    >>> np.round(nlerp([0.0, 0, 0, 1], qz90, 0.5), 6)          # the midpoint agrees
    array([0.      , 0.      , 0.382683, 0.92388 ])
    """
    return _lerp(_k.nlerp_strided, q0, q1, t, out, "nlerp")


def squad(q0, q1, s0, s1, t) -> np.ndarray:
    """Spherical quadrangle interpolation (Shoemake 1987), element-wise:
    ``slerp(slerp(q0, q1, t), slerp(s0, s1, t), 2t(1-t))``.

    ``q0``, ``q1`` are consecutive keys and ``s0``, ``s1`` their control points (see
    :func:`squad_controls`). All three slerps take the shortest way, so the curve does not
    depend on the signs of the inputs. ``t = 0`` gives ``q0`` and ``t = 1`` gives ``±q1``.

    Parameters
    ----------
    q0, q1, s0, s1 : array_like, shape (..., 4)
    t : array_like, shape (...)
        All five broadcast together.

    Returns
    -------
    ndarray, shape (..., 4)

    Examples
    --------
    >>> import quatkit as qk
    >>> keys = qk.from_axis_angle([0, 0, 1], [0.0, 0.5, 1.5, 2.0])
    >>> s = squad_controls(keys)
    >>> q = squad(keys[1], keys[2], s[1], s[2], 0.5)
    >>> round(float(qk.angle(q)), 6)                           # between 0.5 and 1.5 rad
    1.0
    """
    o = _squad_fast(q0, q1, s0, s1, t)
    if o is not None:
        return o
    names = ("q0", "q1", "s0", "s1")
    qs = [as_quat(x, nm) for x, nm in zip((q0, q1, s0, s1), names, strict=True)]
    tt = as_float(t, "t")
    dt = common_dtype(*qs)
    bshape = batch_shape(*((x, 1, nm) for x, nm in zip(qs, names, strict=True)), (tt, 0, "t"))
    o, fo = prepare_out(None, bshape, (4,), dt)
    n = math.prod(bshape)
    if n == 0:
        return o
    q2 = [spread(x, bshape, dt, 1) for x in qs]
    t2 = spread(tt, bshape, dt, 0)
    full = all(x.flags.c_contiguous for x in q2)
    if full and not t2.flags.c_contiguous:
        t2 = np.ascontiguousarray(t2)  # a broadcast t: full batches still take the flat form
    if _squad_rows(n, q2, t2, fo):
        raise_first_bad(
            [(x, nm, 4) for x, nm in zip(qs, names, strict=True)] + [(tt, "t", 0)], "squad"
        )
        raise_beyond(tt, dt, "t")
    return o


def _squad_rows(n: int, q2, t2, out) -> int:
    """The squad kernel over ``n`` rows of the ``(n, 4)`` inputs ``q2`` and ``(n,)``
    ``t2`` into ``out``, with the exact pass for the elements its flat form flagged; the
    count of bad elements."""
    flags = empty((n,), np.int8)
    code = rows(_k.squad_strided, n, (*q2, t2), out, flags, cost=COST_HEAVY)
    if code >= _k.REDO:  # the flat form ran and flagged elements for the scalar path
        run(_k.squad_redo, n, *(x.reshape(-1) for x in q2), t2, out.reshape(-1), flags,
            cost=COST_HEAVY, parts=n // _k.CHUNK)  # fmt: skip
        code %= _k.REDO
    return code


def _squad_fast(q0, q1, s0, s1, t):
    """:func:`squad` of four C-contiguous ndarrays of one float dtype and one shape,
    ``(n, 4)`` or ``(4,)``, with ``t`` as :func:`_batch_t` takes it; None for anything
    else, and for input the kernel refuses (the general path then names it). One squad
    of single quaternions took 20.0 us through the general path and takes 9.0 us here,
    10**3 of them 59.8 against 46.2 us (AMD EPYC Zen 3, float64)."""
    qs = (q0, q1, s0, s1)
    b = _quat_batch(qs, t)
    if b is None:
        return None
    n, s, dt, tt = b
    q2 = qs if len(s) == 2 else tuple(x.reshape(1, 4) for x in qs)
    o = empty(s, dt)
    if n and _squad_rows(n, q2, tt, o.reshape(n, 4)):
        return None
    return o


def key_axis(a: np.ndarray, axis, name: str) -> int:
    """``axis`` as a non-negative index of a batch axis of ``a`` (shape (..., core))."""
    nb = a.ndim - 1
    if nb < 1:
        raise ValueError(
            f"Expected `{name}` to hold a sequence along `axis` (shape (K, ..., 4)), "
            f"got {shape_text(a.shape)}."
        )
    if not isinstance(axis, (int, np.integer)) or isinstance(axis, bool):
        raise TypeError(f"Expected `axis` to be an int, got {type(axis).__name__}.")
    if not -nb <= axis < nb:
        raise ValueError(
            f"Expected `axis` to name one of the {nb} batch axes of `{name}` "
            f"{shape_text(a.shape)}, got {axis}."
        )
    return int(axis) % nb


def as_curves(a: np.ndarray, ax: int) -> np.ndarray:
    """``(..., K, ..., c)`` with the sequence on axis ``ax`` → ``(M, K, c)``."""
    m = np.moveaxis(a, ax, -2)
    return m.reshape((-1,) + m.shape[-2:])


def from_curves(r: np.ndarray, like_shape: tuple, ax: int) -> np.ndarray:
    """Inverse of :func:`as_curves` for a result ``(M, K', c')``: back to the layout of
    an input of shape ``like_shape``, C-contiguous."""
    moved = like_shape[:ax] + like_shape[ax + 1 : -1]
    r = r.reshape(moved + r.shape[-2:])
    return np.ascontiguousarray(np.moveaxis(r, -2, ax))


def curve_times(times, a: np.ndarray, ax: int, name: str = "times") -> np.ndarray:
    """Key times of the curves of ``a`` as ``(1, K)`` (shared) or ``(M, K)``, float64,
    checked finite and strictly increasing along the curves."""
    t = as_float(times, name).astype(F64, copy=False)
    k = a.shape[ax]
    if t.ndim == 1 and t.shape[0] == k:
        tc = t.reshape(1, k)
    else:
        try:
            tb = np.broadcast_to(t, a.shape[:-1])
        except ValueError:
            raise ValueError(
                f"Expected `{name}` to have shape ({k},) or to broadcast against the batch "
                f"shape {shape_text(a.shape[:-1])} of the keys, got {shape_text(t.shape)}."
            ) from None
        tc = as_curves(tb[..., None], ax)[..., 0]
    m, k = tc.shape
    check_increasing(
        tc.reshape(-1),
        name,
        np.arange(m + 1) * k,
        (lambda c: f" (curve {c})") if m > 1 else (lambda c: ""),
    )
    return tc


def squad_controls(keys, times=None, axis: int = 0) -> np.ndarray:
    """Control points ``sᵢ`` for :func:`squad` through a sequence of keys.

    Uniform key spacing (``times=None``) uses the article's (Shoemake's) formula
    ``sᵢ = qᵢ exp(−(log(qᵢ⁻¹qᵢ₊₁) + log(qᵢ⁻¹qᵢ₋₁)) / 4)``, which makes the curve C¹.

    Non-uniform key times: with ``Δ₋ = tᵢ − tᵢ₋₁`` and ``Δ₊ = tᵢ₊₁ − tᵢ`` the weights
    become ``sᵢ = qᵢ exp(−(Δ₋ log(qᵢ⁻¹qᵢ₊₁) + Δ₊ log(qᵢ⁻¹qᵢ₋₁)) / (2(Δ₋ + Δ₊)))`` (equal
    to the above when ``Δ₋ = Δ₊``). They follow from the derivative of squad at the ends
    of a segment, ``log(qᵢ⁻¹qᵢ₊₁) + 2 log(qᵢ⁻¹sᵢ)`` per unit of ``t`` (Dam, Koch &
    Lillholm 1998, "Quaternions, Interpolation and Animation", on squad), by asking the
    angular velocity in rad/s to be the same on both sides of each key: it is then
    ``2 (log(qᵢ⁻¹qᵢ₊₁) − log(qᵢ⁻¹qᵢ₋₁)) / (tᵢ₊₁ − tᵢ₋₁)`` (body frame), and one control
    point per key still suffices.

    End points: ``s₀ = q₀`` and ``s_last = q_last``. This is the formula with a mirrored
    neighbour (``q₋₁ = q₀ q₁⁻¹ q₀``), and makes the curve leave the first key and reach
    the last one with the angular velocity of the plain slerp of the end segment.

    Signs: each neighbour is taken on the side of ``qᵢ``, so ``sᵢ`` has the sign of
    ``qᵢ`` and does not depend on the other keys' signs.

    Parameters
    ----------
    keys : array_like, shape (..., K, ..., 4)
        Key rotations, in order along ``axis``.
    times : array_like, optional
        Key times: shape ``(K,)`` shared by every sequence, or broadcastable to the batch
        shape of ``keys``. Strictly increasing.
    axis : int
        The batch axis of ``keys`` that runs along the sequence.

    Returns
    -------
    ndarray, the shape of ``keys``

    Examples
    --------
    >>> import quatkit as qk
    >>> keys = qk.from_axis_angle([0, 0, 1], [0.0, 1.0, 2.0])
    >>> s = squad_controls(keys)                # keys on one great circle: s = keys
    >>> bool(np.allclose(s, keys))
    True
    """
    k = as_quat(keys, "keys")
    ax = key_axis(k, axis, "keys")
    kc = as_curves(k, ax)
    if times is None:
        tc = np.empty((0, kc.shape[1]), F64)
    else:
        tc = curve_times(times, k, ax)
    out = empty(kc.shape, k.dtype)
    if out.size and run(
        _k.squad_controls, out.size // 4, kc, tc, out, cost=COST_HEAVY, parts=len(kc)
    ):
        raise_bad_quat(k, "keys", "squad")
    return from_curves(out, k.shape, ax)


def unflip(q, axis: int = 0) -> np.ndarray:
    """Negate quaternions so that consecutive ones along ``axis`` lie in the same
    hemisphere (``qᵢ·qᵢ₋₁ ≥ 0``): the same rotations, without sign jumps. The first one
    keeps its sign.

    Parameters
    ----------
    q : array_like, shape (..., K, ..., 4)
        Sequences of quaternions along ``axis``.
    axis : int
        The batch axis of ``q`` that runs along the sequences.

    Returns
    -------
    ndarray, the shape of ``q``

    Examples
    --------
    >>> q = np.array([[0.0, 0, 0, 1], [0, 0, -0.1, -0.99], [0, 0, 0.2, 0.98]])
    >>> unflip(q)[:, 3]
    array([1.  , 0.99, 0.98])
    """
    qa = as_quat(q, "q")
    ax = key_axis(qa, axis, "q")
    qc = as_curves(qa, ax)
    out = empty(qc.shape, qa.dtype)
    if out.size and run(_k.unflip, out.size // 4, qc, out, parts=len(qc)):
        raise_nonfinite(qa, "q")
    return from_curves(out, qa.shape, ax)

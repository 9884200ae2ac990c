"""Sampling many keyframe tracks at once, each with its own key times."""

from __future__ import annotations

import threading
from collections.abc import Sequence

import numpy as np

from .._dispatch import run
from .._kernels.interpolate import tracks as _k
from .._pool import MIN_BYTES, empty
from .._validate import (
    F64,
    as_float,
    as_quat,
    check_increasing,
    common_dtype,
    raise_nonfinite,
    readonly,
    shape_text,
)
from ..algebra import normalize
from .elementwise import COST_HEAVY

__all__ = ["sample_tracks"]

METHODS = {"slerp": _k.SLERP, "nlerp": _k.NLERP, "squad": _k.SQUAD, "step": _k.STEP}
_FRAMES = (None, "world", "body")


def _method_codes(method, n: int) -> np.ndarray:
    names = ", ".join(repr(m) for m in METHODS)
    if isinstance(method, str):
        if method not in METHODS:
            raise ValueError(f"Expected `method` to be one of {names}, got {method!r}.")
        return np.full(n, METHODS[method], np.int64)
    if not isinstance(method, Sequence):
        raise TypeError(
            f"Expected `method` to be a string or a sequence of strings, got "
            f"{type(method).__name__}."
        )
    if len(method) != n:
        raise ValueError(
            f"Expected `method` to name one method per track ({n}), got {len(method)}."
        )
    codes = empty(n, np.int64)
    for i, m in enumerate(method):
        if not isinstance(m, str) or m not in METHODS:
            raise ValueError(f"Expected `method[{i}]` to be one of {names}, got {m!r}.")
        codes[i] = METHODS[m]
    return codes


def _pack(keys, times, offsets, reuse: bool = False):
    """Keys ``(N, 4)``, times ``(N,)`` float64 and offsets ``(T+1,)`` int64; per-track
    arrays are packed into the thread's reused buffers when ``reuse`` (see
    :func:`_scratch`)."""
    if offsets is not None:
        k = as_quat(keys, "keys")
        if k.ndim != 2:
            raise ValueError(
                f"Expected packed `keys` to have shape (N, 4), got {shape_text(k.shape)}."
            )
        t = as_float(times, "times").astype(F64, copy=False)
        if t.shape != k.shape[:1]:
            raise ValueError(
                f"Expected packed `times` to have shape ({k.shape[0]},) like `keys`, got "
                f"{shape_text(t.shape)}."
            )
        off = np.asarray(offsets)
        if off.dtype.kind not in "iu" or off.ndim != 1 or off.shape[0] < 1:
            raise ValueError(
                f"Expected `offsets` to be a 1-D integer array (T+1,), got dtype {off.dtype} "
                f"and shape {shape_text(off.shape)}."
            )
        off = off.astype(np.int64)
        if off[0] != 0 or off[-1] != k.shape[0] or (np.diff(off) < 0).any():
            raise ValueError(
                f"Expected `offsets` to rise from 0 to len(keys) = {k.shape[0]}, got "
                f"{off[0]} ... {off[-1]}"
                + (" (decreasing)" if (np.diff(off) < 0).any() else "")
                + "."
            )
        return k, t, off
    if isinstance(keys, np.ndarray) and keys.ndim == 3:
        k = as_quat(keys, "keys")
        nt, nk = k.shape[:2]
        t = as_float(times, "times").astype(F64, copy=False)
        if t.shape not in ((nk,), (nt, nk)):
            raise ValueError(
                f"Expected `times` to have shape ({nk},) or ({nt}, {nk}) for keys "
                f"{shape_text(k.shape)}, got {shape_text(t.shape)}."
            )
        t = np.broadcast_to(t, (nt, nk)).reshape(-1)
        return k.reshape(-1, 4), t, np.arange(nt + 1, dtype=np.int64) * nk
    if not isinstance(keys, Sequence) or not isinstance(times, Sequence):
        raise TypeError(
            "Expected `keys` and `times` to be sequences of per-track arrays (or packed "
            "arrays with `offsets`), got "
            f"{type(keys).__name__} and {type(times).__name__}."
        )
    if len(keys) != len(times):
        raise ValueError(
            f"Expected as many key-time arrays as key arrays, got {len(times)} and {len(keys)}."
        )
    ks = [as_quat(q, f"keys[{i}]") for i, q in enumerate(keys)]
    ts = [as_float(t, f"times[{i}]") for i, t in enumerate(times)]
    for i, (q, t) in enumerate(zip(ks, ts, strict=True)):
        if q.ndim != 2:
            raise ValueError(
                f"Expected `keys[{i}]` to have shape (K, 4), got {shape_text(q.shape)}."
            )
        if t.shape != q.shape[:1]:
            raise ValueError(
                f"Expected `times[{i}]` to have shape ({q.shape[0]},) like `keys[{i}]`, got "
                f"{shape_text(t.shape)}."
            )
    dt = common_dtype(*ks) if ks else F64
    off = np.zeros(len(ks) + 1, np.int64)
    np.cumsum([q.shape[0] for q in ks], out=off[1:])
    n = int(off[-1])
    k = _scratch("keys", (n, 4), dt) if reuse else empty((n, 4), dt)
    t = _scratch("times", (n,), F64) if reuse else empty((n,), F64)
    if ks:
        np.concatenate(ks, out=k, casting="same_kind")
        np.concatenate(ts, out=t, casting="same_kind")
    return k, t, off


# The packed copies of per-track keys and times live only during the call: each thread
# keeps its largest ones below the pool's threshold (at most 4 MiB each, for the life of
# the thread) for the next call, and larger ones come from the pool of reused buffers
# (quatkit._pool). Fresh memory for them on every call cost more than the sampling: 16
# tracks of 1000 keys at 1024 times, given as lists, 712 µs a call against 203 µs for
# the same keys packed by the caller, 247-298 µs with reused buffers; 64 such tracks
# 2876 -> 1061 against 716 µs (AMD EPYC Zen 5 VM: the first write to memory the
# allocator has just handed back to the system faults on every page).
_SCRATCH = threading.local()


def _scratch(name: str, shape: tuple, dtype) -> np.ndarray:
    """An uninitialised array for this call only (see above)."""
    dtype = np.dtype(dtype)
    nbytes = int(np.prod(shape)) * dtype.itemsize
    if nbytes >= MIN_BYTES:
        return empty(shape, dtype)
    buf = getattr(_SCRATCH, name, None)
    if buf is None or buf.nbytes < nbytes:
        buf = np.empty(max(1 << 16, 1 << (nbytes - 1).bit_length()), np.uint8)
        setattr(_SCRATCH, name, buf)
    return buf[:nbytes].view(dtype).reshape(shape)


def _track_of(off: np.ndarray, i) -> np.ndarray:
    return np.searchsorted(off, i, side="right") - 1


def _check_times(t: np.ndarray, off: np.ndarray) -> None:
    counts = np.diff(off)
    if (counts == 0).any():
        raise ValueError(f"Track {int(np.argmax(counts == 0))} has no keys; every track needs one.")
    check_increasing(t, "times", off)
    # consecutive key times whose difference overflows (|t| beyond half the float64
    # range) leave no fraction to interpolate with: refused here, before any sampler
    # divides by an infinite span. Each track increases, so its ends bound it: O(T).
    ends = np.abs(np.concatenate((t[off[:-1]], t[off[1:] - 1])))
    if ends.max() >= 8.98846567431158e307:  # 2**1023: below it, no difference overflows
        _raise_span(t, off, strict=False)


def _sample_times(at, nt: int) -> np.ndarray:
    a = as_float(at, "at").astype(F64, copy=False)
    if a.ndim == 1:
        return a.reshape(1, -1)
    if a.ndim == 2 and a.shape[0] == nt:
        return a
    raise ValueError(
        f"Expected `at` to have shape (S,) or ({nt}, S) (one row per track), got "
        f"{shape_text(a.shape)}."
    )


# Samples per key up to which slerp/nlerp tracks are sampled straight from the keys
# (each sample costs an element-wise slerp, but no key is prepared); with more samples
# per key the two passes win, whose per-sample work reuses each segment's angle. One
# track, 1e6 sorted samples, Intel Xeon (benchmarks/bench_convert.py): direct ÷ two-pass
# 0.21 at 1 sample per key, 0.62 at 2, 0.90 at 4, 0.98 at 8, 1.16 at 16, 1.40 at 100.
# Both forms do the same arithmetic per element on any CPU, so the crossover moves little.
DIRECT_SPAN = 8
# The same for calls with squad tracks, whose direct form makes the control points in
# one vectorised pass and then costs three slerps a sample, against the two-pass form's
# one slerp and two reused angles. One track, 1e6 sorted samples, two-pass / direct ms:
# AMD EPYC (Zen 4) 90 / 43 at 4 samples per key, 61 / 46 at 10, 41 / 39 at 20, 30 / 37 at
# 40, 22 / 40 at 100 (crossover near 20); AMD EPYC (Zen 3, alternating in one process)
# 67.8 / 46.8 at 4, 54.9 / 40.7 at 6, 36.3 / 39.6 at 8, 41.8 / 40.3 at 10, 27.7 / 35.9
# at 12, 24.8 / 36.0 at 16 (crossover near 9). 12 keeps the loss of either CPU within
# about 1.3 (the Zen 3 at 12, the Zen 4 just above 12); 16 cost the Zen 3 1.46.
SQUAD_SPAN = 12


def sample_tracks(
    keys,
    times,
    at,
    method="slerp",
    extrapolate: str = "clamp",
    offsets=None,
    velocity: str | None = None,
) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Sample T keyframe tracks, each with its own key times, in one batched call.

    Parameters
    ----------
    keys : sequence of T array_like, shape (K_i, 4); or ndarray, shape (N, 4) or (T, K, 4)
        Key rotations per track (lengths may differ). Packed ``(N, 4)`` with ``offsets``
        (CSR style: track ``i`` is ``keys[offsets[i]:offsets[i+1]]``), or ``(T, K, 4)``
        when every track has K keys.
    times : sequence of T array_like, shape (K_i,); or ndarray, shape (N,), (K,) or (T, K)
        Key times in the same layout as ``keys``; strictly increasing within each track.
    at : array_like, shape (S,) or (T, S)
        Sample times, shared by all tracks or one row per track (any order).
    method : {'slerp', 'squad', 'nlerp', 'step'} or sequence of T of them
        Interpolation between keys, for all tracks or per track. ``'step'`` holds each key
        until the next. ``'squad'`` uses the control points of :func:`squad_controls`
        with the track's key times (made with polynomial arc tangent, sine and cosine,
        they agree with it to 1 ulp).
    extrapolate : {'clamp', 'error'}
        Sample times outside a track's keys hold the first/last key (as glTF does), or
        are refused.
    offsets : array_like of int, shape (T+1,), optional
        Track boundaries of packed ``keys`` and ``times``.
    velocity : {None, 'world', 'body'}
        Also return the curve's angular velocity (rad/s) at the samples, in the world or
        the body frame, computed analytically for every method. At a key time it is the
        velocity of the segment that starts there; where a key is held (before the first
        key, from the last key on, 'step') it is zero.

    Returns
    -------
    q : ndarray, shape (T, S, 4)
        In the precision of the keys.
    omega : ndarray, shape (T, S, 3)
        Only when ``velocity`` is given.

    Notes
    -----
    A sample time equal to a key time returns that key exactly (bit for bit when the key
    is unit to rounding; other keys are normalised). Every finite nonzero key is a
    rotation, also one whose squared norm under- or overflows in its precision (a norm
    of 1e-170 or 1e200 in float64, 1e-25 or 1e20 in float32): such keys are normalised
    by :func:`quatkit.normalize` first; keys that are zero or have a component that is
    not finite are refused, counted, with the first one's track and index. Signs need
    no care: each segment runs from its first key to the second key or its negative,
    whichever is nearer, so a track with some keys negated gives the same rotations.
    Tracks with one key are constant; tracks without keys, NaN key times and times that
    do not increase are refused with the track and key index.

    Examples
    --------
    >>> import quatkit as qk
    >>> k1 = qk.from_axis_angle([0, 0, 1], [0.0, np.pi / 2])        # 2 keys
    >>> k2 = qk.from_axis_angle([1, 0, 0], [0.0, 1.0, 2.0])         # 3 keys
    >>> q = sample_tracks([k1, k2], [[0.0, 1.0], [0.0, 0.5, 2.0]], [0.0, 0.5, 1.0])
    >>> q.shape
    (2, 3, 4)
    >>> np.round(qk.angle(q[0]), 6)
    array([0.      , 0.785398, 1.570796])
    """
    if extrapolate not in ("clamp", "error"):
        raise ValueError(f"Expected `extrapolate` to be 'clamp' or 'error', got {extrapolate!r}.")
    if velocity not in _FRAMES:
        raise ValueError(f"Expected `velocity` to be None, 'world' or 'body', got {velocity!r}.")
    # the thread's packing buffers serve one call at a time: a call made while they are
    # in use (from the conversion of `at` or `method` of this one) packs into new memory
    held = getattr(_SCRATCH, "held", False)
    _SCRATCH.held = True
    try:
        return _sample(keys, times, at, method, extrapolate, offsets, velocity, not held)
    finally:
        _SCRATCH.held = held


def _sample(keys, times, at, method, extrapolate, offsets, velocity, reuse: bool):
    k, t, off = _pack(keys, times, offsets, reuse)
    nt = off.shape[0] - 1
    codes = _method_codes(method, nt)
    a = _sample_times(at, nt)
    ns = a.shape[1]
    dt = k.dtype
    q = empty((nt, ns, 4), dt)
    w = empty((nt, ns, 3) if velocity else (0, 0, 3), dt)
    if nt == 0:
        return (q, w) if velocity else q
    _check_times(t, off)
    n = k.shape[0]
    squad = bool((codes == _k.SQUAD).any())
    if not velocity and ns and n * (SQUAD_SPAN if squad else DIRECT_SPAN) >= nt * ns:
        # no velocity, few samples per key: straight from the keys (no passes over every
        # key first but, for squad, one that makes the control points; see
        # _k.direct_kernel)
        # threaded only with two work items or more: runs of samples (of one track or
        # several) or chunks of keys (the pass that checks every key)
        parts = max(-(-(nt * ns) // _k.DIRECT_CHUNK), -(-n // _k.KEY_CHECK_CHUNK))
        # read-only views whichever way the arrays came (as for prepare below): one
        # kernel specialisation serves them all
        t = readonly(t)
        kernel = _k.direct_kernel(
            bool((codes == _k.SLERP).any()), bool((codes == _k.NLERP).any()), squad
        )
        src, ctrl = _direct_keys(k, t, off, codes, squad)
        badk, bad, outside, redo = run(
            kernel, nt * ns, src, ctrl, t, off, codes, a, q, cost=COST_HEAVY, parts=parts
        )
        if badk or (redo and not bad):  # keys far from unit: normalise those keys
            # (keys of a squared norm that is subnormal or overflows, which the kernels
            # cannot make unit exactly; keys that are not rotations are refused here)
            src, ctrl = _direct_keys(_rotation_keys(k, off), t, off, codes, squad)
            badk, bad, outside, redo = run(
                kernel, nt * ns, src, ctrl, t, off, codes, a, q, cost=COST_HEAVY, parts=parts
            )
        if badk:  # (unit keys)
            raise _refused_after_normalising()
        if redo and not bad:  # unit keys, fractions in [0, 1]: an overflow
            _raise_span(t, off)
        if bad:
            raise_nonfinite(a, "at", core=0)
        if outside and extrapolate == "error":
            _raise_outside(a, t, off)
        return q
    kq = empty((n, 4), dt)
    ctrl = empty((n, 4), dt)
    seg = empty((n, 6), dt)  # every row a segment reads is written by prepare
    logs = empty((n, 3), F64)  # (and every log a control point reads)
    track = np.repeat(np.arange(nt, dtype=np.int64), np.diff(off))
    # keys and times as read-only views whichever way they came (a list, a 3-D array, a
    # memory map): one kernel specialisation serves them all
    k, t = readonly(k), readonly(t)
    parts = -(-n // _k.KEY_CHUNK)  # chunks of keys, each a work item of both passes
    for attempt in range(2):
        if not run(
            _k.prepare, n, k, t, off, track, codes, kq, ctrl, seg, logs, cost=COST_HEAVY,
            parts=parts,
        ):
            break
        if attempt:  # (unit keys)
            raise _refused_after_normalising()
        # keys that are not rotations are refused; finite keys whose squared norm is
        # subnormal or overflows are normalised first, and the keys prepared again
        k = readonly(_rotation_keys(k, off))
    if ns:
        bad, outside = run(
            _k.sample,
            nt * ns,
            kq,
            t,
            off,
            codes,
            ctrl,
            seg,
            a,
            q,
            w,
            velocity == "world",
            cost=COST_HEAVY,
            parts=nt * -(-ns // _k.SAMPLE_CHUNK),
        )
        if bad:
            raise_nonfinite(a, "at", core=0)
        if outside and extrapolate == "error":
            _raise_outside(a, t, off)
    return (q, w) if velocity else q


def _direct_keys(
    k: np.ndarray, t: np.ndarray, off: np.ndarray, codes, squad: bool, normalised: bool = False
):
    """The keys and control points the direct sampler reads, as read-only views (one
    kernel specialisation serves every input): the keys themselves and no control
    points, or for a call with squad tracks the unit keys and control points of
    ``_k.squad_keys``."""
    n = k.shape[0]
    if not squad:
        return readonly(k), readonly(empty((0, 4), k.dtype))
    kq = empty((n, 4), k.dtype)
    ctrl = empty((n, 4), k.dtype)
    track = np.repeat(np.arange(off.shape[0] - 1, dtype=np.int64), np.diff(off))
    kf = readonly(np.ascontiguousarray(k).reshape(-1))
    if run(_k.squad_keys, n, kf, t, off, track, codes, kq.reshape(-1), ctrl.reshape(-1),
           cost=COST_HEAVY, parts=-(-n // _k.KEY_CHUNK)):  # fmt: skip
        # zero, not finite, or a squared norm that is zero or overflows: refused, or
        # normalised first (then no key is bad)
        if normalised:
            raise _refused_after_normalising()
        return _direct_keys(_rotation_keys(k, off), t, off, codes, squad, True)
    return readonly(kq), readonly(ctrl)


def _refused_after_normalising() -> RuntimeError:
    """A kernel refused keys that were normalised for it: a bug, not bad input."""
    return RuntimeError("sample_tracks: normalised keys were refused")


def _near_unit_keys(k: np.ndarray) -> np.ndarray:
    """``k`` with every key whose squared norm is further than half of the sampler's
    limit (``_k.FAR_KEY``) from 1 normalised (a copy); the others keep their bits. Half,
    in float64: the sampler tests the squared norm in the keys' own precision."""
    k64 = k.astype(F64)
    with np.errstate(over="ignore"):  # (a squared norm of inf is far)
        far = np.abs(np.einsum("ij,ij->i", k64, k64) - 1.0) > 0.5 * _k.FAR_KEY
    out = np.array(k, copy=True, order="C")
    out[far] = normalize(out[far])
    return out


def _raise_span(t: np.ndarray, off: np.ndarray, strict: bool = True) -> None:
    """Two consecutive key times whose difference overflows, named: why a sampler found
    a fraction outside [0, 1] for unit keys (``strict``: there must be such a pair), or
    the check of the key times (returns when there is none)."""
    with np.errstate(over="ignore", invalid="ignore"):
        d = np.diff(t)
    inner = np.ones(d.shape, bool)
    inner[off[1:-1] - 1] = False  # from one track's last key to the next track's first
    bad = inner & ~np.isfinite(d)
    if not bad.any():
        if not strict:
            return
        raise RuntimeError("sample_tracks: unit keys left samples to the exact path")
    i = int(np.argmax(bad))
    tr = int(_track_of(off, i))
    raise ValueError(
        f"`times` of track {tr}: keys {i - off[tr]} and {i - off[tr] + 1} ({float(t[i])} and "
        f"{float(t[i + 1])}) are too far apart for float64 (their difference overflows)."
    )


def _rotation_keys(k: np.ndarray, off: np.ndarray) -> np.ndarray:
    """``k`` with its keys far from unit normalised (:func:`_near_unit_keys`), after
    refusing keys that are not rotations: zero, or with a component that is not finite.
    Every other key is one, however small or large its norm in its precision."""
    bad = ~(np.isfinite(k).all(axis=1) & (k != 0).any(axis=1))
    if bad.any():
        _raise_bad_keys(bad, off)
    return _near_unit_keys(k)


def _raise_bad_keys(bad: np.ndarray, off: np.ndarray) -> None:
    i = int(np.argmax(bad))
    tr = int(_track_of(off, i))
    raise ValueError(
        f"`keys` contains {int(bad.sum())} quaternion(s) that are zero or not finite (first "
        f"in track {tr}, key index {i - off[tr]}); interpolation needs rotations."
    )


def _raise_outside(a: np.ndarray, t: np.ndarray, off: np.ndarray) -> None:
    lo = t[off[:-1]][:, None]
    hi = t[off[1:] - 1][:, None]
    out = (a < lo) | (a > hi)
    tr, j = np.argwhere(out)[0]
    raise ValueError(
        f"Sample time at[{j}] = {float(a[tr if a.shape[0] > 1 else 0, j])!r} is outside the "
        f"keys of track {tr} ({float(lo[tr, 0])!r} to {float(hi[tr, 0])!r}) and "
        "extrapolate='error'."
    )

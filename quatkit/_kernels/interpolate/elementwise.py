"""Batch loops of element-wise interpolation and of key sequences (squad control points,
sign unflipping). Each returns the number of bad elements it met; the public layer raises.

``*_pairs`` loops take C-contiguous ``(n, 4)`` arrays and index them flat, so that LLVM
sees unit-stride interleaved access and vectorises the loop; ``*_strided`` loops take any
2-D views (broadcast inputs have zero strides) and run scalar.
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from .._jit import REDO, batch, flat_twin, scalar, serial
from .._layout import put4, put_quat, quat_row, row4
from .._mathfn import atan_poly
from .._scalar import finite4, qexp, qmul, valid_rotation
from ._slerp import (
    chord_tan,
    fast_scales,
    nlerp_call,
    nlerp_exact_call,
    nlerp_fast,
    slerp_call,
    slerp_exact_call,
    slerp_weights,
)

# Work is split into chunks: the prange loop hands out chunks to threads and each chunk
# is a plain serial loop. This keeps numba's parallel transform away from the tuple code
# of the inlined helpers, and gives LLVM an inner loop it can vectorise.
CHUNK = 2048


@scalar
def chunks(n):
    return (n + CHUNK - 1) // CHUNK


# Slerp and nlerp are separate kernels, not one kernel with a method argument: a call
# compiles only the method it uses.


# What the flat kernels return: the count of bad elements, plus REDO (_jit.REDO) for each chunk in
# which the fast path left elements to the exact one (inputs far from unit, t outside
# [0, 1]: rare), flagged in ``flags`` (one int8 per element). The caller then runs
# :func:`slerp_redo` / :func:`nlerp_redo` / :func:`squad_redo` with the same arguments:
# the exact path is compiled only by a process that meets such input (it is half of
# slerp's first-call compile time).


# Slerp's fast path in three passes over blocks of SLERP_BLOCK elements: (1) the scales
# that make both inputs unit and put b on a's side, the chords' tan(θ/4) and sin θ (two
# square roots and a division) and the flags; (2) θ from tan(θ/4); (3) the weights and
# the result, from the inputs again. The same arithmetic as one loop over slerp_fast,
# bit for bit. One loop is a single chain of dependent operations some 230 cycles long
# per vector of elements, and its ~290 instructions fill the out-of-order window, so the
# core waited on one element at a time; three short loops overlap their iterations.
# The kernel alone, one thread, 2048 elements, alternating with the one-loop form:
# float64 18.5 -> 13.5 ns an element, float32 9.4 -> 8.3 (AMD EPYC Zen 3).
SLERP_BLOCK = 256


@serial
def _slerp_flat(af, bf, t, of, flags):
    # Indices from 0 (not from a chunk start) let LLVM prove them non-negative, which it
    # needs to drop numba's wraparound of negative indices and vectorise: each block's
    # arrays are views. Flags go to an int8 array: an int64 counter in the loop would
    # halve the float32 vector length.
    n = t.shape[0]
    k = min(n, SLERP_BLOCK)
    zs = np.empty(k, of.dtype)  # tan(θ/4), then θ
    ss = np.empty(k, of.dtype)  # sin θ
    sas = np.empty(k, of.dtype)  # the scale of a
    sbs = np.empty(k, of.dtype)  # the signed scale of b
    for lo in range(0, n, SLERP_BLOCK):
        m = min(SLERP_BLOCK, n - lo)
        a = af[4 * lo : 4 * (lo + m)]
        b = bf[4 * lo : 4 * (lo + m)]
        tv = t[lo : lo + m]
        o = of[4 * lo : 4 * (lo + m)]
        fl = flags[lo : lo + m]
        for i in range(m):
            p = (a[4 * i], a[4 * i + 1], a[4 * i + 2], a[4 * i + 3])
            q = (b[4 * i], b[4 * i + 1], b[4 * i + 2], b[4 * i + 3])
            sa, sb, ok, near = fast_scales(p, q)
            T = type(sa)
            z, st = chord_tan(
                (T(p[0]) * sa, T(p[1]) * sa, T(p[2]) * sa, T(p[3]) * sa),
                (T(q[0]) * sb, T(q[1]) * sb, T(q[2]) * sb, T(q[3]) * sb),
            )
            zs[i] = z
            ss[i] = st
            sas[i] = sa
            sbs[i] = sb
            tt = T(tv[i])
            inside = (tt >= T(0.0)) & (tt <= T(1.0))  # NaN is outside
            fl[i] = (0 if ok & (tt - tt == T(0.0)) else 1) + (0 if near & inside else 2)
        for i in range(m):
            T = type(zs[i])
            zs[i] = T(4.0) * atan_poly(zs[i])
        for i in range(m):
            sa = sas[i]
            sb = sbs[i]
            T = type(sa)
            w0, w1 = slerp_weights(zs[i], ss[i], T(tv[i]))
            o[4 * i] = w0 * (T(a[4 * i]) * sa) + w1 * (T(b[4 * i]) * sb)
            o[4 * i + 1] = w0 * (T(a[4 * i + 1]) * sa) + w1 * (T(b[4 * i + 1]) * sb)
            o[4 * i + 2] = w0 * (T(a[4 * i + 2]) * sa) + w1 * (T(b[4 * i + 2]) * sb)
            o[4 * i + 3] = w0 * (T(a[4 * i + 3]) * sa) + w1 * (T(b[4 * i + 3]) * sb)
    return _tally(flags)


@serial
def _nlerp_flat(af, bf, t, of, flags):
    for i in range(t.shape[0]):
        j = 4 * i
        p = (af[j], af[j + 1], af[j + 2], af[j + 3])
        q = (bf[j], bf[j + 1], bf[j + 2], bf[j + 3])
        r, ok, fast = nlerp_fast(p, q, t[i])
        of[j] = r[0]
        of[j + 1] = r[1]
        of[j + 2] = r[2]
        of[j + 3] = r[3]
        flags[i] = (0 if ok else 1) + (0 if fast else 2)
    return _tally(flags)


@serial
def _tally(flags):
    """Elements flagged bad, plus :data:`REDO` if any is flagged for the exact path."""
    bad = 0
    redo = 0
    for i in range(flags.shape[0]):
        bad += flags[i] & 1
        redo |= flags[i] & 2
    return bad + (REDO if redo else 0)


# The exact path for the flagged elements. A separate loop from the fast one: LLVM
# if-converts a loop with the exact path inlined, computing it for every element (nlerp
# 1.7x slower at 10**5 when it always ran).


@serial
def _slerp_redo_flat(af, bf, t, of, flags):
    for i in range(t.shape[0]):
        if flags[i] & 2:
            r = slerp_exact_call(quat_row(af, i), quat_row(bf, i), t[i])[0]
            put_quat(of, i, r[0], r[1], r[2], r[3])
    return 0


@serial
def _nlerp_redo_flat(af, bf, t, of, flags):
    for i in range(t.shape[0]):
        if flags[i] & 2:
            r = nlerp_exact_call(quat_row(af, i), quat_row(bf, i), t[i])[0]
            put_quat(of, i, r[0], r[1], r[2], r[3])
    return 0


@batch(whole=_slerp_redo_flat)
def slerp_redo(af, bf, t, of, flags):
    """After :func:`slerp_pairs` returned :data:`REDO`: the exact path for the elements
    it flagged (same arguments)."""
    n = t.shape[0]
    for c in prange(chunks(n)):
        lo = c * CHUNK
        hi = min(n, lo + CHUNK)
        _slerp_redo_flat(
            af[4 * lo : 4 * hi], bf[4 * lo : 4 * hi], t[lo:hi], of[4 * lo : 4 * hi], flags[lo:hi]
        )
    return 0


@batch(whole=_nlerp_redo_flat)
def nlerp_redo(af, bf, t, of, flags):
    """:func:`slerp_redo` for nlerp."""
    n = t.shape[0]
    for c in prange(chunks(n)):
        lo = c * CHUNK
        hi = min(n, lo + CHUNK)
        _nlerp_redo_flat(
            af[4 * lo : 4 * hi], bf[4 * lo : 4 * hi], t[lo:hi], of[4 * lo : 4 * hi], flags[lo:hi]
        )
    return 0


@batch(whole=_slerp_flat)
def slerp_pairs(af, bf, t, of, flags):
    """``out[i] = slerp(a[i], b[i], t[i])`` of full batches given flat (the ``(4 n,)``
    views of C-contiguous arrays, ``t`` contiguous). Returns the bad count plus a
    multiple of :data:`REDO` when :func:`slerp_redo` must follow (``flags``: one int8
    per element, written)."""
    n = t.shape[0]
    bad = 0
    for c in prange(chunks(n)):
        lo = c * CHUNK
        hi = min(n, lo + CHUNK)
        bad += _slerp_flat(
            af[4 * lo : 4 * hi], bf[4 * lo : 4 * hi], t[lo:hi], of[4 * lo : 4 * hi], flags[lo:hi]
        )
    return bad


@batch(whole=_nlerp_flat)
def nlerp_pairs(af, bf, t, of, flags):
    """:func:`slerp_pairs` for nlerp."""
    n = t.shape[0]
    bad = 0
    for c in prange(chunks(n)):
        lo = c * CHUNK
        hi = min(n, lo + CHUNK)
        bad += _nlerp_flat(
            af[4 * lo : 4 * hi], bf[4 * lo : 4 * hi], t[lo:hi], of[4 * lo : 4 * hi], flags[lo:hi]
        )
    return bad


@batch
def slerp_strided(a, b, t, out, flags):
    """``out[i] = slerp(a[i], b[i], t[i])`` for any 2-D views (zero strides where
    broadcast). Full batches go through :func:`slerp_pairs`, whose loop vectorises
    (``pytest benchmarks/bench_interpolate.py``); ``flags`` is its scratch, unused
    here."""
    bad = 0
    for i in prange(out.shape[0]):
        r, ok = slerp_call(row4(a, i), row4(b, i), t[i])
        put4(out, i, r)
        bad += 0 if ok else 1
    return bad


@batch
def nlerp_strided(a, b, t, out, flags):
    """:func:`slerp_strided` for nlerp (full batches: :func:`nlerp_pairs`)."""
    bad = 0
    for i in prange(out.shape[0]):
        r, ok = nlerp_call(row4(a, i), row4(b, i), t[i])
        put4(out, i, r)
        bad += 0 if ok else 1
    return bad


# a batch of one CHUNK is one unit of the threaded loop: serial, whatever its cost
flat_twin(slerp_strided, slerp_pairs, min_rows=0, streams=False, chunk=CHUNK)
flat_twin(nlerp_strided, nlerp_pairs, min_rows=0, streams=False, chunk=CHUNK)


@batch
def squad_strided(q0, q1, s0, s1, t, out, flags):
    """The article's ``slerp(slerp(q0, q1, t), slerp(s0, s1, t), 2t(1-t))`` for any 2-D
    views (zero strides where broadcast). Full batches go through :func:`squad_pairs`,
    whose loop vectorises; ``flags`` is its scratch, unused here."""
    bad = 0
    for i in prange(out.shape[0]):
        ti = t[i]
        T = type(ti)
        p, ok0 = slerp_call(row4(q0, i), row4(q1, i), ti)
        r, ok1 = slerp_call(row4(s0, i), row4(s1, i), ti)
        s, _ = slerp_call(p, r, T(2.0) * ti * (T(1.0) - ti))
        put4(out, i, s)
        bad += 0 if (ok0 and ok1) else 1
    return bad


@serial
def _squad_flat(q0f, q1f, s0f, s1f, t, of, flags):
    """The three slerps of squad, each a pass of :func:`_slerp_flat` over the chunk (the
    same arithmetic as :func:`squad_strided` wherever all three take the fast path;
    one loop doing all three does not vectorise); an element where one of them does
    not is flagged for :func:`squad_redo`."""
    m = t.shape[0]
    pf = np.empty(4 * m, of.dtype)
    rf = np.empty(4 * m, of.dtype)  # (not ``of``: aliased rows keep a loop scalar)
    f0 = np.empty(m, np.int8)
    f1 = np.empty(m, np.int8)
    h = np.empty(m, t.dtype)
    T = t.dtype.type
    for i in range(m):
        h[i] = T(2.0) * t[i] * (T(1.0) - t[i])
    _slerp_flat(q0f, q1f, t, pf, f0)
    _slerp_flat(s0f, s1f, t, rf, f1)
    _slerp_flat(pf, rf, h, of, flags)
    for i in range(m):
        a = f0[i] | f1[i]
        flags[i] = (a & 1) | ((a | flags[i]) & 2)
    return _tally(flags)


@serial
def _squad_redo_flat(q0f, q1f, s0f, s1f, t, of, flags):
    for i in range(t.shape[0]):
        if flags[i] & 2:
            ti = t[i]
            T = type(ti)
            p = slerp_call(quat_row(q0f, i), quat_row(q1f, i), ti)[0]
            r = slerp_call(quat_row(s0f, i), quat_row(s1f, i), ti)[0]
            s = slerp_call(p, r, T(2.0) * ti * (T(1.0) - ti))[0]
            put_quat(of, i, s[0], s[1], s[2], s[3])
    return 0


@batch(whole=_squad_redo_flat)
def squad_redo(q0f, q1f, s0f, s1f, t, of, flags):
    """After :func:`squad_pairs` returned :data:`REDO`: the scalar path for the elements
    it flagged (same arguments)."""
    n = t.shape[0]
    for c in prange(chunks(n)):
        lo = c * CHUNK
        hi = min(n, lo + CHUNK)
        _squad_redo_flat(
            q0f[4 * lo : 4 * hi],
            q1f[4 * lo : 4 * hi],
            s0f[4 * lo : 4 * hi],
            s1f[4 * lo : 4 * hi],
            t[lo:hi],
            of[4 * lo : 4 * hi],
            flags[lo:hi],
        )
    return 0


@batch(whole=_squad_flat)
def squad_pairs(q0f, q1f, s0f, s1f, t, of, flags):
    """:func:`squad_strided` of full batches given flat (see :func:`slerp_pairs`)."""
    n = t.shape[0]
    bad = 0
    for c in prange(chunks(n)):
        lo = c * CHUNK
        hi = min(n, lo + CHUNK)
        bad += _squad_flat(
            q0f[4 * lo : 4 * hi],
            q1f[4 * lo : 4 * hi],
            s0f[4 * lo : 4 * hi],
            s1f[4 * lo : 4 * hi],
            t[lo:hi],
            of[4 * lo : 4 * hi],
            flags[lo:hi],
        )
    return bad


flat_twin(squad_strided, squad_pairs, min_rows=0, streams=False, chunk=CHUNK)


@batch
def unflip(q, out):
    """Along axis 1 of ``(m, k, 4)``: flip each quaternion to the hemisphere of the one
    before it (as already written to ``out``)."""
    bad = 0
    for m in prange(q.shape[0]):
        px, py, pz, pw = 0.0, 0.0, 0.0, 0.0
        for k in range(q.shape[1]):
            x, y, z, w = q[m, k, 0], q[m, k, 1], q[m, k, 2], q[m, k, 3]
            if not finite4((x, y, z, w)):
                bad += 1
            s = -1.0 if px * x + py * y + pz * z + pw * w < 0.0 else 1.0
            out[m, k, 0] = s * x
            out[m, k, 1] = s * y
            out[m, k, 2] = s * z
            out[m, k, 3] = s * w
            px, py, pz, pw = out[m, k, 0], out[m, k, 1], out[m, k, 2], out[m, k, 3]
    return bad


@serial
def _controls_curve(keys, times, out, m):
    """One curve: the log of each segment once (the next key's backward log is its
    negative), then every control point from the two logs around its key."""
    bad = 0
    nk = keys.shape[1]
    uniform = times.shape[0] == 0
    row = 0 if times.shape[0] <= 1 else m
    q = (keys[m, 0, 0], keys[m, 0, 1], keys[m, 0, 2], keys[m, 0, 3])
    if not valid_rotation(q):
        bad += 1
    u = unit64(q)
    prev = (0.0, 0.0, 0.0)
    for k in range(nk):
        if k + 1 < nk:
            qn = (keys[m, k + 1, 0], keys[m, k + 1, 1], keys[m, k + 1, 2], keys[m, k + 1, 3])
            if not valid_rotation(qn):
                bad += 1
            un = unit64(qn)
            nxt = segment_log(u, un)
        if k == 0 or k == nk - 1:
            s = q
        else:
            wn, wp = 0.25, 0.25
            if not uniform:
                dn = times[row, k] - times[row, k - 1]
                dp = times[row, k + 1] - times[row, k]
                wn, wp = log_weights(dn, dp)
            s = control(u, nxt, prev, wn, wp)
        out[m, k, 0] = s[0]
        out[m, k, 1] = s[1]
        out[m, k, 2] = s[2]
        out[m, k, 3] = s[3]
        if k + 1 < nk:
            q, u, prev = qn, un, nxt
    return bad


@batch
def squad_controls(keys, times, out):
    """Control points of each curve ``keys[m]`` (axis 1 = keys).

    ``times`` is ``(0, k)`` for uniform key spacing, else ``(1, k)`` (shared) or
    ``(m, k)``. See :func:`quatkit.interpolate.squad_controls` for the formula.
    """
    bad = 0
    for m in prange(keys.shape[0]):
        # np.int64: the parallel prange index is unsigned, and unsigned with signed
        # integers gives float64 in numba's typing
        bad += _controls_curve(keys, times, out, np.int64(m))
    return bad


@scalar
def unit64(q):
    """``q / ‖q‖`` in float64 (``q`` itself when unit to rounding)."""
    x, y, z, w = float(q[0]), float(q[1]), float(q[2]), float(q[3])
    n2 = x * x + y * y + z * z + w * w
    if abs(n2 - 1.0) <= 1.7763568394002505e-15:
        return (x, y, z, w)
    n = math.sqrt(n2)
    return (x / n, y / n, z / n, w / n)


@scalar
def segment_log(a, b):
    """``log(a⁻¹ b)`` of unit quaternions, the short way (``b`` negated when ``a·b < 0``):
    half the rotation vector from key ``a`` to key ``b``, in the frame of ``a``. The log
    from ``b`` back to ``a`` is its negative."""
    r = qmul((-a[0], -a[1], -a[2], a[3]), b)
    if r[3] < 0.0:
        r = (-r[0], -r[1], -r[2], -r[3])
    x, y, z, w = r
    v = math.sqrt(x * x + y * y + z * z)
    if v == 0.0:
        return (0.0, 0.0, 0.0)
    k = math.atan2(v, w) / v
    return (k * x, k * y, k * z)


@scalar
def log_weights(dn, dp):
    """``(Δ₋ / (2 (Δ₋ + Δ₊)), Δ₊ / (2 (Δ₋ + Δ₊)))``, the weights of the logs around a key
    from the time spans before and after it, computed from halves so that the sum cannot
    overflow: the same bits as the plain formula for spans in the normal range, and
    finite for any two finite spans."""
    h = 0.5 * dn + 0.5 * dp
    return 0.25 * dn / h, 0.25 * dp / h


@scalar
def control(u, ln, lp, wn, wp):
    """``u exp(-(wn log(u⁻¹ q₊) + wp log(u⁻¹ q₋)))`` for a unit key ``u``, from the log of
    the segment after it, ``ln = log(u⁻¹ q₊)``, and of the segment before it,
    ``lp = log(q₋⁻¹ u) = -log(u⁻¹ q₋)``. In float64; the result has the sign of ``u``."""
    v = (-(wn * ln[0] - wp * lp[0]), -(wn * ln[1] - wp * lp[1]), -(wn * ln[2] - wp * lp[2]), 0.0)
    return qmul(u, qexp(v))

"""Batch loops that sample many keyframe tracks at once.

Tracks are packed CSR-style: the keys of track ``i`` are rows ``offsets[i]:offsets[i+1]``
of ``(N, 4)`` and ``(N,)`` arrays. Work is cut into (track, chunk of samples) items, so
one long track and many short ones both keep every thread busy.

Method codes: 0 slerp, 1 nlerp, 2 squad, 3 step.
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from .._jit import batch, called, clone, inline, scalar, serial
from .._layout import put4, row4
from .._mathfn import atan2_fast, sincos_fast
from ._deriv import nlerp_d, rates, slerp_d
from ._slerp import (
    combine,
    pair_angle,
    prep_pair,
    slerp_unit,
    slerp_weights,
    unit_or_scaled,
    unit_tol,
)
from .elementwise import (
    _nlerp_flat,
    _slerp_flat,
    _squad_flat,
    control,
    log_weights,
    segment_log,
    unit64,
)

SLERP = 0
NLERP = 1
SQUAD = 2
STEP = 3

KEY_CHUNK = 1024
SAMPLE_CHUNK = 256
# samples of one work item of sample_direct: the walk of dense sorted runs runs four chains
# of a quarter each, and its scratch rows (2 x 64 KiB) stay in L2 (runs of 256: 6.8 ms for
# the merge walk of 10**6 samples then used, of 1024: 5.0, of 2048: 4.5, one thread, Intel
# Xeon)
DIRECT_CHUNK = 2048
KEY_CHECK_CHUNK = KEY_CHUNK * 16  # keys of one work item of sample_direct's key check
_ZERO4 = (0.0, 0.0, 0.0, 0.0)


@inline
def _unit_row(keys, i):
    """Key ``i`` as a unit quaternion (bit for bit when unit to rounding), and whether
    that is exact to rounding: false for a key that is zero or not finite, and for one
    whose squared norm is subnormal or overflows in the keys' precision (a finite key
    of those the caller normalises first, :func:`quatkit.algebra.normalize`)."""
    x, y, z, w = keys[i, 0], keys[i, 1], keys[i, 2], keys[i, 3]
    n2 = x * x + y * y + z * z + w * w
    T = type(x)
    s = T(1.0) / math.sqrt(n2) if abs(n2 - T(1.0)) > unit_tol(x) else T(1.0)
    # the smallest normal number of the precision (the test is folded as unit_tol's)
    tiny = T(1.1754943508222875e-38) if T(1.0) + T(1e-10) == T(1.0) else T(2.2250738585072014e-308)
    return (x * s, y * s, z * s, w * s), n2 >= tiny and n2 < T(math.inf)


@scalar
def _angle_sign(a, b):
    """``(θ, sin θ, σ)`` of unit ``a`` and ``σ b`` with ``σ = ±1`` making ``a·σb ≥ 0``."""
    p, q, _ = prep_pair(a, b)
    th, st = pair_angle(p, q)
    T = type(th)
    sg = T(-1.0) if a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] < T(0.0) else T(1.0)
    return th, st, sg


@serial
def _keys_pass(keys, offsets, track, codes, kq, seg, logs, lo, hi):
    """Unit keys, and per segment i → i+1 (θ, sin θ, sign of key i+1) and, for squad
    tracks, its log. Key i+1 is normalised again where it is needed: the same arithmetic,
    so chunks need not wait for each other."""
    bad = 0
    for i in range(lo, hi):
        a, ok = _unit_row(keys, i)
        if not ok:
            bad += 1
        put4(kq, i, a)
        tr = track[i]
        if i == offsets[tr + 1] - 1:
            continue
        b, _ = _unit_row(keys, i + 1)
        th, st, sg = _angle_sign(a, b)
        seg[i, 0] = th
        seg[i, 1] = st
        seg[i, 2] = sg
        if codes[tr] == SQUAD:
            v = segment_log(unit64(a), unit64(b))
            logs[i, 0] = v[0]
            logs[i, 1] = v[1]
            logs[i, 2] = v[2]
    return bad


@scalar
def _control_at(kq, times, offsets, track, codes, logs, i):
    """Squad control point of key ``i`` from the logs of the segments around it (the same
    computation as :func:`quatkit._kernels.interp.squad_controls`); the key itself at
    the ends of a track and on tracks of other methods."""
    tr = track[i]
    if codes[tr] != SQUAD or i == offsets[tr] or i == offsets[tr + 1] - 1:
        return row4(kq, i)
    dn = times[i] - times[i - 1]
    dp = times[i + 1] - times[i]
    wn, wp = log_weights(dn, dp)
    s = control(
        unit64(row4(kq, i)),
        (logs[i, 0], logs[i, 1], logs[i, 2]),
        (logs[i - 1, 0], logs[i - 1, 1], logs[i - 1, 2]),
        wn,
        wp,
    )
    T = type(kq[i, 0])
    return (T(s[0]), T(s[1]), T(s[2]), T(s[3]))


@serial
def _controls_pass(kq, times, offsets, track, codes, logs, ctrl, seg, lo, hi):
    """Control points, and for squad tracks the angles between consecutive ones (the
    control point after the chunk is computed again, not waited for)."""
    c = _control_at(kq, times, offsets, track, codes, logs, lo)
    for i in range(lo, hi):
        put4(ctrl, i, c)
        tr = track[i]
        if i == offsets[tr + 1] - 1:
            if i + 1 < kq.shape[0]:
                c = _control_at(kq, times, offsets, track, codes, logs, i + 1)
            continue
        nxt = _control_at(kq, times, offsets, track, codes, logs, i + 1)
        if codes[tr] == SQUAD:
            th, st, sg = _angle_sign(c, nxt)
            seg[i, 3] = th
            seg[i, 4] = st
            seg[i, 5] = sg
        c = nxt


@batch
def prepare(keys, times, offsets, track, codes, kq, ctrl, seg, logs):
    """Unit keys, per-segment angles (and logs), squad control points and their angles;
    returns the number of keys :func:`_unit_row` cannot make unit exactly (zero, not
    finite, or a squared norm out of range: the caller normalises them and calls
    again). Two parallel passes."""
    n = keys.shape[0]
    nc = (n + KEY_CHUNK - 1) // KEY_CHUNK
    bad = 0
    for c in prange(nc):
        lo = c * KEY_CHUNK
        bad += _keys_pass(keys, offsets, track, codes, kq, seg, logs, lo, min(n, lo + KEY_CHUNK))
    for c in prange(nc):
        lo = c * KEY_CHUNK
        _controls_pass(
            kq, times, offsets, track, codes, logs, ctrl, seg, lo, min(n, lo + KEY_CHUNK)
        )
    return bad


@serial
def _squad_block(kf, times, offsets, track, codes, kqf, cf, lo, hi):
    """Unit keys ``lo:hi`` and their control points (:func:`_control_at`'s formula,
    with ``atan2`` and ``sin``/``cos`` as vectorisable polynomials), of keys given flat
    (``(4 n,)``): each stage a loop over the block, the units and logs of the
    neighbouring keys computed again rather than waited for. Returns the number of keys
    whose squared norm is zero or not finite (keys that are not rotations, or finite
    ones out of range, which the caller normalises first).

    The vectorised loops index views from 0: LLVM must see non-negative indices to
    drop numba's wraparound of negative ones, which keeps a loop scalar."""
    n = kf.shape[0] // 4
    d = 1 if lo > 0 else 0  # the key before the block, when there is one
    a0 = lo - d
    m = min(hi + 1, n) - a0
    h = hi - lo
    kin = kf[4 * lo : 4 * hi]
    kb = kqf[4 * lo : 4 * hi]
    cb = cf[4 * lo : 4 * hi]
    T = kqf.dtype.type
    one = T(1.0)
    tol = unit_tol(one)
    bad = 0
    for j in range(h):
        x, y, z, w = kin[4 * j], kin[4 * j + 1], kin[4 * j + 2], kin[4 * j + 3]
        n2 = x * x + y * y + z * z + w * w  # as _unit_row
        s = one / math.sqrt(n2) if abs(n2 - one) > tol else one
        bad += np.int64(not ((n2 > T(0.0)) & (n2 < T(math.inf))))
        kb[4 * j] = x * s
        kb[4 * j + 1] = y * s
        kb[4 * j + 2] = z * s
        kb[4 * j + 3] = w * s
    # float64 units (unit64) of the keys a0:a0+m, flat
    kin = kf[4 * a0 : 4 * (a0 + m)]
    uf = np.empty(4 * m)
    for j in range(m):
        x, y, z, w = kin[4 * j], kin[4 * j + 1], kin[4 * j + 2], kin[4 * j + 3]
        n2 = x * x + y * y + z * z + w * w
        s = one / math.sqrt(n2) if abs(n2 - one) > tol else one
        x, y, z, w = float(x * s), float(y * s), float(z * s), float(w * s)
        n2 = x * x + y * y + z * z + w * w
        nn = math.sqrt(n2)
        keep = abs(n2 - 1.0) <= 1.7763568394002505e-15
        uf[4 * j] = x if keep else x / nn
        uf[4 * j + 1] = y if keep else y / nn
        uf[4 * j + 2] = z if keep else z / nn
        uf[4 * j + 3] = w if keep else w / nn
    # row j + 1: the log of segment j -> j + 1 (segment_log); row 0 and the last row,
    # which no key that uses them has, are zero
    lf = np.zeros(3 * (m + 1))
    for j in range(m - 1):
        ax, ay, az, aw = uf[4 * j], uf[4 * j + 1], uf[4 * j + 2], uf[4 * j + 3]
        bx, by, bz, bw = uf[4 * j + 4], uf[4 * j + 5], uf[4 * j + 6], uf[4 * j + 7]
        # conj(a) b
        rx = aw * bx - ax * bw - ay * bz + az * by
        ry = aw * by + ax * bz - ay * bw - az * bx
        rz = aw * bz - ax * by + ay * bx - az * bw
        rw = aw * bw + ax * bx + ay * by + az * bz
        sg = -1.0 if rw < 0.0 else 1.0
        rx, ry, rz, rw = sg * rx, sg * ry, sg * rz, sg * rw
        v = math.sqrt(rx * rx + ry * ry + rz * rz)
        k = atan2_fast(v, rw) / v
        k = 0.0 if v == 0.0 else k
        lf[3 * j + 3] = k * rx
        lf[3 * j + 4] = k * ry
        lf[3 * j + 5] = k * rz
    # the weights of the logs around each key (scalar: it reads the track's method and
    # bounds); a key that is its own control point gets 0 and 0, and is copied below
    wn = np.empty(h)
    wp = np.empty(h)
    own = 0
    for i in range(lo, hi):
        tr = track[i]
        inner = codes[tr] == SQUAD and i != offsets[tr] and i != offsets[tr + 1] - 1
        own += 0 if inner else 1
        dn = times[i] - times[i - 1] if inner else 1.0
        dp = times[i + 1] - times[i] if inner else 1.0
        a, b = log_weights(dn, dp)
        wn[i - lo] = a if inner else 0.0
        wp[i - lo] = b if inner else 0.0
    uv = uf[4 * d :]
    lv = lf[3 * d :]
    for j in range(h):
        a = wn[j]
        b = wp[j]
        # exp(-(wn log(u⁻¹ q₊) - wp log(q₋⁻¹ u))), a pure vector: qexp with e^0 = 1
        ex = -(a * lv[3 * j + 3] - b * lv[3 * j])
        ey = -(a * lv[3 * j + 4] - b * lv[3 * j + 1])
        ez = -(a * lv[3 * j + 5] - b * lv[3 * j + 2])
        r = math.sqrt(ex * ex + ey * ey + ez * ez)
        sn, cs = sincos_fast(r)
        r2 = r * r
        # sin(r)/r by its series: exact to rounding for r < 1e-4 (next term r⁶/5040)
        k = 1.0 - r2 / 6.0 + r2 * r2 / 120.0 if r < 1e-4 else sn / r
        ex, ey, ez = k * ex, k * ey, k * ez
        ux, uy, uz, uw = uv[4 * j], uv[4 * j + 1], uv[4 * j + 2], uv[4 * j + 3]
        cb[4 * j] = T(uw * ex + ux * cs + uy * ez - uz * ey)
        cb[4 * j + 1] = T(uw * ey - ux * ez + uy * cs + uz * ex)
        cb[4 * j + 2] = T(uw * ez + ux * ey - uy * ex + uz * cs)
        cb[4 * j + 3] = T(uw * cs - ux * ex - uy * ey - uz * ez)
    if own:  # the ends of squad tracks, and tracks of other methods: the unit key
        for i in range(lo, hi):
            tr = track[i]
            if not (codes[tr] == SQUAD and i != offsets[tr] and i != offsets[tr + 1] - 1):
                for c in range(4):
                    cf[4 * i + c] = kqf[4 * i + c]
    return bad


@batch
def squad_keys(kf, times, offsets, track, codes, kqf, cf):
    """Unit keys and squad control points (the keys themselves at the ends of a track
    and on tracks of other methods) for :func:`sample_direct`, all given flat
    (``(4 n,)``); returns :func:`_squad_block`'s count of bad keys. One parallel pass
    over chunks of keys."""
    n = kf.shape[0] // 4
    nc = (n + KEY_CHUNK - 1) // KEY_CHUNK
    bad = 0
    for c in prange(nc):
        lo = c * KEY_CHUNK
        bad += _squad_block(kf, times, offsets, track, codes, kqf, cf, lo, min(n, lo + KEY_CHUNK))
    return bad


@inline
def _locate(times, o, nk, x, k):
    """Index of the last key time ``≤ x`` in ``times[o:o+nk]`` (-1 before the first),
    searched forward from a previous answer ``k`` (sorted samples cost O(1) each)."""
    if k >= 0 and times[o + k] <= x:
        for _ in range(8):
            if k + 1 < nk and times[o + k + 1] <= x:
                k += 1
            else:
                return k
    lo = 0
    hi = nk
    while lo < hi:
        mid = (lo + hi) >> 1
        if times[o + mid] <= x:
            lo = mid + 1
        else:
            hi = mid
    return lo - 1


@scalar
def _velocity(code, kq, ctrl, i, u, rate, world):
    """Angular velocity (rad/s) of segment ``i`` at ``u``; ``rate = du/dt``."""
    a = row4(kq, i)
    b = row4(kq, i + 1)
    if code == SLERP:
        s, d = slerp_d(a, _ZERO4, b, _ZERO4, u, rate)
    elif code == NLERP:
        s, d = nlerp_d(a, b, u, rate)
    elif code == SQUAD:
        p, dp = slerp_d(a, _ZERO4, b, _ZERO4, u, rate)
        r, dr = slerp_d(row4(ctrl, i), _ZERO4, row4(ctrl, i + 1), _ZERO4, u, rate)
        s, d = slerp_d(p, dp, r, dr, 2.0 * u * (1.0 - u), (2.0 - 4.0 * u) * rate)
    else:
        return (0.0, 0.0, 0.0)
    return rates(s, d, world)


# Sampling works on chunks of one track's samples in two steps. First each sample is
# located (scalar, branchy): held samples (before the first key, from the last key on,
# 'step') are written at once, the others get their segment and u. Then each run of
# samples in one segment is evaluated by a loop over u with the segment's keys, control
# points and angles held in registers: straight-line code that LLVM vectorises, and
# no per-sample copying of key data.


@inline
def _signed(a, i, s):
    """Row ``i`` of ``a`` times ``s = ±1`` (of the same dtype)."""
    return (s * a[i, 0], s * a[i, 1], s * a[i, 2], s * a[i, 3])


@serial
def _slerp_run(kq, seg, i, u, of):
    a = row4(kq, i)
    b = _signed(kq, i + 1, seg[i, 2])
    th = seg[i, 0]
    st = seg[i, 1]
    for k in range(u.shape[0]):
        w0, w1 = slerp_weights(th, st, u[k])
        of[4 * k] = w0 * a[0] + w1 * b[0]
        of[4 * k + 1] = w0 * a[1] + w1 * b[1]
        of[4 * k + 2] = w0 * a[2] + w1 * b[2]
        of[4 * k + 3] = w0 * a[3] + w1 * b[3]


@serial
def _nlerp_run(kq, seg, i, u, of):
    a = row4(kq, i)
    b = _signed(kq, i + 1, seg[i, 2])
    for k in range(u.shape[0]):
        uk = u[k]
        r = unit_or_scaled(combine(type(uk)(1.0) - uk, a, uk, b))
        of[4 * k] = r[0]
        of[4 * k + 1] = r[1]
        of[4 * k + 2] = r[2]
        of[4 * k + 3] = r[3]


@serial
def _squad_run(kq, ctrl, seg, i, u, of):
    """The outer slerp of squad takes quaternions unit to rounding, at 2u(1-u) in [0, 1/2]."""
    a = row4(kq, i)
    b = _signed(kq, i + 1, seg[i, 2])
    ca = row4(ctrl, i)
    cb = _signed(ctrl, i + 1, seg[i, 5])
    th, st, ths, sts = seg[i, 0], seg[i, 1], seg[i, 3], seg[i, 4]
    for k in range(u.shape[0]):
        uk = u[k]
        T = type(uk)
        w0, w1 = slerp_weights(th, st, uk)
        v0, v1 = slerp_weights(ths, sts, uk)
        h = T(2.0) * uk * (T(1.0) - uk)
        r = slerp_unit(combine(w0, a, w1, b), combine(v0, ca, v1, cb), h)
        of[4 * k] = r[0]
        of[4 * k + 1] = r[1]
        of[4 * k + 2] = r[2]
        of[4 * k + 3] = r[3]


@serial
def _sample_chunk(kq, times, offsets, codes, ctrl, seg, at, out, vel, world, tr, j0, j1):
    """Samples ``j0:j1`` of track ``tr``."""
    o = offsets[tr]
    nk = offsets[tr + 1] - o
    row = 0 if at.shape[0] == 1 else tr
    code = codes[tr]
    want_vel = vel.shape[0] > 0
    first = times[o]
    final = times[o + nk - 1]
    m = j1 - j0
    seg_of = np.empty(m, np.int64)  # segment of each sample, -1 when held
    us = np.empty(m, kq.dtype)
    of = out[tr].reshape(-1)[4 * j0 : 4 * j1]
    bad = 0
    outside = 0
    k = -1
    for j in range(m):
        x = at[row, j0 + j]
        if not (x - x == 0.0):
            bad += 1
            x = first
        if x < first or x > final:
            outside += 1
        k = _locate(times, o, nk, x, k)
        i = o + max(k, 0)
        held = k < 0 or k == nk - 1 or code == STEP
        seg_of[j] = -1 if held else i
        span = 1.0 if held else times[i + 1] - times[i]
        u = 0.0 if held else (x - times[i]) / span  # exactly 0 at a key time
        us[j] = u
        if held:
            for c in range(4):
                of[4 * j + c] = kq[i, c]
        if want_vel:
            w = (0.0, 0.0, 0.0)
            if not held:
                w = _velocity(code, kq, ctrl, i, u, 1.0 / span, world)
            vel[tr, j0 + j, 0] = w[0]
            vel[tr, j0 + j, 1] = w[1]
            vel[tr, j0 + j, 2] = w[2]
    j = 0
    while j < m:
        i = seg_of[j]
        e = j + 1
        while e < m and seg_of[e] == i:
            e += 1
        if i >= 0:
            if code == SLERP:
                _slerp_run(kq, seg, i, us[j:e], of[4 * j : 4 * e])
            elif code == NLERP:
                _nlerp_run(kq, seg, i, us[j:e], of[4 * j : 4 * e])
            else:
                _squad_run(kq, ctrl, seg, i, us[j:e], of[4 * j : 4 * e])
        j = e
    return bad, outside


@batch
def sample(kq, times, offsets, codes, ctrl, seg, at, out, vel, world):
    """``out[t, j]`` = track ``t`` at ``at[t or 0, j]``; ``vel`` the same for the angular
    velocity when it has rows. Returns (non-finite sample times, samples outside their
    track's key range)."""
    nt = offsets.shape[0] - 1
    ns = at.shape[1]
    per = (ns + SAMPLE_CHUNK - 1) // SAMPLE_CHUNK
    bad = 0
    outside = 0
    for w in prange(nt * per):
        wi = np.int64(w)  # the parallel prange index is unsigned
        tr = wi // per
        j0 = (wi - tr * per) * SAMPLE_CHUNK
        b, x = _sample_chunk(
            kq,
            times,
            offsets,
            codes,
            ctrl,
            seg,
            at,
            out,
            vel,
            world,
            tr,
            j0,
            min(ns, j0 + SAMPLE_CHUNK),
        )
        bad += b
        outside += x
    return bad, outside


# Tracks sampled without velocity and with few samples per key go straight from the
# keys (:func:`sample_direct`): each sample's key pair (for squad also its two control
# points) is copied out, and the element-wise kernels' vectorised loops do the
# arithmetic (``_slerp_flat``, ``_nlerp_flat``, ``_squad_flat``). So a sample equals the
# element-wise ``slerp(keys[i], keys[i+1], u)`` bit for bit (for keys unit to rounding;
# others are normalised first), a squad sample equals ``squad`` of its unit keys and
# control points (which agree with :func:`quatkit.interpolate.squad_controls` to 1 ulp:
# polynomial atan2 and sin/cos), a sample at a key time is that key exactly, and the
# result agrees with the two-pass form (:func:`prepare`, :func:`sample`, used for
# velocities and for many samples per key) to rounding. Slerp, nlerp and step need no
# pass over the keys first; squad needs one, :func:`squad_keys`, for the unit keys and
# control points, in vectorised loops. This skips the per-run call of the two-pass form
# (one call per sample when each segment holds one sample). Sorted sample times walk the
# keys (:func:`_walk`).


# _locate compiled once for the searches of _direct_locate and _walk (inlined, each copy
# is compile time for code that runs once or so a run of samples)
_locate_once = called(_locate, "_locate_once")

# Sorted samples are placed by walking the key times (:func:`_walk`). A run of samples
# spanning at most NEAR_KEYS keys a sample walks them in steps that compare a sample with
# the next WALK_STEP key times at once; sparser runs gallop from each sample's key to the
# next's. The walk alone, one thread, runs of 2048 samples on 10**6 keys, ns a sample,
# two runs each of `python benchmarks/bench_walk.py` (AMD EPYC, Zen 3), the merge this walk
# replaced (one step per key passed or sample placed) -> this walk: 3.4 -> 2.7-5.2 at 0.25
# keys a sample, 5.6-5.7 -> 4.5-6.9 at 1, 8.0-8.1 -> 7.7-10.4 at 2, 12.2-12.9 -> 12.7-13.1
# at 4, 22 -> 17-18 at 8, 41 -> 35-36 at 16 (galloping), 155 -> 62-85 at 64, 2360-2460 ->
# 60-103 at 1000. (Eight key times a step, measured in a first form of this walk: slower
# than four at 0.25 and 1 keys a sample, 4.9 / 3.1 and 5.2 / 4.8 ns, faster from 2 on;
# four favour the dense runs that sampling at a frame rate makes.)
NEAR_KEYS = 12
WALK_STEP = 4  # key times a step of the walk compares with its sample


@scalar
def _passed(a, r, x):
    """How many of ``a[r+1 : r+5]`` are ``≤ x``: the leading ones, ``a`` increasing
    (``r ≥ -1``; unsigned indices, no wraparound of negative ones)."""
    u = np.uint64(r)
    return (
        np.int64(a[u + np.uint64(1)] <= x)
        + np.int64(a[u + np.uint64(2)] <= x)
        + np.int64(a[u + np.uint64(3)] <= x)
        + np.int64(a[u + np.uint64(4)] <= x)
    )


@scalar
def _catch_up(a, r, x):
    """``r`` moved on to the last index of ``a`` (increasing) with ``a[r] ≤ x``; some
    later element must be ``> x``."""
    while a[np.uint64(r + 1)] <= x:
        r += 1
    return r


@scalar
def _last_upto(a, lo, hi, x):
    """The last index in ``lo-1 .. hi`` with ``a[i] ≤ x`` (``lo - 1``: none), for
    ``a[lo : hi+1]`` increasing; reads only those."""
    lo -= 1
    while lo < hi:
        mid = (lo + hi + 1) >> 1
        if a[mid] <= x:
            lo = mid
        else:
            hi = mid - 1
    return lo


@scalar
def _gallop(times, o, nk, x, k):
    """Index of the last key time ``≤ x`` in ``times[o:o+nk]`` (-1 before the first),
    known to be ``≥ k`` (``k ≥ -1``): steps of 1, 2, 4... from ``k``, then a binary
    search of the last one, so O(log d) for an answer ``d`` keys on."""
    s = 1
    while k + s < nk and times[o + k + s] <= x:
        k += s
        s *= 2
    return _last_upto(times, o + k + 1, o + min(k + s, nk) - 1, x) - o


@scalar
def _walk_chains(a, xs, ks, r0, r1, r2, r3, shift):
    """``ks[j] = r - shift`` with ``r`` the last index of ``a`` (increasing) with
    ``a[r] ≤ xs[j]``, for sorted ``xs`` cut into four runs that start at ``r0 .. r3``
    (each ``≤`` its run's first answer). Each step compares its sample with the next
    :data:`WALK_STEP` elements of ``a`` and moves on by the count of those passed, and
    walks on one by one only when it passed them all; a later element of ``a`` must be
    greater than every sample. Each step waits for the one before it (its loads depend
    on it): the four runs make four independent chains, interleaved in one loop (10**6
    samples on 10**6 keys, one thread, runs of 2048: 11.6 -> 4.5 ms on the Intel Xeon
    for the merge this walk replaced)."""
    m = xs.shape[0]
    q = m // 4
    j1, j2, j3 = q, 2 * q, 3 * q
    for j in range(q):
        x0, x1, x2, x3 = xs[j], xs[j1 + j], xs[j2 + j], xs[j3 + j]
        c0 = _passed(a, r0, x0)
        c1 = _passed(a, r1, x1)
        c2 = _passed(a, r2, x2)
        c3 = _passed(a, r3, x3)
        r0 += c0
        r1 += c1
        r2 += c2
        r3 += c3
        if (c0 == WALK_STEP) | (c1 == WALK_STEP) | (c2 == WALK_STEP) | (c3 == WALK_STEP):
            r0 = _catch_up(a, r0, x0)
            r1 = _catch_up(a, r1, x1)
            r2 = _catch_up(a, r2, x2)
            r3 = _catch_up(a, r3, x3)
        ks[j] = r0 - shift
        ks[j1 + j] = r1 - shift
        ks[j2 + j] = r2 - shift
        ks[j3 + j] = r3 - shift
    for j in range(j3 + q, m):  # the rest of the last run
        r3 = _catch_up(a, r3, xs[j])
        ks[j] = r3 - shift


@scalar
def _walk(times, o, nk, xs, ks):
    """``ks[j]`` = index of the last key time ``≤ xs[j]`` in ``times[o:o+nk]`` (-1
    before the first) for sorted ``xs``: no search of all the keys per sample. The
    samples before the track's last :data:`WALK_STEP` keys walk the key times in place
    (:func:`_walk_chains`: what a step reads is within the track, and no key it can pass
    is after them); runs sparser than :data:`NEAR_KEYS` keys a sample gallop from each
    sample's key to the next's instead; the samples from there on count which of the last
    :data:`WALK_STEP` key times they have passed."""
    m = xs.shape[0]
    if m == 0:
        return
    k0 = _locate_once(times, o, nk, xs[0], -1)
    g = nk - 1 - WALK_STEP  # the last key a walking sample may end on
    e = 0  # samples before the key after g: xs[:e]
    if g >= 0:
        lim = times[o + g + 1]
        hi = m
        while e < hi:
            mid = (e + hi) >> 1
            if xs[mid] < lim:
                e = mid + 1
            else:
                hi = mid
    k = k0
    if e > 0:
        kb = max(k0, 0)
        ke = _gallop(times, o, nk, xs[e - 1], k0)
        if ke - kb + 1 <= NEAR_KEYS * e:
            q = e // 4
            _walk_chains(
                times,
                xs[:e],
                ks[:e],
                o + k0,
                _last_upto(times, o + kb, o + ke, xs[q]),
                _last_upto(times, o + kb, o + ke, xs[2 * q]),
                _last_upto(times, o + kb, o + ke, xs[3 * q]),
                o,
            )
        else:
            for j in range(e):
                k = _gallop(times, o, nk, xs[j], k)
                ks[j] = k
    # at or after the key after g (or on a track of at most WALK_STEP keys): the answer
    # is one of the last keys, counted without branches (a scan's exit, taken at a
    # different key each sample, is mispredicted: short tracks have most samples here)
    j0 = max(g + 1, 0)
    for j in range(e, m):
        x = xs[j]
        c = j0 - 1
        for i in range(j0, nk):  # (at most WALK_STEP keys)
            c += np.int64(times[o + i] <= x)
        ks[j] = c


@scalar
def _put_pair(src, i, af, bf, j):
    """Rows ``i`` and ``i + 1`` of ``src`` (``i`` unsigned: no wraparound of negative
    indices) into row ``j`` of the flat ``af`` and ``bf``."""
    n = i + np.uint64(1)
    a0, a1, a2, a3 = src[i, 0], src[i, 1], src[i, 2], src[i, 3]
    b0, b1, b2, b3 = src[n, 0], src[n, 1], src[n, 2], src[n, 3]
    af[4 * j] = a0
    af[4 * j + 1] = a1
    af[4 * j + 2] = a2
    af[4 * j + 3] = a3
    bf[4 * j] = b0
    bf[4 * j + 1] = b1
    bf[4 * j + 2] = b2
    bf[4 * j + 3] = b3


@serial
def _pair_rows(src, ks, af, bf):
    """Rows ``ks[j]`` and ``ks[j] + 1`` of ``src`` for each sample, flat into ``af`` and
    ``bf``: the squad control points of the direct sampler, at the pairs
    :func:`_direct_locate` chose (within each track; it copies the keys as it locates).
    The row index is unsigned: numba then adds no wraparound of negative indices (a
    copy of this loop with the fractions: 9.3 against 11.1 ms for 10**6 samples on
    10**6 keys, one thread, AMD EPYC)."""
    for j in range(ks.shape[0]):
        _put_pair(src, np.uint64(ks[j]), af, bf, j)


@serial
def _direct_locate(keys, times, offsets, codes, at, tr, j0, j1, ki, hk, us, af, bf):
    """Samples ``j0:j1`` of track ``tr``: each located (walking the keys when the times
    are sorted); ``ki`` the first key of its pair (held samples take the nearest pair
    of the track, and the fraction 0), ``us`` its fraction, ``hk`` the key it holds or
    -1, and the pair's rows copied flat into ``af`` and ``bf`` (not for step tracks and
    one-key tracks, whose samples are all held). Returns (non-finite sample times,
    samples outside the keys); with a non-finite sample time nothing is located."""
    o = offsets[tr]
    nk = offsets[tr + 1] - o
    row = 0 if at.shape[0] == 1 else tr
    code = codes[tr]
    first = times[o]
    final = times[o + nk - 1]
    m = j1 - j0
    xs = at[row, j0:j1]
    # the sample times are checked in loops that only count (they vectorise: 2.4 ->
    # 0.65 ms a million, one thread, AMD EPYC) and then used where they are
    bad = 0
    outside = 0
    for j in range(m):
        x = xs[j]
        bad += np.int64(not (x - x == 0.0))
        outside += np.int64((x < first) | (x > final))
    if bad:  # the caller refuses the sample times: nothing to sample
        return bad, outside
    down = 0
    for j in range(1, m):
        down += np.int64(xs[j] < xs[j - 1])
    if down == 0:
        _walk(times, o, nk, xs, hk)
    else:
        k = -1
        for j in range(m):
            k = _locate(times, o, nk, xs[j], k)
            hk[j] = k
    if code == STEP or nk < 2:  # (a one-key track holds its key everywhere)
        for j in range(m):
            hk[j] = o + max(hk[j], 0)
            ki[j] = 0
            us[j] = 0.0
        return bad, outside
    lo_i = o
    hi_i = o + nk - 2  # the last pair of this track
    # without branches: a held sample takes the nearest pair of its track and the
    # fraction 0 (its row is written by the caller); the division of such a pair may be
    # 0 / 0, and is not used (8.6 -> 7.4 ms a million, one thread, AMD EPYC). The pair's
    # rows are copied in the same loop, by an unsigned row index (no wraparound of
    # negative indices; the loop stays scalar, a gather); a loop of its own cost a
    # second pass over the indices
    for j in range(m):
        k = hk[j]
        i = min(max(o + k, lo_i), hi_i)
        held = (k < 0) | (k == nk - 1)
        r = np.uint64(i)
        n = r + np.uint64(1)
        t0 = times[r]
        u = (xs[j] - t0) / (times[n] - t0)
        us[j] = 0.0 if held else u
        ki[j] = i
        hk[j] = o + max(k, 0) if held else -1
        _put_pair(keys, r, af, bf, j)
    return bad, outside


# Calls whose tracks are all of one method (and step) take copies of the direct sampler
# with only that method's branch (:func:`quatkit._kernels._jit.clone`, see
# :func:`direct_kernel`): a first slerp call then compiles neither ``_nlerp_flat`` nor
# ``_squad_flat`` and the control-point copy. Only calls that mix methods take the
# sampler with every branch.
_WITH_SLERP = True
_WITH_NLERP = True
_WITH_SQUAD = True


@serial
def _direct_item(keys, ctrl, times, offsets, codes, at, out, s0, s1):
    """Samples ``s0:s1`` of the ``(T, S)`` grid, flat (one work item may hold the end of
    one track and the start of the next, or many short tracks): each track's part
    located and its key pairs copied out (:func:`_direct_locate`), then for each run of
    parts of one method (for squad its control points copied out as well) the
    element-wise kernel's vectorised loop over all of them (a loop over gathered rows
    does not vectorise), then the held samples written. Returns (non-finite sample
    times, samples outside the keys, 1 if a vectorised loop left elements)."""
    ns = at.shape[1]
    m = s1 - s0
    dt = keys.dtype
    ki = np.empty(m, np.int64)
    hk = np.empty(m, np.int64)
    us = np.empty(m, dt)
    af = np.empty(4 * m, dt)
    bf = np.empty(4 * m, dt)
    bad = 0
    outside = 0
    p = s0
    while p < s1:
        tr = p // ns
        e = min(s1, (tr + 1) * ns)
        j0 = p - tr * ns
        a = p - s0
        b = e - s0
        bt, ot = _direct_locate(
            keys, times, offsets, codes, at, tr, j0, j0 + (e - p), ki[a:b], hk[a:b], us[a:b],
            af[4 * a : 4 * b], bf[4 * a : 4 * b],
        )  # fmt: skip
        bad += bt
        outside += ot
        p = e
    if bad:
        return bad, outside, 0
    of = out.reshape(-1)[4 * s0 : 4 * s1]
    sq = ctrl.shape[0] > 0
    cf = np.empty(4 * m if sq else 0, dt)
    df = np.empty(4 * m if sq else 0, dt)
    fl = np.empty(m, np.int8)
    redo = 0
    held = 0
    p = s0
    while p < s1:  # runs of consecutive tracks of one method
        tr = p // ns
        code = codes[tr] if offsets[tr + 1] - offsets[tr] >= 2 else STEP
        e = min(s1, (tr + 1) * ns)
        while e < s1:
            nx = e // ns
            c = codes[nx] if offsets[nx + 1] - offsets[nx] >= 2 else STEP
            if c != code:
                break
            e = min(s1, (nx + 1) * ns)
        a = p - s0
        b = e - s0
        live = 0
        for j in range(a, b):
            live += np.int64(hk[j] < 0)
        held += (b - a) - live
        if live:
            ra, rb, ro = af[4 * a : 4 * b], bf[4 * a : 4 * b], of[4 * a : 4 * b]
            ru, rf = us[a:b], fl[a:b]
            c = 0  # (each _WITH_ flag is False in the copies for calls without it)
            if code == SLERP:
                if _WITH_SLERP:
                    c = _slerp_flat(ra, rb, ru, ro, rf)
            elif code == SQUAD:
                if _WITH_SQUAD:
                    rc, rd = cf[4 * a : 4 * b], df[4 * a : 4 * b]
                    _pair_rows(ctrl, ki[a:b], rc, rd)
                    c = _squad_flat(ra, rb, rc, rd, ru, ro, rf)
            elif _WITH_NLERP:
                c = _nlerp_flat(ra, rb, ru, ro, rf)
            # the fractions are in [0, 1] and the keys near unit (checked first): the
            # fast path covers every element; if it ever did not, the caller normalises
            # the keys and samples again. (The keys and sample times are checked, so an
            # element counted bad has a non-finite fraction: a key span that overflows,
            # which nlerp's fast path takes as any other fraction.)
            redo |= 1 if c != 0 else 0
        p = e
    if held:
        for j in range(m):
            if hk[j] >= 0:
                r, _ = _unit_row(keys, hk[j])
                of[4 * j] = r[0]
                of[4 * j + 1] = r[1]
                of[4 * j + 2] = r[2]
                of[4 * j + 3] = r[3]
    return bad, outside, redo


# Keys whose squared norm is further from 1 than this (computed in the keys' precision,
# as the fast path's own test) are normalised before sampling: half of the fast path's
# limit (_slerp._NEAR_UNIT), so that its test always passes on the keys left as they are.
FAR_KEY = 5e-5


@serial
def _bad_keys(keys, lo, hi):
    """(keys that are zero or not finite, keys with a norm far from 1) in ``lo:hi``."""
    bad = 0
    far = 0
    for i in range(lo, hi):
        x, y, z, w = float(keys[i, 0]), float(keys[i, 1]), float(keys[i, 2]), float(keys[i, 3])
        n2 = x * x + y * y + z * z + w * w
        bad += 0 if (n2 > 0.0 and n2 < math.inf) else 1
        far += 0 if abs(n2 - 1.0) <= FAR_KEY else 1
    return bad, far


def _sample_direct(keys, ctrl, times, offsets, codes, at, out):
    """:func:`sample` without velocity from the raw keys (no :func:`prepare`); squad
    tracks take unit keys and control points from :func:`squad_keys` (``ctrl`` has no
    rows when no track is squad). Returns (keys that are not rotations, non-finite
    sample times, samples outside their track's key range, keys too far from unit for
    the vectorised path). Nothing is sampled when the first or the last count is not
    zero: normalise the keys and call again."""
    n = keys.shape[0]
    nc = (n + KEY_CHECK_CHUNK - 1) // KEY_CHECK_CHUNK
    badk = 0
    far = 0
    for c in prange(nc):
        lo = c * KEY_CHECK_CHUNK
        b, f = _bad_keys(keys, lo, min(n, lo + KEY_CHECK_CHUNK))
        badk += b
        far += f
    nt = offsets.shape[0] - 1
    total = nt * at.shape[1]
    bad = 0
    outside = 0
    redo = 0
    if badk or far:
        return badk, bad, outside, far
    for w in prange((total + DIRECT_CHUNK - 1) // DIRECT_CHUNK):
        s0 = np.int64(w) * DIRECT_CHUNK  # the parallel prange index is unsigned
        b, x, r = _direct_item(
            keys, ctrl, times, offsets, codes, at, out, s0, min(total, s0 + DIRECT_CHUNK)
        )
        bad += b
        outside += x
        redo += r
    return badk, bad, outside, redo


def _one_method(name: str, **without):
    item = serial(clone(_direct_item, name, **without))
    return batch(clone(_sample_direct, name, _direct_item=item))


sample_direct_squad = batch(_sample_direct)  # every method: calls that mix them
sample_direct_slerp = _one_method("slerp", _WITH_NLERP=False, _WITH_SQUAD=False)
sample_direct_nlerp = _one_method("nlerp", _WITH_SLERP=False, _WITH_SQUAD=False)
sample_direct_squad_only = _one_method("squad", _WITH_SLERP=False, _WITH_NLERP=False)


def direct_kernel(slerp: bool, nlerp: bool, squad: bool):
    """The direct sampler for a call with tracks of the given methods (and any number
    of step tracks, which every copy samples)."""
    if slerp + nlerp + squad > 1:
        return sample_direct_squad
    if squad:
        return sample_direct_squad_only
    return sample_direct_nlerp if nlerp else sample_direct_slerp

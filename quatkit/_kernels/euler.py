"""Euler angles, following scipy's rules (Bernardes & Viollet 2022 for the inverse).

Axes are given as integer arrays (0 = x, 1 = y, 2 = z) in the order of the sequence.
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from ._jit import batch, clone, inline, scalar
from ._layout import put_quat, quat_count, quat_row, quat_rows
from ._layout import row_step as _step
from ._mathfn import (
    atan2_into,
    atan2_lite,
    atan2_lite_nonneg,
    sincos,
    sincos_into,
    sincos_scaled_into,
)
from ._scalar import qmul
from ._store import BLOCK

# Elements per block: the transcendental functions run as one vectorised pass over a
# block's contiguous scratch arrays (sincos_into / _atan2_block), then the block is
# assembled. 1024 rows (scratch of 72 KiB, in L2) beat 256 (in L1): fewer allocations
# (benchmarks/TUNING.md, "Euler blocks").
_BLOCK = 1024


# True in the copy of from_euler for three angles a row, C-contiguous (from_euler_c3,
# made at the end of the module, when every helper it calls is defined): its first call
# then compiles only that path (the others are pruned before numba types them)
_C3 = False


def from_euler(angles, axes, intrinsic, scale, out):
    """Compose elementary rotations: intrinsic ``e0 ⊗ e1 ⊗ e2``, extrinsic
    ``e2 ⊗ e1 ⊗ e0``. For three angles a row in a C-contiguous batch call
    :data:`from_euler_c3` (the same bits), which takes ``out`` flat (the ``(4 n,)`` view of a
    C-contiguous batch: its stores vectorise)."""
    n = quat_count(out)
    k = axes.shape[0]
    half = 0.5 * scale
    bad = 0
    for blk in prange((n + _BLOCK - 1) // _BLOCK):
        lo = blk * _BLOCK
        m = min(_BLOCK, n - lo)
        sn = np.empty(m * k)
        cs = np.empty(m * k)
        if _C3:
            # the block's angles are one contiguous run: the half angles' sines and
            # cosines in one pass (same bits as the three passes below)
            bad += sincos_scaled_into(angles[lo : lo + m].reshape(-1), half, sn, cs)
            _compose3(sn, cs, axes[0], axes[1], axes[2], intrinsic, quat_rows(out, lo, lo + m))
            continue
        h = np.empty(m * k)
        nb = 0
        if k == 3:
            nb = _halves3(angles[lo : lo + m], half, h)
        else:
            for i in range(m):
                for j in range(k):
                    a = half * float(angles[lo + i, j])
                    if not (a - a == 0.0):
                        nb += 1
                    h[i * k + j] = a
        sincos_into(h, sn, cs)
        if k == 3:
            _compose3(sn, cs, axes[0], axes[1], axes[2], intrinsic, out[lo : lo + m])
            bad += nb
            continue
        for i in range(m):
            q = (0.0, 0.0, 0.0, 1.0)
            for j in range(k):
                s = sn[i * k + j]
                c = cs[i * k + j]
                ax = axes[j]
                e = (s if ax == 0 else 0.0, s if ax == 1 else 0.0, s if ax == 2 else 0.0, c)
                if intrinsic:
                    q = qmul(q, e)
                else:
                    q = qmul(e, q)
            out[lo + i, 0] = q[0]
            out[lo + i, 1] = q[1]
            out[lo + i, 2] = q[2]
            out[lo + i, 3] = q[3]
        bad += nb
    return bad


@scalar
def _halves3(angles, half, h):
    """The first loop of :func:`from_euler` for three angles a row, unrolled and without
    branches; returns the count of non-finite angles."""
    nb = 0
    for i in range(angles.shape[0]):
        a0 = half * float(angles[i, 0])
        a1 = half * float(angles[i, 1])
        a2 = half * float(angles[i, 2])
        h[3 * i] = a0
        h[3 * i + 1] = a1
        h[3 * i + 2] = a2
        nb += (
            (0 if a0 - a0 == 0.0 else 1)
            + (0 if a1 - a1 == 0.0 else 1)
            + (0 if a2 - a2 == 0.0 else 1)
        )
    return nb


@scalar
def _compose3(sn, cs, a0, a1, a2, intrinsic, out):
    """The loop of :func:`from_euler` for three axes: ``e0 ⊗ e1 ⊗ e2`` (intrinsic) or
    ``e2 ⊗ e1 ⊗ e0`` in closed form, ``e_j`` the half-angle quaternion about axis
    ``a_j``. The products of the general loop without its terms that are zero, so the
    same values (`benchmarks/TUNING.md`, "from_euler closed form"); the axis order enters
    as the sign of ``e_a0 × e_a1`` and as selects that place the components. ``out``
    flat or 2-D (:func:`put_quat`)."""
    even = (a1 - a0) % 3 == 1  # e_a0 × e_a1 = +e_k, k the third axis
    sg = 1.0 if even == intrinsic else -1.0  # the reversed product flips every cross term
    proper = a0 == a2
    for i in range(quat_count(out)):
        s0, s1, s2 = sn[3 * i], sn[3 * i + 1], sn[3 * i + 2]
        c0, c1, c2 = cs[3 * i], cs[3 * i + 1], cs[3 * i + 2]
        pw = c0 * c1  # e0 e1 (either order): w, a0, a1 and k components
        pi = s0 * c1
        pj = c0 * s1
        pk = sg * (s0 * s1)
        if proper:  # then e_a0 again
            qw = pw * c2 - pi * s2
            qi = pi * c2 + pw * s2
            qj = pj * c2 + sg * (pk * s2)
            qk = pk * c2 - sg * (pj * s2)
        else:  # then e_k
            qw = pw * c2 - pk * s2
            qi = pi * c2 + sg * (pj * s2)
            qj = pj * c2 - sg * (pi * s2)
            qk = pw * s2 + pk * c2
        put_quat(
            out,
            i,
            qi if a0 == 0 else (qj if a1 == 0 else qk),
            qi if a0 == 1 else (qj if a1 == 1 else qk),
            qi if a0 == 2 else (qj if a1 == 2 else qk),
            qw,
        )


@inline
def _pick(axis, x, y, z):
    """Component ``axis`` of ``(x, y, z)`` by selects (a tuple indexed at run time
    would go through memory)."""
    return x if axis == 0 else (y if axis == 1 else z)


@inline
def _wrap(a):
    """``a`` in [-π, π) for ``a`` in [-3π, 3π), by selects (vectorisable)."""
    a = a - 2.0 * math.pi if a >= math.pi else a
    return a + 2.0 * math.pi if a < -math.pi else a


@scalar
def _atan2_block(y, x, out, nonneg):
    """``out[i] = atan2(y[i], x[i])`` within 3 ulp by :func:`atan2_lite` (its quadrant-free
    form for the last ``nonneg`` values, whose arguments are >= 0), with no second
    pass for arguments outside its domain (|y| + |x| below 2**-900 or above 2**1000) as
    ``atan2_into`` has (it would cost 15% here). For :func:`to_euler` such a pass would
    never change a used angle: a valid quaternion has ‖q‖² > 0, so ‖q‖ >
    2**-538, and ‖q‖² < inf, so no argument exceeds 2**514. An argument pair below
    2**-900 is then one of (b, a), (d, c) with the other pair above 2**-540: the middle
    angle is within 2**-359 of 0 or π, the element is at gimbal lock, and the angle of
    the tiny pair is not used (tests/core/test_scipy_parity.py checks such quaternions).
    Invalid quaternions raise before their angles are seen."""
    for i in range(out.shape[0] - nonneg):
        out[i] = atan2_lite(y[i], x[i])
    for i in range(out.shape[0] - nonneg, out.shape[0]):  # the last ``nonneg``: y, x >= 0
        out[i] = atan2_lite_nonneg(y[i], x[i])


@scalar
def _euler_arguments(q, i, j, k, sign, symmetric, y0, x0, y1, x1, y2, x2):
    """First pass of :func:`to_euler` over the rows of ``q`` (a block, flat or 2-D, see
    :func:`quat_row`): the atan2 arguments by plane (half sum ``y0, x0``, half difference
    ``y1, x1``, middle angle ``y2, x2``); returns the count of invalid quaternions.
    Every array is indexed from 0, so that the loop vectorises."""
    nb = 0
    for r in range(y0.shape[0]):
        x, y, z, w = quat_row(q, r)
        n2 = x * x + y * y + z * z + w * w
        nb += 1 - int((n2 > 0.0) & (n2 < math.inf))  # valid_rotation, without a branch
        # every angle below is an atan2 of two quantities linear in q, so scaling q
        # changes nothing: no normalisation needed
        vi = _pick(i, x, y, z)
        vj = _pick(j, x, y, z)
        vk = _pick(k, x, y, z) * sign
        a = w if symmetric else w - vj
        b = vi if symmetric else vi + vk
        c = vj if symmetric else vj + w
        d = vk if symmetric else vk - vi
        y0[r] = b
        x0[r] = a
        y1[r] = d
        x1[r] = c
        # a..d are at most 2‖q‖: the squares overflow only where ‖q‖² does, which
        # counts as invalid above
        y2[r] = math.sqrt(c * c + d * d)
        x2[r] = math.sqrt(a * a + b * b)
    return nb


@scalar
def _euler_assemble(t0, t1, t2, symmetric, extrinsic, sign, scale, out, gimbal):
    """Last pass of :func:`to_euler`: the angles (flat ``out``, three per row) from the
    atan2 values of the three planes, scipy's ``_get_angles`` case by case, by selects;
    returns the count of locked elements."""
    lamb = 0.0 if symmetric else 0.5 * math.pi
    lock2 = -2.0 if extrinsic else 2.0  # factor of half_diff at the far lock
    eps = 1e-7
    nl = 0
    for r in range(t0.shape[0]):
        half_sum = t0[r]
        half_diff = t1[r]
        mid = 2.0 * t2[r]
        g1 = abs(mid) <= eps
        g2 = abs(mid - math.pi) <= eps
        g = 1 if g1 else (2 if g2 else 0)
        g0 = g == 0
        nl += 0 if g0 else 1
        r0 = 2.0 * half_sum if g1 else lock2 * half_diff
        if extrinsic:
            r0 = half_sum - half_diff if g0 else r0
            a3 = half_sum + half_diff if g0 else 0.0
            r2 = a3 if symmetric else a3 * sign
        else:
            r2 = half_sum - half_diff if g0 else 0.0
            a3 = half_sum + half_diff if g0 else r0
            r0 = a3 if symmetric else a3 * sign
        mid = mid if symmetric else mid - lamb
        # wrap every angle to [-π, π) like scipy's (a + π) % 2π − π; the sums above lie
        # in [-2π, 2π], so one conditional step suffices (fmod is far slower)
        out[3 * r] = scale * _wrap(r0)
        out[3 * r + 1] = scale * _wrap(mid)
        out[3 * r + 2] = scale * _wrap(r2)
        gimbal[r] = g
    return nl


@batch
def to_euler(q, i0, j0, k0, extrinsic, scale, out, gimbal):
    """Angles of ``q/‖q‖`` for the extrinsic-order axes ``(i0, j0, k0)``, into the flat
    ``out`` (three per row). ``q`` is the flat view of a C-contiguous batch (the loops
    vectorise) or any 2-D view.

    ``gimbal[i]`` is 1 when the middle angle is within 1e-7 of 0 (symmetric sequences) or
    of the lock angle, 2 at the other singular end, 0 otherwise; at a lock the third angle
    is set to zero, as scipy does. Returns ``(invalid quaternions, locked elements)``.

    Per block of rows, three branch-free passes, each its own function:
    :func:`_euler_arguments`, :func:`_atan2_block` over all three planes,
    :func:`_euler_assemble` (the atan2 pass inlined into the parallel loop's body
    instead was slower), each indexing its slices from 0 (with indices from the block's
    start, the first and last pass did not vectorise); benchmarks/TUNING.md has the
    measurements.
    """
    i, j, k = i0, j0, k0
    symmetric = i == k
    if symmetric:
        k = 3 - i - j
    sign = float((i - j) * (j - k) * (k - i) // 2)
    total = gimbal.shape[0]
    bad = 0
    locked = 0
    for blk in prange((total + _BLOCK - 1) // _BLOCK):
        lo = blk * _BLOCK
        hi = min(total, lo + _BLOCK)
        m = hi - lo
        ys = np.empty(3 * m)
        xs = np.empty(3 * m)
        ts = np.empty(3 * m)
        bad += _euler_arguments(
            quat_rows(q, lo, hi), i, j, k, sign, symmetric,
            ys[:m], xs[:m], ys[m : 2 * m], xs[m : 2 * m], ys[2 * m :], xs[2 * m :],
        )  # fmt: skip
        _atan2_block(ys, xs, ts, m)  # the middle angle's arguments are square roots
        locked += _euler_assemble(
            ts[:m], ts[m : 2 * m], ts[2 * m :], symmetric, extrinsic, sign, scale,
            out[3 * lo : 3 * hi], gimbal[lo:hi],
        )  # fmt: skip
    return bad, locked


# ---------------------------------------------------------------- Davenport angles
# Davenport angles: rotations about three arbitrary axes, consecutive ones orthogonal
# (Davenport, "Rotations about nonorthogonal axes", AIAA J. 11, 1973; the inverse as in
# Bernardes & Viollet, "Quaternion to Euler angles conversion: a direct, general and
# computationally efficient method", PLoS ONE 17(11), 2022, the method scipy uses).
_EPS = 1e-7  # gimbal-lock threshold on the middle angle, as scipy


@batch
def from_davenport(axes, angles, extrinsic, scale, out):
    """``out[n]`` = the rotations about ``axes[n, j]`` (unit) by ``scale · angles[n, j]``,
    composed in order (extrinsic: each about the fixed frame). ``axes`` may be a batch of
    one (broadcast). Returns the count of non-finite angles."""
    sa = _step(axes)
    k = angles.shape[1]
    bad = 0
    for n in prange(out.shape[0]):
        m = n * sa
        q = (0.0, 0.0, 0.0, 1.0)
        for j in range(k):
            a = scale * angles[n, j]
            if not a - a == 0.0:
                bad += 1
            sh, ch = sincos(0.5 * a)
            qi = (sh * axes[m, j, 0], sh * axes[m, j, 1], sh * axes[m, j, 2], ch)
            q = qmul(qi, q) if extrinsic else qmul(q, qi)
        out[n, 0] = q[0]
        out[n, 1] = q[1]
        out[n, 2] = q[2]
        out[n, 3] = q[3]
    return bad


@inline
def _wrap_any(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@inline
def _wrap_fast(a):
    """``_wrap_any(a)`` with the same bits, without the modulo for ``a`` in range (the modulo
    of a value in ``[0, 2π)`` is that value)."""
    y = a + math.pi
    if y >= 0.0 and y < 2.0 * math.pi:
        return y - math.pi
    return _wrap_any(a)


@scalar
def _davenport_block(q, pre, sa, extrinsic, scale, out, lo, mm):
    """Elements ``lo .. lo + mm`` of :func:`to_davenport`; returns the gimbal count."""
    av = np.empty(mm)
    bv = np.empty(mm)
    cv = np.empty(mm)
    dv = np.empty(mm)
    h1 = np.empty(mm)
    h2 = np.empty(mm)
    for i in range(mm):
        n = lo + i
        m = n * sa
        t = qmul((pre[m, 10], pre[m, 11], pre[m, 12], pre[m, 13]),
                 (q[n, 0], q[n, 1], q[n, 2], q[n, 3]))  # fmt: skip
        a = t[3]
        b = t[0] * pre[m, 0] + t[1] * pre[m, 1] + t[2] * pre[m, 2]
        c = t[0] * pre[m, 3] + t[1] * pre[m, 4] + t[2] * pre[m, 5]
        d = t[0] * pre[m, 6] + t[1] * pre[m, 7] + t[2] * pre[m, 8]
        av[i] = a
        bv[i] = b
        cv[i] = c
        dv[i] = d
        h1[i] = math.sqrt(c * c + d * d)
        h2[i] = math.sqrt(a * a + b * b)
    hs = np.empty(mm)
    hd = np.empty(mm)
    md = np.empty(mm)
    atan2_into(bv, av, hs)
    atan2_into(dv, cv, hd)
    atan2_into(h1, h2, md)
    nl = 0
    for i in range(mm):
        n = lo + i
        m = n * sa
        half_sum = hs[i]
        half_diff = hd[i]
        mid = 2.0 * md[i]
        case1 = abs(mid) <= _EPS
        case2 = abs(mid - math.pi) <= _EPS
        # scipy's _get_angles for an asymmetric sequence
        r0 = 2.0 * half_sum if case1 else 2.0 * half_diff * (-1.0 if extrinsic else 1.0)
        r2 = 0.0
        if case1 or case2:
            nl += 1
        elif extrinsic:
            r0 = half_sum - half_diff
            r2 = half_sum + half_diff
        else:
            r0 = half_sum + half_diff
            r2 = half_sum - half_diff
        r1 = _wrap_fast(mid - pre[m, 9])
        out[n, 0] = scale * _wrap_fast(r0)
        out[n, 1] = scale * (-r1 if pre[m, 14] != 0.0 else r1)
        out[n, 2] = scale * _wrap_fast(r2)
    return nl


@batch
def to_davenport(q, pre, extrinsic, scale, out):
    """Angles ``(..., 3)`` of unit ``q``; ``pre[m]`` holds what depends on the axes only
    (:func:`quatkit.euler.axes_terms`: the first axis n1, the middle one n2, c =
    n1 × n2, λ, the quaternion of λ about n2, the flip flag; in the order the extrinsic
    or intrinsic formula takes them), a batch of one broadcasts. By blocks, so that the
    three arc tangent passes vectorise. Returns the count of gimbal-locked elements
    (middle angle within 1e-7 of 0 or π, third angle set to zero)."""
    sa = _step(pre)
    total = out.shape[0]
    locked = 0
    for blk in prange((total + BLOCK - 1) // BLOCK):
        lo = blk * BLOCK
        locked += _davenport_block(
            q, pre, sa, extrinsic, scale, out, lo, min(total, lo + BLOCK) - lo
        )
    return locked


from_euler_c3 = batch(clone(from_euler, "c3", _C3=True))
from_euler = batch(from_euler)


def from_euler_kernel(rows, out):
    """``(kernel, result)`` for angle rows ``(n, k)`` and a C-contiguous ``(..., 4)``
    result: :data:`from_euler_c3` and the result's flat view for three C-contiguous angles
    a row, else :data:`from_euler` and its ``(n, 4)`` view (both layers call this, so
    one specialisation of each serves both)."""
    if rows.shape[1] == 3 and rows.flags.c_contiguous:
        return from_euler_c3, out.reshape(-1)
    return from_euler, out.reshape(-1, 4)

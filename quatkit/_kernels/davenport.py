"""Davenport angles: rotations about three arbitrary axes, consecutive ones orthogonal
(Davenport, "Rotations about nonorthogonal axes", AIAA J. 11, 1973; the inverse as in
Bernardes & Viollet, "Quaternion to Euler angles conversion: a direct, general and
computationally efficient method", PLoS ONE 17(11), 2022, the method scipy uses)."""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from ._jit import batch, inline, scalar
from ._layout import row_step as _step
from ._mathfn import atan2_into, sincos
from ._scalar import qmul
from ._store import BLOCK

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
def _wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@inline
def _wrap_fast(a):
    """``_wrap(a)`` with the same bits, without the modulo for ``a`` in range (the modulo
    of a value in ``[0, 2π)`` is that value)."""
    y = a + math.pi
    if y >= 0.0 and y < 2.0 * math.pi:
        return y - math.pi
    return _wrap(a)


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
    (:func:`quatkit._davenport.axes_terms`: the first axis n1, the middle one n2, c =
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

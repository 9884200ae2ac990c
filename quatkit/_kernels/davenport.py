"""Davenport angles: rotations about three arbitrary axes, consecutive ones orthogonal
(Davenport, "Rotations about nonorthogonal axes", AIAA J. 11, 1973; the inverse as in
Bernardes & Viollet, "Quaternion to Euler angles conversion: a direct, general and
computationally efficient method", PLoS ONE 17(11), 2022, the method scipy uses)."""

from __future__ import annotations

import math

from numba import prange

from ._jit import batch, inline
from ._layout import row_step as _step
from ._mathfn import atan2, sincos
from ._scalar import qmul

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


@batch
def to_davenport(q, axes, extrinsic, scale, out):
    """Angles ``(..., 3)`` of unit ``q`` about the unit ``axes[n]`` (3×3, rows the axes;
    a batch of one broadcasts). Returns the count of gimbal-locked elements (middle angle
    within 1e-7 of 0 or π, third angle set to zero)."""
    sa = _step(axes)
    locked = 0
    for n in prange(out.shape[0]):
        m = n * sa
        if extrinsic:
            n1 = (axes[m, 0, 0], axes[m, 0, 1], axes[m, 0, 2])
            n3 = (axes[m, 2, 0], axes[m, 2, 1], axes[m, 2, 2])
        else:
            n1 = (axes[m, 2, 0], axes[m, 2, 1], axes[m, 2, 2])
            n3 = (axes[m, 0, 0], axes[m, 0, 1], axes[m, 0, 2])
        n2 = (axes[m, 1, 0], axes[m, 1, 1], axes[m, 1, 2])
        c = (
            n1[1] * n2[2] - n1[2] * n2[1],
            n1[2] * n2[0] - n1[0] * n2[2],
            n1[0] * n2[1] - n1[1] * n2[0],
        )
        lam = atan2(
            n3[0] * c[0] + n3[1] * c[1] + n3[2] * c[2],
            n3[0] * n1[0] + n3[1] * n1[1] + n3[2] * n1[2],
        )
        flip = lam < 0.0
        if flip:
            n2 = (-n2[0], -n2[1], -n2[2])
            c = (-c[0], -c[1], -c[2])
            lam = -lam
        sl, cl = sincos(0.5 * lam)
        t = qmul((sl * n2[0], sl * n2[1], sl * n2[2], cl), (q[n, 0], q[n, 1], q[n, 2], q[n, 3]))
        a = t[3]
        b = t[0] * n1[0] + t[1] * n1[1] + t[2] * n1[2]
        cc = t[0] * n2[0] + t[1] * n2[1] + t[2] * n2[2]
        d = t[0] * c[0] + t[1] * c[1] + t[2] * c[2]
        half_sum = atan2(b, a)
        half_diff = atan2(d, cc)
        mid = 2.0 * atan2(math.hypot(cc, d), math.hypot(a, b))
        case1 = abs(mid) <= _EPS
        case2 = abs(mid - math.pi) <= _EPS
        # scipy's _get_angles for an asymmetric sequence: angles[first], mid, [third]
        r0 = 2.0 * half_sum if case1 else 2.0 * half_diff * (-1.0 if extrinsic else 1.0)
        r2 = 0.0
        if case1 or case2:
            locked += 1
        elif extrinsic:
            r0, r2 = half_sum - half_diff, half_sum + half_diff
        else:
            r0, r2 = half_sum + half_diff, half_sum - half_diff
        r1 = _wrap(mid - lam)
        out[n, 0] = scale * _wrap(r0)
        out[n, 1] = scale * (-r1 if flip else r1)
        out[n, 2] = scale * _wrap(r2)
    return locked

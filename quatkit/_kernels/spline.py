"""Evaluation of a rotation spline: a cubic in rotation-vector space per interval.

On interval ``k`` (``times[k] <= x < times[k+1]``, the first and last intervals extended
outwards) the rotation is ``keys[k] ⊗ exp(p_k(x − times[k]))`` with ``p_k`` a cubic whose
coefficients ``c[k, 0..3]`` (highest power first, 3-vectors) come from the spline fit;
the angular rate and acceleration follow from ``p``, ``p'`` and ``p''`` by the formulas of
"Smooth Attitude Interpolation" (N. Mayorov, the reference of scipy's
``RotationSpline``), with the same series below ``θ = 1e-4``.

Sample times are walked in blocks: each block finds the interval of its first sample by
bisection and steps forward from there, so sorted samples cost no search; a sample that
lies behind, or further ahead than a few intervals, is bisected again.
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from ._jit import batch, scalar
from ._mathfn import SINCOS_MAX, sincos, sincos_fast
from ._scalar import qmul

_BLOCK = 2048
_WALK = 8


@scalar
def _bisect(times, x):
    """Largest ``k`` in ``[0, len(times) − 2]`` with ``times[k] <= x`` (0 below the
    first time, the last interval for NaN)."""
    nseg = times.shape[0] - 1
    if not (x >= times[0]):
        return 0 if x < times[0] else nseg - 1
    lo = 0
    hi = nseg - 1
    while lo < hi:
        mid = (lo + hi + 1) >> 1
        if times[mid] <= x:
            lo = mid
        else:
            hi = mid - 1
    return lo


@scalar
def _locate(times, x, k):
    """The interval of ``x``, starting the search from interval ``k``."""
    nseg = times.shape[0] - 1
    if x >= times[k] or k == 0:
        for _ in range(_WALK):
            if k == nseg - 1 or x < times[k + 1]:
                return k
            k += 1
    return _bisect(times, x)


@scalar
def _poly(c, k, j, s, order):
    """Component ``j`` of ``p_k``'s derivative of ``order`` at ``s``, summed in the
    order scipy's ``PPoly`` sums."""
    if order == 0:
        return c[k, 3, j] + c[k, 2, j] * s + c[k, 1, j] * (s * s) + c[k, 0, j] * (s * s * s)
    if order == 1:
        return c[k, 2, j] + c[k, 1, j] * s * 2.0 + c[k, 0, j] * (s * s) * 3.0
    return c[k, 1, j] * 2.0 + c[k, 0, j] * s * 6.0


@scalar
def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@scalar
def _rate(r, rd):
    """Angular rate ``(I − k1 S + k2 S²) ṙ`` for rotation vector ``r``."""
    th = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    if th > 1e-4:
        s, c = sincos(th)
        k1 = (1.0 - c) / th**2
        k2 = (th - s) / th**3
    else:
        k1 = 0.5 - th**2 / 24.0
        k2 = 1.0 / 6.0 - th**2 / 120.0
    c1 = _cross(r, rd)
    c2 = _cross(r, c1)
    return (rd[0] - k1 * c1[0] + k2 * c2[0], rd[1] - k1 * c1[1] + k2 * c2[1],
            rd[2] - k1 * c1[2] + k2 * c2[2])  # fmt: skip


@scalar
def _accel_nonlinear(r, rd):
    """The term of the angular acceleration that is quadratic in ``ṙ``."""
    th = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    dp = r[0] * rd[0] + r[1] * rd[1] + r[2] * rd[2]
    cp = _cross(r, rd)
    ccp = _cross(r, cp)
    dccp = _cross(rd, cp)
    if th > 1e-4:
        s, c = sincos(th)
        k1 = (-th * s - 2.0 * (c - 1.0)) / th**4
        k2 = (-2.0 * th + 3.0 * s - th * c) / th**5
        k3 = (th - s) / th**3
    else:
        k1 = 1.0 / 12.0 - th**2 / 180.0
        k2 = -1.0 / 60.0 + th**2 / 12604.0
        k3 = 1.0 / 6.0 - th**2 / 120.0
    return (dp * (k1 * cp[0] + k2 * ccp[0]) + k3 * dccp[0],
            dp * (k1 * cp[1] + k2 * ccp[1]) + k3 * dccp[1],
            dp * (k1 * cp[2] + k2 * ccp[2]) + k3 * dccp[2])  # fmt: skip


@scalar
def _from_rotvec(r):
    th = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    sh, ch = sincos(0.5 * th)
    if th <= 1e-3:
        t2 = th * th
        k = 0.5 - t2 / 48.0 + t2 * t2 / 3840.0
    else:
        k = sh / th
    return (k * r[0], k * r[1], k * r[2], ch)


@scalar
def _rotations_block(times, c, keys, x, out, lo, hi, r, kq):
    """Order 0 for samples ``lo .. hi``: a scalar pass locates each sample and evaluates
    its cubic into ``r`` and its key into ``kq``; a second pass, branch-free over those
    contiguous buffers so that it vectorises, makes ``kq ⊗ exp(r)``."""
    k = _bisect(times, x[lo])
    bad = 0
    for i in range(lo, hi):
        xi = x[i]
        if not (xi - xi == 0.0):
            bad += 1
        k = _locate(times, xi, k)
        s = xi - times[k]
        j = i - lo
        r[j, 0] = _poly(c, k, 0, s, 0)
        r[j, 1] = _poly(c, k, 1, s, 0)
        r[j, 2] = _poly(c, k, 2, s, 0)
        kq[j, 0] = keys[k, 0]
        kq[j, 1] = keys[k, 1]
        kq[j, 2] = keys[k, 2]
        kq[j, 3] = keys[k, 3]
    far = 0
    for j in range(hi - lo):
        a = (r[j, 0], r[j, 1], r[j, 2])
        th = math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
        sh, ch = sincos_fast(0.5 * th)
        far += 1 if 0.5 * th > SINCOS_MAX else 0
        t2 = th * th
        # sin(θ/2)/θ by its series below 1e-3, as scipy's from_rotvec
        k2 = 0.5 - t2 / 48.0 + t2 * t2 / 3840.0 if th <= 1e-3 else sh / th
        bx, by, bz, bw = k2 * a[0], k2 * a[1], k2 * a[2], ch
        ax, ay, az, aw = kq[j, 0], kq[j, 1], kq[j, 2], kq[j, 3]
        # the Hamilton product written out: a call would stop the loop vectorising
        i = lo + j
        out[i, 0] = aw * bx + ax * bw + ay * bz - az * by
        out[i, 1] = aw * by - ax * bz + ay * bw + az * bx
        out[i, 2] = aw * bz + ax * by - ay * bx + az * bw
        out[i, 3] = aw * bw - ax * bx - ay * by - az * bz
    if far:  # rotation angles beyond the fast reduction: exact again, one by one
        for j in range(hi - lo):
            a = (r[j, 0], r[j, 1], r[j, 2])
            th = math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
            if 0.5 * th > SINCOS_MAX:
                p = qmul((kq[j, 0], kq[j, 1], kq[j, 2], kq[j, 3]), _from_rotvec(a))
                for m in range(4):
                    out[lo + j, m] = p[m]
    return bad


@batch
def evaluate(times, c, keys, x, order, out):
    """Spline values at the sample times ``x``: rotations ``(n, 4)`` for ``order`` 0,
    angular rates (1) or accelerations (2) ``(n, 3)``. ``c`` has shape
    ``(len(times) − 1, 4, 3)``. Returns the count of non-finite sample times."""
    total = x.shape[0]
    bad = 0
    for blk in prange((total + _BLOCK - 1) // _BLOCK):
        lo = blk * _BLOCK
        hi = min(total, lo + _BLOCK)
        if order == 0:
            r = np.empty((_BLOCK, 3))
            kq = np.empty((_BLOCK, 4))
            bad += _rotations_block(times, c, keys, x, out, lo, hi, r, kq)
            continue
        k = _bisect(times, x[lo])
        nb = 0
        for i in range(lo, hi):
            xi = x[i]
            if not (xi - xi == 0.0):
                nb += 1
            k = _locate(times, xi, k)
            s = xi - times[k]
            r0 = (_poly(c, k, 0, s, 0), _poly(c, k, 1, s, 0), _poly(c, k, 2, s, 0))
            rd = (_poly(c, k, 0, s, 1), _poly(c, k, 1, s, 1), _poly(c, k, 2, s, 1))
            if order == 1:
                w = _rate(r0, rd)
            else:
                rdd = (_poly(c, k, 0, s, 2), _poly(c, k, 1, s, 2), _poly(c, k, 2, s, 2))
                a = _rate(r0, rdd)
                b = _accel_nonlinear(r0, rd)
                w = (a[0] + b[0], a[1] + b[1], a[2] + b[2])
            out[i, 0] = w[0]
            out[i, 1] = w[1]
            out[i, 2] = w[2]
        bad += nb
    return bad

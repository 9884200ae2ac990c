"""Evaluation of a rotation spline: a cubic in rotation-vector space per interval.

On interval ``k`` (``times[k] <= x < times[k+1]``, the first and last intervals extended
outwards) the rotation is ``keys[k] ⊗ exp(p_k(x − times[k]))`` with ``p_k`` a cubic whose
coefficients ``c[k, 0..3]`` (highest power first, 3-vectors) come from the spline fit;
the angular rate and acceleration follow from ``p``, ``p'`` and ``p''`` by the formulas of
"Smooth Attitude Interpolation" (N. Mayorov, the reference of scipy's
``RotationSpline``), with the same series below ``θ = 1e-4``.

Sample times are walked in blocks: each block finds the interval of its first sample by
bisection and steps forward from there, so sorted samples cost no search; a sample that
lies behind, or further ahead than a few intervals, is bisected again. Rotations are
made per block in passes that vectorise: rotation vectors by runs of samples in one
interval, then sines and cosines of all half angles, then the products with the keys.
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from .._jit import batch, scalar
from .._mathfn import sincos, sincos_into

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
def _rotvec_run(c, k, tk, x, i0, i1, r, j0):
    """Rotation vectors ``p_k(x − tk)`` of the samples ``i0 .. i1`` (all in interval
    ``k``) into ``r[:, j0 ...]``: the coefficients are constants here, so the loop
    vectorises. Summed as scipy's ``PPoly`` sums: ``c3 + c2 s + c1 s² + c0 s³``."""
    a0, a1, a2 = c[k, 0, 0], c[k, 0, 1], c[k, 0, 2]
    b0, b1, b2 = c[k, 1, 0], c[k, 1, 1], c[k, 1, 2]
    d0, d1, d2 = c[k, 2, 0], c[k, 2, 1], c[k, 2, 2]
    e0, e1, e2 = c[k, 3, 0], c[k, 3, 1], c[k, 3, 2]
    for i in range(i0, i1):
        s = x[i] - tk
        s2 = s * s
        s3 = s2 * s
        j = j0 + i - i0
        r[0, j] = e0 + d0 * s + b0 * s2 + a0 * s3
        r[1, j] = e1 + d1 * s + b1 * s2 + a1 * s3
        r[2, j] = e2 + d2 * s + b2 * s2 + a2 * s3


@scalar
def _rotations_block(times, c, keys, x, out, lo, hi, r, kk, h, sn, cs):
    """Order 0 for samples ``lo .. hi``: rotation vectors by runs of consecutive samples
    that share an interval (one run per interval for sorted samples), then the half
    angles' sines and cosines in one vectorised pass (:func:`sincos_into`), then
    ``keys[k] ⊗ exp(r)``. ``r`` (3, B), ``kk`` (B,) int, ``h``, ``sn``, ``cs`` (B,) are
    scratch. Returns the count of non-finite samples."""
    nseg = times.shape[0] - 1
    m = hi - lo
    k = _bisect(times, x[lo])
    i = lo
    while i < hi:
        k = _locate(times, x[i], k)
        below = -math.inf if k == 0 else times[k]
        above = math.inf if k == nseg - 1 else times[k + 1]
        j = i + 1
        while j < hi and x[j] >= below and x[j] < above:
            j += 1
        _rotvec_run(c, k, times[k], x, i, j, r, i - lo)
        for n in range(i - lo, j - lo):
            kk[n] = k
        i = j
    bad = 0
    for j in range(m):
        th = math.sqrt(r[0, j] * r[0, j] + r[1, j] * r[1, j] + r[2, j] * r[2, j])
        bad += 0 if th - th == 0.0 else 1
        h[j] = 0.5 * th
    sincos_into(h[:m], sn[:m], cs[:m])
    for j in range(m):
        th = 2.0 * h[j]
        t2 = th * th
        # sin(θ/2)/θ by its series below 1e-3, as scipy's from_rotvec
        f = 0.5 - t2 / 48.0 + t2 * t2 / 3840.0 if th <= 1e-3 else sn[j] / th
        bx, by, bz, bw = f * r[0, j], f * r[1, j], f * r[2, j], cs[j]
        q = kk[j]
        ax, ay, az, aw = keys[q, 0], keys[q, 1], keys[q, 2], keys[q, 3]
        i = lo + j
        out[i, 0] = aw * bx + ax * bw + ay * bz - az * by
        out[i, 1] = aw * by - ax * bz + ay * bw + az * bx
        out[i, 2] = aw * bz + ax * by - ay * bx + az * bw
        out[i, 3] = aw * bw - ax * bx - ay * by - az * bz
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
            r = np.empty((3, _BLOCK))
            kk = np.empty(_BLOCK, np.int64)
            h = np.empty(_BLOCK)
            sn = np.empty(_BLOCK)
            cs = np.empty(_BLOCK)
            bad += _rotations_block(times, c, keys, x, out, lo, hi, r, kk, h, sn, cs)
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

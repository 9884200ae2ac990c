"""Batch loops for the scipy-compatible layer (:mod:`quatkit.scipy`).

They follow scipy's NaN semantics: nothing is refused here. Loops that must report
something to the caller return a count; the caller decides what it means.
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from .._jit import batch, flat_twin, inline, scalar, serial
from .._layout import row_step as _step
from .._mathfn import atan2, atan2_into, sincos, sincos_into
from .._scalar import qmul, qrotate
from .._store import BLOCK, fence, put


@inline
def compose_unit(p, q):
    """``normalise(p ⊗ q)`` with scipy's order of operations (``w q_v + w' p_v + p_v ×
    q_v``, then a division by the norm), so that products agree with scipy's bits in most
    cases: ``r.inv() * r`` comes out as the exact identity, as scipy's."""
    px, py, pz, pw = p[0], p[1], p[2], p[3]
    qx, qy, qz, qw = q[0], q[1], q[2], q[3]
    x = pw * qx + qw * px + (py * qz - pz * qy)
    y = pw * qy + qw * py + (pz * qx - px * qz)
    z = pw * qz + qw * pz + (px * qy - py * qx)
    w = pw * qw - px * qx - py * qy - pz * qz
    n = math.sqrt(x * x + y * y + z * z + w * w)
    return x / n, y / n, z / n, w / n


@batch
def normalize_rows(a, out):
    """``out[i] = a[i] / ‖a[i]‖``; returns how many rows have no positive norm (zero or
    NaN: scipy's "zero norm" error). Rows with an infinite component become NaN."""
    bad = 0
    for i in prange(out.shape[0]):
        x, y, z, w = a[i, 0], a[i, 1], a[i, 2], a[i, 3]
        n = math.sqrt(x * x + y * y + z * z + w * w)
        if not n > 0.0:
            bad += 1
        out[i, 0] = x / n
        out[i, 1] = y / n
        out[i, 2] = z / n
        out[i, 3] = w / n
    return bad


@batch
def compose(a, b, out, stream):
    """``out[n] = normalise(a[n] ⊗ b[n])`` (scipy's ``Ra * Rb`` renormalises its product);
    ``a`` or ``b`` may be a batch of one (broadcast)."""
    sa, sb = _step(a), _step(b)
    total = out.shape[0]
    for blk in prange((total + BLOCK - 1) // BLOCK):
        for n in range(blk * BLOCK, min(total, (blk + 1) * BLOCK)):
            i, j = n * sa, n * sb
            r = compose_unit(
                (a[i, 0], a[i, 1], a[i, 2], a[i, 3]), (b[j, 0], b[j, 1], b[j, 2], b[j, 3])
            )
            put(out, (n, 0), r[0], stream)
            put(out, (n, 1), r[1], stream)
            put(out, (n, 2), r[2], stream)
            put(out, (n, 3), r[3], stream)
        fence(stream)
    return 0


@serial
def rotate1(q, v, out, sign):
    """One vector by one unit quaternion, 1-D arrays (the one-element ``apply``)."""
    r = qrotate((q[0], q[1], q[2], sign * q[3]), (v[0], v[1], v[2]))
    out[0] = r[0]
    out[1] = r[1]
    out[2] = r[2]


@batch
def magnitude(q, out):
    """``out[i] = 2 atan2(‖v‖, |w|)`` as scipy's ``magnitude``, by blocks so that the
    arc tangent pass vectorises."""
    total = out.shape[0]
    for blk in prange((total + BLOCK - 1) // BLOCK):
        lo = blk * BLOCK
        hi = min(total, lo + BLOCK)
        ys = np.empty(hi - lo)
        xs = np.empty(hi - lo)
        for i in range(lo, hi):
            x, y, z = q[i, 0], q[i, 1], q[i, 2]
            ys[i - lo] = math.sqrt(x * x + y * y + z * z)
            xs[i - lo] = abs(q[i, 3])
        o = out[lo:hi]
        atan2_into(ys, xs, o)
        for i in range(hi - lo):
            o[i] = 2.0 * o[i]
    return 0


@batch
def inverse_unit(q, out):
    """scipy's ``inv``: ``(−x, −y, −z, w)`` (unit quaternions)."""
    total = out.shape[0]
    for i in prange(total):
        out[i, 0] = -q[i, 0]
        out[i, 1] = -q[i, 1]
        out[i, 2] = -q[i, 2]
        out[i, 3] = q[i, 3]
    return 0


@scalar
def _slerp_block(times, keys, rotvecs, table, inv_h, t, out, lo, m):
    """Elements ``lo .. lo + m`` of :func:`slerp_keys`: segment search, then the sines
    and cosines as one vectorised pass, then the products."""
    nk = times.shape[0]
    t0 = times[0]
    t1 = times[nk - 1]
    nb = table.shape[0] - 1
    seg = np.empty(m, np.int64)
    al = np.empty(m)
    half = np.empty(m)
    sn = np.empty(m)
    cs = np.empty(m)
    bad = 0
    for j in range(m):
        x = t[lo + j]
        if not (x >= t0 and x <= t1):
            bad += 1
            seg[j] = -1
            al[j] = 0.0
            half[j] = 0.0
            continue
        b = int((x - t0) * inv_h)
        c = table[min(max(b, 0), nb)]
        while c < nk and times[c] < x:
            c += 1
        while c > 0 and times[c - 1] >= x:
            c -= 1
        i = c - 1 if c > 0 else 0
        a = (x - times[i]) / (times[i + 1] - times[i])
        rx, ry, rz = a * rotvecs[i, 0], a * rotvecs[i, 1], a * rotvecs[i, 2]
        seg[j] = i
        al[j] = a
        half[j] = 0.5 * math.sqrt(rx * rx + ry * ry + rz * rz)
    sincos_into(half, sn, cs)
    for j in range(m):
        n = lo + j
        i = seg[j]
        if i < 0:
            out[n, 0] = math.nan
            out[n, 1] = math.nan
            out[n, 2] = math.nan
            out[n, 3] = math.nan
            continue
        a = al[j]
        rx, ry, rz = a * rotvecs[i, 0], a * rotvecs[i, 1], a * rotvecs[i, 2]
        th = 2.0 * half[j]
        if th <= 1e-3:
            t2 = th * th
            k = 0.5 - t2 / 48.0 + t2 * t2 / 3840.0
        else:
            k = sn[j] / th
        r = qmul((keys[i, 0], keys[i, 1], keys[i, 2], keys[i, 3]), (k * rx, k * ry, k * rz, cs[j]))
        s = 1.0 / math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2] + r[3] * r[3])
        out[n, 0] = r[0] * s
        out[n, 1] = r[1] * s
        out[n, 2] = r[2] * s
        out[n, 3] = r[3] * s
    return bad


@batch
def slerp_keys(times, keys, rotvecs, table, inv_h, t, out):
    """scipy's ``Slerp(times, keys)(t)``: for each ``t[n]`` the segment ``i`` with
    ``times[i] < t <= times[i+1]`` (``i = 0`` at ``times[0]``), then
    ``keys[i] ⊗ exp(α rotvecs[i] / 2)``, normalised, ``α`` the fraction of the segment.

    ``table[b]`` is how many key times lie below ``times[0] + b / inv_h``: the search
    starts there and steps to the exact count (``numpy.searchsorted(times, t)``), so a
    random ``t`` costs O(1) instead of a binary search's chain of cache misses. Returns
    how many ``t`` lie outside ``[times[0], times[-1]]`` (or are NaN); those get NaN."""
    total = out.shape[0]
    bad = 0
    for blk in prange((total + BLOCK - 1) // BLOCK):
        lo = blk * BLOCK
        bad += _slerp_block(
            times, keys, rotvecs, table, inv_h, t, out, lo, min(total, lo + BLOCK) - lo
        )
    return bad


@batch
def power_rotvec(q, out, n):
    """scipy's ``r ** n`` for ``n`` not in {-1, 0, 1}: ``from_rotvec(n · as_rotvec(q))``."""
    for i in prange(out.shape[0]):
        x, y, z, w = q[i, 0], q[i, 1], q[i, 2], q[i, 3]
        if w < 0.0:
            x, y, z, w = -x, -y, -z, -w
        r = math.sqrt(x * x + y * y + z * z)
        if r > 0.0:
            k = n * 2.0 * atan2(r, w) / r
        else:
            k = n * 2.0 / w
        vx, vy, vz = k * x, k * y, k * z
        th = math.sqrt(vx * vx + vy * vy + vz * vz)
        sh, ch = sincos(0.5 * th)
        if th <= 1e-3:
            t2 = th * th
            c = 0.5 - t2 / 48.0 + t2 * t2 / 3840.0
        else:
            c = sh / th
        out[i, 0] = c * vx
        out[i, 1] = c * vy
        out[i, 2] = c * vz
        out[i, 3] = ch
    return 0


@batch
def to_rotvec(q, out, scale):
    """scipy's ``as_rotvec`` formula (angle ``θ = 2 atan2(‖v‖, w)`` of the sign with
    ``w ≥ 0``, then ``θ / sin(θ/2)``, a series below 1e-3), so that results agree with
    scipy's to the last bit in most cases; by blocks, so that the arc tangent and the
    sine passes vectorise."""
    total = out.shape[0]
    for blk in prange((total + BLOCK - 1) // BLOCK):
        lo = blk * BLOCK
        hi = min(total, lo + BLOCK)
        m = hi - lo
        ys = np.empty(m)
        xs = np.empty(m)
        th = np.empty(m)
        sn = np.empty(m)
        cs = np.empty(m)
        for i in range(m):
            x, y, z, w = q[lo + i, 0], q[lo + i, 1], q[lo + i, 2], q[lo + i, 3]
            ys[i] = math.sqrt(x * x + y * y + z * z)
            xs[i] = abs(w)
        atan2_into(ys, xs, th)
        for i in range(m):
            th[i] = 2.0 * th[i]
            ys[i] = 0.5 * th[i]
        sincos_into(ys, sn, cs)
        for i in range(m):
            x, y, z, w = q[lo + i, 0], q[lo + i, 1], q[lo + i, 2], q[lo + i, 3]
            flip = w < 0.0 or (
                w == 0.0 and (x < 0.0 or (x == 0.0 and (y < 0.0 or (y == 0.0 and z < 0.0))))
            )
            t = th[i]
            t2 = t * t
            k = 2.0 + t2 / 12.0 + 7.0 * t2 * t2 / 2880.0 if t <= 1e-3 else t / sn[i]
            k = -scale * k if flip else scale * k
            out[lo + i, 0] = k * x
            out[lo + i, 1] = k * y
            out[lo + i, 2] = k * z
    return 0


@scalar
def _compose_block(af, bf, of, stream):
    """One block of :func:`compose_pairs`, indexed from 0 (so that LLVM vectorises)."""
    for n in range(of.shape[0] // 4):
        j = 4 * n
        r = compose_unit(
            (af[j], af[j + 1], af[j + 2], af[j + 3]), (bf[j], bf[j + 1], bf[j + 2], bf[j + 3])
        )
        put(of, j, r[0], stream)
        put(of, j + 1, r[1], stream)
        put(of, j + 2, r[2], stream)
        put(of, j + 3, r[3], stream)
    fence(stream)


@batch
def compose_pairs(af, bf, of, stream):
    """:func:`compose` of two batches of equal length given flat (``(4 n,)`` views of
    C-contiguous arrays) into a flat ``of``, by blocks."""
    total = of.shape[0] // 4
    for blk in prange((total + BLOCK - 1) // BLOCK):
        lo = blk * BLOCK
        hi = min(total, lo + BLOCK)
        _compose_block(af[4 * lo : 4 * hi], bf[4 * lo : 4 * hi], of[4 * lo : 4 * hi], stream)
    return 0


@scalar
def _matrix_block(qf, of, stream):
    """One block of :func:`to_matrix_unit`, indexed from 0 (so that LLVM vectorises)."""
    for n in range(qf.shape[0] // 4):
        i = 4 * n
        j = 9 * n
        x, y, z, w = qf[i], qf[i + 1], qf[i + 2], qf[i + 3]
        x2, y2, z2, w2 = x * x, y * y, z * z, w * w
        xy, zw, xz, yw, yz, xw = x * y, z * w, x * z, y * w, y * z, x * w
        put(of, j, x2 - y2 - z2 + w2, stream)
        put(of, j + 1, 2.0 * (xy - zw), stream)
        put(of, j + 2, 2.0 * (xz + yw), stream)
        put(of, j + 3, 2.0 * (xy + zw), stream)
        put(of, j + 4, -x2 + y2 - z2 + w2, stream)
        put(of, j + 5, 2.0 * (yz - xw), stream)
        put(of, j + 6, 2.0 * (xz - yw), stream)
        put(of, j + 7, 2.0 * (yz + xw), stream)
        put(of, j + 8, -x2 - y2 + z2 + w2, stream)
    fence(stream)


@batch
def to_matrix_unit(qf, of, stream):
    """scipy's ``as_matrix`` of unit quaternions (its formula, so its bits: no division
    by the norm), flat ``(4 n,)`` in, flat ``(9 n,)`` out, by blocks."""
    total = qf.shape[0] // 4
    for blk in prange((total + BLOCK - 1) // BLOCK):
        lo = blk * BLOCK
        hi = min(total, lo + BLOCK)
        _matrix_block(qf[4 * lo : 4 * hi], of[9 * lo : 9 * hi], stream)
    return 0


# kept beside :func:`compose` for the reason of :func:`quatkit._kernels.algebra.multiply_pairs`
flat_twin(compose, compose_pairs, streams=False)

"""Batch loops of the quaternion algebra. Each returns the number of bad elements it met
(non-finite input, or an input that cannot name a rotation); the public layer raises."""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from ._jit import REDO, batch, flat_twin, inline, scalar
from ._layout import batch_step, put4, put_quat, quat_count, quat_row, row4
from ._layout import row_step as _step
from ._mathfn import atan2_into, exp_into, log_into, sincos_into
from ._scalar import (
    finite4,
    pow2_scaled,
    qangle,
    qconj,
    qmul,
    tiny_square,
    tiny_vector,
    unit3_scaled,
    valid_rotation,
)
from ._store import BLOCK, fence, put

# Binary kernels broadcast an operand of batch length 1 against the other: its row step is
# 0, so one quaternion is read for every output row without being copied.


@batch
def multiply(a, b, out):
    sa, sb = _step(a), _step(b)
    bad = 0
    for n in prange(out.shape[0]):
        i, j = n * sa, n * sb
        p = row4(a, i)
        q = row4(b, j)
        if not (finite4(p) and finite4(q)):
            bad += 1
        r = qmul(p, q)
        put4(out, n, r)
    return bad


@scalar
def _multiply_block(af, bf, of, stream):
    """One block of :func:`multiply_pairs`, indexed from 0 (so that LLVM vectorises).
    The loop only ORs a flag (see :func:`_count_bad4`); bad rows are counted after it."""
    odd = False
    for n in range(of.shape[0] // 4):
        j = 4 * n
        p = (af[j], af[j + 1], af[j + 2], af[j + 3])
        q = (bf[j], bf[j + 1], bf[j + 2], bf[j + 3])
        odd = odd | (not finite4(p)) | (not finite4(q))
        r = qmul(p, q)
        put(of, j, r[0], stream)
        put(of, j + 1, r[1], stream)
        put(of, j + 2, r[2], stream)
        put(of, j + 3, r[3], stream)
    fence(stream)
    return _count_bad4(af, bf, 0.0) if odd else 0


@scalar
def _count_bad4(af, bf, lo):
    """The rows of the flat quaternions ``af`` (and ``bf``, unless it is None) that are
    not finite, or, with ``lo > 0``, whose squared norm is not in ``(0, inf)``. Counted
    here, after a block's loop has only ORed a flag: an integer count beside float32
    arithmetic halves the loop's vector width (``python benchmarks/bench_plainloop.py``,
    float32 rows)."""
    bad = 0
    for n in range(af.shape[0] // 4):
        j = 4 * n
        p = (af[j], af[j + 1], af[j + 2], af[j + 3])
        if lo > 0.0:
            n2 = p[0] * p[0] + p[1] * p[1] + p[2] * p[2] + p[3] * p[3]
            ok = (n2 > 0.0) & (n2 < math.inf)
        else:
            ok = finite4(p)
        if bf is not None:
            ok = ok & finite4((bf[j], bf[j + 1], bf[j + 2], bf[j + 3]))
        bad += 0 if ok else 1
    return bad


@batch
def multiply_pairs(af, bf, of, stream):
    """:func:`multiply` of two batches of equal length given flat (the ``(4 n,)`` views
    of C-contiguous arrays), into a flat C-contiguous ``of``, by blocks; ``stream`` as in
    :mod:`._store`.

    Kept beside :func:`multiply` (whose row steps serve broadcast operands, and which
    does not vectorise) because it is faster into a fresh result when it streams, and no
    faster with plain stores: ``pytest benchmarks/bench_core.py -k multiply`` and
    ``python benchmarks/bench_threshold.py --stream`` measure both (README,
    "Performance")."""
    total = of.shape[0] // 4
    bad = 0
    for blk in prange((total + BLOCK - 1) // BLOCK):
        lo = blk * BLOCK
        hi = min(total, lo + BLOCK)
        bad += _multiply_block(
            af[4 * lo : 4 * hi], bf[4 * lo : 4 * hi], of[4 * lo : 4 * hi], stream
        )
    return bad


# Flat from 64 rows on, with plain stores too: faster in cache on the Intel Xeon
# (AVX-512), as fast as the 2-D kernel on the AMD EPYC (AVX2), so it loses nowhere
# measured; below 64 rows the reshapes cost more than the vector loop saves
# (benchmarks/TUNING.md has the figures of both CPUs).
flat_twin(multiply, multiply_pairs, min_rows=64)


@batch
def conjugate(a, out):
    bad = 0
    for i in prange(out.shape[0]):
        p = row4(a, i)
        if not finite4(p):
            bad += 1
        r = qconj(p)
        put4(out, i, r)
    return bad


@batch
def inverse(a, out):
    bad = 0
    for i in prange(out.shape[0]):
        x, y, z, w = a[i, 0], a[i, 1], a[i, 2], a[i, 3]
        p = (x, y, z, w)
        if not valid_rotation(p):
            bad += 1
        n2 = x * x + y * y + z * z + w * w
        out[i, 0] = -x / n2
        out[i, 1] = -y / n2
        out[i, 2] = -z / n2
        out[i, 3] = w / n2
    return bad


# Flat forms of the element-wise unary kernels (see multiply_pairs): indexed from 0 over
# the (4 n,) views of C-contiguous batches, so that the loops vectorise, in float32 too
# (the 2-D loops stay scalar: `benchmarks/bench_plainloop.py` measured float32 no faster
# than float64 at 10**7). The same operations in the same order as the 2-D kernels, so
# the same bits.


@scalar
def _conjugate_block(af, of, stream):
    """One block of :func:`conjugate_pairs`, one component at a time: the sign by the
    component's place, the finiteness test per component (no test of whole rows, which
    needs shuffles across each row's lanes). 10**5 rows, 2 threads, AMD EPYC: 0.06
    against 0.08-0.10 ms by rows, 10**6 2.75 against 3.3-3.6 ms."""
    odd = False
    for j in range(of.shape[0]):
        v = af[j]
        odd = odd | (not (v - v == 0.0))
        put(of, j, v if (j & 3) == 3 else -v, stream)
    fence(stream)
    return _count_bad4(af, None, 0.0) if odd else 0


@batch
def conjugate_pairs(af, of, stream):
    """:func:`conjugate` of a full batch given flat."""
    total = of.shape[0] // 4
    bad = 0
    for blk in prange((total + BLOCK - 1) // BLOCK):
        lo = 4 * blk * BLOCK
        hi = 4 * min(total, blk * BLOCK + BLOCK)
        bad += _conjugate_block(af[lo:hi], of[lo:hi], stream)
    return bad


@scalar
def _inverse_block(af, of, stream):
    odd = False
    for n in range(of.shape[0] // 4):
        j = 4 * n
        x, y, z, w = af[j], af[j + 1], af[j + 2], af[j + 3]
        n2 = x * x + y * y + z * z + w * w
        odd = odd | (not ((n2 > 0.0) & (n2 < math.inf)))
        put(of, j, -x / n2, stream)
        put(of, j + 1, -y / n2, stream)
        put(of, j + 2, -z / n2, stream)
        put(of, j + 3, w / n2, stream)
    fence(stream)
    return _count_bad4(af, None, 1.0) if odd else 0


@batch
def inverse_pairs(af, of, stream):
    """:func:`inverse` of a full batch given flat."""
    total = of.shape[0] // 4
    bad = 0
    for blk in prange((total + BLOCK - 1) // BLOCK):
        lo = 4 * blk * BLOCK
        hi = 4 * min(total, blk * BLOCK + BLOCK)
        bad += _inverse_block(af[lo:hi], of[lo:hi], stream)
    return bad


@inline
def _unit4(x, y, z, w, n2):
    """``(x, y, z, w) / sqrt(n2)`` for a squared norm in range: float64 by one division
    and four products (within 1 ulp of dividing each component), float32 by four
    divisions in float32 (exact along one axis; with the squared norm's own roundings
    2.2 ulp at most measured, where a float32 reciprocal and products were 2.9)."""
    T = type(x)
    if T(1.0) + T(1e-10) == T(1.0):  # float32
        r = math.sqrt(n2)
        return x / r, y / r, z / r, w / r
    k = 1.0 / math.sqrt(n2)
    return x * k, y * k, z * k, w * k


@inline
def _far_norm(n2):
    """Whether a squared norm is outside the range :func:`_unit4` takes."""
    T = type(n2)
    return not ((n2 > T(1e-30)) & (n2 < T(1e30)))


@scalar
def _far_rows(af):
    """Whether a flat block holds a row whose squares under- or overflow."""
    far = False
    for n in range(af.shape[0] // 4):
        j = 4 * n
        x, y, z, w = af[j], af[j + 1], af[j + 2], af[j + 3]
        far = far | _far_norm(x * x + y * y + z * z + w * w)
    return far


@scalar
def _normalize_block(af, of, stream):
    """The common case in one vectorised pass: whether the block holds rows whose
    squares under- or overflow (flagged in the pass: LLVM would if-convert a loop that
    always ran), which :func:`normalize_pairs_redo` does again by the 2-D kernel's
    scaled path. In place, the rows are scanned first and such a block is not written:
    the pass would overwrite the input that path needs."""
    if af.ctypes.data == of.ctypes.data and _far_rows(af):
        return True
    far = False
    for n in range(of.shape[0] // 4):
        j = 4 * n
        x, y, z, w = af[j], af[j + 1], af[j + 2], af[j + 3]
        n2 = x * x + y * y + z * z + w * w
        far = far | _far_norm(n2)
        r = _unit4(x, y, z, w, n2)
        put(of, j, r[0], stream)
        put(of, j + 1, r[1], stream)
        put(of, j + 2, r[2], stream)
        put(of, j + 3, r[3], stream)
    fence(stream)
    return far


@batch
def normalize_pairs(af, of, stream):
    """:func:`normalize` of a full batch given flat: 0, or REDO when a block held rows
    left to :func:`normalize_pairs_redo` (see :class:`quatkit._kernels._jit.FlatTwin`)."""
    total = of.shape[0] // 4
    far = 0
    for blk in prange((total + BLOCK - 1) // BLOCK):
        lo = 4 * blk * BLOCK
        hi = 4 * min(total, blk * BLOCK + BLOCK)
        far += _normalize_block(af[lo:hi], of[lo:hi], stream)
    return REDO if far else 0


@batch
def normalize_pairs_redo(af, of, stream):
    """After :func:`normalize_pairs` returned REDO (same arguments): the blocks holding
    rows whose squares under- or overflow, by the 2-D kernel (its scaled path, row by
    row); the count of zero and non-finite rows. Compiled only by a process that meets
    such input: it was 0.5 of the 1.6 s of a first normalize (AMD EPYC, Zen 3, cold
    cache)."""
    total = of.shape[0] // 4
    bad = 0
    for blk in prange((total + BLOCK - 1) // BLOCK):
        lo = 4 * blk * BLOCK
        hi = 4 * min(total, blk * BLOCK + BLOCK)
        a = af[lo:hi]
        if _far_rows(a):
            m = (hi - lo) // 4
            bad += _normalize_rows(a.reshape(m, 4), of[lo:hi].reshape(m, 4))
    return bad


@batch
def norm(a, out):
    bad = 0
    for i in prange(out.shape[0]):
        x, y, z, w = a[i, 0], a[i, 1], a[i, 2], a[i, 3]
        if not finite4((x, y, z, w)):
            bad += 1
        # hypot-style scaling is not needed: squares of finite float64 quaternion
        # components overflow only beyond 1e154, which the public layer reports.
        out[i] = math.sqrt(x * x + y * y + z * z + w * w)
    return bad


@batch
def normalize(a, out):
    bad = 0
    for i in prange(out.shape[0]):
        x, y, z, w = a[i, 0], a[i, 1], a[i, 2], a[i, 3]
        n2 = x * x + y * y + z * z + w * w
        if _far_norm(n2):
            # squares that under- or overflow (a norm of 1e-200 or 1e200): divide by the
            # largest component first; only zero and non-finite input is refused
            s = pow2_scaled((x, y, z, w))
            if not valid_rotation(s):
                bad += 1
            k64 = 1.0 / math.sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2] + s[3] * s[3])
            out[i, 0] = s[0] * k64
            out[i, 1] = s[1] * k64
            out[i, 2] = s[2] * k64
            out[i, 3] = s[3] * k64
            continue
        r = _unit4(x, y, z, w, n2)
        out[i, 0] = r[0]
        out[i, 1] = r[1]
        out[i, 2] = r[2]
        out[i, 3] = r[3]
    return bad


_normalize_rows = normalize.serial  # the scaled path of normalize_pairs_redo

# flat from 64 rows on, as multiply
flat_twin(conjugate, conjugate_pairs, min_rows=64)
flat_twin(inverse, inverse_pairs, min_rows=64)
flat_twin(normalize, normalize_pairs, min_rows=64, redo=normalize_pairs_redo)


@batch
def dot(a, b, out):
    sa, sb = _step(a), _step(b)
    bad = 0
    for n in prange(out.shape[0]):
        i, j = n * sa, n * sb
        p = row4(a, i)
        q = row4(b, j)
        if not (finite4(p) and finite4(q)):
            bad += 1
        out[n] = p[0] * q[0] + p[1] * q[1] + p[2] * q[2] + p[3] * q[3]
    return bad


# exp and log by blocks, as the conversions in _kernels/rotation.py: the sine and cosine
# and the exponential (exp) or the arc tangent and the logarithm (log) of a whole block,
# each in one vectorised pass of ``sincos_into`` / ``exp_into`` / ``atan2_into`` /
# ``log_into`` (within 1 ulp, as the C library), the rest per row with selects. The same
# formulas as ``qexp`` / ``qlog``; float32 rows get their exponential and logarithm in
# float64. Each body serves a 2-D batch and, as its own flat twin, the flat view of a
# full C-contiguous one (``quat_row`` / ``put_quat``), where the per-row passes
# vectorise too.
_BLOCK = 1024


@batch
def exp(a, out):
    n = quat_count(out)
    bad = 0
    for blk in prange((n + _BLOCK - 1) // _BLOCK):
        lo = blk * _BLOCK
        m = min(_BLOCK, n - lo)
        h = np.empty(m)
        sn = np.empty(m)
        cs = np.empty(m)
        ws = np.empty(m)
        ex = np.empty(m)
        nb = 0
        for i in range(m):
            x, y, z, w = quat_row(a, lo + i)
            nb += 0 if (x - x) + (y - y) + (z - z) + (w - w) == 0.0 else 1
            h[i] = math.sqrt(x * x + y * y + z * z)
            ws[i] = w
        sincos_into(h, sn, cs)
        exp_into(ws, ex)
        for i in range(m):
            x, y, z, w = quat_row(a, lo + i)
            r = h[i]
            e = ex[i]
            # sin(r)/r by its series: exact to rounding for r < 1e-4 (next term r⁶/5040)
            r2 = r * r
            k = 1.0 - r2 / 6.0 + r2 * r2 / 120.0 if r < 1e-4 else sn[i] / r
            ek = e * k
            put_quat(out, lo + i, ek * x, ek * y, ek * z, e * cs[i])
        bad += nb
    return bad


flat_twin(exp, exp, min_rows=64, streams=False)


@batch
def log(a, out):
    """``(u/‖u‖ · atan2(‖u‖, w), ln‖a‖)``; the x axis for a negative real quaternion."""
    n = quat_count(out)
    bad = 0
    for blk in prange((n + _BLOCK - 1) // _BLOCK):
        lo = blk * _BLOCK
        m = min(_BLOCK, n - lo)
        ys = np.empty(m)
        xs = np.empty(m)
        at = np.empty(m)
        nm = np.empty(m)
        lg = np.empty(m)
        nb = 0
        nt = 0  # rows whose vector part may need the scaled path
        for i in range(m):
            x, y, z, w = quat_row(a, lo + i)
            n2 = x * x + y * y + z * z + w * w
            nb += 0 if (n2 > 0.0) & (n2 < math.inf) else 1
            nt += 1 if tiny_square(x * x + y * y + z * z) else 0
            ys[i] = math.sqrt(x * x + y * y + z * z)
            xs[i] = w
            nm[i] = math.sqrt((x * x + y * y + z * z) + w * w)
        atan2_into(ys, xs, at)
        log_into(nm, lg)
        for i in range(m):
            x, y, z, w = quat_row(a, lo + i)
            r = ys[i]
            zero = r == 0.0
            k = at[i] / (1.0 if zero else r)
            l0 = (math.pi if w < 0.0 else 0.0) if zero else k * x
            put_quat(out, lo + i, l0, 0.0 if zero else k * y, 0.0 if zero else k * z, lg[i])
        if nt:  # vector parts whose squares lost precision, again from scaled components
            for i in range(m):
                x, y, z, w = quat_row(a, lo + i)
                if tiny_vector(x * x + y * y + z * z, x, y, z):
                    r, ux, uy, uz = unit3_scaled(x, y, z)
                    th = math.atan2(r, w)
                    put_quat(out, lo + i, th * ux, th * uy, th * uz, lg[i])
        bad += nb
    return bad


flat_twin(log, log, min_rows=64, streams=False)


@batch
def power(a, t, out):
    """``exp(t log a)`` by blocks, with the arc tangents and logarithms of :func:`log`,
    then the sines, cosines and exponentials, each in one vectorised pass.

    With r = ‖u‖ and θ = atan2(r, w), t log a = (t θ/r · u, t ln‖a‖), whose vector part
    has the norm |t| θ: so a^t = e^(t ln‖a‖) (sin(|t| θ) sgn(t)/r · u, cos(|t| θ)),
    without the norm of t log a recomputed and without sin φ/φ (fewer roundings than
    ``qpow``); a real a < 0 takes the x axis, as :func:`log`.
    """
    sa, st = batch_step(a, a), batch_step(a, t)
    n = quat_count(out)
    bad = 0
    for blk in prange((n + _BLOCK - 1) // _BLOCK):
        lo = blk * _BLOCK
        m = min(_BLOCK, n - lo)
        ys = np.empty(m)
        xs = np.empty(m)
        at = np.empty(m)
        nm = np.empty(m)
        lg = np.empty(m)
        nb = 0
        nt = 0  # rows whose vector part may need the scaled path
        for i in range(m):
            x, y, z, w = quat_row(a, (lo + i) * sa)
            ti = t[(lo + i) * st]
            n2 = x * x + y * y + z * z + w * w
            nb += 0 if (n2 > 0.0) & (n2 < math.inf) & (ti - ti == 0.0) else 1
            nt += 1 if tiny_square(x * x + y * y + z * z) else 0
            ys[i] = math.sqrt(x * x + y * y + z * z)
            xs[i] = w
            nm[i] = math.sqrt((x * x + y * y + z * z) + w * w)
        atan2_into(ys, xs, at)
        log_into(nm, lg)
        for i in range(m):
            ti = t[(lo + i) * st]
            nm[i] = ti * lg[i]  # t ln‖a‖
            at[i] = abs(ti) * at[i]  # |t| θ
        sincos_into(at, xs, lg)  # sin into xs, cos into lg
        exp_into(nm, at)
        for i in range(m):
            x, y, z, w = quat_row(a, (lo + i) * sa)
            r = ys[i]
            zero = r == 0.0
            e = at[i]
            c = (e * xs[i]) * math.copysign(1.0, t[(lo + i) * st]) / (1.0 if zero else r)
            c0 = (c if w < 0.0 else 0.0) if zero else c * x
            put_quat(out, lo + i, c0, 0.0 if zero else c * y, 0.0 if zero else c * z, e * lg[i])
        if nt:  # as in log
            for i in range(m):
                x, y, z, w = quat_row(a, (lo + i) * sa)
                if tiny_vector(x * x + y * y + z * z, x, y, z):
                    ti = t[(lo + i) * st]
                    r, ux, uy, uz = unit3_scaled(x, y, z)
                    ph = abs(ti) * math.atan2(r, w)
                    e = at[i]
                    c = e * math.sin(ph) * math.copysign(1.0, ti)
                    put_quat(out, lo + i, c * ux, c * uy, c * uz, e * math.cos(ph))
        bad += nb
    return bad


flat_twin(power, power, min_rows=64, streams=False)


@batch
def angle(a, out):
    bad = 0
    for i in prange(out.shape[0]):
        p = pow2_scaled(row4(a, i))  # any norm but 0 and inf
        if not valid_rotation(p):
            bad += 1
        out[i] = qangle(p)
    return bad


@batch
def angle_between(a, b, out):
    sa, sb = _step(a), _step(b)
    bad = 0
    for n in prange(out.shape[0]):
        i, j = n * sa, n * sb
        p = pow2_scaled(row4(a, i))  # any norm but 0 and inf
        q = pow2_scaled(row4(b, j))
        if not (valid_rotation(p) and valid_rotation(q)):
            bad += 1
        out[n] = qangle(qmul(qconj(p), q))
    return bad


@batch
def canonical(a, out):
    """Flip to ``w > 0``; ties broken on x, then y, then z, as scipy does."""
    bad = 0
    for i in prange(out.shape[0]):
        x, y, z, w = a[i, 0], a[i, 1], a[i, 2], a[i, 3]
        if not finite4((x, y, z, w)):
            bad += 1
        flip = w < 0 or (w == 0 and (x < 0 or (x == 0 and (y < 0 or (y == 0 and z < 0)))))
        s = -1.0 if flip else 1.0
        out[i, 0] = s * x
        out[i, 1] = s * y
        out[i, 2] = s * z
        out[i, 3] = s * w
    return bad


# ---------------------------------------------------------------- mean of rotations
# The weighted sum of outer products ``Σ wᵢ qᵢ qᵢᵀ`` behind the chordal L2 mean of
# rotations (Markley, Cheng, Crassidis & Oshman, "Averaging quaternions", J. Guidance
# 30(4), 2007): the mean is the eigenvector of its largest eigenvalue.
# Elements per partial sum: the partial sums are added in Python (pairwise by NumPy).
MEAN_CHUNK = 1 << 14


@batch
def outer_sums(q, w, weighted, part):
    """``part[g, c]`` = the 10 distinct entries (xx, xy, xz, xw, yy, yz, yw, zz, zw, ww)
    of ``Σ w q qᵀ`` over chunk ``c`` of group ``g``: ``q`` is ``(G, M, 4)``, ``w``
    ``(G, M)`` (read only when ``weighted``), ``part`` ``(G, C, 10)``."""
    ng, nc = part.shape[0], part.shape[1]
    m = q.shape[1]
    for job in prange(ng * nc):
        g = job // nc
        c = job - g * nc
        lo = c * MEAN_CHUNK
        hi = min(m, lo + MEAN_CHUNK)
        sxx = sxy = sxz = sxw = syy = syz = syw = szz = szw = sww = 0.0
        for i in range(lo, hi):
            x, y, z, v = q[g, i, 0], q[g, i, 1], q[g, i, 2], q[g, i, 3]
            if weighted:
                k = w[g, i]
                wx, wy, wz, wv = k * x, k * y, k * z, k * v
            else:
                wx, wy, wz, wv = x, y, z, v
            sxx += wx * x
            sxy += wx * y
            sxz += wx * z
            sxw += wx * v
            syy += wy * y
            syz += wy * z
            syw += wy * v
            szz += wz * z
            szw += wz * v
            sww += wv * v
        p = part[g, c]
        p[0], p[1], p[2], p[3], p[4] = sxx, sxy, sxz, sxw, syy
        p[5], p[6], p[7], p[8], p[9] = syz, syw, szz, szw, sww
    return 0

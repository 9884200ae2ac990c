"""Batch loops that rotate vectors and convert between rotation representations."""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from ._jit import REDO, batch, flat_twin, inline, scalar, serial
from ._layout import batch_step, put_quat, put_vec3, quat_count, quat_row, vec3_row
from ._layout import row_step as _step
from ._mathfn import _libm_atan2, atan2, atan2_into, sincos_into
from ._scalar import finite3, pow2_scaled, qrotate, qrotate_t, valid_rotation
from ._store import BLOCK, fence, put


@batch
def rotate_paired(q, v, out, sign):
    """``out[i] = rotate(q[i], v[i])``; ``sign = -1`` rotates by the inverse (``w → −w``
    is the conjugate up to an overall sign, which does not change the rotation). Returns
    the count of bad quaternions plus bad vectors.

    Any 2-D views, a batch of one broadcast; plain stores (this loop does not vectorise,
    and its scalar non-temporal stores measured slower into fresh outputs:
    ``python benchmarks/bench_threshold.py --stream``). Full C-contiguous batches go
    through :func:`rotate_pairs`."""
    sq, sv = _step(q), _step(v)
    bad = 0
    for n in prange(out.shape[0]):
        i, j = n * sq, n * sv
        w = q[i, 3]
        p = (q[i, 0], q[i, 1], q[i, 2], -w if sign < 0.0 else w)  # in q's precision
        b, r = _rotate_row(p, (v[j, 0], v[j, 1], v[j, 2]))
        bad += b
        out[n, 0] = r[0]
        out[n, 1] = r[1]
        out[n, 2] = r[2]
    return bad


@scalar
def _rotate_row(p, u):
    """``(bad count, rotate(p, u))`` for one row, whatever it holds: :func:`qrotate_t`
    (in ``p``'s precision); a quaternion whose squared norm under- or overflows in that
    precision scaled exactly by a power of two first (largest component in [0.5, 1),
    back in ``p``'s precision), so a norm of 1e-30 or 1e30 rotates like a unit one by
    the same arithmetic; a finite row whose float32 result overflowed (components near
    3e38) again by :func:`qrotate`, in float64. Zero and non-finite ``p`` are bad."""
    T = type(p[0])
    if _far(p[0] * p[0] + p[1] * p[1] + p[2] * p[2] + p[3] * p[3]):
        s = pow2_scaled(p)
        p = (T(s[0]), T(s[1]), T(s[2]), T(s[3]))
    bad = (0 if valid_rotation(p) else 1) + (0 if finite3(u) else 1)
    r = qrotate_t(p, u)
    if bad == 0 and not finite3(r):
        r64 = qrotate(pow2_scaled(p), u)
        return bad, (T(r64[0]), T(r64[1]), T(r64[2]))
    return bad, r


@scalar
def _rotate_pairs_rescued(qf, vf, of, sign, stream):
    """:func:`_rotate_pairs_block` for a block holding a row it cannot do (see
    :func:`_rotate_row`): row by row."""
    bad = 0
    for n in range(of.shape[0] // 3):
        i = 4 * n
        j = 3 * n
        w = qf[i + 3]
        b, r = _rotate_row((qf[i], qf[i + 1], qf[i + 2], -w if sign < 0.0 else w),
                           (vf[j], vf[j + 1], vf[j + 2]))  # fmt: skip
        bad += b
        put(of, j, r[0], stream)
        put(of, j + 1, r[1], stream)
        put(of, j + 2, r[2], stream)
    fence(stream)
    return bad


@scalar
def _rotate_pairs_block(qf, vf, of, sign, stream):
    """One block of :func:`rotate_pairs`, indexed from 0 (so that LLVM vectorises):
    whether it holds a row the loop cannot do — a quaternion whose squared norm under-
    or overflows in its precision, or any non-finite result (bad input, or a float32
    overflow). The loop only ORs a flag: an integer count beside float32 arithmetic
    halves the vector width (float32 ran 2.7 against 1.1 ns a row in cache with a count,
    Intel Xeon)."""
    odd = False
    for n in range(of.shape[0] // 3):
        i = 4 * n
        j = 3 * n
        w = qf[i + 3]
        p = (qf[i], qf[i + 1], qf[i + 2], -w if sign < 0.0 else w)
        r = qrotate_t(p, (vf[j], vf[j + 1], vf[j + 2]))
        odd = odd | _far(p[0] * p[0] + p[1] * p[1] + p[2] * p[2] + p[3] * p[3])
        odd = odd | (not finite3(r))
        put(of, j, r[0], stream)
        put(of, j + 1, r[1], stream)
        put(of, j + 2, r[2], stream)
    fence(stream)
    return odd


# When a block held a row its loop cannot do, rotate_pairs returns REDO and the dispatch
# runs rotate_pairs_redo with the same arguments (see quatkit._kernels._jit.FlatTwin),
# which redoes those blocks row by row (:func:`_rotate_row`) and counts the bad rows.
# The row-by-row path is compiled only by a process that meets such input: it was 1.0
# of the 2.0 s of a first rotate (AMD EPYC, Zen 3, cold cache).


@batch
def rotate_pairs(qf, vf, of, sign, stream):
    """:func:`rotate_paired` of full batches given flat (``(4 n,)`` and ``(3 n,)`` views
    of C-contiguous arrays) into a flat C-contiguous ``of`` that is not ``vf`` (the
    rows left to :func:`rotate_pairs_redo` are read again), by blocks; returns 0 or
    :data:`REDO`. The loop vectorises and, with ``stream``, writes whole vectors
    non-temporally; kept beside :func:`rotate_paired` because it is faster on full
    batches (``pytest benchmarks/bench_core.py -k rotate``)."""
    total = of.shape[0] // 3
    odd = 0
    for blk in prange((total + BLOCK - 1) // BLOCK):
        lo = blk * BLOCK
        hi = min(total, lo + BLOCK)
        odd += _rotate_pairs_block(
            qf[4 * lo : 4 * hi], vf[3 * lo : 3 * hi], of[3 * lo : 3 * hi], sign, stream
        )
    return REDO if odd else 0


@batch
def rotate_pairs_redo(qf, vf, of, sign, stream):
    """After :func:`rotate_pairs` returned :data:`REDO` (same arguments): each block
    that holds a row its loop cannot do, again row by row (:func:`_rotate_row`); the
    count of bad quaternions plus bad vectors."""
    total = of.shape[0] // 3
    bad = 0
    for blk in prange((total + BLOCK - 1) // BLOCK):
        lo = blk * BLOCK
        hi = min(total, lo + BLOCK)
        q, v, o = qf[4 * lo : 4 * hi], vf[3 * lo : 3 * hi], of[3 * lo : 3 * hi]
        if _rotate_pairs_block(q, v, o, sign, stream):
            bad += _rotate_pairs_rescued(q, v, o, sign, stream)
    return bad


# From 64 rows (not only from the threaded size): serial in cache the flat form was
# faster from a few dozen rows on (benchmarks/TUNING.md, "Intel Xeon").
flat_twin(rotate_paired, rotate_pairs, min_rows=64, redo=rotate_pairs_redo)


@batch
def rotate_one(m, c, d, shift, v, out, stream):
    """``out[i] = m @ v[i]`` for one 3×3 matrix ``m`` (made once from the quaternion:
    9 multiplies a point instead of 15); with ``shift``, ``m @ (v[i] - c) + d`` for
    3-tuples ``c`` and ``d``, so the pivot and translation of a point-cloud transform
    cost no extra pass. Returns the count of non-finite ``v[i]``."""
    m00, m01, m02 = m[0, 0], m[0, 1], m[0, 2]
    m10, m11, m12 = m[1, 0], m[1, 1], m[1, 2]
    m20, m21, m22 = m[2, 0], m[2, 1], m[2, 2]
    total = out.shape[0]
    badv = 0
    for blk in prange((total + BLOCK - 1) // BLOCK):
        nv = 0
        for i in range(blk * BLOCK, min(total, (blk + 1) * BLOCK)):
            x, y, z = v[i, 0], v[i, 1], v[i, 2]
            if not finite3((x, y, z)):
                nv += 1
            if shift:
                x, y, z = x - c[0], y - c[1], z - c[2]
                put(out, (i, 0), (m00 * x + m01 * y + m02 * z) + d[0], stream)
                put(out, (i, 1), (m10 * x + m11 * y + m12 * z) + d[1], stream)
                put(out, (i, 2), (m20 * x + m21 * y + m22 * z) + d[2], stream)
            else:
                put(out, (i, 0), m00 * x + m01 * y + m02 * z, stream)
                put(out, (i, 1), m10 * x + m11 * y + m12 * z, stream)
                put(out, (i, 2), m20 * x + m21 * y + m22 * z, stream)
        fence(stream)
        badv += nv
    return badv


# the (c, d) of rotate_one without a shift
NO_SHIFT = (0.0, 0.0, 0.0)


@scalar
def _rotate_one_block(m, c, d, shift, vf, of, stream):
    """One block of :func:`rotate_one_flat`, indexed from 0 (so that LLVM vectorises);
    the loop only ORs a flag, non-finite vectors are counted after it (see
    :func:`_rotate_pairs_block`)."""
    m00, m01, m02 = m[0, 0], m[0, 1], m[0, 2]
    m10, m11, m12 = m[1, 0], m[1, 1], m[1, 2]
    m20, m21, m22 = m[2, 0], m[2, 1], m[2, 2]
    nv = 0
    if vf.ctypes.data == of.ctypes.data:  # in place: count before the vectors are gone
        nv = _count_nonfinite3(vf)
    odd = False
    if shift:
        for i in range(of.shape[0] // 3):
            j = 3 * i
            x, y, z = vf[j], vf[j + 1], vf[j + 2]
            odd = odd | (not finite3((x, y, z)))
            x, y, z = x - c[0], y - c[1], z - c[2]
            put(of, j, (m00 * x + m01 * y + m02 * z) + d[0], stream)
            put(of, j + 1, (m10 * x + m11 * y + m12 * z) + d[1], stream)
            put(of, j + 2, (m20 * x + m21 * y + m22 * z) + d[2], stream)
    else:
        for i in range(of.shape[0] // 3):
            j = 3 * i
            x, y, z = vf[j], vf[j + 1], vf[j + 2]
            odd = odd | (not finite3((x, y, z)))
            put(of, j, m00 * x + m01 * y + m02 * z, stream)
            put(of, j + 1, m10 * x + m11 * y + m12 * z, stream)
            put(of, j + 2, m20 * x + m21 * y + m22 * z, stream)
    fence(stream)
    if not odd or vf.ctypes.data == of.ctypes.data:
        return nv
    return _count_nonfinite3(vf)


@scalar
def _count_nonfinite3(vf):
    """The non-finite vectors of the flat ``vf``."""
    nv = 0
    for i in range(vf.shape[0] // 3):
        j = 3 * i
        nv += 0 if finite3((vf[j], vf[j + 1], vf[j + 2])) else 1
    return nv


@batch
def rotate_one_flat(m, c, d, shift, vf, of, stream):
    """:func:`rotate_one` of a full batch given flat (the ``(3 n,)`` views of
    C-contiguous ``v`` and ``out``): the same products, so the same bits, in a loop that
    vectorises (the 2-D loop stays scalar: float32 ran no faster than float64)."""
    total = of.shape[0] // 3
    badv = 0
    for blk in prange((total + BLOCK - 1) // BLOCK):
        lo = 3 * blk * BLOCK
        hi = 3 * min(total, blk * BLOCK + BLOCK)
        badv += _rotate_one_block(m, c, d, shift, vf[lo:hi], of[lo:hi], stream)
    return badv


# One thread, 10**4 to 10**7 points, faster than the 2-D kernel at every size in both
# precisions on the Intel Xeon (benchmarks/TUNING.md); ``stream`` is passed by the
# caller to either form.
flat_twin(rotate_one, rotate_one_flat, min_rows=64, streams=False)


@batch
def to_matrix(q, out, stream):
    total = out.shape[0]
    bad = 0
    for blk in prange((total + BLOCK - 1) // BLOCK):
        nb = 0
        for i in range(blk * BLOCK, min(total, (blk + 1) * BLOCK)):
            x, y, z, w = q[i, 0], q[i, 1], q[i, 2], q[i, 3]
            if not valid_rotation((x, y, z, w)):
                nb += 1
            n2 = x * x + y * y + z * z + w * w
            s = 2.0 / n2
            xx, yy, zz = s * x * x, s * y * y, s * z * z
            xy, xz, yz = s * x * y, s * x * z, s * y * z
            wx, wy, wz = s * w * x, s * w * y, s * w * z
            put(out, (i, 0, 0), 1.0 - (yy + zz), stream)
            put(out, (i, 0, 1), xy - wz, stream)
            put(out, (i, 0, 2), xz + wy, stream)
            put(out, (i, 1, 0), xy + wz, stream)
            put(out, (i, 1, 1), 1.0 - (xx + zz), stream)
            put(out, (i, 1, 2), yz - wx, stream)
            put(out, (i, 2, 0), xz - wy, stream)
            put(out, (i, 2, 1), yz + wx, stream)
            put(out, (i, 2, 2), 1.0 - (xx + yy), stream)
        fence(stream)
        bad += nb
    return bad


@serial
def one_matrix(q, m):
    """The (3, 3) matrix ``m`` of the one quaternion ``q`` (shape (4,)) with the
    arithmetic of :func:`to_matrix`, after an exact power-of-two rescaling of a ``q``
    whose largest component is outside (1e-60, 1e60) (float32: (1e-8, 1e8)): norms of
    1e-200 or 1e200 work, and between these bounds the squared norm neither overflows
    nor underflows (a rescaling would not change a bit). Returns 1 when ``q`` is not a
    rotation. One call where a 1-row :func:`to_matrix` and its Python checks took 3 us
    of a 12 us ``rotate`` of 1000 vectors (AMD EPYC)."""
    x, y, z, w = q[0], q[1], q[2], q[3]
    top = max(max(abs(float(x)), abs(float(y))), max(abs(float(z)), abs(float(w))))
    lo = 1e-60 if q.itemsize == 8 else 1e-8
    hi = 1e60 if q.itemsize == 8 else 1e8
    if top > 0.0 and top < math.inf and not (top > lo and top < hi):
        e = -math.frexp(top)[1]
        s = np.empty(4, q.dtype)  # each scaled value rounded once to q's dtype
        s[0] = math.ldexp(float(x), e)
        s[1] = math.ldexp(float(y), e)
        s[2] = math.ldexp(float(z), e)
        s[3] = math.ldexp(float(w), e)
        x, y, z, w = s[0], s[1], s[2], s[3]
    bad = 0 if valid_rotation((x, y, z, w)) else 1
    n2 = x * x + y * y + z * z + w * w
    t = 2.0 / n2
    xx, yy, zz = t * x * x, t * y * y, t * z * z
    xy, xz, yz = t * x * y, t * x * z, t * y * z
    wx, wy, wz = t * w * x, t * w * y, t * w * z
    m[0, 0] = 1.0 - (yy + zz)
    m[0, 1] = xy - wz
    m[0, 2] = xz + wy
    m[1, 0] = xy + wz
    m[1, 1] = 1.0 - (xx + zz)
    m[1, 2] = yz - wx
    m[2, 0] = xz - wy
    m[2, 1] = yz + wx
    m[2, 2] = 1.0 - (xx + yy)
    return bad


@serial
def rotate_one_small(q, inverse, vf, of):
    """:func:`one_matrix` of ``q`` (transposed for ``inverse``) and one
    :func:`rotate_one_flat` block of the flat ``vf`` into ``of``, in one call: the
    common call of one quaternion and a batch too small for threads, whose two calls and
    their Python cost more than the rotation (1000 vectors, AMD EPYC (Zen 3)). Returns
    -1 when ``q`` is not a rotation, else the count of non-finite vectors."""
    m = np.empty((3, 3), of.dtype)
    if one_matrix(q, m):
        return -1
    if inverse:
        m[0, 1], m[1, 0] = m[1, 0], m[0, 1]
        m[0, 2], m[2, 0] = m[2, 0], m[0, 2]
        m[1, 2], m[2, 1] = m[2, 1], m[1, 2]
    return _rotate_one_block(m, NO_SHIFT, NO_SHIFT, False, vf, of, None)


@scalar
def _to_matrix_block(qf, of, stream):
    """One block of :func:`to_matrix_flat`, indexed from 0 (so that LLVM vectorises)."""
    nb = 0
    for i in range(qf.shape[0] // 4):
        j = 4 * i
        k = 9 * i
        x, y, z, w = qf[j], qf[j + 1], qf[j + 2], qf[j + 3]
        n2 = x * x + y * y + z * z + w * w
        nb += 0 if (n2 > 0.0) & (n2 < math.inf) else 1
        s = 2.0 / n2
        xx, yy, zz = s * x * x, s * y * y, s * z * z
        xy, xz, yz = s * x * y, s * x * z, s * y * z
        wx, wy, wz = s * w * x, s * w * y, s * w * z
        put(of, k, 1.0 - (yy + zz), stream)
        put(of, k + 1, xy - wz, stream)
        put(of, k + 2, xz + wy, stream)
        put(of, k + 3, xy + wz, stream)
        put(of, k + 4, 1.0 - (xx + zz), stream)
        put(of, k + 5, yz - wx, stream)
        put(of, k + 6, xz - wy, stream)
        put(of, k + 7, yz + wx, stream)
        put(of, k + 8, 1.0 - (xx + yy), stream)
    fence(stream)
    return nb


@batch
def to_matrix_flat(qf, of, stream):
    """:func:`to_matrix` of a full batch given flat (``(4 n,)`` in, ``(9 n,)`` out): the
    same products, so the same bits, in a loop that vectorises."""
    total = qf.shape[0] // 4
    bad = 0
    for blk in prange((total + BLOCK - 1) // BLOCK):
        lo = blk * BLOCK
        hi = min(total, lo + BLOCK)
        bad += _to_matrix_block(qf[4 * lo : 4 * hi], of[9 * lo : 9 * hi], stream)
    return bad


flat_twin(to_matrix, to_matrix_flat, min_rows=64, streams=False)


@inline
def _orthogonal(m00, m01, m02, m10, m11, m12, m20, m21, m22, atol):
    """The Gram matrix M Mᵀ against I: the test scipy applies (isclose with rtol 1e-5 on
    the diagonal, atol on every entry). Without branches (``&``), so that it vectorises."""
    g00 = m00 * m00 + m01 * m01 + m02 * m02
    g11 = m10 * m10 + m11 * m11 + m12 * m12
    g22 = m20 * m20 + m21 * m21 + m22 * m22
    g01 = m00 * m10 + m01 * m11 + m02 * m12
    g02 = m00 * m20 + m01 * m21 + m02 * m22
    g12 = m10 * m20 + m11 * m21 + m12 * m22
    dtol = atol + 1e-5
    return (
        (abs(g00 - 1.0) <= dtol)
        & (abs(g11 - 1.0) <= dtol)
        & (abs(g22 - 1.0) <= dtol)
        & (abs(g01) <= atol)
        & (abs(g02) <= atol)
        & (abs(g12) <= atol)
    )


@batch
def from_matrix(m, out, flags, check, atol):
    """Shepperd's method with scipy's branch choice (largest of m00, m11, m22, trace).

    With ``check``: ``flags[i]`` = 1 non-finite, 2 determinant ≤ 0, 3 not orthogonal to
    ``atol`` (the caller projects those onto SO(3) and calls again). Returns the count of
    flagged matrices.
    """
    nflag = 0
    for i in prange(out.shape[0]):
        m00, m01, m02 = m[i, 0, 0], m[i, 0, 1], m[i, 0, 2]
        m10, m11, m12 = m[i, 1, 0], m[i, 1, 1], m[i, 1, 2]
        m20, m21, m22 = m[i, 2, 0], m[i, 2, 1], m[i, 2, 2]
        if check:
            f = 0
            s = m00 + m01 + m02 + m10 + m11 + m12 + m20 + m21 + m22
            if not (s - s == 0.0):
                f = 1
            else:
                det = (
                    m00 * (m11 * m22 - m12 * m21)
                    - m01 * (m10 * m22 - m12 * m20)
                    + m02 * (m10 * m21 - m11 * m20)
                )
                if not det > 0.0:
                    f = 2
                elif not _orthogonal(m00, m01, m02, m10, m11, m12, m20, m21, m22, atol):
                    f = 3
            flags[i] = f
            if f != 0:
                nflag += 1
        tr = m00 + m11 + m22
        c = 0
        best = m00
        if m11 > best:
            c = 1
            best = m11
        if m22 > best:
            c = 2
            best = m22
        if tr > best:
            c = 3
        if c == 0:
            x, y, z, w = 1.0 - tr + 2.0 * m00, m10 + m01, m20 + m02, m21 - m12
        elif c == 1:
            x, y, z, w = m10 + m01, 1.0 - tr + 2.0 * m11, m21 + m12, m02 - m20
        elif c == 2:
            x, y, z, w = m20 + m02, m21 + m12, 1.0 - tr + 2.0 * m22, m10 - m01
        else:
            x, y, z, w = m21 - m12, m02 - m20, m10 - m01, 1.0 + tr
        n = math.sqrt(x * x + y * y + z * z + w * w)
        out[i, 0] = x / n
        out[i, 1] = y / n
        out[i, 2] = z / n
        out[i, 3] = w / n
    return nflag


# from_matrix of full C-contiguous batches, by blocks of rows indexed flat from 0: the
# checks in one loop, the conversion in another, each without branches (Shepperd's case
# by selects, with the same comparisons, sums and divisions as :func:`from_matrix`, so
# the same bits and flags), which LLVM vectorises. One thread, 10**6 rotation matrices,
# AMD EPYC (Zen 3): unchecked 13.5 -> 5.9 ms, checked 22.3 -> 10.3 ms (the scalar loop's
# case branch is taken at random for random rotations).
_MB = 256  # rows of a block: its 18 KiB of matrices stay in L1 between the two loops


@scalar
def _from_matrix_checks(mf, flags, atol):
    """:func:`from_matrix`'s ``flags`` for one block (``mf`` its 9 m values): how many
    are flagged (counted after the loop, only when one is: an integer count in the loop
    would narrow its vectors)."""
    odd = False
    for i in range(flags.shape[0]):
        j = 9 * i
        m00, m01, m02 = mf[j], mf[j + 1], mf[j + 2]
        m10, m11, m12 = mf[j + 3], mf[j + 4], mf[j + 5]
        m20, m21, m22 = mf[j + 6], mf[j + 7], mf[j + 8]
        s = m00 + m01 + m02 + m10 + m11 + m12 + m20 + m21 + m22
        det = (
            m00 * (m11 * m22 - m12 * m21)
            - m01 * (m10 * m22 - m12 * m20)
            + m02 * (m10 * m21 - m11 * m20)
        )
        ortho = _orthogonal(m00, m01, m02, m10, m11, m12, m20, m21, m22, atol)
        f = np.uint8(0) if ortho else np.uint8(3)
        f = f if det > 0.0 else np.uint8(2)
        f = f if s - s == 0.0 else np.uint8(1)
        flags[i] = f
        odd |= f != 0
    if not odd:
        return 0
    count = 0
    for i in range(flags.shape[0]):
        count += 1 if flags[i] != 0 else 0
    return count


@scalar
def _from_matrix_rows(mf, of):
    """:func:`from_matrix`'s conversion of one block (``mf`` its 9 m values, ``of`` 4 m)."""
    for i in range(of.shape[0] // 4):
        j = 9 * i
        m00, m01, m02 = mf[j], mf[j + 1], mf[j + 2]
        m10, m11, m12 = mf[j + 3], mf[j + 4], mf[j + 5]
        m20, m21, m22 = mf[j + 6], mf[j + 7], mf[j + 8]
        tr = m00 + m11 + m22
        c1 = m11 > m00  # the case: the largest of m00, m11, m22, trace (first of equals)
        best = m11 if c1 else m00
        c2 = m22 > best
        best = m22 if c2 else best
        c3 = tr > best
        d0, d1, d2 = 1.0 - tr + 2.0 * m00, 1.0 - tr + 2.0 * m11, 1.0 - tr + 2.0 * m22
        s01, s02, s12 = m10 + m01, m20 + m02, m21 + m12
        a0, a1, a2 = m21 - m12, m02 - m20, m10 - m01
        x = a0 if c3 else (s02 if c2 else (s01 if c1 else d0))
        y = a1 if c3 else (s12 if c2 else (d1 if c1 else s01))
        z = a2 if c3 else (d2 if c2 else (s12 if c1 else s02))
        w = (1.0 + tr) if c3 else (a2 if c2 else (a1 if c1 else a0))
        n = math.sqrt(x * x + y * y + z * z + w * w)
        k = 4 * i
        of[k] = x / n
        of[k + 1] = y / n
        of[k + 2] = z / n
        of[k + 3] = w / n


@batch
def from_matrix_flat(mf, of, flags, check, atol):
    """:func:`from_matrix` of a full batch given flat (``mf`` the ``(9 n,)`` view of
    C-contiguous ``(n, 3, 3)`` matrices, ``of`` of the ``(n, 4)`` result)."""
    n = of.shape[0] // 4
    nflag = 0
    for blk in prange((n + _MB - 1) // _MB):
        lo = blk * _MB
        hi = min(n, lo + _MB)
        mb = mf[9 * lo : 9 * hi]
        nflag += _from_matrix_checks(mb, flags[lo:hi], atol) if check else 0
        _from_matrix_rows(mb, of[4 * lo : 4 * hi])
    return nflag


# every full batch goes flat (also the one matrix of align_vectors): a process that
# converts both one matrix and many compiles one kernel, not two
flat_twin(from_matrix, from_matrix_flat, min_rows=0, streams=False, chunk=_MB)


# The conversions with a sine or an arc tangent run by blocks, as the Euler kernels do:
# a scalar pass gathers each block's arguments into contiguous scratch arrays, one
# vectorised pass (``sincos_into``, the same bits as ``sincos``; ``atan2_into``, within
# 1 ulp as ``atan2``) takes the transcendental function of the whole block, and a last pass
# assembles the results with selects. A call of ``sincos`` or ``atan2`` per element
# kept the loop scalar.
_BLOCK = 1024


@inline
def _fin3(x, y, z):
    return (x - x == 0.0) & (y - y == 0.0) & (z - z == 0.0)


# The conversions below take their batches flat (the ``(c n,)`` views of C-contiguous
# ones: each is its own flat twin) or as any 2-D views (``vec3_row``, ``quat_row`` and
# their ``put_*``, resolved by the arrays' types when a kernel compiles). Flat, the
# loops' loads and stores have constant strides and the per-row passes vectorise; with
# 2-D views only the first pass did (from_rotvec at 2048 rows, one thread: 8.1 -> 5.5 ns
# a row, the same bits; AMD EPYC Zen 3).


@batch
def from_rotvec(rv, out, scale):
    """``scale`` converts the input unit to radians (1 or π/180)."""
    n = quat_count(out)
    bad = 0
    for blk in prange((n + _BLOCK - 1) // _BLOCK):
        lo = blk * _BLOCK
        m = min(_BLOCK, n - lo)
        h = np.empty(m)
        sn = np.empty(m)
        cs = np.empty(m)
        nb = 0
        for i in range(m):
            x, y, z = vec3_row(rv, lo + i)
            x, y, z = scale * x, scale * y, scale * z
            nb += 0 if _fin3(x, y, z) else 1
            h[i] = 0.5 * math.sqrt(x * x + y * y + z * z)
        sincos_into(h, sn, cs)
        for i in range(m):
            x, y, z = vec3_row(rv, lo + i)
            x, y, z = scale * x, scale * y, scale * z
            th = 2.0 * h[i]  # exact: the θ of the first pass
            # sin(θ/2)/θ by its series for θ ≤ 1e-3, as scipy does (error below 1e-19)
            t2 = th * th
            k = 0.5 - t2 / 48.0 + t2 * t2 / 3840.0 if th <= 1e-3 else sn[i] / th
            put_quat(out, lo + i, k * x, k * y, k * z, cs[i])
        bad += nb
    return bad


flat_twin(from_rotvec, from_rotvec, min_rows=64, streams=False)


@scalar
def _half_angles(q, lo, m):
    """The first passes of :func:`to_rotvec` and :func:`to_axis_angle` over rows ``lo ..
    lo + m``, each a loop that vectorises: ``|v|`` of each row (flipped to ``w >= 0``),
    ``atan2(|v|, w)`` (half the angle) and whether the row needs
    :func:`_scaled_angle_row`."""
    ys = np.empty(m)
    xs = np.empty(m)
    at = np.empty(m)
    far = np.empty(m, np.int8)
    for i in range(m):
        x, y, z, w = _row_pos(q, lo + i)
        n2 = x * x + y * y + z * z + w * w
        far[i] = 1 if _far(n2) else 0
        ys[i] = math.sqrt(x * x + y * y + z * z)
        xs[i] = w
    atan2_into(ys, xs, at)
    return ys, at, far


@batch
def to_rotvec(q, out, scale):
    """Rotation vector of ``q/‖q‖`` with angle in [0, π]; ``scale`` converts radians to
    the output unit."""
    n = quat_count(q)
    bad = 0
    for blk in prange((n + _BLOCK - 1) // _BLOCK):
        lo = blk * _BLOCK
        m = min(_BLOCK, n - lo)
        ys, at, far = _half_angles(q, lo, m)
        for i in range(m):
            x, y, z, w = _row_pos(q, lo + i)
            r = ys[i]
            # θ = 2 atan2(r, w); θ / sin(θ/2) = θ ‖q‖ / r, exact for every r > 0
            k = scale * 2.0 * at[i] / r if r > 0.0 else scale * 2.0 / w
            put_vec3(out, lo + i, k * x, k * y, k * z)
        nb = 0
        for i in range(m):  # rare: norms whose squares under- or overflow, and bad rows
            if far[i]:
                ok, x, y, z, w, r, t = _scaled_angle_row(q, lo + i)
                nb += 0 if ok else 1
                k = scale * 2.0 * t / r if r > 0.0 else scale * 2.0 / w
                put_vec3(out, lo + i, k * x, k * y, k * z)
        bad += nb
    return bad


flat_twin(to_rotvec, to_rotvec, min_rows=64, streams=False)


@inline
def _far(n2):
    """Whether a squared norm is outside the range where its row converts at full
    precision (in the precision of ``n2``): such rows are redone by
    :func:`_scaled_angle_row`, exactly rescaled first, so norms of 1e-200 or 1e200 (and
    zero, NaN, inf, which it reports) convert like unit ones."""
    T = type(n2)
    if T(1.0) + T(1e-10) == T(1.0):  # float32
        return not ((n2 > T(_TINY32)) & (n2 < T(_HUGE32)))
    return not ((n2 > _TINY64) & (n2 < _HUGE64))


_TINY32, _HUGE32 = 2.0**-100, 2.0**100
_TINY64, _HUGE64 = 2.0**-960, 2.0**960


@scalar
def _scaled_angle_row(q, i):
    """Row ``i`` scaled exactly by a power of two, flipped to ``w >= 0``: ``(valid, x, y,
    z, w, r, θ/2)`` with ``r = |(x, y, z)|`` (valid: neither zero nor non-finite)."""
    x, y, z, w = pow2_scaled(quat_row(q, i))
    ok = valid_rotation((x, y, z, w))
    if w < 0.0:
        x, y, z, w = -x, -y, -z, -w
    r = math.sqrt(x * x + y * y + z * z)
    return ok, x, y, z, w, r, _libm_atan2(r, w)  # rare rows: the C library (no compile)


@inline
def _row_pos(q, i):
    """Row ``i`` in float64, flipped to ``w >= 0``."""
    x, y, z, w = quat_row(q, i)
    s = -1.0 if w < 0.0 else 1.0
    return s * x, s * y, s * z, s * w


@batch
def from_axis_angle(axis, ang, out, scale):
    sa, st = batch_step(out, axis), batch_step(out, ang)
    n = quat_count(out)
    bad = 0
    for blk in prange((n + _BLOCK - 1) // _BLOCK):
        lo = blk * _BLOCK
        m = min(_BLOCK, n - lo)
        h = np.empty(m)
        sn = np.empty(m)
        cs = np.empty(m)
        nb = 0
        for j in range(m):
            x, y, z = vec3_row(axis, (lo + j) * sa)
            th = scale * ang[(lo + j) * st]
            n2 = x * x + y * y + z * z
            nb += 0 if (n2 > 0.0) & (n2 < math.inf) & (th - th == 0.0) else 1
            h[j] = 0.5 * th
        sincos_into(h, sn, cs)
        for j in range(m):
            x, y, z = vec3_row(axis, (lo + j) * sa)
            k = sn[j] / math.sqrt(x * x + y * y + z * z)
            put_quat(out, lo + j, k * x, k * y, k * z, cs[j])
        bad += nb
    return bad


flat_twin(from_axis_angle, from_axis_angle, min_rows=64, streams=False)


@batch
def to_axis_angle(q, axis, ang, scale):
    """Unit axis and angle in [0, π]; the identity gets the x axis."""
    n = ang.shape[0]
    bad = 0
    for blk in prange((n + _BLOCK - 1) // _BLOCK):
        lo = blk * _BLOCK
        m = min(_BLOCK, n - lo)
        ys, at, far = _half_angles(q, lo, m)
        for i in range(m):
            x, y, z, w = _row_pos(q, lo + i)
            r = ys[i]
            ang[lo + i] = scale * 2.0 * at[i]
            pos = r > 0.0
            rr = r if pos else 1.0
            put_vec3(axis, lo + i, x / rr if pos else 1.0, y / rr if pos else 0.0,
                     z / rr if pos else 0.0)  # fmt: skip
        nb = 0
        for i in range(m):  # rare: norms whose squares under- or overflow, and bad rows
            if far[i]:
                ok, x, y, z, w, r, t = _scaled_angle_row(q, lo + i)
                nb += 0 if ok else 1
                ang[lo + i] = scale * 2.0 * t
                pos = r > 0.0
                rr = r if pos else 1.0
                put_vec3(axis, lo + i, x / rr if pos else 1.0, y / rr if pos else 0.0,
                         z / rr if pos else 0.0)  # fmt: skip
        bad += nb
    return bad


flat_twin(to_axis_angle, to_axis_angle, min_rows=64, streams=False)  # (the axes are its out)


@batch
def from_two_vectors(u, v, out):
    """Minimal-arc rotation taking the direction of ``u`` to that of ``v``.

    The angle comes from ``atan2(‖u×v‖, u·v)``, accurate at every angle (the usual
    ``1 + u·v`` loses all digits near 180°). For exactly antiparallel input the axis is
    ``u`` crossed with the basis vector least aligned with it.
    """
    su, sv = _step(u), _step(v)
    bad = 0
    for i in prange(out.shape[0]):
        iu, iv = i * su, i * sv
        # in float64 for both dtypes (numba's float() keeps float32 as it is)
        ux, uy, uz = np.float64(u[iu, 0]), np.float64(u[iu, 1]), np.float64(u[iu, 2])
        vx, vy, vz = np.float64(v[iv, 0]), np.float64(v[iv, 1]), np.float64(v[iv, 2])
        # divide by the largest component first: vectors of length 1e-200 or 1e200 have
        # squares that under- or overflow, their directions are as good as any
        mu = max(abs(ux), abs(uy), abs(uz))
        mv = max(abs(vx), abs(vy), abs(vz))
        if not (mu > 0.0 and mv > 0.0 and mu < math.inf and mv < math.inf):
            bad += 1
        ux, uy, uz = ux / mu, uy / mu, uz / mu
        vx, vy, vz = vx / mv, vy / mv, vz / mv
        nu = math.sqrt(ux * ux + uy * uy + uz * uz)
        nv = math.sqrt(vx * vx + vy * vy + vz * vz)
        ux, uy, uz = ux / nu, uy / nu, uz / nu
        vx, vy, vz = vx / nv, vy / nv, vz / nv
        cx = uy * vz - uz * vy
        cy = uz * vx - ux * vz
        cz = ux * vy - uy * vx
        d = ux * vx + uy * vy + uz * vz
        if d < 0.0:
            # Beyond 90° the computed u×v is short and, near 180°, mostly rounding noise
            # with a part along u: a half turn about such an axis misses v by up to 2.
            # Keeping only its part perpendicular to u makes the axis exact to rounding;
            # the image of u then misses v by about its length times the axis error.
            k = cx * ux + cy * uy + cz * uz
            cx, cy, cz = cx - k * ux, cy - k * uy, cz - k * uz
        # the axis's length by its largest component first: near 180° it can be so short
        # that its squares lose digits (subnormal), which would leave q off unit norm
        m = max(abs(cx), abs(cy), abs(cz))
        if m > 0.0:
            cx, cy, cz = cx / m, cy / m, cz / m
            c1 = math.sqrt(cx * cx + cy * cy + cz * cz)
            cx, cy, cz = cx / c1, cy / c1, cz / c1  # the unit axis
            c = m * c1
        else:
            c = 0.0
        # antiparallel to within 1e-100 (so the computed axis is noise of subnormal
        # products, with a few bits left): any axis perpendicular to u is then exact to
        # far below rounding; take the one from the basis vector least aligned with u
        if c < 1e-100 and d < 0.0:
            ax, ay, az = abs(ux), abs(uy), abs(uz)
            if ax <= ay and ax <= az:
                ex, ey, ez = 1.0, 0.0, 0.0
            elif ay <= az:
                ex, ey, ez = 0.0, 1.0, 0.0
            else:
                ex, ey, ez = 0.0, 0.0, 1.0
            cx = uy * ez - uz * ey
            cy = uz * ex - ux * ez
            cz = ux * ey - uy * ex
            c = math.sqrt(cx * cx + cy * cy + cz * cz)
            out[i, 0] = cx / c
            out[i, 1] = cy / c
            out[i, 2] = cz / c
            out[i, 3] = 0.0
            continue
        half = 0.5 * atan2(c, d)
        k = math.sin(half)  # (cx, cy, cz) is the unit axis here (or zero)
        out[i, 0] = k * cx
        out[i, 1] = k * cy
        out[i, 2] = k * cz
        out[i, 3] = math.cos(half)
    return bad


# ---------------------------------------------------------------- modified Rodrigues parameters
# Modified Rodrigues parameters: ``p = v / (1 + w)`` of the quaternion with ``w ≥ 0``
# (Shuster, "A survey of attitude representations", J. Astronaut. Sci. 41, 1993, §7).
@batch
def from_mrp(p, out):
    """``q = (2 p, 1 − |p|²) / (1 + |p|²)``; returns the count of non-finite inputs."""
    bad = 0
    for i in prange(out.shape[0]):
        x, y, z = p[i, 0], p[i, 1], p[i, 2]
        s = x * x + y * y + z * z
        if not s < math.inf:
            bad += 1
        d = 1.0 + s
        out[i, 0] = 2.0 * x / d
        out[i, 1] = 2.0 * y / d
        out[i, 2] = 2.0 * z / d
        out[i, 3] = (2.0 - d) / d
    return bad


@batch
def to_mrp(q, out):
    """MRP of ``q/‖q‖`` with the sign of ``q`` chosen so that ``w ≥ 0`` (the shadow set is
    never returned, so ``|p| ≤ 1``); returns the count of non-finite or zero inputs."""
    bad = 0
    for i in prange(out.shape[0]):
        x, y, z, w = q[i, 0], q[i, 1], q[i, 2], q[i, 3]
        n2 = x * x + y * y + z * z + w * w
        if not (n2 > 0.0 and n2 < math.inf):
            bad += 1
        n = math.sqrt(n2)
        s = -1.0 if w < 0.0 else 1.0
        d = s / (n + s * w)
        out[i, 0] = x * d
        out[i, 1] = y * d
        out[i, 2] = z * d
    return bad

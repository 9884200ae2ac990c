"""Batch loops on rigid transforms held as (quaternion, translation) pairs.

A transform ``(q, t)`` maps a point ``v`` to ``rotate(q, v) + t``. Operands are 2-D views
``(n or 1, 4)`` and ``(n or 1, 3)``; a batch of one is broadcast (``row_step``). The
quaternions given to these loops are unit (the public layer normalised them), so
``rotate`` needs no rescaling and the conjugate is the inverse.

The exponential map of SE(3) and its inverse follow Lynch & Park, "Modern Robotics"
(2017) §3.3.3, with the series cut-offs scipy uses (``angle < 1e-3``); dual quaternions
are ``(r, d)`` with ``d = ½ (t, 0) ⊗ r`` (Kavan et al., "Geometric skinning with
approximate dual quaternion blending", 2008).
"""

from __future__ import annotations

import math

from numba import prange

from ._jit import batch, flat_twin, scalar
from ._mathfn import atan2, sincos
from ._scalar import qmul, qrotate


@scalar
def _step(a):
    return 1 if a.shape[0] > 1 else 0


@scalar
def _unit_mul(a, b):
    """``a ⊗ b`` renormalised (products of unit quaternions drift by rounding)."""
    p = qmul(a, b)
    n = math.sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2] + p[3] * p[3])
    return (p[0] / n, p[1] / n, p[2] / n, p[3] / n)


@batch
def compose(q1, t1, q2, t2, qo, to):
    """``(q1, t1) ∘ (q2, t2) = (q1 ⊗ q2, t1 + rotate(q1, t2))``: apply the second, then
    the first (as ``T1 @ T2`` of 4×4 matrices)."""
    s1, s2, s3, s4 = _step(q1), _step(t1), _step(q2), _step(t2)
    for n in prange(qo.shape[0]):
        i, j, k, m = n * s1, n * s2, n * s3, n * s4
        a = (q1[i, 0], q1[i, 1], q1[i, 2], q1[i, 3])
        b = (q2[k, 0], q2[k, 1], q2[k, 2], q2[k, 3])
        p = _unit_mul(a, b)
        r = qrotate(a, (t2[m, 0], t2[m, 1], t2[m, 2]))
        qo[n, 0] = p[0]
        qo[n, 1] = p[1]
        qo[n, 2] = p[2]
        qo[n, 3] = p[3]
        to[n, 0] = t1[j, 0] + r[0]
        to[n, 1] = t1[j, 1] + r[1]
        to[n, 2] = t1[j, 2] + r[2]


@batch
def inverse(q, t, qo, to):
    """``(q, t)⁻¹ = (q*, −rotate(q*, t))``."""
    for n in prange(qo.shape[0]):
        c = (-q[n, 0], -q[n, 1], -q[n, 2], q[n, 3])
        r = qrotate(c, (t[n, 0], t[n, 1], t[n, 2]))
        qo[n, 0] = c[0]
        qo[n, 1] = c[1]
        qo[n, 2] = c[2]
        qo[n, 3] = c[3]
        to[n, 0] = -r[0]
        to[n, 1] = -r[1]
        to[n, 2] = -r[2]


@batch
def apply_paired(q, t, v, out, inverse):
    """``out[i] = rotate(q[i], v[i]) + t[i]``; with ``inverse``,
    ``rotate(q[i]*, v[i] − t[i])``. Any operand may be a batch of one."""
    sq, st, sv = _step(q), _step(t), _step(v)
    for n in prange(out.shape[0]):
        i, j, k = n * sq, n * st, n * sv
        if inverse:
            p = (-q[i, 0], -q[i, 1], -q[i, 2], q[i, 3])
            u = (v[k, 0] - t[j, 0], v[k, 1] - t[j, 1], v[k, 2] - t[j, 2])
            r = qrotate(p, u)
            out[n, 0] = r[0]
            out[n, 1] = r[1]
            out[n, 2] = r[2]
        else:
            p = (q[i, 0], q[i, 1], q[i, 2], q[i, 3])
            r = qrotate(p, (v[k, 0], v[k, 1], v[k, 2]))
            out[n, 0] = r[0] + t[j, 0]
            out[n, 1] = r[1] + t[j, 1]
            out[n, 2] = r[2] + t[j, 2]


@batch
def apply_one(m, c, d, v, out):
    """``out[i] = m @ (v[i] − c) + d`` for one 3×3 matrix ``m`` and 3-vectors ``c``,
    ``d``: one transform on many points (``c = 0, d = t`` forward; ``m = Rᵀ, c = t,
    d = 0`` inverse), 9 multiplies a point."""
    m00, m01, m02 = m[0, 0], m[0, 1], m[0, 2]
    m10, m11, m12 = m[1, 0], m[1, 1], m[1, 2]
    m20, m21, m22 = m[2, 0], m[2, 1], m[2, 2]
    c0, c1, c2 = c[0], c[1], c[2]
    d0, d1, d2 = d[0], d[1], d[2]
    for i in prange(out.shape[0]):
        x, y, z = v[i, 0] - c0, v[i, 1] - c1, v[i, 2] - c2
        out[i, 0] = (m00 * x + m01 * y + m02 * z) + d0
        out[i, 1] = (m10 * x + m11 * y + m12 * z) + d1
        out[i, 2] = (m20 * x + m21 * y + m22 * z) + d2


@batch
def to_matrix(q, t, out):
    """4×4 homogeneous matrices ``[[R, t], [0, 0, 0, 1]]``."""
    for i in prange(out.shape[0]):
        x, y, z, w = q[i, 0], q[i, 1], q[i, 2], q[i, 3]
        s = 2.0 / (x * x + y * y + z * z + w * w)
        xx, yy, zz = s * x * x, s * y * y, s * z * z
        xy, xz, yz = s * x * y, s * x * z, s * y * z
        wx, wy, wz = s * w * x, s * w * y, s * w * z
        out[i, 0, 0] = 1.0 - (yy + zz)
        out[i, 0, 1] = xy - wz
        out[i, 0, 2] = xz + wy
        out[i, 0, 3] = t[i, 0]
        out[i, 1, 0] = xy + wz
        out[i, 1, 1] = 1.0 - (xx + zz)
        out[i, 1, 2] = yz - wx
        out[i, 1, 3] = t[i, 1]
        out[i, 2, 0] = xz - wy
        out[i, 2, 1] = yz + wx
        out[i, 2, 2] = 1.0 - (xx + yy)
        out[i, 2, 3] = t[i, 2]
        out[i, 3, 0] = 0.0
        out[i, 3, 1] = 0.0
        out[i, 3, 2] = 0.0
        out[i, 3, 3] = 1.0


@scalar
def _skew_apply(k1, k2, r, v):
    """``(I + k1 S + k2 S²) v`` with ``S`` the cross-product matrix of ``r``."""
    c1 = (r[1] * v[2] - r[2] * v[1], r[2] * v[0] - r[0] * v[2], r[0] * v[1] - r[1] * v[0])
    c2 = (r[1] * c1[2] - r[2] * c1[1], r[2] * c1[0] - r[0] * c1[2], r[0] * c1[1] - r[1] * c1[0])
    return (
        v[0] + k1 * c1[0] + k2 * c2[0],
        v[1] + k1 * c1[1] + k2 * c2[1],
        v[2] + k1 * c1[2] + k2 * c2[2],
    )


@batch
def from_exp_coords(xi, qo, to):
    """``exp`` of twists ``(ω, v)``: ``q`` from the rotation vector ``ω``,
    ``t = (I + k1 S + k2 S²) v`` with ``k1 = (1 − cos θ)/θ²``, ``k2 = (θ − sin θ)/θ³``."""
    for i in prange(qo.shape[0]):
        r = (xi[i, 0], xi[i, 1], xi[i, 2])
        th = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
        sh, ch = sincos(0.5 * th)
        t2 = th * th
        if th <= 1e-3:
            kq = 0.5 - t2 / 48.0 + t2 * t2 / 3840.0
        else:
            kq = sh / th
        if th < 1e-3:
            k1 = 0.5 - t2 / 24.0 + t2 * t2 / 720.0
            k2 = 1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0
        else:
            s, c = sincos(th)
            k1 = (1.0 - c) / t2
            k2 = (th - s) / (t2 * th)
        qo[i, 0] = kq * r[0]
        qo[i, 1] = kq * r[1]
        qo[i, 2] = kq * r[2]
        qo[i, 3] = ch
        u = _skew_apply(k1, k2, r, (xi[i, 3], xi[i, 4], xi[i, 5]))
        to[i, 0] = u[0]
        to[i, 1] = u[1]
        to[i, 2] = u[2]


@batch
def to_exp_coords(q, t, out):
    """``log`` of transforms: the rotation vector ``ω`` (angle in [0, π]) and
    ``v = (I − ½ S + k S²) t``, ``k = (1 − ½ θ / tan(θ/2)) / θ²``."""
    for i in prange(out.shape[0]):
        x, y, z, w = q[i, 0], q[i, 1], q[i, 2], q[i, 3]
        if w < 0.0:
            x, y, z, w = -x, -y, -z, -w
        rr = math.sqrt(x * x + y * y + z * z)
        if rr > 0.0:
            kr = 2.0 * atan2(rr, w) / rr
        else:
            kr = 2.0 / w
        r = (kr * x, kr * y, kr * z)
        th = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
        t2 = th * th
        if th < 1e-3:
            k = 1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0
        else:
            k = (1.0 - 0.5 * th / math.tan(0.5 * th)) / t2
        u = _skew_apply(-0.5, k, r, (t[i, 0], t[i, 1], t[i, 2]))
        out[i, 0] = r[0]
        out[i, 1] = r[1]
        out[i, 2] = r[2]
        out[i, 3] = u[0]
        out[i, 4] = u[1]
        out[i, 5] = u[2]


@batch
def to_dual_quat(q, t, out, scalar_first):
    """``(r, d)`` with ``r = q`` and ``d = ½ (t, 0) ⊗ q``; with ``scalar_first`` each
    half is written (w, x, y, z)."""
    for i in prange(out.shape[0]):
        r = (q[i, 0], q[i, 1], q[i, 2], q[i, 3])
        p = qmul((t[i, 0], t[i, 1], t[i, 2], 0.0), r)
        o = 1 if scalar_first else 0
        wpos = 0 if scalar_first else 3
        out[i, o] = r[0]
        out[i, o + 1] = r[1]
        out[i, o + 2] = r[2]
        out[i, wpos] = r[3]
        out[i, 4 + o] = 0.5 * p[0]
        out[i, 5 + o] = 0.5 * p[1]
        out[i, 6 + o] = 0.5 * p[2]
        out[i, 4 + wpos] = 0.5 * p[3]


@scalar
def _dq_normalized(a, b):
    """Unit dual quaternion nearest to ``(a, b)`` as scipy makes it: ``a`` of norm zero
    becomes the identity, then both halves are divided by ``‖a‖`` and the part of ``b``
    along ``a`` is removed."""
    na = math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2] + a[3] * a[3])
    if na == 0.0:
        a = (0.0, 0.0, 0.0, 1.0)
        na = 1.0
    a = (a[0] / na, a[1] / na, a[2] / na, a[3] / na)
    b = (b[0] / na, b[1] / na, b[2] / na, b[3] / na)
    d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]
    b = (b[0] - d * a[0], b[1] - d * a[1], b[2] - d * a[2], b[3] - d * a[3])
    return a, b


@scalar
def _dq_read(dq, i, scalar_first):
    if scalar_first:
        a = (dq[i, 1], dq[i, 2], dq[i, 3], dq[i, 0])
        b = (dq[i, 5], dq[i, 6], dq[i, 7], dq[i, 4])
    else:
        a = (dq[i, 0], dq[i, 1], dq[i, 2], dq[i, 3])
        b = (dq[i, 4], dq[i, 5], dq[i, 6], dq[i, 7])
    return a, b


@batch
def from_dual_quat(dq, qo, to, scalar_first):
    """Transforms of dual quaternions, normalised first (:func:`_dq_normalized`):
    ``q = r``, ``t = 2 (d ⊗ r*)``'s vector part."""
    for i in prange(qo.shape[0]):
        a, b = _dq_read(dq, i, scalar_first)
        a, b = _dq_normalized(a, b)
        # the real part is unit up to rounding; make it unit as a rotation would be
        n = math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2] + a[3] * a[3])
        a = (a[0] / n, a[1] / n, a[2] / n, a[3] / n)
        p = qmul(b, (-a[0], -a[1], -a[2], a[3]))
        qo[i, 0] = a[0]
        qo[i, 1] = a[1]
        qo[i, 2] = a[2]
        qo[i, 3] = a[3]
        to[i, 0] = 2.0 * p[0]
        to[i, 1] = 2.0 * p[1]
        to[i, 2] = 2.0 * p[2]


@batch
def normalize_dual_quat(dq, out, scalar_first):
    """:func:`_dq_normalized` of each row, in the input's component order."""
    for i in prange(out.shape[0]):
        a, b = _dq_read(dq, i, scalar_first)
        a, b = _dq_normalized(a, b)
        o = 1 if scalar_first else 0
        wpos = 0 if scalar_first else 3
        out[i, o] = a[0]
        out[i, o + 1] = a[1]
        out[i, o + 2] = a[2]
        out[i, wpos] = a[3]
        out[i, 4 + o] = b[0]
        out[i, 5 + o] = b[1]
        out[i, 6 + o] = b[2]
        out[i, 4 + wpos] = b[3]


_BLOCK = 1024


@scalar
def _apply_block(qf, tf, vf, of, inverse):
    """One block of :func:`apply_pairs`, indexed from 0 so that LLVM vectorises it."""
    if inverse:
        for n in range(of.shape[0] // 3):
            i, j = 4 * n, 3 * n
            r = qrotate((-qf[i], -qf[i + 1], -qf[i + 2], qf[i + 3]),
                        (vf[j] - tf[j], vf[j + 1] - tf[j + 1], vf[j + 2] - tf[j + 2]))  # fmt: skip
            of[j] = r[0]
            of[j + 1] = r[1]
            of[j + 2] = r[2]
    else:
        for n in range(of.shape[0] // 3):
            i, j = 4 * n, 3 * n
            r = qrotate((qf[i], qf[i + 1], qf[i + 2], qf[i + 3]), (vf[j], vf[j + 1], vf[j + 2]))
            of[j] = r[0] + tf[j]
            of[j + 1] = r[1] + tf[j + 1]
            of[j + 2] = r[2] + tf[j + 2]


@batch
def apply_pairs(qf, tf, vf, of, inverse):
    """:func:`apply_paired` of full batches given flat (``(4 n,)``, ``(3 n,)``) views of
    C-contiguous arrays, by blocks."""
    total = of.shape[0] // 3
    for blk in prange((total + _BLOCK - 1) // _BLOCK):
        lo = blk * _BLOCK
        hi = min(total, lo + _BLOCK)
        _apply_block(qf[4 * lo : 4 * hi], tf[3 * lo : 3 * hi], vf[3 * lo : 3 * hi],
                     of[3 * lo : 3 * hi], inverse)  # fmt: skip


@scalar
def _one_block(m, c, d, vf, of):
    """One block of :func:`apply_one_flat`, indexed from 0 so that LLVM vectorises it."""
    m00, m01, m02 = m[0, 0], m[0, 1], m[0, 2]
    m10, m11, m12 = m[1, 0], m[1, 1], m[1, 2]
    m20, m21, m22 = m[2, 0], m[2, 1], m[2, 2]
    c0, c1, c2 = c[0], c[1], c[2]
    d0, d1, d2 = d[0], d[1], d[2]
    for i in range(of.shape[0] // 3):
        j = 3 * i
        x, y, z = vf[j] - c0, vf[j + 1] - c1, vf[j + 2] - c2
        of[j] = (m00 * x + m01 * y + m02 * z) + d0
        of[j + 1] = (m10 * x + m11 * y + m12 * z) + d1
        of[j + 2] = (m20 * x + m21 * y + m22 * z) + d2


@batch
def apply_one_flat(m, c, d, vf, of):
    """:func:`apply_one` of flat ``(3 n,)`` views of C-contiguous points, by blocks."""
    total = of.shape[0] // 3
    for blk in prange((total + _BLOCK - 1) // _BLOCK):
        lo = blk * _BLOCK
        hi = min(total, lo + _BLOCK)
        _one_block(m, c, d, vf[3 * lo : 3 * hi], of[3 * lo : 3 * hi])


# The flat block forms vectorise where the 2-D loops (row steps, broadcast rows) cannot;
# ``python benchmarks/bench_scipy_rigid.py`` times both paths.
flat_twin(apply_paired, apply_pairs, min_rows=0, streams=False)
flat_twin(apply_one, apply_one_flat, min_rows=0, streams=False)

"""Every polynomial of quatkit's kernels: fast, accurate scalar sine/cosine, arc
tangent, exponential and logarithm for numba kernels.

Without a vector math library numba calls the C library for ``math.sin``, ``math.cos``
and ``math.atan2``, a call each that keeps a loop scalar. These functions are plain floating-point
code, without branches on the data in their fast paths:

``sincos(x)``
    ``(sin x, cos x)`` of a float64, within 1 ulp for ``|x| <= SINCOS_MAX = 2**20``;
    larger ``|x|``, inf and NaN go to the C library (``sincos(inf)`` is ``(nan, nan)``).
``atan2(y, x)``
    float64, within 1 ulp; signed zeros, infinities and NaN exactly as ``math.atan2``.
``sincosf(x)``, ``atan2f(y, x)``
    float32 in, float32 out, within 1 float32 ulp: shorter polynomials, evaluated in
    float64 (a sincosf in float32 arithmetic was slightly faster, at 1.5 ulp).
``sincos_fast(x)``, ``atan2_fast(y, x)``
    the same without the C-library fallback and inlined, so that a loop calling them can
    be vectorised by LLVM. ``sincos_fast`` is valid for ``|x| <= SINCOS_MAX`` and gives
    NaN for inf and NaN; ``atan2_fast`` is valid for finite ``(y, x)`` with ``|y| + |x|``
    zero or in ``[2**-900, 2**1000]`` (signed zeros included) and gives NaN for NaN.
``sincos_into(x, s, c)``, ``atan2_into(y, x, out)``
    whole 1-D arrays: a vectorisable pass with the fast variant, then a pass that
    recomputes the rare elements outside its domain (``sincos`` for sines and cosines,
    the C library for arc tangents).
``atan2_lite(y, x)``
    within 3 ulp (2.4 measured) on ``atan2_fast``'s domain: without its double-word
    corrections, a third faster; for results that are combined further anyway (Euler
    angles, whose kernel shows why its arguments need no fallback).
``exp_into(x, out)``, ``log_into(x, out)``
    whole 1-D float64 arrays, within 1 ulp of the C library (0.53 ulp of exact): a
    vectorisable pass with ``exp_fast`` / ``log_fast`` (no tables, no fallback; valid
    for ``|x| <= 708`` and for normal positive ``x``), then the C library for the rare
    elements outside (overflow and underflow of exp, zero and subnormal arguments of
    log, inf, NaN), which get its bits.
``sin_poly(r)``, ``atan_poly(z)``
    short-range forms for arguments known to lie in ``|r| <= π/2`` and
    ``0 <= z <= tan(π/8)`` (the slerp kernels): no reduction, generic in the precision.

Accuracy is pinned by ``tests/core/test_mathfn.py`` against ``numpy.longdouble``.
"""

from __future__ import annotations

import math

import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from ._jit import inline, scalar

__all__ = [
    "sincos",
    "atan2",
    "sincosf",
    "atan2f",
    "sincos_fast",
    "atan2_fast",
    "sincos_into",
    "atan2_into",
    "atan2_lite",
    "atan2_lite_nonneg",
    "SINCOS_MAX",
    "exp_fast",
    "log_fast",
    "exp_into",
    "log_into",
]


# --------------------------------------------------------------------------------------
# LLVM-level helpers.
#
# The C-library fallbacks are plain calls of sin/cos/atan2: numba's math.sin is an LLVM
# intrinsic that LLVM may execute speculatively, and in a loop it vectorises it would
# then call the C library for every element instead of the rare ones that need it.
# --------------------------------------------------------------------------------------
def _call_libm(builder, name, args):
    fnty = ir.FunctionType(ir.DoubleType(), [ir.DoubleType()] * len(args))
    fn = builder.module.globals.get(name)
    if fn is None:
        fn = ir.Function(builder.module, fnty, name)
    return builder.call(fn, args)


@intrinsic
def _libm_sincos(typingctx, x):
    sig = types.UniTuple(types.float64, 2)(types.float64)

    def codegen(context, builder, signature, args):
        s = _call_libm(builder, "sin", args)
        c = _call_libm(builder, "cos", args)
        return context.make_tuple(builder, signature.return_type, (s, c))

    return sig, codegen


@intrinsic
def _libm_atan2(typingctx, y, x):
    sig = types.float64(types.float64, types.float64)

    def codegen(context, builder, signature, args):
        return _call_libm(builder, "atan2", args)

    return sig, codegen


@intrinsic
def _fma(typingctx, a, b, c):
    """``a*b + c`` with one rounding (a fused multiply-add instruction where the CPU has
    one, the C library's exact ``fma`` elsewhere)."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        d = ir.DoubleType()
        fn = builder.module.declare_intrinsic("llvm.fma", [d], ir.FunctionType(d, [d] * 3))
        return builder.call(fn, args)

    return sig, codegen


# --------------------------------------------------------------------------------------
# sin and cos.
#
# Range reduction x = k π/2 + r (Cody & Waite, "Software Manual for the Elementary
# Functions", 1980) with π/2 split in four parts, computed from π to 150 digits:
#   C1 = π/2 rounded to a multiple of 2**-32 (33 bits),
#   C2 = (π/2 - C1) rounded to a multiple of 2**-53 (20 bits),
#   C3 = (π/2 - C1 - C2) rounded to 33 bits,
#   C4 = (π/2 - C1 - C2 - C3) rounded to double; |π/2 - C1 - C2 - C3 - C4| < 2e-43.
# tests/core/test_mathfn.py recomputes them.
#
# Exactness for |x| <= SINCOS_MAX = 2**20, so that |k| <= 667544 < 2**20:
#   k*C1, k*C2 and k*C3 are exact (at most 53 bits each);
#   x - k*C1 is exact (Sterbenz: x and k*C1 are within a factor 2 for k != 0);
#   for k != 0, |x| > 0.5, so x, k*C1 and k*C2 are multiples of 2**-53, and so is
#   t = (x - k*C1) - k*C2 with |t| < 1: t is exact;
#   hi + e = t - k*C3 exactly (TwoSum, Knuth TAOCP 4.2.2); what is left are the rounding
#   of k*C4 and the tail of π/2, together below 1e-36. No double with 0 < |x| <= 2**20
#   lies closer to a multiple of π/2 than 6.2e-19 (near 29 π/2; exhaustive search over
#   k with exact integer arithmetic), so hi + lo is r to within 2e-18 relative.
# --------------------------------------------------------------------------------------
_TWO_OVER_PI = 0.6366197723675814
_C1 = 1.5707963267341256  # 0x1.921fb54400000p+0
_C2 = 6.077105485502443e-11  # 0x1.0b46200000000p-34
_C3 = -4.9789962502207207e-17  # -0x1.cb3b399d00000p-55
_C4 = -2.940788670387328e-27  # -0x1.d1fc8f8cbb5bfp-89

SINCOS_MAX = 1048576.0  # 2**20: bound of the exact reduction
_TINY = 7.450580596923828e-09  # 2**-27: below it sin x rounds to x and cos x to 1

# Cephes Math Library 2.8 (S. L. Moshier), sin.c: minimax polynomials on [-π/4, π/4],
#   sin r = r + r**3 S(r**2),   cos r = 1 - r**2/2 + r**4 K(r**2).
_S0 = -1.66666666666666307295e-1
_S1 = 8.33333333332211858878e-3
_S2 = -1.98412698295895385996e-4
_S3 = 2.75573136213857245213e-6
_S4 = -2.50507477628578072866e-8
_S5 = 1.58962301576546568060e-10
_K0 = 4.16666666666665929218e-2
_K1 = -1.38888888888730564116e-3
_K2 = 2.48015872888517045348e-5
_K3 = -2.75573141792967388112e-7
_K4 = 2.08757008419747316778e-9
_K5 = -1.13585365213876817300e-11

# Cephes sinf.c (single precision), the same forms with three coefficients: relative
# error below 2**-27.9 (sin) and 2**-33 (cos) on [-π/4, π/4] in exact arithmetic
# (Sollya 8.0, dirtyinfnorm), so float64 evaluation rounds to float32 within 0.57 ulp.
_SF0 = -1.6666654611e-1
_SF1 = 8.3321608736e-3
_SF2 = -1.9515295891e-4
_KF0 = 4.166664568298827e-2
_KF1 = -1.388731625493765e-3
_KF2 = 2.443315711809948e-5


@inline
def _quadrant(k, s, c, x):
    """sin and cos of ``k π/2 + r`` from ``s, c = sin r, cos r``.

    sin x = [s, c, -s, -c][k mod 4] and cos x = [c, -s, -c, s][k mod 4]. With
    m = k mod 4 in {-2, ..., 2} that is (cos mπ/2) s + (sin mπ/2) c, and
    (cos mπ/2, sin mπ/2) = (1 - |m|, m (2 - |m|)): every product is exact and nothing
    branches (a branch on the quadrant of random input mispredicts half the time, and
    LLVM turns selects on integer conditions into branches).
    """
    m = k - 4.0 * np.rint(0.25 * k)
    am = abs(m)
    ca = 1.0 - am
    sa = m * (2.0 - am)
    sx = ca * s + sa * c
    cx = ca * c - sa * s
    sx = x if abs(x) < _TINY else sx  # sin x rounds to x, and this keeps -0.0
    return sx, cx


@inline
def sincos_fast(x):
    """``(sin x, cos x)`` within 1 ulp for ``|x| <= SINCOS_MAX``; NaN for inf and NaN;
    meaningless beyond (no fallback, so loops calling it can be vectorised)."""
    k = np.rint(x * _TWO_OVER_PI)
    t = (x - k * _C1) - k * _C2
    p = k * _C3
    hi = t - p
    v = hi - t
    lo = ((t - (hi - v)) - (p + v)) - k * _C4
    # sin(hi + lo) = sin hi + lo cos hi and cos(hi + lo) = cos hi - lo sin hi to first
    # order; Estrin's scheme keeps the dependency chains short.
    z = hi * hi
    z2 = z * z
    z4 = z2 * z2
    ps = (_S0 + z * _S1) + (z2 * (_S2 + z * _S3) + z4 * (_S4 + z * _S5))
    pc = (_K0 + z * _K1) + (z2 * (_K2 + z * _K3) + z4 * (_K4 + z * _K5))
    s = hi + ((hi * z) * ps + lo * (1.0 - 0.5 * z))
    hz = 0.5 * z
    w = 1.0 - hz
    # 1 - hz is rounded; (1 - w) - hz is its exact error (as in fdlibm's k_cos.c)
    c = w + (((1.0 - w) - hz) + (z2 * pc - hi * lo))
    return _quadrant(k, s, c, x)


@scalar
def sincos(x):
    """``(sin x, cos x)`` of a float64: within 1 ulp for ``|x| <= 2**20``, the C library
    beyond, for inf and for NaN."""
    if not (abs(x) <= SINCOS_MAX):
        return _libm_sincos(x)
    return sincos_fast(x)


@scalar
def sincosf(x):
    """``(sin x, cos x)`` of a float32, as float32, within 1 float32 ulp."""
    xd = float(x)
    if not (abs(xd) <= SINCOS_MAX):
        s, c = _libm_sincos(xd)
        return np.float32(s), np.float32(c)
    k = np.rint(xd * _TWO_OVER_PI)
    # exact but for the last step, as in sincos_fast; what is left, below 3e-21, is
    # 1e-12 relative to the smallest |r| of a float32 up to 2**20 (4.2e-9, near 161 π/2)
    r = ((xd - k * _C1) - k * _C2) - k * _C3
    z = r * r
    s = r + (r * z) * ((_SF0 + z * _SF1) + (z * z) * _SF2)
    c = (1.0 - 0.5 * z) + (z * z) * ((_KF0 + z * _KF1) + (z * z) * _KF2)
    s, c = _quadrant(k, s, c, xd)
    return np.float32(s), np.float32(c)


@scalar
def sincos_into(x, s, c):
    """``s[i], c[i] = sin x[i], cos x[i]`` over 1-D arrays (``sincos`` accuracy).

    The first pass uses :func:`sincos_fast` and vectorises for contiguous arrays, and
    counts the elements beyond ``SINCOS_MAX`` (or NaN); only when there are any does the
    second recompute them with the C library (a scan with a call in it stays scalar: it
    cost a third of the whole).
    """
    n = x.shape[0]
    outside = 0
    for i in range(n):
        s[i], c[i] = sincos_fast(x[i])
        outside += 0 if abs(x[i]) <= SINCOS_MAX else 1
    if outside:
        for i in range(n):
            if abs(x[i]) > SINCOS_MAX:
                s[i], c[i] = _libm_sincos(x[i])


@scalar
def sincos_scaled_into(a, k, s, c):
    """``s[i], c[i] = sin(k a[i]), cos(k a[i])`` (``k a[i]`` in float64, as
    :func:`sincos_into` of that product: the same bits) in one pass, without the array of
    products; returns how many ``k a[i]`` are not finite."""
    n = a.shape[0]
    outside = 0
    bad = 0
    for i in range(n):
        x = k * a[i]
        s[i], c[i] = sincos_fast(x)
        outside += 0 if abs(x) <= SINCOS_MAX else 1
        bad += 0 if x - x == 0.0 else 1
    if outside:
        for i in range(n):
            x = k * a[i]
            if abs(x) > SINCOS_MAX:
                s[i], c[i] = _libm_sincos(x)
    return bad


# --------------------------------------------------------------------------------------
# atan2.
#
# a = |y|, b = |x|. For x >= 0, atan2 = atan(a/b); for x < 0 (sign bit set), π - atan(a/b).
# atan(a/b) = atan(c) + atan(u), u = (a - c b) / (b + c a), for c in {0, 1/2, 1, 2, ∞}
# chosen by a/b with breaks at 1/4, 23/32, 11/8 and 4, so that |u| <= 1/4. As
# u = (p a - q b) / (p b + q a) with (p, q) = (1, 0), (2, 1), (1, 1), (1, 2), (0, 1) the
# products are exact, and so is the numerator (Sterbenz: c b lies within a factor 2 of a
# in each interval); the denominator's rounding error comes from TwoSum and the
# quotient's from a fused multiply-add, so u is known to about 2**-100 relative. No
# quotient y/x is formed, so |y| >> |x| loses nothing; atan2 scales its inputs by a power
# of two away from overflow and from subnormals. The result is hi + (lo ± atan u) with
# hi + lo = atan(c) or π - atan(c).
# --------------------------------------------------------------------------------------
# atan(c) as hi + lo, from π and atan(1/2) to 120 digits (Machin's formula and the Taylor
# series; the test recomputes them), with (p, q) by interval
_ATAN_P = np.array([1.0, 2.0, 1.0, 1.0, 0.0])
_ATAN_Q = np.array([0.0, 1.0, 1.0, 2.0, 1.0])
_AT1_HI, _AT1_LO = 0.4636476090008061, 2.2698777452961687e-17  # atan(1/2)
_AT2_HI, _AT2_LO = 0.7853981633974483, 3.061616997868383e-17  # atan(1) = π/4
_AT3_HI, _AT3_LO = 1.1071487177940904, 9.40447137356638e-17  # atan(2)
_AT4_HI, _AT4_LO = 1.5707963267948966, 6.123233995736766e-17  # π/2
_ATAN_HI = np.array([0.0, _AT1_HI, _AT2_HI, _AT3_HI, _AT4_HI])
# the steps between consecutive atan(c) are exact (Sterbenz), and so are the partial sums
# _AT1_HI + _AT_D2 (= _AT2_HI), + _AT_D3 (= _AT3_HI), + _AT_D4 (= _AT4_HI)
_AT_D2 = _AT2_HI - _AT1_HI
_AT_D3 = _AT3_HI - _AT2_HI
_AT_D4 = _AT4_HI - _AT3_HI
_AT_STEPS = (_AT1_HI, _AT_D2, _AT_D3, _AT_D4)
_ATAN_LO = np.array([0.0, _AT1_LO, _AT2_LO, _AT3_LO, _AT4_LO])
_PI_HI = 3.141592653589793
_HALF_PI_HI = 0.5 * _PI_HI
_PI_LO = 1.2246467991473532e-16
_ATAN_HUGE = 2.0**1000  # above, atan2 scales by _ATAN_DOWN
_ATAN_SMALL = 2.0**-900  # below, by _ATAN_UP
_ATAN_DOWN = 2.0**-600
_ATAN_UP = 2.0**600

# atan u = u + u**3 A(u**2) on |u| <= 1/4: Sollya 8.0, fpminimax of
# (atan(√z) - √z) / z**1.5 for z in [2**-60, 1/16], relative, double coefficients; the
# relative error of u + u**3 A(u**2) is below 2**-62 (dirtyinfnorm).
_A0 = -0.333333333333333314829616256247390992939472198486328125
_A1 = 0.199999999999978361753250055699027143418788909912109375
_A2 = -0.142857142850141283219045362784527242183685302734375
_A3 = 0.11111111011530726278007108476231223903596401214599609375
_A4 = -9.090901576089875646413673848655889742076396942138671875e-2
_A5 = 7.6919787200185163467125448732986114919185638427734375e-2
_A6 = -6.6580147724049798529932786550489254295825958251953125e-2
_A7 = 5.7468608990576285078244467285912833176553249359130859375e-2
_A8 = -4.08038986383399693291806897832429967820644378662109375e-2
# the same fit with four coefficients, relative error below 2**-30.6, for float32
_AF0 = -0.3333333236338285043842688537552021443843841552734375
_AF1 = 0.199995009375032284371087598628946579992771148681640625
_AF2 = -0.142453556424991745199548631717334501445293426513671875
_AF3 = 0.10053313839247228489437446796728181652724742889404296875


@inline
def _atan2_interval(a, b):
    return int(a > 0.25 * b) + int(a > 0.71875 * b) + int(a > 1.375 * b) + int(a > 4.0 * b)


@inline
def _atan2_frac(a, b, p, q):
    """``u + ulo = (p a - q b) / (p b + q a)``."""
    num = p * a - q * b
    d1 = p * b
    d2 = q * a
    den = d1 + d2
    bv = den - d1
    e = (d1 - (den - bv)) + (d2 - bv)
    den = den if den > 0.0 else 1.0  # y and x both zero: u = 0, the result is hi
    u = num / den
    return u, (_fma(-u, den, num) - u * e) / den


@inline
def _atan_tail(u):
    """``atan(u) - u`` for ``|u| <= 1/4`` (Estrin's scheme: short dependency chains;
    fused multiply-adds, half the floating-point operations)."""
    z = u * u
    z2 = z * z
    z4 = z2 * z2
    lo4 = _fma(z2, _fma(z, _A3, _A2), _fma(z, _A1, _A0))
    hi4 = _fma(z2, _fma(z, _A7, _A6), _fma(z, _A5, _A4))
    pa = _fma(z4 * z4, _A8, _fma(z4, hi4, lo4))
    return (u * z) * pa


@inline
def _atan2_finish(hi, lo, u, tail, x, y):
    """``hi + lo + atan u`` for x >= 0, ``π - (hi + lo + atan u)`` for x <= -0.0, with
    the sign of y. Arithmetic on sg = ±1 and kf = 0 or 1, not selects: LLVM makes
    branches of those in scalar code. For x < 0, h and its rounding error come from
    Fast2Sum(π, -hi) (Dekker 1971)."""
    sg = math.copysign(1.0, x)
    kf = 0.5 - 0.5 * sg
    h = kf * _PI_HI + sg * hi
    l = ((kf * _PI_HI - h) + sg * hi) + (kf * _PI_LO + sg * lo)
    return math.copysign(h + ((l + sg * tail) + sg * u), y)


@inline
def _atan2_breaks(a, b):
    """The interval of ``a/b`` (breaks at 1/4, 23/32, 11/8, 4) as four nested flags."""
    return a > 0.25 * b, a > 0.71875 * b, a > 1.375 * b, a > 4.0 * b


@inline
def _atan2_pq(a, b):
    """The interval of ``a/b`` as flags (:func:`_atan2_breaks`), and its ``(p, q)``, by
    selects."""
    r1, r2, r3, r4 = _atan2_breaks(a, b)
    p = 0.0 if r4 else (1.0 if r2 else (2.0 if r1 else 1.0))
    q = 1.0 if r4 else (2.0 if r3 else (1.0 if r1 else 0.0))
    return r1, r2, r3, r4, p, q


@inline
def atan2_fast(y, x):
    """``atan2(y, x)`` within 1 ulp for finite ``(y, x)`` with ``|y| + |x|`` zero or in
    ``[2**-900, 2**1000]`` (signed zeros as ``math.atan2``); NaN for NaN. No fallback and
    no rescaling: tinier inputs lose a few ulp, larger ones and inf give garbage.

    Selects instead of the table lookups of :func:`atan2`, so that it vectorises.
    """
    a = abs(y)
    b = abs(x)
    r1, r2, r3, r4, p, q = _atan2_pq(a, b)
    hi = _AT1_HI if r1 else 0.0
    lo = _AT1_LO if r1 else 0.0
    hi = _AT2_HI if r2 else hi
    lo = _AT2_LO if r2 else lo
    hi = _AT3_HI if r3 else hi
    lo = _AT3_LO if r3 else lo
    hi = _AT4_HI if r4 else hi
    lo = _AT4_LO if r4 else lo
    u, ulo = _atan2_frac(a, b, p, q)
    return _atan2_finish(hi, lo, u, _atan_tail(u) + ulo, x, y)


@inline
def atan2_lite(y, x):
    """``atan2(y, x)`` within 3 ulp on :func:`atan2_fast`'s domain (signed zeros as
    ``math.atan2``, NaN for NaN): the same reduction and polynomial, with one rounding
    of the quotient and of each sum left uncorrected."""
    sg = math.copysign(1.0, x)
    # (0.5 - 0.5 sg) π + sg r with exact products: two fused multiply-adds, same bits
    kpi = _fma(-_HALF_PI_HI, sg, _HALF_PI_HI)
    return math.copysign(_fma(sg, atan2_lite_nonneg(abs(y), abs(x)), kpi), y)


@inline
def atan2_lite_nonneg(a, b):
    """:func:`atan2_lite` of ``a, b >= 0`` (the same bits), without the quadrant logic.

    Written for the vectoriser: the interval flags as 0.0/1.0, ``(p, q)`` as their sums
    and ``atan(c)`` as a sum of exact steps (:data:`_AT_STEPS`), not chains of selects,
    which LLVM turns into masks and blends (``tests/core/test_mathfn.py`` checks the bits
    against the select form; benchmarks/bench_mathfn.py times both)."""
    r1, r2, r3, r4 = _atan2_breaks(a, b)
    f1 = 1.0 if r1 else 0.0
    f2 = 1.0 if r2 else 0.0
    f3 = 1.0 if r3 else 0.0
    f4 = 1.0 if r4 else 0.0
    p = (1.0 + f1) - (f2 + f4)  # 1, 2, 1, 1, 0 by interval (the flags are nested)
    q = (f1 + f3) - f4  # 0, 1, 1, 2, 1
    hi = (((_AT1_HI if r1 else 0.0) + (_AT_D2 if r2 else 0.0)) + (_AT_D3 if r3 else 0.0)) + (
        _AT_D4 if r4 else 0.0
    )
    den = _fma(p, b, q * a)  # products exact: one rounding, as p b + q a
    u = _fma(p, a, -(q * b)) / (den if den > 0.0 else 1.0)  # a and b both zero: u = 0
    return hi + (u + _atan_tail(u))


@scalar
def atan2(y, x):
    """``atan2(y, x)`` of float64s within 1 ulp; special cases as ``math.atan2``."""
    if not (abs(y) < math.inf and abs(x) < math.inf):  # inf and NaN: the C library
        return _libm_atan2(y, x)
    m = abs(y) + abs(x)
    if m > _ATAN_HUGE or m < _ATAN_SMALL:  # rare: an exact rescaling
        sc = _ATAN_DOWN if m > _ATAN_HUGE else _ATAN_UP
        y = y * sc
        x = x * sc
    # table lookups: in scalar code LLVM would turn the selects of atan2_fast into
    # branches, which random input mispredicts
    a = abs(y)
    b = abs(x)
    i = _atan2_interval(a, b)
    u, ulo = _atan2_frac(a, b, _ATAN_P[i], _ATAN_Q[i])
    return _atan2_finish(_ATAN_HI[i], _ATAN_LO[i], u, _atan_tail(u) + ulo, x, y)


@scalar
def atan2f(y, x):
    """``atan2(y, x)`` of float32s, as float32, within 1 float32 ulp."""
    yd = float(y)
    xd = float(x)
    if not (abs(yd) + abs(xd) < math.inf):  # inf and NaN: the C library
        return np.float32(_libm_atan2(yd, xd))
    a = abs(yd)  # float32 magnitudes: no overflow, no subnormals in float64
    b = abs(xd)
    i = _atan2_interval(a, b)
    p = _ATAN_P[i]
    q = _ATAN_Q[i]
    d = p * b + q * a
    u = (p * a - q * b) / (d if d > 0.0 else 1.0)  # zeros: u = 0
    z = u * u
    tail = (u * z) * ((_AF0 + z * _AF1) + (z * z) * (_AF2 + z * _AF3))
    sg = math.copysign(1.0, xd)
    r = (0.5 - 0.5 * sg) * _PI_HI + sg * (_ATAN_HI[i] + (u + tail))  # as _atan2_finish
    return np.float32(math.copysign(r, yd))


@scalar
def atan2_into(y, x, out):
    """``out[i] = atan2(y[i], x[i])`` over 1-D arrays, within 1 ulp.

    The first pass uses :func:`atan2_fast` and vectorises for contiguous arrays; the
    second recomputes the rare elements outside its domain (huge, tiny, infinite, NaN)
    with the C library, which gives them its bits (as :func:`exp_into` and
    :func:`log_into` do). Not :func:`atan2`: its own compile (0.2-0.3 s) would be part
    of every first call that needs arc tangents of a block.
    """
    outside = 0
    for i in range(out.shape[0]):
        out[i] = atan2_fast(y[i], x[i])
        outside += 1 - int(_in_fast_domain(abs(y[i]) + abs(x[i])))
    if outside:
        _atan2_fix(y, x, out)


@inline
def _atan2_fix(y, x, out):
    """Second pass of :func:`atan2_into`, run only when its first (vectorised) pass
    counted elements outside ``atan2_fast``'s domain: the C library for those."""
    for i in range(out.shape[0]):
        if not _in_fast_domain(abs(y[i]) + abs(x[i])):
            out[i] = _libm_atan2(y[i], x[i])


@inline
def _in_fast_domain(m):
    return (m <= _ATAN_HUGE) & ((m >= _ATAN_SMALL) | (m == 0.0))


# ---------------------------------------------------------------- short-range polynomials
# For arguments already known to lie in a small interval (the slerp weights and the
# 4-D chord angle of :mod:`quatkit._kernels.interpolate._slerp`): no range reduction, no
# interval selection, generic in the working precision ``T = type(x)`` (float32 input is
# computed in float32 with shorter polynomials), evaluated by Horner's rule.


@inline
def sin_poly(r):
    """``sin(r)`` for ``|r| ≤ π/2``: least-squares fits at Chebyshev nodes of
    ``(sin r − r)/r³`` in ``r²``; within 2.2 ulp of 1 (float64) and 1 ulp (float32)."""
    T = type(r)
    r2 = r * r
    if T(1.0) + T(1e-10) == T(1.0):  # float32
        p = T(2.6348154733568663e-06)
        p = p * r2 - T(0.00019822761532850564)
        p = p * r2 + T(0.008333242498338223)
        p = p * r2 - T(0.1666666567325592)
    else:
        p = T(2.6902705739446537e-15)
        p = p * r2 - T(7.640181473631703e-13)
        p = p * r2 + T(1.6058838056831776e-10)
        p = p * r2 - T(2.5052105012640738e-08)
        p = p * r2 + T(2.7557319193146634e-06)
        p = p * r2 - T(0.0001984126984112282)
        p = p * r2 + T(0.00833333333333298)
        p = p * r2 - T(0.16666666666666663)
    return r + r * r2 * p


@inline
def atan_poly(z):
    """``atan(z)`` for ``0 ≤ z ≤ tan(π/8)``: fits as for :func:`sin_poly`; within 0.9 ulp
    (float64) and 0.6 ulp (float32), relative."""
    T = type(z)
    z2 = z * z
    if T(1.0) + T(1e-10) == T(1.0):  # float32
        p = T(-0.06459376215934753)
        p = p * z2 + T(0.10746298730373383)
        p = p * z2 - T(0.1426423192024231)
        p = p * z2 + T(0.1999955028295517)
        p = p * z2 - T(0.3333333134651184)
    else:
        p = T(-0.019065209697228566)
        p = p * z2 + T(0.039129199551729436)
        p = p * z2 - T(0.0508141764580167)
        p = p * z2 + T(0.05857260265335719)
        p = p * z2 - T(0.06664391322988604)
        p = p * z2 + T(0.0769217293732707)
        p = p * z2 - T(0.0909090402969027)
        p = p * z2 + T(0.11111110997624174)
        p = p * z2 - T(0.1428571428435411)
        p = p * z2 + T(0.1999999999999297)
        p = p * z2 - T(0.3333333333333329)
    return z + z * z2 * p


# -------------------------------------------------------------------------- exp and log
# Vectorisable forms of exp and log for float64 arrays (the exponent of a quaternion's
# scalar part, the logarithm of its norm), without tables (a table lookup would be a
# gather in a vectorised loop): range reductions by powers of two through the bits of
# the argument, polynomials evaluated with fused multiply-adds, and the last sums in
# double-word arithmetic, so that a result carries one rounding plus a few hundredths of
# an ulp (tests/core/test_mathfn.py pins within 1 ulp of exact and of the C library, and
# how often the bits differ from the C library's).


@intrinsic
def _bits(typingctx, x):
    """The IEEE-754 bits of a float64 as an int64."""
    sig = types.int64(types.float64)

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))

    return sig, codegen


@intrinsic
def _from_bits(typingctx, b):
    """The float64 whose IEEE-754 bits are the int64 ``b``."""
    sig = types.float64(types.int64)

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())

    return sig, codegen


@intrinsic
def _libm_exp(typingctx, x):
    sig = types.float64(types.float64)

    def codegen(context, builder, signature, args):
        return _call_libm(builder, "exp", args)

    return sig, codegen


@intrinsic
def _libm_log(typingctx, x):
    sig = types.float64(types.float64)

    def codegen(context, builder, signature, args):
        return _call_libm(builder, "log", args)

    return sig, codegen


# ln 2 = _LN2_HI + _LN2_LO (fdlibm 5.3, e_exp.c and e_log.c): _LN2_HI has 32 significant
# bits, so k * _LN2_HI is exact for |k| < 2**21; |ln 2 - _LN2_HI - _LN2_LO| < 1.2e-26.
# tests/core/test_mathfn.py recomputes them.
_LN2_HI = 6.93147180369123816490e-01  # 0x1.62e42fee00000p-1
_LN2_LO = 1.90821492927058770002e-10  # 0x1.a39ef35793c76p-33
_INV_LN2 = 1.4426950408889634  # 1/ln 2 rounded
_TWO52 = 4503599627370496.0  # 2**52: k + 2**52 holds the integer k in its low bits
_EXP_MAX = 708.0  # |x| <= 708: k = rint(x/ln 2) in [-1021, 1021] and exp(x) is normal
_MIN_NORMAL = 2.2250738585072014e-308  # 2**-1022
_SQRT2 = 1.4142135623730951
_MANT = 0x000FFFFFFFFFFFFF  # mantissa bits of a float64
_ONE_BITS = 0x3FF0000000000000  # the bits of 1.0
_TWO52_BITS = 0x4330000000000000  # the bits of 2**52

# exp r = 1 + r + r**2/2 + r**3 P(r) on |r| <= ln(2)/2: P is the Taylor series
# 1/3! + r/4! + ... + r**11/14!, the coefficients 1/k! rounded to double; the terms left
# out are below |r|**15/15! / (1 - |r|/16) < 1e-19, 2**-63.
_EXP_P = tuple(1.0 / math.factorial(k) for k in range(3, 15))
_E3, _E4, _E5, _E6, _E7, _E8, _E9, _E10, _E11, _E12, _E13, _E14 = _EXP_P

# log(1 + f) = 2 atanh s = 2 s + s R(s**2) with s = f/(2 + f), |s| <= 3 - 2√2 = 0.1716:
# fdlibm 5.3, e_log.c, Lg1 ... Lg7, |R(z) - (Lg1 z + ... + Lg7 z**7)| <= 2**-58.45.
_LG1 = 6.666666666666735130e-01
_LG2 = 3.999999999940941908e-01
_LG3 = 2.857142874366239149e-01
_LG4 = 2.222219843214978396e-01
_LG5 = 1.818357216161805012e-01
_LG6 = 1.531383769920937332e-01
_LG7 = 1.479819860511658591e-01
_THIRD = 1.0 / 3.0
_NEAR1 = 2.0**-25


@inline
def _pow2i(k):
    """``2**k`` for an integer-valued float64 ``k`` in [-1022, 1023], from its bits: the
    low bits of ``k + 1023 + 2**52`` shifted into the exponent field."""
    return _from_bits(_bits(k + (_TWO52 + 1023.0)) << 52)


@inline
def _exp_taylor(r):
    """``P(r)`` of the exp polynomial by Horner's rule with fused multiply-adds."""
    p = _fma(r, _E14, _E13)
    p = _fma(r, p, _E12)
    p = _fma(r, p, _E11)
    p = _fma(r, p, _E10)
    p = _fma(r, p, _E9)
    p = _fma(r, p, _E8)
    p = _fma(r, p, _E7)
    p = _fma(r, p, _E6)
    p = _fma(r, p, _E5)
    p = _fma(r, p, _E4)
    return _fma(r, p, _E3)


@inline
def exp_fast(x):
    """``exp(x)`` of a float64 within 0.53 ulp (measured, tests/core/test_mathfn.py) for
    ``|x| <= 708`` (results in the normal range); meaningless outside, NaN and inf
    included (no fallback, so loops calling it can be vectorised).

    x = k ln 2 + r (Cody & Waite) with k x ln2_hi exact and x - k ln2_hi exact
    (Sterbenz), r = rh + rl to about 2**-75; then 1 + r + r**2/2 + r**3 P(r) with
    1 + rh and rh**2 split exactly (Fast2Sum, and a fused multiply-add for the square),
    and 1 + rh + rh**2/2 summed exactly too, so that next to the final rounding only
    the roundings of terms below r**3/6 < 0.007 remain; the scaling by 2**k is exact.
    """
    xd = float(x)
    k = np.rint(xd * _INV_LN2)
    hi = xd - k * _LN2_HI
    lo = k * _LN2_LO
    r = hi - lo
    rl = (hi - r) - lo
    a = 1.0 + r
    al = (1.0 - a) + r
    r2 = r * r
    r2l = _fma(r, r, -r2)
    h2 = 0.5 * r2
    u = a + h2
    ul = (a - u) + h2  # Fast2Sum: a >= 0.65 > h2
    t = _fma(rl, u, al) + _fma(r2 * r, _exp_taylor(r), 0.5 * r2l)  # rl: times exp r
    return (u + (ul + t)) * _pow2i(k)


@inline
def log_fast(x):
    """``log(x)`` of a float64 within 0.53 ulp (measured, tests/core/test_mathfn.py) for
    normal positive finite ``x``; meaningless for zero, subnormals, negative numbers, inf
    and NaN (no fallback, so loops calling it can be vectorised).

    x = 2**e m with m in [√2/2, √2] from the bits of x; log x = e ln 2 + log(1 + f),
    f = m - 1 exact, by the series in s = f/(2 + f) (fdlibm's), with s = sh + sl to
    about 2**-100 (the division's remainder by a fused multiply-add) and e ln2_hi + 2 sh
    summed exactly (Fast2Sum): next to the final rounding only the roundings of
    s R (below 1% of the result) and of the low parts remain. Within 2**-25 of 1 the
    series in f itself, which rounds as the C library does there.
    """
    b = _bits(float(x))
    e = _from_bits((b >> 52) | _TWO52_BITS) - (_TWO52 + 1023.0)  # unbiased exponent
    m = _from_bits((b & _MANT) | _ONE_BITS)  # in [1, 2)
    big = m > _SQRT2
    m = 0.5 * m if big else m  # exact
    e = e + 1.0 if big else e
    f = m - 1.0  # exact (Sterbenz)
    d = 2.0 + f
    dl = (2.0 - d) + f  # d + dl = 2 + f exactly (Fast2Sum)
    inv = 1.0 / d
    s = f * inv
    sl = (_fma(-s, d, f) - s * dl) * inv  # s + sl = f/(2 + f) to about 2**-100
    z = s * s
    rz = _fma(z, _LG7, _LG6)
    rz = _fma(z, rz, _LG5)
    rz = _fma(z, rz, _LG4)
    rz = _fma(z, rz, _LG3)
    rz = _fma(z, rz, _LG2)
    rz = _fma(z, rz, _LG1) * z
    h0 = e * _LN2_HI  # exact
    t = 2.0 * s
    h = h0 + t
    hl = t - (h - h0)  # Fast2Sum: |h0| >= 0.69 > |t| unless h0 = 0
    # sl enters through the derivative of 2 atanh s, 2/(1 - z) = 2 + 2z to first order
    sl2 = 2.0 * sl
    g = h + (hl + _fma(s, rz, _fma(e, _LN2_LO, _fma(sl2, z, sl2))))
    # Near 1 (the norms of unit quaternions, 1 ± a few ulp) log x = f - f**2/2 + f**3/3
    # lies within 2**-50 ulp of a midpoint between doubles, and the split 2 sh + (...)
    # loses the last bits that decide the rounding: there, f + c, c = -f**2/2 + f**3/3
    # in one double (f**2 exact with its fused multiply-add error), for |f| < 2**-25
    # (the next term, f**4/4, is below 2**-75 |f|).
    f2 = f * f
    c = (f2 * (f * _THIRD) - 0.5 * _fma(f, f, -f2)) - 0.5 * f2
    near = (abs(f) < _NEAR1) & (e == 0.0)
    return f + c if near else g


@inline
def _exp_in_fast_domain(x):
    return abs(x) <= _EXP_MAX


@inline
def _log_in_fast_domain(x):
    return (x >= _MIN_NORMAL) & (x < math.inf)


@scalar
def exp_into(x, out):
    """``out[i] = exp(x[i])`` over 1-D float64 arrays (``x`` and ``out`` distinct),
    within 1 ulp of the C library (0.53 ulp of exact).

    The first pass uses :func:`exp_fast` and vectorises for contiguous arrays; the second
    recomputes the elements outside ``|x| <= 708`` (overflow, subnormal and zero
    results, inf, NaN) with the C library, so they are its bits.
    """
    outside = 0
    for i in range(out.shape[0]):
        out[i] = exp_fast(x[i])
        outside += 1 - int(_exp_in_fast_domain(x[i]))
    if outside:
        for i in range(out.shape[0]):
            if not _exp_in_fast_domain(x[i]):
                out[i] = _libm_exp(x[i])


@scalar
def log_into(x, out):
    """``out[i] = log(x[i])`` over 1-D float64 arrays (``x`` and ``out`` distinct),
    within 1 ulp of the C library (0.53 ulp of exact).

    The first pass uses :func:`log_fast` and vectorises for contiguous arrays; the second
    recomputes zero, subnormal, negative, infinite and NaN elements with the C library,
    so they are its bits.
    """
    outside = 0
    for i in range(out.shape[0]):
        out[i] = log_fast(x[i])
        outside += 1 - int(_log_in_fast_domain(x[i]))
    if outside:
        for i in range(out.shape[0]):
            if not _log_in_fast_domain(x[i]):
                out[i] = _libm_log(x[i])

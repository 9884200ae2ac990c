"""Scalar math for the kernels (quatkit._kernels._mathfn) against references.

References: numpy.longdouble (80-bit on x86-64 Linux: 11 more bits than float64, so an
error is measured to about 1/2000 ulp) for accuracy, ``math`` for the special cases, and
exact integer/decimal arithmetic for the constants and for the premise of the range
reduction's proof.
"""

from __future__ import annotations

import itertools
import math
from decimal import Decimal, getcontext
from fractions import Fraction

import numba
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from quatkit._kernels import _mathfn as mf

pytestmark = pytest.mark.skipif(
    np.finfo(np.longdouble).nmant < 63, reason="the reference needs an 80-bit longdouble"
)

F64_MAX = np.finfo(np.float64).max
F32_MAX = float(np.finfo(np.float32).max)


@numba.njit
def _sincos_loop(x, s, c):
    for i in range(x.shape[0]):
        s[i], c[i] = mf.sincos(x[i])


@numba.njit
def _sincos_fast_loop(x, s, c):
    for i in range(x.shape[0]):
        s[i], c[i] = mf.sincos_fast(x[i])


@numba.njit
def _sincosf_loop(x, s, c):
    for i in range(x.shape[0]):
        s[i], c[i] = mf.sincosf(x[i])


@numba.njit
def _atan2_loop(y, x, out):
    for i in range(x.shape[0]):
        out[i] = mf.atan2(y[i], x[i])


@numba.njit
def _atan2_fast_loop(y, x, out):
    for i in range(x.shape[0]):
        out[i] = mf.atan2_fast(y[i], x[i])


@numba.njit
def _atan2_lite_loop(y, x, out):
    for i in range(x.shape[0]):
        out[i] = mf.atan2_lite(y[i], x[i])


# (loop, ulp bound, its domain of |y| + |x| as exponents of 10)
ATAN2_VARIANTS = {"atan2": (_atan2_loop, 1.0, None), "lite": (_atan2_lite_loop, 3.0, (-270, 300))}


@numba.njit
def _atan2f_loop(y, x, out):
    for i in range(x.shape[0]):
        out[i] = mf.atan2f(y[i], x[i])


def sincos_arrays(x, loop=_sincos_loop):
    s = np.empty_like(x)
    c = np.empty_like(x)
    loop(x, s, c)
    return s, c


def atan2_array(y, x, loop=_atan2_loop):
    out = np.empty_like(y)
    loop(y, x, out)
    return out


def ulp_error(got, ref, dtype=np.float64):
    """|got - ref| in units of the last place of ref rounded to dtype (ref: longdouble)."""
    ref = np.asarray(ref, np.longdouble)
    ulp = np.spacing(np.abs(ref.astype(dtype))).astype(np.longdouble)
    return np.abs(np.asarray(got).astype(np.longdouble) - ref) / ulp


def max_ulp(got, ref, dtype=np.float64) -> float:
    return float(ulp_error(got, ref, dtype).max())


def same(a, b) -> bool:
    """Bitwise equality of two floats, NaN equal to NaN, the sign of zero significant."""
    a = float(a)
    b = float(b)
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return a == b and math.copysign(1.0, a) == math.copysign(1.0, b)


def log_uniform(rng, lo, hi, n):
    return np.exp(rng.uniform(np.log(lo), np.log(hi), n)) * rng.choice([-1.0, 1.0], n)


# ---------------------------------------------------------------------- exact constants
def _pi(digits=150) -> Fraction:
    getcontext().prec = digits

    def atan_series(x: Decimal) -> Decimal:
        total, term, k, x2 = x, x, 1, x * x
        while abs(term) > Decimal(10) ** (-digits):
            term *= -x2
            k += 2
            total += term / k
        return total

    pi = 16 * atan_series(Decimal(1) / 5) - 4 * atan_series(Decimal(1) / 239)
    # atan(1/2), needed for the atan2 tables, by the same series
    _pi.atan_half = Fraction(atan_series(Decimal(1) / 2))
    return Fraction(pi)


PI = _pi()
ATAN_HALF = _pi.atan_half


def round_to_multiple(v: Fraction, exp: int) -> Fraction:
    return Fraction(round(v / Fraction(2) ** exp)) * Fraction(2) ** exp


def test_reduction_constants_are_the_claimed_splits_of_pi_over_2():
    half_pi = PI / 2
    c1 = round_to_multiple(half_pi, -32)
    c2 = round_to_multiple(half_pi - c1, -53)
    rest = half_pi - c1 - c2
    c3 = round_to_multiple(rest, math.floor(math.log2(abs(float(rest)))) - 32)
    c4 = Fraction(float(half_pi - c1 - c2 - c3))
    assert (Fraction(mf._C1), Fraction(mf._C2), Fraction(mf._C3), Fraction(mf._C4)) == (
        c1, c2, c3, c4)
    # the bit budgets the exactness argument relies on (k < 2**20)
    assert (c1 * 2**32).denominator == 1 and abs(c1 * 2**32) < 2**33
    assert (c2 * 2**53).denominator == 1 and abs(c2 * 2**53) < 2**20
    m3 = abs(c3) / Fraction(2) ** (math.floor(math.log2(abs(float(c3)))) - 32)
    assert m3.denominator == 1 and m3 < 2**33
    assert abs(float(half_pi - c1 - c2 - c3 - c4)) < 2e-43
    assert mf._TWO_OVER_PI == float(1 / half_pi)
    assert round(Fraction(mf.SINCOS_MAX) / half_pi) == 667544 < 2**20


def test_atan_constants_are_hi_lo_pairs():
    values = [Fraction(0), ATAN_HALF, PI / 4, PI / 2 - ATAN_HALF, PI / 2]
    for hi, lo, v in zip(mf._ATAN_HI, mf._ATAN_LO, values):
        assert float(v) == hi
        assert float(v - Fraction(float(hi))) == lo
    assert (mf._PI_HI, mf._PI_LO) == (float(PI), float(PI - Fraction(float(PI))))


def _closest_to_multiples_of_half_pi(kmax: int, mantissa_bits: int) -> tuple[float, int]:
    """Smallest |x - k π/2| over the floats x nearest to k π/2, 1 <= k <= kmax."""
    shift = 300
    p = int(PI / 2 * 2**shift)
    best, best_k = math.inf, 0
    for k in range(1, kmax + 1):
        v = k * p
        ulp = 1 << (v.bit_length() - 1 - (mantissa_bits - 1))
        d = v % ulp
        d = min(d, ulp - d)
        if d < best:
            best, best_k = d, k
    return best / 2**shift, best_k


def test_smallest_reduced_argument_claimed_in_the_proof():
    # every double (and float32) up to 2**20 in magnitude has k <= 667544
    r64, k64 = _closest_to_multiples_of_half_pi(667544, 53)
    assert k64 == 29 and 6.1e-19 < r64 < 6.2e-19
    r32, k32 = _closest_to_multiples_of_half_pi(667544, 24)
    assert k32 == 161 and 4.1e-9 < r32 < 4.2e-9


# ---------------------------------------------------------------------- sincos, float64
@pytest.mark.parametrize("scale", [1e-300, 1e-8, 1.0, np.pi / 4, 10.0, 1e3, 1e5, 2.0**20])
def test_sincos_within_one_ulp(scale):
    rng = np.random.default_rng(int(np.log2(scale)) + 1100)
    x = rng.uniform(-scale, scale, 100_000)
    s, c = sincos_arrays(x)
    xl = x.astype(np.longdouble)
    assert max_ulp(s, np.sin(xl)) <= 1.0
    assert max_ulp(c, np.cos(xl)) <= 1.0


def test_sincos_near_multiples_of_quarter_pi():
    rng = np.random.default_rng(7)
    k = rng.integers(-1_335_000, 1_335_000, 50_000)
    base = k * (np.pi / 4)  # within a few ulp of k π/4
    steps = rng.integers(-6, 7, k.size) * np.spacing(np.abs(base))
    x = np.concatenate([base + steps, (2 * k + 1) * (np.pi / 4) + rng.uniform(-1e-9, 1e-9, k.size)])
    x = x[np.abs(x) <= mf.SINCOS_MAX]
    s, c = sincos_arrays(x)
    xl = x.astype(np.longdouble)
    assert max_ulp(s, np.sin(xl)) <= 1.0
    assert max_ulp(c, np.cos(xl)) <= 1.0


def test_sincos_at_the_double_closest_to_a_multiple_of_half_pi():
    x0 = float(29 * PI / 2)
    x = np.array([np.nextafter(x0, 0.0), x0, np.nextafter(x0, 100.0)])
    x = np.concatenate([x, -x])
    s, c = sincos_arrays(x)
    xl = x.astype(np.longdouble)
    assert max_ulp(s, np.sin(xl)) <= 0.51
    assert max_ulp(c, np.cos(xl)) <= 0.51


def test_sincos_special_values():
    assert [same(v, r) for v, r in zip(mf.sincos(0.0), (0.0, 1.0))] == [True, True]
    assert [same(v, r) for v, r in zip(mf.sincos(-0.0), (-0.0, 1.0))] == [True, True]
    for x in (math.inf, -math.inf, math.nan):
        s, c = mf.sincos(x)
        assert math.isnan(s) and math.isnan(c)
    for x in (5e-324, -5e-324, 2.2250738585072014e-308, 1e-300, -7.4e-9):
        assert mf.sincos(x) == (x, 1.0)


def test_sincos_beyond_the_bound_is_the_c_library():
    above = np.nextafter(mf.SINCOS_MAX, math.inf)
    for x in (above, -above, 3e6, 1e10, 1e22, 1e300, F64_MAX):
        s, c = mf.sincos(x)
        assert same(s, math.sin(x)) and same(c, math.cos(x))


def test_sincos_fast_is_sincos_inside_its_domain():
    rng = np.random.default_rng(3)
    x = np.concatenate([rng.uniform(-mf.SINCOS_MAX, mf.SINCOS_MAX, 50_000),
                        rng.uniform(-4, 4, 50_000), [0.0, -0.0, mf.SINCOS_MAX, -5e-324]])
    for a, b in zip(sincos_arrays(x, _sincos_fast_loop), sincos_arrays(x)):
        assert np.array_equal(a, b) and np.array_equal(np.signbit(a), np.signbit(b))
    s, c = sincos_arrays(np.array([math.inf, -math.inf, math.nan]), _sincos_fast_loop)
    assert np.isnan(s).all() and np.isnan(c).all()


def test_sincos_into_matches_sincos_with_the_fallback():
    rng = np.random.default_rng(4)
    x = rng.uniform(-10, 10, 1001)
    x[::7] = np.resize([3e6, math.inf, math.nan, -1e300, -0.0, 5e-324, 2.0**20], x[::7].size)
    s, c = np.empty_like(x), np.empty_like(x)
    mf.sincos_into(x, s, c)
    for xi, si, ci in zip(x, s, c):
        ref = mf.sincos(xi)
        assert same(si, ref[0]) and same(ci, ref[1])
    xs = np.ascontiguousarray(np.stack([x, x]).T)[:, 1]  # strided view
    s2, c2 = np.empty_like(x), np.empty_like(x)
    mf.sincos_into(xs, s2, c2)
    assert np.array_equal(s2, s, equal_nan=True) and np.array_equal(c2, c, equal_nan=True)


@settings(max_examples=300, deadline=None)
@given(st.floats(-mf.SINCOS_MAX, mf.SINCOS_MAX))
def test_sincos_property(x):
    s, c = mf.sincos(x)
    xl = np.longdouble(x)
    assert max_ulp(np.array([s]), np.array([np.sin(xl)])) <= 1.0
    assert max_ulp(np.array([c]), np.array([np.cos(xl)])) <= 1.0
    assert abs(s * s + c * c - 1.0) <= 4e-16


# ---------------------------------------------------------------------- sincos, float32
@pytest.mark.parametrize("scale", [1e-30, 1e-3, 1.0, 1e3, 2.0**20])
def test_sincosf_within_one_float32_ulp(scale):
    rng = np.random.default_rng(int(np.log2(scale)) + 2200)
    x = rng.uniform(-scale, scale, 100_000).astype(np.float32)
    s, c = sincos_arrays(x, _sincosf_loop)
    assert s.dtype == np.float32 and c.dtype == np.float32
    xl = x.astype(np.longdouble)
    assert max_ulp(s, np.sin(xl), np.float32) <= 1.0
    assert max_ulp(c, np.cos(xl), np.float32) <= 1.0


def test_sincosf_special_values_and_fallback():
    mf.sincosf(np.float32(0.5))
    sig = [s for s in mf.sincosf.nopython_signatures if s.args == (numba.float32,)]
    assert sig and sig[0].return_type == numba.types.UniTuple(numba.float32, 2)
    s, c = mf.sincosf(np.float32(-0.0))
    assert same(s, -0.0) and c == 1.0
    tiny = np.float32(1e-45)
    assert mf.sincosf(tiny) == (float(tiny), 1.0)
    for x in (math.inf, -math.inf, math.nan):
        assert all(math.isnan(v) for v in mf.sincosf(np.float32(x)))
    for x in (np.float32(3e6), np.float32(-1e20), np.float32(F32_MAX)):
        s, c = mf.sincosf(x)
        assert s == float(np.float32(math.sin(float(x))))
        assert c == float(np.float32(math.cos(float(x))))


# ---------------------------------------------------------------------- atan2, float64
SPECIAL = [0.0, -0.0, math.inf, -math.inf, math.nan]
OTHERS = [5e-324, -5e-324, 2.2250738585072014e-308, 1e-300, -0.5, 1.0, -3.0, 1e300,
          -F64_MAX, F64_MAX]


def test_atan2_special_cases_are_exactly_math_atan2():
    values = SPECIAL + OTHERS
    pairs = [(y, x) for y, x in itertools.product(values, values)
             if y in SPECIAL or x in SPECIAL or math.isnan(y) or math.isnan(x)]
    assert len(pairs) == 125
    for y, x in pairs:
        assert same(mf.atan2(y, x), math.atan2(y, x)), (y, x)
    y = np.array([p[0] for p in pairs])
    x = np.array([p[1] for p in pairs])
    out = np.empty_like(y)
    mf.atan2_into(y, x, out)
    assert all(same(o, math.atan2(a, b)) for o, a, b in zip(out, y, x))


def test_atan2_extreme_finite_pairs():
    values = OTHERS + [F64_MAX / 3, 4.9e-322, 1e-310]
    y, x = (np.array(v) for v in zip(*itertools.product(values, values)))
    ref = np.arctan2(y.astype(np.longdouble), x.astype(np.longdouble))
    assert max_ulp(atan2_array(y, x), ref) <= 1.0


@pytest.mark.parametrize("variant", ATAN2_VARIANTS)
@pytest.mark.parametrize("lo,hi", [(1e-300, 1e300), (1e-5, 1e5), (1e-320, 1e-300),
                                   (1e290, F64_MAX)])
def test_atan2_within_its_ulp_bound_over_magnitudes_and_quadrants(lo, hi, variant):
    loop, bound, domain = ATAN2_VARIANTS[variant]
    if domain is not None:  # the part of the range inside the variant's domain
        lo, hi = max(lo, 10.0 ** domain[0]), min(hi, 10.0 ** domain[1])
        if lo >= hi:
            return
    rng = np.random.default_rng(int(np.log10(lo) + 400))
    y = log_uniform(rng, lo, hi, 100_000)
    x = log_uniform(rng, lo, hi, 100_000)
    ref = np.arctan2(y.astype(np.longdouble), x.astype(np.longdouble))
    err = max_ulp(atan2_array(y, x, loop), ref)
    assert err <= bound
    if variant == "lite" and (lo, hi) == (1e-5, 1e5):  # not the 1-ulp one renamed
        assert err > 1.0
    assert {(1, 1), (1, -1), (-1, 1), (-1, -1)} == set(zip(np.sign(y), np.sign(x)))


@pytest.mark.parametrize("variant", ATAN2_VARIANTS)
@pytest.mark.parametrize("ratio", [0.25, 0.71875, 1.375, 4.0, 2.0**-30, 2.0**30, 1e200])
def test_atan2_near_interval_breaks_and_far_apart(ratio, variant):
    loop, bound, _ = ATAN2_VARIANTS[variant]
    rng = np.random.default_rng(11)
    x = log_uniform(rng, 1e-3, 1e3, 50_000)
    y = x * ratio * (1 + rng.uniform(-1e-6, 1e-6, x.size)) * rng.choice([-1.0, 1.0], x.size)
    ok = np.isfinite(y) & (y != 0)
    y, x = y[ok], x[ok]
    ref = np.arctan2(y.astype(np.longdouble), x.astype(np.longdouble))
    assert max_ulp(atan2_array(y, x, loop), ref) <= bound


def test_atan2_fast_is_atan2_inside_its_domain():
    rng = np.random.default_rng(5)
    y = np.concatenate([log_uniform(rng, 1e-250, 1e250, 50_000), [0.0, -0.0, 0.0, -0.0, 1.0]])
    x = np.concatenate([log_uniform(rng, 1e-250, 1e250, 50_000), [0.0, 0.0, -0.0, -0.0, 0.0]])
    a = atan2_array(y, x, _atan2_fast_loop)
    b = atan2_array(y, x)
    assert np.array_equal(a, b) and np.array_equal(np.signbit(a), np.signbit(b))
    assert np.isnan(atan2_array(np.array([math.nan, 1.0]), np.array([1.0, math.nan]),
                                _atan2_fast_loop)).all()


def test_atan2_into_is_atan2_fast_inside_its_domain_and_the_c_library_outside():
    rng = np.random.default_rng(6)
    y = log_uniform(rng, 1e-320, F64_MAX, 2000)
    x = log_uniform(rng, 1e-320, F64_MAX, 2000)
    y[::9] = math.inf
    x[::11] = math.nan
    x[::13] = -0.0
    y[::17] *= -1.0
    out = np.empty_like(y)
    mf.atan2_into(y, x, out)
    m = np.abs(y) + np.abs(x)
    inside = (m <= 2.0**1000) & ((m >= 2.0**-900) | (m == 0.0))
    assert 100 < inside.sum() < 1900  # both passes
    fast = atan2_array(y, x, _atan2_fast_loop)
    for o, a, b, f, i in zip(out, y, x, fast, inside):
        assert same(o, f if i else math.atan2(a, b)), (a, b)
    ref = np.arctan2(y.astype(np.longdouble), x.astype(np.longdouble))
    finite = np.isfinite(y) & np.isfinite(x)
    assert max_ulp(out[finite], ref[finite]) <= 1.0


@numba.njit
def _atan2_lite_nonneg_loop(y, x, out):
    for i in range(x.shape[0]):
        out[i] = mf.atan2_lite_nonneg(y[i], x[i])


def test_atan2_lite_nonneg_is_atan2_lite_for_nonnegative_arguments():
    rng = np.random.default_rng(13)
    y = np.concatenate([np.abs(log_uniform(rng, 1e-250, 1e250, 50_000)), [0.0, 0.0, 1.0]])
    x = np.concatenate([np.abs(log_uniform(rng, 1e-250, 1e250, 50_000)), [0.0, 1.0, 0.0]])
    a = atan2_array(y, x, _atan2_lite_nonneg_loop)
    b = atan2_array(y, x, _atan2_lite_loop)
    assert np.array_equal(a, b) and not np.signbit(a).any()


def test_atan2_lite_zeros_and_nan_inside_its_domain():
    # signed zeros exactly as math.atan2, NaN propagated; no inf (outside its domain)
    values = [0.0, -0.0, math.nan, 1e-250, -0.5, 1.0, -3.0, 1e300]
    y, x = (np.array(v) for v in zip(*itertools.product(values, values)))
    out = atan2_array(y, x, _atan2_lite_loop)
    special = (y == 0) | (x == 0) | np.isnan(y) | np.isnan(x)
    assert all(same(o, math.atan2(a, b)) for o, a, b, e in zip(out, y, x, special) if e)
    ref = np.arctan2(y.astype(np.longdouble), x.astype(np.longdouble))
    assert max_ulp(out[~special], ref[~special]) <= 3.0


finite = st.floats(allow_nan=False, allow_infinity=False)


@settings(max_examples=400, deadline=None)
@given(finite, finite)
def test_atan2_property(y, x):
    r = mf.atan2(y, x)
    if y == 0.0 or x == 0.0:
        assert same(r, math.atan2(y, x))
    ref = np.arctan2(np.longdouble(y), np.longdouble(x))
    assert max_ulp(np.array([r]), np.array([ref])) <= 1.0


@settings(max_examples=200, deadline=None)
@given(st.floats(), st.sampled_from(SPECIAL))
def test_atan2_property_special(v, s):
    assert same(mf.atan2(v, s), math.atan2(v, s))
    assert same(mf.atan2(s, v), math.atan2(s, v))


# ---------------------------------------------------------------------- atan2, float32
@pytest.mark.parametrize("lo,hi", [(1e-45, F32_MAX), (1e-3, 1e3)])
def test_atan2f_within_one_float32_ulp(lo, hi):
    rng = np.random.default_rng(int(np.log10(lo) + 300))
    y = log_uniform(rng, lo, hi, 100_000).astype(np.float32)
    x = log_uniform(rng, lo, hi, 100_000).astype(np.float32)
    out = atan2_array(y, x, _atan2f_loop)
    assert out.dtype == np.float32
    ref = np.arctan2(y.astype(np.longdouble), x.astype(np.longdouble))
    assert max_ulp(out, ref, np.float32) <= 1.0


def test_atan2f_special_cases_are_exactly_math_atan2():
    values = [np.float32(v) for v in SPECIAL + [1e-45, -1.0, 2.5, F32_MAX]]
    for y, x in itertools.product(values, values):
        assert same(mf.atan2f(y, x), np.float32(math.atan2(float(y), float(x)))), (y, x)


def test_functions_use_the_project_jit_settings():
    for f in (mf.sincos, mf.atan2, mf.sincosf, mf.atan2f, mf.sincos_into, mf.atan2_into):
        assert f.targetoptions["fastmath"] is False and f.targetoptions["nogil"] is True
    for f in (mf.sincos_fast, mf.atan2_fast, mf.atan2_lite):
        assert f.targetoptions["inline"] == "always"


@numba.njit
def _atan2_lite_select_form(y, x, out):
    # the straightforward form of atan2_lite: interval by selects, (p, q) and atan(c)
    # picked, plain products and sums
    for i in range(x.shape[0]):
        a = abs(y[i])
        b = abs(x[i])
        r1, r2, r3, r4, p, q = mf._atan2_pq(a, b)
        hi = mf._AT1_HI if r1 else 0.0
        hi = mf._AT2_HI if r2 else hi
        hi = mf._AT3_HI if r3 else hi
        hi = mf._AT4_HI if r4 else hi
        den = p * b + q * a
        u = (p * a - q * b) / (den if den > 0.0 else 1.0)
        r = hi + (u + mf._atan_tail(u))
        sg = math.copysign(1.0, x[i])
        out[i] = math.copysign((0.5 - 0.5 * sg) * mf._PI_HI + sg * r, y[i])


def test_atan2_lite_steps_between_interval_angles_are_exact():
    s = 0.0
    for step, want in zip(mf._AT_STEPS, (mf._AT1_HI, mf._AT2_HI, mf._AT3_HI, mf._AT4_HI)):
        s += step
        assert s == want


def test_atan2_lite_has_the_bits_of_its_select_form():
    rng = np.random.default_rng(29)
    n = 40_000
    y = log_uniform(rng, 1e-250, 1e250, n) * rng.choice([-1.0, 1.0], n)
    x = log_uniform(rng, 1e-250, 1e250, n) * rng.choice([-1.0, 1.0], n)
    # the interval breaks exactly and one ulp either side, zeros of both signs, NaN
    b = np.abs(log_uniform(rng, 1e-20, 1e20, 200))
    for c in (0.25, 0.71875, 1.375, 4.0):
        for a in (c * b, np.nextafter(c * b, 0.0), np.nextafter(c * b, np.inf)):
            y = np.concatenate([y, a, -a])
            x = np.concatenate([x, b, -b])
    y = np.concatenate([y, [0.0, -0.0, 0.0, -0.0, 1.0, -1.0, np.nan, 1.0, 3e-300]])
    x = np.concatenate([x, [0.0, 0.0, -0.0, -0.0, 0.0, -0.0, 1.0, np.nan, -2e-300]])
    got = atan2_array(y, x, _atan2_lite_loop)
    want = atan2_array(y, x, _atan2_lite_select_form)
    assert np.array_equal(got.view(np.int64), want.view(np.int64))


# ---------------------------------------------------------------------- exp and log
# Bounds: within EXP_LOG_ULP of exact (0.5234 and 0.5244 were the largest errors measured
# over 6e7 and 1e8 random arguments) and within 1 ulp of the C library (``math.exp`` and
# ``math.log`` are its calls); the elements outside the fast domain are its bits.
EXP_LOG_ULP = 0.53


@numba.njit
def _libm_exp_loop(x, out):
    for i in range(x.shape[0]):
        out[i] = math.exp(x[i])


@numba.njit
def _libm_log_loop(x, out):
    for i in range(x.shape[0]):
        out[i] = math.log(x[i])


def exp_arrays(x):
    got, ref = np.empty_like(x), np.empty_like(x)
    mf.exp_into(x, got)
    _libm_exp_loop(x, ref)
    return got, ref


def log_arrays(x):
    got, ref = np.empty_like(x), np.empty_like(x)
    mf.log_into(x, got)
    _libm_log_loop(x, ref)
    return got, ref


def ulp_apart(a, b):
    """How many float64s lie between a and b (same sign, finite)."""
    return np.abs(a.view(np.int64) - b.view(np.int64))


def test_ln2_split_is_the_claimed_one():
    getcontext().prec = 60
    ln2 = Fraction(Decimal(2).ln())
    hi, lo = Fraction(mf._LN2_HI), Fraction(mf._LN2_LO)
    assert (hi * 2**32).denominator == 1 and hi * 2**32 < 2**32  # 32 significant bits
    assert abs(float(ln2 - hi - lo)) < 1.2e-26
    assert mf._INV_LN2 == float(1 / ln2)
    assert mf._TWO52 == 2.0**52 and mf._EXP_MAX / float(ln2) < 1021.5
    assert [Fraction(c) for c in mf._EXP_P] == [
        Fraction(1.0 / math.factorial(k)) for k in range(3, 15)]


def exp_cases():
    rng = np.random.default_rng(41)
    n = 100_000
    ln2 = math.log(2.0)
    return {
        "wide": rng.uniform(-708.0, 708.0, n),
        "unit": rng.uniform(-1.0, 1.0, n),
        "reduced": rng.uniform(-ln2 / 2, ln2 / 2, n),
        # where k = rint(x / ln 2) changes, |r| is largest
        "breaks": (rng.integers(-1020, 1020, n) + 0.5) * ln2 + rng.uniform(-1e-9, 1e-9, n),
        "tiny": log_uniform(rng, 1e-300, 1e-3, n),
        "edges": np.array([0.0, -0.0, 5e-324, -5e-324, 1e-310, 2.0**-54, -(2.0**-53),
                           708.0, -708.0, 1.0, -1.0, ln2, -ln2, ln2 / 2, 700.0]),
    }


@pytest.mark.parametrize("case", ["wide", "unit", "reduced", "breaks", "tiny", "edges"])
def test_exp_into_within_bound_of_exact_and_one_ulp_of_libm(case):
    x = exp_cases()[case]
    got, ref = exp_arrays(x)
    assert max_ulp(got, np.exp(x.astype(np.longdouble))) <= EXP_LOG_ULP
    assert ulp_apart(got, ref).max() <= 1
    if case == "wide":  # mostly the C library's bits
        assert np.mean(got != ref) < 0.005


def test_exp_into_special_and_boundary_values_are_the_c_library():
    above = np.nextafter(mf._EXP_MAX, math.inf)
    x = np.array([above, -above, 709.782712893384, 709.7827128933841, 710.0, 1e300,
                  F64_MAX, -708.3964185322641, -708.4, -745.1332191019411, -745.14,
                  -1e300, -F64_MAX, math.inf, -math.inf, math.nan])
    got, ref = exp_arrays(x)
    assert all(same(g, r) for g, r in zip(got, ref))
    assert all(same(g, math.exp(v)) for g, v in zip(got, x) if v < 709.78)
    assert 1.79e308 < got[2] < math.inf  # the largest finite results
    assert got[3] == math.inf and got[-3] == math.inf and got[-2] == 0.0
    assert math.isnan(got[-1])
    assert 0.0 < got[9] < 1e-323 and got[10] == 0.0  # the last subnormal, then zero
    fast, _ = exp_arrays(np.array([0.0, -0.0, 5e-324, -5e-324]))
    assert (fast == 1.0).all()


def test_exp_into_mixes_both_passes_and_takes_strided_views():
    rng = np.random.default_rng(42)
    x = rng.uniform(-30.0, 30.0, 1001)
    x[::7] = np.resize([math.nan, 720.0, -math.inf, -800.0, 708.5, math.inf], x[::7].size)
    got, ref = exp_arrays(x)
    inside = np.abs(x) <= mf._EXP_MAX
    assert ulp_apart(got[inside], ref[inside]).max() <= 1
    assert np.array_equal(got[~inside], ref[~inside], equal_nan=True)
    xs = np.ascontiguousarray(np.stack([x, x]).T)[:, 1]  # strided view
    out = np.empty_like(x)
    mf.exp_into(xs, out)
    assert np.array_equal(out, got, equal_nan=True)


def log_cases():
    rng = np.random.default_rng(43)
    n = 100_000
    one = np.arange(-50, 51)
    return {
        "wide": np.exp(rng.uniform(math.log(2.3e-308), math.log(1.7e308), n)),
        "octave": rng.uniform(0.5, 2.0, n),
        # m near √2 and √2/2, where |s| is largest
        "sqrt2": np.concatenate([rng.uniform(1.40, 1.43, n), rng.uniform(0.70, 0.715, n)]),
        "near1": np.concatenate([1.0 + rng.uniform(-1e-6, 1e-6, n), 1.0 + one * 2.0**-52,
                                 1.0 + one * 2.0**-53]),
        "edges": np.array([1.0, 2.0, 0.5, mf._MIN_NORMAL, F64_MAX, mf._SQRT2,
                           np.nextafter(mf._SQRT2, 2.0), np.nextafter(mf._SQRT2, 0.0),
                           np.nextafter(1.0, 2.0), np.nextafter(1.0, 0.0), math.e, 10.0]),
    }


@pytest.mark.parametrize("case", ["wide", "octave", "sqrt2", "near1", "edges"])
def test_log_into_within_bound_of_exact_and_one_ulp_of_libm(case):
    x = log_cases()[case]
    got, ref = log_arrays(x)
    exact = np.log(x.astype(np.longdouble))
    nonzero = x != 1.0
    assert max_ulp(got[nonzero], exact[nonzero]) <= EXP_LOG_ULP
    assert same(got[x == 1.0][0], 0.0) if (x == 1.0).any() else True
    assert ulp_apart(got, ref).max() <= 1
    if case == "wide":
        assert np.mean(got != ref) < 0.005


def test_log_into_near_one_has_the_c_library_bits():
    # the norms of unit quaternions: log x lies next to a midpoint between doubles there
    k = np.arange(1.0, 5001.0)
    rng = np.random.default_rng(45)
    x = np.concatenate([1.0 + k * 2.0**-52, 1.0 - k * 2.0**-53, 2.0 * (1.0 + k * 2.0**-52),
                        1.0 + rng.uniform(-3e-8, 3e-8, 20_000), [1.0]])
    got, ref = log_arrays(x)
    assert np.array_equal(got, ref) and not np.signbit(got[-1])


def test_log_into_special_subnormal_and_negative_values_are_the_c_library():
    below = np.nextafter(mf._MIN_NORMAL, 0.0)
    x = np.array([0.0, -0.0, 5e-324, 1e-310, below, -1.0, -5e-324, -math.inf, math.inf,
                  math.nan])
    got, _ = log_arrays(x)
    with np.errstate(all="ignore"):
        for g, v in zip(got, x):
            want = -math.inf if v == 0.0 else (math.nan if v < 0 else math.log(v))
            assert same(g, want), v
    # the subnormals at the C library's full accuracy
    assert max_ulp(got[2:5], np.log(x[2:5].astype(np.longdouble))) <= 0.51


def test_log_into_mixes_both_passes_and_takes_strided_views():
    rng = np.random.default_rng(44)
    x = np.exp(rng.uniform(-50.0, 50.0, 1001))
    x[::9] = np.resize([0.0, -2.0, 1e-315, math.inf, math.nan, 1.0], x[::9].size)
    got, ref = log_arrays(x)
    inside = (x >= mf._MIN_NORMAL) & (x < math.inf)
    assert ulp_apart(got[inside], ref[inside]).max() <= 1
    assert np.array_equal(got[~inside], ref[~inside], equal_nan=True)
    xs = np.ascontiguousarray(np.stack([x, x]).T)[:, 1]
    out = np.empty_like(x)
    mf.log_into(xs, out)
    assert np.array_equal(out, got, equal_nan=True)


@settings(max_examples=300, deadline=None)
@given(st.floats(-745.2, 710.0))
def test_exp_property(x):
    got, ref = exp_arrays(np.array([x]))
    if abs(x) <= mf._EXP_MAX:
        assert max_ulp(got, np.exp(np.array([x], np.longdouble))) <= EXP_LOG_ULP
        assert ulp_apart(got, ref).max() <= 1
    else:
        assert same(got[0], ref[0])


@settings(max_examples=300, deadline=None)
@given(st.floats(min_value=0.0, exclude_min=True, allow_infinity=False))
def test_log_property(x):
    got, ref = log_arrays(np.array([x]))
    assert ulp_apart(got, ref).max() <= 1
    if x != 1.0:
        assert max_ulp(got, np.log(np.array([x], np.longdouble))) <= EXP_LOG_ULP


def test_exp_log_use_the_project_jit_settings():
    for f in (mf.exp_into, mf.log_into):
        assert f.targetoptions["fastmath"] is False and f.targetoptions["nogil"] is True
    for f in (mf.exp_fast, mf.log_fast):
        assert f.targetoptions["inline"] == "always"

"""Every function with a special case near a singularity, approached from random
directions at distances 1e-3 ... 1e-15, in both dtypes: the answer stays exact to the
dtype's tolerance.

References are built from the construction (axis and angle known in float64), never by
the function under test. Covered: ``from_two_vectors`` nearly parallel and antiparallel
(hypothesis, ``v = ±c·u + ε``), ``to_axis_angle`` at 0 and π, ``log`` at ±1,
``slerp``/``squad`` near equal and antipodal pairs, ``from_matrix`` near 180°, ``to_euler``
near gimbal lock, and normalisation of norms 1e-200 and 1e200.
"""

import math
import warnings

import hypothesis.extra.numpy as hnp
import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

import quatkit as qk
from quatkit._kernels._jit import PARALLEL_THRESHOLD
from tests.helpers import DTYPES, same_rotation, tol

DISTANCES = [10.0**-k for k in range(3, 16)]
LOCK = 1e-7  # to_euler's gimbal-lock band, scipy's
DIRECTIONS = 4


def _axes(rng, n=DIRECTIONS):
    a = rng.normal(size=(n, 3))
    return a / np.linalg.norm(a, axis=1, keepdims=True)


def _quat(axis, theta):
    """(n sin θ/2, cos θ/2) in float64, straight from the definition."""
    return np.concatenate([axis * np.sin(theta / 2)[..., None], np.cos(theta / 2)[..., None]], -1)


def _mul(a, b):
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack([aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz],
                    -1)  # fmt: skip


# --- from_two_vectors ------------------------------------------------------------------

_vec = hnp.arrays(np.float64, 3, elements=st.floats(-10, 10)).filter(
    lambda u: np.linalg.norm(u) > 1e-3
)


@settings(max_examples=300, deadline=None)
@given(u=_vec, c=st.floats(0.01, 100), e=_vec, k=st.integers(2, 20), sign=st.sampled_from([-1, 1]),
       dtype=st.sampled_from(DTYPES))  # fmt: skip
# an axis so short near 180° that its squares were subnormal: q came out 7e-12 off unit
@example(u=np.array([1.0, 3.0, 4.61231938e-144]), c=1.0, e=np.array([1.0, 3.0, 0.0]), k=13,
         sign=-1, dtype=np.float64)  # fmt: skip
# a subnormal component: the cross product there had a few bits left (1.8e-9 off)
@example(u=np.array([0.5, 2.22507386e-313, 1.0]), c=1.0, e=np.array([0.5, 0.0, 1.0]), k=2,
         sign=-1, dtype=np.float64)  # fmt: skip
def test_from_two_vectors_nearly_parallel_and_antiparallel(u, c, e, k, sign, dtype):
    v = sign * c * u + c * np.linalg.norm(u) * e * 10.0**-k  # ε at most 10^(1-k) of c·u
    u, v = u.astype(dtype), v.astype(dtype)
    q = qk.from_two_vectors(u, v)
    assert q.dtype == dtype
    uh = u.astype(np.float64) / np.linalg.norm(u.astype(np.float64))
    vh = v.astype(np.float64) / np.linalg.norm(v.astype(np.float64))
    q64 = q.astype(np.float64)
    # takes u to v ...
    np.testing.assert_allclose(qk.rotate(q64, uh), vh, rtol=0, atol=tol(dtype))
    # ... along the minimal arc: the axis is perpendicular to u (and unit norm)
    assert abs(float(np.dot(q64[:3], uh))) <= tol(dtype)
    assert abs(float(np.linalg.norm(q64)) - 1.0) <= tol(dtype)


@pytest.mark.parametrize("dtype", DTYPES, ids=["f64", "f32"])
def test_from_two_vectors_antiparallel_multiples(dtype):
    """The case that failed: u random, v = -3 u (not exactly antiparallel after rounding)."""
    rng = np.random.default_rng(12)
    u = rng.normal(size=(5000, 3)).astype(dtype)
    v = (-3 * u).astype(dtype)
    q = qk.from_two_vectors(u, v).astype(np.float64)
    uh = u / np.linalg.norm(u.astype(np.float64), axis=1, keepdims=True)
    vh = v / np.linalg.norm(v.astype(np.float64), axis=1, keepdims=True)
    np.testing.assert_allclose(qk.rotate(q, uh), vh, rtol=0, atol=tol(dtype))


@pytest.mark.parametrize("dtype", DTYPES, ids=["f64", "f32"])
@pytest.mark.parametrize("scale", [1e-200, 1e200, 1e-30, 1e30])
def test_from_two_vectors_any_length(dtype, scale):
    if dtype == np.float32 and not 1e-30 <= scale <= 1e30:
        scale = 1e-18 if scale < 1 else 1e18
    rng = np.random.default_rng(3)
    u, v = rng.normal(size=(50, 3)), rng.normal(size=(50, 3))
    ref = qk.from_two_vectors(u.astype(dtype), v.astype(dtype))
    got = qk.from_two_vectors((u * scale).astype(dtype), (v * scale).astype(dtype))
    same_rotation(got, ref, tol(dtype))


# --- to_axis_angle at 0 and pi ---------------------------------------------------------


@pytest.mark.parametrize("dtype", DTYPES, ids=["f64", "f32"])
@pytest.mark.parametrize("d", DISTANCES)
def test_to_axis_angle_near_zero(dtype, d):
    n = _axes(np.random.default_rng(int(-math.log10(d))))
    q = _quat(n, np.full(len(n), d)).astype(dtype)
    axis, ang = qk.to_axis_angle(q)
    np.testing.assert_allclose(ang, d, rtol=tol(dtype), atol=0)
    np.testing.assert_allclose(axis, n, rtol=0, atol=tol(dtype))


@pytest.mark.parametrize("dtype", DTYPES, ids=["f64", "f32"])
@pytest.mark.parametrize("d", DISTANCES)
@pytest.mark.parametrize("side", [-1, 1], ids=["below", "beyond"])
def test_to_axis_angle_near_pi(dtype, d, side):
    n = _axes(np.random.default_rng(100 + int(-math.log10(d))))
    q = _quat(n, np.full(len(n), np.pi + side * d)).astype(dtype)
    axis, ang = qk.to_axis_angle(q)
    # past pi the same rotation is pi - d about -n
    np.testing.assert_allclose(ang, np.pi - d, rtol=0, atol=tol(dtype) * np.pi)
    np.testing.assert_allclose(axis, -side * n, rtol=0, atol=tol(dtype))


# --- log at +1 and -1 ------------------------------------------------------------------


@pytest.mark.parametrize("dtype", DTYPES, ids=["f64", "f32"])
@pytest.mark.parametrize("d", DISTANCES)
def test_log_near_plus_and_minus_one(dtype, d):
    n = _axes(np.random.default_rng(200 + int(-math.log10(d))))
    for w_sign, length in ((1.0, d), (-1.0, np.pi - d)):
        q = np.concatenate([n * np.sin(d), np.full((len(n), 1), w_sign * np.cos(d))], 1)
        got = qk.log(q.astype(dtype)).astype(np.float64)
        np.testing.assert_allclose(got[:, 3], 0.0, atol=tol(dtype))
        np.testing.assert_allclose(got[:, :3], n * length, rtol=0, atol=tol(dtype) * length)


@pytest.mark.parametrize("dtype", DTYPES, ids=["f64", "f32"])
@pytest.mark.parametrize("w", [-1.0, -0.3, 1.0])
@pytest.mark.parametrize("n", [1, 3 * 1024 + 5], ids=["one", "batch"])
def test_log_and_power_of_a_vector_part_whose_squares_underflow(dtype, w, n):
    # |u| from 1e-150 down to the smallest subnormal: its squares lose precision or vanish,
    # and log((1e-160, 0, 0, -1)) was (3.14161, 0, 0, 0) from the rounded square's root
    rng = np.random.default_rng(7)
    lo = -43 if dtype == np.float32 else -322
    hi = -20 if dtype == np.float32 else -150
    u = _axes(rng, n) * 10.0 ** rng.uniform(lo, hi, (n, 1))
    q = np.concatenate([u, np.full((n, 1), w)], 1).astype(dtype)
    u64 = q[:, :3].astype(np.float64)
    keep = np.abs(u64).max(1) > 0  # a component that survived the cast
    # the direction from components scaled exactly by a power of two (a subnormal |u|
    # has fewer significant bits than its components' ratios need)
    e = np.frexp(np.where(keep, np.abs(u64).max(1), 1.0))[1][:, None]
    s = np.ldexp(u64, -e)
    rs = np.linalg.norm(s, axis=1)
    axis = s[keep] / rs[keep, None]
    r = np.ldexp(rs, e[:, 0])
    theta = np.arctan2(r, float(dtype(w)))
    lq = qk.log(q)
    got = lq.astype(np.float64)
    sub = 4 * float(np.finfo(dtype).smallest_subnormal)  # results that are subnormal too
    np.testing.assert_allclose(got[keep, :3], axis * theta[keep, None], rtol=tol(dtype),
                               atol=sub)  # fmt: skip
    np.testing.assert_allclose(got[:, 3], math.log(abs(float(dtype(w)))), atol=tol(dtype))
    p = qk.power(q, 0.5).astype(np.float64)
    half = theta[keep] / 2
    scale = math.sqrt(abs(float(dtype(w))))
    np.testing.assert_allclose(p[keep, :3], scale * axis * np.sin(half)[:, None],
                               rtol=4 * tol(dtype), atol=sub)  # fmt: skip
    np.testing.assert_allclose(p[keep, 3], scale * np.cos(half), atol=tol(dtype))
    if w < 0:  # q and its exp(log(q)) name the same quaternion, as everywhere else
        np.testing.assert_allclose(qk.exp(lq).astype(np.float64), q.astype(np.float64),
                                   atol=4 * tol(dtype))  # fmt: skip
    np.testing.assert_array_equal(qk.log(q[0]), lq[0])  # one quaternion: the same answer


# --- slerp and squad near equal and antipodal pairs ------------------------------------


@pytest.mark.parametrize("dtype", DTYPES, ids=["f64", "f32"])
@pytest.mark.parametrize("d", DISTANCES)
@pytest.mark.parametrize("sign", [1.0, -1.0], ids=["near", "antipodal"])
def test_slerp_and_squad_near_pairs(dtype, d, sign):
    rng = np.random.default_rng(300 + int(-math.log10(d)))
    q0 = qk.random(DIRECTIONS, rng=rng)
    n = _axes(rng)
    q1 = sign * _mul(q0, _quat(n, np.full(DIRECTIONS, d)))
    for t in (0.0, 0.25, 0.5, 0.9, 1.0):
        want = _mul(q0, _quat(n, np.full(DIRECTIONS, t * d)))
        a, b = q0.astype(dtype), q1.astype(dtype)
        same_rotation(qk.slerp(a, b, t), want, tol(dtype))
        # with the end points as controls the squad curve is the slerp arc
        same_rotation(qk.squad(a, b, a, b, t), want, tol(dtype))


# --- from_matrix near 180 degrees ------------------------------------------------------


def _rodrigues(n, theta):
    k = np.zeros((len(n), 3, 3))
    k[:, 0, 1], k[:, 0, 2], k[:, 1, 2] = -n[:, 2], n[:, 1], -n[:, 0]
    k -= np.swapaxes(k, 1, 2)
    s, c = np.sin(theta)[:, None, None], np.cos(theta)[:, None, None]
    return np.eye(3) + s * k + (1 - c) * (k @ k)


@pytest.mark.parametrize("dtype", DTYPES, ids=["f64", "f32"])
@pytest.mark.parametrize("d", DISTANCES)
def test_from_matrix_near_half_turn(dtype, d):
    n = _axes(np.random.default_rng(400 + int(-math.log10(d))))
    theta = np.full(len(n), np.pi - d)
    q = qk.from_matrix(_rodrigues(n, theta).astype(dtype))
    same_rotation(q, _quat(n, theta), tol(dtype))


# --- to_euler near gimbal lock ---------------------------------------------------------

SEQS = ["xyz", "zxz", "XYZ", "ZYZ", "yxz", "YXY"]


@pytest.mark.parametrize("dtype", DTYPES, ids=["f64", "f32"])
@pytest.mark.parametrize("d", DISTANCES)
@pytest.mark.parametrize("seq", SEQS)
def test_to_euler_near_gimbal_lock(dtype, d, seq):
    rng = np.random.default_rng(500 + int(-math.log10(d)))
    ang = rng.uniform(-np.pi, np.pi, size=(DIRECTIONS, 3))
    proper = seq[0].lower() == seq[2].lower()
    lock = 0.0 if proper else np.pi / 2
    side = rng.choice([-1.0, 1.0], size=DIRECTIONS)
    ang[:, 1] = side * (lock + rng.choice([-1.0, 1.0], size=DIRECTIONS) * d) if not proper else (
        np.where(side > 0, d, np.pi - d))  # fmt: skip
    q = qk.from_euler(seq, ang).astype(dtype)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        back, mask = qk.to_euler(q, seq, return_gimbal=True)
    again = qk.from_euler(seq, back.astype(np.float64))
    # at the band's edge (and within a factor 100 of it in float32, whose middle angle is
    # rounded by ~1e-7) an element may fall either side: there the mask is not asserted
    sure = abs(math.log10(d / LOCK)) >= (0.5 if dtype == np.float64 else 2.0)
    if sure:
        assert mask.all() if d <= LOCK else not mask.any()
    free = ~mask
    # outside the lock band the angles give back the rotation exactly
    same_rotation(again[free], q[free], tol(dtype))
    # inside it, scipy's convention: third angle zero, and the rotation off by at most the
    # part of size d that the lock discards
    np.testing.assert_array_equal(back[mask, 2], 0.0)
    same_rotation(again[mask], q[mask], tol(dtype) + 2 * d)


# --- normalisation of any scale --------------------------------------------------------


@pytest.mark.parametrize("dtype", DTYPES, ids=["f64", "f32"])
@pytest.mark.parametrize("scale", [1e-200, 1e200, 1e-300, 1e300, 1e-20, 1e20])
def test_normalize_is_scale_invariant(dtype, scale):
    if dtype == np.float32:
        scale = {1e-200: 1e-30, 1e200: 1e30, 1e-300: 1e-36, 1e300: 1e36}.get(scale, scale)
    q = qk.random(64, rng=9).astype(dtype)
    got = qk.normalize((q.astype(np.float64) * scale).astype(dtype))
    assert got.dtype == dtype
    np.testing.assert_allclose(got, qk.normalize(q), rtol=0, atol=tol(dtype))


def test_normalize_refuses_only_zero_and_nonfinite():
    with pytest.raises(ValueError, match=r"1 zero-norm quaternion\(s\) \(first at index 1\)"):
        qk.normalize([[1e-300, 0, 0, 0], [0, 0, 0, 0]])
    with pytest.raises(ValueError, match=r"NaN or infinite values \(first at index 0\)"):
        qk.normalize([[np.inf, 0, 0, 1], [1e300, 1e300, 0, 0]])
    np.testing.assert_allclose(qk.normalize([1e300, 1e300, 0, 0]), [2**-0.5, 2**-0.5, 0, 0])


@pytest.mark.parametrize("dtype", DTYPES, ids=["f64", "f32"])
@pytest.mark.parametrize("scale", [1e-200, 1e200, 1e-20, 1e20])
def test_rotation_readers_are_scale_invariant(dtype, scale):
    """Rotating by one quaternion, its axis-angle, rotation vector and angles do not
    depend on its norm (powers of two make the scaling exact)."""
    if dtype == np.float32:
        # float32 squares overflow past 2**64 and underflow below 2**-63: both rescued
        scale = 2.0**70 if scale > 1 else 2.0**-70
    else:
        scale = 2.0 ** round(math.log2(scale))
    q = qk.random(16, rng=4).astype(dtype)
    big = (q.astype(np.float64) * scale).astype(dtype)
    v = np.random.default_rng(5).normal(size=(300, 3)).astype(dtype)
    np.testing.assert_array_equal(qk.rotate(big[0], v), qk.rotate(q[0], v))
    np.testing.assert_array_equal(qk.rotate(big, v[:16]), qk.rotate(q, v[:16]))
    n = 2 * PARALLEL_THRESHOLD  # the threaded and the flat kernels
    qq = np.tile(q, (n // 16, 1))
    bb = np.tile(big, (n // 16, 1))
    vv = np.resize(v, (n, 3))
    np.testing.assert_array_equal(qk.rotate(bb, vv), qk.rotate(qq, vv))
    np.testing.assert_array_equal(qk.rotate(bb[::2], vv[::2]), qk.rotate(qq[::2], vv[::2]))
    for a, b in zip(qk.to_axis_angle(big), qk.to_axis_angle(q), strict=True):
        np.testing.assert_allclose(a, b, rtol=0, atol=tol(dtype))
    np.testing.assert_allclose(qk.to_rotvec(big), qk.to_rotvec(q), rtol=0, atol=tol(dtype))
    np.testing.assert_allclose(qk.angle(big), qk.angle(q), rtol=0, atol=tol(dtype))
    np.testing.assert_allclose(qk.angle_between(big, big[::-1]), qk.angle_between(q, q[::-1]),
                               rtol=0, atol=tol(dtype))  # fmt: skip


@pytest.mark.parametrize("dtype, scales", [
    (np.float64, (1e-200, 1e-160, 1e150, 1e200)),
    (np.float32, (1e-35, 1e-25, 1e-21, 1e19, 1e25, 1e30)),
])  # fmt: skip
@pytest.mark.parametrize("n", [10, 5000])  # the 2-D kernel and the flat, threaded one
def test_batch_rotation_by_tiny_and_huge_norms(dtype, scales, n):
    q = qk.random(n, rng=7, dtype=dtype)
    v = np.random.default_rng(8).standard_normal((n, 3)).astype(dtype)
    atol = 1e-14 if dtype == np.float64 else 4e-6
    for s in scales:
        qs = (q.astype(np.float64) * s).astype(dtype)
        for inverse in (False, True):
            want = qk.rotate(q, v, inverse=inverse)
            np.testing.assert_allclose(qk.rotate(qs, v, inverse=inverse), want, atol=atol)
            inplace = v.copy()
            qk.rotate(qs, inplace, out=inplace, inverse=inverse)
            np.testing.assert_allclose(inplace, want, atol=atol)
            strided = np.repeat(qs, 2, axis=0)[::2]
            np.testing.assert_allclose(qk.rotate(strided, v, inverse=inverse), want, atol=atol)


@pytest.mark.parametrize("name", ["inverse", "to_matrix"])
@pytest.mark.parametrize(
    ("scale", "words"), [(1e20, "norm overflows"), (1e-25, "squared norm underflows")]
)
def test_float32_squares_out_of_range_are_named_with_their_row(name, scale, words):
    # the float32 kernels square in float32: the report must find the same rows
    q = np.tile(np.array([0.1, 0.2, 0.3, 0.9], np.float32), (100, 1))
    q[37] *= np.float32(scale)
    pattern = rf"`q` contains 1 quaternion\(s\) whose {words} \(first at index 37\)"
    with pytest.raises(ValueError, match=pattern):
        getattr(qk, name)(q)


@pytest.mark.parametrize("layout", ["flat", "strided", "one"])
def test_float32_rotation_of_vectors_near_the_float32_limit(layout):
    # float32 rows rotate in float32 for speed; components beyond 2**124 would overflow
    # there although the rotated vector is finite, so those rows take the float64 path
    rng = np.random.default_rng(11)
    n = 300
    q = qk.random(n, rng=rng).astype(np.float32)
    v = (rng.normal(size=(n, 3)) * 1e38).astype(np.float32)
    v[::3] = rng.normal(size=(len(v[::3]), 3)).astype(np.float32)  # ordinary rows beside
    if layout == "one":
        q = q[0]
    elif layout == "strided":
        q = np.repeat(q, 2, axis=0)[::2]
    got = qk.rotate(q, v)
    ref = qk.rotate(np.asarray(q, np.float64), v.astype(np.float64))
    fits = np.abs(ref).max(axis=1) < np.finfo(np.float32).max
    assert fits.sum() > n // 2
    assert np.isfinite(got[fits]).all()
    np.testing.assert_allclose(got[fits], ref[fits], rtol=1e-6, atol=1e-6 * np.abs(ref[fits]).max())


def test_float32_normalize_accuracy_and_exact_along_one_axis():
    # the squared norm carries three float32 roundings (1.5 ulp of relative error after
    # the square root), the root and the division one half-ulp each: 2.5 ulp at most
    rng = np.random.default_rng(12)
    q = rng.normal(size=(4096, 4)).astype(np.float32) * np.float32(10.0) ** rng.uniform(
        -3, 3, (4096, 1)
    ).astype(np.float32)
    ref = (q.astype(np.float64) / np.linalg.norm(q.astype(np.float64), axis=1, keepdims=True))
    for got in (qk.normalize(q), qk.normalize(np.asfortranarray(q))):  # flat and 2-D
        ulp = np.spacing(np.abs(ref).astype(np.float32)).astype(np.float64)
        assert (np.abs(got - ref) <= 2.5 * ulp + 1e-45).all()
    axis = np.zeros((4096, 4), np.float32)
    axis[:, 3] = rng.uniform(1e-3, 1e3, 4096).astype(np.float32)
    np.testing.assert_array_equal(qk.normalize(axis)[:, 3], 1.0)


@pytest.mark.parametrize("dtype", DTYPES, ids=["f64", "f32"])
def test_normalize_in_place_of_tiny_and_huge_norms(dtype):
    scale = 1e-200 if dtype == np.float64 else 1e-20
    a = np.tile(np.array([1.0, 2.0, 0.0, 2.0]), (300, 1))
    a[::2] *= scale
    a[1::4] /= scale
    a = a.astype(dtype)
    expect = np.tile(np.array([1.0, 2.0, 0.0, 2.0]) / 3.0, (300, 1))
    out = qk.normalize(a, out=a)
    assert out is a
    np.testing.assert_allclose(a, expect, rtol=tol(dtype), atol=tol(dtype))

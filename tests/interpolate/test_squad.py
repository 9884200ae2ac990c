"""squad, squad_controls and unflip: the article's recipes one element at a time, signs,
end points, non-uniform key times, C¹ continuity, errors."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import quatkit as qk
from tests import naive
from tests.helpers import rand_quat, same_rotation, tol


def smooth_keys(k, seed=0, step=0.5):
    """k keys along a smooth random path (each a random turn of about ``step`` rad)."""
    rng = np.random.default_rng(seed)
    rv = np.cumsum(rng.standard_normal((k, 3)) * step / np.sqrt(3), axis=0)
    return qk.multiply(rand_quat((), seed=seed), qk.from_rotvec(rv))


def test_squad_matches_the_recipe(dtype):
    q = [rand_quat(30, dtype, seed=s) for s in range(4)]
    t = np.linspace(-0.2, 1.2, 30).astype(dtype)
    r = qk.squad(*q, t)
    assert r.dtype == dtype
    ref = [naive.squad(*(x[i] for x in q), t[i]) for i in range(30)]
    same_rotation(r, ref, tol(dtype, 10))


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("case", ["unit", "scaled", "extrapolated"])
def test_squad_full_batches_equal_the_strided_kernel(dtype, case):
    """Full C-contiguous batches take the flat kernel (three vectorised slerp passes
    over each chunk, the scalar path for what they flag); one broadcast input takes the
    strided kernel. Both give the same bits."""
    rng = np.random.default_rng(7)
    n = 5000  # more than one chunk, and threaded
    q = [rand_quat(n, seed=s).astype(dtype) for s in range(4)]
    t = rng.uniform(0, 1, n).astype(dtype)
    if case == "scaled":  # far from unit: every element goes to the scalar path
        q = [x * dtype(rng.uniform(0.1, 10)) for x in q]
    elif case == "extrapolated":  # t outside [0, 1] for some elements
        t = (t * 3 - 1).astype(dtype)
    full = qk.squad(np.repeat(q[0][:1], n, 0), *q[1:], t)
    strided = qk.squad(q[0][:1], *q[1:], t)  # q0 broadcast: zero strides
    assert full.dtype == dtype
    assert np.array_equal(full, strided)
    assert np.all(np.isfinite(full))
    if case == "extrapolated":  # (the bits are the point; accuracy is for t in [0, 1])
        return
    u = [qk.normalize(x.astype(np.float64)) for x in q]  # squad normalises its inputs
    ref = [naive.squad(u[0][0], *(x[i] for x in u[1:]), float(t[i])) for i in range(30)]
    same_rotation(full[:30], ref, tol(dtype))


def test_squad_full_batch_names_a_bad_element():
    q = [rand_quat(5000, seed=s) for s in range(4)]
    q[2][3333] = 0.0
    with pytest.raises(ValueError, match=r"`s0` .*index 3333"):
        qk.squad(*q, np.full(5000, 0.5))
    q[2][3333] = 1.0
    with pytest.raises(ValueError, match=r"`t` .*index 4000"):
        qk.squad(*q, np.where(np.arange(5000) == 4000, np.nan, 0.5))


def test_squad_broadcasts():
    k = smooth_keys(4, seed=1)
    s = qk.squad_controls(k)
    t = np.linspace(0, 1, 7)
    r = qk.squad(k[1], k[2], s[1], s[2], t)  # one segment, many t
    assert r.shape == (7, 4)
    ref = [naive.squad(k[1], k[2], s[1], s[2], x) for x in t]
    same_rotation(r, ref, 1e-12)
    r = qk.squad(k[:-1, None], k[1:, None], s[:-1, None], s[1:, None], t)  # every segment
    assert r.shape == (3, 7, 4)
    same_rotation(r[1], ref, 1e-15)


def test_squad_passes_through_the_keys():
    k = smooth_keys(6, seed=2)
    s = qk.squad_controls(k)
    assert np.array_equal(qk.squad(k[:-1], k[1:], s[:-1], s[1:], 0.0), k[:-1])
    same_rotation(qk.squad(k[:-1], k[1:], s[:-1], s[1:], 1.0), k[1:], 1e-15)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0, 1), st.lists(st.booleans(), min_size=4, max_size=4))
def test_squad_is_blind_to_signs(seed, t, flips):
    q = rand_quat(4, seed=seed)
    r = qk.squad(*q, t)
    signs = np.where(flips, -1.0, 1.0)[:, None]
    same_rotation(qk.squad(*(q * signs), t), r, 1e-14)


def test_controls_uniform_match_the_recipe():
    k = smooth_keys(7, seed=3)
    s = qk.squad_controls(k)
    ref = naive.keyframe_controls(list(range(7)), k.tolist())
    np.testing.assert_allclose(s, ref, atol=1e-15)


def test_controls_non_uniform_match_the_recipe(dtype):
    k = smooth_keys(7, seed=4).astype(dtype)
    t = np.cumsum(np.random.default_rng(5).uniform(0.1, 2.0, 7))
    s = qk.squad_controls(k, t)
    assert s.dtype == dtype
    ref = naive.keyframe_controls(t.tolist(), k.astype(np.float64).tolist())
    np.testing.assert_allclose(s, ref, atol=tol(dtype, 4))


def test_controls_with_even_times_equal_the_uniform_formula():
    k = smooth_keys(6, seed=6)
    np.testing.assert_allclose(
        qk.squad_controls(k, 0.5 * np.arange(6)), qk.squad_controls(k), atol=1e-15
    )


def test_controls_end_points_are_the_keys():
    k = smooth_keys(5, seed=7)
    s = qk.squad_controls(k, np.cumsum([1.0, 0.3, 2.0, 0.5, 1.0]))
    assert np.array_equal(s[0], k[0]) and np.array_equal(s[-1], k[-1])


def test_controls_on_a_great_circle_are_the_keys():
    k = qk.from_axis_angle([1, 2, 3], 0.4 * np.arange(5))  # evenly spaced on one circle
    np.testing.assert_allclose(qk.squad_controls(k), k, atol=1e-15)


def test_controls_follow_the_sign_of_their_key_only():
    k = smooth_keys(6, seed=8)
    s = qk.squad_controls(k)
    f = k.copy()
    f[[1, 4]] *= -1
    sf = qk.squad_controls(f)
    sign = np.ones((6, 1))
    sign[[1, 4]] = -1
    np.testing.assert_allclose(sf, sign * s, atol=1e-15)


def test_controls_two_and_one_keys():
    k = rand_quat(2, seed=9)
    assert np.array_equal(qk.squad_controls(k), k)
    assert np.array_equal(qk.squad_controls(k[:1]), k[:1])
    # with s = keys, squad on two keys is their slerp
    s = qk.squad_controls(k)
    t = np.linspace(0, 1, 9)
    same_rotation(qk.squad(k[0], k[1], s[0], s[1], t), qk.slerp(k[0], k[1], t), 1e-15)


def test_controls_along_another_axis_and_per_curve_times():
    k = np.stack([smooth_keys(6, seed=s) for s in range(3)], axis=1)  # (6, 3, 4)
    t = np.cumsum(np.random.default_rng(10).uniform(0.2, 1.5, (6, 3)), axis=0)
    s = qk.squad_controls(k, t, axis=0)
    assert s.shape == k.shape and s.flags.c_contiguous
    for c in range(3):
        ref = naive.keyframe_controls(t[:, c].tolist(), k[:, c].tolist())
        np.testing.assert_allclose(s[:, c], ref, atol=1e-15)
    s2 = qk.squad_controls(np.swapaxes(k, 0, 1), t.T, axis=-1)
    np.testing.assert_allclose(np.swapaxes(s2, 0, 1), s, atol=0)
    # shared times of shape (K,)
    s3 = qk.squad_controls(k, t[:, 0], axis=0)
    np.testing.assert_allclose(s3[:, 0], s[:, 0], atol=0)


def c1_jumps(keys, times):
    """|ω(t_k + ε) − ω(t_k − ε)| extrapolated to ε = 0 at every interior key: zero when
    the curve is C¹, the velocity jump otherwise."""
    eps = 1e-6
    at = np.concatenate(
        [times[1:-1] - eps, times[1:-1] + eps, times[1:-1] - 2 * eps, times[1:-1] + 2 * eps]
    )
    _, w = qk.sample_tracks(keys[None], times, at, method="squad", velocity="world")
    w = w[0].reshape(4, -1, 3)
    jump1, jump2 = w[1] - w[0], w[3] - w[2]
    return np.abs(2 * jump1 - jump2).max(axis=-1)  # the O(ε) part cancels


@pytest.mark.parametrize("uniform", [True, False])
def test_squad_is_c1_across_keys(uniform):
    k = smooth_keys(8, seed=11, step=0.8)
    t = np.arange(8.0) if uniform else np.cumsum(np.random.default_rng(12).uniform(0.2, 3, 8))
    assert c1_jumps(k, t).max() < 1e-7
    # the velocity does change across keys for slerp: the check can fail
    _, w = qk.sample_tracks(k[None], t, np.r_[t[3] - 1e-9, t[3] + 1e-9], velocity="world")
    assert np.abs(w[0, 1] - w[0, 0]).max() > 1e-3


def test_squad_c1_by_finite_differences_of_the_curve():
    # independent of the velocity code: one-sided second-order differences of the curve
    # on both sides of each interior key, non-uniform times
    k = smooth_keys(6, seed=13, step=0.7)
    t = np.cumsum([0.0, 1.0, 0.4, 2.2, 0.9, 1.3])
    h = 1e-4
    for tk in t[1:-1]:
        at = tk + h * np.array([-2, -1, 0, 1, 2])
        q = qk.sample_tracks(k[None], t, at, method="squad")[0]
        rv = qk.to_rotvec(qk.multiply(q, qk.conjugate(q[2])))  # world-frame log around q(t_k)
        left = (3 * rv[2] - 4 * rv[1] + rv[0]) / (2 * h)
        right = (-3 * rv[2] + 4 * rv[3] - rv[4]) / (2 * h)
        assert np.abs(left - right).max() < 1e-6


def test_unflip():
    q = smooth_keys(20, seed=14, step=0.3)
    flips = np.random.default_rng(15).random(20) < 0.5
    f = np.where(flips[:, None], -q, q)
    u = qk.unflip(f)
    assert (np.einsum("ij,ij->i", u[1:], u[:-1]) >= 0).all()
    np.testing.assert_array_equal(u, q if not flips[0] else -q)
    u2 = qk.unflip(np.stack([f, -f], axis=1), axis=0)
    np.testing.assert_array_equal(u2[:, 0], u)
    np.testing.assert_array_equal(u2[:, 1], -u)
    np.testing.assert_array_equal(qk.unflip(f.astype(np.float32)), u.astype(np.float32))


def test_errors():
    k = smooth_keys(5)
    with pytest.raises(
        ValueError,
        match=r"Expected `keys` to hold a sequence along `axis` "
        r"\(shape \(K, \.\.\., 4\)\), got \(4,\)\.",
    ):
        qk.squad_controls(k[0])
    with pytest.raises(
        ValueError,
        match=r"Expected `axis` to name one of the 1 batch axes of "
        r"`keys` \(5, 4\), got 1\.",
    ):
        qk.squad_controls(k, axis=1)
    with pytest.raises(TypeError, match=r"Expected `axis` to be an int, got float\."):
        qk.unflip(k, axis=0.0)
    with pytest.raises(
        ValueError,
        match=r"Expected `times` to be strictly increasing, got "
        r"times\[2\] = 1\.0 after times\[1\] = 1\.0\.",
    ):
        qk.squad_controls(k, [0.0, 1.0, 1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match=r"Expected `times` to be finite, got times\[3\] = nan\."):
        qk.squad_controls(k, [0.0, 1.0, 2.0, np.nan, 3.0])
    with pytest.raises(
        ValueError,
        match=r"Expected `times` to have shape \(5,\) or to "
        r"broadcast against the batch shape \(5,\) of the keys, got \(4,\)\.",
    ):
        qk.squad_controls(k, np.arange(4.0))
    with pytest.raises(
        ValueError,
        match=r"Expected `times` \(curve 1\) to be strictly increasing, "
        r"got times\[1\] = 0\.0 after times\[0\] = 0\.0\.",
    ):
        qk.squad_controls(np.stack([k, k], 1), np.stack([np.arange(5.0), np.zeros(5)], 1))
    bad = k.copy()
    bad[3] = 0
    with pytest.raises(
        ValueError,
        match=r"`keys` contains 1 zero-norm quaternion\(s\) \(first "
        r"at index 3\); squad needs a non-zero quaternion\.",
    ):
        qk.squad_controls(bad)
    with pytest.raises(ValueError, match=r"`s1` contains 1 zero-norm quaternion\(s\)"):
        qk.squad(k[0], k[1], k[0], np.zeros(4), 0.5)
    with pytest.raises(ValueError, match=r"`t` contains 1 element\(s\) with NaN"):
        qk.squad(k[0], k[1], k[0], k[1], np.nan)
    bad[3] = np.nan
    with pytest.raises(
        ValueError,
        match=r"`q` contains 1 element\(s\) with NaN or infinite "
        r"values \(first at index 3\)\.",
    ):
        qk.unflip(bad)


@pytest.mark.parametrize("t", [0.3, 0, 1, np.float32(0.6), np.array(0.2)])
@pytest.mark.parametrize("shape", [(), (1,), (6,), (3000,)])
def test_squad_of_one_shape_gives_the_general_paths_bits(t, shape, dtype):
    # four inputs of one shape, (4,) or (n, 4), with t one number or an (n,) array, take
    # the cheap path; the same values through strided views take the general one
    n = int(np.prod(shape))
    q = [rand_quat(n, dtype, seed=20 + s).reshape(shape + (4,)) for s in range(4)]
    strided = [np.stack([x, x], axis=-1)[..., 0] for x in q]
    got = qk.squad(*q, t)
    assert got.shape == shape + (4,) and got.dtype == dtype
    np.testing.assert_array_equal(got, qk.squad(*strided, t))
    if shape:
        ta = np.random.default_rng(1).uniform(0, 1, shape).astype(dtype)
        np.testing.assert_array_equal(qk.squad(*q, ta), qk.squad(*strided, ta))


def test_squad_of_one_quaternion_each_names_a_bad_one_as_the_general_path():
    q = [rand_quat(1, seed=s)[0] for s in range(4)]
    q[1] = np.zeros(4)
    for args in ((*q, 0.5), (*[rand_quat(1, seed=s)[0] for s in range(4)], np.nan)):
        with pytest.raises(ValueError) as fast:
            qk.squad(*args)
        with pytest.raises(ValueError) as general:
            qk.squad(*(list(x) if isinstance(x, np.ndarray) else x for x in args))
        assert str(fast.value) == str(general.value)

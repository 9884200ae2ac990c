"""Element-wise slerp and nlerp: parity with scipy, the article's recipe one element at a
time, broadcasting, the hard cases, properties, errors, and qslerp from user njit code."""

import numba
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation as R
from scipy.spatial.transform import Slerp

import quatkit as qk
from quatkit._kernels._jit import PARALLEL_THRESHOLD, REDO
from quatkit._kernels.interpolate import elementwise as _ki
from tests import naive
from tests.helpers import rand_quat, same_rotation, tol


def scipy_slerp(q0, q1, t):
    """scipy's route: R0 · exp(t · log(R0⁻¹ R1)) (its Slerp does exactly this per pair)."""
    r0 = R.from_quat(np.asarray(q0, np.float64))
    r1 = R.from_quat(np.asarray(q1, np.float64))
    step = (r0.inv() * r1).as_rotvec()
    return (r0 * R.from_rotvec(step * np.asarray(t, np.float64)[..., None])).as_quat()


def near(q, eps, seed=0):
    """q turned by a random rotation of angle ``eps``."""
    axis = np.random.default_rng(seed).standard_normal(3)
    return qk.multiply(q, qk.from_rotvec(axis / np.linalg.norm(axis) * eps))


@pytest.mark.parametrize("n", [7, 3000, PARALLEL_THRESHOLD + 5])
def test_slerp_matches_scipy(dtype, n):
    q0 = rand_quat(n, dtype, seed=1)
    q1 = rand_quat(n, dtype, seed=2)
    t = np.random.default_rng(3).random(n).astype(dtype)
    r = qk.slerp(q0, q1, t)
    assert r.dtype == dtype and r.shape == (n, 4)
    same_rotation(r, scipy_slerp(q0, q1, t), tol(dtype, 4))


def test_slerp_matches_scipy_slerp_class():
    q = rand_quat(2, seed=4)
    t = np.linspace(0, 1, 101)
    ref = Slerp([0.0, 1.0], R.from_quat(q))(t).as_quat()
    same_rotation(qk.slerp(q[0], q[1], t), ref, 1e-12)


def test_slerp_matches_the_article_recipe_including_extrapolation():
    q0 = rand_quat(40, seed=5)
    q1 = rand_quat(40, seed=6)
    t = np.linspace(-1.5, 2.5, 40)
    r = qk.slerp(q0, q1, t)
    ref = [naive.kf_slerp(a, b, x) for a, b, x in zip(q0, q1, t, strict=True)]
    same_rotation(r, ref, 1e-12)


def test_nlerp_matches_the_recipe():
    q0 = rand_quat(40, seed=7)
    q1 = rand_quat(40, seed=8)
    t = np.linspace(-0.5, 1.5, 40)
    r = qk.nlerp(q0, q1, t)
    ref = [naive.nlerp(a, b, x) for a, b, x in zip(q0, q1, t, strict=True)]
    np.testing.assert_allclose(r, ref, atol=1e-15)


@pytest.mark.parametrize("fn", [qk.slerp, qk.nlerp])
def test_end_points_are_exact(fn, dtype):
    q0 = rand_quat(100, dtype, seed=9)
    q1 = rand_quat(100, dtype, seed=10)
    assert np.array_equal(fn(q0, q1, 0.0), q0)
    r1 = fn(q0, q1, 1.0)
    sign = np.where(np.einsum("ij,ij->i", q0, q1) < 0, -1, 1).astype(dtype)[:, None]
    assert np.array_equal(r1, sign * q1)


@pytest.mark.parametrize("eps", [0.0, 1e-15, 1e-12, 1e-9, 1e-7, 1e-5, 1e-3, 0.03])
def test_near_identical_inputs_keep_full_accuracy(eps):
    # the exact answer is q0 turned by t·eps about the same axis
    q0 = rand_quat(1, seed=11)[0]
    q1 = near(q0, eps)
    t = np.linspace(0, 1, 11)
    r = qk.slerp(q0, q1, t)
    assert np.isfinite(r).all()
    exact = np.array([near(q0, x * eps) for x in t])
    # a few ulp, where the "dot > 0.9995: lerp" shortcut would be off by up to 1e-7
    np.testing.assert_allclose(r, exact, atol=4 * np.finfo(float).eps, rtol=0)


@pytest.mark.parametrize("eps", [0.0, 1e-12, 1e-6, 1e-2])
def test_near_antipodal_pairs_take_the_short_way(eps):
    q0 = rand_quat(1, seed=12)[0]
    q1 = -near(q0, eps)  # nearly the same rotation, opposite sign
    r = qk.slerp(q0, q1, np.linspace(0, 1, 5))
    assert np.isfinite(r).all()
    assert qk.angle_between(r, q0).max() <= eps + 1e-15
    np.testing.assert_allclose(r[2], near(q0, eps / 2), atol=2e-16)


def test_keys_180_degrees_apart():
    q0 = np.array([0.0, 0, 0, 1])
    q1 = qk.from_axis_angle([0, 1, 0], np.pi)  # dot(q0, q1) = 0
    t = np.linspace(0, 1, 9)
    r = qk.slerp(q0, q1, t)
    np.testing.assert_allclose(qk.angle_between(r, q0), t * np.pi, atol=1e-15)
    np.testing.assert_allclose(qk.norm(r), 1, atol=4e-16)


def test_identical_keys_give_the_key():
    q = rand_quat(5, seed=13)
    for t in (0.0, 0.3, 1.0, 2.0):
        np.testing.assert_allclose(qk.slerp(q, q, t), q, atol=2 * np.finfo(float).eps, rtol=0)


def test_result_is_unit_to_rounding(dtype):
    q0 = rand_quat(5000, dtype, seed=14)
    q1 = rand_quat(5000, dtype, seed=15)
    t = np.random.default_rng(16).uniform(-2, 3, 5000).astype(dtype)
    for fn in (qk.slerp, qk.nlerp):
        n = qk.norm(fn(q0, q1, t)).astype(np.float64)
        assert np.abs(n - 1).max() <= 4 * np.finfo(dtype).eps


def test_non_unit_inputs_name_the_same_rotations(dtype):
    q0 = rand_quat(3000, dtype, seed=17)
    q1 = rand_quat(3000, dtype, seed=18)
    t = np.random.default_rng(19).random(3000).astype(dtype)
    scale = np.random.default_rng(20).uniform(0.1, 10, (3000, 1)).astype(dtype)
    for fn in (qk.slerp, qk.nlerp):
        np.testing.assert_allclose(
            fn(q0 * scale, q1 / scale, t), fn(q0, q1, t), atol=tol(dtype, 4), rtol=0
        )


@pytest.mark.parametrize("n", [2 * _ki.CHUNK + 3, 9 * _ki.CHUNK + 1])
@pytest.mark.parametrize("fn, ref", [(qk.slerp, naive.kf_slerp), (qk.nlerp, naive.nlerp)])
def test_mixed_fast_and_slow_elements_in_one_chunk(fn, ref, n):
    # elements the vectorised path does not cover (far from unit, t outside [0, 1]) are
    # redone exactly by a second kernel, serial or threaded, the others are left alone
    q0 = rand_quat(n, seed=21)
    q1 = rand_quat(n, seed=22)
    t = np.random.default_rng(23).random(n)
    plain = fn(q0, q1, t)  # every element on the fast path
    t[::97] = 1.7
    t[5::89] = -0.4
    q0[::101] *= 3.0
    q1[7::103] *= 1e-3
    untouched = np.ones(n, bool)
    untouched[::97] = untouched[5::89] = untouched[::101] = untouched[7::103] = False
    r = fn(q0, q1, t)
    want = [ref(a / np.linalg.norm(a), b / np.linalg.norm(b), x)
            for a, b, x in zip(q0, q1, t, strict=True)]  # fmt: skip
    same_rotation(r, want, 1e-12)
    # the elements the fast path covers keep its bits
    np.testing.assert_array_equal(r[untouched], plain[untouched])


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize(
    "n", [1, _ki.SLERP_BLOCK - 1, _ki.SLERP_BLOCK, _ki.SLERP_BLOCK + 1, 3 * _ki.SLERP_BLOCK + 77]
)
def test_the_block_passes_give_the_bits_and_flags_of_one_element_at_a_time(n, dtype):
    # _slerp_flat splits the fast path into three passes over blocks; each element must
    # come out as the one-element path (the scalar slerp of the 2-D kernel) gives it,
    # bit for bit, with the same flags, across block ends and for every kind of element
    rng = np.random.default_rng(n)
    a = qk.random(n, rng=rng).astype(dtype)
    b = qk.random(n, rng=rng).astype(dtype)
    t = rng.uniform(0.0, 1.0, n).astype(dtype)
    a[::3] *= dtype(1.00002)  # near unit: the series scales
    b[1::4] *= dtype(0.99997)
    b[2::5] = a[2::5]  # θ = 0
    b[3::7] = -a[3::7]  # the same rotation, the other sign
    t[::11] = 0.0
    t[1::13] = 1.0
    t[2::17] = 1.5  # outside [0, 1]: flagged for the exact path
    a[4::19] *= dtype(2.0)  # far from unit: flagged too
    a[5::23] = 0.0  # not a rotation
    of = np.empty((n, 4), dtype)
    flags = np.empty(n, np.int8)
    got = _ki._slerp_flat(a.reshape(-1), b.reshape(-1), t, of.reshape(-1), flags)
    bad = 0
    for i in range(n):
        r, ok = _ki.slerp_call(tuple(a[i]), tuple(b[i]), t[i])
        fast = flags[i] & 2 == 0
        bad += 0 if ok else 1
        assert (flags[i] & 1 == 0) == ok, i
        if fast:
            assert np.asarray(r, dtype).tobytes() == of[i].tobytes(), i
    # the fast path is taken exactly where both inputs are within 1e-4 of unit norm and
    # t is in [0, 1] (none of these inputs is near those limits)
    da = np.abs(np.einsum("ij,ij->i", a, a) - 1.0)
    db = np.abs(np.einsum("ij,ij->i", b, b) - 1.0)
    want_fast = (da <= 1e-4) & (db <= 1e-4) & (t >= 0.0) & (t <= 1.0)
    np.testing.assert_array_equal(flags & 2 == 0, want_fast)
    assert 0 < want_fast.sum() < n or n == 1
    assert got % REDO == bad
    assert (got >= REDO) == bool((flags & 2).any())
    assert (flags[2::17] & 2).all() and (flags[4::19] & 2).all() and (flags[5::23] & 1).all()


def test_constant_angular_speed():
    q0 = rand_quat(1, seed=24)[0]
    q1 = rand_quat(1, seed=25)[0]
    r = qk.slerp(q0, q1, np.linspace(0, 1, 65))
    steps = qk.angle_between(r[:-1], r[1:])
    np.testing.assert_allclose(steps, qk.angle_between(q0, q1) / 64, atol=1e-14)


def test_float32_within_1e6_of_float64():
    q0 = rand_quat(4000, seed=26)
    q1 = rand_quat(4000, seed=27)
    t = np.random.default_rng(28).random(4000)
    r64 = qk.slerp(q0, q1, t)
    r32 = qk.slerp(q0.astype(np.float32), q1.astype(np.float32), t)  # float64 t is fine
    assert r32.dtype == np.float32
    same_rotation(r32, r64, 1e-6)


@pytest.mark.parametrize(
    "s0, s1, st",
    [
        ((), (), (1000,)),
        ((7,), (7,), ()),
        ((7,), (), (7,)),
        ((3, 1, 2), (1, 5, 1), (5, 2)),
        ((1,), (4,), (1,)),
    ],
)
def test_broadcasting(s0, s1, st):
    q0 = rand_quat(s0, seed=29)
    q1 = rand_quat(s1, seed=30)
    t = np.random.default_rng(31).random(st)
    r = qk.slerp(q0, q1, t)
    shape = np.broadcast_shapes(s0, s1, st)
    assert r.shape == shape + (4,)
    b0 = np.broadcast_to(q0, shape + (4,)).reshape(-1, 4)
    b1 = np.broadcast_to(q1, shape + (4,)).reshape(-1, 4)
    bt = np.broadcast_to(t, shape).reshape(-1)
    ref = [naive.kf_slerp(a, b, x) for a, b, x in zip(b0, b1, bt, strict=True)]
    same_rotation(r.reshape(-1, 4), ref, 1e-12)


def test_out_and_in_place(bshape):
    q0 = rand_quat(bshape, seed=32)
    q1 = rand_quat(bshape, seed=33)
    expected = qk.slerp(q0, q1, 0.25)
    buf = np.empty_like(q0)
    assert qk.slerp(q0, q1, 0.25, out=buf) is buf
    np.testing.assert_array_equal(buf, expected)
    assert qk.slerp(q0, q1, 0.25, out=q0) is q0
    np.testing.assert_array_equal(q0, expected)


def test_out_that_is_not_contiguous():
    q0 = rand_quat(10, seed=34)
    q1 = rand_quat(10, seed=35)
    big = np.zeros((10, 8))
    qk.nlerp(q0, q1, 0.5, out=big[:, ::2])
    np.testing.assert_array_equal(big[:, ::2], qk.nlerp(q0, q1, 0.5))
    assert not big[:, 1::2].any()


def test_empty_batch():
    r = qk.slerp(np.empty((0, 4)), np.empty((0, 4)), 0.5)
    assert r.shape == (0, 4)


@settings(max_examples=60, deadline=None)
@given(
    st.integers(0, 2**32 - 1),
    st.floats(0.0, 1.0),
)
def test_properties(seed, t):
    q0, q1 = rand_quat(2, seed=seed)
    r = qk.slerp(q0, q1, t)
    # the geodesic: distance from q0 is t times the whole way, and back from q1 the rest
    whole = qk.angle_between(q0, q1)
    assert abs(qk.angle_between(q0, r) - t * whole) <= 1e-12
    assert abs(qk.angle_between(r, q1) - (1 - t) * whole) <= 1e-12
    # symmetric, and blind to the sign of either input
    same_rotation(qk.slerp(q1, q0, 1 - t), r, 1e-12)
    same_rotation(qk.slerp(-q0, q1, t), r, 1e-15)
    same_rotation(qk.slerp(q0, -q1, t), r, 1e-15)


def test_qslerp_from_user_njit_code():
    from quatkit.kernels import qnlerp, qslerp

    @numba.njit
    def user(a, b, t, out):
        for i in range(t.shape[0]):
            r = qslerp(a[i], b[i], t[i])
            s = qnlerp(a[i], b[i], t[i])
            for c in range(4):
                out[0, i, c] = r[c]
                out[1, i, c] = s[c]

    q0 = rand_quat(50, seed=36)
    q1 = rand_quat(50, seed=37)
    t = np.linspace(-0.5, 1.5, 50)
    out = np.empty((2, 50, 4))
    user(q0, q1, t, out)
    np.testing.assert_array_equal(out[0], qk.slerp(q0, q1, t))
    np.testing.assert_array_equal(out[1], qk.nlerp(q0, q1, t))


def test_errors():
    q = rand_quat(5)
    with pytest.raises(
        ValueError, match=r"Expected `q0` to have shape \(\.\.\., 4\), got \(5, 3\)\."
    ):
        qk.slerp(np.ones((5, 3)), q, 0.5)
    with pytest.raises(
        ValueError, match=r"Expected `q1` to have shape \(\.\.\., 4\), got \(4, 2\)\."
    ):
        qk.nlerp(q, np.ones((4, 2)), 0.5)
    with pytest.raises(TypeError, match=r"Expected `t` to be an array of real numbers"):
        qk.slerp(q, q, 0.5j)
    with pytest.raises(
        ValueError,
        match=r"Could not broadcast the batch shapes of `q0` \(5, 4\), "
        r"`q1` \(5, 4\), `t` \(3,\) together\.",
    ):
        qk.slerp(q, q, np.ones(3))
    t = np.full(5, 0.5)
    t[3] = np.nan
    with pytest.raises(
        ValueError,
        match=r"`t` contains 1 element\(s\) with NaN or infinite "
        r"values \(first at index 3\)\.",
    ):
        qk.slerp(q, q, t)
    bad = q.copy()
    bad[2] = 0
    with pytest.raises(
        ValueError,
        match=r"`q1` contains 1 zero-norm quaternion\(s\) \(first at "
        r"index 2\); slerp needs a non-zero quaternion\.",
    ):
        qk.slerp(q, bad, 0.5)
    bad[2] = np.inf
    with pytest.raises(
        ValueError,
        match=r"`q0` contains 1 element\(s\) with NaN or infinite "
        r"values \(first at index 2\)\.",
    ):
        qk.nlerp(bad, q, 0.5)
    with pytest.raises(ValueError, match=r"Expected `out` to have shape \(5, 4\), got \(4, 4\)\."):
        qk.slerp(q, q, 0.5, out=np.empty((4, 4)))


_UNIT_CALL = """
import numpy as np, quatkit as qk
from quatkit._kernels.interpolate import elementwise as k
q0, q1 = qk.random(3000, rng=1), qk.random(3000, rng=2)
qk.slerp(q0, q1, np.linspace(0, 1, 3000))
qk.nlerp(q0, q1, np.linspace(0, 1, 3000))
print(sorted(d.py_func.__name__ for d in (k._slerp_flat, k._nlerp_flat, k._slerp_redo_flat,
                                          k._nlerp_redo_flat) if d.signatures))
"""


def test_unit_inputs_compile_no_exact_path():
    # compiled in memory in a fresh process: the exact path is compiled only for input
    # that needs it (it is about half of slerp's first-call compile time)
    import os
    import subprocess
    import sys

    env = dict(os.environ, QUATKIT_CACHE="0")
    r = subprocess.run([sys.executable, "-c", _UNIT_CALL], capture_output=True, text=True,
                       timeout=300, env=env)  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert r.stdout.split("\n")[-2] == "['_nlerp_flat', '_slerp_flat']"


@pytest.mark.parametrize("fn", [qk.slerp, qk.nlerp])
@pytest.mark.parametrize("n", [50, 3 * _ki.CHUNK + 7])
def test_in_place_with_elements_on_the_exact_path(fn, n):
    # the exact path runs after the vectorised one has written the result: in place, it
    # must still see the inputs as given
    q0 = rand_quat(n, seed=31) * 3.0  # far from unit: every element takes the exact path
    q1 = rand_quat(n, seed=32)
    t = np.random.default_rng(33).random(n)
    t[::7] = 1.5
    want = fn(q0, q1, t)
    a = q0.copy()
    assert fn(a, q1, t, out=a) is a
    np.testing.assert_array_equal(a, want)
    b = q1.copy()
    fn(q0, b, t, out=b)
    np.testing.assert_array_equal(b, want)


def _strided(a):
    """``a`` as a view that is not contiguous: the general path (same values)."""
    return np.stack([a, a], axis=-1)[..., 0]


@pytest.mark.parametrize("fn", [qk.slerp, qk.nlerp])
@pytest.mark.parametrize(
    "t",
    [0.3, 0, 1, np.float64(0.7), np.float32(0.25), np.array(0.4), 1.5, -0.25,
     np.array(0.4, np.float16), np.array(np.longdouble(0.5) + np.longdouble(2) ** -60)],
    ids=repr,
)
@pytest.mark.parametrize("shape", [(), (1,), (5,), (PARALLEL_THRESHOLD + 3,)])
def test_one_pair_or_one_number_t_gives_the_general_paths_bits(fn, t, shape, dtype):
    # a single pair (4,) with one number t, and batches with one number t, take the
    # cheap path; the same values through a strided view take the general one
    n = int(np.prod(shape))
    q0 = rand_quat(n, dtype, seed=11).reshape(shape + (4,))
    q1 = rand_quat(n, dtype, seed=12).reshape(shape + (4,))
    got = fn(q0, q1, t)
    want = fn(_strided(q0), _strided(q1), t)
    assert got.shape == shape + (4,) and got.dtype == dtype
    assert got.flags.owndata == want.flags.owndata and got.flags.writeable
    np.testing.assert_array_equal(got, want)
    if shape == ():
        # and what a batch of one gives, with t as an array
        np.testing.assert_array_equal(got, fn(q0[None], q1[None], np.full(1, t, dtype))[0])


@pytest.mark.parametrize("fn", [qk.slerp, qk.nlerp])
def test_one_pair_errors_are_the_general_paths(fn):
    q = rand_quat(2)
    cases = [
        (q[0], q[1], np.nan),
        (q[0], q[1], np.inf),
        (np.zeros(4), q[1], 0.5),
        (q[0], np.array([np.nan, 0, 0, 1.0]), 0.5),
        (q, q[::-1].copy(), float("nan")),
    ]
    for a, b, t in cases:
        with pytest.raises(ValueError) as fast:
            fn(a, b, t)
        with pytest.raises(ValueError) as general:
            fn(_strided(a), _strided(b), t)
        assert str(fast.value) == str(general.value)
        assert "`" in str(fast.value)  # the message names the argument


def test_one_number_t_of_other_kinds_goes_the_general_way():
    q0, q1 = rand_quat(1, seed=1)[0], rand_quat(1, seed=2)[0]
    # an int beyond float64's integers, a bool, a 1-element t (which broadcasts to (1,))
    big = 2**60
    np.testing.assert_array_equal(qk.slerp(q0, q1, big), qk.slerp(_strided(q0), q1, big))
    np.testing.assert_array_equal(qk.nlerp(q0, q1, True), qk.nlerp(_strided(q0), q1, True))
    assert qk.slerp(q0, q1, np.array([0.5])).shape == (1, 4)


@pytest.mark.parametrize("fn", [qk.slerp, qk.nlerp, "squad"])
@pytest.mark.parametrize("t", [1e300, np.float64(-1e300), np.array(1e300), "array"])
def test_t_beyond_float32_with_float32_quaternions_is_refused(fn, t):
    # a t finite in float64 but not in the quaternions' float32 was a silent NaN
    q = rand_quat(3, np.float32, seed=5)
    if isinstance(t, str):
        t = np.array([0.5, 1e300, 0.2])
        a, b = q, q[::-1].copy()
    else:
        a, b = q[0], q[1]
    call = (lambda: qk.squad(a, b, a, b, t)) if fn == "squad" else (lambda: fn(a, b, t))
    with pytest.warns(RuntimeWarning, match="overflow"):
        with pytest.raises(ValueError, match=r"`t` contains 1 value\(s\) beyond the range "
                           r"of float32, the precision of the quaternions"):
            call()

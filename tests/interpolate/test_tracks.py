"""sample_tracks: many keyframe tracks at once, each with its own key times. Parity with
scipy's Slerp per track, one-sample-at-a-time references for every method, exact keys,
signs, edge cases and every error."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation as R
from scipy.spatial.transform import Slerp

import quatkit as qk
from quatkit._kernels.interpolate import tracks as _kt
from tests import naive
from tests.helpers import counting_kernel, rand_quat, same_rotation, tol

REFS = {
    "slerp": naive.keyframe_slerp,
    "nlerp": naive.keyframe_nlerp,
    "squad": naive.keyframe_squad,
    "step": naive.keyframe_step,
}


def ragged(n_tracks, seed=0, kmin=1, kmax=9, dtype=np.float64):
    rng = np.random.default_rng(seed)
    counts = rng.integers(kmin, kmax + 1, n_tracks)
    keys = [qk.random(k, rng=rng, dtype=dtype) for k in counts]
    times = [np.cumsum(rng.uniform(0.05, 1.0, k)) - 0.5 for k in counts]
    return keys, times


def test_slerp_matches_scipy_on_every_track():
    keys, times = ragged(12, seed=1, kmin=2)
    at = np.linspace(-1, 6, 301)
    q = qk.sample_tracks(keys, times, at)
    assert q.shape == (12, 301, 4)
    for i in range(12):
        ref = Slerp(times[i], R.from_quat(keys[i]))(np.clip(at, times[i][0], times[i][-1]))
        same_rotation(q[i], ref.as_quat(), 1e-12)


@pytest.mark.parametrize("method", list(REFS))
def test_every_method_matches_its_reference(method, dtype):
    keys, times = ragged(6, seed=2, dtype=dtype)
    at = np.linspace(-1, 5, 41)
    q = qk.sample_tracks(keys, times, at, method=method)
    assert q.dtype == dtype
    for i in range(6):
        k = keys[i].astype(np.float64)
        ref = [REFS[method](times[i], k, x) for x in at]
        same_rotation(q[i], ref, tol(dtype, 10))


def test_per_track_methods_and_per_track_sample_times():
    keys, times = ragged(8, seed=3)
    methods = [list(REFS)[i % 4] for i in range(8)]
    at = np.sort(np.random.default_rng(4).uniform(-1, 5, (8, 17)), axis=1)
    q = qk.sample_tracks(keys, times, at, method=methods)
    for i in range(8):
        ref = [REFS[methods[i]](times[i], keys[i], x) for x in at[i]]
        same_rotation(q[i], ref, 1e-12)


def test_squad_tracks_are_the_element_wise_squad_with_squad_controls():
    keys, times = ragged(5, seed=21, kmin=3)
    for k, t in zip(keys, times, strict=True):
        at = np.linspace(t[0], t[-1], 50)[1:-1]
        q = qk.sample_tracks([k], [t], at, method="squad")[0]
        s = qk.squad_controls(k, t)
        i = np.searchsorted(t, at, side="right") - 1
        u = (at - t[i]) / (t[i + 1] - t[i])
        np.testing.assert_allclose(q, qk.squad(k[i], k[i + 1], s[i], s[i + 1], u), atol=1e-15)


def test_packed_and_uniform_layouts_give_the_same_samples():
    keys, times = ragged(5, seed=5)
    at = np.linspace(-1, 5, 23)
    ref = qk.sample_tracks(keys, times, at, method="squad")
    offsets = np.concatenate([[0], np.cumsum([len(k) for k in keys])])
    packed = qk.sample_tracks(
        np.concatenate(keys), np.concatenate(times), at, method="squad", offsets=offsets
    )
    np.testing.assert_array_equal(packed, ref)
    k3 = rand_quat((4, 6), seed=6)
    t3 = np.cumsum(np.random.default_rng(7).uniform(0.1, 1, (4, 6)), axis=1)
    q3 = qk.sample_tracks(k3, t3, at)
    np.testing.assert_array_equal(q3, qk.sample_tracks(list(k3), list(t3), at))
    shared = qk.sample_tracks(k3, t3[0], at)  # (K,) times shared by all tracks
    np.testing.assert_array_equal(shared, qk.sample_tracks(list(k3), [t3[0]] * 4, at))


@pytest.mark.parametrize("method", list(REFS))
def test_sample_at_a_key_time_is_that_key_exactly(method, dtype):
    keys, times = ragged(7, seed=8, dtype=dtype)
    for i in range(7):
        q = qk.sample_tracks([keys[i]], [times[i]], times[i], method=method)
        assert np.array_equal(q[0], keys[i])


@pytest.mark.parametrize("method", list(REFS))
def test_flipped_key_signs_give_the_same_rotations(method):
    keys, times = ragged(6, seed=9, kmin=2)
    rng = np.random.default_rng(10)
    flipped = [k * np.where(rng.random((len(k), 1)) < 0.5, -1.0, 1.0) for k in keys]
    at = np.linspace(-1, 5, 97)
    same_rotation(
        qk.sample_tracks(flipped, times, at, method=method),
        qk.sample_tracks(keys, times, at, method=method),
        1e-14,
    )


@pytest.mark.parametrize("method", list(REFS))
def test_one_key_tracks_are_constant_and_clamping_holds_the_end_keys(method):
    k = rand_quat((1, 4), seed=11)
    q = qk.sample_tracks(list(k[:, :1]), [np.array([2.0])], [-5.0, 2.0, 7.0], method=method)
    assert np.array_equal(q[0], np.repeat(k[0, :1], 3, axis=0))
    t = np.array([0.0, 1.0, 1.5, 3.0])
    q = qk.sample_tracks([k[0]], [t], [-10.0, -0.1, 3.0, 3.1, 100.0], method=method)
    assert np.array_equal(q[0], k[0][[0, 0, 3, 3, 3]])


def test_edge_cases_two_identical_and_opposite_keys():
    q0 = rand_quat((), seed=12)
    half_turn = qk.multiply(q0, qk.from_axis_angle([0, 0, 1], np.pi))  # q0·q1 = 0
    keys = [np.stack([q0, q0]), np.stack([q0, -q0]), np.stack([q0, half_turn])]
    t = [np.array([0.0, 1.0])] * 3
    for method in REFS:
        q = qk.sample_tracks(keys, t, np.linspace(0, 1, 9), method=method)
        assert np.isfinite(q).all()
        same_rotation(q[0], np.repeat(q0[None], 9, 0), 1e-15)
        same_rotation(q[1], np.repeat(q0[None], 9, 0), 1e-15)
        np.testing.assert_allclose(qk.norm(q), 1, atol=4e-16)
    q = qk.sample_tracks(keys[2:], t[:1], np.linspace(0, 1, 9))
    np.testing.assert_allclose(qk.angle_between(q[0], q0), np.linspace(0, np.pi, 9), atol=1e-14)


def test_unsorted_sample_times():
    keys, times = ragged(4, seed=13, kmin=2)
    at = np.random.default_rng(14).uniform(-1, 5, 200)
    order = np.argsort(at)
    for method in REFS:
        a = qk.sample_tracks(keys, times, at, method=method)
        b = qk.sample_tracks(keys, times, at[order], method=method)
        np.testing.assert_array_equal(a[:, order], b)


def test_many_tracks_and_samples_use_the_parallel_kernel():
    keys, times = ragged(60, seed=15, kmin=2, kmax=40)
    at = np.linspace(-1, 25, 600)  # 36000 samples
    q = qk.sample_tracks(keys, times, at, method="squad")
    for i in (0, 17, 59):
        ref = [naive.keyframe_squad(times[i], keys[i], x) for x in at[::25]]
        same_rotation(q[i, ::25], ref, 1e-12)


def test_float32_within_1e6_of_float64():
    keys, times = ragged(10, seed=16, kmin=2)
    at = np.linspace(-1, 5, 77)
    for method in REFS:
        q64 = qk.sample_tracks(keys, times, at, method=method)
        q32 = qk.sample_tracks([k.astype(np.float32) for k in keys], times, at, method=method)
        assert q32.dtype == np.float32
        same_rotation(q32, q64, 1e-6)


@pytest.mark.parametrize(
    "low, high",
    [
        (0.5, 3),
        (1e-160, 1e-150),
        (1e100, 1e150),
        (1e-160, 1e-156),  # squared norms subnormal
        (1e-175, 1e-165),  # squared norms 0 in float64
        (1e160, 1e300),  # squared norms inf in float64
    ],
)
def test_non_unit_keys_are_normalised(low, high):
    # every finite nonzero key is a rotation, whatever its squared norm does in float64;
    # a few samples or many per key (the direct and the two-pass sampler), and with the
    # velocity (two-pass)
    keys, times = ragged(4, seed=17, kmin=2)
    rng = np.random.default_rng(18)
    scaled = [k * rng.uniform(low, high, (len(k), 1)) for k in keys]
    for at in (np.linspace(-1, 5, 31), np.linspace(-1, 5, 3001)):
        for method in REFS:
            np.testing.assert_allclose(
                qk.sample_tracks(scaled, times, at, method=method),
                qk.sample_tracks(keys, times, at, method=method),
                atol=1e-15,
            )
            got, w_got = qk.sample_tracks(scaled, times, at, method=method, velocity="body")
            ref, w_ref = qk.sample_tracks(keys, times, at, method=method, velocity="body")
            np.testing.assert_allclose(got, ref, atol=1e-15)
            np.testing.assert_allclose(w_got, w_ref, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize(
    "low, high",
    [(1e-21, 1e-20), (1e-26, 1e-24), (1e20, 1e30)],  # subnormal, 0 and inf in float32
)
def test_float32_keys_whose_squared_norm_leaves_float32_are_normalised(low, high):
    keys, times = ragged(3, seed=21, kmin=2, dtype=np.float32)
    rng = np.random.default_rng(22)
    scaled = [(k * rng.uniform(low, high, (len(k), 1))).astype(np.float32) for k in keys]
    assert all(np.isfinite(k).all() and (k != 0).any(axis=1).all() for k in scaled)
    for at in (np.linspace(-1, 5, 31), np.linspace(-1, 5, 3001)):
        for method in REFS:
            for velocity in (None, "body"):
                got = qk.sample_tracks(scaled, times, at, method=method, velocity=velocity)
                ref = qk.sample_tracks(keys, times, at, method=method, velocity=velocity)
                q_got, q_ref = (got[0], ref[0]) if velocity else (got, ref)
                assert q_got.dtype == np.float32
                same_rotation(q_got, q_ref, 2e-6)


@pytest.mark.parametrize("velocity", [None, "body"])
@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_zero_and_non_finite_keys_are_counted_among_far_ones(velocity, dtype):
    # the count names the keys that are not rotations, not the finite ones whose squared
    # norm under- or overflows in the keys' precision
    keys, times = ragged(2, seed=23, kmin=4, kmax=4, dtype=dtype)
    keys[1][0] = 0.0
    keys[1][2, 1] = np.inf
    keys[0][1] *= dtype(1e-30) if dtype == np.float32 else 1e-200
    keys[0][2] *= dtype(1e30) if dtype == np.float32 else 1e200
    for at in (np.linspace(0, 1, 5), np.linspace(0, 1, 500)):
        with pytest.raises(
            ValueError,
            match=r"`keys` contains 2 quaternion\(s\) that are zero or not finite "
            r"\(first in track 1, key index 0\)",
        ):
            qk.sample_tracks(keys, times, at, velocity=velocity)


@pytest.mark.parametrize(
    ("name", "velocity"),
    [("sample_direct_squad", None), ("squad_keys", None), ("sample", "world")],
)
def test_one_batched_kernel_call(monkeypatch, name, velocity):
    calls = []
    monkeypatch.setattr(_kt, name, counting_kernel(getattr(_kt, name), calls))
    keys, times = ragged(50, seed=19)
    qk.sample_tracks(
        keys, times, np.linspace(0, 3, 40), method=["slerp", "squad"] * 25, velocity=velocity
    )
    assert len(calls) == 1  # one kernel call for all 50 tracks


def test_errors():
    keys, times = ragged(3, seed=20, kmin=3)
    at = np.linspace(0, 1, 5)
    with pytest.raises(ValueError, match=r"Track 1 has no keys; every track needs one\."):
        qk.sample_tracks(
            [keys[0], np.empty((0, 4)), keys[2]], [times[0], np.empty(0), times[2]], at
        )
    bad = [t.copy() for t in times]
    bad[2][1] = np.nan
    with pytest.raises(
        ValueError,
        match=r"Expected `times` \(track 2\) to be finite, got times\[1\] = nan\.",
    ):
        qk.sample_tracks(keys, bad, at)
    bad[2][1] = bad[2][0]
    with pytest.raises(
        ValueError,
        match=r"Expected `times` \(track 2\) to be strictly "
        r"increasing, got times\[1\] = .* after times\[0\] = .*\.",
    ):
        qk.sample_tracks(keys, bad, at)
    with pytest.raises(
        ValueError,
        match=r"Expected `method` to be one of 'slerp', 'nlerp', "
        r"'squad', 'step', got 'cubic'\.",
    ):
        qk.sample_tracks(keys, times, at, method="cubic")
    with pytest.raises(ValueError, match=r"Expected `method\[1\]` to be one of"):
        qk.sample_tracks(keys, times, at, method=["slerp", "linear", "step"])
    with pytest.raises(
        ValueError,
        match=r"Expected `method` to name one method per track \(3\), "
        r"got 2\.",
    ):
        qk.sample_tracks(keys, times, at, method=["slerp", "step"])
    with pytest.raises(
        ValueError,
        match=r"Expected `extrapolate` to be 'clamp' or 'error', got "
        r"'wrap'\.",
    ):
        qk.sample_tracks(keys, times, at, extrapolate="wrap")
    with pytest.raises(ValueError, match=r"Expected `velocity` to be None, 'world' or 'body'"):
        qk.sample_tracks(keys, times, at, velocity="local")
    lo = max(t[0] for t in times)
    with pytest.raises(
        ValueError,
        match=r"Sample time at\[0\] = .* is outside the keys of "
        r"track \d \(.* to .*\) and extrapolate='error'\.",
    ):
        qk.sample_tracks(keys, times, [lo - 10.0, lo], extrapolate="error")
    inside = qk.sample_tracks(keys, times, [lo], extrapolate="error")
    assert inside.shape == (3, 1, 4)
    with pytest.raises(
        ValueError,
        match=r"`at` contains 1 element\(s\) with NaN or infinite "
        r"values \(first at index \(0, 2\)\)\.",
    ):
        qk.sample_tracks(keys, times, [0.0, 0.5, np.nan])
    with pytest.raises(
        ValueError,
        match=r"Expected `at` to have shape \(S,\) or \(3, S\) \(one "
        r"row per track\), got \(2, 5\)\.",
    ):
        qk.sample_tracks(keys, times, np.zeros((2, 5)))
    with pytest.raises(
        ValueError, match=r"Expected `keys\[1\]` to have shape \(K, 4\), got \(4,\)"
    ):
        qk.sample_tracks([keys[0], keys[1][0]], times[:2], at)
    with pytest.raises(
        ValueError,
        match=r"Expected `times\[0\]` to have shape \(\d+,\) like "
        r"`keys\[0\]`, got \(2,\)\.",
    ):
        qk.sample_tracks(keys, [times[0][:2], times[1], times[2]], at)
    with pytest.raises(
        ValueError,
        match=r"Expected `keys\[0\]` to have shape \(\.\.\., 4\), got "
        r"\(3, 3\)\.",
    ):
        qk.sample_tracks([np.ones((3, 3))], [np.arange(3.0)], at)
    with pytest.raises(
        ValueError,
        match=r"Expected as many key-time arrays as key arrays, got 2 "
        r"and 3\.",
    ):
        qk.sample_tracks(keys, times[:2], at)
    zero = [k.copy() for k in keys]
    zero[1][2] = 0
    with pytest.raises(
        ValueError,
        match=r"`keys` contains 1 quaternion\(s\) that are zero or not "
        r"finite \(first in track 1, key index 2\); interpolation needs rotations\.",
    ):
        qk.sample_tracks(zero, times, at)
    packed = np.concatenate(keys)
    ptimes = np.concatenate(times)
    with pytest.raises(ValueError, match=r"Expected `offsets` to rise from 0 to len\(keys\)"):
        qk.sample_tracks(packed, ptimes, at, offsets=[0, 3, 5])
    with pytest.raises(ValueError, match=r"Expected `offsets` to be a 1-D integer array"):
        qk.sample_tracks(packed, ptimes, at, offsets=[0.0, 3.0])
    with pytest.raises(ValueError, match=r"Expected packed `times` to have shape"):
        qk.sample_tracks(packed, ptimes[:-1], at, offsets=[0, len(packed)])
    with pytest.raises(TypeError, match=r"Expected `keys` and `times` to be sequences"):
        qk.sample_tracks(packed, ptimes, at)


@pytest.mark.parametrize("method", ["slerp", "nlerp"])
def test_a_far_key_elsewhere_leaves_unit_keys_bit_for_bit(method):
    # one track's keys far from unit are normalised for sampling; another track's unit
    # keys still come back exactly at their own times
    t = np.arange(5.0)
    k0 = qk.random(5, rng=11)
    k1 = qk.random(5, rng=12) * 1.5
    q = qk.sample_tracks([k0, k1], [t, t], t, method=method)
    np.testing.assert_array_equal(q[0], k0)
    same_rotation(q[1], k1 / np.linalg.norm(k1, axis=1, keepdims=True), 1e-15)


@pytest.mark.parametrize("method", ["slerp", "nlerp", "squad", "step"])
@pytest.mark.parametrize("velocity", [None, "world"])
@pytest.mark.parametrize("at", [[9e307, -1e307], [0.0], np.linspace(-1.0, 1.0, 50) * 1e308])
def test_key_times_whose_difference_overflows_are_named(method, velocity, at):
    """Refused whichever sampler runs and wherever the samples fall (a sample at 0 has
    a finite distance from the first key: over the infinite span, a fraction of 0)."""
    keys = qk.random(3, rng=3)
    for times in ([[-1e308, 1e308, 1.5e308]], [[-(2.0**1023), 2.0**1023, 1.5e308]]):
        with pytest.raises(ValueError, match=r"`times` of track 0: keys 0 and 1 .* overflows"):
            qk.sample_tracks(keys[None], np.array(times), np.array(at), method=method,
                             velocity=velocity)  # fmt: skip
    ok = np.array([[-8e307, 8e307, 1.5e308]])  # spans up to 1.6e308: finite
    q = qk.sample_tracks(keys[None], ok, np.array(at), method=method)
    assert np.all(np.isfinite(q))


@pytest.mark.parametrize("velocity", [None, "world"])
def test_squad_weights_do_not_overflow_for_huge_key_times(velocity):
    """The weights of the logs around a key come from its two spans, whose sum may
    overflow while each is finite: scaling every time by 1e307 changes nothing."""
    keys = qk.random(3, rng=3)
    t = np.array([-5.0, 0.0, 5.0])
    at = np.array([-2.5, 1.0, 2.5])
    small = qk.sample_tracks(keys[None], t[None], at, method="squad")
    big = qk.sample_tracks(keys[None], 1e307 * t[None], 1e307 * at, method="squad",
                           velocity=velocity)  # fmt: skip
    same_rotation((big[0] if velocity else big)[0], small[0], 1e-15)
    np.testing.assert_array_equal(qk.squad_controls(keys, 1e307 * t), qk.squad_controls(keys, t))


def test_squad_tracks_of_keys_with_a_subnormal_squared_norm():
    """Keys of norm 1e-160 (squared norm subnormal) are rotations: normalised exactly
    (as slerp tracks do) before their control points are made."""
    keys = qk.random(4, rng=5)
    t = [[0.0, 1.0, 2.5, 3.0]]
    at = np.linspace(-0.5, 3.5, 41)
    ref = qk.sample_tracks(keys[None], t, at, method="squad")
    same_rotation(qk.sample_tracks(1e-160 * keys[None], t, at, method="squad"), ref, 1e-15)


def test_list_inputs_reuse_their_packing_buffers_without_mixing_calls():
    # the packed copies of per-track keys and times are reused from call to call (and
    # come from the pool when large): every call equals the packed form of its own
    # input, across sizes, precisions and threads, and earlier results stay as they were
    import threading

    def case(seed, n_tracks, kmax, dtype):
        keys, times = ragged(n_tracks, seed=seed, kmin=2, kmax=kmax, dtype=dtype)
        # samples over every key of every track (each track's times start near 0)
        at = np.linspace(-1.0, max(float(t[-1]) for t in times) + 1.0, 997)
        off = np.concatenate([[0], np.cumsum([len(k) for k in keys])])
        packed = qk.sample_tracks(np.concatenate(keys), np.concatenate(times), at, offsets=off)
        return keys, times, at, packed

    cases = [
        case(30, 3, 5, np.float64),
        case(31, 40, 400, np.float32),  # larger than the first: a new buffer
        case(32, 2, 3, np.float64),  # smaller: a view of the last one
        case(33, 300, 1200, np.float64),  # keys of more than 4 MiB: from the pool
        case(34, 5, 9, np.float32),
    ]
    results = [qk.sample_tracks(k, t, at) for k, t, at, _ in cases]
    for (_, _, _, packed), got in zip(cases, results):
        np.testing.assert_array_equal(got, packed)
    errors = []

    def worker(i):
        try:
            for _ in range(5):
                for k, t, at, packed in cases[i % 2 :: 2]:
                    np.testing.assert_array_equal(qk.sample_tracks(k, t, at), packed)
        except Exception as e:  # pragma: no cover - reported below
            errors.append(e)

    threads = [threading.Thread(target=worker, args=(i,)) for i in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert not errors


def test_a_call_made_while_the_packing_buffers_are_in_use_packs_elsewhere():
    # converting `at` may run any code, another sample_tracks call included: it must
    # not write over the packed keys and times of the call that converts it
    keys, times = ragged(3, seed=35, kmin=3)
    other, other_times = ragged(4, seed=36, kmin=5)
    at = np.linspace(-0.5, 5.0, 41)
    inner = []

    class Lazy:
        def __array__(self, dtype=None, copy=None):
            inner.append(qk.sample_tracks(other, other_times, at))
            return at if dtype is None else at.astype(dtype)

    got = qk.sample_tracks(keys, times, Lazy())
    np.testing.assert_array_equal(got, qk.sample_tracks(keys, times, at))
    np.testing.assert_array_equal(inner[0], qk.sample_tracks(other, other_times, at))

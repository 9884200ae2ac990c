"""sample_tracks without velocity and with few samples per key goes straight from the
keys: each sample is the element-wise slerp/nlerp of its key pair, bit for bit, sorted or
not, across sample chunks and across tracks that share a work item (squad: the
element-wise squad of its unit keys and control points), and bad keys are still
reported."""

import numpy as np
import pytest

import quatkit as qk


def _tracks(n_tracks, n_keys, seed, dtype=np.float64):
    rng = np.random.default_rng(seed)
    keys = qk.unflip(qk.random((n_tracks, n_keys), rng=rng), axis=1).astype(dtype)
    times = np.cumsum(rng.uniform(0.01, 1.0, (n_tracks, n_keys)), axis=1)
    return keys, times


@pytest.mark.parametrize("method", ["slerp", "nlerp"])
@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_samples_are_the_element_wise_op_of_their_key_pair(method, dtype):
    keys, times = _tracks(3, 700, seed=1, dtype=dtype)  # about 2 samples per key
    # more samples than one chunk, starting before the first key, ending after the last
    at = np.sort(np.random.default_rng(2).uniform(-5, times.max() + 5, 1500))
    q = qk.sample_tracks(keys, times, at, method=method)
    fn = qk.slerp if method == "slerp" else qk.nlerp
    for tr in range(3):
        t = times[tr]
        k = np.searchsorted(t, at, side="right") - 1
        inside = (k >= 0) & (k < len(t) - 1)
        i = k[inside]
        u = ((at[inside] - t[i]) / (t[i + 1] - t[i])).astype(dtype)
        ref = fn(keys[tr, i], keys[tr, i + 1], u)
        np.testing.assert_array_equal(q[tr, inside], ref)
        held = keys[tr, np.clip(k[~inside], 0, len(t) - 1)]
        np.testing.assert_array_equal(q[tr, ~inside], held)


def test_sorted_and_unsorted_times_agree_and_match_the_two_pass_form():
    keys, times = _tracks(4, 300, seed=3)
    at = np.random.default_rng(4).uniform(-1, times.max() + 1, 2000)
    order = np.argsort(at)
    a = qk.sample_tracks(keys, times, at)
    b = qk.sample_tracks(keys, times, at[order])
    np.testing.assert_array_equal(a[:, order], b)
    # with velocities the two-pass form runs: the same rotations to rounding
    c, _ = qk.sample_tracks(keys, times, at, velocity="world")
    np.testing.assert_allclose(a, c, atol=4e-16)


def test_a_bad_key_is_reported_even_where_no_sample_falls():
    keys, times = _tracks(2, 50, seed=5)
    keys[1, 40] = np.nan
    with pytest.raises(ValueError, match="keys"):
        qk.sample_tracks(keys, times, [times[0, 0]])


@pytest.mark.parametrize("n_samples", [1, 2, 3, 5, 4099, 9001])
def test_the_sorted_walk_places_every_sample_in_its_segment(n_samples):
    # sorted samples are placed by a merge with the key times run as four interleaved
    # chains per chunk of samples: dense and sparse stretches (many samples on one key,
    # many keys between two samples), repeated samples, samples exactly at key times and
    # outside the track, any count (chains with no samples at all)
    rng = np.random.default_rng(n_samples)
    keys, times = _tracks(2, 3000, seed=n_samples)
    t = times[0]
    parts = [
        rng.uniform(t[10], t[12], n_samples // 3 + 1),  # dense: ~n/6 samples per key
        rng.choice(t, n_samples // 4 + 1),  # at key times, with repeats
        rng.uniform(t[0] - 3, t[-1] + 3, n_samples // 3 + 1),  # sparse, and outside
    ]
    at = np.sort(np.concatenate(parts))[:n_samples]
    q = qk.sample_tracks(keys, times, at)
    for tr in range(2):
        tt = times[tr]
        k = np.searchsorted(tt, at, side="right") - 1
        inside = (k >= 0) & (k < len(tt) - 1)
        i = k[inside]
        u = (at[inside] - tt[i]) / (tt[i + 1] - tt[i])
        np.testing.assert_array_equal(q[tr, inside], qk.slerp(keys[tr, i], keys[tr, i + 1], u))
        np.testing.assert_array_equal(q[tr, ~inside], keys[tr, np.clip(k[~inside], 0, len(tt) - 1)])


@pytest.mark.parametrize("keys_per_sample", [0.01, 0.3, 1.0, 3.0, 11.0, 40.0, 3000.0])
@pytest.mark.parametrize("m", [1, 3, 4, 7, 2048])
@pytest.mark.parametrize("nk", [1, 3, 5, 6, 5000])
def test_the_sorted_walk_places_each_sample_as_a_search_would(keys_per_sample, m, nk):
    # the walk of sorted samples, called on its own on a track inside a packed array:
    # runs before, across and after the keys (the track's last keys, which the walk's
    # steps may not read past, are scanned), dense and sparse runs (sparse ones gallop),
    # gaps of many keys between neighbouring samples (where a step passes all the keys
    # it compares and walks on), repeats, and samples at key times
    from quatkit._kernels.interpolate import tracks as K

    rng = np.random.default_rng([int(100 * keys_per_sample), m, nk])
    times = np.cumsum(rng.uniform(0.1, 1.0, nk))
    o = 3 if m % 2 else 0  # the first track of the packed keys, or one after another
    full = np.concatenate((np.full(o, 1e9), times, np.full(4, -1e9)))  # other tracks
    span = m * keys_per_sample * (times[-1] - times[0] + 1.0) / nk  # about m * kps keys
    for trial in range(24):
        lo = rng.uniform(times[0] - span, times[-1] + 1.0)
        xs = np.sort(rng.uniform(lo, lo + span, m))
        if trial % 4 == 1:  # gaps: a few samples far on among the others
            xs[rng.integers(0, m, max(1, m // 8))] += rng.uniform(0, 40 * span / m)
            xs.sort()
        if trial % 4 == 2:  # at key times, repeated
            s0 = rng.integers(0, nk)
            xs = np.sort(rng.choice(times[s0 : s0 + max(1, int(m * keys_per_sample))], m))
        if trial % 4 == 3:  # at key times, mostly 0 or 1 keys apart, a few 4 to 6
            steps = rng.choice([0, 1, 4, 5, 6], m, p=[0.4, 0.45, 0.05, 0.05, 0.05])
            idx = rng.integers(-2, nk) + np.cumsum(steps)
            xs = np.where(idx < 0, times[0] - 1.0, times[np.clip(idx, 0, nk - 1)])
        ks = np.full(m, -7, np.int64)
        K._walk(full, o, nk, xs, ks)
        np.testing.assert_array_equal(ks, np.searchsorted(times, xs, side="right") - 1)


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("shared", [True, False])
def test_many_short_tracks_in_one_call_equal_each_track_alone(dtype, shared):
    """A work item runs over the flat (track, sample) grid: many short tracks of mixed
    methods (one-key and step tracks among them) share one, and a track can straddle
    two. Each track's samples equal that track sampled on its own, bit for bit (keys
    unit to rounding: a call with a squad track normalises every key first)."""
    rng = np.random.default_rng(8)
    nt, ns = 700, 7  # 4900 samples: items of 2048 hold about 290 tracks, split some
    counts = rng.integers(1, 6, nt)
    keys = [qk.random(k, rng=rng, dtype=dtype) for k in counts]
    times = [np.cumsum(rng.uniform(0.05, 1.0, k)) for k in counts]
    methods = [("slerp", "nlerp", "squad", "step")[i] for i in rng.integers(0, 4, nt)]
    at = rng.uniform(-0.5, 5.0, ns if shared else (nt, ns))
    at[..., ::2] = np.sort(at[..., ::2])  # (sorted and unsorted times alike)
    q = qk.sample_tracks(keys, times, at, method=methods)
    assert q.shape == (nt, ns, 4) and q.dtype == dtype
    for tr in range(0, nt, 7):
        a = at if shared else at[tr]
        alone = qk.sample_tracks([keys[tr]], [times[tr]], a, method=methods[tr])[0]
        np.testing.assert_array_equal(q[tr], alone)


def test_each_method_takes_its_own_sampler_copy_with_the_same_bits_as_a_mixed_call():
    from quatkit._kernels.interpolate import tracks as K

    assert K.direct_kernel(True, False, False) is K.sample_direct_slerp
    assert K.direct_kernel(False, True, False) is K.sample_direct_nlerp
    assert K.direct_kernel(False, False, True) is K.sample_direct_squad_only
    assert K.direct_kernel(False, False, False) is K.sample_direct_slerp  # step only
    for mix in ((True, True, False), (True, False, True), (False, True, True), (True,) * 3):
        assert K.direct_kernel(*mix) is K.sample_direct_squad
    keys, times = _tracks(4, 300, seed=31)
    at = np.sort(np.random.default_rng(32).uniform(-1, times.max() + 1, 700))
    methods = ["slerp", "nlerp", "squad", "step"]
    mixed = qk.sample_tracks(keys, times, at, method=methods)
    for tr, m in enumerate(methods):
        alone = qk.sample_tracks(keys[tr : tr + 1], times[tr : tr + 1], at, method=m)
        np.testing.assert_array_equal(alone[0], mixed[tr])
    # the copies leave out the other methods' kernels
    for k, absent in (
        (K.sample_direct_slerp, ("_nlerp_flat", "_squad_flat")),
        (K.sample_direct_nlerp, ("_slerp_flat", "_squad_flat")),
        (K.sample_direct_squad_only, ("_slerp_flat", "_nlerp_flat")),
    ):
        item = k.serial.py_func.__globals__["_direct_item"]
        g = item.py_func.__globals__
        assert not any(g[f"_WITH_{n.split('_')[1].upper()}"] for n in absent)

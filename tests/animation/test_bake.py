"""Baking: the frame grid, parity with scipy's Slerp and one-at-a-time references, one
batched kernel call for all tracks, method overrides, frame-rate conversion."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation, Slerp

import quatkit.interpolate
from quatkit.animation import (
    Clip,
    Track,
    TranslationTrack,
    bake,
    bake_clip,
    bake_translations,
    frame_times,
    resample,
)
from tests import naive
from tests.helpers import same_rotation


def _clip(n_tracks=6, keys=5, seed=0, method="slerp"):
    rng = np.random.default_rng(seed)
    tracks = []
    for i in range(n_tracks):
        k = keys + i % 3
        t = np.sort(rng.uniform(0.2 * (i % 5), 3.0 + 0.1 * (i % 7), k))
        tracks.append(Track(f"t{i}", t, Rotation.random(k, rng=seed * 100 + i).as_quat(), method))
    return Clip(tracks)


def _scipy(track, at):
    t = np.clip(at, track.times[0], track.times[-1])
    return Slerp(track.times, Rotation.from_quat(track.keys))(t).as_quat()


# --- the frame grid ---------------------------------------------------------------------


def test_frame_times_from_the_index():
    t = frame_times(60, 0.1, 1000.1)
    assert t.dtype == np.float64 and t.size == 60_001
    np.testing.assert_array_equal(t, 0.1 + np.arange(60_001) / 60)
    # accumulating 1/60 drifts; the index formula does not
    acc = 0.1 + np.cumsum(np.full(60_000, 1 / 60))
    assert np.abs(acc - t[1:]).max() > 1e-11
    assert t[-1] == 0.1 + 60_000 / 60


@settings(max_examples=60, deadline=None)
@given(fps=st.sampled_from([24, 25, 29.97, 30, 48, 50, 60, 120, 144, 240]),
       start=st.floats(-100, 100, allow_nan=False), length=st.floats(0, 50, allow_nan=False))
def test_frame_grid_property(fps, start, length):
    t = frame_times(fps, start, start + length)
    np.testing.assert_array_equal(t, start + np.arange(t.size) / fps)
    assert t[0] == start
    assert t[-1] <= start + length + 1e-9 * max(1, length * fps) / fps
    assert t[-1] + 1 / fps > start + length  # no frame that fits is left out


def test_end_on_a_frame_is_included():
    assert frame_times(60, 0, 1).size == 61
    assert frame_times(30, 0, 0.1).size == 4  # 0.1 * 30 = 3.0000000000000004
    assert frame_times(10, 0.3, 0.3).tolist() == [0.3]


def test_frame_grid_errors():
    with pytest.raises(ValueError, match=r"Expected `fps` to be positive, got -1\.0"):
        frame_times(-1, 0, 1)
    with pytest.raises(ValueError, match=r"Expected `fps` to be finite, got nan"):
        frame_times(float("nan"), 0, 1)
    with pytest.raises(TypeError, match=r"Expected `fps` to be a real number, got bool"):
        frame_times(True, 0, 1)
    with pytest.raises(TypeError, match=r"Expected `start` to be a real number, got str"):
        frame_times(30, "0", 1)
    with pytest.raises(ValueError, match=r"`end` \(1\.0\) to be at least `start` \(2\.0\)"):
        frame_times(30, 2, 1)
    with pytest.raises(ValueError, match=r"would be \d+ frames; that is too many"):
        frame_times(1e12, 0, 100)


# --- parity --------------------------------------------------------------------------------


def test_slerp_matches_scipy_per_track():
    clip = _clip(8)
    times, s = bake(clip, 50)
    assert s.shape == (times.size, 8, 4)
    np.testing.assert_array_equal(times, clip.start + np.arange(times.size) / 50)
    for j, tr in enumerate(clip.tracks):
        same_rotation(s[:, j], _scipy(tr, times), 1e-12)
    np.testing.assert_allclose(np.linalg.norm(s, axis=2), 1, atol=1e-14)


def test_step_nlerp_squad_match_one_at_a_time_references():
    clip = _clip(5, keys=6, seed=3)
    times, st_ = bake(clip, 40, method="step")
    _, nl = bake(clip, 40, method="nlerp")
    _, sq = bake(clip, 40, method="squad")
    for j, tr in enumerate(clip.tracks):
        k = np.clip(np.searchsorted(tr.times, times, side="right") - 1, 0, None)
        np.testing.assert_allclose(st_[:, j], tr.keys[k], rtol=0, atol=1e-15)
        for i in range(0, times.size, 7):
            ref = naive.keyframe_nlerp(tr.times, tr.keys, times[i])
            same_rotation(nl[i, j], ref, 1e-12)
            ref = naive.keyframe_squad(tr.times, tr.keys, times[i])
            same_rotation(sq[i, j], ref, 1e-12)


def test_tracks_hold_their_end_values_outside_their_keys():
    q = Rotation.random(2, rng=9).as_quat()
    clip = Clip([Track("late", [2.0, 3.0], q), Track("long", [0.0, 5.0], q)])
    times, s = bake(clip, 10)
    assert times[0] == 0.0 and times[-1] == 5.0
    same_rotation(s[times < 2.0, 0], np.tile(q[0], ((times < 2.0).sum(), 1)), 0)
    same_rotation(s[times > 3.0, 0], np.tile(q[1], ((times > 3.0).sum(), 1)), 1e-15)


def test_single_key_and_explicit_range():
    clip = Clip([Track("still", [1.0], [[0, 0, 1, 1]])])
    times, s = bake(clip, 24, start=0.0, end=2.0)
    assert times.size == 49
    np.testing.assert_allclose(s[:, 0], np.tile([0, 0, math.sqrt(0.5), math.sqrt(0.5)], (49, 1)))


def test_own_methods_and_overrides():
    clip = _clip(3, seed=5)
    clip = Clip([clip.tracks[0].with_method("step"), clip.tracks[1], clip.tracks[2]])
    times, own = bake(clip, 30)
    k = np.clip(np.searchsorted(clip.tracks[0].times, times, side="right") - 1, 0, None)
    np.testing.assert_allclose(own[:, 0], clip.tracks[0].keys[k], rtol=0, atol=1e-15)
    same_rotation(own[:, 1], _scipy(clip.tracks[1], times), 1e-12)
    _, per = bake(clip, 30, method=["slerp", "step", "slerp"])
    same_rotation(per[:, 0], _scipy(clip.tracks[0], times), 1e-12)
    _, byname = bake(clip, 30, method={"t1": "step"})
    np.testing.assert_array_equal(byname[:, 1], per[:, 1])
    np.testing.assert_array_equal(byname[:, 0], own[:, 0])
    with pytest.raises(ValueError, match=r"Unknown track name 'arm' \(tracks: 't0', 't1', 't2'\)\. "
                       r"It was given in `method`"):
        bake(clip, 30, method={"arm": "slerp"})
    with pytest.raises(ValueError, match=r"Expected `method` to be one of slerp, squad, nlerp, "
                       r"step; got 'linear'"):
        bake(clip, 30, method="linear")
    with pytest.raises(ValueError, match=r"one string per track \(3\), got 2"):
        bake(clip, 30, method=["slerp", "step"])
    with pytest.raises(TypeError, match=r"Expected `clip` to be a Clip, got dict"):
        bake({}, 30)


def test_cubic_and_plain_tracks_together():
    g = np.random.default_rng(2).normal(size=(3, 2, 4))
    cub = Track("c", [0, 1, 2], Rotation.random(3, rng=1).as_quat(), "cubicspline", g)
    lin = Track("l", [0, 2], Rotation.random(2, rng=2).as_quat())
    times, s = bake(Clip([lin, cub]), 20)
    same_rotation(s[:, 0], _scipy(lin, times), 1e-12)
    for i, t in enumerate(times):
        ref = naive.gltf_cubic(cub.times, cub.keys, g[:, 0], g[:, 1], t)
        np.testing.assert_allclose(s[i, 1], ref, atol=1e-12)


def test_all_tracks_in_one_batched_call(monkeypatch):
    calls = []
    real = quatkit.interpolate.sample_tracks

    def counting(*a, **kw):
        calls.append(len(a[0]) if a else len(kw["keys"]))
        return real(*a, **kw)

    monkeypatch.setattr(quatkit.interpolate, "sample_tracks", counting)
    clip = _clip(300, keys=4, seed=7)
    times, s = bake(clip, 30)
    assert calls == [300]
    assert s.shape == (times.size, 300, 4)
    assert s[:, 5].flags.c_contiguous  # a transposed view of a track-major buffer


# --- translations, clips, frame-rate conversion ----------------------------------------------


def test_translations_linear_and_step():
    tr = [TranslationTrack("a", [0, 1, 3], [[0, 0, 0], [1, 2, 3], [3, 2, 1]]),
          TranslationTrack("b", [0.5, 1], [[1, 1, 1], [2, 2, 2]], "step")]
    clip = Clip([], tr)
    t = frame_times(4, 0, 3)
    p = bake_translations(clip, t)
    for c in range(3):
        np.testing.assert_allclose(p[:, 0, c], np.interp(t, [0, 1, 3], tr[0].values[:, c]))
    np.testing.assert_array_equal(p[:, 1, 0], np.where(t < 1, 1.0, 2.0))
    with pytest.raises(ValueError, match=r"Expected `times` to have shape \(frames,\)"):
        bake_translations(clip, [[0.0]])


def test_bake_clip_keeps_names_skeleton_and_methods():
    base = _clip(2, seed=4)
    clip = Clip([base.tracks[0], base.tracks[1].with_method("squad")],
                [TranslationTrack("t0", [0, 1], [[0, 0, 0], [1, 1, 1]])], None, "take")
    out = bake_clip(clip, 25, method={"t0": "step"})
    assert out.names == ["t0", "t1"] and out.name == "take"
    assert [t.method for t in out.tracks] == ["step", "slerp"]
    times, s = bake(clip, 25, method={"t0": "step"})
    np.testing.assert_array_equal(out.shared_times(), times)
    np.testing.assert_allclose(out.track("t1").keys, s[:, 1], rtol=0, atol=1e-15)
    np.testing.assert_allclose(out.translation("t0").values, bake_translations(clip, times)[:, 0])


def test_resample_120_to_30_and_24_to_60():
    clip = _clip(4, seed=8)
    t120, s120 = bake(clip, 120, start=0.0, end=2.0)
    t30, s30 = resample(t120, s120, 30)
    np.testing.assert_array_equal(t30, np.arange(61) / 30)
    same_rotation(s30, s120[::4], 1e-12)  # every 4th frame, at the same times
    t24, s24 = bake(clip, 24, start=0.0, end=2.0)
    t60, s60 = resample(t24, s24, 60, method="slerp")
    for j in range(4):
        ref = Slerp(t24, Rotation.from_quat(s24[:, j]))(t60).as_quat()
        same_rotation(s60[:, j], ref, 1e-12)
    with pytest.raises(ValueError, match=r"Expected `samples` to have shape \(49, tracks, 4\)"):
        resample(t24, s24[1:], 60)
    with pytest.raises(ValueError, match=r"Expected `times` to be strictly increasing, got "):
        resample(t24[::-1], s24, 60)
    bad = s24.copy()
    bad[3, 1, 0] = np.nan
    with pytest.raises(ValueError, match=r"`samples` is not finite at frame 3, track 1"):
        resample(t24, bad, 60)

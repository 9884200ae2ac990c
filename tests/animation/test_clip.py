"""Tracks and clips: construction from every rotation form, and their input checks."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from quatkit.animation import Clip, Track, TranslationTrack
from tests.helpers import same_rotation

SEQS = ["xyz", "ZXY", "zyx", "XYZ", "ZYX", "zxz", "YXY", "z", "XY"]


def test_quaternion_keys_are_normalised_and_read_only():
    t = Track("a", [0, 1], [[0, 0, 0, 2], [0, 3, 0, 0]])
    np.testing.assert_allclose(t.keys, [[0, 0, 0, 1], [0, 1, 0, 0]], atol=0)
    assert t.times.dtype == np.float64 and t.keys.dtype == np.float64
    with pytest.raises(ValueError, match="read-only"):
        t.keys[0, 0] = 1.0


def test_float32_keys_are_stored_as_float64():
    q = Rotation.random(5, rng=1).as_quat().astype(np.float32)
    t = Track("a", np.arange(5, dtype=np.float32), q)
    assert t.keys.dtype == np.float64
    same_rotation(t.keys, q / np.linalg.norm(q.astype(np.float64), axis=1)[:, None], 1e-15)


@pytest.mark.parametrize("seq", SEQS)
@pytest.mark.parametrize("degrees", [True, False])
def test_from_euler_matches_scipy(seq, degrees):
    rng = np.random.default_rng(len(seq))
    scale = 180 if degrees else np.pi
    ang = rng.uniform(-scale, scale, (6, len(seq)))
    arg = ang[:, 0] if len(seq) == 1 else ang
    t = Track.from_euler("j", np.arange(6.0), seq, arg, degrees=degrees, method="squad")
    ref = Rotation.from_euler(seq, ang, degrees=degrees).as_quat()
    same_rotation(t.keys, ref, 1e-12)
    assert t.method == "squad"


@settings(max_examples=40, deadline=None)
@given(
    seq=st.sampled_from(["xyz", "XYZ", "zxy", "ZXY", "yzx", "ZXZ", "xyx", "YZY"]),
    angles=st.lists(
        st.tuples(*[st.floats(-720, 720, allow_nan=False)] * 3), min_size=1, max_size=5
    ),
)
def test_from_euler_property(seq, angles):
    t = Track.from_euler("j", np.arange(len(angles)), seq, angles, degrees=True)
    same_rotation(t.keys, Rotation.from_euler(seq, angles, degrees=True).as_quat(), 1e-12)


@pytest.mark.parametrize("degrees", [True, False])
def test_from_rotvec_matches_scipy(degrees):
    v = np.random.default_rng(3).normal(size=(7, 3)) * (90 if degrees else 1.5)
    t = Track.from_rotvec("j", np.linspace(0, 1, 7), v, degrees=degrees)
    same_rotation(t.keys, Rotation.from_rotvec(v, degrees=degrees).as_quat(), 1e-12)


def test_clip_constructors_agree():
    rng = np.random.default_rng(4)
    times = [np.sort(rng.uniform(0, 3, 4)), np.array([0.5, 2.5])]
    ang = [rng.uniform(-90, 90, (4, 3)), rng.uniform(-90, 90, (2, 3))]
    quats = [Rotation.from_euler("ZXY", a, degrees=True).as_quat() for a in ang]
    rvs = [Rotation.from_quat(q).as_rotvec() for q in quats]
    a = Clip.from_euler(["p", "q"], times, "ZXY", ang, degrees=True, method=["slerp", "step"])
    b = Clip.from_quaternions(["p", "q"], times, quats, method=["slerp", "step"])
    c = Clip.from_rotvec(["p", "q"], times, rvs, method=["slerp", "step"])
    for x, y, z in zip(a.tracks, b.tracks, c.tracks, strict=True):
        same_rotation(x.keys, y.keys, 1e-12)
        same_rotation(x.keys, z.keys, 1e-12)
        np.testing.assert_array_equal(x.times, y.times)
    assert [t.method for t in a.tracks] == ["slerp", "step"]
    assert a.names == ["p", "q"]
    assert a.start == min(times[0][0], 0.5) and a.end == max(times[0][-1], 2.5)


def test_from_samples_and_shared_times():
    s = Rotation.random(12, rng=5).as_quat().reshape(4, 3, 4)
    clip = Clip.from_samples(["a", "b", "c"], [0, 1, 2, 3], s, translations=np.zeros((4, 3, 3)))
    np.testing.assert_array_equal(clip.shared_times(), [0, 1, 2, 3])
    same_rotation(clip.track("b").keys, s[:, 1], 1e-15)
    assert len(clip.translations) == 3
    other = Clip([Track("a", [0, 1], s[:2, 0]), Track("b", [0, 2], s[:2, 1])])
    assert other.shared_times() is None


def test_select_keeps_order_and_translations():
    q = [[0, 0, 0, 1]]
    clip = Clip(
        [Track("a", [0], q), Track("b", [0], q), Track("c", [1], q)],
        [TranslationTrack("b", [0], [[1, 2, 3]])],
    )
    sub = clip.select(["c", "b"])
    assert sub.names == ["c", "b"]
    assert [t.name for t in sub.translations] == ["b"]


# --- bad input: every message pinned ---------------------------------------------------


def test_non_increasing_times_name_track_and_index():
    with pytest.raises(ValueError, match=r"Expected `times` of track 'arm' to be strictly "
            r"increasing, got times\[2\] = 0\.5 after times\[1\] = 0\.5\."):
        Track("arm", [0, 0.5, 0.5], [[0, 0, 0, 1]] * 3)
    with pytest.raises(ValueError, match=r"Expected `times` of track 'arm' to be strictly "
            r"increasing, got times\[1\] = 0\.2 after times\[0\] = 1"):
        Track("arm", [1, 0.2], [[0, 0, 0, 1]] * 2)


def test_nan_times_name_track_and_index():
    with pytest.raises(ValueError, match=r"Expected `times` of track 'leg' to be finite, got "
            r"times\[1\] = nan\."):
        Track("leg", [0, np.nan, 2], [[0, 0, 0, 1]] * 3)
    with pytest.raises(ValueError, match=r"Expected `times` of track 'leg' to be finite, got "
            r"times\[0\] = inf\."):
        TranslationTrack("leg", [np.inf], [[0, 0, 0]])


def test_key_shape_and_count_errors():
    with pytest.raises(ValueError, match=r"keys of track 'a' to have shape \(K, 4\), got \(2, 3\)"):
        Track("a", [0, 1], [[0, 0, 1]] * 2)
    with pytest.raises(ValueError, match=r"Expected 3 keys for track 'a' \(one per key time\), "
            r"got 2"):
        Track("a", [0, 1, 2], [[0, 0, 0, 1]] * 2)
    with pytest.raises(ValueError, match=r"key times of track 'a' to have shape \(K,\), got \(2, "
            r"1\)"):
        Track("a", [[0], [1]], [[0, 0, 0, 1]] * 2)
    with pytest.raises(ValueError, match=r"Expected track 'a' to have at least one key"):
        Track("a", [], np.zeros((0, 4)))
    with pytest.raises(TypeError, match=r"Expected `times of track 'a'` to be an array of real"):
        Track("a", ["x"], [[0, 0, 0, 1]])


def test_bad_key_values():
    with pytest.raises(ValueError, match=r"Key of track 'a' at index 1 is a zero-norm quaternion"):
        Track("a", [0, 1], [[0, 0, 0, 1], [0, 0, 0, 0]])
    with pytest.raises(ValueError, match=r"Keys of track 'a' at index 0 is not finite"):
        Track("a", [0], [[np.nan, 0, 0, 1]])


def test_method_and_tangent_errors():
    with pytest.raises(ValueError, match=r"method of track 'a' to be one of slerp, squad, nlerp, "
            r"step"):
        Track("a", [0], [[0, 0, 0, 1]], method="cubic")
    with pytest.raises(ValueError, match=r"Method 'cubicspline' of track 'a' needs tangents"):
        Track("a", [0], [[0, 0, 0, 1]], method="cubicspline")
    with pytest.raises(ValueError, match=r"only used by method 'cubicspline'"):
        Track("a", [0], [[0, 0, 0, 1]], tangents=np.zeros((1, 2, 4)))
    with pytest.raises(ValueError, match=r"tangents of track 'a' to have shape \(1, 2, 4\)"):
        Track("a", [0], [[0, 0, 0, 1]], method="cubicspline", tangents=np.zeros((1, 4)))
    with pytest.raises(ValueError, match=r"method of track 't' to be one of linear, step"):
        TranslationTrack("t", [0], [[0, 0, 0]], method="slerp")


def test_euler_and_rotvec_shape_errors():
    with pytest.raises(ValueError, match=r"angles of track 'a' to have shape \(K, 3\) for seq "
            r"'ZXY', got \(2, 2\)"):
        Track.from_euler("a", [0, 1], "ZXY", [[0, 0], [0, 0]])
    with pytest.raises(ValueError, match=r"rotation vectors of track 'a' to have shape \(K, 3\), "
            r"got \(2,\)"):
        Track.from_rotvec("a", [0, 1], [0, 0])


def test_clip_errors():
    q = [[0, 0, 0, 1]]
    with pytest.raises(ValueError, match=r"Duplicate track name 'a' in `tracks`"):
        Clip([Track("a", [0], q), Track("a", [1], q)])
    with pytest.raises(ValueError, match=r"at least one track"):
        Clip([])
    with pytest.raises(TypeError, match=r"Expected `tracks` to hold Track objects, got list at "
            r"index 0"):
        Clip([[0, 0, 0, 1]])
    clip = Clip([Track("a", [0], q), Track("b", [0], q)])
    with pytest.raises(ValueError, match=r"Unknown track name 'z' \(tracks: 'a', 'b'\)"):
        clip.track("z")
    with pytest.raises(ValueError, match=r"Unknown track name 'z'"):
        clip.select(["a", "z"])
    with pytest.raises(ValueError, match=r"Expected a track name to be a non-empty string"):
        Track("", [0], q)
    with pytest.raises(ValueError, match=r"got 2 names, 1 time arrays and 1 key arrays"):
        Clip.from_quaternions(["a", "b"], [[0]], [q])
    with pytest.raises(ValueError, match=r"Expected `samples` to have shape \(frames, tracks, 4\)"):
        Clip.from_samples(["a"], [0], np.zeros((1, 4)))
    with pytest.raises(ValueError, match=r"Expected 2 track names \(one per column of `samples`\)"):
        Clip.from_samples(["a"], [0], np.ones((1, 2, 4)))


@pytest.mark.parametrize(
    "module",
    ["clip", "bake", "jsonio", "csvio", "bvh", "_bvh_write", "gltf", "_gltf_write", "npzio"],
)
def test_docstring_examples_run(module):
    import doctest
    import importlib

    mod = importlib.import_module(f"quatkit.animation.{module}")
    res = doctest.testmod(mod, extraglobs={"np": np}, optionflags=doctest.ELLIPSIS)
    assert res.attempted > 0 and res.failed == 0


def test_package_examples_run():
    import doctest

    import quatkit.animation as anim

    res = doctest.testmod(anim, extraglobs={"np": np})
    assert res.attempted > 0 and res.failed == 0

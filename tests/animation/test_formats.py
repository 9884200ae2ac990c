"""Keyframe files: JSON schema, CSV, npz; round trips, every error, atomic writes."""

import json
import os

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from quatkit.animation import (
    Clip,
    ClipFileError,
    Joint,
    Track,
    TranslationTrack,
    infer_format,
    load,
    read_csv,
    read_json,
    read_npz,
    save,
    write_csv,
    write_json,
    write_npz,
)
from tests.helpers import same_rotation


def _clip(seed=0):
    rng = np.random.default_rng(seed)
    tracks = [
        Track("hips", np.sort(rng.uniform(0, 2, 5)), Rotation.random(5, rng=seed).as_quat()),
        Track("arm, left", [0.25, 1.0], Rotation.random(2, rng=seed + 1).as_quat(), "squad"),
        Track("100%", [0.0], [[0, 0, 0, 1]], "step"),
    ]
    g = rng.normal(size=(3, 2, 4))
    tracks.append(
        Track("spline", [0, 1, 2], Rotation.random(3, rng=seed + 2).as_quat(), "cubicspline", g)
    )
    trans = [TranslationTrack("hips", [0, 1, 3], rng.normal(size=(3, 3)))]
    skel = [Joint("hips", -1, (0, 1, 0), ("Xposition", "Zrotation")), Joint("arm, left", 0)]
    return Clip(tracks, trans, skel, name="walk")


def _same_clip(a: Clip, b: Clip, exact=True):
    assert a.names == b.names
    for x, y in zip(a.tracks, b.tracks, strict=True):
        assert x.method == y.method
        np.testing.assert_array_equal(x.times, y.times)
        if exact:
            np.testing.assert_array_equal(x.keys, y.keys)
        else:
            same_rotation(x.keys, y.keys, 1e-12)
        if x.tangents is not None and exact:
            np.testing.assert_array_equal(x.tangents, y.tangents)


@pytest.mark.parametrize("ext", ["json", "npz"])
def test_full_round_trip_is_exact(tmp_path, ext):
    clip = _clip()
    p = tmp_path / f"c.{ext}"
    save(p, clip)
    back = load(p)
    _same_clip(clip, back)
    assert back.name == "walk"
    np.testing.assert_array_equal(back.translations[0].values, clip.translations[0].values)
    assert [(j.name, j.parent, j.offset, j.channels) for j in back.skeleton] == [
        (j.name, j.parent, tuple(map(float, j.offset)), j.channels) for j in clip.skeleton
    ]


def test_csv_round_trip_quaternions_exact(tmp_path):
    clip = _clip()
    clip = Clip([t for t in clip.tracks if t.method != "cubicspline"])
    p = tmp_path / "c.csv"
    write_csv(p, clip)
    back = read_csv(p)
    assert back.names == clip.names  # names with commas and % survive quoting
    for x, y in zip(clip.tracks, back.tracks, strict=True):
        np.testing.assert_array_equal(x.times, y.times)
        np.testing.assert_array_equal(x.keys, y.keys)
    assert [t.method for t in back.tracks] == ["slerp"] * 3  # CSV stores no method


@pytest.mark.parametrize("seq", ["ZXY", "xyz", "ZYX"])
@pytest.mark.parametrize("degrees", [True, False])
def test_csv_euler_round_trip(tmp_path, seq, degrees):
    clip = Clip([Track("a", np.arange(6.0), Rotation.random(6, rng=7).as_quat())])
    p = tmp_path / "e.csv"
    write_csv(p, clip, euler=seq, degrees=degrees)
    header = p.read_text().splitlines()[0]
    unit = "_deg" if degrees else "_rad"
    assert header == "track,time," + ",".join(c + unit for c in seq)
    same_rotation(read_csv(p).track("a").keys, clip.track("a").keys, 1e-12)


def test_csv_euler_columns_follow_scipy(tmp_path):
    p = tmp_path / "e.csv"
    rows = [("arm", 0.0, 10, 20, 30), ("leg", 0.0, 0, 0, 0), ("arm", 0.5, -40, 80, 170)]
    p.write_text("track,time,Z_deg,X_deg,Y_deg\n\n" + "".join(
        f"{r[0]},{r[1]},{r[2]},{r[3]},{r[4]}\n" for r in rows
    ))
    clip = read_csv(p, method="nlerp")
    assert clip.names == ["arm", "leg"]
    arm = clip.track("arm")
    np.testing.assert_array_equal(arm.times, [0.0, 0.5])
    ref = Rotation.from_euler("ZXY", [[10, 20, 30], [-40, 80, 170]], degrees=True).as_quat()
    same_rotation(arm.keys, ref, 1e-12)
    assert arm.method == "nlerp"
    p.write_text("track,time,x_rad\nyaw,0,1.5\n")
    same_rotation(read_csv(p).track("yaw").keys[0], Rotation.from_euler("x", 1.5).as_quat(), 1e-15)


def test_json_euler_and_rotvec_forms(tmp_path):
    doc = {
        "format": "quatkit.clip",
        "version": 1,
        "tracks": [
            {"name": "e", "times": [0, 1], "method": "squad",
             "euler": {"seq": "yxz", "degrees": True, "angles": [[1, 2, 3], [40, 50, 60]]}},
            {"name": "r", "times": [0], "rotvec": {"values": [[0.1, 0.2, 0.3]]}},
            {"name": "q", "times": [2], "quaternions": [[0, 0, 0, 5]]},
        ],
    }
    p = tmp_path / "k.json"
    p.write_text(json.dumps(doc))
    clip = read_json(p)
    ref = Rotation.from_euler("yxz", [[1, 2, 3], [40, 50, 60]], degrees=True).as_quat()
    same_rotation(clip.track("e").keys, ref, 1e-12)
    same_rotation(clip.track("r").keys, Rotation.from_rotvec([[0.1, 0.2, 0.3]]).as_quat(), 1e-12)
    np.testing.assert_array_equal(clip.track("q").keys, [[0, 0, 0, 1]])
    assert clip.track("e").method == "squad" and clip.end == 2.0


def _json_error(tmp_path, doc, pattern):
    p = tmp_path / "bad.json"
    p.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    with pytest.raises(ClipFileError, match=pattern):
        read_json(p)
    return p


def test_json_errors(tmp_path):
    base = {"format": "quatkit.clip", "version": 1}
    tr = {"name": "arm", "times": [0, 1], "quaternions": [[0, 0, 0, 1]] * 2}
    _json_error(tmp_path, '{"format": ', r"bad\.json: line 1: not valid JSON")
    _json_error(tmp_path, [], r"expected a JSON object at the top, got list")
    _json_error(tmp_path, {"version": 1}, r"expected 'format': 'quatkit.clip', got None")
    _json_error(tmp_path, {**base, "version": 2}, r"schema version 2 is newer than this quatkit "
        r"reads \(1\)")
    _json_error(tmp_path, {**base, "version": "1"}, r"'version' to be a positive integer, got '1'")
    _json_error(tmp_path, {**base, "trakcs": []}, r"top level: unknown key 'trakcs'")
    _json_error(
        tmp_path, {**base, "tracks": [{**tr, "times": [0, 0]}]},
        r"bad\.json: tracks\[0\] \('arm'\): Expected `times` of track 'arm' to be strictly "
        r"increasing, got times\[1\] = 0\.0 after times\[0\] = 0\.0\.",
    )
    _json_error(
        tmp_path, {**base, "tracks": [tr, {**tr, "name": "leg", "times": [0, "NaN"]}]},
        r"tracks\[1\] \('leg'\): Expected `times` of track 'leg' to be finite, got "
        r"times\[1\] = nan\.",
    )
    _json_error(tmp_path, {**base, "tracks": [{"name": "a", "times": [0]}]},
                r"tracks\[0\] \('a'\): expected exactly one of 'quaternions', 'euler', 'rotvec'")
    _json_error(tmp_path, {**base, "tracks": [{**tr, "colour": 1}]},
                r"tracks\[0\]: unknown key 'colour'")
    _json_error(tmp_path, {**base, "tracks": [{"name": "a", "quaternions": [[0, 0, 0, 1]]}]},
                r"tracks\[0\] \('a'\): missing key 'times'")
    _json_error(tmp_path, {**base, "tracks": [tr, tr]}, r"Duplicate track name 'arm'")
    _json_error(tmp_path, {**base, "tracks": "arm"}, r"'tracks': expected a list, got str")
    _json_error(
        tmp_path, {**base, "tracks": [{"name": "e", "times": [0], "euler": {"seq": "ZXY"}}]},
        r"tracks\[0\] \('e'\): 'euler' needs 'seq' and 'angles'",
    )
    _json_error(
        tmp_path, {**base, "tracks": [tr], "skeleton": [{"name": "a", "parent": 0}]},
        r"skeleton\[0\] \('a'\): 'parent' must be -1 or the index of an earlier joint, got 0",
    )
    _json_error(
        tmp_path, {**base, "tracks": [tr], "skeleton": [{"name": "a", "channels": ["Wrotation"]}]},
        r"skeleton\[0\] \('a'\): joint: unknown channel 'Wrotation'",
    )
    _json_error(tmp_path, {**base, "translations": [{"name": "t", "times": [0]}]},
                r"translations\[0\] \('t'\): missing key 'values'")


def _csv_error(tmp_path, text, pattern):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(ClipFileError, match=pattern):
        read_csv(p)


def test_csv_errors(tmp_path):
    h = "track,time,x,y,z,w\n"
    _csv_error(tmp_path, "", r"bad\.csv: the file is empty")
    _csv_error(tmp_path, h, r"bad\.csv: no keyframe rows after the header")
    _csv_error(tmp_path, "name,t,x,y,z,w\n", r"bad\.csv: line 1: expected a header "
        r"'track,time,x,y,z,w'")
    _csv_error(tmp_path, "track,time,Z_deg,X_rad\n", r"line 1: Euler columns must share one unit")
    _csv_error(tmp_path, "track,time,Z_deg,x_deg\n", r"line 1: Euler columns must be all intrinsic")
    _csv_error(tmp_path, h + "a,0,0,0,0,1\na,1,0,0,1\n",
               r"bad\.csv: line 3: expected 6 columns \(track,time,x,y,z,w\), got 5")
    _csv_error(tmp_path, h + "a,0,0,0,0,1,7\n", r"line 2: expected 6 columns")
    _csv_error(tmp_path, h + "a,0,0,zero,0,1\n", r"line 2: column 'y': 'zero' is not a number")
    _csv_error(tmp_path, h + "a,nan,0,0,0,1\n", r"line 2: column 'time': 'nan' is not finite")
    _csv_error(tmp_path, h + "a,0,0,0,0,1\nb,0,0,0,0,1\na,0,0,0,0,1\n",
               r"line 4: key times of track 'a' must be strictly increasing: 0\.0 follows 0\.0 "
               r"\(line 2\)")
    _csv_error(tmp_path, h + "a,0,0,0,0,0\n", r"line 2: track 'a': the key is a zero-norm")
    _csv_error(tmp_path, h + ",0,0,0,0,1\n", r"line 2: empty track name")
    _csv_error(tmp_path, "track,time,Z_deg,Z_deg\nj,0,1,2\n",
               r"bad\.csv: Expected consecutive axes of `seq` to differ")


def test_npz_errors(tmp_path):
    p = tmp_path / "bad.npz"
    p.write_bytes(b"PK\x03\x04 not really a zip")
    with pytest.raises(ClipFileError, match=r"bad\.npz: not a valid \.npz archive"):
        read_npz(p)
    np.savez(p, data=np.zeros(3))
    with pytest.raises(ClipFileError, match=r"not a quatkit clip archive"):
        read_npz(p)
    one = dict(format="quatkit.clip", version=1, names=np.array(["a"]), methods=np.array(["slerp"]))
    np.savez(p, **one, times=np.array([0.0, 0.0]), samples=np.tile([0, 0, 0, 1.0], (2, 1, 1)))
    with pytest.raises(ClipFileError, match=r"track 0: Expected `times` of track 'a' to be stri"):
        read_npz(p)
    packed = dict(key_offsets=np.array([0, 5]), key_times=np.arange(2.0), keys=np.zeros((2, 4)))
    np.savez(p, **one, **packed)
    with pytest.raises(ClipFileError, match=r"entries 'key_offsets', 'key_times' and 'keys' do "
            r"not fit"):
        read_npz(p)


def test_npz_baked_layout_is_plain_arrays(tmp_path):
    s = Rotation.random(6, rng=2).as_quat().reshape(3, 2, 4)
    clip = Clip.from_samples(["a", "b"], [0, 0.5, 1], s)
    p = tmp_path / "b.npz"
    write_npz(p, clip)
    with np.load(p, allow_pickle=False) as z:
        np.testing.assert_array_equal(z["samples"], clip_samples(clip))
        np.testing.assert_array_equal(z["times"], [0, 0.5, 1])
        assert z["names"].tolist() == ["a", "b"]


def clip_samples(clip):
    return np.stack([t.keys for t in clip.tracks], axis=1)


def test_format_inference():
    assert infer_format("a/b.GLB") == "glb"
    assert infer_format("x.dat", "csv") == "csv"
    with pytest.raises(ValueError, match=r"Cannot tell the format of 'x\.dat' from its extension "
            r"'\.dat'"):
        infer_format("x.dat")
    with pytest.raises(ValueError, match=r"Unknown format 'fbx'"):
        infer_format("x.json", "fbx")
    with pytest.raises(TypeError, match=r"Expected `clip` to be a Clip, got list"):
        save("x.json", [])


@pytest.mark.parametrize("ext", ["json", "csv", "npz", "gltf", "glb", "bvh"])
def test_failed_write_leaves_no_partial_file(tmp_path, ext, monkeypatch):
    clip = Clip([Track("a", [0, 1], [[0, 0, 0, 1], [0, 0, 1, 0]])])
    p = tmp_path / f"out.{ext}"
    p.write_bytes(b"previous")
    import quatkit.animation._io as io_mod

    real = io_mod.os.replace

    def boom(src, dst):
        assert os.path.exists(src)  # something was written to the temporary file
        raise OSError("disk full")

    monkeypatch.setattr(io_mod.os, "replace", boom)
    with pytest.raises(OSError, match="disk full"):
        save(p, clip, fps=10)
    monkeypatch.setattr(io_mod.os, "replace", real)
    assert p.read_bytes() == b"previous"
    assert sorted(os.listdir(tmp_path)) == [f"out.{ext}"]


def test_write_error_midway_removes_temp(tmp_path):
    clip = Clip([Track("a", [0, 1], [[0, 0, 0, 1], [0, 0, 1, 0]], method="squad")])
    with pytest.raises(ValueError, match=r"Track 'a' uses 'squad', which a glTF sampler cannot "
            r"store"):
        save(tmp_path / "x.glb", clip)
    assert os.listdir(tmp_path) == []


def test_written_files_have_normal_permissions(tmp_path):
    p = tmp_path / "c.json"
    write_json(p, _clip())
    mask = os.umask(0)
    os.umask(mask)
    assert os.stat(p).st_mode & 0o777 == 0o666 & ~mask

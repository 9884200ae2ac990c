"""BVH: channel order and units, Frame Time, positions, malformed files, writing."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import quatkit as qk
from quatkit.animation import (
    Clip,
    ClipFileError,
    Track,
    TranslationTrack,
    bake_clip,
    read_bvh,
    write_bvh,
)
from tests import naive
from tests.helpers import same_rotation

HIER = """HIERARCHY
ROOT Hips
{
  OFFSET 1.0 2.0 3.0
  CHANNELS 6 Xposition Zposition Yposition Zrotation Xrotation Yrotation
  JOINT Left Leg {
    OFFSET 0 -1 0
    CHANNELS 3 Yrotation Xrotation Zrotation
    JOINT Foot
    {
      OFFSET 0 -2 0
      CHANNELS 2 Xrotation Zposition
      End Site
      {
        OFFSET 0 0 1
      }
    }
  }
  JOINT Head
  {
    OFFSET 0 1 0
    CHANNELS 3 Xrotation Yrotation Zrotation
    End Site
    {
      OFFSET 0 0.5 0
    }
  }
}
"""
NCH = 6 + 3 + 2 + 3


def _file(tmp_path, frames, dt=0.04, hier=HIER, name="m.bvh", newline="\n"):
    rows = "\n".join(" ".join(f"{v:.6f}" for v in r) for r in frames)
    text = hier + f"MOTION\nFrames: {len(frames)}\nFrame Time: {dt}\n{rows}\n"
    p = tmp_path / name
    p.write_bytes(text.replace("\n", newline).encode())
    return p


def _frames(n=5, seed=0):
    return np.round(np.random.default_rng(seed).uniform(-170, 170, (n, NCH)), 6)


@pytest.mark.parametrize("newline", ["\n", "\r\n"])
def test_channels_in_file_order_intrinsic_degrees(tmp_path, newline):
    f = _frames()
    clip = read_bvh(_file(tmp_path, f, newline=newline))
    assert clip.names == ["Hips", "Left Leg", "Foot", "Head"]
    cases = {"Hips": ("ZXY", f[:, 3:6]), "Left Leg": ("YXZ", f[:, 6:9]),
             "Head": ("XYZ", f[:, 11:14])}
    for name, (seq, ang) in cases.items():
        keys = clip.track(name).keys
        same_rotation(keys, Rotation.from_euler(seq, ang, degrees=True).as_quat(), 1e-12)
        # second opinion: elementary matrices multiplied in file order
        for q, a in zip(keys, ang, strict=True):
            np.testing.assert_allclose(qk.to_matrix(q), naive.bvh_matrix(seq, a), atol=1e-12)
    foot = clip.track("Foot").keys
    same_rotation(foot, Rotation.from_euler("X", f[:, 9:10], degrees=True).as_quat(), 1e-12)


def test_frame_time_and_positions(tmp_path):
    f = _frames(7)
    clip = read_bvh(_file(tmp_path, f, dt=0.0083333))
    np.testing.assert_array_equal(clip.track("Hips").times, np.arange(7) * 0.0083333)
    hips = clip.translation("Hips").values
    np.testing.assert_array_equal(hips, f[:, [0, 2, 1]])  # file order X, Z, Y
    foot = clip.translation("Foot").values
    np.testing.assert_array_equal(foot[:, :2], np.tile([0.0, -2.0], (7, 1)))  # from OFFSET
    np.testing.assert_array_equal(foot[:, 2], f[:, 10])
    assert clip.translation("Head") is None
    sk = {j.name: j for j in clip.skeleton}
    assert sk["Foot"].parent == 1 and sk["Head"].parent == 0 and sk["Hips"].parent == -1
    assert sk["Foot"].end_site == (0.0, 0.0, 1.0) and sk["Left Leg"].end_site is None
    assert sk["Hips"].offset == (1.0, 2.0, 3.0)


def test_round_trip_keeps_hierarchy_and_rotations(tmp_path):
    src = _file(tmp_path, _frames(6))
    before = src.read_bytes()
    clip = read_bvh(src)
    out = tmp_path / "out.bvh"
    write_bvh(out, clip)
    assert src.read_bytes() == before  # the input is never modified
    back = read_bvh(out)
    assert [(j.name, j.parent, j.channels) for j in back.skeleton] == [
        ("Hips", -1, clip.skeleton[0].channels),
        ("Left Leg", 0, ("Yrotation", "Xrotation", "Zrotation")),
        # a joint with fewer than three rotation channels is completed to three
        ("Foot", 1, ("Zposition", "Xrotation", "Zrotation", "Yrotation")),
        ("Head", 0, ("Xrotation", "Yrotation", "Zrotation")),
    ]
    for a, b in zip(clip.tracks, back.tracks, strict=True):
        same_rotation(a.keys, b.keys, 1e-9)  # 10 significant digits in the file
        np.testing.assert_allclose(b.times, a.times, rtol=1e-15, atol=1e-15)
    np.testing.assert_allclose(back.translation("Hips").values, clip.translation("Hips").values)


def test_write_without_skeleton_resamples(tmp_path):
    q = Rotation.random(3, rng=3).as_quat()
    clip = Clip(
        [Track("root", [0, 0.5, 1], q), Track("arm", [0, 1], q[:2])],
        [TranslationTrack("root", [0, 1], [[0, 0, 0], [1, 2, 3]])],
    )
    p = tmp_path / "s.bvh"
    with pytest.raises(ValueError, match=r"BVH stores all joints at one fixed frame rate: pass "
            r"`fps`"):
        write_bvh(p, clip)
    write_bvh(p, clip, fps=20)
    text = p.read_text()
    assert "Frame Time: 0.05\n" in text and "Frames: 21\n" in text
    back = read_bvh(p)
    assert [(j.name, j.parent) for j in back.skeleton] == [("root", -1), ("arm", 0)]
    baked = bake_clip(clip, 20)
    for name in ("root", "arm"):
        same_rotation(back.track(name).keys, baked.track(name).keys, 1e-9)
    np.testing.assert_allclose(back.translation("root").values[10], [0.5, 1, 1.5], atol=1e-9)


def _bad(tmp_path, text, pattern):
    p = tmp_path / "bad.bvh"
    p.write_text(text)
    with pytest.raises(ClipFileError, match=pattern):
        read_bvh(p)


ONE = "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n}\n"


def test_malformed_hierarchy(tmp_path):
    m = "MOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0\n"
    _bad(tmp_path, "", r"bad\.bvh: unexpected end of file, expected HIERARCHY")
    _bad(tmp_path, "HIERACHY\n", r"bad\.bvh: line 1: expected HIERARCHY, got 'HIERACHY'")
    _bad(tmp_path, "HIERARCHY\nROOT A\nOFFSET 0 0 0\n", r"line 3: expected '\{' after joint 'A'")
    _bad(tmp_path, ONE.replace("Xrotation", "Xrot"), r"line 5: joint 'A': unknown channel 'Xrot'")
    _bad(tmp_path, ONE.replace("CHANNELS 3", "CHANNELS 4"),
         r"line 5: CHANNELS of joint 'A' must be a count followed by that many names")
    _bad(tmp_path, ONE.replace("Yrotation", "Zrotation"),
         r"line 5: joint 'A': channel 'Zrotation' is listed twice")
    _bad(tmp_path, ONE.replace("OFFSET 0 0 0", "OFFSET 0 0"), r"line 4: OFFSET of joint 'A' "
        r"needs 3")
    _bad(tmp_path, ONE.replace("OFFSET 0 0 0\n", ""), r"joint 'A' \(line 2\) has no OFFSET")
    _bad(tmp_path, ONE[:-2], r"unexpected end of file, expected '\}' closing joint 'A' \(opened "
        r"on line 2\)")
    _bad(tmp_path, ONE.replace("}\n", "SCALE 1\n}\n"), r"line 6: unexpected 'SCALE 1' in joint 'A'")
    _bad(tmp_path, "HIERARCHY\nMOTION\n", r"no ROOT joint in the HIERARCHY")
    two = ONE.replace("}\n", "JOINT A\n{\nOFFSET 0 0 0\n}\n}\n")
    _bad(tmp_path, two + m, r"joint name 'A' appears twice")
    _bad(tmp_path, ONE.replace("}\n", "End Site\n{\nOFFSET 0 1\n}\n}\n"),
         r"line 8: End Site OFFSET of joint 'A' needs 3 numbers, got 2")


def test_malformed_motion(tmp_path):
    _bad(tmp_path, ONE + "MOTION\nFrames: 3\nFrame Time: 0.1\n0 0 0\n1 1 1\n",
         r"'Frames: 3' but the file holds 2 frame line\(s\)")
    _bad(tmp_path, ONE + "MOTION\nFrames: 999999999999\nFrame Time: 0.1\n0 0 0\n",
         r"'Frames: 999999999999' but the file holds 1 frame line")
    _bad(tmp_path, ONE + "MOTION\nFrames: 2\nFrame Time: 0.1\n0 0 0\n1 1\n",
         r"line 11: frame 1 has 2 values, the HIERARCHY declares 3 channels")
    _bad(tmp_path, ONE + "MOTION\nFrames: 1\nFrame Time: 0.1\n0 x 0\n",
         r"line 10: frame 0: 'x' is not a number")
    _bad(tmp_path, ONE + "MOTION\nFrames: 1\nFrame Time: 0.1\n0 nan 0\n",
         r"line 10: frame 0, channel 1 is not finite")
    _bad(tmp_path, ONE + "MOTION\nFrames: 1\nFrame Time: 0\n0 0 0\n",
         r"line 9: expected a positive Frame Time, got '0'")
    _bad(tmp_path, ONE + "MOTION\nFrames: none\nFrame Time: 0.1\n0 0 0\n",
         r"line 8: expected a positive frame count, got 'none'")
    _bad(tmp_path, ONE + "MOTION\nFrame Time: 0.1\n", r"line 8: expected 'Frames: N'")


def test_bvh_write_needs_even_frames(tmp_path):
    clip = Clip([Track("a", [0, 0.1, 0.3], [[0, 0, 0, 1]] * 3)])
    with pytest.raises(ValueError, match=r"BVH needs evenly spaced frames"):
        write_bvh(tmp_path / "x.bvh", clip)
    assert not (tmp_path / "x.bvh").exists()

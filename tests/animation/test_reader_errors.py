"""The clip readers (NPZ, JSON, glTF/GLB, BVH, CSV) and baking refuse damaged or huge
input with their own one-line error (pinned here) before allocating what a header claims,
and read what is valid but unusual."""

import json
import struct
import zipfile

import numpy as np
import pytest

import quatkit.animation as an


def test_clip_npz_checked_before_allocating(tmp_path):
    clip = an.Clip([an.Track("a", [0, 1], [[0, 0, 0, 1], [0, 0, 1, 0]])])
    p = tmp_path / "c.npz"
    an.write_npz(p, clip)
    z = dict(np.load(p))
    z["samples"] = np.zeros(0)  # replaced below by a lying header
    with zipfile.ZipFile(p, "w") as w:
        for k, v in z.items():
            raw = _npy_bytes(v)
            if k == "samples":
                raw = raw.replace(b"'shape': (0,)", b"'shape': (10000000000,)", 1)
            w.writestr(k + ".npy", raw)
    with pytest.raises(an.ClipFileError, match=r"header claims shape \(10000000000,\)"):
        an.read_npz(p)
    an.write_npz(p, clip)
    z = dict(np.load(p))
    z["names"] = np.arange(1.0)
    np.savez(p, **z)
    with pytest.raises(an.ClipFileError, match=r"entry 'names' holds float64, expected strings"):
        an.read_npz(p)
    z["names"], z["version"] = np.array(["a"]), np.array([1, 1])
    np.savez(p, **z)
    with pytest.raises(an.ClipFileError, match=r"entry 'version' holds 2 values, expected one"):
        an.read_npz(p)


def _npy_bytes(a):
    import io

    buf = io.BytesIO()
    np.save(buf, a)
    return buf.getvalue()


# --- JSON and glTF ---------------------------------------------------------------------


def _clip_doc():
    return {"format": "quatkit.clip", "version": 1,
            "tracks": [{"name": "a", "times": [0, 1], "quats": [[0, 0, 0, 1], [0, 0, 1, 0]]}]}


def test_json_depth_and_huge_numbers(tmp_path):
    p = tmp_path / "c.json"
    p.write_text("[" * 100000 + "]" * 100000)
    with pytest.raises(an.ClipFileError, match=r"nested 100000 levels deep; at most 64"):
        an.read_json(p)
    doc = json.dumps(_clip_doc()).replace('"times": [0, 1]', '"times": [0, 1' + "0" * 400 + "]")
    p.write_text(doc)
    with pytest.raises(an.ClipFileError, match=r"c\.json"):
        an.read_json(p)


def _gltf(tmp_path, edit=None):
    clip = an.Clip([an.Track("a", [0, 1], [[0, 0, 0, 1], [0, 0, 1, 0]])])
    p = tmp_path / "a.gltf"
    an.write_gltf(p, clip)
    if edit:
        doc = json.loads(p.read_text())
        edit(doc)
        p.write_text(json.dumps(doc))
    return p


@pytest.mark.parametrize("edit, pattern", [
    (lambda d: d.update(asset="x"), r"'asset' must be an object"),
    (lambda d: d.update(animations={}), r"'animations' must be a JSON array, got dict"),
    (lambda d: d["accessors"].__setitem__(0, [1]), r"accessor 0 must be a JSON object, got list"),
    (lambda d: d["bufferViews"][0].update(byteLength="9"), r"bufferView 0: 'byteLength' must be "
     r"integer, got \"9\""),
    (lambda d: d["animations"][0]["channels"][0].update(target=3),
     r"animation 0 channel 0: 'target' must be dict, got 3"),
    (lambda d: d["nodes"][0].update(children=[True]), r"node 0: 'children' must hold node indices"),
    (lambda d: d["nodes"][0].update(translation=[1, 2]), r"node 0 translation must hold 3 numbers"),
])  # fmt: skip
def test_gltf_wrong_json_types(tmp_path, edit, pattern):
    with pytest.raises(an.ClipFileError, match=pattern):
        an.read_gltf(_gltf(tmp_path, edit))


def test_gltf_node_that_is_its_own_child_reads(tmp_path):
    p = _gltf(tmp_path, lambda d: d["nodes"][0].update(children=[0]))
    assert an.read_gltf(p).names == ["a"]


def test_glb_left_over_bytes(tmp_path):
    clip = an.Clip([an.Track("a", [0, 1], [[0, 0, 0, 1], [0, 0, 1, 0]])])
    p = tmp_path / "a.glb"
    an.write_gltf(p, clip, binary=True)
    p.write_bytes(p.read_bytes() + b"\0" * 8)
    with pytest.raises(an.ClipFileError, match=r"GLB header claims \d+ bytes, the file holds"):
        an.read_gltf(p)
    data = p.read_bytes()[:-8]
    # 4 bytes cannot be a chunk (its header alone takes 8), even when the length counts them
    p.write_bytes(data[:8] + struct.pack("<I", len(data) + 4) + data[12:] + b"\0" * 4)
    with pytest.raises(an.ClipFileError, match=r"GLB file has 4 bytes after its last chunk"):
        an.read_gltf(p)


# --- BVH, CSV, bake --------------------------------------------------------------------


def test_bvh_deep_hierarchy_reads_without_recursion(tmp_path):
    n = 5000
    body = "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n"
    body += "".join(f"JOINT j{i}\n{{\nOFFSET 0 1 0\nCHANNELS 1 Zrotation\n" for i in range(n))
    body += "End Site\n{\nOFFSET 0 1 0\n}\n" + "}\n" * (n + 1)
    body += "MOTION\nFrames: 1\nFrame Time: 0.1\n" + "0 " * (n + 3) + "\n"
    (tmp_path / "d.bvh").write_text(body)
    clip = an.read_bvh(tmp_path / "d.bvh")
    assert len(clip.skeleton) == n + 1 and clip.skeleton[-1].parent == n - 1


def test_csv_any_line_ending_and_long_fields(tmp_path):
    p = tmp_path / "c.csv"
    p.write_bytes(b"track,time,x,y,z,w\ra,0,0,0,0,1\ra,1,0,0,1,0\r")
    assert an.read_csv(p).track("a").keys.shape == (2, 4)
    p.write_bytes(b"track,time,x,y,z,w\na," + b"1" * 200000 + b",0,0,0,1\n")
    with pytest.raises(an.ClipFileError, match=r"line 2: not readable as CSV \(field larger"):
        an.read_csv(p)


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")
def test_bake_refuses_huge_grids_before_making_frame_times():
    clip = an.Clip([an.Track("a", [0, 1e7], [[0, 0, 0, 1], [0, 0, 1, 0]])])
    with pytest.raises(ValueError, match=r"would be 3e\+08 samples; at most 33554432"):
        an.bake_clip(clip, 30.0)
    clip = an.Clip([an.Track("a", [-1e308, 1e308], [[0, 0, 0, 1], [0, 0, 1, 0]])])
    with pytest.raises(ValueError, match=r"would be inf samples"):
        an.bake_clip(clip, 30.0)

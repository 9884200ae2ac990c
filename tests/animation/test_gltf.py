"""glTF 2.0: reading every sampler kind and accessor layout, writing, validation."""

import base64
import json
import os
import struct
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from quatkit.animation import (
    Clip,
    ClipFileError,
    Joint,
    Track,
    TranslationTrack,
    bake,
    bake_clip,
    bake_translations,
    read_gltf,
    write_gltf,
)
from tests import naive
from tests.helpers import same_rotation, validate


class Doc:
    """A hand-made glTF document (independent of quatkit's writer)."""

    def __init__(self):
        self.bin = bytearray()
        self.doc = {"asset": {"version": "2.0"}, "nodes": [], "accessors": [],
                    "bufferViews": [], "animations": [{"channels": [], "samplers": []}]}

    def view(self, raw: bytes, stride=None) -> int:
        while len(self.bin) % 4:
            self.bin.append(0)
        bv = {"buffer": 0, "byteOffset": len(self.bin), "byteLength": len(raw)}
        if stride:
            bv["byteStride"] = stride
        self.bin += raw
        self.doc["bufferViews"].append(bv)
        return len(self.doc["bufferViews"]) - 1

    def accessor(self, a, kind, ctype=5126, normalized=False, stride=None, **extra) -> int:
        a = np.asarray(a)
        if stride:  # interleave padding after each element
            elem = a.reshape(len(a), -1)
            pad = np.zeros((len(a), stride - elem.nbytes // len(a)), np.uint8)
            raw = np.concatenate([elem.view(np.uint8).reshape(len(a), -1), pad], axis=1).tobytes()
        else:
            raw = a.tobytes()
        acc = {"bufferView": self.view(raw, stride), "componentType": ctype,
               "count": len(a), "type": kind, **extra}
        if normalized:
            acc["normalized"] = True
        self.doc["accessors"].append(acc)
        return len(self.doc["accessors"]) - 1

    def channel(self, node_name, path, times, out, interp="LINEAR", **kw):
        nodes = self.doc["nodes"]
        names = [n.get("name") for n in nodes]
        if node_name not in names:
            nodes.append({"name": node_name})
            names.append(node_name)
        anim = self.doc["animations"][0]
        t = np.asarray(times, np.float32)
        inp = self.accessor(t, "SCALAR", min=[float(t.min())], max=[float(t.max())])
        kind = "VEC4" if path == "rotation" else "VEC3"
        outp = out if isinstance(out, int) else self.accessor(out, kind, **kw)
        anim["samplers"].append({"input": inp, "output": outp, "interpolation": interp})
        anim["channels"].append({"sampler": len(anim["samplers"]) - 1,
                                 "target": {"node": names.index(node_name), "path": path}})

    def write(self, path: Path, mode="gltf") -> Path:
        doc = json.loads(json.dumps(self.doc))
        data = bytes(self.bin)
        if mode == "glb":
            doc["buffers"] = [{"byteLength": len(data)}]
            js = json.dumps(doc).encode()
            js += b" " * (-len(js) % 4)
            data += b"\0" * (-len(data) % 4)
            body = struct.pack("<II", len(js), 0x4E4F534A) + js
            body += struct.pack("<II", len(data), 0x004E4942) + data
            path.write_bytes(struct.pack("<III", 0x46546C67, 2, 12 + len(body)) + body)
            return path
        if mode == "bin":
            (path.parent / "data file.bin").write_bytes(data)
            doc["buffers"] = [{"byteLength": len(data), "uri": "data%20file.bin"}]
        else:
            uri = "data:application/octet-stream;base64," + base64.b64encode(data).decode()
            doc["buffers"] = [{"byteLength": len(data), "uri": uri}]
        path.write_text(json.dumps(doc))
        return path


def _quats(n, seed):
    return Rotation.random(n, rng=seed).as_quat().astype(np.float32)


@pytest.mark.parametrize("mode", ["gltf", "glb", "bin"])
def test_read_linear_step_cubic_and_translation(tmp_path, mode):
    d = Doc()
    q1, q2 = _quats(4, 1), _quats(3, 2)
    d.channel("arm", "rotation", [0, 0.5, 1, 2], q1)
    d.channel("leg", "rotation", [0.25, 1, 3], q2, "STEP")
    cub = np.random.default_rng(0).normal(size=(3, 3, 4)).astype(np.float32)
    cub[:, 1] = _quats(3, 3)
    d.channel("head", "rotation", [0, 1, 1.5], cub.reshape(-1, 4), "CUBICSPLINE")
    pos = np.arange(6, dtype=np.float32).reshape(2, 3)
    d.channel("arm", "translation", [0, 4], pos)
    d.channel("arm", "scale", [0, 1], np.ones((2, 3), np.float32))  # ignored
    clip = read_gltf(d.write(tmp_path / f"a.{'glb' if mode == 'glb' else 'gltf'}", mode))
    assert clip.names == ["arm", "leg", "head"]
    assert [t.method for t in clip.tracks] == ["slerp", "step", "cubicspline"]
    np.testing.assert_array_equal(clip.track("arm").times, np.float32([0, 0.5, 1, 2]))
    same_rotation(clip.track("arm").keys, q1, 1e-7)
    same_rotation(clip.track("leg").keys, q2, 1e-7)
    head = clip.track("head")
    np.testing.assert_allclose(head.tangents[:, 0], cub[:, 0])
    np.testing.assert_allclose(head.tangents[:, 1], cub[:, 2])
    np.testing.assert_array_equal(clip.translation("arm").values, pos)
    assert clip.start == 0 and clip.end == 4
    assert {j.name for j in clip.skeleton} == {"arm", "leg", "head"}


def test_normalized_ints_strides_and_sparse(tmp_path):
    d = Doc()
    q = _quats(5, 4)
    s16 = np.round(q * 32767).astype(np.int16)
    d.channel("a", "rotation", np.arange(5), s16, ctype=5122, normalized=True)
    s8 = np.round(q * 127).astype(np.int8)
    d.channel("b", "rotation", np.arange(5), s8, ctype=5120, normalized=True, stride=8)
    d.channel("c", "rotation", np.arange(5), q, stride=20)
    # sparse: the base data is q, elements 1 and 3 replaced
    rep = _quats(2, 5)
    idx = d.view(np.array([1, 3], np.uint16).tobytes())
    val = d.view(rep.tobytes())
    base = d.accessor(q, "VEC4", sparse={"count": 2, "indices": {"bufferView": idx,
                      "componentType": 5123}, "values": {"bufferView": val}})
    d.channel("d", "rotation", np.arange(5), base)
    clip = read_gltf(d.write(tmp_path / "n.gltf"))
    def unit(a):
        return a / np.linalg.norm(a, axis=1, keepdims=True)

    same_rotation(clip.track("a").keys, unit(s16 / 32767), 1e-12)
    same_rotation(clip.track("b").keys, unit(np.maximum(s8 / 127, -1)), 1e-12)
    same_rotation(clip.track("a").keys, q, 1e-4)
    same_rotation(clip.track("c").keys, q, 1e-7)
    expect = q.copy()
    expect[[1, 3]] = rep
    same_rotation(clip.track("d").keys, expect, 1e-7)


def test_cubicspline_bakes_by_the_hermite_rule(tmp_path):
    rng = np.random.default_rng(7)
    times = np.array([0.0, 0.4, 1.0, 1.7])
    vals = Rotation.random(4, rng=8).as_quat()
    tang = rng.normal(scale=0.5, size=(4, 2, 4))
    pos, ptang = rng.normal(size=(4, 3)), rng.normal(size=(4, 2, 3))
    clip = Clip(
        [Track("r", times, vals, "cubicspline", tang)],
        [TranslationTrack("r", times, pos, "cubicspline", ptang)],
    )
    t, s = bake(clip, fps=30, start=-0.2, end=2.0)
    p = bake_translations(clip, t)
    for i, ti in enumerate(t):
        ref = naive.gltf_cubic(times, clip.track("r").keys, tang[:, 0], tang[:, 1], ti)
        np.testing.assert_allclose(s[i, 0], ref, atol=1e-12)
        refp = naive.gltf_cubic(times, pos, ptang[:, 0], ptang[:, 1], ti, rotation=False)
        np.testing.assert_allclose(p[i, 0], refp, atol=1e-12)


def _bad(tmp_path, d: Doc, pattern, mode="gltf", edit=None):
    p = d.write(tmp_path / ("bad.glb" if mode == "glb" else "bad.gltf"), mode)
    if edit:
        doc = json.loads(p.read_text())
        edit(doc)
        p.write_text(json.dumps(doc))
    with pytest.raises(ClipFileError, match=pattern):
        read_gltf(p)


def _one(n=3, **kw):
    d = Doc()
    d.channel("arm", "rotation", np.arange(n), _quats(n, 0), **kw)
    return d


def test_accessor_and_buffer_errors(tmp_path):
    def count(doc):
        doc["accessors"][1]["count"] = 50

    _bad(tmp_path, _one(), r"bad\.gltf: accessor 1 \(output of channel 0 of animation 0, track "
         r"'arm'\) is out of range: 50 elements need 800 bytes of bufferView 1, which has 48",
         edit=count)

    def huge(doc):
        doc["accessors"][1]["count"] = 10**12

    _bad(tmp_path, _one(), r"accessor 1 \(output of channel 0 of animation 0, track 'arm'\) is "
         r"out of range: 1000000000000 elements need", edit=huge)

    def zeros(doc):
        del doc["accessors"][1]["bufferView"]
        doc["accessors"][1]["count"] = 10**12

    _bad(tmp_path, _one(), r"accessor 1 .*: 1000000000000 elements declared without a "
         r"bufferView", edit=zeros)

    def view(doc):
        doc["bufferViews"][0]["byteLength"] = 10_000

    _bad(tmp_path, _one(), r"bufferView 0 \(bytes 0 \+ 10000\) is out of range of buffer 0",
         edit=view)

    def missing(doc):
        doc["animations"][0]["samplers"][0]["output"] = 9

    _bad(tmp_path, _one(), r"output of channel 0 of animation 0, track 'arm' refers to accessor "
         r"9, but the file has 2", edit=missing)

    def buf(doc):
        doc["buffers"][0]["byteLength"] = 999

    _bad(tmp_path, _one(), r"buffer 0 claims byteLength 999, but holds 60 bytes", edit=buf)

    def uri(doc):
        doc["buffers"][0]["uri"] = "missing.bin"

    _bad(tmp_path, _one(), r"buffer 0: cannot read 'missing.bin'", edit=uri)


def test_sampler_errors(tmp_path):
    d = Doc()
    d.channel("arm", "rotation", [0, 1, 1], _quats(3, 0))
    _bad(tmp_path, d, r"bad\.gltf: channel 0 of animation 0: Expected `times` of track 'arm' "
         r"to be strictly increasing, got times\[2\] = 1\.0 after times\[1\] = 1\.0\.")
    d = Doc()
    d.channel("arm", "rotation", [0, 1, 2], _quats(3, 0), "CUBICSPLINE")
    _bad(tmp_path, d, r"channel 0 of animation 0 \(track 'arm'\): output accessor has 3 x 4 "
         r"values, expected 9 x 4 for 3 keys \(CUBICSPLINE\)")
    d = Doc()
    d.channel("arm", "rotation", [0, 1], _quats(2, 0), "SMOOTH")
    _bad(tmp_path, d, r"channel 0 of animation 0 \(track 'arm'\): unknown interpolation 'SMOOTH'")
    d = _one()
    d.channel("arm", "rotation", [0, 1], _quats(2, 0))
    _bad(tmp_path, d, r"channel 1 of animation 0: a second rotation channel for node 'arm'")
    d = Doc()
    d.channel("arm", "rotation", [0, np.nan], _quats(2, 0))
    _bad(tmp_path, d, r"input of channel 0 of animation 0, track 'arm'\): element 1 is not finite")


def test_file_level_errors(tmp_path):
    _bad(tmp_path, _one(), r"the file has no animations",
         edit=lambda doc: doc.pop("animations"))
    _bad(tmp_path, _one(), r"not a glTF 2\.0 file", edit=lambda doc: doc.update(asset={}))
    with pytest.raises(ClipFileError, match=r"animation 3 does not exist \(the file has 1\)"):
        read_gltf(_one().write(tmp_path / "a.gltf"), animation=3)
    with pytest.raises(ClipFileError, match=r"no animation named 'run'"):
        read_gltf(_one().write(tmp_path / "a.gltf"), animation="run")
    p = _one().write(tmp_path / "t.glb", "glb")
    data = p.read_bytes()
    p.write_bytes(data[:-8])
    with pytest.raises(ClipFileError, match=r"t\.glb: GLB header claims \d+ bytes, the file holds"):
        read_gltf(p)
    p.write_bytes(data[:12] + struct.pack("<II", 10**6, 0x4E4F534A) + data[20:])
    with pytest.raises(ClipFileError, match=r"GLB chunk at byte 12 claims 1000000 bytes"):
        read_gltf(p)
    p.write_bytes(b"glTF" + b"\0" * 8)
    with pytest.raises(ClipFileError, match=r"GLB file is truncated: 12 bytes"):
        read_gltf(p)
    p = tmp_path / "x.gltf"
    p.write_bytes(b"\x89PNG garbage")
    with pytest.raises(ClipFileError, match=r"x\.gltf: neither a GLB file nor glTF JSON"):
        read_gltf(p)


# --- writing -----------------------------------------------------------------------------


def _baked(n_tracks=3, fps=60):
    rng = np.random.default_rng(11)
    tracks = [
        Track(f"joint{i}", np.sort(rng.uniform(0, 2, 4)), Rotation.random(4, rng=i).as_quat(), m)
        for i, m in zip(range(n_tracks), ["slerp", "squad", "nlerp", "step"], strict=False)
    ]
    trans = [TranslationTrack("joint0", [0, 2], [[0, 0, 0], [1, 2, 3]])]
    return bake_clip(Clip(tracks, trans, name="take 1"), fps)


@pytest.mark.parametrize("ext", ["gltf", "glb"])
def test_written_file_structure(tmp_path, ext):
    clip = _baked()
    p = tmp_path / f"o.{ext}"
    write_gltf(p, clip)
    back = read_gltf(p)
    assert back.names == clip.names and back.name == "take 1"
    for a, b in zip(clip.tracks, back.tracks, strict=True):
        np.testing.assert_array_equal(b.times, a.times.astype(np.float32))
        same_rotation(b.keys, a.keys, 2e-7)
        assert b.method == ("step" if a.method == "step" else "slerp")
    np.testing.assert_allclose(back.translation("joint0").values,
                               clip.translation("joint0").values, atol=1e-6)
    if ext == "gltf":
        doc = json.loads(p.read_text())
        assert [n["name"] for n in doc["nodes"]] == clip.names
        assert doc["scenes"][0]["nodes"] == [0, 1, 2]
        raw = base64.b64decode(doc["buffers"][0]["uri"].split(",", 1)[1])
        for acc in doc["accessors"]:
            bv = doc["bufferViews"][acc["bufferView"]]
            n = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}[acc["type"]]
            a = np.frombuffer(raw, "<f4", acc["count"] * n, bv["byteOffset"]).reshape(-1, n)
            assert acc["min"] == a.min(axis=0).tolist() and acc["max"] == a.max(axis=0).tolist()
            if acc["type"] == "SCALAR":
                assert (np.diff(a[:, 0]) > 0).all()
            if acc["type"] == "VEC4":
                np.testing.assert_allclose(np.linalg.norm(a, axis=1), 1, atol=1e-6)
        # one shared input accessor for all baked tracks
        assert len({s["input"] for s in doc["animations"][0]["samplers"]}) == 1


def test_skeleton_becomes_node_hierarchy(tmp_path):
    q = [[0, 0, 0, 1]] * 2
    skel = [Joint("hips", -1, (0, 1, 0)), Joint("spine", 0, (0, 0.5, 0)), Joint("leg", 0)]
    clip = Clip([Track("spine", [0, 1], q), Track("extra", [0, 1], q)], skeleton=skel)
    p = tmp_path / "s.gltf"
    write_gltf(p, clip)
    doc = json.loads(p.read_text())
    assert [n["name"] for n in doc["nodes"]] == ["hips", "spine", "leg", "extra"]
    assert doc["nodes"][0]["children"] == [1, 2]
    assert doc["nodes"][1]["translation"] == [0, 0.5, 0]
    assert doc["scenes"][0]["nodes"] == [0, 3]


def test_writer_refuses_what_gltf_cannot_hold(tmp_path):
    q = [[0, 0, 0, 1]] * 2
    p = tmp_path / "x.glb"
    with pytest.raises(ValueError, match=r"Key times 1000\.0 and 1000\.00001 of track 'a' "
                       r"\(index 0, 1\) are equal as float32"):
        write_gltf(p, Clip([Track("a", [1000.0, 1000.00001], q)]))
    with pytest.raises(ValueError, match=r"Track 'a' starts at -0\.5 s; glTF animation times "
                       r"cannot be negative"):
        write_gltf(p, Clip([Track("a", [-0.5, 1], q)]))
    with pytest.raises(ValueError, match=r"Track 'a' uses 'nlerp'.*bake the clip first"):
        write_gltf(p, Clip([Track("a", [0, 1], q, "nlerp")]))
    assert os.listdir(tmp_path) == []


# --- the Khronos validator ---------------------------------------------------------------


@pytest.mark.parametrize("ext", ["gltf", "glb"])
def test_baked_output_passes_khronos_validator(tmp_path, ext):
    clip = _baked(4, fps=60)
    cub = Track("spline", [0, 1, 2], Rotation.random(3, rng=3).as_quat(), "cubicspline",
                np.random.default_rng(1).normal(size=(3, 2, 4)))
    clip = Clip(clip.tracks + [bake_clip(Clip([cub]), 24).tracks[0]], clip.translations,
                [Joint("joint0", -1, (0, 1, 0)), Joint("joint1", 0, (1, 0, 0))], clip.name)
    p = tmp_path / f"baked.{ext}"
    write_gltf(p, clip)
    report = validate(p)
    issues = report["issues"]
    assert issues["numErrors"] == 0, issues["messages"]
    assert issues["numWarnings"] == 0, issues["messages"]
    assert report["info"]["animationCount"] == 1


def test_keyframe_output_with_cubic_and_step_passes_validator(tmp_path):
    g = np.zeros((3, 2, 4))
    clip = Clip(
        [Track("c", [0, 0.5, 2], Rotation.random(3, rng=4).as_quat(), "cubicspline", g),
         Track("s", [0.1, 0.2], Rotation.random(2, rng=5).as_quat(), "step")],
        [TranslationTrack("s", [0, 1], [[0, 0, 0], [1, 1, 1]], "step")],
    )
    p = tmp_path / "k.glb"
    write_gltf(p, clip)
    assert validate(p)["issues"]["numErrors"] == 0


def test_validator_catches_a_broken_file(tmp_path):
    # the harness must be able to fail: decreasing times, no min/max
    d = Doc()
    d.channel("arm", "rotation", [0, 2, 1], _quats(3, 0))
    del d.doc["accessors"][0]["min"]
    report = validate(d.write(tmp_path / "broken.gltf"))
    codes = {m["code"] for m in report["issues"]["messages"]}
    assert report["issues"]["numErrors"] == 2
    assert {"ANIMATION_SAMPLER_INPUT_ACCESSOR_WITHOUT_BOUNDS",
            "ACCESSOR_ANIMATION_INPUT_NON_INCREASING"} <= codes

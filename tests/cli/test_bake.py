"""``quatkit bake``: formats in and out, options, exit status 2 without partial output."""

import os
import subprocess
import sys

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from quatkit.animation import (
    Clip,
    Track,
    TranslationTrack,
    bake,
    load,
    read_csv,
    read_gltf,
    read_npz,
    save,
    write_bvh,
    write_csv,
)
from quatkit.cli import main
from tests.helpers import same_rotation


def _clip():
    return Clip(
        [
            Track("hips", [0, 0.5, 1.0], Rotation.random(3, rng=1).as_quat(), "squad"),
            Track("arm", [0.2, 0.9], Rotation.random(2, rng=2).as_quat()),
        ],
        [TranslationTrack("hips", [0, 1], [[0, 0, 0], [0, 0, 2]])],
    )


@pytest.fixture
def keys(tmp_path):
    p = tmp_path / "keys.json"
    save(p, _clip())
    return p


def test_json_to_glb(tmp_path, keys, capsys):
    out = tmp_path / "out.glb"
    before = keys.read_bytes()
    assert main(["bake", str(keys), "-o", str(out), "--fps", "30"]) == 0
    text = capsys.readouterr().out
    assert "2 rotation track(s), 1 translation track(s), 31 frames at 30 fps (0 to 1 s)" in text
    assert "baked" in text and "wrote" in text
    assert keys.read_bytes() == before
    times, samples = bake(_clip(), 30)
    back = read_gltf(out)
    for j, tr in enumerate(back.tracks):
        np.testing.assert_array_equal(tr.times, times.astype(np.float32))
        same_rotation(tr.keys, samples[:, j], 2e-7)
    np.testing.assert_allclose(back.translation("hips").values[15], [0, 0, 1], atol=1e-6)


def test_method_start_end_and_track_selection(tmp_path, keys, capsys):
    out = tmp_path / "o.npz"
    argv = ["bake", str(keys), "-o", str(out), "--fps", "10", "--method", "step",
            "--start", "0.25", "--end", "0.75", "--tracks", "arm"]
    assert main(argv) == 0
    back = read_npz(out)
    assert back.names == ["arm"]
    times, samples = bake(_clip().select(["arm"]), 10, 0.25, 0.75, method="step")
    np.testing.assert_array_equal(back.track("arm").times, times)
    np.testing.assert_array_equal(back.track("arm").keys, samples[:, 0])
    np.testing.assert_allclose(times, 0.25 + np.arange(6) / 10)
    assert back.track("arm").method == "step"


def test_csv_in_bvh_out_and_euler_csv(tmp_path, capsys):
    src = tmp_path / "k.csv"
    write_csv(src, _clip())
    bvh = tmp_path / "o.bvh"
    assert main(["bake", str(src), "-o", str(bvh), "--fps", "24"]) == 0
    clip = load(bvh)
    assert clip.names == ["hips", "arm"] and clip.track("arm").times.size == 25
    capsys.readouterr()
    moving = tmp_path / "moving.bvh"
    write_bvh(moving, _clip(), fps=30)  # the root has a translation track
    clip = load(moving)
    ecsv = tmp_path / "e.csv"
    assert main(["bake", str(moving), "-o", str(ecsv), "--fps", "12", "--euler", "ZXY"]) == 0
    assert ecsv.read_text().startswith("track,time,Z_deg,X_deg,Y_deg\n")
    assert "CSV holds rotations only" in capsys.readouterr().out
    times, samples = bake(clip, 12)
    same_rotation(read_csv(ecsv).track("hips").keys, samples[:, 0], 1e-9)


def test_format_flags(tmp_path, keys):
    out = tmp_path / "frames.dat"
    assert main(["bake", str(keys), "-o", str(out), "--fps", "5", "--format", "npz"]) == 0
    assert read_npz(out).track("hips").times.size == 6
    src = tmp_path / "keys.txt"
    src.write_bytes(keys.read_bytes())
    out2 = tmp_path / "x.json"
    assert main(["bake", str(src), "-o", str(out2), "--fps", "5", "--input-format", "json"]) == 0


def _fails(capsys, argv, pattern, tmp_path):
    before = sorted(os.listdir(tmp_path))
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert err.startswith("quatkit bake: error: ")
    import re

    assert re.search(pattern, err), err
    assert sorted(os.listdir(tmp_path)) == before  # no partial output, no temp file


def test_errors_exit_2_without_output(tmp_path, keys, capsys):
    o = str(tmp_path / "o.glb")
    k = str(keys)
    _fails(capsys, ["bake", str(tmp_path / "nope.json"), "-o", o, "--fps", "30"],
           r"nope\.json: no such file", tmp_path)
    _fails(capsys, ["bake", k, "-o", str(tmp_path / "o.fbx"), "--fps", "30"],
           r"Cannot tell the format of .*o\.fbx' from its extension '\.fbx'", tmp_path)
    _fails(capsys, ["bake", k, "-o", o, "--fps", "30", "--tracks", "arm,tail"],
           r"Unknown track name 'tail' \(tracks: 'arm', 'hips'\)", tmp_path)
    _fails(capsys, ["bake", k, "-o", o, "--fps", "0"], r"Expected `fps` to be positive", tmp_path)
    _fails(capsys, ["bake", k, "-o", o, "--fps", "30", "--start", "2", "--end", "1"],
           r"Expected `end` \(1\.0\) to be at least `start` \(2\.0\)", tmp_path)
    _fails(capsys, ["bake", k, "-o", k, "--fps", "30"], r"the output would overwrite the input",
           tmp_path)
    _fails(capsys, ["bake", k, "-o", str(tmp_path / "no" / "o.glb"), "--fps", "30"],
           r"the folder .* does not exist", tmp_path)
    _fails(capsys, ["bake", k, "-o", o, "--fps", "30", "--euler", "ZXY"],
           r"--euler applies to CSV output only", tmp_path)
    _fails(capsys, ["bake", k, "-o", o, "--fps", "30", "--start", "-1"],
           r"Track 'hips' starts at -1\.0 s; glTF animation times cannot be negative", tmp_path)
    bad = tmp_path / "bad.csv"
    bad.write_text("track,time,x,y,z,w\na,0,0,0,0,1\na,1,0,0,1\n")
    _fails(capsys, ["bake", str(bad), "-o", o, "--fps", "30"],
           r"bad\.csv: line 3: expected 6 columns \(track,time,x,y,z,w\), got 5", tmp_path)
    bvh = tmp_path / "bad.bvh"
    bvh.write_text("HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation\n}\n")
    _fails(capsys, ["bake", str(bvh), "-o", o, "--fps", "30"],
           r"bad\.bvh: line 5: CHANNELS of joint 'A' must be a count", tmp_path)


def test_console_script_runs(tmp_path, keys):
    out = tmp_path / "o.gltf"
    r = subprocess.run(
        [sys.executable, "-m", "quatkit", "bake", str(keys), "-o", str(out), "--fps", "60"],
        capture_output=True, text=True, timeout=300,
    )
    assert r.returncode == 0, r.stderr
    assert "61 frames at 60 fps" in r.stdout
    r = subprocess.run(
        [sys.executable, "-m", "quatkit", "bake", str(keys), "-o", str(out), "--fps", "x"],
        capture_output=True, text=True, timeout=300,
    )
    assert r.returncode == 2 and "invalid float value: 'x'" in r.stderr


def test_gltf_input_animation_by_name_and_index(tmp_path, capsys):
    from quatkit.animation import write_gltf

    src = tmp_path / "in.glb"
    write_gltf(src, Clip(_clip().tracks[1:], name="wave"))
    out = tmp_path / "o.json"
    assert main(["bake", str(src), "-o", str(out), "--fps", "10", "--animation", "wave"]) == 0
    assert load(out).names == ["arm"]
    _fails(capsys, ["bake", str(src), "-o", str(out), "--fps", "10", "--animation", "run"],
           r"in\.glb: no animation named 'run' \(animations: 'wave'\)", tmp_path)
    _fails(capsys, ["bake", str(src), "-o", str(out), "--fps", "10", "--animation", "2"],
           r"animation 2 does not exist \(the file has 1\)", tmp_path)

"""The examples run, on tiny sizes, and show what they claim.

Each example is a script with ``main(argv) -> exit status`` and a ``--quick`` option.
"""

import importlib.util
import re

import pytest

from tests.helpers import ROOT, validate

EXAMPLES = ROOT / "examples"


def load(name: str):
    spec = importlib.util.spec_from_file_location(f"example_{name}", EXAMPLES / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _number(pattern: str, text: str) -> float:
    m = re.search(pattern, text)
    assert m, f"{pattern!r} not in output:\n{text}"
    return float(m.group(1))


def test_bake_animation(tmp_path, capsys):
    from quatkit.animation import read_gltf, read_json

    out = tmp_path / "walk.glb"
    assert load("bake_animation").main(["--quick", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "baked 8 tracks x 61 frames at 60 fps" in text
    keys = read_json(tmp_path / "walk.json")  # the keyframes, in quatkit's JSON schema
    clip = read_gltf(out)
    assert clip.names == keys.names
    assert {t.method for t in keys.tracks} == {"slerp", "squad", "step"}
    assert all(t.times.size == 61 for t in clip.tracks)
    report = validate(out)
    assert report["issues"]["numErrors"] == 0


def test_camera_follow_is_frame_rate_independent(capsys):
    assert load("camera_follow").main(["--quick"]) == 0
    text = capsys.readouterr().out
    smooth = _number(r"exp\(-4 dt\): cameras differ by at most ([\d.]+) deg", text)
    fixed = _number(r"per frame: +cameras differ by at most ([\d.]+) deg", text)
    tol = _number(r"\(tolerance ([\d.]+) deg", text)
    assert smooth <= tol < fixed
    assert fixed > 20 * smooth


def test_camera_follow_fails_a_tight_tolerance(capsys):
    # the check in the example is real: an impossible tolerance makes it fail
    assert load("camera_follow").main(["--quick", "--tolerance", "1e-9"]) == 1


def test_flight_sim_shows_gimbal_lock(capsys):
    assert load("flight_sim").main(["--quick"]) == 0
    text = capsys.readouterr().out
    q_err = _number(r"quaternion integration +\S+ deg +(\S+) deg", text)
    e_err = _number(r"Euler-angle integration +\S+ deg +(\S+) deg", text)
    e_before = _number(r"Euler-angle integration +(\S+) deg", text)
    assert q_err < 1e-9 and e_err > 0.1 and e_before < 1e-9
    assert _number(r"gimbal lock at (\d+) of them", text) > 0
    assert _number(r"norm 1 \+- (\S+);", text) < 1e-12
    assert _number(r"would end at norm (\S+)", text) > 1.001


@pytest.mark.parametrize("name", ["bake_animation", "camera_follow", "flight_sim"])
def test_examples_document_themselves(name):
    mod = load(name)
    assert mod.__doc__ and "--quick" in mod.__doc__

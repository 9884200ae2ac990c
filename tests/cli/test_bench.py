"""``quatkit bench`` on the command line: one real quick run, and the option handling on
a synthetic result (monkeypatched run) so exit codes and files are checked fast."""

import copy
import json

import pytest

from quatkit.bench import harness, runner
from quatkit.cli import main
from tests.helpers import synthetic_doc


def test_quick_run_end_to_end(tmp_path, capsys):
    out = tmp_path / "run.json"
    assert main(["bench", "--quick", "--sizes", "1000", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    doc = harness.read_json(out)
    assert doc["settings"]["sizes"] == [1000] and doc["settings"]["quick"]
    rows = {(r["op"], r["lib"]): r for r in doc["results"]}
    for op in ("rotate", "rotate_one", "multiply", "normalize", "from_euler"):
        for lib in ("quatkit", "scipy"):
            r = rows[(op, lib)]
            assert r["status"] == "ok", r
            assert r["n"] == 1000 and r["stats"]["rounds"] >= 3
            assert r["stats"]["min"] <= r["stats"]["median"]
        assert rows[(op, "quatkit")]["max_error"] < 1e-12
        assert rows[(op, "scipy")]["speedup"] == 1.0
    assert "convert" in rows[("rotate", "scipy")]  # Rotation.from_quat timed apart
    m = doc["machine"]
    assert m["threading_layer"] in ("omp", "tbb", "workqueue") and m["threads"] >= 1
    assert m["bandwidth"]["copy"] > 0
    assert doc["startup"] is None and any("start-up" in n for n in doc["notes"])
    assert doc["versions"]["numpy"] and doc["versions"]["scipy"]
    assert "memory bandwidth" in text and "rotate, paired" in text
    assert "\r" not in text  # no progress line when stdout is not a terminal


@pytest.fixture
def fake_run(monkeypatch):
    """Replace the timed run by a synthetic document; returns the medians it will use."""
    medians = {("rotate", "quatkit", 1000): 1e-5, ("multiply", "quatkit", 1000): 1e-5,
               ("rotate", "scipy", 1000): 1e-4}
    seen = {}

    def fake(settings, progress=None):
        seen["settings"] = settings
        doc = synthetic_doc(medians)
        doc["wall_time"] = 0.0
        return doc

    monkeypatch.setattr(runner, "run_benchmark", fake)
    return medians, seen


def test_compare_fails_on_a_two_fold_slowdown_naming_the_op(tmp_path, fake_run, capsys):
    medians, _ = fake_run
    base = synthetic_doc({**medians, ("rotate", "quatkit", 1000): 0.5e-5})
    path = harness.write_json(base, tmp_path / "base.json")
    assert main(["bench", "--compare", path, "--fail-if-slower", "20"]) == 1
    err = capsys.readouterr().err
    assert "rotate[quatkit, N=1000, float64] 2.00×" in err and "multiply" not in err
    assert main(["bench", "--compare", path, "--fail-if-slower", "150"]) == 0
    assert main(["bench", "--compare", path]) == 0  # without a threshold: report only


def test_save_then_compare_by_name(tmp_path, fake_run, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["bench", "--save", "base"]) == 0
    saved = tmp_path / ".quatkit-bench" / "base.json"
    assert harness.read_json(saved)["schema"] == harness.SCHEMA
    assert main(["bench", "--compare", "base", "--fail-if-slower", "5"]) == 0
    assert "after/before" in capsys.readouterr().out


def test_markdown_json_and_plot_outputs(tmp_path, fake_run, capsys):
    pytest.importorskip("matplotlib")
    png = tmp_path / "p.png"
    js = tmp_path / "r.json"
    assert main(["bench", "--markdown", "--plot", str(png), "--json", str(js)]) == 0
    out = capsys.readouterr().out
    assert "| op | N | library |" in out and f"plot {png}" in out
    assert png.stat().st_size > 5000
    assert json.loads(js.read_text())["schema"] == harness.SCHEMA


def test_options_reach_the_settings(fake_run):
    _, seen = fake_run
    assert main(["bench", "--ops", "rotate,multiply", "--sizes", "1e3,10**4,5",
                 "--dtype", "float32", "--threads", "1", "--libs", "quatkit,rowan",
                 "--repeat", "7", "--min-time", "0.5"]) == 0
    s = seen["settings"]
    assert (s.ops, s.sizes, s.dtype, s.threads, s.libs, s.repeat, s.min_time) == (
        ["rotate", "multiply"], [1000, 10000, 5], "float32", 1, ["quatkit", "rowan"], 7, 0.5)
    assert main(["bench", "--quick"]) == 0
    assert seen["settings"].quick and seen["settings"].repeat == 3


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--repeat", "2"], "--repeat must be at least 3"),
        (["--ops", "rotate,spin"], "unknown op"),
        (["--libs", "eigen"], "unknown librar"),
        (["--sizes", "ten"], "--sizes expects positive integers"),
        (["--sizes", "0"], "--sizes expects positive integers"),
        (["--threads", "0"], "--threads must be between 1 and"),
        (["--min-time", "-1"], "--min-time must be a non-negative"),
        (["--fail-if-slower", "10"], "--fail-if-slower needs --compare"),
        (["--compare", "nowhere.json"], "--compare: no such file"),
        (["--save", "../x"], "--save expects a plain name"),
    ],
)
def test_bad_options_exit_2_with_one_line(argv, message, fake_run, capsys):
    assert main(["bench", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_plot_without_matplotlib_exits_2_before_running(fake_run, monkeypatch, capsys):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "matplotlib" else real(name, *a))
    _, seen = fake_run
    assert main(["bench", "--plot", "x.png"]) == 2
    assert 'pip install "quatkit[plot]"' in capsys.readouterr().err
    assert "settings" not in seen


def test_compare_refuses_a_file_that_is_not_a_benchmark(tmp_path, fake_run, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"schema": "other"}))
    assert main(["bench", "--compare", str(bad)]) == 2
    assert "Expected schema" in capsys.readouterr().err


def test_a_wrong_quatkit_result_fails_the_run(monkeypatch, capsys):
    doc = synthetic_doc({("rotate", "quatkit", 10): 1e-3},
                        status={("rotate", "quatkit", 10): "wrong"})
    doc["wall_time"] = 0.0
    monkeypatch.setattr(runner, "run_benchmark", lambda s, progress=None: copy.deepcopy(doc))
    assert main(["bench"]) == 1
    assert "quatkit disagrees with scipy in: rotate[N=10]" in capsys.readouterr().err


def test_startup_probe_times_a_cold_and_a_cached_process():
    from quatkit.bench.machine import startup

    res = startup(n=10, prime=False)
    assert (res["op"], res["n"], res["dtype"]) == ("rotate", 10, "float64")
    for kind in ("cold", "cached"):
        r = res[kind]
        assert r["import"] > 0 and r["first_call"] >= r["second_call"] > 0
        assert r["process"] > r["import"] and r["compile"] >= 0


def test_command_line_bench_sets_the_blas_spin_timeout(tmp_path):
    """`quatkit bench` from a shell runs with OPENBLAS_THREAD_TIMEOUT (unless the user
    set it) and reports the value."""
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_THREAD_TIMEOUT"}
    for extra, want in (({}, "4"), ({"OPENBLAS_THREAD_TIMEOUT": "7"}, "7")):
        out = tmp_path / f"b{want}.json"
        cmd = [sys.executable, "-m", "quatkit", "bench", "--ops", "multiply", "--sizes", "10",
               "--libs", "scipy", "--repeat", "3", "--json", str(out)]  # fmt: skip
        r = subprocess.run(cmd, env={**env, **extra}, capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, r.stderr
        doc = json.loads(out.read_text())
        assert doc["machine"]["openblas_thread_timeout"] == want
        assert f"OPENBLAS_THREAD_TIMEOUT={want}" in r.stdout

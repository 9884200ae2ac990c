"""The benchmark harness: statistics, the correctness gate, JSON documents, comparison
and plotting, on synthetic inputs (nothing here times anything for real)."""

import copy
import itertools
import json
import os
import sys

import numpy as np
import pytest

import quatkit as qk
from quatkit.bench import data, harness, report
from quatkit.bench.ops import Impl, Op, registry
from quatkit.bench.runner import Settings, gate, run_op
from tests.helpers import synthetic_doc

# ---------------------------------------------------------------- statistics


def test_summarize_median_iqr_and_noise_flag():
    s = harness.summarize([3.0, 1.0, 2.0, 5.0, 4.0], number=7)
    assert (s.min, s.median, s.q1, s.q3, s.iqr, s.max) == (1.0, 3.0, 2.0, 4.0, 2.0, 5.0)
    assert s.rounds == 5 and s.number == 7 and s.mean == 3.0
    assert s.noisy  # IQR is 67 % of the median
    tight = harness.summarize([1.0, 1.01, 0.99, 1.0])
    assert not tight.noisy and tight.median == pytest.approx(1.0)


@pytest.mark.parametrize("times", [[1.0], [1.0, 2.0], []])
def test_summarize_refuses_fewer_than_three_rounds(times):
    with pytest.raises(ValueError, match="at least 3 rounds"):
        harness.summarize(times)


def test_summarize_refuses_negative_or_nan():
    with pytest.raises(ValueError, match="finite and non-negative"):
        harness.summarize([1.0, float("nan"), 2.0])


def test_measure_rounds_and_number_with_a_fake_clock():
    ticks = itertools.count()
    calls = []

    def clock():  # each reading advances one microsecond
        return next(ticks) * 1e-6

    def fn():
        calls.append(1)

    s = harness.measure(fn, repeat=4, min_time=0.0, first=1e-6, clock=clock)
    # a probe reading of 1 µs sizes rounds to ROUND_TARGET / 1 µs calls each
    assert s.number == int(harness.ROUND_TARGET / 1e-6)
    assert s.rounds == 4
    assert len(calls) == 1 + 4 * s.number  # probe + timed rounds; warm-up was the caller's
    # the clock is read twice per round, so a round of k calls lasts 1 µs in total
    assert s.median == pytest.approx(1e-6 / s.number)


def test_measure_keeps_going_until_min_time():
    now = [0.0]

    def clock():
        return now[0]

    def slow():
        now[0] += 0.125  # exact in binary, so 10 rounds sum to exactly min_time

    s = harness.measure(slow, repeat=3, min_time=1.25, first=0.125, clock=clock)
    assert s.number == 1 and s.rounds == 10 and s.median == 0.125


def test_measure_refuses_fewer_than_three_rounds():
    with pytest.raises(ValueError, match="`repeat` to be at least 3"):
        harness.measure(lambda: None, repeat=2)


# ---------------------------------------------------------------- correctness gate


def test_max_error_is_sign_insensitive_for_quaternions_only():
    q = data.quats(5)
    flipped = q.copy()
    flipped[::2] *= -1
    assert harness.max_error(flipped, q, quaternion=True) == 0.0
    assert harness.max_error(flipped, q, quaternion=False) > 0.1
    assert harness.max_error(q[:4], q, quaternion=True) == float("inf")


def _multiply_op(impl):
    return Op("multiply", "multiply", lambda n, dt: (data.quats(n, dt), data.quats(n, dt, salt=1)),
              (8, 4), compare="quat", impls={"quatkit": impl})


def _reference(n):
    from scipy.spatial.transform import Rotation as R

    a, b = data.quats(n), data.quats(n, salt=1)
    return (R.from_quat(a) * R.from_quat(b)).as_quat()


def test_gate_rejects_a_deliberately_wrong_implementation_and_does_not_time_it():
    n = 50
    wrong = Impl(lambda a, b: qk.multiply(b, a))  # b ⊗ a: the product in the wrong order
    op = _multiply_op(wrong)
    settings = Settings(ops=["multiply"], sizes=[n], libs=["quatkit"], repeat=3, min_time=0)
    rec = run_op(op, "quatkit", wrong, op.make(n, np.float64), _reference(n), n, settings)
    assert rec["status"] == "wrong"
    assert "disagrees with scipy" in rec["note"]
    assert rec["max_error"] > 0.01
    assert "stats" not in rec


def test_gate_passes_a_correct_implementation_and_times_it():
    n = 50
    right = Impl(lambda a, b: -qk.multiply(a, b))  # the same rotations, opposite sign
    op = _multiply_op(right)
    settings = Settings(ops=["multiply"], sizes=[n], libs=["quatkit"], repeat=3, min_time=0)
    rec = run_op(op, "quatkit", right, op.make(n, np.float64), _reference(n), n, settings)
    assert rec["status"] == "ok", rec
    assert rec["max_error"] < 1e-12
    assert rec["stats"]["rounds"] >= 3 and rec["stats"]["median"] > 0


def test_gate_compares_rotation_vectors_as_rotations():
    rv = data.rotvecs(20)
    th = np.linalg.norm(rv, axis=1, keepdims=True)
    other = rv / th * (th - 2 * np.pi)  # same rotation, angle θ − 2π
    op = Op("to_rotvec", "to_rotvec", None, (4, 3), compare="rotvec")
    assert gate(op, other, rv, np.float64)[0]
    assert not gate(op, -rv, rv, np.float64)[0]


def test_an_implementation_that_raises_is_an_error_not_a_crash():
    def broken(a, b):
        raise RuntimeError("boom")

    op = _multiply_op(Impl(broken))
    settings = Settings(ops=["multiply"], sizes=[4], libs=["quatkit"], repeat=3, min_time=0)
    rec = run_op(op, "quatkit", Impl(broken), op.make(4, np.float64), _reference(4), 4, settings)
    assert rec["status"] == "error" and "boom" in rec["note"]


def test_a_too_slow_call_is_reported_not_timed():
    op = _multiply_op(Impl(qk.multiply))
    settings = Settings(ops=["multiply"], sizes=[4], libs=["quatkit"], repeat=3, min_time=0,
                        max_call=0.0)
    rec = run_op(op, "quatkit", Impl(qk.multiply), op.make(4, np.float64), _reference(4), 4,
                 settings)
    assert rec["status"] == "skipped" and "not timed" in rec["note"] and "stats" not in rec


def test_float64_only_library_is_skipped_in_float32():
    impl = Impl(qk.multiply, float64_only=True)
    op = _multiply_op(impl)
    settings = Settings(ops=["multiply"], sizes=[4], libs=["quatkit"], dtype="float32")
    rec = run_op(op, "quatkit", impl, op.make(4, np.float32), _reference(4), 4, settings)
    assert rec["status"] == "skipped" and rec["note"] == "float64 only"


@pytest.mark.parametrize("name", ["rotate", "multiply", "from_matrix", "to_euler", "to_rotvec"])
def test_every_registered_implementation_agrees_with_scipy(name):
    ops, _ = registry()
    op = ops[name]
    inputs = op.make(30, np.float64)
    ref = op.impls["scipy"]
    reference = ref.output(ref.run(*(ref.prepare(*inputs) if ref.prepare else inputs)))
    for lib, impl in op.impls.items():
        res = impl.output(impl.run(*(impl.prepare(*inputs) if impl.prepare else inputs)))
        ok, err = gate(op, res, reference, np.float64)
        assert ok, (lib, err)


# ---------------------------------------------------------------- JSON and comparison


def test_json_round_trip_and_schema(tmp_path):
    doc = synthetic_doc({("rotate", "quatkit", 10): 1e-3})
    path = harness.write_json(doc, tmp_path / "sub" / "run.json")
    assert harness.read_json(path) == json.loads(json.dumps(doc))
    assert [p.name for p in (tmp_path / "sub").iterdir()] == ["run.json"]  # no temp left


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda d: d.update(schema="other/9"), "Expected schema"),
        (lambda d: d.pop("machine"), "lacks 'machine'"),
        (lambda d: d["machine"].pop("threading_layer"), "lacks 'threading_layer'"),
        (lambda d: d["results"][0].pop("lib"), "lacks 'lib'"),
        (lambda d: d["results"][0].update(status="fine"), "unknown status"),
        (lambda d: d["results"][0]["stats"].pop("iqr"), "lacks statistics"),
        (lambda d: d["results"][0]["stats"].update(rounds=1), "fewer than 3 rounds"),
    ],
)
def test_schema_violations_are_named(mutate, message):
    doc = synthetic_doc({("rotate", "quatkit", 10): 1e-3})
    mutate(doc)
    with pytest.raises(ValueError, match=message):
        harness.validate_doc(doc)


def test_read_json_refuses_a_file_that_is_not_json(tmp_path):
    p = tmp_path / "x.json"
    p.write_text("{not json")
    with pytest.raises(ValueError, match="is not a benchmark JSON file"):
        harness.read_json(p)


def test_compare_flags_a_two_fold_slowdown_only():
    base = synthetic_doc({("rotate", "quatkit", 10): 1e-3, ("multiply", "quatkit", 10): 1e-3,
                          ("rotate", "scipy", 10): 1e-2, ("normalize", "quatkit", 10): 1e-3})
    cur = copy.deepcopy(base)
    cur["results"][0]["stats"]["median"] = 2e-3  # rotate 2× slower
    cur["results"][1]["stats"]["median"] = 1.05e-3  # multiply 5 % slower
    cur["results"][2]["stats"]["median"] = 9e-2  # scipy got slower: not quatkit's regression
    cur["results"][3] = {**cur["results"][3], "status": "wrong"}
    rows = harness.compare(cur, base)
    assert sorted(r.op for r in rows) == ["multiply", "rotate"]
    bad = harness.regressions(rows, 10)
    assert [r.label() for r in bad] == ["rotate[quatkit, N=10, float64]"]
    assert bad[0].ratio == pytest.approx(2.0)
    assert harness.regressions(rows, 150) == []
    assert len(harness.compare(cur, base, libs=None)) == 3
    text = report.compare_table(rows, 10)
    assert "REGRESSED" in text.splitlines()[1 + [r.op for r in rows].index("rotate")]
    with pytest.raises(ValueError, match="non-negative percentage"):
        harness.regressions(rows, -1)


# ---------------------------------------------------------------- reports


def test_table_has_the_issue_columns_and_marks_wrong_rows():
    doc = synthetic_doc({("rotate", "quatkit", 100000): 1e-3, ("rotate", "rowan", 100000): 1.0},
                        status={("rotate", "rowan", 100000): "wrong"})
    doc["results"][1]["note"] = "disagrees with scipy: max error 0.5"
    text = report.table(doc)
    for col in ("time", "Melem/s", "vs scipy", "× bound", "convert", "1st call"):
        assert col in text
    assert "omp, 2 thread(s)" in text
    assert "WRONG: disagrees with scipy" in text
    md = report.table(doc, markdown=True)
    assert "| op | N | library |" in md and "| rotate, paired | 100000 | quatkit |" in md


def test_plot_writes_a_png(tmp_path):
    pytest.importorskip("matplotlib")
    doc = synthetic_doc({("rotate", lib, n): 1e-7 * n for lib in ("quatkit", "scipy")
                         for n in (1, 1000, 100000)})
    path = report.plot(doc, tmp_path / "p.png")
    raw = open(path, "rb").read()
    assert raw[:8] == b"\x89PNG\r\n\x1a\n" and len(raw) > 5000
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.png"]


def test_plot_without_matplotlib_says_how_to_get_it(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    with pytest.raises(report.PlotUnavailable, match=r'pip install "quatkit\[plot\]"'):
        report.plot(synthetic_doc({("rotate", "quatkit", 10): 1e-3}), tmp_path / "p.png")
    assert list(tmp_path.iterdir()) == []


def test_format_time_units():
    assert report.format_time(2.5e-6) == "2.50 µs"
    assert report.format_time(0.0123) == "12.3 ms"
    assert report.format_time(None) == "-"


def test_a_slow_call_is_timed_over_the_minimum_rounds(monkeypatch):
    from quatkit.bench import runner

    monkeypatch.setattr(runner, "SLOW_CALL", 0.0)  # every call counts as slow
    op = _multiply_op(Impl(qk.multiply))
    settings = Settings(ops=["multiply"], sizes=[4], libs=["quatkit"], repeat=9, min_time=0)
    rec = run_op(op, "quatkit", Impl(qk.multiply), op.make(4, np.float64), _reference(4), 4,
                 settings)
    assert rec["status"] == "ok" and rec["stats"]["rounds"] == harness.MIN_ROUNDS


def test_peer_imports_take_turns_between_processes(tmp_path):
    """The lock around quaternionic's import (it compiles into numba's disk cache, whose
    saves are not safe between processes): a second process waits for the first."""
    import subprocess
    import time

    from quatkit.bench.peers import _one_process_at_a_time

    code = ("import sys\nfrom quatkit.bench.peers import _one_process_at_a_time\n"
            "print('ready', flush=True)\n"
            "with _one_process_at_a_time('test-turns', [sys.argv[1]]):\n"
            "    print('in')\n")  # fmt: skip
    folder = tmp_path / "not yet made"
    with _one_process_at_a_time("test-turns", [str(folder)]):
        child = subprocess.Popen([sys.executable, "-c", code, str(folder)],
                                 stdout=subprocess.PIPE, text=True)  # fmt: skip
        assert child.stdout.readline() == "ready\n"
        time.sleep(0.5)
        assert child.poll() is None  # still waiting for the lock
    out, _ = child.communicate(timeout=60)
    assert child.returncode == 0 and out == "in\n"
    assert (folder / "quatkit-test-turns.lock").exists()


def test_quaternionics_kernels_compiled_on_first_call_save_under_the_cache_lock():
    if os.environ.get("QUATERNIONIC_DISABLE_CACHE") == "1":
        pytest.skip("quaternionic's disk cache is off: nothing to lock")
    qn = pytest.importorskip("quaternionic")
    from quatkit.bench import peers

    peers._qn()
    found = peers._lock_caches_of("quaternionic", (qn.array,))
    cached = [d for d in found if getattr(getattr(d, "_cache", None), "_cache_file", None)]
    assert cached  # e.g. the matrix of a quaternion array, compiled on its first use
    assert all(d._cache._cache_file._quatkit_locked for d in cached)
    # the lock wraps each cache file once (a second lock's release would end the first)
    save = cached[0]._cache._cache_file.save
    peers._lock_caches_of("quaternionic", (qn.array,))
    assert cached[0]._cache._cache_file.save is save

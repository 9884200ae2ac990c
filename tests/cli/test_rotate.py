"""``quatkit rotate``: every rotation flag, pivots, summary, progress, exit codes and
one-line errors, safety of input and output."""

import hashlib
import os
import signal
import subprocess
import sys

import numpy as np
import pytest

import quatkit as qk
from quatkit.cli import main
from quatkit.pointcloud import _transform as T
from quatkit.pointcloud import sample_path, transform_points
from tests.helpers import ROOT

PTS = np.random.default_rng(7).normal(size=(40, 3)) * 5


@pytest.fixture
def cloud(tmp_path):
    p = PTS.copy()
    p[4] = np.nan
    np.save(tmp_path / "in.npy", p)
    return tmp_path / "in.npy"


def run(capsys, *argv):
    code = main(["rotate", *map(str, argv)])
    out, err = capsys.readouterr()
    return code, out, err


def sha(path):
    return hashlib.sha256(open(path, "rb").read()).hexdigest()


M = qk.to_matrix(qk.from_euler("xyz", [10.0, 20.0, 30.0], degrees=True))
SPECS = [
    (["--quat-xyzw", "0.1,-0.2,0.3,0.9"], [0.1, -0.2, 0.3, 0.9]),
    (["--quat-wxyz", "0.9,0.1,-0.2,0.3"], [0.1, -0.2, 0.3, 0.9]),
    (["--axis-angle", "0,0,1,90", "--degrees"], qk.from_axis_angle([0, 0, 1], np.pi / 2)),
    (["--axis-angle", "1,1,0,-0.5"], qk.from_axis_angle([1, 1, 0], -0.5)),
    (["--rotvec", "0.1,0.2,-0.3"], qk.from_rotvec([0.1, 0.2, -0.3])),
    (["--rotvec", "0,0,180", "--degrees"], qk.from_rotvec([0, 0, np.pi])),
    (["--euler", "ZYX", "-30,10,5", "--degrees"], qk.from_euler("ZYX", [-30, 10, 5], degrees=True)),
    (["--euler", "z", "0.5"], qk.from_euler("z", 0.5)),
    (["--matrix", "MATRIX.npy"], qk.from_matrix(M)),
    (["--matrix", "MATRIX.txt"], qk.from_matrix(M)),
]


@pytest.mark.parametrize("spec, q", SPECS, ids=[" ".join(s[0]) for s in SPECS])
def test_every_rotation_flag(capsys, tmp_path, cloud, spec, q):
    np.save(tmp_path / "MATRIX.npy", M)
    np.savetxt(tmp_path / "MATRIX.txt", M, delimiter=",")
    spec = [str(tmp_path / s) if s.startswith("MATRIX") else s for s in spec]
    code, out, err = run(capsys, cloud, "-o", tmp_path / "o.npy", *spec)
    assert (code, err) == (0, "")
    ref = transform_points(np.load(cloud), np.asarray(q, float))
    np.testing.assert_allclose(np.load(tmp_path / "o.npy"), ref, atol=1e-12, rtol=0)


def test_pivot_translation_summary_and_negative_values(capsys, tmp_path, cloud):
    before = sha(cloud)
    code, out, err = run(capsys, cloud, "-o", tmp_path / "o.npy", "--axis-angle", "0,0,1,30",
                         "--degrees", "--about", "centroid", "--translate", "-1,-2.5,3e1",
                         "--chunk-size", "7", "--dtype", "float32")  # fmt: skip
    assert code == 0 and err == ""
    q = qk.from_axis_angle([0, 0, 1], 30, degrees=True)
    ref = transform_points(np.load(cloud), q, about="centroid", translate=[-1, -2.5, 30])
    np.testing.assert_array_equal(np.load(tmp_path / "o.npy"), ref.astype(np.float32))
    c = T.centroid(np.load(cloud))
    assert out.count("\n") == 1
    assert "rotated 40 points about the centroid (" + ", ".join(f"{v:.6g}" for v in c) in out
    assert "translated by (-1, -2.5, 30); 1 with NaN/inf kept as is" in out
    assert "M points/s" in out and "MB/s read" in out and "\r" not in out
    assert sha(cloud) == before
    code, out, _ = run(capsys, cloud, "-o", tmp_path / "p.npy", "--rotvec", "0,0,0",
                       "--about=-1,0,2")  # fmt: skip
    assert code == 0 and "about the point (-1, 0, 2)" in out


def test_progress_bar_only_on_a_terminal(capsys, tmp_path, cloud, monkeypatch):
    monkeypatch.setattr(sys.stdout, "isatty", lambda: True)
    code, out, _ = run(capsys, cloud, "-o", tmp_path / "o.npy", "--rotvec", "0,0,1",
                       "--chunk-size", "10")  # fmt: skip
    assert code == 0
    assert "\r[##############################] 100.0%  40/40 points" in out
    assert out.rstrip().splitlines()[-1].lstrip("\r ").startswith("rotated 40 points")


def test_force_overwrites(capsys, tmp_path, cloud):
    (tmp_path / "o.npy").write_bytes(b"old")
    code, _, err = run(capsys, cloud, "-o", tmp_path / "o.npy", "--rotvec", "0,0,1")
    assert code == 2 and "already exists; pass force=True (--force)" in err
    assert (tmp_path / "o.npy").read_bytes() == b"old"
    code, _, _ = run(capsys, cloud, "-o", tmp_path / "o.npy", "--rotvec", "0,0,1", "--force")
    assert code == 0 and np.load(tmp_path / "o.npy").shape == (40, 3)


BAD = [
    ([], "one of the arguments --quat-xyzw --quat-wxyz --axis-angle --rotvec --euler --matrix"),
    (["--rotvec", "0,0,1", "--quat-xyzw", "0,0,0,1"], "not allowed with argument"),
    (["--rotvec", "0,0"], "expected --rotvec X,Y,Z (3 comma-separated numbers), got '0,0'"),
    (["--rotvec", "a,b,c"], "expected --rotvec X,Y,Z"),
    (["--quat-xyzw", "0,0,0,1", "--degrees"], "--degrees applies only to --axis-angle"),
    (["--quat-xyzw", "0,0,0,0"], "the rotation quaternion must not be zero"),
    (["--axis-angle", "0,0,0,1"], "the axis of --axis-angle must not be zero"),
    (["--euler", "xyzx", "1,2,3,4"], "expected --euler SEQ of 1 to 3 axes, got 'xyzx'"),
    (["--euler", "xyz", "1,2"], "expected --euler xyz A,B,C (3 comma-separated numbers)"),
    (["--euler", "xqz", "1,2,3"], "xqz"),
    (["--matrix", "NOFILE.txt"], "No such file or directory"),
    (["--matrix", "BAD.txt"], "got shape (2, 3)"),
    (["--matrix", "REFLECT.txt"], "determinant"),
    (["--rotvec", "0,0,1", "--about", "middle"], "expected --about origin, centroid or X,Y,Z"),
    (["--rotvec", "0,0,1", "--translate", "1,2,nan"], "expected --translate X,Y,Z"),
    (["--rotvec", "0,0,1", "--chunk-size", "0"], "Expected `chunk_size` to be at least 1"),
    (["--rotvec", "0,0,1", "--chunk-size", "ten"], "invalid int value: 'ten'"),
    (["--rotvec", "0,0,1", "--dtype", "int8"], "invalid choice: 'int8'"),
    (["--rotvec", "0,0,1", "--ply-format", "ascii"], "Expected `ply_format` to be one of"),
]


@pytest.mark.parametrize("args, msg", BAD, ids=[" ".join(a) or "none" for a, _ in BAD])
def test_bad_usage_exits_2_with_one_line(capsys, tmp_path, cloud, args, msg):
    (tmp_path / "BAD.txt").write_text("1 0 0\n0 1 0\n")
    (tmp_path / "REFLECT.txt").write_text("1 0 0\n0 1 0\n0 0 -1\n")
    files = ("NOFILE.txt", "BAD.txt", "REFLECT.txt")
    args = [str(tmp_path / a) if a in files else a for a in args]
    try:
        code, out, err = run(capsys, cloud, "-o", tmp_path / "o.npy", *args)
    except SystemExit as exc:  # argparse's own usage errors
        code = exc.code
        out, err = capsys.readouterr()
    assert code == 2
    assert len(err.strip().splitlines()) == 1, err
    assert err.startswith("quatkit rotate: error: ")
    assert msg in err, err
    assert not (tmp_path / "o.npy").exists()


@pytest.mark.parametrize(
    "name, data, msg",
    [
        ("t.npy", None, "Truncated or inconsistent"),
        ("u.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty half x\nend_header\n",
         "unknown PLY property type 'half'"),
        ("c.csv", "1,2,3\n1,2,x\n", "line 2: could not read 'x' as a number"),
        ("nope.npy", False, "does not exist"),
        ("in.npy", True, "is the input file"),
        ("o.dat", True, "Cannot tell the format of the input file"),
    ],
)  # fmt: skip
def test_bad_input_exits_2_with_one_line(capsys, tmp_path, cloud, name, data, msg):
    path = tmp_path / name
    if data is None:
        path.write_bytes(open(cloud, "rb").read()[:-8])
    elif isinstance(data, str):
        path.write_text(data)
    elif data is True and name != "in.npy":
        path.write_bytes(b"x")
    out = tmp_path / ("in.npy" if name == "in.npy" else "o.npy")
    code, _, err = run(capsys, path, "-o", out, "--rotvec", "0,0,1")
    assert code == 2 and len(err.strip().splitlines()) == 1 and msg in err, err


def test_interrupt_exits_130_without_output(capsys, tmp_path, cloud, monkeypatch):
    def stop(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(T.Plan, "points", stop)
    code, _, err = run(capsys, cloud, "-o", tmp_path / "o.npy", "--rotvec", "0,0,1")
    assert code == 130 and "interrupted" in err
    assert sorted(os.listdir(tmp_path)) == ["in.npy"]


def test_command_line_entry_point_on_the_sample(tmp_path):
    before = sha(sample_path())
    res = subprocess.run(
        [sys.executable, "-m", "quatkit", "rotate", sample_path(), "-o", tmp_path / "t.ply",
         "--axis-angle", "0,0,1,90", "--degrees", "--about", "centroid"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert res.stdout.startswith("rotated 2,000 points about the centroid")
    assert sha(sample_path()) == before
    res = subprocess.run([sys.executable, "-m", "quatkit", "rotate", sample_path(), "-o",
                          tmp_path / "t.ply", "--rotvec", "0,0,1"],
                         capture_output=True, text=True, timeout=300)  # fmt: skip
    assert res.returncode == 2 and res.stderr.count("\n") == 1


def test_example_script_runs(tmp_path):
    script = os.path.join(ROOT, "examples", "rotate_point_cloud.py")
    res = subprocess.run([sys.executable, script, str(tmp_path)], capture_output=True,
                         text=True, timeout=300)  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert "rotated 2,000 points" in res.stdout
    assert os.path.isfile(tmp_path / "sample_turned.ply")


def test_progress_counts_when_the_total_is_unknown(capsys, tmp_path, monkeypatch):
    (tmp_path / "p.xyz").write_text("1 2 3\n" * 25)
    monkeypatch.setattr(sys.stdout, "isatty", lambda: True)
    code, out, _ = run(capsys, tmp_path / "p.xyz", "-o", tmp_path / "o.xyz", "--rotvec",
                       "0,0,1", "--chunk-size", "10")  # fmt: skip
    assert code == 0 and "\r10 points  " in out and "rotated 25 points" in out
    assert "%" not in out.split("rotated")[0]


def test_sigint_in_a_real_process_leaves_only_the_input(tmp_path):
    import signal
    import time

    np.save(tmp_path / "in.npy", np.zeros((300_000, 3)))
    before = sha(tmp_path / "in.npy")
    # one point per chunk: seconds of work, so the signal lands in the middle of it
    proc = subprocess.Popen(
        [sys.executable, "-m", "quatkit", "rotate", tmp_path / "in.npy", "-o", tmp_path / "o.npy",
         "--rotvec", "0,0,1", "--chunk-size", "1"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    deadline = time.monotonic() + 120
    while not any(f.endswith(".part") for f in os.listdir(tmp_path)):
        assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read()
        time.sleep(0.01)
    time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "interrupted" in err
    assert sorted(os.listdir(tmp_path)) == ["in.npy"]
    assert sha(tmp_path / "in.npy") == before


def test_waiting_on_the_writer_is_interrupted_cleanly():
    # _run waits for the previous block's write with _result: a Ctrl-C while it waits
    # must arrive as KeyboardInterrupt (Future.result can turn it into a RuntimeError)
    from concurrent.futures import Future

    from quatkit.pointcloud import _stream

    done = Future()
    done.set_result(7)
    assert _stream._result(done) == 7
    failed = Future()
    failed.set_exception(OSError("disk full"))
    with pytest.raises(OSError, match="disk full"):
        _stream._result(failed)

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGALRM, interrupt)
    try:
        for _ in range(20):  # land the signal at different points of the wait
            with pytest.raises(KeyboardInterrupt):  # armed inside: a slow machine may
                signal.setitimer(signal.ITIMER_REAL, 0.003)  # deliver it at once
                _stream._result(Future())  # never completes
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)

"""The command line's last line of defence (``quatkit/cli.py``): a defect is one line
``internal error: ..., please report`` with exit status 70 and no traceback (unless
``QUATKIT_DEBUG=1``); input errors and missing optional packages are one line, exit 2;
warnings never reach stderr on their own line."""

import os
import subprocess
import sys
import warnings

import pytest

import quatkit.pointcloud.cli as pcli
from quatkit.cli import main


def _with_run(monkeypatch, fn):
    monkeypatch.setattr(pcli, "run", fn)
    return ["rotate", "in.npy", "-o", "out.npy", "--rotvec", "0,0,1"]


def test_internal_error_is_one_line_exit_70(monkeypatch, capsys):
    def broken(args):
        raise KeyError("oops\nsecond line")

    monkeypatch.delenv("QUATKIT_DEBUG", raising=False)
    assert main(_with_run(monkeypatch, broken)) == 70
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith("quatkit rotate: internal error: KeyError: ")
    assert "please report" in err and "Traceback" not in err


def test_debug_shows_the_traceback(monkeypatch):
    def broken(args):
        raise KeyError("oops")

    monkeypatch.setenv("QUATKIT_DEBUG", "1")
    with pytest.raises(KeyError, match="oops"):
        main(_with_run(monkeypatch, broken))


def test_recursion_and_memory_errors_are_internal(monkeypatch, capsys):
    for exc in (RecursionError("deep"), MemoryError()):
        def broken(args, exc=exc):
            raise exc

        monkeypatch.delenv("QUATKIT_DEBUG", raising=False)
        assert main(_with_run(monkeypatch, broken)) == 70
        assert type(exc).__name__ in capsys.readouterr().err


def test_input_errors_keep_exit_2(monkeypatch, capsys):
    def bad(args):
        raise ValueError("the file is wrong\nand more")

    assert main(_with_run(monkeypatch, bad)) == 2
    assert capsys.readouterr().err == "quatkit rotate: error: the file is wrong\n"


def test_missing_optional_package_is_exit_2(monkeypatch, capsys):
    def needs(args):
        raise ModuleNotFoundError("Reading .las needs 'laspy': pip install it", name="laspy")

    assert main(_with_run(monkeypatch, needs)) == 2
    want = "quatkit rotate: error: Reading .las needs 'laspy': pip install it\n"
    assert capsys.readouterr().err == want


def test_warnings_become_a_note_or_part_of_the_message(monkeypatch, capsys):
    def noisy(args):
        warnings.warn("invalid value encountered in cast", RuntimeWarning, stacklevel=1)
        print("summary")
        return 0

    assert main(_with_run(monkeypatch, noisy)) == 0
    out = capsys.readouterr()
    assert out.err == ""
    assert out.out == ("summary\nnote: 1 warning(s): RuntimeWarning: invalid value encountered "
                       "in cast\n")  # fmt: skip

    def noisy_fail(args):
        warnings.warn("overflow", RuntimeWarning, stacklevel=1)
        raise ValueError("bad header")

    assert main(_with_run(monkeypatch, noisy_fail)) == 2
    assert capsys.readouterr().err == (
        "quatkit rotate: error: bad header [1 warning(s): RuntimeWarning: overflow]\n"
    )


def test_real_process_has_no_traceback(tmp_path):
    """End to end: a file that used to raise inside NumPy is now one line, exit 2."""
    p = tmp_path / "bad.npy"
    p.write_bytes(b"\x93NUMPY\x01\x00\x10\x00{'descr': '<f8'" + b" " * 20)
    env = dict(os.environ)
    env.pop("QUATKIT_DEBUG", None)
    r = subprocess.run([sys.executable, "-m", "quatkit", "rotate", str(p), "-o",
                        str(tmp_path / "o.npy"), "--rotvec", "0,0,1"], capture_output=True,
                       text=True, env=env, timeout=120)  # fmt: skip
    assert r.returncode == 2, r.stderr
    assert r.stderr.count("\n") == 1 and "not a valid dictionary" in r.stderr
    assert sorted(os.listdir(tmp_path)) == ["bad.npy"]

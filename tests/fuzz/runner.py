"""Run fuzz cases: many in one child process (calling the CLI's ``main`` in-process), the
child under ``RLIMIT_AS``; the parent restarts it after a hang or a crash."""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import selectors
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import warnings

import numpy as np

MEM_LIMIT = 3 << 30
CASE_SECONDS = 20.0
SPECIAL = ("empty", "directory", "missing", "under_file", "out_folder_missing", "out_is_input")
OUTCOMES = ("ok", "refused", "traceback", "hang", "memory", "signal", "multiline", "stray",
            "modified", "accepted_bad", "bad_status")  # fmt: skip
BAD = OUTCOMES[2:]


class CaseTimeout(BaseException):
    """Raised by the alarm inside a case that runs too long (not an Exception, so no
    handler in quatkit swallows it)."""


def label(path: str, cmd: str) -> str:
    ext = os.path.splitext(path)[1].lower().lstrip(".")
    if ext == "ply":
        with open(path, "rb") as f:
            head = f.read(200)
        return "ply-binary" if b"binary" in head else "ply-ascii"
    if cmd == "bake" and ext in ("csv", "npz", "json"):
        return "clip-" + ext
    return ext


def plan(n: int, seed: int, seeds: list[tuple[str, str]]):
    """The cases, deterministically from ``seed``: (index, seed file, command, mutation)."""
    from .mutate import applicable

    cases = []
    for i in range(n):
        rng = np.random.default_rng([seed, i])
        path, cmd = seeds[int(rng.integers(0, len(seeds)))]
        kinds = applicable(path)
        if rng.random() < 0.04:
            kind = SPECIAL[int(rng.integers(0, len(SPECIAL)))]
        else:
            kind = kinds[int(rng.integers(0, len(kinds)))]
        cases.append((i, path, cmd, kind))
    return cases


def _argv(cmd: str, inp: str, out: str, rng) -> list[str]:
    if cmd == "rotate":
        extra = [["--axis-angle", "0,0,1,30", "--degrees"], ["--quat-xyzw", "0,0,0.5,0.5"],
                 ["--euler", "xyz", "10,20,30", "--degrees", "--about", "centroid"]]  # fmt: skip
        return ["rotate", inp, "-o", out, *extra[int(rng.integers(0, 3))]]
    return ["bake", inp, "-o", out, "--fps", str(rng.choice([10, 30, 24.5]))]


def _out_ext(cmd: str, path: str, rng) -> str:
    if cmd == "rotate":
        ext = os.path.splitext(path)[1].lower()
        if ext in (".las", ".laz"):
            return ext
        return str(rng.choice([ext, ".ply", ".npz", ".csv", ext]))
    return str(rng.choice([".json", ".glb", ".bvh", ".npz", ".csv", ".gltf"]))


def prepare(case, work: str):
    """Write the case's input; returns (argv, input path, output folder, must_refuse)."""
    from .mutate import MUTATORS

    i, path, cmd, kind = case
    rng = np.random.default_rng([i, 7919])
    d = os.path.join(work, f"case{i}")
    inp_dir, out_dir = os.path.join(d, "in"), os.path.join(d, "out")
    os.makedirs(inp_dir)
    os.makedirs(out_dir)
    ext = os.path.splitext(path)[1].lower()
    inp = os.path.join(inp_dir, "input" + ext)
    out = os.path.join(out_dir, "result" + _out_ext(cmd, path, rng))
    with open(path, "rb") as f:
        data = f.read()
    must = True
    if kind == "empty":
        data = b""
    elif kind == "directory":
        os.makedirs(inp)
        data = None
    elif kind == "missing":
        data = None
    elif kind == "under_file":
        with open(os.path.join(inp_dir, "plain"), "wb") as f:
            f.write(data)
        inp = os.path.join(inp_dir, "plain", "input" + ext)
        data = None
    elif kind == "out_folder_missing":
        out = os.path.join(out_dir, "nope", "result" + _out_ext(cmd, path, rng))
    elif kind == "out_is_input":
        out = inp
    else:
        data, must = MUTATORS[kind](rng, data, path)
    if data is not None:
        with open(inp, "wb") as f:
            f.write(data)
    return _argv(cmd, inp, out, rng), inp, out_dir, must


def _digest(path: str):
    if not os.path.isfile(path):
        return None
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def check(rc, err: str, inp: str, before, out_dir: str, argv, must: bool) -> str:
    """The outcome class of one finished case."""
    lines = [ln for ln in err.splitlines() if ln.strip()]
    if rc == "memory":
        return "memory"
    if rc == "traceback" or rc == 70 or rc == 1 or "Traceback" in err:
        return "traceback"
    if "MemoryError" in err:
        return "memory"
    if rc not in (0, 2):
        return "bad_status"
    if len(lines) > 1:
        return "multiline"
    if _digest(inp) != before:
        return "modified"
    left = sorted(os.listdir(out_dir)) if os.path.isdir(out_dir) else []
    out = argv[argv.index("-o") + 1]
    want = [os.path.basename(out)] if rc == 0 and os.path.dirname(out) == out_dir else []
    if rc == 0 and out == inp:
        want = []
    if left != want:
        return "stray"
    if rc == 0:
        return "accepted_bad" if must else "ok"
    return "refused" if len(lines) == 1 else "bad_status"


def run_in_process(argv) -> tuple[object, str]:
    """``quatkit.cli.main(argv)`` with stdout and stderr captured; (status, stderr)."""
    from quatkit.cli import main

    err = io.StringIO()
    with warnings.catch_warnings():
        warnings.simplefilter("always")  # a fresh process shows every warning once
        for cat in (ResourceWarning, DeprecationWarning, PendingDeprecationWarning, ImportWarning):
            warnings.simplefilter("ignore", cat)  # hidden by Python's default filters
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            try:
                rc = main(argv)
            except SystemExit as exc:
                rc = exc.code if isinstance(exc.code, int) else 1
            except MemoryError:
                return "memory", err.getvalue()
            except CaseTimeout:
                raise
            except BaseException as exc:  # noqa: BLE001 - a traceback is the finding
                return "traceback", err.getvalue() + f"{type(exc).__name__}: {exc}"
    return rc, err.getvalue()


def _alarm(signum, frame):
    raise CaseTimeout


def child(seed: int, n: int, start: int, work: str, real: list[str], seconds: float, fd: int):
    """The child's loop: run cases ``start..n-1``, one JSON line per event on ``fd``."""
    from .seeds import make_seeds

    out = os.fdopen(fd, "w", buffering=1)
    seeds = make_seeds(os.path.join(work, "seeds"), real)
    cases = plan(n, seed, seeds)
    signal.signal(signal.SIGALRM, _alarm)
    for case in cases[start:]:
        i, path, cmd, kind = case
        out.write(json.dumps({"start": i, "format": label(path, cmd), "kind": kind}) + "\n")
        argv, inp, out_dir, must = prepare(case, work)
        before = _digest(inp)
        signal.setitimer(signal.ITIMER_REAL, seconds)
        try:
            rc, err = run_in_process(argv)
        except CaseTimeout:
            rc, err = "hang", ""
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
        res = "hang" if rc == "hang" else check(rc, err, inp, before, out_dir, argv, must)
        out.write(json.dumps({"done": i, "format": label(path, cmd), "kind": kind,
                              "outcome": res, "rc": str(rc), "stderr": err[-400:],
                              "argv": argv[:1] + [os.path.basename(path)]}) + "\n")  # fmt: skip
        shutil.rmtree(os.path.join(work, f"case{i}"), ignore_errors=True)


def _limit(mem: int):
    def f():
        import resource

        resource.setrlimit(resource.RLIMIT_AS, (mem, mem))

    return f


def fuzz(n: int, seed: int = 0, real=(), mem: int = MEM_LIMIT, seconds: float = CASE_SECONDS,
         log=None) -> list[dict]:  # fmt: skip
    """Run ``n`` cases; returns one record per case (see :data:`OUTCOMES`)."""
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    results: dict[int, dict] = {}
    start = 0
    with tempfile.TemporaryDirectory(prefix="quatkit-fuzz-") as work:
        while start < n:
            r, w = os.pipe()
            code = ("import sys; from tests.fuzz.runner import child; "
                    f"child({seed}, {n}, {start}, {work!r}, {list(real)!r}, {seconds}, {w})")
            env = dict(os.environ, PYTHONPATH=root + os.pathsep + os.environ.get("PYTHONPATH", ""))
            proc = subprocess.Popen([sys.executable, "-c", code], pass_fds=(w,), cwd=root,
                                    preexec_fn=_limit(mem), env=env, stdout=subprocess.DEVNULL,
                                    stderr=subprocess.PIPE)  # fmt: skip
            os.close(w)
            current, status, started = None, None, {}
            sel = selectors.DefaultSelector()
            sel.register(r, selectors.EVENT_READ)
            buf = b""
            deadline = time.monotonic() + seconds * 3 + 120  # the first case builds the seeds
            while True:
                if not sel.select(timeout=max(0.0, deadline - time.monotonic())):
                    status = "hang"
                    proc.kill()
                    break
                chunk = os.read(r, 65536)
                if not chunk:
                    break
                buf += chunk
                *lines, buf = buf.split(b"\n")
                for ln in lines:
                    ev = json.loads(ln)
                    if "start" in ev:
                        current, started = ev["start"], ev
                    else:
                        results[ev["done"]] = ev
                        current = None
                        if log:
                            log(ev)
                    deadline = time.monotonic() + seconds * 3
            os.close(r)
            proc.wait()
            err = proc.stderr.read().decode(errors="replace")
            proc.stderr.close()
            if current is None:
                if len(results) < n - start and start == 0 and not results:
                    raise RuntimeError(f"the fuzz child failed before any case:\n{err}")
                start = max(results, default=-1) + 1
                continue
            # the child died or hung inside case `current`
            outcome = status or ("memory" if "memory allocation" in err else "signal")
            results[current] = {"done": current, "format": started.get("format", "?"),
                                "kind": started.get("kind", "?"), "outcome": outcome,
                                "rc": str(proc.returncode), "stderr": err[-400:]}  # fmt: skip
            if log:
                log(results[current])
            start = current + 1
    return [results[i] for i in sorted(results)]


def subprocess_case(argv, mem: int = MEM_LIMIT, seconds: float = 60.0):
    """One case as a true ``python -m quatkit`` process: (status, stderr)."""
    try:
        p = subprocess.run([sys.executable, "-m", "quatkit", *argv], capture_output=True,
                           text=True, timeout=seconds, preexec_fn=_limit(mem))  # fmt: skip
    except subprocess.TimeoutExpired:
        return "hang", ""
    return p.returncode, p.stderr


def replay(seed: int, n: int, index: int, real=(), keep: str | None = None) -> None:
    """Run case ``index`` of a run in this process, its errors shown in full
    (``QUATKIT_DEBUG=1``); ``keep`` copies its input there."""
    from quatkit.cli import main

    from .seeds import make_seeds

    os.environ["QUATKIT_DEBUG"] = "1"
    with tempfile.TemporaryDirectory(prefix="quatkit-fuzz-") as work:
        seeds = make_seeds(os.path.join(work, "seeds"), list(real))
        case = plan(max(n, index + 1), seed, seeds)[index]
        argv, inp, out_dir, must = prepare(case, work)
        print(f"case {index}: {case[3]} of {os.path.basename(case[1])}: quatkit {' '.join(argv)}"
              f" (must refuse: {must})")  # fmt: skip
        if keep and os.path.isfile(inp):
            shutil.copy(inp, keep)
        print("status", main(argv))

"""Start-up: what ``import quatkit`` and the command line load, sub-commands that fail
loudly, and a warm cache that compiles nothing."""

import json
import os
import re
import subprocess
import sys

import pytest

import quatkit
from quatkit import cli

HEAVY = ("numpy", "numba", "scipy")


def run_py(code: str, timeout: float = 900) -> str:
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=timeout)  # fmt: skip
    assert r.returncode == 0, r.stdout + r.stderr
    return r.stdout


def test_import_quatkit_loads_neither_numpy_nor_numba():
    out = run_py(
        "import sys, json, quatkit, quatkit.animation, quatkit.pointcloud, quatkit.bench\n"
        f"print(json.dumps([m for m in {HEAVY!r} if m in sys.modules]))\n"
    )
    assert json.loads(out) == []


def test_every_public_name_resolves_on_first_use():
    out = run_py(
        "import quatkit\n"
        "ns = {}\n"
        "exec('from quatkit import *', ns)\n"
        "missing = [n for n in quatkit.__all__ if n not in ns]\n"
        "print(len(ns) - 1, missing, 'rotate' in dir(quatkit), quatkit.interpolate.slerp is"
        " quatkit.slerp)\n"
    )
    assert out.split() == [str(len(quatkit.__all__)), "[]", "True", "True"]


@pytest.mark.parametrize("package", ["quatkit", "quatkit.animation", "quatkit.pointcloud"])
def test_lazy_names_are_the_modules_objects(package):
    import importlib

    pkg = importlib.import_module(package)
    for name in pkg.__all__:
        value = getattr(pkg, name)
        assert value is not None, name
    with pytest.raises(AttributeError, match="no attribute 'no_such_name'"):
        pkg.no_such_name  # noqa: B018


@pytest.mark.parametrize("command", ["", "info", "warmup", "bench", "rotate", "bake"])
def test_help_loads_neither_numpy_nor_numba(command):
    argv = [command, "--help"] if command else ["--help"]
    out = run_py(
        "import sys, json, contextlib, io\n"
        "from quatkit.cli import main\n"
        "buf = io.StringIO()\n"
        "with contextlib.redirect_stdout(buf):\n"
        "    try:\n"
        f"        main({argv!r})\n"
        "    except SystemExit as e:\n"
        "        code = e.code\n"
        f"print(json.dumps([code, [m for m in {HEAVY!r} if m in sys.modules],"
        " 'usage: quatkit' in buf.getvalue()]))\n"
    )
    assert json.loads(out) == [0, [], True]


def test_the_program_freezes_the_collector_only_on_its_way_out(tmp_path):
    """``python -m quatkit`` (and the console script, the same ``console``) leaves the
    shutdown's garbage collection nothing to walk, after its output is complete; ``main``
    called in a process that goes on leaves the collector alone."""
    import numpy as np

    src, dst = tmp_path / "p.npy", tmp_path / "out.npy"
    pts = np.random.default_rng(3).standard_normal((10, 3))
    np.save(src, pts)
    args = ["rotate", str(src), "-o", str(dst), "--rotvec", "0,0,1.5"]
    out = run_py(
        "import gc, json, sys\n"
        "from quatkit.cli import main, console\n"
        f"status = main({args + ['--force']!r})\n"
        "frozen_after_main = gc.get_freeze_count()\n"
        f"sys.argv = ['quatkit'] + {args + ['--force']!r}\n"
        "status2 = console()\n"
        "print(json.dumps([status, frozen_after_main, status2, gc.get_freeze_count() > 0]))\n"
    )
    assert json.loads(out.splitlines()[-1]) == [0, 0, 0, True]
    r = subprocess.run([sys.executable, "-m", "quatkit", *args, "--force"],
                       capture_output=True, text=True, timeout=900)  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert "rotated 10 points" in r.stdout + r.stderr
    want = quatkit.rotate(quatkit.from_rotvec(np.array([0.0, 0.0, 1.5])), pts)
    np.testing.assert_allclose(np.load(dst), want, rtol=0, atol=1e-15)


def test_a_sub_command_that_cannot_be_imported_is_an_error(monkeypatch):
    monkeypatch.setitem(cli.COMMANDS, "broken", "quatkit._no_such_module")
    with pytest.raises(ModuleNotFoundError, match="quatkit._no_such_module"):
        cli.build_parser()


def test_a_warmup_module_that_cannot_be_imported_is_an_error(monkeypatch):
    from quatkit import _cli_tools

    monkeypatch.setattr(_cli_tools, "WARMUP_MODULES", ("quatkit._no_such_module",))
    with pytest.raises(ModuleNotFoundError, match="quatkit._no_such_module"):
        _cli_tools.warmup()


def test_bench_always_offers_the_interpolation_ops():
    from quatkit.bench import ops

    registry, _ = ops.registry(libs=("quatkit",))
    for name in ops.INTERP_OPS:
        assert "quatkit" in registry[name].impls, name


# A second process after `quatkit warmup` must load every kernel it needs from the cache:
# any numba compile there (a kernel or one of numba's own helpers) is a specialisation
# that every process pays for again. Besides the warmup itself, the two file commands run
# on inputs large enough for the threaded kernels (a memory-mapped .npy, a 19-joint BVH).
_COMPILES_AFTER_WARMUP = """
import json, os, sys
import numba.core.event as ev
import numpy as np

names = []

class Record(ev.Listener):
    def on_start(self, event):
        d = event.data["dispatcher"]
        names.append(f"{d.py_func.__module__}.{d.py_func.__qualname__} {event.data['args']}")

    def on_end(self, event):
        pass

ev.register("numba:compile", Record())
from quatkit._cli_tools import warmup
from quatkit.cli import main

folder = sys.argv[1]
seen = {}
compiled, loaded, _ = warmup()
seen["warmup"], names[:] = list(names), []
for n in (10, 10_000):
    src = os.path.join(folder, f"p{n}.npy")
    np.save(src, np.random.default_rng(0).standard_normal((n, 3)))
    assert main(["rotate", src, "-o", src + ".out.npy", "--euler", "xyz", "10,20,30",
                 "--degrees", "--about", "centroid"]) == 0
seen["rotate"], names[:] = list(names), []
bvh = os.path.join(folder, "walk.bvh")
joints, frames = 19, 455
lines = ["HIERARCHY"]
for j in range(joints):
    lines += [("ROOT" if j == 0 else "JOINT") + f" j{j}", "{", "OFFSET 0 1 0",
              "CHANNELS " + ("6 Xposition Yposition Zposition " if j == 0 else "3 ")
              + "Zrotation Xrotation Yrotation"]
lines += ["End Site", "{", "OFFSET 0 1 0", "}"] + ["}"] * joints
ang = np.random.default_rng(1).uniform(-90, 90, (frames, 3 * joints + 3))
lines += ["MOTION", f"Frames: {frames}", "Frame Time: 0.033333"]
lines += [" ".join(f"{x:.3f}" for x in row) for row in ang]
with open(bvh, "w") as f:
    f.write("\\n".join(lines) + "\\n")
assert main(["bake", bvh, "-o", os.path.join(folder, "walk.glb"), "--fps", "30"]) == 0
seen["bake"], names[:] = list(names), []
# library calls of a size between the serial flat kernels' smallest batch and the
# threading threshold, and threaded calls that take the 2-D kernels (a broadcast
# operand), in both precisions
import quatkit as qk
for dt in (np.float64, np.float32):
    for n in (1000, 5000):
        q = qk.random(n, rng=n).astype(dt)
        p = qk.random(n, rng=n + 1).astype(dt)
        v = np.random.default_rng(n).standard_normal((n, 3)).astype(dt)
        t = np.linspace(0, 1, n).astype(dt)
        qk.multiply(q, p), qk.multiply(q[:1], p), qk.rotate(q, v), qk.rotate(q[0], v)
        qk.normalize(q), qk.conjugate(q), qk.inverse(q), qk.exp(q / 4), qk.log(q)
        qk.power(q, t), qk.power(q[:1], t), qk.slerp(q, p, t), qk.nlerp(q, p, t)
        qk.from_rotvec(qk.to_rotvec(q)), qk.from_axis_angle(*qk.to_axis_angle(q))
        qk.from_axis_angle(v[:1], t), qk.to_matrix(q), qk.from_matrix(qk.to_matrix(q))
        qk.from_euler("xyz", qk.to_euler(q, "xyz"))
        qk.rotate(q[:1], v), qk.dot(q[:1], p), qk.rigid.apply(q[:1], v[:1], v)
        qk.slerp(q[:1], p, t), qk.squad(q[:1], p, q, p, t)
seen["library"] = list(names)
print("RESULT " + json.dumps([compiled, loaded, seen]))
"""


def test_a_warm_process_compiles_nothing_after_warmup(tmp_path):
    first = subprocess.run([sys.executable, "-m", "quatkit", "warmup"], capture_output=True,
                           text=True, timeout=900)  # fmt: skip
    assert first.returncode == 0, first.stderr
    m = re.match(r"compiled (\d+) kernel specialisations, loaded (\d+) from the cache",
                 first.stdout)  # fmt: skip
    assert m, first.stdout
    # every core kernel, both dtypes, serial and threaded: compiled now or cached before
    assert int(m.group(1)) + int(m.group(2)) >= 80
    r = subprocess.run([sys.executable, "-c", _COMPILES_AFTER_WARMUP, str(tmp_path)],
                       capture_output=True, text=True, timeout=900)  # fmt: skip
    assert r.returncode == 0, r.stdout + r.stderr
    line = [ln for ln in r.stdout.splitlines() if ln.startswith("RESULT ")][-1]
    compiled, loaded, seen = json.loads(line[len("RESULT "):])
    assert seen == {"warmup": [], "rotate": [], "bake": [], "library": []}, seen
    assert compiled == 0
    assert loaded >= 80


_WARM_PROBE = """
import json, sys
from quatkit import _cli_tools
_cli_tools.WARMUP_MODULES = ("tests.cli._warm_probe",)
print(json.dumps(_cli_tools.warmup(jobs=int(sys.argv[1]))[:2]))
"""


@pytest.mark.parametrize("jobs", [1, 2])
def test_warmup_in_worker_processes_leaves_everything_cached(tmp_path, jobs):
    """``jobs=2``: the workers compile (one specialisation per dtype), and this process
    then loads every one of them from the cache instead of compiling it again."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [root, env.get("PYTHONPATH")]))
    run = [sys.executable, "-c", _WARM_PROBE, str(jobs)]
    first = subprocess.run(run, capture_output=True, text=True, timeout=300, env=env)
    assert first.returncode == 0, first.stderr
    compiled, loaded = json.loads(first.stdout.splitlines()[-1])
    assert compiled == 2
    assert loaded == (2 if jobs > 1 else 0)
    again = subprocess.run(run, capture_output=True, text=True, timeout=300, env=env)
    assert again.returncode == 0, again.stderr
    assert json.loads(again.stdout.splitlines()[-1]) == [0, 2]


def test_warmup_jobs_must_be_a_positive_whole_number():
    from quatkit.cli import build_parser

    for bad in ("0", "-1", "two"):
        with pytest.raises(SystemExit):
            build_parser().parse_args(["warmup", "--jobs", bad])
    assert build_parser().parse_args(["warmup", "-j", "3"]).jobs == 3


def test_warmup_verbose_lists_compile_times_slowest_first():
    import numba

    from quatkit._cli_tools import _CompileTimes

    def fresh(k):  # a new function each time, so numba must compile it
        src = f"def f_{k}(x):\n    s = 0.0\n    for i in range(x.shape[0]):\n        s += x[i]" \
              f" * {k}.0\n    return s\n"
        ns = {}
        exec(src, ns)
        return numba.njit(ns[f"f_{k}"])

    import numpy as np

    times = _CompileTimes()
    with times:
        fast = fresh(1)
        fast(np.ones(3))
        slow = fresh(2)
        slow(np.ones(3))
        slow(np.ones(3, np.float32))  # a second specialisation of the same kernel
    fresh(3)(np.ones(3))  # after the context: not listed
    table = times.table()
    names = [line.split()[0] for line in table[1:]]
    assert sorted(n.rsplit(".", 1)[-1] for n in names) == ["f_1", "f_2"]
    counts = {line.split()[0].rsplit(".", 1)[-1]: int(line.split()[1]) for line in table[1:]}
    assert counts == {"f_1": 1, "f_2": 2}
    totals = [float(line.split()[2]) for line in table[1:]]
    assert totals == sorted(totals, reverse=True) and all(t > 0 for t in totals)
    assert _CompileTimes().table() == ["nothing compiled: every kernel came from the cache"]


_CACHE_PROBE = """
import json, sys
from quatkit._kernels import _jit
if sys.argv[1] == "changed":  # as if a helper module of the kernels had changed
    _jit._HELPERS_STAMP = (("_layout.py", 0.0, 0),)
import numpy as np
import quatkit as qk
qk.conjugate(np.tile([0.0, 0.0, 0.0, 1.0], (100, 1)))
print(json.dumps(_jit.cache_counts()))
"""


def test_a_change_in_any_kernel_source_file_makes_the_cache_stale(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))

    def counts(mode):
        r = subprocess.run([sys.executable, "-c", _CACHE_PROBE, mode], capture_output=True,
                           text=True, timeout=600, env=env)  # fmt: skip
        assert r.returncode == 0, r.stderr
        return json.loads(r.stdout.splitlines()[-1])

    assert counts("same")[0] >= 1  # compiled and saved
    again = counts("same")
    assert again[0] == 0 and again[1] >= 1  # loaded
    assert counts("changed")[0] >= 1  # another stamp of the helpers: compiled again
    from quatkit._kernels import _jit, algebra

    stamp = _jit._helpers_stamp()
    assert {"_layout.py", "_mathfn.py", os.path.join("interpolate", "_slerp.py")} <= {
        f[0] for f in stamp
    }
    assert algebra.conjugate.serial._cache._cache_file._source_stamp[1] == stamp

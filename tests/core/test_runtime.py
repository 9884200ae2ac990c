"""Import cost, compile-on-first-use, the disk cache, user @njit code, info/warmup."""

import json
import os
import subprocess
import sys

import numba
import numpy as np
import pytest

import quatkit as qk
from quatkit import kernels


def run_py(code, env=None, timeout=600):
    full = dict(os.environ)
    full.update(env or {})
    r = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=full, timeout=timeout
    )
    assert r.returncode == 0, r.stdout + r.stderr
    return r.stdout


def best_import_time(module, runs=3):
    code = f"import time; t=time.perf_counter(); import {module}; print(time.perf_counter()-t)"
    return min(float(run_py(code).strip()) for _ in range(runs))


def test_import_compiles_nothing():
    out = run_py(
        "import quatkit, sys\n"
        "[getattr(quatkit, name) for name in quatkit.__all__]  # load every public module\n"
        "from quatkit._kernels import _jit\n"
        "loaded = sum(len(d.overloads) for _, d in _jit.REGISTRY)\n"
        "print(_jit.compiled_signatures(), loaded, len(_jit.REGISTRY) > 20)\n"
    )
    compiled, loaded, registered = out.split()
    assert compiled == "0" and loaded == "0" and registered == "True"


def test_import_costs_about_as_much_as_numba():
    t_numba = best_import_time("numba")
    t_qk = best_import_time("quatkit")
    assert t_qk <= t_numba + 0.35, (t_qk, t_numba)


def test_cache_can_be_switched_off():
    out = run_py(
        "import quatkit as qk\n"
        "from quatkit._kernels import algebra\n"
        "one = [0.0, 0.0, 0.0, 1.0]\n"
        "print(type(algebra.multiply.serial._cache).__name__, qk.multiply(one, one))\n",
        env={"QUATKIT_CACHE": "0"},
    )
    assert out.startswith("NullCache [0. 0. 0. 1.]")


def test_unwritable_cache_location_never_breaks_a_call(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory")
    out = run_py(
        "import numpy as np, quatkit as qk\n"
        "from quatkit._kernels import algebra\n"
        "q = qk.random(3, rng=0)\n"
        "print(type(algebra.multiply.serial._cache).__name__,"
        " np.allclose(qk.rotate(q, qk.rotate(q, np.ones((3, 3))), inverse=True), 1))\n",
        env={
            "NUMBA_CACHE_DIR": str(blocker / "cache"),
            "NUMBA_CACHE_LOCATOR_CLASSES": "UserProvidedCacheLocator",
        },
    )
    assert out.split() == ["NullCache", "True"]


def test_cache_is_written_and_reused(tmp_path):
    env = {"NUMBA_CACHE_DIR": str(tmp_path)}
    code = (
        "import quatkit as qk\n"
        "from quatkit._kernels import algebra\n"
        "qk.normalize([1.0, 2, 3, 4])\n"
        "print(algebra.normalize.serial.stats.cache_hits.__len__())\n"
    )
    first = run_py(code, env)
    files = list(tmp_path.rglob("*.nbi"))
    assert files, "no cache index written"
    second = run_py(code, env)
    assert first.strip() == "0" and second.strip() == "1"


def test_scalar_kernels_in_user_njit_code():
    @numba.njit
    def spin(q, pts, out):
        for i in range(pts.shape[0]):
            p = kernels.qrotate(q, (pts[i, 0], pts[i, 1], pts[i, 2]))
            out[i, 0] = p[0]
            out[i, 1] = p[1]
            out[i, 2] = p[2]

    @numba.njit
    def chain(qs):
        acc = (0.0, 0.0, 0.0, 1.0)
        for i in range(qs.shape[0]):
            acc = kernels.qmul(acc, qs[i])
        return kernels.qnormalize(acc)

    q = qk.random(None, rng=1)
    pts = np.random.default_rng(1).normal(size=(10, 3))
    out = np.empty_like(pts)
    spin(q, pts, out)
    np.testing.assert_allclose(out, qk.rotate(q, pts), atol=1e-15)
    qs = qk.random(5, rng=2)
    want = qs[0]
    for x in qs[1:]:
        want = qk.multiply(want, x)
    np.testing.assert_allclose(chain(qs), qk.normalize(want), atol=1e-15)


@pytest.mark.parametrize("name", ["qslerp", "qnlerp"])
def test_interpolation_helpers_exported(name):
    assert name in kernels.__all__
    fn = getattr(kernels, name)

    @numba.njit
    def half(a, b):
        return fn(a, b, 0.5)

    a = np.array([0.0, 0, 0, 1])
    b = qk.from_axis_angle([0, 0, 1], 1.0)
    np.testing.assert_allclose(half(a, b), qk.from_axis_angle([0, 0, 1], 0.5), atol=1e-15)


def test_cli_info():
    r = subprocess.run([sys.executable, "-m", "quatkit", "info"], capture_output=True,
                       text=True, timeout=300)  # fmt: skip
    assert r.returncode == 0, r.stderr
    for key in ("numba", "threading layer", "threads", "cache", "SVML", "streaming stores"):
        assert key in r.stdout


def test_cli_without_command_prints_help():
    r = subprocess.run(
        [sys.executable, "-m", "quatkit"], capture_output=True, text=True, timeout=300
    )
    assert r.returncode == 2 and "COMMAND" in r.stdout


_RACE_MODULE = '''
from quatkit._kernels._jit import serial


@serial
def tag(x):
    return x.itemsize * 10 + x.ndim
'''

_RACE = """
import json, sys, time
import numpy as np
import numba.core.caching as caching

save_index = caching.IndexDataCacheFile._save_index


def slow(self, overloads):  # widen numba's window between reading and writing its index
    time.sleep(0.03)
    return save_index(self, overloads)


caching.IndexDataCacheFile._save_index = slow
sys.path.insert(0, sys.argv[1])
import race_probe

cases = [(d, nd) for d in (np.int8, np.int16, np.int32, np.int64, np.uint8, np.uint16,
                           np.float32, np.float64, np.complex64, np.complex128)
         for nd in (1, 2, 3)]
part = {"even": cases[::2], "odd": cases[1::2], "all": cases}[sys.argv[2]]
wrong = [(np.dtype(d).name, nd) for d, nd in part
         if race_probe.tag(np.zeros((1,) * nd, d)) != np.dtype(d).itemsize * 10 + nd]
print(json.dumps([sum(race_probe.tag.stats.cache_hits.values()), wrong]))
"""


def test_processes_compiling_one_kernel_at_once_keep_the_cache_whole(tmp_path):
    # numba's cache index is read, updated and written back by each save; two processes
    # saving different specialisations of one kernel at once lost entries (or paired
    # one with the other's machine code) until quatkit locked the cache folder
    (tmp_path / "race_probe.py").write_text(_RACE_MODULE)
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    run = [sys.executable, "-c", _RACE, str(tmp_path)]
    procs = [subprocess.Popen(run + [part], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True, env=env) for part in ("even", "odd")]  # fmt: skip
    for p in procs:
        out, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
        assert json.loads(out)[1] == []
    r = subprocess.run(run + ["all"], capture_output=True, text=True, timeout=300, env=env)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout) == [30, []]  # every specialisation loaded, each right


_NO_LOCKS = """
import errno, fcntl, sys
def no_locks(*args):
    raise OSError(errno.ENOLCK, "No locks available")
fcntl.lockf = no_locks
sys.path.insert(0, sys.argv[1])
import numpy as np
import race_probe
print(race_probe.tag(np.zeros(3)), race_probe.tag(np.zeros((2, 2), np.float32)))
"""


def test_a_cache_folder_without_locks_never_breaks_a_call(tmp_path):
    (tmp_path / "race_probe.py").write_text(_RACE_MODULE)
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    for _ in range(2):  # compile and save, then load
        r = subprocess.run([sys.executable, "-c", _NO_LOCKS, str(tmp_path)], capture_output=True,
                           text=True, timeout=300, env=env)  # fmt: skip
        assert r.returncode == 0, r.stderr
        assert r.stdout.split() == ["81", "42"]


_CHUNK_SWEEP = """
import json, resource
from quatkit._kernels import _jit

def leaf():
    return 0

def deep(n, calls):
    if n:
        return deep(n - 1, calls)
    for _ in range(calls):
        leaf()
    return 0

def sweep():  # a loop of calls at every depth to ~50 KiB of frames: across chunk bounds
    for depth in range(400):
        deep(depth, 2000)

def faults(fn, *args):
    f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    fn(*args)
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0

print(json.dumps([faults(_jit._run_on_own_chunk, sweep, (), {}), faults(sweep)]))
"""


@pytest.mark.skipif(sys.platform == "win32", reason="resource.getrusage is POSIX")
def test_compiles_run_on_a_frame_chunk_of_their_own():
    # CPython 3.11/3.12 map and unmap a 16 KiB chunk of frames on every call across a
    # chunk boundary (gh-142183): numba's deep compiler recursion sat on one, and a first
    # call spent 0.8 s in the system. Calls loop at every depth of a sweep here: on
    # quatkit's chunk for compiles they never cross a boundary, so they touch no new
    # page (outside it, a 3.11 interpreter faults 1300 pages or more)
    own, plain = json.loads(run_py(_CHUNK_SWEEP))
    assert own < 200, (own, plain)


def test_every_kernel_compiles_through_the_chunk_guard_and_a_failed_compile_resets_it():
    from quatkit._kernels import _jit
    from quatkit._kernels.algebra import multiply

    assert all(
        "on_own_chunk" in d._compile_for_args.__qualname__
        and "on_own_chunk" in d.compile.__qualname__
        for _, d in _jit.REGISTRY
    )
    with pytest.raises(numba.core.errors.TypingError):
        multiply.serial(np.zeros((2, 4)), "not an array", np.zeros((2, 4)))
    assert not getattr(_jit._COMPILING, "active", False)
    assert np.array_equal(qk.multiply([0.0, 0, 0, 1], [0.0, 0, 0, 1]), [0.0, 0, 0, 1])

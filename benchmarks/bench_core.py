"""The core speed figures: every op of the registry at N = --bench-n for each installed
library, the one-call latency at N = 1, and the peak memory of each quatkit op.

Run: ``pytest benchmarks/bench_core.py --benchmark-enable`` (see conftest.py).
"""

from __future__ import annotations

import json
import subprocess
import sys
import time

import numpy as np
import pytest
from conftest import record

from quatkit.bench.ops import REFERENCE, registry
from quatkit.bench.runner import gate

OPS, NOTES = registry()
CORE = ["rotate", "rotate_one", "multiply", "normalize", "to_matrix", "from_matrix",
        "from_euler", "to_euler", "to_rotvec", "from_rotvec", "slerp", "sample_slerp",
        "sample_squad"]
CASES = [(name, lib) for name in CORE if name in OPS for lib in OPS[name].impls]
_REF: dict = {}
# seconds: a library whose single call is slower than this is reported, not timed
MAX_CALL = 10.0


def _reference(op, n, dtype):
    key = (op.name, n, dtype)
    if key not in _REF:
        _REF.clear()  # one reference alive at a time: they are large at N = 1e6
        inputs = op.make(n, dtype)
        ref = op.impls[REFERENCE]
        out = ref.output(ref.run(*(ref.prepare(*inputs) if ref.prepare else inputs)))
        _REF[key] = (inputs, out)
    return _REF[key]


def _rounds(fn) -> tuple[int, int]:
    """(rounds, iterations) giving about a second per case, at least 5 rounds."""
    t0 = time.perf_counter()
    fn()
    dt = max(time.perf_counter() - t0, 1e-9)
    iterations = max(1, int(2e-3 / dt))
    return max(5, min(200, int(1.0 / (dt * iterations)))), iterations


def _estimate(op, impl, n, dtype) -> tuple[float, int]:
    """(estimated seconds of one call at ``n``, the size it was measured at): the second
    of two calls at n // 100 (the first may compile), scaled up linearly."""
    k = max(1, n // 100)
    small = op.make(k, dtype)
    args = impl.prepare(*small) if impl.prepare else small
    impl.run(*args)
    t0 = time.perf_counter()
    impl.run(*args)
    return (time.perf_counter() - t0) * n / k, k


def _bench(benchmark, name, lib, n, dtype, include_prepare=False):
    op = OPS[name]
    impl = op.impls[lib]
    if impl.float64_only and dtype != np.float64:
        pytest.skip(f"{lib}: float64 only")
    if n >= 10_000:  # a call that would be far too slow is not made at full size at all
        est, k = _estimate(op, impl, n, dtype)
        if est > 2 * MAX_CALL:
            pytest.skip(f"{lib} {name}: one call estimated at {est:.0f} s from N = {k} "
                        f"(over {MAX_CALL} s), not timed")  # fmt: skip
    inputs, reference = _reference(op, n, dtype)
    args = impl.prepare(*inputs) if impl.prepare else inputs
    t0 = time.perf_counter()
    res = impl.run(*args)
    first = time.perf_counter() - t0
    ok, err = gate(op, impl.output(res), reference, dtype)
    del res
    assert ok, f"{lib} {name} disagrees with scipy (max error {err:.3g}): not timed"
    if first > MAX_CALL:
        pytest.skip(f"{lib} {name}: one call took {first:.1f} s (over {MAX_CALL} s), not timed")
    if include_prepare:
        def fn():
            return impl.run(*impl.prepare(*inputs))
        target, targs = fn, ()
    else:
        def fn():
            return impl.run(*args)
        # the library's own function, called by pytest-benchmark itself: no wrapper call
        # inside the timing (at N = 1 it would cost ~0.3 us of every library's time)
        target, targs = impl.run, tuple(args)
    rounds, iterations = _rounds(fn)
    benchmark.pedantic(target, args=targs, rounds=rounds, iterations=iterations, warmup_rounds=1)
    label = f"{lib} incl. from_quat" if include_prepare else lib
    record(name, label, n, benchmark)


@pytest.mark.parametrize("name, lib", CASES, ids=[f"{a}-{b}" for a, b in CASES])
def test_op(benchmark, name, lib, bench_n, bench_dtype):
    benchmark.group = f"{name} N={bench_n}"
    _bench(benchmark, name, lib, bench_n, bench_dtype)


@pytest.mark.parametrize("name", ["rotate", "rotate_one"])
def test_scipy_including_from_quat(benchmark, name, bench_n, bench_dtype):
    """scipy with the Rotation object built inside the timing."""
    benchmark.group = f"{name} N={bench_n}"
    _bench(benchmark, name, "scipy", bench_n, bench_dtype, include_prepare=True)


def test_to_matrix_into_reused_out(benchmark, bench_n, bench_dtype):
    """``to_matrix(q, out=buf)`` with one buffer for every call: the conversion without
    the first touch of a fresh result (scipy's figure is its ``as_matrix``)."""
    import quatkit as qk

    benchmark.group = f"to_matrix N={bench_n}"
    inputs, reference = _reference(OPS["to_matrix"], bench_n, bench_dtype)
    (q,) = inputs
    buf = np.empty(q.shape[:-1] + (3, 3), q.dtype)
    ok, err = gate(OPS["to_matrix"], qk.to_matrix(q, out=buf), reference, bench_dtype)
    assert ok, f"to_matrix out= disagrees with scipy (max error {err:.3g})"
    rounds, iterations = _rounds(lambda: qk.to_matrix(q, out=buf))
    benchmark.pedantic(qk.to_matrix, args=(q,), kwargs={"out": buf}, rounds=rounds,
                       iterations=iterations, warmup_rounds=1)  # fmt: skip
    record("to_matrix", "quatkit out=", bench_n, benchmark)


LATENCY = [(name, lib) for name in ("rotate", "multiply") for lib in OPS[name].impls]


@pytest.mark.parametrize("name, lib", LATENCY, ids=[f"{a}-{b}" for a, b in LATENCY])
def test_latency(benchmark, name, lib, bench_dtype):
    """One call at N = 1."""
    benchmark.group = f"{name} N=1"
    _bench(benchmark, name, lib, 1, bench_dtype)


_RSS = """
import json, resource, sys
import numpy as np
from quatkit.bench.ops import registry
ops, _ = registry(("quatkit",))
op = ops[sys.argv[1]]
n = int(sys.argv[2])
impl = op.impls["quatkit"]
small = op.make(1000, np.dtype(sys.argv[3]))
impl.run(*small)  # compile or load the kernels, allocate the runtime's pools
inputs = op.make(n, np.dtype(sys.argv[3]))
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
out = impl.run(*inputs)
after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
nbytes = sum(np.asarray(o).nbytes for o in out) if isinstance(out, tuple) else out.nbytes
print(json.dumps({"grew": (after - before) * 1024, "out": nbytes}))
"""


@pytest.mark.parametrize("name", [c for c in CORE if c in OPS and c != "sample_squad"])
def test_peak_rss_at_most_the_output(name, request, bench_dtype):
    """Peak RSS of a fresh process grows by no more than the output during one call.

    Inputs are made (and the kernels loaded) before the high-water mark is read, so the
    growth is what the call itself allocated: the output plus any temporaries.
    """
    n = request.config.getoption("--bench-memory-n")
    proc = subprocess.run([sys.executable, "-c", _RSS, name, str(n), bench_dtype.name],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    res = json.loads(proc.stdout.strip().splitlines()[-1])
    # 1 % plus 4 MiB of slack for the interpreter's own pages
    assert res["grew"] <= res["out"] * 1.01 + (4 << 20), res

"""Scalar math in numba loops: the C library against quatkit._kernels._mathfn.

Every case is a serial numba loop over N values (default 10**6) writing its results to
arrays. ``libm`` is numba's own ``math.sin``/``math.cos``/``math.atan2``/``math.exp``/
``math.log`` (the C library: no SVML here); ``fast`` loops call the inlined variants
without fallback, which LLVM vectorises; ``into`` are the two-pass array helpers.

Run as a script for a table of ns per value (median of repeats, CPU time of this thread,
so other processes on a shared machine disturb it less) with ratios against libm::

    python benchmarks/bench_mathfn.py [N]

Under pytest the same loops run through pytest-benchmark (``--bench-n`` as in
conftest.py)::

    pytest benchmarks/bench_mathfn.py --benchmark-enable
"""

from __future__ import annotations

import math
import sys
import time

import numba
import numpy as np
import pytest

from quatkit._kernels._mathfn import (
    atan2,
    atan2_fast,
    atan2_into,
    atan2f,
    exp_into,
    log_into,
    sincos,
    sincos_fast,
    sincos_into,
    sincosf,
)

# Plain, uncached numba loops: numba's disk cache does not notice a change in a function
# inlined from another file, so a cached loop would go on timing the old _mathfn code.
serial = numba.njit(nogil=True)


@serial
def _sincos_libm(x, s, c):
    for i in range(x.shape[0]):
        s[i] = math.sin(x[i])
        c[i] = math.cos(x[i])


@serial
def _sincos_ours(x, s, c):
    for i in range(x.shape[0]):
        s[i], c[i] = sincos(x[i])


@serial
def _sincos_fast(x, s, c):
    for i in range(x.shape[0]):
        s[i], c[i] = sincos_fast(x[i])


@serial
def _sincosf_ours(x, s, c):
    for i in range(x.shape[0]):
        s[i], c[i] = sincosf(x[i])


@serial
def _atan2_libm(y, x, out):
    for i in range(x.shape[0]):
        out[i] = math.atan2(y[i], x[i])


@serial
def _atan2_ours(y, x, out):
    for i in range(x.shape[0]):
        out[i] = atan2(y[i], x[i])


@serial
def _atan2_fast(y, x, out):
    for i in range(x.shape[0]):
        out[i] = atan2_fast(y[i], x[i])


@serial
def _atan2f_ours(y, x, out):
    for i in range(x.shape[0]):
        out[i] = atan2f(y[i], x[i])


@serial
def _exp_libm(x, out):
    for i in range(x.shape[0]):
        out[i] = math.exp(x[i])


@serial
def _log_libm(x, out):
    for i in range(x.shape[0]):
        out[i] = math.log(x[i])


def _inputs(n: int, dtype):
    rng = np.random.default_rng(0)
    x = rng.uniform(-np.pi, np.pi, n).astype(dtype)
    y2 = rng.uniform(-1.0, 1.0, n).astype(dtype)
    x2 = rng.uniform(-1.0, 1.0, n).astype(dtype)
    return x, y2, x2


def cases(n: int) -> dict[str, tuple]:
    """name -> (group, loop, args); the first case of each group is its baseline."""
    x, y2, x2 = _inputs(n, np.float64)
    xf, yf, xf2 = _inputs(n, np.float32)
    s, c, o = np.empty(n), np.empty(n), np.empty(n)
    lx = np.exp(x)  # log of [e**-π, e**π]
    sf, cf, of = (np.empty(n, np.float32) for _ in range(3))
    return {
        "sincos libm": ("sincos f64", _sincos_libm, (x, s, c)),
        "sincos": ("sincos f64", _sincos_ours, (x, s, c)),
        "sincos_fast": ("sincos f64", _sincos_fast, (x, s, c)),
        "sincos_into": ("sincos f64", sincos_into, (x, s, c)),
        "atan2 libm": ("atan2 f64", _atan2_libm, (y2, x2, o)),
        "atan2": ("atan2 f64", _atan2_ours, (y2, x2, o)),
        "atan2_fast": ("atan2 f64", _atan2_fast, (y2, x2, o)),
        "atan2_into": ("atan2 f64", atan2_into, (y2, x2, o)),
        "exp libm": ("exp f64", _exp_libm, (x, o)),
        "exp_into": ("exp f64", exp_into, (x, o)),
        "log libm": ("log f64", _log_libm, (lx, o)),
        "log_into": ("log f64", log_into, (lx, o)),
        "sincos libm f32": ("sincos f32", _sincos_libm, (xf, sf, cf)),
        "sincosf": ("sincos f32", _sincosf_ours, (xf, sf, cf)),
        "atan2 libm f32": ("atan2 f32", _atan2_libm, (yf, xf2, of)),
        "atan2f": ("atan2 f32", _atan2f_ours, (yf, xf2, of)),
    }


def _median_ns(fn, args, n: int, repeat: int) -> float:
    fn(*args)
    ts = []
    for _ in range(repeat):
        t = time.thread_time()
        fn(*args)
        ts.append(time.thread_time() - t)
    return float(np.median(ts)) / n * 1e9


def table(n: int = 1_000_000, repeat: int = 15) -> None:
    print(f"serial numba loops, N = {n}, ns per value (median of {repeat}, thread CPU time)")
    base: dict[str, float] = {}
    for name, (group, fn, args) in cases(n).items():
        ns = _median_ns(fn, args, n, repeat)
        base.setdefault(group, ns)
        print(f"  {name:<18} {ns:7.2f} ns   {base[group] / ns:5.2f}x libm")


NAMES = [
    "sincos libm", "sincos", "sincos_fast", "sincos_into",
    "atan2 libm", "atan2", "atan2_fast", "atan2_into",
    "exp libm", "exp_into", "log libm", "log_into",
    "sincos libm f32", "sincosf", "atan2 libm f32", "atan2f",
]
_BUILT: dict[int, dict[str, tuple]] = {}


@pytest.mark.parametrize("name", NAMES)
def test_mathfn(benchmark, bench_n, name):
    if bench_n not in _BUILT:
        _BUILT.clear()
        _BUILT[bench_n] = cases(bench_n)
    group, fn, args = _BUILT[bench_n][name]
    benchmark.group = f"{group}, N = {bench_n}"
    benchmark(fn, *args)


if __name__ == "__main__":
    table(int(sys.argv[1]) if len(sys.argv) > 1 else 1_000_000)

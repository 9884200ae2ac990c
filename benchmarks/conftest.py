"""pytest-benchmark set-up for the suites in this folder.

Run them explicitly (they are not part of the test suite)::

    pytest benchmarks/bench_core.py --benchmark-enable -p no:randomly [--bench-n 1000000]

Inputs come from :mod:`quatkit.bench.data` and implementations from
:mod:`quatkit.bench.ops`, exactly as ``quatkit bench`` uses them, so the two never
disagree. Each implementation is checked against scipy before it is timed. At the end
a table gives every quatkit median with its ratio to scipy (and to the named peer)
measured in the same session, against the speed targets below.
"""

from __future__ import annotations

import os
import sys

# as `quatkit bench` does (quatkit/cli.py, BLAS_SPIN): idle OpenBLAS threads sleep at
# once instead of spinning on the cores the next measurement needs. OpenBLAS reads this
# when NumPy loads, so it must come first.
os.environ.setdefault("OPENBLAS_THREAD_TIMEOUT", "4")
if "numpy" in sys.modules:  # pragma: no cover - a plugin loaded NumPy before us
    print("note: NumPy was loaded before benchmarks/conftest.py; "
          "OPENBLAS_THREAD_TIMEOUT may not apply", file=sys.stderr)  # fmt: skip

import numpy as np  # noqa: E402
import pytest

# (op, peer) -> minimum speed-up of quatkit over the peer, at N = --bench-n (float64)
TARGETS = {
    ("rotate", "scipy"): 12.0,
    ("rotate", "scipy incl. from_quat"): 12.0,
    ("rotate_one", "scipy"): 1.5,
    ("multiply", "scipy"): 100.0,
    ("multiply", "numpy-quaternion"): 1.3,
    ("normalize", "numpy-quaternion"): 1.0,
    ("to_matrix", "scipy"): 5.0,
    ("from_matrix", "scipy"): 10.0,
    ("from_euler", "scipy"): 100.0,
    ("to_euler", "scipy"): 10.0,
    ("to_rotvec", "scipy"): 10.0,
}
# quatkit variants shown against the same peer, without a target: (op, variant): peer
VARIANTS = {("to_matrix", "quatkit out="): "scipy"}
# one call at N = 1, seconds
LATENCY_TARGETS = {"rotate": 3e-6, "multiply": 3e-6}

MEDIANS: dict[tuple[str, str, int], float] = {}


def pytest_addoption(parser):
    g = parser.getgroup("quatkit benchmarks")
    g.addoption("--bench-n", type=int, default=1_000_000, help="batch size (default 1e6)")
    g.addoption("--bench-dtype", default="float64", choices=("float32", "float64"))
    g.addoption("--bench-memory-n", type=int, default=10_000_000,
                help="batch size of the peak-RSS checks (default 1e7)")


@pytest.fixture(scope="session")
def bench_n(request) -> int:
    return request.config.getoption("--bench-n")


@pytest.fixture(scope="session")
def bench_dtype(request):
    return np.dtype(request.config.getoption("--bench-dtype"))


def record(op: str, lib: str, n: int, benchmark) -> None:
    if benchmark.stats is not None:
        MEDIANS[(op, lib, n)] = benchmark.stats.stats.median


def _ratio_lines(n: int) -> list[str]:
    lines = [f"quatkit vs targets, N = {n} (median ratios, same session)",
             f"{'op':<12} {'against':<22} {'quatkit':>10} {'other':>10} {'ratio':>8} "
             f"{'target':>7}  verdict"]
    for (op, peer), target in TARGETS.items():
        mine = MEDIANS.get((op, "quatkit", n))
        other = MEDIANS.get((op, peer, n))
        if mine is None or other is None:
            continue
        r = other / mine
        verdict = "meets" if r >= target else f"misses by {target / r:.2f}x"
        lines.append(f"{op:<12} {peer:<22} {mine * 1e3:>8.3f}ms {other * 1e3:>8.3f}ms "
                     f"{r:>7.1f}x {target:>6.1f}x  {verdict}")
    for (op, variant), peer in VARIANTS.items():
        mine = MEDIANS.get((op, variant, n))
        other = MEDIANS.get((op, peer, n))
        if mine is not None and other is not None:
            lines.append(f"{op:<12} {peer + ' (' + variant + ')':<22} {mine * 1e3:>8.3f}ms "
                         f"{other * 1e3:>8.3f}ms {other / mine:>7.1f}x")
    for op, limit in LATENCY_TARGETS.items():
        mine = MEDIANS.get((op, "quatkit", 1))
        if mine is None:
            continue
        sc = MEDIANS.get((op, "scipy", 1))
        extra = f" (scipy {sc * 1e6:.1f} us)" if sc else ""
        verdict = "meets" if mine <= limit else f"misses by {mine / limit:.2f}x"
        lines.append(f"{op:<12} {'one call, N = 1':<22} {mine * 1e6:>8.2f}us"
                     f"{extra}  target <= {limit * 1e6:.0f} us  {verdict}")
    return lines


def pytest_terminal_summary(terminalreporter, config):
    if not MEDIANS:
        return
    n = config.getoption("--bench-n")
    terminalreporter.write_line("")
    for line in _ratio_lines(n):
        terminalreporter.write_line(line)

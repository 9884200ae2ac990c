"""First touch of a fresh result: NumPy's allocation (huge-page advice) against plain
``malloc`` (numba's allocator), in a process that freed nothing and right after a scipy
call that allocated and freed a few hundred MB.

Run: ``python benchmarks/bench_alloc.py [--mb 32] [--repeat 7]``

NumPy advises ``MADV_HUGEPAGE`` for every allocation of 4 MiB or more, so a fresh result
faults in 2 MiB pages. Each row fills a fresh ``(n, 4)`` float64 result with a threaded
numba loop (as every quatkit kernel writes its result) and reports the median time and
the minor page faults of one fill. Where memory freed by the earlier call was handed back
to the operating system (in a virtual machine: reported to the host), the huge-page
faults can cost several times the plain ones; this is what makes the ``Slerp 1e4 keys``
row of ``bench_scipy_layer.py`` (scipy's call comes right before quatkit's) vary between
runs.
"""

from __future__ import annotations

import argparse
import resource
import statistics
import time

import numba
import numpy as np
from scipy.spatial.transform import Rotation, Slerp


@numba.njit(parallel=True, cache=True)
def _fill(out):
    for i in numba.prange(out.shape[0]):
        out[i, 0] = 1.0
        out[i, 1] = 1.0
        out[i, 2] = 1.0
        out[i, 3] = 1.0
    return out


@numba.njit(parallel=True, cache=True)
def _fresh_fill(n):
    out = np.empty((n, 4))
    for i in numba.prange(n):
        out[i, 0] = 1.0
        out[i, 1] = 1.0
        out[i, 2] = 1.0
        out[i, 3] = 1.0
    return out


def _one(fn):
    f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    t0 = time.perf_counter()
    fn()
    dt = time.perf_counter() - t0
    return dt, resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mb", type=int, default=32, help="result size in MB")
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args(argv)
    n = args.mb * 1_000_000 // 32
    rng = np.random.default_rng(0)
    kt = np.linspace(0.0, 100.0, 10_000)
    slerp = Slerp(kt, Rotation.from_quat(rng.normal(size=(10_000, 4))))
    tt = rng.uniform(0.0, 100.0, n)
    _fill(np.empty((8, 4)))
    _fresh_fill(8)
    allocs = {
        "numpy.empty (huge-page advice)": lambda: _fill(np.empty((n, 4))),
        "numba np.empty (plain malloc)": lambda: _fresh_fill(n),
    }
    befores = {
        "nothing freed before": None,
        "after a 256 MB numpy temporary": lambda: np.ones(32_000_000).sum(),
        "after scipy Slerp(t), t of n": lambda: slerp(tt),
    }
    from quatkit.bench.machine import cpu_name

    cpu = cpu_name()
    print(f"fresh {args.mb} MB result, median of {args.repeat}; CPU: {cpu}")
    print(f"{'before':32s} {'allocation':32s} {'ms':>8s} {'faults':>7s}")
    for bname, before in befores.items():
        for aname, fn in allocs.items():
            ts, fs = [], []
            for _ in range(args.repeat):
                if before is not None:
                    before()
                dt, nf = _one(fn)
                ts.append(dt)
                fs.append(nf)
            print(f"{bname:32s} {aname:32s} {statistics.median(ts) * 1e3:8.2f} "
                  f"{int(statistics.median(fs)):7d}")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

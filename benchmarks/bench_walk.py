"""The sorted-sample walk of ``sample_tracks`` on its own: ns per sample by key density.

``quatkit._kernels.interpolate.tracks._walk`` places each sorted sample on its key
segment; the direct sampler calls it on runs of ``DIRECT_CHUNK`` samples. This calls it
the same way, one thread, on one track of ``N`` keys (default 10**6) at sorted samples
from 4 samples a key to 1000 keys a sample, and prints the median ns per sample (the
loop that reads each run first, as the sampler's checks do, is timed alone and taken
off)::

    python benchmarks/bench_walk.py [N]

The answers are checked against ``np.searchsorted`` first.
"""

from __future__ import annotations

import statistics
import sys
import time

import numba
import numpy as np

from quatkit._kernels.interpolate import tracks as K

DENSITIES = (0.25, 1, 2, 4, 8, 16, 64, 1000)  # keys a sample


@numba.njit
def _drive(walk_too, times, at, ks):
    """The walk on each run, its answers in one run's row (``ks``), as the sampler
    keeps them, or in a row for all the samples (``ks`` as long as ``at``)."""
    m = K.DIRECT_CHUNK
    s = 0.0
    for j0 in range(0, at.shape[0], m):
        j1 = min(at.shape[0], j0 + m)
        xs = at[j0:j1]
        for j in range(j1 - j0):  # (the sampler reads each run before the walk)
            s += xs[j]
        if walk_too:
            out = ks[j0:j1] if ks.shape[0] == at.shape[0] else ks[: j1 - j0]
            K._walk(times, 0, times.shape[0], xs, out)
    return s


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    n = int(float(argv[0])) if argv else 10**6
    numba.set_num_threads(1)
    rng = np.random.default_rng(5)
    times = np.sort(rng.uniform(0, 1, n))
    print(f"sorted walk, {n} keys, runs of {K.DIRECT_CHUNK} samples, one thread (ns a sample)")
    for d in DENSITIES:
        at = np.sort(rng.uniform(-0.001, 1.001, max(1, int(n / d))))
        every = np.empty(at.shape[0], np.int64)
        _drive(True, times, at, every)
        if not np.array_equal(every, np.searchsorted(times, at, side="right") - 1):
            raise SystemExit(f"the walk misplaced samples at {d} keys a sample")
        ks = np.empty(K.DIRECT_CHUNK, np.int64)
        runs = {False: [], True: []}
        for _ in range(11):
            for walk_too in (False, True):
                t0 = time.perf_counter()
                _drive(walk_too, times, at, ks)
                runs[walk_too].append(time.perf_counter() - t0)
        ns = (statistics.median(runs[True]) - statistics.median(runs[False])) / at.shape[0] * 1e9
        print(f"{d:>8g} keys a sample  {ns:8.2f} ns")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

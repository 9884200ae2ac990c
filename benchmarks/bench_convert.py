"""Compute-heavy conversions against the memory-bandwidth bound, and keyframe sampling
against the element-wise kernels.

For each op at N (default 10**6, float64): quatkit's median time, the bound (bytes read
and written / the copy bandwidth measured first in this run by
:func:`quatkit.bench.bandwidth.measure_bandwidth`), the multiple of the bound and the
target multiple of issue 13. Then ``sample_tracks`` (slerp and squad, sorted sample
times) against element-wise ``slerp`` / ``squad`` on the same number of samples: one long
track (as many keys as samples) and many short ones.

Run: ``python benchmarks/bench_convert.py [--quick] [--n N]``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from bench_plainloop import header  # noqa: E402

import quatkit as qk  # noqa: E402
from quatkit.bench import data  # noqa: E402
from quatkit.bench.bandwidth import measure_bandwidth  # noqa: E402


def _median(fn, rounds: int) -> float:
    fn()
    ts = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def conversions(n: int):
    q = data.quats(n)
    rv = data.rotvecs(n)
    eu = data.euler_angles(n)
    m = data.matrices(n)
    ax = rv / np.linalg.norm(rv, axis=1, keepdims=True)
    an = np.linalg.norm(rv, axis=1)
    t = np.full(n, 0.37)
    h = 0.5 * q  # exp of half a unit quaternion: made here, not inside the timed call
    # name: (call, elements read + written per row, target multiple of the bound)
    return {
        "from_rotvec": (lambda: qk.from_rotvec(rv), 3 + 4, 3.0),
        "to_rotvec": (lambda: qk.to_rotvec(q), 4 + 3, 4.0),
        "from_euler xyz": (lambda: qk.from_euler("xyz", eu), 3 + 4, 4.0),
        "to_euler xyz": (lambda: qk.to_euler(q, "xyz"), 4 + 3, 5.0),
        "from_matrix": (lambda: qk.from_matrix(m), 9 + 4, 4.0),
        "to_matrix": (lambda: qk.to_matrix(q), 4 + 9, 3.5),
        "from_axis_angle": (lambda: qk.from_axis_angle(ax, an), 3 + 1 + 4, 5.0),
        "to_axis_angle": (lambda: qk.to_axis_angle(q), 4 + 3 + 1, 5.0),
        "exp": (lambda: qk.exp(h), 4 + 4, 5.0),
        "log": (lambda: qk.log(q), 4 + 4, 5.0),
        "power": (lambda: qk.power(q, t), 4 + 1 + 4, 5.0),
    }


def tracks_rows(n: int, rounds: int, bw) -> None:
    rng = np.random.default_rng(5)
    keys = qk.unflip(data.quats(n))
    times = np.sort(rng.uniform(0, 1, n))
    times[0], times[-1] = 0.0, 1.0
    at = np.sort(rng.uniform(0, 1, n))
    q0, q1, t = data.slerp_args(n)
    s0, s1 = data.quats(n, salt=2), data.quats(n, salt=3)
    short_t = n // 100
    kk = keys[: short_t * 10].reshape(short_t, 10, 4)
    tt = np.tile(np.linspace(0, 1, 10), (short_t, 1))
    aa = np.sort(rng.uniform(0, 1, 100))
    fns = {
        "element-wise slerp": lambda: qk.slerp(q0, q1, t),
        "slerp, 1 track": lambda: qk.sample_tracks(keys[None], times[None], at),
        f"slerp, {short_t} tracks x 10 keys": lambda: qk.sample_tracks(kk, tt, aa),
        "element-wise squad": lambda: qk.squad(q0, q1, s0, s1, t),
        "squad, 1 track": lambda: qk.sample_tracks(keys[None], times[None], at, method="squad"),
        f"squad, {short_t} tracks x 10 keys": lambda: qk.sample_tracks(kk, tt, aa, method="squad"),
    }
    for f in fns.values():
        f()
    ts = {k: [] for k in fns}
    for _ in range(rounds):
        for k, f in fns.items():
            t0 = time.perf_counter()
            f()
            ts[k].append(time.perf_counter() - t0)
    med = {k: statistics.median(v) for k, v in ts.items()}
    bound = n * (4 + 1 + 4) * 8 / bw.best  # keys + times read, samples written
    print(
        f"\nkeyframe sampling, {n} sorted samples, float64 "
        "(target: ≤ 1.5x element-wise, ≤ 5x bound)"
    )
    for k, v in med.items():
        ref = med["element-wise squad" if "squad" in k else "element-wise slerp"]
        print(f"{k:<32}{v * 1e3:>9.2f} ms  ÷ element-wise {v / ref:5.2f}  x bound {v / bound:6.2f}")
    print(f"(bound {bound * 1e3:.3f} ms)")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--n", type=float, default=1e6)
    args = ap.parse_args(argv)
    n = int(args.n)
    rounds = 5 if args.quick else 15
    bw = measure_bandwidth(mib=128, repeat=5)
    header(bw)
    print(f"\nconversions, N={n} float64, medians of {rounds}")
    print(f"{'op':<18}{'quatkit':>11}{'bound':>10}{'x bound':>9}{'target':>8}")
    for name, (fn, elems, target) in conversions(n).items():
        tm = _median(fn, rounds)
        bound = n * elems * 8 / bw.best
        flag = "" if tm / bound <= target else "  (over)"
        print(
            f"{name:<18}{tm * 1e3:>9.3f}ms{bound * 1e3:>8.3f}ms"
            f"{tm / bound:>9.2f}{target:>8.1f}{flag}"
        )
    tracks_rows(n, rounds, bw)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Compute-heavy conversions against the memory-bandwidth bound, and keyframe sampling
against the element-wise kernels.

For each op at N (default 10**6, float64): quatkit's median time, the bound (bytes read
and written / the copy bandwidth), the multiple of the bound and the target multiple of
issue 13. The ops and a copy and a triad of 128 MiB arrays (the bandwidth, the larger
of the two as :func:`quatkit.bench.bandwidth.measure_bandwidth` gives it) take turns in every round,
and the multiple is the median of the rounds' own multiples: on a shared host the speed
of the machine changes within seconds, and each op is then measured against the
bandwidth of the same moments. Then ``sample_tracks`` (slerp and squad, sorted sample
times) against element-wise ``slerp`` / ``squad`` on the same number of samples: one long
track (as many keys as samples, and for squad also ten samples a key) and many short
ones.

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
from quatkit._dispatch import variant  # noqa: E402
from quatkit._kernels import bench as _kb  # noqa: E402
from quatkit.bench import data  # noqa: E402
from quatkit.bench.bandwidth import measure_bandwidth  # noqa: E402


def copy_sampler(mib: int = 128):
    """A callable timing one threaded copy and one triad of ``mib`` MiB arrays; returns
    the larger bandwidth in bytes per second (``Bandwidth.best``, arrays counted as
    :func:`measure_bandwidth` counts them)."""
    n = mib * (1 << 20) // 8
    a, b, c = np.ones(n), np.ones(n), np.ones(n)
    copy, triad = variant(_kb.copy, n), variant(_kb.triad, n)
    copy(a, b)
    triad(a, b, c, 3.0)

    def sample() -> float:
        t0 = time.perf_counter()
        copy(a, b)
        t1 = time.perf_counter()
        triad(a, b, c, 3.0)
        t2 = time.perf_counter()
        return max(2 * a.nbytes / (t1 - t0), 3 * a.nbytes / (t2 - t1))

    return sample


def interleaved(fns: dict, rounds: int, sample) -> tuple[dict, list]:
    """Per-op call times and the bandwidth, all taking turns in each of ``rounds``
    (the order reversed every other round)."""
    for f in fns.values():
        f()
    names = list(fns)
    ts = {k: [] for k in names}
    bws = []
    for r in range(rounds):
        bws.append(sample())
        for k in names if r % 2 == 0 else reversed(names):
            t0 = time.perf_counter()
            fns[k]()
            ts[k].append(time.perf_counter() - t0)
    return ts, bws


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


def tracks_rows(n: int, rounds: int, sample) -> None:
    rng = np.random.default_rng(5)
    keys = qk.unflip(data.quats(n))
    times = np.sort(rng.uniform(0, 1, n))
    times[0], times[-1] = 0.0, 1.0
    at = np.sort(rng.uniform(0, 1, n))
    at10 = np.sort(rng.uniform(0, 1, 10 * n))  # issue 13's squad case: 10 samples a key
    q0, q1, t = data.slerp_args(n)
    s0, s1 = data.quats(n, salt=2), data.quats(n, salt=3)
    w = [data.quats(10 * n, salt=s) for s in (4, 5, 6, 7)]
    t10 = rng.uniform(0, 1, 10 * n)
    short_t = n // 100
    kk = keys[: short_t * 10].reshape(short_t, 10, 4)
    tt = np.tile(np.linspace(0, 1, 10), (short_t, 1))
    aa = np.sort(rng.uniform(0, 1, 100))
    # (function, the element-wise row it is compared with, samples, bytes moved): every
    # row reads its keys and key times, and reads a time and writes a quaternion for
    # each sample
    one = n * (4 + 1) * 8 + n * (1 + 4) * 8
    rows = {
        "element-wise slerp": (lambda: qk.slerp(q0, q1, t), None, n, one),
        "slerp, 1 track": (
            lambda: qk.sample_tracks(keys[None], times[None], at), "element-wise slerp", n, one
        ),
        f"slerp, {short_t} tracks x 10 keys": (
            lambda: qk.sample_tracks(kk, tt, aa), "element-wise slerp", n, one
        ),
        "element-wise squad": (lambda: qk.squad(q0, q1, s0, s1, t), None, n, one),
        "squad, 1 track": (
            lambda: qk.sample_tracks(keys[None], times[None], at, method="squad"),
            "element-wise squad",
            n,
            one,
        ),
        f"squad, {short_t} tracks x 10 keys": (
            lambda: qk.sample_tracks(kk, tt, aa, method="squad"),
            "element-wise squad",
            n,
            one,
        ),
        f"element-wise squad, {10 * n}": (lambda: qk.squad(*w, t10), None, 10 * n, 0),
        f"squad, 1 track, {10 * n} samples": (
            lambda: qk.sample_tracks(keys[None], times[None], at10, method="squad"),
            f"element-wise squad, {10 * n}",
            10 * n,
            n * (4 + 1) * 8 + 10 * n * (4 + 1) * 8,
        ),
    }
    ts, bws = interleaved({k: v[0] for k, v in rows.items()}, rounds, sample)
    print(
        f"\nkeyframe sampling of sorted times, float64, {n} keys in all (target: ≤ 1.5x "
        "element-wise on as many samples, ≤ 5x bound; bound = keys and times read, "
        "samples written, / bandwidth)"
    )
    for k, (_, ref, ns, moved) in rows.items():
        v = statistics.median(ts[k])
        if ref is None:
            print(f"{k:<36}{v * 1e3:>9.2f} ms  ({ns} samples)")
            continue
        # per round against the element-wise kernel and the bandwidth of that round
        rel = statistics.median(a / b for a, b in zip(ts[k], ts[ref]))
        mult = statistics.median(a * b / moved for a, b in zip(ts[k], bws))
        print(
            f"{k:<36}{v * 1e3:>9.2f} ms  ÷ element-wise {rel:5.2f}  x bound {mult:6.2f}"
            f"  (bound {moved / statistics.median(bws) * 1e3:.2f} ms)"
        )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--n", type=float, default=1e6)
    args = ap.parse_args(argv)
    n = int(args.n)
    rounds = 5 if args.quick else 15
    bw = measure_bandwidth(mib=128, repeat=5)
    header(bw)
    convs = conversions(n)
    sample = copy_sampler()
    ts, bws = interleaved({k: v[0] for k, v in convs.items()}, rounds, sample)
    print(f"\nconversions, N={n} float64, medians of {rounds} rounds; bandwidth (copy / "
          f"triad, the larger) in the same rounds {statistics.median(bws) / 1e9:.1f} GB/s (range "
          f"{min(bws) / 1e9:.1f}-{max(bws) / 1e9:.1f})")  # fmt: skip
    print("(quatkit and bound: medians; x bound: the median of each round's time over "
          "that round's bound)")  # fmt: skip
    print(f"{'op':<18}{'quatkit':>11}{'bound':>10}{'x bound':>9}{'target':>8}")
    for name, (_, elems, target) in convs.items():
        tm = statistics.median(ts[name])
        bound = n * elems * 8 / statistics.median(bws)
        # each round's time against that round's bandwidth
        mult = statistics.median(t * b / (n * elems * 8) for t, b in zip(ts[name], bws))
        flag = "" if mult <= target else "  (over)"
        print(
            f"{name:<18}{tm * 1e3:>9.3f}ms{bound * 1e3:>8.3f}ms"
            f"{mult:>9.2f}{target:>8.1f}{flag}"
        )
    tracks_rows(n, rounds, sample)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""quatkit against the plain numba loop a user would write (``benchmarks/plainloop.py``).

Prints, for every memory-bound op, at N = 10**3 .. 10**7, float64 and float32:
quatkit's median time, the plain loop's, their ratio (medians of alternating calls in
this one process), and quatkit's multiple of the memory-bandwidth bound (bytes read and
written / copy bandwidth, measured first in the same run by
:func:`quatkit.bench.bandwidth.measure_bandwidth`); then float32 ÷ float64 at 10**7,
``rotate`` with one quaternion against scipy's ``Rotation.apply``, and the mixed
workload (``Rotation.apply``, multi-threaded OpenBLAS, right before quatkit's threaded
``rotate``).

Run: ``python benchmarks/bench_plainloop.py [--quick]`` (self-contained; ``--quick``
takes fewer rounds). ``--processes K`` (K ≥ 2) measures instead the table's rows, and
no other section, in K fresh processes, one after the other (each checks the ops and
measures the bandwidth first, as this run does), and prints for each row the spread of
quatkit's median between the processes (slowest ÷ fastest) beside the plain loop's, and
the median and range of the ratio: a result that depends on where a process placed its
arrays shows there and not in one process's medians. As pytest-benchmark cases:
``pytest benchmarks/bench_plainloop.py --benchmark-enable -p no:randomly``.

OPENBLAS_THREAD_TIMEOUT is left as the user has it: the mixed case is about the default.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import statistics
import subprocess
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import plainloop as pl  # noqa: E402

import quatkit as qk  # noqa: E402
from quatkit.bench import data  # noqa: E402
from quatkit.bench.bandwidth import measure_bandwidth  # noqa: E402
from quatkit.bench.machine import cpu_name  # noqa: E402

SIZES = [10**3, 10**4, 10**5, 10**6, 10**7]


def _inputs(op: str, n: int, dt):
    if op == "rotate":
        return data.quats(n, dt), data.vectors(n, dt)
    if op == "rotate_one":
        return data.quats(1, dt)[0], data.vectors(n, dt)
    if op == "multiply":
        return data.quats(n, dt), data.quats(n, dt, salt=1)
    if op in ("slerp", "nlerp"):
        return data.slerp_args(n, dt)
    return (data.quats(n, dt),)


# op -> (quatkit call, plain loop, elements read + written per element)
OPS = {
    "rotate": (qk.rotate, pl.rotate_paired, 4 + 3 + 3),
    "rotate_one": (qk.rotate, pl.rotate_one, 3 + 3),
    "multiply": (qk.multiply, pl.multiply, 4 + 4 + 4),
    "normalize": (qk.normalize, pl.normalize, 4 + 4),
    "conjugate": (qk.conjugate, pl.conjugate, 4 + 4),
    "inverse": (qk.inverse, pl.inverse, 4 + 4),
    "slerp": (qk.slerp, pl.slerp, 4 + 4 + 1 + 4),
    "nlerp": (qk.nlerp, pl.nlerp, 4 + 4 + 1 + 4),
}


def _sample(fn, args, number: int) -> float:
    t0 = time.perf_counter()
    for _ in range(number):
        fn(*args)
    return (time.perf_counter() - t0) / number


def alternate(fns, args, rounds: int, target: float = 2e-3):
    """Median per-call time of each of ``fns`` on ``args``, calls alternating."""
    for f in fns:
        f(*args)  # compile / load, first touch
    probe = max(min(_sample(f, args, 1) for f in fns), 1e-7)
    number = max(1, min(10_000, int(target / probe)))
    times = [[] for _ in fns]
    for r in range(rounds):
        order = range(len(fns)) if r % 2 == 0 else reversed(range(len(fns)))
        for k in order:
            times[k].append(_sample(fns[k], args, number))
    return [statistics.median(t) for t in times]


def check(op: str, n: int = 1000):
    """The two implementations agree (so the comparison is of equal work)."""
    qkf, plf, _ = OPS[op]
    args = _inputs(op, n, np.float64)
    a, b = qkf(*args), plf(*args)
    if op in ("slerp", "nlerp"):
        a, b = a * np.sign(a[:, 3:]), b * np.sign(b[:, 3:])
    err = float(np.max(np.abs(a - b)))
    if not err < 1e-9:
        raise AssertionError(f"{op}: quatkit and the plain loop differ by {err}")


def header(bw) -> None:
    cpu = cpu_name()
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    import numba

    print(f"CPU: {cpu}; numba threads: {numba.get_num_threads()}; "
          f"load average: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")  # fmt: skip
    print(f"bandwidth (numba copy / triad, median): {bw.copy / 1e9:.1f} / "
          f"{bw.triad / 1e9:.1f} GB/s; bound = bytes / {bw.best / 1e9:.1f} GB/s")  # fmt: skip


def rows(rounds: int, sizes, ops):
    """``((op, dtype, N), (quatkit, loop))`` for every row of the table, in its order,
    as each is measured (medians of alternating calls)."""
    for op in ops:
        qkf, plf, _ = OPS[op]
        for dt in (np.float64, np.float32):
            for n in sizes:
                args = _inputs(op, n, dt)
                yield (op, np.dtype(dt).name, n), tuple(alternate([qkf, plf], args, rounds))
                del args


def plain_table(bw, rounds: int, sizes, ops) -> dict:
    res = {}
    print("\nquatkit ÷ plain numba prange loop (median of alternating calls)")
    print(f"{'op':<11}{'dtype':<8}{'N':>9}{'quatkit':>11}{'loop':>11}{'ratio':>7}"
          f"{'bound':>10}{'x bound':>8}")  # fmt: skip
    for (op, dt, n), (tq, tl) in rows(rounds, sizes, ops):
        bound = n * OPS[op][2] * np.dtype(dt).itemsize / bw.best
        res[(op, dt, n)] = (tq, tl)
        print(f"{op:<11}{dt:<8}{n:>9}{tq * 1e3:>9.3f}ms{tl * 1e3:>9.3f}ms{tq / tl:>7.2f}"
              f"{bound * 1e3:>8.3f}ms{tq / bound:>8.2f}")  # fmt: skip
    worst = max(res.items(), key=lambda kv: kv[1][0] / kv[1][1])
    print(f"worst ratio: {worst[1][0] / worst[1][1]:.2f} ({worst[0][0]} {worst[0][1]} "
          f"N={worst[0][2]}); rows behind the loop (ratio > 1.00): "
          f"{sum(1 for v in res.values() if v[0] > v[1])} of {len(res)}")  # fmt: skip
    return res


def f32_table(res, n: int, rounds: int, ops) -> None:
    """float64 ÷ float32 time of quatkit at ``n``, from turns of the two precisions
    alternating in one loop (the bandwidth of a shared machine drifts between the
    table's float64 and float32 rows), each turn one untimed call and five timed ones:
    the untimed call takes the result buffer the other precision's turn left (a 10**7
    float64 result and a float32 one together exceed the buffer pool's 256 MB, so the
    first call of a turn writes fresh pages, as a single-precision workload never does);
    the plain loop's ratio from the table's medians."""
    print(f"\nfloat32 speed-up over float64 at N={n} (target ≥ 1.6; quatkit: float64 and "
          f"float32 turns alternating)")  # fmt: skip
    for op in ops:
        if (op, "float64", n) not in res:
            continue
        qkf = OPS[op][0]
        a64, a32 = _inputs(op, n, np.float64), _inputs(op, n, np.float32)
        fns = [functools.partial(qkf, *a64), functools.partial(qkf, *a32)]
        t64, t32 = settled(fns, (), rounds, calls=5, pause=0.0)
        del a64, a32
        print(f"{op:<11}{t64 / t32:>6.2f}  (loop, from the table: "
              f"{res[(op, 'float64', n)][1] / res[(op, 'float32', n)][1]:.2f})")  # fmt: skip


def settled(fns, args, rounds: int, calls: int = 5, pause: float = 0.3):
    """Median per-call time of each of ``fns``, each timed apart from the others: before
    each one's turn a pause (so that no thread another library left spinning, OpenBLAS's
    after ``Rotation.apply``, still holds a core: that case is :func:`mixed_row`'s; see
    there for the pause) and one untimed call, then ``calls`` calls timed one by one."""
    for f in fns:
        f(*args)
    times = [[] for _ in fns]
    for r in range(rounds):
        order = range(len(fns)) if r % 2 == 0 else reversed(range(len(fns)))
        for k in order:
            time.sleep(pause)
            fns[k](*args)
            for _ in range(calls):
                t0 = time.perf_counter()
                fns[k](*args)
                times[k].append(time.perf_counter() - t0)
    return [statistics.median(t) for t in times]


def scipy_row(rounds: int, n: int) -> None:
    """With its own bound: the bandwidth measured right before it (it runs last, and the
    bandwidth of a shared machine drifts during a run)."""
    from scipy.spatial.transform import Rotation

    q, v = _inputs("rotate_one", n, np.float64)
    r = Rotation.from_quat(q)
    bw = measure_bandwidth(mib=128, repeat=3)
    tq, ts, tl = settled([qk.rotate, lambda q_, v_: r.apply(v_), pl.rotate_one], (q, v), rounds)
    bound = n * 6 * 8 / bw.best
    print(f"\nrotate, one quaternion, N={n} float64, each library timed apart from the "
          f"others: quatkit {tq * 1e3:.3f} ms, scipy apply {ts * 1e3:.3f} ms, plain loop "
          f"{tl * 1e3:.3f} ms, bound {bound * 1e3:.3f} ms ({bw.best / 1e9:.1f} GB/s "
          f"measured right before)")  # fmt: skip
    print(f"  quatkit ÷ scipy {tq / ts:.2f} (target < 1), quatkit ÷ bound {tq / bound:.2f} "
          f"(target ≤ 1.3), scipy ÷ bound {ts / bound:.2f}")  # fmt: skip


def mixed_row(rounds: int, n: int) -> None:
    """``Rotation.apply`` then quatkit's ``rotate`` (one quaternion), against ``rotate``
    timed apart from ``apply``: after a pause of 0.3 s (OpenBLAS's threads spin for
    about 0.1 s after a call by default, and a pause of 0.05 s still found them
    spinning; an ``OPENBLAS_THREAD_TIMEOUT`` above its default of 28 makes them spin
    longer than the pause) and one untimed call."""
    from scipy.spatial.transform import Rotation

    q, v = _inputs("rotate_one", n, np.float64)
    r = Rotation.from_quat(q)
    r.apply(v)
    qk.rotate(q, v)
    after, alone, blas = [], [], []
    for _ in range(rounds):
        t0 = time.perf_counter()
        r.apply(v)
        t1 = time.perf_counter()
        qk.rotate(q, v)
        t2 = time.perf_counter()
        blas.append(t1 - t0)
        after.append(t2 - t1)
        time.sleep(0.3)
        qk.rotate(q, v)
        t0 = time.perf_counter()
        qk.rotate(q, v)
        alone.append(time.perf_counter() - t0)
    a, b, s = (statistics.median(x) for x in (after, alone, blas))
    env = os.environ.get("OPENBLAS_THREAD_TIMEOUT", "unset")
    print(f"\nmixed workload, N={n} float64 (OPENBLAS_THREAD_TIMEOUT {env}): scipy apply "
          f"{s * 1e3:.3f} ms, then quatkit rotate {a * 1e3:.3f} ms; rotate apart from "
          f"apply {b * 1e3:.3f} ms; after ÷ apart {a / b:.2f}")  # fmt: skip


_MARK = "rows:"  # the line of a child process's measurements (--child)


def spread_table(k: int, quick: bool, sizes, ops) -> None:
    """The table's rows measured in ``k`` fresh processes, one after the other (each as
    the one-process run does: the ops' checks and a bandwidth measurement first, then
    the rows): for each row the median over the processes of quatkit's time and of the
    loop's, each one's spread (slowest process ÷ fastest), and the median and range of
    quatkit ÷ loop, each process's ratio from its own medians."""
    cmd = [sys.executable, os.path.abspath(__file__), "--child", "--ops", ",".join(ops),
           "--sizes", ",".join(str(n) for n in sizes)] + (["--quick"] if quick else [])  # fmt: skip
    runs, bws = [], []
    for i in range(k):
        r = subprocess.run(cmd, capture_output=True, text=True)
        lines = [x.split(_MARK, 1)[1] for x in r.stdout.splitlines() if _MARK in x]
        if r.returncode != 0 or not lines:
            raise RuntimeError(
                f"process {i + 1} of {k} failed (exit status {r.returncode}):\n"
                f"{r.stdout[-1000:]}{r.stderr[-2000:]}"
            )
        got = json.loads(lines[-1])
        bws.append(got["bandwidth"])
        runs.append({tuple(key): tuple(v) for key, v in got["rows"]})
        print(f"process {i + 1} of {k} done ({got['bandwidth'] / 1e9:.1f} GB/s)", flush=True)
    print(f"\nbetween {k} processes (bandwidth {min(bws) / 1e9:.1f}-{max(bws) / 1e9:.1f} GB/s; "
          f"times: the median over the processes of each one's median of alternating calls; "
          f"spread: slowest process ÷ fastest)")  # fmt: skip
    print(f"{'op':<11}{'dtype':<8}{'N':>9}{'quatkit':>11}{'spread':>8}{'loop':>11}{'spread':>8}"
          f"{'ratio':>7}{'min-max':>11}  quatkit's spread")  # fmt: skip
    wider = 0
    behind = 0
    for key in runs[0]:
        tq = [run[key][0] for run in runs]
        tl = [run[key][1] for run in runs]
        # compared as printed: two spreads that print alike are alike
        sq, sl = round(max(tq) / min(tq), 2), round(max(tl) / min(tl), 2)
        ratios = [a / b for a, b in zip(tq, tl, strict=True)]
        ratio = statistics.median(ratios)
        wider += sq > sl
        behind += ratio > 1.0
        op, dt, n = key
        print(f"{op:<11}{dt:<8}{n:>9}{statistics.median(tq) * 1e3:>9.3f}ms{sq:>8.2f}"
              f"{statistics.median(tl) * 1e3:>9.3f}ms{sl:>8.2f}{ratio:>7.2f}"
              f"{min(ratios):>6.2f}-{max(ratios):<4.2f}  "
              f"{'wider' if sq > sl else 'no wider'}")  # fmt: skip
    print(f"rows where quatkit's spread is wider than the loop's: {wider} of {len(runs[0])}; "
          f"rows whose median ratio is behind the loop (> 1.00): {behind}")  # fmt: skip


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer rounds (about 2 min)")
    ap.add_argument("--ops", default=",".join(OPS), help="comma-separated subset")
    ap.add_argument("--sizes", default=",".join(str(s) for s in SIZES))
    ap.add_argument("--processes", type=int, default=0, metavar="K",
                    help="the table's rows (no other section) in K >= 2 fresh processes, "
                    "one after the other, and their spread; 0: one process (default)")  # fmt: skip
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    rounds = 5 if args.quick else 15
    ops = list(dict.fromkeys(o for o in args.ops.split(",") if o))
    unknown = [o for o in ops if o not in OPS]
    if unknown:
        ap.error(f"--ops: unknown op(s) {', '.join(unknown)}; choose from {', '.join(OPS)}")
    sizes = list(dict.fromkeys(int(float(s)) for s in args.sizes.split(",") if s))
    if args.processes < 0 or args.processes == 1:
        ap.error(f"--processes must be 0 (one process) or 2 or more, got {args.processes}")
    for op in ops:
        check(op)
    if args.processes:
        print(f"CPU: {cpu_name()}; {args.processes} processes, one after the other")
        spread_table(args.processes, args.quick, sizes, ops)
        return 0
    bw = measure_bandwidth(mib=256 if not args.quick else 128, repeat=5)
    if args.child:  # one process of --processes: its rows, as one line of JSON
        got = [[list(key), list(v)] for key, v in rows(rounds, sizes, ops)]
        print(_MARK + json.dumps({"bandwidth": bw.best, "rows": got}))
        return 0
    header(bw)
    mixed_row(rounds * 2, 10**6)  # first: before the table leaves BLAS threads asleep
    res = plain_table(bw, rounds, sizes, ops)
    if max(sizes) >= 10**6:
        f32_table(res, max(sizes), rounds, ops)
    scipy_row(rounds * 2, 10**6)
    bw2 = measure_bandwidth(mib=128, repeat=3)
    print(f"\nbandwidth again at the end: {bw2.best / 1e9:.1f} GB/s")
    return 0


# pytest-benchmark cases: quatkit and the plain loop at N = 10**6, both dtypes
try:
    import pytest
except ImportError:  # pragma: no cover
    pytest = None

if pytest is not None:

    @pytest.mark.parametrize("impl", ["quatkit", "loop"])
    @pytest.mark.parametrize("dt", ["float64", "float32"])
    @pytest.mark.parametrize("op", list(OPS))
    @pytest.mark.parametrize("n", [10**3, 10**6])
    def test_plainloop(benchmark, op, dt, impl, n):
        qkf, plf, _ = OPS[op]
        args = _inputs(op, n, np.dtype(dt))
        fn = qkf if impl == "quatkit" else plf
        fn(*args)
        benchmark.group = f"{op} {dt} N={n}"
        benchmark(fn, *args)


if __name__ == "__main__":
    sys.exit(main())

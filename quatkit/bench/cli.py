"""``quatkit bench``: time quatkit against scipy and the other rotation libraries here.

A run measures the memory bandwidth, then for every op × N × library checks the result
against scipy's and times it; it prints a table with the machine, versions and numba
threading, and can write JSON, save a named baseline, compare with an earlier run (exit
status 1 on a regression past ``--fail-if-slower``), print Markdown and plot.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import re
import sys

from ..cli import CLIError

__all__ = ["register", "run", "DEFAULT_SIZES", "QUICK_SIZES", "QUICK_OPS", "SAVE_DIR"]

DEFAULT_SIZES = (1, 1000, 100_000)
QUICK_SIZES = (1, 100_000)
QUICK_OPS = ("rotate", "rotate_one", "multiply", "normalize", "from_euler", "slerp")
SAVE_DIR = ".quatkit-bench"


def _list(text: str) -> list[str]:
    return [t.strip() for t in text.split(",") if t.strip()]


def _size(text: str) -> int:
    t = text.strip().replace("_", "")
    m = re.fullmatch(r"(\d+)(?:e(\d+))?|10\*\*(\d+)", t, flags=re.IGNORECASE)
    if not m:
        raise CLIError(f"--sizes expects positive integers such as 1000 or 1e6, got {text!r}")
    if m.group(3) is not None:
        n = 10 ** int(m.group(3))
    else:
        n = int(m.group(1)) * 10 ** int(m.group(2) or 0)
    if n < 1:
        raise CLIError(f"--sizes expects positive integers, got {text!r}")
    return n


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "bench",
        help="time quatkit against scipy and other rotation libraries on this machine",
        description=__doc__.split("\n\n")[0],
    )
    p.add_argument("--quick", action="store_true",
                   help=f"a short run: ops {','.join(QUICK_OPS)}, sizes "
                        f"{','.join(map(str, QUICK_SIZES))}, 3 rounds")
    p.add_argument("--ops", help="comma-separated ops (default: all)")
    p.add_argument("--sizes", help="comma-separated batch sizes N "
                                   f"(default {','.join(map(str, DEFAULT_SIZES))})")
    p.add_argument("--dtype", choices=("float32", "float64"), default="float64")
    p.add_argument("--threads", type=int, help="numba threads (default: all)")
    p.add_argument("--libs", help="comma-separated libraries (default: all installed)")
    p.add_argument("--repeat", type=int, help="minimum timed rounds, at least 3 (default 5)")
    p.add_argument("--min-time", type=float, dest="min_time",
                   help="minimum seconds of timed calls per measurement (default 0.03)")
    p.add_argument("--json", metavar="PATH", help="write the full results as JSON")
    p.add_argument("--save", metavar="NAME", help=f"also save the JSON as {SAVE_DIR}/NAME.json")
    p.add_argument("--compare", metavar="PATH",
                   help="compare with an earlier --json/--save file (or a saved NAME)")
    p.add_argument("--fail-if-slower", type=float, metavar="PCT", dest="fail_if_slower",
                   help="with --compare: exit status 1 if any quatkit op got slower by "
                        "more than PCT percent")
    p.add_argument("--markdown", action="store_true", help="print the table as Markdown")
    p.add_argument("--plot", metavar="PATH.png",
                   help="plot throughput against N with the bandwidth roofline (matplotlib)")
    p.set_defaults(run=run)


def _settings(args):
    from .ops import INTERP_OPS, LIBS, core_ops
    from .runner import Settings

    all_ops = core_ops() + list(INTERP_OPS)
    if args.ops:
        ops = _list(args.ops)
        unknown = [o for o in ops if o not in all_ops]
        if unknown:
            raise CLIError(f"unknown op(s) {', '.join(unknown)}; choose from {', '.join(all_ops)}")
    else:
        ops = [o for o in all_ops if not args.quick or o in QUICK_OPS]
    sizes = ([_size(s) for s in _list(args.sizes)] if args.sizes
             else list(QUICK_SIZES if args.quick else DEFAULT_SIZES))
    if not sizes:
        raise CLIError("--sizes is empty")
    if args.libs:
        libs = _list(args.libs)
        unknown = [x for x in libs if x not in LIBS]
        if unknown:
            raise CLIError(f"unknown librar(y/ies) {', '.join(unknown)}; choose from "
                           f"{', '.join(LIBS)}")
    else:
        libs = list(LIBS)
    repeat = args.repeat if args.repeat is not None else (3 if args.quick else 5)
    if repeat < 3:
        raise CLIError(f"--repeat must be at least 3 (a median of fewer is no statistic), "
                       f"got {repeat}")
    min_time = args.min_time if args.min_time is not None else (0.01 if args.quick else 0.03)
    if not min_time >= 0:
        raise CLIError(f"--min-time must be a non-negative number of seconds, got {min_time}")
    if args.threads is not None:
        import numba

        top = numba.config.NUMBA_NUM_THREADS
        if not 1 <= args.threads <= top:
            raise CLIError(f"--threads must be between 1 and {top}, got {args.threads}")
    return Settings(
        ops=ops, sizes=sizes, libs=libs, dtype=args.dtype, repeat=repeat, min_time=min_time,
        threads=args.threads, quick=args.quick,
        bandwidth_mib=32 if args.quick else 128,
        max_call=0.25 if args.quick else 2.0,
        # the start-up probe reuses the kernel this run has just cached; --quick skips
        # it (a cold compile in a child process would take a third of its budget)
        startup_n=None if args.quick else min(100_000, max(sizes)),
    )


def _compare_path(path: str) -> str:
    if os.path.exists(path):
        return path
    saved = os.path.join(SAVE_DIR, f"{path}.json")
    if os.path.exists(saved):
        return saved
    raise CLIError(f"--compare: no such file {path!r} (nor a saved run {saved!r})")


def _progress():
    if not sys.stdout.isatty():
        return None, lambda: None

    def say(text: str) -> None:
        sys.stdout.write("\r\033[K" + text[:100])
        sys.stdout.flush()

    def clear() -> None:
        sys.stdout.write("\r\033[K")
        sys.stdout.flush()

    return say, clear


def run(args: argparse.Namespace) -> int:
    from . import harness, report
    from .runner import run_benchmark

    settings = _settings(args)
    if args.fail_if_slower is not None and not args.compare:
        raise CLIError("--fail-if-slower needs --compare PATH")
    if args.save and not re.fullmatch(r"[A-Za-z0-9_.-]+", args.save):
        raise CLIError(f"--save expects a plain name (letters, digits, _ . -), got {args.save!r}")
    if args.plot and importlib.util.find_spec("matplotlib") is None:
        raise CLIError('--plot needs matplotlib, which is not installed: '
                       'pip install "quatkit[plot]"')
    baseline = harness.read_json(_compare_path(args.compare)) if args.compare else None
    if args.fail_if_slower is not None:
        harness.regressions([], args.fail_if_slower)  # validates the percentage

    say, clear = _progress()
    try:
        doc = run_benchmark(settings, progress=say)
    finally:
        clear()
    print(report.table(doc, markdown=args.markdown))
    print(f"wall time {doc['wall_time']:.1f} s")
    if args.json:
        harness.write_json(doc, args.json)
        print(f"wrote {args.json}")
    if args.save:
        path = harness.write_json(doc, os.path.join(SAVE_DIR, f"{args.save}.json"))
        print(f"saved {path}")
    if args.plot:
        print(f"plot {report.plot(doc, args.plot)}")
    status = 0
    wrong = [r for r in doc["results"] if r["lib"] == "quatkit" and r["status"] == "wrong"]
    if wrong:
        print("quatkit disagrees with scipy in: "
              + ", ".join(f"{r['op']}[N={r['n']}]" for r in wrong), file=sys.stderr)
        status = 1
    if baseline is not None:
        rows = harness.compare(doc, baseline)
        print()
        print(report.compare_table(rows, args.fail_if_slower))
        if args.fail_if_slower is not None:
            bad = harness.regressions(rows, args.fail_if_slower)
            if bad:
                print(f"regressed by more than {args.fail_if_slower:g} %: "
                      + ", ".join(f"{r.label()} {r.ratio:.2f}×" for r in bad), file=sys.stderr)
                status = 1
    return status

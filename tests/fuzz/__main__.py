"""``python -m tests.fuzz --cases N --seed S [--real FILE ...]``: counts per format and
outcome, and the first examples of every failing class."""

from __future__ import annotations

import argparse
import collections
import json
import sys
import time

from .runner import BAD, OUTCOMES, fuzz


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tests.fuzz")
    ap.add_argument("--cases", type=int, default=500)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--real", nargs="*", default=[], help="real files to mutate as well")
    ap.add_argument("--mem", type=float, default=3.0, help="RLIMIT_AS of the child, GiB")
    ap.add_argument("--timeout", type=float, default=20.0, help="seconds per case")
    ap.add_argument("--json", help="write every record to this file (JSON lines)")
    ap.add_argument("--examples", type=int, default=3)
    ap.add_argument("--replay", type=int, metavar="I", help="run case I alone, in full")
    ap.add_argument("--keep", metavar="FILE", help="with --replay: copy the case's input here")
    a = ap.parse_args(argv)
    if a.replay is not None:
        from .runner import replay

        replay(a.seed, a.cases, a.replay, a.real, a.keep)
        return 0
    t0 = time.monotonic()
    recs = fuzz(a.cases, a.seed, a.real, int(a.mem * (1 << 30)), a.timeout)
    if a.json:
        with open(a.json, "w") as f:
            for r in recs:
                f.write(json.dumps(r) + "\n")
    table = collections.Counter((r["format"], r["outcome"]) for r in recs)
    fmts = sorted({r["format"] for r in recs})
    cols = [o for o in OUTCOMES if any(table[f, o] for f in fmts)] or ["ok"]
    print(f"{len(recs)} cases, seed {a.seed}, {time.monotonic() - t0:.0f} s")
    print(f"{'format':<12}" + "".join(f"{c:>13}" for c in cols))
    for f in fmts:
        print(f"{f:<12}" + "".join(f"{table[f, c]:>13}" for c in cols))
    bad = [r for r in recs if r["outcome"] in BAD]
    shown = collections.Counter()
    for r in bad:
        key = (r["outcome"], r["format"], r["kind"])
        if shown[key] < a.examples:
            shown[key] += 1
            print(f"- case {r['done']} {r['outcome']} {r['format']} {r['kind']} rc={r['rc']}: "
                  f"{r['stderr'].strip()[-300:]!r}")  # fmt: skip
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())

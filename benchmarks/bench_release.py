"""quatkit's core calls against another checkout of quatkit, side by side in one process.

Run: ``python benchmarks/bench_release.py --base /path/to/other/checkout [--n 1000000]
[--rounds 21]``. The other checkout's ``quatkit`` package is copied into a temporary
folder as ``quatkit_base`` (its absolute self-imports renamed), so both versions load in
this process and every op alternates between them; medians of the rounds, and the
ratio this tree ÷ base. Used for "no op slower" checks of a change (README, "Performance").
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import shutil
import sys
import tempfile
import time

import numpy as np


def _load_base(checkout: str):
    src = os.path.join(checkout, "quatkit")
    if not os.path.isfile(os.path.join(src, "__init__.py")):
        raise SystemExit(f"{checkout!r} holds no quatkit package")
    root = tempfile.mkdtemp(prefix="quatkit-base-")
    dst = os.path.join(root, "quatkit_base")
    shutil.copytree(src, dst, ignore=shutil.ignore_patterns("__pycache__"))
    pat = re.compile(r"\bquatkit(?=[.\"' ])")
    for folder, _, files in os.walk(dst):
        for name in files:
            if name.endswith(".py"):
                path = os.path.join(folder, name)
                with open(path, encoding="utf-8") as f:
                    text = f.read()
                with open(path, "w", encoding="utf-8") as f:
                    f.write(pat.sub("quatkit_base", text))
    sys.path.insert(0, root)
    import quatkit_base

    return quatkit_base


def _cases(B, n: int):
    rng = np.random.default_rng(0)
    q = B.random(n, rng=1)
    p = B.random(n, rng=2)
    v = rng.standard_normal((n, 3))
    m = B.to_matrix(q)
    e = rng.uniform(-3, 3, (n, 3))
    rv = B.to_rotvec(q)
    t = rng.uniform(0, 1, n)
    keys = B.random(10**4, rng=3)
    kt = np.arange(10**4, dtype=float)
    at = np.sort(rng.uniform(0, 10**4 - 1, n))
    q32, v32 = q.astype(np.float32), v.astype(np.float32)
    big = {
        "rotate": lambda k: k.rotate(q, v),
        "rotate_one": lambda k: k.rotate(q[0], v),
        "multiply": lambda k: k.multiply(q, p),
        "normalize": lambda k: k.normalize(q),
        "conjugate": lambda k: k.conjugate(q),
        "inverse": lambda k: k.inverse(q),
        "to_matrix": lambda k: k.to_matrix(q),
        "from_matrix": lambda k: k.from_matrix(m),
        "from_euler": lambda k: k.from_euler("xyz", e),
        "to_euler": lambda k: k.to_euler(q, "xyz", warn=False),
        "to_rotvec": lambda k: k.to_rotvec(q),
        "from_rotvec": lambda k: k.from_rotvec(rv),
        "exp": lambda k: k.exp(q),
        "log": lambda k: k.log(q),
        "slerp": lambda k: k.slerp(q, p, t),
        "nlerp": lambda k: k.nlerp(q, p, t),
        "slerp from one": lambda k: k.slerp(q[0], p, t),  # broadcast: the strided kernel
        "squad": lambda k: k.squad(q, p, p, q, t),
        "sample_slerp": lambda k: k.sample_tracks([keys], [kt], at),
        "rotate f32": lambda k: k.rotate(q32, v32),
        "multiply f32": lambda k: k.multiply(q32, q32),
    }
    q1, p1, v1 = q[:1].copy(), p[:1].copy(), v[:1].copy()
    small = {
        "rotate N=1": lambda k: k.rotate(q1, v1),
        "multiply N=1": lambda k: k.multiply(q1, p1),
        "slerp N=1": lambda k: k.slerp(q1[0], p1[0], 0.3),
    }
    return big, small


def _alternate(fn, A, B, rounds: int, inner: int) -> tuple[float, float]:
    for k in (A, B):
        for _ in range(max(2, inner)):
            fn(k)
    tb, ta = [], []
    for _ in range(rounds):
        for k, ts in ((B, tb), (A, ta)):
            t0 = time.perf_counter()
            for _ in range(inner):
                fn(k)
            ts.append((time.perf_counter() - t0) / inner)
    return float(np.median(tb)), float(np.median(ta))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", required=True, help="another checkout (holding quatkit/)")
    ap.add_argument("--n", type=int, default=10**6)
    ap.add_argument("--rounds", type=int, default=21)
    args = ap.parse_args(argv)
    B = _load_base(args.base)
    import quatkit as A

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            cpu = next(ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name"))
    except (OSError, StopIteration):
        pass
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"this tree ÷ {args.base}; N = {args.n}, {args.rounds} alternating rounds, medians;"
          f" CPU: {cpu}; load {load:.2f}")  # fmt: skip
    print(f"{'op':<16}{'base':>12}{'this tree':>12}{'ratio':>8}")
    big, small = _cases(B, args.n)
    for name, fn in big.items():
        b, a = _alternate(fn, A, B, args.rounds, 1)
        print(f"{name:<16}{b * 1e3:>10.3f}ms{a * 1e3:>10.3f}ms{a / b:>8.2f}", flush=True)
    for name, fn in small.items():
        b, a = _alternate(fn, A, B, args.rounds, 2000)
        print(f"{name:<16}{b * 1e6:>10.3f}us{a * 1e6:>10.3f}us{a / b:>8.2f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""quatkit.scipy's Rotation and Slerp against scipy's, side by side in one process.

Run: ``python benchmarks/bench_scipy_layer.py [--n 1000000] [--repeat 7] [--check]``

Each row times the same call on the same float64 inputs with ``quatkit.scipy`` and with
``scipy.spatial.transform``, alternating the two, and reports the medians, their ratio
and the target ratio (``--check``: exit status 1 when a row misses its target). Objects
are built outside the timing; results are compared before anything is timed. The
one-element row times ``Rotation.from_quat(q).apply(v)`` including construction.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_THREAD_TIMEOUT", "4")  # as quatkit bench: no spinning

import argparse  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
import scipy  # noqa: E402
from scipy.spatial.transform import Rotation as SR  # noqa: E402
from scipy.spatial.transform import Slerp as SS  # noqa: E402

from quatkit.scipy import Rotation as QR  # noqa: E402
from quatkit.scipy import Slerp as QS  # noqa: E402

# (row, target speed-up of quatkit.scipy over scipy)
TARGETS = {
    "apply": 10, "r1 * r2": 50, "from_euler": 40, "as_euler": 6, "from_matrix": 15,
    "as_matrix": 2.5, "as_rotvec": 10, "as_davenport": 20, "inv": 1.5, "magnitude": 5,
    "mean": 3, "Slerp 1e4 keys": 15, "from_quat(q).apply(v), N=1": 2,
}  # fmt: skip


def cpu_model() -> str:
    from quatkit.bench.machine import cpu_name

    return cpu_name()


def cases(n: int):
    """(row, quatkit call, scipy call, compare) with the inputs bound."""
    rng = np.random.default_rng(0)
    q1 = rng.normal(size=(n, 4))
    q1 /= np.linalg.norm(q1, axis=1, keepdims=True)
    q2 = rng.normal(size=(n, 4))
    q2 /= np.linalg.norm(q2, axis=1, keepdims=True)
    v = rng.normal(size=(n, 3))
    ang = rng.uniform(-np.pi, np.pi, size=(n, 3))
    qa, qb, sa, sb = QR.from_quat(q1), QR.from_quat(q2), SR.from_quat(q1), SR.from_quat(q2)
    mats = sa.as_matrix()
    dav = np.array([[1.0, 0, 0], [0, 1, 0], [0, 0, 1]])
    nk = 10_000
    kt = np.sort(rng.uniform(0, 100, nk))
    kt[0], kt[-1] = 0.0, 100.0
    kq = rng.normal(size=(nk, 4))
    qs, ss = QS(kt, QR.from_quat(kq)), SS(kt, SR.from_quat(kq))
    tt = rng.uniform(0, 100, n)
    q0, v0 = q1[0].copy(), v[0].copy()
    same_rot = "rot"
    return [
        ("apply", lambda: qa.apply(v), lambda: sa.apply(v), "arr"),
        ("r1 * r2", lambda: qa * qb, lambda: sa * sb, same_rot),
        ("from_euler", lambda: QR.from_euler("xyz", ang),
         lambda: SR.from_euler("xyz", ang), same_rot),
        ("as_euler", lambda: qa.as_euler("xyz"), lambda: sa.as_euler("xyz"), "arr"),
        ("from_matrix", lambda: QR.from_matrix(mats), lambda: SR.from_matrix(mats), same_rot),
        ("as_matrix", qa.as_matrix, sa.as_matrix, "arr"),
        ("as_rotvec", qa.as_rotvec, sa.as_rotvec, "arr"),
        ("as_davenport", lambda: qa.as_davenport(dav, "e"),
         lambda: sa.as_davenport(dav, "e"), "arr"),
        ("inv", qa.inv, sa.inv, same_rot),
        ("magnitude", qa.magnitude, sa.magnitude, "arr"),
        ("mean", qa.mean, sa.mean, same_rot),
        ("Slerp 1e4 keys", lambda: qs(tt), lambda: ss(tt), same_rot),
        ("from_quat(q).apply(v), N=1", lambda: QR.from_quat(q0).apply(v0),
         lambda: SR.from_quat(q0).apply(v0), "arr"),
    ]  # fmt: skip


def agree(a, b, kind) -> float:
    if kind == "rot":
        a, b = a.as_quat(), b.as_quat()
        return float(np.minimum(np.abs(a - b).max(axis=-1), np.abs(a + b).max(axis=-1)).max())
    return float(np.abs(np.asarray(a) - np.asarray(b)).max())


def timed(fn, inner: int) -> float:
    t0 = time.perf_counter()
    for _ in range(inner):
        fn()
    return (time.perf_counter() - t0) / inner


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10**6)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--check", action="store_true", help="exit 1 when a target is missed")
    args = ap.parse_args(argv)
    print(f"quatkit.scipy vs scipy {scipy.__version__}, float64, N = {args.n}, "
          f"median of {args.repeat}; CPU: {cpu_model()}, {os.cpu_count()} cores")  # fmt: skip
    print(f"{'row':28s} {'quatkit.scipy':>14s} {'scipy':>12s} {'ratio':>8s} {'target':>7s}")
    missed = []
    for name, fq, fs, kind in cases(args.n):
        err = agree(fq(), fs(), kind)  # also compiles quatkit's kernels
        if err > 1e-9:
            print(f"{name}: results differ by {err:.3g}; not timed")
            missed.append(name)
            continue
        one = name.endswith("N=1")
        inner = 2000 if one else 1
        tq, ts = [], []
        for _ in range(args.repeat):
            tq.append(timed(fq, inner))
            ts.append(timed(fs, inner))
        mq, ms = statistics.median(tq), statistics.median(ts)
        ratio = ms / mq
        target = TARGETS[name]
        unit, scale = ("us", 1e6) if one else ("ms", 1e3)
        flag = "" if ratio >= target else "  MISSED"
        print(f"{name:28s} {mq * scale:11.3f} {unit} {ms * scale:9.3f} {unit} "
              f"{ratio:7.1f}x {target:6.1f}x{flag}")  # fmt: skip
        if ratio < target:
            missed.append(name)
    if missed:
        print("missed: " + ", ".join(missed))
    return 1 if (missed and args.check) else 0


if __name__ == "__main__":
    sys.exit(main())

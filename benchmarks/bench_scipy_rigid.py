"""``quatkit.scipy.RigidTransform`` and ``RotationSpline`` against scipy's, side by side.

Run: ``python benchmarks/bench_scipy_rigid.py [--n 1000000] [--repeat 7]``.

Objects are built outside the timing (both libraries alike); each repeat times scipy and
quatkit one after the other, so a busy machine slows both; the table gives medians,
their ratio and the target ratio. Every quatkit result is compared with scipy's before
anything is timed. float64 throughout.

Rows:

- ``apply paired``: N transforms on N points.
- ``apply one``: one transform on N points.
- ``compose``: ``tf1 * tf2`` of N transforms each.
- ``spline``: ``RotationSpline`` with 10⁴ keys evaluated at N sorted times.
- ``inv``, ``as_matrix``: no target, for reference.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.spatial.transform import RigidTransform as SciTf
from scipy.spatial.transform import Rotation as SciRot
from scipy.spatial.transform import RotationSpline as SciSpline

from quatkit.scipy import RigidTransform, Rotation, RotationSpline

TARGETS = {"apply paired": 10.0, "apply one": 10.0, "compose": 50.0, "spline": 20.0}


def _cpu() -> str:
    from quatkit.bench.machine import cpu_name

    return cpu_name()


def _time(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def _same_rot(a: np.ndarray, b: np.ndarray, atol: float = 1e-10) -> None:
    d = np.minimum(np.abs(a - b).max(axis=-1), np.abs(a + b).max(axis=-1)).max()
    assert d <= atol, f"results differ by {d:.3g}: not timed"


def cases(n: int, rng):
    q = SciRot.random(n, rng=rng).as_quat()
    t = rng.normal(size=(n, 3))
    q2 = SciRot.random(n, rng=rng).as_quat()
    t2 = rng.normal(size=(n, 3))
    v = rng.normal(size=(n, 3))
    s1, s2 = SciTf.from_components(t, SciRot.from_quat(q)), SciTf.from_components(
        t2, SciRot.from_quat(q2)
    )
    k1 = RigidTransform.from_components(t, Rotation.from_quat(q))
    k2 = RigidTransform.from_components(t2, Rotation.from_quat(q2))
    one_s, one_k = s1[0], k1[0]

    keys = SciRot.random(10_000, rng=rng)
    ktimes = np.cumsum(rng.uniform(0.5, 1.5, 10_000))
    x = np.sort(rng.uniform(ktimes[0], ktimes[-1], n))
    sp_s = SciSpline(ktimes, keys)
    sp_k = RotationSpline(ktimes, Rotation.from_quat(keys.as_quat()))

    np.testing.assert_allclose(k1.apply(v), s1.apply(v), atol=1e-10)
    np.testing.assert_allclose(one_k.apply(v), one_s.apply(v), atol=1e-10)
    np.testing.assert_allclose((k1 * k2).as_matrix(), (s1 * s2).as_matrix(), atol=1e-10)
    _same_rot(sp_k(x).as_quat(), sp_s(x).as_quat())

    return {
        "apply paired": (lambda: s1.apply(v), lambda: k1.apply(v)),
        "apply one": (lambda: one_s.apply(v), lambda: one_k.apply(v)),
        "compose": (lambda: s1 * s2, lambda: k1 * k2),
        "spline": (lambda: sp_s(x), lambda: sp_k(x)),
        "inv": (lambda: s1.inv(), lambda: k1.inv()),
        "as_matrix": (lambda: s1.as_matrix(), lambda: k1.as_matrix()),
    }


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(0)
    table = cases(args.n, rng)
    for sci, qk in table.values():  # warm-up (compilation, first touch)
        sci()
        qk()
    print(f"N = {args.n}, float64, medians of {args.repeat}; CPU: {_cpu()}")
    print(f"{'row':<14}{'scipy ms':>11}{'quatkit ms':>12}{'ratio':>9}{'target':>8}")
    ok = True
    for name, (sci, qk) in table.items():
        ts, tq = [], []
        for _ in range(args.repeat):
            ts.append(_time(sci))
            tq.append(_time(qk))
        ms, mq = 1e3 * float(np.median(ts)), 1e3 * float(np.median(tq))
        target = TARGETS.get(name)
        met = "" if target is None else ("ok" if ms / mq >= target else "MISSED")
        ok &= met != "MISSED"
        tgt = f"{target:.0f}x" if target else "-"
        print(f"{name:<14}{ms:>11.2f}{mq:>12.3f}{ms / mq:>8.1f}x{tgt:>8} {met}")
    print("all targets met" if ok else "some targets missed")


if __name__ == "__main__":
    main()

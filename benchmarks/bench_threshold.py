"""Where the multi-threaded variant of a kernel starts to pay: serial vs parallel; and
where non-temporal stores start to pay: plain vs streamed.

Run as a script (``python benchmarks/bench_threshold.py``) on a quiet machine; it prints,
for the cheapest memory-bound kernels, the median time of both variants per batch size
and the smallest size from which the parallel one is faster. That size is
``quatkit._kernels._jit.PARALLEL_THRESHOLD``. With ``--stream`` it prints, per output
size, plain against non-temporal stores (into a reused output and into a fresh one) for
the kernels that can stream; ``quatkit._kernels._jit.STREAM_BYTES`` is set from it.
Under pytest it runs the serial/parallel comparison at two sizes through
pytest-benchmark.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

import quatkit as qk
from quatkit._dispatch import variant as variant_for
from quatkit._kernels import algebra, rotation

SIZES = [1 << k for k in range(8, 21)]


def _cases(n):
    q = qk.random(n, rng=0)
    p = qk.random(n, rng=1)
    v = np.ones((n, 3))
    return {
        "multiply": (algebra.multiply, (q, p, np.empty_like(q))),
        "normalize": (algebra.normalize, (q, np.empty_like(q))),
        "rotate": (rotation.rotate_paired, (q, v, np.empty_like(v), 1.0)),
    }


def _median(fn, args, repeat=25):
    fn(*args)
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn(*args)
        ts.append(time.perf_counter() - t)
    return float(np.median(ts))


def crossover() -> dict[str, int]:
    found: dict[str, int] = {}
    print(f"{'n':>8} " + " ".join(f"{k + ' s/p (us)':>24}" for k in _cases(2)))
    for n in SIZES:
        row = []
        for name, (kern, args) in _cases(n).items():
            s = _median(kern.serial, args) * 1e6
            p = _median(kern.parallel, args) * 1e6
            row.append(f"{s:11.1f} /{p:11.1f}")
            if p < s and name not in found:
                found[name] = n
        print(f"{n:>8} " + " ".join(f"{r:>24}" for r in row))
    return found


@pytest.mark.parametrize("n", [1 << 12, 1 << 16])
@pytest.mark.parametrize("variant", ["serial", "parallel"])
def test_threshold_multiply(benchmark, n, variant):
    kern, args = _cases(n)["multiply"]
    benchmark.group = f"threshold multiply n={n}"
    benchmark(getattr(kern, variant), *args)


def _stream_cases(n, stream):
    q = qk.random(n, rng=0)
    v = np.ones((n, 3))
    m = qk.to_matrix(q[0])
    z = rotation.NO_SHIFT
    return {
        "rotate one": (rotation.rotate_one, lambda o: (m, z, z, False, v, o, stream), v.shape),
        "to_matrix": (rotation.to_matrix, lambda o: (q, o, stream), (n, 3, 3)),
    }


def stream_table() -> None:
    title = " plain/stream, reused | fresh (us)"
    names = list(_stream_cases(2, None))
    print(f"{'rows':>8} {'out MiB':>8}  " + "  ".join(f"{k + title:>52}" for k in names))
    for n in [1 << k for k in range(12, 23)]:
        row = []
        mib = 0.0
        for name in _stream_cases(2, None):
            cells = []
            for fresh in (False, True):
                for stream in (None, True):
                    kern, make, shape = _stream_cases(n, stream)[name]
                    fn = variant_for(kern, n)
                    if fresh:
                        def call(fn=fn, make=make, shape=shape):
                            return fn(*make(np.empty(shape)))

                        cells.append(_median(call, ()) * 1e6)
                    else:
                        cells.append(_median(fn, make(np.empty(shape))) * 1e6)
            mib = max(mib, 8 * float(np.prod(shape)) / 2**20)
            row.append(f"{cells[0]:9.0f} /{cells[1]:9.0f} | {cells[2]:9.0f} /{cells[3]:9.0f}")
        print(f"{n:>8} {mib:8.1f}  " + "  ".join(f"{r:>52}" for r in row))


if __name__ == "__main__":
    import sys

    if "--stream" in sys.argv[1:]:
        stream_table()
    else:
        print("parallel faster from:", crossover())

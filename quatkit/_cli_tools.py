"""``quatkit info`` and ``quatkit warmup``."""

from __future__ import annotations

import importlib
import os
import platform
import sys
import time

import numpy as np

# Modules that may provide ``_warmup(dtype, n)``: each compiles its kernels for one dtype
# and one batch size (the serial variant below the parallel threshold, the parallel one
# at it). Missing modules are skipped.
WARMUP_MODULES = (
    "quatkit._warmup_core",
    "quatkit.interpolate",
    "quatkit.pointcloud",
    "quatkit.animation",
    "quatkit.rigid",
    "quatkit.scipy._spline",
    "quatkit.scipy._rotation",
)

OPTIONAL = ("quaternion", "quaternionic", "rowan", "dask", "distributed", "laspy", "matplotlib")


def cache_location() -> str:
    from ._kernels import _jit

    if not _jit.CACHE:
        return "disabled (QUATKIT_CACHE=0)"
    import numba

    if numba.config.CACHE_DIR:
        return numba.config.CACHE_DIR
    return os.path.join(os.path.dirname(_jit.__file__), "__pycache__")


def threading_info() -> tuple[str, int]:
    import numba

    from ._kernels import algebra

    a = np.zeros((2, 4))
    a[:, 3] = 1.0
    algebra.normalize.parallel(a, np.empty_like(a))  # the layer is chosen on first use
    return numba.threading_layer(), numba.get_num_threads()


def info_lines() -> list[tuple[str, str]]:
    import llvmlite
    import numba
    import scipy

    from . import __version__
    from ._kernels import _jit

    layer, threads = threading_info()
    rows = [
        ("quatkit", __version__),
        ("python", sys.version.split()[0]),
        ("platform", f"{platform.system()} {platform.machine()} ({os.cpu_count()} CPUs)"),
        ("numpy", np.__version__),
        ("numba", numba.__version__),
        ("llvmlite", llvmlite.__version__),
        ("scipy", scipy.__version__),
        ("threading layer", layer),
        ("threads", str(threads)),
        ("parallel threshold", f"{_jit.PARALLEL_THRESHOLD} elements"),
        ("cache", cache_location()),
        ("SVML", "active" if numba.config.USING_SVML else "not active"),
    ]
    for name in OPTIONAL:
        try:
            mod = importlib.import_module(name)
            rows.append((name, getattr(mod, "__version__", "installed")))
        except Exception:
            rows.append((name, "not installed"))
    return rows


def run_info(args) -> int:
    rows = info_lines()
    width = max(len(k) for k, _ in rows)
    for k, v in rows:
        print(f"{k:<{width}}  {v}")
    return 0


def warmup(verbose: bool = False) -> tuple[int, float]:
    """Compile (and cache) every kernel for float32 and float64; returns
    ``(signatures compiled in this process, seconds)``."""
    from ._kernels import _jit, _store

    t0 = time.perf_counter()
    before = _jit.compiled_signatures()
    limit = _store.STREAM_BYTES
    try:
        # a second round with every output "large": the kernels that can write with
        # non-temporal stores compile that specialisation too
        for stream_bytes in (limit, 0):
            _store.STREAM_BYTES = stream_bytes
            _warmup_modules(_jit.PARALLEL_THRESHOLD, verbose and stream_bytes == limit)
    finally:
        _store.STREAM_BYTES = limit
    return _jit.compiled_signatures() - before, time.perf_counter() - t0


def _warmup_modules(threshold: int, verbose: bool) -> None:
    for modname in WARMUP_MODULES:
        try:
            mod = importlib.import_module(modname)
        except ModuleNotFoundError:
            continue
        fn = getattr(mod, "_warmup", None)
        if fn is None:
            continue
        for dtype in (np.float32, np.float64):
            for n in (2, threshold):
                if verbose:
                    print(f"compiling {modname} {np.dtype(dtype).name} n={n}", flush=True)
                fn(np.dtype(dtype), n)


def run_warmup(args) -> int:
    count, seconds = warmup(verbose=args.verbose)
    print(f"compiled {count} kernel specialisations in {seconds:.1f} s; cache: {cache_location()}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("info", help="versions, threading layer, threads, cache, SVML")
    p.set_defaults(run=run_info)
    p = sub.add_parser("warmup", help="compile and cache every kernel for float32 and float64")
    p.add_argument("-v", "--verbose", action="store_true", help="name each module as it compiles")
    p.set_defaults(run=run_warmup)

"""``quatkit info`` and ``quatkit warmup``."""

from __future__ import annotations

import importlib
import os
import platform
import sys
import time

# Modules that provide ``_warmup(dtype, n)``: each compiles its kernels for one dtype and
# one batch size (the serial variant below the parallel threshold, the parallel one at
# it). NumPy and numba load only when a command runs, so ``--help`` stays fast.
WARMUP_MODULES = (
    "quatkit.algebra",
    "quatkit.rotation",
    "quatkit.euler",
    "quatkit.interpolate",
    "quatkit.pointcloud",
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
    import numpy as np

    from ._dispatch import variant
    from ._kernels import _jit, algebra

    a = np.zeros((2, 4))
    a[:, 3] = 1.0
    variant(algebra.normalize, _jit.PARALLEL_THRESHOLD)(a, np.empty_like(a))  # picks the layer
    return numba.threading_layer(), numba.get_num_threads()


def info_lines() -> list[tuple[str, str]]:
    import llvmlite
    import numba
    import numpy as np
    import scipy

    from . import __version__
    from ._kernels import _jit, _store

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
        ("streaming stores", _store.known_answers()),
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


def default_jobs() -> int:
    """The CPUs this process may run on (the processes ``quatkit warmup`` starts)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def warmup(verbose: bool = False, jobs: int = 1, times=None) -> tuple[int, int, float]:
    """Compile (and cache) every kernel for float32 and float64; returns
    ``(specialisations compiled, specialisations loaded from the cache, seconds)`` (with a
    warm cache: none compiled).

    ``jobs > 1`` compiles in that many worker processes first (numba compiles one kernel
    at a time per process, holding the GIL), each taking one module and dtype at a time,
    then loads everything into this process, which checks that every specialisation is
    cached (and compiles any that is not). The workers may compile one kernel at the
    same moment: :func:`quatkit._kernels._jit._lock_cache_file` keeps the cache whole.
    Then ``compiled`` counts the workers' compiles and this process's, ``loaded`` what
    this process loaded. ``times``: a :class:`_CompileTimes`
    that also receives the workers' compile times."""
    from ._kernels import _jit

    t0 = time.perf_counter()
    by_workers = 0
    if jobs > 1 and _jit.CACHE:
        from ._kernels import _store

        if _store.STREAM_WINS is None:  # the streaming probe, here and once: in a worker
            # it would time its kernel against its siblings' compiles
            before = _jit.cache_counts()[0]
            try:
                for size in (8, 4):
                    _store.stream_wins(size)
            except (OSError, MemoryError, RuntimeError):  # then each worker asks itself
                pass
            by_workers += _jit.cache_counts()[0] - before  # the probe's compiles
        try:
            by_workers += _warm_in_workers(jobs, verbose, times)
        except (OSError, ImportError, RuntimeError) as e:  # no process pool here (a
            # sandbox without semaphores, a worker that died): compile in this process
            print(f"quatkit warmup: worker processes failed ({type(e).__name__}: {e}); "
                  "compiling in this process", file=sys.stderr)  # fmt: skip
    compiled0, loaded0 = _jit.cache_counts()
    for modname in WARMUP_MODULES:
        for dtype in ("float32", "float64"):
            _warm_unit_here(modname, dtype, verbose and jobs <= 1)
    compiled, loaded = _jit.cache_counts()
    return by_workers + compiled - compiled0, loaded - loaded0, time.perf_counter() - t0


# a batch size at or above every flat twin's smallest batch (quatkit._kernels._jit.FlatTwin
# min_rows, at most 64) and below the threading threshold
_WARM_MID = 256


def _warm_unit_here(modname: str, dtype: str, verbose: bool) -> None:
    """One module's kernels for one dtype: serial and threaded sizes, and a second round
    with every output "large" and the 4K-aliasing exception off (it depends on where the
    allocator put the arrays), so that the kernels that can write with non-temporal
    stores compile that specialisation too, in every process."""
    import numpy as np

    from ._kernels import _jit, _store

    fn = importlib.import_module(modname)._warmup
    limit, near = _store.STREAM_BYTES, _store._ALIAS_NEAR
    try:
        for stream_bytes, alias_near in ((limit, near), (0, 0)):
            _store.STREAM_BYTES, _store._ALIAS_NEAR = stream_bytes, alias_near
            # serial 2-D kernels (below every flat twin's smallest batch), serial flat
            # twins (a mid-size full batch) and threaded ones; only threaded calls
            # stream, so the second round needs only the threaded size
            sizes = (2, _WARM_MID, _jit.PARALLEL_THRESHOLD) if stream_bytes == limit else (
                _jit.PARALLEL_THRESHOLD,
            )
            for n in sizes:
                if verbose and stream_bytes == limit:
                    print(f"compiling {modname} {dtype} n={n}", flush=True)
                fn(np.dtype(dtype), n)
    finally:
        _store.STREAM_BYTES, _store._ALIAS_NEAR = limit, near


def _warm_unit(modname: str, dtype: str, verbose: bool) -> tuple[int, dict]:
    """A worker's task: :func:`_warm_unit_here`; returns (compiled, compile times)."""
    from ._kernels import _jit

    times = _CompileTimes()
    c0, _ = _jit.cache_counts()
    with times:
        _warm_unit_here(modname, dtype, verbose)
    return _jit.cache_counts()[0] - c0, times.per


# Heaviest first, so that no worker starts a long module last; the modules whose
# functions call the core kernels (point clouds, scipy) come after those.
_WORKER_ORDER = (
    "quatkit.interpolate",
    "quatkit.euler",
    "quatkit.algebra",
    "quatkit.rotation",
    "quatkit.rigid",
    "quatkit.scipy._spline",
    "quatkit.scipy._rotation",
    "quatkit.pointcloud",
)


def _warm_in_workers(jobs: int, verbose: bool, times) -> int:
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    modules = [m for m in _WORKER_ORDER if m in WARMUP_MODULES]
    modules += [m for m in WARMUP_MODULES if m not in modules]
    units = [(m, d) for m in modules for d in ("float64", "float32")]
    compiled = 0
    ctx = multiprocessing.get_context("spawn")  # no numba threads or locks inherited
    with ProcessPoolExecutor(max_workers=min(jobs, len(units)), mp_context=ctx) as pool:
        futures = [pool.submit(_warm_unit, m, d, verbose) for m, d in units]
        for fut in futures:
            n, per = fut.result()
            compiled += n
            if times is not None:
                for name, ts in per.items():
                    times.per.setdefault(name, []).extend(ts)
    return compiled


class _CompileTimes:
    """A numba compile listener: wall seconds of each top-level compile (which includes
    the helpers compiled for it), by kernel."""

    def __init__(self):
        import numba.core.event as ev

        self.per: dict[str, list[float]] = {}
        self._stack: list[float] = []
        times = self

        class Listener(ev.Listener):
            def on_start(self, event):
                times._stack.append(time.perf_counter())

            def on_end(self, event):
                t = time.perf_counter() - times._stack.pop()
                if not times._stack:
                    fn = event.data["dispatcher"].py_func
                    times.per.setdefault(f"{fn.__module__}.{fn.__qualname__}", []).append(t)

        self._ev, self._listener = ev, Listener()

    def __enter__(self):
        self._ev.register("numba:compile", self._listener)
        return self

    def __exit__(self, *exc):
        self._ev.unregister("numba:compile", self._listener)

    def table(self) -> list[str]:
        rows = sorted(self.per.items(), key=lambda kv: -sum(kv[1]))
        if not rows:
            return ["nothing compiled: every kernel came from the cache"]
        width = max(len(name) for name, _ in rows)
        lines = [f"{'kernel':<{width}}  specialisations  total s  slowest s"]
        for name, ts in rows:
            lines.append(f"{name:<{width}}  {len(ts):>15}  {sum(ts):>7.2f}  {max(ts):>9.2f}")
        return lines


def _positive_int(text: str) -> int:
    import argparse

    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number of at least 1, got {text!r}")
    return value


def run_warmup(args) -> int:
    if args.jobs is None:
        args.jobs = default_jobs()
    times = _CompileTimes()
    with times:
        compiled, loaded, seconds = warmup(verbose=args.verbose, jobs=args.jobs, times=times)
    if args.verbose:
        print("\ncompile times, slowest first (a kernel's time includes the helpers "
              "compiled for it):")
        print("\n".join(times.table()))
    from ._kernels import _jit

    procs = f", {args.jobs} processes" if args.jobs > 1 and _jit.CACHE else ""
    print(f"compiled {compiled} kernel specialisations, loaded {loaded} from the cache, in "
          f"{seconds:.1f} s{procs}; cache: {cache_location()}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("info", help="versions, threading layer, threads, cache, SVML, streaming")
    p.set_defaults(run=run_info)
    p = sub.add_parser("warmup", help="compile and cache every kernel for float32 and float64")
    p.add_argument("-v", "--verbose", action="store_true",
                   help="name each module as it compiles, then list the compile times by "
                        "kernel, slowest first")
    p.add_argument("-j", "--jobs", type=_positive_int, default=None, metavar="N",
                   help="compile in N worker processes (default: the CPUs this process "
                        "may use; 1 compiles in this process only)")
    p.set_defaults(run=run_warmup)

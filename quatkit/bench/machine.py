"""What the numbers were measured on: machine, library versions, numba threading, and
the start-up cost of a fresh process (cold compile versus the on-disk kernel cache)."""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import time
from importlib import metadata

from .ops import LIBS

__all__ = ["machine_info", "cpu_name", "versions", "startup"]

_DISTS = {
    "quatkit": "quatkit",
    "numpy": "numpy",
    "numba": "numba",
    "scipy": "scipy",
    "numpy-quaternion": "numpy-quaternion",
    "quaternionic": "quaternionic",
    "rowan": "rowan",
}


def cpu_name() -> str:
    """This CPU as precisely as the system says: the model name, and where it names no
    generation (a VM's "AMD EPYC" is any of Zen 1 to Zen 5) its family, model and
    stepping and the CPU LLVM compiles for, e.g. ``AMD EPYC (family 25, model 1,
    stepping 1; znver3)``."""
    fields = {}
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as f:
            for line in f:
                name, sep, value = line.partition(":")
                name = name.strip()
                if not line.strip():  # the first processor's block is enough
                    break
                if sep and name in ("model name", "cpu family", "model", "stepping"):
                    fields.setdefault(name, value.strip())
    except OSError:
        pass
    model = fields.get("model name") or platform.processor() or platform.machine()
    detail = []
    if "cpu family" in fields:
        detail.append(
            f"family {fields['cpu family']}, model {fields.get('model', '?')}, "
            f"stepping {fields.get('stepping', '?')}"
        )
    try:
        import llvmlite.binding as llvm

        detail.append(llvm.get_host_cpu_name())
    except Exception:  # noqa: BLE001 - only a finer name
        pass
    return f"{model} ({'; '.join(detail)})" if detail else model


def machine_info() -> dict:
    """Platform, CPU, Python, and numba's threading layer and thread count.

    Call after a parallel kernel has run: numba only knows its threading layer then.
    """
    import numba

    try:
        layer = numba.threading_layer()
    except ValueError:
        layer = "not initialised"
    from .bandwidth import last_level_cache

    return {
        "platform": platform.platform(),
        "cpu": cpu_name(),
        "cpu_count": os.cpu_count(),
        "python": platform.python_version(),
        "threading_layer": layer,
        "threads": numba.get_num_threads(),
        "max_threads": numba.config.NUMBA_NUM_THREADS,
        "last_level_cache": last_level_cache(),
        "svml": bool(getattr(numba.config, "USING_SVML", False)),
        "openblas_thread_timeout": os.environ.get("OPENBLAS_THREAD_TIMEOUT"),
    }


def versions() -> dict:
    """Installed versions of quatkit, its dependencies and the peer libraries."""
    out = {}
    for name, dist in _DISTS.items():
        try:
            out[name] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            if name in LIBS:
                out[name] = None
    return out


_CHILD = """
import json, time
t0 = time.perf_counter()
import numpy as np
import quatkit
t1 = time.perf_counter()
from quatkit.bench import data
q = data.quats({n}, np.{dtype})
v = data.vectors({n}, np.{dtype})
t2 = time.perf_counter()
quatkit.rotate(q, v)
t3 = time.perf_counter()
quatkit.rotate(q, v)
t4 = time.perf_counter()
print(json.dumps({{"import": t1 - t0, "first_call": t3 - t2, "second_call": t4 - t3}}))
"""


def _child(n: int, dtype: str, cache: bool) -> dict:
    env = dict(os.environ)
    env["QUATKIT_CACHE"] = "1" if cache else "0"
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-c", _CHILD.format(n=n, dtype=dtype)],
        env=env, capture_output=True, text=True, timeout=300,
    )
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        tail = (proc.stderr.strip().splitlines() or ["no output"])[-1]
        raise RuntimeError(f"start-up probe failed: {tail}")
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    out["process"] = wall
    out["compile"] = max(out["first_call"] - out["second_call"], 0.0)
    return out


def startup(n: int = 100_000, dtype: str = "float64", prime: bool = True) -> dict:
    """A fresh Python process importing quatkit and calling ``rotate`` (paired, N = n)
    twice: once with ``QUATKIT_CACHE=0`` (every kernel compiled) and once loading the
    on-disk cache. ``prime`` first fills the cache with an unreported cached run (not
    needed when this process has already run that kernel)."""
    cold = _child(n, dtype, cache=False)
    if prime:
        _child(n, dtype, cache=True)
    cached = _child(n, dtype, cache=True)
    return {"op": "rotate", "n": n, "dtype": dtype, "cold": cold, "cached": cached}

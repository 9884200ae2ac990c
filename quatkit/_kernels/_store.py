"""Stores for outputs too large to stay in the cache.

A plain store first reads the cache line it writes (read for ownership), so writing a
large fresh output costs twice its size in memory traffic. A non-temporal store writes
the line without reading it: ``benchmarks/bench_threshold.py --stream`` measures the
gain. Kernels that write large outputs take a ``stream`` argument, True or None
(:func:`stream_flag`: True for outputs of at least
:data:`quatkit._kernels._jit.STREAM_BYTES`), write through :func:`put` and call
:func:`fence` after each block: non-temporal stores are weakly ordered, the fence makes
them visible before the thread moves on.
"""

from __future__ import annotations

import json
import os
import platform
import time

from llvmlite import ir
from numba import prange, types
from numba.core import cgutils
from numba.extending import intrinsic

from ._jit import CACHE, STREAM_BYTES, batch

__all__ = ["put", "fence", "stream_flag", "stream_wins", "BLOCK"]

_X86 = platform.machine().lower() in ("x86_64", "amd64", "i386", "i686", "x86")

# Elements per block of a streaming kernel: one fence per block.
BLOCK = 1024


# An output that starts a little after an input, modulo 4 KiB, makes each load of the
# input look like it may depend on a non-temporal store still in flight (4K aliasing):
# with the result 8-32 bytes after an operand (mod 4096) streamed stores were slower
# than plain ones, from 128 bytes on and at 0 as fast as usual (benchmarks/TUNING.md).
# Large arrays from the allocator start at the same offset in their pages, so the
# window is hit mostly by reused heap blocks.
_ALIAS_PERIOD = 4096
_ALIAS_NEAR = 128


def _address(a) -> int:
    return a.__array_interface__["data"][0]


def stream_flag(nbytes: int, out=None, inputs: tuple = ()):
    """The ``stream`` argument of a streaming kernel for an output of ``nbytes``: True
    from :data:`STREAM_BYTES` on where non-temporal stores are faster on this machine
    (:func:`stream_wins`), unless ``out`` starts less than 128 bytes after one of the
    ``inputs`` modulo 4 KiB (see above), None otherwise."""
    if nbytes < STREAM_BYTES or not (STREAM_WINS if STREAM_WINS is not None else stream_wins()):
        return None
    if out is not None:
        o = _address(out)
        for x in inputs:
            d = (o - _address(x)) % _ALIAS_PERIOD
            if 0 < d < _ALIAS_NEAR:
                return None
    return True


def _nontemporal(builder):
    return builder.module.add_metadata([ir.Constant(ir.IntType(32), 1)])


@intrinsic
def put(typingctx, out, idx, val, stream):
    """``out[idx] = val``; with ``stream`` True a non-temporal store, with None a plain
    one. The choice is made by the type of ``stream`` when the kernel compiles (two
    specialisations), not by a branch: LLVM would merge the two stores of such a branch
    into one and drop the hint. No wraparound, no bounds check: the callers index within
    their loops' ranges."""
    if not isinstance(out, types.Array):
        return None
    nd = len(idx) if isinstance(idx, types.BaseTuple) else 1
    if nd != out.ndim or not isinstance(stream, (types.NoneType, types.Boolean)):
        return None
    nt = isinstance(stream, types.Boolean)

    def codegen(context, builder, sig, args):
        aty, ity = sig.args[0], sig.args[1]
        a, i, v = args[:3]
        ary = context.make_array(aty)(context, builder, a)
        inds = cgutils.unpack_tuple(builder, i) if isinstance(ity, types.BaseTuple) else [i]
        ityps = list(ity) if isinstance(ity, types.BaseTuple) else [ity]
        inds = [context.cast(builder, x, t, types.intp) for x, t in zip(inds, ityps)]
        ptr = cgutils.get_item_pointer(
            context, builder, aty, ary, inds, wraparound=False, boundscheck=False
        )
        st = builder.store(context.cast(builder, v, sig.args[2], aty.dtype), ptr)
        if nt:
            st.set_metadata("nontemporal", _nontemporal(builder))
        return context.get_dummy_value()

    return types.none(out, idx, val, stream), codegen


@intrinsic
def fence(typingctx, stream):
    """After a block of :func:`put` with ``stream`` True: order this thread's
    non-temporal stores before anything it does next (``sfence`` on x86; a full fence
    elsewhere). Nothing for ``stream`` None."""
    if not isinstance(stream, (types.NoneType, types.Boolean)):
        return None
    nt = isinstance(stream, types.Boolean)

    def codegen(context, builder, sig, args):
        if nt:
            if _X86:
                fnty = ir.FunctionType(ir.VoidType(), [])
                fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.x86.sse.sfence")
                builder.call(fn, [])
            else:
                builder.fence("seq_cst")
        return context.get_dummy_value()

    return types.none(stream), codegen


# ---------------------------------------------------------------- is streaming faster here?
# Non-temporal stores are no win everywhere: on the AMD EPYC of benchmarks/TUNING.md they
# made large outputs faster, on the Intel Xeon VM there they made the same kernels 2-4x
# slower. So the choice is measured on the machine, once: :func:`stream_wins` times a
# copy through :func:`put` both ways and caches the answer per CPU model next to numba's
# cache. ``QUATKIT_STREAM=1`` / ``0`` decides without measuring.

#: the answer for this process (None: not asked yet); tests set it
STREAM_WINS: bool | None = None
_PROBE_FLOATS = 1 << 22  # 32 MiB of float64: past the caches of common CPUs
_PROBE_GAIN = 0.9  # streaming must take at most 90% of the plain stores' time


@batch
def _probe_copy(a, out, stream):
    """``out = a`` through :func:`put`, by blocks (the probe's kernel)."""
    total = out.shape[0]
    for blk in prange((total + BLOCK - 1) // BLOCK):
        for i in range(blk * BLOCK, min(total, (blk + 1) * BLOCK)):
            put(out, i, a[i], stream)
        fence(stream)
    return 0


def _cpu_key() -> str:
    model = platform.processor() or ""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as f:
            for line in f:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return f"{platform.machine()} {model} {os.cpu_count()} cpus"


def _probe_file() -> str | None:
    if not CACHE:
        return None
    import numba

    folder = numba.config.CACHE_DIR or os.path.join(os.path.dirname(__file__), "__pycache__")
    return os.path.join(folder, "quatkit-stream-probe.json")


def _measure() -> bool:
    import numpy as np

    a = np.ones(_PROBE_FLOATS)
    out = np.empty_like(a)
    copy = _probe_copy.parallel
    copy(a, out, None)
    copy(a, out, True)
    plain, streamed = [], []
    for _ in range(5):
        for stream, ts in ((None, plain), (True, streamed)):
            t0 = time.perf_counter()
            copy(a, out, stream)
            ts.append(time.perf_counter() - t0)
    return sorted(streamed)[2] <= _PROBE_GAIN * sorted(plain)[2]


def stream_wins() -> bool:
    """Whether non-temporal stores write large outputs faster on this machine: the
    environment's ``QUATKIT_STREAM``, else the cached answer for this CPU model, else a
    measurement (about 0.1 s, once per machine), cached when the cache is writable."""
    global STREAM_WINS
    env = os.environ.get("QUATKIT_STREAM", "").strip().lower()
    if env:
        STREAM_WINS = env not in ("0", "false", "no", "off")
        return STREAM_WINS
    key, path = _cpu_key(), _probe_file()
    if path is not None:
        try:
            with open(path, encoding="utf-8") as f:
                known = json.load(f)
            if isinstance(known, dict) and isinstance(known.get(key), bool):
                STREAM_WINS = known[key]
                return STREAM_WINS
        except (OSError, ValueError):
            pass
    STREAM_WINS = _measure()
    if path is not None:
        try:
            from .._files import atomic_open

            os.makedirs(os.path.dirname(path), exist_ok=True)
            with atomic_open(path, "w", encoding="utf-8") as f:
                json.dump({key: STREAM_WINS}, f)
        except OSError:  # an unwritable cache only means measuring again next time
            pass
    return STREAM_WINS

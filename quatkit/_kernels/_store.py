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
import threading
import time

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from ._jit import CACHE, STREAM_BYTES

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
    for the result's precision (:func:`stream_wins`; float64 when ``out`` is not given),
    unless ``out`` starts less than 128 bytes after one of the ``inputs`` modulo 4 KiB
    (see above), None otherwise."""
    if nbytes < STREAM_BYTES:
        return None
    if STREAM_WINS is not None:
        if not STREAM_WINS:
            return None
    elif not stream_wins(8 if out is None else out.dtype.itemsize):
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
# Non-temporal stores are no win everywhere: on the AMD EPYC (Zen 1) of
# benchmarks/TUNING.md they made large outputs faster, on the Intel Xeon VM they made the
# same kernels 2-4x slower, and on an AMD EPYC (Zen 4) slower in float32 (one scalar
# movntss per value where plain stores vectorise) and no faster in float64. So the choice
# is measured on the machine, once per CPU model and precision: :func:`stream_wins` times
# a real streaming kernel (rotate with one quaternion, the point-cloud kernel) both ways
# and caches the answer next to numba's cache. A plain copy is no stand-in: its
# streamed form won 2.6x on the Zen 4 where every streamed kernel lost.
# ``QUATKIT_STREAM=1`` / ``0`` decides without measuring.

#: the answer for every precision in this process (None: ask :func:`stream_wins`); the
#: environment and tests set it
STREAM_WINS: bool | None = None
#: measured or cached answers of this process, by itemsize
_WINS: dict[int, bool] = {}
_PROBE_BYTES = 1 << 25  # a 32 MiB result: past the caches of common CPUs
# streaming must take at most 85% of the plain stores' time: where the two are close the
# answer would flip between runs (float64 on the Zen 4: 0.83-1.04), and plain stores are
# the form that never lost much anywhere
_PROBE_GAIN = 0.85
_PROBE_ROUNDS = 7


def _cpu_key() -> str:
    """This CPU, as precisely as the system says: the model name alone is "AMD EPYC"
    on both a Zen 1 and a Zen 4 VM, whose answers differ."""
    fields = {}
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as f:
            for line in f:
                name, sep, value = line.partition(":")
                name = name.strip()
                if not sep or name in fields:
                    if not line.strip():  # the first processor's block is enough
                        break
                    continue
                if name in ("model name", "cpu family", "model", "stepping"):
                    fields[name] = value.strip()
    except OSError:
        pass
    model = fields.get("model name") or platform.processor() or ""
    try:
        import llvmlite.binding as llvm

        arch = llvm.get_host_cpu_name()
    except Exception:  # noqa: BLE001 - only a finer key
        arch = ""
    parts = [platform.machine(), model, arch]
    if "cpu family" in fields:
        parts.append(
            f"family {fields['cpu family']} model {fields.get('model', '?')} "
            f"stepping {fields.get('stepping', '?')}"
        )
    parts.append(f"{os.cpu_count()} cpus")
    return " ".join(p for p in parts if p)


def _probe_file() -> str | None:
    if not CACHE:
        return None
    import numba

    folder = numba.config.CACHE_DIR or os.path.join(os.path.dirname(__file__), "__pycache__")
    return os.path.join(folder, "quatkit-stream-probe.json")


def _measure(itemsize: int = 8) -> bool:
    """Time the threaded flat kernel of ``rotate`` with one quaternion into a 32 MiB
    result, with plain and with non-temporal stores, in turn: the same specialisations
    (read-only points, C-contiguous matrix) that ``quatkit.rotate`` calls."""
    import numpy as np

    from . import rotation

    dt = np.float64 if itemsize == 8 else np.float32
    n = _PROBE_BYTES // (3 * itemsize)
    v = np.full(3 * n, 0.5, dt)
    v.flags.writeable = False
    out = np.empty_like(v)
    m = np.ascontiguousarray(np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]], dt))
    z = rotation.NO_SHIFT
    kernel = rotation.rotate_one_flat.parallel
    kernel(m, z, z, False, v, out, None)
    kernel(m, z, z, False, v, out, True)
    plain, streamed = [], []
    for _ in range(_PROBE_ROUNDS):
        for stream, ts in ((None, plain), (True, streamed)):
            t0 = time.perf_counter()
            kernel(m, z, z, False, v, out, stream)
            ts.append(time.perf_counter() - t0)
    mid = _PROBE_ROUNDS // 2
    return sorted(streamed)[mid] <= _PROBE_GAIN * sorted(plain)[mid]


def _size_key(itemsize: int) -> str:
    return f"float{8 * itemsize}"


_PROBE_LOCK = threading.Lock()


def _env_choice() -> tuple[bool, str] | None:
    """``QUATKIT_STREAM`` as (on, the value given), or None when it is not set."""
    env = os.environ.get("QUATKIT_STREAM", "").strip().lower()
    if not env:
        return None
    return env not in ("0", "false", "no", "off"), env


def stream_wins(itemsize: int = 8) -> bool:
    """Whether non-temporal stores write large outputs of ``itemsize``-byte floats faster
    on this machine: the environment's ``QUATKIT_STREAM`` (every precision), else the
    cached answer for this CPU model, else a measurement (about 0.1 s plus one compile,
    once per machine and precision), cached when the cache is writable. Threads asking
    at once wait for one measurement."""
    global STREAM_WINS
    env = _env_choice()
    if env is not None:
        STREAM_WINS = env[0]
        return STREAM_WINS
    if itemsize in _WINS:
        return _WINS[itemsize]
    with _PROBE_LOCK:
        if itemsize in _WINS:  # another thread measured meanwhile
            return _WINS[itemsize]
        key, path, size = _cpu_key(), _probe_file(), _size_key(itemsize)
        mine = _read_probe(path).get(key)
        # answers by precision; a bare bool is an earlier probe's (a plain copy): not kept
        if isinstance(mine, dict) and isinstance(mine.get(size), bool):
            _WINS[itemsize] = mine[size]
            return mine[size]
        wins = _measure(itemsize)
        _WINS[itemsize] = wins
        if path is not None:
            _store_probe(path, key, size, wins)
        return wins


def _read_probe(path: str | None) -> dict:
    if path is None:
        return {}
    try:
        with open(path, encoding="utf-8") as f:
            known = json.load(f)
    except (OSError, ValueError, RecursionError):  # unreadable or not ours: no answers
        return {}
    return known if isinstance(known, dict) else {}


def _store_probe(path: str, key: str, size: str, wins: bool) -> None:
    """Add one answer to the file, read again just before it is replaced (another
    process may have added its own while this one measured)."""
    try:
        from .._files import atomic_open

        known = _read_probe(path)
        mine = known.get(key)
        mine = dict(mine) if isinstance(mine, dict) else {}
        mine[size] = wins
        known[key] = mine
        os.makedirs(os.path.dirname(path), exist_ok=True)
        with atomic_open(path, "w", encoding="utf-8") as f:
            json.dump(known, f)
    except OSError:  # an unwritable cache only means measuring again next time
        pass


def known_answers() -> str:
    """What this process would decide, for ``quatkit info``, without measuring:
    the environment's choice, or the answers in this process and the cache file."""
    env = _env_choice()
    if env is not None:
        return f"{'on' if env[0] else 'off'} (QUATKIT_STREAM={env[1]})"
    if STREAM_WINS is not None:
        return "on" if STREAM_WINS else "off"
    mine = _read_probe(_probe_file()).get(_cpu_key())
    mine = mine if isinstance(mine, dict) else {}
    parts = []
    for itemsize in (8, 4):
        size = _size_key(itemsize)
        ans = _WINS.get(itemsize, mine.get(size))
        word = "not measured yet" if not isinstance(ans, bool) else ("on" if ans else "off")
        parts.append(f"{size} {word}")
    size = f"{STREAM_BYTES >> 20} MiB" if STREAM_BYTES >= 1 << 20 else f"{STREAM_BYTES} bytes"
    return ", ".join(parts) + f" (from {size}, measured once per CPU)"


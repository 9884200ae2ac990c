"""Fewer threads for a large threaded call while other threads of this process run.

A script that calls NumPy or scipy (OpenBLAS, multi-threaded) and quatkit in turn leaves
OpenBLAS's worker threads spinning for a while after each of its calls. A threaded
quatkit kernel started then splits its work evenly over numba's threads, one of them
shares a core with a spinning thread, and the whole call waits for it: `rotate` with
one quaternion on 10**6 points took 6.0 ms right after `Rotation.apply`, against
0.47 ms alone (2-core AMD EPYC VM, `python benchmarks/bench_plainloop.py`). With as
many threads as there are cores nobody else is using it took 1.5 ms.

So before a threaded call of at least :data:`SCAN_MIN` work, the state of every other
thread of this process (Linux: ``/proc/self/task/<tid>/stat``, one ``pread`` of an
open file each, ~4 µs) is read, and if some are running (state ``R``) the call gets
``cores - running`` threads (at least one; never more than numba's current count).
numba's own worker threads are left out: their ids come from a kernel that reports
the thread id of each iteration (:func:`worker_ids`), run once for each calling thread
and thread count (OpenMP gives each calling thread a team of its own, and its workers
spin for a while after each call too); a thread count the user lowered starts no
worker. An answer is kept for 10 ms per calling thread. Nothing changes where this
cannot be done (another OS, no ``gettid``, numba's TBB layer, whose workers come and
go, a process with more than :data:`_MAX_OTHERS` other threads), and
``QUATKIT_CONTENTION=0`` turns it off.

The thread ids come from :func:`worker_ids`, whose ``gettid`` is declared by name in
the kernel's LLVM module, as the C-library fallbacks of :mod:`._mathfn` are: the JIT
resolves it in the process when the code is compiled or loaded from the cache (the
address of a ``ctypes`` function would make the kernel uncacheable); only where the
symbol exists (glibc 2.30 and later, musl 1.2.2): see :func:`available`.
"""

from __future__ import annotations

import os
import sys
import threading
import time

import numba
import numpy as np
from llvmlite import ir
from numba import prange, types
from numba.extending import intrinsic

from ._jit import batch


def available() -> bool:
    """Whether this process can resolve ``gettid`` (an unresolved symbol would stop the
    JIT, not raise)."""
    try:
        import llvmlite.binding as llvm

        return bool(llvm.address_of_symbol("gettid"))
    except Exception:
        return False


@intrinsic
def _gettid(typingctx):
    sig = types.int64()

    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(ir.IntType(32), [])
        fn = builder.module.globals.get("gettid")
        if fn is None:
            fn = ir.Function(builder.module, fnty, "gettid")
        return builder.sext(builder.call(fn, []), ir.IntType(64))

    return sig, codegen


@batch
def worker_ids(out):
    """``out[i]`` = the id of the thread that ran iteration ``i`` (every thread of the
    team runs some when ``out`` has several elements per thread)."""
    for i in prange(out.shape[0]):
        out[i] = _gettid()
    return 0


SCAN_MIN = 1 << 19  # work (elements x relative cost) from which a threaded call checks
_RELIST = 0.25  # seconds between listings of the process's threads (new BLAS pools)
# seconds an answer is kept (per calling thread): the reads take ~11 µs in a loop of
# checks but ~42 µs right after a threaded call, while numba's workers still spin (AMD
# EPYC Zen 5 VM), so a loop of large calls reads once per several calls; OpenBLAS's threads
# spin for 0.1-0.2 s after each of its calls, far longer
_KEEP = 0.01
_ON = sys.platform.startswith("linux") and os.environ.get(
    "QUATKIT_CONTENTION", "1"
).strip().lower() not in ("0", "false", "no", "off")
_lock = threading.Lock()
# most other threads whose states are read: with more, none is read until a later
# listing (every _RELIST seconds) finds fewer (the reads would cost more than they
# save, and each keeps a file open)
_MAX_OTHERS = 32
_state: dict = {
    "pid": None,  # the process the ids below belong to
    "own": set(),  # numba's workers (of every calling thread's team)
    "teams": {},  # calling thread id -> the team size its workers were found for
    "fds": {},  # other thread id -> its open stat file
    "listed": 0.0,
    "cpus": 1,
    "answers": {},  # calling thread id -> (time, running others)
}


def _after_fork() -> None:  # a lock held by another thread at fork() stays held in the child
    global _lock
    _lock = threading.Lock()
    _close_all()  # (the child's copies of files that name the parent's threads)
    _state["pid"] = None  # the child's thread ids are found again
    _state["answers"] = {}


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_after_fork)


def _close_all() -> None:
    for fd in _state["fds"].values():
        try:
            os.close(fd)
        except OSError:
            pass
    _state["fds"] = {}


def _reset() -> None:
    """A new process (or the first call): nothing known yet."""
    _close_all()
    _state.update(pid=os.getpid(), own=set(), teams={}, listed=0.0, answers={})
    try:
        _state["cpus"] = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        _state["cpus"] = os.cpu_count() or 1


def _learn_team(me: int, size: int) -> bool:
    """The ids of the workers that run this thread's threaded calls at its current
    thread count (OpenMP gives each calling thread a team of its own; a team grows
    when the count is raised). False where the ids cannot be told."""
    out = np.zeros(8 * size, np.int64)
    team = worker_ids.parallel  # threaded whatever the size: every worker runs
    team(out)
    if numba.threading_layer() == "tbb":  # its workers are not a fixed set
        return False
    ids = {int(t) for t in out} - {me}  # (the caller itself may be running another time)
    _state["own"] |= ids
    _state["teams"][me] = size
    for tid in ids:  # a worker listed before it was known
        fd = _state["fds"].pop(tid, None)
        if fd is not None:
            os.close(fd)
    return True


def _relist(now: float) -> bool:
    """Open the stat file of each thread that is not numba's, close those of threads
    that have ended; False when there are more than :data:`_MAX_OTHERS`."""
    alive = {int(t) for t in os.listdir("/proc/self/task")}
    for key in ("teams", "answers"):  # callers that have ended
        for tid in [t for t in _state[key] if t not in alive]:
            del _state[key][tid]
    tids = alive - _state["own"]
    fds = _state["fds"]
    for tid in list(fds):
        if tid not in tids:
            try:
                os.close(fds.pop(tid))
            except OSError:
                pass
    _state["listed"] = now
    if len(tids) > _MAX_OTHERS:
        _close_all()
        return False
    for tid in tids - fds.keys():
        try:
            fds[tid] = os.open(f"/proc/self/task/{tid}/stat", os.O_RDONLY)
        except OSError:  # it ended meanwhile
            pass
    return True


def spare_threads(work: int) -> int | None:
    """The thread count for a threaded call of ``work`` when other threads of this
    process are running now and numba's current count would oversubscribe the cores;
    None to run as usual."""
    global _ON
    if not _ON or work < SCAN_MIN:
        return None
    me = threading.get_native_id()
    kept = _state["answers"].get(me)
    if kept is not None and kept[1] == 0 and time.monotonic() - kept[0] < _KEEP:
        return None  # the common case first, without the lock (right after a threaded
        # call, while numba's workers spin, this process's Python runs slower)
    have = numba.get_num_threads()
    if have < 2:
        return None
    try:
        with _lock:
            if _state["pid"] != os.getpid():
                if not available():
                    _ON = False
                    return None
                _reset()
            if _state["teams"].get(me, 0) < have and not _learn_team(me, have):
                _ON = False
                return None
            now = time.monotonic()
            kept = _state["answers"].get(me)
            if kept is not None and now - kept[0] < _KEEP:
                running = kept[1]
            else:
                if now - _state["listed"] > _RELIST and not _relist(now):
                    return None
                running = 0
                fds = _state["fds"]
                for tid, fd in list(fds.items()):
                    if tid == me:
                        continue
                    try:
                        s = os.pread(fd, 256, 0)
                    except OSError:  # the thread has ended
                        os.close(fds.pop(tid))
                        continue
                    i = s.rfind(b")")
                    running += 1 if i > 0 and s[i + 2 : i + 3] == b"R" else 0
                _state["answers"][me] = (now, running)
            cpus = _state["cpus"]
    except Exception:  # no /proc, no permission: leave the calls as they are
        _ON = False
        return None
    if not running:
        return None
    n = max(1, min(have, cpus - running))
    return n if n < have else None


def warm() -> None:
    """Compile (or load) :func:`worker_ids` (``quatkit warmup``)."""
    if available():
        team = worker_ids.parallel
        team(np.zeros(8, np.int64))


def limited(kernel, n: int):
    """``kernel`` called with numba's thread count set to ``n`` for this call only."""

    def call(*args):
        prev = numba.get_num_threads()
        numba.set_num_threads(n)
        try:
            return kernel(*args)
        finally:
            numba.set_num_threads(prev)

    return call

"""Large result arrays from a pool of buffers that are reused once nothing refers to them.

The first write to a fresh multi-megabyte result costs a page fault per page, and on a
virtual machine whose host has taken back the pages another call just freed, much more
than the computation: ``Slerp`` of 10**6 times (a 32 MB result) took 12 ms into memory
the process held and 21-60 ms into a fresh NumPy array right after scipy's own call
(``python benchmarks/bench_alloc.py``; ``benchmarks/TUNING.md``). Repeated calls of the
same size — a frame loop, a benchmark, a chunked file transform — would pay that every
time. So results of at least :data:`MIN_BYTES` come from here:

- each buffer is an anonymous private mapping (so a forked child never shares it),
  advised for huge pages as NumPy advises its own large arrays;
- it is handed out as an ordinary writeable NumPy array (``owndata`` is False, as for
  any view) and taken back once no array, view or memoryview refers to it any more:
  CPython's reference count of the buffer says so, so a result still referenced in any
  form is never handed out again;
- at most ``QUATKIT_POOL_MB`` (default 256) of idle buffers are kept, oldest dropped
  first; ``QUATKIT_POOL_MB=0`` turns the pool off (every result from ``np.empty``), and
  :func:`release` drops every idle buffer.
"""

from __future__ import annotations

import mmap
import os
import sys
import threading
import warnings

import numpy as np

__all__ = ["empty", "release", "MIN_BYTES"]

MIN_BYTES = 4 << 20  # NumPy's own threshold for huge-page advice
_GRAIN = 2 << 20  # buffer sizes are whole huge pages


def _limit() -> int:
    text = os.environ.get("QUATKIT_POOL_MB", "256")
    try:
        mb = float(text)
    except ValueError:
        warnings.warn(
            f"QUATKIT_POOL_MB={text!r} is not a number of megabytes; using 256",
            RuntimeWarning,
            stacklevel=3,
        )
        mb = 256.0
    return int(max(mb, 0.0) * (1 << 20))


_LIMIT = _limit()
# for tests: every float result from here starts as NaN, so a kernel that reads an element
# it has not written shows it (``tests/core/test_pool.py``)
_POISON = os.environ.get("QUATKIT_POOL_POISON") == "1"
_PRIVATE = getattr(mmap, "MAP_PRIVATE", None)
_ANON = getattr(mmap, "MAP_ANONYMOUS", None)
_ON = _LIMIT >= MIN_BYTES and _PRIVATE is not None and _ANON is not None

_bufs: list = []  # every buffer handed out and not dropped, least recently used first
_lock = threading.Lock()


def _after_fork() -> None:  # a lock held by another thread at fork() stays held in the child
    global _lock
    _lock = threading.Lock()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_after_fork)


def _idle(i: int) -> bool:
    return sys.getrefcount(_bufs[i]) <= _IDLE


# the reference count of a buffer held only by ``_bufs``, read as _idle reads it
_bufs.append(object())
_IDLE = sys.getrefcount(_bufs[0])
_bufs.clear()


def empty(shape, dtype=np.float64) -> np.ndarray:
    """``np.empty(shape, dtype)``, from a reused buffer when it is at least
    :data:`MIN_BYTES`. (NumPy's array is made first: its size is the cheapest test, and
    one-element calls pay ~50 ns for it; a large one is only reserved, never touched.)"""
    a = np.empty(shape, dtype)
    nbytes = a.nbytes
    if nbytes >= MIN_BYTES and _ON and nbytes <= _LIMIT:
        with _lock:
            buf = _take(-(-nbytes // _GRAIN) * _GRAIN)
        a = np.frombuffer(buf, a.dtype, a.size).reshape(a.shape)
    if _POISON and a.dtype.kind == "f":
        a.fill(np.nan)
    return a


def _take(size: int):
    """An idle buffer of ``size`` to ``1.5 size`` bytes (the smallest, the most recently
    used of equal ones: its pages are the likeliest still in the cache), or a new one;
    either way the oldest idle buffers go until the idle ones left fit the limit."""
    best = -1
    idle = 0
    for i in range(len(_bufs) - 1, -1, -1):
        if _idle(i):
            n = len(_bufs[i])
            idle += n
            if size <= n <= size + size // 2 and (best < 0 or n < len(_bufs[best])):
                best = i
    if best >= 0:
        buf = _bufs.pop(best)
        idle -= len(buf)
    else:
        buf = mmap.mmap(-1, size, flags=_PRIVATE | _ANON)
        try:
            buf.madvise(mmap.MADV_HUGEPAGE)
        except (AttributeError, OSError, ValueError):  # no THP on this system: plain pages
            pass
    i = 0
    while i < len(_bufs) and idle > _LIMIT - size:  # the new one will be idle one day
        if _idle(i):
            idle -= len(_bufs[i])
            _bufs.pop(i).close()
        else:
            i += 1
    _bufs.append(buf)
    return buf


def release() -> int:
    """Drop every idle buffer; returns the bytes given back."""
    freed = 0
    with _lock:
        i = 0
        while i < len(_bufs):
            if _idle(i):
                freed += len(_bufs[i])
                _bufs.pop(i).close()
            else:
                i += 1
    return freed


def held() -> tuple[int, int]:
    """``(bytes in use, bytes idle)`` of the pool's buffers (for tests)."""
    with _lock:
        busy = idle = 0
        for i in range(len(_bufs)):
            if _idle(i):
                idle += len(_bufs[i])
            else:
                busy += len(_bufs[i])
    return busy, idle

"""All numba settings in one place.

Every kernel in :mod:`quatkit._kernels` is built through the decorators here, so cache
policy, the serial/parallel threshold and math flags are decided once.

Environment switches
--------------------
``QUATKIT_CACHE=0``
    do not cache compiled kernels on disk (default: cache, ``cache=True``).
``QUATKIT_PARALLEL_THRESHOLD=N``
    batch size from which the multi-threaded variant of a kernel is used.
``QUATKIT_STREAM_BYTES=N``
    output size in bytes from which the kernels that support it write with
    non-temporal stores (:mod:`quatkit._kernels._store`), where they are faster.
``QUATKIT_STREAM=1`` / ``0``
    whether non-temporal stores are faster on this machine, without the one-off
    measurement that otherwise decides it (:func:`quatkit._kernels._store.stream_wins`).

A cache location that cannot be written never breaks a call: the kernel is then simply
compiled in memory.
"""

from __future__ import annotations

import os
import sys
import threading
import types

import numba

__all__ = [
    "CACHE", "PARALLEL_THRESHOLD", "STREAM_BYTES", "scalar", "inline", "called", "batch",
    "serial", "clone",
    "BatchKernel", "FlatTwin", "flat_twin",
]  # fmt: skip


def _env_flag(name: str, default: bool) -> bool:
    value = os.environ.get(name)
    if value is None or value.strip() == "":
        return default
    return value.strip().lower() not in ("0", "false", "no", "off")


CACHE: bool = _env_flag("QUATKIT_CACHE", True)

# Measured with benchmarks/bench_threshold.py (benchmarks/TUNING.md): for the cheapest
# kernels (multiply, normalize, rotate) the prange variant first wins at 2**11 elements;
# 2**12 leaves a margin for the thread start-up on a busier machine.
PARALLEL_THRESHOLD: int = int(os.environ.get("QUATKIT_PARALLEL_THRESHOLD", 1 << 12))

# Outputs from this size bypass the cache: `python benchmarks/bench_threshold.py --stream`
# found no gain at 9 MiB and a gain from 18 MiB on (benchmarks/TUNING.md).
STREAM_BYTES: int = int(os.environ.get("QUATKIT_STREAM_BYTES", 1 << 24))

# Never fastmath: it would drop NaN/inf semantics that the public layer relies on.
_COMMON = dict(nogil=True, fastmath=False, error_model="numpy")

# Every dispatcher made here, so ``quatkit warmup`` can find them.
REGISTRY: list[tuple[str, object]] = []


def _enable_cache(dispatcher) -> None:
    _compile_on_own_chunk(dispatcher)
    if not CACHE:
        return
    try:
        dispatcher.enable_caching()
    except Exception:  # no writable cache location: compile in memory only
        return
    _stamp_with_helpers(dispatcher)
    _lock_cache_file(dispatcher)


_HELPERS_STAMP = None  # (path, mtime, size) of every source file of the kernels


def _helpers_stamp() -> tuple:
    global _HELPERS_STAMP
    if _HELPERS_STAMP is None:
        root = os.path.dirname(os.path.abspath(__file__))
        files = []
        for folder, dirs, names in os.walk(root):
            dirs[:] = sorted(d for d in dirs if d != "__pycache__")
            for name in sorted(names):
                if name.endswith(".py"):
                    path = os.path.join(folder, name)
                    try:
                        st = os.stat(path)
                    except OSError:
                        continue
                    files.append((os.path.relpath(path, root), st.st_mtime, st.st_size))
        _HELPERS_STAMP = tuple(files)
    return _HELPERS_STAMP


def _stamp_with_helpers(dispatcher) -> None:
    """Make ``dispatcher``'s disk cache stale when any source file of the kernels
    changes, not only its own. numba's index holds the stamp (modification time and
    size) of the kernel's own file and a hash of its own bytecode; a kernel compiled
    with a helper from another module (``_layout``, ``_mathfn``, ``_slerp``...) would
    otherwise keep loading the machine code of the helper's old version after the
    helper changed (an upgrade of quatkit, an edit in a checkout). The index is stamped
    with every kernel source file's stamp as well: a change anywhere recompiles the
    kernels once. Where numba's layout differs, its own behaviour is left."""
    try:
        cf = dispatcher._cache._cache_file
        cf._source_stamp = (cf._source_stamp, _helpers_stamp())
    except AttributeError:
        return


def _lock_cache_file(dispatcher) -> None:
    """Make the saves and loads of ``dispatcher``'s disk cache safe between processes.

    numba keeps one index per function (specialisation -> data file). A save reads the
    index, picks the first free data-file number, writes the index back, then the data,
    without a lock: two processes saving *different* specialisations of one function at
    once (``quatkit warmup``'s workers, a test run over several processes, a user's
    process pool) can both pick number 1, and the index can end up naming the other
    process's machine code for a specialisation (a crash or a wrong result when it is
    loaded). Here each save and each load holds an exclusive lock on ``quatkit.lock``
    in the cache folder, so an index entry and its data are always written together
    and read together. A POSIX record lock (``lockf``), not ``flock``: a forked child
    does not inherit it, so a fork while a save holds it cannot leave it held for the
    child's lifetime; within one process numba's compiler lock already serialises every
    load and save. Where the lock cannot be taken (no ``fcntl``, a read-only folder, a
    file system without locks), numba's own behaviour is left: a cache that cannot be
    locked never breaks a call."""
    try:
        import fcntl
    except ImportError:  # Windows: numba's behaviour
        return
    try:
        cf = dispatcher._cache._cache_file
        lock_path = os.path.join(cf._cache_path, "quatkit.lock")
        save, load = cf.save, cf.load
    except AttributeError:  # another numba layout: its own behaviour
        return

    def locked(fn):
        def call(*args):
            try:
                fd = os.open(lock_path, os.O_RDWR | os.O_CREAT, 0o666)
            except OSError:
                return fn(*args)
            try:
                try:
                    fcntl.lockf(fd, fcntl.LOCK_EX)
                except OSError:  # e.g. ENOLCK on a network file system
                    pass
                return fn(*args)
            finally:
                os.close(fd)  # releases the lock

        return call

    cf.save, cf.load = locked(save), locked(load)


def _run_on_own_chunk(fn, args, kws):
    return fn(*args, **kws)


# CPython 3.11 and 3.12 keep the frames of a thread in chunks of 16 KiB, and free a chunk
# as soon as the frame that opened it returns (cpython issue gh-142183, fixed in later
# 3.13 and 3.14 releases by keeping one chunk). numba's compiler recurses deeply (type
# inference, deep copies of the IR of each inline helper); where a hot recursion sits on
# a chunk boundary, every call across it maps a new chunk and every return unmaps it.
# A compile nested in another one (a helper compiled while its caller is typed) hit this
# for `to_rotvec`'s first call: 113 000 mmap/munmap pairs of 16 KiB, 0.8 s of system
# time in a 2.3 s first call (AMD EPYC Zen 5; strace -c). A compile therefore starts in a frame
# whose evaluation stack is declared (never used) larger than 2 MiB: the interpreter
# gives that frame a chunk of its own of 4 MiB, and the frames of the compile that
# follow fit in the ~2 MiB left of it, away from any boundary. The chunk is mapped and
# unmapped once per compile (microseconds); only the pages the frames touch are used.
if sys.implementation.name == "cpython" and sys.version_info >= (3, 11):
    _run_on_own_chunk.__code__ = _run_on_own_chunk.__code__.replace(
        co_stacksize=_run_on_own_chunk.__code__.co_stacksize + ((2 << 20) + (16 << 10)) // 8
    )
_COMPILING = threading.local()  # .active: this thread runs a compile on its own chunk


def _compile_on_own_chunk(dispatcher) -> None:
    """Make ``dispatcher``'s compiles (a call with new argument types, an explicit
    ``compile``; cache loads too) start on a chunk of their own (see above); a compile
    nested in one that did runs as it is."""

    def on_own_chunk(method):
        def call(*args, **kws):
            if getattr(_COMPILING, "active", False):
                return method(*args, **kws)
            try:
                _COMPILING.active = True
                return _run_on_own_chunk(method, args, kws)
            finally:
                _COMPILING.active = False

        return call

    # numba's C dispatcher looks `_compile_for_args` up on the instance
    dispatcher._compile_for_args = on_own_chunk(dispatcher._compile_for_args)
    dispatcher.compile = on_own_chunk(dispatcher.compile)


def clone(fn, suffix: str, **names):
    """A copy of the Python function ``fn`` (or a dispatcher's) named ``<qualname>__<suffix>``
    in which the given global names have other values. A module-level flag set to a
    constant this way prunes the branches it guards before numba types them, so the
    functions they call are not compiled for the copy."""
    fn = getattr(fn, "py_func", fn)
    # without replaced names the copy shares the module's globals (names defined after
    # it stay visible to numba, which resolves them at compile time); numba names its
    # cache files after the qualified name, so copies of one body (a kernel's serial and
    # parallel builds) never load each other's code
    env = {**fn.__globals__, **names} if names else fn.__globals__
    copy = types.FunctionType(fn.__code__, env, fn.__name__, fn.__defaults__, fn.__closure__)
    copy.__qualname__ = f"{fn.__qualname__}__{suffix}"
    copy.__doc__ = fn.__doc__
    copy.__module__ = fn.__module__
    return copy


def scalar(fn):
    """Scalar helper callable from any njit code (inlined by LLVM)."""
    d = numba.njit(cache=False, **_COMMON)(fn)
    _enable_cache(d)
    return d


def inline(fn):
    """Scalar helper inlined into its caller at numba's IR level. LLVM vectorises a batch
    loop only when its body has no calls left, and a plain :func:`scalar` helper is still
    a call when the vectoriser runs; straight-line math helpers that loops should
    vectorise use this instead. Loops that stay scalar anyway call :func:`called`
    twins instead, which cost no IR inlining."""
    d = numba.njit(inline="always", **_COMMON)(fn)
    _INLINE[d] = fn
    return d


_INLINE: dict = {}  # inline dispatcher -> its Python function
_CALLED: dict = {}  # inline dispatcher -> its called twin


def called(helper, name: str | None = None):
    """A :func:`scalar` twin of the :func:`inline` helper ``helper`` in which every inline
    helper it uses is, in turn, a called twin: one compiled function per helper, left to
    LLVM to inline, where the inline form re-inlines the whole tree at numba's IR level
    into each caller (seconds of compile time for slerp). For loops that do not vectorise
    anyway; make twins after the helper's module has defined everything it uses."""
    twin = _CALLED.get(helper)
    if twin is not None:
        return twin
    fn = _INLINE[helper]
    swap = {}
    for ref in fn.__code__.co_names:
        value = fn.__globals__.get(ref)
        if isinstance(value, numba.core.registry.CPUDispatcher) and value in _INLINE:
            swap[ref] = called(value)
    copy = clone(fn, "called", **swap)
    if name:
        copy.__qualname__ = name
    twin = _CALLED[helper] = scalar(copy)
    return twin


def serial(fn):
    """A single-threaded, GIL-free kernel (no parallel variant)."""
    d = numba.njit(cache=False, **_COMMON)(fn)
    _enable_cache(d)
    REGISTRY.append((f"{fn.__module__}.{fn.__qualname__}", d))
    return d


class BatchKernel:
    """One kernel body compiled twice: ``serial`` (nogil, for worker threads and small
    batches) and ``parallel`` (``prange`` over the batch). Which one runs is decided in
    :mod:`quatkit._dispatch`, nowhere else. ``flat`` is the kernel's :class:`FlatTwin`,
    if it has one."""

    __slots__ = ("name", "serial", "parallel", "flat")

    def __init__(self, fn, whole=None):
        self.name = f"{fn.__module__}.{fn.__qualname__}"
        self.flat = None
        if whole is None:
            self.serial = numba.njit(cache=False, **_COMMON)(clone(fn, "serial"))
            _enable_cache(self.serial)
            REGISTRY.append((self.name + "[serial]", self.serial))
        else:
            self.serial = whole
        self.parallel = numba.njit(cache=False, parallel=True, **_COMMON)(clone(fn, "parallel"))
        _enable_cache(self.parallel)
        REGISTRY.append((self.name + "[parallel]", self.parallel))


def batch(fn=None, *, whole=None):
    """Decorator: the body loops with ``numba.prange`` (a plain range when serial).

    ``whole``: a :func:`serial` kernel with the same arguments and result that does the
    whole batch in one loop, used as the serial variant instead of the body (for bodies
    that only split the batch into chunks for the threads: a first serial call then
    compiles one function, not that one and a chunking wrapper around it)."""
    if fn is None:
        return lambda f: BatchKernel(f, whole)
    return BatchKernel(fn, whole)


class FlatTwin:
    """A second form of a row kernel for full batches: the same arguments, with every
    array given as the flat 1-D view of a C-contiguous ``(n, c)`` batch, and a trailing
    ``stream`` argument (True or None, see :mod:`._store`) when ``streams``. Indexed flat
    from 0, its loop vectorises where the 2-D form (any strides, a broadcast row) cannot.

    ``min_rows``: the smallest batch it is used for; ``stream_only``: used only when the
    result is written with non-temporal stores (where it is no faster with plain ones);
    ``chunk``: the rows of one unit of its threaded loop (a batch of fewer than two
    units runs serial, whatever its cost: one thread would do all of it). ``redo``: a
    kernel with the same arguments that the dispatch runs when the twin returns
    :data:`REDO` (rows its vectorised loop leaves, such as norms whose squares under- or
    overflow): it does those rows and returns the count of bad rows. Compiled only by a
    process that meets such input.
    """

    __slots__ = ("kernel", "min_rows", "stream_only", "streams", "chunk", "serial", "parallel",
                 "threaded_from", "redo")  # fmt: skip

    def __init__(
        self, kernel, min_rows: int, stream_only: bool, streams: bool, chunk: int, redo=None
    ):
        self.kernel = kernel
        self.redo = redo
        self.min_rows = min_rows
        self.stream_only = stream_only
        self.streams = streams
        self.chunk = chunk
        # read on every call of the dispatch's flat path (each attribute read there is
        # ~0.05 us of a 4 us call at 10**3 rows): the variants, and the fewest rows that
        # run threaded (two units of the threaded loop)
        self.serial = kernel.serial
        self.parallel = kernel.parallel
        self.threaded_from = 2 * chunk


# What a flat twin with a ``redo`` kernel returns when it left rows to it (see FlatTwin)
REDO = 1 << 40


def flat_twin(
    general: BatchKernel,
    twin: BatchKernel,
    *,
    min_rows: int | None = None,
    stream_only: bool = False,
    streams: bool = True,
    chunk: int = 1,
    redo: BatchKernel | None = None,
) -> None:
    """Register ``twin`` as the flat form of ``general`` (see :class:`FlatTwin`)."""
    general.flat = FlatTwin(
        twin,
        PARALLEL_THRESHOLD if min_rows is None else min_rows,
        stream_only,
        streams,
        chunk,
        redo,
    )


def compiled_signatures() -> int:
    """How many specialisations have been compiled in this process (for tests)."""
    return sum(len(d.signatures) for _, d in REGISTRY)


def cache_counts() -> tuple[int, int]:
    """``(compiled, loaded)``: how many specialisations of the registered kernels this
    process has compiled, and how many it has loaded from the disk cache. (The number of
    signatures a dispatcher holds is no measure of compile work: a kernel loaded from the
    cache brings its callees' code along, so a warm process holds fewer of them.)"""
    compiled = loaded = 0
    for _, d in REGISTRY:
        compiled += sum(d.stats.cache_misses.values())
        loaded += sum(d.stats.cache_hits.values())
    return compiled, loaded

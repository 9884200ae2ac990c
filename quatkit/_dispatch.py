"""The one place that decides how a batch kernel runs.

Every public function validates its input (:mod:`quatkit._validate`), then hands plain
2-D views to one of the runners here, which choose

- serial or threaded: :func:`variant`, by the work of the call (elements × relative
  cost) against :data:`~quatkit._kernels._jit.PARALLEL_THRESHOLD`, and serial where the
  work cannot be split or the caller runs on a worker thread (``threads=False``);
- flat or 2-D: :func:`rows` uses a kernel's :class:`~quatkit._kernels._jit.FlatTwin`
  for full C-contiguous batches (through :func:`flat_rows`, which the cheap paths of the
  common calls also call straight away);
- plain or non-temporal stores: :func:`stream`, by the size of the result and its
  placement against the inputs (:func:`quatkit._kernels._store.stream_flag`).

No other module calls ``.serial`` / ``.parallel`` or a flat twin itself.
"""

from __future__ import annotations

import numpy as np

from ._kernels import _store
from ._kernels._jit import PARALLEL_THRESHOLD, REDO
from ._kernels._store import stream_flag
from ._kernels.threads import SCAN_MIN, limited, spare_threads
from ._pool import MIN_BYTES, empty
from ._validate import (
    F32,
    F64,
    as_float,
    as_last,
    batch_shape,
    common_dtype,
    finish_out,
    flat,
    number_dtype,
    prepare_out,
    raise_bad_quat,
    raise_nonfinite,
)

__all__ = [
    "variant",
    "run",
    "rows",
    "flat_rows",
    "rows2",
    "small_rows",
    "stream",
    "run_unary",
    "run_binary",
    "fast_pair",
    "scalarize",
]


def variant(kernel, work: int, parts: int = 2, threads: bool = True, share: bool = True):
    """The compiled variant of ``kernel`` for ``work`` (elements × relative cost):
    threaded from the threshold on, serial below it, when the work is in fewer than two
    independent ``parts``, or when the caller must not start threads. ``share``: a
    threaded call leaves the cores that other running threads of the process use
    (:func:`_threaded`); False for a variant kept for many calls (a measurement)."""
    if threads and parts >= 2 and work >= PARALLEL_THRESHOLD:
        return _threaded(kernel.parallel, work) if share else kernel.parallel
    return kernel.serial


def _threaded(k, work: int):
    """The threaded variant ``k``, with fewer threads for this call when a large call
    would share cores with other running threads of the process (:mod:`._kernels.threads`)."""
    if work >= SCAN_MIN:
        n = spare_threads(work)
        if n is not None:
            return limited(k, n)
    return k


def run(kernel, n: int, *args, cost: int = 1, parts: int = 2, threads: bool = True):
    """``kernel(*args)`` over ``n`` elements of relative ``cost`` (see :func:`variant`)."""
    return variant(kernel, n * cost, parts, threads)(*args)


def stream(out: np.ndarray, inputs: tuple = (), n: int | None = None):
    """The ``stream`` argument of a kernel that writes ``out`` (``n`` elements, by
    default ``out.shape[0]``): True (non-temporal stores) for a large result placed well
    apart from its inputs, else None; always None below the threading threshold, so that
    no serial kernel is ever compiled for streaming."""
    if (out.shape[0] if n is None else n) < PARALLEL_THRESHOLD:
        return None
    return stream_flag(out.nbytes, out, inputs)


def rows(
    kernel,
    n: int,
    inputs: tuple,
    out: np.ndarray,
    *extra,
    lead: tuple = (),
    cost: int = 1,
    threads: bool = True,
):
    """A row kernel ``kernel(*lead, *inputs, out, *extra)`` over ``n`` rows of relative
    ``cost`` (each input ``(n, ...)`` or a single broadcast row; ``lead`` are arguments
    that are not rows, such as one matrix). Full C-contiguous batches go to the kernel's
    flat twin where it has one and its conditions hold."""
    twin = kernel.flat
    if (
        twin is not None
        and threads
        and n >= twin.min_rows
        and out.shape[0] == n
        and out.flags.c_contiguous
    ):
        fi = []
        for a in inputs:
            if a.shape[0] != n or not a.flags.c_contiguous:
                break
            fi.append(a.ravel())  # a view: the array is C-contiguous
        else:  # every input full: the flat twin
            bad = flat_rows(twin, n, cost, fi, out.ravel(), extra, lead)
            if bad is not NOT_FLAT:
                return bad
    if threads and n * cost >= PARALLEL_THRESHOLD:
        return _threaded(kernel.parallel, n * cost)(*lead, *inputs, out, *extra)
    return kernel.serial(*lead, *inputs, out, *extra)


NOT_FLAT = object()  # what flat_rows returns where the twin does not apply


def flat_rows(twin, n: int, cost: int, fi, fo: np.ndarray, extra: tuple = (), lead: tuple = ()):
    """The flat twin ``twin`` over the flat views ``fi`` (of full C-contiguous inputs)
    into ``fo``, threaded as :func:`variant` decides: what the twin returns (a count, or
    None for twins that count nothing), or :data:`NOT_FLAT` where it does not apply (a
    twin used only for streamed results, when this one is not streamed). Every call of
    64 rows and more runs this code, and each Python step in it is ~0.05 us of a 4 us
    call at 10**3 rows on the AMD EPYC (Zen 3): it is written for that."""
    work = n * cost
    serial = work < PARALLEL_THRESHOLD or n < twin.threaded_from
    k = twin.serial if serial else _threaded(twin.parallel, work)
    if twin.streams:
        # the size test first (cheap); _store.STREAM_BYTES is read at call time (warmup
        # sets it)
        nt = stream_flag(fo.nbytes, fo, fi) if fo.nbytes >= _store.STREAM_BYTES else None
        if not (nt or not twin.stream_only):
            return NOT_FLAT
        extra = extra + (nt,)
    code = k(*lead, *fi, fo, *extra)
    if twin.redo is not None and code >= REDO:  # rows the twin's loop left: their pass
        redo = twin.redo.serial if serial else _threaded(twin.redo.parallel, work)
        code = redo(*lead, *fi, fo, *extra)
    return code


def small_rows(kernel) -> tuple:
    """``(variant, below)``: the compiled variant that every call of fewer than ``below``
    rows of ``kernel`` takes (the serial one: below the threading threshold and the flat
    twin's smallest batch), decided here once, so that a public function's one-element
    path calls it without a frame of this layer in between."""
    twin = kernel.flat
    below = PARALLEL_THRESHOLD if twin is None else min(PARALLEL_THRESHOLD, twin.min_rows)
    return kernel.serial, below


def rows2(kernel):
    """A caller ``call(n, a, b, out, *extra)`` of a two-input row kernel that decides as
    :func:`rows` does, with the decision for small calls made once, here: a one-element
    call is dominated by this layer's own Python, and this keeps it to one call."""
    serial = kernel.serial
    twin = kernel.flat
    below = PARALLEL_THRESHOLD if twin is None else min(PARALLEL_THRESHOLD, twin.min_rows)

    def call(n: int, a: np.ndarray, b: np.ndarray, out: np.ndarray, *extra):
        if n < below:
            return serial(a, b, out, *extra)
        if (
            twin is not None
            and n >= twin.min_rows
            and a.shape[0] == n
            and b.shape[0] == n
            and out.shape[0] == n
            and a.flags.c_contiguous
            and b.flags.c_contiguous
            and out.flags.c_contiguous
        ):  # rows, written out for full batches
            bad = flat_rows(twin, n, 1, (a.ravel(), b.ravel()), out.ravel(), extra)
            if bad is not NOT_FLAT:
                return bad
        return rows(kernel, n, (a, b), out, *extra)

    return call


def scalarize(o: np.ndarray):
    """A 0-d result becomes a NumPy scalar, as NumPy's own reductions return."""
    return o[()] if o.ndim == 0 else o


def run_unary(
    kernel, q, out, name: str, cin: int, cout: tuple, need: str | None, extra: tuple = ()
):
    """One input of shape ``(..., cin)`` → output ``(...,) + cout``.

    ``need`` says what a bad element means: ``None`` means only NaN/inf are refused,
    otherwise zero-norm quaternions are refused too, with ``need`` in the message.
    """
    if out is None and type(q) is _ND:  # the cheap path: a float 2-D ndarray
        dt = q.dtype
        sh = q.shape
        if (dt is F64 or dt is F32) and len(sh) == 2 and sh[1] == cin:
            n = sh[0]
            o = (empty if n >= _POOL_ROWS else np.empty)((n,) + cout, dt)
            if n == 0:
                return o
            twin = kernel.flat  # rows, written out for the common call
            if twin is not None and n >= twin.min_rows and q.flags.c_contiguous:
                bad = flat_rows(twin, n, 1, (q.ravel(),), o.ravel(), extra)
                if bad is NOT_FLAT:
                    bad = rows(kernel, n, (q,), o, *extra)
            else:
                bad = rows(kernel, n, (q,), o, *extra)
            if bad:
                _report(q, name, cin, need)
                raise ValueError(f"`{name}` contains invalid values.")  # pragma: no cover
            return o
        if (dt is F64 or dt is F32) and len(sh) == 1 and sh[0] == cin:  # one element
            # (the general path's checks and shapes: conjugate of one quaternion 2.91 us
            # that way, 1.75 us here; AMD EPYC Zen 3)
            o = np.empty(cout, dt)
            if kernel.serial(q.reshape(1, cin), o.reshape((1,) + cout), *extra):
                _report(q, name, cin, need)
                raise ValueError(f"`{name}` contains invalid values.")  # pragma: no cover
            return o
    a = as_last(q, cin, name)
    bshape = a.shape[:-1]
    o, fo = prepare_out(out, bshape, cout, a.dtype, (a,))
    n = a.size // cin
    if n == 0:
        return o
    a2 = a if a.ndim == 2 else a.reshape(-1, cin)
    target = fo if fo is not None else empty((n,) + cout, a.dtype)
    bad = rows(kernel, n, (a2,), target, *extra)
    if bad:
        _report(a, name, cin, need)
        raise ValueError(f"`{name}` contains invalid values.")  # pragma: no cover
    return finish_out(o, fo, target)


_ND = np.ndarray
# below this many rows no result of the cheap paths (at most a 3x3 float64 matrix, 72
# bytes, a row) reaches the pool's size: np.empty straight away, without the pool's call
# (~0.1 us of a 1 us call)
_POOL_ROWS = MIN_BYTES // 72


def fast_pair(a, b, ka: int, kb: int, kout: int):
    """The cheap path for the most common calls: two ndarrays of one float dtype, each
    1-D (one element) or 2-D, with equal batch lengths or one of them single; no ``out``.
    Returns ``(a2, b2, o, o2, n)`` (2-D inputs, the result, its 2-D view and its length)
    or None. Every attribute read here costs ~0.1 us: one-element calls are dominated by
    this function, so each is read once."""
    if type(a) is not _ND or type(b) is not _ND:
        return None
    dt = a.dtype
    if dt is not b.dtype or (dt is not F64 and dt is not F32):
        return None
    sa = a.shape
    sb = b.shape
    na = len(sa)
    nb = len(sb)
    if na == 2:
        if sa[1] != ka:
            return None
        n = sa[0]
        if nb == 2:
            if sb[1] != kb or sb[0] != n:
                return None
            o = (empty if n >= _POOL_ROWS else np.empty)((n, kout) if kout else (n,), dt)
            return a, b, o, o, n
    elif na == 1:
        if sa[0] != ka:
            return None
        a = a.reshape(1, ka)
        if nb == 1:
            if sb[0] != kb:
                return None
            o2 = np.empty((1, kout) if kout else (1,), dt)
            return a, b.reshape(1, kb), (o2[0] if kout else o2.reshape(())), o2, 1
        if nb != 2 or sb[1] != kb:
            return None
        n = sb[0]
        o = (empty if n >= _POOL_ROWS else np.empty)((n, kout) if kout else (n,), dt)
        return a, b, o, o, n
    else:
        return None
    if nb != 1 or sb[0] != kb:
        return None
    o = (empty if n >= _POOL_ROWS else np.empty)((n, kout) if kout else (n,), dt)
    return a, b.reshape(1, kb), o, o, n


def run_binary(
    kernel,
    a,
    b,
    out,
    names: tuple,
    cin: tuple,
    cout: tuple,
    need: str | None,
    extra: tuple = (),
    report=None,
):
    """Two inputs broadcast over their leading axes → output ``(...,) + cout``.

    ``cin`` gives each input's last-axis length; 0 means one number per element (no core
    axis). On bad elements ``report(x, y)`` raises (default: NaN/inf, and zero-norm
    quaternions when ``need`` is given).
    """
    if out is None and cin[0] and cin[1]:
        fp = fast_pair(a, b, cin[0], cin[1], cout[0] if cout else 0)
        if fp is not None:
            a2, b2, o, o2, n = fp
            if n:
                # rows2 and rows, written out: the common calls are this code
                twin = kernel.flat
                if twin is None or n < twin.min_rows:
                    bad = (
                        kernel.serial(a2, b2, o2, *extra)
                        if n < PARALLEL_THRESHOLD
                        else rows(kernel, n, (a2, b2), o2, *extra)
                    )
                elif a2 is a and b2 is b and a.flags.c_contiguous and b.flags.c_contiguous:
                    # two full batches (fast_pair returns a 2-D input itself) into the
                    # fresh C-contiguous result
                    bad = flat_rows(twin, n, 1, (a.ravel(), b.ravel()), o2.ravel(), extra)
                    if bad is NOT_FLAT:
                        bad = rows(kernel, n, (a2, b2), o2, *extra)
                else:
                    bad = rows(kernel, n, (a2, b2), o2, *extra)
                if bad:
                    report_pair(a2, b2, names, cin, need, report)
            return o
    if out is None and cin[0] and not cin[1] and type(a) is _ND:
        o = _one_and_number(kernel, a, b, cin[0], cout, extra)
        if o is not None:
            return o
    x = as_last(a, cin[0], names[0]) if cin[0] else as_float(a, names[0])
    y = as_last(b, cin[1], names[1]) if cin[1] else as_float(b, names[1])
    ca, cb = (1 if cin[0] else 0), (1 if cin[1] else 0)
    bshape = batch_shape((x, ca, names[0]), (y, cb, names[1]))
    dt = common_dtype(x, y)
    o, fo = prepare_out(out, bshape, cout, dt, (x, y))
    n = o.size // (cout[0] if cout else 1)
    if n == 0:
        return o
    x2 = flat(x, bshape, dt, core=ca)
    y2 = flat(y, bshape, dt, core=cb)
    target = fo if fo is not None else empty((n,) + cout, dt)
    bad = rows(kernel, n, (x2, y2), target, *extra)
    if bad:
        report_pair(x, y, names, cin, need, report)
    return finish_out(o, fo, target)


def _one_and_number(kernel, a: np.ndarray, b, k: int, cout: tuple, extra: tuple):
    """The cheap path of one element ``a`` ``(k,)`` with one number ``b`` (a Python or
    NumPy float or int, or a 0-d float array): ``from_axis_angle(axis, angle)``,
    ``power(q, t)``. The general path's kernel, arguments and result in its precision
    (float64 when either is, as :func:`~quatkit._validate.common_dtype` decides, a
    Python number counting as float64); None for anything else and for input the kernel
    refuses (the general path then names it). The general path took 6.1 us of such a
    ``from_axis_angle`` call (AMD EPYC Zen 3)."""
    if a.shape != (k,):
        return None
    da = a.dtype
    if da is not F64 and da is not F32:
        return None
    db = number_dtype(b)
    if db is None:
        return None
    dt = F64 if da is F64 or db is F64 else F32
    x2 = (a if da is dt else a.astype(dt)).reshape(1, k)
    # (a 0-d array of the precision as the general path's ``flat`` makes it: the same
    # view, read-only when it is, so the same specialisation)
    y2 = b.reshape(1) if type(b) is _ND and db is dt else np.full(1, b, dt)
    o = np.empty(cout, dt)
    if kernel.serial(x2, y2, o.reshape((1,) + cout), *extra):
        return None
    return o


def report_pair(a, b, names, cin, need, report=None):
    if report is not None:
        report(a, b)
    else:
        _report(a, names[0], cin[0], need)
        _report(b, names[1], cin[1], need)
    raise ValueError(f"`{names[0]}` or `{names[1]}` contains invalid values.")  # pragma: no cover


def _report(a: np.ndarray, name: str, core: int, need: str | None):
    if need is None or core != 4:
        raise_nonfinite(a, name, core=1 if core else 0)
    else:
        raise_bad_quat(a, name, need)

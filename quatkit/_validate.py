"""Input checks shared by every public function: one set of error texts.

Public functions call these helpers once, then hand plain 2-D views to a kernel.
Kernels never raise for user input; instead they count the bad elements they meet and
the public layer turns a non-zero count into one of the messages below (re-scanning the
input only on that error path).
"""

from __future__ import annotations

import numpy as np

from ._pool import empty

F32 = np.dtype(np.float32)
F64 = np.dtype(np.float64)

__all__ = [
    "F32",
    "F64",
    "as_float",
    "as_last",
    "as_quat",
    "batch_shape",
    "common_dtype",
    "flat",
    "prepare_out",
    "finish_out",
    "as_matrix",
    "raise_bad_quat",
    "raise_nonfinite",
    "raise_zero_length",
    "shape_text",
    "as_bool",
    "as_optional_bool",
    "first_bad",
    "check_increasing",
    "raise_first_bad",
    "raise_beyond",
    "number_dtype",
]


def shape_text(shape: tuple) -> str:
    return "(" + ", ".join(str(s) for s in shape) + ("," if len(shape) == 1 else "") + ")"


def as_float(x, name: str) -> np.ndarray:
    """``x`` as a float32/float64 ndarray (float32 and float64 kept, ints/bools -> float64).

    complex, object, string and other dtypes are a ``TypeError`` naming ``name``.
    """
    if type(x) is np.ndarray:
        a = x
    else:
        try:
            a = np.asarray(x)
        except (ValueError, TypeError) as exc:
            raise TypeError(
                f"Expected `{name}` to be an array of real numbers, could not convert it: {exc}"
            ) from None
    dt = a.dtype
    if dt is F64 or dt is F32:
        return a
    kind = dt.kind
    if kind == "f":
        if dt == F64 or dt == F32:  # non-native byte order
            return a.astype(dt.newbyteorder("="))
        return a.astype(F32 if dt.itemsize < 4 else F64)
    if kind in "biu":
        return a.astype(F64)
    raise TypeError(
        f"Expected `{name}` to be an array of real numbers (float32 or float64), got dtype {dt}."
    )


def as_last(x, k: int, name: str) -> np.ndarray:
    """``x`` as a float array of shape ``(..., k)``."""
    a = as_float(x, name)
    if a.ndim == 0 or a.shape[-1] != k:
        raise ValueError(f"Expected `{name}` to have shape (..., {k}), got {shape_text(a.shape)}.")
    return a


def as_quat(q, name: str = "q") -> np.ndarray:
    return as_last(q, 4, name)


def as_matrix(m, name: str = "matrix") -> np.ndarray:
    a = as_float(m, name)
    if a.ndim < 2 or a.shape[-2:] != (3, 3):
        raise ValueError(f"Expected `{name}` to have shape (..., 3, 3), got {shape_text(a.shape)}.")
    return a


def common_dtype(*arrays: np.ndarray) -> np.dtype:
    for a in arrays:
        if a.dtype is F64 or a.dtype == F64:
            return F64
    return F32


def batch_shape(*items: tuple[np.ndarray, int, str]) -> tuple:
    """Broadcast the batch (leading) shapes; each item is ``(array, core_ndim, name)``."""
    a, core, _ = items[0]
    first = a.shape[: a.ndim - core]
    if len(items) == 2:  # the common case, kept cheap for one-element calls
        b, core_b, _ = items[1]
        second = b.shape[: b.ndim - core_b]
        if second == first or not second:
            return first
        if not first:
            return second
    shapes = [x.shape[: x.ndim - c] for x, c, _ in items]
    try:
        return np.broadcast_shapes(*shapes)
    except ValueError:
        desc = ", ".join(f"`{name}` {shape_text(x.shape)}" for x, _, name in items)
        raise ValueError(f"Could not broadcast the batch shapes of {desc} together.") from None


def flat(a: np.ndarray, shape: tuple, dtype: np.dtype, core: int = 1) -> np.ndarray:
    """``a`` broadcast to ``shape`` + its core shape, as a 2-D ``(n, …)`` array.

    A single element comes back as a batch of length 1, which the binary kernels
    broadcast themselves; other broadcasts use zero strides, and only one that cannot be
    flattened into one batch axis is copied.
    """
    if a.dtype is not dtype:
        a = a.astype(dtype)
    nd = a.ndim
    if nd == core + 1 and a.shape[0] == (shape[0] if len(shape) == 1 else -1):
        return a
    cshape = a.shape[nd - core :]
    bshape = a.shape[: nd - core]
    if bshape != shape:
        if a.size == _prod(cshape):  # one element: kernels broadcast a batch of length 1
            return a.reshape((1,) + cshape)
        a = np.broadcast_to(a, shape + cshape)
    return a.reshape((-1,) + cshape)


def _prod(shape: tuple) -> int:
    n = 1
    for s in shape:
        n *= s
    return n


def prepare_out(
    out, bshape: tuple, cshape: tuple, dtype: np.dtype, inputs: tuple = (), name: str = "out"
):
    """Allocate or check ``out`` of shape ``bshape + cshape``; return ``(out, flat)``.

    ``flat`` is a ``(n,) + cshape`` view of ``out`` for the kernel, or None when a given
    ``out`` cannot be viewed that way without a copy (the caller then writes through a
    temporary). A given ``out`` must be a writeable ndarray of exactly that shape and
    dtype; it may be the very same array as an input (in place) but must not partly
    overlap one.
    """
    shape = bshape + cshape
    fshape = (-1,) + cshape
    if out is None:
        o = empty(shape, dtype)
        return o, (o if len(bshape) == 1 else o.reshape(fshape))
    if type(out) is not np.ndarray:
        raise TypeError(f"Expected `{name}` to be a numpy.ndarray, got {type(out).__name__}.")
    if out.shape != shape:
        raise ValueError(
            f"Expected `{name}` to have shape {shape_text(shape)}, got {shape_text(out.shape)}."
        )
    if out.dtype != dtype:
        raise ValueError(f"Expected `{name}` to have dtype {dtype}, got {out.dtype}.")
    if not out.flags.writeable:
        raise ValueError(f"Expected `{name}` to be writeable, got a read-only array.")
    for a in inputs:
        if isinstance(a, np.ndarray) and np.may_share_memory(out, a):
            same = (
                a.__array_interface__["data"][0] == out.__array_interface__["data"][0]
                and a.strides == out.strides
                and a.shape == out.shape
            )
            if not same:
                raise ValueError(
                    f"Expected `{name}` not to overlap an input (the very same array is "
                    "allowed, for in-place work), got a partly overlapping array."
                )
    if len(bshape) == 1:
        return out, out
    view = out.view()
    try:
        view.shape = fshape
    except AttributeError:
        return out, None
    return out, view


def finish_out(out: np.ndarray, flat, tmp: np.ndarray) -> np.ndarray:
    """Copy a temporary result into ``out`` when ``out`` had no flat view."""
    if flat is None:
        out[...] = tmp.reshape(out.shape)
    return out


def as_bool(x, name: str) -> bool:
    """A flag argument (``degrees``, ``inverse``, ``warn``, ...): only ``True``/``False``
    (or a NumPy bool) are accepted, so that ``degrees='no'`` is not taken as true."""
    if x is True or x is False or isinstance(x, np.bool_):
        return bool(x)
    raise TypeError(f"Expected `{name}` to be a bool, got {type(x).__name__}.")


def as_optional_bool(x, name: str) -> bool | None:
    """As :func:`as_bool`, with None meaning "decide for me"."""
    return None if x is None else as_bool(x, name)


def first_bad(mask) -> tuple[int, object]:
    """``(count, index)`` of the set elements of a boolean ``mask``: the index of the
    first one as an int for a 1-D mask, a tuple of ints otherwise (the form every error
    message uses)."""
    mask = np.asarray(mask)
    idx = np.flatnonzero(mask)
    if len(idx) == 0:
        return 0, None
    first = np.unravel_index(int(idx[0]), mask.shape) if mask.ndim else ()
    first = tuple(int(i) for i in first)
    return len(idx), first[0] if len(first) == 1 else first


def check_increasing(t: np.ndarray, name: str, offsets=None, label=None) -> None:
    """Key times finite and strictly increasing, or the one ``ValueError`` for both
    cases: ``Expected `times` (track 2) to be strictly increasing, got times[4] = 1.0
    after times[3] = 1.0.``

    ``t`` is 1-D; with ``offsets`` (``(T+1,)`` ints, CSR style) it holds T sequences
    packed end to end, each checked on its own, and positions are counted within each.
    ``label(i)`` names sequence ``i`` in the message (default: ``" (track i)"`` when
    there are several, nothing for one).
    """
    t = np.asarray(t)
    off = np.array([0, t.shape[0]]) if offsets is None else np.asarray(offsets)
    several = off.shape[0] > 2

    def where(k: int) -> tuple[str, int]:
        tr = int(np.searchsorted(off, k, side="right") - 1)
        if label is not None:
            text = label(tr)
        else:
            text = f" (track {tr})" if several else ""
        return text, k - int(off[tr])

    bad = ~np.isfinite(t)
    if bad.any():
        k = int(np.argmax(bad))
        text, j = where(k)
        raise ValueError(
            f"Expected `{name}`{text} to be finite, got {name}[{j}] = {float(t[k])!r}."
        )
    step = t[1:] > t[:-1]
    step[off[1:-1] - 1] = True  # no order between the last key of one sequence and the next
    if not step.all():
        k = int(np.argmax(~step))
        text, j = where(k)
        raise ValueError(
            f"Expected `{name}`{text} to be strictly increasing, got "
            f"{name}[{j + 1}] = {float(t[k + 1])!r} after {name}[{j}] = {float(t[k])!r}."
        )


def raise_nonfinite(a: np.ndarray, name: str, core: int = 1):
    """Raise the error for NaN/inf values in ``a`` (shape batch + core)."""
    a = np.asarray(a)
    axes = tuple(range(a.ndim - core, a.ndim))
    bad = ~np.isfinite(a).all(axis=axes) if core else ~np.isfinite(a)
    if not bad.any():
        return
    count, first = first_bad(bad)
    raise ValueError(
        f"`{name}` contains {count} element(s) with NaN or infinite values "
        f"(first at index {first})."
    )


def number_dtype(x):
    """The precision :func:`as_float` gives ``x`` when it is one plain number a cheap
    path may take: F64 for a Python float or an int that float64 holds exactly (and a
    ``np.float64``), F32 for a ``np.float32``, the dtype of a 0-d float32/float64 array;
    None for anything else (bool, other NumPy scalars and precisions, arrays with axes),
    which the general paths convert and check themselves."""
    tx = type(x)
    if tx is float or tx is np.float64:
        return F64
    if tx is np.float32:
        return F32
    if tx is int:
        return F64 if -(2**53) <= x <= 2**53 else None
    if tx is np.ndarray and x.ndim == 0 and (x.dtype is F64 or x.dtype is F32):
        return x.dtype
    return None


def raise_beyond(a, dt, name: str):
    """Raise for the finite values of ``a`` that its cast to ``dt``, the precision the
    other inputs set, makes infinite (a ``t`` of 1e300 with float32 quaternions)."""
    a = np.asarray(a)
    with np.errstate(over="ignore"):
        bad = np.isfinite(a) & ~np.isfinite(a.astype(dt))
    if bad.any():
        count, first = first_bad(bad)
        raise ValueError(
            f"`{name}` contains {count} value(s) beyond the range of {np.dtype(dt).name}, "
            f"the precision of the quaternions (first at index {first})."
        )


def raise_zero_length(a: np.ndarray, name: str, what: str, need: str):
    """Raise for the zero-length 3-vectors in ``a`` (after its NaN/inf check)."""
    raise_nonfinite(a, name)
    zero = np.einsum("...i,...i->...", a, a) == 0
    if zero.any():
        count, first = first_bad(zero)
        raise ValueError(
            f"`{name}` contains {count} zero-length {what} (first at index {first}); {need}."
        )


def _squared_norms(q: np.ndarray) -> np.ndarray:
    """``‖q‖²`` in the precision the kernels square in: float32 for float32 input (its
    squares overflow from components of ~1.8e19 and vanish below ~1e-23), else float64."""
    w = q.astype(F32 if q.dtype == F32 else F64, copy=False)
    with np.errstate(over="ignore", under="ignore", invalid="ignore"):
        return np.einsum("...i,...i->...", w, w)


def raise_bad_quat(q: np.ndarray, name: str = "q", need: str = "a rotation"):
    """Raise for the NaN/inf or zero-norm quaternions in ``q`` (called after a kernel
    reported some)."""
    raise_nonfinite(q, name)
    n2 = _squared_norms(q)
    zero = ~np.any(q != 0, axis=-1)
    if zero.any():
        count, first = first_bad(zero)
        raise ValueError(
            f"`{name}` contains {count} zero-norm quaternion(s) (first at index {first}); "
            f"{need} needs a non-zero quaternion."
        )
    over = ~np.isfinite(n2)
    if over.any():
        count, first = first_bad(over)
        raise ValueError(
            f"`{name}` contains {count} quaternion(s) whose norm overflows "
            f"(first at index {first})."
        )
    under = n2 == 0
    if under.any():
        count, first = first_bad(under)
        raise ValueError(
            f"`{name}` contains {count} quaternion(s) whose squared norm underflows "
            f"(first at index {first}); {need} needs them scaled up."
        )


def raise_first_bad(items, need: str) -> None:
    """Raise the error for the first of ``(array, name, core)`` items that holds a bad
    element: a quaternion (core 4) that is not finite or zero, or a non-finite value."""
    for a, name, core in items:
        a = np.asarray(a)
        if core == 4:
            n2 = _squared_norms(a)
            if not (np.isfinite(a).all() and (n2 > 0).all() and np.isfinite(n2).all()):
                raise_bad_quat(a, name, need)
        else:
            raise_nonfinite(a, name, core=core)


def readonly(a: np.ndarray) -> np.ndarray:
    """A read-only view of ``a`` (no copy). numba compiles a separate specialisation for
    read-only arrays (``np.load`` memory maps, ``np.broadcast_to`` views), so an input
    handed to a kernel always as a read-only view needs one specialisation, not two."""
    v = a.view()
    v.setflags(write=False)  # 0.39 us; through ``v.flags`` 0.59 us (AMD EPYC, Zen 3)
    return v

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

import platform

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from ._jit import STREAM_BYTES

__all__ = ["put", "fence", "stream_flag", "BLOCK"]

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
    from :data:`STREAM_BYTES` on, unless ``out`` starts less than 128 bytes after one of
    the ``inputs`` modulo 4 KiB (see above), None otherwise."""
    if nbytes < STREAM_BYTES:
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

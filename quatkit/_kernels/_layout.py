"""Helpers about the arrays a kernel receives."""

from __future__ import annotations

from llvmlite import ir
from numba.core import cgutils, types
from numba.extending import intrinsic, overload
from numba.np.arrayobj import load_item, store_item

from ._jit import inline, scalar


@scalar
def row_step(a):
    """Row step of a batch operand: 0 for a batch of length 1 (broadcast), else 1.

    Binary kernels index ``a[i * row_step(a)]``, so one quaternion serves every output
    row without being copied.
    """
    return 1 if a.shape[0] > 1 else 0


@inline
def row4(a, i):
    """Row ``i`` of a 2-D ``(n, 4)`` batch as a 4-tuple, in the array's precision."""
    return (a[i, 0], a[i, 1], a[i, 2], a[i, 3])


@inline
def put4(out, i, r):
    """``out[i, :4] = r`` for a 4-tuple ``r``."""
    out[i, 0] = r[0]
    out[i, 1] = r[1]
    out[i, 2] = r[2]
    out[i, 3] = r[3]


# A batch of quaternions (or of 3-vectors) reaches some kernels either flat (the
# ``(4 n,)`` view of a C-contiguous ``(n, 4)`` array) or as any 2-D view. Indexed flat
# from 0, a loop has a constant stride and it vectorises; the 2-D form serves strided
# and negative-stride views. The helpers below are resolved by the array's type when
# the kernel compiles, so one kernel body serves both.
#
# Each is a numba intrinsic: it emits its loads or stores straight into the caller (no
# numba IR to type and inline per call site, as an ``@overload(inline="always")``
# would: from_rotvec's kernel compiled in 0.52 s with these against 0.86 s with such
# overloads and 0.62 s with plain indexing, for the same machine code and bits; AMD
# EPYC Zen 3). Rows are never negative here, so there is no wraparound of negative
# indices (which also keeps loops vectorisable), and bounds are checked only when numba
# is told to (``NUMBA_BOUNDSCHECK=1``); elements are read
# in the array's precision (as ``float()`` of each would give them) and written in it.


def _item_pointer(context, builder, aty, ary, r, width, c):
    """Pointer to element ``c`` of row ``r`` (rows of ``width``) of the array ``ary``."""
    intp = context.get_value_type(types.intp)
    if aty.ndim == 1:
        idx = builder.add(
            builder.mul(r, ir.Constant(intp, width), flags=["nsw"]),
            ir.Constant(intp, c),
            flags=["nsw"],
        )
        inds = [idx]
    else:
        inds = [r, ir.Constant(intp, c)]
    return cgutils.get_item_pointer2(
        context,
        builder,
        data=ary.data,
        shape=cgutils.unpack_tuple(builder, ary.shape, aty.ndim),
        strides=cgutils.unpack_tuple(builder, ary.strides, aty.ndim),
        layout=aty.layout,
        inds=inds,
        wraparound=False,
        boundscheck=context.enable_boundscheck,  # (off unless NUMBA_BOUNDSCHECK=1)
    )


def _batch_array(a) -> bool:
    return isinstance(a, types.Array) and a.ndim in (1, 2) and isinstance(a.dtype, types.Float)


def _row_reader(width: int):
    def typer(typingctx, a, r):
        if not (_batch_array(a) and isinstance(r, types.Integer)):
            return None
        sig = types.UniTuple(a.dtype, width)(a, r)

        def codegen(context, builder, sig, args):
            aty, rty = sig.args
            ary = context.make_array(aty)(context, builder, args[0])
            ri = context.cast(builder, args[1], rty, types.intp)
            vals = []
            for c in range(width):
                ptr = _item_pointer(context, builder, aty, ary, ri, width, c)
                vals.append(load_item(context, builder, aty, ptr))
            return context.make_tuple(builder, sig.return_type, vals)

        return sig, codegen

    return typer


def _row_writer(width: int):
    def codegen(context, builder, sig, args):
        aty, rty = sig.args[0], sig.args[1]
        ary = context.make_array(aty)(context, builder, args[0])
        ri = context.cast(builder, args[1], rty, types.intp)
        for c in range(width):
            v = context.cast(builder, args[2 + c], sig.args[2 + c], aty.dtype)
            ptr = _item_pointer(context, builder, aty, ary, ri, width, c)
            store_item(context, builder, aty, v, ptr)
        return context.get_dummy_value()

    return codegen


def _numbers(*vals) -> bool:
    return all(isinstance(v, (types.Float, types.Integer)) for v in vals)


def _writable(a) -> bool:
    """A batch the kernel may write (numba types a read-only view as not mutable)."""
    return _batch_array(a) and a.mutable


@intrinsic
def quat_row(typingctx, q, r):
    """Row ``r`` of a flat or 2-D quaternion batch as four numbers of its dtype."""
    return _row_reader(4)(typingctx, q, r)


@intrinsic
def vec3_row(typingctx, v, r):
    """Row ``r`` of a flat or 2-D batch of 3-vectors as three numbers of its dtype."""
    return _row_reader(3)(typingctx, v, r)


@intrinsic
def put_quat(typingctx, q, r, x, y, z, w):
    """``q[r] = (x, y, z, w)`` for a flat or 2-D quaternion batch."""
    if not (_writable(q) and isinstance(r, types.Integer) and _numbers(x, y, z, w)):
        return None
    return types.none(q, r, x, y, z, w), _row_writer(4)


@intrinsic
def put_vec3(typingctx, v, r, x, y, z):
    """``v[r] = (x, y, z)`` for a flat or 2-D batch of 3-vectors."""
    if not (_writable(v) and isinstance(r, types.Integer) and _numbers(x, y, z)):
        return None
    return types.none(v, r, x, y, z), _row_writer(3)


@intrinsic
def quat_count(typingctx, q):
    """The number of rows of a flat or 2-D quaternion batch."""
    if not _batch_array(q):
        return None

    def codegen(context, builder, sig, args):
        aty = sig.args[0]
        ary = context.make_array(aty)(context, builder, args[0])
        n = cgutils.unpack_tuple(builder, ary.shape, aty.ndim)[0]
        return builder.sdiv(n, ir.Constant(n.type, 4)) if aty.ndim == 1 else n

    return types.intp(q), codegen


@intrinsic
def batch_step(typingctx, q, a):
    """The row step of operand ``a`` of a kernel whose batch ``q`` is flat or 2-D: 1 for
    flat (only full batches come flat, and the constant lets the loops vectorise), else
    :func:`row_step` of ``a``."""
    if not (_batch_array(q) and isinstance(a, types.Array) and a.ndim >= 1):
        return None

    def codegen(context, builder, sig, args):
        qty, aty = sig.args
        intp = context.get_value_type(types.intp)
        if qty.ndim == 1:
            return ir.Constant(intp, 1)
        ary = context.make_array(aty)(context, builder, args[1])
        n = cgutils.unpack_tuple(builder, ary.shape, aty.ndim)[0]
        more = builder.icmp_signed(">", n, ir.Constant(intp, 1))
        return builder.zext(more, intp)

    return types.intp(q, a), codegen


def quat_rows(q, lo, hi):  # pragma: no cover - replaced in compiled code
    """Rows ``lo .. hi`` of a flat or 2-D quaternion batch, in the same form."""
    raise NotImplementedError


@overload(quat_rows, inline="always")
def _quat_rows(q, lo, hi):
    if q.ndim == 1:
        return lambda q, lo, hi: q[4 * lo : 4 * hi]
    return lambda q, lo, hi: q[lo:hi]

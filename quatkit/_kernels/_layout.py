"""Helpers about the arrays a kernel receives."""

from __future__ import annotations

from numba.extending import overload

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


# A batch of quaternions reaches some kernels either flat (the ``(4 n,)`` view of a
# C-contiguous ``(n, 4)`` array) or as any 2-D view. Indexed flat from 0, a loop has a
# constant stride that LLVM can prove non-negative, and it vectorises; the 2-D form
# serves strided and negative-stride views. The two helpers below are resolved by the
# array's type when the kernel compiles, so one kernel body serves both.


def quat_rows(q, lo, hi):  # pragma: no cover - replaced in compiled code
    """Rows ``lo .. hi`` of a flat or 2-D quaternion batch, in the same form."""
    raise NotImplementedError


def quat_row(q, r):  # pragma: no cover - replaced in compiled code
    """Row ``r`` of a flat or 2-D quaternion batch as four float64s."""
    raise NotImplementedError


@overload(quat_rows, inline="always")
def _quat_rows(q, lo, hi):
    if q.ndim == 1:
        return lambda q, lo, hi: q[4 * lo : 4 * hi]
    return lambda q, lo, hi: q[lo:hi]


@overload(quat_row, inline="always")
def _quat_row(q, r):
    if q.ndim == 1:

        def flat(q, r):
            j = 4 * r
            return float(q[j]), float(q[j + 1]), float(q[j + 2]), float(q[j + 3])

        return flat

    return lambda q, r: (float(q[r, 0]), float(q[r, 1]), float(q[r, 2]), float(q[r, 3]))


# The other half of the pair above, for kernels whose one body serves both forms of a
# batch (their flat twin is the kernel itself, see :func:`quatkit._kernels._jit.flat_twin`).


def quat_count(q):  # pragma: no cover - replaced in compiled code
    """The number of rows of a flat or 2-D quaternion batch."""
    raise NotImplementedError


def put_quat(q, r, x, y, z, w):  # pragma: no cover - replaced in compiled code
    """``q[r] = (x, y, z, w)`` for a flat or 2-D quaternion batch."""
    raise NotImplementedError


def batch_step(q, a):  # pragma: no cover - replaced in compiled code
    """The row step of operand ``a`` of a kernel whose batch ``q`` is flat or 2-D: 1 for
    flat (only full batches come flat, and the constant lets the loops vectorise), else
    :func:`row_step` of ``a``."""
    raise NotImplementedError


@overload(quat_count, inline="always")
def _quat_count(q):
    if q.ndim == 1:
        return lambda q: q.shape[0] // 4
    return lambda q: q.shape[0]


@overload(put_quat, inline="always")
def _put_quat(q, r, x, y, z, w):
    if q.ndim == 1:

        def flat(q, r, x, y, z, w):
            j = 4 * r
            q[j] = x
            q[j + 1] = y
            q[j + 2] = z
            q[j + 3] = w

        return flat

    def rows(q, r, x, y, z, w):
        q[r, 0] = x
        q[r, 1] = y
        q[r, 2] = z
        q[r, 3] = w

    return rows


@overload(batch_step, inline="always")
def _batch_step(q, a):
    if q.ndim == 1:
        return lambda q, a: 1
    return lambda q, a: 1 if a.shape[0] > 1 else 0


# The same pair for batches of 3-vectors (rotation vectors, axes, points): flat, the
# ``(3 n,)`` view of a C-contiguous ``(n, 3)`` array, or any 2-D view.


def vec3_row(v, r):  # pragma: no cover - replaced in compiled code
    """Row ``r`` of a flat or 2-D batch of 3-vectors as three float64s."""
    raise NotImplementedError


def put_vec3(v, r, x, y, z):  # pragma: no cover - replaced in compiled code
    """``v[r] = (x, y, z)`` for a flat or 2-D batch of 3-vectors."""
    raise NotImplementedError


@overload(vec3_row, inline="always")
def _vec3_row(v, r):
    if v.ndim == 1:

        def flat(v, r):
            j = 3 * r
            return float(v[j]), float(v[j + 1]), float(v[j + 2])

        return flat

    return lambda v, r: (float(v[r, 0]), float(v[r, 1]), float(v[r, 2]))


@overload(put_vec3, inline="always")
def _put_vec3(v, r, x, y, z):
    if v.ndim == 1:

        def flat(v, r, x, y, z):
            j = 3 * r
            v[j] = x
            v[j + 1] = y
            v[j + 2] = z

        return flat

    def rows(v, r, x, y, z):
        v[r, 0] = x
        v[r, 1] = y
        v[r, 2] = z

    return rows

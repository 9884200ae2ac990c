"""scipy's ``Rotation.reduce``: the rotation ``l * p * r`` of smallest magnitude over the
elements ``l`` of a left and ``r`` of a right group (rare; NumPy, as scipy's own array
implementation: the scalar part of ``l p r`` for every triple, then the largest)."""

from __future__ import annotations

import numpy as np

from . import _ops


def reduce(quat: np.ndarray, left, right):
    """``(reduced quaternions, left indices, right indices)``; the indices are None for a
    group not given."""
    if left is None and right is None:
        return quat.copy(), None, None
    single = quat.ndim == 1
    p = np.atleast_2d(quat)
    lq = np.atleast_2d(left) if left is not None else np.array([[0.0, 0, 0, 1]])
    rq = np.atleast_2d(right) if right is not None else np.array([[0.0, 0, 0, 1]])
    # scalar part of l ⊗ p ⊗ r for every (l, p, r): |w| is cos(θ/2), largest wins
    lp = _ops.compose(lq[:, None, :], p[None, :, :])  # (L, P, 4), normalised
    w = (lp[:, :, None, 3] * rq[None, None, :, 3]
         - np.einsum("lpi,ri->lpr", lp[..., :3], rq[:, :3]))  # fmt: skip
    a = np.abs(w).transpose(1, 0, 2).reshape(p.shape[0], -1)  # (P, L*R)
    best = np.argmax(a, axis=1)
    li, ri = best // rq.shape[0], best % rq.shape[0]
    out = _ops.compose(lq[li], _ops.compose(p, rq[ri]))
    if single:
        out = out[0]
    return out, (li if left is not None else None), (ri if right is not None else None)

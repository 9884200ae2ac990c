"""Modified Rodrigues parameters (MRP): ``p = v / (1 + w)`` for the quaternion sign with
``w ≥ 0``, so ``|p| ≤ 1`` (the shadow set is never returned); as scipy's
``from_mrp`` / ``as_mrp``."""

from __future__ import annotations

import numpy as np

from ._kernels import mrp as _k
from ._validate import as_last, as_quat, raise_bad_quat, raise_nonfinite

__all__ = ["from_mrp", "to_mrp"]


def _run(kernel, n, *args):
    return kernel.pick(n)(*args)


def from_mrp(mrp) -> np.ndarray:
    """Unit quaternions ``(..., 4)`` from modified Rodrigues parameters ``(..., 3)``:
    ``q = (2 p, 1 − |p|²) / (1 + |p|²)``.

    Parameters
    ----------
    mrp : array_like, shape (..., 3)
        Finite (NaN and inf are refused); float32 stays float32.

    Examples
    --------
    >>> np.round(from_mrp([0.0, 0, 1]), 12)   # |p| = 1: 180°
    array([0., 0., 1., 0.])
    """
    p = as_last(mrp, 3, "mrp")
    out = np.empty(p.shape[:-1] + (4,), p.dtype)
    n = out.size // 4
    if n and _run(_k.from_mrp, n, p.reshape(-1, 3), out.reshape(-1, 4)):
        raise_nonfinite(p, "mrp")
    return out


def to_mrp(q) -> np.ndarray:
    """Modified Rodrigues parameters ``(..., 3)`` of ``q/‖q‖``, norm ≤ 1.

    Examples
    --------
    >>> np.round(to_mrp([0.0, 0, np.sin(np.pi / 4), np.cos(np.pi / 4)]), 12)
    array([0.        , 0.        , 0.41421356])
    """
    qa = as_quat(q, "q")
    out = np.empty(qa.shape[:-1] + (3,), qa.dtype)
    n = out.size // 3
    if n and _run(_k.to_mrp, n, qa.reshape(-1, 4), out.reshape(-1, 3)):
        raise_bad_quat(qa, "q")
    return out

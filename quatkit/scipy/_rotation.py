"""``Rotation``: scipy's ``scipy.spatial.transform.Rotation`` on quatkit's kernels.

Internal interface (for the other classes of :mod:`quatkit.scipy`)
------------------------------------------------------------------
``Rotation._wrap(q)``
    classmethod: a ``Rotation`` holding ``q`` itself (no copy, no check). ``q`` must be
    a float64 ndarray of shape ``(..., 4)``, (x, y, z, w), already of unit norm (or NaN
    where scipy propagates NaN).
``r._quat``
    that ``(..., 4)`` float64 array. Treat it as read-only: only ``__setitem__`` writes
    into it, as scipy's does.
``single``
    a single rotation is a ``(4,)`` array (``r._quat.ndim == 1``); ``r.shape`` is
    ``r._quat.shape[:-1]`` (``()`` for a single one). There is no separate flag.

Every batch method calls quatkit's numba kernels (through :func:`quatkit.scipy._ops`
helpers that skip the functional API's NaN/zero refusal, since scipy propagates NaN).
"""

from __future__ import annotations

import numpy as np

__all__ = ["Rotation"]


class Rotation:
    """Rotations in 3 dimensions, with the API and semantics of scipy 1.17's
    ``scipy.spatial.transform.Rotation`` for NumPy inputs."""

    __slots__ = ("_quat", "__weakref__")

    @classmethod
    def _wrap(cls, q: np.ndarray) -> "Rotation":
        r = object.__new__(cls)
        r._quat = q
        return r

    @property
    def single(self) -> bool:
        """Whether this instance represents a single rotation."""
        return self._quat.ndim == 1

    @property
    def shape(self) -> tuple:
        """The shape of the rotation's leading dimensions."""
        return self._quat.shape[:-1]

"""``Slerp``: scipy's ``scipy.spatial.transform.Slerp`` on quatkit's kernels.

Evaluation is one pass of a numba kernel (binary search of the key times, then the
rotation ``keys[i] * exp(α · rotvec_i)``, exactly scipy's formula).
"""

from __future__ import annotations

import numpy as np

from . import _ops
from ._rotation import Rotation

__all__ = ["Slerp"]

_F64 = np.dtype(np.float64)


class Slerp:
    """Spherical linear interpolation of rotations, as scipy's ``Slerp``.

    Parameters
    ----------
    times : array_like, shape (N,)
        Strictly increasing key times, N ≥ 2.
    rotations : Rotation
        N key rotations (one batch axis).

    Examples
    --------
    >>> from quatkit.scipy import Rotation, Slerp
    >>> s = Slerp([0, 1], Rotation.from_euler('z', [[0], [90]], degrees=True))
    >>> np.round(s(0.5).as_euler('xyz', degrees=True), 9)
    array([ 0.,  0., 45.])
    """

    def __init__(self, times, rotations):
        if not isinstance(rotations, Rotation):
            raise TypeError("`rotations` must be a `Rotation` instance.")
        if rotations.single or len(rotations) <= 1:
            raise ValueError("`rotations` must be a sequence of at least 2 rotations.")
        q = rotations._quat
        if q.ndim > 2:
            raise ValueError("Rotations with more than 1 leading dimension are not supported.")
        times = np.asarray(times, dtype=_F64)
        if times.ndim != 1:
            raise ValueError(
                "Expected times to be specified in a 1 dimensional array, got "
                f"{times.ndim} dimensions."
            )
        if times.shape[0] != len(rotations):
            raise ValueError(
                "Expected number of rotations to be equal to number of timestamps given, "
                f"got {len(rotations)} rotations and {times.shape[0]} timestamps."
            )
        self.times = times
        self.timedelta = np.diff(times)
        if np.any(self.timedelta <= 0):
            raise ValueError("Times must be in strictly increasing order.")
        self.rotations = rotations[:-1]
        self.rotvecs = (self.rotations.inv() * rotations[1:]).as_rotvec()
        self._keys = np.array(q, order="C")  # its own copy
        self._table = _ops.slerp_table(times)

    def __call__(self, times) -> Rotation:
        """The interpolated rotations at ``times`` (scalar or 1-D, within the key range).

        Examples
        --------
        >>> from quatkit.scipy import Rotation, Slerp
        >>> s = Slerp([0, 2], Rotation.from_rotvec([[0, 0, 0], [0, 0, 1.0]]))
        >>> np.round(s([0, 1]).as_rotvec(), 12)
        array([[0. , 0. , 0. ],
               [0. , 0. , 0.5]])
        """
        t = np.asarray(times, dtype=_F64)
        if t.ndim > 1:
            raise ValueError("`times` must be at most 1-dimensional.")
        single = t.ndim == 0
        q, bad = _ops.slerp(self.times, self._keys, self.rotvecs, self._table, t.reshape(-1))
        if bad:
            raise ValueError(
                f"Interpolation times must be within the range [{self.times[0]}, "
                f"{self.times[-1]}], both inclusive."
            )
        return Rotation._wrap(q[0] if single else q)

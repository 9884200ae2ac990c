"""Modified Rodrigues parameters: ``p = v / (1 + w)`` of the quaternion with ``w ≥ 0``
(Shuster, "A survey of attitude representations", J. Astronaut. Sci. 41, 1993, §7)."""

from __future__ import annotations

import math

from numba import prange

from ._jit import batch


@batch
def from_mrp(p, out):
    """``q = (2 p, 1 − |p|²) / (1 + |p|²)``; returns the count of non-finite inputs."""
    bad = 0
    for i in prange(out.shape[0]):
        x, y, z = p[i, 0], p[i, 1], p[i, 2]
        s = x * x + y * y + z * z
        if not s < math.inf:
            bad += 1
        d = 1.0 + s
        out[i, 0] = 2.0 * x / d
        out[i, 1] = 2.0 * y / d
        out[i, 2] = 2.0 * z / d
        out[i, 3] = (2.0 - d) / d
    return bad


@batch
def to_mrp(q, out):
    """MRP of ``q/‖q‖`` with the sign of ``q`` chosen so that ``w ≥ 0`` (the shadow set is
    never returned, so ``|p| ≤ 1``); returns the count of non-finite or zero inputs."""
    bad = 0
    for i in prange(out.shape[0]):
        x, y, z, w = q[i, 0], q[i, 1], q[i, 2], q[i, 3]
        n2 = x * x + y * y + z * z + w * w
        if not (n2 > 0.0 and n2 < math.inf):
            bad += 1
        n = math.sqrt(n2)
        s = -1.0 if w < 0.0 else 1.0
        d = s / (n + s * w)
        out[i, 0] = x * d
        out[i, 1] = y * d
        out[i, 2] = z * d
    return bad

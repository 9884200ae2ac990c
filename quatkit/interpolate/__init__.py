"""Interpolation and motion: slerp, nlerp, squad, keyframe tracks, angular velocity.

Element-wise
    :func:`slerp`, :func:`nlerp`, :func:`squad` broadcast over their arguments;
    :func:`squad_controls` and :func:`unflip` work along one axis of a key sequence.
Keyframe tracks
    :func:`sample_tracks` samples T tracks with their own key times in one call.
Motion
    :func:`angular_velocity` between sampled orientations, :func:`integrate` back.

All rotations are ``(..., 4)`` arrays (x, y, z, w); every interpolant takes the shortest
way, so the signs of the inputs never change the rotations that come out.
"""

from __future__ import annotations

import numpy as np

from . import elementwise, motion, tracks
from .elementwise import *  # noqa: F403
from .motion import *  # noqa: F403
from .tracks import *  # noqa: F403

__all__ = [*elementwise.__all__, *tracks.__all__, *motion.__all__]


def _warmup(dtype: np.dtype, n: int) -> None:
    """Compile the kernels of this module for ``dtype``: the serial variants for small
    ``n``, the parallel ones from the threshold on (``quatkit warmup`` calls it for
    both)."""
    rng = np.random.default_rng(0)
    q = rng.standard_normal((n + 1, 4)).astype(dtype)
    p = rng.standard_normal((n + 1, 4)).astype(dtype)
    t = np.linspace(0.0, 1.0, n + 1).astype(dtype)
    for fn in (elementwise.slerp, elementwise.nlerp):
        fn(q, p, t)
        fn(q[:1], p, t)  # one start for many ends: a broadcast view, the strided kernel
        fn(q[:, None], p[None, :1], t[:, None])
    elementwise.squad(q, p, q, p, t)
    elementwise.squad(q[:1], p, q, p, t)  # broadcast: the strided kernel
    times = np.arange(n + 1, dtype=np.float64)
    elementwise.squad_controls(q)
    elementwise.squad_controls(q, times)
    elementwise.unflip(q)
    for method in tracks.METHODS:  # one sampler copy per method
        tracks.sample_tracks(q[None], times, times, method=method)
    tracks.sample_tracks(np.stack([q, q]), times, times, method=["slerp", "squad"])  # mixed
    tracks.sample_tracks(q[None], times, times, velocity="world")
    w = motion.angular_velocity(q, 0.1)
    motion.integrate(q[0], w, 0.1)

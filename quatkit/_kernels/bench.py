"""STREAM-style loops for :mod:`quatkit.bench.bandwidth` (copy moves 2 arrays per
element, triad 3)."""

from __future__ import annotations

from numba import prange

from ._jit import batch


@batch
def copy(a, b):
    for i in prange(a.shape[0]):
        b[i] = a[i]
    return 0


@batch
def triad(a, b, c, s):
    for i in prange(a.shape[0]):
        a[i] = b[i] + s * c[i]
    return 0

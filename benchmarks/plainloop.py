"""Plain-loop references: the ten-line ``@numba.njit(parallel=True)`` loops a user would
write for each memory-bound op, output allocated with ``np.empty`` inside the function.

They are the floor quatkit must never fall below (``benchmarks/bench_plainloop.py``).
Each assumes what such a loop assumes (unit quaternions, finite input) and checks
nothing; quatkit's kernels check every element and handle non-unit input.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import prange

_JIT = dict(parallel=True, cache=True)


@numba.njit(**_JIT)
def rotate_paired(q, v):
    out = np.empty_like(v)
    for i in prange(v.shape[0]):
        x, y, z, w = q[i, 0], q[i, 1], q[i, 2], q[i, 3]
        a, b, c = v[i, 0], v[i, 1], v[i, 2]
        tx, ty, tz = 2 * (y * c - z * b), 2 * (z * a - x * c), 2 * (x * b - y * a)
        out[i, 0] = a + w * tx + (y * tz - z * ty)
        out[i, 1] = b + w * ty + (z * tx - x * tz)
        out[i, 2] = c + w * tz + (x * ty - y * tx)
    return out


@numba.njit(**_JIT)
def rotate_one(q, v):
    out = np.empty_like(v)
    x, y, z, w = q[0], q[1], q[2], q[3]
    for i in prange(v.shape[0]):
        a, b, c = v[i, 0], v[i, 1], v[i, 2]
        tx, ty, tz = 2 * (y * c - z * b), 2 * (z * a - x * c), 2 * (x * b - y * a)
        out[i, 0] = a + w * tx + (y * tz - z * ty)
        out[i, 1] = b + w * ty + (z * tx - x * tz)
        out[i, 2] = c + w * tz + (x * ty - y * tx)
    return out


@numba.njit(**_JIT)
def multiply(p, q):
    out = np.empty_like(p)
    for i in prange(p.shape[0]):
        ax, ay, az, aw = p[i, 0], p[i, 1], p[i, 2], p[i, 3]
        bx, by, bz, bw = q[i, 0], q[i, 1], q[i, 2], q[i, 3]
        out[i, 0] = aw * bx + ax * bw + ay * bz - az * by
        out[i, 1] = aw * by - ax * bz + ay * bw + az * bx
        out[i, 2] = aw * bz + ax * by - ay * bx + az * bw
        out[i, 3] = aw * bw - ax * bx - ay * by - az * bz
    return out


@numba.njit(**_JIT)
def normalize(q):
    out = np.empty_like(q)
    for i in prange(q.shape[0]):
        x, y, z, w = q[i, 0], q[i, 1], q[i, 2], q[i, 3]
        n = math.sqrt(x * x + y * y + z * z + w * w)
        out[i, 0] = x / n
        out[i, 1] = y / n
        out[i, 2] = z / n
        out[i, 3] = w / n
    return out


@numba.njit(**_JIT)
def conjugate(q):
    out = np.empty_like(q)
    for i in prange(q.shape[0]):
        out[i, 0] = -q[i, 0]
        out[i, 1] = -q[i, 1]
        out[i, 2] = -q[i, 2]
        out[i, 3] = q[i, 3]
    return out


@numba.njit(**_JIT)
def inverse(q):
    out = np.empty_like(q)
    for i in prange(q.shape[0]):
        x, y, z, w = q[i, 0], q[i, 1], q[i, 2], q[i, 3]
        n2 = x * x + y * y + z * z + w * w
        out[i, 0] = -x / n2
        out[i, 1] = -y / n2
        out[i, 2] = -z / n2
        out[i, 3] = w / n2
    return out


@numba.njit(**_JIT)
def slerp(p, q, t):
    out = np.empty_like(p)
    for i in prange(p.shape[0]):
        d = p[i, 0] * q[i, 0] + p[i, 1] * q[i, 1] + p[i, 2] * q[i, 2] + p[i, 3] * q[i, 3]
        s = 1.0 if d >= 0 else -1.0
        d = abs(d)
        if d > 0.9995:
            a, b = 1.0 - t[i], t[i]
        else:
            th = math.acos(d)
            a, b = math.sin((1.0 - t[i]) * th) / math.sin(th), math.sin(t[i] * th) / math.sin(th)
        for k in range(4):
            out[i, k] = a * p[i, k] + s * b * q[i, k]
    return out


@numba.njit(**_JIT)
def nlerp(p, q, t):
    out = np.empty_like(p)
    for i in prange(p.shape[0]):
        d = p[i, 0] * q[i, 0] + p[i, 1] * q[i, 1] + p[i, 2] * q[i, 2] + p[i, 3] * q[i, 3]
        b = t[i] if d >= 0 else -t[i]
        a = 1.0 - t[i]
        x, y = a * p[i, 0] + b * q[i, 0], a * p[i, 1] + b * q[i, 1]
        z, w = a * p[i, 2] + b * q[i, 2], a * p[i, 3] + b * q[i, 3]
        n = math.sqrt(x * x + y * y + z * z + w * w)
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = x / n, y / n, z / n, w / n
    return out

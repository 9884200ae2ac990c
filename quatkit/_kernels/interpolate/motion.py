"""Batch loops between sampled orientations and angular velocity. Curves run along axis 1
of ``(m, n, …)`` arrays, one curve per thread; time runs serially along a curve.
Computed in float64 whatever the storage dtype."""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from .._jit import batch, serial
from .._scalar import finite3, qexp, qlog, qmul, valid_rotation
from .elementwise import unit64


@serial
def _rates_curve(q, dt, out, m, world):
    bad = 0
    nq = q.shape[1]
    a = (q[m, 0, 0], q[m, 0, 1], q[m, 0, 2], q[m, 0, 3])
    if not valid_rotation(a):
        bad += 1
    a = unit64(a)
    for i in range(nq - 1):
        b = (q[m, i + 1, 0], q[m, i + 1, 1], q[m, i + 1, 2], q[m, i + 1, 3])
        if not valid_rotation(b):
            bad += 1
        b = unit64(b)
        ca = (-a[0], -a[1], -a[2], a[3])
        r = qmul(b, ca) if world else qmul(ca, b)
        if r[3] < 0.0:  # the short way: same rotation, angle ≤ π
            r = (-r[0], -r[1], -r[2], -r[3])
        v = qlog(r)
        k = 2.0 / dt[m, i]
        out[m, i, 0] = k * v[0]
        out[m, i, 1] = k * v[1]
        out[m, i, 2] = k * v[2]
        a = b
    return bad


@batch
def interval_rates(q, dt, out, world):
    """``out[m, i]``: the constant angular velocity (rad/s) that turns ``q[m, i]`` into
    ``q[m, i + 1]`` in ``dt[m, i]`` seconds, the short way; world frame
    ``2 log(q₁ q₀⁻¹) / dt`` or body frame ``2 log(q₀⁻¹ q₁) / dt``."""
    bad = 0
    for m in prange(q.shape[0]):
        bad += _rates_curve(q, dt, out, np.int64(m), world)
    return bad


@serial
def _integrate_curve(q0, omega, dt, out, m, world):
    bad = 0
    a = (q0[m, 0], q0[m, 1], q0[m, 2], q0[m, 3])
    if not valid_rotation(a):
        bad += 1
    q = unit64(a)
    out[m, 0, 0] = q[0]
    out[m, 0, 1] = q[1]
    out[m, 0, 2] = q[2]
    out[m, 0, 3] = q[3]
    for i in range(omega.shape[1]):
        if not finite3((omega[m, i, 0], omega[m, i, 1], omega[m, i, 2])):
            bad += 1
        h = 0.5 * dt[m, i]
        e = qexp((h * omega[m, i, 0], h * omega[m, i, 1], h * omega[m, i, 2], 0.0))
        q = qmul(e, q) if world else qmul(q, e)
        n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
        q = (q[0] / n, q[1] / n, q[2] / n, q[3] / n)
        out[m, i + 1, 0] = q[0]
        out[m, i + 1, 1] = q[1]
        out[m, i + 1, 2] = q[2]
        out[m, i + 1, 3] = q[3]
    return bad


@batch
def integrate(q0, omega, dt, out, world):
    """``out[m, 0] = q0[m]`` and each step the exact rotation of a constant angular
    velocity: ``q ← exp(ω dt / 2) ⊗ q`` (world frame) or ``q ← q ⊗ exp(ω dt / 2)`` (body
    frame), renormalised."""
    bad = 0
    for m in prange(q0.shape[0]):
        bad += _integrate_curve(q0, omega, dt, out, np.int64(m), world)
    return bad

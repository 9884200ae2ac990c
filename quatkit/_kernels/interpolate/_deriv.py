"""Derivatives of the interpolants, for angular velocity. In float64 and called once per
sample, so plain libm calls are fine here."""

from __future__ import annotations

import math

from .._jit import scalar


@scalar
def dweight(h, theta, sin_theta, cos_theta):
    """``∂/∂θ [sin(hθ) / sin θ]``; by its series where the closed form cancels."""
    if theta * max(1.0, abs(h)) < 0.02:
        # sin(hθ)/sin θ = h + g2 θ² + g4 θ⁴ + g6 θ⁶ + O(θ⁸), from the series of sin(hθ)
        # and θ/sin θ = 1 + θ²/6 + 7θ⁴/360 + 31θ⁶/15120 + ...
        h2 = h * h
        g2 = h * (1.0 - h2) / 6.0
        g4 = h * (7.0 / 360.0 - h2 / 36.0 + h2 * h2 / 120.0)
        g6 = h * (31.0 / 15120.0 - 7.0 * h2 / 2160.0 + h2 * h2 / 720.0 - h2 * h2 * h2 / 5040.0)
        t2 = theta * theta
        return theta * (2.0 * g2 + t2 * (4.0 * g4 + t2 * 6.0 * g6))
    ht = h * theta
    return (h * math.cos(ht) * sin_theta - math.sin(ht) * cos_theta) / (sin_theta * sin_theta)


@scalar
def slerp_d(p, dp, r, dr, h, dh):
    """Shortest-path ``slerp(p, r, h)`` and its derivative, for unit ``p``, ``r`` moving
    with velocities ``dp``, ``dr`` (tangent to the unit sphere) and ``h`` moving with
    ``dh``. In float64. Returns ``(S, dS)`` as 4-tuples.

    ``S = c0 p + c1 r`` with ``c0 = sin((1-h)θ)/sin θ``, ``c1 = sin(hθ)/sin θ`` and
    ``cos θ = p·r``; differentiating, ``dθ = (p - r)·(dp - dr) / sin θ`` (using
    ``p·dp = r·dr = 0``), which has no cancellation as θ → 0.
    """
    px, py, pz, pw = float(p[0]), float(p[1]), float(p[2]), float(p[3])
    rx, ry, rz, rw = float(r[0]), float(r[1]), float(r[2]), float(r[3])
    ux, uy, uz, uw = float(dp[0]), float(dp[1]), float(dp[2]), float(dp[3])
    vx, vy, vz, vw = float(dr[0]), float(dr[1]), float(dr[2]), float(dr[3])
    if px * rx + py * ry + pz * rz + pw * rw < 0.0:
        rx, ry, rz, rw = -rx, -ry, -rz, -rw
        vx, vy, vz, vw = -vx, -vy, -vz, -vw
    mx, my, mz, mw = px - rx, py - ry, pz - rz, pw - rw
    sx, sy, sz, sw = px + rx, py + ry, pz + rz, pw + rw
    m2 = mx * mx + my * my + mz * mz + mw * mw
    s2 = sx * sx + sy * sy + sz * sz + sw * sw
    dm = math.sqrt(m2)
    ds = math.sqrt(s2)
    theta = 2.0 * math.atan2(dm, ds)
    sin_t = 0.5 * dm * ds
    if sin_t < 1e-150:
        c0, c1, a0, a1 = 1.0 - h, h, -dh, dh
    else:
        inv = 1.0 / sin_t
        cos_t = 0.25 * (s2 - m2)
        c0 = math.sin((1.0 - h) * theta) * inv
        c1 = math.sin(h * theta) * inv
        dth = (mx * (ux - vx) + my * (uy - vy) + mz * (uz - vz) + mw * (uw - vw)) * inv
        a0 = -theta * math.cos((1.0 - h) * theta) * inv * dh
        a0 += dweight(1.0 - h, theta, sin_t, cos_t) * dth
        a1 = theta * math.cos(h * theta) * inv * dh + dweight(h, theta, sin_t, cos_t) * dth
    s = (c0 * px + c1 * rx, c0 * py + c1 * ry, c0 * pz + c1 * rz, c0 * pw + c1 * rw)
    d = (
        c0 * ux + c1 * vx + a0 * px + a1 * rx,
        c0 * uy + c1 * vy + a0 * py + a1 * ry,
        c0 * uz + c1 * vz + a0 * pz + a1 * rz,
        c0 * uw + c1 * vw + a0 * pw + a1 * rw,
    )
    return s, d


@scalar
def nlerp_d(a, b, u, du):
    """Shortest-path ``nlerp(a, b, u)`` of unit ``a``, ``b`` and its derivative (``u``
    moving with ``du``), in float64."""
    ax, ay, az, aw = float(a[0]), float(a[1]), float(a[2]), float(a[3])
    bx, by, bz, bw = float(b[0]), float(b[1]), float(b[2]), float(b[3])
    if ax * bx + ay * by + az * bz + aw * bw < 0.0:
        bx, by, bz, bw = -bx, -by, -bz, -bw
    px, py = ax + u * (bx - ax), ay + u * (by - ay)
    pz, pw = az + u * (bz - az), aw + u * (bw - aw)
    inv = 1.0 / math.sqrt(px * px + py * py + pz * pz + pw * pw)
    sx, sy, sz, sw = px * inv, py * inv, pz * inv, pw * inv
    vx, vy, vz, vw = (bx - ax) * du, (by - ay) * du, (bz - az) * du, (bw - aw) * du
    k = sx * vx + sy * vy + sz * vz + sw * vw
    d = ((vx - k * sx) * inv, (vy - k * sy) * inv, (vz - k * sz) * inv, (vw - k * sw) * inv)
    return (sx, sy, sz, sw), d


@scalar
def rates(s, d, world):
    """Angular velocity of a unit quaternion ``s`` moving with velocity ``d``, per unit of
    parameter: the vector part of ``2 d s*`` (world frame) or ``2 s* d`` (body frame),
    that is ``2 (s_w d_v - d_w s_v ± s_v × d_v)``."""
    sx, sy, sz, sw = s[0], s[1], s[2], s[3]
    dx, dy, dz, dw = d[0], d[1], d[2], d[3]
    k = 2.0 if world else -2.0
    return (
        2.0 * (sw * dx - dw * sx) + k * (sy * dz - sz * dy),
        2.0 * (sw * dy - dw * sy) + k * (sz * dx - sx * dz),
        2.0 * (sw * dz - dw * sz) + k * (sx * dy - sy * dx),
    )

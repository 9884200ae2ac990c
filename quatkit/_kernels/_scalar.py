"""Scalar helpers shared by every batch loop and by :mod:`quatkit.kernels`.

Quaternions are 4-sequences ``(x, y, z, w)`` (tuples or 1-D arrays: anything indexable);
results are tuples. Products follow Hamilton's rule ``i² = j² = k² = ijk = −1``.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import scalar
from .interpolate._slerp import nlerp_call, slerp_call


@scalar
def qmul(a, b):
    """Hamilton product a⊗b ("apply b, then a")."""
    ax, ay, az, aw = a[0], a[1], a[2], a[3]
    bx, by, bz, bw = b[0], b[1], b[2], b[3]
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


@scalar
def qconj(a):
    return (-a[0], -a[1], -a[2], a[3])


@scalar
def qnorm2(a):
    return a[0] * a[0] + a[1] * a[1] + a[2] * a[2] + a[3] * a[3]


@scalar
def qnormalize(a):
    """``a / ‖a‖`` (NaN for a zero quaternion, as plain division gives)."""
    n = math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2] + a[3] * a[3])
    return (a[0] / n, a[1] / n, a[2] / n, a[3] / n)


@scalar
def qrotate(q, v):
    """Rotate the 3-vector ``v`` by ``q/‖q‖``: the vector part of ``q ⊗ (v, 0) ⊗ q⁻¹``.

    Uses ``v + 2/‖q‖² (w (u×v) + u×(u×v))`` with ``u`` the vector part: 15 multiplies
    instead of two full products, and exact for non-unit ``q`` (no scaling). For float32
    input everything after the squared norm is computed in float64 (the ``2.0``), so a
    finite ``v`` with a finite result does not overflow; a squared norm that under- or
    overflows is the caller's to rescale (the batch rotations do). :func:`qrotate_t` is
    the float32-in-float32 form of the batch rotations, which redo the rows it cannot.
    """
    x, y, z, w = q[0], q[1], q[2], q[3]
    vx, vy, vz = v[0], v[1], v[2]
    s = 2.0 / (x * x + y * y + z * z + w * w)
    c1x = y * vz - z * vy
    c1y = z * vx - x * vz
    c1z = x * vy - y * vx
    c2x = y * c1z - z * c1y
    c2y = z * c1x - x * c1z
    c2z = x * c1y - y * c1x
    return (
        vx + s * (w * c1x + c2x),
        vy + s * (w * c1y + c2y),
        vz + s * (w * c1z + c2z),
    )


@scalar
def qrotate_t(q, v):
    """:func:`qrotate` in the precision of ``q`` (float32 stays float32: a float64 ``2.0``
    halves the vector width of a float32 loop, ``benchmarks/bench_plainloop.py``). Only
    for quaternions whose squared norm is in range; a float32 result can overflow for
    components near 3e38 where :func:`qrotate` would not (the batch rotations redo such
    rows in float64)."""
    x, y, z, w = q[0], q[1], q[2], q[3]
    vx, vy, vz = v[0], v[1], v[2]
    s = type(x)(2.0) / (x * x + y * y + z * z + w * w)
    c1x = y * vz - z * vy
    c1y = z * vx - x * vz
    c1z = x * vy - y * vx
    c2x = y * c1z - z * c1y
    c2y = z * c1x - x * c1z
    c2z = x * c1y - y * c1x
    return (
        vx + s * (w * c1x + c2x),
        vy + s * (w * c1y + c2y),
        vz + s * (w * c1z + c2z),
    )


@scalar
def qexp(a):
    """Quaternion exponential ``exp(a) = e^w (cos‖u‖, sin‖u‖ u/‖u‖)`` (in float64)."""
    x, y, z, w = float(a[0]), float(a[1]), float(a[2]), float(a[3])
    r = math.sqrt(x * x + y * y + z * z)
    e = math.exp(w)
    if r < 1e-4:
        # sin(r)/r by its series: exact to rounding for r < 1e-4 (next term r⁶/5040)
        r2 = r * r
        k = 1.0 - r2 / 6.0 + r2 * r2 / 120.0
    else:
        k = math.sin(r) / r
    ek = e * k
    return (ek * x, ek * y, ek * z, e * math.cos(r))


@scalar
def qlog(a):
    """Quaternion logarithm ``(u/‖u‖ · atan2(‖u‖, w), ln‖a‖)``.

    For a negative real quaternion the axis is undefined; the x axis is used. Computed
    in float64.
    """
    x, y, z, w = float(a[0]), float(a[1]), float(a[2]), float(a[3])
    r2 = x * x + y * y + z * z
    r = math.sqrt(r2)
    n = math.sqrt(r2 + w * w)
    lw = math.log(n)
    if tiny_vector(r2, x, y, z):
        r, ux, uy, uz = unit3_scaled(x, y, z)
        th = math.atan2(r, w)
        return (th * ux, th * uy, th * uz, lw)
    if r == 0.0:
        if w < 0.0:
            return (math.pi, 0.0, 0.0, lw)
        return (0.0, 0.0, 0.0, lw)
    k = math.atan2(r, w) / r
    return (k * x, k * y, k * z, lw)


@scalar
def tiny_vector(r2, x, y, z):
    """Whether the vector part ``(x, y, z)`` is not zero but its squared norm ``r2`` has
    lost precision or underflowed (in the precision of ``r2``): then its length and
    direction come from :func:`unit3_scaled` (``log((1e-160, 0, 0, -1))`` was
    ``(3.14161, 0, 0, 0)`` from the rounded square's root)."""
    return tiny_square(r2) & ((abs(x) + abs(y) + abs(z)) > type(r2)(0.0))


@scalar
def tiny_square(r2):
    """Whether a squared norm is below the range where it keeps full precision (in its
    precision); the first half of :func:`tiny_vector`, enough for a block's flag (the
    rows are told apart in the pass it triggers)."""
    T = type(r2)
    return r2 < (T(2.0**-120) if T(1.0) + T(1e-10) == T(1.0) else T(2.0**-1000))


@scalar
def unit3_scaled(x, y, z):
    """``(r, x/r, y/r, z/r)`` of a non-zero 3-vector in float64, its components scaled
    exactly by a power of two first, so that no square under- or overflows."""
    x, y, z = np.float64(x), np.float64(y), np.float64(z)
    e = math.frexp(max(abs(x), abs(y), abs(z)))[1]
    xs, ys, zs = math.ldexp(x, -e), math.ldexp(y, -e), math.ldexp(z, -e)
    rs = math.sqrt(xs * xs + ys * ys + zs * zs)
    return math.ldexp(rs, e), xs / rs, ys / rs, zs / rs


@scalar
def qpow(a, t):
    """``a**t = exp(t log a)`` for real ``t``."""
    l = qlog(a)
    return qexp((t * l[0], t * l[1], t * l[2], t * l[3]))


@scalar
def qangle(a):
    """Rotation angle of ``a/‖a‖`` in [0, π] (sign-insensitive), in float64."""
    x, y, z, w = float(a[0]), float(a[1]), float(a[2]), float(a[3])
    return 2.0 * math.atan2(math.sqrt(x * x + y * y + z * z), abs(w))


@scalar
def finite4(a):
    """True when all four components are finite (``x - x`` is NaN for inf and NaN)."""
    return (a[0] - a[0]) + (a[1] - a[1]) + (a[2] - a[2]) + (a[3] - a[3]) == 0.0


@scalar
def finite3(v):
    return (v[0] - v[0]) + (v[1] - v[1]) + (v[2] - v[2]) == 0.0


@scalar
def valid_rotation(a):
    """True when ``a`` is finite and non-zero, so it names a rotation."""
    n2 = a[0] * a[0] + a[1] * a[1] + a[2] * a[2] + a[3] * a[3]
    return n2 > 0.0 and n2 < math.inf


@scalar
def qslerp(a, b, t):
    """Spherical linear interpolation from rotation ``a`` (t = 0) to ``b`` (t = 1).

    Shortest path (``b`` is negated when ``a·b < 0``); inputs are normalised unless already
    unit to rounding; exact at t = 0 and t = 1; t outside [0, 1] continues along the same
    great circle. Computed in the precision of ``a`` and ``b``.
    """
    return slerp_call(a, b, t)[0]


@scalar
def qnlerp(a, b, t):
    """Normalised linear interpolation ``(1-t) a + t b``, renormalised, shortest path."""
    return nlerp_call(a, b, t)[0]


@scalar
def pow2_scaled(a):
    """``a`` (in float64) times the power of two that brings its largest component into
    [0.5, 1): exact, so its direction is untouched, and its squares neither over- nor
    underflow. Zero and non-finite input come back as they are (scaled by 1)."""
    x, y, z, w = np.float64(a[0]), np.float64(a[1]), np.float64(a[2]), np.float64(a[3])
    m = max(abs(x), abs(y), abs(z), abs(w))
    if not (m > 0.0 and m < math.inf):
        return (x, y, z, w)
    e = math.frexp(m)[1]
    return (math.ldexp(x, -e), math.ldexp(y, -e), math.ldexp(z, -e), math.ldexp(w, -e))

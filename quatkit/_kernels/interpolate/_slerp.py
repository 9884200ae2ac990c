"""Scalar math of the interpolation kernels, written so that LLVM can vectorise the loops
that call it.

Without SVML a call to ``math.sin`` or ``math.atan2`` keeps a loop scalar, so the hot
paths use the short-range polynomials of :mod:`quatkit._kernels._mathfn` (``sin_poly``,
``atan_poly``) and select instead of branching. Every helper is generic in the working precision
``T = type(x)``: float32 input is computed in float32 with shorter polynomials, float64
in float64, from one body.

The slerp weights follow the article's formula
``slerp(a, b, t) = sin((1-t)θ)/sin θ · a + sin(tθ)/sin θ · b`` with the 4-D angle θ taken
from the chord lengths ``|a - b| = 2 sin(θ/2)`` and ``|a + b| = 2 cos(θ/2)``, which stay
accurate to rounding for tiny and for large angles (``acos`` of the dot product loses half
the digits near θ = 0, which is where the usual "dot > 0.9995: lerp" shortcut comes from).

Two paths: ``*_fast`` covers the common case (inputs unit to 1e-4, ``t`` in [0, 1], so
every sine argument lies in [0, π/2]) without branches and reports whether it applied;
``*_exact`` normalises by a square root and takes sines of any argument from libm. Batch
loops run the fast path over a chunk and redo the few elements it did not cover.
"""

from __future__ import annotations

import math

from .._jit import called, inline
from .._mathfn import atan_poly, sin_poly

# How far ‖q‖² may be from 1 for the fast path: 1/√(1+δ) by its series to δ³ is then
# exact to 3e-17.
_NEAR_UNIT = 1e-4


# Helpers are few and flat on purpose: numba inlines each call site of an inline helper
# separately, and nested helpers multiply its compile time.


@inline
def unit_tol(x):
    """How far ``‖q‖²`` of a unit quaternion may be from 1 by rounding (8 ulp), in the
    precision of ``x``. ``T(1) + T(1e-10) == T(1)`` holds for float32 only, and LLVM
    folds the test away."""
    T = type(x)
    return T(9.5367431640625e-07) if T(1.0) + T(1e-10) == T(1.0) else T(1.7763568394002505e-15)


@inline
def chord_tan(a, b):
    """``(tan(θ/4), sin θ)`` of unit 4-tuples with ``a·b ≥ 0`` (θ in [0, π/2]).

    From the chords ``dm = |a - b| = 2 sin(θ/2)`` and ``dp = |a + b| = 2 cos(θ/2)``:
    ``tan(θ/4) = sin(θ/2) / (1 + cos(θ/2)) = dm / (2 + dp)``, at most tan(π/8), and
    ``sin θ = dm dp / 2``.
    """
    mx, my, mz, mw = a[0] - b[0], a[1] - b[1], a[2] - b[2], a[3] - b[3]
    px, py, pz, pw = a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3]
    dm = math.sqrt(mx * mx + my * my + mz * mz + mw * mw)
    dp = math.sqrt(px * px + py * py + pz * pz + pw * pw)
    T = type(dm)
    return dm / (T(2.0) + dp), dm * dp * T(0.5)


@inline
def pair_angle(a, b):
    """The angle θ in [0, π/2] between unit 4-tuples with ``a·b ≥ 0``, and ``sin θ``
    (:func:`chord_tan`)."""
    z, sin_theta = chord_tan(a, b)
    T = type(z)
    return T(4.0) * atan_poly(z), sin_theta


@inline
def _ends(w0, w1, sin_theta, t):
    """Exact weights at t = 0 and t = 1; the limit ``(1 - t, t)`` when sin θ underflows
    (the next term of the series of sin(tθ)/sin θ is θ² smaller)."""
    T = type(t)
    one = T(1.0)
    zero = T(0.0)
    tiny = sin_theta < T(1e-30)
    w0 = one - t if tiny else w0
    w1 = t if tiny else w1
    w0 = one if t == zero else w0
    w1 = zero if t == zero else w1
    w0 = zero if t == one else w0
    w1 = one if t == one else w1
    return w0, w1


@inline
def slerp_weights(theta, sin_theta, t):
    """``(sin((1-t)θ)/sin θ, sin(tθ)/sin θ)`` for ``t`` in [0, 1] and θ in [0, π/2]."""
    T = type(t)
    inv = T(1.0) / sin_theta
    w0 = sin_poly((T(1.0) - t) * theta) * inv
    w1 = sin_poly(t * theta) * inv
    return _ends(w0, w1, sin_theta, t)


@inline
def fast_scales(a, b):
    """The factors that make ``a`` and ``b`` unit, ``b`` on the side of ``a`` (the
    shortest way): ``(sa, ±sb, valid, near)``, with whether both name rotations and
    whether both were within 1e-4 of unit norm: only then is ``1/√(1+δ)`` by its series
    to δ³ exact (to 3e-17). Input unit to rounding gets the factor 1 (used bit for
    bit)."""
    T = type(a[0] + b[0])
    one = T(1.0)
    zero = T(0.0)
    ax, ay, az, aw = T(a[0]), T(a[1]), T(a[2]), T(a[3])
    bx, by, bz, bw = T(b[0]), T(b[1]), T(b[2]), T(b[3])
    tol = unit_tol(one)
    da = ax * ax + ay * ay + az * az + aw * aw - one
    db = bx * bx + by * by + bz * bz + bw * bw - one
    sa = one - da * (T(0.5) - da * (T(0.375) - da * T(0.3125)))
    sb = one - db * (T(0.5) - db * (T(0.375) - db * T(0.3125)))
    sa = one if abs(da) <= tol else sa
    sb = one if abs(db) <= tol else sb
    sb = -sb if (ax * sa) * bx + (ay * sa) * by + (az * sa) * bz + (aw * sa) * bw < zero else sb
    ok = (da > -one) & (da < T(math.inf)) & (db > -one) & (db < T(math.inf))
    near = (abs(da) <= T(_NEAR_UNIT)) & (abs(db) <= T(_NEAR_UNIT))
    return sa, sb, ok, near


@inline
def prep_pair(a, b):
    """``a`` and ``b`` unit (divided by their norms), ``b`` on the side of ``a``, and
    whether both name rotations: the unit 4-tuples :func:`slerp_fast` makes with
    :func:`fast_scales`, for any non-zero input."""
    T = type(a[0] + b[0])
    one = T(1.0)
    zero = T(0.0)
    ax, ay, az, aw = T(a[0]), T(a[1]), T(a[2]), T(a[3])
    bx, by, bz, bw = T(b[0]), T(b[1]), T(b[2]), T(b[3])
    tol = unit_tol(one)
    na = ax * ax + ay * ay + az * az + aw * aw
    nb = bx * bx + by * by + bz * bz + bw * bw
    sa = one / math.sqrt(na) if abs(na - one) > tol else one
    sb = one / math.sqrt(nb) if abs(nb - one) > tol else one
    ax, ay, az, aw = ax * sa, ay * sa, az * sa, aw * sa
    sb = -sb if ax * bx + ay * by + az * bz + aw * bw < zero else sb
    ok = (na > zero) & (na < T(math.inf)) & (nb > zero) & (nb < T(math.inf))
    return (ax, ay, az, aw), (bx * sb, by * sb, bz * sb, bw * sb), ok


@inline
def combine(w0, a, w1, b):
    return (
        w0 * a[0] + w1 * b[0],
        w0 * a[1] + w1 * b[1],
        w0 * a[2] + w1 * b[2],
        w0 * a[3] + w1 * b[3],
    )


@inline
def slerp_fast(a, b, t):
    """Shortest-path slerp: ``(result, inputs valid, fast path applied)``."""
    sa, sb, ok, near = fast_scales(a, b)
    T = type(sa)
    p = (T(a[0]) * sa, T(a[1]) * sa, T(a[2]) * sa, T(a[3]) * sa)
    q = (T(b[0]) * sb, T(b[1]) * sb, T(b[2]) * sb, T(b[3]) * sb)
    tt = T(t)
    theta, sin_theta = pair_angle(p, q)
    w0, w1 = slerp_weights(theta, sin_theta, tt)
    r = (
        w0 * p[0] + w1 * q[0],
        w0 * p[1] + w1 * q[1],
        w0 * p[2] + w1 * q[2],
        w0 * p[3] + w1 * q[3],
    )
    inside = (tt >= T(0.0)) & (tt <= T(1.0))  # NaN is outside
    return r, ok & (tt - tt == T(0.0)), near & inside


@inline
def slerp_unit(a, b, t):
    """Shortest-path slerp of quaternions already unit to rounding, ``t`` in [0, 1]."""
    T = type(t)
    s = T(-1.0) if a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] < T(0.0) else T(1.0)
    q = (s * b[0], s * b[1], s * b[2], s * b[3])
    theta, sin_theta = pair_angle(a, q)
    w0, w1 = slerp_weights(theta, sin_theta, t)
    return combine(w0, a, w1, q)


@inline
def slerp_exact(a, b, t):
    """Shortest-path slerp of any rotations and any finite ``t``: ``(result, valid)``.
    The rare path, in scalar code: ``math.sin`` reduces arguments of any size."""
    p, q, ok = prep_pair(a, b)
    T = type(p[0])
    tt = T(t)
    theta, sin_theta = pair_angle(p, q)
    inv = T(1.0) / sin_theta
    w0, w1 = _ends(
        T(math.sin((T(1.0) - tt) * theta)) * inv, T(math.sin(tt * theta)) * inv, sin_theta, tt
    )
    r = (
        w0 * p[0] + w1 * q[0],
        w0 * p[1] + w1 * q[1],
        w0 * p[2] + w1 * q[2],
        w0 * p[3] + w1 * q[3],
    )
    return r, ok & (tt - tt == T(0.0))


@inline
def slerp4(a, b, t):
    """Shortest-path slerp of two rotations and whether the inputs were valid."""
    r, ok, fast = slerp_fast(a, b, t)
    if not fast:
        r, ok = slerp_exact(a, b, t)
    return r, ok


@inline
def unit_or_scaled(r):
    """``r / ‖r‖``, or ``r`` itself when it is unit to rounding."""
    T = type(r[0])
    one = T(1.0)
    n = r[0] * r[0] + r[1] * r[1] + r[2] * r[2] + r[3] * r[3]
    s = one / math.sqrt(n) if abs(n - one) > unit_tol(one) else one
    return (r[0] * s, r[1] * s, r[2] * s, r[3] * s)


@inline
def nlerp_fast(a, b, t):
    """Shortest-path normalised lerp: ``(result, inputs valid, fast path applied)``."""
    sa, sb, ok, near = fast_scales(a, b)
    T = type(sa)
    p = (T(a[0]) * sa, T(a[1]) * sa, T(a[2]) * sa, T(a[3]) * sa)
    q = (T(b[0]) * sb, T(b[1]) * sb, T(b[2]) * sb, T(b[3]) * sb)
    tt = T(t)
    u = T(1.0) - tt
    r = unit_or_scaled(
        (u * p[0] + tt * q[0], u * p[1] + tt * q[1], u * p[2] + tt * q[2], u * p[3] + tt * q[3])
    )
    return r, ok & (tt - tt == T(0.0)), near


@inline
def nlerp_exact(a, b, t):
    """Shortest-path normalised lerp of any rotations and any finite ``t``:
    ``(result, valid)`` (divides by the norms)."""
    p, q, ok = prep_pair(a, b)
    T = type(p[0])
    tt = T(t)
    u = T(1.0) - tt
    r = unit_or_scaled(
        (u * p[0] + tt * q[0], u * p[1] + tt * q[1], u * p[2] + tt * q[2], u * p[3] + tt * q[3])
    )
    return r, ok & (tt - tt == T(0.0))


@inline
def nlerp4(a, b, t):
    """Shortest-path normalised lerp of two rotations and whether the inputs were valid."""
    r, ok, near = nlerp_fast(a, b, t)
    if not near:
        r, ok = nlerp_exact(a, b, t)
    return r, ok


# Called (not inlined) forms for scalar loops: inlining the whole of slerp into every
# loop that does not vectorise anyway would only cost compile time. Each is one compiled
# function per helper (``quatkit._kernels._jit.called``), left to LLVM to inline.

slerp_call = called(slerp4, "slerp_call")  # (result, inputs valid)
nlerp_call = called(nlerp4, "nlerp_call")
slerp_exact_call = called(slerp_exact, "slerp_exact_call")  # for what a fast path left
nlerp_exact_call = called(nlerp_exact, "nlerp_exact_call")

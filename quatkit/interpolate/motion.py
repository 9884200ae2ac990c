"""Angular velocity of sampled orientations, and its integration back to orientations."""

from __future__ import annotations

import numpy as np

from .._dispatch import run
from .._kernels.interpolate import motion as _k
from .._validate import (
    F64,
    as_float,
    as_last,
    as_quat,
    common_dtype,
    raise_first_bad,
    shape_text,
)
from .elementwise import COST_HEAVY, as_curves, from_curves, key_axis

__all__ = ["angular_velocity", "integrate"]


def _frame(frame) -> bool:
    if frame not in ("world", "body"):
        raise ValueError(f"Expected `frame` to be 'world' or 'body', got {frame!r}.")
    return frame == "world"


def _steps(dt, steps_shape: tuple, ax: int) -> np.ndarray:
    """Step lengths as ``(M, n)`` float64 (broadcast views), checked positive and finite.

    ``dt`` is a scalar, a ``(n,)`` array shared by every curve, or broadcastable to
    ``steps_shape`` (the batch shape with ``n`` steps on axis ``ax``)."""
    d = as_float(dt, "dt").astype(F64, copy=False)
    n = steps_shape[ax]
    if d.ndim == 1 and d.shape[0] == n:
        dc = d.reshape(1, n)
    else:
        try:
            db = np.broadcast_to(d, steps_shape)
        except ValueError:
            raise ValueError(
                f"Expected `dt` to be a scalar, of shape ({n},), or to broadcast against "
                f"{shape_text(steps_shape)}, got {shape_text(d.shape)}."
            ) from None
        dc = as_curves(db[..., None], ax)[..., 0]
    ok = np.isfinite(dc) & (dc > 0)
    if not ok.all():
        m, i = np.argwhere(~ok)[0]
        raise ValueError(
            f"Expected `dt` to be positive and finite, got {float(dc[m, i])!r} (step {i}"
            + (f", curve {m})." if dc.shape[0] > 1 else ").")
        )
    return dc


def angular_velocity(q, dt, axis: int = 0, frame: str = "world") -> np.ndarray:
    """Angular velocity (rad/s) of a sampled curve of orientations, between samples.

    For each pair of consecutive samples, the constant angular velocity that turns
    ``q[i]`` into ``q[i+1]`` in ``dt[i]`` seconds the short way: world frame
    ``ω = 2 log(q[i+1] q[i]⁻¹) / dt`` (``q̇ = ½ ω q``), body frame
    ``ω = 2 log(q[i]⁻¹ q[i+1]) / dt`` (``q̇ = ½ q ω``). It is the velocity of the slerp
    between the samples, and :func:`integrate` turns it back into the same samples.
    The signs of the samples do not matter.

    For the velocity of interpolated keyframe tracks at the sample times themselves, use
    ``sample_tracks(..., velocity='world' | 'body')`` (analytic, for every method).

    Parameters
    ----------
    q : array_like, shape (..., N, ..., 4)
        Orientations, N ≥ 2 samples along ``axis`` (e.g. the ``(T, S, 4)`` output of
        :func:`sample_tracks` with ``axis=1``).
    dt : float or array_like
        Step lengths in seconds: a scalar, shape ``(N-1,)``, or broadcastable to the batch
        shape of ``q`` with ``N-1`` along ``axis`` (per-curve steps, e.g.
        ``np.diff(at, axis=-1)`` of per-track sample times).
    axis : int
        The batch axis of ``q`` along which time runs.
    frame : {'world', 'body'}

    Returns
    -------
    ndarray, shape (..., N-1, ..., 3)

    Examples
    --------
    >>> import quatkit as qk
    >>> q = qk.from_axis_angle([0, 0, 1], [0.0, 0.1, 0.3])     # turning about z
    >>> np.round(angular_velocity(q, 0.1), 12)                 # rad/s
    array([[0., 0., 1.],
           [0., 0., 2.]])
    """
    world = _frame(frame)
    qa = as_quat(q, "q")
    ax = key_axis(qa, axis, "q")
    n = qa.shape[ax]
    if n < 2:
        raise ValueError(
            f"Expected at least 2 samples along `axis` {axis} of `q` {shape_text(qa.shape)}."
        )
    steps = qa.shape[:ax] + (n - 1,) + qa.shape[ax + 1 : -1]
    dc = _steps(dt, steps, ax)
    qc = as_curves(qa, ax)
    out = np.empty((qc.shape[0], n - 1, 3), qa.dtype)
    dcb = np.broadcast_to(dc, out.shape[:2])
    if run(_k.interval_rates, out.size // 3, qc, dcb, out, world, cost=COST_HEAVY, parts=len(qc)):
        raise_first_bad(((qa, "q", 4),), "an angular velocity")
    return from_curves(out, qa.shape[:-1] + (3,), ax)


def integrate(q0, omega, dt, frame: str = "world", axis: int = 0) -> np.ndarray:
    """Integrate angular velocity samples into orientations.

    Each step applies the exact rotation of an angular velocity held constant over the
    step: ``q ← exp(ω dt/2) ⊗ q`` in the world frame, ``q ← q ⊗ exp(ω dt/2)`` in the body
    frame, then renormalises (so long runs do not drift off the unit sphere). Computed in
    float64. With ω from :func:`angular_velocity` this reproduces the samples.

    Parameters
    ----------
    q0 : array_like, shape (..., 4)
        Start orientations; broadcast against the batch shape of ``omega`` without its
        time axis.
    omega : array_like, shape (..., N, ..., 3)
        Angular velocities (rad/s) of N steps along ``axis``.
    dt : float or array_like
        Step lengths in seconds: a scalar, shape ``(N,)``, or broadcastable to the batch
        shape of ``omega``.
    frame : {'world', 'body'}
        The frame ``omega`` is expressed in.
    axis : int
        The batch axis of ``omega`` along which time runs.

    Returns
    -------
    ndarray, shape (..., N+1, ..., 4)
        ``q0`` (normalised) followed by the orientation after each step.

    Examples
    --------
    >>> q = integrate([0.0, 0, 0, 1], [[0, 0, np.pi / 2]] * 2, 0.5)   # 90°/s for 1 s
    >>> np.round(q[-1], 12)                                           # 90° about z
    array([0.        , 0.        , 0.70710678, 0.70710678])
    """
    world = _frame(frame)
    w = as_last(omega, 3, "omega")
    qa = as_quat(q0, "q0")
    ax = key_axis(w, axis, "omega")
    n = w.shape[ax]
    rest = w.shape[:ax] + w.shape[ax + 1 : -1]
    try:
        qb = np.broadcast_to(qa, rest + (4,))
    except ValueError:
        raise ValueError(
            f"Expected the batch shape of `q0` {shape_text(qa.shape)} to broadcast to the "
            f"batch shape {shape_text(rest)} of `omega` without its time axis."
        ) from None
    dtype = common_dtype(qa, w)
    dc = _steps(dt, w.shape[:-1], ax)
    wc = as_curves(w, ax)
    out = np.empty((wc.shape[0], n + 1, 4), dtype)
    dcb = np.broadcast_to(dc, (wc.shape[0], n))
    n4 = out.size // 4
    if run(
        _k.integrate, n4, qb.reshape(-1, 4), wc, dcb, out, world, cost=COST_HEAVY, parts=len(wc)
    ):
        raise_first_bad(((qa, "q0", 4), (w, "omega", 1)), "integration")
    return from_curves(out, w.shape, ax)

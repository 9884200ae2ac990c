"""``RotationSpline``: scipy's ``scipy.spatial.transform.RotationSpline`` with its
evaluation on quatkit's kernels.

The fit is scipy's (N. Mayorov, "Smooth Attitude Interpolation"): between consecutive
keys the rotation vector relative to the earlier key is a cubic in time, with angular
rate and acceleration continuous at the keys; the rates come from a block-tridiagonal
system solved with ``scipy.linalg.solve_banded`` and a few fixed-point iterations for
the non-linear term. Evaluation (rotations, angular rates, accelerations) runs in one
numba pass over the sample times (:mod:`quatkit._kernels.spline`), walking sorted times
rather than searching for each.
"""

from __future__ import annotations

import numpy as np

from .._dispatch import run
from .._kernels.scipy import spline as _ks
from .._pool import empty
from ._rotation import Rotation

__all__ = ["RotationSpline"]




def _skew(x: np.ndarray) -> np.ndarray:
    s = np.zeros((len(x), 3, 3))
    s[:, 0, 1], s[:, 0, 2] = -x[:, 2], x[:, 1]
    s[:, 1, 0], s[:, 1, 2] = x[:, 2], -x[:, 0]
    s[:, 2, 0], s[:, 2, 1] = -x[:, 1], x[:, 0]
    return s


def _matvec(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("ijk,ik->ij", a, b)


def _rate_to_rotvec_dot(rv: np.ndarray) -> np.ndarray:
    """Matrices taking angular rates to rotation-vector derivatives."""
    nm = np.linalg.norm(rv, axis=1)
    k = np.empty_like(nm)
    big = nm > 1e-4
    k[big] = (1 - 0.5 * nm[big] / np.tan(0.5 * nm[big])) / nm[big] ** 2
    k[~big] = 1 / 12 + 1 / 720 * nm[~big] ** 2
    s = _skew(rv)
    return np.identity(3) + 0.5 * s + k[:, None, None] * np.matmul(s, s)


def _rotvec_dot_to_rate(rv: np.ndarray) -> np.ndarray:
    """Matrices taking rotation-vector derivatives to angular rates."""
    nm = np.linalg.norm(rv, axis=1)
    k1 = np.empty_like(nm)
    k2 = np.empty_like(nm)
    big = nm > 1e-4
    b = nm[big]
    k1[big] = (1 - np.cos(b)) / b**2
    k2[big] = (b - np.sin(b)) / b**3
    b = nm[~big]
    k1[~big] = 0.5 - b**2 / 24
    k2[~big] = 1 / 6 - b**2 / 120
    s = _skew(rv)
    return np.identity(3) - k1[:, None, None] * s + k2[:, None, None] * np.matmul(s, s)


def _accel_nonlinear(rv: np.ndarray, rvd: np.ndarray) -> np.ndarray:
    nm = np.linalg.norm(rv, axis=1)
    dp = np.sum(rv * rvd, axis=1)[:, None]
    cp = np.cross(rv, rvd)
    ccp = np.cross(rv, cp)
    dccp = np.cross(rvd, cp)
    k1, k2, k3 = np.empty_like(nm), np.empty_like(nm), np.empty_like(nm)
    big = nm > 1e-4
    b = nm[big]
    k1[big] = (-b * np.sin(b) - 2 * (np.cos(b) - 1)) / b**4
    k2[big] = (-2 * b + 3 * np.sin(b) - b * np.cos(b)) / b**5
    k3[big] = (b - np.sin(b)) / b**3
    b = nm[~big]
    k1[~big] = 1 / 12 - b**2 / 180
    k2[~big] = -1 / 60 + b**2 / 12604
    k3[~big] = 1 / 6 - b**2 / 120
    return dp * (k1[:, None] * cp + k2[:, None] * ccp) + k3[:, None] * dccp


def _banded(a: np.ndarray, b: np.ndarray, d: np.ndarray) -> np.ndarray:
    """The block-tridiagonal matrix ``[[d0 I, B0], [A0, d1 I, B1], ...]`` in the banded
    form of ``scipy.linalg.solve_banded`` (5 sub- and 5 super-diagonals)."""
    ind = np.arange(3)
    blk = np.arange(len(a))
    ai = ind[None, :, None] + 3 * (1 + blk[:, None, None]) + 0 * ind[None, None, :]
    aj = ind[None, None, :] + 3 * blk[:, None, None] + 0 * ind[None, :, None]
    bi = ind[None, :, None] + 3 * blk[:, None, None] + 0 * ind[None, None, :]
    bj = ind[None, None, :] + 3 * (1 + blk[:, None, None]) + 0 * ind[None, :, None]
    di = np.arange(3 * len(d))
    i = np.hstack((ai.ravel(), bi.ravel(), di))
    j = np.hstack((aj.ravel(), bj.ravel(), di))
    values = np.hstack((a.ravel(), b.ravel(), np.repeat(d, 3)))
    out = np.zeros((11, 3 * len(d)))
    out[5 + i - j, j] = values
    return out


def _relative_rotvecs(q: np.ndarray) -> np.ndarray:
    """Rotation vectors of ``q[k]⁻¹ ⊗ q[k+1]``, the product summed as scipy's
    ``compose_quat`` sums it (``w v' + w' v + v × v'``), so that equal keys give exactly 0."""
    p = q[:-1] * np.array([-1.0, -1.0, -1.0, 1.0])
    r = q[1:]
    out = np.empty_like(p)
    out[:, :3] = p[:, 3:] * r[:, :3] + r[:, 3:] * p[:, :3] + np.cross(p[:, :3], r[:, :3])
    out[:, 3] = p[:, 3] * r[:, 3] - np.sum(p[:, :3] * r[:, :3], axis=1)
    out /= np.linalg.norm(out, axis=1)[:, None]
    return Rotation._wrap(out).as_rotvec()


def _solve_rates(dt, rates, rv, max_iter=10, tol=1e-9):
    from scipy.linalg import solve_banded

    first = rates[0].copy()
    a = _rate_to_rotvec_dot(rv)
    a_inv = _rotvec_dot_to_rate(rv)
    m = _banded(2 * a_inv[1:-1] / dt[1:-1, None, None], 2 * a[1:-1] / dt[1:-1, None, None],
                4 * (1 / dt[:-1] + 1 / dt[1:]))  # fmt: skip
    b0 = 6 * (rv[:-1] * dt[:-1, None] ** -2 + rv[1:] * dt[1:, None] ** -2)
    b0[0] -= 2 / dt[0] * a_inv[0].dot(first)
    b0[-1] -= 2 / dt[-1] * a[-1].dot(rates[-1])
    for _ in range(max_iter):
        rvd = _matvec(a, rates)
        b = b0 - _accel_nonlinear(rv[:-1], rvd[:-1])
        new = solve_banded((5, 5), m, b.ravel()).reshape((-1, 3))
        delta = np.abs(new - rates[:-1])
        rates[:-1] = new
        if np.all(delta < tol * (1 + np.abs(new))):
            break
    rvd = _matvec(a, rates)
    return np.vstack((first, rates[:-1])), rvd


class RotationSpline:
    """Interpolate rotations with continuous angular rate and acceleration (scipy 1.17's
    ``RotationSpline`` for NumPy inputs).

    Parameters
    ----------
    times : array_like, shape (N,)
        Strictly increasing times of the key rotations, at least 2.
    rotations : Rotation
        N key rotations (a ``quatkit.scipy.Rotation``).

    Examples
    --------
    >>> import numpy as np
    >>> from quatkit.scipy import Rotation, RotationSpline
    >>> keys = Rotation.from_euler("z", [[0], [90], [180]], degrees=True)
    >>> spline = RotationSpline([0, 1, 2], keys)
    >>> np.round(spline([0.0, 1.0]).as_euler("xyz", degrees=True), 9)
    array([[ 0.,  0.,  0.],
           [ 0.,  0., 90.]])
    >>> np.round(spline(1.0, 1), 9)
    array([0.        , 0.        , 1.57079633])
    """

    MAX_ITER = 10
    TOL = 1e-9

    def __init__(self, times, rotations):
        if not isinstance(rotations, Rotation):
            raise TypeError(
                f"Expected `rotations` to be a `Rotation` instance, got {type(rotations)} "
                "(convert a scipy object with `quatkit.scipy.Rotation.from_scipy`)."
            )
        if rotations.single:
            raise ValueError("`rotations` must be a sequence of rotations.")
        if rotations.as_quat().ndim > 2:
            raise ValueError("Rotations with more than 1 leading dimension are not supported.")
        if len(rotations) == 1:
            raise ValueError("`rotations` must contain at least 2 rotations.")
        times = np.asarray(times, dtype=float)
        if times.ndim != 1:
            raise ValueError("`times` must be 1-dimensional.")
        if len(times) != len(rotations):
            raise ValueError(
                "Expected number of rotations to be equal to number of timestamps given, "
                f"got {len(rotations)} rotations and {len(times)} timestamps."
            )
        dt = np.diff(times)
        if np.any(dt <= 0):
            raise ValueError("Values in `times` must be in a strictly increasing order.")

        rv = _relative_rotvecs(np.asarray(rotations.as_quat(), dtype=np.float64))
        rates = rv / dt[:, None]
        if len(rotations) == 2:
            rvd = rates
        else:
            rates, rvd = _solve_rates(dt, rates, rv, self.MAX_ITER, self.TOL)
        dt = dt[:, None]
        coeff = empty((len(times) - 1, 4, 3))
        coeff[:, 0] = (-2 * rv + dt * rates + dt * rvd) / dt**3
        coeff[:, 1] = (3 * rv - 2 * dt * rates - dt * rvd) / dt**2
        coeff[:, 2] = rates
        coeff[:, 3] = 0
        self.times = times
        self.rotations = rotations
        self._coeff = coeff
        self._keys = np.ascontiguousarray(rotations.as_quat(), dtype=np.float64)

    @property
    def interpolator(self):
        """The rotation-vector cubics as a ``scipy.interpolate.PPoly``."""
        from scipy.interpolate import PPoly

        return PPoly(np.moveaxis(self._coeff, 1, 0), self.times)

    def __call__(self, times, order: int = 0):
        """Rotations (``order`` 0), angular rates in rad/s (1) or angular accelerations
        in rad/s² (2) at ``times`` (a float or a 1-D array)."""
        if order not in [0, 1, 2]:
            raise ValueError("`order` must be 0, 1 or 2.")
        t = np.asarray(times, dtype=float)
        if t.ndim > 1:
            raise ValueError("`times` must be at most 1-dimensional.")
        single = t.ndim == 0
        t = np.ascontiguousarray(np.atleast_1d(t))
        n = t.shape[0]
        out = empty((n, 4 if order == 0 else 3))
        if n and run(_ks.evaluate, n, self.times, self._coeff, self._keys, t, int(order), out):
            if order == 0:  # scipy's normalisation of the NaN products refuses them
                raise ValueError("Found zero norm quaternions in `quat`.")
        if single:
            out = out[0]
        return Rotation._wrap(out) if order == 0 else out


def _warmup(dtype: np.dtype, n: int) -> None:
    """Evaluate a small spline at every order (``quatkit warmup`` compiles the kernel;
    the spline is float64 only, as scipy's)."""
    if dtype != np.float64:
        return
    spline = RotationSpline(
        [0.0, 1.0, 2.0], Rotation.from_rotvec([[0, 0, 0], [0, 0, 1], [0, 1, 1]])
    )
    x = np.linspace(-0.5, 2.5, n)
    for order in (0, 1, 2):
        spline(x, order)

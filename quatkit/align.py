"""The rotation that best aligns two sets of vectors: Wahba's problem, solved by the SVD
of the weighted cross-covariance (Kabsch 1976; Markley, "Attitude determination using
vector observations and the singular value decomposition", J. Astronaut. Sci. 36, 1988),
with scipy's ``align_vectors`` rules: one infinite weight makes its pair exact, and the
sensitivity matrix (Markley's covariance estimate) on request."""

from __future__ import annotations

import math

import numpy as np

from ._dispatch import rows
from ._kernels import rotation as _kr
from ._validate import as_float, raise_nonfinite

__all__ = ["align_vectors"]

_F64 = np.dtype(np.float64)
_EMPTY_U8 = np.empty(0, np.uint8)


def _quat_of(m: np.ndarray) -> np.ndarray:
    """Unit quaternion of one orthogonal 3×3 matrix (the from_matrix kernel, unchecked)."""
    q = np.empty((1, 4), _F64)
    m3 = np.ascontiguousarray(m, _F64).reshape(1, 3, 3)
    rows(_kr.from_matrix, 1, (m3,), q, _EMPTY_U8, False, 1e-12)
    return q[0]


def _rotvec_quat(rv: np.ndarray) -> np.ndarray:
    th = float(np.linalg.norm(rv))
    k = 0.5 - th * th / 48 + th**4 / 3840 if th <= 1e-3 else math.sin(th / 2) / th
    return np.array([k * rv[0], k * rv[1], k * rv[2], math.cos(th / 2)])


def _qmul(p, q):
    px, py, pz, pw = p
    qx, qy, qz, qw = q
    return np.array([
        pw * qx + px * qw + py * qz - pz * qy,
        pw * qy - px * qz + py * qw + pz * qx,
        pw * qz + px * qy - py * qx + pz * qw,
        pw * qw - px * qx - py * qy - pz * qz,
    ])  # fmt: skip


def _matrix(q) -> np.ndarray:
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])  # fmt: skip


def _align(a, b, weights, return_sensitivity: bool, strict: bool = False):
    """``(q (4,), rssd, sensitivity or None)`` for float64 ``a``, ``b`` (scipy's rules)."""
    a2, b2 = np.atleast_2d(a), np.atleast_2d(b)
    if a2.shape[-1] != 3:
        raise ValueError(f"Expected input `a` to have shape (3,) or (N, 3), got {a.shape}")
    if b2.shape[-1] != 3:
        raise ValueError(f"Expected input `b` to have shape (3,) or (N, 3), got {b.shape}")
    if a2.shape != b2.shape:
        raise ValueError(
            "Expected inputs `a` and `b` to have same shapes, got "
            f"{a.shape} and {b.shape} respectively."
        )
    if a2.ndim > 2:
        raise ValueError(
            "Expected inputs `a` and `b` to have shape (3,) or (N, 3), got "
            f"{a.shape} and {b.shape} respectively."
        )
    n = a2.shape[0]
    if weights is None:
        w = np.ones(n)
    else:
        w = np.asarray(weights, _F64)
        if w.ndim != 1:
            raise ValueError(f"Expected `weights` to be 1 dimensional, got shape {w.shape}.")
        if n > 1 and w.shape[0] != n:
            raise ValueError(
                "Expected `weights` to have number of values equal to number of input "
                f"vectors, got {w.shape[0]} values and {n} vectors."
            )
        if (w < 0).any():
            raise ValueError("`weights` may not contain negative values")
    if strict:
        for x, name in ((a2, "a"), (b2, "b")):
            if not np.isfinite(x).all():
                raise_nonfinite(x, name)
    is_inf = np.array([True]) if n == 1 else w == np.inf
    n_inf = int(is_inf.sum())
    if n_inf > 1:
        raise ValueError("Only one infinite weight is allowed")
    if n_inf == 1:
        if return_sensitivity:
            raise ValueError(
                "Cannot return sensitivity matrix with an infinite weight or one vector pair"
            )
        q, rssd = _fixed(a2, b2, w, is_inf)
        return q, rssd, None
    bm = (w[:, None] * a2).T @ b2
    u, s, vh = np.linalg.svd(bm)
    if np.linalg.det(u @ vh) < 0:
        s[-1] = -s[-1]
        u[:, -1] = -u[:, -1]
    c = u @ vh
    # the residuals themselves, not scipy's Σ w (|a|² + |b|²) - 2 Σ s: that difference
    # cancels for a good fit (relative errors up to 8.5e-10 in rssd for vectors of norm
    # about 1 with noise 1e-3, against at most 3e-13 here); one more pass over the pairs
    r = a2 - b2 @ c.T
    rssd = np.float64(np.sqrt(np.sum(w * np.einsum("ij,ij->i", r, r))))
    sens = None
    if return_sensitivity:
        zeta = (s[0] + s[1]) * (s[1] + s[2]) * (s[2] + s[0])
        kappa = s[0] * s[1] + s[1] * s[2] + s[2] * s[0]
        sens = np.mean(w) / zeta * (kappa * np.eye(3) + bm @ bm.T)
    return _quat_of(c), rssd, sens


def _fixed(a, b, w, is_inf):
    """One pair aligned exactly (the infinite weight, or the only pair), the rest by the
    best rotation about that pair's direction."""
    i = int(np.argmax(is_inf))
    a_s, b_s, w_s = np.roll(a, -i, axis=0), np.roll(b, -i, axis=0), np.roll(w, -i)
    na, nb = np.linalg.norm(a_s[0]), np.linalg.norm(b_s[0])
    if na == 0 or nb == 0:
        raise ValueError("Cannot align zero length primary vectors")
    ap, bp = a_s[0] / na, b_s[0] / nb
    cross = np.cross(bp, ap)
    cn = np.linalg.norm(cross)
    theta = math.atan2(cn, float(ap @ bp))
    tol = 1e-3
    q_flip = np.array([0.0, 0, 0, 1])
    if math.pi - theta < tol:  # near antiparallel: flip by π first
        if cn == 0:
            j = int(np.argmin(np.abs(ap)))
            r = {0: np.array([0.0, -ap[2], ap[1]]), 1: np.array([ap[2], 0.0, -ap[0]]),
                 2: np.array([-ap[1], ap[0], 0.0])}[j]  # fmt: skip
        else:
            r = cross
        q_flip = _rotvec_quat(r / np.linalg.norm(r) * math.pi)
        theta = math.pi - theta
        cross = -cross
    t2 = theta * theta
    if abs(theta) < tol:
        rv = cross * (1 + t2 / 6 + t2 * t2 * 7 / 360)
    else:
        rv = cross * theta / math.sin(theta)
    q_pri = _qmul(_rotvec_quat(rv), q_flip)
    n = a.shape[0]
    if n == 1:
        q = q_pri
    else:
        c_sec = b_s[1:] @ _matrix(q_pri).T
        a_sec = a_s[1:]
        sin_t = np.cross(c_sec, a_sec) @ ap
        cos_t = np.einsum("ij,ij->i", c_sec, a_sec) - (c_sec @ ap) * (a_sec @ ap)
        phi = math.atan2(float(np.sum(w_s[1:] * sin_t)), float(np.sum(w_s[1:] * cos_t)))
        q = _qmul(_rotvec_quat(phi * ap), q_pri)
    wz = w.copy()
    if n > 1 or w[0] == np.inf:
        wz[is_inf] = 0
    est = b @ _matrix(q).T
    rssd = np.float64(np.sqrt(np.sum(wz @ (a - est) ** 2)))
    return q, rssd


def align_vectors(a, b, weights=None, return_sensitivity: bool = False):
    """The rotation ``q`` minimising ``Σ wᵢ |aᵢ − q bᵢ|²`` (Wahba's problem), as scipy's
    ``Rotation.align_vectors``.

    Parameters
    ----------
    a, b : array_like, shape (3,) or (N, 3)
        Vectors in the target and the source frame (finite).
    weights : array_like, shape (N,), optional
        Non-negative; one infinite weight makes its pair match exactly (the others then
        fix the rotation about it).
    return_sensitivity : bool
        Also return the 3×3 sensitivity matrix (not with an infinite weight or a single
        pair).

    Returns
    -------
    q : ndarray, shape (4,)
    rssd : float
        Root of the weighted sum of squared distances after the alignment.
    sensitivity : ndarray, shape (3, 3)
        Only with ``return_sensitivity``.

    Examples
    --------
    >>> from quatkit import rotate
    >>> q, rssd = align_vectors([[0, 1, 0], [0, 0, 1]], [[1, 0, 0], [0, 0, 1]])
    >>> np.round(rotate(q, [1.0, 0, 0]), 12), float(np.round(rssd, 12))
    (array([0., 1., 0.]), 0.0)
    """
    a64 = as_float(a, "a").astype(_F64, copy=False)
    b64 = as_float(b, "b").astype(_F64, copy=False)
    w = None if weights is None else as_float(weights, "weights").astype(_F64, copy=False)
    q, rssd, sens = _align(a64, b64, w, return_sensitivity, strict=True)
    return (q, rssd, sens) if return_sensitivity else (q, rssd)

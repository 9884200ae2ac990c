"""Euler angles with scipy's rules: lower-case ``'xyz'`` extrinsic, upper-case ``'XYZ'``
intrinsic, 1–3 axes, no axis repeated twice in a row; radians unless ``degrees=True``."""

from __future__ import annotations

import functools
import math
import re
import warnings

import numpy as np

from ._dispatch import run
from ._kernels import euler as _k
from ._pool import empty
from ._validate import as_bool, as_float, as_quat, raise_bad_quat, raise_nonfinite, shape_text

__all__ = [
    "from_euler",
    "to_euler",
    "GimbalLockWarning",
    "from_davenport",
    "to_davenport",
]

_AXIS = {"x": 0, "y": 1, "z": 2}


class GimbalLockWarning(UserWarning):
    """The middle Euler angle is at a singularity: two axes coincide and the first and
    third angles are not separately defined (the third is set to zero)."""


def _parse_seq(seq, exact3: bool) -> tuple[np.ndarray, bool]:
    """Axis indices (a read-only int64 array) and whether ``seq`` is intrinsic."""
    if not isinstance(seq, str):
        raise TypeError(
            f"Expected `seq` to be a string such as 'xyz' or 'ZYX', got {type(seq).__name__}."
        )
    if exact3 and len(seq) != 3:
        raise ValueError(f"Expected `seq` to have 3 axes, got {seq!r}.")
    return _parse_str(seq)


@functools.lru_cache(maxsize=64)
def _parse_str(seq: str) -> tuple[np.ndarray, bool]:
    if not 1 <= len(seq) <= 3:
        raise ValueError(f"Expected `seq` to be a non-empty string of up to 3 axes, got {seq!r}.")
    intrinsic = re.fullmatch(r"[XYZ]{1,3}", seq) is not None
    extrinsic = re.fullmatch(r"[xyz]{1,3}", seq) is not None
    if not (intrinsic or extrinsic):
        raise ValueError(
            "Expected `seq` to use only 'x', 'y', 'z' (extrinsic) or only 'X', 'Y', 'Z' "
            f"(intrinsic), got {seq!r}."
        )
    if any(seq[i] == seq[i + 1] for i in range(len(seq) - 1)):
        raise ValueError(f"Expected consecutive axes of `seq` to differ, got {seq!r}.")
    axes = np.array([_AXIS[c] for c in seq.lower()], np.int64)
    axes.flags.writeable = False
    return axes, intrinsic


@functools.lru_cache(maxsize=64)
def _extrinsic_order(seq: str) -> tuple[int, int, int]:
    axes, intrinsic = _parse_str(seq)
    return tuple(int(x) for x in (axes[::-1] if intrinsic else axes))


def from_euler(seq: str, angles, degrees: bool = False) -> np.ndarray:
    """Rotations from Euler angles (scipy's ``Rotation.from_euler`` rules).

    Parameters
    ----------
    seq : str
        1 to 3 axes: ``'xyz'``-style extrinsic (fixed frame) or ``'XYZ'``-style intrinsic
        (body frame); every sequence scipy accepts, e.g. ``'zyx'``, ``'ZXZ'``, ``'y'``.
    angles : array_like, shape (..., len(seq))
        For a one-axis ``seq`` the trailing axis is omitted: shape ``(...)``.
    degrees : bool

    Returns
    -------
    ndarray, shape (..., 4)

    Examples
    --------
    >>> np.round(from_euler('z', 90, degrees=True), 6)
    array([0.      , 0.      , 0.707107, 0.707107])
    >>> from_euler('XYZ', [[0, 0, 0], [0, 0, 0]]).shape
    (2, 4)
    """
    axes, intrinsic = _parse_seq(seq, exact3=False)
    degrees = as_bool(degrees, "degrees")
    a = as_float(angles, "angles")
    k = len(axes)
    if k == 1:
        a = a[..., None]
    elif a.ndim == 0 or a.shape[-1] != k:
        raise ValueError(
            f"Expected `angles` to have shape (..., {k}) for seq {seq!r}, "
            f"got {shape_text(a.shape)}."
        )
    bshape = a.shape[:-1]
    o = empty(bshape + (4,), a.dtype)
    n = o.size // 4
    if n == 0:
        return o
    scale = math.pi / 180.0 if degrees else 1.0
    rows = a.reshape(-1, k)
    kernel, result = _k.from_euler_kernel(rows, o)
    if run(kernel, n, rows, np.array(axes, np.int64), intrinsic, scale, result):
        raise_nonfinite(a, "angles")
    return o


def to_euler(q, seq: str, degrees: bool = False, *, warn: bool = True, return_gimbal: bool = False):
    """Euler angles of ``q/‖q‖`` for a 3-axis ``seq`` (scipy's ``as_euler``).

    Angles are in ``[-π, π)``; the middle one in ``[0, π]`` for symmetric sequences
    (``'zxz'``) and ``[-π/2, π/2]`` otherwise.

    Parameters
    ----------
    q : array_like, shape (..., 4)
    seq : str
        3 axes, extrinsic ``'xyz'`` or intrinsic ``'XYZ'`` style.
    degrees : bool
    warn : bool
        Emit a :class:`GimbalLockWarning` when any element is at gimbal lock (the middle
        angle within 1e-7 rad of a singular value); its third angle is then set to zero
        and the first carries the whole rotation about the merged axis.
    return_gimbal : bool
        Also return the boolean per-element gimbal-lock mask, shape ``(...)``.

    Examples
    --------
    >>> q = from_euler('xyz', [0.1, 0.2, 0.3])
    >>> np.round(to_euler(q, 'xyz'), 12)
    array([0.1, 0.2, 0.3])
    """
    axes, intrinsic = _parse_seq(seq, exact3=True)
    degrees = as_bool(degrees, "degrees")
    warn = as_bool(warn, "warn")
    return_gimbal = as_bool(return_gimbal, "return_gimbal")
    qa = as_quat(q, "q")
    i, j, k = _extrinsic_order(seq)
    bshape = qa.shape[:-1]
    o = empty(bshape + (3,), qa.dtype)
    g = empty(bshape, np.uint8)
    n = g.size
    locked = 0
    if n:
        scale = 180.0 / math.pi if degrees else 1.0
        q2 = qa.reshape(-1, 4)
        qk = q2.reshape(-1) if q2.flags.c_contiguous else q2  # flat: the loops vectorise
        bad, locked = run(
            _k.to_euler, n, qk, i, j, k, not intrinsic, scale, o.reshape(-1), g.reshape(-1)
        )
        if bad:
            raise_bad_quat(qa, "q")
    if warn and locked:
        warnings.warn(
            f"Gimbal lock detected in {locked} of {n} rotation(s): the third "
            "angle is set to zero since the angles are not uniquely determined.",
            GimbalLockWarning,
            stacklevel=2,
        )
    if return_gimbal:
        mask = g != 0
        return o, (mask[()] if mask.ndim == 0 else mask)
    return o


def _warmup(dtype: np.dtype, n: int) -> None:
    """Call both conversions once per kind of sequence (see
    :func:`quatkit.algebra._warmup`)."""
    q = np.random.default_rng(0).standard_normal((n, 4)).astype(dtype)
    for seq in ("xyz", "ZYX", "zxz"):
        from_euler(seq, to_euler(q, seq, warn=False))
    from_euler("z", q[:, 0].copy())  # fewer than three axes: the general kernel


# ---------------------------------------------------------------- Davenport angles
# Davenport angles: rotations about three arbitrary axes, each orthogonal to the next
# (Euler angles are the case of coordinate axes); as scipy's ``from_davenport`` /
# ``as_davenport``. Angles come back in ``[-π, π)``; at gimbal lock (middle angle within
# 1e-7 of its singular values) the third angle is set to zero.
_F64 = np.dtype(np.float64)


def _extrinsic(order) -> bool:
    if order in ("e", "extrinsic"):
        return True
    if order in ("i", "intrinsic"):
        return False
    raise ValueError(
        "order should be 'e'/'extrinsic' for extrinsic sequences or 'i'/'intrinsic' for "
        f"intrinsic sequences, got {order}"
    )


def _unit_axes(axes: np.ndarray, k: int | None) -> np.ndarray:
    """Normalised ``(..., k, 3)`` axes, consecutive ones orthogonal (to 1e-7)."""
    if axes.ndim == 0 or axes.shape[-1] != 3:
        raise ValueError("Axes must be vectors of length 3.")
    axes = np.atleast_2d(axes)
    num = axes.shape[-2]
    if k is not None and num != k:
        raise ValueError(f"Expected {k} axes, got {num}.")
    if not 1 <= num <= 3:
        raise ValueError(f"Expected up to 3 axes, got {num}")
    axes = axes / np.linalg.norm(axes, axis=-1, keepdims=True)
    for j in range(num - 1):
        if (np.abs(np.einsum("...i,...i->...", axes[..., j, :], axes[..., j + 1, :])) > 1e-7).any():
            raise ValueError("Consecutive axes must be orthogonal.")
    return axes


def prepare_from_davenport(axes, order, angles, degrees: bool, strict: bool = False) -> np.ndarray:
    """float64 quaternions from float64 ``axes`` and ``angles`` (scipy's rules); with
    ``strict``, non-finite angles are refused."""
    extrinsic = _extrinsic(order)
    ax = _unit_axes(axes, None)
    an = np.atleast_1d(angles)
    k = ax.shape[-2]
    try:
        bshape = np.broadcast_shapes(ax.shape[:-2], an.shape[:-1])
        ok = an.shape[-1] == k
    except ValueError:
        ok = False
    if not ok:
        raise ValueError(
            f"Expected `angles` to match number of axes, got {an.shape} angles and {ax.shape} axes."
        )
    n = int(np.prod(bshape))
    ax3 = ax.reshape(-1, k, 3) if ax.shape[:-2] in ((), bshape) else \
        np.ascontiguousarray(np.broadcast_to(ax, bshape + (k, 3))).reshape(-1, k, 3)  # fmt: skip
    an2 = np.ascontiguousarray(np.broadcast_to(an, bshape + (k,))).reshape(n, k)
    out = empty((n, 4), _F64)
    if n:
        bad = run(_k.from_davenport, n, ax3, an2, extrinsic, math.pi / 180 if degrees else 1.0, out)
        if bad and strict:
            raise_nonfinite(an2, "angles")
    return out.reshape(bshape + (4,))


def axes_terms(ax3: np.ndarray, extrinsic: bool) -> np.ndarray:
    """``(na, 15)`` per unit axes triple: n1, n2, c = n1 × n2 (after the flip), λ, the
    quaternion of λ about n2, the flip flag (scipy's ``_compute_davenport_from_quat``,
    the part that does not depend on the rotation)."""
    n1, n2, n3 = ax3[:, 0], ax3[:, 1], ax3[:, 2]
    if not extrinsic:
        n1, n3 = n3, n1
    c = np.cross(n1, n2)
    lam = np.arctan2(np.einsum("ij,ij->i", n3, c), np.einsum("ij,ij->i", n3, n1))
    flip = lam < 0
    n2 = np.where(flip[:, None], -n2, n2)
    c = np.where(flip[:, None], -c, c)
    lam = np.where(flip, -lam, lam)
    ql = np.concatenate([np.sin(lam / 2)[:, None] * n2, np.cos(lam / 2)[:, None]], axis=1)
    return np.ascontiguousarray(
        np.concatenate([n1, n2, c, lam[:, None], ql, flip[:, None].astype(_F64)], axis=1)
    )


def davenport_angles(q, axes, order, degrees: bool, strict: bool = False):
    """float64 angles ``(..., 3)`` of float64 unit ``q`` and the gimbal-locked count."""
    extrinsic = _extrinsic(order)
    if axes.ndim < 2 or axes.shape[-2] != 3:
        raise ValueError(f"Expected 3 axes, got {axes.shape[-2] if axes.ndim >= 2 else 1}.")
    ax = _unit_axes(axes, 3)
    try:
        bshape = np.broadcast_shapes(ax.shape[:-2], q.shape[:-1])
    except ValueError:
        raise ValueError(
            f"Expected `axes` to match number of rotations, got {axes.shape} axes and "
            f"{q.shape} rotations."
        ) from None
    n = int(np.prod(bshape))
    ax3 = ax.reshape(-1, 3, 3) if ax.shape[:-2] in ((), bshape) else \
        np.ascontiguousarray(np.broadcast_to(ax, bshape + (3, 3))).reshape(-1, 3, 3)  # fmt: skip
    q2 = q.reshape(-1, 4) if q.shape[:-1] == bshape else \
        np.ascontiguousarray(np.broadcast_to(q, bshape + (4,))).reshape(-1, 4)  # fmt: skip
    out = empty((n, 3), _F64)
    locked = 0
    if n:
        if strict:
            n2 = np.einsum("ij,ij->i", q2, q2)
            if not (np.isfinite(n2).all() and (n2 > 0).all()):
                raise_bad_quat(q, "q")
            q2 = q2 / np.sqrt(n2)[:, None]
        pre = axes_terms(ax3, extrinsic)
        locked = run(_k.to_davenport, n, q2, pre, extrinsic, 180 / math.pi if degrees else 1.0, out)
    return out.reshape(bshape + (3,)), locked


def from_davenport(axes, order: str, angles, degrees: bool = False) -> np.ndarray:
    """Rotations about 1 to 3 ``axes`` by ``angles``, composed in order.

    Parameters
    ----------
    axes : array_like, shape (3,) or (..., k, 3)
        Rotation axes (normalised here); each orthogonal to the next.
    order : {'e', 'extrinsic', 'i', 'intrinsic'}
        Extrinsic: every rotation about the fixed frame; intrinsic: about the moving one.
    angles : array_like, shape (..., k)
        Finite angles, radians unless ``degrees``.

    Returns
    -------
    ndarray, shape (..., 4), float64

    Examples
    --------
    >>> ex = np.eye(3)
    >>> q = from_davenport(ex, 'e', [0.1, 0.2, 0.3])
    >>> bool(np.allclose(q, from_euler('xyz', [0.1, 0.2, 0.3])))
    True
    """
    ax = as_float(axes, "axes").astype(_F64, copy=False)
    an = as_float(angles, "angles").astype(_F64, copy=False)
    if not np.isfinite(ax).all():
        raise_nonfinite(ax, "axes")
    return prepare_from_davenport(ax, order, an, degrees, strict=True)


def to_davenport(q, axes, order: str, degrees: bool = False, *, warn: bool = True) -> np.ndarray:
    """Davenport angles ``(..., 3)`` of ``q/‖q‖`` about three ``axes`` ``(..., 3, 3)``.

    The first and third angles are in ``[-π, π)``, the middle one in an interval of
    length π set by the angle between the first and third axes. ``warn`` emits a
    :class:`GimbalLockWarning` when an element is at gimbal lock.

    Examples
    --------
    >>> q = from_euler('xyz', [0.1, 0.2, 0.3])
    >>> np.round(to_davenport(q, np.eye(3), 'e'), 12)
    array([0.1, 0.2, 0.3])
    """
    qa = as_quat(q, "q").astype(_F64, copy=False)
    ax = as_float(axes, "axes").astype(_F64, copy=False)
    out, locked = davenport_angles(qa, ax, order, degrees, strict=True)
    if warn and locked:
        warnings.warn(
            f"Gimbal lock detected in {locked} rotation(s): the third angle is set to zero.",
            GimbalLockWarning,
            stacklevel=2,
        )
    return out

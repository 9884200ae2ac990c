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
from ._validate import as_bool, as_float, as_quat, raise_bad_quat, raise_nonfinite, shape_text

__all__ = ["from_euler", "to_euler", "GimbalLockWarning"]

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
    o = np.empty(bshape + (4,), a.dtype)
    n = o.size // 4
    if n == 0:
        return o
    scale = math.pi / 180.0 if degrees else 1.0
    if run(
        _k.from_euler,
        n,
        a.reshape(-1, k),
        np.array(axes, np.int64),
        intrinsic,
        scale,
        o.reshape(-1, 4),
    ):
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
    o = np.empty(bshape + (3,), qa.dtype)
    g = np.empty(bshape, np.uint8)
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

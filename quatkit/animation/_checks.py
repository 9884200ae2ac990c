"""Input checks for tracks: every error names the track and the first bad position."""

from __future__ import annotations

import numpy as np

from .._validate import as_float, check_increasing, first_bad, shape_text

__all__ = ["check_times"]


def _where(name: str) -> str:
    return f"track {name!r}"


def check_times(times, name: str, label: str | None = None) -> np.ndarray:
    """``times`` as a float64 ``(K,)`` array of finite, strictly increasing key times.

    The error names the track (or ``label``) and the first offending position.
    """
    where = label or _where(name)
    t = np.array(as_float(times, f"times of {where}"), dtype=np.float64)
    if t.ndim != 1:
        raise ValueError(
            f"Expected the key times of {where} to have shape (K,), "
            f"got {shape_text(t.shape)}."
        )
    if t.size == 0:
        raise ValueError(f"Expected {where} to have at least one key, got none.")
    check_increasing(t, "times", label=None if label else (lambda _: f" of {where}"))
    t.setflags(write=False)
    return t


def _check_values(values, k: int, width: int, name: str, what: str) -> np.ndarray:
    v = np.array(as_float(values, f"{what} of {_where(name)}"), dtype=np.float64)
    if v.ndim != 2 or v.shape[1] != width:
        raise ValueError(
            f"Expected the {what} of {_where(name)} to have shape (K, {width}), "
            f"got {shape_text(v.shape)}."
        )
    if v.shape[0] != k:
        raise ValueError(
            f"Expected {k} {what} for {_where(name)} (one per key time), got {v.shape[0]}."
        )
    bad, i = first_bad(~np.isfinite(v).all(axis=1))
    if bad:
        raise ValueError(f"{what.capitalize()} of {_where(name)} at index {i} is not finite.")
    return v


def _check_method(method, allowed: tuple, name: str) -> str:
    if not isinstance(method, str) or method not in allowed:
        raise ValueError(
            f"Expected the method of {_where(name)} to be one of {', '.join(allowed)}; "
            f"got {method!r}."
        )
    return method


def _check_name(name) -> str:
    if not isinstance(name, str) or not name:
        raise ValueError(f"Expected a track name to be a non-empty string, got {name!r}.")
    return name


def _check_tangents(tangents, method: str, k: int, width: int, name: str):
    if method != "cubicspline":
        if tangents is not None:
            raise ValueError(
                f"Tangents of {_where(name)} are only used by method 'cubicspline', "
                f"got method {method!r}."
            )
        return None
    if tangents is None:
        raise ValueError(f"Method 'cubicspline' of {_where(name)} needs tangents, got None.")
    g = np.array(as_float(tangents, f"tangents of {_where(name)}"), dtype=np.float64)
    if g.shape != (k, 2, width):
        raise ValueError(
            f"Expected the tangents of {_where(name)} to have shape ({k}, 2, {width}) "
            f"(in- and out-tangent per key), got {shape_text(g.shape)}."
        )
    bad, i = first_bad(~np.isfinite(g).all(axis=(1, 2)))
    if bad:
        raise ValueError(f"Tangents of {_where(name)} at index {i} are not finite.")
    g.setflags(write=False)
    return g

"""Baking clips to a fixed frame rate, and frame-rate conversion of sampled clips.

Frame ``i`` is at ``start + i / fps``, computed in float64 from the integer index (never by
accumulating ``1 / fps``, which drifts). All rotation tracks of a clip are sampled by one
call of :func:`quatkit.interpolate.sample_tracks`, a single batched kernel, whatever the
number of tracks. Before its first key and after its last, a track holds its end value
(as glTF specifies).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from .._validate import as_float, shape_text
from .clip import Clip, Track, TranslationTrack, _unknown, check_times

__all__ = ["frame_times", "bake", "bake_translations", "bake_clip", "resample"]

_BAKE_METHODS = ("slerp", "squad", "nlerp", "step")
# Refuse grids whose samples would not fit in memory before allocating anything.
_MAX_SAMPLES = 1 << 31


def _real(x, name: str) -> float:
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, (int, float, np.integer, np.floating)):
        raise TypeError(f"Expected `{name}` to be a real number, got {type(x).__name__}.")
    v = float(x)
    if not math.isfinite(v):
        raise ValueError(f"Expected `{name}` to be finite, got {v}.")
    return v


def frame_times(fps, start: float, end: float) -> np.ndarray:
    """Frame times ``start + i / fps`` for ``i = 0, 1, …`` while ``≤ end``.

    Parameters
    ----------
    fps : float
        Frames per second, > 0.
    start, end : float
        Seconds; ``end ≥ start``. ``end`` is included when it falls on a frame (to a
        relative 1e-9, so 0 to 1 s at 60 fps gives 61 frames).

    Returns
    -------
    ndarray, shape (frames,), float64

    Examples
    --------
    >>> frame_times(4, 0.0, 1.0)
    array([0.  , 0.25, 0.5 , 0.75, 1.  ])
    """
    f = _real(fps, "fps")
    if f <= 0:
        raise ValueError(f"Expected `fps` to be positive, got {f}.")
    s = _real(start, "start")
    e = _real(end, "end")
    if e < s:
        raise ValueError(f"Expected `end` ({e}) to be at least `start` ({s}).")
    k = (e - s) * f
    n = int(math.floor(k + 1e-9 * max(1.0, k))) + 1
    if n > _MAX_SAMPLES:
        raise ValueError(f"{s} to {e} s at {f} fps would be {n} frames; that is too many.")
    return s + np.arange(n, dtype=np.float64) / f


def _methods(clip: Clip, method) -> list:
    """The method of every rotation track after applying the ``method`` override."""
    own = [t.method for t in clip.tracks]
    if method is None:
        return own
    if isinstance(method, str):
        return [_check_override(method, "`method`")] * len(own)
    if isinstance(method, Mapping):
        out = list(own)
        index = {n: i for i, n in enumerate(clip.names)}
        for name, m in method.items():
            if name not in index:
                raise ValueError(_unknown(name, clip.names) + " It was given in `method`.")
            out[index[name]] = _check_override(m, f"`method` of track {name!r}")
        return out
    methods = list(method)
    if len(methods) != len(own):
        raise ValueError(
            f"Expected `method` to be one string, a mapping or one string per track "
            f"({len(own)}), got {len(methods)}."
        )
    return [_check_override(m, f"`method[{i}]`") for i, m in enumerate(methods)]


def _check_override(m, what: str) -> str:
    if not isinstance(m, str) or m not in _BAKE_METHODS:
        raise ValueError(f"Expected {what} to be one of {', '.join(_BAKE_METHODS)}; got {m!r}.")
    return m


# Frames x tracks of one bake, checked before the frame times are made: 2**25 float64
# quaternions are 1 GiB (100 tracks for 93 minutes at 60 fps).
_MAX_BAKED = 1 << 25


def _grid(clip: Clip, fps, start, end) -> np.ndarray:
    s = clip.start if start is None else _real(start, "start")
    e = clip.end if end is None else _real(end, "end")
    f = _real(fps, "fps")
    k = (e - s) * f
    if f > 0 and e >= s:
        width = max(1, len(clip.tracks), len(clip.translations))
        if not math.isfinite(k) or (k + 1) * width > _MAX_BAKED:
            raise ValueError(
                f"Baking {s:g} to {e:g} s at {f:g} fps for {width} track(s) would be "
                f"{(k + 1) * width:.3g} samples; at most {_MAX_BAKED} are made at once."
            )
    return frame_times(fps, s, e)


def _hermite(times, values, tangents, at):
    """glTF 2.0 cubic Hermite spline (spec, appendix C), clamped outside the keys.

    ``values (K, n)``, ``tangents (K, 2, n)`` with in-tangent ``a`` and out-tangent ``b``
    per key: ``p(s) = (2s³-3s²+1) v_k + t_d (s³-2s²+s) b_k + (-2s³+3s²) v_{k+1}
    + t_d (s³-s²) a_{k+1}`` with ``t_d = t_{k+1} - t_k`` and ``s = (t - t_k) / t_d``.
    """
    k = times.size
    out = np.empty((at.size, values.shape[1]))
    if k == 1:
        out[:] = values[0]
        return out
    i = np.clip(np.searchsorted(times, at, side="right") - 1, 0, k - 2)
    td = times[i + 1] - times[i]
    s = np.clip((at - times[i]) / td, 0.0, 1.0)[:, None]
    s2 = s * s
    s3 = s2 * s
    tdc = td[:, None]
    out[:] = (
        (2 * s3 - 3 * s2 + 1) * values[i]
        + tdc * (s3 - 2 * s2 + s) * tangents[i, 1]
        + (-2 * s3 + 3 * s2) * values[i + 1]
        + tdc * (s3 - s2) * tangents[i + 1, 0]
    )
    return out


def _sample_all(tracks: list, methods: list, at: np.ndarray) -> np.ndarray:
    """Samples ``(T, S, 4)`` of every track: one batched kernel call for all tracks that
    quatkit's samplers handle, the glTF Hermite rule for cubic-spline tracks."""
    from ..interpolate import sample_tracks

    out = np.empty((len(tracks), at.size, 4))
    cubic = [i for i, m in enumerate(methods) if m == "cubicspline"]
    plain = [i for i, m in enumerate(methods) if m != "cubicspline"]
    if plain:
        res = sample_tracks(
            [tracks[i].keys for i in plain],
            [tracks[i].times for i in plain],
            at,
            method=[methods[i] for i in plain],
            extrapolate="clamp",
        )
        if len(plain) == len(tracks):
            out = np.asarray(res, dtype=np.float64)
        else:
            out[plain] = res
    for i in cubic:
        tr = tracks[i]
        p = _hermite(tr.times, tr.keys, tr.tangents, at)
        out[i] = p / np.linalg.norm(p, axis=1, keepdims=True)
    return out


def bake(clip: Clip, fps, start=None, end=None, method=None) -> tuple[np.ndarray, np.ndarray]:
    """Sample every rotation track of ``clip`` at ``fps`` frames per second.

    Parameters
    ----------
    clip : Clip
    fps : float
        Frames per second, > 0.
    start, end : float, optional
        First and last time in seconds (default: the clip's earliest and latest key).
        Frames are ``start + i / fps`` up to ``end``.
    method : str, sequence of str or mapping, optional
        Override the tracks' own methods: one of ``'slerp'``, ``'squad'``, ``'nlerp'``,
        ``'step'`` for all tracks, one per track, or ``{track name: method}``.

    Returns
    -------
    times : ndarray, shape (frames,), float64
    samples : ndarray, shape (frames, tracks, 4), float64
        Unit quaternions (x, y, z, w), tracks in ``clip.tracks`` order. This is a
        transposed view of a track-major ``(tracks, frames, 4)`` buffer (no copy is made):
        ``samples[:, j]`` is contiguous.

    Examples
    --------
    >>> clip = Clip([Track("a", [0, 1], [[0, 0, 0, 1], [0, 0, 1, 0]])])
    >>> times, samples = bake(clip, fps=2)
    >>> times
    array([0. , 0.5, 1. ])
    >>> np.round(samples[1, 0], 6)
    array([0.      , 0.      , 0.707107, 0.707107])
    """
    if not isinstance(clip, Clip):
        raise TypeError(f"Expected `clip` to be a Clip, got {type(clip).__name__}.")
    return _bake(clip, _methods(clip, method), fps, start, end)


def _bake(clip: Clip, methods: list, fps, start, end):
    times = _grid(clip, fps, start, end)
    if times.size * max(1, len(clip.tracks)) > _MAX_SAMPLES:
        raise ValueError(
            f"Baking {len(clip.tracks)} tracks x {times.size} frames is too large "
            f"({times.size * len(clip.tracks)} samples)."
        )
    if not clip.tracks:
        return times, np.empty((times.size, 0, 4))
    # the methods travel separately: a track's keys and times are used as they are
    return times, np.swapaxes(_sample_all(clip.tracks, methods, times), 0, 1)


def bake_translations(clip: Clip, times) -> np.ndarray:
    """Sample every translation track of ``clip`` at ``times``: ``(frames, tracks, 3)``.

    Linear tracks interpolate linearly, step tracks hold the last key, cubic-spline tracks
    follow glTF's Hermite rule; all hold their end values outside their keys.

    Examples
    --------
    >>> clip = Clip([], [TranslationTrack("root", [0, 1], [[0, 0, 0], [2, 0, 0]])])
    >>> bake_translations(clip, [0.0, 0.25, 2.0])[:, 0, 0]
    array([0. , 0.5, 2. ])
    """
    at = np.asarray(as_float(times, "times"), dtype=np.float64)
    if at.ndim != 1:
        raise ValueError(f"Expected `times` to have shape (frames,), got {shape_text(at.shape)}.")
    out = np.empty((at.size, len(clip.translations), 3))
    for j, tr in enumerate(clip.translations):
        if tr.method == "linear":
            for c in range(3):
                out[:, j, c] = np.interp(at, tr.times, tr.values[:, c])
        elif tr.method == "step":
            i = np.clip(np.searchsorted(tr.times, at, side="right") - 1, 0, tr.times.size - 1)
            out[:, j] = tr.values[i]
        else:
            out[:, j] = _hermite(tr.times, tr.values, tr.tangents, at)
    return out


def bake_clip(clip: Clip, fps, start=None, end=None, method=None) -> Clip:
    """:func:`bake` returned as a :class:`Clip` whose tracks all share the frame times.

    Rotation tracks become ``'slerp'`` tracks (``'step'`` where they were sampled with
    ``'step'``); translation tracks are sampled too and become ``'linear'`` (or ``'step'``).
    The skeleton and name are kept.

    Examples
    --------
    >>> clip = Clip([Track("a", [0, 1], [[0, 0, 0, 1], [0, 0, 1, 0]], method="squad")])
    >>> baked = bake_clip(clip, fps=30)
    >>> baked.tracks[0].times.size, baked.tracks[0].method
    (31, 'slerp')
    """
    if not isinstance(clip, Clip):
        raise TypeError(f"Expected `clip` to be a Clip, got {type(clip).__name__}.")
    methods = _methods(clip, method)
    times, samples = _bake(clip, methods, fps, start, end)
    tracks = [
        Track(tr.name, times, samples[:, j], "step" if m == "step" else "slerp")
        for j, (tr, m) in enumerate(zip(clip.tracks, methods, strict=True))
    ]
    pos = bake_translations(clip, times)
    trans = [
        TranslationTrack(tr.name, times, pos[:, j], "step" if tr.method == "step" else "linear")
        for j, tr in enumerate(clip.translations)
    ]
    return Clip(tracks, trans, clip.skeleton, clip.name)


def resample(times, samples, fps, start=None, end=None, method: str = "slerp"):
    """Frame-rate conversion of a sampled clip (e.g. 120 → 30 fps or 24 → 60 fps).

    Parameters
    ----------
    times : array_like, shape (frames,)
        Strictly increasing sample times of the input.
    samples : array_like, shape (frames, tracks, 4)
    fps : float
        The new frame rate.
    start, end : float, optional
        Default: the first and last input time.
    method : {'slerp', 'squad', 'nlerp', 'step'}

    Returns
    -------
    new_times : ndarray, shape (new_frames,)
    new_samples : ndarray, shape (new_frames, tracks, 4)

    Examples
    --------
    >>> t = np.arange(5) / 120
    >>> q = np.tile([0.0, 0.0, 0.0, 1.0], (5, 2, 1))
    >>> new_t, new_q = resample(t, q, fps=30)
    >>> new_t, new_q.shape
    (array([0.        , 0.03333333]), (2, 2, 4))
    """
    from ..interpolate import sample_tracks

    t = check_times(times, "", label="`times`")
    s = np.asarray(as_float(samples, "samples"), dtype=np.float64)
    if s.ndim != 3 or s.shape[2] != 4 or s.shape[0] != t.size:
        raise ValueError(
            f"Expected `samples` to have shape ({t.size}, tracks, 4), got {shape_text(s.shape)}."
        )
    m = _check_override(method, "`method`")
    at = frame_times(
        fps, t[0] if start is None else _real(start, "start"), t[-1] if end is None else end
    )
    nt = s.shape[1]
    if nt == 0:
        return at, np.empty((at.size, 0, 4))
    if not np.isfinite(s).all():
        i = np.argwhere(~np.isfinite(s).all(axis=2))[0]
        raise ValueError(f"`samples` is not finite at frame {i[0]}, track {i[1]}.")
    keys = np.ascontiguousarray(np.swapaxes(s, 0, 1)).reshape(-1, 4)
    offsets = np.arange(nt + 1, dtype=np.int64) * t.size
    res = sample_tracks(keys, np.tile(t, nt), at, method=m, extrapolate="clamp", offsets=offsets)
    return at, np.swapaxes(np.asarray(res), 0, 1)

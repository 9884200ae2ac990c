"""Keyframed clips: named rotation tracks, optional translation tracks, a skeleton.

Every track carries its own strictly increasing key times (seconds, float64) and its own
interpolation method. Rotation keys are stored as unit float64 quaternions (x, y, z, w);
they may be given as quaternions, Euler angles (any sequence, degrees or radians) or
rotation vectors.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._validate import as_float, shape_text
from ..euler import from_euler
from ..rotation import from_rotvec
from ._checks import (
    _check_method,
    _check_name,
    _check_tangents,
    _check_values,
    _where,
    check_times,
)

__all__ = [
    "ROTATION_METHODS",
    "TRANSLATION_METHODS",
    "Track",
    "TranslationTrack",
    "Joint",
    "Clip",
    "check_times",
]

#: Interpolation methods of rotation tracks. ``cubicspline`` is glTF's Hermite spline
#: (in- and out-tangents per key), the others are quatkit's keyframe samplers.
ROTATION_METHODS = ("slerp", "squad", "nlerp", "step", "cubicspline")
#: Interpolation methods of translation tracks.
TRANSLATION_METHODS = ("linear", "step", "cubicspline")


@dataclass(frozen=True, eq=False)
class Track:
    """A named rotation track.

    Parameters
    ----------
    name : str
    times : array_like, shape (K,)
        Key times in seconds, finite and strictly increasing.
    keys : array_like, shape (K, 4)
        Rotations (x, y, z, w); normalised here (zero-norm keys are refused).
    method : {'slerp', 'squad', 'nlerp', 'step', 'cubicspline'}
    tangents : array_like, shape (K, 2, 4), optional
        In- and out-tangents per key, for ``'cubicspline'`` only (glTF's layout, in
        units of quaternion per second).

    Examples
    --------
    >>> t = Track("arm", [0.0, 1.0], [[0, 0, 0, 1], [0, 0, 1, 0]])
    >>> t.keys.shape, t.method
    ((2, 4), 'slerp')
    """

    name: str
    times: np.ndarray
    keys: np.ndarray
    method: str = "slerp"
    tangents: np.ndarray | None = None

    def __post_init__(self):
        name = _check_name(self.name)
        t = check_times(self.times, name)
        q = _check_values(self.keys, t.size, 4, name, "keys")
        n = np.sqrt(np.einsum("ij,ij->i", q, q))
        if (n == 0).any():
            i = int(np.flatnonzero(n == 0)[0])
            raise ValueError(f"Key of {_where(name)} at index {i} is a zero-norm quaternion.")
        q = q / n[:, None]
        q.setflags(write=False)
        method = _check_method(self.method, ROTATION_METHODS, name)
        g = _check_tangents(self.tangents, method, t.size, 4, name)
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "keys", q)
        object.__setattr__(self, "tangents", g)

    @classmethod
    def from_euler(
        cls, name: str, times, seq: str, angles, degrees: bool = False, method: str = "slerp"
    ) -> Track:
        """A track from Euler angles, shape ``(K, len(seq))`` (scipy's rules for ``seq``).

        Examples
        --------
        >>> t = Track.from_euler("head", [0, 1], "ZXY", [[0, 0, 0], [90, 0, 0]], degrees=True)
        >>> np.round(t.keys[1], 6)
        array([0.      , 0.      , 0.707107, 0.707107])
        """
        a = as_float(angles, f"angles of {_where(name)}")
        if len(seq) > 1 and (a.ndim != 2 or a.shape[1] != len(seq)):
            raise ValueError(
                f"Expected the angles of {_where(name)} to have shape (K, {len(seq)}) for "
                f"seq {seq!r}, got {shape_text(a.shape)}."
            )
        return cls(name, times, from_euler(seq, a, degrees=degrees), method)

    @classmethod
    def from_rotvec(
        cls, name: str, times, rotvec, degrees: bool = False, method: str = "slerp"
    ) -> Track:
        """A track from rotation vectors, shape ``(K, 3)`` (axis × angle).

        Examples
        --------
        >>> t = Track.from_rotvec("spin", [0, 1], [[0, 0, 0], [0, 0, np.pi]])
        >>> np.round(t.keys[1], 6)
        array([0., 0., 1., 0.])
        """
        v = as_float(rotvec, f"rotvec of {_where(name)}")
        if v.ndim != 2 or v.shape[1] != 3:
            raise ValueError(
                f"Expected the rotation vectors of {_where(name)} to have shape (K, 3), "
                f"got {shape_text(v.shape)}."
            )
        return cls(name, times, from_rotvec(v, degrees=degrees), method)

    def with_method(self, method: str) -> Track:
        """The same keys with another method (a cubic spline drops its tangents)."""
        return Track(self.name, self.times, self.keys, method)


@dataclass(frozen=True, eq=False)
class TranslationTrack:
    """A named translation track: positions ``(K, 3)`` at strictly increasing times.

    Examples
    --------
    >>> TranslationTrack("root", [0, 1], [[0, 0, 0], [1, 0, 0]]).method
    'linear'
    """

    name: str
    times: np.ndarray
    values: np.ndarray
    method: str = "linear"
    tangents: np.ndarray | None = None

    def __post_init__(self):
        name = _check_name(self.name)
        t = check_times(self.times, name)
        v = _check_values(self.values, t.size, 3, name, "translations")
        v.setflags(write=False)
        method = _check_method(self.method, TRANSLATION_METHODS, name)
        g = _check_tangents(self.tangents, method, t.size, 3, name)
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "values", v)
        object.__setattr__(self, "tangents", g)


@dataclass(frozen=True)
class Joint:
    """One joint of a skeleton (as BVH stores it).

    ``parent`` is the index of the parent joint in :attr:`Clip.skeleton` (-1 for a root),
    ``offset`` its rest translation from the parent, ``channels`` the BVH channel names in
    file order (e.g. ``('Xposition', 'Yposition', 'Zposition', 'Zrotation', 'Xrotation',
    'Yrotation')``), ``end_site`` the offset of an ``End Site`` child or None.
    """

    name: str
    parent: int
    offset: tuple = (0.0, 0.0, 0.0)
    channels: tuple = ()
    end_site: tuple | None = None


@dataclass(eq=False)
class Clip:
    """A set of named rotation tracks, optional translation tracks and skeleton.

    Parameters
    ----------
    tracks : list of Track
        Rotation tracks, names unique.
    translations : list of TranslationTrack
        Translation tracks; each name may or may not also name a rotation track.
    skeleton : list of Joint, optional
        Joint hierarchy (read from BVH, used when writing BVH and glTF).
    name : str

    Examples
    --------
    >>> clip = Clip.from_quaternions(["a", "b"], [[0, 1], [0, 2]],
    ...                              [[[0, 0, 0, 1], [0, 0, 1, 0]]] * 2)
    >>> clip.names, clip.start, clip.end
    (['a', 'b'], 0.0, 2.0)
    """

    tracks: list = field(default_factory=list)
    translations: list = field(default_factory=list)
    skeleton: list | None = None
    name: str = ""

    def __post_init__(self):
        self.tracks = list(self.tracks)
        self.translations = list(self.translations)
        for what, items, cls in (
            ("tracks", self.tracks, Track),
            ("translations", self.translations, TranslationTrack),
        ):
            seen = set()
            for i, tr in enumerate(items):
                if not isinstance(tr, cls):
                    raise TypeError(
                        f"Expected `{what}` to hold {cls.__name__} objects, got "
                        f"{type(tr).__name__} at index {i}."
                    )
                if tr.name in seen:
                    raise ValueError(f"Duplicate track name {tr.name!r} in `{what}`.")
                seen.add(tr.name)
        if not self.tracks and not self.translations:
            raise ValueError("Expected a clip to have at least one track, got none.")
        if self.skeleton is not None:
            self.skeleton = list(self.skeleton)

    # -- construction -------------------------------------------------------------------

    @classmethod
    def from_quaternions(cls, names, times, keys, method="slerp", name: str = "") -> Clip:
        """Tracks from per-track sequences of key times and quaternions.

        ``times[i]`` has shape ``(K_i,)``, ``keys[i]`` shape ``(K_i, 4)``; ``method`` is one
        string or one per track.
        """
        names, methods = _names_methods(names, method, len(times), len(keys))
        items = zip(names, times, keys, methods, strict=True)
        return cls([Track(n, t, q, m) for n, t, q, m in items], name=name)

    @classmethod
    def from_euler(
        cls, names, times, seq: str, angles, degrees: bool = False, method="slerp", name=""
    ) -> Clip:
        """Tracks from per-track Euler angles ``angles[i]`` of shape ``(K_i, len(seq))``."""
        names, methods = _names_methods(names, method, len(times), len(angles))
        tracks = [
            Track.from_euler(n, t, seq, a, degrees, m)
            for n, t, a, m in zip(names, times, angles, methods, strict=True)
        ]
        return cls(tracks, name=name)

    @classmethod
    def from_rotvec(
        cls, names, times, rotvecs, degrees: bool = False, method="slerp", name=""
    ) -> Clip:
        """Tracks from per-track rotation vectors ``rotvecs[i]`` of shape ``(K_i, 3)``."""
        names, methods = _names_methods(names, method, len(times), len(rotvecs))
        tracks = [
            Track.from_rotvec(n, t, v, degrees, m)
            for n, t, v, m in zip(names, times, rotvecs, methods, strict=True)
        ]
        return cls(tracks, name=name)

    @classmethod
    def from_samples(
        cls, names, times, samples, method: str = "slerp", translations=None, name: str = ""
    ) -> Clip:
        """A clip whose tracks all share the frame times ``(F,)`` of ``samples (F, T, 4)``.

        ``translations`` is an optional ``(F, T, 3)`` array (one translation track per
        rotation track) or a dict ``{name: (F, 3)}``.
        """
        s = as_float(samples, "samples")
        if s.ndim != 3 or s.shape[2] != 4:
            raise ValueError(
                f"Expected `samples` to have shape (frames, tracks, 4), got {shape_text(s.shape)}."
            )
        names = list(names)
        if len(names) != s.shape[1]:
            raise ValueError(
                f"Expected {s.shape[1]} track names (one per column of `samples`), "
                f"got {len(names)}."
            )
        tracks = [Track(n, times, s[:, i], method) for i, n in enumerate(names)]
        tmethod = "step" if method == "step" else "linear"
        trans = []
        if isinstance(translations, dict):
            trans = [TranslationTrack(n, times, v, tmethod) for n, v in translations.items()]
        elif translations is not None:
            p = as_float(translations, "translations")
            if p.shape != s.shape[:2] + (3,):
                raise ValueError(
                    f"Expected `translations` to have shape {shape_text(s.shape[:2] + (3,))}, "
                    f"got {shape_text(p.shape)}."
                )
            trans = [TranslationTrack(n, times, p[:, i], tmethod) for i, n in enumerate(names)]
        return cls(tracks, trans, name=name)

    # -- queries ------------------------------------------------------------------------

    @property
    def names(self) -> list:
        """Names of the rotation tracks, in order."""
        return [t.name for t in self.tracks]

    @property
    def start(self) -> float:
        """Earliest key time over all tracks."""
        return float(min(t.times[0] for t in self._all()))

    @property
    def end(self) -> float:
        """Latest key time over all tracks."""
        return float(max(t.times[-1] for t in self._all()))

    def _all(self):
        return list(self.tracks) + list(self.translations)

    def track(self, name: str) -> Track:
        """The rotation track called ``name`` (a ValueError names the known tracks)."""
        for t in self.tracks:
            if t.name == name:
                return t
        raise ValueError(_unknown(name, self.names))

    def translation(self, name: str) -> TranslationTrack | None:
        """The translation track called ``name``, or None."""
        for t in self.translations:
            if t.name == name:
                return t
        return None

    def select(self, names) -> Clip:
        """A clip with only the named tracks (rotation and translation), in that order."""
        names = [names] if isinstance(names, str) else list(names)
        known = set(self.names) | {t.name for t in self.translations}
        for n in names:
            if n not in known:
                raise ValueError(_unknown(n, sorted(known)))
        tracks = [t for n in names for t in self.tracks if t.name == n]
        trans = [t for n in names for t in self.translations if t.name == n]
        return Clip(tracks, trans, self.skeleton, self.name)

    def shared_times(self) -> np.ndarray | None:
        """The common key times when every track has identical times, else None."""
        items = self._all()
        t0 = items[0].times
        for tr in items[1:]:
            if tr.times is not t0 and not np.array_equal(tr.times, t0):
                return None
        return t0

    def __repr__(self) -> str:
        return (
            f"Clip({self.name!r}, {len(self.tracks)} rotation track(s), "
            f"{len(self.translations)} translation track(s), {self.start:g}..{self.end:g} s)"
        )


def _unknown(name, known) -> str:
    shown = ", ".join(repr(k) for k in list(known)[:8])
    more = ", ..." if len(known) > 8 else ""
    return f"Unknown track name {name!r} (tracks: {shown}{more})."


def _names_methods(names, method, nt: int, nk: int):
    names = list(names)
    if not (len(names) == nt == nk):
        raise ValueError(
            f"Expected as many track names as time and key arrays, got {len(names)} names, "
            f"{nt} time arrays and {nk} key arrays."
        )
    if isinstance(method, str):
        return names, [method] * len(names)
    methods = list(method)
    if len(methods) != len(names):
        raise ValueError(
            f"Expected `method` to be one string or one per track ({len(names)}), "
            f"got {len(methods)}."
        )
    return names, methods

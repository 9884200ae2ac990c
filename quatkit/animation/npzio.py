"""Clips as NumPy ``.npz`` archives (no pickles: every entry is a plain array).

Entries (``T`` rotation tracks):

``format``, ``version``, ``name``
    ``'quatkit.clip'``, 1, the clip name.
``names``, ``methods``
    ``(T,)`` strings.
``times``, ``samples``
    when every rotation track has the same key times (a baked clip): ``(F,)`` and
    ``(F, T, 4)`` quaternions (x, y, z, w);
``key_offsets``, ``key_times``, ``keys``, ``tangents``
    otherwise, packed: track ``i`` owns rows ``key_offsets[i]:key_offsets[i + 1]`` of
    ``key_times (N,)`` and ``keys (N, 4)``; ``tangents (N, 2, 4)`` is present when a
    track is a cubic spline.
``translation_names``, ``translation_methods``, ``translation_offsets``,
``translation_times``, ``translation_values`` (and ``translation_tangents``)
    the translation tracks, packed the same way.
``joint_names``, ``joint_parents``, ``joint_offsets``, ``joint_channels``,
``joint_end_sites``
    the skeleton, when there is one (channels space-separated; end sites NaN when absent).
"""

from __future__ import annotations

import numpy as np

from .._files import read_npz_arrays
from ._io import atomic_open, error, reading
from .clip import Clip, Joint, Track, TranslationTrack

__all__ = ["read_npz", "write_npz"]


def _pack(items, values_attr: str, prefix: str, out: dict) -> None:
    out[prefix + "names"] = np.array([t.name for t in items], dtype=str)
    out[prefix + "methods"] = np.array([t.method for t in items], dtype=str)
    lens = [t.times.size for t in items]
    out[prefix + "offsets" if prefix else "key_offsets"] = np.concatenate([[0], np.cumsum(lens)])
    width = 4 if values_attr == "keys" else 3
    tkey, vkey, gkey = (
        ("key_times", "keys", "tangents") if not prefix
        else (prefix + "times", prefix + "values", prefix + "tangents")
    )
    out[tkey] = np.concatenate([t.times for t in items]) if items else np.empty(0)
    out[vkey] = (
        np.concatenate([getattr(t, values_attr) for t in items]) if items
        else np.empty((0, width))
    )
    if any(t.tangents is not None for t in items):
        out[gkey] = np.concatenate([
            t.tangents if t.tangents is not None else np.zeros((t.times.size, 2, width))
            for t in items
        ])


def write_npz(path, clip: Clip) -> None:
    """Write ``clip`` as an ``.npz`` archive (see the module docstring for the entries).

    Examples
    --------
    >>> import tempfile, os
    >>> from quatkit.animation import Clip, Track, bake_clip
    >>> clip = bake_clip(Clip([Track("a", [0, 1], [[0, 0, 0, 1], [0, 0, 1, 0]])]), fps=10)
    >>> p = os.path.join(tempfile.mkdtemp(), "a.npz")
    >>> write_npz(p, clip)
    >>> np.load(p)["samples"].shape
    (11, 1, 4)
    """
    out: dict = {
        "format": np.array("quatkit.clip"),
        "version": np.array(1),
        "name": np.array(clip.name),
    }
    shared = clip.tracks[0].times if clip.tracks else None
    if shared is not None and all(
        t.tangents is None and np.array_equal(t.times, shared) for t in clip.tracks
    ):
        out["names"] = np.array(clip.names, dtype=str)
        out["methods"] = np.array([t.method for t in clip.tracks], dtype=str)
        out["times"] = shared
        out["samples"] = np.stack([t.keys for t in clip.tracks], axis=1)
    else:
        _pack(clip.tracks, "keys", "", out)
    if clip.translations:
        _pack(clip.translations, "values", "translation_", out)
    if clip.skeleton is not None:
        sk = clip.skeleton
        out["joint_names"] = np.array([j.name for j in sk], dtype=str)
        out["joint_parents"] = np.array([j.parent for j in sk], dtype=np.int64)
        out["joint_offsets"] = np.array([j.offset for j in sk], dtype=np.float64).reshape(-1, 3)
        out["joint_channels"] = np.array([" ".join(j.channels) for j in sk], dtype=str)
        out["joint_end_sites"] = np.array(
            [j.end_site if j.end_site is not None else (np.nan,) * 3 for j in sk], np.float64
        ).reshape(-1, 3)
    with atomic_open(path, "wb") as f:
        np.savez(f, **out)


def _need(path, z, key: str):
    if key not in z:
        raise error(path, f"missing entry {key!r}.")
    return z[key]


def _unpack(path, z, prefix: str, cls, width: int) -> list:
    names = _need(path, z, prefix + "names")
    methods = _need(path, z, prefix + "methods")
    okey = prefix + "offsets" if prefix else "key_offsets"
    tkey, vkey, gkey = (
        ("key_times", "keys", "tangents") if not prefix
        else (prefix + "times", prefix + "values", prefix + "tangents")
    )
    off = _need(path, z, okey).astype(np.int64)
    times, values = _need(path, z, tkey), _need(path, z, vkey)
    tang = z[gkey] if gkey in z else None
    n = times.shape[0]
    if (
        off.shape != (names.size + 1,) or methods.shape != names.shape or off[0] != 0
        or (np.diff(off) < 1).any() or off[-1] != n or values.shape != (n, width)
        or (tang is not None and tang.shape != (n, 2, width))
    ):
        raise error(path, f"entries {okey!r}, {tkey!r} and {vkey!r} do not fit together.")
    out = []
    for i, name in enumerate(names.tolist()):
        a, b = off[i], off[i + 1]
        g = tang[a:b] if tang is not None and methods[i] == "cubicspline" else None
        with reading(path, f"{prefix or ''}track {i}"):
            out.append(cls(name, times[a:b], values[a:b], str(methods[i]), g))
    return out


_TEXT = ("format", "name", "names", "methods", "translation_names", "translation_methods",
         "joint_names", "joint_channels")  # fmt: skip


def _check_kinds(path, z: dict) -> None:
    """Text entries hold strings, every other entry real numbers (before any is used)."""
    for key, a in z.items():
        want = "U" if key in _TEXT else "iuf"
        if a.dtype.kind not in want or a.dtype.names is not None:
            what = "strings" if want == "U" else "numbers"
            raise error(path, f"entry {key!r} holds {a.dtype}, expected {what}.")
        if key in ("format", "name", "version") and a.size != 1:
            raise error(path, f"entry {key!r} holds {a.size} values, expected one.")


def read_npz(path) -> Clip:
    """Read a clip written by :func:`write_npz`."""
    try:
        z = read_npz_arrays(path, "archive")
    except ValueError as exc:
        raise error(path, f"not a valid .npz archive ({exc}).") from None
    _check_kinds(path, z)
    if "format" not in z or str(z["format"]) != "quatkit.clip":
        raise error(path, "not a quatkit clip archive (entry 'format' is missing or wrong).")
    if int(_need(path, z, "version")) > 1:
        raise error(path, f"archive version {int(z['version'])} is newer than supported (1).")
    if "samples" in z:
        names = _need(path, z, "names").tolist()
        methods = _need(path, z, "methods").tolist()
        times, s = _need(path, z, "times"), z["samples"]
        if s.ndim != 3 or s.shape != (times.size, len(names), 4) or len(methods) != len(names):
            raise error(path, f"entry 'samples' has shape {s.shape}, which does not fit "
                        f"{times.size} times and {len(names)} names.")
        tracks = []
        for i, (n, m) in enumerate(zip(names, methods, strict=True)):
            with reading(path, f"track {i}"):
                tracks.append(Track(n, times, s[:, i], m))
    elif "names" in z:
        tracks = _unpack(path, z, "", Track, 4)
    else:
        tracks = []
    trans = (
        _unpack(path, z, "translation_", TranslationTrack, 3)
        if "translation_names" in z else []
    )
    skeleton = None
    if "joint_names" in z:
        from .bvh import check_channels

        jn = z["joint_names"].tolist()
        par = _need(path, z, "joint_parents")
        offs = _need(path, z, "joint_offsets")
        chans = _need(path, z, "joint_channels").tolist()
        ends = _need(path, z, "joint_end_sites")
        if par.shape != (len(jn),) or offs.shape != (len(jn), 3) or ends.shape != offs.shape:
            raise error(path, "skeleton entries do not fit together.")
        skeleton = []
        for i, name in enumerate(jn):
            if not -1 <= par[i] < i:
                msg = f"joint {i} ({name!r}) has parent {par[i]}, not an earlier joint."
                raise error(path, msg)
            with reading(path, f"joint {i}"):
                ch = tuple(check_channels(chans[i].split(), f"joint {name!r}"))
            end = None if np.isnan(ends[i]).any() else tuple(map(float, ends[i]))
            skeleton.append(Joint(name, int(par[i]), tuple(map(float, offs[i])), ch, end))
    with reading(path):
        return Clip(tracks, trans, skeleton, str(z["name"]) if "name" in z else "")

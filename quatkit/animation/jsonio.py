"""The quatkit JSON keyframe format (schema version 1).

A UTF-8 JSON object::

    {
      "format": "quatkit.clip",          required, exactly this string
      "version": 1,                      required; readers refuse newer versions
      "name": "walk",                    optional clip name
      "tracks": [                        rotation tracks (may be empty if translations exist)
        {
          "name": "Hips",                required, unique among tracks
          "method": "slerp",             slerp | squad | nlerp | step | cubicspline
                                         (default slerp)
          "times": [0.0, 0.5, 1.0],      seconds, finite, strictly increasing
          -- exactly one of the three key forms:
          "quaternions": [[x, y, z, w], ...],                     one per time
          "euler": {"seq": "ZXY", "degrees": true, "angles": [[a, b, c], ...]},
          "rotvec": {"degrees": false, "values": [[x, y, z], ...]},
          "tangents": [[[in x, y, z, w], [out x, y, z, w]], ...]  cubicspline only
        }
      ],
      "translations": [                  optional translation tracks
        {"name": "Hips", "method": "linear",   linear | step | cubicspline
         "times": [...], "values": [[x, y, z], ...], "tangents": [...]}
      ],
      "skeleton": [                      optional joint hierarchy (parents first)
        {"name": "Hips", "parent": -1, "offset": [0, 0, 0],
         "channels": ["Xposition", ..., "Yrotation"], "end_site": null}
      ]
    }

``euler`` follows scipy's rules (``'XYZ'`` intrinsic, ``'xyz'`` extrinsic, 1 to 3 axes).
Quaternions are (x, y, z, w) and are normalised on reading. Unknown keys are refused, so a
misspelt key is an error rather than silently ignored. quatkit writes quaternions.
"""

from __future__ import annotations

import json

import numpy as np

from ._io import atomic_open, error, reading
from ._json import loads
from .clip import Clip, Joint, Track, TranslationTrack

__all__ = ["read_json", "write_json", "FORMAT", "VERSION"]

FORMAT = "quatkit.clip"
VERSION = 1

_TOP = {"format", "version", "name", "tracks", "translations", "skeleton"}
_TRACK = {"name", "method", "times", "quaternions", "euler", "rotvec", "tangents"}
_TRANS = {"name", "method", "times", "values", "tangents"}
_JOINT = {"name", "parent", "offset", "channels", "end_site"}


def _keys(path, obj, allowed: set, where: str):
    if not isinstance(obj, dict):
        raise error(path, f"{where}: expected an object, got {type(obj).__name__}.")
    extra = sorted(set(obj) - allowed)
    if extra:
        known = ", ".join(sorted(allowed))
        raise error(path, f"{where}: unknown key {extra[0]!r} (allowed: {known}).")


def _list(path, doc, key: str, required: bool = False) -> list:
    v = doc.get(key)
    if v is None:
        if required:
            raise error(path, f"missing key {key!r}.")
        return []
    if not isinstance(v, list):
        raise error(path, f"{key!r}: expected a list, got {type(v).__name__}.")
    return v


def _track(path, i: int, d) -> Track:
    where = f"tracks[{i}]"
    _keys(path, d, _TRACK, where)
    name = d.get("name")
    if name is not None:
        where = f"tracks[{i}] ({name!r})"
    forms = [k for k in ("quaternions", "euler", "rotvec") if k in d]
    if len(forms) != 1:
        raise error(
            path, f"{where}: expected exactly one of 'quaternions', 'euler', 'rotvec', "
            f"got {len(forms)}."
        )
    method = d.get("method", "slerp")
    with reading(path, where):
        if "times" not in d:
            raise ValueError("missing key 'times'.")
        times = np.array(d["times"], dtype=np.float64)
        form = forms[0]
        if form == "quaternions":
            keys = np.array(d["quaternions"], dtype=np.float64)
            return Track(name, times, keys, method, d.get("tangents"))
        sub = d[form]
        allowed = {"seq", "degrees", "angles"} if form == "euler" else {"degrees", "values"}
        _keys(path, sub, allowed, f"{where}: {form!r}")
        degrees = sub.get("degrees", False)
        if not isinstance(degrees, bool):
            raise ValueError(f"{form!r}: 'degrees' must be true or false, got {degrees!r}.")
        if form == "euler":
            if "angles" not in sub or "seq" not in sub:
                raise ValueError("'euler' needs 'seq' and 'angles'.")
            return Track.from_euler(name, times, sub["seq"], sub["angles"], degrees, method)
        if "values" not in sub:
            raise ValueError("'rotvec' needs 'values'.")
        return Track.from_rotvec(name, times, sub["values"], degrees, method)


def _translation(path, i: int, d) -> TranslationTrack:
    where = f"translations[{i}]"
    _keys(path, d, _TRANS, where)
    if "name" in d:
        where += f" ({d['name']!r})"
    with reading(path, where):
        for k in ("times", "values"):
            if k not in d:
                raise ValueError(f"missing key {k!r}.")
        return TranslationTrack(
            d.get("name"),
            np.array(d["times"], dtype=np.float64),
            np.array(d["values"], dtype=np.float64),
            d.get("method", "linear"),
            d.get("tangents"),
        )


def _joint(path, i: int, d, count: int) -> Joint:
    where = f"skeleton[{i}]"
    _keys(path, d, _JOINT, where)
    name = d.get("name")
    parent = d.get("parent", -1)
    if not isinstance(name, str) or not name:
        raise error(path, f"{where}: expected a non-empty 'name', got {name!r}.")
    if not isinstance(parent, int) or isinstance(parent, bool) or not -1 <= parent < i:
        raise error(
            path, f"{where} ({name!r}): 'parent' must be -1 or the index of an earlier "
            f"joint, got {parent!r}."
        )
    with reading(path, f"{where} ({name!r})"):
        offset = tuple(float(x) for x in np.array(d.get("offset", [0, 0, 0]), float).reshape(3))
        end = d.get("end_site")
        end = None if end is None else tuple(float(x) for x in np.array(end, float).reshape(3))
    from .bvh import check_channels

    with reading(path, f"{where} ({name!r})"):
        channels = tuple(check_channels(d.get("channels", []), "joint"))
    return Joint(name, parent, offset, channels, end)


def read_json(path) -> Clip:
    """Read a clip from the quatkit JSON keyframe format (see the module docstring).

    Examples
    --------
    >>> import tempfile, os
    >>> clip = Clip([Track("a", [0, 1], [[0, 0, 0, 1], [0, 0, 1, 0]])])
    >>> p = os.path.join(tempfile.mkdtemp(), "clip.json")
    >>> write_json(p, clip)
    >>> read_json(p).names
    ['a']
    """
    with open(path, "rb") as f:
        doc = loads(path, f.read())
    if not isinstance(doc, dict):
        raise error(path, f"expected a JSON object at the top, got {type(doc).__name__}.")
    if doc.get("format") != FORMAT:
        raise error(path, f"expected 'format': {FORMAT!r}, got {doc.get('format')!r}.")
    version = doc.get("version")
    if not isinstance(version, int) or isinstance(version, bool) or version < 1:
        raise error(path, f"expected 'version' to be a positive integer, got {version!r}.")
    if version > VERSION:
        raise error(path, f"schema version {version} is newer than this quatkit reads ({VERSION}).")
    _keys(path, doc, _TOP, "top level")
    name = doc.get("name", "")
    if not isinstance(name, str):
        raise error(path, f"'name' must be a string, got {type(name).__name__}.")
    tracks = [_track(path, i, d) for i, d in enumerate(_list(path, doc, "tracks"))]
    trans = [_translation(path, i, d) for i, d in enumerate(_list(path, doc, "translations"))]
    skel = doc.get("skeleton")
    joints = None
    if skel is not None:
        items = _list(path, doc, "skeleton")
        joints = [_joint(path, i, d, len(items)) for i, d in enumerate(items)]
    with reading(path):
        return Clip(tracks, trans, joints, name)


def _rows(a: np.ndarray) -> list:
    return a.tolist()


def write_json(path, clip: Clip, indent: int | None = None) -> None:
    """Write ``clip`` in the quatkit JSON keyframe format (quaternion keys).

    Floats are written with Python's shortest round-trip representation, so reading the
    file back gives the same float64 values. The file is written to a temporary name and
    moved into place, so a failure never leaves a partial file.
    """
    doc: dict = {"format": FORMAT, "version": VERSION}
    if clip.name:
        doc["name"] = clip.name
    doc["tracks"] = []
    for t in clip.tracks:
        d = {"name": t.name, "method": t.method, "times": _rows(t.times)}
        d["quaternions"] = _rows(t.keys)
        if t.tangents is not None:
            d["tangents"] = _rows(t.tangents)
        doc["tracks"].append(d)
    if clip.translations:
        doc["translations"] = []
        for t in clip.translations:
            d = {"name": t.name, "method": t.method, "times": _rows(t.times)}
            d["values"] = _rows(t.values)
            if t.tangents is not None:
                d["tangents"] = _rows(t.tangents)
            doc["translations"].append(d)
    if clip.skeleton is not None:
        doc["skeleton"] = [
            {
                "name": j.name,
                "parent": j.parent,
                "offset": list(j.offset),
                "channels": list(j.channels),
                "end_site": None if j.end_site is None else list(j.end_site),
            }
            for j in clip.skeleton
        ]
    with atomic_open(path, "w", encoding="utf-8") as f:
        json.dump(doc, f, indent=indent, allow_nan=False)
        f.write("\n")

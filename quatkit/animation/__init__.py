"""Keyframed rotation tracks, baking to a fixed frame rate, and animation files.

A :class:`Clip` holds named rotation tracks (:class:`Track`, each with its own key times
and method: slerp, squad, nlerp, step or glTF's cubic spline), optional translation
tracks and skeleton. :func:`bake` samples all tracks at ``start + i / fps`` in one batched
kernel call; :func:`resample` converts the frame rate of sampled data. Files: quatkit's
JSON schema, CSV, BVH, glTF 2.0 (``.gltf`` / ``.glb``) and ``.npz``, through
:func:`load` and :func:`save` (format from the extension) or the per-format functions.
"""

from __future__ import annotations

import importlib
import os
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # at run time each name loads on first use (``__getattr__`` below)
    from ._io import ClipFileError as ClipFileError
    from .bake import bake as bake
    from .bake import bake_clip as bake_clip
    from .bake import bake_translations as bake_translations
    from .bake import frame_times as frame_times
    from .bake import resample as resample
    from .bvh import read_bvh as read_bvh
    from .bvh import write_bvh as write_bvh
    from .clip import Clip as Clip
    from .clip import Joint as Joint
    from .clip import Track as Track
    from .clip import TranslationTrack as TranslationTrack
    from .csvio import read_csv as read_csv
    from .csvio import write_csv as write_csv
    from .gltf import read_gltf as read_gltf
    from .gltf import write_gltf as write_gltf
    from .jsonio import read_json as read_json
    from .jsonio import write_json as write_json
    from .npzio import read_npz as read_npz
    from .npzio import write_npz as write_npz

__all__ = [
    "Clip",
    "Track",
    "TranslationTrack",
    "Joint",
    "ClipFileError",
    "bake",
    "bake_clip",
    "bake_translations",
    "frame_times",
    "resample",
    "load",
    "save",
    "infer_format",
    "FORMATS",
    "read_json",
    "write_json",
    "read_csv",
    "write_csv",
    "read_bvh",
    "write_bvh",
    "read_gltf",
    "write_gltf",
    "read_npz",
    "write_npz",
]

#: Format names by file extension.
FORMATS = {
    ".json": "json",
    ".csv": "csv",
    ".bvh": "bvh",
    ".gltf": "gltf",
    ".glb": "glb",
    ".npz": "npz",
}


def infer_format(path, format: str | None = None) -> str:
    """The format name for ``path``: ``format`` if given, else from the extension.

    Examples
    --------
    >>> infer_format("walk.BVH")
    'bvh'
    """
    names = sorted(set(FORMATS.values()))
    if format is not None:
        f = str(format).lower().lstrip(".")
        if f not in names:
            raise ValueError(f"Unknown format {format!r} (known: {', '.join(names)}).")
        return f
    ext = os.path.splitext(os.fspath(path))[1].lower()
    if ext not in FORMATS:
        raise ValueError(
            f"Cannot tell the format of {os.fspath(path)!r} from its extension {ext!r} "
            f"(known: {', '.join(FORMATS)}); pass a format."
        )
    return FORMATS[ext]


def load(path, format: str | None = None, method: str = "slerp") -> Clip:
    """Read a clip from any supported file.

    Parameters
    ----------
    path : str or PathLike
    format : {'json', 'csv', 'bvh', 'gltf', 'glb', 'npz'}, optional
        Default: from the extension.
    method : str
        Method given to the tracks of formats that do not store one (CSV, BVH).

    Examples
    --------
    >>> import tempfile
    >>> from quatkit.animation import Clip, Track
    >>> p = os.path.join(tempfile.mkdtemp(), "c.json")
    >>> save(p, Clip([Track("a", [0, 1], [[0, 0, 0, 1], [0, 0, 1, 0]])]))
    >>> load(p).names
    ['a']
    """
    from . import read_bvh, read_csv, read_gltf, read_json, read_npz

    fmt = infer_format(path, format)
    if fmt == "json":
        return read_json(path)
    if fmt == "csv":
        return read_csv(path, method=method)
    if fmt == "bvh":
        return read_bvh(path, method=method)
    if fmt in ("gltf", "glb"):
        return read_gltf(path)
    return read_npz(path)


def save(path, clip: Clip, format: str | None = None, fps=None) -> None:
    """Write ``clip`` to a file in any supported format (written atomically).

    ``fps`` is used by BVH, which stores evenly spaced frames (needed unless the clip's
    tracks already share such frame times).
    """
    from . import Clip, write_bvh, write_csv, write_gltf, write_json, write_npz

    if not isinstance(clip, Clip):
        raise TypeError(f"Expected `clip` to be a Clip, got {type(clip).__name__}.")
    fmt = infer_format(path, format)
    if fmt == "json":
        write_json(path, clip)
    elif fmt == "csv":
        write_csv(path, clip)
    elif fmt == "bvh":
        write_bvh(path, clip, fps=fps)
    elif fmt in ("gltf", "glb"):
        write_gltf(path, clip, binary=fmt == "glb")
    else:
        write_npz(path, clip)


# Importing the package (``quatkit bake --help`` does) loads neither NumPy nor numba;
# each public name is imported from its module on first access.
_LAZY = {
    "ClipFileError": "._io",
    "bake": ".bake",
    "bake_clip": ".bake",
    "bake_translations": ".bake",
    "frame_times": ".bake",
    "resample": ".bake",
    "read_bvh": ".bvh",
    "write_bvh": ".bvh",
    "Clip": ".clip",
    "Joint": ".clip",
    "Track": ".clip",
    "TranslationTrack": ".clip",
    "read_csv": ".csvio",
    "write_csv": ".csvio",
    "read_gltf": ".gltf",
    "write_gltf": ".gltf",
    "read_json": ".jsonio",
    "write_json": ".jsonio",
    "read_npz": ".npzio",
    "write_npz": ".npzio",
}


def __getattr__(name: str):
    if name not in _LAZY:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(_LAZY[name], __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))

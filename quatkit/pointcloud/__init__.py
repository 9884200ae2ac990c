"""Point clouds at scale: rotate (and translate) clouds from memory or from files of any
size, keeping everything else the file carried.

In memory: :func:`transform_points`, :func:`transform_normals`, :func:`centroid`.
Files: :func:`rotate_file` streams ``.npy``, ``.npz``, ``.csv``/``.xyz``/``.txt``,
``.ply`` (ASCII and binary, every property and element kept) and ``.las``/``.laz``
(optional ``laspy``) in bounded memory; :func:`read_points` loads the positions of any of
them. :func:`sample_path` is a small PLY to try things on. The same transforms on dask
arrays are in :mod:`quatkit.dask`.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # at run time each name loads on first use (``__getattr__`` below)
    from ._io import read_points as read_points
    from ._sample import make_sample as make_sample
    from ._sample import sample_path as sample_path
    from ._stream import RotateSummary as RotateSummary
    from ._stream import rotate_file as rotate_file
    from ._transform import DEFAULT_CHUNK as DEFAULT_CHUNK
    from ._transform import centroid as centroid
    from ._transform import transform_normals as transform_normals
    from ._transform import transform_points as transform_points

__all__ = [
    "transform_points",
    "transform_normals",
    "centroid",
    "rotate_file",
    "RotateSummary",
    "read_points",
    "sample_path",
    "make_sample",
    "DEFAULT_CHUNK",
]


def _warmup(dtype, n: int) -> None:
    """Compile the kernels the point-cloud paths use (called by ``quatkit warmup``)."""
    import numpy as np

    from ._transform import make_plan

    plan = make_plan([0.0, 0.0, 0.0, 1.0], translate=[1.0, 2.0, 3.0], about=[1.0, 1.0, 1.0])
    p = np.ones((n, 3), dtype)
    for parallel in (False, True):
        plan.points(p, np.empty_like(p), parallel=parallel)
        plan.points(p, p, parallel=parallel)
        plan.normals(p, np.empty_like(p), parallel=parallel)


# Importing the package (``quatkit rotate --help`` does) loads neither NumPy nor numba;
# each public name is imported from its module on first access.
_LAZY = {
    "read_points": "._io", "make_sample": "._sample", "sample_path": "._sample",
    "RotateSummary": "._stream", "rotate_file": "._stream", "DEFAULT_CHUNK": "._transform",
    "centroid": "._transform", "transform_normals": "._transform",
    "transform_points": "._transform",
}  # fmt: skip


def __getattr__(name: str):
    if name not in _LAZY:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(_LAZY[name], __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))

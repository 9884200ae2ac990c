"""Loading a whole cloud into memory (for clouds that fit)."""

from __future__ import annotations

import os

import numpy as np

from .._validate import as_bool
from ._files import format_of
from ._stream import _open_source


def read_points(path, normals: bool = False):
    """Positions (and optionally normals) of a point-cloud file, in memory.

    Parameters
    ----------
    path : str or os.PathLike
        Any format :func:`rotate_file` reads.
    normals : bool
        Also return the normals (None when the file has none).

    Returns
    -------
    points : ndarray, shape (n, 3)
        In the file's float type (integers become float64).
    normals : ndarray, shape (n, 3) or None
        Only when ``normals=True``.

    Examples
    --------
    >>> from quatkit.pointcloud import sample_path
    >>> pts = read_points(sample_path())
    >>> pts.shape
    (2000, 3)
    """
    normals = as_bool(normals, "normals")
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise FileNotFoundError(f"Input file {path!r} does not exist.")
    with _open_source(format_of(path, "input"), path) as src:
        pts, nrm = [], []
        for b in src.blocks(1 << 20):
            if b.points is not None:
                pts.append(np.array(b.points, src.coord_dtype))
                if b.normals is not None:
                    nrm.append(np.array(b.normals))
            elif b.normals is not None:
                nrm.append(np.array(b.normals))
        p = np.concatenate(pts) if pts else np.empty((0, 3), src.coord_dtype)
    if not normals:
        return p
    return p, (np.concatenate(nrm) if nrm else None)

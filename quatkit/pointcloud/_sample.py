"""A small generated point cloud to try ``quatkit rotate`` on.

``quatkit/data/sample_cloud.ply`` is the output of :func:`make_sample` with its defaults
(a test checks it byte for byte): 2000 points on a torus, with float32 positions and unit
normals and uchar colours, binary little endian.
"""

from __future__ import annotations

import os

import numpy as np

from .._files import atomic_open
from ._ply_header import Element, Prop, header_bytes

_SAMPLE = os.path.join(os.path.dirname(os.path.dirname(__file__)), "data", "sample_cloud.ply")


def make_sample(path, n: int = 2000, seed: int = 0, encoding: str = "binary_little_endian"):
    """Write ``n`` points on a torus (radii 1 and 0.35) with normals and colours as PLY.

    Parameters
    ----------
    path : str or os.PathLike
    n : int
    seed : int
        Seed of the NumPy generator that places the points.
    encoding : {"binary_little_endian", "binary_big_endian", "ascii"}

    Returns
    -------
    str
        ``path``.

    Examples
    --------
    >>> import tempfile, os
    >>> p = make_sample(os.path.join(tempfile.mkdtemp(), "torus.ply"), n=10)
    >>> open(p, "rb").read(3)
    b'ply'
    """
    from ._ply import ascii_lines

    path = os.fspath(path)
    rng = np.random.default_rng(seed)
    u = rng.uniform(0.0, 2.0 * np.pi, n)
    v = rng.uniform(0.0, 2.0 * np.pi, n)
    ring = 1.0 + 0.35 * np.cos(v)
    names = ("x", "y", "z", "nx", "ny", "nz")
    props = [Prop(k, "float") for k in names] + [Prop(c, "uchar") for c in ("red", "green", "blue")]
    elem = Element("vertex", n, props)
    order = {"binary_little_endian": "<", "binary_big_endian": ">", "ascii": "="}[encoding]
    rec = np.empty(n, elem.record_dtype(order))
    cols = (ring * np.cos(u), ring * np.sin(u), 0.35 * np.sin(v),
            np.cos(v) * np.cos(u), np.cos(v) * np.sin(u), np.sin(v))  # fmt: skip
    for k, c in zip(names, cols):
        rec[k] = c
    rec["red"] = np.round(255 * u / (2 * np.pi))
    rec["green"] = np.round(255 * v / (2 * np.pi))
    rec["blue"] = 128
    items = [("line", "comment torus sample made by quatkit.pointcloud.make_sample"),
             ("element", elem)]  # fmt: skip
    with atomic_open(path, "wb") as f:
        f.write(header_bytes(items, encoding))
        if encoding == "ascii":
            f.write(("\n".join(ascii_lines(rec, elem)) + "\n").encode("ascii"))
        else:
            f.write(rec.tobytes())
    return path


def sample_path() -> str:
    """Path of the shipped sample cloud (regenerated in a temporary folder if missing).

    Examples
    --------
    >>> sample_path().endswith(".ply")
    True
    """
    if os.path.isfile(_SAMPLE):
        return _SAMPLE
    import tempfile

    p = os.path.join(tempfile.gettempdir(), "quatkit_sample_cloud.ply")
    if not os.path.isfile(p):
        make_sample(p)
    return p

"""Writing glTF 2.0 animations (``.gltf`` with an embedded buffer, or ``.glb``)."""

from __future__ import annotations

import base64
import json
import os
import struct

import numpy as np

from .._validate import as_optional_bool
from ._io import atomic_open
from .clip import Clip

__all__ = ["write_gltf"]

_FLOAT = 5126
_SAMPLER = {"slerp": "LINEAR", "linear": "LINEAR", "step": "STEP", "cubicspline": "CUBICSPLINE"}


class _Builder:
    """One binary buffer with a bufferView and an accessor per array."""

    def __init__(self):
        self.chunks: list[bytes] = []
        self.size = 0
        self.views: list[dict] = []
        self.accessors: list[dict] = []

    def add(self, a: np.ndarray, kind: str) -> int:
        a = np.ascontiguousarray(a, dtype="<f4")
        raw = a.tobytes()
        self.views.append({"buffer": 0, "byteOffset": self.size, "byteLength": len(raw)})
        pad = (-len(raw)) % 4
        self.chunks.append(raw + b"\0" * pad)
        self.size += len(raw) + pad
        flat = a.reshape(a.shape[0], -1)
        self.accessors.append({
            "bufferView": len(self.views) - 1,
            "componentType": _FLOAT,
            "count": int(flat.shape[0]),
            "type": kind,
            # float32 values widened to float64 print exactly, as the validator expects
            "min": [float(v) for v in flat.min(axis=0)],
            "max": [float(v) for v in flat.max(axis=0)],
        })
        return len(self.accessors) - 1

    def data(self) -> bytes:
        return b"".join(self.chunks)


def _times32(times: np.ndarray, name: str) -> np.ndarray:
    t = times.astype(np.float32)
    if t[0] < 0:
        raise ValueError(
            f"Track {name!r} starts at {float(times[0])} s; glTF animation times cannot be "
            "negative."
        )
    step = np.diff(t)
    if (step <= 0).any():
        i = int(np.flatnonzero(step <= 0)[0])
        raise ValueError(
            f"Key times {float(times[i])!r} and {float(times[i + 1])!r} of track {name!r} "
            f"(index {i}, {i + 1}) are equal as float32, which glTF uses for times."
        )
    return t


def _sampler_kind(tr, rotation: bool) -> str:
    kind = _SAMPLER.get(tr.method)
    if kind is None:
        raise ValueError(
            f"Track {tr.name!r} uses {tr.method!r}, which a glTF sampler cannot store "
            "(LINEAR, STEP, CUBICSPLINE): bake the clip first."
        )
    return kind


def _output(tr, values: np.ndarray, rotation: bool) -> np.ndarray:
    if tr.tangents is None:
        out = values
    else:
        # CUBICSPLINE layout: in-tangent, value, out-tangent per key (spec 3.11)
        out = np.stack([tr.tangents[:, 0], values, tr.tangents[:, 1]], axis=1)
        out = out.reshape(-1, values.shape[1])
    if rotation and tr.tangents is None:
        out = out.astype(np.float32)
        # renormalise in float32 so each stored quaternion is unit to float32 rounding
        out /= np.sqrt(np.einsum("ij,ij->i", out, out, dtype=np.float64))[:, None]
    return out


def _nodes(clip: Clip) -> tuple[list, list, dict]:
    """glTF nodes (skeleton joints and one per remaining track), root list, name→index."""
    nodes: list = []
    index: dict = {}
    roots: list = []
    for j in clip.skeleton or []:
        node: dict = {"name": j.name}
        if any(j.offset):
            node["translation"] = [float(v) for v in j.offset]
        index[j.name] = len(nodes)
        if j.parent < 0:
            roots.append(len(nodes))
        else:
            nodes[j.parent].setdefault("children", []).append(len(nodes))
        nodes.append(node)
    for tr in list(clip.tracks) + list(clip.translations):
        if tr.name not in index:
            index[tr.name] = len(nodes)
            roots.append(len(nodes))
            nodes.append({"name": tr.name})
    return nodes, roots, index


def document(clip: Clip) -> tuple[dict, bytes]:
    """The glTF JSON document and binary buffer of ``clip`` (before embedding)."""
    from .. import __version__

    b = _Builder()
    nodes, roots, index = _nodes(clip)
    samplers, channels = [], []
    inputs: dict = {}
    for rotation, items in ((True, clip.tracks), (False, clip.translations)):
        for tr in items:
            kind = _sampler_kind(tr, rotation)
            key = tr.times.tobytes()
            if key not in inputs:
                inputs[key] = b.add(_times32(tr.times, tr.name), "SCALAR")
            values = tr.keys if rotation else tr.values
            out = b.add(_output(tr, values, rotation), "VEC4" if rotation else "VEC3")
            samplers.append({"input": inputs[key], "output": out, "interpolation": kind})
            channels.append({
                "sampler": len(samplers) - 1,
                "target": {
                    "node": index[tr.name],
                    "path": "rotation" if rotation else "translation",
                },
            })
    data = b.data()
    anim: dict = {"channels": channels, "samplers": samplers}
    if clip.name:
        anim["name"] = clip.name
    doc = {
        "asset": {"version": "2.0", "generator": f"quatkit {__version__}"},
        "scene": 0,
        "scenes": [{"nodes": roots}],
        "nodes": nodes,
        "animations": [anim],
        "buffers": [{"byteLength": len(data)}],
        "bufferViews": b.views,
        "accessors": b.accessors,
    }
    return doc, data


def write_gltf(path, clip: Clip, binary: bool | None = None) -> None:
    """Write ``clip`` as a glTF 2.0 animation: one named node per track, one sampler per
    track, times as float32 (strictly increasing after the cast, min/max set), rotations
    as unit float32 quaternions (x, y, z, w).

    Parameters
    ----------
    path : str or PathLike
    clip : Clip
        Tracks with method ``'slerp'`` (written as LINEAR), ``'step'`` (STEP) or
        ``'cubicspline'`` (CUBICSPLINE); bake clips that use squad or nlerp first
        (:func:`quatkit.animation.bake_clip`). With a skeleton, nodes follow its
        hierarchy and joint offsets become node translations.
    binary : bool, optional
        ``.glb`` container; by default chosen by the extension (``.glb`` or ``.gltf``).
        A ``.gltf`` file embeds its buffer as a base64 data URI, so it is one file.

    Examples
    --------
    >>> import tempfile, os
    >>> from quatkit.animation import Clip, Track
    >>> clip = Clip([Track("arm", [0, 1], [[0, 0, 0, 1], [0, 0, 1, 0]])])
    >>> write_gltf(os.path.join(tempfile.mkdtemp(), "arm.gltf"), clip)
    """
    binary = as_optional_bool(binary, "binary")
    if binary is None:
        binary = os.fspath(path).lower().endswith(".glb")
    doc, data = document(clip)
    if binary:
        js = json.dumps(doc, separators=(",", ":")).encode("utf-8")
        js += b" " * ((-len(js)) % 4)
        chunks = struct.pack("<II", len(js), 0x4E4F534A) + js
        chunks += struct.pack("<II", len(data), 0x004E4942) + data
        with atomic_open(path, "wb") as f:
            f.write(struct.pack("<III", 0x46546C67, 2, 12 + len(chunks)))
            f.write(chunks)
        return
    doc["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64.b64encode(
        data
    ).decode("ascii")
    with atomic_open(path, "w", encoding="utf-8") as f:
        json.dump(doc, f, separators=(",", ":"))

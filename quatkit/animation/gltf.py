"""glTF 2.0 animations (``.gltf`` JSON or ``.glb`` binary), rotation and translation channels.

Reading takes one animation: each channel that targets a node's ``rotation`` becomes a
rotation track named after the node (``LINEAR`` → ``'slerp'``, ``STEP`` → ``'step'``,
``CUBICSPLINE`` → ``'cubicspline'``, evaluated by the spec's Hermite rule); ``translation``
channels become translation tracks; ``scale`` and ``weights`` are ignored. Accessor data
may be float or normalised integers, tightly packed or strided, sparse or not; every
index, offset and length is checked against what the file really holds.

Writing (:func:`write_gltf`) is in :mod:`quatkit.animation._gltf_write`.
"""

from __future__ import annotations

import base64
import os
import struct
import urllib.parse

import numpy as np

from ._gltf_write import write_gltf
from ._io import error, reading
from ._json import check_gltf, loads
from .clip import Clip, Joint, Track, TranslationTrack

__all__ = ["read_gltf", "write_gltf"]

GLB_MAGIC = 0x46546C67
CHUNK_JSON = 0x4E4F534A
CHUNK_BIN = 0x004E4942
_NCOMP = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
_CTYPE = {
    5120: (np.int8, 127.0),
    5121: (np.uint8, 255.0),
    5122: (np.int16, 32767.0),
    5123: (np.uint16, 65535.0),
    5125: (np.uint32, None),
    5126: (np.float32, None),
}
# An accessor without a bufferView is all zeros (plus sparse values): cap what it may claim.
_MAX_ZEROS = 1 << 24
_INTERP = {"LINEAR": ("slerp", "linear"), "STEP": ("step", "step"),
           "CUBICSPLINE": ("cubicspline", "cubicspline")}


def _load(path) -> tuple[dict, bytes | None]:
    with open(path, "rb") as f:
        data = f.read()
    if data[:4] == b"glTF":
        return _glb(path, data)
    return loads(path, data, "neither a GLB file nor glTF JSON"), None


def _glb(path, data: bytes):
    if len(data) < 20:
        raise error(path, f"GLB file is truncated: {len(data)} bytes, the header needs 20.")
    magic, version, length = struct.unpack_from("<III", data, 0)
    if version != 2:
        raise error(path, f"GLB container version {version}, expected 2.")
    if length != len(data):
        raise error(path, f"GLB header claims {length} bytes, the file holds {len(data)}.")
    pos, doc, binary = 12, None, None
    while pos + 8 <= length:
        clen, ctype = struct.unpack_from("<II", data, pos)
        if pos + 8 + clen > length:
            raise error(
                path, f"GLB chunk at byte {pos} claims {clen} bytes, only "
                f"{length - pos - 8} remain."
            )
        chunk = data[pos + 8 : pos + 8 + clen]
        if ctype == CHUNK_JSON and doc is None:
            doc = loads(path, chunk, "GLB JSON chunk is not valid JSON")
        elif ctype == CHUNK_BIN and binary is None:
            binary = chunk
        pos += 8 + clen
    if pos != length:
        raise error(path, f"GLB file has {length - pos} bytes after its last chunk.")
    if doc is None:
        raise error(path, "GLB file has no JSON chunk.")
    return doc, binary


def _get(path, doc, key: str, i, what: str):
    items = doc.get(key)
    if not isinstance(i, int) or isinstance(i, bool) or not isinstance(items, list) or not (
        0 <= i < len(items)
    ):
        n = len(items) if isinstance(items, list) else 0
        raise error(path, f"{what} refers to {key[:-1]} {i!r}, but the file has {n}.")
    return items[i]


class _Reader:
    def __init__(self, path, doc: dict, binary):
        self.path, self.doc, self.binary = path, doc, binary
        self.buffers: dict[int, bytes] = {}

    def buffer(self, i: int, what: str) -> bytes:
        if i in self.buffers:
            return self.buffers[i]
        b = _get(self.path, self.doc, "buffers", i, what)
        uri = b.get("uri")
        if uri is None:
            if i != 0 or self.binary is None:
                raise error(self.path, f"buffer {i} has no uri and there is no GLB BIN chunk.")
            data = self.binary
        elif uri.startswith("data:"):
            head, _, payload = uri.partition(",")
            if not head.endswith(";base64"):
                raise error(self.path, f"buffer {i}: only base64 data URIs are supported.")
            try:
                data = base64.b64decode(payload, validate=True)
            except ValueError:
                raise error(self.path, f"buffer {i}: the data URI is not valid base64.") from None
        else:
            folder = os.path.dirname(os.path.abspath(self.path))
            ext = os.path.join(folder, urllib.parse.unquote(uri))
            try:
                with open(ext, "rb") as f:
                    data = f.read()
            except OSError as exc:
                msg = f"buffer {i}: cannot read {uri!r}: {exc.strerror}."
                raise error(self.path, msg) from None
        n = b.get("byteLength")
        if not isinstance(n, int) or n < 0 or n > len(data):
            raise error(
                self.path, f"buffer {i} claims byteLength {n!r}, but holds {len(data)} bytes."
            )
        self.buffers[i] = data[:n]
        return self.buffers[i]

    def view(self, i: int, what: str):
        bv = _get(self.path, self.doc, "bufferViews", i, what)
        data = self.buffer(bv.get("buffer", -1), f"bufferView {i}")
        off, n = bv.get("byteOffset", 0), bv.get("byteLength", -1)
        if not isinstance(off, int) or not isinstance(n, int) or off < 0 or n < 0 or (
            off + n > len(data)
        ):
            raise error(
                self.path, f"bufferView {i} (bytes {off!r} + {n!r}) is out of range of buffer "
                f"{bv.get('buffer')} ({len(data)} bytes)."
            )
        return data, off, n, bv.get("byteStride")

    def accessor(self, i: int, what: str) -> np.ndarray:
        """Accessor ``i`` as float64 ``(count, components)``, normalised ints decoded."""
        path = self.path
        acc = _get(path, self.doc, "accessors", i, what)
        where = f"accessor {i} ({what})"
        ncomp = _NCOMP.get(acc.get("type"))
        ctype = _CTYPE.get(acc.get("componentType"))
        count = acc.get("count")
        if ncomp is None or ctype is None or not isinstance(count, int) or count < 1:
            raise error(
                path, f"{where}: bad type {acc.get('type')!r}, componentType "
                f"{acc.get('componentType')!r} or count {count!r}."
            )
        dt, scale = ctype
        if "bufferView" in acc:
            # the byte ranges are checked before anything of `count` elements is allocated
            out = self._read(acc["bufferView"], acc.get("byteOffset", 0), count, ncomp, dt,
                             where)
        elif count > _MAX_ZEROS:
            raise error(path, f"{where}: {count} elements declared without a bufferView.")
        else:
            out = np.zeros((count, ncomp), np.float64)
        sparse = acc.get("sparse")
        if sparse is not None:
            self._sparse(sparse, out, ncomp, dt, where)
        if acc.get("normalized") and scale is not None:
            out /= scale
            if np.dtype(dt).kind == "i":
                np.maximum(out, -1.0, out=out)
        elif np.dtype(dt).kind != "f" and what.startswith("output"):
            raise error(path, f"{where}: integer animation outputs must be normalized.")
        if not np.isfinite(out).all():
            k = int(np.flatnonzero(~np.isfinite(out).all(axis=1))[0])
            raise error(path, f"{where}: element {k} is not finite.")
        return out

    def _read(self, view: int, aoff, count: int, ncomp: int, dt, where: str) -> np.ndarray:
        data, off, n, stride = self.view(view, where)
        size = np.dtype(dt).itemsize
        elem = size * ncomp
        stride = stride or elem
        if not isinstance(aoff, int) or aoff < 0 or aoff % size or stride < elem:
            raise error(self.path, f"{where}: bad byteOffset {aoff!r} or byteStride {stride!r}.")
        need = aoff + stride * (count - 1) + elem
        if need > n:
            raise error(
                self.path, f"{where} is out of range: {count} elements need {need} bytes of "
                f"bufferView {view}, which has {n}."
            )
        return np.ndarray(
            (count, ncomp), np.dtype(dt).newbyteorder("<"), data, off + aoff, (stride, size)
        ).astype(np.float64)

    def _sparse(self, sparse: dict, out: np.ndarray, ncomp: int, dt, where: str) -> None:
        n = sparse.get("count")
        ind, val = sparse.get("indices", {}), sparse.get("values", {})
        itype = _CTYPE.get(ind.get("componentType"))
        if not isinstance(n, int) or n < 1 or itype is None or itype[0] not in (
            np.uint8, np.uint16, np.uint32
        ):
            raise error(self.path, f"{where}: bad sparse count or index type.")
        idx = self._read(ind.get("bufferView"), ind.get("byteOffset", 0), n, 1, itype[0],
                         where + " sparse indices")[:, 0].astype(np.int64)
        if idx.max() >= out.shape[0] or (np.diff(idx) <= 0).any():
            raise error(self.path, f"{where}: sparse indices out of range or not increasing.")
        out[idx] = self._read(val.get("bufferView"), val.get("byteOffset", 0), n, ncomp, dt,
                              where + " sparse values")


def _names(doc: dict) -> list:
    """A unique name per node: its own name, or ``node<i>``; repeats get ``#<i>``."""
    nodes = doc.get("nodes") or []
    raw = [n.get("name") or f"node{i}" if isinstance(n, dict) else f"node{i}"
           for i, n in enumerate(nodes)]
    seen: dict = {}
    for n in raw:
        seen[n] = seen.get(n, 0) + 1
    return [n if seen[n] == 1 else f"{n}#{i}" for i, n in enumerate(raw)]


def _pick_animation(path, doc: dict, animation):
    anims = doc.get("animations") or []
    if not anims:
        raise error(path, "the file has no animations.")
    if isinstance(animation, str):
        for i, a in enumerate(anims):
            if a.get("name") == animation:
                return i, a
        known = ", ".join(repr(a.get("name")) for a in anims)
        raise error(path, f"no animation named {animation!r} (animations: {known}).")
    if not isinstance(animation, int) or not 0 <= animation < len(anims):
        raise error(path, f"animation {animation!r} does not exist (the file has {len(anims)}).")
    return animation, anims[animation]


def read_gltf(path, animation: int | str = 0) -> Clip:
    """Read the rotation and translation channels of one animation of a glTF 2.0 file.

    Parameters
    ----------
    path : str or PathLike
        ``.gltf`` (JSON, buffers embedded or in files beside it) or ``.glb``.
    animation : int or str
        Index or name of the animation.

    Examples
    --------
    >>> import tempfile, os
    >>> clip = Clip([Track("arm", [0, 1], [[0, 0, 0, 1], [0, 0, 1, 0]])])
    >>> p = os.path.join(tempfile.mkdtemp(), "a.glb")
    >>> write_gltf(p, clip)
    >>> read_gltf(p).track("arm").method
    'slerp'
    """
    doc, binary = _load(path)
    check_gltf(path, doc)
    if not str(doc.get("asset", {}).get("version", "")).startswith(
        "2"
    ):
        raise error(path, "not a glTF 2.0 file (asset.version must be '2.x').")
    ai, anim = _pick_animation(path, doc, animation)
    rd = _Reader(path, doc, binary)
    names = _names(doc)
    tracks, trans = [], []
    seen = set()
    for ci, ch in enumerate(anim.get("channels") or []):
        target = ch.get("target", {})
        node, tpath = target.get("node"), target.get("path")
        if node is None or tpath not in ("rotation", "translation"):
            continue
        where = f"channel {ci} of animation {ai}"
        _get(path, doc, "nodes", node, where)
        name = names[node]
        if (node, tpath) in seen:
            raise error(path, f"{where}: a second {tpath} channel for node {name!r}.")
        seen.add((node, tpath))
        samp = _get(path, {"samplers": anim.get("samplers")}, "samplers", ch.get("sampler"), where)
        interp = samp.get("interpolation", "LINEAR")
        if interp not in _INTERP:
            raise error(path, f"{where} (track {name!r}): unknown interpolation {interp!r}.")
        width = 4 if tpath == "rotation" else 3
        times = rd.accessor(samp.get("input"), f"input of {where}, track {name!r}")[:, 0]
        out = rd.accessor(samp.get("output"), f"output of {where}, track {name!r}")
        k = times.size * (3 if interp == "CUBICSPLINE" else 1)
        if out.shape != (k, width):
            raise error(
                path, f"{where} (track {name!r}): output accessor has {out.shape[0]} x "
                f"{out.shape[1]} values, expected {k} x {width} for {times.size} keys "
                f"({interp})."
            )
        tangents = None
        if interp == "CUBICSPLINE":
            out = out.reshape(times.size, 3, width)
            tangents = np.ascontiguousarray(out[:, [0, 2]])
            out = out[:, 1]
        with reading(path, f"{where}"):
            if tpath == "rotation":
                tracks.append(Track(name, times, out, _INTERP[interp][0], tangents))
            else:
                trans.append(TranslationTrack(name, times, out, _INTERP[interp][1], tangents))
    if not tracks and not trans:
        raise error(path, f"animation {ai} has no rotation or translation channels.")
    with reading(path):
        return Clip(tracks, trans, _skeleton(doc, names, tracks, trans), anim.get("name", ""))


def _skeleton(doc: dict, names: list, tracks: list, trans: list) -> list:
    """The animated nodes and their ancestors as joints (parents first), offsets from the
    nodes' rest translations."""
    nodes = doc.get("nodes") or []
    parent = {}
    for i, n in enumerate(nodes):
        for c in n.get("children", []) if isinstance(n, dict) else []:
            if isinstance(c, int) and 0 <= c < len(nodes):
                parent.setdefault(c, i)
    index = {n: i for i, n in enumerate(names)}
    keep: set = set()
    for t in list(tracks) + list(trans):
        i = index[t.name]
        while i is not None and i not in keep:
            keep.add(i)
            i = parent.get(i)
    order, done = [], set()

    for i in sorted(keep):  # ancestors first, without recursion; a cycle is cut once seen
        chain = []
        while i is not None and i not in done and i not in chain:
            chain.append(i)
            p = parent.get(i)
            i = p if p in keep else None
        for j in reversed(chain):
            done.add(j)
            order.append(j)
    pos = {i: k for k, i in enumerate(order)}
    rot = {t.name for t in tracks}
    moved = {t.name for t in trans}
    joints = []
    for i in order:
        n = nodes[i]
        off = n.get("translation") or (n.get("matrix") or [0] * 12 + [0, 0, 0, 1])[12:15]
        ch = (("Xposition", "Yposition", "Zposition") if names[i] in moved else ()) + (
            ("Zrotation", "Xrotation", "Yrotation") if names[i] in rot else ()
        )
        p = parent.get(i)
        joints.append(Joint(names[i], pos.get(p, -1), tuple(float(v) for v in off), ch))
    return joints

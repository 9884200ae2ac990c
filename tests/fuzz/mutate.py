"""Seeded mutations of one valid file: each returns the mutated bytes (or a special case)
and whether the result must be refused."""

from __future__ import annotations

import io
import json
import re
import struct
import zipfile

import numpy as np

BINARY_EXACT = (".npy", ".las", ".glb")  # every byte is accounted for by the header
_NUM = re.compile(rb"-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?")
LIES = [b"0", b"1", b"-1", b"2", b"2147483647", b"4294967296", b"1000000000000000", b"1e6",
        b"1e305", b"-1e305", b"nan", b"inf", b"1" * 400, b"0.0", b"3.5", b"-0"]  # fmt: skip


def _ext(path: str) -> str:
    return path[path.rfind(".") :].lower()


def truncate(rng, data: bytes, path: str):
    n = len(data)
    if n < 2:
        return data[:0], True
    # bias towards the header
    cut = int(rng.integers(0, min(n, 512))) if rng.random() < 0.5 else int(rng.integers(0, n))
    binary = _ext(path) in BINARY_EXACT or (path.endswith(".ply") and b"binary" in data[:200])
    return data[:cut], binary or path.endswith((".npz", ".laz"))


def flip(rng, data: bytes, path: str):
    b = bytearray(data)
    if not b:
        return bytes(b), False
    for _ in range(int(rng.integers(1, 9))):
        i = int(rng.integers(0, min(len(b), 1024))) if rng.random() < 0.6 else int(
            rng.integers(0, len(b)))  # fmt: skip
        b[i] = int(rng.integers(0, 256))
    return bytes(b), False


def append(rng, data: bytes, path: str):
    junk = bytes(rng.integers(0, 256, int(rng.integers(1, 64)), dtype=np.uint8))
    text = b"7 7 7\n" if rng.random() < 0.5 else junk
    binary = _ext(path) in BINARY_EXACT or (path.endswith(".ply") and b"binary" in data[:200])
    # left-over bytes after a binary layout (or a whole extra record in ASCII PLY/BVH)
    must = binary or path.endswith((".ply", ".bvh"))
    return data + (junk if binary else text), must


def header_lie(rng, data: bytes, path: str):
    """Replace one number of the first 2 KiB (header counts, offsets, sizes) with a lie."""
    head = data[:2048]
    nums = list(_NUM.finditer(head))
    if path.endswith((".npy", ".npz", ".las", ".laz", ".glb")) or not nums:
        return _binary_lie(rng, data, path), False
    m = nums[int(rng.integers(0, len(nums)))]
    lie = LIES[int(rng.integers(0, len(LIES)))]
    if rng.random() < 0.3:
        try:
            lie = str(int(m.group()) + int(rng.choice([-1, 1]))).encode()
        except ValueError:
            pass
    return data[: m.start()] + lie + data[m.end() :], False


def _binary_lie(rng, data: bytes, path: str):
    b = bytearray(data)
    if len(b) < 8:
        return bytes(b)
    if path.endswith(".npy") and rng.random() < 0.7:
        h = data[:256].decode("latin1")
        choices = [("'shape': (", "'shape': (10000000000, "), ("<f8", "<f2"), ("<f8", "|O"),
                   ("<f8", ">f8"), ("False", "True"), ("<f8", "<c16"), ("<f8", "<U3"),
                   ("'shape': (", "'shape': (-1, "), ("<f8", "<f16"), ("<f8", "V8")]  # fmt: skip
        a, z = choices[int(rng.integers(0, len(choices)))]
        if a in h:
            h2 = h.replace(a, z, 1)
            hl = struct.unpack("<H", data[8:10])[0]
            body = h2[10 : 10 + hl + len(z) - len(a)]
            body = body.rstrip("\n ").ljust(hl - 1) + "\n" if len(body) <= hl else body + "\n"
            return data[:10].replace(data[8:10], struct.pack("<H", len(body)), 1) + \
                body.encode("latin1") + data[10 + hl :]  # fmt: skip
        if rng.random() < 0.3:
            b[6] = int(rng.choice([0, 2, 3, 4, 9]))  # format version
            return bytes(b)
    # a little-endian field of 2, 4 or 8 bytes in the first 400 bytes set to a lie
    w = int(rng.choice([2, 4, 8]))
    i = int(rng.integers(0, max(1, min(len(b), 400) - w)))
    val = int(rng.choice([0, 1, 2**w * 4 - 1, 2 ** (8 * w - 1) - 1, len(b), len(b) + 1, 7]))
    b[i : i + w] = (val % 2 ** (8 * w)).to_bytes(w, "little")
    if w == 8 and rng.random() < 0.3:
        b[i : i + 8] = struct.pack("<d", float(rng.choice([0.0, -1.0, 1e305, np.nan, np.inf])))
    return bytes(b)


_SWAPS = ["x", 1, -1, 0, 1.5, 1e305, None, True, [], {}, [1, 2], {"a": 1}, [[0, 0, 0, 1]],
          "1" * 50, [None], [0, 0, 0, 0], [1e305] * 4]  # fmt: skip


def json_swap(rng, data: bytes, path: str):
    """Replace one value of a JSON document (glTF, clip JSON) with another type."""
    if path.endswith(".glb"):
        return _glb_json(rng, data)
    try:
        doc = json.loads(data)
    except ValueError:
        return flip(rng, data, path)[0], False
    doc = _swap(rng, doc)
    return json.dumps(doc).encode(), False


def _swap(rng, doc):
    nodes = []

    def walk(o, depth):
        if depth > 8:
            return
        if isinstance(o, dict):
            for k in o:
                nodes.append((o, k))
                walk(o[k], depth + 1)
        elif isinstance(o, list):
            for k in range(min(len(o), 6)):
                nodes.append((o, k))
                walk(o[k], depth + 1)

    walk(doc, 0)
    if not nodes:
        return _SWAPS[int(rng.integers(0, len(_SWAPS)))]
    o, k = nodes[int(rng.integers(0, len(nodes)))]
    r = rng.random()
    if r < 0.1 and isinstance(o, dict):
        del o[k]
    elif r < 0.15:
        o[k] = o  # cycle: serialised below as deep nesting
        o[k] = _deep(int(rng.integers(50, 100000)))
    else:
        o[k] = _SWAPS[int(rng.integers(0, len(_SWAPS)))]
    return doc


class _Raw(str):
    pass


def _deep(n: int):
    d: list = []
    for _ in range(min(n, 900)):  # json.dumps itself recurses
        d = [d]
    return d


def _glb_json(rng, data: bytes):
    if len(data) < 20 or data[:4] != b"glTF":
        return data, False
    jlen = struct.unpack("<I", data[12:16])[0]
    try:
        doc = json.loads(data[20 : 20 + jlen])
    except ValueError:
        return data, False
    js = json.dumps(_swap(rng, doc)).encode()
    js += b" " * (-len(js) % 4)
    rest = data[20 + jlen :]
    total = 12 + 8 + len(js) + len(rest)
    return b"glTF" + struct.pack("<II", 2, total) + struct.pack("<I", len(js)) + data[16:20] + \
        js + rest, False  # fmt: skip


def deep_nesting(rng, data: bytes, path: str):
    n = int(rng.choice([1000, 5000, 100000]))
    if path.endswith(".bvh"):
        n = min(n, 20000)  # a valid file: 20 000 joints bake in about 6 s, linear in depth
        body = b"HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n"
        body += b"".join(b"JOINT j%d\n{\nOFFSET 0 1 0\nCHANNELS 3 Zrotation Xrotation "
                         b"Yrotation\n" % i for i in range(n))  # fmt: skip
        body += b"End Site\n{\nOFFSET 0 1 0\n}\n" + b"}\n" * (n + 1)
        body += b"MOTION\nFrames: 1\nFrame Time: 0.1\n" + b"0 " * (3 * n + 3) + b"\n"
        return body, False
    if path.endswith((".json", ".gltf")):
        return b"[" * n + b"]" * n, True
    return b"[" * n, True


def line_endings(rng, data: bytes, path: str):
    mode = int(rng.integers(0, 4))
    if mode == 0:
        return data.replace(b"\r\n", b"\n").replace(b"\n", b"\r"), False
    if mode == 1:
        return data.replace(b"\n", b"\r\n"), False
    if mode == 2:
        return data.replace(b"\n", b"\n\r"), False
    return data.replace(b"\n", b"\x0b\x0c\n"), False


def long_field(rng, data: bytes, path: str):
    lines = data.split(b"\n")
    if len(lines) < 3:
        return data + b"9" * 200000, False
    i = int(rng.integers(1, len(lines) - 1))
    lines[i] = lines[i] + b"1" * 200000
    return b"\n".join(lines), False


def number_swap(rng, data: bytes, path: str):
    """Replace numbers anywhere in a text file (times, values) with extreme ones."""
    nums = list(_NUM.finditer(data[:200000]))
    if not nums:
        return flip(rng, data, path)[0], False
    b = data
    for m in sorted(rng.choice(nums, size=min(3, len(nums)), replace=False),
                    key=lambda m: -m.start()):  # fmt: skip
        lie = LIES[int(rng.integers(0, len(LIES)))]
        b = b[: m.start()] + lie + b[m.end() :]
    return b, False


def zip_break(rng, data: bytes, path: str):
    """Damage a member of a zip (.npz): CRC, flags, compression method, sizes, member npy."""
    try:
        z = zipfile.ZipFile(io.BytesIO(data))
        infos = z.infolist()
    except Exception:
        return flip(rng, data, path)[0], False
    kind = int(rng.integers(0, 6))
    if kind == 0:  # rewrite with one member's npy header lying (huge shape)
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w") as w:
            for i, info in enumerate(infos):
                raw = z.read(info)
                if i == int(rng.integers(0, len(infos))) and raw[:6] == b"\x93NUMPY":
                    raw = raw.replace(b"'shape': (", b"'shape': (10000000000, ", 1)
                w.writestr(info, raw)
        return buf.getvalue(), False
    b = bytearray(data)
    offs = [m.start() for m in re.finditer(rb"PK\x03\x04", data)]
    cent = [m.start() for m in re.finditer(rb"PK\x01\x02", data)]
    if not offs:
        return bytes(b), False
    o = offs[int(rng.integers(0, len(offs)))]
    c = cent[int(rng.integers(0, len(cent)))] if cent else None
    if kind == 1:  # CRC
        b[o + 14] ^= 0xFF
        if c is not None:
            b[c + 16] ^= 0xFF
    elif kind == 2:  # encrypted flag
        b[o + 6] |= 1
        if c is not None:
            b[c + 8] |= 1
    elif kind == 3:  # unknown compression method
        b[o + 8 : o + 10] = struct.pack("<H", int(rng.choice([1, 6, 12, 14, 99])))
        if c is not None:
            b[c + 10 : c + 12] = b[o + 8 : o + 10]
    elif kind == 4:  # sizes lie
        v = struct.pack("<I", int(rng.choice([0, 1, 0xFFFFFFFF, 10**9])))
        if c is not None:
            b[c + 24 : c + 28] = v
        b[o + 22 : o + 26] = v
    else:  # member data flipped
        for _ in range(4):
            i = o + 30 + int(rng.integers(0, 200))
            if i < len(b):
                b[i] ^= 0x5A
    return bytes(b), False


def frame_time(rng, data: bytes, path: str):
    """BVH: a frame time or a frame count that makes the clip huge or odd."""
    m = re.search(rb"Frame Time:\s*(\S+)", data)
    f = re.search(rb"Frames:\s*(\S+)", data)
    if m is None or f is None:
        return number_swap(rng, data, path)
    if rng.random() < 0.5:
        v = rng.choice([b"1e6", b"1e-9", b"0", b"-1", b"nan", b"inf", b"1e-300", b"1e305"])
        return data[: m.start(1)] + v + data[m.end(1) :], False
    v = rng.choice([b"0", b"10000000000", b"-3", b"1" * 400])
    return data[: f.start(1)] + v + data[f.end(1) :], v != b"0"


MUTATORS = {
    "truncate": truncate,
    "flip": flip,
    "append": append,
    "header_lie": header_lie,
    "number_swap": number_swap,
    "line_endings": line_endings,
    "long_field": long_field,
    "json_swap": json_swap,
    "zip_break": zip_break,
    "frame_time": frame_time,
    "deep_nesting": deep_nesting,
}


def applicable(path: str) -> list[str]:
    ext = _ext(path)
    names = ["truncate", "truncate", "flip", "flip", "append", "header_lie", "header_lie"]
    text = ext in (".csv", ".xyz", ".txt", ".bvh", ".json", ".gltf") or ext == ".ply"
    if text:
        names += ["number_swap", "line_endings", "long_field"]
    if ext in (".json", ".gltf", ".glb"):
        names += ["json_swap", "json_swap", "json_swap"]
    if ext in (".npz",):
        names += ["zip_break", "zip_break", "zip_break"]
    if ext == ".bvh":
        names += ["frame_time", "frame_time", "deep_nesting"]
    if ext in (".json", ".gltf"):
        names += ["deep_nesting"]
    return names

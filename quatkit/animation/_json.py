"""JSON from untrusted files: bounded nesting, numbers that cannot overflow, and a type
check of the glTF document parts quatkit reads."""

from __future__ import annotations

import json
import re

import numpy as np

from ._io import error

__all__ = ["MAX_DEPTH", "loads", "check_gltf"]

#: Deepest nesting of arrays and objects accepted (quatkit's formats need 6; Python's
#: parser would otherwise stop at its recursion limit, at a depth that varies).
MAX_DEPTH = 64
_STRINGS = re.compile(rb'"(?:[^"\\]|\\.)*"', re.S)


def depth(data: bytes) -> int:
    """The deepest nesting of ``[``/``{`` in a JSON text (strings skipped); linear time."""
    bare = np.frombuffer(_STRINGS.sub(b'""', data), np.uint8)
    step = (bare == ord("[")).astype(np.int64) + (bare == ord("{"))
    step -= (bare == ord("]")).astype(np.int64) + (bare == ord("}"))
    return int(np.cumsum(step).max(initial=0))


def _number(text: str) -> float:
    return float(text)  # a 400-digit integer becomes inf, which validation refuses


def loads(path, data: bytes, what: str = "not valid JSON"):
    """Parse ``data`` (bytes); every failure is a :class:`ClipFileError` naming ``path``
    and saying ``what`` (e.g. "not valid JSON") with the reason."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise error(path, f"{what} (not UTF-8 text).") from None
    d = depth(data)
    if d > MAX_DEPTH:
        raise error(path, f"{what} (nested {d} levels deep; at most {MAX_DEPTH} are accepted).")
    try:
        return json.loads(text, parse_int=_int)
    except json.JSONDecodeError as exc:
        raise error(path, f"{what}: {exc.msg}", exc.lineno) from None
    except (ValueError, RecursionError) as exc:
        raise error(path, f"{what} ({exc}).") from None


def _int(text: str):
    return int(text) if len(text) <= 18 else _number(text)


# glTF: (collection, {field: allowed types}) for every object quatkit reads
_INT = (int,)
_GLTF = {
    "buffers": {"uri": (str,), "byteLength": _INT},
    "bufferViews": {"buffer": _INT, "byteOffset": _INT, "byteLength": _INT, "byteStride": _INT},
    "accessors": {"bufferView": _INT, "byteOffset": _INT, "count": _INT, "componentType": _INT,
                  "type": (str,), "normalized": (bool,), "sparse": (dict,)},  # fmt: skip
    "nodes": {"name": (str,), "children": (list,), "translation": (list,), "matrix": (list,)},
    "animations": {"name": (str,), "channels": (list,), "samplers": (list,)},
}
_SUB = {
    "channels": {"sampler": _INT, "target": (dict,)},
    "samplers": {"input": _INT, "output": _INT, "interpolation": (str,)},
    "target": {"node": _INT, "path": (str,)},
    "sparse": {"count": _INT, "indices": (dict,), "values": (dict,)},
    "indices": {"bufferView": _INT, "byteOffset": _INT, "componentType": _INT},
    "values": {"bufferView": _INT, "byteOffset": _INT},
}


def _fields(path, obj, spec: dict, where: str) -> None:
    if not isinstance(obj, dict):
        raise error(path, f"{where} must be a JSON object, got {type(obj).__name__}.")
    for key, types in spec.items():
        if key not in obj:
            continue
        v = obj[key]
        if not isinstance(v, types) or (types == _INT and isinstance(v, bool)):
            names = " or ".join("integer" if t is int else t.__name__ for t in types)
            raise error(path, f"{where}: {key!r} must be {names}, got {json.dumps(v)[:40]}.")


def _numbers(path, v, n: int, where: str) -> None:
    if len(v) != n or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
        raise error(path, f"{where} must hold {n} numbers.")


def check_gltf(path, doc) -> None:
    """Refuse a glTF document whose parts have the wrong JSON types (before any is used)."""
    if not isinstance(doc, dict):
        raise error(path, f"the glTF document must be a JSON object, got {type(doc).__name__}.")
    if not isinstance(doc.get("asset"), dict):
        raise error(path, "not a glTF 2.0 file ('asset' must be an object with a version).")
    for coll, spec in _GLTF.items():
        items = doc.get(coll, [])
        if not isinstance(items, list):
            raise error(path, f"{coll!r} must be a JSON array, got {type(items).__name__}.")
        for i, obj in enumerate(items):
            where = f"{coll[:-1]} {i}"
            _fields(path, obj, spec, where)
            for key in ("channels", "samplers", "children"):
                for j, sub in enumerate(obj.get(key, []) if coll != "nodes" else []):
                    _fields(path, sub, _SUB[key], f"{where} {key[:-1]} {j}")
                    if key == "channels" and "target" in sub:
                        _fields(path, sub["target"], _SUB["target"], f"{where} channel {j} target")
            if coll == "nodes":
                if not all(isinstance(c, int) and not isinstance(c, bool)
                           for c in obj.get("children", [])):  # fmt: skip
                    raise error(path, f"{where}: 'children' must hold node indices.")
                if "translation" in obj:
                    _numbers(path, obj["translation"], 3, f"{where} translation")
                if "matrix" in obj:
                    _numbers(path, obj["matrix"], 16, f"{where} matrix")
            if coll == "accessors" and "sparse" in obj:
                sp = obj["sparse"]
                _fields(path, sp, _SUB["sparse"], f"{where} sparse")
                for key in ("indices", "values"):
                    _fields(path, sp.get(key, {}), _SUB[key], f"{where} sparse {key}")

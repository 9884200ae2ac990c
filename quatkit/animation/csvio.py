"""Keyframes as CSV: one row per key, a header naming the columns.

Two layouts, told apart by the header:

``track,time,x,y,z,w``
    quaternion keys (x, y, z, w), normalised on reading;
``track,time,Z_deg,X_deg,Y_deg``
    Euler angles: the axis columns in sequence order, upper case for intrinsic (body)
    axes and lower case for extrinsic (fixed) axes as in scipy, each with the unit
    ``_deg`` or ``_rad`` (1 to 3 axes, one unit for all).

Rows of one track need not be adjacent, but each track's times must be strictly
increasing in file order. Blank lines are skipped. CSV holds rotation tracks only:
translation tracks and skeletons are not stored.
"""

from __future__ import annotations

import csv
import io
import math
import re

import numpy as np

from .._validate import as_bool
from ..euler import to_euler
from ._io import atomic_open, error, reading
from .clip import Clip, Track

__all__ = ["read_csv", "write_csv"]

_EULER_COL = re.compile(r"([xyzXYZ])_(deg|rad)")


def _layout(path, header: list) -> tuple[str | None, bool]:
    """``(seq, degrees)`` from the header; ``seq`` None for quaternion columns."""
    cells = [c.strip() for c in header]
    expected = "'track,time,x,y,z,w' or 'track,time,' followed by Euler columns like " \
        "'Z_deg,X_deg,Y_deg'"
    if len(cells) < 3 or [c.lower() for c in cells[:2]] != ["track", "time"]:
        raise error(path, f"expected a header {expected}, got {','.join(cells)!r}.", 1)
    rest = cells[2:]
    if [c.lower() for c in rest] == ["x", "y", "z", "w"]:
        return None, False
    parts = [_EULER_COL.fullmatch(c) for c in rest]
    if not all(parts) or len(rest) > 3:
        raise error(path, f"expected a header {expected}, got {','.join(cells)!r}.", 1)
    seq = "".join(m.group(1) for m in parts)
    units = {m.group(2) for m in parts}
    if len(units) != 1:
        raise error(path, f"Euler columns must share one unit (_deg or _rad), got {rest}.", 1)
    if not (seq.isupper() or seq.islower()):
        raise error(
            path, f"Euler columns must be all intrinsic (upper case) or all extrinsic "
            f"(lower case), got {seq!r}.", 1
        )
    return seq, units.pop() == "deg"


def _rows(path, reader):
    """The rows of ``reader``; a malformed row (e.g. a field over the csv module's size
    limit) is a :class:`ClipFileError` with its line."""
    while True:
        try:
            row = next(reader)
        except StopIteration:
            return
        except csv.Error as exc:
            raise error(path, f"not readable as CSV ({exc}).", reader.line_num) from None
        yield row


def read_csv(path, method: str = "slerp") -> Clip:
    """Read keyframes from CSV (see the module docstring for the layouts).

    Parameters
    ----------
    path : str or PathLike
    method : {'slerp', 'squad', 'nlerp', 'step'}
        Interpolation method given to every track.

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "keys.csv")
    >>> with open(p, "w") as f:
    ...     _ = f.write("track,time,Z_deg,X_deg,Y_deg\\narm,0,0,0,0\\narm,1,90,0,0\\n")
    >>> read_csv(p).track("arm").keys.shape
    (2, 4)
    """
    with open(path, newline="", encoding="utf-8") as f:
        try:
            text = f.read()
        except UnicodeDecodeError:
            raise error(path, "not a UTF-8 text file.") from None
    # any line ending (\n, \r\n or a lone \r) ends a row
    reader = csv.reader(io.StringIO(text, newline=None))
    rows = _rows(path, reader)
    header = None
    for row in rows:
        if row and any(c.strip() for c in row):
            header = row
            break
    if header is None:
        raise error(path, "the file is empty (expected a header and at least one row).")
    seq, degrees = _layout(path, header)
    cols = [c.strip() for c in header]
    ncol = len(cols)
    data: dict[str, tuple[list, list, list]] = {}
    for row in rows:
        line = reader.line_num
        if not row or not any(c.strip() for c in row):
            continue
        if len(row) != ncol:
            raise error(path, f"expected {ncol} columns ({','.join(cols)}), got {len(row)}.", line)
        name = row[0].strip()
        if not name:
            raise error(path, "empty track name.", line)
        vals = []
        for c, cell in zip(cols[1:], row[1:], strict=True):
            try:
                v = float(cell)
            except ValueError:
                msg = f"column {c!r}: {cell.strip()!r} is not a number."
                raise error(path, msg, line) from None
            if not math.isfinite(v):
                raise error(path, f"column {c!r}: {cell.strip()!r} is not finite.", line)
            vals.append(v)
        times, keys, lines = data.setdefault(name, ([], [], []))
        if times and vals[0] <= times[-1]:
            raise error(
                path, f"key times of track {name!r} must be strictly increasing: {vals[0]!r} "
                f"follows {times[-1]!r} (line {lines[-1]}).", line
            )
        if seq is None and not any(vals[1:]):
            raise error(path, f"track {name!r}: the key is a zero-norm quaternion.", line)
        times.append(vals[0])
        keys.append(vals[1:])
        lines.append(line)
    if not data:
        raise error(path, "no keyframe rows after the header.")
    tracks = []
    with reading(path):
        for name, (times, keys, _) in data.items():
            if seq is None:
                tracks.append(Track(name, times, keys, method))
            else:
                a = np.array(keys)
                tracks.append(Track.from_euler(name, times, seq, a[:, 0] if len(seq) == 1
                                               else a, degrees, method))
        return Clip(tracks)


def _quote(name: str) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="").writerow([name])
    return buf.getvalue()


def write_csv(path, clip: Clip, euler: str | None = None, degrees: bool = True) -> None:
    """Write the rotation tracks of ``clip`` as CSV.

    Parameters
    ----------
    path : str or PathLike
    clip : Clip
    euler : str, optional
        A 3-axis sequence (``'ZXY'``, ``'xyz'`` …) to write Euler columns instead of
        quaternions. At gimbal lock the third angle is written as zero (the row still
        describes the same rotation).
    degrees : bool
        Unit of the Euler columns.

    Quaternion files use 17 significant digits, so reading them back gives the same
    float64 values. Translation tracks are not written (CSV holds rotations only).
    """
    degrees = as_bool(degrees, "degrees")
    if euler is None:
        cols = "x,y,z,w"
    else:
        if not isinstance(euler, str) or len(euler) != 3:
            raise ValueError(f"Expected `euler` to be a 3-axis sequence, got {euler!r}.")
        unit = "_deg" if degrees else "_rad"
        cols = ",".join(c + unit for c in euler)
    with atomic_open(path, "w", encoding="utf-8", newline="") as f:
        f.write(f"track,time,{cols}\n")
        for t in clip.tracks:
            vals = t.keys if euler is None else to_euler(t.keys, euler, degrees, warn=False)
            buf = io.StringIO()
            np.savetxt(buf, np.column_stack([t.times, vals]), fmt="%.17g", delimiter=",")
            name = _quote(t.name)
            f.write("".join(f"{name},{row}\n" for row in buf.getvalue().splitlines()))

"""Biovision Hierarchy (BVH) motion capture files.

Reading: every joint's rotation channels, in the order the file lists them, are intrinsic
Euler angles in degrees (``Zrotation Xrotation Yrotation`` is scipy's ``'ZXY'``); frame
``i`` is at ``i * Frame Time``. Position channels give the joint's local translation (the
components a joint does not list come from its ``OFFSET``). Writing resamples the clip
to a fixed frame rate and stores the frames from time 0.
"""

from __future__ import annotations

import math

import numpy as np

from ..euler import from_euler
from ._bvh_write import write_bvh
from ._io import error, reading
from .clip import Clip, Joint, Track, TranslationTrack

__all__ = ["read_bvh", "write_bvh", "check_channels", "CHANNELS"]

CHANNELS = ("Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation")
_CANON = {c.lower(): c for c in CHANNELS}


def check_channels(channels, where: str) -> list:
    """Canonical channel names (case-insensitive input); unknown or repeated ones refused."""
    out = []
    for c in channels:
        canon = _CANON.get(str(c).lower())
        if canon is None:
            raise ValueError(
                f"{where}: unknown channel {c!r} (expected one of {', '.join(CHANNELS)})."
            )
        if canon in out:
            raise ValueError(f"{where}: channel {canon!r} is listed twice.")
        out.append(canon)
    return out


class _Lines:
    """Non-blank lines with their 1-based numbers, split into tokens; a brace at the end
    of a line ("JOINT Knee {") becomes a line of its own."""

    def __init__(self, path, text: str):
        self.path = path
        self.items = []
        for i, ln in enumerate(text.splitlines()):
            tok = ln.split()
            if len(tok) > 1 and tok[-1] in ("{", "}") and tok[0].upper() != "CHANNELS":
                self.items.append((i + 1, tok[:-1]))
                self.items.append((i + 1, tok[-1:]))
            elif tok:
                self.items.append((i + 1, tok))
        self.pos = 0

    def next(self, what: str):
        if self.pos >= len(self.items):
            raise error(self.path, f"unexpected end of file, expected {what}.")
        item = self.items[self.pos]
        self.pos += 1
        return item

    def expect(self, token: str, what: str) -> int:
        line, tok = self.next(f"{token!r} {what}")
        if tok != [token]:
            raise error(self.path, f"expected {token!r} {what}, got {' '.join(tok)!r}.", line)
        return line


def _floats(path, tokens, n: int, what: str, line: int) -> tuple:
    if len(tokens) != n:
        raise error(path, f"{what} needs {n} numbers, got {len(tokens)}.", line)
    try:
        vals = tuple(float(t) for t in tokens)
    except ValueError:
        msg = f"{what}: could not read {' '.join(tokens)!r} as numbers."
        raise error(path, msg, line) from None
    if not all(math.isfinite(v) for v in vals):
        raise error(path, f"{what} is not finite.", line)
    return vals


def _name(path, tok: list, line: int) -> str:
    name = " ".join(tok[1:])
    if not name:
        raise error(path, f"{tok[0]} without a name.", line)
    return name


def _channels(path, tok: list, name: str, line: int) -> tuple:
    try:
        n = int(tok[1]) if len(tok) > 1 else -1
    except ValueError:
        n = -1
    if n < 0 or len(tok) - 2 != n:
        raise error(
            path, f"CHANNELS of joint {name!r} must be a count followed by that many "
            f"names, got {' '.join(tok[1:])!r}.", line
        )
    with reading(path, f"line {line}"):
        return tuple(check_channels(tok[2:], f"joint {name!r}"))


def _joint(lines: _Lines, name: str, parent: int, joints: list, line0: int) -> None:
    """Parse the joint ``name`` and everything nested in it into ``joints`` (parents
    first). Iterative: a hierarchy of any depth needs no Python recursion."""
    path = lines.path
    lines.expect("{", f"after joint {name!r}")
    joints.append(None)
    # one entry per open joint: [name, index, parent, line opened, offset, channels, end]
    stack = [[name, len(joints) - 1, parent, line0, None, (), None]]
    while stack:
        top = stack[-1]
        name, idx = top[0], top[1]
        line, tok = lines.next(f"'}}' closing joint {name!r} (opened on line {top[3]})")
        key = tok[0].upper()
        if key == "}":
            if top[4] is None:
                raise error(path, f"joint {name!r} (line {top[3]}) has no OFFSET.", line)
            joints[idx] = Joint(name, top[2], top[4], top[5], top[6])
            stack.pop()
        elif key == "OFFSET":
            top[4] = _floats(path, tok[1:], 3, f"OFFSET of joint {name!r}", line)
        elif key == "CHANNELS":
            top[5] = _channels(path, tok, name, line)
        elif key == "JOINT":
            child = _name(path, tok, line)
            lines.expect("{", f"after joint {child!r}")
            joints.append(None)
            stack.append([child, len(joints) - 1, idx, line, None, (), None])
        elif key == "END" and [t.upper() for t in tok] == ["END", "SITE"]:
            lines.expect("{", "after End Site")
            l2, t2 = lines.next("OFFSET of End Site")
            if t2[0].upper() != "OFFSET":
                raise error(path, f"expected OFFSET in End Site, got {' '.join(t2)!r}.", l2)
            top[6] = _floats(path, t2[1:], 3, f"End Site OFFSET of joint {name!r}", l2)
            lines.expect("}", "closing End Site")
        else:
            raise error(path, f"unexpected {' '.join(tok)!r} in joint {name!r}.", line)


def read_bvh(path, method: str = "slerp") -> Clip:
    """Read a BVH file: one rotation track per joint with rotation channels, one
    translation track per joint with position channels, and the skeleton.

    Parameters
    ----------
    path : str or PathLike
    method : {'slerp', 'squad', 'nlerp', 'step'}
        Interpolation method of the rotation tracks.

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "a.bvh")
    >>> with open(p, "w") as f:
    ...     _ = f.write("HIERARCHY\\nROOT Hips\\n{\\nOFFSET 0 0 0\\nCHANNELS 3 Zrotation "
    ...                 "Xrotation Yrotation\\nEnd Site\\n{\\nOFFSET 0 1 0\\n}\\n}\\nMOTION\\n"
    ...                 "Frames: 2\\nFrame Time: 0.5\\n0 0 0\\n90 0 0\\n")
    >>> clip = read_bvh(p)
    >>> clip.track("Hips").times
    array([0. , 0.5])
    """
    with open(path, encoding="utf-8", errors="replace") as f:
        lines = _Lines(path, f.read())
    line, tok = lines.next("HIERARCHY")
    if tok[0].upper() != "HIERARCHY":
        raise error(path, f"expected HIERARCHY, got {' '.join(tok)!r}.", line)
    joints: list = []
    while True:
        line, tok = lines.next("ROOT or MOTION")
        key = tok[0].upper()
        if key == "MOTION":
            break
        if key != "ROOT":
            raise error(path, f"expected ROOT or MOTION, got {' '.join(tok)!r}.", line)
        _joint(lines, _name(path, tok, line), -1, joints, line)
    if not joints:
        raise error(path, "no ROOT joint in the HIERARCHY.", line)
    names = [j.name for j in joints]
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise error(path, f"joint name {dup!r} appears twice in the HIERARCHY.")
    nframes, dt = _motion_header(lines)
    return _motion(path, lines, joints, nframes, dt, method)


def _motion_header(lines: _Lines):
    path = lines.path
    line, tok = lines.next("Frames:")
    if len(tok) != 2 or tok[0].lower() != "frames:":
        raise error(path, f"expected 'Frames: N', got {' '.join(tok)!r}.", line)
    try:
        nframes = int(tok[1])
    except ValueError:
        nframes = -1
    if nframes < 1:
        raise error(path, f"expected a positive frame count, got {tok[1]!r}.", line)
    line, tok = lines.next("Frame Time:")
    if len(tok) != 3 or [t.lower() for t in tok[:2]] != ["frame", "time:"]:
        raise error(path, f"expected 'Frame Time: SECONDS', got {' '.join(tok)!r}.", line)
    try:
        dt = float(tok[2])
    except ValueError:
        dt = math.nan
    if not (math.isfinite(dt) and dt > 0):
        raise error(path, f"expected a positive Frame Time, got {tok[2]!r}.", line)
    return nframes, dt


def _motion(path, lines: _Lines, joints: list, nframes: int, dt: float, method: str) -> Clip:
    rows = lines.items[lines.pos :]
    # Refuse a lying header before allocating anything for it.
    if len(rows) != nframes:
        raise error(
            path, f"'Frames: {nframes}' but the file holds {len(rows)} frame line(s)."
        )
    nchan = sum(len(j.channels) for j in joints)
    if nchan == 0:
        raise error(path, "no joint has any CHANNELS.")
    data = np.empty((nframes, nchan))
    for f, (line, tok) in enumerate(rows):
        if len(tok) != nchan:
            raise error(
                path, f"frame {f} has {len(tok)} values, the HIERARCHY declares {nchan} "
                "channels.", line
            )
        try:
            data[f] = [float(t) for t in tok]
        except ValueError:
            bad = next(t for t in tok if not _is_float(t))
            raise error(path, f"frame {f}: {bad!r} is not a number.", line) from None
    bad = ~np.isfinite(data)
    if bad.any():
        f, c = np.argwhere(bad)[0]
        raise error(path, f"frame {f}, channel {c} is not finite.", rows[f][0])
    times = np.arange(nframes, dtype=np.float64) * dt
    tracks, trans = [], []
    col = 0
    with reading(path):
        for j in joints:
            rot = [(i, c) for i, c in enumerate(j.channels) if c.endswith("rotation")]
            pos = [(i, c) for i, c in enumerate(j.channels) if c.endswith("position")]
            if rot:
                seq = "".join(c[0] for _, c in rot)
                # C order: a column selection is Fortran-ordered, and from_euler would
                # compile a specialisation for that layout
                ang = np.ascontiguousarray(data[:, [col + i for i, _ in rot]])
                q = from_euler(seq, ang[:, 0] if len(rot) == 1 else ang, degrees=True)
                tracks.append(Track(j.name, times, q, method))
            if pos:
                p = np.tile(np.asarray(j.offset, np.float64), (nframes, 1))
                for i, c in pos:
                    p[:, "XYZ".index(c[0])] = data[:, col + i]
                trans.append(TranslationTrack(j.name, times, p, "linear"))
            col += len(j.channels)
        return Clip(tracks, trans, joints, name="")


def _is_float(t: str) -> bool:
    try:
        float(t)
    except ValueError:
        return False
    return True

"""Writing BVH: a skeleton (given or made), Euler channels in degrees, fixed frame rate."""

from __future__ import annotations

import numpy as np

from ..euler import to_euler
from ._io import atomic_open
from .clip import Clip, Joint

__all__ = ["write_bvh"]

_DEFAULT_ROT = ("Zrotation", "Xrotation", "Yrotation")


def _skeleton(clip: Clip) -> list:
    """The clip's skeleton, extended (or made) so every track has a joint, in the
    depth-first order in which BVH lists joints and their channel values."""
    rot = {t.name for t in clip.tracks}
    pos = {t.name for t in clip.translations}
    joints = []
    for j in clip.skeleton or []:
        ch = list(j.channels)
        if j.name in pos and not any(c.endswith("position") for c in ch):
            ch = ["Xposition", "Yposition", "Zposition"] + ch
        r = [c[0] for c in ch if c.endswith("rotation")]
        if j.name in rot and len(r) < 3:
            # to_euler needs 3 axes: complete the joint's order with the missing axes
            axes = r + [a for a in "ZXY" if a not in r]
            ch = [c for c in ch if c.endswith("position")] + [a + "rotation" for a in axes]
        joints.append(Joint(j.name, j.parent, j.offset, tuple(ch), j.end_site))
    known = {j.name for j in joints}
    for name in [t.name for t in clip.tracks] + [t.name for t in clip.translations]:
        if name in known:
            continue
        known.add(name)
        ch = (["Xposition", "Yposition", "Zposition"] if name in pos else []) + (
            list(_DEFAULT_ROT) if name in rot else []
        )
        joints.append(Joint(name, 0 if joints else -1, (0.0, 0.0, 0.0), tuple(ch)))
    return _depth_first(joints)


def _depth_first(joints: list) -> list:
    children: dict[int, list] = {}
    for i, j in enumerate(joints):
        children.setdefault(j.parent, []).append(i)
    order: list = []
    stack = list(reversed(children.get(-1, [])))
    while stack:
        i = stack.pop()
        order.append(i)
        stack.extend(reversed(children.get(i, [])))
    new = {old: k for k, old in enumerate(order)}
    return [
        Joint(j.name, new.get(j.parent, -1), j.offset, j.channels, j.end_site)
        for j in (joints[i] for i in order)
    ]


def _frames(clip: Clip, fps):
    from .bake import bake_clip

    if fps is not None:
        clip = bake_clip(clip, fps)
    times = clip.shared_times()
    if times is None:
        raise ValueError(
            "BVH stores all joints at one fixed frame rate: pass `fps` (or bake the clip)."
        )
    if times.size == 1:
        return clip, 1.0 / 30.0 if fps is None else 1.0 / float(fps)
    step = np.diff(times)
    dt = float(step.mean())
    if np.abs(step - dt).max() > 1e-9 * max(1.0, abs(float(times[-1]))):
        raise ValueError(
            "BVH needs evenly spaced frames; the clip's times are not: pass `fps`."
        )
    return clip, (1.0 / float(fps) if fps is not None else dt)


def write_bvh(path, clip: Clip, fps=None) -> None:
    """Write ``clip`` as BVH, resampled at ``fps`` (or as it is when its tracks already
    share evenly spaced frame times).

    Rotations are written as Euler angles in degrees, in each joint's own channel order
    (``Zrotation Xrotation Yrotation`` for joints that had none). Without a skeleton, the
    first track becomes the root and the others its children, with zero offsets.

    Examples
    --------
    >>> import tempfile, os
    >>> from quatkit.animation import Clip, Track, read_bvh
    >>> clip = Clip([Track("Hips", [0, 1], [[0, 0, 0, 1], [0, 0, 1, 0]])])
    >>> p = os.path.join(tempfile.mkdtemp(), "out.bvh")
    >>> write_bvh(p, clip, fps=30)
    >>> read_bvh(p).track("Hips").times.size
    31
    """
    clip, dt = _frames(clip, fps)
    joints = _skeleton(clip)
    nframes = clip.shared_times().size
    cols = []
    by_name = {t.name: t for t in clip.tracks}
    for j in joints:
        tr = by_name.get(j.name)
        tp = clip.translation(j.name)
        rot = [c for c in j.channels if c.endswith("rotation")]
        ang = None
        if rot:
            seq = "".join(c[0] for c in rot)
            ang = (
                to_euler(tr.keys, seq, degrees=True, warn=False)
                if tr is not None
                else np.zeros((nframes, 3))
            )
        for c in j.channels:
            if c.endswith("rotation"):
                cols.append(ang[:, rot.index(c)])
            else:
                k = "XYZ".index(c[0])
                cols.append(tp.values[:, k] if tp is not None else np.full(nframes, j.offset[k]))
    with atomic_open(path, "w", encoding="utf-8", newline="\n") as f:
        f.write("HIERARCHY\n")
        _write_joints(f, joints)
        f.write(f"MOTION\nFrames: {nframes}\nFrame Time: {dt!r}\n")
        if cols:
            np.savetxt(f, np.column_stack(cols), fmt="%.10g", delimiter=" ")
        else:
            f.write("\n" * nframes)


def _write_joints(f, joints: list) -> None:
    def fmt(v) -> str:
        return " ".join(f"{x:.10g}" for x in v)

    depth = []
    last: dict[int, int] = {}  # depth -> the last joint written at it (the open one)
    for i, j in enumerate(joints):
        depth.append(0 if j.parent < 0 else depth[j.parent] + 1)
        # close the joints that are not ancestors of this one
        if i:
            for d in range(depth[i - 1], depth[i] - 1, -1):
                _close(f, joints, i, d, last[d])
        last[depth[i]] = i
        pad = _pad(depth[i])
        kind = "ROOT" if j.parent < 0 else "JOINT"
        f.write(f"{pad}{kind} {j.name}\n{pad}{{\n{pad}  OFFSET {fmt(j.offset)}\n")
        f.write(f"{pad}  CHANNELS {' '.join([str(len(j.channels)), *j.channels])}\n")
    for d in range(depth[-1], -1, -1):
        _close(f, joints, len(joints), d, last[d])


# Indentation stops growing past this depth: whitespace means nothing in BVH, and a deep
# chain of joints would otherwise make the output grow with the square of the depth.
MAX_INDENT = 32


def _pad(d: int) -> str:
    return "  " * min(d, MAX_INDENT)


def _close(f, joints: list, upto: int, d: int, k: int) -> None:
    """Close the open joint ``k`` at depth ``d`` (the last joint before ``upto`` at that
    depth), writing an End Site for it when it has one or no children."""
    j = joints[k]
    pad = _pad(d)
    leaf = k == upto - 1
    if j.end_site is not None or leaf:
        end = j.end_site if j.end_site is not None else (0.0, 0.0, 0.0)
        f.write(f"{pad}  End Site\n{pad}  {{\n{pad}    OFFSET ")
        f.write(" ".join(f"{x:.10g}" for x in end) + f"\n{pad}  }}\n")
    f.write(f"{pad}}}\n")

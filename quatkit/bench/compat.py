"""``quatkit.scipy`` as one more library row of ``quatkit bench``: the same calls as the
scipy row, on ``quatkit.scipy``'s classes, so a user sees what the one-line switch
``from quatkit.scipy import Rotation`` buys. Building the objects (``from_quat``) is the
*prepare* step: the table shows the operation alone and, in "incl. conv", with the
objects built inside the timing."""

from __future__ import annotations

import numpy as np

from .ops import SEQ, Impl

__all__ = ["impls"]


def impls() -> dict[str, Impl]:
    from quatkit.scipy import Rotation as R
    from quatkit.scipy import Slerp

    fq = R.from_quat

    def asq(r):
        return r.as_quat()

    def slerp(r0, r1, t):
        return r0 * R.from_rotvec((r0.inv() * r1).as_rotvec() * t[:, None])

    def tracks(keys, times, at):
        return [R.from_quat(k) for k in keys], list(times), at

    def sample_slerp(rots, times, at):
        return np.stack([Slerp(t, r)(at).as_quat() for r, t in zip(rots, times, strict=True)])

    f64 = dict(float64_only=True)  # as scipy, the layer computes in float64
    return {
        "rotate": Impl(lambda r, v: r.apply(v), prepare=lambda q, v: (fq(q), v), **f64),
        "rotate_one": Impl(lambda r, v: r.apply(v), prepare=lambda q, v: (fq(q), v), **f64),
        "multiply": Impl(
            lambda a, b: a * b, prepare=lambda a, b: (fq(a), fq(b)), output=asq, **f64
        ),  # fmt: skip
        "normalize": Impl(fq, output=asq, note="Rotation.from_quat normalises", **f64),
        "to_matrix": Impl(lambda r: r.as_matrix(), prepare=lambda q: (fq(q),), **f64),
        "from_matrix": Impl(R.from_matrix, output=asq, **f64),
        "from_euler": Impl(lambda e: R.from_euler(SEQ, e), output=asq, **f64),
        "to_euler": Impl(lambda r: r.as_euler(SEQ), prepare=lambda q: (fq(q),), **f64),
        "to_rotvec": Impl(lambda r: r.as_rotvec(), prepare=lambda q: (fq(q),), **f64),
        "from_rotvec": Impl(R.from_rotvec, output=asq, **f64),
        "slerp": Impl(
            slerp,
            prepare=lambda a, b, t: (fq(a), fq(b), t.astype(np.float64)),
            output=asq,
            note="via rotation vectors, as the scipy row",
            **f64,
        ),  # fmt: skip
        "sample_slerp": Impl(sample_slerp, prepare=tracks, note="Slerp per track", **f64),
    }

"""The operations ``quatkit bench`` times and each library's implementation of them.

An :class:`Op` makes its inputs in quatkit's layout (x, y, z, w) from the seeded
generators in :mod:`quatkit.bench.data`. Each :class:`Impl` may first *prepare* them
(conversion into that library's own objects, timed separately and reported as the
conversion cost), then *run* the operation through the library's fastest public API;
*output* turns the result back into quatkit's layout for the correctness gate (untimed).
The scipy implementation is the reference every other result is checked against.

Peers (numpy-quaternion, quaternionic, rowan) live in :mod:`quatkit.bench.peers`; every
library import happens inside a function, so this registry loads without them.
"""

from __future__ import annotations

import importlib.util

import numpy as np

from . import data
from .spec import SEQ, Impl, Op, same

__all__ = ["LIBS", "MODULES", "Impl", "Op", "registry", "available", "core_ops"]

LIBS = ("quatkit", "scipy", "numpy-quaternion", "quaternionic", "rowan", "quatkit.scipy")
MODULES = {
    "quatkit": "quatkit",
    "scipy": "scipy",
    "numpy-quaternion": "quaternion",
    "quaternionic": "quaternionic",
    "rowan": "rowan",
    "quatkit.scipy": "scipy",  # the compatible layer needs scipy
}
REFERENCE = "scipy"


def available(lib: str) -> bool:
    """Whether ``lib`` can be imported here (without importing it)."""
    return importlib.util.find_spec(MODULES[lib]) is not None


# ---------------------------------------------------------------- inputs


def _unnormalized(n, dt):
    q = data.quats(n, np.float64)
    scale = np.random.default_rng([data.SEED, 61]).uniform(0.5, 2.0, (n, 1))
    return ((q * scale).astype(dt),)


def _make(name: str):
    return {
        "rotate": lambda n, dt: (data.quats(n, dt), data.vectors(n, dt)),
        "rotate_one": lambda n, dt: (data.quats(1, dt)[0], data.vectors(n, dt)),
        "multiply": lambda n, dt: (data.quats(n, dt), data.quats(n, dt, salt=1)),
        "normalize": _unnormalized,
        "to_matrix": lambda n, dt: (data.quats(n, dt),),
        "from_matrix": lambda n, dt: (data.matrices(n, dt),),
        "from_euler": lambda n, dt: (data.euler_angles(n, dt),),
        "to_euler": lambda n, dt: (data.quats(n, dt),),
        "to_rotvec": lambda n, dt: (data.quats(n, dt),),
        "from_rotvec": lambda n, dt: (data.rotvecs(n, dt),),
        "slerp": lambda n, dt: data.slerp_args(n, dt),
        "sample_slerp": lambda n, dt: data.tracks(n, dt),
        "sample_squad": lambda n, dt: data.tracks(n, dt),
    }[name]


# ---------------------------------------------------------------- quatkit and scipy


def _quatkit_impls() -> dict[str, Impl]:
    import quatkit as qk

    out = {
        "rotate": Impl(qk.rotate),
        "rotate_one": Impl(qk.rotate),
        "multiply": Impl(qk.multiply),
        "normalize": Impl(qk.normalize),
        "to_matrix": Impl(qk.to_matrix),
        "from_matrix": Impl(qk.from_matrix),
        "from_euler": Impl(lambda e: qk.from_euler(SEQ, e)),
        "to_euler": Impl(lambda q: qk.to_euler(q, SEQ)),
        "to_rotvec": Impl(qk.to_rotvec),
        "from_rotvec": Impl(qk.from_rotvec),
    }
    out["slerp"] = Impl(qk.slerp)
    out["sample_slerp"] = Impl(lambda k, t, a: qk.sample_tracks(k, t, a, method="slerp"))
    out["sample_squad"] = Impl(lambda k, t, a: qk.sample_tracks(k, t, a, method="squad"))
    return out


def _scipy_slerp(r0, r1, t):
    from scipy.spatial.transform import Rotation as R

    # q0 (q0⁻¹ q1)ᵗ with the power taken through the rotation vector (angle ≤ π, so
    # the shortest arc): scipy has no element-wise slerp.
    return r0 * R.from_rotvec((r0.inv() * r1).as_rotvec() * t[:, None])


def _scipy_tracks(keys, times, at):
    from scipy.spatial.transform import Rotation as R

    return [R.from_quat(k) for k in keys], list(times), at


def _scipy_sample_slerp(rots, times, at):
    from scipy.spatial.transform import Slerp

    return np.stack([Slerp(t, r)(at).as_quat() for r, t in zip(rots, times, strict=True)])


def _scipy_impls() -> dict[str, Impl]:
    from scipy.spatial.transform import Rotation as R

    fq = R.from_quat
    asq = _scipy_quat
    out = {
        "rotate": Impl(lambda r, v: r.apply(v), prepare=lambda q, v: (fq(q), v)),
        "rotate_one": Impl(lambda r, v: r.apply(v), prepare=lambda q, v: (fq(q), v)),
        "multiply": Impl(lambda a, b: a * b, prepare=lambda a, b: (fq(a), fq(b)), output=asq),
        "normalize": Impl(fq, output=asq, note="Rotation.from_quat normalises"),
        "to_matrix": Impl(lambda r: r.as_matrix(), prepare=lambda q: (fq(q),)),
        "from_matrix": Impl(R.from_matrix, output=asq),
        "from_euler": Impl(lambda e: R.from_euler(SEQ, e), output=asq),
        "to_euler": Impl(lambda r: r.as_euler(SEQ), prepare=lambda q: (fq(q),)),
        "to_rotvec": Impl(lambda r: r.as_rotvec(), prepare=lambda q: (fq(q),)),
        "from_rotvec": Impl(R.from_rotvec, output=asq),
        "slerp": Impl(
            _scipy_slerp,
            prepare=lambda a, b, t: (fq(a), fq(b), t.astype(np.float64)),
            output=asq,
            note="via rotation vectors",
        ),
        "sample_slerp": Impl(_scipy_sample_slerp, prepare=_scipy_tracks, note="Slerp per track"),
    }
    from .squad_ref import scipy_sample_squad

    out["sample_squad"] = Impl(
        scipy_sample_squad, prepare=_scipy_tracks, note="article's formula on Rotation"
    )
    return out


def _scipy_quat(r) -> np.ndarray:
    return r.as_quat()


def core_ops() -> list[str]:
    """Names of the ops outside interpolation (those are :data:`INTERP_OPS`)."""
    return [
        "rotate", "rotate_one", "multiply", "normalize", "to_matrix", "from_matrix",
        "from_euler", "to_euler", "to_rotvec", "from_rotvec",
    ]


_SPECS = {
    # name: (title, (read, written) floats per element, compare, memory_bound, total)
    "rotate": ("rotate, paired", (7, 3), "array", True, True),
    "rotate_one": ("rotate, one quaternion", (3, 3), "array", True, True),
    "multiply": ("multiply", (8, 4), "quat", True, False),
    "normalize": ("normalize", (4, 4), "quat", True, False),
    "to_matrix": ("to_matrix", (4, 9), "array", True, False),
    "from_matrix": ("from_matrix", (9, 4), "quat", True, False),
    "from_euler": (f"from_euler '{SEQ}'", (3, 4), "quat", False, False),
    "to_euler": (f"to_euler '{SEQ}'", (4, 3), "array", False, False),
    "to_rotvec": ("to_rotvec", (4, 3), "rotvec", False, False),
    "from_rotvec": ("from_rotvec", (3, 4), "quat", False, False),
    "slerp": ("slerp, element-wise", (9, 4), "quat", False, False),
    "sample_slerp": ("keyframes, slerp", (1, 4), "quat", False, False),
    "sample_squad": ("keyframes, squad", (1, 4), "quat", False, False),
}
INTERP_OPS = ("slerp", "sample_slerp", "sample_squad")


def registry(libs=LIBS) -> tuple[dict[str, Op], list[str]]:
    """All ops with the implementations of the installed ``libs``, and notes on what was
    left out (a library not installed)."""
    notes = []
    ops: dict[str, Op] = {}
    for name, (title, io, cmp, mem, total) in _SPECS.items():
        elements = data_elements if name.startswith("sample_") else same
        ops[name] = Op(name, title, _make(name), io, cmp, mem, total, elements=elements)
    tables = {"quatkit": _quatkit_impls, "scipy": _scipy_impls}
    from . import peers

    tables.update(peers.TABLES)
    from . import compat

    tables["quatkit.scipy"] = compat.impls
    for lib in LIBS:
        if lib not in libs and lib != REFERENCE:
            continue
        if not available(lib):
            if lib in libs:
                notes.append(f"{lib} not installed (pip install \"quatkit[bench]\")")
            continue
        for name, impl in tables[lib]().items():
            if name in ops:
                ops[name].impls[lib] = impl
    return ops, notes


def data_elements(n: int) -> int:
    t, s = data.track_shape(n)
    return t * s

"""numpy-quaternion, quaternionic and rowan, each through its own fastest public API.

All three store quaternions as (w, x, y, z); reordering quatkit's (x, y, z, w) input
and building the library's objects is the *prepare* step (timed separately), turning
results back is the untimed *output* step. Ops a library has no counterpart for (for
instance numpy-quaternion's Euler angles are z-y-z only) are simply not listed.
"""

from __future__ import annotations

import contextlib
import importlib.util
import os
import tempfile

import numpy as np

from .spec import SEQ, Impl

__all__ = ["TABLES"]


def _wxyz(q: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(q[..., [3, 0, 1, 2]])


def _xyzw(q) -> np.ndarray:
    return np.asarray(q)[..., [1, 2, 3, 0]]


def _rotvec_from_axis_angle(res) -> np.ndarray:
    axes, angles = res
    return axes * np.asarray(angles)[..., None]


# ---------------------------------------------------------------- numpy-quaternion


def _nq() -> dict[str, Impl]:
    import quaternion as nq

    def arr(q):
        return nq.as_quat_array(_wxyz(q))

    def out(r):
        return _xyzw(nq.as_float_array(r))

    def shortest(q0, q1):
        d = np.einsum("ij,ij->i", nq.as_float_array(q0), nq.as_float_array(q1))
        return np.where(d < 0, -q1, q1)

    f64 = dict(float64_only=True)
    return {
        "rotate": Impl(
            lambda r, v: nq.as_vector_part(r * nq.from_vector_part(v) * r.conjugate()),
            prepare=lambda q, v: (arr(q), v), note="R v R̄ (its advice for paired)", **f64,
        ),
        "rotate_one": Impl(
            nq.rotate_vectors, prepare=lambda q, v: (arr(q)[()], v), **f64
        ),
        "multiply": Impl(lambda a, b: a * b, prepare=lambda a, b: (arr(a), arr(b)),
                         output=out, **f64),
        "normalize": Impl(np.normalized, prepare=lambda q: (arr(q),), output=out, **f64),
        "to_matrix": Impl(nq.as_rotation_matrix, prepare=lambda q: (arr(q),), **f64),
        "from_matrix": Impl(
            lambda m: nq.from_rotation_matrix(m, nonorthogonal=False), output=out,
            note="nonorthogonal=False", **f64,
        ),
        "to_rotvec": Impl(nq.as_rotation_vector, prepare=lambda q: (arr(q),), **f64),
        "from_rotvec": Impl(nq.from_rotation_vector, output=out, **f64),
        "slerp": Impl(
            # the element-wise ufunc numpy-quaternion registers as numpy.slerp_vectorized
            lambda a, b, t: np.slerp_vectorized(a, shortest(a, b), t),
            prepare=lambda a, b, t: (arr(a), arr(b), t), output=out,
            note="slerp_vectorized after a sign flip to the shortest arc", **f64,
        ),
    }


# ---------------------------------------------------------------- quaternionic


def _lock_folders(package: str) -> list[str]:
    """Where a lock for ``package``'s numba cache is looked for, first to last: numba's
    cache folder when ``NUMBA_CACHE_DIR`` sets it, the package's own ``__pycache__``
    (numba's default place for it), the temporary folder."""
    folders = []
    cache_dir = os.environ.get("NUMBA_CACHE_DIR", "").strip()
    if cache_dir:
        folders.append(cache_dir)
    spec = importlib.util.find_spec(package)
    for loc in (spec.submodule_search_locations or []) if spec is not None else []:
        folders.append(os.path.join(loc, "__pycache__"))
    folders.append(tempfile.gettempdir())
    return folders


@contextlib.contextmanager
def _one_process_at_a_time(name: str, folders=None):
    """Hold an exclusive lock on ``quatkit-<name>.lock`` in the first of ``folders``
    (default: the temporary folder) where that file can be opened, the folder made if
    it is missing (so that processes that start before and after another one made it
    choose alike); where none can, or the file system has no locks, nothing is held."""
    fd = None
    try:
        import fcntl
    except ImportError:  # Windows: no lock
        fcntl = None
    for folder in (folders or [tempfile.gettempdir()]) if fcntl is not None else []:
        try:  # the folder made if missing: every process then picks the same one
            os.makedirs(folder, exist_ok=True)
            fd = os.open(os.path.join(folder, f"quatkit-{name}.lock"),
                         os.O_RDWR | os.O_CREAT, 0o666)  # fmt: skip
            break
        except OSError:
            continue
    try:
        if fd is not None:
            with contextlib.suppress(OSError):
                fcntl.lockf(fd, fcntl.LOCK_EX)
        yield
    finally:
        if fd is not None:
            os.close(fd)  # releases the lock


def _lock_caches_of(package: str, roots=()) -> list:
    """Make the disk-cache saves and loads of every numba function of ``package`` found
    from its modules and from the classes ``roots`` (properties and wrappers followed)
    hold quatkit's cache lock (:func:`quatkit._kernels._jit._lock_cache_file`): the ones
    compiled on a first call, after the import. Returns the functions found."""
    import sys

    from numba.core.dispatcher import Dispatcher

    from .._kernels._jit import _lock_cache_file

    seen: dict[int, Dispatcher] = {}

    def visit(obj, depth: int) -> None:
        if isinstance(obj, Dispatcher):
            if id(obj) not in seen:
                seen[id(obj)] = obj
                cf = getattr(getattr(obj, "_cache", None), "_cache_file", None)
                if cf is not None and not getattr(cf, "_quatkit_locked", False):
                    _lock_cache_file(obj)  # once: a second lock's release would end both
                    cf._quatkit_locked = True
            return
        if depth > 4:
            return
        if isinstance(obj, (property, staticmethod, classmethod)):
            obj = obj.fget if isinstance(obj, property) else obj.__func__
        inner = getattr(obj, "__wrapped__", None)
        if inner is not None:
            visit(inner, depth + 1)
        for cell in getattr(obj, "__closure__", None) or ():
            try:
                visit(cell.cell_contents, depth + 1)
            except ValueError:  # an empty cell
                pass

    for modname, mod in list(sys.modules.items()):
        if modname == package or modname.startswith(package + "."):
            for value in list(vars(mod).values()):
                visit(value, 0)
    for root in roots:
        for cls in root.__mro__:
            for value in list(vars(cls).values()):
                visit(value, 0)
    return list(seen.values())


def _qn() -> dict[str, Impl]:
    # quaternionic compiles its kernels into numba's disk cache, several specialisations
    # of one function each, whose saves are not safe between processes: two processes
    # importing it on a cold cache at once (the workers of a test run) left an index
    # naming the other specialisation's machine code, and every later import crashed in
    # `np.log` of a quaternion array. Its import (which compiles most of them) holds a
    # lock beside the cache, so the second process loads what the first saved; the
    # functions it compiles on their first call save and load under quatkit's own
    # cache lock.
    with _one_process_at_a_time("import-quaternionic", _lock_folders("quaternionic")):
        import quaternionic as qn

    _lock_caches_of("quaternionic", (qn.array,))

    A = qn.array

    def arr(q):
        return A(_wxyz(q))

    def out(r):
        return _xyzw(r.ndarray)

    def shortest(q0, q1):
        d = np.einsum("ij,ij->i", q0.ndarray, q1.ndarray)
        return A(np.where((d < 0)[:, None], -q1.ndarray, q1.ndarray))

    f64 = dict(float64_only=True)
    return {
        "rotate": Impl(
            lambda r, v: (r * A.from_vector_part(v) * r.conj()).vector,
            prepare=lambda q, v: (arr(q), v), note="R v R̄ (rotate() is all-pairs)", **f64,
        ),
        "rotate_one": Impl(lambda r, v: r.rotate(v), prepare=lambda q, v: (arr(q), v), **f64),
        "multiply": Impl(lambda a, b: a * b, prepare=lambda a, b: (arr(a), arr(b)),
                         output=out, **f64),
        "normalize": Impl(lambda q: q.normalized, prepare=lambda q: (arr(q),), output=out,
                          **f64),
        "to_matrix": Impl(lambda q: q.to_rotation_matrix, prepare=lambda q: (arr(q),), **f64),
        "from_matrix": Impl(A.from_rotation_matrix, output=out, **f64),
        "to_rotvec": Impl(lambda q: q.to_rotation_vector, prepare=lambda q: (arr(q),), **f64),
        "from_rotvec": Impl(A.from_rotation_vector, output=out, **f64),
        "slerp": Impl(
            lambda a, b, t: qn.slerp(a, shortest(a, b), t),
            prepare=lambda a, b, t: (arr(a), arr(b), t), output=out,
            note="after a sign flip to the shortest arc", **f64,
        ),
    }


# ---------------------------------------------------------------- rowan


def _rowan() -> dict[str, Impl]:
    import rowan

    def one(q):
        return (_wxyz(q),)

    def euler(e):
        return rowan.from_euler(e[:, 0], e[:, 1], e[:, 2], convention=SEQ, axis_type="extrinsic")

    def axis_angle(rv):
        th = np.linalg.norm(rv, axis=-1)
        safe = np.where(th > 0, th, 1.0)[:, None]
        return rv / safe, th

    return {
        "rotate": Impl(rowan.rotate, prepare=lambda q, v: (_wxyz(q), v)),
        "rotate_one": Impl(rowan.rotate, prepare=lambda q, v: (_wxyz(q), v)),
        "multiply": Impl(rowan.multiply, prepare=lambda a, b: (_wxyz(a), _wxyz(b)),
                         output=_xyzw),
        "normalize": Impl(rowan.normalize, prepare=one, output=_xyzw),
        "to_matrix": Impl(rowan.to_matrix, prepare=one),
        "from_matrix": Impl(lambda m: rowan.from_matrix(m, require_orthogonal=False),
                            output=_xyzw, note="require_orthogonal=False"),
        "from_euler": Impl(euler, output=_xyzw),
        "to_euler": Impl(lambda q: rowan.to_euler(q, convention=SEQ, axis_type="extrinsic"),
                         prepare=one),
        "to_rotvec": Impl(rowan.to_axis_angle, prepare=one, output=_rotvec_from_axis_angle,
                          note="to_axis_angle"),
        "from_rotvec": Impl(rowan.from_axis_angle, prepare=axis_angle, output=_xyzw,
                            note="from_axis_angle"),
        "slerp": Impl(
            lambda a, b, t: rowan.interpolate.slerp(a, b, t, ensure_shortest=True),
            prepare=lambda a, b, t: (_wxyz(a), _wxyz(b), t), output=_xyzw,
        ),
    }


TABLES = {"numpy-quaternion": _nq, "quaternionic": _qn, "rowan": _rowan}

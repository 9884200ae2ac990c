"""Start-up costs, each in fresh processes, with a cold numba cache (``NUMBA_CACHE_DIR``
pointing at an empty folder) and a warm one (the same folder after a first run).

Rows (choose with ``--rows``, comma-separated):

``import``   ``import quatkit`` against ``import numba`` (seconds inside the process), and
             what numba's first use costs after its import (its registries, which
             import scipy.linalg): the floor under every first call.
``help``     ``quatkit --help`` and every sub-command's ``--help`` (wall time).
``first``    the first call of every public function of ``quatkit.__all__`` and of
             ``quatkit.interpolate.sample_tracks`` on 1000 elements, after
             ``import quatkit``. ``load`` is the time of the ``quatkit.<name>`` access
             that imports the function's module (``import quatkit`` itself is lazy),
             ``call`` the call itself; with the compile count (specialisations compiled
             and loaded from the cache).
``rotate``   ``quatkit rotate`` of a 10-point ``.npy`` file (wall time).
``bake``     ``quatkit bake`` of a 455-frame, 19-joint BVH to ``.glb`` (wall time);
             ``--bvh PATH`` names the input, else one of that size is generated.
``warmup``   ``quatkit warmup`` (wall time, with the counts it prints).
``compile``  not a target: ``quatkit warmup`` on a cold cache under a numba compile
             listener, the kernels by compile time, slowest first.

Cold figures are the median of ``--cold-repeat`` runs (each in a new empty cache), warm
ones the median of ``--repeat`` runs. ``--quick``: the five first calls of the issue's
table, one cold and three warm runs, no ``warmup``/``compile`` rows.

    python benchmarks/bench_startup.py                # everything (about 10 minutes)
    python benchmarks/bench_startup.py --quick
    python benchmarks/bench_startup.py --rows help,import,rotate
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

from quatkit.bench.machine import cpu_name

ROWS = ("import", "help", "first", "rotate", "bake", "warmup", "compile")
DEFAULT_ROWS = ("import", "help", "first", "rotate", "bake", "warmup")
SUBCOMMANDS = ("info", "warmup", "bench", "rotate", "bake")
QUICK_FIRST = ("rotate", "to_euler", "squad", "slerp", "interpolate.sample_tracks")
# the real capture of the issue, where the checkout has the shared data folder beside it
REAL_BVH = os.path.join(
    os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
    "shared", "realdata", "bvh", "mocapbank_walk.bvh",
)
N = 1000
KEEP_ENV = False  # --keep-env: pass PYTHONDONTWRITEBYTECODE on to the children

# (cold, warm) targets in seconds; None: no target
TARGETS = {
    "first": (1.5, 0.35),
    "first:sample_tracks": (2.5, 0.35),
    "rotate": (None, 0.8),
    "bake": (2.5, 0.9),
    "help": (None, 0.25),
    "warmup": (45.0, None),
}

# Inputs of each public function on N elements; `q`, `p` unit quaternions, `v` vectors,
# `t` parameters, `m` matrices, `e` Euler angles (all built before the timed call).
CALLS = {
    "identity": "f(N)",
    "random": "f(N, rng=0)",
    "multiply": "f(q, p)",
    "conjugate": "f(q)",
    "inverse": "f(q)",
    "norm": "f(q)",
    "normalize": "f(q)",
    "dot": "f(q, p)",
    "exp": "f(q)",
    "log": "f(q)",
    "power": "f(q, t)",
    "angle": "f(q)",
    "angle_between": "f(q, p)",
    "canonical": "f(q)",
    "is_unit": "f(q)",
    "rotate": "f(q, v)",
    "from_axis_angle": "f(v, t)",
    "to_axis_angle": "f(q)",
    "from_rotvec": "f(v)",
    "to_rotvec": "f(q)",
    "from_matrix": "f(m)",
    "to_matrix": "f(q)",
    "from_euler": "f('xyz', e)",
    "to_euler": "f(q, 'xyz')",
    "GimbalLockWarning": None,  # a class, not a function
    "from_two_vectors": "f(v, v[::-1].copy())",
    "from_wxyz": "f(q)",
    "to_wxyz": "f(q)",
    "from_scipy": "f(R)",
    "to_scipy": "f(q)",
    "slerp": "f(q, p, t)",
    "nlerp": "f(q, p, t)",
    "squad": "f(q, p, q, p, t)",
    "squad_controls": "f(q)",
    "unflip": "f(q)",
    "sample_tracks": "f(q[None], k, np.linspace(0.0, N - 1.0, N))",
    "angular_velocity": "f(q, 0.01)",
    "integrate": "f(q[0], v, 0.01)",
}

_FIRST_CALL = r"""
import json, sys, time
t0 = time.perf_counter()
import quatkit
t_import = time.perf_counter() - t0
import numpy as np
N = {n}
rng = np.random.default_rng(0)
q = rng.standard_normal((N, 4)); q /= np.linalg.norm(q, axis=1, keepdims=True)
p = rng.standard_normal((N, 4)); p /= np.linalg.norm(p, axis=1, keepdims=True)
v = rng.standard_normal((N, 3)); t = rng.uniform(0, 1, N); e = rng.uniform(-1, 1, (N, 3))
k = np.arange(N, dtype=np.float64)
x, y, z, w = q.T  # rotation matrices by the textbook formula: no scipy before the call
m = np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
              2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
              2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
             axis=1).reshape(N, 3, 3)
if {name!r} == "from_scipy":  # its input is a scipy Rotation (scipy loads before the call)
    from scipy.spatial.transform import Rotation
    R = Rotation.from_quat(q)
t1 = time.perf_counter()
obj = quatkit
for part in {name!r}.split("."):
    obj = getattr(obj, part)
f = obj
t2 = time.perf_counter()
{call}
t3 = time.perf_counter()
from quatkit._kernels import _jit
compiled, loaded = _jit.cache_counts()
print(json.dumps(dict(import_=t_import, load=t2 - t1, call=t3 - t2, compiled=compiled,
                      loaded=loaded)))
"""

# What numba itself costs before any kernel runs, not counting `import numba`: the target
# context's registries, loaded on the first compile or cache load, import scipy.linalg
# (numba.np.arraymath checks for BLAS at import).
_NUMBA_FLOOR = r"""
import json, time
import numba
t0 = time.perf_counter()
import scipy.linalg.cython_blas
t1 = time.perf_counter()
from numba.core.registry import cpu_target
cpu_target.target_context.refresh()
t2 = time.perf_counter()
print(json.dumps(dict(blas=t1 - t0, refresh=t2 - t0)))
"""

_COMPILE_TABLE = r"""
import json, time
import numba.core.event as ev
events, stack = [], []
class Timer(ev.Listener):
    def on_start(self, event):
        stack.append(time.perf_counter())
    def on_end(self, event):
        d = event.data["dispatcher"]
        t = time.perf_counter() - stack.pop()
        if not stack:  # top level: the time includes everything compiled for it
            events.append((f"{d.py_func.__module__}.{d.py_func.__qualname__}",
                           str(event.data["args"]), t))
ev.register("numba:compile", Timer())
from quatkit._cli_tools import warmup
compiled, loaded, seconds = warmup()
print(json.dumps(dict(compiled=compiled, seconds=seconds, events=events)))
"""


def quatkit_command() -> list[str]:
    exe = os.path.join(os.path.dirname(sys.executable), "quatkit")
    return [exe] if os.path.exists(exe) else [sys.executable, "-m", "quatkit"]


def run(cmd, cache: str, timeout: float = 1800) -> tuple[float, str]:
    """Wall time and stdout of ``cmd`` in a fresh process using the numba cache ``cache``."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    if not KEEP_ENV:
        env.pop("PYTHONDONTWRITEBYTECODE", None)  # a user's Python keeps .pyc files
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=timeout)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({r.returncode}):\n{r.stderr}")
    return wall, r.stdout


class Caches:
    """Empty cache folders under one temporary directory."""

    def __init__(self):
        self.root = tempfile.mkdtemp(prefix="quatkit-startup-")
        self.count = 0

    def fresh(self) -> str:
        self.count += 1
        path = os.path.join(self.root, f"cache{self.count}")
        os.mkdir(path)
        return path

    def close(self) -> None:
        shutil.rmtree(self.root, ignore_errors=True)


def cold_warm(measure, caches: Caches, cold_repeat: int, repeat: int, cold=True):
    """Medians of ``measure(cache) -> dict`` over cold runs (each in a new cache) and warm
    runs (in the last cold run's cache); each value of the dicts is a median."""
    cache = caches.fresh()
    colds = []
    for i in range(cold_repeat if cold else 1):
        if i:
            cache = caches.fresh()
        colds.append(measure(cache))
    warms = [measure(cache) for _ in range(repeat)]

    def med(runs):
        return {k: statistics.median(r[k] for r in runs) for k in runs[0]}

    return (med(colds) if cold else None), med(warms)


# ------------------------------------------------------------------------------- rows


def row_import(caches, args):
    out = []
    for mod in ("numba", "quatkit"):
        code = f"import time; t = time.perf_counter(); import {mod}; print(time.perf_counter() - t)"
        cmd = [sys.executable, "-c", code]

        def measure(cache, cmd=cmd):
            return {"t": float(run(cmd, cache)[1])}

        _, warm = cold_warm(measure, caches, 1, max(args.repeat, 5), cold=False)
        out.append((f"import {mod}", warm["t"]))
    (_, numba_t), (_, qk_t) = out

    def floor(cache):
        return json.loads(run([sys.executable, "-c", _NUMBA_FLOOR], cache)[1])

    _, fl = cold_warm(floor, caches, 1, max(args.repeat, 5), cold=False)
    return [
        ("import numba", None, numba_t, None, ""),
        ("import quatkit", None, qk_t, ("import", numba_t + 0.05), "≤ numba + 0.05"),
        ("numba first use: scipy.linalg (of which)", None, fl["blas"], None, ""),
        ("numba first use: registries, in all", None, fl["refresh"], None, ""),
    ]


def row_help(caches, args):
    rows = []
    for sub in ("",) + SUBCOMMANDS:
        cmd = quatkit_command() + ([sub] if sub else []) + ["--help"]

        def measure(cache, cmd=cmd):
            return {"t": run(cmd, cache)[0]}

        _, warm = cold_warm(measure, caches, 1, max(args.repeat, 5), cold=False)
        rows.append((f"quatkit {sub + ' ' if sub else ''}--help", None, warm["t"],
                     TARGETS["help"], ""))  # fmt: skip
    return rows


def row_first(caches, args):
    import quatkit

    names = [n for n in quatkit.__all__ if CALLS.get(n)] + ["interpolate.sample_tracks"]
    if args.quick:
        names = list(QUICK_FIRST)
    rows = []
    for name in names:
        base = name.rsplit(".", 1)[-1]
        code = _FIRST_CALL.format(n=N, name=name, call=CALLS[base])
        cmd = [sys.executable, "-c", code]

        def measure(cache, cmd=cmd):
            return json.loads(run(cmd, cache)[1])

        cold, warm = cold_warm(measure, caches, args.cold_repeat, args.repeat)
        target = TARGETS["first:sample_tracks" if base == "sample_tracks" else "first"]
        rows.append((f"first call {name}", cold, warm, target, ""))
        if args.verbose:
            print(f"  {name}: cold {cold['call']:.2f} s, warm {warm['call']:.2f} s", flush=True)
    return rows


def _write_npy(folder: str) -> str:
    import numpy as np

    path = os.path.join(folder, "points10.npy")
    np.save(path, np.random.default_rng(0).standard_normal((10, 3)))
    return path


def row_rotate(caches, args):
    src = _write_npy(caches.root)
    dst = os.path.join(caches.root, "points10-out.npy")
    cmd = quatkit_command() + ["rotate", src, "-o", dst, "--axis-angle", "0,0,1,90",
                               "--degrees", "--force"]  # fmt: skip

    def measure(cache):
        return {"t": run(cmd, cache)[0]}

    cold, warm = cold_warm(measure, caches, args.cold_repeat, args.repeat)
    return [("quatkit rotate 10-point .npy", cold["t"], warm["t"], TARGETS["rotate"], "")]


def synthetic_bvh(path: str, frames: int = 455, joints: int = 19) -> None:
    """A BVH of ``joints`` joints (a root with 6 channels, the others ZXY rotations in a
    tree of chains) and ``frames`` frames at 30 fps, random smooth angles."""
    import numpy as np

    lines = ["HIERARCHY"]

    def joint(i: int, depth: int, children: list[int]) -> None:
        pad = "  " * depth
        kind = "ROOT" if i == 0 else "JOINT"
        lines.append(f"{pad}{kind} j{i}")
        lines.append(pad + "{")
        lines.append(f"{pad}  OFFSET 0.0 {0.0 if i == 0 else 10.0} 0.0")
        chans = "6 Xposition Yposition Zposition" if i == 0 else "3"
        lines.append(f"{pad}  CHANNELS {chans} Zrotation Xrotation Yrotation")
        kids = tree.get(i, [])
        for c in kids:
            joint(c, depth + 1, tree.get(c, []))
        if not kids:
            lines.append(f"{pad}  End Site")
            lines.append(pad + "  {")
            lines.append(f"{pad}    OFFSET 0.0 5.0 0.0")
            lines.append(pad + "  }")
        lines.append(pad + "}")

    # root 0 with five chains of lengths 4, 4, 4, 3, 3 (18 joints + root)
    tree, nxt = {}, 1
    for length in (4, 4, 4, 3, 3):
        parent = 0
        for _ in range(length):
            tree.setdefault(parent, []).append(nxt)
            parent, nxt = nxt, nxt + 1
    assert nxt == joints
    joint(0, 0, tree.get(0, []))
    rng = np.random.default_rng(0)
    t = np.arange(frames) / 30.0
    phase = rng.uniform(0, 2 * np.pi, (joints * 3,))
    amp = rng.uniform(5, 40, (joints * 3,))
    ang = amp * np.sin(2 * np.pi * 0.8 * t[:, None] + phase)
    pos = np.stack([t * 50.0, 90 + 2 * np.sin(6 * t), np.zeros_like(t)], axis=1)
    lines += ["MOTION", f"Frames: {frames}", "Frame Time: 0.033333"]
    for f in range(frames):
        lines.append(" ".join(f"{x:.4f}" for x in np.concatenate([pos[f], ang[f]])))
    with open(path, "w", encoding="ascii") as fh:
        fh.write("\n".join(lines) + "\n")


def row_bake(caches, args):
    src = args.bvh
    label = "given BVH"
    if src is None and os.path.exists(REAL_BVH):
        src, label = REAL_BVH, os.path.basename(REAL_BVH)
    if src is None:
        src, label = os.path.join(caches.root, "walk455.bvh"), "generated 455x19 BVH"
        synthetic_bvh(src)
    dst = os.path.join(caches.root, "baked.glb")
    cmd = quatkit_command() + ["bake", src, "-o", dst, "--fps", "30"]

    def measure(cache):
        return {"t": run(cmd, cache)[0]}

    cold, warm = cold_warm(measure, caches, args.cold_repeat, args.repeat)
    return [(f"quatkit bake {label} -> .glb", cold["t"], warm["t"], TARGETS["bake"], "")]


def row_warmup(caches, args):
    cmd = quatkit_command() + ["warmup"]

    def measure(cache):
        wall, out = run(cmd, cache, timeout=3600)
        words = out.split()
        return {"t": wall, "compiled": int(words[1]), "loaded": int(words[5])}

    cold, warm = cold_warm(measure, caches, 1, args.repeat)
    return [("quatkit warmup", cold, warm, TARGETS["warmup"], "")]


def row_compile(caches, args):
    wall, out = run([sys.executable, "-c", _COMPILE_TABLE], caches.fresh(), timeout=3600)
    doc = json.loads(out)
    per: dict[str, list] = {}
    for name, _sig, t in doc["events"]:
        per.setdefault(name, []).append(t)
    print(f"\ncold compile times of `quatkit warmup` ({doc['compiled']} specialisations, "
          f"{doc['seconds']:.1f} s), by kernel, slowest first (each top-level compile "
          "includes the helpers it compiles):")
    print(f"  {'kernel':<58} {'specs':>5} {'total s':>8} {'max s':>6}")
    for name, ts in sorted(per.items(), key=lambda kv: -sum(kv[1]))[: args.top]:
        print(f"  {name:<58} {len(ts):>5} {sum(ts):>8.2f} {max(ts):>6.2f}")
    return []


# ----------------------------------------------------------------------------- output


def _fmt(x, key="t") -> str:
    if x is None:
        return "—"
    if isinstance(x, dict):
        if "call" in x:
            return f"{x['call']:.2f} (+{x['load']:.2f} load, {x['compiled']}c/{x['loaded']}l)"
        if "compiled" in x:
            return f"{x['t']:.1f} (compiled {x['compiled']}, loaded {x['loaded']})"
        return f"{x[key]:.2f}"
    return f"{x:.3f}"


def _value(x):
    if x is None:
        return None
    if isinstance(x, dict):
        return x["call"] if "call" in x else x["t"]
    return x


def _verdict(cold, warm, target) -> str:
    if target is None:
        return ""
    if target[0] == "import":
        return "met" if warm <= target[1] else "missed"
    parts = []
    for label, value, limit in (("cold", cold, target[0]), ("warm", warm, target[1])):
        if limit is None or value is None:
            continue
        parts.append(f"{label} {'met' if _value(value) <= limit else 'MISSED'}")
    return ", ".join(parts)


def _target_text(target, note) -> str:
    if note:
        return note
    if target is None:
        return ""
    cold, warm = target
    return " / ".join(
        [f"cold ≤ {cold:g}" if cold is not None else "", f"warm ≤ {warm:g}" if warm else ""]
    ).strip(" /")


def print_table(rows) -> None:
    w = max(len(r[0]) for r in rows)
    head = f"{'row':<{w}}  {'cold cache s':<34} {'warm cache s':<34} {'target s':<22} met"
    print(head)
    print("-" * len(head))
    for name, cold, warm, target, _note in rows:
        target_text = (
            f"≤ {target[1]:.3f}" if target and target[0] == "import" else _target_text(target, "")
        )
        print(f"{name:<{w}}  {_fmt(cold):<34} {_fmt(warm):<34} {target_text:<22} "
              f"{_verdict(cold, warm, target)}")  # fmt: skip


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rows", help=f"comma-separated rows from {','.join(ROWS)} "
                                   f"(default {','.join(DEFAULT_ROWS)})")  # fmt: skip
    ap.add_argument("--quick", action="store_true", help="a short run (see the module doc)")
    ap.add_argument("--repeat", type=int, help="warm runs per row (default 5, --quick 3)")
    ap.add_argument("--cold-repeat", type=int, default=1, help="cold runs per row (default 1)")
    ap.add_argument("--bvh", help="BVH input of the bake row (default: generated)")
    ap.add_argument("--top", type=int, default=25, help="kernels listed by the compile row")
    ap.add_argument("--json", metavar="PATH", help="also write the rows as JSON")
    ap.add_argument("-v", "--verbose", action="store_true", help="print each first call")
    ap.add_argument("--keep-env", action="store_true",
                    help="keep PYTHONDONTWRITEBYTECODE for the measured processes (default: "
                         "unset, so they use .pyc files as a user's Python does)")
    args = ap.parse_args(argv)
    global KEEP_ENV
    KEEP_ENV = args.keep_env
    if args.repeat is None:
        args.repeat = 3 if args.quick else 5
    rows = args.rows.split(",") if args.rows else [
        r for r in DEFAULT_ROWS if not (args.quick and r == "warmup")
    ]  # fmt: skip
    unknown = [r for r in rows if r not in ROWS]
    if unknown:
        ap.error(f"unknown rows {unknown}; choose from {', '.join(ROWS)}")
    if args.bvh is None and os.path.exists(REAL_BVH):
        args.bvh = None  # row_bake picks the shared file
    import numba
    import numpy

    print(f"quatkit start-up: {cpu_name()}, {os.cpu_count()} CPUs, Python "
          f"{platform.python_version()}, NumPy {numpy.__version__}, numba {numba.__version__}")
    print(f"medians: cold of {args.cold_repeat} run(s), each in an empty NUMBA_CACHE_DIR; "
          f"warm of {args.repeat} run(s)")
    if os.environ.get("PYTHONDONTWRITEBYTECODE") and not args.keep_env:
        print("PYTHONDONTWRITEBYTECODE is set here; the measured processes run without it")
    print("first call: the call's seconds (+ the `quatkit.<name>` access that imports its "
          "module; `import quatkit` is lazy), Nc/Ml = specialisations compiled / loaded")
    print(flush=True)
    caches = Caches()
    table = []
    t0 = time.perf_counter()
    try:
        for r in rows:
            table += globals()[f"row_{r}"](caches, args)
            if args.verbose:
                print(f"[{r} done at {time.perf_counter() - t0:.0f} s]", flush=True)
    finally:
        caches.close()
    if table:
        print()
        print_table(table)
    print(f"\nbench wall time {time.perf_counter() - t0:.0f} s")
    if args.json:
        with open(args.json + ".tmp", "w") as f:
            json.dump(table, f, indent=1, default=str)
        os.replace(args.json + ".tmp", args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())

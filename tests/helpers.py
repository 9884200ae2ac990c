"""Helpers shared by the whole test suite: tolerances, batch shapes, comparing rotations
up to sign, seeded inputs, a synthetic benchmark document. Fixtures live in
``tests/conftest.py``; the one-at-a-time reference implementations in ``tests/naive.py``."""

import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import quatkit as qk
from quatkit.bench import harness

# The repository's top folder (examples/, .ci/, README.md).
ROOT = Path(__file__).resolve().parents[1]
# The Khronos glTF-Validator, installed by .ci/setup-gltf-validator where node exists.
VALIDATOR = ROOT / ".ci" / "gltf-validator" / "validate.cjs"

TOL = {np.float64: 1e-12, np.float32: 1e-6}
DTYPES = [np.float64, np.float32]
BATCH_SHAPES = [(), (1,), (7,), (3, 1, 2)]


def tol(dtype, scale: float = 1.0) -> float:
    return TOL[np.dtype(dtype).type] * scale


def same_rotation(a, b, atol):
    """Compare quaternions up to sign, element by element."""
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    assert a.shape == b.shape, (a.shape, b.shape)
    d = np.minimum(np.abs(a - b).max(axis=-1, initial=0), np.abs(a + b).max(axis=-1, initial=0))
    worst = float(d.max(initial=0.0))
    assert worst <= atol, f"rotations differ by {worst:.3g} (atol {atol:.3g})"


def rand_quat(shape, dtype=np.float64, seed=0):
    return qk.random(shape, rng=seed, dtype=dtype)


def counting_kernel(real, calls: list):
    """A stand-in for the batch kernel ``real`` as the dispatch layer sees it: its flat
    twin, and each look-up of its serial or parallel variant appended to ``calls``."""

    class Counting:
        flat = real.flat

        @property
        def serial(self):
            calls.append("serial")
            return real.serial

        @property
        def parallel(self):
            calls.append("parallel")
            return real.parallel

    return Counting()


def synthetic_doc(medians: dict, status: dict | None = None) -> dict:
    """A valid benchmark document with the given medians {(op, lib, n): seconds}."""
    results = []
    for (op, lib, n), med in medians.items():
        st = (status or {}).get((op, lib, n), "ok")
        r = {"op": op, "lib": lib, "n": n, "dtype": "float64", "status": st, "elements": n}
        if st == "ok":
            s = harness.summarize([med * 0.99, med, med * 1.01], 1).to_dict()
            r.update(stats=s, throughput=n / med, speedup=1.0, x_bound=2.0, first_call=0.1)
        results.append(r)
    return {
        "schema": harness.SCHEMA,
        "machine": {
            "python": "3", "cpu": "cpu", "cpu_count": 2, "threading_layer": "omp",
            "threads": 2, "last_level_cache": 1 << 23,
            "bandwidth": {"copy": 3e10, "triad": 2e10, "best": 3e10, "array_bytes": 1 << 27},
        },
        "versions": {"quatkit": qk.__version__, "rowan": None},
        "settings": {"dtype": "float64"},
        "titles": {"rotate": "rotate, paired"},
        "notes": [],
        "startup": None,
        "results": results,
    }





def validate(path: Path) -> dict:
    """The Khronos glTF-Validator's report on ``path`` (skips where it is not installed,
    fails on CI, where .ci/run installs it)."""
    node = shutil.which("node")
    have = node and (VALIDATOR.parent / "node_modules" / "gltf-validator").is_dir()
    if not have:
        if os.environ.get("CI"):
            pytest.fail("glTF-Validator is not installed: run .ci/setup-gltf-validator")
        pytest.skip("node or the gltf-validator npm package is missing (.ci/setup-gltf-validator)")
    r = subprocess.run([node, str(VALIDATOR), str(path)], capture_output=True, text=True,
                       timeout=300)
    if r.returncode == 2:
        pytest.fail(f"validator could not run: {r.stderr}")
    return json.loads(r.stdout)

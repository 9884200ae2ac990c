"""The readers' contract under seeded fuzzing (see ``tests/fuzz``): every mutated file of
every format gives exit status 0 or 2, at most one line on stderr, no stray file, the
input unchanged, within a per-case timeout and ``RLIMIT_AS``. Deterministic: the same
seed gives the same cases. The long run is ``python -m tests.fuzz --cases 10000``."""

import collections
import hashlib
import os

import pytest

from tests.fuzz.runner import BAD, check, fuzz, plan, prepare, subprocess_case
from tests.fuzz.seeds import make_seeds

pytest.importorskip("resource")

CASES = 240
SEED = 20261216


def test_fuzz_in_one_child():
    recs = fuzz(CASES, SEED, mem=3 << 30, seconds=20.0)
    assert len(recs) == CASES
    bad = [r for r in recs if r["outcome"] in BAD]
    assert not bad, "\n".join(
        f"case {r['done']} {r['outcome']} {r['format']} {r['kind']}: {r['stderr'][-300:]}"
        for r in bad[:10]
    )
    seen = collections.Counter((r["format"], r["outcome"]) for r in recs)
    formats = {f for f, _ in seen}
    # the generator reaches every format, and both outcomes occur
    assert {"npy", "npz", "csv", "xyz", "txt", "ply-ascii", "ply-binary", "bvh", "gltf", "glb",
            "clip-json", "clip-csv", "clip-npz"} <= formats  # fmt: skip
    assert sum(n for (_, o), n in seen.items() if o == "refused") > CASES // 2
    assert sum(n for (_, o), n in seen.items() if o == "ok") > 10


def test_fuzz_plan_is_deterministic(tmp_path):
    a = make_seeds(str(tmp_path / "a"))
    b = make_seeds(str(tmp_path / "b"))
    pa = [(i, os.path.basename(p), c, k) for i, p, c, k in plan(50, SEED, a)]
    pb = [(i, os.path.basename(p), c, k) for i, p, c, k in plan(50, SEED, b)]
    assert pa == pb
    # and the mutated bytes too
    for ca, cb in zip(plan(20, SEED, a), plan(20, SEED, b), strict=True):
        ia = prepare(ca, str(tmp_path / "wa"))[1]
        ib = prepare(cb, str(tmp_path / "wb"))[1]
        if os.path.isfile(ia):
            assert _digest(ia) == _digest(ib)


def _digest(path):
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


@pytest.mark.parametrize("index", [3, 17, 42, 77])
def test_fuzz_true_subprocess(tmp_path, index):
    """A few cases as real ``python -m quatkit`` processes (real stderr, real exit)."""
    seeds = make_seeds(str(tmp_path / "seeds"))
    case = plan(index + 1, SEED, seeds)[index]
    argv, inp, out_dir, must = prepare(case, str(tmp_path))
    before = _digest(inp) if os.path.isfile(inp) else None
    rc, err = subprocess_case(argv)
    outcome = check(rc, err, inp, before, out_dir, argv, must)
    assert outcome in ("ok", "refused"), (case[3], os.path.basename(case[1]), rc, err)

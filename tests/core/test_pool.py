"""Large results come from reused buffers (``quatkit/_pool.py``): a buffer is handed out
again only when no array, view or memoryview refers to it, a forked child never shares
it, idle memory stays under the limit, and ``QUATKIT_POOL_MB=0`` turns it off."""

import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import quatkit as qk
from quatkit import _pool

ROWS = _pool.MIN_BYTES // 32 + 1000  # a float64 quaternion batch just above the pool's size


def _batch(seed, rows=ROWS):
    return np.random.default_rng(seed).normal(size=(rows, 4))


def test_a_result_in_use_in_any_form_is_never_handed_out_again():
    q = _batch(0)
    keep = qk.conjugate(q)
    view = qk.conjugate(q)[::7]  # only a view of the second result survives
    mv = memoryview(qk.conjugate(q))  # and only a memoryview of the third
    others = [qk.normalize(q), qk.conjugate(q)]
    for a in others:
        for held in (keep, view, np.asarray(mv)):
            assert not np.shares_memory(a, held)
    np.testing.assert_array_equal(keep, q * [-1, -1, -1, 1])
    np.testing.assert_array_equal(view, (q * [-1, -1, -1, 1])[::7])
    np.testing.assert_array_equal(np.asarray(mv), q * [-1, -1, -1, 1])


def test_a_dropped_result_is_reused_and_results_are_ordinary_arrays():
    q = _batch(1)
    a = qk.conjugate(q)
    assert a.flags.writeable and a.flags.c_contiguous and a.dtype == np.float64
    assert a.shape == q.shape
    where = a.ctypes.data
    del a
    b = qk.conjugate(q)
    assert b.ctypes.data == where  # the same memory, no fresh pages to fault in
    np.testing.assert_array_equal(b, q * [-1, -1, -1, 1])
    small = qk.conjugate(q[:1000])
    assert small.flags.owndata  # small results are plain np.empty arrays


def test_a_forked_child_does_not_share_a_pooled_result():
    if not hasattr(os, "fork"):
        pytest.skip("no fork on this platform")
    q = _batch(2)
    a = qk.conjugate(q)
    pid = os.fork()
    if pid == 0:  # child: overwrite its copy, exit at once
        a[:] = 7.0
        os._exit(0)
    _, status = os.waitpid(pid, 0)
    assert status == 0
    np.testing.assert_array_equal(a, q * [-1, -1, -1, 1])


def test_idle_memory_stays_under_the_limit_and_release_gives_it_back():
    _pool.release()
    for k in range(12):  # sizes that cannot reuse each other's buffers
        qk.conjugate(_batch(3, rows=ROWS * (k + 1)))
    busy, idle = _pool.held()
    assert idle <= _pool._LIMIT
    assert _pool.release() == idle
    assert _pool.held()[1] == 0


def test_threads_get_distinct_buffers():
    qs = [_batch(10 + i) for i in range(6)]

    def work(q):
        out = [qk.conjugate(q) for _ in range(3)]
        return all(np.array_equal(o, q * [-1, -1, -1, 1]) for o in out)

    with ThreadPoolExecutor(4) as ex:
        assert all(ex.map(work, qs))


def test_pool_off():
    code = (
        "import numpy as np, quatkit as qk; from quatkit import _pool; "
        f"a = qk.conjugate(np.ones(({ROWS}, 4))); "
        "assert a.flags.owndata and not _pool._ON, a.flags; print('ok')"
    )
    env = dict(os.environ, QUATKIT_POOL_MB="0")
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr


def test_reuse_also_trims_idle_buffers_to_the_limit(monkeypatch):
    _pool.release()
    q = _batch(4)
    size = -(-q.nbytes // _pool._GRAIN) * _pool._GRAIN
    monkeypatch.setattr(_pool, "_LIMIT", 3 * size)
    held = [qk.conjugate(q) for _ in range(8)]  # all busy: the limit counts idle ones
    del held
    assert _pool.held()[1] >= 8 * size
    again = qk.conjugate(q)  # a reuse trims the idle rest to the limit
    assert _pool.held()[1] <= 3 * size - size
    np.testing.assert_array_equal(again, q * [-1, -1, -1, 1])


def test_no_kernel_reads_a_result_element_before_writing_it(tmp_path):
    # with QUATKIT_POOL_POISON=1 every float result buffer starts as NaN: the two-pass
    # keyframe sampler (squad, velocities), which leaves unused rows of its scratch arrays
    # unwritten, and the conversions give the same answers as with ordinary buffers
    code = """
import numpy as np, quatkit as qk
rng = np.random.default_rng(0)
keys = qk.unflip(qk.random((3, 400), rng=rng), axis=1)
times = np.cumsum(rng.uniform(0.1, 1.0, (3, 400)), axis=1)
at = np.sort(rng.uniform(-1, times.max() + 1, 5000))
out = [qk.sample_tracks(keys, times, at, method=m) for m in ("squad", "slerp", "nlerp")]
out += list(qk.sample_tracks(keys, times, at, method="squad", velocity="world"))
q = qk.random(200000, rng=1)
out += [qk.to_matrix(q), qk.to_euler(q, "xyz", warn=False), qk.log(q), qk.to_rotvec(q)]
np.save("{path}", np.concatenate([np.asarray(o, np.float64).ravel() for o in out]))
"""
    results = []
    for poison, tag in (("1", "poisoned"), ("0", "plain")):
        path = str(tmp_path / f"{tag}.npy")
        env = dict(os.environ, QUATKIT_POOL_POISON=poison)
        r = subprocess.run([sys.executable, "-c", code.format(path=path)], env=env,
                           capture_output=True, text=True)  # fmt: skip
        assert r.returncode == 0, r.stderr
        results.append(np.load(path))
    assert not np.isnan(results[0]).any()
    np.testing.assert_array_equal(results[0], results[1])

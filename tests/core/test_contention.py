"""Fewer threads for a large threaded call while other threads of the process run
(quatkit._kernels.threads): what it sees, what it leaves alone, and that results do not
depend on it."""

import os
import subprocess
import sys
import threading
import time

import numba
import numpy as np
import pytest

import quatkit as qk
from quatkit._kernels import threads
from quatkit._kernels import threads as C

pytestmark = pytest.mark.skipif(
    not (sys.platform.startswith("linux") and threads.available()),
    reason="reads /proc/self/task and needs gettid (Linux)",
)

BIG = 10 * C.SCAN_MIN


@numba.njit(nogil=True, cache=False)
def _spin(seconds_of_work):
    s = 0.0
    for i in range(seconds_of_work):
        s += (i % 7) * 1e-9
    return s


def _fresh_answer(work=BIG):
    C._state["asked"] = -1.0  # no kept answer
    C._state["listed"] = 0.0  # list the threads again
    return C.spare_threads(work)


def test_numbas_own_workers_are_not_other_threads():
    # OpenMP's workers spin for a while after each threaded call: they must not count
    q = qk.random(1, rng=0)[0]
    v = np.ones((2 * 10**6, 3))
    for _ in range(5):
        qk.rotate(q, v)
        assert _fresh_answer() is None


def test_a_running_thread_of_the_process_takes_a_core():
    done = threading.Event()
    _spin(10)  # compiled before the thread starts

    def spinner():
        while not done.is_set():
            _spin(20_000_000)  # releases the GIL: a thread in state R

    th = threading.Thread(target=spinner, daemon=True)
    th.start()
    try:
        time.sleep(0.05)
        got = _fresh_answer()
        cpus = len(os.sched_getaffinity(0))
        have = numba.get_num_threads()
        if cpus - 1 < have:  # the spinner leaves fewer cores than numba's threads
            assert got is not None and 1 <= got <= max(1, cpus - 1)
        else:
            assert got is None
        assert _fresh_answer(C.SCAN_MIN // 2) is None  # small calls are not checked
    finally:
        done.set()
        th.join()
    time.sleep(0.05)
    assert _fresh_answer() is None  # the thread has ended


def test_limited_calls_give_the_same_bits():
    q = qk.random(3 * 10**5, rng=1)
    p = qk.random(3 * 10**5, rng=2)
    v = np.random.default_rng(3).standard_normal((3 * 10**5, 3))
    full = (qk.multiply(q, p), qk.rotate(q, v), qk.slerp(q, p, 0.3), qk.to_euler(q, "xyz"))
    prev = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        one = (qk.multiply(q, p), qk.rotate(q, v), qk.slerp(q, p, 0.3), qk.to_euler(q, "xyz"))
    finally:
        numba.set_num_threads(prev)
    for a, b in zip(full, one):
        np.testing.assert_array_equal(a, b)
    calls = []

    def kernel(*args):
        calls.append(numba.get_num_threads())
        return len(args)

    assert C.limited(kernel, 1)(1, 2, 3) == 3
    assert calls == [1] and numba.get_num_threads() == prev


def test_switched_off_by_the_environment():
    code = (
        "import numpy as np, quatkit as qk\n"
        "from quatkit._kernels import threads as C\n"
        "qk.rotate(qk.random(1, rng=0)[0], np.ones((10**6, 3)))\n"
        "print(C._ON, C._state['pid'] is None)\n"
    )
    env = dict(os.environ, QUATKIT_CONTENTION="0")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                       timeout=300)  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["False", "True"]

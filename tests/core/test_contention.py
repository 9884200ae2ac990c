"""Fewer threads for a large threaded call while other threads of the process run
(quatkit._kernels.threads): what it sees, what it leaves alone, and that results do not
depend on it. The checks of thread states run in fresh processes: in this one, BLAS
threads of earlier tests may still be spinning."""

import json
import os
import subprocess
import sys

import numba
import numpy as np
import pytest

import quatkit as qk
from quatkit import _dispatch
from quatkit._kernels import threads

pytestmark = pytest.mark.skipif(
    not (sys.platform.startswith("linux") and threads.available()),
    reason="reads /proc/self/task and needs gettid (Linux)",
)

_PRELUDE = """
import json, os, sys, threading, time
import numba, numpy as np
import quatkit as qk
from quatkit._kernels import threads as C

BIG = 10 * C.SCAN_MIN

def fresh(work=BIG):
    C._state["answers"].clear()  # no kept answer
    C._state["listed"] = 0.0  # list the threads again
    return C.spare_threads(work)

@numba.njit(nogil=True, cache=False)
def spin(n):
    s = 0.0
    for i in range(n):
        s += (i % 7) * 1e-9
    return s
"""


def _run(code: str, **env) -> object:
    r = subprocess.run(
        [sys.executable, "-c", _PRELUDE + code],
        capture_output=True,
        text=True,
        env={**os.environ, **env},
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_numbas_own_workers_are_not_other_threads_for_any_calling_thread():
    # OpenMP's workers spin for a while after each threaded call, and each calling
    # thread has a team of its own: none of them may count as another running thread
    got = _run("""
q = qk.random(1, rng=0)[0]
v = np.ones((2 * 10**6, 3))
seen = []
def calls():
    for _ in range(15):
        qk.rotate(q, v)
        seen.append(fresh())
calls()
th = threading.Thread(target=calls)
th.start(); th.join()
print(json.dumps(seen))
""")
    assert got == [None] * 30


def test_a_running_thread_of_the_process_takes_a_core():
    got = _run("""
spin(10)
qk.rotate(qk.random(1, rng=0)[0], np.ones((10**6, 3)))  # the team is known
done = threading.Event()
def spinner():
    while not done.is_set():
        spin(20_000_000)  # releases the GIL: a thread in state R
th = threading.Thread(target=spinner, daemon=True)
th.start()
time.sleep(0.05)
busy = fresh()
small = fresh(C.SCAN_MIN // 2)
watched = len(C._state["fds"])
done.set(); th.join(); time.sleep(0.05)
print(json.dumps([busy, small, fresh(), watched, C._MAX_OTHERS,
                  len(os.sched_getaffinity(0)), numba.get_num_threads()]))
""")
    busy, small, after, watched, cap, cpus, have = got
    if cpus - 1 < have and watched <= cap:  # the spinner leaves fewer cores than threads
        assert busy is not None and 1 <= busy <= max(1, cpus - 1)
    else:
        assert busy is None
    assert small is None  # small calls are not checked
    assert after is None  # the thread has ended


def test_a_lower_thread_count_set_by_the_user_starts_no_workers():
    code = """
numba.set_num_threads(1)
before = len(os.listdir("/proc/self/task"))
qk.rotate(qk.random(1, rng=0)[0], np.ones((2 * 10**6, 3)))
print(json.dumps([before, len(os.listdir("/proc/self/task"))]))
"""
    on = _run(code)
    off = _run(code, QUATKIT_CONTENTION="0")
    assert on[1] - on[0] == off[1] - off[0]


def test_switched_off_by_the_environment():
    got = _run(
        "qk.rotate(qk.random(1, rng=0)[0], np.ones((10**6, 3)))\n"
        "print(json.dumps([C._ON, C._state['pid'] is None]))\n",
        QUATKIT_CONTENTION="0",
    )
    assert got == [False, True]


def test_calls_limited_to_one_thread_give_the_same_bits(monkeypatch):
    n = 2 * threads.SCAN_MIN
    rng = np.random.default_rng(3)
    q = qk.random(n, rng=1)
    p = qk.random(n, rng=2)
    v = rng.standard_normal((n, 3))

    def ops():
        return (
            qk.multiply(q, p),
            qk.rotate(q, v),
            qk.rotate(q[0], v),
            qk.normalize(2.0 * q),
            qk.slerp(q, p, 0.3),
            qk.to_euler(q, "xyz"),
            qk.from_rotvec(v),
        )

    full = ops()
    seen = []

    def one_thread(work):
        seen.append(work)
        return 1

    monkeypatch.setattr(_dispatch, "spare_threads", one_thread)
    limited = ops()
    assert len(seen) >= len(full)  # every call went through the limited path
    for a, b in zip(full, limited):
        np.testing.assert_array_equal(a, b)
    calls = []

    def kernel(*args):
        calls.append(numba.get_num_threads())
        return len(args)

    prev = numba.get_num_threads()
    assert threads.limited(kernel, 1)(1, 2, 3) == 3
    assert calls == [1] and numba.get_num_threads() == prev

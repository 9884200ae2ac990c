"""Non-temporal stores for large outputs (quatkit._kernels._store): the same bits as
plain stores, and the hint really reaches the compiled code."""

from __future__ import annotations

import json

import numba
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import quatkit as qk
from quatkit import pointcloud
from quatkit._kernels import _store
from quatkit._kernels import rotation as K
from quatkit._kernels._jit import PARALLEL_THRESHOLD, REDO

# not a multiple of the store block, and above the parallel threshold
N = 4 * _store.BLOCK + 517
assert N > PARALLEL_THRESHOLD


@pytest.fixture
def always_stream(monkeypatch):
    monkeypatch.setattr(_store, "STREAM_BYTES", 0)
    monkeypatch.setattr(_store, "STREAM_WINS", True)  # as on a CPU where streaming wins


@pytest.fixture
def streaming_wins(monkeypatch):
    monkeypatch.setattr(_store, "STREAM_WINS", True)


def _public(q, v):
    return {
        "rotate paired": qk.rotate(q, v),
        "rotate inverse": qk.rotate(q, v, inverse=True),
        "rotate one": qk.rotate(q[3], v),
        "to_matrix": qk.to_matrix(q),
        "multiply": qk.multiply(q, q[::-1].copy()),
        "multiply broadcast": qk.multiply(q[2], q),
        "points": pointcloud.transform_points(v, q[0], about=(1.0, -2.0, 0.5), translate=(3, 0, 1)),
        "points origin": pointcloud.transform_points(v, q[0]),
        "normals": pointcloud.transform_normals(v, q[0]),
    }


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_streamed_results_equal_plain_ones(dtype, monkeypatch):
    q = qk.random(N, rng=7, dtype=dtype)
    v = np.random.default_rng(8).normal(size=(N, 3)).astype(dtype)
    monkeypatch.setattr(_store, "STREAM_WINS", False)
    plain = _public(q, v)
    monkeypatch.setattr(_store, "STREAM_BYTES", 0)
    monkeypatch.setattr(_store, "STREAM_WINS", True)
    streamed = _public(q, v)
    for name, a in plain.items():
        assert a.dtype == streamed[name].dtype, name
        np.testing.assert_array_equal(streamed[name], a, err_msg=name)


def test_streamed_results_match_scipy(always_stream):
    q = qk.random(N, rng=1)
    v = np.random.default_rng(2).normal(size=(N, 3))
    r = Rotation.from_quat(q)
    np.testing.assert_allclose(qk.rotate(q, v), r.apply(v), rtol=0, atol=1e-12)
    np.testing.assert_allclose(qk.rotate(q[5], v), r[5].apply(v), rtol=0, atol=1e-12)
    np.testing.assert_allclose(qk.to_matrix(q), r.as_matrix(), rtol=0, atol=1e-12)
    p = qk.random(N, rng=9)
    want = (r * Rotation.from_quat(p)).as_quat()
    got = qk.multiply(q, p)
    np.testing.assert_allclose(got * np.sign(got[:, 3:]), want * np.sign(want[:, 3:]),
                               rtol=0, atol=1e-12)  # fmt: skip


def test_streamed_in_place_and_bad_counts(always_stream):
    q = qk.random(N, rng=3)
    v = np.random.default_rng(4).normal(size=(N, 3))
    want = qk.rotate(q, v)
    qk.rotate(q, v, out=v)  # out is v itself
    np.testing.assert_array_equal(v, want)
    v[N - 1, 2] = np.nan
    msg = r"1 element\(s\) with NaN or infinite values \(first at index 4612\)"
    with pytest.raises(ValueError, match=msg):
        qk.rotate(q[0], v)
    p = qk.random(N, rng=5)
    a = q.copy()
    want = qk.multiply(a, p)
    assert qk.multiply(a, p, out=a) is a  # in place, through the flat kernel
    np.testing.assert_array_equal(a, want)
    p[N - 1, 0] = np.inf
    with pytest.raises(ValueError, match=r"`b`.*first at index 4612"):
        qk.multiply(a, p)


def test_large_outputs_stream_where_streaming_wins(monkeypatch):
    monkeypatch.setattr(_store, "STREAM_WINS", True)
    assert _store.stream_flag(_store.STREAM_BYTES) is True
    assert _store.stream_flag(_store.STREAM_BYTES - 1) is None
    monkeypatch.setattr(_store, "STREAM_WINS", False)
    assert _store.stream_flag(_store.STREAM_BYTES) is None
    assert _store.stream_flag(1 << 40) is None


@pytest.fixture
def fresh_probe(monkeypatch, tmp_path):
    """No environment choice, no answers in this process, the cache file in tmp_path
    (returned, not yet written)."""
    path = tmp_path / "probe.json"
    monkeypatch.delenv("QUATKIT_STREAM", raising=False)
    monkeypatch.setattr(_store, "_probe_file", lambda: str(path))
    monkeypatch.setattr(_store, "_WINS", {})
    monkeypatch.setattr(_store, "STREAM_WINS", None)
    return path


def test_the_streaming_probe_is_measured_once_and_cached(monkeypatch, fresh_probe):
    path = fresh_probe
    key = _store._cpu_key()
    calls = []
    monkeypatch.setattr(_store, "_measure", lambda size=8: calls.append(size) or size == 8)
    assert _store.stream_flag(_store.STREAM_BYTES) is True  # asks the probe on first use
    assert calls == [8]
    assert json.loads(path.read_text()) == {key: {"float64": True}}
    # each precision is measured on its own: float32 results are asked about separately
    out32 = np.empty(_store.STREAM_BYTES // 4, np.float32)
    assert _store.stream_flag(out32.nbytes, out32) is None
    assert calls == [8, 4]
    assert json.loads(path.read_text()) == {key: {"float64": True, "float32": False}}
    monkeypatch.setattr(_store, "_measure", lambda size=8: pytest.fail("measured again"))
    assert _store.stream_wins(8) is True and _store.stream_wins(4) is False  # this process
    monkeypatch.setattr(_store, "_WINS", {})
    assert _store.stream_wins(8) is True and _store.stream_wins(4) is False  # the file
    path.write_text(json.dumps({key: {"float64": False}, "another cpu": {"float64": True}}))
    monkeypatch.setattr(_store, "_WINS", {})
    assert _store.stream_wins() is False
    # an answer of the earlier probe (a bare bool, from a plain copy) is measured again,
    # and other CPUs' answers are kept
    path.write_text(json.dumps({key: True, "another cpu": {"float64": True}}))
    monkeypatch.setattr(_store, "_WINS", {})
    monkeypatch.setattr(_store, "_measure", lambda size=8: False)
    assert _store.stream_wins() is False
    want = {key: {"float64": False}, "another cpu": {"float64": True}}
    assert json.loads(path.read_text()) == want
    path.write_text("not json")  # a damaged cache is measured again, never an error
    monkeypatch.setattr(_store, "_WINS", {})
    monkeypatch.setattr(_store, "_measure", lambda size=8: True)
    assert _store.stream_wins() is True
    monkeypatch.setenv("QUATKIT_STREAM", "1")  # the environment decides without measuring
    monkeypatch.setattr(_store, "_measure", lambda size=8: pytest.fail("measured despite the env"))
    monkeypatch.setattr(_store, "_WINS", {})
    assert _store.stream_wins() is True and _store.stream_wins(4) is True
    monkeypatch.setenv("QUATKIT_STREAM", "0")
    assert _store.stream_wins() is False


def test_threads_asking_at_once_measure_once(monkeypatch, fresh_probe):
    import threading
    import time

    calls = []

    def slow(size=8):
        calls.append(size)
        time.sleep(0.2)
        return False

    monkeypatch.setattr(_store, "_measure", slow)
    got = []
    threads = [threading.Thread(target=lambda: got.append(_store.stream_wins(8))) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert calls == [8] and got == [False] * 4


def test_an_answer_written_meanwhile_by_another_process_is_kept(monkeypatch, fresh_probe):
    path = fresh_probe
    key = _store._cpu_key()

    def other_process_writes_first(size=8):
        path.write_text(json.dumps({key: {"float64": True}}))
        return False

    monkeypatch.setattr(_store, "_measure", other_process_writes_first)
    assert _store.stream_wins(4) is False
    assert json.loads(path.read_text()) == {key: {"float64": True, "float32": False}}


def test_the_cpu_key_names_more_than_the_model_name():
    key = _store._cpu_key()
    assert key.endswith(" cpus")
    try:
        with open("/proc/cpuinfo") as f:
            family = any(line.startswith("cpu family") for line in f)
    except OSError:
        family = False
    if family:  # x86 Linux: a Zen 1 and a Zen 4 both call themselves "AMD EPYC"
        assert " family " in key and " model " in key and " stepping " in key


def test_serial_point_cloud_calls_never_stream(monkeypatch):
    # a worker thread's call (parallel=False) neither asks the probe nor streams
    from quatkit.pointcloud import _transform

    monkeypatch.setattr(_store, "STREAM_BYTES", 0)
    monkeypatch.setattr(_store, "STREAM_WINS", None)
    monkeypatch.setattr(_store, "stream_wins", lambda size=8: pytest.fail("probe asked"))
    src = np.random.default_rng(3).normal(size=(N, 3))
    q = qk.random(1, rng=2)[0]
    plan = _transform.make_plan(q)
    dst = np.empty_like(src)
    plan.points(src, dst, parallel=False)
    np.testing.assert_allclose(dst, Rotation.from_quat(q).apply(src), rtol=0, atol=1e-12)
    plan.normals(src, dst, parallel=False)
    np.testing.assert_allclose(dst, Rotation.from_quat(q).apply(src), rtol=0, atol=1e-12)


def test_info_reports_the_answers_without_measuring(monkeypatch, fresh_probe):
    path = fresh_probe
    monkeypatch.setattr(_store, "_measure", lambda size=8: pytest.fail("measured"))
    got = _store.known_answers()
    assert "float64 not measured yet" in got and "float32 not measured yet" in got
    path.write_text(json.dumps({_store._cpu_key(): {"float64": True}}))
    got = _store.known_answers()
    assert "float64 on" in got and "float32 not measured yet" in got
    monkeypatch.setenv("QUATKIT_STREAM", "0")
    assert _store.known_answers() == "off (QUATKIT_STREAM=0)"


@pytest.mark.parametrize("itemsize", [8, 4])
def test_the_streaming_probe_measures_a_real_answer(itemsize):
    assert _store._measure(itemsize) in (True, False)


@pytest.mark.parametrize("variant", ["serial", "parallel"])
def test_the_hint_reaches_the_compiled_code(variant):
    # LLVM merges the two stores of a run-time branch and drops the hint: the flag must
    # select a specialisation, and that one must carry the hint
    # a fresh, uncached build of the kernel body (numba cannot inspect cached code)
    kern = numba.njit(nogil=True, parallel=variant == "parallel")(
        getattr(K.rotate_one, variant).py_func
    )
    m = np.eye(3)
    v = np.ones((8, 3))
    z = K.NO_SHIFT
    kern(m, z, z, False, v, np.empty_like(v), True)
    kern(m, z, z, False, v, np.empty_like(v), None)
    by_flag = {str(sig[-1]): sig for sig in kern.signatures if sig[-3] == sig[-2]}
    streamed = kern.inspect_llvm(by_flag["bool"])
    plain = kern.inspect_llvm(by_flag["none"])
    assert "!nontemporal" in streamed and "!nontemporal" not in plain
    if _store._X86:
        assert "llvm.x86.sse.sfence" in streamed and "sfence" not in plain


def test_flat_multiply_kernel_has_the_bits_of_the_row_kernel(always_stream):
    # large paired batches whose result is streamed go through multiply_pairs, the rest
    # through the 2-D kernel: one product, whatever the path
    from quatkit._kernels import algebra as A

    q = qk.random(N, rng=11)
    p = qk.random(N, rng=12)
    rows = np.empty_like(q)
    A.multiply.parallel(q, p, rows)
    for stream in (True, None):
        flat = np.empty(4 * N)
        assert A.multiply_pairs.parallel(q.reshape(-1), p.reshape(-1), flat, stream) == 0
        np.testing.assert_array_equal(flat.reshape(N, 4), rows)
    np.testing.assert_array_equal(qk.multiply(q, p), rows)
    small = np.concatenate(
        [qk.multiply(q[i : i + 1000], p[i : i + 1000]) for i in range(0, N, 1000)]
    )
    np.testing.assert_array_equal(small, rows)
    np.testing.assert_array_equal(
        qk.multiply(q[:1], p),
        np.concatenate([qk.multiply(q[0], p[i : i + 1000]) for i in range(0, N, 1000)]),
    )


def test_flat_rotate_kernel_has_the_bits_of_the_row_kernel():
    q = qk.random(N, rng=13) * 1.5
    v = np.random.default_rng(14).normal(size=(N, 3))
    for inverse in (False, True):
        big = qk.rotate(q, v, inverse=inverse)
        small = np.concatenate(
            [
                qk.rotate(q[i : i + 1000], v[i : i + 1000], inverse=inverse)
                for i in range(0, N, 1000)
            ]
        )
        np.testing.assert_array_equal(big, small)
    # one vector against many quaternions: the 2-D kernel with a row step of 0
    np.testing.assert_array_equal(
        qk.rotate(q, v[7]),
        np.concatenate([qk.rotate(q[i : i + 1000], v[7]) for i in range(0, N, 1000)]),
    )
    w = v.copy()
    assert qk.rotate(q, w, out=w) is w  # in place
    np.testing.assert_array_equal(w, qk.rotate(q, v))


def test_flat_rotate_kernel_names_the_bad_operand():
    q = qk.random(N, rng=15)
    v = np.random.default_rng(16).normal(size=(N, 3))
    q[N - 2] = 0.0
    with pytest.raises(ValueError, match=r"`q`.*first at index 4611"):
        qk.rotate(q, v)
    q[N - 2] = (0.0, 0.0, 0.0, 1.0)
    v[N - 3, 1] = np.nan
    with pytest.raises(ValueError, match=r"`v`.*first at index 4610"):
        qk.rotate(q, v)


def test_no_streaming_when_the_output_starts_just_after_an_input_modulo_4k(streaming_wins):
    nbytes = _store.STREAM_BYTES
    buf = np.zeros(3 * nbytes // 8 + 4096)
    a = buf[: nbytes // 8]
    start = buf.__array_interface__["data"][0]
    for delta, want in ((0, True), (8, None), (32, None), (120, None), (128, True), (2048, True),
                        (4088, True), (4096 + 8, None)):  # fmt: skip
        # an output that begins `delta` bytes after `a`, modulo the page size
        k = (nbytes + delta) // 8
        out = buf[k : k + nbytes // 8]
        assert (out.__array_interface__["data"][0] - start) % 4096 == delta % 4096
        assert _store.stream_flag(out.nbytes, out, (a,)) is want, delta
    assert _store.stream_flag(nbytes - 1, buf[:10], (a,)) is None  # too small anyway
    assert _store.stream_flag(nbytes) is True  # no arrays given: size alone


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("name", ["conjugate", "inverse", "normalize"])
def test_flat_unary_kernels_have_the_bits_of_the_row_kernels(name, dtype):
    # full C-contiguous batches from 64 rows go through the flat twin; a strided view of
    # the same rows through the 2-D kernel: one result, whatever the path
    from quatkit._kernels import algebra as A

    q = (qk.random(N, rng=21) * np.random.default_rng(22).uniform(0.5, 2.0, (N, 1))).astype(dtype)
    q[5] *= 1e-20  # squares underflow (float64) / scaled path (normalize)
    q[1500] *= 1e20
    q[N - 1] *= 1e-3
    rows = np.empty_like(q)
    bad = getattr(A, name).serial(q, rows)
    flat = np.empty(4 * N, dtype)
    code = getattr(A, f"{name}_pairs").parallel(q.reshape(-1), flat, None)
    redo = getattr(A, name).flat.redo  # normalize: the rows its loop left, then
    if redo is not None and code >= REDO:
        code = redo.parallel(q.reshape(-1), flat, None)
    assert code == bad
    np.testing.assert_array_equal(flat.reshape(N, 4), rows)
    fn = getattr(qk, name)
    wide = np.empty((N, 8), dtype)
    wide[:, ::2] = q  # a strided view: the 2-D kernel
    if bad:  # float32 squares of 1e20 overflow: refused, by either path, with the row
        assert name == "inverse" and dtype == np.float32
        for arg in (q, wide[:, ::2]):
            with pytest.raises(ValueError, match=r"norm overflows \(first at index 1500\)"):
                fn(arg)
        return
    np.testing.assert_array_equal(fn(q), rows)
    np.testing.assert_array_equal(fn(wide[:, ::2]), rows)
    assert np.array_equal(np.signbit(fn(q)), np.signbit(rows))


@pytest.mark.parametrize("name", ["conjugate", "inverse", "normalize"])
def test_flat_unary_kernels_name_the_first_bad_row(name):
    q = qk.random(N, rng=23)
    q[N - 7] = np.nan
    q[N - 3] = np.nan
    with pytest.raises(ValueError, match=rf"`q`.*first at index {N - 7}"):
        getattr(qk, name)(q)
    if name != "conjugate":  # a zero quaternion has a conjugate, no inverse or direction
        q = qk.random(N, rng=24)
        q[N - 2] = 0.0
        with pytest.raises(ValueError, match=rf"`q`.*first at index {N - 2}"):
            getattr(qk, name)(q)


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("shift", [False, True])
def test_flat_rotate_one_kernel_has_the_bits_of_the_row_kernel(dtype, shift):
    # one matrix, many points: full C-contiguous batches from 64 rows take the flat twin
    # (point clouds shift by a pivot and a translation in the same pass)
    from quatkit._kernels import rotation as K

    m = qk.to_matrix(qk.random(1, rng=25)[0]).astype(dtype)
    v = np.random.default_rng(26).normal(size=(N, 3)).astype(dtype)
    v[N - 5, 2] = np.inf
    c, d = ((0.5, -1.0, 2.0), (3.0, 0.25, -7.0)) if shift else (K.NO_SHIFT, K.NO_SHIFT)
    rows = np.empty_like(v)
    bad = K.rotate_one.serial(m, c, d, shift, v, rows, None)
    assert bad == 1
    for stream in (None, True):
        flat = np.empty(3 * N, dtype)
        assert K.rotate_one_flat.parallel(m, c, d, shift, v.reshape(-1), flat, stream) == bad
        np.testing.assert_array_equal(flat.reshape(N, 3), rows)
    v[N - 5, 2] = 1.0
    q = qk.from_matrix(m.astype(np.float64))
    wide = np.empty((N, 6), dtype)
    wide[:, ::2] = v  # a strided view: the 2-D kernel
    qd = q.astype(dtype)
    np.testing.assert_array_equal(qk.rotate(qd, v), qk.rotate(qd, wide[:, ::2]))


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_flat_to_matrix_kernel_has_the_bits_of_the_row_kernel(dtype):
    from quatkit._kernels import rotation as K

    q = (qk.random(N, rng=27) * 1.7).astype(dtype)
    q[N - 9] = 0.0
    rows = np.empty((N, 3, 3), dtype)
    bad = K.to_matrix.serial(q, rows, None)
    assert bad == 1
    for stream in (None, True):
        flat = np.empty(9 * N, dtype)
        assert K.to_matrix_flat.parallel(q.reshape(-1), flat, stream) == bad
        np.testing.assert_array_equal(flat.reshape(N, 3, 3), rows)
    with pytest.raises(ValueError, match=rf"`q`.*first at index {N - 9}"):
        qk.to_matrix(q)
    q[N - 9] = (0.0, 0.0, 0.0, 1.0)
    wide = np.empty((N, 8), dtype)
    wide[:, ::2] = q
    np.testing.assert_array_equal(qk.to_matrix(q), qk.to_matrix(wide[:, ::2]))

"""The exp, log and power kernels, and those of rotation vectors and axis-angle pairs,
are their own flat twins: a full C-contiguous batch runs the flat form (the loops
vectorise), any other view the 2-D form; both give the same bits, in both dtypes, with
and without broadcasting."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import quatkit as qk
from quatkit._kernels import algebra as K
from tests.helpers import counting_kernel


def _batch(dtype, n=3000):
    rng = np.random.default_rng(17)
    q = rng.standard_normal((n, 4)) * np.exp(rng.uniform(-4.0, 4.0, (n, 1)))
    q[::37, :3] = 0.0  # real quaternions, both signs of w
    q[::74, 3] *= -1.0
    q[5::41, :3] = 1e-170  # a vector part whose squares underflow
    return q.astype(dtype), rng.uniform(-2.5, 2.5, n).astype(dtype)


def _strided(a):
    """The same values as a view that is not C-contiguous (the 2-D form runs)."""
    wide = np.zeros((a.shape[0], 2 * a.shape[1]) if a.ndim == 2 else 2 * a.shape[0], a.dtype)
    view = wide[:, ::2] if a.ndim == 2 else wide[::2]
    view[...] = a
    assert not view.flags.c_contiguous
    return view


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("op", ["exp", "log", "power", "power one t", "power one q"])
def test_flat_and_2d_forms_give_the_same_bits(op, dtype):
    q, t = _batch(dtype)
    if op == "exp":
        q = q / np.float32(8.0)  # arguments of exp within range
        flat, rows = qk.exp(q), qk.exp(_strided(q))
    elif op == "log":
        flat, rows = qk.log(q), qk.log(_strided(q))
    elif op == "power":
        flat, rows = qk.power(q, t), qk.power(_strided(q), _strided(t))
    elif op == "power one t":  # a broadcast operand: the 2-D form, against the full batch
        flat, rows = qk.power(q, np.repeat(t[:1], t.size)), qk.power(q, t[:1])
    else:
        flat, rows = qk.power(np.repeat(q[:1], t.size, 0), t), qk.power(q[:1], t)
    assert flat.dtype == rows.dtype == dtype
    assert np.array_equal(flat.view(np.uint8), rows.view(np.uint8))


def test_the_kernels_are_registered_as_their_own_flat_twins():
    for k in (K.exp, K.log, K.power):
        assert k.flat is not None and k.flat.kernel is k and not k.flat.streams
    q, t = _batch(np.float64, 200)
    qk.power(q, t)
    assert any(s[0].ndim == 1 for s in K.power.serial.signatures)


def _conversion_inputs(dtype, n):
    rng = np.random.default_rng(n)
    q, _ = _batch(dtype, n)
    q[3::53] = [0.0, 0.0, 0.0, 1.0]  # the identity: no axis
    q[4::59] *= np.float32(1e-30)  # far norms: the rescaled pass
    v = rng.uniform(-4.0, 4.0, (n, 3))
    v[::7] *= 1e-5  # small angles: the series
    v[1::61] = 0.0
    return q, v.astype(dtype), rng.uniform(-7.0, 7.0, n).astype(dtype)


# Rotation vectors and axis-angle pairs: each kernel is its own flat twin too.
_CONVERSIONS = {
    "from_rotvec": lambda q, v, t: (qk.from_rotvec(v),),
    "from_rotvec degrees": lambda q, v, t: (qk.from_rotvec(v, degrees=True),),
    "to_rotvec": lambda q, v, t: (qk.to_rotvec(q),),
    "from_axis_angle": lambda q, v, t: (qk.from_axis_angle(v, t),),
    "to_axis_angle": lambda q, v, t: qk.to_axis_angle(q, degrees=True),
}


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("n", [64, 1000, 5000])
@pytest.mark.parametrize("op", sorted(_CONVERSIONS))
def test_conversions_give_the_same_bits_flat_and_2d(op, n, dtype, monkeypatch):
    from quatkit._kernels import rotation as R

    name = op.split()[0]
    kernel = getattr(R, name)
    assert kernel.flat is not None and kernel.flat.kernel is kernel
    used = []  # look-ups of the 2-D kernel's variants (the flat twin's are not counted)
    monkeypatch.setattr(R, name, counting_kernel(kernel, used))
    q, v, t = _conversion_inputs(dtype, n)
    if op == "from_axis_angle":
        v[1::61] = 1.0  # (a zero axis is refused)
    fn = _CONVERSIONS[op]
    flat = fn(q, v, t)
    assert used == []  # the full C-contiguous batch took the flat form
    rows = fn(_strided(q), _strided(v), _strided(t))
    assert used  # the views took the 2-D kernel
    for a, b in zip(flat, rows, strict=True):
        assert a.dtype == b.dtype == dtype
        assert np.array_equal(a.view(np.uint8), b.view(np.uint8))


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("n", [1, 1000, 5000])
@pytest.mark.parametrize("seq", ["xyz", "ZXZ", "yxz", "XYX"])
def test_from_euler_three_angles_flat_result_and_general_kernel_same_bits(
    seq, n, dtype, monkeypatch
):
    # C-contiguous angles take from_euler_c3, which writes the result flat; a strided
    # view of the same angles takes the general kernel (2-D result)
    from quatkit._kernels import euler as E

    c3_calls, general_calls = [], []
    real_c3 = E.from_euler_c3
    monkeypatch.setattr(E, "from_euler_c3", counting_kernel(real_c3, c3_calls))
    monkeypatch.setattr(E, "from_euler", counting_kernel(E.from_euler, general_calls))
    e = np.random.default_rng(n).uniform(-7.0, 7.0, (n, 3)).astype(dtype)
    c3 = qk.from_euler(seq, e, degrees=n == 1000)
    assert c3_calls and not general_calls
    general = qk.from_euler(seq, _strided(e), degrees=n == 1000)
    assert general_calls and len(c3_calls) == 1
    assert c3.dtype == general.dtype == dtype
    assert np.array_equal(c3.view(np.uint8), general.view(np.uint8))
    sigs = real_c3.serial.signatures + real_c3.parallel.signatures
    assert sigs and all(s[-1].ndim == 1 for s in sigs)  # its result is always flat


# The common call (plain C-contiguous 2-D ndarrays, no ``out``) takes the dispatch's
# written-out flat path (``_dispatch.flat_rows``); any other view the general one. Both
# must agree, at sizes on both sides of the flat twins' smallest batch (64 rows), of the
# serial/threaded threshold and of one threaded unit, and both must refuse bad input.
_OPS = {
    "multiply": (lambda a, b, v, t: qk.multiply(a, b), "b"),
    "conjugate": (lambda a, b, v, t: qk.conjugate(a), "q"),
    "inverse": (lambda a, b, v, t: qk.inverse(a), "q"),
    "normalize": (lambda a, b, v, t: qk.normalize(a), "q"),
    "rotate": (lambda a, b, v, t: qk.rotate(a, v), "v"),
    "rotate one": (lambda a, b, v, t: qk.rotate(a[7], v), "v"),
    "slerp": (lambda a, b, v, t: qk.slerp(a, b, t), "q1"),
    "nlerp": (lambda a, b, v, t: qk.nlerp(a, b, t), "q1"),
}


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("n", [63, 64, 1000, 4097, 9000])
@pytest.mark.parametrize("op", sorted(_OPS))
def test_common_call_agrees_with_strided_views_and_refuses_bad_rows(op, n, dtype):
    rng = np.random.default_rng(n)
    a = qk.random(n, rng=rng).astype(dtype)
    b = qk.random(n, rng=rng).astype(dtype)
    v = rng.standard_normal((n, 3)).astype(dtype)
    t = rng.uniform(0.0, 1.0, n).astype(dtype)
    fn, bad_name = _OPS[op]
    common = fn(a, b, v, t)
    strided = fn(_strided(a), _strided(b), _strided(v), _strided(t))
    assert common.dtype == strided.dtype == dtype
    tol = 1e-13 if dtype == np.float64 else 2e-6
    np.testing.assert_allclose(common, strided, rtol=0, atol=tol)
    if op == "rotate one":
        want = qk.rotate(np.repeat(a[7:8], n, 0), v)
    elif op in ("slerp", "nlerp"):
        want = (qk.slerp if op == "slerp" else qk.nlerp)(_strided(a), b, t)
    else:
        want = strided
    np.testing.assert_allclose(common, want, rtol=0, atol=tol)
    # a NaN in the middle row, named by the argument it is in
    arrays = {"q": a, "b": b, "v": v, "q1": b}
    arrays[bad_name][n // 2] = np.nan
    with pytest.raises(ValueError, match=f"`{bad_name}`"):
        fn(a, b, v, t)


def _matrices(n, dtype, rng):
    m = qk.to_matrix(qk.random(n, rng=rng))
    special = [
        np.eye(3),
        np.diag([1.0, -1, -1]),
        np.diag([-1.0, 1, -1]),
        np.diag([-1.0, -1, 1]),
        np.array([[0.0, 1, 0], [1, 0, 0], [0, 0, -1]]),  # 180° about (1, 1, 0): m00 = m11
        np.array([[-1.0, 0, 0], [0, 0, 1], [0, 1, 0]]),  # 180° about (0, 1, 1): m11 = m22
        np.full((3, 3), np.nan),
        np.diag([1.0, 1, -1]),  # a reflection
        np.zeros((3, 3)),
        1.001 * np.eye(3),  # not orthogonal
        np.diag([np.inf, 1, 1]),
    ]
    k = min(n, len(special))
    m[:k] = special[:k]
    return m.astype(dtype)


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("n", [1, 11, 255, 256, 257, 5000])
def test_from_matrix_flat_form_gives_the_same_bits_and_flags(n, dtype):
    from quatkit._kernels import rotation as R

    m = _matrices(n, dtype, np.random.default_rng(n))
    strided = _strided(m.reshape(n, 9)).reshape(n, 3, 3)
    assert not strided.flags.c_contiguous
    atol = 1e-6 if dtype == np.float32 else 1e-12
    for check in (False, True):
        res = []
        for arr, kernel in ((m.reshape(-1), R.from_matrix_flat), (strided, R.from_matrix)):
            out = np.full((n, 4), 7.0, dtype)
            flags = np.full(n if check else 0, 9, np.uint8)
            a, o = (arr, out.reshape(-1)) if arr.ndim == 1 else (arr, out)
            count = kernel.serial(a, o, flags, check, atol)
            res.append((count, out, flags))
            if n >= 4096:
                assert kernel.parallel(a, o, flags, check, atol) == count
        (c1, o1, f1), (c2, o2, f2) = res
        assert c1 == c2
        assert np.array_equal(f1, f2)
        assert np.array_equal(o1.view(np.uint8), o2.view(np.uint8))
        if check and n >= 11:
            assert list(f1[6:11]) == [1, 2, 2, 3, 1]
    good = qk.from_matrix(m[: min(n, 6)])
    want = Rotation.from_matrix(m[: min(n, 6)].astype(np.float64)).as_quat()
    assert np.allclose(np.abs((good * want).sum(-1)), 1.0, atol=1e-6)


def _far_scales(n, dtype, base):
    """Row scales ``base`` with some whose squared norm under- or overflows in ``dtype``."""
    big, tiny = (1e30, 1e-30) if dtype == np.float32 else (1e200, 1e-200)
    scale = base.copy()
    scale[3::97] = big
    scale[5::89] = tiny
    return scale


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("n", [64, 1000, 9000])
@pytest.mark.parametrize("in_place", [False, True])
def test_rotate_rows_the_flat_loop_leaves_are_redone_in_place_or_not(n, dtype, in_place):
    # quaternions whose squared norm under- or overflows are left by the flat loop to
    # its row-by-row pass
    rng = np.random.default_rng(n)
    q = qk.random(n, rng=rng)
    v = rng.standard_normal((n, 3))
    want = qk.rotate(q, v).astype(dtype)
    qs = (q * _far_scales(n, dtype, np.ones((n, 1)))).astype(dtype)
    vs = v.astype(dtype)
    if dtype == np.float32:  # a vector near float32's largest, by the identity
        qs[n // 2] = (0.0, 0.0, 0.0, 1.0)
        vs[n // 2] = want[n // 2] = (3e38, 0.0, 0.0)
    keep = qs.copy()
    got = qk.rotate(qs, vs, out=vs) if in_place else qk.rotate(qs, vs)
    if in_place:
        assert got is vs
    np.testing.assert_allclose(got, want, rtol=0, atol=2e-6 if dtype == np.float32 else 1e-12)
    np.testing.assert_array_equal(qs, keep)  # the quaternions are not written
    from quatkit._kernels import rotation as R

    redo = R.rotate_pairs_redo
    assert redo.serial.signatures or redo.parallel.signatures  # the row-by-row pass ran


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("n", [64, 1000, 9000])
@pytest.mark.parametrize("in_place", [False, True])
def test_normalize_rows_the_flat_loop_leaves_are_redone_in_place_or_not(n, dtype, in_place):
    rng = np.random.default_rng(n)
    q = qk.random(n, rng=rng)
    qs = (q * _far_scales(n, dtype, rng.uniform(0.5, 2.0, (n, 1)))).astype(dtype)
    want = q.astype(dtype)
    got = qk.normalize(qs, out=qs) if in_place else qk.normalize(qs)
    assert (got is qs) == in_place
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-6 if dtype == np.float32 else 1e-15)
    from quatkit._kernels import algebra as A

    redo = A.normalize_pairs_redo
    assert redo.serial.signatures or redo.parallel.signatures  # the scaled pass ran
    bad = qs.copy()
    bad[n // 3] = 0.0
    with pytest.raises(ValueError, match="`q`"):
        qk.normalize(bad)


@pytest.mark.parametrize("one", [False, True])
def test_a_twin_that_counts_nothing_runs_alone(monkeypatch, one):
    # rigid.apply's flat twins return no count: the dispatch must not take that for
    # "not applicable" and run the 2-D kernel over the same rows as well
    from quatkit import rigid
    from quatkit._kernels import rigid as KR

    name = "apply_one" if one else "apply_paired"
    used = []
    monkeypatch.setattr(KR, name, counting_kernel(getattr(KR, name), used))
    rng = np.random.default_rng(3)
    n = 5000
    q = qk.random(1 if one else n, rng=rng)
    t = rng.standard_normal((1 if one else n, 3))
    v = rng.standard_normal((n, 3))
    got = rigid.apply(q[0] if one else q, t[0] if one else t, v)
    assert used == []  # only the flat twin ran
    np.testing.assert_allclose(got, qk.rotate(q, v) + t, rtol=0, atol=1e-12)


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_layout_helpers_read_and_write_rows_flat_and_2d(dtype):
    # the intrinsics of quatkit._kernels._layout: the same rows from a flat view, a 2-D
    # array and a strided 2-D view, read in the array's precision, written in it
    import numba

    from quatkit._kernels._layout import (
        batch_step,
        put_quat,
        put_vec3,
        quat_count,
        quat_row,
        vec3_row,
    )

    @numba.njit
    def copy_rows(q, v, qo, vo, one):
        n = quat_count(q)
        for r in range(n):
            x, y, z, w = quat_row(q, r)
            put_quat(qo, r, w, z, y, x)  # reversed: each component lands where it should
            a, b, c = vec3_row(v, r)
            put_vec3(vo, r, c, b, a)
        return n, batch_step(q, one), batch_step(q, v), type(x)(0.5) + type(x)(1e-10)

    rng = np.random.default_rng(5)
    q = rng.standard_normal((37, 4)).astype(dtype)
    v = rng.standard_normal((37, 3)).astype(dtype)
    one = np.ones((1, 3), dtype)
    flat = (q.ravel(), v.ravel(), np.empty(4 * 37, dtype), np.empty(3 * 37, dtype))
    rows = (q, v, np.empty((37, 4), dtype), np.empty((37, 3), dtype))
    wide_q, wide_v = _strided(q), _strided(v)
    strided = (wide_q, wide_v, _strided(np.zeros_like(q)), _strided(np.zeros_like(v)))
    n1, s1, t1, h1 = copy_rows(*flat, one)
    n2, s2, t2, h2 = copy_rows(*rows, one)
    n3, s3, t3, h3 = copy_rows(*strided, one)
    assert (n1, n2, n3) == (37, 37, 37)
    assert (s1, t1) == (1, 1)  # flat batches are full: step 1 for every operand
    assert (s2, t2) == (s3, t3) == (0, 1)  # a 2-D batch of one row broadcasts
    # read in the array's precision: 0.5 + 1e-10 rounds to 0.5 in float32 only
    assert (h1 == 0.5) == (h2 == 0.5) == (h3 == 0.5) == (dtype == np.float32)
    for qo, vo in ((flat[2].reshape(37, 4), flat[3].reshape(37, 3)), rows[2:], strided[2:]):
        assert qo.dtype == vo.dtype == dtype
        np.testing.assert_array_equal(qo, q[:, ::-1])
        np.testing.assert_array_equal(vo, v[:, ::-1])


def test_layout_helpers_refuse_to_write_a_read_only_batch():
    import numba

    from quatkit._kernels._layout import put_quat, put_vec3

    @numba.njit
    def write4(q):
        put_quat(q, 0, 1.0, 2.0, 3.0, 4.0)

    @numba.njit
    def write3(v):
        put_vec3(v, 0, 1.0, 2.0, 3.0)

    q, v = np.zeros((2, 4)), np.zeros(6)
    q.setflags(write=False)
    v.setflags(write=False)
    for fn, a in ((write4, q), (write3, v)):
        with pytest.raises(numba.core.errors.TypingError):
            fn(a)
    assert not q.any() and not v.any()
    write4(np.zeros((2, 4)))  # (a writable batch compiles)


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("n", [15, 16, 17, 1000, 4095, 4096])
@pytest.mark.parametrize("inverse", [False, True])
def test_one_quaternion_small_batch_call_gives_the_bits_of_the_general_path(
    n, dtype, inverse, monkeypatch
):
    # one quaternion and a batch below the threading threshold: matrix and rotation in
    # one kernel call; read-only vectors take the general path (matrix, then the flat
    # kernel): the same bits, for norms far from 1 as well, and the same errors
    from scipy.spatial.transform import Rotation

    from quatkit._kernels import rotation as R
    from quatkit._kernels._jit import PARALLEL_THRESHOLD

    calls = []
    small = R.rotate_one_small
    monkeypatch.setattr(R, "rotate_one_small", lambda *a: calls.append(1) or small(*a))
    rng = np.random.default_rng(n)
    v = rng.standard_normal((n, 3)).astype(dtype)
    ro = v.copy()
    ro.setflags(write=False)
    scales = (1.0, 3.0, 1e-30, 1e30) if dtype == np.float32 else (1.0, 3.0, 1e-200, 1e200)
    for s in scales:
        q = (s * qk.random(rng=rng)).astype(dtype)
        before = len(calls)
        got = qk.rotate(q, v, inverse=inverse)
        assert len(calls) - before == (1 if 16 <= n < PARALLEL_THRESHOLD else 0)
        general = qk.rotate(q, ro, inverse=inverse)
        qro = q.copy()
        qro.setflags(write=False)
        general_q = qk.rotate(qro, v, inverse=inverse)
        assert len(calls) - before == (1 if 16 <= n < PARALLEL_THRESHOLD else 0)  # (not these)
        np.testing.assert_array_equal(got, general)
        np.testing.assert_array_equal(got, general_q)
        assert got.dtype == dtype
        r = Rotation.from_quat(q.astype(np.float64) / s)
        want = (r.inv() if inverse else r).apply(v.astype(np.float64))
        tol = 1e-12 if dtype == np.float64 else 2e-5
        np.testing.assert_allclose(got, want, rtol=0, atol=tol * (1 + np.abs(want).max()))
    for bad in ([0.0, 0, 0, 0], [np.nan, 0, 0, 1], [0.0, np.inf, 0, 1]):
        with pytest.raises(ValueError, match="`q`"):
            qk.rotate(np.array(bad, dtype), v, inverse=inverse)
    w = v.copy()
    w[n // 2, 1] = np.inf
    with pytest.raises(ValueError, match="`v`"):
        qk.rotate(qk.random(rng=rng).astype(dtype), w, inverse=inverse)

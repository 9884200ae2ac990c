"""quatkit.scipy.Rotation / Slerp beyond scipy's own suite, and the functional entry
points behind them (from_mrp/to_mrp, from_davenport/to_davenport, mean, approx_equal,
align_vectors), each against scipy."""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest
from scipy.spatial.transform import Rotation as SR
from scipy.spatial.transform import Slerp as SS

import quatkit as qk
from quatkit.scipy import Rotation as QR
from quatkit.scipy import Slerp as QS
from tests.helpers import same_rotation

RNG = np.random.default_rng(7)
Q = SR.random(200, rng=3).as_quat()
AXES = [np.eye(3), np.array([[1.0, 0, 0], [0, 1, 1], [0, -1, 1]]) / [1, 2**0.5, 2**0.5]]


# ---------------------------------------------------------------- functional entry points


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_mrp_round_trip_and_scipy(dtype):
    q = Q.astype(dtype)
    p = qk.to_mrp(q)
    assert p.dtype == dtype and p.shape == (200, 3)
    tol = 1e-12 if dtype == np.float64 else 1e-6
    np.testing.assert_allclose(p, SR.from_quat(Q).as_mrp(), atol=tol)
    assert (np.linalg.norm(p, axis=-1) <= 1 + tol).all()
    same_rotation(qk.from_mrp(p), q, 10 * tol)
    same_rotation(qk.from_mrp(p[:5].reshape(5, 1, 3)), q[:5].reshape(5, 1, 4), 10 * tol)


def test_mrp_refuses_bad_input():
    with pytest.raises(ValueError, match=r"Expected `mrp` to have shape \(\.\.\., 3\)"):
        qk.from_mrp([1.0, 2.0])
    with pytest.raises(ValueError, match="`mrp`"):
        qk.from_mrp([np.nan, 0, 0])
    with pytest.raises(ValueError, match="`q`"):
        qk.to_mrp([0.0, 0, 0, 0])


@pytest.mark.parametrize("order", ["e", "i"])
@pytest.mark.parametrize("axes", AXES, ids=["xyz", "tilted"])
def test_davenport_against_scipy(order, axes):
    ang = SR.from_quat(Q).as_davenport(axes, order, suppress_warnings=True)
    ours = qk.to_davenport(Q, axes, order, warn=False)
    np.testing.assert_allclose(ours, ang, atol=1e-12)
    same_rotation(
        qk.from_davenport(axes, order, ang), SR.from_davenport(axes, order, ang).as_quat(), 1e-12
    )
    deg = qk.to_davenport(Q[:3], axes, order, degrees=True, warn=False)
    np.testing.assert_allclose(deg, np.degrees(ang[:3]), atol=1e-10)


def test_davenport_errors_and_gimbal_warning():
    with pytest.raises(ValueError, match="order should be"):
        qk.from_davenport(np.eye(3), "x", [0, 0, 0])
    with pytest.raises(ValueError, match="must be orthogonal"):
        qk.from_davenport([[1.0, 0, 0], [1, 1, 0], [0, 0, 1]], "e", [0, 0, 0])
    with pytest.raises(ValueError, match="Expected `angles` to match"):
        qk.from_davenport(np.eye(3), "e", [0, 0])
    with pytest.raises(ValueError, match="`angles`"):
        qk.from_davenport(np.eye(3), "e", [0, np.nan, 0])
    with pytest.raises(ValueError, match="Expected 3 axes"):
        qk.to_davenport([0.0, 0, 0, 1], np.eye(3)[:2], "e")
    with pytest.warns(qk.GimbalLockWarning):
        qk.to_davenport(qk.from_euler("xyz", [0.1, np.pi / 2, 0.2]), np.eye(3), "e")


def test_mean_against_scipy_weights_axis():
    q = Q[:120].reshape(4, 30, 4)
    w = RNG.uniform(0, 2, (4, 30))
    for axis in (None, 0, 1, (0, 1), -1):
        ours = qk.mean(q, weights=w, axis=axis)
        ref = SR.from_quat(q).mean(weights=w, axis=axis).as_quat()
        same_rotation(ours, ref, 1e-12)
    # sign-insensitive and float32 kept
    same_rotation(qk.mean(-Q[:10]), qk.mean(Q[:10]), 1e-12)
    assert qk.mean(Q[:10].astype(np.float32)).dtype == np.float32


def test_mean_errors():
    with pytest.raises(ValueError, match="non-negative"):
        qk.mean(Q[:3], weights=[1, -1, 1])
    with pytest.raises(ValueError, match="empty rotation set"):
        qk.mean(np.zeros((0, 4)))
    with pytest.raises(ValueError, match=r"axis \(2,\) is out of bounds"):
        qk.mean(Q[:4].reshape(2, 2, 4), axis=2)
    with pytest.raises(ValueError, match="`q`"):
        qk.mean([[0.0, 0, 0, 0], [0, 0, 0, 1]])
    with pytest.raises(ValueError, match="`weights`"):
        qk.mean(Q[:2], weights=[1, np.nan])


def test_approx_equal_against_scipy():
    a = Q[:50]
    b = SR.from_quat(a) * SR.from_rotvec(RNG.normal(size=(50, 3)) * 1e-8)
    ours = qk.approx_equal(a, -b.as_quat(), atol=1.5e-8)
    assert ours.dtype == bool and ours.shape == (50,)
    np.testing.assert_array_equal(ours, SR.from_quat(a).approx_equal(b, atol=1.5e-8))
    assert bool(qk.approx_equal(a[0], a[0]))
    assert not bool(
        qk.approx_equal([0.0, 0, 0, 1], qk.from_euler("z", 1.0), atol=0.9, degrees=True)
    )
    with pytest.raises(ValueError, match="`a`"):
        qk.approx_equal([0.0, 0, 0, 0], [0.0, 0, 0, 1])


def _direct_rssd(q, a, b, w):
    """sqrt(Σ w |a - q b|²) in long double: the value both rssd formulas approximate."""
    r = a.astype(np.longdouble) - qk.rotate(q, b).astype(np.longdouble)
    return np.sqrt(np.sum(w.astype(np.longdouble)[:, None] * r * r))


@pytest.mark.parametrize("seed", range(8))
def test_align_vectors_against_scipy(seed):
    rng = np.random.default_rng(seed)
    b = rng.normal(size=(20, 3))
    r = SR.random(rng=5)
    a = r.apply(b) + rng.normal(size=(20, 3)) * 1e-3
    w = rng.uniform(0.1, 2, 20)
    q, rssd, sens = qk.align_vectors(a, b, w, return_sensitivity=True)
    rr, rrssd, rsens = SR.align_vectors(a, b, w, return_sensitivity=True)
    same_rotation(q, rr.as_quat(), 1e-12)
    # quatkit sums the residuals (each a - C b of norm 1e-3 from vectors of norm 1: good
    # to about 1e-13); scipy's Σ w (|a|² + |b|²) - 2 Σ s cancels for a good fit (up to
    # 8.5e-10 from the direct value over 200 such draws)
    direct = _direct_rssd(q, a, b, w)
    np.testing.assert_allclose(rssd, direct, rtol=1e-12)
    np.testing.assert_allclose(rrssd, direct, rtol=1e-8)
    np.testing.assert_allclose(sens, rsens, rtol=1e-10)
    w[3] = np.inf  # the primary pair
    q, rssd = qk.align_vectors(a, b, w)
    rr, rrssd = SR.align_vectors(a, b, w)
    same_rotation(q, rr.as_quat(), 1e-12)
    np.testing.assert_allclose(rssd, rrssd, rtol=1e-10)
    q, _ = qk.align_vectors([[-1.0, 0, 0]], [[1.0, 0, 0]])  # antiparallel single pair
    np.testing.assert_allclose(qk.rotate(q, [1.0, 0, 0]), [-1, 0, 0], atol=1e-12)


def test_align_vectors_errors():
    with pytest.raises(ValueError, match="Expected input `a` to have shape"):
        qk.align_vectors([1, 2, 3, 4], [1, 2, 3])
    with pytest.raises(ValueError, match="Only one infinite weight"):
        qk.align_vectors(np.eye(3)[:2], np.eye(3)[:2], [np.inf, np.inf])
    with pytest.raises(ValueError, match="`a`"):
        qk.align_vectors([[np.nan, 0, 0]], [[1.0, 0, 0]])


# ---------------------------------------------------------------- the object layer


def test_objects_are_views_on_float64_arrays():
    r = QR.from_quat(Q[:5].astype(np.float32))
    assert r._quat.dtype == np.float64 and r.shape == (5,) and not r.single
    assert QR.from_quat(Q[0]).single and QR.from_quat(Q[0]).shape == ()
    assert QR.from_quat(np.tile(Q[:6], (2, 1)).reshape(3, 4, 4)).shape == (3, 4)


def test_nan_follows_scipy():
    # scipy refuses NaN and zero quaternions in from_quat, propagates NaN elsewhere
    with pytest.raises(ValueError, match="Found zero norm quaternions"):
        QR.from_quat([np.nan, 0, 0, 1])
    with pytest.raises(ValueError, match="Found zero norm quaternions"):
        QR.from_quat([[0.0, 0, 0, 1], [0, 0, 0, 0]])
    for ours, ref in [
        (QR.from_rotvec([np.nan, 0, 0]).as_quat(), SR.from_rotvec([np.nan, 0, 0]).as_quat()),
        (
            QR.from_euler("xyz", [np.nan, 0, 0]).as_quat(),
            SR.from_euler("xyz", [np.nan, 0, 0]).as_quat(),
        ),
        (QR.from_quat([np.inf, 0, 0, 1]).as_quat(), SR.from_quat([np.inf, 0, 0, 1]).as_quat()),
        (QR.identity().apply([np.nan, 1, 2]), SR.identity().apply([np.nan, 1, 2])),
    ]:
        np.testing.assert_array_equal(np.isnan(ours), np.isnan(ref))


def test_large_batches_match_scipy():
    # above the parallel threshold, through the threaded and streaming kernels
    n = 50_000
    q1, q2 = SR.random(n, rng=1), SR.random(n, rng=2)
    a, b = QR.from_quat(q1.as_quat()), QR.from_quat(q2.as_quat())
    v = RNG.normal(size=(n, 3))
    np.testing.assert_allclose(a.apply(v), q1.apply(v), atol=1e-12)
    np.testing.assert_allclose(a.apply(v, inverse=True), q1.apply(v, inverse=True), atol=1e-12)
    np.testing.assert_allclose(a[0].apply(v), q1[0].apply(v), atol=1e-12)
    same_rotation((a * b).as_quat(), (q1 * q2).as_quat(), 1e-12)
    np.testing.assert_allclose(a.as_matrix(), q1.as_matrix(), atol=1e-12)
    np.testing.assert_allclose(a.as_rotvec(), q1.as_rotvec(), atol=1e-12)
    np.testing.assert_allclose(a.magnitude(), q1.magnitude(), atol=1e-12)
    np.testing.assert_allclose(a.as_euler("ZXZ"), q1.as_euler("ZXZ"), atol=1e-10)
    same_rotation(QR.from_matrix(q1.as_matrix()).as_quat(), q1.as_quat(), 1e-12)
    same_rotation(a.mean().as_quat(), q1.mean().as_quat(), 1e-12)
    same_rotation((a**0.3).as_quat(), (q1**0.3).as_quat(), 1e-12)


def test_slerp_many_keys_against_scipy():
    kt = np.sort(RNG.uniform(-5, 5, 3000))
    kq = SR.random(3000, rng=4)
    t = np.concatenate([RNG.uniform(kt[0], kt[-1], 20_000), kt, [kt[0], kt[-1]]])
    ours = QS(kt, QR.from_quat(kq.as_quat()))(t).as_quat()
    same_rotation(ours, SS(kt, kq)(t).as_quat(), 1e-12)
    with pytest.raises(ValueError, match="within the range"):
        QS(kt, QR.from_quat(kq.as_quat()))([kt[0], np.nan])


def test_copy_pickle_and_setitem_do_not_share():
    r = QR.from_quat(Q[:4])
    for other in (copy.copy(r), copy.deepcopy(r), pickle.loads(pickle.dumps(r))):
        np.testing.assert_array_equal(other.as_quat(), r.as_quat())
        other[0] = QR.identity()
        np.testing.assert_array_equal(r.as_quat(), Q[:4] / np.linalg.norm(Q[:4], axis=1)[:, None])


def test_interop_with_scipy_objects():
    s = SR.from_quat(Q[:3])
    r = QR.from_scipy(s)
    same_rotation(r.as_quat(), s.as_quat(), 0)
    back = r.to_scipy()
    assert type(back) is type(s)
    same_rotation(back.as_quat(), s.as_quat(), 1e-15)
    # the functional API accepts both kinds
    same_rotation(qk.from_scipy(r), s.as_quat(), 0)
    assert type(qk.to_scipy(r)) is type(s)
    with pytest.raises(TypeError, match="scipy Rotation"):
        QR.from_scipy(r)
    # no mixing in products: a clear TypeError either way
    with pytest.raises(TypeError, match="convert it first"):
        r * s
    with pytest.raises(TypeError, match="convert it first"):
        s * r
    with pytest.raises(TypeError, match="unsupported operand"):
        r * 2


def test_one_element_calls_keep_shapes():
    r = QR.from_quat(Q[0])
    assert r.apply([1.0, 2, 3]).shape == (3,)
    assert r.apply([[1.0, 2, 3]]).shape == (1, 3)
    assert QR.from_quat(Q[:1]).apply([1.0, 2, 3]).shape == (1, 3)
    np.testing.assert_allclose(
        r.apply([1.0, 2, 3], inverse=True),
        SR.from_quat(Q[0]).apply([1.0, 2, 3], inverse=True),
        atol=1e-15,
    )


def test_bench_has_a_quatkit_scipy_row_that_agrees_with_scipy():
    from quatkit.bench.ops import registry
    from quatkit.bench.runner import gate

    ops, _ = registry(("quatkit", "quatkit.scipy"))
    names = [n for n, op in ops.items() if "quatkit.scipy" in op.impls]
    assert {"rotate", "multiply", "from_euler", "to_euler", "to_matrix"} <= set(names)
    for name in names:
        op = ops[name]
        inputs = op.make(64, np.float64)
        ref = op.impls["scipy"]
        expect = ref.output(ref.run(*(ref.prepare(*inputs) if ref.prepare else inputs)))
        impl = op.impls["quatkit.scipy"]
        got = impl.output(impl.run(*(impl.prepare(*inputs) if impl.prepare else inputs)))
        ok, err = gate(op, got, expect, np.float64)
        assert ok, (name, err)


def test_single_rotations_count_as_one_of_many_where_scipy_does():
    a, b = QR.from_quat(Q[0]), QR.from_quat(Q[1])
    sa, sb = SR.from_quat(Q[0]), SR.from_quat(Q[1])
    assert a.approx_equal(b).shape == sa.approx_equal(sb).shape == (1,)
    assert a.mean(axis=0).single and sa.mean(axis=0).single
    assert a.mean(axis=()).shape == sa.mean(axis=()).shape == (1,)
    same_rotation(a.mean(weights=[2.0]).as_quat(), sa.mean(weights=[2.0]).as_quat(), 1e-12)

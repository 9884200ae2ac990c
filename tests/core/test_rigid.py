"""quatkit.rigid (rigid transforms as (quaternion, translation) pairs) against scipy's
RigidTransform."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import RigidTransform as SciTf
from scipy.spatial.transform import Rotation as SciRot
from scipy.spatial.transform._rigid_transform import normalize_dual_quaternion

from quatkit import rigid

SHAPES = [(), (1,), (7,), (3, 1, 2)]
ATOL = {np.float64: 1e-12, np.float32: 2e-5}


def _random(shape, rng, scale=1.0):
    q = rng.normal(size=shape + (4,))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    t = scale * rng.normal(size=shape + (3,))
    return q, t


def _sci(q, t):
    return SciTf.from_components(t, SciRot.from_quat(q))


def _close_rot(a, b, atol):
    """Quaternions equal up to sign."""
    d = np.minimum(np.abs(a - b).max(axis=-1), np.abs(a + b).max(axis=-1))
    assert np.all(d <= atol), d.max()


@pytest.mark.parametrize("shape", SHAPES)
def test_compose_matches_scipy(shape):
    rng = np.random.default_rng(1)
    q1, t1 = _random(shape, rng)
    q2, t2 = _random(shape[-1:], rng)  # broadcasts against shape
    q, t = rigid.compose(q1, t1, q2, t2)
    expected = (_sci(q1, t1) * _sci(q2, t2)).as_matrix()
    np.testing.assert_allclose(rigid.to_matrix(q, t), expected, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(q, axis=-1), 1.0, atol=1e-15)


@pytest.mark.parametrize("shape", SHAPES)
def test_inverse_matches_scipy(shape):
    rng = np.random.default_rng(2)
    q, t = _random(shape, rng)
    qi, ti = rigid.inverse(q, t)
    np.testing.assert_allclose(rigid.to_matrix(qi, ti), _sci(q, t).inv().as_matrix(), atol=1e-12)
    qc, tc = rigid.compose(q, t, qi, ti)
    np.testing.assert_allclose(tc, 0.0, atol=1e-12)
    _close_rot(qc, np.broadcast_to([0.0, 0, 0, 1], qc.shape), 1e-12)


@pytest.mark.parametrize("inverse", [False, True])
@pytest.mark.parametrize("vshape", [(), (5,), (3, 1, 2)])
@pytest.mark.parametrize("shape", SHAPES)
def test_apply_matches_scipy(shape, vshape, inverse):
    rng = np.random.default_rng(3)
    q, t = _random(shape, rng)
    v = rng.normal(size=vshape + (3,))
    try:
        bshape = np.broadcast_shapes(shape, vshape)
    except ValueError:
        with pytest.raises(ValueError, match="Could not broadcast the batch shapes of `q`"):
            rigid.apply(q, t, v, inverse=inverse)
        return
    out = rigid.apply(q, t, v, inverse=inverse)
    assert out.shape == bshape + (3,)
    expected = _sci(q, t).apply(v, inverse=inverse)
    np.testing.assert_allclose(out, expected, atol=1e-12)


@pytest.mark.parametrize("inverse", [False, True])
def test_apply_one_transform_many_points(inverse):
    rng = np.random.default_rng(4)
    q, t = _random((), rng)
    v = rng.normal(size=(1000, 3))
    expected = _sci(q, t).apply(v, inverse=inverse)
    np.testing.assert_allclose(rigid.apply(q, t, v, inverse=inverse), expected, atol=1e-12)
    # a batch of one transform takes the same path
    out = rigid.apply(q[None], t[None], v, inverse=inverse)
    np.testing.assert_allclose(out, expected, atol=1e-12)
    # strided points (the 2-D loop) and float32 points
    w = rng.normal(size=(2000, 3))[::2]
    expected = _sci(q, t).apply(w, inverse=inverse)
    np.testing.assert_allclose(rigid.apply(q, t, w, inverse=inverse), expected, atol=1e-12)
    out = rigid.apply(q.astype(np.float32), t.astype(np.float32), w.astype(np.float32),
                      inverse=inverse)  # fmt: skip
    assert out.dtype == np.float32
    np.testing.assert_allclose(out, expected, atol=2e-5)


def test_non_unit_quaternion_is_normalised():
    rng = np.random.default_rng(5)
    q, t = _random((4,), rng)
    v = rng.normal(size=(4, 3))
    np.testing.assert_allclose(rigid.apply(3.0 * q, t, v), rigid.apply(q, t, v), atol=1e-12)
    qq, _ = rigid.inverse(5.0 * q, t)
    np.testing.assert_allclose(np.linalg.norm(qq, axis=-1), 1.0, atol=1e-15)


@pytest.mark.parametrize("shape", SHAPES)
def test_matrix_round_trip(shape):
    rng = np.random.default_rng(6)
    q, t = _random(shape, rng)
    m = rigid.to_matrix(q, t)
    np.testing.assert_allclose(m, _sci(q, t).as_matrix(), atol=1e-12)
    q2, t2 = rigid.from_matrix(m)
    _close_rot(q2, q, 1e-12)
    np.testing.assert_allclose(t2, t, atol=0)


def test_from_matrix_orthonormalises_and_checks_last_row():
    m = np.eye(4)
    m[:3, :3] *= 2.0
    q, t = rigid.from_matrix(m)
    np.testing.assert_allclose(q, [0, 0, 0, 1], atol=1e-15)
    m = np.eye(4)
    m[3, 0] = 1.0
    with pytest.raises(
        ValueError, match=r"last row of every matrix in `m` .* \(first at index \(\)\)"
    ):
        rigid.from_matrix(m)
    with pytest.raises(
        ValueError, match=r"Expected `m` to have shape \(\.\.\., 4, 4\), got \(3, 3\)"
    ):
        rigid.from_matrix(np.eye(3))


@pytest.mark.parametrize("scale", [1.0, 1e-5, 1e-9, 0.0])
@pytest.mark.parametrize("shape", SHAPES)
def test_exp_coords_match_scipy(shape, scale):
    rng = np.random.default_rng(7)
    xi = rng.normal(size=shape + (6,))
    xi[..., :3] *= scale
    q, t = rigid.from_exp_coords(xi)
    expected = SciTf.from_exp_coords(xi)
    np.testing.assert_allclose(rigid.to_matrix(q, t), expected.as_matrix(), atol=1e-12)
    np.testing.assert_allclose(rigid.to_exp_coords(q, t), expected.as_exp_coords(), atol=1e-12)


def test_exp_coords_of_half_turns():
    # angle π: the rotation vector's sign is arbitrary, the transform is not
    for axis in np.eye(3):
        q = np.append(axis, 0.0)
        t = np.array([1.0, -2.0, 0.5])
        q2, t2 = rigid.from_exp_coords(rigid.to_exp_coords(q, t))
        np.testing.assert_allclose(rigid.to_matrix(q2, t2), rigid.to_matrix(q, t), atol=1e-12)


@pytest.mark.parametrize("scalar_first", [False, True])
@pytest.mark.parametrize("shape", SHAPES)
def test_dual_quat_matches_scipy(shape, scalar_first):
    rng = np.random.default_rng(8)
    q, t = _random(shape, rng)
    q = q * np.sign(q[..., 3:])  # scipy's as_dual_quat chooses the sign by the matrix
    dq = rigid.to_dual_quat(q, t, scalar_first=scalar_first)
    sci = _sci(q, t).as_dual_quat(scalar_first=scalar_first)
    sign = np.sign(np.sum(dq[..., :4] * sci[..., :4], axis=-1, keepdims=True))
    np.testing.assert_allclose(dq * sign, sci, atol=1e-12)
    q2, t2 = rigid.from_dual_quat(dq, scalar_first=scalar_first)
    _close_rot(q2, q, 1e-12)
    np.testing.assert_allclose(t2, t, atol=1e-12)


@pytest.mark.parametrize("scalar_first", [False, True])
def test_from_dual_quat_normalises_like_scipy(scalar_first):
    rng = np.random.default_rng(9)
    dq = rng.normal(size=(50, 8))
    dq[0, :4] = 0.0  # zero real part: the identity rotation
    dq[1] = 0.0
    q, t = rigid.from_dual_quat(dq, scalar_first=scalar_first)
    expected = SciTf.from_dual_quat(dq, scalar_first=scalar_first).as_matrix()
    np.testing.assert_allclose(rigid.to_matrix(q, t), expected, atol=1e-12)
    n = rigid.normalize_dual_quat(dq, scalar_first=scalar_first)
    if not scalar_first:
        np.testing.assert_allclose(n, normalize_dual_quaternion(dq), atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(n[..., :4], axis=-1), 1.0, atol=1e-15)
    np.testing.assert_allclose(np.sum(n[..., :4] * n[..., 4:], axis=-1), 0.0, atol=1e-15)


@pytest.mark.parametrize("n", [-2.0, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5, 3.0])
@pytest.mark.parametrize("shape", SHAPES)
def test_power_matches_scipy(shape, n):
    rng = np.random.default_rng(10)
    q, t = _random(shape, rng)
    qp, tp = rigid.power(q, t, n)
    expected = (_sci(q, t) ** n).as_matrix()
    np.testing.assert_allclose(rigid.to_matrix(qp, tp), expected, atol=1e-12)


def test_power_half_squared_is_the_transform():
    rng = np.random.default_rng(11)
    q, t = _random((20,), rng)
    qh, th = rigid.power(q, t, 0.5)
    q2, t2 = rigid.compose(qh, th, qh, th)
    np.testing.assert_allclose(rigid.to_matrix(q2, t2), rigid.to_matrix(q, t), atol=1e-12)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_float32_stays_float32(dtype):
    rng = np.random.default_rng(12)
    q, t = (a.astype(dtype) for a in _random((6,), rng))
    v = rng.normal(size=(6, 3)).astype(dtype)
    qc, tc = rigid.compose(q, t, q, t)
    assert qc.dtype == dtype and tc.dtype == dtype
    out = rigid.apply(q, t, v)
    assert out.dtype == dtype
    expected = _sci(q.astype(np.float64), t.astype(np.float64)).apply(v.astype(np.float64))
    np.testing.assert_allclose(out, expected, atol=ATOL[dtype])
    assert rigid.to_matrix(q, t).dtype == dtype
    assert rigid.to_exp_coords(q, t).dtype == dtype
    assert rigid.to_dual_quat(q, t).dtype == dtype


def test_empty_batches():
    q = np.zeros((0, 4))
    t = np.zeros((0, 3))
    assert rigid.compose(q, t, q, t)[0].shape == (0, 4)
    assert rigid.apply(q, t, np.zeros((0, 3))).shape == (0, 3)
    assert rigid.to_matrix(q, t).shape == (0, 4, 4)
    assert rigid.to_exp_coords(q, t).shape == (0, 6)
    assert rigid.from_dual_quat(np.zeros((0, 8)))[1].shape == (0, 3)


def test_errors_name_the_argument():
    q = np.array([0.0, 0, 0, 1])
    t = np.zeros(3)
    with pytest.raises(ValueError, match=r"Expected `q` to have shape \(\.\.\., 4\), got \(3,\)"):
        rigid.apply(np.zeros(3), t, t)
    with pytest.raises(ValueError, match=r"Expected `t` to have shape \(\.\.\., 3\), got \(4,\)"):
        rigid.apply(q, np.zeros(4), t)
    with pytest.raises(ValueError, match=r"Expected `v` to have shape \(\.\.\., 3\)"):
        rigid.apply(q, t, np.zeros(2))
    with pytest.raises(ValueError, match=r"`q2` contains 1 zero-norm quaternion"):
        rigid.compose(q, t, np.zeros(4), t)
    with pytest.raises(ValueError, match=r"`t1` contains 1 element\(s\) with NaN"):
        rigid.compose(q, [np.nan, 0, 0], q, t)
    with pytest.raises(ValueError, match=r"`xi` contains 1 element\(s\) with NaN"):
        rigid.from_exp_coords([0, 0, 0, 0, 0, np.inf])
    with pytest.raises(ValueError, match=r"Expected `dq` to have shape \(\.\.\., 8\)"):
        rigid.from_dual_quat(np.zeros(7))
    with pytest.raises(TypeError, match=r"`q`"):
        rigid.to_matrix(np.array(["a"] * 4), t)
    with pytest.raises(TypeError, match=r"Expected `inverse` to be a bool"):
        rigid.apply(q, t, t, inverse="yes")
    with pytest.raises(ValueError, match=r"Expected `n` to be finite"):
        rigid.power(q, t, np.nan)
    with pytest.raises(ValueError, match=r"Could not broadcast the batch shapes of `q1`"):
        rigid.compose(np.tile(q, (2, 1)), t, np.tile(q, (3, 1)), t)


def test_top_level_export():
    import quatkit

    assert quatkit.rigid is rigid
    assert "rigid" in dir(quatkit)

"""Every core function that scipy has, against ``scipy.spatial.transform.Rotation``."""

import itertools
import warnings

import numpy as np
import pytest
from scipy.spatial.transform import Rotation as R

import quatkit as qk
from tests.helpers import same_rotation, tol

SHAPES = [(), (1,), (7,), (3, 1, 2), (200,)]


def hard_quats(dtype=np.float64):
    """Identity, exact 180° about each axis and a diagonal, tiny angles, near-180°."""
    s = np.sqrt(0.5)
    rows = [
        [0, 0, 0, 1],
        [0, 0, 0, -1],
        [1, 0, 0, 0],
        [0, 1, 0, 0],
        [0, 0, 1, 0],
        [s, s, 0, 0],
        [1 / np.sqrt(3)] * 3 + [0],
        [1e-9, 0, 0, 1],
        [0, 1e-13, 0, -1],
        [1, 0, 0, 1e-9],
        [s, 0, 0, s],
        [0, 0, 2, 0],  # non-unit
        [3, -1, 2, 5],
    ]
    return np.array(rows, dtype)


def flat_scipy(q):
    return R.from_quat(np.asarray(q, np.float64).reshape(-1, 4))


def batch_of(shape, dtype, seed=0):
    q = qk.random(shape, rng=seed, dtype=dtype)
    return q


@pytest.mark.parametrize("shape", SHAPES, ids=str)
def test_rotate_paired(shape, dtype):
    q = batch_of(shape, dtype)
    v = np.random.default_rng(1).normal(size=shape + (3,)).astype(dtype)
    got = qk.rotate(q, v)
    assert got.dtype == dtype and got.shape == shape + (3,)
    want = flat_scipy(q).apply(v.reshape(-1, 3).astype(np.float64)).reshape(shape + (3,))
    np.testing.assert_allclose(got, want, atol=tol(dtype, 4), rtol=0)
    inv = qk.rotate(q, v, inverse=True)
    want = flat_scipy(q).apply(v.reshape(-1, 3).astype(np.float64), inverse=True)
    np.testing.assert_allclose(inv.reshape(-1, 3), want, atol=tol(dtype, 4), rtol=0)


@pytest.mark.parametrize("n", [1, 5, 16, 1000, 40000])
def test_rotate_one_quaternion_many_vectors(n, dtype):
    q = qk.random(None, rng=3, dtype=dtype)
    v = np.random.default_rng(2).normal(size=(n, 3)).astype(dtype)
    for inverse in (False, True):
        got = qk.rotate(q, v, inverse=inverse)
        want = R.from_quat(q.astype(np.float64)).apply(v.astype(np.float64), inverse=inverse)
        np.testing.assert_allclose(got, want, atol=tol(dtype, 4), rtol=0)


def test_rotate_hard_cases():
    q = hard_quats()
    v = np.random.default_rng(0).normal(size=(len(q), 3))
    np.testing.assert_allclose(qk.rotate(q, v), R.from_quat(q).apply(v), atol=1e-12, rtol=0)


@pytest.mark.parametrize("shape", SHAPES, ids=str)
def test_multiply(shape, dtype):
    a = batch_of(shape, dtype, 1)
    b = batch_of(shape, dtype, 2)
    got = qk.multiply(a, b)
    assert got.dtype == dtype and got.shape == shape + (4,)
    want = (flat_scipy(a) * flat_scipy(b)).as_quat()
    same_rotation(got.reshape(-1, 4), want, tol(dtype, 4))


def test_multiply_hard_cases():
    q = hard_quats()
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    a, b = np.repeat(q, len(q), 0), np.tile(q, (len(q), 1))
    same_rotation(qk.multiply(a, b), (R.from_quat(a) * R.from_quat(b)).as_quat(), 1e-12)


def test_inverse_conjugate_normalize(dtype):
    q = (qk.random(50, rng=4) * np.linspace(0.5, 3, 50)[:, None]).astype(dtype)
    r = flat_scipy(q)
    same_rotation(qk.normalize(q), r.as_quat(), tol(dtype))
    same_rotation(qk.normalize(qk.inverse(q)), r.inv().as_quat(), tol(dtype))
    same_rotation(qk.normalize(qk.conjugate(q)), r.inv().as_quat(), tol(dtype))
    np.testing.assert_allclose(
        qk.canonical(qk.normalize(q)), r.as_quat(canonical=True), atol=tol(dtype), rtol=0
    )


def test_canonical_ties_match_scipy():
    q = np.array(
        [
            [0, 0, -1, 0],
            [0, -1, 0, 0],
            [-1, 0, 0, 0],
            [0.6, 0, 0, -0.8],
            [-0.6, 0.8, 0, 0],
            [0, -0.6, 0.8, 0],
        ],
        float,
    )
    np.testing.assert_array_equal(qk.canonical(q), R.from_quat(q).as_quat(canonical=True))


def test_angle_and_angle_between(dtype):
    a = qk.random(300, rng=5, dtype=dtype)
    b = qk.random(300, rng=6, dtype=dtype)
    np.testing.assert_allclose(qk.angle(a), flat_scipy(a).magnitude(), atol=tol(dtype, 10))
    want = (flat_scipy(a).inv() * flat_scipy(b)).magnitude()
    np.testing.assert_allclose(qk.angle_between(a, b), want, atol=tol(dtype, 10))
    np.testing.assert_allclose(
        qk.angle(hard_quats()), flat_scipy(hard_quats()).magnitude(), atol=1e-12
    )


def test_power_matches_scipy_pow():
    q = np.concatenate([qk.random(40, rng=7), hard_quats()[:10]])
    q = qk.canonical(q / np.linalg.norm(q, axis=1, keepdims=True))
    # scipy's r**t is the power of the shortest-way (w >= 0) quaternion
    for t in (0.0, 0.25, 0.5, 1.0, 2.0, -1.5):
        same_rotation(qk.power(q, t), (R.from_quat(q) ** t).as_quat(), 1e-12)


@pytest.mark.parametrize("shape", SHAPES, ids=str)
def test_matrix_round_trip_and_parity(shape, dtype):
    q = batch_of(shape, dtype, 8)
    m = qk.to_matrix(q)
    assert m.shape == shape + (3, 3) and m.dtype == dtype
    np.testing.assert_allclose(
        m.reshape(-1, 3, 3), flat_scipy(q).as_matrix(), atol=tol(dtype, 4), rtol=0
    )
    back = qk.from_matrix(m)
    assert back.shape == shape + (4,) and back.dtype == dtype
    same_rotation(
        back.reshape(-1, 4),
        R.from_matrix(m.reshape(-1, 3, 3).astype(float)).as_quat(),
        tol(dtype, 4),
    )


def test_from_matrix_hard_cases():
    q = hard_quats()
    m = R.from_quat(q).as_matrix()
    same_rotation(qk.from_matrix(m), R.from_matrix(m).as_quat(), 1e-12)
    same_rotation(qk.from_matrix(m, assume_valid=True), R.from_matrix(m).as_quat(), 1e-12)


def test_from_matrix_projects_non_orthogonal_like_scipy():
    rng = np.random.default_rng(9)
    m = R.from_quat(qk.random(100, rng=9)).as_matrix()
    noisy = m + rng.normal(scale=1e-2, size=m.shape)
    scaled = m * rng.uniform(0.5, 2.0, size=(100, 1, 1))
    sheared = m @ (np.eye(3) + np.triu(rng.normal(scale=0.2, size=(100, 3, 3)), 1))
    for mats in (noisy, scaled, sheared):
        same_rotation(qk.from_matrix(mats), R.from_matrix(mats).as_quat(), 1e-12)


@pytest.mark.parametrize("degrees", [False, True])
def test_rotvec(dtype, degrees):
    q = np.concatenate([qk.random(100, rng=10), hard_quats()]).astype(dtype)
    rv = qk.to_rotvec(q, degrees=degrees)
    want = flat_scipy(q).as_rotvec(degrees=degrees)
    scale = 180 if degrees else 1
    np.testing.assert_allclose(rv, want, atol=tol(dtype, 10 * scale), rtol=0)
    same_rotation(
        qk.from_rotvec(rv, degrees=degrees),
        R.from_rotvec(rv.astype(float), degrees=degrees).as_quat(),
        tol(dtype, 4),
    )


def test_rotvec_small_angles_series_region():
    rv = np.array([[1e-3, 0, 0], [0, 9.9e-4, 0], [0, 0, 1.01e-3], [1e-9, -2e-9, 3e-9], [0, 0, 0]])
    same_rotation(qk.from_rotvec(rv), R.from_rotvec(rv).as_quat(), 1e-15)
    np.testing.assert_allclose(qk.to_rotvec(qk.from_rotvec(rv)), rv, atol=1e-15, rtol=0)


def _all_seqs(lengths=(1, 2, 3)):
    out = []
    for k in lengths:
        for axes in itertools.product("xyz", repeat=k):
            if all(axes[i] != axes[i + 1] for i in range(k - 1)):
                s = "".join(axes)
                out += [s, s.upper()]
    return out


@pytest.mark.parametrize("seq", _all_seqs())
def test_from_euler_every_sequence(seq, dtype):
    rng = np.random.default_rng(11)
    k = len(seq)
    ang = rng.uniform(-np.pi, np.pi, size=(50, k)).astype(dtype)
    arg = ang[:, 0] if k == 1 else ang
    got = qk.from_euler(seq, arg)
    same_rotation(got, R.from_euler(seq, ang.astype(float)).as_quat(), tol(dtype, 4))
    deg = qk.from_euler(seq, np.degrees(arg.astype(float)).astype(dtype), degrees=True)
    same_rotation(deg, got, tol(dtype, 40))


def _wrap(d):
    return (d + np.pi) % (2 * np.pi) - np.pi


@pytest.mark.parametrize("seq", _all_seqs((3,)))
def test_to_euler_every_sequence(seq, dtype):
    q = qk.random(200, rng=12, dtype=dtype)
    got = qk.to_euler(q, seq)
    want = flat_scipy(q).as_euler(seq)
    np.testing.assert_allclose(_wrap(got - want), 0, atol=tol(dtype, 40))
    deg = qk.to_euler(q, seq, degrees=True)
    np.testing.assert_allclose(np.radians(deg), got, atol=tol(dtype, 40))


def _gimbal_angles(seq, offsets):
    """Angles whose middle value sits at (or next to) the singular values of ``seq``."""
    symmetric = seq[0].lower() == seq[2].lower()
    mids = [0.0, np.pi] if symmetric else [np.pi / 2, -np.pi / 2]
    rng = np.random.default_rng(13)
    rows = []
    for m in mids:
        for off in offsets:
            for sgn in (1, -1):
                a, c = rng.uniform(-3, 3, 2)
                mid = m + sgn * off
                if symmetric and m == 0.0:
                    mid = abs(mid)
                if symmetric and m == np.pi:
                    mid = np.pi - abs(off)
                rows.append([a, mid, c])
    return np.array(rows)


@pytest.mark.parametrize("offset", [0.0, 1e-10])
@pytest.mark.parametrize("seq", _all_seqs((3,)))
def test_to_euler_at_gimbal_lock_matches_scipy(seq, offset):
    ang = _gimbal_angles(seq, [offset])
    q = R.from_euler(seq, ang).as_quat()
    with pytest.warns(qk.GimbalLockWarning):
        got, mask = qk.to_euler(q, seq, return_gimbal=True)
    with pytest.warns(UserWarning):
        want = R.from_quat(q).as_euler(seq)
    assert mask.all()
    np.testing.assert_allclose(_wrap(got - want), 0, atol=1e-9)
    # whatever the split, the angles give back the same rotation, up to the part of
    # size ``offset`` that the lock discards
    same_rotation(qk.from_euler(seq, got), q, 1e-12 + offset)


# components whose sums and differences give every kind of atan2 argument pair: exact
# zeros, subnormals (|y| + |x| far below 2**-900) and ordinary values
_TINY_PARTS = [0.0, 0.6, -0.6, 0.8, 1e-310, -1e-310, 3e-320, -2e-200, 1e-160]


@pytest.mark.parametrize("seq", _all_seqs((3,)))
def test_to_euler_with_subnormal_argument_pairs(seq):
    """Quaternions whose atan2 argument pairs may be subnormal: the Euler kernel skips
    the exact recomputation of such pairs (its _atan2_block docstring says why such an
    angle is never used); the angles must still be scipy's."""
    q = np.array(list(itertools.product(_TINY_PARTS, repeat=4)))
    n2 = np.einsum("ij,ij->i", q, q)
    q = q[(n2 > 0) & (n2 > 1e-300)]  # valid, and normalisable by scipy without underflow
    got = qk.to_euler(q, seq, warn=False)
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        want = R.from_quat(q).as_euler(seq)
    np.testing.assert_allclose(_wrap(got - want), 0, atol=1e-12)


@pytest.mark.parametrize("seq", _all_seqs((3,)))
def test_to_euler_near_gimbal_lock(seq):
    # 1e-5 rad from the singularity: no lock. The first and third angles are then
    # ill-conditioned (rounding of 1e-16 grows by 1/offset), so they are compared at that
    # conditioned tolerance and the rotation they make at full precision.
    ang = _gimbal_angles(seq, [1e-5, 1e-3])
    q = R.from_euler(seq, ang).as_quat()
    got, mask = qk.to_euler(q, seq, return_gimbal=True)
    assert not mask.any()
    want = R.from_quat(q).as_euler(seq)
    np.testing.assert_allclose(_wrap(got - want), 0, atol=1e-16 / 1e-5 * 100)
    same_rotation(qk.from_euler(seq, got), q, 1e-12)


@pytest.mark.parametrize("shape", SHAPES, ids=str)
def test_axis_angle(shape, dtype):
    q = batch_of(shape, dtype, 14)
    axis, ang = qk.to_axis_angle(q)
    assert axis.shape == shape + (3,) and np.shape(ang) == shape
    rv = flat_scipy(q).as_rotvec()
    np.testing.assert_allclose(
        (axis * np.asarray(ang)[..., None]).reshape(-1, 3), rv, atol=tol(dtype, 10), rtol=0
    )
    same_rotation(qk.from_axis_angle(axis, ang), q, tol(dtype, 4))


def test_from_two_vectors_against_align_vectors():
    rng = np.random.default_rng(15)
    u = rng.normal(size=(30, 3))
    v = rng.normal(size=(30, 3)) * 3
    q = qk.from_two_vectors(u, v)
    for i in range(30):
        r, _ = R.align_vectors(v[i : i + 1], u[i : i + 1])
        same_rotation(q[i], r.as_quat(), 1e-12)


def test_scipy_round_trip():
    q = qk.random(10, rng=16)
    r = qk.to_scipy(q)
    assert isinstance(r, R)
    same_rotation(qk.from_scipy(r), q, 1e-15)
    np.testing.assert_allclose(
        qk.to_wxyz(q), R.from_quat(q).as_quat(scalar_first=True), atol=1e-15, rtol=0
    )
    np.testing.assert_array_equal(qk.from_wxyz(qk.to_wxyz(q)), q)

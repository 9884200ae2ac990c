"""Property tests (hypothesis): group axioms, norm preservation, round trips."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import quatkit as qk
from tests.helpers import same_rotation

finite = st.floats(-10, 10, allow_nan=False, allow_infinity=False, width=64)
quat_arr = arrays(np.float64, st.tuples(st.integers(1, 6), st.just(4)), elements=finite).filter(
    lambda q: (np.linalg.norm(q, axis=1) > 1e-3).all()
)
vec_arr = arrays(np.float64, (6, 3), elements=finite)
SET = settings(max_examples=60, deadline=None)


def unit(q):
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


@SET
@given(quat_arr, st.integers(0, 2**31))
def test_associativity(q, seed):
    a, b = unit(q), qk.random(len(q), rng=seed)
    c = qk.random(len(q), rng=seed + 1)
    left = qk.multiply(qk.multiply(a, b), c)
    right = qk.multiply(a, qk.multiply(b, c))
    np.testing.assert_allclose(left, right, atol=1e-14)


@SET
@given(quat_arr)
def test_identity_and_inverse(q):
    e = qk.identity(len(q))
    np.testing.assert_allclose(qk.multiply(q, e), q, atol=0)
    np.testing.assert_allclose(qk.multiply(e, q), q, atol=0)
    np.testing.assert_allclose(qk.multiply(q, qk.inverse(q)), e, atol=1e-14)
    np.testing.assert_allclose(qk.multiply(qk.inverse(q), q), e, atol=1e-14)


@SET
@given(quat_arr, quat_arr)
def test_norm_is_multiplicative(a, b):
    n = min(len(a), len(b))
    a, b = a[:n], b[:n]
    np.testing.assert_allclose(qk.norm(qk.multiply(a, b)), qk.norm(a) * qk.norm(b), rtol=1e-14)


@SET
@given(quat_arr, vec_arr)
def test_rotation_preserves_norm_and_composes(q, v):
    v = v[: len(q)]
    r = qk.rotate(q, v)
    np.testing.assert_allclose(
        np.linalg.norm(r, axis=1), np.linalg.norm(v, axis=1), rtol=1e-13, atol=1e-13
    )
    p = qk.random(len(q), rng=5)
    both = qk.rotate(qk.multiply(p, q), v)  # p ⊗ q = "q, then p"
    np.testing.assert_allclose(both, qk.rotate(p, qk.rotate(q, v)), atol=1e-12)
    np.testing.assert_allclose(qk.rotate(q, r, inverse=True), v, atol=1e-12)
    np.testing.assert_allclose(qk.rotate(-q, v), r, atol=1e-13)  # q and -q: same rotation


@SET
@given(quat_arr)
def test_round_trips(q):
    u = unit(q)
    same_rotation(qk.from_matrix(qk.to_matrix(q)), u, 1e-13)
    same_rotation(qk.from_rotvec(qk.to_rotvec(q)), u, 1e-13)
    axis, ang = qk.to_axis_angle(q)
    same_rotation(qk.from_axis_angle(axis, ang), u, 1e-13)
    for seq in ("xyz", "ZYX", "zxz", "YXY"):
        ang, lock = qk.to_euler(q, seq, warn=False, return_gimbal=True)
        back = qk.from_euler(seq, ang)
        same_rotation(back[~lock], u[~lock], 1e-12)
        # at a lock (middle angle within 1e-7 of singular) the split discards up to that
        same_rotation(back[lock], u[lock], 1e-7)
    np.testing.assert_allclose(qk.exp(qk.log(q)), q, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(qk.from_wxyz(qk.to_wxyz(q)), q)


@SET
@given(quat_arr, st.floats(-3, 3))
def test_power_laws(q, t):
    u = qk.canonical(unit(q))
    np.testing.assert_allclose(qk.multiply(qk.power(u, t), qk.power(u, 1 - t)), u, atol=1e-12)
    np.testing.assert_allclose(qk.angle(qk.power(u, 0.5)), 0.5 * qk.angle(u), atol=1e-12)


@SET
@given(vec_arr, vec_arr)
def test_from_two_vectors_maps_u_onto_v(u, v):
    ok = (np.linalg.norm(u, axis=1) > 1e-6) & (np.linalg.norm(v, axis=1) > 1e-6)
    u, v = u[ok], v[ok]
    q = qk.from_two_vectors(u, v)
    np.testing.assert_allclose(qk.norm(q), 1, atol=1e-14)
    want = v / np.linalg.norm(v, axis=1, keepdims=True)
    got = qk.rotate(q, u / np.linalg.norm(u, axis=1, keepdims=True))
    np.testing.assert_allclose(got, want, atol=1e-12)
    # minimal arc: the rotation angle is the angle between the vectors
    cosang = np.clip(
        np.einsum("ij,ij->i", u, v) / np.linalg.norm(u, axis=1) / np.linalg.norm(v, axis=1), -1, 1
    )
    np.testing.assert_allclose(qk.angle(q), np.arccos(cosang), atol=1e-7)


def test_from_two_vectors_parallel_antiparallel_and_near():
    u = np.array([[1.0, 0, 0], [0, 1, 0], [0, 0, 2], [1, 1, 1], [1, 0, 0], [1, 0, 0]])
    v = np.array([[-1.0, 0, 0], [0, -3, 0], [0, 0, -1], [-1, -1, -1], [1, 0, 0], [-1, 1e-9, 0]])
    q = qk.from_two_vectors(u, v)
    un = u / np.linalg.norm(u, axis=1, keepdims=True)
    vn = v / np.linalg.norm(v, axis=1, keepdims=True)
    np.testing.assert_allclose(qk.rotate(q, un), vn, atol=1e-15)
    np.testing.assert_allclose(q[4], [0, 0, 0, 1], atol=0)
    np.testing.assert_allclose(qk.angle(q[:4]), np.pi, atol=1e-15)


def test_is_unit_and_renormalisation_against_creep():
    q = qk.random(1, rng=3)[0]
    step = qk.from_axis_angle([0.3, -0.2, 0.9], 0.01)
    acc = q.copy()
    for _ in range(20000):
        acc = qk.multiply(step, acc)
    drift = abs(qk.norm(acc) - 1)
    assert drift > 1e-14  # long products creep off the unit sphere...
    fixed = qk.normalize(acc)
    assert qk.is_unit(fixed) and abs(qk.norm(fixed) - 1) <= 2.3e-16  # ...renormalise
    assert not qk.is_unit(acc * 1.001)
    assert qk.is_unit(np.float32([0, 0, 0, 1.0000004]))

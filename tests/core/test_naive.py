"""Kernels against the article's recipes written literally (tests/naive.py)."""

import numpy as np
import pytest

import quatkit as qk
from tests import naive
from tests.helpers import tol


def rows(n, seed):
    q = qk.random(n, rng=seed) * np.random.default_rng(seed).uniform(0.3, 3, (n, 1))
    return q


def test_multiply_matches_the_article_formula(dtype):
    a, b = rows(50, 1).astype(dtype), rows(50, 2).astype(dtype)
    want = np.array([naive.mul(x, y) for x, y in zip(a, b)])
    np.testing.assert_allclose(qk.multiply(a, b), want, rtol=tol(dtype, 4), atol=tol(dtype, 10))


def test_quaternion_units_follow_hamilton():
    i, j, k, one = np.eye(4)
    for x, y, z in ((i, j, k), (j, k, i), (k, i, j)):
        np.testing.assert_array_equal(qk.multiply(x, y), z)
        np.testing.assert_array_equal(qk.multiply(y, x), -z)
        np.testing.assert_array_equal(qk.multiply(x, x), -one)
    np.testing.assert_array_equal(qk.multiply(qk.multiply(i, j), k), -one)


def test_rotate_is_q_p_qinv(dtype):
    q, v = rows(40, 3).astype(dtype), np.random.default_rng(3).normal(size=(40, 3)).astype(dtype)
    want = np.array([naive.rotate(a, b) for a, b in zip(q, v)])
    np.testing.assert_allclose(qk.rotate(q, v), want, atol=tol(dtype, 10))


def test_conjugate_inverse_norm_dot(dtype):
    q = rows(30, 4).astype(dtype)
    p = rows(30, 5).astype(dtype)
    np.testing.assert_allclose(qk.conjugate(q), [naive.conj(x) for x in q], atol=0)
    np.testing.assert_allclose(qk.inverse(q), [naive.inverse(x) for x in q], rtol=tol(dtype, 4))
    np.testing.assert_allclose(qk.norm(q), [np.sqrt(naive.norm2(x)) for x in q], rtol=tol(dtype))
    np.testing.assert_allclose(
        qk.dot(q, p),
        [float(np.dot(x.astype(float), y)) for x, y in zip(q, p)],
        rtol=tol(dtype, 10),
        atol=tol(dtype, 10),
    )


@pytest.mark.parametrize("scale", [1e-9, 1e-5, 0.3, 2.0, 3.1])
def test_exp_log_power(scale, dtype):
    q = (rows(30, 6) * scale).astype(dtype)
    q[:, 3] = np.abs(q[:, 3]) + 0.1
    np.testing.assert_allclose(
        qk.exp(q), [naive.exp(x) for x in q], rtol=tol(dtype, 10), atol=tol(dtype, 10)
    )
    np.testing.assert_allclose(
        qk.log(q), [naive.log(x) for x in q], rtol=tol(dtype, 10), atol=tol(dtype, 10)
    )
    for t in (-0.7, 0.5, 1.0, 2.5):
        np.testing.assert_allclose(
            qk.power(q, t),
            [naive.power(x, t) for x in q],
            rtol=tol(dtype, 100),
            atol=tol(dtype, 100),
        )


def test_log_of_real_quaternions():
    np.testing.assert_allclose(qk.log([0, 0, 0, 2.0]), [0, 0, 0, np.log(2)])
    np.testing.assert_allclose(qk.log([0, 0, 0, -1.0]), naive.log([0, 0, 0, -1.0]))
    np.testing.assert_allclose(qk.exp(qk.log([0, 0, 0, -1.0])), [0, 0, 0, -1], atol=1e-15)


def test_axis_angle_recipe(dtype):
    rng = np.random.default_rng(7)
    axis = rng.normal(size=(20, 3)).astype(dtype)
    th = rng.uniform(-7, 7, 20).astype(dtype)
    want = [naive.axis_angle(a, t) for a, t in zip(axis, th)]
    np.testing.assert_allclose(qk.from_axis_angle(axis, th), want, atol=tol(dtype, 4))
    # counter-clockwise seen from the tip of the axis: +90° about z takes x to y
    np.testing.assert_allclose(
        qk.rotate(qk.from_axis_angle([0, 0, 1], np.pi / 2), [1.0, 0, 0]), [0, 1, 0], atol=1e-15
    )


def test_angle_and_two_vectors():
    q = rows(30, 8)
    np.testing.assert_allclose(qk.angle(q), [naive.angle(x) for x in q], atol=1e-7)
    rng = np.random.default_rng(9)
    u, v = rng.normal(size=(20, 3)), rng.normal(size=(20, 3))
    want = np.array([naive.two_vectors(a, b) for a, b in zip(u, v)])
    np.testing.assert_allclose(qk.from_two_vectors(u, v), want, atol=1e-15)

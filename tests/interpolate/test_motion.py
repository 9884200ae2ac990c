"""Angular velocity: analytic velocity of sampled tracks against fine finite differences,
velocity between samples against the recipe, integration, the round trip, errors."""

import numpy as np
import pytest

import quatkit as qk
from tests import naive
from tests.helpers import rand_quat, same_rotation


def smooth_keys(k, seed=0, step=0.6):
    rng = np.random.default_rng(seed)
    rv = np.cumsum(rng.standard_normal((k, 3)) * step / np.sqrt(3), axis=0)
    return qk.multiply(rand_quat((), seed=seed), qk.from_rotvec(rv))


def fd_velocity(keys, times, at, method, world, h=1e-3):
    """Central differences of the sampled curve, Richardson-extrapolated (error O(h⁴))."""

    def central(step):
        qp = qk.sample_tracks(keys[None], times, at + step, method=method)[0]
        qm = qk.sample_tracks(keys[None], times, at - step, method=method)[0]
        rel = qk.multiply(qp, qk.conjugate(qm)) if world else qk.multiply(qk.conjugate(qm), qp)
        return qk.to_rotvec(rel) / (2 * step)

    return (4 * central(h / 2) - central(h)) / 3


@pytest.mark.parametrize("method", ["slerp", "nlerp", "squad"])
@pytest.mark.parametrize("frame", ["world", "body"])
@pytest.mark.parametrize("uniform", [True, False])
def test_analytic_velocity_matches_fine_finite_differences(method, frame, uniform):
    k = smooth_keys(6, seed=1)
    rng = np.random.default_rng(2)
    t = np.arange(6.0) * 0.7 if uniform else np.cumsum(rng.uniform(0.3, 1.5, 6))
    at = np.linspace(t[0], t[-1], 400)
    at = at[np.min(np.abs(at[:, None] - t[None]), axis=1) > 2e-3]  # away from the keys
    _, w = qk.sample_tracks(k[None], t, at, method=method, velocity=frame)
    ref = fd_velocity(k, t, at, method, frame == "world")
    assert np.abs(w[0] - ref).max() <= 1e-8


def test_world_and_body_velocities_are_related_by_the_rotation():
    k = smooth_keys(5, seed=3)
    t = np.cumsum([0.0, 0.5, 1.0, 0.3, 0.8])
    at = np.linspace(-0.5, 3.0, 50)
    for method in ("slerp", "nlerp", "squad", "step"):
        q, ww = qk.sample_tracks(k[None], t, at, method=method, velocity="world")
        _, wb = qk.sample_tracks(k[None], t, at, method=method, velocity="body")
        np.testing.assert_allclose(qk.rotate(q[0], wb[0]), ww[0], atol=1e-13)


def test_slerp_turns_at_constant_speed_about_a_fixed_axis():
    k = smooth_keys(4, seed=4)
    t = np.array([0.0, 0.4, 1.5, 2.0])
    at = np.linspace(0, 2, 201)[:-1]
    _, w = qk.sample_tracks(k[None], t, at, velocity="world")
    seg = np.searchsorted(t, at, side="right") - 1
    speed = qk.angle_between(k[:-1], k[1:]) / np.diff(t)
    np.testing.assert_allclose(np.linalg.norm(w[0], axis=1), speed[seg], rtol=1e-13)
    for s in range(3):
        np.testing.assert_allclose(
            w[0][seg == s], np.broadcast_to(w[0][seg == s][0], ((seg == s).sum(), 3)), atol=1e-13
        )


def test_velocity_is_zero_where_keys_are_held():
    k = smooth_keys(3, seed=5)
    t = np.array([1.0, 2.0, 3.0])
    _, w = qk.sample_tracks(k[None], t, [0.0, 0.99, 3.0, 4.0], method="squad", velocity="world")
    assert not w.any()
    _, w = qk.sample_tracks(k[None], t, [1.5, 2.5], method="step", velocity="body")
    assert not w.any()
    _, w = qk.sample_tracks([k[:1]], [t[:1]], [0.0, 1.0, 2.0], velocity="world")
    assert not w.any()


def test_velocity_between_samples_matches_the_recipe():
    q = smooth_keys(30, seed=6, step=0.3)
    q[::3] *= -1  # signs do not matter
    dt = np.random.default_rng(7).uniform(0.01, 0.2, 29)
    for frame in ("world", "body"):
        w = qk.angular_velocity(q, dt, frame=frame)
        ref = [naive.rates(q[i], q[i + 1], dt[i], frame == "world") for i in range(29)]
        np.testing.assert_allclose(w, ref, atol=1e-12)


def test_velocity_between_samples_along_an_axis_with_per_curve_steps():
    q = np.stack([smooth_keys(12, seed=s, step=0.3) for s in range(3)])  # (3, 12, 4)
    at = np.cumsum(np.random.default_rng(8).uniform(0.05, 0.5, (3, 12)), axis=1)
    w = qk.angular_velocity(q, np.diff(at, axis=1), axis=1)
    assert w.shape == (3, 11, 3)
    for c in range(3):
        np.testing.assert_allclose(w[c], qk.angular_velocity(q[c], np.diff(at[c])), atol=0)
    w0 = qk.angular_velocity(np.swapaxes(q, 0, 1), np.diff(at, axis=1).T, axis=0)
    np.testing.assert_allclose(np.swapaxes(w0, 0, 1), w, atol=0)
    ws = qk.angular_velocity(q, 0.1, axis=-1)  # a scalar step for every curve
    np.testing.assert_allclose(ws[1], qk.angular_velocity(q[1], np.full(11, 0.1)), atol=0)


def test_integrate_matches_the_recipe():
    rng = np.random.default_rng(9)
    w = rng.standard_normal((40, 3))
    q0 = rand_quat((), seed=10)
    for frame in ("world", "body"):
        q = qk.integrate(q0, w, 0.05, frame=frame)
        assert q.shape == (41, 4)
        ref = naive.integrate(q0, w, 0.05, frame == "world")
        np.testing.assert_allclose(q, ref, atol=1e-14)


def test_integrate_constant_rate_is_exact():
    q = qk.integrate([0.0, 0, 0, 1], np.tile([0.0, 0.0, 0.3], (1000, 1)), 0.01)
    np.testing.assert_allclose(qk.angle(q[-1]), 3.0, atol=1e-12)
    np.testing.assert_allclose(qk.norm(q), 1, atol=4e-16)


def test_integrate_batches_and_float32():
    rng = np.random.default_rng(11)
    w = rng.standard_normal((25, 4, 3))  # 25 steps of 4 bodies
    q0 = rand_quat(4, seed=12)
    dt = rng.uniform(0.01, 0.1, 25)
    q = qk.integrate(q0, w, dt, axis=0)
    assert q.shape == (26, 4, 4)
    for b in range(4):
        np.testing.assert_allclose(q[:, b], qk.integrate(q0[b], w[:, b], dt), atol=0)
    q32 = qk.integrate(q0.astype(np.float32), w.astype(np.float32), dt)
    assert q32.dtype == np.float32
    same_rotation(q32, q, 1e-6)


@pytest.mark.parametrize("frame", ["world", "body"])
def test_round_trip_from_a_squad_curve_over_10k_steps(frame):
    k = smooth_keys(12, seed=13, step=1.0)
    t = np.cumsum(np.random.default_rng(14).uniform(0.5, 2.0, 12))
    at = np.linspace(t[0], t[-1], 10_001)
    q = qk.sample_tracks(k[None], t, at, method="squad")[0]
    dt = np.diff(at)
    back = qk.integrate(q[0], qk.angular_velocity(q, dt, frame=frame), dt, frame=frame)
    assert qk.angle_between(back, q).max() <= 1e-9


def test_integrating_the_analytic_velocity_converges_at_second_order():
    # ω at mid-steps, held constant per step: error ∝ dt² (checks ω against the curve)
    k = smooth_keys(5, seed=15)
    t = np.arange(5.0)
    errors = []
    for n in (200, 400):
        at = np.linspace(0, 4, n + 1)
        q = qk.sample_tracks(k[None], t, at, method="squad")[0]
        _, w = qk.sample_tracks(
            k[None], t, 0.5 * (at[1:] + at[:-1]), method="squad", velocity="world"
        )
        errors.append(qk.angle_between(qk.integrate(q[0], w[0], 4 / n), q).max())
    assert 3 < errors[0] / errors[1] < 5


def test_errors():
    q = smooth_keys(5)
    with pytest.raises(
        ValueError, match=r"Expected `frame` to be 'world' or 'body', got 'local'\."
    ):
        qk.angular_velocity(q, 0.1, frame="local")
    with pytest.raises(
        ValueError,
        match=r"Expected at least 2 samples along `axis` 0 of `q` "
        r"\(1, 4\)\.",
    ):
        qk.angular_velocity(q[:1], 0.1)
    with pytest.raises(
        ValueError,
        match=r"Expected `dt` to be positive and finite, got 0\.0 "
        r"\(step 2\)\.",
    ):
        qk.angular_velocity(q, [0.1, 0.1, 0.0, 0.1])
    with pytest.raises(
        ValueError,
        match=r"Expected `dt` to be a scalar, of shape \(4,\), or to "
        r"broadcast against \(4,\), got \(3,\)\.",
    ):
        qk.angular_velocity(q, [0.1, 0.1, 0.1])
    with pytest.raises(ValueError, match=r"Expected `q` to hold a sequence along `axis`"):
        qk.angular_velocity(q[0], 0.1)
    bad = q.copy()
    bad[2] = 0
    with pytest.raises(
        ValueError,
        match=r"`q` contains 1 zero-norm quaternion\(s\) \(first at "
        r"index 2\); an angular velocity needs a non-zero quaternion\.",
    ):
        qk.angular_velocity(bad, 0.1)
    w = np.zeros((4, 3))
    with pytest.raises(
        ValueError,
        match=r"Expected `omega` to have shape \(\.\.\., 3\), got "
        r"\(4, 4\)\.",
    ):
        qk.integrate(q[0], np.zeros((4, 4)), 0.1)
    with pytest.raises(
        ValueError,
        match=r"Expected the batch shape of `q0` \(2, 4\) to broadcast "
        r"to the batch shape \(\) of `omega` without its time axis\.",
    ):
        qk.integrate(q[:2], w, 0.1)
    w[1, 2] = np.inf
    with pytest.raises(
        ValueError,
        match=r"`omega` contains 1 element\(s\) with NaN or infinite "
        r"values \(first at index 1\)\.",
    ):
        qk.integrate(q[0], w, 0.1)
    with pytest.raises(ValueError, match=r"`q0` contains 1 zero-norm quaternion\(s\)"):
        qk.integrate(np.zeros(4), np.zeros((4, 3)), 0.1)
    with pytest.raises(
        ValueError,
        match=r"Expected `dt` to be positive and finite, got -0\.1 "
        r"\(step 0\)\.",
    ):
        qk.integrate(q[0], np.zeros((4, 3)), -0.1)

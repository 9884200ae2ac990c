"""quatkit.scipy.RigidTransform and RotationSpline beyond scipy's own test modules (those
run in tests/scipy/test_conformance.py): parity with scipy on random input, the paths
the kernels take (one transform on many points, unsorted and extrapolated sample times,
huge angles), copies, pickling and the boundary with scipy's objects."""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest
from scipy.spatial.transform import RigidTransform as SciTf
from scipy.spatial.transform import Rotation as SciRot
from scipy.spatial.transform import RotationSpline as SciSpline

from quatkit.scipy import RigidTransform, Rotation, RotationSpline


def _pair(shape, seed):
    rng = np.random.default_rng(seed)
    q = rng.normal(size=shape + (4,))
    t = rng.normal(size=shape + (3,))
    sci = SciTf.from_components(t, SciRot.from_quat(q))
    ours = RigidTransform.from_components(t, Rotation.from_quat(q))
    return sci, ours


def _same_rot(a, b, atol):
    d = np.minimum(np.abs(a - b).max(axis=-1), np.abs(a + b).max(axis=-1))
    assert np.all(d <= atol), d.max()


@pytest.mark.parametrize("shape", [(), (1,), (1000,), (4, 5)])
def test_rigid_matches_scipy(shape):
    sci, ours = _pair(shape, 1)
    sci2, ours2 = _pair(shape, 2)
    v = np.random.default_rng(3).normal(size=(1000, 3) if shape in [(), (1,), (1000,)] else (3,))
    for inverse in (False, True):
        np.testing.assert_allclose(ours.apply(v, inverse=inverse), sci.apply(v, inverse=inverse),
                                   atol=1e-12)  # fmt: skip
    np.testing.assert_allclose((ours * ours2).as_matrix(), (sci * sci2).as_matrix(), atol=1e-12)
    np.testing.assert_allclose(ours.inv().as_matrix(), sci.inv().as_matrix(), atol=1e-12)
    # scipy's documented definition; scipy's own ``**`` is off by up to 7e-8 at some
    # angles (see test_power_against_the_matrix_logarithm)
    expected = SciTf.from_exp_coords(sci.as_exp_coords() * 0.3).as_matrix()
    np.testing.assert_allclose((ours**0.3).as_matrix(), expected, atol=1e-12)
    np.testing.assert_allclose(ours.as_exp_coords(), sci.as_exp_coords(), atol=1e-12)
    # the same sign as scipy's, whose quaternions come from the matrix
    np.testing.assert_allclose(ours.as_dual_quat(), sci.as_dual_quat(), atol=1e-12)
    np.testing.assert_allclose(ours.rotation.as_quat(), sci.rotation.as_quat(), atol=1e-12)
    assert ours.single == sci.single and ours.shape == sci.shape


def test_power_against_the_matrix_logarithm():
    from scipy.linalg import expm, logm

    _, ours = _pair((20,), 11)
    for n in (0.3, -0.7, 2.5):
        p = (ours**n).as_matrix()
        for k in range(20):
            ref = np.real(expm(n * logm(ours[k].as_matrix())))
            np.testing.assert_allclose(p[k], ref, atol=1e-12)


def test_copy_flag_holds_the_given_matrix():
    m = np.eye(4)
    tf = RigidTransform(m, normalize=False, copy=False)
    m[0, 3] = 5.0
    assert tf.as_matrix()[0, 3] == 5.0
    np.testing.assert_allclose(tf.apply([0.0, 0, 0]), [5.0, 0, 0])
    m = np.eye(4)
    tf = RigidTransform(m, normalize=False, copy=True)
    m[0, 3] = 5.0
    assert tf.as_matrix()[0, 3] == 0.0


def test_copies_and_pickles_are_independent():
    _, tf = _pair((3,), 4)
    before = tf.as_matrix()
    for other in (copy.copy(tf), copy.deepcopy(tf), pickle.loads(pickle.dumps(tf))):
        assert isinstance(other, RigidTransform)
        np.testing.assert_array_equal(other.as_matrix(), before)
        other[0] = RigidTransform.identity()
        np.testing.assert_array_equal(tf.as_matrix(), before)
    sub = tf[1:]
    sub[0] = RigidTransform.identity()
    np.testing.assert_array_equal(tf.as_matrix(), before)


def test_scipy_objects_do_not_mix():
    sci, ours = _pair((2,), 5)
    with pytest.raises(TypeError, match=r"RigidTransform\.from_scipy"):
        ours * sci
    with pytest.raises(TypeError, match=r"RigidTransform\.from_scipy"):
        sci * ours
    with pytest.raises(TypeError):
        ours * 2
    with pytest.raises(TypeError, match=r"Expected `rotation` to be a `Rotation`.*from_scipy"):
        RigidTransform.from_rotation(SciRot.identity())
    with pytest.raises(TypeError, match=r"Expected `rotations` to be a `Rotation`"):
        RotationSpline([0, 1], SciRot.random(2, rng=0))
    with pytest.raises(TypeError, match=r"Expected `transform` to be a scipy RigidTransform"):
        RigidTransform.from_scipy(ours)


def test_scipy_round_trip():
    sci, _ = _pair((6,), 6)
    ours = RigidTransform.from_scipy(sci)
    np.testing.assert_allclose(ours.as_matrix(), sci.as_matrix(), atol=1e-15)
    back = ours.to_scipy()
    assert isinstance(back, SciTf)
    np.testing.assert_allclose(back.as_matrix(), sci.as_matrix(), atol=1e-15)


def _splines(n_keys, seed):
    rng = np.random.default_rng(seed)
    times = np.cumsum(rng.uniform(0.1, 2.0, n_keys))
    q = rng.normal(size=(n_keys, 4))
    return (
        times,
        SciSpline(times, SciRot.from_quat(q)),
        RotationSpline(times, Rotation.from_quat(q)),
    )


@pytest.mark.parametrize("n_keys", [2, 3, 50])
def test_spline_matches_scipy(n_keys):
    times, sci, ours = _splines(n_keys, 7)
    rng = np.random.default_rng(8)
    lo, hi = times[0], times[-1]
    x = np.concatenate([
        times,  # the keys themselves (right-continuous intervals)
        np.sort(rng.uniform(lo, hi, 5000)),  # sorted: walked
        rng.uniform(lo - 3, hi + 3, 5000),  # unsorted and extrapolated: searched
        [lo - 100.0, hi + 100.0],
    ])  # fmt: skip
    _same_rot(ours(x).as_quat(), sci(x).as_quat(), 1e-12)
    scale = np.abs(sci(x, 1)).max()  # rounding noise of zero accelerations is relative to it
    for order in (1, 2):
        np.testing.assert_allclose(ours(x, order), sci(x, order), rtol=1e-9, atol=1e-12 * scale)
    r = ours(float(times[1] + 0.01))
    assert r.single
    np.testing.assert_allclose(r.as_quat(), sci(times[1] + 0.01).as_quat(), atol=1e-12)
    assert ours(np.array([])).as_quat().shape == (0, 4)
    assert ours(np.array([]), 1).shape == (0, 3)


def test_spline_huge_angles_use_the_exact_reduction():
    # a constant rate of 1 rad/s extrapolated to 3e6 s: angles beyond 2**20
    keys = SciRot.from_rotvec([[0, 0, 0], [0, 0, 1.0]])
    sci = SciSpline([0, 1], keys)
    ours = RotationSpline([0, 1], Rotation.from_quat(keys.as_quat()))
    x = np.array([0.5, 3e6, 3e6 + 0.25, 4e6, 0.75])
    _same_rot(ours(x).as_quat(), sci(x).as_quat(), 1e-9)


def test_spline_errors_as_scipy():
    times, _, ours = _splines(5, 9)
    with pytest.raises(ValueError, match="`order` must be 0, 1 or 2."):
        ours(1.0, 3)
    with pytest.raises(ValueError, match="`times` must be at most 1-dimensional."):
        ours(np.zeros((2, 2)))
    with pytest.raises(ValueError, match="zero norm quaternions"):
        ours([times[0], np.nan])  # scipy's normalisation of the NaN product refuses it
    assert np.isnan(ours([np.nan], 1)).all()
    with pytest.raises(ValueError, match="strictly increasing"):
        RotationSpline([0, 1, 1], Rotation.random(3, rng=0))
    with pytest.raises(ValueError, match="at least 2 rotations"):
        RotationSpline([0], Rotation.random(1, rng=0))


@pytest.mark.parametrize("module", ["quatkit.scipy._rigid", "quatkit.scipy._spline"])
def test_docstring_examples_run(module):
    import doctest
    import importlib

    res = doctest.testmod(importlib.import_module(module), extraglobs={"np": np})
    assert res.attempted > 0 and res.failed == 0

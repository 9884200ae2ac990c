"""In-memory transforms of points and normals: parity with scipy and the naive recipe,
pivots, NaN handling, chunking invariance, the centroid, and every error message."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import quatkit as qk
from quatkit.pointcloud import centroid, transform_normals, transform_points
from quatkit.pointcloud._transform import CENTROID_BLOCK, CentroidSum, make_plan
from tests.naive import centroid as naive_centroid
from tests.naive import transform_point

TOL = {np.float64: 1e-12, np.float32: 1e-6}


def cloud(n, dtype=np.float64, seed=0, offset=0.0):
    rng = np.random.default_rng(seed)
    return (rng.normal(size=(n, 3)) * 10 + offset).astype(dtype)


Q = qk.from_euler("xyz", [0.4, -1.2, 2.5])


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("n", [1, 7, 20000])  # serial and parallel kernels
def test_matches_scipy_about_origin(dtype, n):
    p = cloud(n, dtype)
    out = transform_points(p, Q.astype(dtype))
    assert out.dtype == dtype and out.shape == p.shape
    ref = Rotation.from_quat(Q).apply(p.astype(np.float64))
    np.testing.assert_allclose(out, ref, atol=TOL[dtype] * 40, rtol=0)


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_matches_scipy_with_pivot_and_translation(dtype):
    p = cloud(500, dtype, offset=1000.0)
    c = np.array([1000.5, 999.0, 1001.0])
    t = np.array([3.0, -4.0, 5.0])
    out = transform_points(p, Q, about=c, translate=t)
    ref = Rotation.from_quat(Q).apply(p.astype(np.float64) - c) + c + t
    np.testing.assert_allclose(out, ref, atol=TOL[dtype] * 2000, rtol=0)


def test_matches_naive_recipe_one_point_at_a_time():
    p = cloud(30, seed=3)
    c, t = [1.0, -2.0, 0.5], [0.25, 0.0, -7.0]
    out = transform_points(p, Q, about=c, translate=t)
    for i in range(len(p)):
        np.testing.assert_allclose(out[i], transform_point(Q, p[i], c, t), atol=1e-12, rtol=0)


def test_centroid_pivot_keeps_the_centroid_fixed():
    p = cloud(1000, offset=5e5)
    out = transform_points(p, Q, about="centroid")
    np.testing.assert_allclose(centroid(out), centroid(p), atol=1e-9, rtol=0)
    ref = Rotation.from_quat(Q).apply(p - p.mean(axis=0)) + p.mean(axis=0)
    np.testing.assert_allclose(out, ref, atol=1e-8, rtol=0)


def test_identity_rotation_is_exact():
    p = cloud(100)
    np.testing.assert_array_equal(transform_points(p, [0.0, 0, 0, 1]), p)


def test_non_unit_quaternion_rotates_without_scaling():
    p = cloud(50)
    np.testing.assert_allclose(
        transform_points(p, 3.0 * Q), transform_points(p, Q), atol=1e-12, rtol=0
    )


def test_nan_points_stay_nan_and_others_are_unchanged():
    p = cloud(10)
    p[3, 1] = np.nan
    p[7, 0] = np.inf
    out = transform_points(p, Q, translate=[1, 2, 3])
    assert np.isnan(out[3]).all()
    assert not np.isfinite(out[7]).any()
    good = [i for i in range(10) if i not in (3, 7)]
    np.testing.assert_array_equal(out[good], transform_points(p[good], Q, translate=[1, 2, 3]))


def test_nonfinite_count_from_the_plan():
    p = cloud(10)
    p[[1, 4, 5]] = np.nan
    plan = make_plan(Q)
    assert plan.points(p, np.empty_like(p)) == 3


def test_normals_are_rotated_never_shifted():
    n = cloud(40)
    out = transform_normals(n, Q)
    np.testing.assert_allclose(out, Rotation.from_quat(Q).apply(n), atol=1e-12, rtol=0)


def test_int_points_become_float64():
    out = transform_points(np.array([[1, 0, 0]]), qk.from_axis_angle([0, 0, 1], np.pi / 2))
    assert out.dtype == np.float64
    np.testing.assert_allclose(out, [[0, 1, 0]], atol=1e-15)


def test_batch_shapes_and_out_in_place():
    p = cloud(8).reshape(2, 4, 3)
    ref = transform_points(p, Q, translate=[1, 1, 1])
    assert ref.shape == (2, 4, 3)
    buf = p.copy()
    res = transform_points(buf, Q, translate=[1, 1, 1], out=buf)
    assert res is buf
    np.testing.assert_array_equal(buf, ref)


@settings(max_examples=25, deadline=None)
@given(
    st.lists(st.integers(1, 40), min_size=1, max_size=6),
    st.sampled_from(["origin", "centroid", "point"]),
    st.sampled_from([np.float64, np.float32]),
)
def test_any_chunking_gives_the_same_bits(sizes, about, dtype):
    n = sum(sizes)
    p = cloud(n, dtype, seed=n, offset=100.0)
    if n > 1:  # one NaN point, and at least one finite point left for the centroid
        p[n // 2, 0] = np.nan
    piv = {"point": [100.0, 101.0, 99.0]}.get(about, about)
    plan = make_plan(Q, [1.0, 2.0, 3.0], piv, centroid=lambda: centroid(p))
    whole = np.empty_like(p)
    plan.points(p, whole)
    parts, i = [], 0
    for k in sizes:
        o = np.empty((k, 3), dtype)
        plan.points(p[i : i + k], o, parallel=False)
        parts.append(o)
        i += k
    np.testing.assert_array_equal(np.concatenate(parts), whole)


def test_centroid_matches_exact_mean_with_large_offsets():
    p = cloud(3 * CENTROID_BLOCK + 17, offset=6.5e6)
    p[5] = np.nan
    np.testing.assert_allclose(centroid(p), naive_centroid(p.tolist()), atol=1e-8, rtol=0)


@settings(max_examples=15, deadline=None)
@given(st.lists(st.integers(1, 3 * CENTROID_BLOCK // 2), min_size=1, max_size=5))
def test_centroid_bits_do_not_depend_on_chunking(sizes):
    p = cloud(sum(sizes), offset=1e3, seed=len(sizes))
    acc, i = CentroidSum(), 0
    for k in sizes:
        acc.add(p[i : i + k])
        i += k
    np.testing.assert_array_equal(acc.result(), centroid(p))


def test_centroid_skips_nonfinite_and_refuses_none_finite():
    np.testing.assert_array_equal(centroid([[0.0, 0, 0], [2, 2, 2], [np.inf, 0, 0]]), [1, 1, 1])
    with pytest.raises(ValueError, match="no finite points"):
        centroid([[np.nan, 0, 0]])
    with pytest.raises(ValueError, match="no finite points"):
        transform_points(np.empty((0, 3)), Q, about="centroid")


def test_empty_input_gives_empty_output():
    assert transform_points(np.empty((0, 3)), Q).shape == (0, 3)


@pytest.mark.parametrize(
    "kwargs, exc, msg",
    [
        (dict(rotation=[0, 0, 1]), ValueError, r"Expected `rotation` to have shape \(\.\.\., 4\)"),
        (dict(rotation=np.ones((2, 4))), ValueError, r"one quaternion of shape \(4,\)"),
        (dict(rotation=[0, 0, 0, 0]), ValueError, r"`rotation` contains 1 zero-norm"),
        (dict(rotation=[np.nan, 0, 0, 1]), ValueError, r"`rotation` contains 1 element"),
        (dict(translate=[1, 2]), ValueError, r"Expected `translate` to have shape \(3,\)"),
        (dict(translate=[1, np.nan, 2]), ValueError, r"Expected `translate` to be finite"),
        (dict(about="middle"), ValueError, r"Expected `about` to be 'origin', 'centroid'"),
        (dict(about=[1, 2]), ValueError, r"Expected `about` to have shape \(3,\)"),
        (dict(rotation=["a", "b", "c", "d"]), TypeError, r"`rotation` to be an array of real"),
    ],
)
def test_errors(kwargs, exc, msg):
    args = dict(rotation=Q)
    args.update(kwargs)
    rot = args.pop("rotation")
    with pytest.raises(exc, match=msg):
        transform_points(cloud(3), rot, **args)


def test_points_shape_error():
    with pytest.raises(ValueError, match=r"Expected `points` to have shape \(\.\.\., 3\), got"):
        transform_points(np.zeros((4, 2)), Q)
    with pytest.raises(ValueError, match=r"Expected `normals` to have shape"):
        transform_normals(np.zeros(4), Q)


def test_importing_stays_light():
    import subprocess
    import sys

    code = (
        "import sys, quatkit, quatkit.pointcloud, quatkit.dask;"
        "print(sorted({m.split('.')[0] for m in sys.modules} & {'dask', 'distributed', 'laspy',"
        " 'matplotlib', 'trimesh', 'plyfile', 'open3d'}))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_warmup_hook_compiles_the_point_cloud_paths(dtype):
    from quatkit import pointcloud

    pointcloud._warmup(np.dtype(dtype), 2)  # called by `quatkit warmup`
    p = cloud(2, dtype)
    np.testing.assert_array_equal(transform_points(p, [0.0, 0, 0, 1]), p)

"""Every error message of the core API, pinned."""

import numpy as np
import pytest

import quatkit as qk

Q = np.array([0.0, 0, 0, 1])


@pytest.mark.parametrize(
    "call, exc, msg",
    [
        (
            lambda: qk.multiply(np.ones((5, 3)), Q),
            ValueError,
            r"Expected `a` to have shape \(\.\.\., 4\), got \(5, 3\)\.",
        ),
        (
            lambda: qk.multiply(Q, np.ones(3)),
            ValueError,
            r"Expected `b` to have shape \(\.\.\., 4\), got \(3,\)\.",
        ),
        (
            lambda: qk.rotate(np.ones((2, 4)), np.ones((2, 4))),
            ValueError,
            r"Expected `v` to have shape \(\.\.\., 3\), got \(2, 4\)\.",
        ),
        (
            lambda: qk.rotate(5.0, np.ones(3)),
            ValueError,
            r"Expected `q` to have shape \(\.\.\., 4\), got \(\)\.",
        ),
        (
            lambda: qk.to_matrix(np.ones((2, 2, 4))[..., :3]),
            ValueError,
            r"Expected `q` to have shape \(\.\.\., 4\), got \(2, 2, 3\)\.",
        ),
        (
            lambda: qk.from_matrix(np.ones((4, 3))),
            ValueError,
            r"Expected `matrix` to have shape \(\.\.\., 3, 3\), got \(4, 3\)\.",
        ),
        (
            lambda: qk.from_rotvec(np.ones(4)),
            ValueError,
            r"Expected `rotvec` to have shape \(\.\.\., 3\), got \(4,\)\.",
        ),
        (
            lambda: qk.multiply(np.ones((3, 4)), np.ones((5, 4))),
            ValueError,
            r"Could not broadcast the batch shapes of `a` \(3, 4\), `b` \(5, 4\) together\.",
        ),
        (
            lambda: qk.rotate(np.ones((2, 4)), np.ones((3, 3))),
            ValueError,
            r"Could not broadcast the batch shapes of `q` \(2, 4\), `v` \(3, 3\) together\.",
        ),
        (
            lambda: qk.power(np.ones((2, 4)), np.ones(3)),
            ValueError,
            r"Could not broadcast the batch shapes of `q` \(2, 4\), `t` \(3,\) together\.",
        ),
    ],
)
def test_shape_errors(call, exc, msg):
    with pytest.raises(exc, match=msg):
        call()


@pytest.mark.parametrize(
    "bad, kind",
    [
        (np.ones(4, complex), "complex128"),
        (np.array([1, 2, 3, "a"]), "<U"),
        (np.array([Q, None], dtype=object), "object"),
    ],
)
def test_dtype_errors(bad, kind):
    with pytest.raises(
        TypeError, match=rf"Expected `q` to be an array of real numbers .*got dtype {kind}"
    ):
        qk.normalize(bad)


def test_ragged_input_names_the_argument():
    with pytest.raises(TypeError, match=r"Expected `v` to be an array of real numbers, could not"):
        qk.rotate(Q, [[1, 2, 3], [1, 2]])


def test_ints_bools_lists_become_float64():
    assert qk.normalize([0, 0, 0, 2]).dtype == np.float64
    assert qk.conjugate(np.array([1, 0, 0, 0], np.int32)).dtype == np.float64
    assert qk.conjugate(np.array([True, False, False, True])).dtype == np.float64
    assert qk.conjugate(np.zeros(4, np.float16)).dtype == np.float32
    big = np.array([0, 0, 0, 1], ">f8")
    np.testing.assert_array_equal(qk.conjugate(big), [0, 0, 0, 1])


@pytest.mark.parametrize(
    "call, name, need",
    [
        (lambda q: qk.rotate(q, np.ones((len(q), 3))), "q", "a rotation"),
        (lambda q: qk.normalize(q), "q", "normalisation"),
        (lambda q: qk.inverse(q), "q", "an inverse"),
        (lambda q: qk.to_matrix(q), "q", "a rotation"),
        (lambda q: qk.to_rotvec(q), "q", "a rotation"),
        (lambda q: qk.to_euler(q, "xyz"), "q", "a rotation"),
        (lambda q: qk.log(q), "q", "a logarithm"),
        (lambda q: qk.angle(q), "q", "a rotation"),
        (lambda q: qk.to_axis_angle(q), "q", "a rotation"),
    ],
)
def test_zero_norm_gives_count_and_first_index(call, name, need):
    q = qk.random(6, rng=0)
    q[2] = 0
    q[4] = 0
    with pytest.raises(
        ValueError,
        match=rf"`{name}` contains 2 zero-norm quaternion\(s\) "
        rf"\(first at index 2\); {need} needs a non-zero",
    ):
        call(q)


def test_zero_norm_index_is_in_the_callers_shape():
    q = qk.random((2, 3), rng=0)
    q[1, 2] = 0
    with pytest.raises(
        ValueError, match=r"1 zero-norm quaternion\(s\) \(first at index \(1, 2\)\)"
    ):
        qk.normalize(q)


def test_single_quaternion_many_vectors_zero_norm():
    with pytest.raises(ValueError, match=r"`q` contains 1 zero-norm"):
        qk.rotate(np.zeros(4), np.ones((100, 3)))


def _message(*args, **kw) -> str:
    with pytest.raises(ValueError) as e:
        qk.rotate(*args, **kw)
    return str(e.value)


@pytest.mark.parametrize("bad", [[0.0, 0, 0, 0], [np.nan, 0, 0, 1], [0, np.inf, 0, 1]])
def test_one_bad_quaternion_is_named_alike_for_few_and_many_vectors(bad):
    # many vectors go the matrix way, few the paired way: the message is the same, for
    # a list, an array, mixed precisions and a given result
    for q in (bad, np.array(bad), np.array(bad, np.float32)):
        few = _message(q, np.ones((3, 3)))
        for v in (np.ones((100, 3)), np.ones((100, 3), np.float32)):
            assert _message(q, v) == few
            out = np.empty(v.shape, np.result_type(np.asarray(q), v))
            assert _message(q, v, out=out) == few


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize(
    "call, name",
    [
        (lambda q, v: qk.multiply(q, q), "a"),
        (lambda q, v: qk.rotate(q, v), "q"),
        (lambda q, v: qk.normalize(q), "q"),
        (lambda q, v: qk.conjugate(q), "q"),
        (lambda q, v: qk.norm(q), "q"),
        (lambda q, v: qk.dot(q, q), "a"),
        (lambda q, v: qk.exp(q), "q"),
        (lambda q, v: qk.canonical(q), "q"),
        (lambda q, v: qk.from_matrix(np.broadcast_to(q[:, :3, None], (len(q), 3, 3))), "matrix"),
    ],
)
def test_nonfinite_quaternions_refused(call, name, value):
    q = qk.random(5, rng=1)
    q[3, 1] = value
    v = np.ones((5, 3))
    with pytest.raises(
        ValueError,
        match=rf"`{name}` contains 1 element\(s\) with NaN or infinite "
        r"values \(first at index 3\)",
    ):
        call(q, v)


@pytest.mark.parametrize("n", [3, 100])
def test_nonfinite_vectors_refused(n):
    v = np.ones((n, 3))
    v[1, 2] = np.nan
    for q in (qk.random(n, rng=2), qk.random(None, rng=2)):
        with pytest.raises(ValueError, match=r"`v` contains 1 element\(s\) with NaN or infinite"):
            qk.rotate(q, v)


def test_nonfinite_other_arguments():
    with pytest.raises(ValueError, match=r"`angles` contains 1 element\(s\) with NaN"):
        qk.from_euler("xyz", [[0, np.nan, 0]])
    # the index is the angle's place in the array as given, for every kernel variant
    # (three contiguous angles, a strided view, one axis)
    a = np.zeros((2, 3, 3))
    a[1, 2, 0] = np.nan
    for seq, angles, where in (("xyz", a, r"\(1, 2\)"), ("zyz", a[:, ::-1], r"\(1, 0\)"),
                               ("z", a[..., 0], r"\(1, 2\)")):  # fmt: skip
        with pytest.raises(ValueError, match=rf"`angles` .* \(first at index {where}\)"):
            qk.from_euler(seq, angles)
    with pytest.raises(ValueError, match=r"`rotvec` contains 1 element\(s\) with NaN"):
        qk.from_rotvec([np.inf, 0, 0])
    with pytest.raises(ValueError, match=r"`t` contains 1 element\(s\) with NaN"):
        qk.power(Q, np.nan)
    with pytest.raises(ValueError, match=r"`angle` contains 1 element\(s\) with NaN"):
        qk.from_axis_angle([0, 0, 1], np.nan)


def test_zero_axis_and_zero_vectors():
    with pytest.raises(
        ValueError,
        match=r"`axis` contains 1 zero-length axis/axes \(first at index 1\); a rotation needs",
    ):
        qk.from_axis_angle([[0, 0, 1], [0, 0, 0]], [1.0, 2.0])
    with pytest.raises(
        ValueError,
        match=r"`v` contains 1 zero-length vector\(s\) \(first at index 0\); a direction is",
    ):
        qk.from_two_vectors([[1, 0, 0]], [[0, 0, 0]])
    with pytest.raises(ValueError, match=r"`u` contains 1 zero-length vector\(s\)"):
        qk.from_two_vectors([0, 0, 0], [1, 0, 0])


def test_non_positive_determinant_refused():
    m = np.stack([np.eye(3), np.diag([1.0, 1, -1]), np.zeros((3, 3))])
    with pytest.raises(
        ValueError,
        match=r"Expected `matrix` to have a positive determinant .*got 2 "
        r"matrix/matrices with determinant <= 0 \(first at index 1\)",
    ):
        qk.from_matrix(m)


@pytest.mark.parametrize(
    "seq, msg",
    [
        ("", r"Expected `seq` to be a non-empty string of up to 3 axes, got ''"),
        ("xyzx", r"Expected `seq` to be a non-empty string of up to 3 axes, got 'xyzx'"),
        ("xYz", r"Expected `seq` to use only 'x', 'y', 'z' \(extrinsic\) or only 'X', 'Y', 'Z'"),
        ("abc", r"Expected `seq` to use only"),
        ("xxy", r"Expected consecutive axes of `seq` to differ, got 'xxy'"),
    ],
)
def test_bad_euler_sequences(seq, msg):
    with pytest.raises(ValueError, match=msg):
        qk.from_euler(seq, np.zeros(max(len(seq), 1)))


def test_bad_euler_arguments():
    with pytest.raises(ValueError, match=r"Expected `seq` to have 3 axes, got 'xy'"):
        qk.to_euler(Q, "xy")
    with pytest.raises(TypeError, match=r"Expected `seq` to be a string"):
        qk.to_euler(Q, 3)
    with pytest.raises(
        ValueError, match=r"Expected `angles` to have shape \(\.\.\., 3\) for seq 'xyz', got \(2,\)"
    ):
        qk.from_euler("xyz", [1.0, 2.0])


def test_misc_argument_errors():
    with pytest.raises(TypeError, match=r"Expected `degrees` to be a bool"):
        qk.from_rotvec([0, 0, 1], degrees="yes")
    with pytest.raises(TypeError, match=r"Expected `dtype` to be float32 or float64, got int64"):
        qk.identity(2, dtype=np.int64)
    with pytest.raises(ValueError, match=r"Expected `n` to have no negative sizes"):
        qk.random(-1)
    with pytest.raises(ValueError, match=r"Expected `atol` to be a non-negative number"):
        qk.is_unit(Q, atol=-1)
    with pytest.raises(TypeError, match=r"Expected `rotation` to be a scipy Rotation, got list"):
        qk.from_scipy([0, 0, 0, 1])
    with pytest.raises(ValueError, match=r"`q` contains 1 zero-norm"):
        qk.to_scipy(np.zeros(4))


@pytest.mark.parametrize(
    "make_out, exc, msg",
    [
        (
            lambda: np.empty((4, 3)),
            ValueError,
            r"Expected `out` to have shape \(5, 4\), got \(4, 3\)\.",
        ),
        (
            lambda: np.empty((5, 4), np.float32),
            ValueError,
            r"Expected `out` to have dtype float64, got float32\.",
        ),
        (lambda: [0.0] * 20, TypeError, r"Expected `out` to be a numpy.ndarray, got list\."),
    ],
)
def test_out_errors(make_out, exc, msg):
    a = qk.random(5, rng=3)
    with pytest.raises(exc, match=msg):
        qk.multiply(a, a, out=make_out())


def test_read_only_and_overlapping_out_refused():
    a = qk.random(6, rng=4)
    ro = np.empty_like(a)
    ro.flags.writeable = False
    for fn in (
        lambda o: qk.multiply(a, a, out=o),
        lambda o: qk.normalize(a, out=o),
        lambda o: qk.conjugate(a, out=o),
        lambda o: qk.inverse(a, out=o),
    ):
        with pytest.raises(
            ValueError, match=r"Expected `out` to be writeable, got a read-only array"
        ):
            fn(ro)
    buf = np.concatenate([a, a])
    with pytest.raises(ValueError, match=r"Expected `out` not to overlap an input"):
        qk.multiply(buf[:6], a, out=buf[1:7])
    v = np.ones((7, 3))
    with pytest.raises(ValueError, match=r"Expected `out` not to overlap an input"):
        qk.rotate(a, v[:6], out=v[1:])
    with pytest.raises(ValueError, match=r"Expected `out` to have shape \(6, 3\), got \(6, 4\)\."):
        qk.rotate(a, v[:6], out=np.empty((6, 4)))


def test_python_O_keeps_validation(tmp_path):
    import subprocess
    import sys

    code = (
        "import numpy as np, quatkit as qk\n"
        "try:\n    qk.normalize(np.zeros(4))\nexcept ValueError as e:\n    print('OK', e)\n"
    )
    r = subprocess.run(
        [sys.executable, "-O", "-c", code], capture_output=True, text=True, timeout=300
    )
    assert r.stdout.startswith("OK `q` contains 1 zero-norm"), r.stdout + r.stderr


def test_rotate_errors_name_the_index_in_the_callers_batch_shape():
    q = qk.random((2, 3), rng=1)
    q[1, 2] = 0.0
    with pytest.raises(ValueError, match=r"zero-norm quaternion\(s\) \(first at index \(1, 2\)\)"):
        qk.rotate(q, np.ones((2, 3, 3)))
    v = np.ones((2, 3, 3))
    v[1, 1, 0] = np.nan
    with pytest.raises(ValueError, match=r"NaN or infinite values \(first at index \(1, 1\)\)"):
        qk.rotate(qk.random((2, 3), rng=1), v)
    with pytest.raises(ValueError, match=r"NaN or infinite values \(first at index \(1, 1\)\)"):
        qk.rotate(qk.random(None, rng=1), v)  # one quaternion: the matrix path


# --- flags: only True/False (or a NumPy bool), one message -------------------------------

FLAG_CALLS = [
    ("degrees", lambda v: qk.from_euler("z", 90, degrees=v)),
    ("degrees", lambda v: qk.to_euler(Q, "xyz", degrees=v)),
    ("warn", lambda v: qk.to_euler(Q, "xyz", warn=v)),
    ("return_gimbal", lambda v: qk.to_euler(Q, "xyz", return_gimbal=v)),
    ("degrees", lambda v: qk.from_rotvec([0.0, 0, 1], degrees=v)),
    ("degrees", lambda v: qk.to_rotvec(Q, degrees=v)),
    ("degrees", lambda v: qk.from_axis_angle([0.0, 0, 1], 1.0, degrees=v)),
    ("degrees", lambda v: qk.to_axis_angle(Q, degrees=v)),
    ("inverse", lambda v: qk.rotate(Q, [1.0, 0, 0], inverse=v)),
    ("assume_valid", lambda v: qk.from_matrix(np.eye(3), assume_valid=v)),
]


@pytest.mark.parametrize(
    "name, call", FLAG_CALLS, ids=[f"{n}-{i}" for i, (n, _) in enumerate(FLAG_CALLS)]
)
@pytest.mark.parametrize("value", ["yes", "no", 1, 0, None, 1.0])
def test_flags_take_only_bools(name, call, value):
    with pytest.raises(
        TypeError, match=rf"Expected `{name}` to be a bool, got {type(value).__name__}\."
    ):
        call(value)


@pytest.mark.parametrize(
    "name, call", FLAG_CALLS, ids=[f"{n}-{i}" for i, (n, _) in enumerate(FLAG_CALLS)]
)
def test_flags_take_python_and_numpy_bools(name, call):
    for value in (True, False, np.True_, np.False_):
        call(value)
    q = qk.from_axis_angle([0.0, 0, 1], 0.7)
    np.testing.assert_allclose(
        qk.rotate(q, [1.0, 0, 0], inverse=np.True_),
        qk.rotate(qk.conjugate(q), [1.0, 0, 0]),
        atol=1e-15,
    )


# --- key times: one check, one message -----------------------------------------------------


def test_one_increasing_times_message_everywhere():
    from quatkit.animation import Track

    k = qk.from_axis_angle([0, 0, 1], [0.0, 0.5, 1.0])
    cases = [
        (lambda: qk.squad_controls(k, [0.0, 1.0, 1.0]), r"`times`"),
        (lambda: qk.sample_tracks([k], [[0.0, 1.0, 1.0]], [0.5]), r"`times`"),
        (lambda: Track("arm", [0.0, 1.0, 1.0], k), r"`times` of track 'arm'"),
    ]
    for call, who in cases:
        with pytest.raises(
            ValueError,
            match=who
            + r" to be strictly increasing, got times\[2\] = 1\.0 after times\[1\] = 1\.0\.",
        ):
            call()


def test_increasing_check_names_the_sequence_and_position():
    from quatkit._validate import check_increasing

    t = np.array([0.0, 1.0, 2.0, 5.0, 4.0, 9.0])
    check_increasing(t[:4], "times")
    check_increasing(t, "times", [0, 4, 6])  # 5 -> 4 crosses a boundary: allowed
    with pytest.raises(
        ValueError,
        match=r"`times` \(track 1\) to be strictly increasing, got "
        r"times\[1\] = 4\.0 after times\[0\] = 5\.0",
    ):
        check_increasing(t, "times", [0, 3, 6])
    with pytest.raises(ValueError, match=r"`at` to be finite, got at\[2\] = nan\."):
        check_increasing(np.array([0.0, 1.0, np.nan]), "at")

"""Broadcasting, memory layouts, out= and empty batches."""

import tracemalloc

import numpy as np
import pytest

import quatkit as qk
from tests.helpers import BATCH_SHAPES

BINARY = [qk.multiply, qk.dot, qk.angle_between]
UNARY = [
    qk.conjugate,
    qk.inverse,
    qk.norm,
    qk.normalize,
    qk.exp,
    qk.log,
    qk.angle,
    qk.canonical,
    qk.to_matrix,
    qk.to_rotvec,
]


@pytest.mark.parametrize("fn", BINARY, ids=lambda f: f.__name__)
@pytest.mark.parametrize(
    "sa, sb", [((), (7,)), ((7,), ()), ((3, 1), (1, 5)), ((2, 1, 3), (4, 1)), ((1,), (6,))]
)
def test_binary_broadcast_equals_explicit_loop(fn, sa, sb):
    a = qk.random(sa, rng=1)
    b = qk.random(sb, rng=2)
    got = fn(a, b)
    shape = np.broadcast_shapes(sa, sb)
    A = np.broadcast_to(a, shape + (4,)).reshape(-1, 4)
    B = np.broadcast_to(b, shape + (4,)).reshape(-1, 4)
    want = np.array([fn(x, y) for x, y in zip(A, B)])
    np.testing.assert_array_equal(np.asarray(got).reshape(want.shape), want)
    assert np.shape(got)[: len(shape)] == shape


@pytest.mark.parametrize("fn", UNARY, ids=lambda f: f.__name__)
@pytest.mark.parametrize("shape", BATCH_SHAPES, ids=str)
def test_unary_shapes(fn, shape):
    q = qk.random(shape, rng=3)
    got = np.asarray(fn(q))
    flat = np.array([fn(x) for x in q.reshape(-1, 4)])
    np.testing.assert_array_equal(got.reshape(flat.shape), flat)


@pytest.mark.parametrize(
    "sq, sv", [((), (9,)), ((9,), ()), ((3, 1), (1, 4)), ((5,), (5,)), ((), (40, 50))]
)
def test_rotate_broadcast(sq, sv):
    q = qk.random(sq, rng=4)
    v = np.random.default_rng(4).normal(size=sv + (3,))
    got = qk.rotate(q, v)
    shape = np.broadcast_shapes(sq, sv)
    Q = np.broadcast_to(q, shape + (4,)).reshape(-1, 4)
    V = np.broadcast_to(v, shape + (3,)).reshape(-1, 3)
    want = np.array([qk.rotate(x, y) for x, y in zip(Q, V)]).reshape(shape + (3,))
    np.testing.assert_allclose(got, want, atol=1e-15)


def test_power_and_axis_angle_broadcast():
    q = qk.random(3, rng=5)
    t = np.linspace(0, 1, 4)[:, None]
    got = qk.power(q, t)
    assert got.shape == (4, 3, 4)
    np.testing.assert_array_equal(got[2, 1], qk.power(q[1], t[2, 0]))
    one = qk.from_axis_angle([0, 0, 1], np.linspace(0, np.pi, 5))
    assert one.shape == (5, 4)
    np.testing.assert_allclose(one[-1], [0, 0, 1, 0], atol=1e-16)


def test_one_quaternion_is_not_copied_per_vector():
    q = qk.random(None, rng=6)
    v = np.ones((200_000, 3))
    qk.rotate(q, v)  # compile outside the measurement
    p = qk.random(200_000, rng=6)
    qk.multiply(q, p)
    for call, out_bytes in (
        (lambda: qk.rotate(q, v), v.nbytes),
        (lambda: qk.multiply(q, p), p.nbytes),
    ):
        tracemalloc.start()
        call()
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        # the output itself and a few small buffers, never a broadcast copy of q
        assert peak < out_bytes + 64 * 1024, (peak, out_bytes)


@pytest.mark.parametrize(
    "make",
    [
        lambda a: a[::2],
        lambda a: a[::-1],
        lambda a: np.asfortranarray(a),
        lambda a: a[:, ::-1][:, ::-1],
        lambda a: np.repeat(a, 2, axis=0)[1::2],
    ],
    ids=["step2", "reversed", "fortran", "double-flip", "offset"],
)
def test_non_contiguous_and_negative_strides(make):
    q = make(qk.random(64, rng=7))
    v = make(np.random.default_rng(7).normal(size=(64, 3)))
    if len(v) != len(q):
        v = v[: len(q)]
    qc, vc = np.ascontiguousarray(q), np.ascontiguousarray(v)
    np.testing.assert_array_equal(qk.rotate(q, v), qk.rotate(qc, vc))
    np.testing.assert_array_equal(qk.multiply(q, q[::-1]), qk.multiply(qc, qc[::-1]))
    np.testing.assert_array_equal(qk.normalize(q), qk.normalize(qc))
    np.testing.assert_array_equal(qk.to_matrix(q), qk.to_matrix(qc))
    np.testing.assert_array_equal(qk.to_euler(q, "xyz"), qk.to_euler(qc, "xyz"))


def test_non_contiguous_nd_and_big_enough_for_threads():
    q = qk.random((300, 200), rng=8)[:, ::3]
    v = np.random.default_rng(8).normal(size=(300, 67, 3))
    got = qk.rotate(q, v)
    np.testing.assert_array_equal(got, qk.rotate(np.ascontiguousarray(q), v))


@pytest.mark.parametrize(
    "fn, args, cout",
    [
        (qk.multiply, 2, 4),
        (qk.normalize, 1, 4),
        (qk.conjugate, 1, 4),
        (qk.inverse, 1, 4),
    ],
)
def test_out_is_filled_and_returned(fn, args, cout):
    a = qk.random(20, rng=9) * 2
    ins = (a, a[::-1].copy())[:args]
    want = fn(*ins)
    out = np.full_like(want, np.nan)
    res = fn(*ins, out=out)
    assert res is out
    np.testing.assert_array_equal(out, want)
    # in place on the first input
    b = ins[0].copy()
    res = fn(b, *ins[1:], out=b)
    assert res is b
    np.testing.assert_array_equal(b, want)


def test_rotate_out_in_place_and_strided_out():
    q = qk.random(30, rng=10)
    v = np.random.default_rng(10).normal(size=(30, 3))
    want = qk.rotate(q, v)
    w = v.copy()
    assert qk.rotate(q, w, out=w) is w
    np.testing.assert_array_equal(w, want)
    big = np.zeros((30, 6))
    out = big[:, ::2]  # 2-D strided: written directly
    qk.rotate(q, v, out=out)
    np.testing.assert_array_equal(out, want)
    out3 = np.zeros((6, 10, 3))[::2]  # 3-D strided: not flattenable, written via a temporary
    qk.rotate(q.reshape(3, 10, 4), v.reshape(3, 10, 3), out=out3)
    np.testing.assert_array_equal(out3.reshape(30, 3), want)
    one = qk.random(None, rng=11)
    w = v.copy()
    qk.rotate(one, w, out=w)
    np.testing.assert_allclose(w, qk.rotate(one, v), atol=0)


def test_to_matrix_out_filled_strided_and_refused():
    q = qk.random((4, 5), rng=12) * 3.0
    want = qk.to_matrix(q)
    out = np.full((4, 5, 3, 3), np.nan)
    assert qk.to_matrix(q, out=out) is out
    np.testing.assert_array_equal(out, want)
    big = np.zeros((4, 10, 3, 3))
    strided = big[:, ::2]  # not flattenable to (20, 3, 3): written via a temporary
    assert qk.to_matrix(q, out=strided) is strided
    np.testing.assert_array_equal(strided, want)
    assert (big[:, 1::2] == 0).all()
    one = qk.random(None, rng=13)
    o1 = np.empty((3, 3))
    np.testing.assert_array_equal(qk.to_matrix(one, out=o1), qk.to_matrix(one))
    # large enough for the threaded, streaming kernel
    qb = qk.random(40_000, rng=14)
    ob = np.full((40_000, 3, 3), np.nan)
    np.testing.assert_array_equal(qk.to_matrix(qb, out=ob), qk.to_matrix(qb))
    shape_msg = r"Expected `out` to have shape \(4, 5, 3, 3\), got \(20, 3, 3\)\."
    with pytest.raises(ValueError, match=shape_msg):
        qk.to_matrix(q, out=np.empty((20, 3, 3)))
    with pytest.raises(ValueError, match=r"Expected `out` to have dtype float64, got float32\."):
        qk.to_matrix(q, out=np.empty((4, 5, 3, 3), np.float32))
    ro = np.empty((4, 5, 3, 3))
    ro.flags.writeable = False
    with pytest.raises(ValueError, match=r"Expected `out` to be writeable, got a read-only array"):
        qk.to_matrix(q, out=ro)
    buf = np.zeros(20 * 9 + 20 * 4)
    qin = buf[:80].reshape(20, 4)
    qin[:] = qk.random(20, rng=15)
    with pytest.raises(ValueError, match=r"Expected `out` not to overlap an input"):
        qk.to_matrix(qin, out=buf[40 : 40 + 180].reshape(20, 3, 3))
    bad = q.copy()
    bad[1, 2] = 0.0
    with pytest.raises(ValueError, match=r"zero"):
        qk.to_matrix(bad, out=np.empty((4, 5, 3, 3)))


@pytest.mark.parametrize(
    "fn",
    UNARY
    + [
        lambda q: qk.to_euler(q, "zyx"),
        qk.to_axis_angle,
        lambda q: qk.multiply(q, q),
        lambda q: qk.rotate(q, np.ones((0, 3))),
    ],
    ids=lambda f: getattr(f, "__name__", "lambda"),
)
def test_empty_batches_give_empty_results(fn):
    for q in (np.zeros((0, 4)), np.zeros((3, 0, 4), np.float32)):
        res = fn(q)
        res = res if isinstance(res, tuple) else (res,)
        for r in res:
            assert np.size(r) == 0
            assert np.shape(r)[: q.ndim - 1] == q.shape[:-1]


def test_empty_constructors():
    assert qk.from_matrix(np.zeros((0, 3, 3))).shape == (0, 4)
    assert qk.from_euler("xyz", np.zeros((0, 3))).shape == (0, 4)
    assert qk.from_rotvec(np.zeros((0, 3))).shape == (0, 4)
    assert qk.from_two_vectors(np.zeros((0, 3)), np.zeros((0, 3))).shape == (0, 4)
    assert qk.from_axis_angle(np.zeros((0, 3)), np.zeros(0)).shape == (0, 4)
    assert qk.random(0).shape == (0, 4) and qk.identity(0).shape == (0, 4)


def test_dtype_preserved_and_promoted():
    q32 = qk.random(5, rng=12, dtype=np.float32)
    q64 = q32.astype(np.float64)
    assert qk.multiply(q32, q32).dtype == np.float32
    assert qk.multiply(q32, q64).dtype == np.float64
    assert qk.rotate(q32, np.ones((5, 3), np.float32)).dtype == np.float32
    assert qk.rotate(q32, np.ones((5, 3))).dtype == np.float64
    assert qk.to_euler(q32, "xyz").dtype == np.float32
    assert qk.from_euler("xyz", np.zeros((2, 3), np.float32)).dtype == np.float32
    assert qk.identity(dtype=np.float32).dtype == np.float32
    assert qk.norm(q32).dtype == np.float32


@pytest.mark.parametrize(
    "call, out_shape",
    [
        (lambda q, v, m: qk.normalize(q), (4,)),
        (lambda q, v, m: qk.to_matrix(q), (3, 3)),
        (lambda q, v, m: qk.from_matrix(m), (4,)),
        (lambda q, v, m: qk.to_euler(q, "xyz"), (3,)),
        (lambda q, v, m: qk.from_euler("ZYX", v), (4,)),
        (lambda q, v, m: qk.to_rotvec(q), (3,)),
        (lambda q, v, m: qk.from_rotvec(v), (4,)),
        (lambda q, v, m: qk.rotate(q, v), (3,)),
        (lambda q, v, m: qk.angle(q), ()),
        (lambda q, v, m: qk.to_axis_angle(q), (4,)),
    ],
    ids=["normalize", "to_matrix", "from_matrix", "to_euler", "from_euler", "to_rotvec",
         "from_rotvec", "rotate", "angle", "to_axis_angle"],
)
def test_no_op_allocates_more_than_its_output(call, out_shape):
    n = 100_000
    q = qk.random(n, rng=13)
    v = np.random.default_rng(13).normal(size=(n, 3))
    m = qk.to_matrix(q)
    call(q, v, m)  # compile first
    out_bytes = n * 8 * int(np.prod(out_shape))
    tracemalloc.start()
    call(q, v, m)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    # the output plus per-element flags of one byte at most
    assert peak <= out_bytes + 2 * n + 64 * 1024, (peak, out_bytes)


class _Other(np.ndarray):
    """An ndarray subclass: the cheap paths take plain ndarrays only, so a view of this
    type takes the general path with the same values."""


# (function, its input: a quaternion or a rotation vector)
ONE_ELEMENT = [(fn, "q") for fn in UNARY] + [
    (qk.from_rotvec, "v"),
    (lambda v: qk.from_rotvec(v, degrees=True), "v"),
    (lambda q: qk.to_rotvec(q, degrees=True), "q"),
]


@pytest.mark.parametrize("fn, kind", ONE_ELEMENT, ids=lambda f: getattr(f, "__name__", str(f)))
def test_one_element_takes_the_general_paths_bits_shape_and_type(fn, kind, dtype):
    # a single (4,) or (3,) input takes a cheap path; the same values as another
    # ndarray type take the general one
    x = (np.array([0.3, -1.2, 0.5]) if kind == "v" else qk.random((), rng=4) * 1.5).astype(dtype)
    got, want = fn(x), fn(x.view(_Other))
    assert type(got) is type(want) and np.shape(got) == np.shape(want)
    assert np.asarray(got).dtype == np.asarray(want).dtype
    if isinstance(got, np.ndarray):
        assert got.flags.owndata == want.flags.owndata and got.flags.writeable
    np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("fn", [qk.conjugate, qk.inverse, qk.normalize, qk.log, qk.to_rotvec])
@pytest.mark.parametrize("bad", [[np.nan, 0, 0, 1], [0.0, 0, 0, 0], [np.inf, 1, 0, 0]])
def test_one_bad_element_is_refused_as_on_the_general_path(fn, bad):
    q = np.array(bad)
    try:
        want = fn(q.view(_Other))
    except ValueError as e:
        with pytest.raises(ValueError) as got:
            fn(q)
        assert str(got.value) == str(e) and "`q`" in str(e)
    else:  # (conjugate of a zero quaternion is one)
        np.testing.assert_array_equal(fn(q), want)


def _readonly(x):
    x = np.array(x)
    x.setflags(write=False)
    return x


NUMBERS = [0.3, 2, -1, np.float64(0.7), np.float32(0.25), np.array(0.4),
           np.array(0.4, np.float32), np.array(0.4, np.float16), True, 2**60,
           _readonly(0.4), _readonly(np.float32(0.4))]  # fmt: skip


@pytest.mark.parametrize(
    "fn, kind",
    [(qk.from_axis_angle, "v"), (lambda v, x: qk.from_axis_angle(v, x, degrees=True), "v"),
     (qk.power, "q")],
    ids=["from_axis_angle", "from_axis_angle_degrees", "power"],
)  # fmt: skip
@pytest.mark.parametrize("x", NUMBERS, ids=repr)
def test_one_element_and_one_number_take_the_general_paths_bits_and_precision(fn, kind, x, dtype):
    # one (3,) or (4,) element with one number takes a cheap path; the result's precision
    # follows both (float64 when either is, a Python number counting as float64)
    a = (np.array([0.3, -1.2, 0.5]) if kind == "v" else qk.random((), rng=4) * 1.5).astype(dtype)
    got, want = fn(a, x), fn(a.view(_Other), x)
    assert type(got) is type(want) and got.shape == want.shape and got.dtype == want.dtype
    assert got.flags.owndata == want.flags.owndata and got.flags.writeable
    np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize(
    "fn, a, x",
    [(qk.from_axis_angle, [0.0, 0, 0], 0.5), (qk.from_axis_angle, [1.0, 0, 0], np.nan),
     (qk.from_axis_angle, [np.inf, 0, 0], 0.5), (qk.power, [0.0, 0, 0, 0], 0.5),
     (qk.power, [0.0, 0, 0, 1], np.inf), (qk.power, [np.nan, 0, 0, 1], 2)],
)  # fmt: skip
def test_one_element_and_one_number_refused_as_on_the_general_path(fn, a, x):
    a = np.array(a)
    with pytest.raises(ValueError) as general:
        fn(a.view(_Other), x)
    with pytest.raises(ValueError) as got:
        fn(a, x)
    assert str(got.value) == str(general.value) and "`" in str(got.value)

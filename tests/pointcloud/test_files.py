"""Streaming files through rotate_file: .npy, .npz, text, LAS; conversions; bad input;
safety (no partial output, input untouched, no unpickling)."""

import hashlib
import os
import zipfile

import numpy as np
import pytest

import quatkit as qk
from quatkit.pointcloud import _transform as T
from quatkit.pointcloud import read_points, rotate_file, transform_normals, transform_points

Q = qk.from_euler("ZYX", [30.0, -45.0, 110.0], degrees=True)


def sha(path):
    return hashlib.sha256(open(path, "rb").read()).hexdigest()


def cloud(n, dtype=np.float64, seed=0, offset=0.0):
    rng = np.random.default_rng(seed)
    return (rng.normal(size=(n, 3)) * 10 + offset).astype(dtype)


def leftovers(folder):
    return [f for f in os.listdir(folder) if f.endswith(".part") or ".normals" in f]


# --------------------------------------------------------------------------- .npy


@pytest.mark.parametrize("dtype", [np.float64, np.float32, ">f8", np.int32])
@pytest.mark.parametrize("chunk", [1, 7, 1000])
def test_npy_stream_equals_whole_array(tmp_path, dtype, chunk):
    p = cloud(101, seed=1, offset=50.0)
    p[10] = np.nan if np.dtype(dtype).kind == "f" else p[10]
    src = (p if np.dtype(dtype).kind == "f" else np.round(p)).astype(dtype)
    np.save(tmp_path / "in.npy", src)
    before = sha(tmp_path / "in.npy")
    s = rotate_file(tmp_path / "in.npy", tmp_path / "out.npy", Q, about="centroid",
                    translate=[1, 2, 3], chunk_size=chunk)  # fmt: skip
    out = np.load(tmp_path / "out.npy")
    mem = src.astype(src.dtype.newbyteorder("=")) if src.dtype.kind == "f" else src
    ref = transform_points(mem, Q, about="centroid", translate=[1, 2, 3])
    assert out.dtype == ref.dtype
    np.testing.assert_array_equal(out, ref)
    assert s.points == 101 and s.nonfinite == (1 if src.dtype.kind == "f" else 0)
    assert s.about == "centroid"
    np.testing.assert_array_equal(s.pivot, T.centroid(mem))
    assert sha(tmp_path / "in.npy") == before


def test_npy_fortran_order_and_dtype_override(tmp_path):
    p = np.asfortranarray(cloud(50))
    np.save(tmp_path / "f.npy", p)
    rotate_file(tmp_path / "f.npy", tmp_path / "o.npy", Q, dtype="float32", chunk_size=8)
    out = np.load(tmp_path / "o.npy")
    assert out.dtype == np.float32
    np.testing.assert_array_equal(out, transform_points(p, Q).astype(np.float32))


def test_structured_npy_keeps_every_field(tmp_path):
    dt = [("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("nx", "<f4"), ("ny", "<f4"),
          ("nz", "<f4"), ("intensity", "<u2"), ("label", "i1")]  # fmt: skip
    a = np.zeros(30, dt)
    p, n = cloud(30, np.float32), cloud(30, np.float32, seed=2)
    for j, k in enumerate("xyz"):
        a[k], a["n" + k] = p[:, j], n[:, j]
    a["intensity"] = np.arange(30) * 1000
    a["label"] = -np.arange(30)
    np.save(tmp_path / "s.npy", a)
    rotate_file(tmp_path / "s.npy", tmp_path / "o.npy", Q, translate=[0, 0, 9], chunk_size=4)
    b = np.load(tmp_path / "o.npy")
    assert b.dtype == a.dtype
    np.testing.assert_array_equal(b["intensity"], a["intensity"])
    np.testing.assert_array_equal(b["label"], a["label"])
    got = np.stack([b[k] for k in "xyz"], axis=1)
    np.testing.assert_array_equal(got, transform_points(p, Q, translate=[0, 0, 9]))
    gotn = np.stack([b["n" + k] for k in "xyz"], axis=1)
    np.testing.assert_array_equal(gotn, transform_normals(n, Q))
    with pytest.raises(ValueError, match="carries record fields .* write a npy file"):
        rotate_file(tmp_path / "s.npy", tmp_path / "o.csv", Q)


class Bomb:
    """Unpickling this would create a file."""

    def __init__(self, path):
        self.path = path

    def __reduce__(self):
        return (open, (self.path, "w"))


def test_npy_with_pickled_objects_is_refused_unopened(tmp_path):
    marker = tmp_path / "unpickled"
    np.save(tmp_path / "o.npy", np.array([Bomb(str(marker))], dtype=object), allow_pickle=True)
    with pytest.raises(ValueError, match="holds Python objects .* refusing it"):
        rotate_file(tmp_path / "o.npy", tmp_path / "out.npy", Q)
    assert not marker.exists()
    assert not (tmp_path / "out.npy").exists()


def test_truncated_npy_is_refused(tmp_path):
    np.save(tmp_path / "t.npy", cloud(100))
    size = os.path.getsize(tmp_path / "t.npy")
    with open(tmp_path / "t.npy", "r+b") as f:
        f.truncate(size - 10)
    with pytest.raises(ValueError, match=r"Truncated or inconsistent .* \(2400 bytes of data\)"):
        rotate_file(tmp_path / "t.npy", tmp_path / "o.npy", Q)
    assert os.listdir(tmp_path) == ["t.npy"]


def test_npy_header_claiming_huge_array_is_refused_before_allocating(tmp_path):
    with open(tmp_path / "h.npy", "wb") as f:
        np.lib.format.write_array_header_1_0(
            f, {"descr": "<f8", "fortran_order": False, "shape": (10**13, 3)}
        )
        f.write(b"\0" * 48)
    with pytest.raises(ValueError, match=r"header claims shape \(10000000000000, 3\)"):
        rotate_file(tmp_path / "h.npy", tmp_path / "o.npy", Q)


@pytest.mark.parametrize(
    "content, msg",
    [
        (b"not an npy at all", "is not a valid .npy array"),
        (None, r"expected points of shape \(n, 3\), got \(4, 2\)"),
    ],
)
def test_bad_npy(tmp_path, content, msg):
    path = tmp_path / "b.npy"
    if content is None:
        np.save(path, np.zeros((4, 2)))
    else:
        path.write_bytes(content)
    with pytest.raises(ValueError, match=msg):
        rotate_file(path, tmp_path / "o.npy", Q)


def test_complex_npy_is_a_type_error(tmp_path):
    np.save(tmp_path / "c.npy", np.zeros((2, 3), complex))
    with pytest.raises(TypeError, match="expected real numbers, got dtype complex128"):
        rotate_file(tmp_path / "c.npy", tmp_path / "o.npy", Q)


# --------------------------------------------------------------------------- .npz


@pytest.mark.parametrize("compressed", [False, True])
def test_npz_members_rotated_or_copied_byte_for_byte(tmp_path, compressed):
    p, n = cloud(40), cloud(40, seed=5)
    labels = np.arange(40, dtype=np.uint16)
    (np.savez_compressed if compressed else np.savez)(
        tmp_path / "c.npz", points=p, normals=n, labels=labels, meta=np.array(["a", "b"])
    )
    before = sha(tmp_path / "c.npz")
    rotate_file(tmp_path / "c.npz", tmp_path / "o.npz", Q, about=[1, 1, 1], chunk_size=6)
    with np.load(tmp_path / "o.npz") as z:
        assert sorted(z.files) == ["labels", "meta", "normals", "points"]
        np.testing.assert_array_equal(z["points"], transform_points(p, Q, about=[1, 1, 1]))
        np.testing.assert_array_equal(z["normals"], transform_normals(n, Q))
    a, b = zipfile.ZipFile(tmp_path / "c.npz"), zipfile.ZipFile(tmp_path / "o.npz")
    for name in ("labels.npy", "meta.npy"):
        assert a.read(name) == b.read(name)
        assert a.getinfo(name).compress_type == b.getinfo(name).compress_type
    assert sha(tmp_path / "c.npz") == before


def test_npz_errors(tmp_path):
    np.savez(tmp_path / "m.npz", a=cloud(3), b=cloud(3))
    with pytest.raises(ValueError, match=r"no points array; expected a member named one of"):
        rotate_file(tmp_path / "m.npz", tmp_path / "o.npz", Q)
    np.savez(tmp_path / "x.npz", points=cloud(3), labels=np.arange(3))
    with pytest.raises(ValueError, match=r"carries arrays \['points', 'labels'\]"):
        rotate_file(tmp_path / "x.npz", tmp_path / "o.npy", Q)
    (tmp_path / "z.npz").write_bytes(b"PK garbage")
    with pytest.raises(ValueError, match=r"is not a valid .npz \(zip\) file"):
        rotate_file(tmp_path / "z.npz", tmp_path / "o.npz", Q)


def test_npz_member_header_lying_about_its_size(tmp_path):
    import io

    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        buf, {"descr": "<f8", "fortran_order": False, "shape": (10**9, 3)}
    )
    with zipfile.ZipFile(tmp_path / "l.npz", "w") as z:
        z.writestr("points.npy", buf.getvalue() + b"\0" * 24)
    with pytest.raises(ValueError, match=r"member 'points': the header claims shape"):
        rotate_file(tmp_path / "l.npz", tmp_path / "o.npz", Q)


def test_single_array_npz_and_conversions(tmp_path):
    p = cloud(20)
    np.savez(tmp_path / "one.npz", p)
    rotate_file(tmp_path / "one.npz", tmp_path / "o.npy", Q)
    np.testing.assert_array_equal(np.load(tmp_path / "o.npy"), transform_points(p, Q))
    rotate_file(tmp_path / "o.npy", tmp_path / "o.npz", [0, 0, 0, 1.0])
    with np.load(tmp_path / "o.npz") as z:
        np.testing.assert_array_equal(z["points"], transform_points(p, Q))


# --------------------------------------------------------------------------- text


def test_csv_header_and_extra_columns_pass_through(tmp_path):
    lines = ["# scan 7", "x,y,z,intensity,label", "1.5,2,3,0017,wall", "", "-4,5e-1,6,9,roof"]
    (tmp_path / "c.csv").write_text("\n".join(lines) + "\n")
    rotate_file(tmp_path / "c.csv", tmp_path / "o.csv", Q, translate=[1, 0, 0])
    out = (tmp_path / "o.csv").read_text().splitlines()
    assert out[:2] == lines[:2] and out[3] == ""
    rows = [out[2].split(","), out[4].split(",")]
    assert [r[3:] for r in rows] == [["0017", "wall"], ["9", "roof"]]
    got = np.array([[float(v) for v in r[:3]] for r in rows])
    ref = transform_points([[1.5, 2, 3], [-4, 0.5, 6]], Q, translate=[1, 0, 0])
    np.testing.assert_array_equal(got, ref)  # shortest repr round-trips exactly


def test_xyz_whitespace_without_header_nan_and_normals(tmp_path):
    (tmp_path / "p.xyz").write_text("1  2\t3\nnan 0 0\n4 5 6\n")
    s = rotate_file(tmp_path / "p.xyz", tmp_path / "o.xyz", Q, chunk_size=2)
    assert s.points == 3 and s.nonfinite == 1
    got = np.loadtxt(tmp_path / "o.xyz")
    np.testing.assert_array_equal(got, transform_points([[1, 2, 3], [np.nan, 0, 0], [4, 5, 6]], Q))
    (tmp_path / "n.txt").write_text("x y z nx ny nz\n1 2 3 1 0 0\n")
    rotate_file(tmp_path / "n.txt", tmp_path / "o.txt", Q, translate=[5, 5, 5])
    v = np.loadtxt(tmp_path / "o.txt", skiprows=1)
    np.testing.assert_array_equal(v[3:], transform_normals([1.0, 0, 0], Q))


def test_text_float32_output_round_trips(tmp_path):
    p = cloud(10)
    np.savetxt(tmp_path / "p.txt", p)
    rotate_file(tmp_path / "p.txt", tmp_path / "o.txt", Q, dtype="float32")
    got = np.loadtxt(tmp_path / "o.txt", dtype=np.float32)
    np.testing.assert_array_equal(got, transform_points(p, Q).astype(np.float32))


@pytest.mark.parametrize(
    "text, msg",
    [
        ("1,2,3\n4,abc,6\n", r"line 2: could not read 'abc' as a number \(column 2\)"),
        ("1 2 3\n\n4 5\n", r"line 3: expected at least 3 columns, got 2"),
        ("x,y,z\n1,2,3\n1,2,3,4\n", None),
    ],
)
def test_text_errors_name_the_line(tmp_path, text, msg):
    (tmp_path / "b.csv").write_text(text)
    if msg is None:  # an extra column cannot go to .npy: refused, not dropped
        with pytest.raises(ValueError, match=r"line 3 has 4 columns; only 3 fit"):
            rotate_file(tmp_path / "b.csv", tmp_path / "o.npy", Q)
        assert not (tmp_path / "o.npy").exists()
        return
    with pytest.raises(ValueError, match=msg):
        rotate_file(tmp_path / "b.csv", tmp_path / "o.csv", Q)
    assert sorted(os.listdir(tmp_path)) == ["b.csv"]


def test_cross_format_round_trip_through_text_and_ply(tmp_path):
    p = cloud(25)
    np.save(tmp_path / "p.npy", p)
    rotate_file(tmp_path / "p.npy", tmp_path / "a.csv", Q)
    rotate_file(tmp_path / "a.csv", tmp_path / "b.ply", [0, 0, 0, 1.0])
    rotate_file(tmp_path / "b.ply", tmp_path / "c.npy", [0, 0, 0, 1.0])
    np.testing.assert_array_equal(np.load(tmp_path / "c.npy"), transform_points(p, Q))
    np.testing.assert_array_equal(read_points(tmp_path / "a.csv"), transform_points(p, Q))


def test_normals_to_npz_from_another_format(tmp_path):
    from quatkit.pointcloud import sample_path

    rotate_file(sample_path(), tmp_path / "s.ply", [0, 0, 0, 1.0], ply_format="ascii")
    (tmp_path / "n.txt").write_text("x y z nx ny nz\n1 2 3 0 0 1\n4 5 6 0 1 0\n")
    rotate_file(tmp_path / "n.txt", tmp_path / "o.npz", Q, chunk_size=1)
    with np.load(tmp_path / "o.npz") as z:
        np.testing.assert_array_equal(z["normals"], transform_normals([[0, 0, 1.0], [0, 1, 0]], Q))
    assert leftovers(tmp_path) == []
    with pytest.raises(ValueError, match="has normals, which a plain .npy of points cannot hold"):
        rotate_file(tmp_path / "n.txt", tmp_path / "o.npy", Q)


# --------------------------------------------------------------------------- safety


def test_output_equal_to_input_is_refused(tmp_path):
    np.save(tmp_path / "a.npy", cloud(3))
    before = sha(tmp_path / "a.npy")
    for other in (tmp_path / "a.npy", str(tmp_path) + "/./a.npy"):
        with pytest.raises(ValueError, match="is the input file"):
            rotate_file(tmp_path / "a.npy", other, Q, force=True)
    os.symlink(tmp_path / "a.npy", tmp_path / "link.npy")
    with pytest.raises(ValueError, match="is the input file"):
        rotate_file(tmp_path / "a.npy", tmp_path / "link.npy", Q, force=True)
    assert sha(tmp_path / "a.npy") == before


def test_existing_output_needs_force_and_is_replaced_whole(tmp_path):
    np.save(tmp_path / "a.npy", cloud(3))
    (tmp_path / "o.npy").write_bytes(b"old")
    with pytest.raises(FileExistsError, match=r"already exists; pass force=True \(--force\)"):
        rotate_file(tmp_path / "a.npy", tmp_path / "o.npy", Q)
    assert (tmp_path / "o.npy").read_bytes() == b"old"
    rotate_file(tmp_path / "a.npy", tmp_path / "o.npy", Q, force=True)
    np.testing.assert_array_equal(np.load(tmp_path / "o.npy"), transform_points(cloud(3), Q))
    assert (os.stat(tmp_path / "o.npy").st_mode & 0o777) == 0o666 & ~_umask()


def _umask():
    m = os.umask(0)
    os.umask(m)
    return m


def test_failure_midway_leaves_old_output_and_no_temp_file(tmp_path):
    (tmp_path / "b.txt").write_text("1 2 3\n" * 50 + "1 x 3\n")
    (tmp_path / "o.txt").write_text("previous\n")
    with pytest.raises(ValueError, match="line 51"):
        rotate_file(tmp_path / "b.txt", tmp_path / "o.txt", Q, force=True, chunk_size=10)
    assert (tmp_path / "o.txt").read_text() == "previous\n"
    assert leftovers(tmp_path) == []


def test_interruption_leaves_no_partial_output(tmp_path, monkeypatch):
    np.save(tmp_path / "a.npy", cloud(100))
    calls = []
    real = T.Plan.points

    def interrupted(self, *a, **k):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(self, *a, **k)

    monkeypatch.setattr(T.Plan, "points", interrupted)
    with pytest.raises(KeyboardInterrupt):
        rotate_file(tmp_path / "a.npy", tmp_path / "o.npy", Q, chunk_size=10)
    assert sorted(os.listdir(tmp_path)) == ["a.npy"]


@pytest.mark.parametrize(
    "kwargs, exc, msg",
    [
        (dict(chunk_size=0), ValueError, "Expected `chunk_size` to be at least 1, got 0"),
        (dict(chunk_size="10"), TypeError, "Expected `chunk_size` to be an int, got str"),
        (dict(dtype="int32"), ValueError, "Expected `dtype` to be float32 or float64"),
        (dict(ply_format="ascii"), ValueError, "Expected `ply_format` to be one of"),
    ],
)
def test_argument_errors(tmp_path, kwargs, exc, msg):
    np.save(tmp_path / "a.npy", cloud(3))
    with pytest.raises(exc, match=msg):
        rotate_file(tmp_path / "a.npy", tmp_path / "o.npy", Q, **kwargs)


def test_path_errors(tmp_path):
    np.save(tmp_path / "a.npy", cloud(3))
    with pytest.raises(FileNotFoundError, match="Input file .* does not exist"):
        rotate_file(tmp_path / "nope.npy", tmp_path / "o.npy", Q)
    with pytest.raises(ValueError, match=r"from its extension '.bin'; expected one of"):
        rotate_file(tmp_path / "a.npy", tmp_path / "o.bin", Q)
    with pytest.raises(FileNotFoundError, match="Output folder .* does not exist"):
        rotate_file(tmp_path / "a.npy", tmp_path / "no" / "o.npy", Q)
    os.mkdir(tmp_path / "d.npy")
    with pytest.raises(ValueError, match="is a directory"):
        rotate_file(tmp_path / "a.npy", tmp_path / "d.npy", Q)


def test_summary_text(tmp_path):
    np.save(tmp_path / "a.npy", cloud(5))
    s = rotate_file(tmp_path / "a.npy", tmp_path / "o.npy", Q, about=[1, 2, 3], translate=[4, 5, 6])
    text = str(s)
    assert "rotated 5 points about the point (1, 2, 3), translated by (4, 5, 6)" in text
    assert "0 with NaN/inf kept as is" in text and "M points/s" in text


# --------------------------------------------------------------------------- LAS


def _las(tmp_path, n=300):
    laspy = pytest.importorskip("laspy", reason="laspy is the optional LAS extra")
    h = laspy.LasHeader(point_format=3, version="1.2")
    h.scales = np.array([0.001, 0.001, 0.001])
    h.offsets = np.array([500000.0, 4000000.0, 100.0])
    h.add_extra_dim(laspy.ExtraBytesParams(name="quality", type=np.float32))
    las = laspy.LasData(h)
    rng = np.random.default_rng(4)
    las.x = 500000 + rng.uniform(0, 200, n)
    las.y = 4000000 + rng.uniform(0, 300, n)
    las.z = 100 + rng.uniform(0, 30, n)
    las.intensity = rng.integers(0, 65535, n)
    las.classification = rng.integers(0, 10, n)
    las.red = rng.integers(0, 65535, n)
    las.gps_time = rng.uniform(0, 1e6, n)
    las.quality = rng.uniform(size=n).astype(np.float32)
    las.write(tmp_path / "in.las")
    return laspy, laspy.read(tmp_path / "in.las")


def test_las_rotation_rescales_and_keeps_every_field(tmp_path):
    laspy, src = _las(tmp_path)
    before = sha(tmp_path / "in.las")
    q = qk.from_axis_angle([0.2, 0.1, 1.0], 37.0, degrees=True)
    s = rotate_file(tmp_path / "in.las", tmp_path / "out.las", q, about="centroid", chunk_size=64)
    out = laspy.read(tmp_path / "out.las")
    pts = np.column_stack([src.x, src.y, src.z])
    ref = transform_points(pts, q, about="centroid")
    got = np.column_stack([out.x, out.y, out.z])
    np.testing.assert_allclose(got, ref, atol=0.5 * out.header.scales.max() + 1e-9, rtol=0)
    for name in ("intensity", "classification", "red", "gps_time", "quality"):
        np.testing.assert_array_equal(np.asarray(out[name]), np.asarray(src[name]))
    assert out.header.point_count == 300 == s.points
    assert (np.asarray(out.header.mins) <= got.min(axis=0)).all()
    assert sha(tmp_path / "in.las") == before
    with pytest.raises(ValueError, match="carries LAS point records"):
        rotate_file(tmp_path / "in.las", tmp_path / "o.npy", q)


def test_las_scale_grows_when_the_range_would_overflow():
    from quatkit.pointcloud._las import scaling

    off, sc = scaling(np.array([0.0, 0, 0]), np.array([1e7, 1.0, 1.0]), [0.001] * 3)
    np.testing.assert_array_equal(off, [5e6, 0, 0])
    assert sc[0] == pytest.approx(0.01) and sc[1] == 0.001


def test_las_header_claiming_more_points_is_refused(tmp_path):
    _las(tmp_path, n=10)
    with open(tmp_path / "in.las", "r+b") as f:
        f.seek(107)  # legacy point count (LAS 1.2 header, uint32)
        f.write(np.uint32(10**6).tobytes())
    with pytest.raises(ValueError, match="Truncated or inconsistent LAS file"):
        rotate_file(tmp_path / "in.las", tmp_path / "o.las", Q)


def test_laz_without_backend_says_what_to_install(tmp_path, monkeypatch):
    laspy = pytest.importorskip("laspy", reason="laspy is the optional LAS extra")
    _las(tmp_path, n=5)
    monkeypatch.setattr(laspy.LazBackend, "detect_available", staticmethod(lambda: ()))
    with pytest.raises(ModuleNotFoundError, match=r"pip install 'laspy\[lazrs\]'"):
        rotate_file(tmp_path / "in.las", tmp_path / "o.laz", Q)
    assert not (tmp_path / "o.laz").exists()


def test_laz_round_trip_keeps_every_field(tmp_path):
    laspy, src = _las(tmp_path)
    if not laspy.LazBackend.detect_available():
        pytest.fail("the las extra installs a LAZ backend (lazrs); none is available")
    src.write(tmp_path / "in.laz")  # compressed input
    before = sha(tmp_path / "in.laz")
    q = qk.from_euler("zyx", [30.0, -10.0, 5.0], degrees=True)
    s = rotate_file(tmp_path / "in.laz", tmp_path / "out.laz", q, translate=[1, 2, 3],
                    chunk_size=100)  # fmt: skip
    out = laspy.read(tmp_path / "out.laz")
    assert out.header.are_points_compressed and s.points == 300
    ref = transform_points(np.column_stack([src.x, src.y, src.z]), q, translate=[1, 2, 3])
    got = np.column_stack([out.x, out.y, out.z])
    np.testing.assert_allclose(got, ref, atol=0.5 * out.header.scales.max() + 1e-9, rtol=0)
    for name in ("intensity", "classification", "red", "gps_time", "quality"):
        np.testing.assert_array_equal(np.asarray(out[name]), np.asarray(src[name]))
    assert sha(tmp_path / "in.laz") == before

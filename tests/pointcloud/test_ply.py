"""PLY: every encoding in and out, every property and element kept, bad files refused.

Files are built and checked here with plain ``struct``/NumPy code, independently of the
reader under test."""

import os
import struct

import numpy as np
import pytest

import quatkit as qk
from quatkit.pointcloud import (
    make_sample,
    read_points,
    rotate_file,
    sample_path,
    transform_normals,
    transform_points,
)

Q = qk.from_axis_angle([1.0, -2.0, 0.5], 71.0, degrees=True)
ENCODINGS = ["ascii", "binary_little_endian", "binary_big_endian"]
VERTEX = [
    ("x", "f4", "float"), ("y", "f4", "float"), ("z", "f4", "float"),
    ("nx", "f4", "float"), ("ny", "f4", "float"), ("nz", "f4", "float"),
    ("red", "u1", "uchar"), ("green", "u1", "uchar"), ("blue", "u1", "uchar"),
    ("quality", "f8", "double"), ("flags", "i4", "int"), ("label", "i2", "short"),
    ("tag", "u4", "uint32"), ("c", "i1", "char"), ("w", "u2", "ushort"),
]  # fmt: skip
FACES = [[0, 1, 2], [2, 3, 4, 5], [], [5, 6, 7], [1, 2, 3], [7, 0, 1, 2]]


def fmt(v, code):
    if code[0] == "f":
        return str(np.float32(v)) if code == "f4" else repr(float(v))
    return str(int(v))


def vertices(n=8, seed=0):
    rng = np.random.default_rng(seed)
    v = np.zeros(n, [(k, c) for k, c, _ in VERTEX])
    for k, c, _ in VERTEX:
        if c[0] == "f":
            v[k] = rng.normal(size=n) * 3
        else:
            info = np.iinfo(c)
            v[k] = rng.integers(info.min, info.max, n, endpoint=True)
    return v


def build(path, encoding, v, faces=FACES, before=False, crlf=False):
    order = {"binary_little_endian": "<", "binary_big_endian": ">"}.get(encoding)
    head = ["ply", f"format {encoding} 1.0", "comment made by a test", "obj_info scan 42"]
    cam = ["element camera 1", "property float view_x", "property float view_y"]
    if before:
        head += cam
    head += [f"element vertex {len(v)}"] + [f"property {t} {k}" for k, _, t in VERTEX]
    head += ["comment faces follow", f"element face {len(faces)}"]
    head += ["property list uchar int vertex_indices", "property uchar material"]
    head += ["element edge 2", "property int vertex1", "property int vertex2", "end_header"]
    nl = "\r\n" if crlf else "\n"
    out = (nl.join(head) + nl).encode()
    cam_vals, edges = (1.5, -2.25), [(0, 1), (3, 7)]
    if order is None:
        rows = []
        if before:
            rows.append(" ".join(fmt(x, "f4") for x in cam_vals))
        rows += [" ".join(fmt(r[k], c) for k, c, _ in VERTEX) for r in v]
        rows += [" ".join(map(str, [len(f)] + f + [i % 3])) for i, f in enumerate(faces)]
        rows += [f"{a} {b}" for a, b in edges]
        return _write(path, out + ("\n".join(rows) + "\n").encode())
    if before:
        out += struct.pack(order + "ff", *cam_vals)
    out += v.astype([(k, order + c) for k, c, _ in VERTEX]).tobytes()
    for i, f in enumerate(faces):
        out += struct.pack(f"{order}B{len(f)}iB", len(f), *f, i % 3)
    for a, b in edges:
        out += struct.pack(order + "ii", a, b)
    return _write(path, out)


def _write(path, data):
    with open(path, "wb") as f:
        f.write(data)
    return path


def parse(path):
    """Independent reader for the files built above: header lines, vertices, faces, edges."""
    data = open(path, "rb").read()
    end = data.index(b"end_header") + len(b"end_header\n")
    head = data[:end].decode().splitlines()
    enc = head[1].split()[1]
    order = {"binary_little_endian": "<", "binary_big_endian": ">"}.get(enc)
    props = [ln.split() for ln in head if ln.startswith("property") and "list" not in ln]
    start = next(i for i, p in enumerate(props) if p[2] == "x")
    vprops = props[start : start + len(VERTEX)]
    names = [p[2] for p in vprops]
    codes = {"float": "f4", "double": "f8", "uchar": "u1", "int": "i4", "short": "i2",
             "uint32": "u4", "char": "i1", "ushort": "u2"}  # fmt: skip
    dt = [(p[2], codes[p[1]]) for p in vprops]
    nv = int(next(ln.split()[2] for ln in head if ln.startswith("element vertex")))
    before = any(ln.startswith("element camera") for ln in head)
    body = data[end:]
    if order is None:
        lines = body.decode().splitlines()
        lines = lines[1:] if before else lines
        v = np.zeros(nv, dt)
        for i, ln in enumerate(lines[:nv]):
            for name, tok in zip(names, ln.split()):
                v[i][name] = float(tok) if "f" in dict(dt)[name] else int(tok)
        faces = [[int(t) for t in ln.split()] for ln in lines[nv : nv + len(FACES)]]
        faces = [(f[1 : 1 + f[0]], f[-1]) for f in faces]
        edges = [tuple(int(t) for t in ln.split()) for ln in lines[nv + len(FACES) :]]
        return head, v, faces, edges
    pos = 8 if before else 0
    vdt = np.dtype([(k, order + c) for k, c in dt])
    v = np.frombuffer(body, vdt, nv, pos).astype([(k, "=" + c) for k, c in dt])
    pos += nv * vdt.itemsize
    faces = []
    for _ in FACES:
        (k,) = struct.unpack_from(order + "B", body, pos)
        idx = list(struct.unpack_from(f"{order}{k}i", body, pos + 1))
        (m,) = struct.unpack_from(order + "B", body, pos + 1 + 4 * k)
        faces.append((idx, m))
        pos += 2 + 4 * k
    edges = [struct.unpack_from(order + "ii", body, pos + 8 * i) for i in range(2)]
    assert pos + 16 == len(body)
    return head, v, faces, edges


def xyz(v, names=("x", "y", "z")):
    return np.stack([v[k] for k in names], axis=1)


@pytest.mark.parametrize("enc", ENCODINGS)
def test_identity_in_the_same_encoding_is_byte_identical(tmp_path, enc):
    p = build(tmp_path / "in.ply", enc, vertices())
    rotate_file(p, tmp_path / "out.ply", [0, 0, 0, 1.0], chunk_size=3)
    assert open(tmp_path / "out.ply", "rb").read() == open(p, "rb").read()


@pytest.mark.parametrize("enc_in", ENCODINGS)
@pytest.mark.parametrize("enc_out", ENCODINGS)
def test_rotation_keeps_everything_in_every_encoding_pair(tmp_path, enc_in, enc_out):
    v = vertices(8, seed=1)
    v["x"][2] = np.nan
    p = build(tmp_path / "in.ply", enc_in, v, before=True)
    before = open(p, "rb").read()
    s = rotate_file(p, tmp_path / "o.ply", Q, about="centroid", translate=[1, 2, 3],
                    chunk_size=3, ply_format=enc_out)  # fmt: skip
    assert s.points == 8 and s.nonfinite == 1
    head, w, faces, edges = parse(tmp_path / "o.ply")
    assert head[1] == f"format {enc_out} 1.0"
    assert [h for h in head if h.startswith(("comment", "obj_info"))] == [
        "comment made by a test", "obj_info scan 42", "comment faces follow"
    ]  # fmt: skip
    ref = transform_points(xyz(v), Q, about="centroid", translate=[1, 2, 3])
    np.testing.assert_array_equal(xyz(w), ref)
    np.testing.assert_array_equal(
        xyz(w, ("nx", "ny", "nz")), transform_normals(xyz(v, ("nx", "ny", "nz")), Q)
    )
    for k, _, _ in VERTEX[6:]:
        np.testing.assert_array_equal(w[k], v[k])
    assert faces == [(f, i % 3) for i, f in enumerate(FACES)]
    assert edges == [(0, 1), (3, 7)]
    assert open(p, "rb").read() == before


def test_dtype_float64_widens_positions_only(tmp_path):
    v = vertices(5)
    p = build(tmp_path / "in.ply", "binary_little_endian", v)
    rotate_file(p, tmp_path / "o.ply", Q, dtype="float64", translate=[0.1, 0, 0])
    head = open(tmp_path / "o.ply", "rb").read(2000).split(b"end_header")[0].decode()
    assert "property double x" in head and "property float nx" in head
    got = read_points(tmp_path / "o.ply")
    assert got.dtype == np.float64
    np.testing.assert_array_equal(got, transform_points(xyz(v).astype(np.float64), Q,
                                                        translate=[0.1, 0, 0]))  # fmt: skip


def test_pcl_style_normal_names_and_crlf_header(tmp_path):
    text = ("ply\r\nformat ascii 1.0\r\nelement vertex 1\r\nproperty double x\r\n"
            "property double y\r\nproperty double z\r\nproperty float normal_x\r\n"
            "property float normal_y\r\nproperty float normal_z\r\nend_header\r\n"
            "1 2 3 0 0 1\r\n")  # fmt: skip
    (tmp_path / "a.ply").write_bytes(text.encode())
    rotate_file(tmp_path / "a.ply", tmp_path / "o.ply", Q, translate=[5, 5, 5])
    pts, nrm = read_points(tmp_path / "o.ply", normals=True)
    assert pts.dtype == np.float64
    np.testing.assert_array_equal(pts, transform_points([[1.0, 2, 3]], Q, translate=[5, 5, 5]))
    np.testing.assert_array_equal(nrm, transform_normals(np.float32([[0, 0, 1]]), Q))


HEAD = "ply\nformat binary_little_endian 1.0\nelement vertex 2\n"
XYZ = "property float x\nproperty float y\nproperty float z\n"


@pytest.mark.parametrize(
    "data, msg",
    [
        (b"plx\n", "is not a PLY file"),
        (HEAD + XYZ, "has no 'end_header' line"),
        (HEAD.replace("binary_little_endian", "binary_middle_endian") + XYZ + "end_header\n",
         "header line 2: unknown format"),
        (HEAD + "property float16 x\nend_header\n",
         "header line 4: unknown PLY property type 'float16' for 'x'; expected one of char"),
        (HEAD + "property list float int x\nend_header\n",
         "list count type 'float' of 'x' is not an integer"),
        ("ply\nformat ascii 1.0\nproperty float x\nend_header\n", "property before any element"),
        (HEAD + XYZ + "property float x\nend_header\n", "property 'x' appears twice"),
        (HEAD.replace("vertex 2", "vertex -2") + XYZ + "end_header\n",
         "element count '-2' is not a non-negative integer"),
        (HEAD + XYZ + "bogus line\nend_header\n", "unknown keyword 'bogus'"),
        ("ply\nelement vertex 0\n" + XYZ + "end_header\n", "has no 'format' line"),
        (HEAD.replace("vertex", "point") + XYZ + "end_header\n" + "\0" * 24,
         "has no 'vertex' element"),
        (HEAD + "property float x\nproperty float y\nend_header\n" + "\0" * 16,
         "the vertex element has no z"),
        (HEAD + XYZ + "property list uchar int idx\nend_header\n" + "\0" * 40,
         "list properties in 'vertex' are not supported"),
        (HEAD + XYZ + "end_header\n" + "\0" * 23,
         r"Truncated or inconsistent PLY file .* claims 2 vertex \(24 bytes of data\)"),
        (HEAD.replace("vertex 2", "vertex 100000000000") + XYZ + "end_header\n",
         r"claims 100000000000 vertex \(1200000000000 bytes of data\) but only 0"),
        (HEAD + XYZ + "element face 2\nproperty list uchar int v\nend_header\n"
         + "\0" * 24 + "\x03" + "\0" * 5, "element 'face' ends early"),
    ],
)  # fmt: skip
def test_bad_binary_files(tmp_path, data, msg):
    (tmp_path / "b.ply").write_bytes(data.encode("latin-1") if isinstance(data, str) else data)
    with pytest.raises(ValueError, match=msg):
        rotate_file(tmp_path / "b.ply", tmp_path / "o.ply", Q)
    assert not (tmp_path / "o.ply").exists()


AHEAD = "ply\nformat ascii 1.0\nelement vertex 2\n" + XYZ + "property uchar red\n"


@pytest.mark.parametrize(
    "body, msg",
    [
        ("1 2 3 4\n", r"claims 2 vertex \(15 bytes of data\) but only 8 bytes"),
        ("1.00000 2.00000 3.00000 4\n", r"'vertex' needs 2 lines, the file ends at line 9"),
        ("1 2 3 4\n1 abc 3 4\n", r"line 10: could not read 'abc' as float \(vertex.y\)"),
        ("1 2 3 4\n1 2 3 300\n", r"line 10: 300 is out of range for uchar \(vertex.red\)"),
        ("1 2 3 4\n1 2 3.000\n", r"line 10: expected 4 values for element 'vertex', got 3"),
        ("1 2 3 4.5\n1 2 3 4\n", r"line 9: could not read '4.5' as uchar"),
    ],
)
def test_bad_ascii_files_name_the_line(tmp_path, body, msg):
    (tmp_path / "a.ply").write_text(AHEAD + "end_header\n" + body)
    with pytest.raises(ValueError, match=msg):
        rotate_file(tmp_path / "a.ply", tmp_path / "o.ply", Q)


def test_ascii_face_errors(tmp_path):
    head = "ply\nformat ascii 1.0\nelement vertex 1\n" + XYZ
    head += "element face 1\nproperty list uchar int v\nend_header\n0 0 0\n"
    for body, msg in [("3 1 2\n", "line 11: malformed row"), ("2 1 2 3\n", "line 11: extra")]:
        (tmp_path / "f.ply").write_text(head + body)
        with pytest.raises(ValueError, match=msg):
            rotate_file(tmp_path / "f.ply", tmp_path / "o.ply", Q, force=True)


def test_ply_extras_refused_for_other_formats(tmp_path):
    p = build(tmp_path / "in.ply", "binary_little_endian", vertices())
    with pytest.raises(ValueError, match="carries vertex properties or elements, which a npy"):
        rotate_file(p, tmp_path / "o.npy", Q)


def test_sample_cloud_is_what_make_sample_writes(tmp_path):
    fresh = make_sample(tmp_path / "s.ply")
    a, b = open(sample_path(), "rb").read(), open(fresh, "rb").read()
    cut = a.index(b"end_header\n") + 11
    assert a[:cut] == b[:cut] and len(a) == len(b)
    dt = np.dtype([(k, "<f4") for k in ("x", "y", "z", "nx", "ny", "nz")]
                  + [(k, "u1") for k in ("red", "green", "blue")])  # fmt: skip
    va, vb = np.frombuffer(a[cut:], dt), np.frombuffer(b[cut:], dt)
    for k in dt.names:
        np.testing.assert_allclose(va[k], vb[k], atol=1e-6 if k[0] != "r" else 1)
    n = xyz(va, ("nx", "ny", "nz")).astype(np.float64)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-6)


def test_sample_cloud_rotates_through_every_encoding(tmp_path):
    pts = read_points(sample_path())
    assert pts.shape == (2000, 3) and pts.dtype == np.float32
    prev = sample_path()
    for i, enc in enumerate(["ascii", "binary_big_endian", "binary_little_endian"]):
        out = tmp_path / f"s{i}.ply"
        rotate_file(prev, out, [0, 0, 0, 1.0], ply_format=enc, chunk_size=333)
        prev = out
    assert open(prev, "rb").read() == open(sample_path(), "rb").read()
    assert os.path.getsize(sample_path()) < 100_000


def test_scattered_and_integer_coordinates(tmp_path):
    head = ("ply\nformat binary_big_endian 1.0\nelement vertex 3\nproperty int x\n"
            "property uchar red\nproperty short y\nproperty float nx\nproperty int z\n"
            "property float ny\nproperty float nz\nend_header\n")  # fmt: skip
    dt = np.dtype([("x", ">i4"), ("red", "u1"), ("y", ">i2"), ("nx", ">f4"), ("z", ">i4"),
                   ("ny", ">f4"), ("nz", ">f4")])  # fmt: skip
    v = np.zeros(3, dt)
    v["x"], v["y"], v["z"], v["red"] = [1, -2, 300], [4, 5, -6], [7, 8, 9], [1, 2, 3]
    v["nx"], v["ny"], v["nz"] = [1, 0, 0], [0, 1, 0], [0, 0, 1]
    (tmp_path / "i.ply").write_bytes(head.encode() + v.tobytes())
    rotate_file(tmp_path / "i.ply", tmp_path / "o.ply", Q, translate=[0.5, 0, 0])
    data = open(tmp_path / "o.ply", "rb").read()
    cut = data.index(b"end_header\n") + 11
    text = data[:cut].decode()
    assert "property double x" in text and "property double y" in text
    assert "property uchar red" in text and "property float nx" in text
    out = np.frombuffer(data[cut:], [("x", ">f8"), ("red", "u1"), ("y", ">f8"), ("nx", ">f4"),
                                     ("z", ">f8"), ("ny", ">f4"), ("nz", ">f4")])  # fmt: skip
    p = np.stack([v["x"], v["y"], v["z"]], axis=1).astype(np.float64)
    np.testing.assert_array_equal(np.stack([out[k] for k in "xyz"], axis=1),
                                  transform_points(p, Q, translate=[0.5, 0, 0]))  # fmt: skip
    n = np.stack([v[k] for k in ("nx", "ny", "nz")], axis=1).astype(np.float32)
    np.testing.assert_array_equal(np.stack([out[k] for k in ("nx", "ny", "nz")], axis=1),
                                  transform_normals(n, Q))  # fmt: skip
    np.testing.assert_array_equal(out["red"], [1, 2, 3])

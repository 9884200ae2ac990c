"""The point-cloud readers (npy, npz, PLY, text, LAS/LAZ) refuse damaged input with their
own one-line error (pinned here) before allocating what a header claims, and read what
is valid but unusual."""

import struct
import zipfile

import numpy as np
import pytest

import quatkit as qk
from quatkit.pointcloud import make_sample, read_points, rotate_file

Q = qk.from_axis_angle([0, 0, 1], 30, degrees=True)


def _npy(path, header: str, data: bytes = b"", version=(1, 0)):
    h = header.encode("latin1" if version < (3, 0) else "utf8")
    h += b" " * (-(len(h) + 11) % 64) + b"\n"
    size = struct.pack("<H", len(h)) if version == (1, 0) else struct.pack("<I", len(h))
    with open(path, "wb") as f:
        f.write(b"\x93NUMPY" + bytes(version) + size + h + data)
    return path


def _refused(path, pattern, out="o.npy"):
    with pytest.raises(ValueError, match=pattern):
        rotate_file(str(path), str(path.parent / out), Q)
    assert not (path.parent / out).exists()


# --- .npy ------------------------------------------------------------------------------

PTS = np.arange(12.0).reshape(4, 3)
GOOD = "{'descr': '<f8', 'fortran_order': False, 'shape': (4, 3), }"


@pytest.mark.parametrize("header, data, pattern", [
    ("{'descr': '<f8', 'fortran_order': False, 'shape': (4, 3), ", PTS.tobytes(),
     r"the \.npy header is not a valid dictionary \(SyntaxError\)"),
    ("{'descr': '<f8', 'shape': (4, 3)}", PTS.tobytes(),
     r"needs exactly the keys descr, fortran_order and shape"),
    ("{'descr': '<f8', 'fortran_order': False, 'shape': (4, -3)}", PTS.tobytes(),
     r"the \.npy shape \(4, -3\) is not a tuple of counts"),
    ("{'descr': '<f8', 'fortran_order': 0, 'shape': (4, 3)}", PTS.tobytes(),
     r"fortran_order 0 is not True or False"),
    ("{'descr': '<q9', 'fortran_order': False, 'shape': (4, 3)}", PTS.tobytes(),
     r"the \.npy dtype '<q9' is not valid"),
    ("{'descr': 'V0', 'fortran_order': False, 'shape': (1000000000000000, 3)}", b"",
     r"elements of dtype \|V0 hold no bytes"),
    (GOOD, PTS.tobytes() + b"\0" * 8,
     r"header claims shape \(4, 3\) of float64 \(96 bytes of data\) but 104 bytes follow it"),
    (GOOD, PTS.tobytes()[:-8],
     r"header claims shape \(4, 3\) of float64 \(96 bytes of data\) only 88 bytes follow it"),
])  # fmt: skip
def test_npy_header_errors(tmp_path, header, data, pattern):
    _refused(_npy(tmp_path / "a.npy", header, data), pattern)


def test_npy_version_and_magic(tmp_path):
    p = _npy(tmp_path / "v.npy", GOOD, PTS.tobytes())
    b = bytearray(p.read_bytes())
    b[6] = 4
    p.write_bytes(bytes(b))
    _refused(p, r"unknown \.npy format version 4\.0")
    p.write_bytes(b"\x93NUMPX" + bytes(b[6:]))
    _refused(p, r"is not a valid \.npy array \(no NUMPY magic string\)")
    p.write_bytes(b"\x93NUMPY\x01\x00\xff\xff" + b" " * 100)
    _refused(p, r"a \.npy header of 65535 bytes is longer than the file allows")


def test_npy_version_3_and_float16_are_read(tmp_path):
    """Format 3.0 (UTF-8 header) is parsed without NumPy's private helpers; float16
    points are computed in float64 and never reach a kernel as float16."""
    p = _npy(tmp_path / "v3.npy", GOOD, PTS.tobytes(), version=(3, 0))
    np.testing.assert_array_equal(read_points(str(p)), PTS)
    h = np.arange(12, dtype=np.float16).reshape(4, 3)
    np.save(tmp_path / "h.npy", h)
    rotate_file(str(tmp_path / "h.npy"), str(tmp_path / "h_out.npy"), Q)
    want = qk.rotate(Q, h.astype(np.float64))
    np.testing.assert_allclose(np.load(tmp_path / "h_out.npy"), want, atol=1e-12)


def test_fortran_flag_on_records_is_c_order(tmp_path):
    rec = np.zeros(3, [("x", "<f8"), ("y", "<f8"), ("z", "<f8")])
    rec["x"] = [1, 2, 3]
    np.save(tmp_path / "r.npy", rec)
    b = (tmp_path / "r.npy").read_bytes()
    b = b.replace(b"'fortran_order': False", b"'fortran_order': True ")
    (tmp_path / "r.npy").write_bytes(b)
    np.testing.assert_array_equal(read_points(str(tmp_path / "r.npy"))[:, 0], [1, 2, 3])


# --- .npz (point clouds and clips) -----------------------------------------------------


def _damage(path, offset_in_member: int):
    data = bytearray(path.read_bytes())
    data[data.index(b"PK\x03\x04") + 30 + offset_in_member] ^= 0xFF
    path.write_bytes(bytes(data))


def test_npz_damaged_members(tmp_path):
    p = tmp_path / "c.npz"
    np.savez(p, points=np.arange(300.0).reshape(100, 3))
    _damage(p, 200)  # inside the data: the CRC no longer matches
    _refused(p, r"damaged zip data \(BadZipFile: Bad CRC-32", "o.npz")
    np.savez_compressed(p, points=np.arange(300.0).reshape(100, 3))
    _damage(p, 60)
    _refused(p, r"damaged zip data \((error|BadZipFile)", "o.npz")
    data = bytearray(p.read_bytes())
    data[6] |= 1  # encrypted flag
    data[data.index(b"PK\x01\x02") + 8] |= 1
    p.write_bytes(bytes(data))
    _refused(p, r"damaged zip data \(RuntimeError: File .* is encrypted", "o.npz")


def test_npz_member_claiming_more_than_the_archive_holds(tmp_path):
    p = tmp_path / "big.npz"
    with zipfile.ZipFile(p, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("points.npy", b"\x93NUMPY" + b"\0" * 100)
    data = bytearray(p.read_bytes())
    c = data.index(b"PK\x01\x02")
    data[c + 24 : c + 28] = struct.pack("<I", 10**9)  # uncompressed size in the directory
    p.write_bytes(bytes(data))
    _refused(p, r"member 'points.npy' claims 1000000000 bytes from \d+ stored bytes", "o.npz")


# --- PLY -------------------------------------------------------------------------------


def _ply(path, header_lines, data: bytes, fmt="binary_little_endian"):
    head = f"ply\nformat {fmt} 1.0\n" + "\n".join(header_lines) + "\nend_header\n"
    path.write_bytes(head.encode() + data)
    return path


VERT = ["element vertex 2", "property float x", "property float y", "property float z"]


def test_ply_counts_against_the_bytes(tmp_path):
    xyz = np.arange(6, dtype="<f4").tobytes()
    _refused(_ply(tmp_path / "a.ply", VERT, xyz + b"\0" * 12), r"Inconsistent PLY file .* take "
             r"24 bytes, but 36 bytes follow it", "o.ply")  # fmt: skip
    face = ["element face 1", "property list uchar int vertex_indices"]
    data = xyz + bytes([3]) + np.arange(3, dtype="<i4").tobytes() + b"junk"
    _refused(_ply(tmp_path / "b.ply", VERT + face, data), r"4 bytes are left after the last "
             r"element \(2 vertex, 1 face\)", "o.ply")  # fmt: skip
    big = xyz + struct.pack("<B", 255) + b"\0" * 8
    _refused(_ply(tmp_path / "c.ply", VERT + face, big), r"element 'face' ends early", "o.ply")
    empty = ["element nothing 1000000000000000"]
    _refused(_ply(tmp_path / "d.ply", VERT + empty, xyz),
             r"element 'nothing' has no properties but a count of 1000000000000000", "o.ply")


def test_ply_ascii_left_over_and_list_count_range(tmp_path):
    face = ["element face 1", "property list uchar int vertex_indices"]
    rows = b"0 0 0\n1 1 1\n3 0 1 0\n"
    _refused(_ply(tmp_path / "a.ply", VERT + face, rows + b"3 0 1 1\n", "ascii"),
             r"bytes are left after the last element", "o.ply")
    long_face = ("300 " + " ".join(["0"] * 300) + "\n").encode()
    _refused(_ply(tmp_path / "b.ply", VERT + face, b"0 0 0\n1 1 1\n" + long_face, "ascii"),
             r"line 12: malformed row for element 'face'", "o.ply")
    _refused(_ply(tmp_path / "c.ply", VERT, b"0 0 0\n1 1e305 1\n", "ascii"),
             r"line 9: 1e305 is out of range for float \(vertex\.y\)", "o.ply")
    p = tmp_path / "ok.ply"
    make_sample(p, n=5, encoding="ascii")
    p.write_bytes(p.read_bytes() + b"\n \n")  # trailing blank space is fine
    rotate_file(str(p), str(tmp_path / "ok_out.ply"), Q)


# --- text ------------------------------------------------------------------------------


def test_empty_text_file(tmp_path):
    (tmp_path / "e.xyz").write_bytes(b"")
    _refused(tmp_path / "e.xyz", r"'.*e\.xyz' is empty \(no header, no points\)", "o.xyz")


# --- LAS / LAZ -------------------------------------------------------------------------

laspy = pytest.importorskip("laspy")


def _las(path, n=5):
    h = laspy.LasHeader(point_format=3, version="1.2")
    h.offsets, h.scales = [0.0, 0.0, 0.0], [0.01, 0.01, 0.01]
    las = laspy.LasData(h)
    las.x = las.y = las.z = np.arange(float(n))
    las.write(str(path))
    return path


def _patch(path, offset, fmt, value):
    b = bytearray(path.read_bytes())
    struct.pack_into(fmt, b, offset, value)
    path.write_bytes(bytes(b))


@pytest.mark.parametrize("offset, fmt, value, pattern", [
    (100, "<I", 10**9, r"the header announces 1000000000 VLRs, but VLR 0 would start at byte 227"),
    (131, "<d", 0.0, r"the header's scales \[0\.0, 0\.01, 0\.01\] must be positive and finite"),
    (155, "<d", float("nan"), r"its offsets \[nan, 0\.0, 0\.0\] finite"),
    (25, "<B", 9, r"LAS version 1\.9 is not one of 1\.0 to 1\.4"),
    (107, "<I", 6, r"claims 6 points of 34 bytes \(204 bytes of data\) only 170 bytes"),
    (107, "<I", 4, r"claims 4 points of 34 bytes \(136 bytes of data\) but 170 bytes"),
    (96, "<I", 10**6, r"point data offset 1000000 do not fit"),
])  # fmt: skip
def test_las_header_against_the_bytes(tmp_path, offset, fmt, value, pattern):
    p = _las(tmp_path / "a.las")
    _patch(p, offset, fmt, value)
    _refused(p, pattern, "o.las")


def test_las_version_laspy_cannot_write(tmp_path):
    p = _las(tmp_path / "a.las")
    _patch(p, 25, "<B", 0)  # LAS 1.0: laspy reads it, but cannot write it
    _refused(p, r"cannot write a LAS 1\.0 file like it \(FileVersionNotSupported", "o.las")


def test_las_left_over_bytes_and_not_las(tmp_path):
    p = _las(tmp_path / "a.las")
    p.write_bytes(p.read_bytes() + b"\0" * 34)
    _refused(p, r"claims 5 points of 34 bytes \(170 bytes of data\) but 204 bytes", "o.las")
    p.write_bytes(b"LASX" + b"\0" * 300)
    _refused(p, r"is not a LAS file", "o.las")


def test_laz_chunk_table_checked(tmp_path):
    if not laspy.LazBackend.detect_available():
        pytest.skip("no LAZ backend")
    p = _las(tmp_path / "a.laz", n=50)
    data_at = struct.unpack_from("<I", p.read_bytes(), 96)[0]
    _patch(p, data_at, "<q", 10**12)
    _refused(p, r"the LAZ chunk table offset 1000000000000 is outside the point data", "o.laz")

"""File plumbing shared by the families that read and write files.

Writing: the one way quatkit writes a file, into a temporary file in the destination's
folder, moved into place by one ``os.replace`` when the writing succeeded and removed
when it did not, so that no partial output is ever visible under the destination's name;
the result gets the permissions of a plain ``open(path, "w")`` under the user's umask.

Reading ``.npy`` and ``.npz``: NumPy's own loader trusts the header (a member claiming
10**10 elements is allocated before anything is checked), relies on private functions
for format version 3.0, and lets zip errors (bad CRC, encrypted or unknown compression)
escape as ``BadZipFile``, ``RuntimeError`` or ``NotImplementedError``. Here every header
is parsed from bounded text, every claimed size is checked against the bytes actually
there (too few and left over), and every failure is a ``ValueError`` naming the file.
"""

from __future__ import annotations

import ast
import contextlib
import os
import struct
import tempfile
import zipfile
import zlib

import numpy as np

__all__ = [
    "atomic_path",
    "atomic_open",
    "NpyHeader",
    "read_header",
    "zip_errors",
    "open_zip",
    "read_npz_arrays",
]


# ---------------------------------------------------------------- writing
def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_path(path, *, overwrite: bool = True):
    """Yield the name of a temporary file next to ``path`` for a writer that wants a
    name; on success it becomes ``path``. With ``overwrite=False`` a file that appeared
    under ``path`` while writing is not replaced (``FileExistsError``)."""
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(
        prefix="." + os.path.basename(path) + ".", suffix=".part", dir=folder
    )
    os.close(fd)
    try:
        yield tmp
        os.chmod(tmp, 0o666 & ~_umask())
        if not overwrite and os.path.exists(path):
            raise FileExistsError(
                f"Output file {path!r} appeared while writing; pass force=True to overwrite it."
            )
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


@contextlib.contextmanager
def atomic_open(path, mode: str = "w", **kw):
    """``open(path, mode, **kw)`` written through :func:`atomic_path`."""
    with atomic_path(path) as tmp, open(tmp, mode, **kw) as f:
        yield f


# ---------------------------------------------------------------- reading .npy / .npz
MAGIC = b"\x93NUMPY"
# a header longer than this is not one numpy writes (its own reader's limit is 10 000
# bytes; structured dtypes with many fields need more)
MAX_HEADER = 1 << 20
# deflate cannot expand data by more than about 1032:1 (zlib's technical notes)
MAX_RATIO = 1100
ZIP_ERRORS = (zipfile.BadZipFile, zipfile.LargeZipFile, zlib.error, RuntimeError,
              NotImplementedError, EOFError, struct.error, UnicodeDecodeError)  # fmt: skip


class NpyHeader:
    """What one ``.npy`` stream holds: ``shape``, ``fortran``, ``dtype``, ``offset`` (the
    first data byte) and ``nbytes`` (the data's length)."""

    def __init__(self, shape, fortran, dtype, offset):
        self.shape, self.fortran, self.dtype, self.offset = shape, fortran, dtype, offset
        items = 1
        for s in shape:
            items *= s
        self.nbytes = items * dtype.itemsize


def _read(f, n: int, what: str) -> bytes:
    b = f.read(n)
    if len(b) != n:
        raise ValueError(f"{what} is not a valid .npy array: the header is truncated.")
    return b


def read_header(f, what: str, size: int, exact: bool = True) -> NpyHeader:
    """Parse the header of the ``.npy`` stream ``f`` (``size`` bytes long in all) and
    check the data it claims against ``size``: fewer bytes, or (``exact``) more, is an
    error. Object dtypes are refused (they would mean unpickling)."""
    start = f.tell()
    magic = _read(f, 8, what)
    if magic[:6] != MAGIC:
        raise ValueError(f"{what} is not a valid .npy array (no NUMPY magic string).")
    major, minor = magic[6], magic[7]
    if (major, minor) not in ((1, 0), (2, 0), (3, 0)):
        raise ValueError(f"{what}: unknown .npy format version {major}.{minor}.")
    n = struct.unpack("<H" if major == 1 else "<I", _read(f, 2 if major == 1 else 4, what))[0]
    if n > min(MAX_HEADER, size):
        raise ValueError(f"{what}: a .npy header of {n} bytes is longer than the file allows.")
    raw = _read(f, n, what)
    try:
        text = raw.decode("latin1" if major < 3 else "utf8")
        d = ast.literal_eval(text)
    except Exception as exc:  # noqa: BLE001 - any parse failure of bounded text
        raise ValueError(f"{what}: the .npy header is not a valid dictionary "
                         f"({type(exc).__name__}).") from None  # fmt: skip
    if not isinstance(d, dict) or set(d) != {"descr", "fortran_order", "shape"}:
        raise ValueError(f"{what}: the .npy header needs exactly the keys descr, fortran_order "
                         "and shape.")  # fmt: skip
    shape, fortran = d["shape"], d["fortran_order"]
    if not isinstance(shape, tuple) or not all(
        isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in shape
    ):
        raise ValueError(f"{what}: the .npy shape {shape!r} is not a tuple of counts.")
    if not isinstance(fortran, bool):
        raise ValueError(f"{what}: the .npy fortran_order {fortran!r} is not True or False.")
    try:
        dtype = np.lib.format.descr_to_dtype(d["descr"])
    except Exception as exc:  # noqa: BLE001 - numpy raises several types for bad descrs
        raise ValueError(f"{what}: the .npy dtype {d['descr']!r} is not valid ({exc}).") from None
    if dtype.hasobject:
        raise ValueError(
            f"{what} holds Python objects (dtype {dtype}); refusing it, as reading it "
            "would mean unpickling untrusted data."
        )
    h = NpyHeader(shape, fortran, dtype, f.tell() - start)
    if dtype.itemsize == 0 and any(shape) and all(shape):
        raise ValueError(f"{what}: elements of dtype {dtype} hold no bytes.")
    have = size - h.offset
    if h.nbytes > have or (exact and h.nbytes != have):
        word = "only" if h.nbytes > have else "but"
        raise ValueError(
            f"Truncated or inconsistent {what}: the header claims shape {shape} of {dtype} "
            f"({h.nbytes} bytes of data) {word} {have} bytes follow it."
        )
    return h


@contextlib.contextmanager
def zip_errors(what: str):
    """Turn the errors of reading a damaged zip member into a ``ValueError``."""
    try:
        yield
    except ZIP_ERRORS as exc:
        raise ValueError(f"{what}: damaged zip data ({type(exc).__name__}: {exc}).") from None


def open_zip(path, what: str) -> zipfile.ZipFile:
    """A ``ZipFile`` whose members' claimed sizes fit the archive's size."""
    import os

    try:
        z = zipfile.ZipFile(path)
    except (*ZIP_ERRORS, ValueError, OSError) as exc:
        raise ValueError(f"{what} is not a valid .npz (zip) file: {exc}") from None
    size = os.path.getsize(path)
    for info in z.infolist():
        stored = info.compress_type == zipfile.ZIP_STORED
        limit = info.compress_size if stored else info.compress_size * MAX_RATIO + 1024
        if info.compress_size > size or info.file_size > limit:
            z.close()
            raise ValueError(
                f"{what}: member {info.filename!r} claims {info.file_size} bytes from "
                f"{info.compress_size} stored bytes, which the {size}-byte archive cannot hold."
            )
    return z


def read_npz_arrays(path, what: str) -> dict:
    """Every member of an ``.npz`` as an array, each checked before it is allocated."""
    out = {}
    with open_zip(path, what) as z, zip_errors(what):
        for info in z.infolist():
            name = info.filename[:-4] if info.filename.endswith(".npy") else info.filename
            where = f"{what} member {name!r}"
            with z.open(info) as f:
                h = read_header(f, where, info.file_size)
                data = f.read(h.nbytes)
            if len(data) != h.nbytes:
                raise ValueError(f"{where}: the member ends early.")
            a = np.frombuffer(data, h.dtype)
            if h.fortran:
                a = a.reshape(h.shape[::-1]).T
            out[name] = a.reshape(h.shape)
    return out

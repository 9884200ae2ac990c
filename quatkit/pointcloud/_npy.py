""".npy and .npz: streamed chunk by chunk through bounded buffers.

A ``.npy`` holds either an (n, 3) array of numbers (C or Fortran order) or an (n,)
structured array with fields ``x, y, z`` (and optionally ``nx, ny, nz``; every other field
is passed through). Object arrays are refused without unpickling anything. A ``.npz`` is
streamed member by member; its points are the member ``points`` (or ``xyz``,
``positions``, ``vertices``, or the only member), ``normals`` is rotated, every other
member is copied byte for byte.
"""

from __future__ import annotations

import mmap
import os
import shutil
import zipfile

import numpy as np

from .._files import open_zip, read_header, zip_errors
from ._base import (
    F64,
    POSITION,
    Block,
    RecordTargets,
    Sink,
    Source,
    coord_type,
    native,
    normal_names,
    record_out_dtype,
    xyz,
)
from ._files import preallocate, read_exact

POINT_KEYS = ("points", "xyz", "positions", "vertices")
_fmt = np.lib.format


class NpyArray:
    """Header of one .npy stream: what it holds and where its data starts."""

    def __init__(self, f, what: str, size: int):
        h = read_header(f, what, size)
        # Fortran order means nothing for fewer than two axes (NumPy reads them as C order)
        fortran = h.fortran and len(h.shape) > 1
        self.what, self.shape, self.fortran, self.dtype = what, h.shape, fortran, h.dtype
        self.offset = f.tell()
        self.nbytes = h.nbytes

    def as_points(self) -> None:
        """Check the array is points: (n, 3) numbers or (n,) records with x, y, z."""
        dt, shape = self.dtype, self.shape
        if dt.names is not None:
            missing = [n for n in POSITION if n not in dt.names]
            if len(shape) != 1 or missing:
                raise ValueError(
                    f"{self.what}: expected (n,) records with fields x, y, z, got shape "
                    f"{shape} with fields {list(dt.names)}."
                )
            coord_type(dt.fields["x"][0])
        else:
            if len(shape) != 2 or shape[1] != 3:
                raise ValueError(f"{self.what}: expected points of shape (n, 3), got {shape}.")
            if dt.kind not in "iuf":
                raise TypeError(f"{self.what}: expected real numbers, got dtype {dt}.")
        self.count = shape[0]

    def chunks(self, f, chunk: int, rewind: bool = True):
        """Native-order chunks: (k, 3) float arrays or (k,) records (buffers are reused).

        ``rewind`` seeks to the data first (a plain file); a zip member stream is read
        from where it stands, just after the header."""
        n = self.count
        if n == 0:
            return
        k = min(chunk, n)
        plain = self.dtype.names is None and not self.fortran
        if rewind and plain and coord_type(self.dtype) == self.dtype:
            yield from self._mapped(f, n, k)
            return
        if rewind:
            f.seek(self.offset)
        shape = (k,) if self.dtype.names else (k, 3)
        raws = [np.empty(shape, self.dtype), np.empty(shape, self.dtype) if n > k else None]
        conv = None if self.dtype.names else coord_type(self.dtype)
        if conv is not None and conv == self.dtype:
            conv = None
        col = np.empty(k, self.dtype) if self.fortran else None
        for i, start in enumerate(range(0, n, k)):
            m = min(k, n - start)
            buf = raws[i % 2][:m]
            if self.fortran:
                isz = self.dtype.itemsize
                for j in range(3):
                    f.seek(self.offset + (j * n + start) * isz)
                    read_exact(f, col[:m], self.what)
                    buf[:, j] = col[:m]
            else:
                read_exact(f, buf, self.what)
            if conv is not None:
                yield buf.astype(conv)
            elif not _native(self.dtype):
                yield buf.astype(native(self.dtype))
            else:
                yield buf


    def _mapped(self, f, n: int, k: int):
        """Read-only (k, 3) views of the file through memory maps, one window per chunk.

        No copy is made; a window is unmapped as soon as its chunk is dropped, so the
        resident size stays about two chunks. The next window is requested from the
        kernel (``POSIX_FADV_WILLNEED``) while this one is processed.
        """
        row = 3 * self.dtype.itemsize
        gran = mmap.ALLOCATIONGRANULARITY
        for start in range(0, n, k):
            m = min(k, n - start)
            off = self.offset + start * row
            if start + m < n and hasattr(os, "posix_fadvise"):
                os.posix_fadvise(f.fileno(), off + m * row, min(k, n - start - m) * row,
                                 os.POSIX_FADV_WILLNEED)  # fmt: skip
            if os.fstat(f.fileno()).st_size < off + m * row:
                raise ValueError(f"Truncated {self.what}: the file shrank while being read.")
            base = off - off % gran
            mm = mmap.mmap(f.fileno(), off - base + m * row, access=mmap.ACCESS_READ, offset=base)
            view = np.frombuffer(mm, self.dtype, 3 * m, off - base).reshape(m, 3)
            del mm  # the view keeps the map alive; dropping the view unmaps it
            yield view


def _native(dt: np.dtype) -> bool:
    return native(dt) == dt


def _block(arr: np.ndarray, nrm) -> Block:
    if arr.dtype.names is None:
        return Block(arr, None, arr)
    return Block(xyz(arr, POSITION), xyz(arr, nrm) if nrm else None, arr)


def _header(f, dtype: np.dtype, shape: tuple) -> None:
    d = {"descr": _fmt.dtype_to_descr(dtype), "fortran_order": False, "shape": shape}
    _fmt.write_array_header_2_0(f, d) if _too_big(d) else _fmt.write_array_header_1_0(f, d)


def _too_big(d) -> bool:
    return len(repr(d)) > 60000


class NpySource(Source):
    family = "npy"

    def __init__(self, path: str):
        self.path = path
        self._f = open(path, "rb")
        try:
            self.arr = NpyArray(self._f, f"{path!r}", os.path.getsize(path))
            self.arr.as_points()
        except BaseException:
            self._f.close()
            raise
        dt = self.arr.dtype
        self.count = self.arr.count
        self.nrm = normal_names(dt.names) if dt.names else None
        self.has_normals = self.nrm is not None
        self.coord_dtype = coord_type(dt.fields["x"][0] if dt.names else dt)
        if dt.names and set(dt.names) - set(POSITION):
            self.extras = f"record fields {list(dt.names)}"

    def blocks(self, chunk: int):
        for arr in self.arr.chunks(self._f, chunk):
            yield _block(arr, self.nrm)

    def close(self) -> None:
        self._f.close()


class NpySink(Sink):
    """Writes (n, 3) points, or the source's records when it is a structured .npy."""

    overlap = True

    def __init__(self, path: str, src: Source, coord: np.dtype):
        self._f = open(path, "wb")
        self._bufs: list = [None, None]
        self._turn = 0
        self._rec = None
        if isinstance(src, NpySource) and src.arr.dtype.names:
            dt = native(src.arr.dtype)
            out = record_out_dtype(dt, POSITION, src.nrm, coord)
            self._rec = RecordTargets(dt, out, POSITION, src.nrm)
            _header(self._f, out, (src.count,))
            preallocate(self._f, self._f.tell() + src.count * out.itemsize)
        else:
            if src.has_normals:
                raise ValueError(
                    f"{src.path!r} has normals, which a plain .npy of points cannot hold; "
                    "write .npz, .ply or text instead."
                )
            self.coord = coord
            _header(self._f, coord, (src.count, 3))
            preallocate(self._f, self._f.tell() + src.count * 3 * coord.itemsize)

    def targets(self, block: Block):
        if self._rec is not None:
            return self._rec.targets(block.payload, block)
        n = block.points.shape[0]
        p = block.points
        if p.dtype == self.coord and p.flags.c_contiguous and p.flags.writeable and (
            p is block.payload
        ):
            block.state = p  # transform in place in the read buffer
            return p, None
        t = self._turn = 1 - self._turn  # two buffers: one may still be being written
        if self._bufs[t] is None or self._bufs[t].shape[0] < n:
            self._bufs[t] = np.empty((n, 3), self.coord)
        block.state = self._bufs[t][:n]
        return block.state, None

    def write(self, block: Block) -> None:
        if self._rec is not None:
            self._f.write(RecordTargets.finish(block).data)
        elif block.points is not None:
            self._f.write(block.state.data)

    def close(self) -> None:
        try:
            self._f.truncate()
        finally:
            self._f.close()


class NpzSource(Source):
    family = "npz"

    def __init__(self, path: str):
        self.path = path
        self._z = open_zip(path, f"{path!r}")
        try:
            with zip_errors(f"{path!r}"):
                self._setup()
        except BaseException:
            self._z.close()
            raise

    def _setup(self) -> None:
        infos = self._z.infolist()
        names = [i.filename[:-4] if i.filename.endswith(".npy") else i.filename for i in infos]
        key = next((k for k in POINT_KEYS if k in names), None)
        if key is None and len(names) == 1:
            key = names[0]
        if key is None:
            raise ValueError(
                f"{self.path!r}: no points array; expected a member named one of "
                f"{', '.join(POINT_KEYS)} (or a single array), got {names}."
            )
        self.infos, self.names, self.key = infos, names, key
        self.arrays = {}
        for info, name in zip(infos, names):
            if name in (key, "normals"):
                with self._z.open(info) as f:
                    a = NpyArray(f, f"{self.path!r} member {name!r}", info.file_size)
                a.as_points()
                self.arrays[name] = a
        pts = self.arrays[key]
        nrm = self.arrays.get("normals")
        if nrm is not None and (nrm.count != pts.count or nrm.dtype.names):
            raise ValueError(
                f"{self.path!r}: `normals` must be (n, 3) like the points, got {nrm.shape}."
            )
        self.count = pts.count
        self.has_normals = nrm is not None
        self.coord_dtype = coord_type(pts.dtype.fields["x"][0] if pts.dtype.names else pts.dtype)
        self.rec_nrm = normal_names(pts.dtype.names) if pts.dtype.names else None
        others = [n for n in names if n not in (key, "normals")]
        if others or pts.dtype.names:
            self.extras = f"arrays {names}"

    def point_chunks(self, chunk: int):
        a = self.arrays[self.key]
        info = self.infos[self.names.index(self.key)]
        with zip_errors(f"{self.path!r}"), self._z.open(info) as f:
            f.read(a.offset)
            for arr in a.chunks(f, chunk, rewind=False):
                yield xyz(arr, POSITION) if arr.dtype.names else arr

    def blocks(self, chunk: int):
        with zip_errors(f"{self.path!r}"):
            yield from self._blocks(chunk)

    def _blocks(self, chunk: int):
        for info, name in zip(self.infos, self.names):
            a = self.arrays.get(name)
            if a is None:
                yield Block(None, None, ("copy", info, self._z))
                continue
            yield Block(None, None, ("start", info, name, a))
            with self._z.open(info) as f:
                f.read(a.offset)
                for arr in a.chunks(f, chunk, rewind=False):
                    if name == self.key:
                        yield _block(arr, self.rec_nrm)
                    else:
                        yield Block(None, arr, arr)

    def close(self) -> None:
        self._z.close()


class NpzSink(Sink):
    """Same-family: member by member in the source's order, other members copied byte for
    byte. From another format: ``points`` then ``normals`` (spooled next to the output)."""

    def __init__(self, path: str, src: Source, coord: np.dtype):
        self._z = zipfile.ZipFile(path, "w", allowZip64=True)
        self.coord, self._src = coord, src
        self._w = None
        self._rec = None
        self._spool = None
        self._same = isinstance(src, NpzSource)
        if not self._same:
            self._open("points", (src.count, 3), coord, zipfile.ZIP_STORED)
            if src.has_normals:
                self._spool_path = path + ".normals"
                self._spool = open(self._spool_path, "w+b")

    def _open(self, name, shape, dtype, compress, date_time=(1980, 1, 1, 0, 0, 0)) -> None:
        self._close_member()
        info = zipfile.ZipInfo(name + ".npy", date_time=date_time)
        info.compress_type = compress
        self._w = self._z.open(info, "w", force_zip64=True)
        _header(self._w, dtype, shape)

    def targets(self, block: Block):
        if self._rec is not None:
            return self._rec.targets(block.payload, block)
        pts = nrm = None
        if block.points is not None:
            pts = np.empty((block.points.shape[0], 3), self.coord)
        if block.normals is not None:
            nrm = np.empty(block.normals.shape, self._ndtype)
        block.state = (pts, nrm)
        return pts, nrm

    @property
    def _ndtype(self):
        return self.coord if not self._same else coord_type(self._src.arrays["normals"].dtype)

    def write(self, block: Block) -> None:
        pl = block.payload
        if isinstance(pl, tuple) and pl[0] == "copy":
            _, info, z = pl
            self._close_member()
            with zip_errors(f"{self._src.path!r} member {info.filename!r}"), z.open(info) as r, \
                    self._z.open(_clone(info), "w", force_zip64=True) as w:  # fmt: skip
                shutil.copyfileobj(r, w, 1 << 20)
        elif isinstance(pl, tuple) and pl[0] == "start":
            self._start(*pl[1:])
        elif self._rec is not None:
            self._w.write(RecordTargets.finish(block).data)
        else:
            pts, nrm = block.state
            if pts is not None:
                self._w.write(pts.data)
            if nrm is not None:
                (self._w if self._same else self._spool).write(nrm.data)

    def _start(self, info, name, a) -> None:
        self._rec = None
        if a.dtype.names:
            dt = native(a.dtype)
            out = record_out_dtype(dt, POSITION, self._src.rec_nrm, self.coord)
            self._rec = RecordTargets(dt, out, POSITION, self._src.rec_nrm)
            dtype = out
        else:
            dtype = self.coord if name == self._src.key else coord_type(a.dtype)
        self._open(name, a.shape, dtype, info.compress_type, info.date_time)

    def _close_member(self) -> None:
        if self._w is not None:
            self._w.close()
            self._w = None

    def close(self) -> None:
        try:
            if self._spool is not None:
                self._open("normals", (self._src.count, 3), self.coord, zipfile.ZIP_STORED)
                self._spool.seek(0)
                shutil.copyfileobj(self._spool, self._w, 1 << 20)
            self._close_member()
            self._z.close()
        finally:
            if self._spool is not None:
                self._spool.close()
                os.remove(self._spool_path)
                self._spool = None


def _clone(info: zipfile.ZipInfo) -> zipfile.ZipInfo:
    z = zipfile.ZipInfo(info.filename, date_time=info.date_time)
    z.compress_type = info.compress_type
    z.external_attr = info.external_attr
    z.comment = info.comment
    return z


def load_points(path: str) -> np.ndarray:
    """All positions of a .npy/.npz as one (n, 3) float array (in memory)."""
    cls = NpySource if path.lower().endswith(".npy") else NpzSource
    with cls(path) as src:
        out = np.empty((src.count, 3), src.coord_dtype)
        i = 0
        for p in src.point_chunks(1 << 20):
            out[i : i + p.shape[0]] = p
            i += p.shape[0]
    return out


__all__ = ["NpySource", "NpySink", "NpzSource", "NpzSink", "load_points", "F64"]

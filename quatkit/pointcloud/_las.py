"""LAS/LAZ through the optional ``laspy`` package (``pip install quatkit[las]``).

Every point record field, VLR and EVLR is kept. Coordinates are stored as scaled int32, so
the output header gets a new offset (the centre of the transformed bounding box) and, if
the transformed range would not fit, a coarser scale; ``X, Y, Z`` are recomputed from the
float64 result, everything else in the record is copied bit for bit.
"""

from __future__ import annotations

import copy
import math
import os
import struct

import numpy as np

from ._base import F64, Block, Sink, Source

_I32 = 2**31 - 2


def _laspy():
    try:
        import laspy
    except ModuleNotFoundError:
        raise ModuleNotFoundError(
            "Reading and writing .las/.laz needs the optional 'laspy' package: "
            "pip install 'quatkit[las]'", name="laspy"
        ) from None
    return laspy


def _check_laz(path: str, laspy) -> None:
    if path.lower().endswith(".laz") and not laspy.LazBackend.detect_available():
        raise ModuleNotFoundError(
            "Reading and writing .laz needs a LAZ backend for laspy: pip install 'laspy[lazrs]'",
            name="lazrs",
        )


class LasSource(Source):
    family = "las"

    def __init__(self, path: str):
        laspy = _laspy()
        _check_laz(path, laspy)
        self.path = path
        check_layout(path)
        try:
            self._r = laspy.open(path)
        except Exception as exc:  # laspy raises its own exception types
            raise ValueError(f"{path!r} is not a readable LAS file: {exc}") from None
        h = self.header = self._r.header
        self.count = int(h.point_count)
        self.coord_dtype = F64
        self.extras = "LAS point records"

    def _chunks(self, chunk: int):
        self._r.close()
        self._r = _laspy().open(self.path)
        try:
            yield from self._r.chunk_iterator(chunk)
        except BaseException as exc:
            # lazrs reports corrupt compressed data as a Rust panic (a BaseException)
            if isinstance(exc, (ValueError, OSError)) or not (
                isinstance(exc, Exception) or type(exc).__name__ == "PanicException"
            ):
                raise
            raise ValueError(f"{self.path!r}: could not read the points: {exc}") from None

    def point_chunks(self, chunk: int):
        for rec in self._chunks(chunk):
            yield _xyz(rec)

    def blocks(self, chunk: int):
        for rec in self._chunks(chunk):
            yield Block(_xyz(rec), None, rec)

    def close(self) -> None:
        self._r.close()


_LASZIP = (b"laszip encoded", 22204)
# A LAZ chunk decompresses into one buffer: refuse chunks of more than this many bytes.
MAX_LAZ_CHUNK = 1 << 28


def _vlrs(path: str, raw: bytes, header_size: int, count: int, data_at: int) -> dict:
    """Walk the ``count`` VLRs between the header and the point data; they must fit."""
    found, pos = {}, header_size
    for i in range(count):
        if pos + 54 > data_at:
            raise ValueError(
                f"{path!r}: the header announces {count} VLRs, but VLR {i} would start at "
                f"byte {pos}, past the point data at {data_at}."
            )
        user = raw[pos + 2 : pos + 18].rstrip(b"\0")
        rid, length = struct.unpack_from("<HH", raw, pos + 18)
        if pos + 54 + length > data_at:
            raise ValueError(f"{path!r}: VLR {i} ({length} bytes) runs into the point data.")
        found[(user, rid)] = raw[pos + 54 : pos + 54 + length]
        pos += 54 + length
    return found


def check_layout(path: str) -> None:
    """Check a LAS/LAZ header against the bytes actually in the file, both ways (VLRs,
    point data, EVLRs), its scales and offsets, and for LAZ the chunk table and chunk
    size, before laspy reads anything: laspy loops over whatever VLR count the header
    claims, and lazrs allocates what a damaged chunk table claims. Fields as in the
    ASPRS LAS 1.4 specification, table 3."""
    size = os.path.getsize(path)
    with open(path, "rb") as f:
        raw = f.read(227)
        if len(raw) < 227 or raw[:4] != b"LASF":
            raise ValueError(f"{path!r} is not a LAS file (no 227-byte header starting 'LASF').")
        header_size, data_at, nvlr = struct.unpack_from("<HII", raw, 94)
        raw += f.read(max(0, min(data_at, size) - 227))  # header and VLRs: bounded by the file
    if not 227 <= header_size <= data_at <= size:
        raise ValueError(
            f"{path!r}: header size {header_size} and point data offset {data_at} do not fit "
            f"a {size}-byte file."
        )
    major, minor = raw[24], raw[25]
    if major != 1 or minor > 4:
        raise ValueError(f"{path!r}: LAS version {major}.{minor} is not one of 1.0 to 1.4.")
    rec = struct.unpack_from("<H", raw, 105)[0]
    count = struct.unpack_from("<I", raw, 107)[0]
    scales = np.array(struct.unpack_from("<3d", raw, 131))
    offsets = np.array(struct.unpack_from("<3d", raw, 155))
    if not (np.isfinite(scales).all() and (scales > 0).all() and np.isfinite(offsets).all()):
        raise ValueError(
            f"{path!r}: the header's scales {scales.tolist()} must be positive and finite and "
            f"its offsets {offsets.tolist()} finite."
        )
    end = size
    if minor >= 3 and header_size >= 235:
        wave = struct.unpack_from("<Q", raw, 227)[0]
        if data_at < wave < end:
            end = wave
    if minor >= 4 and header_size >= 375:
        first, nevlr, count64 = struct.unpack_from("<QIQ", raw, 235)
        count = count64 or count
        if nevlr:
            if not data_at <= first <= size:
                raise ValueError(f"{path!r}: the EVLRs would start at byte {first}, outside "
                                 "the file.")  # fmt: skip
            end = min(end, first)
    vlrs = _vlrs(path, raw, header_size, nvlr, data_at)
    if not path.lower().endswith(".laz"):
        have = end - data_at
        if count * rec != have:
            word = "only" if count * rec > have else "but"
            raise ValueError(
                f"Truncated or inconsistent LAS file {path!r}: the header claims {count} points "
                f"of {rec} bytes ({count * rec} bytes of data) {word} {have} bytes are there."
            )
        return
    laz = vlrs.get(_LASZIP)
    if laz is None or len(laz) < 34:
        raise ValueError(f"{path!r}: a .laz file needs its LASzip VLR; it has none.")
    chunk = struct.unpack_from("<I", laz, 12)[0]
    if chunk != 0xFFFFFFFF and (chunk < 1 or chunk * rec > MAX_LAZ_CHUNK):
        raise ValueError(f"{path!r}: LAZ chunk size {chunk} is out of range.")
    if end < data_at + 8:
        raise ValueError(f"{path!r}: the LAZ point data is truncated.")
    with open(path, "rb") as f:
        f.seek(data_at)
        table = struct.unpack("<q", f.read(8))[0]
        if not data_at + 8 <= table <= end - 8:
            raise ValueError(
                f"{path!r}: the LAZ chunk table offset {table} is outside the point data "
                f"(bytes {data_at + 8} to {end})."
            )
        f.seek(table)
        version, nchunks = struct.unpack("<II", f.read(8))
    if version != 0 or nchunks > max(count, 1) or nchunks > table - data_at - 8:
        raise ValueError(
            f"{path!r}: the LAZ chunk table (version {version}, {nchunks} chunks) does not fit "
            f"{count} points in {table - data_at - 8} bytes."
        )


def _xyz(rec) -> np.ndarray:
    return np.column_stack([np.asarray(rec.x), np.asarray(rec.y), np.asarray(rec.z)])


def scaling(lo: np.ndarray, hi: np.ndarray, scales: np.ndarray):
    """Offsets at the centre of ``[lo, hi]`` and scales (kept unless the range would
    overflow int32, then multiplied by 10 until it fits)."""
    offsets = np.floor((lo + hi) / 2.0)
    scales = np.array(scales, F64)
    for j in range(3):
        span = max(abs(hi[j] - offsets[j]), abs(lo[j] - offsets[j]))
        while span / scales[j] > _I32:
            scales[j] *= 10.0
    return offsets, scales


class LasSink(Sink):
    def __init__(self, path: str, src: Source, plan, laz: bool):
        laspy = _laspy()
        if laz:
            _check_laz(".laz", laspy)
        if not isinstance(src, LasSource):
            raise ValueError("A .las/.laz output needs a .las/.laz input (its point records).")
        self.src = src
        h = copy.deepcopy(src.header)
        lo, hi = np.asarray(src.header.mins, F64), np.asarray(src.header.maxs, F64)
        corners = np.array([[(lo, hi)[(i >> j) & 1][j] for j in range(3)] for i in range(8)])
        moved = np.empty_like(corners)
        plan.points(corners, moved, parallel=False)
        self.in_lo, self.in_hi = lo, hi
        self.offsets, self.scales = scaling(moved.min(axis=0), moved.max(axis=0), h.scales)
        h.offsets, h.scales = self.offsets, self.scales
        try:
            self._w = laspy.open(path, mode="w", header=h, do_compress=laz)
        except laspy.errors.LaspyException as exc:  # e.g. LAS 1.0, which laspy reads only
            raise ValueError(
                f"{src.path!r}: cannot write a LAS {h.version} file like it "
                f"({type(exc).__name__}: {exc})."
            ) from None
        self._laspy = laspy

    def targets(self, block: Block):
        p = block.points
        tol = 0.5 * np.asarray(self.src.header.scales)
        if ((p < self.in_lo - tol) | (p > self.in_hi + tol)).any():
            raise ValueError(
                f"{self.src.path!r}: some points lie outside the bounding box in the LAS "
                "header, so the header is inconsistent; refusing to guess new scales."
            )
        block.state = np.empty(p.shape, F64)
        return block.state, None

    def write(self, block: Block) -> None:
        rec = block.payload
        arr = rec.array.copy()
        for j, name in enumerate("XYZ"):
            v = np.round((block.state[:, j] - self.offsets[j]) / self.scales[j])
            if v.size and (np.abs(v).max() > _I32 or not math.isfinite(v.max())):
                raise ValueError("Transformed coordinates do not fit the LAS int32 range.")
            arr[name] = v.astype(np.int32)
        self._w.write_points(self._laspy.PackedPointRecord(arr, rec.point_format))

    def close(self) -> None:
        try:
            if self.src._r.evlrs:
                self._w.write_evlrs(self.src._r.evlrs)
        except AttributeError:
            pass
        self._w.close()

"""PLY data: ASCII, binary little and big endian, read and written chunk by chunk.

Own implementation on NumPy structured dtypes (plyfile, the common Python reader, is
GPL-licensed; this package is MIT). Every vertex property is kept: ``x, y, z`` and the
normals ``nx, ny, nz`` are transformed, everything else is passed through unchanged;
every other element (faces, edges, ...) and every comment and obj_info line is written
back. A list element is held as *runs*: consecutive rows with the same list lengths,
each a record array with one fixed-size sub-array per list.
"""

from __future__ import annotations

import os

import numpy as np

from ._base import (
    POSITION,
    Block,
    RecordTargets,
    Sink,
    Source,
    coord_type,
    native,
    normal_names,
    record_out_dtype,
    with_order,
    xyz,
)
from ._files import need_bytes, preallocate, read_exact
from ._ply_header import TYPES, Element, Prop, header_bytes, min_data_bytes, read_header
from ._text import MAX_LINES

RUN_BYTES = 1 << 22
_COUNT = "#count"


def _run_dtype(elem: Element, counts: list[int], order: str) -> np.dtype:
    fields, it = [], iter(counts)
    for p in elem.props:
        if p.count_type:
            fields.append((p.name + _COUNT, order + TYPES[p.count_type]))
            fields.append((p.name, order + p.code, (next(it),)))
        else:
            fields.append((p.name, order + p.code))
    return np.dtype(fields)


class _Data:
    """Sequential reader of the data section; counts lines for ASCII messages."""

    def __init__(self, f, h, path: str):
        self.f, self.h, self.path = f, h, path
        self.line = h.lines
        self.order = h.order
        self.size = os.fstat(f.fileno()).st_size

    def check_end(self) -> None:
        """Refuse data left over after the last element (only blank space may follow an
        ASCII body), read in bounded pieces."""
        at = self.f.tell()
        while True:
            piece = self.f.read(1 << 16)
            if not piece:
                return
            if self.order is not None or piece.strip():
                raise ValueError(
                    f"{self.path!r}: {self.size - at} bytes are left after the last element "
                    f"({', '.join(f'{e.count} {e.name}' for e in self.h.elements)}); the "
                    "element counts in the header do not match the data."
                )

    def chunks(self, elem: Element, chunk: int):
        """Yield ``(records_or_runs, raw)`` for ``elem``; raw is the ASCII lines or None."""
        left = elem.count
        while left:
            k = min(chunk, left)
            if self.order is None:
                k = min(k, MAX_LINES)
                yield self._ascii(elem, k)
            elif elem.has_lists:
                yield self._binary_runs(elem, k), None
            else:
                buf = np.empty(k, elem.record_dtype(self.order))
                read_exact(self.f, buf, f"{self.path!r} element {elem.name!r}")
                yield buf, None
            left -= k

    def skip(self, elem: Element, chunk: int) -> None:
        if self.order is not None and not elem.has_lists:
            self.f.seek(elem.count * elem.record_dtype("<").itemsize, os.SEEK_CUR)
            return
        for _ in self.chunks(elem, chunk):
            pass

    def _binary_runs(self, elem: Element, k: int) -> list[np.ndarray]:
        runs, f = [], self.f
        while k:
            start = f.tell()
            counts = self._peek(elem)
            f.seek(start)
            dt = _run_dtype(elem, counts, self.order)
            m = min(k, max(1, RUN_BYTES // max(dt.itemsize, 1)))
            buf = np.empty(m, dt)
            got = f.readinto(memoryview(buf).cast("B")) // dt.itemsize if dt.itemsize else m
            buf = buf[:got]
            same = np.ones(got, bool)
            for p, c in zip((p for p in elem.props if p.count_type), counts):
                same &= buf[p.name + _COUNT] == c
            j = got if same.all() else int(np.argmin(same))
            runs.append(buf[:j])
            f.seek(start + j * dt.itemsize)
            k -= j
        return runs

    def _peek(self, elem: Element) -> list[int]:
        counts = []
        for p in elem.props:
            if p.count_type:
                ct = np.dtype(self.order + TYPES[p.count_type])
                c = int(np.frombuffer(self._take(ct.itemsize, elem), ct)[0])
                if c < 0:
                    raise ValueError(
                        f"{self.path!r}: negative list length {c} in {elem.name!r}.{p.name}."
                    )
                counts.append(c)
                self._take(c * np.dtype(p.code).itemsize, elem)
            else:
                self._take(np.dtype(p.code).itemsize, elem)
        return counts

    def _take(self, n: int, elem: Element) -> bytes:
        if n > self.size - self.f.tell():  # checked before reading: n comes from the file
            raise ValueError(f"Truncated {self.path!r}: element {elem.name!r} ends early.")
        b = self.f.read(n)
        if len(b) < n:
            raise ValueError(f"Truncated {self.path!r}: element {elem.name!r} ends early.")
        return b

    def _ascii(self, elem: Element, k: int):
        rows, lines = [], []
        while len(rows) < k:
            raw = self.f.readline()
            self.line += 1
            if not raw:
                raise ValueError(
                    f"Truncated {self.path!r}: element {elem.name!r} needs {elem.count} "
                    f"lines, the file ends at line {self.line - 1}."
                )
            s = raw.decode("ascii", "replace").strip()
            if s:
                rows.append((self.line, s.split()))
                lines.append(s)
        if not elem.has_lists:
            return _ascii_records(self.path, elem, rows), lines
        return _ascii_runs(self.path, elem, rows), lines


def _convert(path, elem, prop_name, code, toks, rows):
    """ASCII tokens to values of type ``code``; errors name the line and property."""
    t = np.dtype(code)
    arr = np.asarray(toks, dtype=np.str_)
    try:
        if t.kind == "f":
            v = arr.astype(np.float64)
        else:
            v = arr.astype(np.int64)
    except (ValueError, OverflowError):
        for i, tok in enumerate(toks):
            try:
                float(tok) if t.kind == "f" else int(tok)
            except ValueError:
                raise ValueError(
                    f"{path!r} line {rows[i][0]}: could not read {tok!r} as "
                    f"{TYPES_INV[code]} ({elem.name}.{prop_name})."
                ) from None
        raise ValueError(
            f"{path!r}: a value of {elem.name}.{prop_name} is out of range for {TYPES_INV[code]}."
        ) from None
    if t.kind == "f":
        with np.errstate(over="ignore"):
            out = v.astype(t)
        big = np.isfinite(v) & ~np.isfinite(out)  # e.g. 1e305 as a float: refused, not inf
        if big.any():
            i = int(np.argmax(big))
            raise ValueError(
                f"{path!r} line {rows[i][0]}: {toks[i]} is out of range for "
                f"{TYPES_INV[code]} ({elem.name}.{prop_name})."
            )
        return out
    info = np.iinfo(t)
    bad = (v < info.min) | (v > info.max)
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(
            f"{path!r} line {rows[i][0]}: {toks[i]} is out of range for "
            f"{TYPES_INV[code]} ({elem.name}.{prop_name})."
        )
    return v.astype(t)


TYPES_INV = {v: k for k, v in TYPES.items() if k.isalpha() and not k[-1].isdigit()}


def _ascii_records(path, elem: Element, rows) -> np.ndarray:
    n = len(elem.props)
    for no, toks in rows:
        if len(toks) != n:
            raise ValueError(
                f"{path!r} line {no}: expected {n} values for element {elem.name!r}, "
                f"got {len(toks)}."
            )
    out = np.empty(len(rows), native(elem.record_dtype("=")))
    for j, p in enumerate(elem.props):
        out[p.name] = _convert(path, elem, p.name, p.code, [t[j] for _, t in rows], rows)
    return out


def _ascii_runs(path, elem: Element, rows) -> list[np.ndarray]:
    """Group rows by list lengths into runs; each run is a native record array."""
    parsed = []
    for no, toks in rows:
        i, counts, cols = 0, [], []
        try:
            for p in elem.props:
                if p.count_type:
                    c = int(toks[i])
                    if not 0 <= c <= np.iinfo(TYPES[p.count_type]).max:
                        raise ValueError
                    counts.append(c)
                    cols.append(toks[i + 1 : i + 1 + c])
                    if len(cols[-1]) != c:
                        raise IndexError
                    i += 1 + c
                else:
                    cols.append(toks[i])
                    i += 1
        except (ValueError, IndexError):
            raise ValueError(
                f"{path!r} line {no}: malformed row for element {elem.name!r}."
            ) from None
        if i != len(toks):
            raise ValueError(f"{path!r} line {no}: extra values for element {elem.name!r}.")
        parsed.append((no, tuple(counts), cols))
    runs, i = [], 0
    while i < len(parsed):
        j = i
        while j < len(parsed) and parsed[j][1] == parsed[i][1]:
            j += 1
        group = parsed[i:j]
        dt = _run_dtype(elem, list(parsed[i][1]), "=")
        run = np.empty(len(group), dt)
        sub = [(no, None) for no, _, _ in group]
        for k, p in enumerate(elem.props):
            vals = [g[2][k] for g in group]
            if p.count_type:
                run[p.name + _COUNT] = len(vals[0])
                flat = [v for row in vals for v in row]
                rows_k = [r for r in sub for _ in range(len(vals[0]))]
                run[p.name] = _convert(path, elem, p.name, p.code, flat, rows_k).reshape(
                    len(group), -1
                )
            else:
                run[p.name] = _convert(path, elem, p.name, p.code, vals, sub)
        runs.append(run)
        i = j
    return runs


def _fmt_column(col: np.ndarray) -> list[str]:
    if col.dtype.kind == "f":
        if col.dtype.itemsize == 4:
            return [str(v) for v in col.astype(np.float32)]
        return [repr(v) for v in col.astype(np.float64).tolist()]
    return [str(v) for v in col.tolist()]


def ascii_lines(arr: np.ndarray, elem: Element) -> list[str]:
    """One text line per record (a record array or a run)."""
    cols = []
    for p in elem.props:
        if p.count_type:
            vals = arr[p.name]
            cols.append([str(vals.shape[1])] * len(arr))
            parts = [_fmt_column(vals[:, j]) for j in range(vals.shape[1])]
            cols.append([" ".join(t) for t in zip(*parts)] if parts else [""] * len(arr))
        else:
            cols.append(_fmt_column(arr[p.name]))
    return [" ".join(t for t in row if t) for row in zip(*cols)]


class PlySource(Source):
    family = "ply"

    def __init__(self, path: str):
        self.path = path
        self._f = open(path, "rb")
        try:
            self._setup()
        except BaseException:
            self._f.close()
            raise

    def _setup(self) -> None:
        h = self.header = read_header(self._f, self.path)
        self.encoding = h.encoding
        need_bytes(
            f"PLY file {self.path!r}",
            ", ".join(f"{e.count} {e.name}" for e in h.elements),
            min_data_bytes(h),
            os.path.getsize(self.path) - h.data_offset,
        )
        empty = next((e for e in h.elements if e.count and not e.props), None)
        if empty is not None:
            raise ValueError(
                f"{self.path!r}: element {empty.name!r} has no properties but a count of "
                f"{empty.count}."
            )
        rest = os.path.getsize(self.path) - h.data_offset
        if h.order is not None and not any(e.has_lists for e in h.elements) and (
            min_data_bytes(h) != rest
        ):  # binary scalar elements have one exact size
            raise ValueError(
                f"Inconsistent PLY file {self.path!r}: the header's elements "
                f"({', '.join(f'{e.count} {e.name}' for e in h.elements)}) take "
                f"{min_data_bytes(h)} bytes, but {rest} bytes follow it."
            )
        v = self.vertex = h.element("vertex")
        if v is None:
            raise ValueError(f"{self.path!r} has no 'vertex' element.")
        if v.has_lists:
            raise ValueError(f"{self.path!r}: list properties in 'vertex' are not supported.")
        names = [p.name for p in v.props]
        missing = [n for n in POSITION if n not in names]
        if missing:
            raise ValueError(f"{self.path!r}: the vertex element has no {', '.join(missing)}.")
        self.count = v.count
        self.nrm = normal_names(names)
        self.has_normals = self.nrm is not None
        self.vdtype = native(v.record_dtype("="))
        self.coord_dtype = coord_type(self.vdtype.fields["x"][0])
        used = set(POSITION) | set(self.nrm or ())
        if set(names) - used or len(h.elements) > 1:
            self.extras = "vertex properties or elements"

    def _walk(self, chunk: int, stop_after_vertex: bool):
        self._f.seek(self.header.data_offset)
        data = _Data(self._f, self.header, self.path)
        for elem in self.header.elements:
            if elem is self.vertex:
                for rec, lines in data.chunks(elem, chunk):
                    if not rec.dtype.isnative:
                        rec = rec.astype(self.vdtype)
                    yield elem, rec, lines
                if stop_after_vertex:
                    return
            elif stop_after_vertex:
                data.skip(elem, chunk)
            else:
                for recs, lines in data.chunks(elem, chunk):
                    yield elem, recs, lines
        if not stop_after_vertex:
            data.check_end()

    def point_chunks(self, chunk: int):
        for _, rec, _ in self._walk(chunk, True):
            yield xyz(rec, POSITION)

    def blocks(self, chunk: int):
        for elem, recs, lines in self._walk(chunk, False):
            if elem is self.vertex:
                nrm = xyz(recs, self.nrm) if self.nrm else None
                yield Block(xyz(recs, POSITION), nrm, ("vertex", recs))
            else:
                yield Block(None, None, ("elem", elem, recs, lines))

    def close(self) -> None:
        self._f.close()


class PlySink(Sink):
    overlap = True

    def __init__(self, path: str, src: Source, coord: np.dtype, encoding: str | None = None):
        self._f = open(path, "wb")
        ftype = "float" if coord.itemsize == 4 else "double"
        if isinstance(src, PlySource):
            h = src.header
            self.encoding = encoding or h.encoding
            self.vertex, self.nrm = src.vertex, src.nrm
            out = record_out_dtype(src.vdtype, POSITION, src.nrm, coord)
            self._t = RecordTargets(src.vdtype, out, POSITION, src.nrm)
            retype = {("vertex", n): ftype for n in POSITION}
            for n in src.nrm or ():
                if out.fields[n][0] != src.vdtype.fields[n][0]:
                    retype[("vertex", n)] = "double"
            self._f.write(header_bytes(h.items, self.encoding, h.version, retype))
            self._same_encoding = self.encoding == h.encoding
            rest = os.path.getsize(src.path) - h.data_offset  # binary in and out: near exact
            grow = src.count * (out.itemsize - src.vdtype.itemsize)
            if h.order is not None and self.encoding != "ascii":
                preallocate(self._f, self._f.tell() + rest + grow)
        else:
            self.encoding = encoding or "binary_little_endian"
            self.nrm = ("nx", "ny", "nz") if src.has_normals else None
            names = POSITION + (self.nrm or ())
            self.vertex = Element("vertex", src.count, [Prop(n, ftype) for n in names])
            out = self.vertex.record_dtype("=")
            self._t = RecordTargets(out, out, POSITION, self.nrm)
            self._f.write(header_bytes([("element", self.vertex)], self.encoding))
            self._same_encoding = False
            if self.encoding != "ascii":
                preallocate(self._f, self._f.tell() + src.count * out.itemsize)
        self.order = {"ascii": None, "binary_little_endian": "<"}.get(self.encoding, ">")

    def targets(self, block: Block):
        rec = block.payload[1] if isinstance(block.payload, tuple) else None
        if rec is None or rec.dtype.names is None:
            rec = np.empty(block.points.shape[0], self._t.out_dtype)
        return self._t.targets(rec, block)

    def write(self, block: Block) -> None:
        pl = block.payload
        if isinstance(pl, tuple) and pl[0] == "elem":
            _, elem, recs, lines = pl
            if self.order is None:
                if lines is not None:
                    self._f.write(("\n".join(lines) + "\n").encode("ascii"))
                    return
                runs = recs if isinstance(recs, list) else [recs]
                out = [ln for r in runs for ln in ascii_lines(r, elem)]
                self._f.write(("\n".join(out) + "\n").encode("ascii") if out else b"")
                return
            for r in recs if isinstance(recs, list) else [recs]:
                self._f.write(_encode(r, self.order))
            return
        out = self._t.finish(block)
        if self.order is None:
            self._f.write(("\n".join(ascii_lines(out, self.vertex)) + "\n").encode("ascii"))
        else:
            self._f.write(_encode(out, self.order))

    def close(self) -> None:
        try:
            self._f.truncate()  # to what was written, whatever was reserved
        finally:
            self._f.close()


def _encode(arr: np.ndarray, order: str):
    target = with_order(arr.dtype, order)
    return (arr if arr.dtype == target else arr.astype(target)).data

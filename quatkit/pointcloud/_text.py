"""Text point clouds (.csv, .xyz, .txt): one point per line, comma or whitespace separated.

An optional header line names the columns (it is a header when none of its first three
fields is a number); columns named ``x, y, z`` are the position (else the first three) and
``nx, ny, nz`` the normals (normals are never guessed without a header). Lines starting
with ``#`` or ``//`` and blank lines are kept where they are; every other column is
passed through as the very same text. The delimiter is the first data line's (a comma if
it has one, else whitespace).
"""

from __future__ import annotations

import itertools
import os

import numpy as np

from ._base import F64, Block, Sink, Source, normal_names

_COMMENT = ("#", "//")
# Lines held at once: a parsed line costs some hundred bytes of Python objects, so text
# goes in pieces of at most this many lines whatever the chunk size.
MAX_LINES = 1 << 16


def _is_number(tok: str) -> bool:
    try:
        float(tok)
    except ValueError:
        return False
    return True


def _split(line: str, comma: bool) -> list[str]:
    return [t.strip() for t in line.split(",")] if comma else line.split()


class TextSource(Source):
    family = "text"

    def __init__(self, path: str):
        self.path = path
        if os.path.getsize(path) == 0:
            raise ValueError(f"{path!r} is empty (no header, no points).")
        self._f = open(path, encoding="utf-8", newline=None)
        try:
            self._sniff()
        except UnicodeDecodeError as exc:
            self._f.close()
            raise ValueError(f"{path!r} is not UTF-8 text: {exc}") from None
        except BaseException:
            self._f.close()
            raise

    def _sniff(self) -> None:
        self.header = None
        self.comma = False
        self.pos = (0, 1, 2)
        self.nrm = None
        self.ncols = 3
        for line in self._f:
            s = line.strip()
            if not s or s.startswith(_COMMENT):
                continue
            self.comma = "," in s
            toks = _split(s, self.comma)
            if self.header is None and not any(_is_number(t) for t in toks[:3]):
                self.header = toks
                names = [t.strip("\"'").lower() for t in toks]
                if all(n in names for n in ("x", "y", "z")):
                    self.pos = tuple(names.index(n) for n in ("x", "y", "z"))
                group = normal_names(names)
                if group:
                    self.nrm = tuple(names.index(n) for n in group)
                continue
            self.ncols = len(toks)
            break
        self._f.seek(0)
        self.need = max(self.pos + (self.nrm or ())) + 1
        self.has_normals = self.nrm is not None
        self.coord_dtype = F64
        self.count = None  # unknown until read
        self.strict = False  # set when the sink can hold only x, y, z (and normals)
        used = 3 + (3 if self.nrm else 0)
        if self.ncols > used or (self.header and len(self.header) > used):
            self.extras = "columns beyond the coordinates"

    def _lines(self):
        """(line number, kind, text-or-tokens) for every line: kind 'keep' or 'data'."""
        self._f.seek(0)
        header_seen = self.header is None
        for no, line in enumerate(self._f, 1):
            s = line.rstrip("\r\n")
            t = s.strip()
            if not t or t.startswith(_COMMENT):
                yield no, "keep", s
            elif not header_seen:
                header_seen = True
                yield no, "head", _split(t, self.comma)
            else:
                yield no, "data", _split(t, self.comma)

    def _parse(self, rows, cols) -> np.ndarray:
        """Columns ``cols`` of the token rows as float64 (n, 3); errors name the line."""
        try:
            arr = np.array([[toks[c] for c in cols] for _, toks in rows], dtype=np.str_)
            if arr.size == 0:
                return np.empty((0, 3))
            return arr.astype(F64)
        except (IndexError, ValueError):
            for no, toks in rows:
                if len(toks) < self.need:
                    raise ValueError(
                        f"{self.path!r} line {no}: expected at least {self.need} columns, "
                        f"got {len(toks)}."
                    ) from None
                for c in cols:
                    if not _is_number(toks[c]):
                        raise ValueError(
                            f"{self.path!r} line {no}: could not read {toks[c]!r} as a number "
                            f"(column {c + 1})."
                        ) from None
            raise

    def blocks(self, chunk: int):
        chunk = min(chunk, MAX_LINES)
        lines = self._lines()
        total = 0
        while True:
            part = list(itertools.islice(lines, chunk))
            if not part:
                break
            rows = [(no, toks) for no, kind, toks in part if kind == "data"]
            if self.strict:
                for no, toks in rows:
                    if len(toks) > self.need:
                        raise ValueError(
                            f"{self.path!r} line {no} has {len(toks)} columns; only "
                            f"{self.need} fit the output format (use a text output)."
                        )
            pts = self._parse(rows, self.pos)
            nrm = self._parse(rows, self.nrm) if self.nrm else None
            total += len(rows)
            yield Block(pts, nrm, part)
        self.count = total

    def count_points(self) -> int:
        n = sum(1 for _, kind, _ in self._lines() if kind == "data")
        self.count = n
        return n

    def close(self) -> None:
        self._f.close()


def format_values(a: np.ndarray) -> list[list[str]]:
    """Shortest round-trip text for each value (float32 as float32, NaN as 'nan')."""
    if a.dtype == np.float32:
        return [[str(v) for v in row] for row in a]
    return [[repr(v) for v in row] for row in a.tolist()]


class TextSink(Sink):
    def __init__(self, path: str, src: Source, coord: np.dtype, comma: bool):
        self._f = open(path, "w", encoding="utf-8", newline="\n")
        self.coord = coord
        self._same = isinstance(src, TextSource)
        if self._same:
            self.sep = "," if src.comma else " "
            if comma and not src.comma:
                self.sep = ","
            self.pos, self.nrm = src.pos, src.nrm
        else:
            self.sep = "," if comma else " "
            self.pos, self.nrm = (0, 1, 2), ((3, 4, 5) if src.has_normals else None)
            names = ["x", "y", "z"] + (["nx", "ny", "nz"] if src.has_normals else [])
            if comma or src.has_normals:
                self._f.write(self.sep.join(names) + "\n")

    def targets(self, block: Block):
        pts = np.empty(block.points.shape, self.coord)
        nrm = None if block.normals is None else np.empty(block.normals.shape, self.coord)
        block.state = (pts, nrm)
        return pts, nrm

    def write(self, block: Block) -> None:
        pts, nrm = block.state
        pts = format_values(pts)
        nrm = format_values(nrm) if nrm is not None else None
        out = []
        if not self._same:
            for i, p in enumerate(pts):
                out.append(self.sep.join(p + nrm[i] if nrm else p))
        else:
            i = 0
            for _, kind, item in block.payload:
                if kind == "keep":
                    out.append(item)
                    continue
                if kind == "head":
                    out.append(self.sep.join(item))
                    continue
                toks = list(item)
                for j, c in enumerate(self.pos):
                    toks[c] = pts[i][j]
                if nrm:
                    for j, c in enumerate(self.nrm):
                        toks[c] = nrm[i][j]
                out.append(self.sep.join(toks))
                i += 1
        if out:
            self._f.write("\n".join(out) + "\n")

    def close(self) -> None:
        self._f.close()

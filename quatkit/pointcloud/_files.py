"""File plumbing shared by the formats: format names, safe output, size checks."""

from __future__ import annotations

import ctypes
import errno
import os
import sys
import time

from .._files import atomic_path

FORMATS = {
    ".npy": "npy",
    ".npz": "npz",
    ".csv": "text",
    ".xyz": "text",
    ".txt": "text",
    ".ply": "ply",
    ".las": "las",
    ".laz": "las",
}


def format_of(path: str, role: str) -> str:
    ext = os.path.splitext(str(path))[1].lower()
    fmt = FORMATS.get(ext)
    if fmt is None:
        known = ", ".join(FORMATS)
        raise ValueError(
            f"Cannot tell the format of the {role} file {str(path)!r} from its extension "
            f"{ext or '(none)'!r}; expected one of {known}."
        )
    return fmt


def check_paths(src: str, dst: str, force: bool) -> None:
    """Refuse a missing input, an output that is the input, an output that exists."""
    if not os.path.exists(src):
        raise FileNotFoundError(f"Input file {src!r} does not exist.")
    if not os.path.isfile(src):
        raise ValueError(f"Input {src!r} is not a regular file.")
    if os.path.realpath(src) == os.path.realpath(dst) or (
        os.path.exists(dst) and os.path.samefile(src, dst)
    ):
        raise ValueError(f"Output {dst!r} is the input file; write to another path.")
    if os.path.isdir(dst):
        raise ValueError(f"Output {dst!r} is a directory; give a file name.")
    if os.path.exists(dst) and not force:
        raise FileExistsError(
            f"Output file {dst!r} already exists; pass force=True (--force) to overwrite it."
        )
    parent = os.path.dirname(os.path.abspath(dst))
    if not os.path.isdir(parent):
        raise FileNotFoundError(f"Output folder {parent!r} does not exist.")


def atomic_output(path: str, force: bool):
    """A temporary path in the output's folder that becomes ``path`` on success
    (:func:`quatkit._files.atomic_path`); without ``force`` a file that appeared under
    ``path`` meanwhile is not replaced."""
    return atomic_path(path, overwrite=force)


def preallocate(f, nbytes: int) -> None:
    """Reserve ``nbytes`` of disk for the file ``f`` before writing it sequentially.

    Linux ``fallocate(2)``: writes then go to allocated blocks (measured here: writing a
    2.4 GB file through ``write`` took about half the time), and a full disk is reported
    before any work is done. Elsewhere, or where the file system cannot, nothing happens
    (glibc's ``posix_fallocate`` would instead write zeros over the whole length).
    The caller truncates the file to what it wrote.
    """
    if nbytes <= 0 or not sys.platform.startswith("linux"):
        return
    try:
        fn = ctypes.CDLL(None, use_errno=True).fallocate
    except (OSError, AttributeError):
        return
    fn.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_longlong, ctypes.c_longlong]
    f.flush()
    if fn(f.fileno(), 0, 0, nbytes) != 0 and ctypes.get_errno() in (errno.ENOSPC, errno.EDQUOT):
        raise OSError(
            ctypes.get_errno(), f"Not enough disk space for the output ({nbytes} bytes)"
        )


def need_bytes(what: str, claimed: str, need: int, have: int) -> None:
    """Refuse a header that promises more data than the file holds (before allocating)."""
    if need > have:
        raise ValueError(
            f"Truncated or inconsistent {what}: the header claims {claimed} "
            f"({need} bytes of data) but only {have} bytes follow it."
        )


def read_exact(f, buf, what: str) -> None:
    """Fill ``buf`` (a writable buffer) from ``f`` or raise for a truncated file."""
    view = memoryview(buf).cast("B")
    got = 0
    while got < len(view):
        k = f.readinto(view[got:])
        if not k:
            raise ValueError(
                f"Truncated {what}: expected {len(view)} more bytes, the file ends after {got}."
            )
        got += k


class Progress:
    """A one-line progress bar on stdout, drawn only when stdout is a terminal."""

    def __init__(self, total: int | None, enabled: bool | None = None, label: str = "points"):
        self.total = None if total is None else max(int(total), 1)
        self.enabled = sys.stdout.isatty() if enabled is None else enabled
        self.label = label
        self.done = 0
        self._last = 0.0
        self._start = time.perf_counter()

    def advance(self, k: int) -> None:
        self.done += k
        if not self.enabled:
            return
        now = time.perf_counter()
        if now - self._last < 0.1 and (self.total is None or self.done < self.total):
            return
        self._last = now
        rate = self.done / max(now - self._start, 1e-9)
        if self.total is None:  # unknown total (text input): a count, no bar
            sys.stdout.write(f"\r{self.done:,} {self.label}  {rate / 1e6:.1f} M/s")
        else:
            frac = min(self.done / self.total, 1.0)
            bar = "#" * int(30 * frac)
            sys.stdout.write(
                f"\r[{bar:<30}] {100 * frac:5.1f}%  {self.done:,}/{self.total:,} {self.label}"
                f"  {rate / 1e6:.1f} M/s"
            )
        sys.stdout.flush()

    def close(self) -> None:
        if self.enabled and self._last:
            sys.stdout.write("\r" + " " * 79 + "\r")
            sys.stdout.flush()

"""File plumbing shared by the clip formats: errors that name the file; files are
written through :func:`quatkit._files.atomic_open`."""

from __future__ import annotations

import contextlib
import os

from .._files import atomic_open

__all__ = ["ClipFileError", "reading", "atomic_open", "file_size"]


class ClipFileError(ValueError):
    """A malformed, truncated or inconsistent clip file. The message starts with the
    file name (and the line or object where the problem is)."""


def _prefix(path) -> str:
    return os.fspath(path)


def error(path, msg: str, line: int | None = None) -> ClipFileError:
    where = _prefix(path) + (f": line {line}" if line is not None else "")
    return ClipFileError(f"{where}: {msg}")


@contextlib.contextmanager
def reading(path, where: str = ""):
    """Turn a ValueError raised while building a clip into one that names the file (and
    ``where`` inside it)."""
    try:
        yield
    except ClipFileError:
        raise
    except (ValueError, TypeError) as exc:
        loc = _prefix(path) + (f": {where}" if where else "")
        raise ClipFileError(f"{loc}: {exc}") from None


def file_size(path) -> int:
    return os.stat(path).st_size

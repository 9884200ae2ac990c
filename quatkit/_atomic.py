"""The one way quatkit writes a file: into a temporary file in the destination's
folder, moved into place by one ``os.replace`` when the writing succeeded and removed
when it did not, so that no partial output is ever visible under the destination's name.
The result gets the permissions of a plain ``open(path, "w")`` under the user's umask."""

from __future__ import annotations

import contextlib
import os
import tempfile

__all__ = ["atomic_path", "atomic_open"]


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

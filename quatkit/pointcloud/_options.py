"""Option values shared by the library and ``quatkit rotate``. Imports nothing, so the
command's parser (and its ``--help``) is built without NumPy or numba."""

from __future__ import annotations

# Points per chunk when streaming: 24 MiB of float64 coordinates, large enough for the
# parallel kernel and sequential I/O to run at full speed, small next to any RAM.
DEFAULT_CHUNK = 1 << 20

# Encodings a PLY output can be written in.
PLY_FORMATS = ("ascii", "binary_little_endian", "binary_big_endian")

"""``quatkit rotate INPUT -o OUTPUT``: rotate (and translate) a point-cloud file."""

from __future__ import annotations

import re
import sys
import types
from typing import TYPE_CHECKING

from ..cli import CLIError
from ._options import DEFAULT_CHUNK, PLY_FORMATS

if TYPE_CHECKING:
    import numpy as np

DESCRIPTION = """\
Rotate (and optionally translate) every point of a point-cloud file, in chunks, so files
larger than memory work. Formats by extension: .npy .npz .csv .xyz .txt .ply .las .laz.
Normals (nx, ny, nz) are rotated; every other property, element and comment is kept.
Exactly one rotation is required. Values are comma-separated; a value starting with '-'
may also be written as --flag=VALUE.
"""

EPILOG = """\
example (the sample cloud shipped with quatkit):
  quatkit rotate "$(python -c 'import quatkit.pointcloud as p; print(p.sample_path())')" \\
      -o turned.ply --axis-angle 0,0,1,90 --degrees --about centroid
"""


def _one_line_error(self, message: str):
    self.exit(2, f"quatkit rotate: error: {message} (see 'quatkit rotate --help')\n")


def register(sub) -> None:
    p = sub.add_parser(
        "rotate",
        help="rotate (and translate) a point-cloud file of any size",
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=__import__("argparse").RawDescriptionHelpFormatter,
    )
    # Comma lists such as "-1,0,0" are values, not options.
    p._negative_number_matcher = re.compile(r"^-(\d|\.\d)")
    p.error = types.MethodType(_one_line_error, p)
    p.add_argument("input", metavar="INPUT", help="point-cloud file to read (never modified)")
    p.add_argument("-o", "--output", required=True, metavar="OUTPUT", help="file to write")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--quat-xyzw", metavar="X,Y,Z,W", help="quaternion, scalar last")
    g.add_argument("--quat-wxyz", metavar="W,X,Y,Z", help="quaternion, scalar first")
    g.add_argument("--axis-angle", metavar="X,Y,Z,ANGLE", help="axis and angle (right-hand)")
    g.add_argument("--rotvec", metavar="X,Y,Z", help="rotation vector (axis × angle)")
    g.add_argument(
        "--euler",
        nargs=2,
        metavar=("SEQ", "A,B,C"),
        help="Euler angles, scipy's rules: 'xyz' extrinsic, 'XYZ' intrinsic",
    )
    g.add_argument("--matrix", metavar="FILE", help="3x3 rotation matrix (.npy or text)")
    p.add_argument(
        "--degrees",
        action="store_true",
        help="angles of --axis-angle, --rotvec, --euler are in degrees",
    )
    p.add_argument(
        "--about",
        default="origin",
        metavar="origin|centroid|X,Y,Z",
        help="pivot of the rotation (default: origin)",
    )
    p.add_argument("--translate", metavar="X,Y,Z", help="translation applied after the rotation")
    p.add_argument(
        "--chunk-size",
        type=int,
        default=DEFAULT_CHUNK,
        metavar="N",
        help=f"points per chunk (default {DEFAULT_CHUNK})",
    )
    p.add_argument(
        "--dtype",
        choices=("float32", "float64"),
        help="type of the output positions (default: the input's); normals keep theirs",
    )
    p.add_argument("--force", action="store_true", help="overwrite an existing output")
    p.add_argument(
        "--ply-format", choices=PLY_FORMATS, help="PLY output encoding (default: the input's)"
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on a dask.distributed cluster (e.g. tcp://host:8786); for .npy the "
        "workers read and write the files, so they need the same paths",
    )
    p.set_defaults(run=run)  # fmt: skip


def _floats(text: str, n: int, flag: str, names: str) -> np.ndarray:
    import numpy as np

    parts = text.split(",")
    try:
        vals = [float(x) for x in parts]
    except ValueError:
        vals = []
    if len(vals) != n or not np.isfinite(vals).all():
        raise CLIError(f"expected {flag} {names} ({n} comma-separated numbers), got {text!r}")
    return np.array(vals)


def _load_matrix(path: str) -> np.ndarray:
    import numpy as np

    try:
        if path.lower().endswith(".npy"):
            m = np.load(path, allow_pickle=False)
        else:
            with open(path, encoding="utf-8") as f:
                rows = [ln.replace(",", " ").split() for ln in f if ln.strip()]
            m = np.array([[float(x) for x in r] for r in rows if not r[0].startswith("#")])
    except (ValueError, UnicodeDecodeError) as exc:
        raise CLIError(f"could not read a matrix from {path!r}: {exc}") from None
    if m.shape != (3, 3):
        raise CLIError(f"expected a 3x3 matrix in {path!r}, got shape {m.shape}")
    return m


def rotation_from_args(args) -> np.ndarray:
    """The quaternion (x, y, z, w) named by exactly one rotation flag."""
    import numpy as np

    import quatkit as qk

    if args.degrees and (args.quat_xyzw or args.quat_wxyz or args.matrix):
        raise CLIError("--degrees applies only to --axis-angle, --rotvec and --euler")
    if args.quat_xyzw is not None:
        q = _floats(args.quat_xyzw, 4, "--quat-xyzw", "X,Y,Z,W")
    elif args.quat_wxyz is not None:
        q = qk.from_wxyz(_floats(args.quat_wxyz, 4, "--quat-wxyz", "W,X,Y,Z"))
    elif args.axis_angle is not None:
        v = _floats(args.axis_angle, 4, "--axis-angle", "X,Y,Z,ANGLE")
        if not v[:3].any():
            raise CLIError("the axis of --axis-angle must not be zero")
        q = qk.from_axis_angle(v[:3], v[3], degrees=args.degrees)
    elif args.rotvec is not None:
        q = qk.from_rotvec(_floats(args.rotvec, 3, "--rotvec", "X,Y,Z"), degrees=args.degrees)
    elif args.euler is not None:
        seq, text = args.euler
        if not 1 <= len(seq) <= 3:
            raise CLIError(f"expected --euler SEQ of 1 to 3 axes, got {seq!r}")
        ang = _floats(text, len(seq), "--euler " + seq, ",".join("ABC"[: len(seq)]))
        q = qk.from_euler(seq, ang if len(seq) > 1 else ang[0], degrees=args.degrees)
    else:
        q = qk.from_matrix(_load_matrix(args.matrix))
    if not np.any(q):
        raise CLIError("the rotation quaternion must not be zero")
    return np.asarray(q, np.float64)


def _about(text: str):
    if text in ("origin", "centroid"):
        return text
    return _floats(text, 3, "--about", "origin, centroid or X,Y,Z")


# Seconds to wait for a dask scheduler to answer.
CONNECT_TIMEOUT = 15


def _client(address: str):
    try:
        from distributed import Client
    except ModuleNotFoundError:
        raise CLIError("--scheduler needs dask.distributed: pip install 'quatkit[dask]'") from None
    try:
        return Client(address, timeout=CONNECT_TIMEOUT)
    except (OSError, TimeoutError, ValueError) as exc:
        raise CLIError(f"could not connect to the dask scheduler at {address!r}: {exc}") from None


def run(args) -> int:
    from ._stream import rotate_file

    q = rotation_from_args(args)
    about = _about(args.about)
    translate = None if args.translate is None else _floats(args.translate, 3, "--translate",
                                                            "X,Y,Z")  # fmt: skip
    client = _client(args.scheduler) if args.scheduler else None
    try:
        summary = rotate_file(
            args.input, args.output, q, translate=translate, about=about,
            chunk_size=args.chunk_size, dtype=args.dtype, force=args.force,
            ply_format=args.ply_format, client=client,
        )  # fmt: skip
    finally:
        if client is not None:
            client.close()
    print(summary)
    sys.stdout.flush()
    return 0

"""``quatkit`` command line: each sub-command is a thin call into the library.

Sub-commands live in their own modules and register themselves through a
``register(subparsers)`` function that adds a parser with ``set_defaults(run=...)``;
``run(args)`` returns the exit status. Library errors about the user's input
(``ValueError``, ``TypeError``, ``OSError``) become one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

# name -> module providing register(subparsers); imported only when the parser is built
COMMANDS = {
    "info": "quatkit._cli_tools",
    "warmup": "quatkit._cli_tools",
    "bench": "quatkit.bench.cli",
    "rotate": "quatkit.pointcloud.cli",
    "bake": "quatkit.animation.cli",
}


class CLIError(Exception):
    """A user-facing error: printed as one line, exit status 2."""


def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    parser = argparse.ArgumentParser(
        prog="quatkit",
        description="Batches of 3-D rotations: benchmark, rotate point clouds, bake animation.",
    )
    parser.add_argument("--version", action="version", version=f"quatkit {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for modname in dict.fromkeys(COMMANDS.values()):  # each module once, in order
        try:
            mod = importlib.import_module(modname)
        except ModuleNotFoundError as exc:
            if exc.name and exc.name.startswith("quatkit"):
                continue  # sub-command not part of this build
            raise
        mod.register(sub)
    return parser


# OpenBLAS keeps its idle threads spinning for a while after each call (scipy's
# Rotation.apply makes one): on a 2-core machine the next 2-thread kernel then ran at half speed
# (a 10**7-point rotation after Rotation.apply: 59.5 ms instead of 32.2 ms). With a short
# timeout the threads sleep at once; scipy's own times do not change (61.2 vs 59.3 ms).
BLAS_SPIN = ("OPENBLAS_THREAD_TIMEOUT", "4")


def _bench_environment(argv: list[str] | None) -> None:
    """``quatkit bench`` from the command line: run again with :data:`BLAS_SPIN` set
    when the user has not set it (OpenBLAS reads it once, when NumPy loads it)."""
    name, value = BLAS_SPIN
    if argv is not None or os.name != "posix" or name in os.environ:
        return
    if sys.argv[1:2] != ["bench"]:
        return
    os.environ[name] = value
    os.execv(sys.executable, [sys.executable, "-m", "quatkit", *sys.argv[1:]])


def main(argv: list[str] | None = None) -> int:
    _bench_environment(argv)
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "run", None):
        parser.print_help()
        return 2
    from ._errors import run_guarded

    try:
        return run_guarded(args)
    except CLIError as exc:
        print(f"quatkit {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except (ValueError, TypeError, OSError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        print(f"quatkit {args.command}: error: {msg}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"quatkit {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

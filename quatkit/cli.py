"""``quatkit`` command line: each sub-command is a thin call into the library.

Sub-commands live in their own modules and register themselves through a
``register(subparsers)`` function that adds a parser with ``set_defaults(run=...)``;
``run(args)`` returns the exit status. Library errors about the user's input
(``ValueError``, ``TypeError``, ``OSError``) become one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import gc
import importlib
import os
import sys
import warnings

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
    # Each module once, in order. The modules declare their arguments without importing
    # NumPy or numba (those load in ``run``), so every ``--help`` answers at once; a module
    # that fails to import is an error, never a silently missing sub-command.
    for modname in dict.fromkeys(COMMANDS.values()):
        importlib.import_module(modname).register(sub)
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


# ---------------------------------------------------------------- the last line of defence
# Errors about the user's input (``CLIError``, ``ValueError``, ``TypeError``, ``OSError``)
# and Ctrl-C pass through to :func:`main`, which prints them as one line; a missing
# optional package (``ModuleNotFoundError`` outside quatkit) is printed the same way.
# Anything else is a defect in quatkit: it becomes one line ``internal error: ...,
# please report`` and exit status 70 (``EX_SOFTWARE``), without a traceback unless
# ``QUATKIT_DEBUG=1``. Warnings raised while the command runs never reach the terminal
# on their own line: they are counted in a note after the command's summary, or
# appended to its error message.

#: Exit status of an internal error (``EX_SOFTWARE`` of BSD's sysexits.h).
INTERNAL_ERROR = 70


def _first_line(text: str) -> str:
    lines = [ln for ln in str(text).splitlines() if ln.strip()]
    return lines[0].strip() if lines else ""


def _warning_text(caught: list) -> str:
    msgs = list(dict.fromkeys(f"{w.category.__name__}: {_first_line(w.message)}" for w in caught))
    more = f" (and {len(msgs) - 1} other kind(s))" if len(msgs) > 1 else ""
    return f"{len(caught)} warning(s): {msgs[0]}{more}"


def run_guarded(args) -> int:
    """``args.run(args)`` as an exit status, with the guarantees described above."""
    debug = os.environ.get("QUATKIT_DEBUG") == "1"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("default")
        for cat in (ResourceWarning, DeprecationWarning, PendingDeprecationWarning, ImportWarning):
            warnings.simplefilter("ignore", cat)
        try:
            status = int(args.run(args) or 0)
        except KeyboardInterrupt:
            raise
        except Exception as exc:
            if isinstance(exc, (CLIError, ValueError, TypeError, OSError)):
                if caught and len(exc.args) == 1 and isinstance(exc.args[0], str):
                    exc.args = (f"{_first_line(exc.args[0])} [{_warning_text(caught)}]",)
                raise
            if isinstance(exc, ModuleNotFoundError) and not str(exc.name).startswith("quatkit"):
                # an optional package the input needs is missing: the user's to install
                print(f"quatkit {args.command}: error: {_first_line(exc)}", file=sys.stderr)
                return 2
            if debug:
                raise
            msg = _first_line(exc) or "no message"
            print(
                f"quatkit {args.command}: internal error: {type(exc).__name__}: {msg}, "
                "please report (QUATKIT_DEBUG=1 shows the traceback)",
                file=sys.stderr,
            )
            return INTERNAL_ERROR
    if caught:
        print(f"note: {_warning_text(caught)}")
    return status


def main(argv: list[str] | None = None) -> int:
    _bench_environment(argv)
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "run", None):
        parser.print_help()
        return 2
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


def console() -> int:
    """The ``quatkit`` program (its console script and ``python -m quatkit``): :func:`main`
    on ``sys.argv``, then a quick way out of the process.

    Once numba has loaded its registries the interpreter holds some hundreds of thousands
    of objects, and the garbage collection CPython runs while it shuts down walks all of
    them: 0.10-0.14 s of a 0.8 s ``quatkit rotate`` of a 10-point file, after the command
    has finished (AMD EPYC Zen 3; ``python -c "import numba; <first use>; import gc;
    gc.freeze()"`` 0.61 s wall against 0.73 s without the freeze). The command's files are
    written and closed and its summary printed by then, so the objects are frozen (the
    shutdown's collection skips them) after stdout and stderr are flushed; ``atexit``
    handlers still run. :func:`main` itself, called in a process that goes on, leaves the
    collector alone."""
    status = main()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (AttributeError, OSError, ValueError):  # closed or replaced by the caller
            pass
    gc.freeze()
    return status


if __name__ == "__main__":  # pragma: no cover
    sys.exit(console())

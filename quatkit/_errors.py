"""The command line's last line of defence around a sub-command's ``run(args)``.

Errors about the user's input (``CLIError``, ``ValueError``, ``TypeError``, ``OSError``)
and Ctrl-C pass through to ``quatkit.cli.main``, which prints them as one line; a missing
optional package (``ModuleNotFoundError`` outside quatkit) is printed the same way. Anything
else is a defect in quatkit: it becomes one line ``internal error: ..., please report``
and exit status 70 (``EX_SOFTWARE``), without a traceback unless ``QUATKIT_DEBUG=1``.
Warnings raised while the command runs never reach the terminal on their own line: they
are counted in a note after the command's summary, or appended to its error message.
"""

from __future__ import annotations

import os
import sys
import warnings

__all__ = ["INTERNAL_ERROR", "run_guarded"]

#: Exit status of an internal error (``EX_SOFTWARE`` of BSD's sysexits.h).
INTERNAL_ERROR = 70


def _input_errors() -> tuple:
    from .cli import CLIError

    return (CLIError, ValueError, TypeError, OSError)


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
            if isinstance(exc, _input_errors()):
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

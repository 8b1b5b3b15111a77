"""The ``ba`` command line: the parser of every command, and the dispatch to its module.

One module per command (``ba.cli.rotation``, ``validate``, ``synth``, ``adjust``, ``export``,
``compare``, ``importing`` for ``ba import``), each with ``add_parser(subparsers)`` and ``run(args) -> int``: it parses its
arguments, calls the library and prints. Every command exits 0 on success, 2 on bad input
(with one line on stderr that says what was expected) and 1 when the job itself fails
(``ba adjust`` also 3: not converged).

What a command does not handle itself is handled here, in one line on stderr: a usage error
or an output location refused (``--out``: ``ba.block.io.atomic.OutputLocationError``) exit
2; any other ``ba.errors.BaError`` (a write that failed midway among them) and an ``OSError``
exit 1 (``error: ba CMD: message``); SIGINT and SIGTERM (``ba.cli.signals``) exit 130 and
143 (``ba CMD: interrupted (SIGINT); nothing was written``). Any other exception is a bug
and keeps its traceback; the temporary folders of an output are removed on every one of
these paths (``ba.block.io.atomic.atomic_directory``).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from ba import __version__
from ba.block.io.atomic import OutputLocationError, completed_outputs
from ba.cli import adjust, compare, export, importing, rotation, synth, validate
from ba.cli.common import Parser, UsageError, out_error_line
from ba.cli.signals import (
    Terminated,
    exit_status,
    ignore_further_signals,
    interrupted_line,
    signal_number,
    stderr_line_ends,
    terminations_raised,
)
from ba.errors import BaError

#: the commands in the order of the help
COMMANDS = {"rotation": rotation, "validate": validate, "synth": synth, "adjust": adjust, "compare": compare,
            "import": importing, "export": export}
_RUN: dict[str, Callable[[argparse.Namespace], int]] = {name: module.run for name, module in COMMANDS.items()}


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="ba",
        description=("Photogrammetric bundle block adjustment on the collinearity equations: the bulk solver "
                     "by default, the gtsam factor graph as the reference (ba adjust --solver gtsam)."),
    )
    parser.add_argument("--version", action="version", version=f"ba {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=Parser)
    for module in COMMANDS.values():
        module.add_parser(sub)
    return parser


def command_name(args: argparse.Namespace) -> str:
    """``ba CMD`` (``ba synth ACTION``) of the parsed ``args``, for its messages."""
    action = getattr(args, "synth_action", None)
    return f"ba {args.command}" + (f" {action}" if action else "")


def main(argv: Sequence[str] | None = None) -> int:
    prog = "ba"
    written_before = len(completed_outputs())
    # run as a program (argv from the command line) the process ends with the command: a late
    # signal must not turn a finished run into a traceback; called with argv, the caller's
    # handlers come back
    with terminations_raised(restore=argv is not None), stderr_line_ends() as stderr:
        try:
            args = build_parser().parse_args(argv)
            prog = command_name(args)
            return _RUN[args.command](args)
        except (KeyboardInterrupt, Terminated) as exc:
            ignore_further_signals()
            signum = signal_number(exc)
            opened = "" if stderr.at_line_start else "\n"  # the interrupt came inside a print()
            print(opened + interrupted_line(prog, signum, completed_outputs()[written_before:]), file=sys.stderr)
            return exit_status(signum)
        except UsageError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        except OutputLocationError as exc:
            print(out_error_line(prog, exc), file=sys.stderr)
            return 2
        except BaError as exc:
            # an error that lists its problems (FILE:LINE: ...) prints them as ba validate does
            print(exc if getattr(exc, "problems", None) else f"error: {prog}: {exc}", file=sys.stderr)
            return 1
        except OSError as exc:
            where = f"{exc.filename}: " if exc.filename else ""
            print(f"error: {prog}: {where}{exc.strerror or exc}", file=sys.stderr)
            return 1

if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())

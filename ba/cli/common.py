"""What every ``ba`` command's argument parsing shares: the parser class, the argument types,
and the options that every command spells and defaults alike.

The parser class (``Parser``) reports argparse's own errors in one line (``UsageError``,
exit status 2), takes a negative number or a comma-separated list of numbers after an option
for its value (``--boresight-deg -0.1,0,0``), and names the new spelling of a renamed option
(``Renamed``). Every subcommand's parser is one (``add_subparsers(parser_class=Parser)``).
"""

from __future__ import annotations

import argparse
import math
import re
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn

from ba.conventions.rotation.sequences import ZERO_ATTITUDES
from ba.conventions.units import ANGLE_UNITS
from ba.errors import InputError

if TYPE_CHECKING:
    from ba.block.io.atomic import OutputMarker
    from ba.block.model import Block

__all__ = [
    "DEFAULT_ROTATION", "DEFAULT_UNIT", "DEFAULT_ZERO", "ZERO_CHOICES", "NUMBER_VALUE", "Formatter", "NumberList",
    "NumberTuple", "ParameterNames", "Parser", "Renamed", "UsageError", "add_renamed", "add_unit_option", "add_zero_option",
    "add_format_command", "adjusted_block_folder", "check_out", "check_out_file", "finite_float", "option_actions",
    "out_error_line", "positive_float", "read_block_or_report", "whole_number",
]

#: the angle unit of every command that reads or writes angles, unless --unit says otherwise
DEFAULT_UNIT = "deg"
#: the zero attitudes (CONVENTIONS.md, "Zero attitude") and the one every command defaults to
ZERO_CHOICES = ZERO_ATTITUDES
DEFAULT_ZERO = "aerial"
#: the parameterisation in which ``ba synth`` stores the rotations of every layout
DEFAULT_ROTATION = "omega-phi-kappa"

# One number as float() reads it (with an exponent, or inf and nan, which finite_float
# refuses with a message about the value rather than "unrecognized arguments").
_NUMBER = r"(?:(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?|inf(?:inity)?|nan)"
#: a token that begins with "-" and is a value, not an option: a negative number or a
#: comma-separated list of numbers whose first is negative ("-12.5", "-1e-3", "-0.1,0,0")
NUMBER_VALUE = re.compile(rf"^-{_NUMBER}(?:,[-+]?{_NUMBER})*$", re.IGNORECASE)


class UsageError(InputError):
    """Bad input on the command line: reported in one line, exit status 2."""


class Parser(argparse.ArgumentParser):
    """The parser of ``ba`` and of each of its subcommands.

    Errors raise ``UsageError("PROG: message")`` instead of printing the usage and exiting,
    so that ``ba.cli.main`` prints them in one line with exit status 2.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        # argparse (Python 3.11) takes a token that begins with "-" for a value only if it
        # reads "-5" or "-.5"; "-1e-3" or "-0.1,0,0" would be taken for an unknown option.
        # This attribute is the one place where argparse decides it (its own name for it).
        self._negative_number_matcher = NUMBER_VALUE

    def error(self, message: str) -> NoReturn:
        raise UsageError(f"{self.prog}: {message}")


def option_actions(parser: argparse.ArgumentParser) -> list[argparse.Action]:
    """The options (not the positional arguments) of ``parser``, in the order of its help."""
    return [a for a in parser._actions if a.option_strings]


def option_names(parser: argparse.ArgumentParser) -> dict[str, str]:
    """The option of each destination of ``parser`` (``dest`` -> ``--option``)."""
    return {a.dest: a.option_strings[0] for a in option_actions(parser)}


def option_error(exc: ValueError, names: Mapping[str, str], prefix: str = "") -> str:
    """The message "field: ..." of a library's ``ValueError`` with the field replaced by the
    option that sets it (``names``: ``option_names``; ``prefix``: of the destinations of a
    group); "image_size_px[1]" is set by the option of "image_size_px"."""
    text = str(exc)
    field, sep, rest = text.partition(":")
    option = names.get(prefix + field.strip().split("[")[0])
    return f"{option}:{rest}" if sep and option else text


class Renamed(argparse.Action):
    """A former spelling of an option, refused with the spelling that replaced it.

    Hidden from the help and never set: the old spellings are not kept as aliases, but a user
    who types one is told the new one (and no abbreviation of the old one is ambiguous with a
    new option, e.g. ``--to`` with ``--to-rotation`` and ``--to-zero``).
    """

    def __init__(self, option_strings: Sequence[str], dest: str, *, new: str, **kwargs: Any) -> None:
        super().__init__(option_strings, dest, nargs="*", default=argparse.SUPPRESS, help=argparse.SUPPRESS, **kwargs)
        self.new = new

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: Any,
                 option_string: str | None = None) -> None:
        parser.error(f"{option_string} is now {self.new} (renamed; the old spelling is not accepted)")


def add_renamed(parser: argparse.ArgumentParser, renamed: Mapping[str, str]) -> None:
    """Refuse each former option ``old`` of ``renamed`` ({old: new}) with its new name."""
    for old, new in renamed.items():
        parser.add_argument(old, action=Renamed, new=new, dest="renamed_" + old.lstrip("-").replace("-", "_"))


def add_unit_option(parser: argparse.ArgumentParser | argparse._ArgumentGroup, what: str) -> None:
    """``--unit rad|deg|gon``, default ``DEFAULT_UNIT``; ``what`` says which angles it is the unit of."""
    parser.add_argument("--unit", choices=ANGLE_UNITS, default=DEFAULT_UNIT, help=f"unit of {what} (default {DEFAULT_UNIT})")


def add_zero_option(parser: argparse.ArgumentParser | argparse._ArgumentGroup, what: str) -> None:
    """``--zero aerial|terrestrial``, default ``DEFAULT_ZERO``; ``what`` says whose zero attitude it is."""
    parser.add_argument("--zero", choices=ZERO_CHOICES, default=DEFAULT_ZERO,
                        help=f"zero attitude of {what}: aerial (the nadir view, default) or terrestrial "
                             "(the level view along +Y)")


def finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


def positive_float(text: str) -> float:
    value = finite_float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"{text!r} is not a positive number")
    return value


def whole_number(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None


_COUNT_WORDS = {2: "two", 3: "three", 4: "four", 5: "five"}


def _numbers(action: argparse.Action, values: Sequence[str], what: str, count: int | None = None) -> tuple[float, ...]:
    """``A,B,...`` (one argument) or ``A B ...`` (several, none with a comma): floats; ``count``
    of them if given. ``what`` is how the messages name them ("three numbers", "numbers")."""
    metavar = str(action.metavar)
    tokens = values[0].split(",") if len(values) == 1 else list(values)
    mixed = len(values) > 1 and any("," in v for v in values)
    if mixed or (count is not None and len(tokens) != count):
        joint = ", " if count is not None else " "
        raise argparse.ArgumentError(action, f"expected {what}{joint}{metavar} or {metavar.replace(',', ' ')}, "
                                             f"got {' '.join(values)!r}")
    try:
        return tuple(finite_float(t.strip()) for t in tokens)
    except argparse.ArgumentTypeError as exc:
        raise argparse.ArgumentError(action, f"{exc} (expected {what} {metavar})") from None


class NumberTuple(argparse.Action):
    """``count`` numbers, as one argument ``A,B,...`` or as ``count`` arguments ``A B ...``: a tuple of floats."""

    def __init__(self, option_strings: Sequence[str], dest: str, count: int = 3, **kwargs: Any) -> None:
        self.count = count
        super().__init__(option_strings, dest, nargs="+", **kwargs)

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: Any,
                 option_string: str | None = None) -> None:
        what = f"{_COUNT_WORDS.get(self.count, str(self.count))} numbers"
        setattr(namespace, self.dest, _numbers(self, values, what, self.count))


class NumberList(argparse.Action):
    """One or more numbers, as one argument ``A,B,...`` or as several ``A B ...``: a tuple of floats."""

    def __init__(self, option_strings: Sequence[str], dest: str, **kwargs: Any) -> None:
        super().__init__(option_strings, dest, nargs="+", **kwargs)

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: Any,
                 option_string: str | None = None) -> None:
        setattr(namespace, self.dest, _numbers(self, values, "numbers"))


class ParameterNames(argparse.Action):
    """Short names of interior orientation parameters (``ba.block.model.CALIBRATION_PARAMETERS``),
    ``c,x0,...`` or ``c x0 ...``, ``all`` or ``none``: a tuple of names in the table's order."""

    def __init__(self, option_strings: Sequence[str], dest: str, **kwargs: Any) -> None:
        super().__init__(option_strings, dest, nargs="+", **kwargs)

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: Any,
                 option_string: str | None = None) -> None:
        from ba.block.model import CALIBRATION_PARAMETERS

        known = tuple(CALIBRATION_PARAMETERS)
        tokens = [t.strip() for v in values for t in v.split(",") if t.strip()]
        if tokens in (["all"], ["none"]):
            setattr(namespace, self.dest, known if tokens == ["all"] else ())
            return
        for t in tokens:
            if t not in known:
                raise argparse.ArgumentError(self, f"unknown parameter {t!r}; the parameters are {', '.join(known)} "
                                                   "(or all, or none)")
            if tokens.count(t) > 1:
                raise argparse.ArgumentError(self, f"{t!r} is named twice")
        if not tokens:
            raise argparse.ArgumentError(self, "expected parameter names, all or none")
        setattr(namespace, self.dest, tuple(n for n in known if n in tokens))


class Formatter(argparse.HelpFormatter):
    """argparse's formatter, with the metavar ``A,B,C`` of an option that takes its values in
    one argument (``NumberTuple``, ``NumberList``, ``ParameterNames``) instead of
    ``A,B,C [A,B,C ...]``."""

    def _format_args(self, action: argparse.Action, default_metavar: str) -> str:
        if isinstance(action, (NumberTuple, NumberList, ParameterNames)):
            return str(action.metavar)
        return super()._format_args(action, default_metavar)


def read_block_or_report(path: str | Path, prog: str) -> Block | None:
    """Read a block folder; on a format problem print every ``FILE:LINE`` message and a
    closing line to stderr, on a file that cannot be read the system's reason (``prog``: the
    command, for that line), and return None."""
    from ba.block.io.blockfile import BlockFormatError, read_block

    try:
        return read_block(path)
    except OSError as exc:
        print(f"error: {prog}: {path}: {exc.strerror or exc}", file=sys.stderr)
        return None
    except BlockFormatError as exc:
        for problem in exc.problems:
            print(problem, file=sys.stderr)
        print(f"{path}: not a valid block ({len(exc.problems)} problem(s))", file=sys.stderr)
        return None


def out_error_line(prog: str, exc: Exception) -> str:
    """The one line of an output location refused (``OutputLocationError``): the option and the path."""
    return f"error: {prog}: --out {exc}"


def check_out(prog: str, out: str, *, overwrite: bool, marker: OutputMarker,
              inputs: Sequence[str | Path] = ()) -> bool:
    """Check the ``--out`` folder ``out`` of ``prog`` before any work
    (``ba.block.io.atomic.check_output_location``, with the command's ``marker`` and its input
    folders ``inputs``); on a refusal print one line and return False."""
    from ba.block.io.atomic import OutputLocationError, check_output_location

    try:
        check_output_location(out, overwrite=overwrite, marker=marker, inputs=inputs)
    except OutputLocationError as exc:
        print(out_error_line(prog, exc), file=sys.stderr)
        return False
    return True


def _file_refused(out: str, option: str, *, overwrite: bool, inputs: Sequence[str | Path]) -> str:
    """Why the output file ``out`` of ``option`` cannot be written ("" if it can)."""
    path = Path(out)
    if not out.strip():
        return f"{option}: expected a file name, got an empty one"
    if path.is_dir():
        return f"{option} {path}: is a folder; expected a file"
    if path.exists() and not overwrite:
        return f"{option} {path}: exists (choose another file, or --overwrite)"
    for given in inputs:
        if path.resolve().is_relative_to(Path(given).resolve()):
            return f"{option} {path}: lies inside the input {given}, which ba does not change"
    if not path.resolve().parent.is_dir():
        return f"{option} {path}: its folder {path.parent} does not exist"
    return ""


def check_out_file(prog: str, out: str, *, overwrite: bool, inputs: Sequence[str | Path] = (),
                   option: str = "--out") -> bool:
    """Check the output file ``out`` of ``prog`` (``option`` names it) before any work: not
    empty, not a folder, not an existing file unless ``overwrite``, not inside (or equal to)
    one of the ``inputs``, in a folder that exists; on a refusal print one line and return
    False. A file is replaced whole (``ba.block.io.atomic.write_text_file``), so this is all
    that can be checked before it."""
    refused = _file_refused(out, option, overwrite=overwrite, inputs=inputs)
    if refused:
        print(f"error: {prog}: {refused}", file=sys.stderr)
    return not refused


def adjusted_block_folder(path: str) -> str:
    """The block folder that ``path`` names: ``path/block`` (the adjusted block) for a report
    folder of ``ba adjust`` (it carries that command's ``.ba-output``), ``path`` itself
    otherwise."""
    from ba.report.files import REPORT_MARKER

    folder = Path(path)
    if REPORT_MARKER.recognises(folder) and (folder / "block").is_dir():
        return str(folder / "block")
    return path


def add_format_command(subparsers: Any, command: str, formats: Sequence[str], *, summary: str,
                       description: str) -> argparse.ArgumentParser:
    """Add the subcommand ``command`` whose first argument is one of ``formats`` (``ba import``,
    ``ba export``); ``summary`` is its line in ``ba --help``."""
    p = subparsers.add_parser(command, help=summary, description=description)
    p.add_argument("format", choices=formats, metavar="FORMAT", help=", ".join(formats))
    return p

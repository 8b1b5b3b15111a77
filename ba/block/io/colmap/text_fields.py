"""The fields of a COLMAP text model's lines: which text each field takes, and what is wrong
with one that does not (``text_check`` reads the files with them).

COLMAP reads its text files with C++ streams: fields are separated by ASCII blanks (space, tab,
``\\r``, ``\\v``, ``\\f``), numbers are decimal with an optional exponent, ids are unsigned whole
numbers. Python's ``float`` and ``int`` take more than that (``"1_000"``, ``"nan"``, ``"١"``,
``"infinity"``), so every field is matched against the stream's syntax before it is converted;
NaN and inf are refused in every field, since a model that holds them has no adjustment.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

__all__ = ["BLANK", "NUMBER", "ID_LIMITS", "Field", "field_problem", "split_fields"]

#: the separators of COLMAP's stream reading (C locale ``isspace`` but ``\n``, which ends a line)
BLANK = r"[ \t\r\v\f]"
#: a decimal number as a C++ stream reads a double (no NaN, no inf, no hex)
NUMBER = r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?"

#: The largest ids COLMAP holds: camera and image ids are 32-bit, point3D ids 64-bit, and the
#: largest value of each is COLMAP's "invalid id" (pycolmap holds point3D ids as int64).
ID_LIMITS = {"camera": 2**32 - 2, "image": 2**32 - 2, "point": 2**63 - 1}

_NUMBER = re.compile(NUMBER, re.ASCII)
_WHOLE = re.compile(r"\+?\d+", re.ASCII)
_NOT_FINITE = re.compile(r"[+-]?(?:nan|inf|infinity)(?:\(.*\))?", re.ASCII | re.IGNORECASE)
_BLANKS = re.compile(BLANK + "+")


@dataclass(frozen=True)
class Field:
    """One field of a line: COLMAP's name for it, and what it takes.

    kind: ``"number"`` (a finite decimal), ``"whole"`` (a whole number from ``low`` to ``high``),
    or ``"point3D"`` (a point3D id, or -1 for none).
    """

    name: str
    kind: str = "number"
    low: int = 0
    high: int = 0

    def __post_init__(self) -> None:
        if self.kind not in ("number", "whole", "point3D"):
            raise ValueError(f"Field {self.name}: unknown kind {self.kind!r}")


def split_fields(line: str) -> list[str]:
    """The fields of ``line`` as COLMAP's stream reading separates them."""
    return [t for t in _BLANKS.split(line) if t]


def field_problem(text: str, fld: Field) -> str | None:
    """What is wrong with ``text`` as the value of ``fld``, or None where nothing is."""
    if _NOT_FINITE.fullmatch(text):
        return f"{text!r} is not finite: every number of a COLMAP model is a finite number"
    if fld.kind == "number":
        if not _NUMBER.fullmatch(text):
            return f"{text!r} is not a number"
        if not math.isfinite(float(text)):
            return f"{text!r} is beyond the range of a double"
        return None
    if fld.kind == "point3D" and text == "-1":
        return None
    if not _WHOLE.fullmatch(text):
        none = " or -1 for none" if fld.kind == "point3D" else ""
        return f"{text!r} is not a whole number from {fld.low} to {fld.high}{none}"
    value = int(text)
    if not fld.low <= value <= fld.high:
        return f"{value} is not in the range {fld.low} to {fld.high} that COLMAP holds"
    return None

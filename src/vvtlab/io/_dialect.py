"""CSV dialects of bench PCs: separator, decimal mark and a units row, detected or given.

A European export reads ``t;phase`` / ``s;°CA`` / ``0,005;-12,5``: the
separator is the candidate (``,`` ``;`` tab) that splits the header and the
first rows into the same number of fields (more than one); the decimal mark
is ``,`` when the separator is not ``,`` and the numbers carry commas; a
units row is a first row under the header in which no cell is a number.
"""

from __future__ import annotations

import csv
import re
from dataclasses import dataclass

__all__ = ["Dialect", "detect_dialect", "is_units_row", "parse_units"]

_SEPS = (",", ";", "\t")
_NUMBER = re.compile(r"^[+-]?(\d+([.,]\d*)?|[.,]\d+)([eE][+-]?\d+)?$")
_COMMA_NUMBER = re.compile(r"(^|[^\d])[+-]?\d*,\d+([eE][+-]?\d+)?($|[^\d])")


@dataclass(frozen=True)
class Dialect:
    """Separator, decimal mark and whether a units row follows the header."""

    sep: str = ","
    decimal: str = "."
    units_row: bool = False


def _fields(line: str, sep: str) -> list[str]:
    return next(csv.reader([line], delimiter=sep), [])


def _detect_sep(header: str, rows: list[str]) -> str:
    best, best_n = ",", 1
    for sep in _SEPS:
        n = len(_fields(header, sep))
        if n > best_n and all(len(_fields(r, sep)) == n for r in rows):
            best, best_n = sep, n
    return best


def is_units_row(cells: list[str], decimal: str) -> bool:
    """A row under the header with text and no number in any cell."""
    cells = [c.strip() for c in cells]
    if not any(cells):
        return False
    return not any(_NUMBER.match(c) for c in cells if c)  # "1,5" is a number, whatever the mark


def detect_dialect(header: str, rows: list[str], *, sep: str | None = None,
                   decimal: str | None = None, units_row: bool | None = None) -> Dialect:
    """The dialect of a CSV from its header line and first body lines (given parts kept)."""
    rows = [r for r in rows if r.strip()]
    s = sep if sep is not None else _detect_sep(header, rows[:6])
    d = decimal
    if d is None:
        body = [c for r in rows[:20] for c in _fields(r, s)]
        d = "," if s != "," and any(_COMMA_NUMBER.search(c) for c in body) else "."
    u = units_row
    if u is None:
        u = bool(rows) and is_units_row(_fields(rows[0], s), d)
    return Dialect(sep=s, decimal=d, units_row=bool(u))


def parse_units(cells: list[str]) -> list[str]:
    """Units from a units row: ``[V]`` or ``(V)`` -> ``V``; ``-`` and blanks -> ``""``."""
    out = []
    for c in cells:
        u = c.strip()
        if len(u) >= 2 and (u[0], u[-1]) in (("[", "]"), ("(", ")")):
            u = u[1:-1].strip()
        out.append("" if u in ("-", "") else u)
    return out

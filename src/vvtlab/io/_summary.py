"""Short text and HTML summaries of results, for ``__repr__`` and notebooks' ``_repr_html_``."""

from __future__ import annotations

import html
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["Summary", "format_values"]


def format_values(values: object, *, digits: int = 4, max_items: int = 6) -> str:
    """Numbers (real or complex, any shape) in one short line: ``[-3.33, -12.1±4.2j]``."""
    arr = np.atleast_1d(np.asarray(values)).ravel()
    if arr.size == 0:
        return "[]"
    parts: list[str] = []
    shown = arr[:max_items]
    k = 0
    while k < shown.size:
        z = complex(shown[k])
        if z.imag == 0 or not np.isfinite(z):
            parts.append(f"{z.real:.{digits}g}")
        elif k + 1 < shown.size and np.isclose(complex(shown[k + 1]), z.conjugate()):
            parts.append(f"{z.real:.{digits}g}±{abs(z.imag):.{digits}g}j")
            k += 1
        else:
            parts.append(f"{z.real:.{digits}g}{z.imag:+.{digits}g}j")
        k += 1
    more = f", … ({arr.size} in all)" if arr.size > max_items else ""
    return "[" + ", ".join(parts) + more + "]"


@dataclass(frozen=True)
class Summary:
    """A titled list of ``(label, value)`` rows plus notes, rendered as text or HTML.

    Examples
    --------
    >>> from vvtlab.io import Summary
    >>> print(Summary("Model", (("order", "2"),), ("a note",)).text())
    Model
      order: 2
      note: a note
    """

    title: str
    rows: Sequence[tuple[str, str]]
    notes: Sequence[str] = ()
    max_notes: int = 3

    def _notes(self) -> list[str]:
        shown = list(self.notes[: self.max_notes])
        if len(self.notes) > self.max_notes:
            shown.append(f"… and {len(self.notes) - self.max_notes} more note(s)")
        return shown

    def text(self) -> str:
        """Plain text: the title, then one indented line per row and per note."""
        lines = [self.title, *(f"  {k}: {v}" for k, v in self.rows),
                 *(f"  note: {n}" for n in self._notes())]
        return "\n".join(lines)

    def html(self) -> str:
        """A small HTML table (escaped) for Jupyter's ``_repr_html_``."""
        e = html.escape
        body = "".join(f"<tr><th style='text-align:left'>{e(k)}</th>"
                       f"<td style='text-align:left'>{e(v)}</td></tr>" for k, v in self.rows)
        notes = "".join(f"<li>{e(n)}</li>" for n in self._notes())
        return (f"<div><strong>{e(self.title)}</strong><table>{body}</table>"
                + (f"<ul>{notes}</ul>" if notes else "") + "</div>")

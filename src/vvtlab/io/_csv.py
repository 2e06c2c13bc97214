"""CSV records: written with Python's csv module, read with pandas' C parser (bounded memory).

The reader never builds Python lists of floats for a large file: the body is
parsed column-wise by ``pandas.read_csv`` (about 8 bytes per number), the
field count of every line is checked vectorized on the bytes, and a cell that
is not a number is located only when one exists.  Without pandas the plain
csv-module reader is used (slower, same results).
"""

from __future__ import annotations

import csv
import io as _io
import json
import math
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vvtlab.io._dialect import Dialect, detect_dialect, parse_units
from vvtlab.io._errors import RecordReadError
from vvtlab.io._record import Record, check_channel_count
from vvtlab.io._select import ImportOptions

__all__ = ["read_csv", "write_csv"]

_HEADER_TAG = "vvtlab-record"
_MAX_LINE = 1 << 20  # longest comment or header line, bytes


def write_csv(path: Path, record: Record, header: dict[str, Any]) -> None:
    names = ["t", *record.fast]
    for n in record.events:
        names += [f"{n}_t", n]
    columns: list[NDArray[np.float64]] = [record.time, *record.fast.values()]
    for ch in record.events.values():
        columns += [ch.times, ch.values]
    rows = max((c.size for c in columns), default=0)
    with open(path, "w", newline="", encoding="utf-8") as fh:
        fh.write(f"# {json.dumps(header, separators=(',', ':'))}\n")
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(names)
        lists = [c.tolist() for c in columns]
        for i in range(rows):
            w.writerow([repr(c[i]) if i < len(c) else "" for c in lists])


def _fail(path: Path, problem: str) -> RecordReadError:
    return RecordReadError(path, "csv", problem)


def _head(path: Path, fh: Any) -> tuple[str | None, str, int]:
    """Comment lines (the vvtlab header) and the header row; returns (json, row, lineno)."""
    head_json = None
    lineno = 0
    while True:
        raw = fh.readline(_MAX_LINE + 1)
        lineno += 1
        if len(raw) > _MAX_LINE:
            raise _fail(path, f"line {lineno} is longer than {_MAX_LINE} bytes; expected a "
                        "CSV header of column names")
        if lineno == 1 and raw.startswith(b"\xef\xbb\xbf"):
            raw = raw[3:]
        if not raw:
            raise _fail(path, "file is empty" if lineno == 1 else "file has no header row")
        text = _decode(path, raw, lineno)
        if text.startswith("#") or not text.strip():
            body = text[1:].strip()
            if body.startswith("{") and _HEADER_TAG in body:
                head_json = body
            continue
        return head_json, text, lineno


def _decode(path: Path, raw: bytes, lineno: int) -> str:
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise _fail(path, f"line {lineno} is not UTF-8 text (byte {raw[exc.start]:#04x} at "
                    f"column {exc.start + 1})") from None


def _check_text(path: Path, body: bytes, first_line: int) -> None:
    if body.isascii():
        return
    try:
        body.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = first_line + body.count(b"\n", 0, exc.start)
        raise _fail(path, f"line {line} is not UTF-8 text (byte {body[exc.start]:#04x})"
                    ) from None


def _line_numbers(path: Path, body: bytes, first_line: int, n_cols: int,
                  sep: str = ",") -> NDArray[np.int64]:
    """File line number of each non-blank body line; refuses a wrong field count."""
    buf = np.frombuffer(body, dtype=np.uint8)
    nl = np.flatnonzero(buf == 10)
    ends = nl if (buf.size and buf[-1] == 10) else np.append(nl, buf.size)
    starts = np.concatenate(([0], nl + 1))[: ends.size]
    length = ends - starts
    last = np.clip(ends - 1, 0, max(buf.size - 1, 0))
    blank = (length == 0) | ((length == 1) & (buf[last] == 13)) if buf.size else length == 0
    lines = np.flatnonzero(~blank)
    if b'"' not in body:  # quoted fields may hold separators: let the parser judge those
        commas = np.flatnonzero(buf == ord(sep))
        fields = np.searchsorted(commas, ends) - np.searchsorted(commas, starts) + 1
        bad = np.flatnonzero((fields != n_cols) & ~blank)
        if bad.size:
            k = int(bad[0])
            raise _fail(path, f"line {first_line + k} has {int(fields[k])} fields, the header "
                        f"has {n_cols}")
    return np.asarray(lines + first_line, dtype=np.int64)


def _cell_error(path: Path, name: str, cells: Any, lines: NDArray[np.int64],
                decimal: str = ".") -> RecordReadError:
    for i, cell in enumerate(cells):
        s = "" if cell is None or (isinstance(cell, float) and math.isnan(cell)) \
            else str(cell).strip()
        if not s:
            continue
        try:
            v = float(s.replace(",", ".") if decimal == "," and "." not in s else s)
        except ValueError:
            shown = s if len(s) <= 40 else s[:37] + "..."
            return _fail(path, f"line {int(lines[i]) if i < lines.size else '?'}, column "
                         f"{name!r}: {shown!r} is not a number")
        if not math.isfinite(v):
            return _fail(path, f"line {int(lines[i]) if i < lines.size else '?'}, column "
                         f"{name!r}: NaN or Inf is not allowed")
    return _fail(path, f"column {name!r} could not be read as numbers")


@dataclass(frozen=True)
class _Table:
    """A CSV split into its parts, before the numbers are parsed."""

    head_json: str | None
    names: list[str]
    use: list[str]
    units: dict[str, str]
    dialect: Dialect
    body: bytes
    lines: NDArray[np.int64]


def _prepare(path: Path, opts: ImportOptions | None) -> _Table:
    """Header, dialect (detected or given), units row and the line number of every row."""
    with open(path, "rb") as fh:
        head_json, header, header_line = _head(path, fh)
        body = fh.read()
    first = header_line + 1
    _check_text(path, body, first)
    o = opts if opts is not None else ImportOptions()
    if head_json is not None and o.sep is None and o.decimal is None and not o.units_row:
        dialect = Dialect()  # vvtlab's own files
    else:
        sample = body[:1 << 16].decode("utf-8", errors="replace").splitlines()
        dialect = detect_dialect(header, sample[:40],
                                 sep=o.sep, decimal=o.decimal, units_row=o.units_row)
    names = [h.strip() for h in next(csv.reader([header], delimiter=dialect.sep))]
    _check_names(path, names)
    units: dict[str, str] = {}
    if dialect.units_row:
        stripped = body.lstrip(b"\r\n")
        first += body[: len(body) - len(stripped)].count(b"\n")
        end = stripped.find(b"\n")
        row = (stripped if end < 0 else stripped[:end]).decode("utf-8").strip("\r")
        cells = parse_units(next(csv.reader([row], delimiter=dialect.sep), []))
        units = {n: u for n, u in zip(names, cells, strict=False) if u}
        body = b"" if end < 0 else stripped[end + 1:]
        first += 1
    lines = _line_numbers(path, body, first, len(names), dialect.sep)
    if lines.size == 0:
        raise _fail(path, "file has a header but no data rows")
    return _Table(head_json, names, _wanted(names, opts), units, dialect, body, lines)


def _wanted(names: list[str], opts: ImportOptions | None) -> list[str]:
    """The columns to parse: the channels asked for, their ``NAME_t`` and the time column."""
    if opts is None or opts.channels is None:
        return names
    keep = {opts.time_column or "t"}
    for _alias, source in opts.channels:
        keep.update((source, f"{source}_t"))
    return [n for n in names if n in keep]


def read_csv_columns(path: Path, opts: ImportOptions | None = None
                     ) -> tuple[str | None, dict[str, NDArray[np.float64]], dict[str, str]]:
    """The header JSON (or None), the columns (each cut after its last value), the units."""
    import pandas as pd

    tab = _prepare(path, opts)
    frame = pd.read_csv(_io.BytesIO(tab.body), header=None, names=tab.names, index_col=False,
                        usecols=tab.use, sep=tab.dialect.sep, decimal=tab.dialect.decimal,
                        keep_default_na=False, na_values=[""], skip_blank_lines=True,
                        engine="c")
    cols: dict[str, NDArray[np.float64]] = {}
    for name in tab.use:
        col = frame[name]
        if col.dtype.kind not in "fiu":
            raise _cell_error(path, name, col.to_numpy(dtype=object), tab.lines,
                              tab.dialect.decimal)
        vals = col.to_numpy(dtype=np.float64)
        if np.isinf(vals).any():
            raise _cell_error(path, name, col.to_numpy(dtype=object), tab.lines)
        cols[name] = _trim(path, name, vals, tab.lines)
    return tab.head_json, cols, tab.units


def _check_names(path: Path, names: list[str]) -> None:
    """Refuse an empty or repeated name, and more columns than a record holds (before the
    body is parsed); one pass over the names (a Counter), not one per name."""
    if not names or any(not h for h in names):
        raise _fail(path, "header row has an empty column name")
    if len(set(names)) != len(names):
        dup = sorted(h for h, k in Counter(names).items() if k > 1)
        shown = ", ".join(repr(h) for h in dup[:10]) + (f", ... ({len(dup)} in all)"
                                                         if len(dup) > 10 else "")
        raise _fail(path, f"duplicate column name(s) [{shown}]")
    try:
        check_channel_count(len(names), "the header row")
    except ValueError as exc:
        raise _fail(path, str(exc)) from None


def _trim(path: Path, name: str, vals: NDArray[np.float64],
          lines: NDArray[np.int64]) -> NDArray[np.float64]:
    """An empty cell is allowed only below a column's last value (event channels)."""
    empty = np.isnan(vals)
    if not empty.any():
        return vals
    filled = np.flatnonzero(~empty)
    last = int(filled[-1]) if filled.size else -1
    holes = np.flatnonzero(empty[: last + 1])
    if holes.size:
        raise _fail(path, f"column {name!r} has an empty cell at data row {int(holes[0]) + 1} "
                    f"(line {int(lines[holes[0]])}) before its last value")
    return np.ascontiguousarray(vals[: last + 1])


def read_csv_columns_plain(path: Path, opts: ImportOptions | None = None
                           ) -> tuple[str | None, dict[str, NDArray[np.float64]], dict[str, str]]:
    """The same as :func:`read_csv_columns` with the csv module (no pandas)."""
    tab = _prepare(path, opts)
    csv.field_size_limit(max(csv.field_size_limit(), len(tab.body) + 1))
    rows = [r for r in csv.reader(_io.StringIO(tab.body.decode("utf-8")),
                                  delimiter=tab.dialect.sep)
            if r and any(c.strip() for c in r)]
    comma = tab.dialect.decimal == ","
    cols: dict[str, NDArray[np.float64]] = {}
    index = {n: j for j, n in enumerate(tab.names)}
    for name in tab.use:
        j = index[name]
        cells = [r[j].strip() if j < len(r) else "" for r in rows]
        vals = np.full(len(cells), np.nan)
        for i, s in enumerate(cells):
            if s:
                try:
                    vals[i] = float(s.replace(",", ".") if comma else s)
                except ValueError:
                    raise _cell_error(path, name, cells, tab.lines,
                                      tab.dialect.decimal) from None
        if np.isinf(vals).any() or any(s and math.isnan(v) for s, v in
                                       zip(cells, vals, strict=True)):
            raise _cell_error(path, name, cells, tab.lines)
        cols[name] = _trim(path, name, vals, tab.lines)
    return tab.head_json, cols, tab.units


def read_csv(path: Path, opts: ImportOptions | None = None
             ) -> tuple[str | None, dict[str, NDArray[np.float64]], dict[str, str]]:
    """CSV columns with pandas when it is installed, else with the csv module."""
    try:
        import pandas  # noqa: F401
    except ImportError:  # pragma: no cover - pandas is in the dev environment
        return read_csv_columns_plain(path, opts)
    return read_csv_columns(path, opts)

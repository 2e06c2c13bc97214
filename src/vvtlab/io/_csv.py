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
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vvtlab.io._errors import RecordReadError
from vvtlab.io._record import Record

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


def _head(path: Path, fh: Any) -> tuple[str | None, list[str], int]:
    """Comment lines (the vvtlab header) and the header row; returns (json, names, lineno)."""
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
        names = [h.strip() for h in next(csv.reader([text]))]
        return head_json, names, lineno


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


def _line_numbers(path: Path, body: bytes, first_line: int, n_cols: int) -> NDArray[np.int64]:
    """File line number of each non-blank body line; refuses a wrong field count."""
    buf = np.frombuffer(body, dtype=np.uint8)
    nl = np.flatnonzero(buf == 10)
    ends = nl if (buf.size and buf[-1] == 10) else np.append(nl, buf.size)
    starts = np.concatenate(([0], nl + 1))[: ends.size]
    length = ends - starts
    last = np.clip(ends - 1, 0, max(buf.size - 1, 0))
    blank = (length == 0) | ((length == 1) & (buf[last] == 13)) if buf.size else length == 0
    lines = np.flatnonzero(~blank)
    if b'"' not in body:  # quoted fields may hold commas: let the parser judge those
        commas = np.flatnonzero(buf == 44)
        fields = np.searchsorted(commas, ends) - np.searchsorted(commas, starts) + 1
        bad = np.flatnonzero((fields != n_cols) & ~blank)
        if bad.size:
            k = int(bad[0])
            raise _fail(path, f"line {first_line + k} has {int(fields[k])} fields, the header "
                        f"has {n_cols}")
    return np.asarray(lines + first_line, dtype=np.int64)


def _cell_error(path: Path, name: str, cells: Any, lines: NDArray[np.int64]) -> RecordReadError:
    for i, cell in enumerate(cells):
        s = "" if cell is None or (isinstance(cell, float) and math.isnan(cell)) \
            else str(cell).strip()
        if not s:
            continue
        try:
            v = float(s)
        except ValueError:
            shown = s if len(s) <= 40 else s[:37] + "..."
            return _fail(path, f"line {int(lines[i]) if i < lines.size else '?'}, column "
                         f"{name!r}: {shown!r} is not a number")
        if not math.isfinite(v):
            return _fail(path, f"line {int(lines[i]) if i < lines.size else '?'}, column "
                         f"{name!r}: NaN or Inf is not allowed")
    return _fail(path, f"column {name!r} could not be read as numbers")


def read_csv_columns(path: Path) -> tuple[str | None, dict[str, NDArray[np.float64]]]:
    """The header JSON (or None) and the columns, each cut after its last value."""
    import pandas as pd

    with open(path, "rb") as fh:
        head_json, names, header_line = _head(path, fh)
        _check_names(path, names)
        body = fh.read()
    first = header_line + 1
    _check_text(path, body, first)
    lines = _line_numbers(path, body, first, len(names))
    if lines.size == 0:
        raise _fail(path, "file has a header but no data rows")
    frame = pd.read_csv(_io.BytesIO(body), header=None, names=names, index_col=False,
                        keep_default_na=False, na_values=[""], skip_blank_lines=True,
                        engine="c")
    cols: dict[str, NDArray[np.float64]] = {}
    for name in names:
        col = frame[name]
        if col.dtype.kind not in "fiu":
            raise _cell_error(path, name, col.to_numpy(dtype=object), lines)
        vals = col.to_numpy(dtype=np.float64)
        if np.isinf(vals).any():
            raise _cell_error(path, name, col.to_numpy(dtype=object), lines)
        cols[name] = _trim(path, name, vals, lines)
    return head_json, cols


def _check_names(path: Path, names: list[str]) -> None:
    if not names or any(not h for h in names):
        raise _fail(path, "header row has an empty column name")
    if len(set(names)) != len(names):
        dup = sorted({h for h in names if names.count(h) > 1})
        raise _fail(path, f"duplicate column name(s) {dup}")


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


def read_csv_columns_plain(path: Path) -> tuple[str | None, dict[str, NDArray[np.float64]]]:
    """The same as :func:`read_csv_columns` with the csv module (no pandas)."""
    with open(path, "rb") as fh:
        head_json, names, header_line = _head(path, fh)
        _check_names(path, names)
        body = fh.read()
    first = header_line + 1
    _check_text(path, body, first)
    lines = _line_numbers(path, body, first, len(names))
    if lines.size == 0:
        raise _fail(path, "file has a header but no data rows")
    csv.field_size_limit(max(csv.field_size_limit(), len(body) + 1))
    rows = [r for r in csv.reader(_io.StringIO(body.decode("utf-8")))
            if r and any(c.strip() for c in r)]
    cols: dict[str, NDArray[np.float64]] = {}
    for j, name in enumerate(names):
        cells = [r[j].strip() if j < len(r) else "" for r in rows]
        vals = np.full(len(cells), np.nan)
        for i, s in enumerate(cells):
            if s:
                try:
                    vals[i] = float(s)
                except ValueError:
                    raise _cell_error(path, name, cells, lines) from None
        if np.isinf(vals).any() or any(s and math.isnan(v) for s, v in
                                       zip(cells, vals, strict=True)):
            raise _cell_error(path, name, cells, lines)
        cols[name] = _trim(path, name, vals, lines)
    return head_json, cols


def read_csv(path: Path) -> tuple[str | None, dict[str, NDArray[np.float64]]]:
    """CSV columns with pandas when it is installed, else with the csv module."""
    try:
        import pandas  # noqa: F401
    except ImportError:  # pragma: no cover - pandas is in the dev environment
        return read_csv_columns_plain(path)
    return read_csv_columns(path)

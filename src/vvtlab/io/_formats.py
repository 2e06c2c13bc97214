"""Reading and writing :class:`Record` as CSV, NPZ, MATLAB .mat and MDF4.

Layout in every format (docs/conventions.md): the fast grid's times are
``t``; a fast channel is stored under its name; an event channel ``NAME`` is
stored as ``NAME`` (values) and ``NAME_t`` (times).  vvtlab also stores a
small JSON header (``dt``, ``t0``, channel roles, units, metadata) so its own
files round-trip exactly; files from elsewhere are read without it.
"""

from __future__ import annotations

import csv
import html
import io as _io
import json
import math
import os
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from vvtlab.io._atomic import atomic_path
from vvtlab.io._record import EventChannel, Record

__all__ = ["RecordFormat", "read_record", "write_record"]

RecordFormat = Literal["csv", "npz", "mat", "mdf"]
_FORMATS: tuple[str, ...] = ("csv", "npz", "mat", "mdf")
_EXT: dict[str, str] = {".csv": "csv", ".txt": "csv", ".npz": "npz", ".mat": "mat",
                        ".mf4": "mdf", ".mdf": "mdf"}
_HEADER_TAG = "vvtlab-record"
_META_VAR = "vvtlab_meta"
_MAT_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,62}$")


def _format_of(path: Path, fmt: str | None) -> str:
    if fmt is not None:
        if fmt not in _FORMATS:
            raise ValueError(f"fmt must be one of {list(_FORMATS)}, got {fmt!r}")
        return fmt
    ext = path.suffix.lower()
    if ext not in _EXT:
        raise ValueError(f"cannot tell the file format from the extension {ext!r} of {path}; "
                         f"use one of {sorted(_EXT)} or pass fmt=")
    return _EXT[ext]


def _header(record: Record) -> dict[str, Any]:
    return {"format": _HEADER_TAG, "version": 1, "dt": record.dt, "t0": record.t0,
            "fast": list(record.fast), "events": list(record.events),
            "units": dict(record.units), "metadata": dict(record.metadata)}


def _parse_header(text: str, source: str) -> dict[str, Any]:
    try:
        head = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{source}: corrupt vvtlab header ({exc.msg})") from exc
    if not isinstance(head, dict) or head.get("format") != _HEADER_TAG:
        raise ValueError(f"{source}: corrupt vvtlab header")
    return head


def _infer_dt(t: NDArray[np.float64], source: str) -> tuple[float, float]:
    if t.size < 2:
        raise ValueError(f"{source}: the time column needs at least 2 samples to give dt")
    d = np.diff(t)
    if np.any(d <= 0):
        k = int(np.flatnonzero(d <= 0)[0])
        raise ValueError(f"{source}: time column 't' is not increasing at row {k + 1}")
    dt = float((t[-1] - t[0]) / (t.size - 1))
    if np.max(np.abs(d - dt)) > 1e-6 * max(dt, 1e-12) + 1e-9:
        raise ValueError(f"{source}: time column is not uniform (steps from {d.min()} to "
                         f"{d.max()} s); put slow or event channels in NAME/NAME_t columns")
    return dt, float(t[0])


def _assemble(source: str, columns: Mapping[str, NDArray[np.float64]], *,
              head: dict[str, Any] | None, dt: float | None, time_column: str | None,
              units: Mapping[str, str] | None = None) -> Record:
    """Build a Record from named 1-D columns (event value/time pairs by suffix)."""
    cols = dict(columns)
    if head is not None:
        rec_dt, t0 = float(head["dt"]), float(head["t0"])
        fast_names = [str(x) for x in head["fast"]]
        event_names = [str(x) for x in head["events"]]
        missing = [n for n in fast_names + event_names if n not in cols]
        missing += [f"{n}_t" for n in event_names if f"{n}_t" not in cols]
        if missing:
            raise ValueError(f"{source}: header names channel(s) {missing} the file lacks")
        fast = {n: cols[n] for n in fast_names}
        events = {n: EventChannel(cols[f"{n}_t"], cols[n]) for n in event_names}
        return Record(dt=rec_dt, t0=t0, fast=fast, events=events,
                      units=dict(head.get("units", {})), metadata=dict(head.get("metadata", {})))
    tcol = time_column or "t"
    event_names = [n[:-2] for n in cols if n.endswith("_t") and n[:-2] in cols]
    fast_names = [n for n in cols if n != tcol and n not in event_names
                  and not (n.endswith("_t") and n[:-2] in event_names)]
    if tcol in cols:
        rec_dt, t0 = _infer_dt(cols[tcol], source)
        if dt is not None and abs(dt - rec_dt) > 1e-6 * dt:
            raise ValueError(f"{source}: dt={dt} disagrees with the time column's "
                             f"step {rec_dt}")
    elif time_column is not None:
        raise KeyError(f"{source}: no time column {time_column!r}; columns are {list(cols)}")
    elif dt is None:
        raise ValueError(f"{source}: the file has no time column 't'; pass dt= (the sample "
                         "period in s) or time_column=")
    else:
        rec_dt, t0 = float(dt), 0.0
    if dt is not None:
        rec_dt = float(dt)
    fast = {n: cols[n] for n in fast_names}
    events = {n: EventChannel(cols[f"{n}_t"], cols[n]) for n in event_names}
    units = {k: v for k, v in dict(units or {}).items() if k in fast or k in events}
    return Record(dt=rec_dt, t0=t0, fast=fast, events=events, units=units)


# ----------------------------------------------------------------------------- CSV

def _write_csv(path: Path, record: Record) -> None:
    names = ["t", *record.fast]
    for n in record.events:
        names += [f"{n}_t", n]
    columns: list[NDArray[np.float64]] = [record.time, *record.fast.values()]
    for ch in record.events.values():
        columns += [ch.times, ch.values]
    rows = max((c.size for c in columns), default=0)
    with open(path, "w", newline="", encoding="utf-8") as fh:
        fh.write(f"# {json.dumps(_header(record), separators=(',', ':'))}\n")
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(names)
        lists = [c.tolist() for c in columns]
        for i in range(rows):
            w.writerow([repr(c[i]) if i < len(c) else "" for c in lists])


def _read_csv(path: Path, *, dt: float | None, time_column: str | None) -> Record:
    source = str(path)
    text = path.read_text(encoding="utf-8-sig")
    if not text.strip():
        raise ValueError(f"{source}: file is empty")
    head: dict[str, Any] | None = None
    lines = text.splitlines()
    body_start = 0
    while body_start < len(lines) and (lines[body_start].startswith("#")
                                       or not lines[body_start].strip()):
        line = lines[body_start][1:].strip()
        if line.startswith("{") and _HEADER_TAG in line:
            head = _parse_header(line, source)
        body_start += 1
    reader = csv.reader(_io.StringIO("\n".join(lines[body_start:])))
    try:
        names = [h.strip() for h in next(reader)]
    except StopIteration:
        raise ValueError(f"{source}: file has no header row") from None
    if not names or any(not h for h in names):
        raise ValueError(f"{source}: header row has an empty column name")
    if len(set(names)) != len(names):
        dup = sorted({h for h in names if names.count(h) > 1})
        raise ValueError(f"{source}: duplicate column name(s) {dup}")
    raw: list[list[float | None]] = [[] for _ in names]
    for lineno, row in enumerate(reader, start=body_start + 2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != len(names):
            raise ValueError(f"{source}: line {lineno} has {len(row)} fields, the header has "
                             f"{len(names)}")
        for j, cell in enumerate(row):
            cell = cell.strip()
            if not cell:
                raw[j].append(None)
                continue
            try:
                val = float(cell)
            except ValueError:
                raise ValueError(f"{source}: line {lineno}, column {names[j]!r}: "
                                 f"{cell!r} is not a number") from None
            if not math.isfinite(val):
                raise ValueError(f"{source}: line {lineno}, column {names[j]!r}: "
                                 f"NaN or Inf is not allowed")
            raw[j].append(val)
    if not raw[0]:
        raise ValueError(f"{source}: file has a header but no data rows")
    cols: dict[str, NDArray[np.float64]] = {}
    for name, vals in zip(names, raw, strict=True):
        # an empty cell is allowed only below a column's last sample (event channels)
        last = max((i for i, v in enumerate(vals) if v is not None), default=-1)
        holes = [i for i in range(last + 1) if vals[i] is None]
        if holes:
            raise ValueError(f"{source}: column {name!r} has an empty cell at data row "
                             f"{holes[0] + 1} before its last value")
        cols[name] = np.array(vals[: last + 1], dtype=np.float64)
    fast_like = [n for n in names if not (n.endswith("_t") or f"{n}_t" in cols)]
    lengths = {n: cols[n].size for n in fast_like}
    if head is None and len(set(lengths.values())) > 1:
        raise ValueError(f"{source}: fast columns have different lengths {lengths}; "
                         + _event_naming_hint(lengths))
    for n in names:
        if n.endswith("_t") and n[:-2] in cols and cols[n].size != cols[n[:-2]].size:
            raise ValueError(f"{source}: event channel {n[:-2]!r} has {cols[n[:-2]].size} "
                             f"values but {cols[n].size} times")
    return _assemble(source, cols, head=head, dt=dt, time_column=time_column)


def _event_naming_hint(lengths: dict[str, int]) -> str:
    """The naming rule for event channels, with the rename that would apply it."""
    longest = max(lengths.values())
    short = [n for n, k in lengths.items() if k < longest]
    rule = ("an event channel NAME (e.g. the cam phase at crank events) needs its sample "
            "times in a column named NAME_t (phase with phase_t)")
    pairs = [(a, b) for a in short for b in short
             if a != b and lengths[a] == lengths[b] and "t" in a.lower()]
    if pairs:
        times, values = pairs[0]
        return (f"{rule}: rename column {times!r} to {values + '_t'!r} if it holds the "
                f"times of {values!r}")
    return f"{rule}; shorter columns: {', '.join(repr(n) for n in short)}"


# ----------------------------------------------------------------------------- NPZ

def _write_npz(path: Path, record: Record) -> None:
    arrays: dict[str, Any] = {"t": record.time}
    arrays.update(record.fast)
    for n, ch in record.events.items():
        arrays[f"{n}_t"] = ch.times
        arrays[n] = ch.values
    arrays[_META_VAR] = np.array(json.dumps(_header(record)))
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)


def _read_npz(path: Path, *, dt: float | None, time_column: str | None) -> Record:
    source = str(path)
    if path.stat().st_size == 0:
        raise ValueError(f"{source}: file is empty")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except (ValueError, OSError) as exc:
        raise ValueError(f"{source}: not a readable NPZ file ({exc})") from exc
    head = None
    if _META_VAR in arrays:
        head = _parse_header(str(arrays.pop(_META_VAR)), source)
    cols = {k: np.asarray(v, dtype=np.float64).ravel() for k, v in arrays.items()}
    return _assemble(source, cols, head=head, dt=dt, time_column=time_column)


# ----------------------------------------------------------------------------- MAT

def _write_mat(path: Path, record: Record) -> None:
    import scipy.io

    names = ["t", *record.fast]
    for n in record.events:
        names += [n, f"{n}_t"]
    bad = [n for n in names if not _MAT_NAME.match(n)]
    if bad:
        raise ValueError(f"record: channel name(s) {bad} are not valid MATLAB variable names "
                         "(a letter, then letters, digits or '_', at most 63)")
    data: dict[str, Any] = {"t": record.time}
    data.update(record.fast)
    for n, ch in record.events.items():
        data[n] = ch.values
        data[f"{n}_t"] = ch.times
    data[_META_VAR] = json.dumps(_header(record))
    with open(path, "wb") as fh:
        scipy.io.savemat(fh, data, oned_as="column", do_compression=True)


def _read_mat(path: Path, *, dt: float | None, time_column: str | None) -> Record:
    import scipy.io

    source = str(path)
    if path.stat().st_size == 0:
        raise ValueError(f"{source}: file is empty")
    raw: dict[str, Any]
    try:
        raw = scipy.io.loadmat(str(path), squeeze_me=True, chars_as_strings=True)
    except NotImplementedError:
        raw = _read_mat73(path)
    except (ValueError, TypeError, OSError) as exc:
        raise ValueError(f"{source}: not a readable MATLAB file ({exc})") from exc
    head = None
    if _META_VAR in raw:
        head = _parse_header(str(raw.pop(_META_VAR)), source)
    cols: dict[str, NDArray[np.float64]] = {}
    for k, v in raw.items():
        if k.startswith("__"):
            continue
        arr = np.asarray(v)
        if arr.dtype.kind not in "fiub":
            continue  # strings, structs, cells: not channels
        cols[k] = arr.astype(np.float64).ravel()
    return _assemble(source, cols, head=head, dt=dt, time_column=time_column)


def _read_mat73(path: Path) -> dict[str, Any]:
    try:
        import h5py
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ValueError(f"{path}: MATLAB v7.3 files need h5py (pip install 'vvtlab[hdf5]')"
                         ) from exc
    out: dict[str, Any] = {}
    with h5py.File(path, "r") as fh:
        for k, ds in fh.items():
            if not isinstance(ds, h5py.Dataset):
                continue
            arr = np.asarray(ds[()])
            if ds.attrs.get("MATLAB_class", b"") in (b"char", "char"):
                out[k] = "".join(chr(int(c)) for c in arr.ravel())
            else:
                out[k] = arr
    return out


# ----------------------------------------------------------------------------- MDF4

def _write_mdf(path: Path, record: Record) -> None:
    try:
        from asammdf import MDF, Signal
    except ImportError as exc:
        raise ValueError("writing MDF4 needs asammdf: pip install 'vvtlab[mdf]'") from exc
    mdf = MDF(version="4.10")
    t = record.time
    fast = [Signal(samples=v, timestamps=t, name=n, unit=record.units.get(n, ""))
            for n, v in record.fast.items()]
    if fast:
        mdf.append(fast, comment="vvtlab fast channels")
    for n, ch in record.events.items():
        mdf.append([Signal(samples=ch.values, timestamps=ch.times, name=n,
                           unit=record.units.get(n, ""))], comment=f"vvtlab event channel {n}")
    mdf.header.comment = json.dumps(_header(record))
    mdf.save(str(path), overwrite=True)
    mdf.close()


def _read_mdf(path: Path, *, dt: float | None, time_column: str | None) -> Record:
    try:
        from asammdf import MDF
    except ImportError as exc:
        raise ValueError("reading MDF4 needs asammdf: pip install 'vvtlab[mdf]'") from exc
    source = str(path)
    if path.stat().st_size == 0:
        raise ValueError(f"{source}: file is empty")
    try:
        mdf = MDF(str(path))
    except Exception as exc:  # asammdf raises many kinds for a bad file
        raise ValueError(f"{source}: not a readable MDF file ({exc})") from exc
    try:
        head = None
        comment = html.unescape(str(mdf.header.comment or ""))
        m = re.search(r"\{.*\}", comment, re.S)
        if m and _HEADER_TAG in m.group(0):
            head = _parse_header(m.group(0), source)
        signals: dict[str, tuple[NDArray[np.float64], NDArray[np.float64], str]] = {}
        groups: list[Any] = list(mdf.groups)
        for gi, group in enumerate(groups):
            for ci, ch in enumerate(group.channels):
                if ci == 0 and ch.channel_type == 2:  # master (time) channel
                    continue
                sig = mdf.get(ch.name, group=gi, index=ci)
                if sig.samples.dtype.kind not in "fiub" or sig.samples.ndim != 1:
                    continue
                signals[ch.name] = (np.asarray(sig.timestamps, dtype=np.float64),
                                    np.asarray(sig.samples, dtype=np.float64), str(sig.unit))
    finally:
        mdf.close()
    units = {k: u for k, (_, _, u) in signals.items() if u}
    if head is not None:
        cols: dict[str, NDArray[np.float64]] = {}
        for n, (ts, v, _) in signals.items():
            cols[n] = v
            if n in head["events"]:
                cols[f"{n}_t"] = ts
        return _assemble(source, cols, head=head, dt=dt, time_column=None)
    # foreign file: the channels sharing the longest uniform time base are fast
    if not signals:
        raise ValueError(f"{source}: no numeric channels")
    best = max(signals.values(), key=lambda s: s[0].size)[0]
    cols = {"t": best}
    for n, (ts, v, _) in signals.items():
        if ts.size == best.size and np.array_equal(ts, best):
            cols[n] = v
        else:
            cols[n], cols[f"{n}_t"] = v, ts
    return _assemble(source, cols, head=None, dt=dt, time_column=None, units=units)


# ----------------------------------------------------------------------------- API

_WRITERS = {"csv": _write_csv, "npz": _write_npz, "mat": _write_mat, "mdf": _write_mdf}
_READERS = {"csv": _read_csv, "npz": _read_npz, "mat": _read_mat, "mdf": _read_mdf}


def write_record(path: str | os.PathLike[str], record: Record, *,
                 fmt: RecordFormat | None = None) -> Path:
    """Write a :class:`Record` to CSV, NPZ, MATLAB .mat (v5) or MDF4, atomically.

    Parameters
    ----------
    path : path-like
        Destination; the format follows the extension (``.csv``, ``.npz``,
        ``.mat``, ``.mf4``) unless ``fmt`` is given.
    record : Record
        The data to write.
    fmt : {"csv", "npz", "mat", "mdf"}, optional
        Format, overriding the extension.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    ValueError
        Unknown format, or channel names the format cannot hold.  On any
        error no file (and no partial file) is left at ``path``.
    """
    p = Path(path)
    kind = _format_of(p, fmt)
    if not isinstance(record, Record):
        raise TypeError(f"record must be a vvtlab.io.Record, got {type(record).__name__}")
    with atomic_path(p) as tmp:
        _WRITERS[kind](tmp, record)
    return p


def read_record(path: str | os.PathLike[str], *, fmt: RecordFormat | None = None,
                dt: float | None = None, time_column: str | None = None,
                channels: Sequence[str] | None = None) -> Record:
    """Read a :class:`Record` from CSV, NPZ, MATLAB .mat (v5, or v7.3 with h5py) or MDF4.

    Parameters
    ----------
    path : path-like
        Source file; the format follows the extension unless ``fmt`` is given.
    fmt : {"csv", "npz", "mat", "mdf"}, optional
        Format, overriding the extension.
    dt : float, optional
        Fast-grid period, s, for files without a time column (e.g. a DaISy
        CSV); checked against the time column when both exist.
    time_column : str, optional
        Name of the fast grid's time column if it is not ``t`` (e.g. ``ts``).
    channels : sequence of str, optional
        Channels that must be present; a missing one raises ``KeyError``.

    Returns
    -------
    Record

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    ValueError
        Empty file, NaN/Inf, non-increasing or non-uniform times, columns of
        different lengths, unreadable content.
    KeyError
        A channel in ``channels`` (or ``time_column``) is not in the file.

    Examples
    --------
    >>> import numpy as np, os, tempfile
    >>> from vvtlab.io import Record, read_record, write_record
    >>> p = os.path.join(tempfile.mkdtemp(), "run.csv")
    >>> _ = write_record(p, Record(dt=0.005, fast={"u": np.arange(3.0)}))
    >>> read_record(p)["u"].tolist()
    [0.0, 1.0, 2.0]
    """
    p = Path(path)
    kind = _format_of(p, fmt)
    if not p.is_file():
        raise FileNotFoundError(f"no such file: {p}")
    if dt is not None and (not math.isfinite(float(dt)) or float(dt) <= 0):
        raise ValueError(f"dt must be a positive sample period in s, got {dt!r}")
    rec = _READERS[kind](p, dt=None if dt is None else float(dt), time_column=time_column)
    for name in channels or ():
        if name not in rec.channels:
            raise KeyError(f"{p}: unknown column {name!r}; the file has {list(rec.channels)}")
    return rec

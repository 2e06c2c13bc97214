"""Reading and writing :class:`Record` as CSV, NPZ, MATLAB .mat and MDF4.

Layout in every format (docs/conventions.md): the fast grid's times are
``t``; a fast channel is stored under its name; an event channel ``NAME`` is
stored as ``NAME`` (values) and ``NAME_t`` (times).  vvtlab also stores a
small JSON header (``dt``, ``t0``, channel roles, units, metadata) so its own
files round-trip exactly; files from elsewhere are read without it.
"""

from __future__ import annotations

import contextlib
import gc
import html
import importlib.util
import json
import logging
import math
import os
import re
import stat
import sys
import warnings
import zipfile
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from vvtlab._validate import check_choice, check_number, check_positive, one_line
from vvtlab.io._atomic import atomic_path
from vvtlab.io._csv import read_csv, write_csv
from vvtlab.io._errors import RecordReadError
from vvtlab.io._grid import Series, build_record
from vvtlab.io._isolate import default_isolation, read_isolated
from vvtlab.io._limits import DEFAULT_LIMITS, ReadLimits, limits_from_environment
from vvtlab.io._mdf import read_foreign_mdf
from vvtlab.io._parquet import read_parquet_columns, write_parquet
from vvtlab.io._record import EventChannel, Record, check_channel_count
from vvtlab.io._select import ImportOptions, check_alias, parse_channels, select_from_record

__all__ = ["EXTRA_SUFFIXES", "RecordFormat", "check_record_format", "read_direct", "read_record",
           "read_record_isolated", "write_record"]

RecordFormat = Literal["csv", "npz", "mat", "mdf", "parquet"]
_FORMATS: tuple[str, ...] = ("csv", "npz", "mat", "mdf", "parquet")
_EXT: dict[str, str] = {".csv": "csv", ".txt": "csv", ".npz": "npz", ".mat": "mat",
                        ".mf4": "mdf", ".mdf": "mdf", ".parquet": "parquet", ".pq": "parquet"}
_HEADER_TAG = "vvtlab-record"
_META_VAR = "vvtlab_meta"
_MAT_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,62}$")


def _format_of(path: Path, fmt: str | None) -> str:
    if fmt is not None:
        check_choice(fmt, "fmt", list(_FORMATS))
        return fmt
    ext = path.suffix.lower()
    if ext not in _EXT:
        raise ValueError(f"cannot tell the file format from the extension {ext!r} of {path}; "
                         f"use one of {sorted(_EXT)} or pass fmt=")
    return _EXT[ext]


#: The optional modules each format needs, and the extra that installs them.
_NEEDS: dict[str, tuple[tuple[str, ...], str, str]] = {
    "mdf": (("asammdf",), "mdf", "MDF4"),
    "parquet": (("pyarrow",), "parquet", "Parquet"),
}
#: File suffixes whose record format needs an optional extra (:func:`check_record_format`).
EXTRA_SUFFIXES: tuple[str, ...] = tuple(e for e, kind in _EXT.items() if kind in _NEEDS)


def check_record_format(path: str | os.PathLike[str], *, fmt: str | None = None,
                        mode: Literal["read", "write"] = "write") -> str:
    """The record format of ``path`` (or ``fmt``), once its optional dependency is known
    to be installed.

    Call it before the work whose result is written there, so that a missing
    extra is reported at once, not after a long computation.

    Parameters
    ----------
    path : path-like
        The file; the format follows its extension unless ``fmt`` is given.
    fmt : {"csv", "npz", "mat", "mdf", "parquet"}, optional
        Format, overriding the extension.
    mode : {"read", "write"}
        What the caller is about to do (only the message differs).

    Returns
    -------
    str
        The format.

    Raises
    ------
    ValueError
        Unknown format, or the package the format needs is not installed (the
        message names it and the extra: ``pip install 'vvtlab[mdf]'``).

    Examples
    --------
    >>> check_record_format("run.csv")
    'csv'
    """
    check_choice(mode, "mode", ["read", "write"])
    kind = _format_of(Path(path), fmt)
    if kind in _NEEDS:
        modules, extra, name = _NEEDS[kind]
        missing = [m for m in modules if importlib.util.find_spec(m) is None]
        if missing:
            verb = "reading" if mode == "read" else "writing"
            raise ValueError(f"{verb} {name} ({os.fspath(path)}) needs {', '.join(missing)}, "
                             f"which is not installed: pip install 'vvtlab[{extra}]'")
    return kind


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
    for key, kinds, what in (("dt", None, "a number"), ("t0", None, "a number"),
                             ("fast", list, "a list of names"),
                             ("events", list, "a list of names"),
                             ("units", dict, "an object"), ("metadata", dict, "an object")):
        value = head.get(key, {} if key in ("units", "metadata") else None)
        try:
            if kinds is None:
                check_number(value, key)
            elif not isinstance(value, kinds):
                raise TypeError(what)
        except (TypeError, ValueError):
            raise ValueError(f"{source}: corrupt vvtlab header: {key!r} must be {what}, got "
                             f"{one_line(repr(value), 40)}") from None
    if not all(isinstance(n, str) for n in [*head["fast"], *head["events"]]):
        raise ValueError(f"{source}: corrupt vvtlab header: channel names must be strings")
    return head


def _assemble(source: str, columns: Mapping[str, NDArray[np.float64]], *,
              head: dict[str, Any] | None, opts: ImportOptions, reader: str,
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
        rec = Record(dt=rec_dt, t0=t0, fast=fast, events=events,
                     units=dict(head.get("units", {})), metadata=dict(head.get("metadata", {})))
        return select_from_record(rec, opts, source, reader)
    return build_record(source, reader, _column_series(source, cols, opts, reader, units),
                        fast=opts.fast, dt=opts.dt, snap=opts.snap, default_raster="t")


def _column_series(source: str, cols: dict[str, NDArray[np.float64]], opts: ImportOptions,
                   reader: str, units: Mapping[str, str] | None) -> list[Series]:
    """The columns of a foreign table as series: ``t`` (or ``time_column``) and ``NAME_t``."""
    tcol = opts.time_column or "t"
    event_names = {n[:-2] for n in cols if n.endswith("_t") and n[:-2] in cols}  # sets:
    values = [n for n in cols if n != tcol and not (n.endswith("_t") and n[:-2] in cols)]
    value_set = set(values)  # linear in the number of columns, however wide the file
    if tcol in cols:
        grid = cols[tcol]
    elif opts.time_column is not None:
        raise KeyError(one_line(f"{source}: no time column {opts.time_column!r}; columns "
                                f"are {list(cols)}"))
    elif opts.dt is None and any(n not in event_names for n in values):
        raise ValueError(f"{source}: the file has no time column 't' (its columns: "
                         f"{', '.join(cols)}); pass dt= (the sample period in s) or "
                         "time_column=")
    else:
        lengths = [cols[n].size for n in values if n not in event_names] or [0]
        grid = np.arange(max(lengths), dtype=np.float64) * float(opts.dt or 1.0)
    wanted = opts.channels if opts.channels is not None else [(n, n) for n in values]
    out = []
    for alias, name in wanted:
        if name not in value_set:
            raise KeyError(one_line(f"{source}: unknown column {name!r}; the file has "
                                    f"{values}"))
        check_alias(alias, name, source, reader)
        event = name in event_names
        out.append(Series(alias=alias, source=name, raster=name if event else "t",
                          times=cols[f"{name}_t"] if event else grid, values=cols[name],
                          unit=dict(units or {}).get(name, "")))
    return out


# ----------------------------------------------------------------------------- CSV

def _write_csv(path: Path, record: Record) -> None:
    write_csv(path, record, _header(record))


def _read_csv(path: Path, opts: ImportOptions, limits: ReadLimits) -> Record:
    source = str(path)
    head_json, cols, units = read_csv(path, opts)
    head = None if head_json is None else _parse_header(head_json, source)
    names = list(cols)
    fast_like = [n for n in names if not (n.endswith("_t") or f"{n}_t" in cols)]
    lengths = {n: cols[n].size for n in fast_like}
    if head is None and len(set(lengths.values())) > 1:
        raise ValueError(f"{source}: fast columns have different lengths {lengths}; "
                         + _event_naming_hint(lengths))
    for n in names:
        if n.endswith("_t") and n[:-2] in cols and cols[n].size != cols[n[:-2]].size:
            raise ValueError(f"{source}: event channel {n[:-2]!r} has {cols[n[:-2]].size} "
                             f"values but {cols[n].size} times")
    return _assemble(source, cols, head=head, opts=opts, reader="csv", units=units)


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


def _numeric_column(source: str, name: str, value: Any) -> NDArray[np.float64] | None:
    """A channel as float64, None for non-numeric entries; complex data is refused."""
    arr = np.asarray(value)
    if arr.dtype.kind == "c":
        raise ValueError(f"{source}: channel {name!r} holds complex numbers; vvtlab channels "
                         "are real (store the real and imaginary parts as two channels)")
    if arr.dtype.kind not in "fiub":
        return None
    return np.asarray(arr, dtype=np.float64).ravel()


def _read_npz(path: Path, opts: ImportOptions, limits: ReadLimits) -> Record:
    source = str(path)
    if path.stat().st_size == 0:
        raise ValueError(f"{source}: file is empty")
    with zipfile.ZipFile(path) as zf:  # declared sizes bound the memory before reading
        members = zf.infolist()
        declared = sum(i.file_size for i in members)
    check_channel_count(len(members), f"{source}: the archive")
    if declared > limits.memory_bytes:
        raise ValueError(f"{source}: the archive declares {declared / 2**20:.0f} MiB of "
                         f"arrays, over ReadLimits.memory_bytes "
                         f"({limits.memory_bytes / 2**20:.0f} MiB)")
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    head = None
    if _META_VAR in arrays:
        head = _parse_header(str(arrays.pop(_META_VAR)), source)
    cols = {}
    for k, v in arrays.items():
        col = _numeric_column(source, k, v)
        if col is None:
            raise ValueError(f"{source}: array {k!r} has dtype {np.asarray(v).dtype}, "
                             "expected numbers")
        cols[k] = col
    return _assemble(source, cols, head=head, opts=opts, reader="npz")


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


def _bound(source: str, what: str, nbytes: float, limits: ReadLimits) -> None:
    if nbytes > limits.memory_bytes:
        raise ValueError(f"{source}: {what} declares {nbytes / 2**20:.0f} MiB of data, over "
                         f"ReadLimits.memory_bytes ({limits.memory_bytes / 2**20:.0f} MiB)")


def _read_mat(path: Path, opts: ImportOptions, limits: ReadLimits) -> Record:
    import scipy.io

    source = str(path)
    if path.stat().st_size == 0:
        raise ValueError(f"{source}: file is empty")
    raw: dict[str, Any]
    try:
        listing = scipy.io.whosmat(str(path))
    except NotImplementedError:
        raw = _read_mat73(path, limits)
    else:
        check_channel_count(len(listing), f"{source}: the file")
        for name, shape, _cls in listing:
            _bound(source, f"variable {name!r}", 16.0 * math.prod(shape), limits)
        raw = scipy.io.loadmat(str(path), squeeze_me=True, chars_as_strings=True)
    head = None
    if _META_VAR in raw:
        head = _parse_header(str(raw.pop(_META_VAR)), source)
    cols: dict[str, NDArray[np.float64]] = {}
    for k, v in raw.items():
        if k.startswith("__"):
            continue
        col = _numeric_column(source, k, v)
        if col is not None:  # strings, structs, cells: not channels
            cols[k] = col
    return _assemble(source, cols, head=head, opts=opts, reader="mat")


def _read_mat73(path: Path, limits: ReadLimits) -> dict[str, Any]:
    try:
        import h5py
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ValueError(f"{path}: MATLAB v7.3 files need h5py (pip install 'vvtlab[hdf5]')"
                         ) from exc
    out: dict[str, Any] = {}
    with h5py.File(path, "r") as fh:
        check_channel_count(len(fh), f"{path}: the file")
        for k, ds in fh.items():
            if not isinstance(ds, h5py.Dataset):
                continue
            _bound(str(path), f"dataset {k!r}", float(ds.size) * ds.dtype.itemsize, limits)
            arr = np.asarray(ds[()])
            if ds.attrs.get("MATLAB_class", b"") in (b"char", "char"):
                out[k] = "".join(chr(int(c)) for c in arr.ravel()[:100_000])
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


def _mdf_bound(source: str, gi: int, group: Any, limits: ReadLimits) -> None:
    cg = group.channel_group
    cycles = float(getattr(cg, "cycles_nr", 0) or 0)
    record = float(getattr(cg, "samples_byte_nr", 0) or 0) + float(
        getattr(cg, "invalidation_bytes_nr", 0) or 0)
    # the raw records plus a float64 copy of every channel
    _bound(source, f"channel group {gi} ({cycles:.0f} records)",
           cycles * (record + 16.0 * len(group.channels)), limits)


def _read_mdf(path: Path, opts: ImportOptions, limits: ReadLimits) -> Record:
    try:
        from asammdf import MDF
    except ImportError as exc:
        raise ValueError("reading MDF4 needs asammdf: pip install 'vvtlab[mdf]'") from exc
    source = str(path)
    if path.stat().st_size == 0:
        raise ValueError(f"{source}: file is empty")
    mdf = MDF(str(path))
    try:
        head = None
        comment = html.unescape(str(mdf.header.comment or ""))
        m = re.search(r"\{.*\}", comment, re.S)
        if m and _HEADER_TAG in m.group(0):
            head = _parse_header(m.group(0), source)
        if head is None:  # a bench log: only the channels asked for are read
            return read_foreign_mdf(mdf, source, opts, limits, _mdf_bound)
        signals: dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}
        groups: list[Any] = list(mdf.groups)
        check_channel_count(sum(len(g.channels) for g in groups), f"{source}: the file")
        for gi, group in enumerate(groups):
            _mdf_bound(source, gi, group, limits)
        for gi, group in enumerate(groups):
            for ci, ch in enumerate(group.channels):
                if ci == 0 and ch.channel_type == 2:  # master (time) channel
                    continue
                sig = mdf.get(ch.name, group=gi, index=ci)
                if sig.samples.ndim != 1:
                    continue
                if _numeric_column(source, ch.name, sig.samples) is None:
                    continue
                signals[ch.name] = (np.asarray(sig.timestamps, dtype=np.float64),
                                    np.asarray(sig.samples, dtype=np.float64))
    finally:
        mdf.close()
    cols: dict[str, NDArray[np.float64]] = {}
    for n, (ts, v) in signals.items():
        cols[n] = v
        if n in head["events"]:
            cols[f"{n}_t"] = ts
    return _assemble(source, cols, head=head, opts=opts, reader="mdf")


# ----------------------------------------------------------------------------- Parquet

def _write_parquet(path: Path, record: Record) -> None:
    write_parquet(path, record, json.dumps(_header(record)))


def _read_parquet(path: Path, opts: ImportOptions, limits: ReadLimits) -> Record:
    source = str(path)
    if path.stat().st_size == 0:
        raise ValueError(f"{source}: file is empty")
    head_json, cols = read_parquet_columns(path, opts, limits)
    head = None if head_json is None else _parse_header(head_json, source)
    return _assemble(source, cols, head=head, opts=opts, reader="parquet")


# ----------------------------------------------------------------------------- API

_WRITERS = {"csv": _write_csv, "npz": _write_npz, "mat": _write_mat, "mdf": _write_mdf,
            "parquet": _write_parquet}
_READERS = {"csv": _read_csv, "npz": _read_npz, "mat": _read_mat, "mdf": _read_mdf,
            "parquet": _read_parquet}


def write_record(path: str | os.PathLike[str], record: Record, *,
                 fmt: RecordFormat | None = None) -> Path:
    """Write a :class:`Record` to CSV, NPZ, MATLAB .mat (v5), MDF4 or Parquet, atomically.

    Parameters
    ----------
    path : path-like
        Destination; the format follows the extension (``.csv``, ``.npz``,
        ``.mat``, ``.mf4``, ``.parquet``) unless ``fmt`` is given.
    record : Record
        The data to write.
    fmt : {"csv", "npz", "mat", "mdf", "parquet"}, optional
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
    kind = check_record_format(p, fmt=fmt)
    if not isinstance(record, Record):
        raise TypeError(f"record must be a vvtlab.io.Record, got {type(record).__name__}")
    with atomic_path(p) as tmp:
        _WRITERS[kind](tmp, record)
    return p


class _Discard:
    """A text sink: what a parser prints (asammdf prints the traceback of a corrupt block
    to stdout) is dropped, so a CLI's output is never a parser's traceback."""

    def write(self, text: str) -> int:
        return len(text)

    def flush(self) -> None:
        return None


@contextlib.contextmanager
def _quiet_parser() -> Iterator[None]:
    """Silence a parser's warnings, logging, prints and ``__del__`` noise (it fails as one
    error).  The prints are those through ``sys.stdout``, for the parse only (a thread
    printing meanwhile is silenced too: untrusted uploads use the isolated reader)."""
    hook = sys.unraisablehook
    logger = logging.getLogger("asammdf")
    disabled = logger.disabled
    sys.unraisablehook = lambda _unraisable: None
    logger.disabled = True
    try:
        with warnings.catch_warnings(), contextlib.redirect_stdout(_Discard()):
            warnings.simplefilter("ignore")
            yield
    finally:
        sys.unraisablehook = hook
        logger.disabled = disabled


def _problem(source: str, exc: BaseException) -> str:
    msg = str(exc.args[0]) if isinstance(exc, KeyError) and exc.args else str(exc)
    if msg.startswith(f"{source}: "):
        return msg[len(source) + 2:]
    if isinstance(exc, ValueError | TypeError) and not isinstance(exc, UnicodeError):
        return msg or type(exc).__name__
    return f"{type(exc).__name__}: {msg}" if msg else type(exc).__name__


def read_direct(path: Path, kind: str, *, dt: float | None = None,
                time_column: str | None = None,
                limits: ReadLimits = DEFAULT_LIMITS,
                options: ImportOptions | Mapping[str, Any] | None = None) -> Record:
    """Run reader ``kind`` in this process; every failure is a :class:`RecordReadError`.

    ``options`` (an :class:`ImportOptions`, or its JSON form from the isolated
    reader) replaces ``dt`` and ``time_column``.  ``KeyError`` for a missing
    channel or ``time_column`` (an argument problem) passes through.
    """
    if options is None:
        opts = ImportOptions(dt=dt, time_column=time_column)
    else:
        opts = options if isinstance(options, ImportOptions) else \
            ImportOptions.from_json(options)
    source = str(path)
    err: BaseException | None = None
    with _quiet_parser():
        try:
            return _READERS[kind](path, opts, limits)
        except KeyError as exc:
            msg = str(exc.args[0]) if exc.args else ""
            # ours (a channel or time column not in the file) start with the file's name
            err = exc if msg.startswith(f"{source}: ") else \
                RecordReadError(source, kind, _problem(source, exc))
        except MemoryError:
            err = RecordReadError(source, kind, f"reading needs more memory than allowed or "
                                  f"available (ReadLimits.memory_bytes = "
                                  f"{limits.memory_bytes / 2**20:.0f} MiB); the file may be "
                                  "malformed")
        except RecursionError:
            err = RecordReadError(source, kind, "nesting too deep; the file is malformed")
        except Exception as exc:  # any parser failure on an untrusted file is a read error
            err = exc if isinstance(exc, RecordReadError) else \
                RecordReadError(source, kind, _problem(source, exc))
        # the parser's exception and its frames are gone here; collect the half-built
        # objects now, while their __del__ noise is silenced
        gc.collect(1)
    raise err


def _check_source(p: Path, kind: str, limits: ReadLimits) -> None:
    try:
        st = p.stat()
    except FileNotFoundError:
        if p.is_symlink():
            raise RecordReadError(p, kind, "is a broken symbolic link") from None
        raise FileNotFoundError(f"no such file: {p}") from None
    except OSError as exc:
        why = "a symbolic link loop" if exc.errno == 40 else exc.strerror
        raise RecordReadError(p, kind, f"cannot be opened ({why})") from None
    if stat.S_ISDIR(st.st_mode):
        raise RecordReadError(p, kind, "is a directory, expected a file")
    if not stat.S_ISREG(st.st_mode):
        raise RecordReadError(p, kind, "is not a regular file (a FIFO, device or socket)")
    if st.st_size > limits.file_bytes:
        raise RecordReadError(p, kind, f"is {st.st_size / 2**20:.0f} MiB, over "
                              f"ReadLimits.file_bytes ({limits.file_bytes / 2**20:.0f} MiB)")
    if not os.access(p, os.R_OK):
        raise RecordReadError(p, kind, "is not readable (permission denied)")


def read_record(path: str | os.PathLike[str], *, fmt: RecordFormat | None = None,
                channels: Mapping[str, str] | Sequence[str] | None = None,
                fast: str | None = None, dt: float | None = None, snap: float = 0.25,
                time_column: str | None = None, text: Literal["skip", "error"] = "skip",
                sep: str | None = None, decimal: str | None = None,
                units_row: bool | None = None,
                isolate: bool | Literal["auto"] = "auto",
                limits: ReadLimits | None = None) -> Record:
    """Read a :class:`Record` from CSV, NPZ, MATLAB .mat, MDF4 or Parquet.

    vvtlab's own files (with their JSON header) are read exactly.  A file
    from elsewhere (a bench log) is read channel by channel: each channel has
    its sample times; the fast raster's times are fitted by the grid
    ``t0 + k dt`` (stamps within ``snap * dt`` of it are snapped, the largest
    deviation is kept in ``metadata["snap_max_s"]`` and shown by the repr);
    channels on other rasters become event channels with their own times.

    Parameters
    ----------
    path : path-like
        Source file; the format follows the extension (``.csv .txt .npz .mat
        .mf4 .mdf .parquet``) unless ``fmt`` is given.
    fmt : {"csv", "npz", "mat", "mdf", "parquet"}, optional
        Format, overriding the extension.
    channels : mapping of str to str, or sequence of str, optional
        The channels to read, and only those: ``{"phase":
        "VVT_phiCamInAct\\ETKC:1", "u": "VVT_dcCtl"}`` maps the record's
        names (aliases) to the file's; a list keeps the file's names.  A name
        found in several MDF4 groups is an error listing them; ``NAME@GROUP``
        (the group's index, acquisition name or comment) chooses one.  Checks
        (NaN, reserved names such as ``X_t``, text) apply to these channels
        only.  Default: every channel.
    fast : str, optional
        The channel (alias) whose raster is the fast grid.  Default: a
        table's time column ``t``; in MDF4 the raster whose period is ``dt``,
        else the uniform raster holding the most of the channels read (a tie
        is an error listing the rasters: pass ``fast`` or ``dt``).
    dt : float, optional
        Fast-grid period, s: chooses the fast raster (without ``fast``), and
        is the period for files without a time column (e.g. a DaISy CSV).
    snap : float
        Largest deviation of a fast time stamp from the grid, as a fraction
        of ``dt`` (default 0.25; 0 for exactly uniform stamps).
    time_column : str, optional
        Name of a table's time column if it is not ``t`` (e.g. ``ts``).
    text : {"skip", "error"}
        What reading every channel does with a text channel (an MDF4 string
        channel asked for by name is always refused).
    sep, decimal, units_row : optional
        CSV dialect: separator (``","``, ``";"`` or a tab), decimal mark
        (``"."`` or ``","``), and whether a row of units follows the header.
        Detected from the file when not given; a BOM and CRLF line ends are
        accepted.
    isolate : bool or "auto"
        Parse in a child process under ``limits`` (memory, time), so that a
        malformed file that crashes or bloats the parser becomes a
        :class:`RecordReadError`.  ``"auto"`` (default) isolates the formats
        parsed by C extensions (``.mat``, MDF4, Parquet); CSV and NPZ are
        parsed in-process with their declared sizes bounded.
    limits : ReadLimits, optional
        Memory, time and file-size limits (default: the environment's
        ``VVTLAB_READ_MEMORY_MB``, ``VVTLAB_READ_SECONDS``,
        ``VVTLAB_READ_FILE_MB`` where set, else :data:`DEFAULT_LIMITS`:
        2 GiB, 60 s, 1 GiB).

    Returns
    -------
    Record

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    RecordReadError
        (a ``ValueError``) The file cannot be read: empty, NaN/Inf in a
        channel read, complex or text channels asked for, a reserved name
        without an alias, a name in several groups, non-increasing times or
        fast stamps off the grid, malformed content, a crash, time-out or
        memory overrun of the reader.  The message names the file, the reader
        and the channel.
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
    >>> with open(p, "w") as fh:  # a European bench PC's export
    ...     _ = fh.write("t;duty\\n;%\\n0,000;1,5\\n0,005;2,5\\n")
    >>> rec = read_record(p, channels={"u": "duty"})
    >>> rec["u"].tolist(), dict(rec.units)
    ([1.5, 2.5], {'u': '%'})
    """
    p = Path(path)
    kind = _format_of(p, fmt)
    lim = limits_from_environment() if limits is None else limits
    if not isinstance(lim, ReadLimits):
        raise TypeError(f"limits must be a vvtlab.io.ReadLimits, got {type(lim).__name__}")
    if isolate not in (True, False, "auto"):
        raise ValueError(f"isolate must be True, False or 'auto', got {isolate!r}")
    _check_source(p, kind, lim)
    if dt is not None:
        dt = check_positive(dt, "dt", what="a positive sample period in s")
    opts = ImportOptions(channels=parse_channels(channels), fast=fast, dt=dt, snap=snap,
                         time_column=time_column, text=text, sep=sep, decimal=decimal,
                         units_row=units_row)
    use_child = default_isolation(kind) if isolate == "auto" else bool(isolate)
    if use_child:
        return read_isolated(p, kind, limits=lim, options=opts.to_json())
    return read_direct(p, kind, limits=lim, options=opts)


def read_record_isolated(path: str | os.PathLike[str], *, limits: ReadLimits | None = None,
                         **options: Any) -> Record:
    """:func:`read_record` in a child process under ``limits``, whatever the format.

    For untrusted uploads (the workbench): a file that crashes, hangs or
    bloats its parser raises :class:`RecordReadError`, never takes the caller
    down.  ``options`` are those of :func:`read_record` (``channels``,
    ``fast``, ``dt``, ``snap``, ``sep``, ...).
    """
    return read_record(path, isolate=True, limits=limits, **options)

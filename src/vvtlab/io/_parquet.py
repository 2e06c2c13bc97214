"""Parquet records (pyarrow): the CSV layout in a typed, compressed, columnar file.

Columns ``t``, the fast channels, and ``NAME_t`` / ``NAME`` per event
channel (null below the event's last sample); vvtlab's JSON header is the
schema metadata key ``vvtlab-record``.  Only the columns asked for are read.
A frame written by pandas (``df.to_parquet()`` of ``Record.to_pandas()``)
is read too: its time index is the column ``t``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vvtlab.io._errors import RecordReadError
from vvtlab.io._limits import ReadLimits
from vvtlab.io._record import MAX_RECORD_CHANNELS, Record
from vvtlab.io._select import ImportOptions

__all__ = ["read_parquet_columns", "write_parquet"]

_KEY = b"vvtlab-record"


def _pyarrow() -> Any:
    try:
        import pyarrow
        import pyarrow.parquet
    except ImportError as exc:
        raise ValueError("Parquet needs pyarrow: pip install 'vvtlab[parquet]'") from exc
    return pyarrow


def write_parquet(path: Path, record: Record, header: str) -> None:
    """Write ``record`` (header: vvtlab's JSON header text)."""
    pa = _pyarrow()
    columns: dict[str, NDArray[np.float64]] = {"t": record.time, **record.fast}
    for n, ch in record.events.items():
        columns[f"{n}_t"], columns[n] = ch.times, ch.values
    rows = max((c.size for c in columns.values()), default=0)
    arrays = []
    for c in columns.values():
        mask = np.arange(rows) >= c.size
        full = np.concatenate([c, np.zeros(rows - c.size)])
        arrays.append(pa.array(full, type=pa.float64(), mask=mask))
    table = pa.table(dict(zip(columns, arrays, strict=True)))
    table = table.replace_schema_metadata({_KEY: header.encode("utf-8")})
    pa.parquet.write_table(table, str(path), compression="zstd")


def _wanted(names: list[str], opts: ImportOptions) -> list[str]:
    if opts.channels is None:
        return names
    keep = {opts.time_column or "t"}
    for _alias, source in opts.channels:
        keep.update((source, f"{source}_t"))
    return [n for n in names if n in keep]


def read_parquet_columns(path: Path, opts: ImportOptions, limits: ReadLimits
                         ) -> tuple[str | None, dict[str, NDArray[np.float64]]]:
    """The header JSON (or None) and the numeric columns, each cut after its last value."""
    pa = _pyarrow()
    meta = pa.parquet.read_metadata(str(path))
    declared = float(meta.num_rows) * max(meta.num_columns, 1) * 16.0
    if declared > limits.memory_bytes:
        raise RecordReadError(path, "parquet", f"the file declares {declared / 2**20:.0f} MiB "
                              f"of data, over ReadLimits.memory_bytes")
    if meta.num_columns > MAX_RECORD_CHANNELS:
        raise RecordReadError(path, "parquet", f"the file has {meta.num_columns} columns, "
                              f"more than a record holds (at most {MAX_RECORD_CHANNELS}, "
                              "MAX_RECORD_CHANNELS)")
    schema = pa.parquet.read_schema(str(path))
    head = (schema.metadata or {}).get(_KEY)
    names = [n for n in schema.names if not n.startswith("__index_level_")]
    use = names if head is not None else _wanted(names, opts)
    table = pa.parquet.read_table(str(path), columns=use)
    cols: dict[str, NDArray[np.float64]] = {}
    for name in use:
        col = table.column(name)
        if not (pa.types.is_floating(col.type) or pa.types.is_integer(col.type)
                or pa.types.is_boolean(col.type)):
            if opts.channels is None and opts.text == "skip" and head is None:
                continue
            raise RecordReadError(path, "parquet", f"column '{name}' holds {col.type} "
                                  "values, not numbers")
        vals = np.asarray(col.to_numpy(zero_copy_only=False), dtype=np.float64)
        nulls = np.asarray(col.is_null().to_numpy(zero_copy_only=False), dtype=bool)
        cols[name] = _trim(path, name, vals, nulls)
    return (None if head is None else head.decode("utf-8")), cols


def _trim(path: Path, name: str, vals: NDArray[np.float64],
          nulls: NDArray[np.bool_]) -> NDArray[np.float64]:
    """Nulls are allowed only below a column's last value (event channels)."""
    if not nulls.any():
        return vals
    filled = np.flatnonzero(~nulls)
    last = int(filled[-1]) if filled.size else -1
    holes = np.flatnonzero(nulls[: last + 1])
    if holes.size:
        raise RecordReadError(path, "parquet", f"column '{name}' has a null at row "
                              f"{int(holes[0])} before its last value")
    return np.ascontiguousarray(vals[: last + 1])

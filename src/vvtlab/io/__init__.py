"""Data records and model files (bottom layer; imports nothing else from vvtlab).

Functions and classes
---------------------
Record, EventChannel, MAX_RECORD_CHANNELS
    Multi-rate experiment record (fast grid + event-sampled channels), at most
    MAX_RECORD_CHANNELS (10 000) channels, checked by every reader before parsing.
read_record, write_record
    CSV, NPZ, MATLAB .mat, MDF4 and Parquet; bench logs by channel name.
save_model, load_model
    ``control.StateSpace`` <-> JSON model file (docs/conventions.md).
Summary, format_values
    Short text / HTML summaries (the results' ``__repr__`` and ``_repr_html_``).
read_record_isolated, ReadLimits
    Untrusted files parsed in a child process under memory/time limits.
RecordReadError, ModelFileError, OutputError
    Named errors (``ValueError``) naming the file (and the reader).
check_record_format
    The format of a record file, once its optional dependency is known installed.
check_output, check_outputs, output_group
    Refuse outputs that are inputs or special files; commit outputs together.
"""

from typing import TYPE_CHECKING

from vvtlab._lazy import lazy_exports

if TYPE_CHECKING:  # imported on first use: read_record does not load python-control
    from vvtlab.io._atomic import (
        atomic_path,
        atomic_write_bytes,
        atomic_write_text,
        check_output,
        check_outputs,
        output_group,
    )
    from vvtlab.io._errors import ModelFileError, OutputError, RecordReadError
    from vvtlab.io._formats import (
        EXTRA_SUFFIXES,
        RecordFormat,
        check_record_format,
        read_record,
        read_record_isolated,
        write_record,
    )
    from vvtlab.io._limits import DEFAULT_LIMITS, ReadLimits
    from vvtlab.io._model import (
        load_model,
        load_model_metadata,
        model_from_dict,
        model_to_dict,
        save_model,
    )
    from vvtlab.io._record import MAX_RECORD_CHANNELS, EventChannel, Record
    from vvtlab.io._summary import Summary, format_values

__all__ = [
    "DEFAULT_LIMITS",
    "EXTRA_SUFFIXES",
    "MAX_RECORD_CHANNELS",
    "EventChannel",
    "ModelFileError",
    "OutputError",
    "ReadLimits",
    "Record",
    "RecordFormat",
    "RecordReadError",
    "Summary",
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_output",
    "check_outputs",
    "check_record_format",
    "format_values",
    "load_model",
    "load_model_metadata",
    "model_from_dict",
    "model_to_dict",
    "output_group",
    "read_record",
    "read_record_isolated",
    "save_model",
    "write_record",
]

__getattr__, __dir__ = lazy_exports(__name__, {
    "vvtlab.io._atomic": ("atomic_path", "atomic_write_bytes", "atomic_write_text",
                          "check_output", "check_outputs", "output_group"),
    "vvtlab.io._errors": ("ModelFileError", "OutputError", "RecordReadError"),
    "vvtlab.io._formats": ("EXTRA_SUFFIXES", "RecordFormat", "check_record_format", "read_record",
                           "read_record_isolated", "write_record"),
    "vvtlab.io._limits": ("DEFAULT_LIMITS", "ReadLimits"),
    "vvtlab.io._model": ("load_model", "load_model_metadata", "model_from_dict",
                         "model_to_dict", "save_model"),
    "vvtlab.io._record": ("MAX_RECORD_CHANNELS", "EventChannel", "Record"),
    "vvtlab.io._summary": ("Summary", "format_values"),
})

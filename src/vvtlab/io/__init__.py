"""Data records and model files (bottom layer; imports nothing else from vvtlab).

Functions and classes
---------------------
Record, EventChannel
    Multi-rate experiment record (fast grid + event-sampled channels).
read_record, write_record
    CSV, NPZ, MATLAB .mat and MDF4.
save_model, load_model
    ``control.StateSpace`` <-> JSON model file (docs/conventions.md).
read_record_isolated, ReadLimits
    Untrusted files parsed in a child process under memory/time limits.
RecordReadError, ModelFileError, OutputError
    Named errors (``ValueError``) naming the file (and the reader).
check_output, check_outputs, output_group
    Refuse outputs that are inputs or special files; commit outputs together.
"""

from vvtlab.io._atomic import (
    atomic_path,
    atomic_write_bytes,
    atomic_write_text,
    check_output,
    check_outputs,
    output_group,
)
from vvtlab.io._errors import ModelFileError, OutputError, RecordReadError
from vvtlab.io._formats import RecordFormat, read_record, read_record_isolated, write_record
from vvtlab.io._isolate import DEFAULT_LIMITS, ReadLimits
from vvtlab.io._model import (
    load_model,
    load_model_metadata,
    model_from_dict,
    model_to_dict,
    save_model,
)
from vvtlab.io._record import EventChannel, Record

__all__ = [
    "DEFAULT_LIMITS",
    "EventChannel",
    "ModelFileError",
    "OutputError",
    "ReadLimits",
    "Record",
    "RecordFormat",
    "RecordReadError",
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_output",
    "check_outputs",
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

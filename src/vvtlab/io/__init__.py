"""Data records and model files (bottom layer; imports nothing else from vvtlab).

Functions and classes
---------------------
save_model, load_model
    ``control.StateSpace`` <-> JSON model file (docs/conventions.md).
"""

from vvtlab.io._atomic import atomic_path, atomic_write_bytes, atomic_write_text
from vvtlab.io._model import (
    load_model,
    load_model_metadata,
    model_from_dict,
    model_to_dict,
    save_model,
)

__all__ = [
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_text",
    "load_model",
    "load_model_metadata",
    "model_from_dict",
    "model_to_dict",
    "save_model",
]

"""Model files: ``control.StateSpace`` <-> documented JSON (docs/conventions.md)."""

from __future__ import annotations

import json
import os
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import control
import numpy as np

from vvtlab._validate import check_integer, check_number, one_line, real_array
from vvtlab.io._atomic import atomic_write_text
from vvtlab.io._errors import ModelFileError

__all__ = ["MAX_CHANNELS", "MAX_STATES", "MODEL_FORMAT", "MODEL_VERSION", "load_model",
           "model_from_dict", "model_to_dict", "save_model"]

MODEL_FORMAT = "vvtlab-model"
MODEL_VERSION = 1
_GENERIC_NAME = re.compile(r"^(sys\[\d+\].*)?$")  # python-control's automatic names
#: Largest model a file may hold: states, and inputs/outputs (a 2000-state A is 32 MB).
MAX_STATES = 2000
MAX_CHANNELS = 1000
#: Largest model file read, bytes.
MAX_FILE_BYTES = 256 * 2**20


def _matrix(value: Any, shape: tuple[int, int], name: str, where: str) -> np.ndarray:
    try:
        raw = np.asarray(value)
        if raw.dtype.kind == "c":
            raise ModelFileError(where, f"matrix {name} is complex, expected real numbers")
        if raw.dtype.kind == "O" and raw.size:  # integers beyond int64 (mixed with floats)
            if not all(isinstance(v, int | float) and not isinstance(v, bool)
                       for v in raw.ravel()):
                raise ModelFileError(where, f"matrix {name} must be a list of rows of numbers")
            raw = real_array(raw, f"matrix {name}")  # an integer beyond float's: ValueError
        if raw.dtype.kind not in "fiu" and raw.size:
            raise ModelFileError(where, f"matrix {name} must be a list of rows of numbers")
        arr = np.asarray(raw, dtype=float)
    except (ValueError, TypeError) as exc:
        if isinstance(exc, ModelFileError):
            raise
        if "beyond float's range" in str(exc):
            raise ModelFileError(where, exc) from None
        raise ModelFileError(where, f"matrix {name} must be a list of rows of numbers "
                             "(rows of equal length)") from None
    if arr.size == 0:
        arr = np.zeros(shape)
    if arr.shape != shape:
        raise ModelFileError(where, f"matrix {name} has shape {arr.shape}, expected {shape}")
    if not np.all(np.isfinite(arr)):
        raise ModelFileError(where, f"matrix {name} contains NaN or Inf")
    return arr


def model_to_dict(model: control.StateSpace | control.TransferFunction, *,
                  metadata: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Dictionary form of a model (the JSON schema of ``docs/conventions.md``)."""
    if isinstance(model, control.TransferFunction):
        model = control.tf2ss(model)
    if not isinstance(model, control.StateSpace):
        raise TypeError(f"model must be a control.StateSpace or TransferFunction, got "
                        f"{type(model).__name__}")
    A, B, C, D = (np.asarray(x, dtype=float) for x in (model.A, model.B, model.C, model.D))
    dt = model.dt
    if dt is True or dt is None:
        raise ValueError("model: dt must be 0 (continuous) or a sample period in s, "
                         f"got {dt!r}")
    return {
        "format": MODEL_FORMAT,
        "version": MODEL_VERSION,
        "kind": "statespace",
        "dt": float(dt),
        "shapes": {"n": int(A.shape[0]), "m": int(B.shape[1]), "p": int(C.shape[0])},
        "A": A.tolist(), "B": B.tolist(), "C": C.tolist(), "D": D.tolist(),
        "inputs": list(model.input_labels),
        "outputs": list(model.output_labels),
        "states": list(model.state_labels),
        **({"name": model.name} if not _GENERIC_NAME.match(model.name or "") else {}),
        "metadata": dict(metadata or {}),
    }


def _shapes_and_dt(data: Mapping[str, Any], source: str) -> tuple[int, int, int, float]:
    shapes = data.get("shapes")
    if not isinstance(shapes, Mapping):
        raise ModelFileError(source, "model file lacks a 'shapes' entry {\"n\": ..., \"m\": ..., "
                             "\"p\": ...}")
    dims = []
    for key, top in (("n", MAX_STATES), ("m", MAX_CHANNELS), ("p", MAX_CHANNELS)):
        try:
            dims.append(check_integer(shapes.get(key), f"shapes.{key}", lo=0))
        except (TypeError, ValueError) as exc:
            raise ModelFileError(source, exc) from None
        if dims[-1] > top:
            raise ModelFileError(source, f"shapes.{key} = {dims[-1]} is larger than vvtlab "
                                 f"reads (at most {top})")
    try:
        dt = check_number(data.get("dt"), "dt", lo=0,
                          what="0 (continuous) or a positive sample period in s, a number")
    except (TypeError, ValueError) as exc:
        raise ModelFileError(source, exc) from None
    return dims[0], dims[1], dims[2], dt


def model_from_dict(data: Mapping[str, Any], *, source: str = "model") -> control.StateSpace:
    """Inverse of :func:`model_to_dict`; validates the schema (:class:`ModelFileError`)."""
    if not isinstance(data, Mapping) or data.get("format") != MODEL_FORMAT:
        raise ModelFileError(source, f"not a vvtlab model file (missing "
                             f"\"format\": \"{MODEL_FORMAT}\")")
    if data.get("version") != MODEL_VERSION or isinstance(data.get("version"), bool):
        raise ModelFileError(source, f"unsupported model file version "
                             f"{one_line(repr(data.get('version')), 40)}, expected "
                             f"{MODEL_VERSION}")
    if data.get("kind") != "statespace":
        raise ModelFileError(source, f"unsupported model kind "
                             f"{one_line(repr(data.get('kind')), 40)}")
    n, m, p, dt = _shapes_and_dt(data, source)
    A = _matrix(data.get("A", []), (n, n), "A", source)
    B = _matrix(data.get("B", []), (n, m), "B", source)
    C = _matrix(data.get("C", []), (p, n), "C", source)
    D = _matrix(data.get("D", []), (p, m), "D", source)
    kwargs: dict[str, Any] = {}
    for key, count, arg in (("inputs", m, "inputs"), ("outputs", p, "outputs"),
                            ("states", n, "states")):
        labels = data.get(key)
        if isinstance(labels, list) and len(labels) == count and count > 0:
            kwargs[arg] = [one_line(x, 100) for x in labels]
    if isinstance(data.get("name"), str) and data["name"]:
        kwargs["name"] = one_line(data["name"], 100)
    try:
        return control.StateSpace(A, B, C, D, dt, **kwargs)
    except (ValueError, TypeError) as exc:
        raise ModelFileError(source, f"not a valid state-space model ({exc})") from None


def save_model(path: str | os.PathLike[str], model: control.StateSpace | control.TransferFunction,
               *, metadata: Mapping[str, Any] | None = None) -> Path:
    """Write a model (or controller) to a JSON model file, atomically.

    Parameters
    ----------
    path : path-like
        Destination ``.json`` file.
    model : control.StateSpace or control.TransferFunction
        Continuous (``dt = 0``) or discrete (``dt > 0``) LTI model.
    metadata : mapping, optional
        JSON-serialisable provenance stored under ``"metadata"``.

    Returns
    -------
    pathlib.Path
        The path written.

    Examples
    --------
    >>> import control, tempfile, os, vvtlab
    >>> g = control.ss(control.tf([1], [0.3, 1]))
    >>> p = os.path.join(tempfile.mkdtemp(), "g.json")
    >>> _ = vvtlab.save_model(p, g)
    >>> vvtlab.load_model(p).nstates
    1
    """
    text = json.dumps(model_to_dict(model, metadata=metadata), indent=1, allow_nan=False)
    atomic_write_text(path, text + "\n")
    return Path(path)


def _read_json(path: str | os.PathLike[str]) -> Any:
    p = Path(path)
    if not p.is_file():
        if not p.exists():
            raise FileNotFoundError(f"no such file: {p}")
        raise ModelFileError(p, "is not a regular file (a directory, FIFO or device)")
    size = p.stat().st_size
    if size > MAX_FILE_BYTES:
        raise ModelFileError(p, f"is {size / 2**20:.0f} MiB; model files are at most "
                             f"{MAX_FILE_BYTES / 2**20:.0f} MiB")
    try:
        return json.loads(p.read_bytes().decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise ModelFileError(p, f"not UTF-8 text (byte at offset {exc.start})") from None
    except json.JSONDecodeError as exc:
        raise ModelFileError(p, f"not valid JSON ({exc.msg} at line {exc.lineno})") from None
    except ValueError as exc:  # e.g. an integer literal of 140 000 digits
        raise ModelFileError(p, f"not valid JSON ({one_line(exc, 120)})") from None
    except RecursionError:
        raise ModelFileError(p, "not a model file (JSON nested too deeply)") from None
    except OSError as exc:
        raise ModelFileError(p, f"cannot be read ({exc.strerror})") from None


def load_model(path: str | os.PathLike[str]) -> control.StateSpace:
    """Read a JSON model file written by :func:`save_model` into a ``control.StateSpace``.

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    ModelFileError
        (a ``ValueError``) If the file is not valid JSON or not a vvtlab model
        file (wrong schema, field types, sizes); the message names the file.
    """
    return model_from_dict(_read_json(path), source=str(path))


def load_model_metadata(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The ``metadata`` entry of a model file."""
    data = _read_json(path)
    meta = data.get("metadata", {}) if isinstance(data, dict) else {}
    return dict(meta) if isinstance(meta, dict) else {}

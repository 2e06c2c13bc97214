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

from vvtlab.io._atomic import atomic_write_text

__all__ = ["MODEL_FORMAT", "MODEL_VERSION", "load_model", "model_from_dict", "model_to_dict",
           "save_model"]

MODEL_FORMAT = "vvtlab-model"
MODEL_VERSION = 1
_GENERIC_NAME = re.compile(r"^(sys\[\d+\].*)?$")  # python-control's automatic names


def _matrix(value: Any, shape: tuple[int, int], name: str, where: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.size == 0:
        arr = np.zeros(shape)
    if arr.shape != shape:
        raise ValueError(f"{where}: matrix {name} has shape {arr.shape}, expected {shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{where}: matrix {name} contains NaN or Inf")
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


def model_from_dict(data: Mapping[str, Any], *, source: str = "model") -> control.StateSpace:
    """Inverse of :func:`model_to_dict`; validates the schema."""
    if not isinstance(data, Mapping) or data.get("format") != MODEL_FORMAT:
        raise ValueError(f"{source}: not a vvtlab model file (missing "
                         f"\"format\": \"{MODEL_FORMAT}\")")
    if data.get("version") != MODEL_VERSION:
        raise ValueError(f"{source}: unsupported model file version {data.get('version')!r}, "
                         f"expected {MODEL_VERSION}")
    if data.get("kind") != "statespace":
        raise ValueError(f"{source}: unsupported model kind {data.get('kind')!r}")
    try:
        shapes = data["shapes"]
        n, m, p = int(shapes["n"]), int(shapes["m"]), int(shapes["p"])
        dt = float(data["dt"])
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"{source}: model file lacks a valid 'shapes' or 'dt' entry") from exc
    if dt < 0 or not np.isfinite(dt):
        raise ValueError(f"{source}: dt must be 0 or a positive sample period, got {dt}")
    A = _matrix(data.get("A", []), (n, n), "A", source)
    B = _matrix(data.get("B", []), (n, m), "B", source)
    C = _matrix(data.get("C", []), (p, n), "C", source)
    D = _matrix(data.get("D", []), (p, m), "D", source)
    kwargs: dict[str, Any] = {}
    for key, count, arg in (("inputs", m, "inputs"), ("outputs", p, "outputs"),
                            ("states", n, "states")):
        labels = data.get(key)
        if labels is not None and len(labels) == count and count > 0:
            kwargs[arg] = [str(x) for x in labels]
    if isinstance(data.get("name"), str) and data["name"]:
        kwargs["name"] = data["name"]
    return control.StateSpace(A, B, C, D, dt, **kwargs)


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


def load_model(path: str | os.PathLike[str]) -> control.StateSpace:
    """Read a JSON model file written by :func:`save_model` into a ``control.StateSpace``.

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    ValueError
        If the file is not valid JSON or not a vvtlab model file.
    """
    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise ValueError(f"{p}: not valid JSON ({exc.msg} at line {exc.lineno})") from exc
    return model_from_dict(data, source=str(p))


def load_model_metadata(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The ``metadata`` entry of a model file."""
    data = json.loads(Path(path).read_text(encoding="utf-8"))
    meta = data.get("metadata", {}) if isinstance(data, dict) else {}
    return dict(meta)

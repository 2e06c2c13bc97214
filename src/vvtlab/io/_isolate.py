"""Untrusted record files parsed in a child process with memory and time limits.

A mutated MDF4 or MATLAB file can crash the C code of its parser (SIGSEGV in
asammdf or scipy) or make it allocate gigabytes.  :func:`read_isolated` runs
the reader in a fresh child interpreter (``subprocess``, never a fork of a
threaded server, and never a re-import of the caller's main module), caps the
child's address space with ``RLIMIT_AS`` and its run time with a timeout,
and passes the channels back as arrays (JSON + NPZ on a pipe, no pickle).  A
crash, a time-out or a memory overrun becomes a one-line
:class:`~vvtlab.io.RecordReadError` naming the file and the reader.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import os
import signal
import subprocess
import sys
from pathlib import Path
from typing import Any

from vvtlab.io._errors import RecordReadError
from vvtlab.io._limits import DEFAULT_LIMITS, ReadLimits
from vvtlab.io._record import EventChannel, Record

__all__ = ["default_isolation", "read_isolated"]


def _unpack(meta: dict[str, Any], arrays: Any) -> Record:
    fast = {n: arrays[f"f{i}"] for i, n in enumerate(meta["fast"])}
    events = {n: EventChannel(arrays[f"e{i}_t"], arrays[f"e{i}_v"])
              for i, n in enumerate(meta["events"])}
    return Record(dt=meta["dt"], t0=meta["t0"], fast=fast, events=events,
                  units=meta["units"], metadata=meta["metadata"])


def _signal_name(code: int) -> str:
    with contextlib.suppress(ValueError):
        return signal.Signals(code).name
    return f"signal {code}"


# The child loads only vvtlab.io's reader modules: stub packages keep the
# package __init__s (which import control, scipy.signal, ...) from running.
_CHILD_CODE = """import sys, types
for name, sub in (("vvtlab", ""), ("vvtlab.io", "/io")):
    m = types.ModuleType(name)
    m.__path__ = [{pkg!r} + sub]
    sys.modules[name] = m
from vvtlab.io._child import child_main
child_main()
"""


def _child_env() -> dict[str, str]:
    env = dict(os.environ)
    here = str(Path(__file__).resolve().parents[2])  # the folder holding vvtlab/
    env["PYTHONPATH"] = os.pathsep.join(p for p in (here, env.get("PYTHONPATH", "")) if p)
    return env


def _run_child(path: Path, kind: str, request: bytes, limits: ReadLimits) -> bytes:
    pkg = str(Path(__file__).resolve().parents[1])
    cmd = [sys.executable, "-c", _CHILD_CODE.format(pkg=pkg)]
    proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, env=_child_env())
    try:
        out, _ = proc.communicate(request, timeout=limits.seconds)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        raise RecordReadError(path, kind, f"reading took longer than {limits.seconds:g} s "
                              "(ReadLimits.seconds); the file may be malformed") from None
    if proc.returncode != 0:
        code = proc.returncode
        why = (f"the reader crashed ({_signal_name(-code)})" if code < 0
               else f"the reader stopped (exit code {code})")
        name = {"csv": "a CSV", "npz": "an NPZ", "mat": "a MATLAB", "mdf": "an MDF4"}.get(
            kind, f"a {kind}")
        raise RecordReadError(path, kind, f"{why}; the file is malformed or not {name} file")
    return out


def read_isolated(path: Path, kind: str, *, limits: ReadLimits = DEFAULT_LIMITS,
                  **options: Any) -> Record:
    """Read ``path`` with reader ``kind`` in a child process under ``limits``."""
    import numpy as np

    request = json.dumps({"path": os.fspath(path), "kind": kind, "options": options,
                          "limits": dataclasses.asdict(limits)}).encode("utf-8")
    out = _run_child(path, kind, request, limits)
    try:
        n = int.from_bytes(out[:8], "little")
        meta = json.loads(out[8:8 + n].decode("utf-8"))
        status = meta["status"]
    except (ValueError, KeyError, UnicodeError, TypeError):
        raise RecordReadError(path, kind, "the reader returned no usable answer") from None
    if status == "memory":
        raise RecordReadError(path, kind, f"reading needs more than "
                              f"{limits.memory_bytes / 2**20:.0f} MiB of memory "
                              "(ReadLimits.memory_bytes); the file may be malformed")
    if status == "error":
        problem = str(meta.get("problem", ""))
        if meta.get("type") == "key":
            raise KeyError(problem)
        if meta.get("type") == "missing":
            raise FileNotFoundError(problem)
        raise RecordReadError(path, kind, problem)
    with np.load(io.BytesIO(out[8 + n:]), allow_pickle=False) as arrays:
        return _unpack(meta["record"], {k: arrays[k] for k in arrays.files})


def default_isolation(kind: str) -> bool:
    """``isolate="auto"``: the formats whose parsers are C code (MDF4, MATLAB, Parquet)."""
    return kind in ("mat", "mdf", "parquet") and sys.platform != "emscripten"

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
import importlib
import io
import json
import os
import signal
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vvtlab.io._errors import RecordReadError
from vvtlab.io._record import EventChannel, Record

__all__ = ["DEFAULT_LIMITS", "ReadLimits", "read_isolated"]


@dataclass(frozen=True)
class ReadLimits:
    """Limits for reading one record file.

    Parameters
    ----------
    memory_bytes : int
        Address space the reader may add to what its process holds at start
        (``RLIMIT_AS`` in the isolated child), default 2 GiB.  In-process
        readers use it to refuse files that declare more data than this.
    seconds : float
        Wall-clock time the isolated reader may take, default 60 s.
    file_bytes : int
        Largest file accepted, default 1 GiB.

    Examples
    --------
    >>> ReadLimits(memory_bytes=512 * 2**20).seconds
    60.0
    """

    memory_bytes: int = 2 * 1024**3
    seconds: float = 60.0
    file_bytes: int = 1024**3

    def __post_init__(self) -> None:
        from vvtlab._validate import check_integer, check_number

        check_integer(self.memory_bytes, "ReadLimits.memory_bytes", lo=16 * 2**20)
        check_number(self.seconds, "ReadLimits.seconds", lo=0, lo_open=True)
        check_integer(self.file_bytes, "ReadLimits.file_bytes", lo=1)


#: The built-in limits (2 GiB, 60 s, 1 GiB).
DEFAULT_LIMITS = ReadLimits()

#: Environment variables that override :data:`DEFAULT_LIMITS` (the CLI's way to set them).
LIMIT_VARIABLES = {"VVTLAB_READ_MEMORY_MB": "memory_bytes", "VVTLAB_READ_SECONDS": "seconds",
                   "VVTLAB_READ_FILE_MB": "file_bytes"}


def limits_from_environment() -> ReadLimits:
    """:data:`DEFAULT_LIMITS` with the ``VVTLAB_READ_*`` variables applied.

    Examples
    --------
    >>> import os
    >>> os.environ["VVTLAB_READ_SECONDS"] = "5"
    >>> limits_from_environment().seconds
    5.0
    >>> del os.environ["VVTLAB_READ_SECONDS"]
    """
    values: dict[str, Any] = {}
    for var, field in LIMIT_VARIABLES.items():
        text = os.environ.get(var)
        if not text:
            continue
        try:
            v = float(text)
        except ValueError:
            raise ValueError(f"{var} must be a number, got {text!r}") from None
        values[field] = v if field == "seconds" else int(v * 2**20)
    return dataclasses.replace(DEFAULT_LIMITS, **values) if values else DEFAULT_LIMITS


def _vm_bytes() -> int:
    try:
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return 0


def _limit_memory(extra: int) -> None:
    try:
        import resource
    except ImportError:  # pragma: no cover - Windows
        return
    cap = _vm_bytes() + extra
    with contextlib.suppress(ValueError, OSError):
        resource.setrlimit(resource.RLIMIT_AS, (cap, cap))


def _pack(rec: Record) -> tuple[dict[str, Any], dict[str, Any]]:
    """JSON-able description and the arrays (``f0``, ``e0_t``, ``e0_v``, ...)."""
    arrays: dict[str, Any] = {}
    fast, events = [], []
    for i, (name, values) in enumerate(rec.fast.items()):
        fast.append(name)
        arrays[f"f{i}"] = values
    for i, (name, ch) in enumerate(rec.events.items()):
        events.append(name)
        arrays[f"e{i}_t"], arrays[f"e{i}_v"] = ch.times, ch.values
    meta = {"dt": rec.dt, "t0": rec.t0, "fast": fast, "events": events,
            "units": dict(rec.units), "metadata": dict(rec.metadata)}
    return meta, arrays


def _unpack(meta: dict[str, Any], arrays: Any) -> Record:
    fast = {n: arrays[f"f{i}"] for i, n in enumerate(meta["fast"])}
    events = {n: EventChannel(arrays[f"e{i}_t"], arrays[f"e{i}_v"])
              for i, n in enumerate(meta["events"])}
    return Record(dt=meta["dt"], t0=meta["t0"], fast=fast, events=events,
                  units=meta["units"], metadata=meta["metadata"])


def _reply(meta: dict[str, Any], arrays: dict[str, Any] | None = None) -> None:
    import numpy as np

    head = json.dumps(meta).encode("utf-8")
    out = sys.stdout.buffer
    out.write(len(head).to_bytes(8, "little") + head)
    if arrays is not None:
        buf = io.BytesIO()
        np.savez(buf, **arrays)
        out.write(buf.getvalue())
    out.flush()


_PARSERS = {"csv": ("pandas",), "mat": ("scipy.io", "h5py"), "mdf": ("asammdf",),
            "parquet": ("pyarrow", "pyarrow.parquet")}


def child_main() -> None:
    """Reader process: request (JSON) on stdin, reply (JSON + NPZ, no pickle) on stdout."""
    req = json.loads(sys.stdin.buffer.read().decode("utf-8"))
    path, kind = req["path"], req["kind"]
    limits = ReadLimits(**req["limits"])
    with contextlib.suppress(OSError):  # the parent reports; parser chatter is dropped
        fd = os.open(os.devnull, os.O_WRONLY)
        os.dup2(fd, 2)
    from vvtlab.io._formats import read_direct

    for module in _PARSERS.get(kind, ()):  # imported before the limit: it bounds the parse
        with contextlib.suppress(ImportError):
            importlib.import_module(module)
    _limit_memory(limits.memory_bytes)
    try:
        rec = read_direct(Path(path), kind, limits=limits, **req["options"])
        meta, arrays = _pack(rec)
        _reply({"status": "ok", "record": meta}, arrays)
    except MemoryError:
        _reply({"status": "memory"})
    except RecordReadError as exc:
        _reply({"status": "error", "type": "read", "problem": exc.problem})
    except KeyError as exc:
        _reply({"status": "error", "type": "key", "problem": str(exc.args[0] if exc.args
                                                                  else exc)})
    except FileNotFoundError as exc:
        _reply({"status": "error", "type": "missing", "problem": str(exc)})
    except BaseException as exc:  # anything else: reported as a read error
        _reply({"status": "error", "type": "read", "problem": f"{type(exc).__name__}: {exc}"})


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
from vvtlab.io._isolate import child_main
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

"""The isolated reader's child process (:func:`child_main`, started by ``_isolate``).

Request (JSON) on stdin, reply (JSON + NPZ, no pickle) on stdout; the address
space is capped before the parser runs.  Kept apart from ``_isolate`` so that the
parent side does not import the readers it isolates (no import cycle).
"""

from __future__ import annotations

import contextlib
import importlib
import io
import json
import os
import sys
from pathlib import Path
from typing import Any

from vvtlab.io._errors import RecordReadError
from vvtlab.io._formats import read_direct
from vvtlab.io._limits import ReadLimits
from vvtlab.io._record import Record

__all__ = ["child_main"]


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


#: Where the reply goes: a private copy of the original stdout (``child_main``), so a
#: parser that prints (asammdf prints tracebacks of corrupt blocks) cannot corrupt it.
_REPLIES: Any = None


def _reply(meta: dict[str, Any], arrays: dict[str, Any] | None = None) -> None:
    import numpy as np

    head = json.dumps(meta).encode("utf-8")
    out = _REPLIES if _REPLIES is not None else sys.stdout.buffer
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
    global _REPLIES
    _REPLIES = os.fdopen(os.dup(1), "wb")
    with contextlib.suppress(OSError):  # the parent reports; parser chatter is dropped
        fd = os.open(os.devnull, os.O_WRONLY)
        os.dup2(fd, 2)
        os.dup2(fd, 1)  # prints of the parser (fd 1) too: the reply has its own copy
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

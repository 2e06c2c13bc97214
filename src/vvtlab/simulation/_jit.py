"""numba-compiled versions of :mod:`vvtlab.simulation._ticks` (imported only when the
compiled engine runs; numba is an optional extra, ``pip install vvtlab[fast]``).

Every function of the plain-Python modules below is compiled with
``numba.njit(cache=True)`` *as written*, in a namespace where the functions it calls
are their compiled versions; nothing here restates an equation.  The machine code is
cached on disk (numba's ``__pycache__`` cache), so the compile cost is paid once per
installation and version, and loading it once per process.

numba checks a cached function against its own source file only, not the files of
the functions inlined into it; so the cache is also stamped with a hash of the
sources of this module and of :data:`_MODULES`, and dropped when they change (a
change to :mod:`vvtlab._stepping` recompiles the tick loop).
"""

from __future__ import annotations

import hashlib
import inspect
import types
from pathlib import Path
from typing import Any

import numba

import vvtlab._stepping as _stepping
from vvtlab.simulation import _ticks

__all__ = ["kernels"]

_MODULES = (_stepping, _ticks)
#: What the engine calls from Python.
_ENTRY_POINTS = frozenset({"tick_loop", "segments", "batch_loop"})


def _compile_all() -> dict[str, Any]:
    namespace: dict[str, Any] = {}
    for mod in _MODULES:
        namespace.update({k: v for k, v in vars(mod).items() if not k.startswith("__")})
    compiled: dict[str, Any] = {}
    for mod in _MODULES:
        for name, fn in vars(mod).items():
            if isinstance(fn, types.FunctionType) and fn.__module__ == mod.__name__:
                clone = types.FunctionType(fn.__code__, namespace, name, fn.__defaults__,
                                           fn.__closure__)
                clone.__module__ = fn.__module__
                clone.__qualname__ = fn.__qualname__
                # the callees are inlined into the two entry points (numba IR inlining:
                # no call with a dozen array arguments per tick); nothing allocates, so
                # without numba's reference counting (_nrt=False: no atomic increments
                # per array per call); the entry points are cached on disk
                entry = name in _ENTRY_POINTS
                options: dict[str, Any] = {"cache": True, "nogil": True, "_nrt": False,
                                           "inline": "never" if entry else "always"}
                compiled[name] = numba.njit(**options)(clone)
    namespace.update(compiled)             # callees resolve to compiled functions
    return compiled


def _source_stamp() -> str:
    h = hashlib.sha256(numba.__version__.encode())
    for mod in (*_MODULES, inspect.getmodule(_compile_all)):
        h.update(Path(inspect.getfile(mod)).read_bytes())  # type: ignore[arg-type]
    return h.hexdigest()


def _check_cache(compiled: dict[str, Any]) -> None:
    """Drop the entry points' cached machine code if the sources changed since."""
    stamp = _source_stamp()
    for name in sorted(_ENTRY_POINTS):
        cache = getattr(compiled[name], "_cache", None)
        path = getattr(cache, "cache_path", None)
        if cache is None or path is None:
            continue
        file = Path(path) / f"vvtlab_kernels_{name}.stamp"
        try:
            if file.read_text(encoding="utf-8") == stamp:
                continue
        except OSError:
            pass
        cache.flush()
        try:
            file.write_text(stamp, encoding="utf-8")
        except OSError:                    # a read-only cache: numba does not save either
            pass


kernels: dict[str, Any] = _compile_all()
_check_cache(kernels)

"""numba-compiled versions of :mod:`vvtlab.simulation._ticks` (imported only when the
compiled engine runs; numba is an optional extra, ``pip install vvtlab[fast]``).

Every function of the plain-Python modules below is compiled with
``numba.njit(cache=True)`` *as written*, in a namespace where the functions it calls
are their compiled versions; nothing here restates an equation.  The machine code is
cached on disk (numba's ``__pycache__`` cache), so the compile cost is paid once per
installation and version, and loading it once per process.
"""

from __future__ import annotations

import types
from typing import Any

import numba

import vvtlab._stepping as _stepping
from vvtlab.simulation import _ticks

__all__ = ["kernels"]

_MODULES = (_stepping, _ticks)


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
                compiled[name] = numba.njit(cache=True, nogil=True)(clone)
    namespace.update(compiled)             # callees resolve to compiled functions
    return compiled


kernels: dict[str, Any] = _compile_all()

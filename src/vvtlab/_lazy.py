"""Lazy package namespaces (PEP 562): a name is imported from its private module the
first time it is used, so ``import vvtlab`` and ``vvtlab --help`` stay fast.

Each package ``__init__`` keeps its curated ``__all__`` and, for type checkers and
readers, the imports under ``if TYPE_CHECKING:``; at run time it calls
:func:`lazy_exports` with the same names.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Iterable
from typing import Any

__all__ = ["lazy_exports"]


def lazy_exports(package: str, exports: dict[str, Iterable[str]], *,
                 subpackages: Iterable[str] = ()
                 ) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``(__getattr__, __dir__)`` for ``package``.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    exports : dict of str to iterable of str
        Module (absolute name) -> the names the package re-exports from it.
    subpackages : iterable of str
        Sub-packages reachable as attributes (``vvtlab.signals``), imported on
        first access.
    """
    where = {name: module for module, names in exports.items() for name in names}
    subs = frozenset(subpackages)

    def __getattr__(name: str) -> Any:
        module = where.get(name)
        if module is not None:
            value = getattr(importlib.import_module(module), name)
        elif name in subs:
            value = importlib.import_module(f"{package}.{name}")
        else:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        setattr(sys.modules[package], name, value)  # later look-ups skip __getattr__
        return value

    def __dir__() -> list[str]:
        return sorted(set(vars(sys.modules[package])) | set(where) | subs)

    return __getattr__, __dir__


def draw(function: str, result: Any, **options: Any) -> Any:
    """Draw ``result`` with ``vvtlab.plotting.<function>`` and return the Axes drawn on.

    The ``.plot()`` method of a result class in a lower layer (identification, io) calls
    this: ``vvtlab.plotting`` (and matplotlib) are imported only when a figure is
    drawn, by name, so the module import graph keeps pointing one way (plotting
    imports identification, never the other way round).  The plotting function takes
    ``ax=`` / ``fig=`` and returns its Figure; this returns the Axes it drew on —
    one ``Axes`` for a one-panel figure, else a tuple — like ``pandas``' ``.plot()``.
    """
    plotting = importlib.import_module("vvtlab.plotting")
    if function not in plotting.__all__:
        raise AttributeError(f"vvtlab.plotting has no function {function!r}")
    ax, fig = options.get("ax"), options.get("fig")
    before = list(fig.axes) if fig is not None else []
    figure = getattr(plotting, function)(result, **options)
    if ax is not None:
        axes = [ax] if hasattr(ax, "plot") else list(ax)
    else:
        axes = [a for a in figure.axes if a not in before]
    return axes[0] if len(axes) == 1 else tuple(axes)

"""Registry of named plants, so the CLI and experiments can build them by name.

Plant authors register a factory once (at import of their module)::

    from vvtlab.plants._registry import register_plant
    register_plant("hydraulic-bench", HydraulicBench,
                   description="virtual hydraulic VVT bench (SPEC §5)")

and users call ``make_plant("hydraulic-bench", rpm=1500, oil_psi=60)``.
Factories take keyword-only operating-point arguments; ``make_plant``
passes only the keywords the factory accepts and names the ones it rejects.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

__all__ = ["PlantEntry", "make_plant", "plant_names", "register_plant"]


@dataclass(frozen=True)
class PlantEntry:
    """One registered plant: its factory and a one-line description."""

    name: str
    factory: Callable[..., Any]
    description: str


_REGISTRY: dict[str, PlantEntry] = {}


def register_plant(name: str, factory: Callable[..., Any], *, description: str = "",
                   replace: bool = False) -> None:
    """Register ``factory`` under ``name`` (lower case, e.g. ``"hydraulic-bench"``).

    Raises
    ------
    ValueError
        If ``name`` is empty or already registered (and not ``replace``).
    TypeError
        If ``factory`` is not callable.
    """
    if not isinstance(name, str) or not name.strip():
        raise ValueError(f"register_plant: name must be a non-empty string, got {name!r}")
    if not callable(factory):
        raise TypeError(f"register_plant: factory must be callable, got {type(factory).__name__}")
    key = name.strip().lower()
    _load_builtin()  # a user's plant never shadows a built-in one unnoticed
    if key in _REGISTRY and not replace and _REGISTRY[key].factory is not factory:
        raise ValueError(f"register_plant: a plant named {key!r} is already registered")
    _REGISTRY[key] = PlantEntry(key, factory, description)


def plant_names() -> tuple[str, ...]:
    """Names of the registered plants, sorted."""
    _load_builtin()
    return tuple(sorted(_REGISTRY))


def _load_builtin() -> None:
    global _BUILTIN_LOADED
    if not _BUILTIN_LOADED:
        _BUILTIN_LOADED = True
        _register_builtin()


_BUILTIN_LOADED = False


def _register_builtin() -> None:
    """Register the built-in plants (once, on the first lookup)."""
    from vvtlab.plants._hil import _make_hil

    register_plant("hil", _make_hil, description="HIL reference model (3.25)")

    from vvtlab.plants._evvt import _make_evvt_linear, _make_evvt_model
    from vvtlab.plants._evvt_bench import _make_evvt_bench

    register_plant("evvt-model", _make_evvt_model,
                   description="electric VVT physics model with cam torque (4.1)-(4.31)")
    register_plant("evvt-linear", _make_evvt_linear,
                   description="electric VVT linear design model (4.35)")
    register_plant("evvt-bench", _make_evvt_bench,
                   description="virtual electric VVT bench with oil-viscosity speed cap (§4.5-4.7)")

    from vvtlab.plants._dyno import _make_engine_dyno
    from vvtlab.plants._hydraulic import _make_hydraulic_bench

    register_plant("hydraulic-bench", _make_hydraulic_bench,
                   description="virtual hydraulic VVT bench, 900-1800 rpm, 45-60 psi (§3.5-3.7)")
    register_plant("engine-dyno", _make_engine_dyno,
                   description="engine dyno, intake + exhaust hydraulic phasers (§3.8-3.9)")


def make_plant(name: str, **operating_point: Any) -> Any:
    """Build the registered plant ``name`` at an operating point.

    Parameters
    ----------
    name : str
        A name from :func:`plant_names` (case-insensitive; ``_`` and ``-``
        are interchangeable).
    **operating_point
        Keyword arguments for the factory, e.g. ``rpm=1500, oil_psi=60``.
        Keywords whose value is ``None`` are dropped (so a CLI can pass
        every option it has).

    Returns
    -------
    Plant
        A fresh plant object.

    Raises
    ------
    ValueError
        Unknown name (the message lists the known ones), or a keyword the
        factory does not accept.
    """
    _load_builtin()
    key = str(name).strip().lower().replace("_", "-")
    entry = _REGISTRY.get(key)
    if entry is None:
        raise ValueError(f"make_plant: unknown plant {name!r}; known plants: "
                         f"{', '.join(sorted(_REGISTRY)) or '(none)'}")
    kwargs = {k: v for k, v in operating_point.items() if v is not None}
    try:
        sig = inspect.signature(entry.factory)
    except (TypeError, ValueError):  # pragma: no cover - builtins without signature
        sig = None
    if sig is not None and not any(p.kind is inspect.Parameter.VAR_KEYWORD
                                   for p in sig.parameters.values()):
        bad = sorted(k for k in kwargs if k not in sig.parameters)
        if bad:
            ok = sorted(p for p in sig.parameters if p != "self")
            raise ValueError(f"make_plant: plant {key!r} does not take {', '.join(bad)}; "
                             f"it takes: {', '.join(ok) or '(no options)'}")
    return entry.factory(**kwargs)

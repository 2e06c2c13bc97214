"""Gain scheduling in the tick loop of :func:`vvtlab.simulate`.

A controller that has an operating point states it by a ``schedule(rpm, oil_psi)``
method (vvtlab.design's :class:`~vvtlab.design.GainScheduledController`: "call when
the operating point changes").  The loop calls it at every tick whose engine speed
differs from the last one scheduled, with the speed at the tick (``SimulationResult.rpm``,
the profile the plant is advanced on, as the feedforward takes it) and the plant's oil
pressure at that speed (``plant.oil_pressure_at(rpm)``: the hydraulic bench's pump, the
dyno's engine pump).  A plant without an oil pressure takes the controller's own
pressure axis when it has one value (``controller.pressures``); otherwise the run is
refused with the missing piece named.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["is_scheduled", "scheduler"]


def is_scheduled(ctrl: Any) -> bool:
    """Whether ``ctrl`` has an operating point the loop moves (a ``schedule`` method)."""
    return ctrl is not None and callable(getattr(ctrl, "schedule", None))


def _pressure_of(plant: Any, ctrl: Any) -> tuple[Callable[[float], float], str]:
    """The oil pressure (psi) by engine speed the controller is scheduled on, and where
    it comes from."""
    oil = getattr(plant, "oil_pressure_at", None)
    if callable(oil):
        return (lambda rpm: float(oil(rpm))), f"the {type(plant).__name__}'s"
    axis = getattr(ctrl, "pressures", None)
    values = tuple(float(v) for v in axis) if axis is not None else ()
    if len(values) == 1:
        psi = values[0]
        return (lambda rpm: psi), "the controller's one pressure"
    raise ValueError(
        f"simulate: controller {type(ctrl).__name__} is gain-scheduled over oil pressure "
        f"({', '.join(f'{v:g}' for v in values) or 'no pressure axis'} psi) but the plant "
        f"{type(plant).__name__} has no oil pressure (no oil_pressure_at(rpm) method); run "
        "it on a plant with one (HydraulicBench, EngineDyno) or pass the frozen controller "
        "of one operating point, controller.at(rpm, oil_psi)")


def scheduler(plant: Any, ctrl: Any, rpm_t: NDArray[np.float64]
              ) -> tuple[Callable[[float], None] | None, str | None]:
    """``(schedule(rpm), metadata text)`` for a scheduled controller, else ``(None, None)``.

    ``schedule(rpm)`` moves the controller to ``(rpm, oil pressure at rpm)``; the loop
    calls it when the tick's speed changes.  The text is ``metadata["scheduling"]``,
    e.g. ``"rpm per tick, oil 60 psi (the HydraulicBench's)"``.

    Raises
    ------
    ValueError
        The plant has no oil pressure and the controller more than one pressure.
    """
    if not is_scheduled(ctrl):
        return None, None
    move = ctrl.schedule
    psi_of, source = _pressure_of(plant, ctrl)

    def schedule(rpm: float) -> None:
        move(rpm, psi_of(rpm))

    speeds = np.unique(np.asarray(rpm_t, dtype=float))
    psis = sorted({psi_of(float(r)) for r in speeds})   # (the loop asks each speed too)
    oil = (f"oil {psis[0]:g} psi" if len(psis) == 1
           else f"oil {psis[0]:g}..{psis[-1]:g} psi by the speed")
    when = (f"at {speeds[0]:g} rpm (constant)" if speeds.size == 1 else "rpm per tick")
    return schedule, f"{when}, {oil} ({source})"

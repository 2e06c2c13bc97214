"""The small protocol every plant satisfies, so users can plug in their own.

A plant is a stateful object advanced by the simulator over intervals in which
its command input is held constant (zero-order hold from the 5 ms controller
tick).  The simulator splits each tick at crank events, so ``advance`` is
called over arbitrary, possibly very short, intervals; linear parts should be
integrated exactly (matrix exponential), nonlinear parts with a fixed fine
internal step.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

__all__ = ["Plant"]


@runtime_checkable
class Plant(Protocol):
    """Protocol of a (possibly nonlinear, multi-output) VVT plant.

    Attributes
    ----------
    n_inputs : int
        Number of command channels (1 for a single phaser; 2 for intake and
        exhaust on the dyno).
    n_outputs : int
        Number of cam-phase outputs (°CA).
    input_limits : tuple of ndarray
        ``(low, high)``, each shape ``(n_inputs,)``: the simulator saturates
        the command to this range before it reaches the plant (e.g. 0-5 V).
    """

    n_inputs: int
    n_outputs: int
    input_limits: tuple[NDArray[np.float64], NDArray[np.float64]]

    def reset(self, *, rng: np.random.Generator, rpm: float,
              phase: NDArray[np.float64] | None = None) -> None:
        """Start a run at engine speed ``rpm`` (phase ``phase`` °CA if given,
        else the plant's rest position), drawing any randomness from ``rng``."""
        ...

    def advance(self, u: NDArray[np.float64], t0: float, t1: float, rpm: float) -> None:
        """Integrate from ``t0`` to ``t1`` (s) with the command ``u`` (shape
        ``(n_inputs,)``, already saturated) held and engine speed ``rpm``."""
        ...

    def phase(self) -> NDArray[np.float64]:
        """True cam phase now, shape ``(n_outputs,)``, °CA (before sampling
        and quantization)."""
        ...

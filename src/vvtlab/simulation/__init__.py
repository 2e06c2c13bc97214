"""Multi-rate closed-loop simulation of VVT control loops (SPEC §6).

Functions and classes
---------------------
simulate, SimulationResult
    5 ms controller ticks with zero-order hold, cam phase sampled at crank
    events from the engine speed, quantized and held.
simulate_batch, BatchResult
    Many linear loops of one structure at once, vectorised over the batch.
Controller, Feedforward, LinearController, as_controller
    The controller / feedforward protocols and the LTI adapter.
EngineUnavailableError
    ``simulate(..., engine="compiled")`` cannot run the loop (says why).
Sensor
    The cam sensor: events per engine cycle, quantization, first event's angle.
SpeedProfile, speed_profile, crank_event_times
    Engine speed over time and the crank-event (cam sample) times.
MAX_TICKS, MAX_RPM
    Size limits of one run (ticks and crank events; engine speed).
"""

from vvtlab.simulation._batch import BatchResult, simulate_batch
from vvtlab.simulation._compiled import EngineUnavailableError
from vvtlab.simulation._controller import (
    Controller,
    Feedforward,
    LinearController,
    as_controller,
)
from vvtlab.simulation._engine import SpeedProfile, crank_event_times, speed_profile
from vvtlab.simulation._loop import Sensor
from vvtlab.simulation._simulate import MAX_RPM, MAX_TICKS, SimulationResult, simulate

__all__ = [
    "MAX_RPM",
    "MAX_TICKS",
    "BatchResult",
    "Controller",
    "EngineUnavailableError",
    "Feedforward",
    "LinearController",
    "Sensor",
    "SimulationResult",
    "SpeedProfile",
    "as_controller",
    "crank_event_times",
    "simulate",
    "simulate_batch",
    "speed_profile",
]

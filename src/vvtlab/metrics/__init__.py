"""Performance metrics of VVT control runs (thesis §3.6.5, §4.4, §4.6.3).

Functions and classes
---------------------
step_response_metrics, step_metrics, StepMetrics, StepReport, StepSummary
    Against the reference level: overshoot (°CA beyond it), 10-90 % rise
    (interpolated), ±1 °CA settling (None if the step never settles), final
    error, control effort and command chatter, per transition (Table 3-4).
cycle_errors, CycleErrors
    Tracking error at the end of each engine cycle (Tables 4-2, 4-3).
sinusoid_fit, SinusoidFit
    Closed-loop gain and phase lag by a least-squares fit of the
    fundamental (Table 4-5).
held_on_grid
    Event-sampled data (cam phase at crank events) held onto the tick grid.
"""

from vvtlab.metrics._common import held_on_grid
from vvtlab.metrics._sinusoid import SinusoidFit, sinusoid_fit
from vvtlab.metrics._step import (
    StepMetrics,
    StepReport,
    StepSummary,
    step_metrics,
    step_response_metrics,
)
from vvtlab.metrics._tracking import CycleErrors, cycle_errors

__all__ = [
    "CycleErrors",
    "SinusoidFit",
    "StepMetrics",
    "StepReport",
    "StepSummary",
    "cycle_errors",
    "held_on_grid",
    "sinusoid_fit",
    "step_metrics",
    "step_response_metrics",
]

"""The sensor, and the one tick loop of :func:`vvtlab.simulate` over a loop state.

The loop (:func:`run_loop`) is written once for every plant.  What differs
between one channel and several is only how a value looks — a Python float
for one command and one phase (fast: no numpy work per tick beyond the
plant's own), a ``(p,)`` / ``(m,)`` array otherwise — and that lives in the
few small functions a :class:`LoopState` carries (``sense``, ``quantize``,
``saturate``, ``hold``, ``control``, ``feedforward``), built by
:func:`loop_state`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vvtlab._validate import check_integer, check_number
from vvtlab.plants import Plant
from vvtlab.simulation._controller import Controller, Feedforward, LinearController
from vvtlab.simulation._engine import SpeedProfile

__all__ = ["LoopState", "Sensor", "loop_state", "run_loop"]

_F = NDArray[np.float64]


def check_sensor(events_per_cycle: Any, quantization: Any, event_offset: Any,
                 who: str) -> tuple[int, float, float]:
    """The sensor settings checked (``who: argument ...`` messages), normalized."""
    epc = check_integer(events_per_cycle, f"{who}: events_per_cycle", lo=1)
    q = check_number(quantization, f"{who}: quantization", lo=0.0,
                     what="a number (°CA, 0: none)")
    dtheta = 720.0 / epc
    off = check_number(event_offset, f"{who}: event_offset", lo=0.0)
    if off >= dtheta:
        raise ValueError(f"{who}: event_offset must be in [0, {dtheta:g}) crank degrees "
                         f"for {epc} events per cycle, got {event_offset!r}")
    return epc, q, off


@dataclass(frozen=True)
class Sensor:
    """The cam-phase sensor of a simulated loop (``simulate(..., sensor=Sensor(...))``).

    Attributes
    ----------
    events_per_cycle : int
        Cam samples per engine cycle (4 on the benches); at constant speed
        the event period is ``120 / (rpm * events_per_cycle)`` s.
    quantization : float
        Resolution, °CA: a sample ``y`` reads ``q * floor(y / q + 1/2)``;
        0 turns it off.
    event_offset : float
        Crank angle of the first event, ° in ``[0, 720 / events_per_cycle)``;
        0 puts an event at ``t = 0``.

    Examples
    --------
    >>> Sensor(events_per_cycle=1, quantization=0.5)
    Sensor(events_per_cycle=1, quantization=0.5, event_offset=0.0)
    >>> Sensor(event_offset=200.0)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: Sensor: event_offset must be in [0, 180) crank degrees ... got 200.0
    """

    events_per_cycle: int = 4
    quantization: float = 1.0
    event_offset: float = 0.0

    def __post_init__(self) -> None:
        vals = check_sensor(self.events_per_cycle, self.quantization, self.event_offset,
                            "Sensor")
        for name, v in zip(("events_per_cycle", "quantization", "event_offset"), vals,
                           strict=True):
            object.__setattr__(self, name, v)


@dataclass(eq=False)
class LoopState:
    """Everything one run's tick loop touches: the parts, and the buffers it fills.

    Values are Python floats for a one-command, one-phase loop and ``(p,)`` /
    ``(m,)`` arrays otherwise; the functions below hide which.

    Attributes
    ----------
    plant : Plant
    control : callable
        Closed loop: error ``r - y`` -> command; open loop: reference -> command.
    closed : bool
    feedforward : callable or None
        ``(t, r, rpm) -> u_ff``, added before saturation.
    sense : callable
        The plant's true phase now (a read of its state: two reads with no advance
        between give the same value, so the loop reuses an event's sample as the
        phase at a tick that ends on it).
    quantize : callable
        A sample as the sensor reads it.
    saturate : callable
        The command clipped to the plant's ``input_limits``.
    hold : callable
        The command as ``advance`` takes it (a ``(m,)`` array; a float for a plant's
        float interface).
    advance : callable
        ``plant.advance``, or ``plant.advance_scalar`` when a one-command, one-phase
        plant offers the optional float interface (``advance_scalar(u: float, t0, t1,
        rpm)`` and ``phase_scalar() -> float``, the same step as ``advance`` /
        ``phase`` without a ``(1,)`` array each way).
    state : callable or None
        ``plant.state`` when states are recorded.
    schedule : callable or None
        ``schedule(rpm)``: a gain-scheduled controller moved to the operating point of
        an engine speed (:func:`vvtlab.simulation._scheduling.scheduler`), called at each
        tick whose speed differs from the last one scheduled; None: no schedule.
    delayed : bool
        Controller timing ``"next-tick"``: the controller uses the reading held one
        tick earlier (a unit delay between sample and controller); else the reading
        held at the tick (``"same-tick"``).
    phase, measured, command, raw, ff, event_phase, event_measured : list
        Per-tick and per-event buffers (preallocated), filled by :func:`run_loop`.
    states : list
        Recorded plant states.
    """

    plant: Plant
    control: Callable[[Any], Any]
    closed: bool
    feedforward: Callable[[float, Any, float], Any] | None
    sense: Callable[[], Any]
    quantize: Callable[[Any], Any]
    saturate: Callable[[Any], Any]
    hold: Callable[[Any], Any]
    advance: Callable[[Any, float, float, float], None]
    state: Callable[[], Any] | None
    delayed: bool = False
    schedule: Callable[[float], None] | None = None
    phase: list[Any] = field(default_factory=list)
    measured: list[Any] = field(default_factory=list)
    command: list[Any] = field(default_factory=list)
    raw: list[Any] = field(default_factory=list)
    ff: list[Any] = field(default_factory=list)
    event_phase: list[Any] = field(default_factory=list)
    event_measured: list[Any] = field(default_factory=list)
    states: list[_F] = field(default_factory=list)

    def allocate(self, n: int, n_events: int) -> None:
        """Size the buffers for ``n`` ticks and at most ``n_events`` events."""
        self.phase, self.measured = [0.0] * n, [0.0] * n
        self.command, self.raw = [0.0] * n, [0.0] * n
        self.ff = [0.0] * n
        self.event_phase, self.event_measured = [0.0] * n_events, [0.0] * n_events
        self.states = []


def _same(u: Any) -> Any:
    return u


def _scalar_parts(plant: Plant, ctrl: Controller | None, ff: Feedforward | None,
                  q: float, lo: float, hi: float) -> dict[str, Any]:
    """The loop's functions on Python floats (one command, one phase)."""
    phase_fn = plant.phase
    floor = math.floor
    control: Callable[[Any], Any]
    if ctrl is None:
        control = float
    elif isinstance(ctrl, LinearController) and ctrl.scalar and ctrl.n_states == 0:
        gain = float(ctrl.D[0, 0])          # step_scalar's ``d * e`` without its calls

        def control(e: float) -> float:
            return gain * e
    elif isinstance(ctrl, LinearController) and ctrl.scalar:
        control = ctrl.scalar_stepper()
    else:
        step = ctrl.step

        def control(e: float) -> float:
            return float(np.asarray(step(np.array([e])), dtype=float).reshape(-1)[0])
    feed = None
    if ff is not None:
        ff_step = ff.step

        def feed(t: float, r: Any, rpm: float) -> float:
            return float(np.asarray(ff_step(t, r, rpm), dtype=float).reshape(-1)[0])
    sense: Callable[[], float] = lambda: float(phase_fn()[0])  # noqa: E731
    hold: Callable[[float], Any] = lambda u: np.array([u])  # noqa: E731
    advance = plant.advance
    fast_advance = getattr(plant, "advance_scalar", None)
    fast_phase = getattr(plant, "phase_scalar", None)
    if callable(fast_advance) and callable(fast_phase):
        # the plant's optional float interface: the same step without a (1,) array each way
        sense, hold, advance = fast_phase, _same, fast_advance
    return {
        "control": control, "feedforward": feed, "sense": sense,
        "quantize": (lambda y: q * floor(y / q + 0.5)) if q > 0 else float,
        "saturate": lambda u: lo if u < lo else (hi if u > hi else u),
        "hold": hold, "advance": advance,
    }


def _array_parts(plant: Plant, ctrl: Controller | None, ff: Feedforward | None,
                 q: float, lo: _F, hi: _F) -> dict[str, Any]:
    """The loop's functions on arrays (several commands or phases)."""
    m, p = int(plant.n_inputs), int(plant.n_outputs)
    phase_fn = plant.phase
    control: Callable[[Any], Any]
    if ctrl is None:
        control = np.array
    else:
        step = ctrl.step

        def control(e: _F) -> _F:
            return np.array(step(e), dtype=float).reshape(m)
    feed = None
    if ff is not None:
        ff_step = ff.step

        def feed(t: float, r: _F, rpm: float) -> _F:
            return np.array(ff_step(t, float(r[0]) if p == 1 else r, rpm),
                            dtype=float).reshape(m)
    bounded = bool(np.any(np.isfinite(lo)) or np.any(np.isfinite(hi)))
    return {
        "control": control, "feedforward": feed,
        "sense": lambda: np.array(phase_fn(), dtype=float).reshape(p),
        "quantize": ((lambda y: q * np.floor(y / q + 0.5)) if q > 0
                     else (lambda y: np.array(y, dtype=float))),
        "saturate": (lambda u: np.minimum(np.maximum(u, lo), hi)) if bounded else _same,
        "hold": _same, "advance": plant.advance,
    }


def loop_state(plant: Plant, ctrl: Controller | None, ff: Feedforward | None, *,
               quantization: float, record_states: bool, delayed: bool = False,
               schedule: Callable[[float], None] | None = None) -> LoopState:
    """The :class:`LoopState` of a run (floats for one channel, arrays otherwise)."""
    m, p = int(plant.n_inputs), int(plant.n_outputs)
    lo = np.asarray(plant.input_limits[0], dtype=float).reshape(m)
    hi = np.asarray(plant.input_limits[1], dtype=float).reshape(m)
    if m == 1 and p == 1:
        parts = _scalar_parts(plant, ctrl, ff, quantization, float(lo[0]), float(hi[0]))
    else:
        parts = _array_parts(plant, ctrl, ff, quantization, lo, hi)
    state_fn = getattr(plant, "state", None) if record_states else None
    return LoopState(plant=plant, closed=ctrl is not None, delayed=delayed, schedule=schedule,
                     state=state_fn if callable(state_fn) else None, **parts)


def run_loop(s: LoopState, ref: list[Any], t: list[float], rpm_t: list[float],
             prof: SpeedProfile, ev_t: list[float], i_ev: int, y_held: Any) -> int:
    """Run the ticks ``t`` (semantics: :func:`vvtlab.simulate`, Notes); returns the
    number of events sampled.  ``ref`` holds the reference (closed loop) or command
    (open loop) per tick, ``y_held`` the sensor reading at ``t = 0``, ``i_ev`` the
    events already taken at ``t <= 0``."""
    n = len(t)
    ev = [*ev_t, math.inf]              # a sentinel: no bounds test per tick
    const_rpm, rpm_c = bool(prof.constant), rpm_t[0]
    control, closed, feed = s.control, s.closed, s.feedforward
    sense, quantize, saturate, hold = s.sense, s.quantize, s.saturate, s.hold
    advance, state = s.advance, s.state
    phases, meas, cmds, raws, ffs = s.phase, s.measured, s.command, s.raw, s.ff
    ev_true, ev_meas = s.event_phase, s.event_measured
    last = n - 1
    same_hold = hold is _same           # arrays and the float interface: no conversion
    delayed = s.delayed
    sched, rpm_s = s.schedule, math.nan   # the speed last scheduled (none yet)
    y_prev = y_held                     # next-tick timing: the reading one tick ago
    y_now = sense()                     # the true phase at the tick
    y = y_now
    for k in range(n):
        tk = t[k]
        phases[k] = y_now
        if delayed:
            y_use, y_prev = y_prev, y_held
        else:
            y_use = y_held
        meas[k] = y_use
        if state is not None:
            s.states.append(np.array(state(), dtype=float).ravel())
        if sched is not None and rpm_t[k] != rpm_s:
            rpm_s = rpm_t[k]
            sched(rpm_s)
        rk = ref[k]
        u = control(rk - y_use) if closed else control(rk)
        if feed is not None:
            uff = feed(tk, rk, rpm_t[k])
            ffs[k] = uff
            u = u + uff
        raws[k] = u
        us = saturate(u)
        cmds[k] = us
        if k == last:
            break
        ua = us if same_hold else hold(us)
        t_next = t[k + 1]
        ta = tk
        while ev[i_ev] <= t_next:
            te = ev[i_ev]
            if te > ta:
                advance(ua, ta, te, rpm_c if const_rpm else float(prof(0.5 * (ta + te))))
                ta = te
            y = sense()
            ev_true[i_ev] = y
            y_held = quantize(y)
            ev_meas[i_ev] = y_held
            i_ev += 1
        if t_next > ta:
            advance(ua, ta, t_next, rpm_c if const_rpm else float(prof(0.5 * (ta + t_next))))
            y_now = sense()
        else:                           # the tick ended on an event: its sample is the phase
            y_now = y
    return i_ev

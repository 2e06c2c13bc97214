"""The multi-rate closed-loop simulator (SPEC §6)."""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from numbers import Real
from typing import Any, Literal, TypeAlias, get_args

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from vvtlab._validate import check_integer, check_number, check_samples, real_array
from vvtlab.plants import LinearPlant, Plant
from vvtlab.signals import parse_reference
from vvtlab.simulation._compiled import ENGINES, Engine, choose_engine, run_compiled
from vvtlab.simulation._controller import (
    Controller,
    Feedforward,
    LinearController,
    as_controller,
)
from vvtlab.simulation._engine import SpeedProfile, crank_event_times, speed_profile
from vvtlab.simulation._loop import Sensor, check_sensor, loop_state, run_loop
from vvtlab.simulation._scheduling import scheduler

__all__ = ["SimulationResult", "simulate"]

_F = NDArray[np.float64]
#: What ``simulate`` takes as a plant, a controller, a reference, an engine speed.
PlantLike: TypeAlias = Plant | control.StateSpace | control.TransferFunction
ControllerLike: TypeAlias = (Controller | control.StateSpace | control.TransferFunction
                             | float | ArrayLike | None)
ReferenceLike: TypeAlias = ArrayLike | float | str | Callable[[Any], ArrayLike]
SpeedLike: TypeAlias = float | ArrayLike | Callable[[Any], ArrayLike]
#: When the controller uses a cam sample: at the tick that first sees it, or one tick later.
Timing: TypeAlias = Literal["same-tick", "next-tick"]
_TIMINGS: tuple[str, ...] = get_args(Timing)
#: Largest run simulate accepts: ticks (and crank events), 2.8 h at 5 ms.
MAX_TICKS = 2_000_000
#: Fastest engine speed simulate accepts, rpm.
MAX_RPM = 100_000.0


@dataclass(frozen=True)
class SimulationResult:
    """Outcome of :func:`simulate`.

    Single-channel signals are ``(N,)`` arrays, multichannel ones ``(N, ch)``
    (time along axis 0); event signals are ``(K,)`` / ``(K, ch)``.

    Attributes
    ----------
    time : ndarray, shape (N,)
        Controller ticks ``k * dt``, s.
    reference : ndarray, shape (N,) or (N, p)
        Reference at the ticks, °CA (open loop: the command reference).
    command : ndarray, shape (N,) or (N, m)
        Command applied over ``[t_k, t_k + dt)`` after saturation (V, rpm...).
    measured : ndarray, shape (N,) or (N, p)
        Cam phase the controller used at each tick: the latest crank-event
        sample at or before the tick (``timing="next-tick"``: before the
        previous tick), quantized and held, °CA.
    phase : ndarray, shape (N,) or (N, p)
        True cam phase at the ticks (before the control update), °CA.
    rpm : ndarray, shape (N,)
        Engine speed at the ticks, rpm.
    event_times : ndarray, shape (K,)
        Crank-event (cam sample) times, s.
    event_measured : ndarray, shape (K,) or (K, p)
        Quantized samples taken at the events, °CA.
    event_phase : ndarray, shape (K,) or (K, p)
        True phase at the events, °CA.
    event_tick : ndarray of int, shape (K,)
        Index of the tick at which the controller first uses each event
        (``ceil(t_event / dt)``; one more with ``timing="next-tick"``, which
        is ``N`` for events in the last tick).
    controller_output : ndarray, shape (N,) or (N, m)
        Controller plus feedforward output before saturation.
    feedforward : ndarray or None
        Feedforward part of ``controller_output`` (None without feedforward).
    states : ndarray or None, shape (N, n_states)
        Plant state at the ticks if requested (``record_states=True``) and
        the plant has a ``state()`` method.
    dt : float
        Controller tick, s.
    events_per_cycle : int
    quantization : float
        Measurement resolution, °CA (0: none).
    closed_loop : bool
    metadata : mapping
        Free-form description (plant, controller adaptation, seed, ...;
        ``"engine"``: which loop ran and why; ``"scheduling"``: how a gain-scheduled
        controller was scheduled, e.g. ``"rpm per tick, oil 60 psi (the HydraulicBench's)"``).
    """

    time: _F
    reference: _F
    command: _F
    measured: _F
    phase: _F
    rpm: _F
    event_times: _F
    event_measured: _F
    event_phase: _F
    event_tick: NDArray[np.int64]
    controller_output: _F
    feedforward: _F | None
    states: _F | None
    dt: float
    events_per_cycle: int
    quantization: float
    closed_loop: bool
    metadata: Mapping[str, str] = field(default_factory=dict)

    def __repr__(self) -> str:
        from vvtlab.simulation._summary import simulation_summary

        return simulation_summary(self).text()

    def _repr_html_(self) -> str:
        from vvtlab.simulation._summary import simulation_summary

        return simulation_summary(self).html()

    @property
    def error(self) -> _F:
        """Tracking error ``reference - measured`` at the ticks (closed loop), °CA."""
        return np.asarray(self.reference - self.measured)

    def to_record(self) -> Any:
        """The run as a :class:`vvtlab.io.Record` (an experiment record).

        Fast channels ``r`` (reference; in open loop the command reference),
        ``u`` (applied command), ``rpm``, ``y`` (held measurement seen by the
        controller) and ``phase_true``; event channel ``phase`` = the
        quantized samples at the crank events, so identification can be run
        on a simulated experiment.  Multichannel signals become ``r1, r2,
        ...``, ``u1, ...``, ``phase1, ...``.
        """
        from vvtlab.io import EventChannel, Record

        fast: dict[str, _F] = {}
        events: dict[str, Any] = {}
        units: dict[str, str] = {"rpm": "rpm"}

        def put(name: str, arr: _F, unit: str) -> None:
            a = np.asarray(arr, dtype=float)
            if a.ndim == 1:
                fast[name] = a
                units[name] = unit
            else:
                for j in range(a.shape[1]):
                    fast[f"{name}{j + 1}"] = np.ascontiguousarray(a[:, j])
                    units[f"{name}{j + 1}"] = unit

        cu = str(self.metadata.get("command_unit") or "unknown")
        put("r", self.reference, "degCA" if self.closed_loop else cu)
        put("u", self.command, cu)
        fast["rpm"] = np.asarray(self.rpm, dtype=float)
        put("y", self.measured, "degCA")
        put("phase_true", self.phase, "degCA")
        ev = np.asarray(self.event_measured, dtype=float)
        if ev.ndim == 1:
            events["phase"] = EventChannel(self.event_times.copy(), ev.copy())
            units["phase"] = "degCA"
        else:
            for j in range(ev.shape[1]):
                events[f"phase{j + 1}"] = EventChannel(self.event_times.copy(),
                                                       np.ascontiguousarray(ev[:, j]))
                units[f"phase{j + 1}"] = "degCA"
        meta = {str(k): str(v) for k, v in self.metadata.items()}
        meta.setdefault("events_per_cycle", str(self.events_per_cycle))
        meta.setdefault("quantization_degCA", repr(self.quantization))
        return Record(dt=self.dt, fast=fast, events=events, units=units, metadata=meta)


def _signal_on_grid(sig: ReferenceLike, t: _F, width: int, name: str) -> _F:
    """Reference / command on the ticks as ``(N, width)``."""
    n = t.size
    if callable(sig):
        try:
            out = np.asarray(sig(t), dtype=float)
        except (TypeError, ValueError):
            out = np.array([np.asarray(sig(float(ti)), dtype=float) for ti in t])
        if out.ndim == 0:
            out = np.full(n, float(out))
    elif isinstance(sig, Real) and not isinstance(sig, bool):
        out = np.full((n, width), check_number(sig, f"simulate: {name}"))
    elif isinstance(sig, np.ndarray | list | tuple):
        out = real_array(sig, f"simulate: {name}")
    else:
        raise TypeError(f"simulate: {name} must be an array on the tick grid, a number or a "
                        f"callable of t, got {type(sig).__name__}")
    if out.ndim == 1:
        out = out[:, None]
    if out.ndim != 2 or out.shape[0] != n or out.shape[1] not in (1, width):
        raise ValueError(f"simulate: {name} must have shape ({n},) or ({n}, {width}) "
                         f"(one value per controller tick of dt over the duration), "
                         f"got shape {np.shape(out)}")
    if out.shape[1] != width:
        out = np.repeat(out, width, axis=1)
    if not np.all(np.isfinite(out)):
        raise ValueError(f"simulate: {name} contains non-finite values")
    return np.ascontiguousarray(out)


#: Unit of the command of the built-in plants (docs/conventions.md "Units"), by class.
_COMMAND_UNITS = {"HydraulicBench": "V", "EngineDyno": "V", "HILPlant": "V",
                  "EVVTBench": "rpm", "EVVTModel": "rpm", "EVVTLinear": "rpm"}


def command_unit(plant: object) -> str:
    """Unit of a plant's command: its ``command_unit`` attribute if it has one, the
    built-in plants' (V for the hydraulic actuators, rpm of motor speed for the EVVT),
    else ``"unknown"``."""
    return str(getattr(plant, "command_unit", None)
               or _COMMAND_UNITS.get(type(plant).__name__, "unknown"))


def _first_rpm(rpm: SpeedLike, t: _F) -> float:
    """Engine speed at ``t = 0`` (for references timed in engine cycles)."""
    return float(speed_profile(rpm, t)(t[:1])[0])


def _reference_channel(path: str) -> _F:
    """The fast channel ``r`` of a record file (``file:PATH`` references)."""
    from vvtlab.io import read_record

    rec = read_record(path)
    if "r" not in rec.fast:
        raise ValueError(f"reference file: {path} has no fast channel 'r' "
                         f"(has {', '.join(rec.fast)})")
    return np.asarray(rec.fast["r"], dtype=float)


class _Biased:
    """A feedforward plus a constant command (the null-duty bias)."""

    def __init__(self, inner: Feedforward | None, bias: ArrayLike, m: int) -> None:
        try:
            b = np.broadcast_to(real_array(bias, "simulate: bias"), (m,)).copy()
        except (TypeError, ValueError):
            raise ValueError(f"simulate: bias must be a number or {m} numbers (one per "
                             f"command), got {bias!r}") from None
        if not np.all(np.isfinite(b)):
            raise ValueError(f"simulate: bias must be finite, got {bias!r}")
        self.inner, self.bias = inner, b

    def reset(self) -> None:
        if self.inner is not None:
            self.inner.reset()

    def step(self, t: float, r: Any, rpm: float) -> Any:
        u: Any = self.bias.copy() if self.bias.size > 1 else float(self.bias[0])
        if self.inner is not None:
            extra = np.asarray(self.inner.step(t, r, rpm), dtype=float).reshape(-1)
            u = u + (extra if self.bias.size > 1 else float(extra[0]))
        return u


def _as_plant(plant: PlantLike) -> Plant:
    if isinstance(plant, control.StateSpace | control.TransferFunction):
        return LinearPlant(plant)
    if not isinstance(plant, Plant):
        raise TypeError("simulate: plant must satisfy the vvtlab.plants.Plant protocol "
                        "(n_inputs, n_outputs, input_limits, reset, advance, phase) or be a "
                        f"python-control LTI model, got {type(plant).__name__}")
    return plant


def _diverged(phase: Any, t: _F, exc: BaseException | None) -> None:
    """Raise the named divergence error if a recorded phase is not finite."""
    ok = np.isfinite(np.asarray(phase, dtype=float))
    if ok.all():  # one vectorized test: the tick is looked for only when it failed
        return
    k = int(np.argmin(ok.reshape(ok.shape[0], -1).all(axis=1)))
    raise ValueError(f"simulate: the loop diverged: the cam phase left float's range "
                     f"(|phase| > 1.8e308) at t = {t[k]:.6g} s (tick {k}); the closed "
                     "loop is unstable, or a gain or the plant is out of scale") from exc


def _squeeze(a: _F) -> _F:
    return a[:, 0].copy() if a.ndim == 2 and a.shape[1] == 1 else a


def _controller_for(controller: ControllerLike, dt: float, m: int, p: int
                    ) -> tuple[Controller | None, str]:
    """The controller adapted to the plant's ``m`` commands and ``p`` phases."""
    if controller is None:
        return None, "open loop"
    ctrl, how = as_controller(controller, dt)
    if not isinstance(ctrl, LinearController) or (ctrl.n_inputs == p and ctrl.n_outputs == m):
        return ctrl, how
    if ctrl.n_inputs == 1 and ctrl.n_outputs == 1 and how == "gain":
        if m != p:
            raise ValueError(f"simulate: a scalar gain needs a square plant, got "
                             f"{m} inputs and {p} outputs")
        k = float(ctrl.D[0, 0])
        return LinearController(np.zeros((0, 0)), np.zeros((0, p)), np.zeros((m, 0)),
                                k * np.eye(m)), how
    raise ValueError(f"simulate: controller maps {ctrl.n_inputs} errors to {ctrl.n_outputs} "
                     f"commands but the plant has {p} outputs and {m} inputs")


def _generator(rng: int | np.random.Generator, seed: int | None
               ) -> tuple[np.random.Generator, str]:
    """The run's generator from ``rng`` (or the deprecated ``seed``), and its description."""
    if seed is not None:
        warnings.warn("simulate: seed= is deprecated, pass rng= (an int seed or a "
                      "numpy.random.Generator)", DeprecationWarning, stacklevel=3)
        if not (isinstance(rng, int) and not isinstance(rng, bool) and rng == 0):
            raise ValueError("simulate: give rng= only (seed= is its deprecated alias), "
                             "not both")
        rng = seed
    if isinstance(rng, np.random.Generator):
        return rng, f"Generator({type(rng.bit_generator).__name__})"
    s = check_integer(rng, "simulate: rng (an int seed or a numpy.random.Generator)", lo=0)
    return np.random.default_rng(s), str(s)


def _sensor_of(sensor: Sensor | None, events_per_cycle: int | None,
               quantization: float | None, event_offset: float | None) -> Sensor:
    keywords = (events_per_cycle, quantization, event_offset)
    if sensor is None:
        d = Sensor()
        return Sensor(*check_sensor(
            d.events_per_cycle if events_per_cycle is None else events_per_cycle,
            d.quantization if quantization is None else quantization,
            d.event_offset if event_offset is None else event_offset, "simulate"))
    if not isinstance(sensor, Sensor):
        raise TypeError(f"simulate: sensor must be a vvtlab.simulation.Sensor, got "
                        f"{type(sensor).__name__}")
    if any(v is not None for v in keywords):
        raise ValueError("simulate: give the sensor as sensor= or as events_per_cycle/"
                         "quantization/event_offset, not both")
    return sensor


def _event_times(prof: SpeedProfile, t: _F, dt: float, sensor: Sensor
                 ) -> tuple[_F, NDArray[np.int64]]:
    """Crank-event times (those within ``1e-9 dt`` of a tick snapped onto it) and the
    tick at which the controller first sees each."""
    ev_t = crank_event_times(prof, float(t[-1]), events_per_cycle=sensor.events_per_cycle,
                             offset=sensor.event_offset)
    kk = np.rint(ev_t / dt)
    near = np.abs(ev_t - kk * dt) <= 1e-9 * dt
    ev_t = np.where(near, kk * dt, ev_t)
    return ev_t, np.where(near, kk, np.ceil(ev_t / dt)).astype(np.int64)


def _speed(rpm: SpeedLike, t: _F, duration: float, sensor: Sensor) -> SpeedProfile:
    prof = speed_profile(rpm, t)
    top = float(np.max(prof.knot_rpm)) if np.size(prof.knot_rpm) else 0.0
    if top > MAX_RPM:
        raise ValueError(f"simulate: rpm {top:g} is beyond any engine (at most {MAX_RPM:g})")
    check_samples(top / 120.0 * float(sensor.events_per_cycle) * duration, "simulate",
                  f"{duration:g} s at {top:g} rpm and {sensor.events_per_cycle} events per "
                  "cycle (crank events)", limit=MAX_TICKS)
    return prof


def _feedforward_of(feedforward: Feedforward | None, bias: ArrayLike | None, m: int
                    ) -> Feedforward | None:
    ff = _Biased(feedforward, bias, m) if bias is not None else feedforward
    if ff is not None and not (callable(getattr(ff, "step", None))
                               and callable(getattr(ff, "reset", None))):
        raise TypeError("simulate: feedforward must have reset() and step(t, r, rpm), "
                        f"got {type(ff).__name__}")
    return ff


def _table(values: list[Any], width: int) -> _F:
    """Loop buffer -> ``(N,)`` (one channel) or ``(N, width)``."""
    return _squeeze(np.array(values, dtype=float).reshape(len(values), width))


def simulate(plant: PlantLike, controller: ControllerLike, reference: ReferenceLike, *,
             duration: float, dt: float = 0.005, rpm: SpeedLike = 1500.0,
             sensor: Sensor | None = None, events_per_cycle: int | None = None,
             quantization: float | None = None, event_offset: float | None = None,
             feedforward: Feedforward | None = None, rng: int | np.random.Generator = 0,
             initial_phase: ArrayLike | None = None, record_states: bool = False,
             bias: ArrayLike | None = None, seed: int | None = None,
             timing: Timing = "same-tick", engine: Engine = "auto") -> SimulationResult:
    """Simulate a multi-rate VVT control loop (or an open-loop run).

    Parameters
    ----------
    plant : Plant or control.StateSpace / control.TransferFunction
        The actuator (:class:`vvtlab.plants.Plant`); an LTI model (command
        in, phase out) is wrapped in :class:`vvtlab.plants.LinearPlant`.
    controller : control LTI, number, (m, p) array, Controller, or None
        Maps ``e = r - y`` to ``u`` at each tick.  Discrete LTI at ``dt``
        is used as is; a continuous one is discretized by **Tustin** at
        ``dt`` (``control.sample_system(K, dt, method="tustin")``); numbers
        and arrays are static gains; any object with ``reset()`` and
        ``step(e) -> u`` (:class:`Controller`) is called as is; one that also
        has ``schedule(rpm, oil_psi)`` (``GainScheduledController``) is scheduled at
        each tick's speed (``SimulationResult.rpm``) and the plant's oil pressure
        (``plant.oil_pressure_at(rpm)``; a plant without one: the controller's
        pressure axis if it has one value, else ``ValueError``) whenever the speed
        changes, and ``metadata["scheduling"]`` says how.  ``None``
        runs open loop: ``reference`` is then the command.
    reference : array (N,) or (N, p), number, str, or callable of t
        Reference at the ``N = floor(duration / dt)`` ticks ``k * dt``
        (°CA; the arrays of :mod:`vvtlab.signals` on ``time_grid(duration,
        dt)`` fit), a function of time evaluated there, or a string as
        ``vvtlab simulate --reference`` takes it (``"square:-20,0,4"``,
        ``"file:prbs.csv"``; :func:`vvtlab.signals.parse_reference`).
    duration : float
        Length of the run, s; ``N = floor(duration / dt + 1e-9)`` ticks.
    dt : float
        Controller tick, s (0.005 in the thesis).
    rpm : float, array (N,), or callable of t
        Engine speed; an array gives the speed at each tick (linear in
        between), a callable is sampled 8 times per tick.  Crank events
        come from integrating the crank angle.
    sensor : Sensor, optional
        The cam sensor (events per cycle, quantization, first event's crank
        angle); default ``Sensor()``, 4 events per cycle, 1 °CA, event at 0.
        The three keywords below say the same one at a time (give either).
    events_per_cycle : int, optional
        Cam samples per engine cycle (4 on the benches); the event period
        at constant speed is ``120 / (rpm * events_per_cycle)`` s.
    quantization : float, optional
        Measurement resolution, °CA: samples are rounded to the nearest
        multiple (``q * floor(y / q + 1/2)``); 0 turns it off.  Default 1.
    event_offset : float, optional
        Crank angle of the first event, ° in ``[0, 720 / events_per_cycle)``;
        0 (default) puts an event at ``t = 0``.  Before the first event the
        sensor shows the (quantized) phase at ``t = 0``.
    feedforward : Feedforward, optional
        Object with ``reset()`` and ``step(t, r, rpm) -> u_ff``; ``u_ff`` is
        added to the controller output before saturation.
    rng : int or numpy.random.Generator
        Randomness passed to ``plant.reset`` (noise and disturbances belong
        to the plant): a seed of ``numpy.random.default_rng`` or a generator.
    initial_phase : float or array (p,), optional
        Phase to start at (passed to ``plant.reset``); default the plant's
        rest position.
    record_states : bool
        Record ``plant.state()`` at the ticks when the plant has one.
    bias : float or array (m,), optional
        Constant command added to the controller output before saturation,
        e.g. the hydraulic bench's null duty that holds the operating point
        (``bench.null_duty(-14.0)`` V, thesis §3.6.1: "P = 0.1 plus the
        null-duty bias"); it is part of ``feedforward`` in the result.
    seed : int, optional
        Deprecated alias of ``rng`` (an int seed); warns.
    timing : {"same-tick", "next-tick"}
        When the controller uses a cam sample.  ``"same-tick"`` (default): at
        the first tick at or after the event, ``e_k = r_k - y_held(t_k)``.
        ``"next-tick"``: one tick later, ``e_k = r_k - y_held(t_(k-1))`` (the
        reading at ``t = 0`` at ``k = 0``) — a unit delay between the sampled
        measurement and the controller, as in a Simulink model whose sensor
        block feeds the controller through a ``1/z`` at the tick.  Equal to the
        same-tick run of a plant with an extra unit delay on its measurement.
        ``measured`` and ``event_tick`` say what the controller used, and when.
    engine : {"auto", "compiled", "python"}
        Which tick loop runs.  ``"python"``: the pure-Python reference loop.
        ``"compiled"``: the same loop compiled by numba (the optional extra
        ``vvtlab[fast]``); it runs the linear plants (:class:`vvtlab.plants.LinearPlant`,
        the HIL), the hydraulic bench and the dyno (the coupled cam torque too), and
        the EVVT model, bench and linear model, at a constant or a varying speed,
        with the controllers vvtlab designs (state space, PI, P:
        :class:`LinearController`; ``DiscreteController`` and
        ``GainScheduledController`` objects, the latter scheduled per tick from a
        table of its coefficients at each distinct tick speed), a constant ``bias``
        and vvtlab's EVVT
        feedforwards (``EVVTFeedforward``, ``HalfSpeedFeedforward``; one command), and
        gives the reference loop's run (byte for byte for one-channel controllers of
        up to 12 states; to rounding where the reference uses numpy's matrix product;
        ``tests/test_simulation_engines.py``).  ``"auto"`` (default): the
        compiled loop when it can run this loop, else the reference.
        ``metadata["engine"]`` says which ran and why (``"compiled: numba 0.68.1"``,
        ``"python: numba not installed"``, ``"python: the feedforward X has no
        compiled step"``).

    Returns
    -------
    SimulationResult

    Raises
    ------
    ValueError
        Non-positive ``duration``/``dt``/``rpm``, wrong signal shapes,
        negative ``quantization``, controller at another sample period,
        controller/plant dimensions that do not fit, or a controller scheduled over
        several oil pressures on a plant without one.
    TypeError
        Plant, controller, sensor or signals of the wrong type.
    EngineUnavailableError
        ``engine="compiled"`` and the compiled engine cannot run this loop (numba
        not installed, or a part without a compiled step; the message says which).

    Notes
    -----
    Each tick ``t_k = k dt``: record the true phase, form
    ``e_k = r_k - y_held`` (``timing="next-tick"``: the reading held at
    ``t_(k-1)``), ``u_k = sat(K(e_k) + u_ff,k)`` with the plant's
    ``input_limits``; hold ``u_k`` over ``[t_k, t_k+1)``, advancing the
    plant to each crank event in ``(t_k, t_k+1]`` and sampling (and
    quantizing) the phase there.  An event that falls between two ticks is
    seen at the next tick at or after it (``ceil``); an event within
    ``1e-9 dt`` of a tick counts as at the tick.  Saturation of the command
    and mechanical stops of the phase are the plant's.  The controller has
    no anti-windup (neither had the thesis's).  With one event per tick
    (e.g. 6000 rpm and 4 events per cycle), quantization 0 and a linear
    plant this is the ordinary single-rate sampled-data loop (zoh plant,
    discrete controller).  Deterministic given ``rng``.  One loop runs every
    plant (``vvtlab.simulation._loop``; docs/conventions.md "The loop").

    Examples
    --------
    >>> import control
    >>> from vvtlab.plants import HILPlant
    >>> res = simulate(HILPlant(), 0.5, 10.0, duration=1.0, rpm=1500)
    >>> res.measured.shape, res.event_times[:3].round(3).tolist()
    ((200,), [0.0, 0.02, 0.04])
    >>> simulate(HILPlant(), 0.5, 10.0, duration=1.0, sensor=Sensor(quantization=0),
    ...          rng=3).quantization
    0.0
    """
    if timing not in _TIMINGS:
        raise ValueError(f"simulate: timing must be one of {', '.join(map(repr, _TIMINGS))}, "
                         f"got {timing!r}")
    if engine not in ENGINES:
        raise ValueError(f"simulate: engine must be one of {', '.join(map(repr, ENGINES))}, "
                         f"got {engine!r}")
    dt = check_number(dt, "simulate: dt", lo=0.0, lo_open=True)
    duration = check_number(duration, "simulate: duration", lo=0.0, lo_open=True)
    sens = _sensor_of(sensor, events_per_cycle, quantization, event_offset)
    gen, rng_text = _generator(rng, seed)
    check_samples(duration / dt, "simulate", f"duration {duration:g} s at dt {dt:g} s",
                  limit=MAX_TICKS)
    n = int(np.floor(duration / dt + 1e-9))
    if n < 1:
        raise ValueError(f"simulate: duration must cover at least one tick of dt={dt} s, "
                         f"got {duration}")
    the_plant = _as_plant(plant)
    m, p = int(the_plant.n_inputs), int(the_plant.n_outputs)
    t: _F = np.asarray(np.arange(n) * dt, dtype=np.float64)
    ctrl, how = _controller_for(controller, dt, m, p)
    if isinstance(reference, str):
        reference = parse_reference(reference, t, rpm=_first_rpm(rpm, t),
                                    read_file=_reference_channel)
    ref = _signal_on_grid(reference, t, p if ctrl is not None else m, "reference")
    prof = _speed(rpm, t, duration, sens)
    rpm_t = prof(t) if not prof.constant else np.full(n, prof.knot_rpm[0])
    ev_t, ev_tick = _event_times(prof, t, dt, sens)
    init = None if initial_phase is None else np.broadcast_to(
        real_array(initial_phase, "simulate: initial_phase"), (p,)).copy()
    if init is not None and not np.all(np.isfinite(init)):
        raise ValueError(f"simulate: initial_phase must be finite, got {initial_phase!r}")
    ff = _feedforward_of(feedforward, bias, m)
    the_plant.reset(rng=gen, rpm=float(rpm_t[0]), phase=init)
    if ctrl is not None:
        ctrl.reset()
    if ff is not None:
        ff.reset()

    delayed = timing == "next-tick"
    other_ff = ff.inner if isinstance(ff, _Biased) else ff
    sched, sched_text = scheduler(the_plant, ctrl, rpm_t)
    compiled, engine_text = choose_engine(engine, the_plant, ctrl, other_ff,
                                          bool(prof.constant))
    if compiled:
        bufs = _compiled_run(the_plant, ctrl, ff.bias if isinstance(ff, _Biased) else None,
                             t=t, ref=ref, ev_t=ev_t, rpm=float(rpm_t[0]), sens=sens,
                             delayed=delayed, record_states=record_states, prof=prof,
                             ff=other_ff, rpm_t=rpm_t, schedule=sched)
        i_ev = int(bufs.pop("n_events")[0])
        if sens.quantization > 0:  # where the reference's quantizer meets an infinite phase
            _diverged(bufs["phase"], t, None)
        tables = {k: v if k == "states" else _squeeze(v) for k, v in bufs.items()}
    else:
        i_ev, tables = _python_run(the_plant, ctrl, ff, t=t, ref=ref, rpm_t=rpm_t,
                                   prof=prof, ev_t=ev_t, sens=sens, delayed=delayed,
                                   record_states=record_states, schedule=sched)

    meta = {"plant": type(the_plant).__name__, "controller": how, "seed": rng_text,
            "dt": repr(dt), "events_per_cycle": str(sens.events_per_cycle),
            "quantization_degCA": repr(sens.quantization),
            "command_unit": command_unit(the_plant), "timing": timing}
    if delayed:
        ev_tick = ev_tick + 1
    if prof.constant:
        meta["rpm"] = repr(float(rpm_t[0]))
    meta["engine"] = engine_text
    if sched_text is not None:
        meta["scheduling"] = sched_text
    return SimulationResult(
        time=t, reference=_squeeze(ref), command=tables["command"],
        measured=tables["measured"], phase=tables["phase"], rpm=rpm_t,
        event_times=ev_t[:i_ev], event_measured=tables["event_measured"][:i_ev],
        event_phase=tables["event_phase"][:i_ev], event_tick=ev_tick[:i_ev],
        controller_output=tables["raw"],
        feedforward=None if ff is None else tables["ff"],
        states=tables.get("states"),
        dt=dt, events_per_cycle=sens.events_per_cycle, quantization=sens.quantization,
        closed_loop=ctrl is not None, metadata=meta)


def _python_run(plant: Plant, ctrl: Controller | None, ff: Feedforward | None, *, t: _F,
                ref: _F, rpm_t: _F, prof: SpeedProfile, ev_t: _F, sens: Sensor,
                delayed: bool, record_states: bool,
                schedule: Callable[[float], None] | None) -> tuple[int, dict[str, _F]]:
    """The reference engine: :func:`run_loop` on Python floats / arrays."""
    m, p = int(plant.n_inputs), int(plant.n_outputs)
    s = loop_state(plant, ctrl, ff, quantization=sens.quantization,
                   record_states=record_states, delayed=delayed, schedule=schedule)
    s.allocate(t.size, ev_t.size)
    evl = ev_t.tolist()
    y0 = s.sense()
    y_held = s.quantize(y0)
    i_ev = 0
    while i_ev < len(evl) and evl[i_ev] <= 0.0:
        s.event_phase[i_ev], s.event_measured[i_ev] = y0, y_held
        i_ev += 1
    rows = ref[:, 0].tolist() if m == p == 1 else list(ref)
    try:
        i_ev = run_loop(s, rows, t.tolist(), rpm_t.tolist(), prof, evl, i_ev, y_held)
    except (OverflowError, ValueError) as exc:  # the quantizer met an infinite phase
        _diverged(s.phase, t, exc)
        raise
    tables = {"command": _table(s.command, m), "measured": _table(s.measured, p),
              "phase": _table(s.phase, p), "event_measured": _table(s.event_measured[:i_ev], p),
              "event_phase": _table(s.event_phase[:i_ev], p), "raw": _table(s.raw, m)}
    if ff is not None:
        tables["ff"] = _table(s.ff, m)
    if s.state is not None:
        tables["states"] = np.array(s.states)
    return i_ev, tables


def _compiled_run(plant: Plant, ctrl: Controller | None, bias: _F | None, *, t: _F,
                  ref: _F, ev_t: _F, rpm: float, sens: Sensor, delayed: bool,
                  record_states: bool, prof: SpeedProfile, ff: Feedforward | None,
                  rpm_t: _F, schedule: Callable[[float], None] | None
                  ) -> dict[str, _F]:
    """The compiled engine over the same buffers (``(N, ·)`` arrays)."""
    m, p = int(plant.n_inputs), int(plant.n_outputs)
    n, k_ev = t.size, ev_t.size
    y0 = np.asarray(plant.phase(), dtype=float).reshape(p)
    q = sens.quantization
    y_held = q * np.floor(y0 / q + 0.5) if q > 0 else y0.copy()
    bufs = {"phase": np.zeros((n, p)), "measured": np.zeros((n, p)),
            "command": np.zeros((n, m)), "raw": np.zeros((n, m)), "ff": np.zeros((n, m)),
            "event_phase": np.zeros((k_ev, p)), "event_measured": np.zeros((k_ev, p))}
    i_ev = 0
    while i_ev < k_ev and ev_t[i_ev] <= 0.0:
        bufs["event_phase"][i_ev], bufs["event_measured"][i_ev] = y0, y_held
        i_ev += 1
    state_fn = getattr(plant, "state", None)
    keep_states = record_states and callable(state_fn)
    if keep_states:
        bufs["states"] = np.zeros((n, np.asarray(state_fn()).size))  # type: ignore[misc]
    n_ev = run_compiled(plant, ctrl, bias,
                        t=t, ref=ref, ev_t=ev_t, i_ev=i_ev, y_held=y_held, rpm=rpm,
                        quantization=q, delayed=delayed, record_states=keep_states,
                        out=bufs, prof=prof, ff=ff, rpm_t=rpm_t, schedule=schedule)
    bufs["n_events"] = np.array([float(n_ev)])
    return bufs

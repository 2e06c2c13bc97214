"""The hydraulic cam phaser shared by the virtual bench and the engine dyno.

One phaser (thesis §3.5: vane phaser, PWM solenoid spool valve) is a low-order
nonlinear ODE; :mod:`vvtlab.plants._hydraulic` and :mod:`vvtlab.plants._dyno`
compose it.  The schema has two parts:

* :class:`PhaserHardware` -- what does not depend on the operating point (valve,
  stops, noise, the void and sag shapes, the integration step).  The bench's and the
  dyno's parameter classes each hold one (``params.phaser``).
* :class:`PhaserParams` -- one phaser at one operating point: the small-signal
  model, the flow limits, the cam-torque oscillation, the delays and the gains of the
  large-signal mechanisms, plus its :class:`PhaserHardware`.

Model (per phaser, states ``s`` [V] and ``theta`` [°CA])::

    p      = play(u(t - T_d), h)                          solenoid hysteresis, half width h
    tau s' = p - u_null - drift(t) - g (theta - theta_mid) - q - s   spool / net valve opening
    q'     = gamma_q theta' [flow-limited] - q / tau_q    supply sag (0 below the flow limit)
    theta' = F(k dz(s, d)) (+ coasting on the void c)     oil flow -> phase velocity
    theta in [phase_min, phase_max]                       mechanical stops
    y      = clip(theta + A sum_j c_j sin(j psi)) + n + j_c     measured cam phase

See :mod:`vvtlab.plants._hydraulic` for the meaning of each term and
``docs/plants.md`` for the calibration.
"""

from __future__ import annotations

import math
import types
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from dataclasses import fields as fields_of
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vvtlab._stepping import (
    cam_oscillation,
    phaser_cycle,
    phaser_output,
    phaser_play,
    phaser_step_factors,
    phaser_substeps,
)
from vvtlab._validate import check_number
from vvtlab.plants._evvt import CamTorque

__all__ = ["PhaserCore", "PhaserHardware", "PhaserParams"]


def _interp(x: float, xs: Sequence[float], ys: Sequence[float]) -> float:
    """Piecewise-linear interpolation, held constant outside ``[xs[0], xs[-1]]``."""
    return float(np.interp(x, xs, ys))


def _interp_any(x: Any, xs: Sequence[float], ys: Sequence[float]) -> Any:
    """:func:`_interp` on a float or elementwise on an array (the same floats: numpy's
    interpolation is the same per element either way)."""
    return np.interp(x, xs, ys)


def _check_fields(obj: object, positive: Sequence[str], nonnegative: Sequence[str]) -> None:
    """Positive / non-negative finite numbers, one-line errors naming the class and field."""
    where = type(obj).__name__
    for name in positive:
        check_number(getattr(obj, name), f"{where}: {name}", lo=0.0, lo_open=True,
                     what="a positive number")
    for name in nonnegative:
        check_number(getattr(obj, name), f"{where}: {name}", lo=0.0,
                     what="a non-negative number")


@dataclass(frozen=True)
class PhaserHardware:
    """The operating-point independent part of a hydraulic phaser (the one schema the
    bench and the dyno share; defaults = the bench's calibration).

    Attributes
    ----------
    null_duty : float
        Null duty at mid travel ``(phase_min + phase_max) / 2``, V (the
        command that holds the phase there).
    knee : float
        Sharpness ``n`` of the flow-limit saturation (larger = harder).
    dead_band : float
        Half width of the spool-overlap dead zone, V.
    hysteresis : float
        Half width of the solenoid play (hysteresis), V.
    phase_min, phase_max : float
        Mechanical stops, °CA.
    cam_harmonics : tuple of float
        Relative amplitudes of harmonics 1, 2, ... of the engine-cycle frequency
        in the cam-torque phase oscillation.
    drift_std, drift_time : float
        Stationary standard deviation (V) and correlation time (s) of the
        null-duty drift (oil pressure variation).
    noise_std : float
        Measurement noise on the returned phase, °CA (redrawn at every call of
        :meth:`PhaserCore.advance`).
    void_onset : float
        Fraction of the flow limit from which the motion counts as flow-limited
        (void and sag build up), in ``(0, 1]``.
    void_onset_retard : float or None
        The same for retarding motion (``None``: ``void_onset``).  Retarding is
        assisted by the cam torque, so the filling chamber runs short of oil at
        a smaller fraction of the (cam-assisted, faster) retarding flow limit.
    void_max : float
        Largest void, °CA (the longest coast after a braking valve).
    sag_time : float
        Recovery time constant of the supply sag, s.
    sag_max : float
        Largest sag, V.
    max_step : float
        Largest internal integration step, s.
    """

    null_duty: float = 2.5
    knee: float = 4.0
    dead_band: float = 0.01
    hysteresis: float = 0.05
    phase_min: float = -30.0
    phase_max: float = 30.0
    cam_harmonics: tuple[float, ...] = (1.0, 0.3)
    drift_std: float = 0.01
    drift_time: float = 10.0
    noise_std: float = 0.05
    void_onset: float = 0.94
    void_onset_retard: float | None = 0.87
    void_max: float = 4.5
    sag_time: float = 2.0
    sag_max: float = 0.5
    max_step: float = 0.001

    def __post_init__(self) -> None:
        _check_fields(self, ("knee", "max_step", "drift_time", "sag_time"),
                      ("dead_band", "hysteresis", "drift_std", "noise_std", "void_max",
                       "sag_max"))
        for name in ("null_duty", "phase_min", "phase_max"):
            check_number(getattr(self, name), f"PhaserHardware: {name}")
        check_number(self.void_onset, "PhaserHardware: void_onset", lo=0.0, hi=1.0,
                     lo_open=True)
        if self.void_onset_retard is not None:
            check_number(self.void_onset_retard, "PhaserHardware: void_onset_retard", lo=0.0,
                         hi=1.0, lo_open=True)
        if not self.phase_min < self.phase_max:
            raise ValueError("PhaserHardware: phase_min must be below phase_max, got "
                             f"{self.phase_min!r}, {self.phase_max!r}")
        if not isinstance(self.cam_harmonics, tuple):
            raise TypeError("PhaserHardware: cam_harmonics must be a tuple of numbers, got "
                            f"{type(self.cam_harmonics).__name__}")
        for c in self.cam_harmonics:
            check_number(c, "PhaserHardware: cam_harmonics")


class _WithPhaser:
    """Mixin of the bench's and the dyno's parameter classes: ``with_phaser(**changes)``."""

    phaser: PhaserHardware

    def with_phaser(self, **changes: Any) -> Any:
        """A copy whose :class:`PhaserHardware` has ``changes`` applied, e.g.
        ``HydraulicBenchParams().with_phaser(hysteresis=0.0)``."""
        return replace(self, phaser=replace(self.phaser, **changes))  # type: ignore[type-var]


@dataclass(frozen=True)
class PhaserParams:
    """One hydraulic phaser at one operating point (all plain floats).

    Attributes
    ----------
    a1, a0, b : float
        Small-signal model ``b / (s^2 + a1 s + a0)``, °CA/V.
    adv_rate, ret_rate : float
        Flow-limited phase velocity advancing / retarding, °CA/s (> 0).
    cam_amplitude : float
        Amplitude of the cam-torque phase oscillation (first harmonic), °CA.
    cam_offset : float
        Crank-angle offset of the cam-torque pattern, rad of engine cycle.
    cycle_jitter : float
        Standard deviation of a cycle-to-cycle random phase offset (combustion
        variability), °CA, redrawn at the start of every engine cycle.
    transport_delay : float
        Pure delay of the command before it reaches the solenoid, s.
    void_gain : float
        Void (°CA) created per °CA travelled at the flow limit (0 = no void).
    sag_gain : float
        Supply sag: valve-opening deficit (V) built up per °CA travelled at
        the flow limit (same onset as the void) and subtracted from the
        spool's target in the direction of that motion, so that after a
        flow-limited move the phase is held back and creeps in as the sag
        recovers (> 0; < 0 would push on instead; 0 = none).
    cam_torque : CamTorque or None
        A camshaft load torque coupled to the loop (issue 23, mechanism (b); off by
        default): the torque of the valve events at the *cam* angle, crank angle plus
        the cam phase, so the disturbance moves with the phase the loop sets.
    cam_torque_gain : float
        Phase velocity (°CA/s) per N·m of the torque's deviation from its cycle mean
        (the mean load is in the calibrated null duty and flow limits); it retards
        the phase.
    hardware : PhaserHardware
        The operating-point independent part.
    """

    a1: float
    a0: float
    b: float
    adv_rate: float = 50.0
    ret_rate: float = 70.0
    cam_amplitude: float = 0.3
    cam_offset: float = 0.0
    cycle_jitter: float = 0.0
    transport_delay: float = 0.0
    void_gain: float = 0.0
    sag_gain: float = 0.0
    hardware: PhaserHardware = field(default_factory=PhaserHardware)
    cam_torque: CamTorque | None = None
    cam_torque_gain: float = 0.0

    def __post_init__(self) -> None:
        _check_fields(self, ("a1", "a0", "b", "adv_rate", "ret_rate"),
                      ("cam_amplitude", "cycle_jitter", "transport_delay", "void_gain",
                       "cam_torque_gain"))
        if self.cam_torque is not None and not isinstance(self.cam_torque, CamTorque):
            raise TypeError("PhaserParams: cam_torque must be a CamTorque or None, got "
                            f"{type(self.cam_torque).__name__}")
        check_number(self.cam_offset, "PhaserParams: cam_offset")
        check_number(self.sag_gain, "PhaserParams: sag_gain")
        if not isinstance(self.hardware, PhaserHardware):
            raise TypeError("PhaserParams: hardware must be a PhaserHardware, got "
                            f"{type(self.hardware).__name__}")

    @property
    def dc_gain(self) -> float:
        """Small-signal DC gain ``b / a0``, °CA/V."""
        return self.b / self.a0


#: Per interval length: (sub-steps, sub-step, spool-lag factor, drift decay, drift
#: innovation std, sag decay per sub-step).
_Steps = tuple[int, float, float, float, float, float]


def _derived(a1: Any, a0: Any, b: Any, hw: PhaserHardware) -> tuple[Any, Any, Any, float]:
    """``(tau, k, g, mid)`` of the spool lag and the flow map (floats or arrays)."""
    return 1.0 / a1, b / a1, a0 / b, 0.5 * (hw.phase_min + hw.phase_max)


def kernel_params(p: Any) -> list[Any]:
    """A phaser's derived constants as the compiled engine of :mod:`vvtlab.simulation`
    takes them (the ``P_*`` columns of ``vvtlab.simulation._ticks``), from a
    :class:`PhaserParams` or an object with its fields, the speed-dependent ones
    (``a1, a0, b, adv_rate, ret_rate``) possibly arrays (one value per speed)."""
    hw = p.hardware
    tau, k, g, mid = _derived(p.a1, p.a0, p.b, hw)
    on_ret = hw.void_onset if hw.void_onset_retard is None else hw.void_onset_retard
    torque, tgain = p.cam_torque, p.cam_torque_gain
    if torque is not None and tgain > 0.0:     # as PhaserCore._integrate passes it
        tq = [tgain, torque.mean, torque.n_cylinders, torque.friction, torque.profile,
              torque.preload, torque.lift_duration, torque.spacing]
    else:                                      # none (phaser_substeps' defaults)
        tq = [0.0, 0.0, 4, 0.0, 0.0, 0.0, 240.0, 180.0]
    return [p.transport_delay, hw.hysteresis, hw.null_duty, g, mid, k, hw.dead_band,
            1.0 / p.adv_rate, 1.0 / p.ret_rate, hw.knee, -1.0 / hw.knee, hw.phase_min,
            hw.phase_max, p.void_gain, hw.void_max, hw.void_onset * p.adv_rate,
            -on_ret * p.ret_rate, p.sag_gain, hw.sag_max, p.cam_amplitude, p.cycle_jitter,
            hw.noise_std, hw.drift_std, hw.max_step, hw.drift_time, tau, hw.sag_time, *tq]


def kernel_speed_rows(base: PhaserParams, fields: dict[str, Any], n: int
                      ) -> NDArray[np.float64]:
    """``(n, 35)``: :func:`kernel_params` of ``base`` with the speed-dependent
    ``fields`` (arrays of ``n`` values, one per speed) put in."""
    view = types.SimpleNamespace(**{f.name: getattr(base, f.name) for f in fields_of(base)})
    for k, v in fields.items():
        setattr(view, k, v)
    cols = [np.broadcast_to(np.asarray(c, dtype=float), (n,)) for c in kernel_params(view)]
    return np.stack(cols, axis=1)


class PhaserCore:
    """State and integrator of one hydraulic phaser (scalar float math, no numpy).

    Parameters
    ----------
    params : PhaserParams
        Parameters at the current operating point (replace with :meth:`set_params`
        when the speed changes).

    Notes
    -----
    The interval of each :meth:`advance` is split at the moments a delayed
    command takes effect and then into equal sub-steps ``h <= max_step``.
    Per call: the play operator (the command is held, so once), an exact OU
    update of the drift, and at the end the output (cam-torque oscillation,
    clip, a fresh noise draw).  Per sub-step: the exact exponential update of
    the spool lag with ``theta`` frozen, explicit Euler for the flow term
    (with the void: grow at the flow limit, coast on it while braking), the
    stops (clip; a stop also ends any coast).  Random numbers come in blocks from the
    ``numpy.random.Generator`` given to :meth:`reset`.  Plain float math.
    """

    def __init__(self, params: PhaserParams) -> None:
        hw = params.hardware
        self.params = params
        self.theta = hw.phase_min
        self.s = 0.0
        self.play = hw.null_duty
        self.drift = 0.0
        self.noise = 0.0
        self.jitter = 0.0
        self._y = self.theta
        self.psi = params.cam_offset
        self._rng: np.random.Generator = np.random.default_rng(0)
        self._normals: list[float] = []
        self.clock = 0.0
        self._pending: deque[tuple[float, float]] = deque()
        self._last_u = math.nan
        self._u_applied = self.play
        self.void = self._void_dir = self._speed = 0.0
        self.sag = 0.0
        self._set_derived()
        self._update_output()

    def _set_derived(self) -> None:
        p = self.params
        self._hw = p.hardware
        self._tau, self._k, self._g, self._mid = _derived(p.a1, p.a0, p.b, self._hw)
        self._lag_cache: dict[float, _Steps] = {}

    def set_params(self, params: PhaserParams) -> None:
        """Switch to new parameters (e.g. a new speed) keeping the state."""
        self.params = params
        self._set_derived()
        self._update_output()

    def null_duty(self, phase: float) -> float:
        """Nominal command (V) that holds ``phase`` (no drift, no hysteresis)."""
        return self._hw.null_duty + self._g * (phase - self._mid)

    def reset(self, rng: np.random.Generator, phase: float | None) -> None:
        """Start at ``phase`` (held at its null duty) or at the retard stop; draw from
        ``rng`` from now on."""
        p, hw = self.params, self._hw
        self._rng = rng
        self._normals = []
        self.theta = hw.phase_min if phase is None else min(max(phase, hw.phase_min),
                                                             hw.phase_max)
        self.s = 0.0
        self.play = self.null_duty(self.theta)
        self.drift = hw.drift_std * self._normal() if hw.drift_std > 0 else 0.0
        self.noise = 0.0
        self.jitter = 0.0
        self.psi = math.fmod(p.cam_offset, 2.0 * math.pi) % (2.0 * math.pi)
        self.clock = 0.0
        self._pending.clear()
        self._last_u = math.nan
        self._u_applied = self.play
        self.void = self._void_dir = self._speed = 0.0
        self.sag = 0.0
        self._update_output()

    def _normal(self) -> float:
        if not self._normals:
            self._normals = self.draw_normals()
        return self._normals.pop()

    def cam_phase(self, psi: float) -> float:
        """Cam-torque phase oscillation at cycle angle ``psi`` (rad), °CA."""
        return cam_oscillation(psi, self.params.cam_amplitude, self._hw.cam_harmonics)

    def _update_output(self) -> None:
        hw = self._hw
        self._y = phaser_output(self.theta, self.psi, self.params.cam_amplitude,
                                hw.cam_harmonics, hw.phase_min, hw.phase_max, self.noise,
                                self.jitter)

    def advance(self, u: float, dt_total: float, rpm: float) -> None:
        """Integrate over ``dt_total`` seconds with command ``u`` (V) held
        (the phaser sees it ``transport_delay`` seconds later)."""
        if dt_total <= 0.0:
            return
        delay = self.params.transport_delay
        if delay <= 0.0:
            self._integrate(u, dt_total, rpm)
            self.clock += dt_total
            self._update_output()
            return
        t0 = self.clock
        t1 = t0 + dt_total
        if u != self._last_u:
            self._pending.append((t0 + delay, u))
            self._last_u = u
        seg = t0
        while self._pending and self._pending[0][0] < t1 - 1e-12:
            t_eff, u_new = self._pending.popleft()
            if t_eff > seg:
                self._integrate(self._u_applied, t_eff - seg, rpm)
                seg = t_eff
            self._u_applied = u_new
        self._integrate(self._u_applied, t1 - seg, rpm)
        self.clock = t1
        self._update_output()

    def _steps(self, dt_total: float) -> _Steps:
        """Sub-steps and decay factors of an interval of ``dt_total`` s (cached)."""
        key = round(dt_total, 12)
        steps = self._lag_cache.get(key)
        if steps is None:
            hw = self._hw
            steps = phaser_step_factors(dt_total, hw.max_step, hw.drift_time, self._tau,
                                        hw.drift_std, hw.sag_time)
            if len(self._lag_cache) > 4096:
                self._lag_cache.clear()
            self._lag_cache[key] = steps
        return steps

    def _integrate(self, u: float, dt_total: float, rpm: float) -> None:
        if dt_total <= 0.0:
            return
        p, hw = self.params, self._hw
        n, h, lag, e_drift, sd_drift, e_sag = self._steps(dt_total)
        # solenoid hysteresis (play operator): u is held, so the play output is
        # constant over the interval
        play = phaser_play(u, self.play, hw.hysteresis)
        # slow null drift (oil pressure variation): exact OU update once per call
        drift = self.drift
        if sd_drift > 0.0:
            drift = drift * e_drift + sd_drift * self._normal()
        g = self._g
        on_ret = hw.void_onset if hw.void_onset_retard is None else hw.void_onset_retard
        torque, tgain = p.cam_torque, p.cam_torque_gain
        tq: tuple[Any, ...] = ()
        if torque is not None and tgain > 0.0:   # cycle angle as crank degrees, °CA/sub-step
            tq = (tgain, self.psi * (360.0 / math.pi), 6.0 * rpm * h, torque.mean,
                  torque.n_cylinders, torque.friction, torque.profile, torque.preload,
                  torque.lift_duration, torque.spacing)
        theta, s, void, vdir, speed, sag = phaser_substeps(
            n, h, lag, e_sag, play - hw.null_duty - drift + g * self._mid, g, self._k,
            hw.dead_band, 1.0 / p.adv_rate, 1.0 / p.ret_rate, hw.knee, -1.0 / hw.knee,
            hw.phase_min, hw.phase_max, p.void_gain, hw.void_max,
            hw.void_onset * p.adv_rate, -on_ret * p.ret_rate, p.sag_gain, hw.sag_max,
            self.theta, self.s, self.void, self._void_dir, self._speed, self.sag, tq)
        self.theta, self.s, self.play, self.drift = theta, s, play, drift
        self.void, self._void_dir, self._speed = void, vdir, speed
        self.sag = sag
        psi, new_cycle = phaser_cycle(self.psi, rpm, dt_total)
        if new_cycle:
            if p.cycle_jitter > 0.0:
                self.jitter = p.cycle_jitter * self._normal()
        self.psi = psi
        self.noise = hw.noise_std * self._normal() if hw.noise_std > 0 else 0.0

    def kernel_state(self) -> dict[str, Any]:
        """The phaser as the compiled engine of :mod:`vvtlab.simulation` runs it: the
        derived constants (``params``, in the order of ``vvtlab.simulation._ticks``'s
        ``P_*`` columns), the state (``X_*`` columns), the pending delayed commands,
        the normals left in the current block (popped from the end), the step cache
        and the generator the next block comes from."""
        params = kernel_params(self.params)
        state = [self.theta, self.s, self.play, self.drift, self.noise, self.jitter, self._y,
                 self.psi, self.clock, self._last_u, self._u_applied, self.void,
                 self._void_dir, self._speed, self.sag]
        return {"params": params, "state": state, "harmonics": list(self._hw.cam_harmonics),
                "pending": list(self._pending), "normals": list(self._normals),
                "cache": dict(self._lag_cache), "rng": self._rng}

    def set_kernel_state(self, state: Sequence[float], pending: Sequence[tuple[float, float]],
                         normals: list[float], cache: dict[float, _Steps]) -> None:
        """Take back the state after a compiled run (see :meth:`kernel_state`)."""
        (self.theta, self.s, self.play, self.drift, self.noise, self.jitter, self._y,
         self.psi, self.clock, self._last_u, self._u_applied, self.void, self._void_dir,
         self._speed, self.sag) = (float(v) for v in state)
        self._pending = deque(pending)
        self._normals = normals
        self._lag_cache = cache

    def draw_normals(self) -> list[float]:
        """The next block of normals, as :meth:`_normal` draws it."""
        return list(self.draw_normal_block().tolist())

    def draw_normal_block(self) -> NDArray[np.float64]:
        """The next block of 1024 normals from the phaser's generator (as an array)."""
        return np.asarray(self._rng.standard_normal(1024), dtype=float)

    def generator_state(self) -> dict[str, Any]:
        """The state of the phaser's generator (``bit_generator.state``)."""
        return dict(self._rng.bit_generator.state)

    def set_generator_state(self, state: dict[str, Any]) -> None:
        """Put the phaser's generator back to ``state`` (the compiled engine draws blocks
        ahead and gives back the ones the run did not take)."""
        self._rng.bit_generator.state = state

    def measured(self) -> float:
        """Phase: slow phase plus the cam-torque oscillation (clipped to the stops)
        plus measurement noise, °CA (evaluated at the end of the last advance)."""
        return self._y

    def state(self) -> tuple[float, float, float, float]:
        """``(theta, s, play, drift)``: slow phase °CA, valve opening V, solenoid
        play output V, null drift V."""
        return self.theta, self.s, self.play, self.drift

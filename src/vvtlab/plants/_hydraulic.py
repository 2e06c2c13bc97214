"""Virtual hydraulic VVT bench (thesis §3.5-3.7; SPEC §5).

The bench of the thesis is a Ford 5.4 L cylinder head with a vane-type
hydraulic cam phaser, a PWM solenoid spool valve (0-5 V = 1-99 % duty), an
electric oil pump (45 or 60 psi) and an electric motor turning the cam shaft
(900-1800 "engine" rpm).  This module models it as a low-order nonlinear ODE
whose small-signal behaviour follows the identified family and whose large-
signal behaviour (rate limits, stops, hysteresis) follows the open-loop and
closed-loop figures.  The same phaser core is reused by the engine dyno
(:mod:`vvtlab.plants._dyno`).

Model (per phaser, states ``s`` [V] and ``theta`` [°CA])::

    p      = play(u(t - T_d), h)                          solenoid hysteresis, half width h
    tau s' = p - u_null - drift(t) - g (theta - theta_mid) - q - s   spool / net valve opening
    q'     = gamma_q theta' [flow-limited] - q / tau_q    supply sag (0 below the flow limit)
    theta' = F(k dz(s, d)) (+ coasting on the void c)     oil flow -> phase velocity
    theta in [phase_min, phase_max]                       mechanical stops
    y      = clip(theta + A sum_j c_j sin(j psi)) + n + j_c     measured cam phase

``u_null`` is the null duty at mid travel ``theta_mid``; ``drift`` a slow
Ornstein-Uhlenbeck process (oil pressure variation); ``g (theta -
theta_mid)`` the phase-dependent part of the null (cam load, return spring),
which makes the small-signal DC gain finite (``1/g``, as identified);
``dz`` a dead zone of half width ``d`` (spool overlap); ``F`` the flow limit,
a smooth asymmetric saturation ``F(x) = x / (1 + (x / V)^n)^(1/n)`` with
``V = V_adv`` for ``x > 0`` and ``V_ret`` for ``x < 0`` (advancing against
the cam load is slower); the last line adds the cyclic cam-torque
oscillation at the engine-cycle frequency (``psi`` = cycle angle, ``2 pi``
per ``120 / rpm`` s), sensor noise ``n`` and, on the firing dyno, a
cycle-to-cycle offset ``j_c``.  ``T_d`` is a command transport delay (0 on
the bench).

Void (cavitation / aeration; calibration round 2): while the phase
moves at the flow limit (``|theta'| >= f_v V``) the supply cannot keep the
filling chamber full and a void ``c`` grows by ``gamma_v`` °CA per °CA of
travel, up to ``c_max``; when the valve then brakes, the vane is not held
by oil until the void has collapsed, so the phase keeps its speed
(coasts) for ``c`` more degrees.  Moves that never reach the flow limit
(the small-signal identification, the P = 0.1 12° steps) are not
affected; the ±20° PI steps of Table 3-4 are.

Supply sag (calibration round 3): the same flow-limited travel also builds a
deficit ``q`` of valve opening in the direction of the motion (``gamma_q`` V
per °CA, ``|q| <= q_max``) that recovers with the time constant ``tau_q``:
after a long flow-limited move the phase is held back and creeps in while
the supply recovers, which is what makes the integral of a PI settle in
about 2 s (Table 3-4) without touching the small-signal behaviour.

Linearised about the null (``h = d = 0``, ``F`` linear, no oscillation) the
command-to-phase transfer function is::

    G(s) = (k / tau) / (s^2 + s / tau + k g / tau) = b / (s^2 + a1 s + a0)

so ``tau = 1 / a1``, ``k = b / a1``, ``g = a0 / b`` are computed from the
calibrated second-order family (:func:`hydraulic_bench_model`).  Parameters
and their calibration: ``docs/plants.md``, section "Hydraulic bench".
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field

import control
import numpy as np
from numpy.typing import NDArray

from vvtlab._thesis_data import EQ_3_27, TABLE_3_3
from vvtlab._thesis_data import TABLE_3_5 as _PRINTED_3_5

__all__ = [
    "HydraulicBench",
    "HydraulicBenchParams",
    "PhaserCore",
    "PhaserParams",
    "hydraulic_bench_model",
]

# --- calibration tables ------------------------------------------------------------------

#: Table 3-3 (thesis), 60 psi, second-order open-loop plants b / (s^2 + a1 s + a0):
#: 1000 rpm "calculated second-order model" (592.2 / (s^2 + 11.63 s + 16.7), dropping the
#: 3.56e-4 s^2 - 5.27 s numerator terms, which are the lumped sampling delay: zeros at
#: +114 and +14700 rad/s) and 1500 rpm "identified second-order model"
#: (1582 / (s^2 + 16.78 s + 34.82), dropping 0.0124 s^2 - 2.04 s: zeros 82 +- 347j rad/s).
TABLE_3_3_60PSI: dict[float, tuple[float, float, float]] = {
    rpm: (den[1], den[2], num[2])
    for rpm, (num, den) in ((1000.0, TABLE_3_3["1000 rpm 2nd"]),
                            (1500.0, TABLE_3_3["1500 rpm 2nd"]))}
#: Nominal model (3.27), 647.2 / (s^2 + 7.615 s + 20.67) (DC 31.3 °/V): a 45 psi model
#: (SPEC §5 consistency check via (3.34) and Table 3-5); the thesis compares its designs
#: at 900 rpm, 45 psi (Fig. 3-23), so vvtlab anchors it there.
NOMINAL_3_27_45PSI: tuple[float, float, float] = (
    EQ_3_27[1][1], EQ_3_27[1][2], EQ_3_27[0][2])
#: Table 3-5: plant gain factors of the LPV model (3.34) by oil pressure and speed.
TABLE_3_5: dict[float, dict[float, float]] = _PRINTED_3_5


def _interp(x: float, xs: Sequence[float], ys: Sequence[float]) -> float:
    """Piecewise-linear interpolation, held constant outside ``[xs[0], xs[-1]]``."""
    return float(np.interp(x, xs, ys))


def _speed_factor(oil_psi: float, rpm: float) -> float:
    row = TABLE_3_5[oil_psi]
    return _interp(rpm, list(row), list(row.values()))


def _family_coefficients(rpm: float, oil_psi: float) -> tuple[float, float, float]:
    """``(a1, a0, b)`` of the small-signal model at ``(rpm, oil_psi)``."""
    # 60 psi: Table 3-3, interpolated in speed between 1000 and 1500 rpm; outside that
    # interval the poles are held and the DC gain follows Table 3-5's speed profile.
    speeds = sorted(TABLE_3_3_60PSI)
    a1s = [TABLE_3_3_60PSI[r][0] for r in speeds]
    a0s = [TABLE_3_3_60PSI[r][1] for r in speeds]
    dcs = [TABLE_3_3_60PSI[r][2] / TABLE_3_3_60PSI[r][1] for r in speeds]
    a1_60 = _interp(rpm, speeds, a1s)
    a0_60 = _interp(rpm, speeds, a0s)
    r_clamped = min(max(rpm, speeds[0]), speeds[-1])
    dc_60 = _interp(rpm, speeds, dcs) * _speed_factor(60.0, rpm) / _speed_factor(60.0, r_clamped)
    # 45 psi: nominal (3.27) poles at every speed, DC gain shaped by Table 3-5's 45 psi row.
    a1_45, a0_45, b_45 = NOMINAL_3_27_45PSI
    dc_45 = b_45 / a0_45 * _speed_factor(45.0, rpm) / _speed_factor(45.0, 900.0)
    w = (oil_psi - 45.0) / 15.0
    a1 = (1 - w) * a1_45 + w * a1_60
    a0 = (1 - w) * a0_45 + w * a0_60
    dc = (1 - w) * dc_45 + w * dc_60
    return a1, a0, dc * a0


def hydraulic_bench_model(rpm: float, oil_psi: float) -> control.TransferFunction:
    """Small-signal command-to-phase model of the virtual bench at an operating point.

    Parameters
    ----------
    rpm : float
        Engine (motor) speed, rpm.  Calibrated over 900-1800 rpm.
    oil_psi : float
        Oil pressure, psi, in ``[45, 60]``.

    Returns
    -------
    control.TransferFunction
        ``b / (s^2 + a1 s + a0)`` in °CA/V (continuous time), the bench's
        linearisation about the null duty, without the sampling delay (the
        simulator's crank-event sampling adds that) and without the bench's
        low-pressure transport delay (``HydraulicBenchParams.transport_delay``,
        20 ms at 45 psi, none at 60 psi).

    Raises
    ------
    ValueError
        If ``rpm`` is not positive or ``oil_psi`` is outside ``[45, 60]``.

    Notes
    -----
    Calibration (thesis numbers):

    * 60 psi: Table 3-3 second-order models, 1000 rpm
      ``592.2 / (s^2 + 11.63 s + 16.7)`` (DC 35.5 °/V) and 1500 rpm
      ``1582 / (s^2 + 16.78 s + 34.82)`` (DC 45.4 °/V), coefficients
      interpolated linearly in speed; outside 1000-1500 rpm the poles are
      held and the DC gain follows the speed profile of Table 3-5.
    * 45 psi: the nominal model (3.27) ``647.2 / (s^2 + 7.615 s + 20.67)``
      (DC 31.3 °/V) at 900 rpm, DC gain scaled with speed by Table 3-5's
      45 psi row (0.70, 0.72, 0.68 at 900, 1500, 1800 rpm).
    * between 45 and 60 psi: linear interpolation of ``a1, a0`` and the DC gain.

    Consistency with the LPV model (3.34)/Table 3-5 (common DC 44.9 °/V,
    SPEC §5): 45 psi -> 31.4/32.3/30.5 °/V (here 31.3/32.2/30.4), 60 psi,
    1500 rpm -> 44.0 °/V (here 45.4).

    Examples
    --------
    >>> round(float(hydraulic_bench_model(1500, 60).dcgain()), 1)
    45.4
    """
    rpm, oil_psi = _check_point(rpm, oil_psi, "hydraulic_bench_model")
    a1, a0, b = _family_coefficients(rpm, oil_psi)
    return control.tf([b], [1.0, a1, a0])


def _check_point(rpm: float, oil_psi: float, where: str) -> tuple[float, float]:
    try:
        r = float(rpm)
        p = float(oil_psi)
    except (TypeError, ValueError):
        raise TypeError(f"{where}: rpm and oil_psi must be numbers, got {rpm!r}, "
                        f"{oil_psi!r}") from None
    if not math.isfinite(r) or r <= 0:
        raise ValueError(f"{where}: rpm must be a positive finite speed, got {rpm!r}")
    if not math.isfinite(p) or not 45.0 <= p <= 60.0:
        raise ValueError(f"{where}: oil_psi must be within the calibrated range 45..60 psi, "
                         f"got {oil_psi!r}")
    return r, p


# --- the phaser core ---------------------------------------------------------------------

@dataclass(frozen=True)
class PhaserParams:
    """Parameters of one hydraulic phaser at one operating point (all plain floats).

    Attributes
    ----------
    a1, a0, b : float
        Small-signal model ``b / (s^2 + a1 s + a0)``, °CA/V.
    null_duty : float
        Null duty at mid travel ``(phase_min + phase_max) / 2``, V (the
        command that holds the phase there).
    adv_rate, ret_rate : float
        Flow-limited phase velocity advancing / retarding, °CA/s (> 0).
    knee : float
        Sharpness ``n`` of the flow-limit saturation (larger = harder).
    dead_band : float
        Half width of the spool-overlap dead zone, V.
    hysteresis : float
        Half width of the solenoid play (hysteresis), V.
    phase_min, phase_max : float
        Mechanical stops, °CA.
    cam_amplitude : float
        Amplitude of the cam-torque phase oscillation (first harmonic), °CA.
    cam_harmonics : tuple of float
        Relative amplitudes of harmonics 1, 2, ... of the engine-cycle frequency.
    cam_offset : float
        Crank-angle offset of the cam-torque pattern, rad of engine cycle.
    drift_std, drift_time : float
        Stationary standard deviation (V) and correlation time (s) of the
        null-duty drift (oil pressure variation).
    noise_std : float
        Measurement noise on the returned phase, °CA (redrawn at every call of
        :meth:`PhaserCore.advance`).
    cycle_jitter : float
        Standard deviation of a cycle-to-cycle random phase offset (combustion
        variability), °CA, redrawn at the start of every engine cycle.
    transport_delay : float
        Pure delay of the command before it reaches the solenoid, s.
    void_gain : float
        Void (°CA) created per °CA travelled at the flow limit (0 = no void).
    void_onset : float
        Fraction of ``adv_rate`` / ``ret_rate`` from which the motion counts as
        flow-limited, in ``(0, 1]``.
    void_max : float
        Largest void, °CA (the longest coast after a braking valve).
    sag_gain : float
        Supply sag: valve-opening deficit (V) built up per °CA travelled at
        the flow limit (same onset as the void) and subtracted from the
        spool's target in the direction of that motion, so that after a
        flow-limited move the phase is held back and creeps in as the sag
        recovers (> 0; < 0 would push on instead; 0 = none).
    sag_time : float
        Recovery time constant of the sag, s.
    sag_max : float
        Largest sag, V.
    max_step : float
        Largest internal integration step, s.
    """

    a1: float
    a0: float
    b: float
    null_duty: float = 2.5
    adv_rate: float = 50.0
    ret_rate: float = 70.0
    knee: float = 4.0
    dead_band: float = 0.01
    hysteresis: float = 0.05
    phase_min: float = -30.0
    phase_max: float = 30.0
    cam_amplitude: float = 0.3
    cam_harmonics: tuple[float, ...] = (1.0, 0.3)
    cam_offset: float = 0.0
    drift_std: float = 0.01
    drift_time: float = 10.0
    noise_std: float = 0.05
    cycle_jitter: float = 0.0
    transport_delay: float = 0.0
    void_gain: float = 0.0
    void_onset: float = 0.92
    void_max: float = 3.0
    sag_gain: float = 0.0
    sag_time: float = 1.0
    sag_max: float = 0.5
    max_step: float = 0.001

    def __post_init__(self) -> None:
        for name in ("a1", "a0", "b", "adv_rate", "ret_rate", "knee", "max_step",
                     "drift_time", "sag_time"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"PhaserParams: {name} must be a positive number, got {v!r}")
        for name in ("dead_band", "hysteresis", "cam_amplitude", "drift_std", "noise_std",
                     "cycle_jitter", "transport_delay", "void_gain", "void_max",
                     "sag_max"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
                raise ValueError(f"PhaserParams: {name} must be a non-negative number, "
                                 f"got {v!r}")
        if not (isinstance(self.sag_gain, int | float) and math.isfinite(self.sag_gain)):
            raise ValueError(f"PhaserParams: sag_gain must be a finite number, "
                             f"got {self.sag_gain!r}")
        v = self.void_onset
        if not (isinstance(v, int | float) and 0.0 < v <= 1.0):
            raise ValueError(f"PhaserParams: void_onset must be a number in (0, 1], got {v!r}")
        if not self.phase_min < self.phase_max:
            raise ValueError("PhaserParams: phase_min must be below phase_max, got "
                             f"{self.phase_min!r}, {self.phase_max!r}")

    @property
    def dc_gain(self) -> float:
        """Small-signal DC gain ``b / a0``, °CA/V."""
        return self.b / self.a0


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
        self.params = params
        self.theta = params.phase_min
        self.s = 0.0
        self.play = params.null_duty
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
        self._tau = 1.0 / p.a1
        self._k = p.b / p.a1
        self._g = p.a0 / p.b
        self._mid = 0.5 * (p.phase_min + p.phase_max)
        self._lag_cache: dict[float, tuple[int, float, float, float, float, float]] = {}

    def set_params(self, params: PhaserParams) -> None:
        """Switch to new parameters (e.g. a new speed) keeping the state."""
        self.params = params
        self._set_derived()
        self._update_output()

    def null_duty(self, phase: float) -> float:
        """Nominal command (V) that holds ``phase`` (no drift, no hysteresis)."""
        return self.params.null_duty + self._g * (phase - self._mid)

    def reset(self, rng: np.random.Generator, phase: float | None) -> None:
        p = self.params
        self._rng = rng
        self._normals = []
        self.theta = p.phase_min if phase is None else min(max(phase, p.phase_min),
                                                            p.phase_max)
        self.s = 0.0
        self.play = self.null_duty(self.theta)
        self.drift = p.drift_std * self._normal() if p.drift_std > 0 else 0.0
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
            self._normals = self._rng.standard_normal(1024).tolist()
        return self._normals.pop()

    def cam_phase(self, psi: float) -> float:
        """Cam-torque phase oscillation at cycle angle ``psi`` (rad), °CA."""
        acc = 0.0
        m = 1.0
        sin = math.sin
        for c in self.params.cam_harmonics:
            acc += c * sin(m * psi)
            m += 1.0
        return self.params.cam_amplitude * acc

    def _update_output(self) -> None:
        p = self.params
        th = self.theta
        if p.cam_amplitude > 0.0:
            th += self.cam_phase(self.psi)
            if th > p.phase_max:
                th = p.phase_max
            elif th < p.phase_min:
                th = p.phase_min
        self._y = th + self.noise + self.jitter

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

    def _integrate(self, u: float, dt_total: float, rpm: float) -> None:
        if dt_total <= 0.0:
            return
        p = self.params
        key = round(dt_total, 12)
        steps = self._lag_cache.get(key)
        if steps is None:
            n_new = max(1, math.ceil(dt_total / p.max_step - 1e-9))
            h_new = dt_total / n_new
            e_d = math.exp(-dt_total / p.drift_time)
            steps = (n_new, h_new, math.exp(-h_new / self._tau), e_d,
                     p.drift_std * math.sqrt(max(0.0, 1.0 - e_d * e_d)),
                     math.exp(-h_new / p.sag_time))
            if len(self._lag_cache) > 4096:
                self._lag_cache.clear()
            self._lag_cache[key] = steps
        n, h, lag, e_drift, sd_drift, e_sag = steps
        # solenoid hysteresis (play operator): u is held, so the play output is
        # constant over the interval
        play = self.play
        if u - p.hysteresis > play:
            play = u - p.hysteresis
        elif u + p.hysteresis < play:
            play = u + p.hysteresis
        # slow null drift (oil pressure variation): exact OU update once per call
        drift = self.drift
        if sd_drift > 0.0:
            drift = drift * e_drift + sd_drift * self._normal()
        k, g, db = self._k, self._g, p.dead_band
        iva, ivr = 1.0 / p.adv_rate, 1.0 / p.ret_rate
        mexp = -1.0 / p.knee
        knee = p.knee
        lo, hi = p.phase_min, p.phase_max
        base = play - p.null_duty - drift + g * self._mid
        theta, s = self.theta, self.s
        vg, vmax = p.void_gain, p.void_max
        on_a, on_r = p.void_onset * p.adv_rate, -p.void_onset * p.ret_rate
        void, vdir, speed = self.void, self._void_dir, self._speed
        sgain, smax, sag = p.sag_gain, p.sag_max, self.sag
        for _ in range(n):
            target = base - g * theta
            if sag != 0.0:                           # supply sag after flow-limited motion
                target -= sag
                sag *= e_sag
            s = target + (s - target) * lag          # spool lag, exact for frozen theta
            v = 0.0
            if s > db:                               # dead zone (spool overlap)
                x = k * (s - db)
                v = x * (1.0 + (x * iva) ** knee) ** mexp   # flow limit, advance
            elif s < -db:
                x = k * (s + db)
                v = x * (1.0 + (-x * ivr) ** knee) ** mexp  # flow limit, retard
            if vg > 0.0:                             # void (cavitation) at the flow limit
                if v >= on_a or v <= on_r:           # flow-limited: the void grows
                    sg = 1.0 if v > 0.0 else -1.0
                    if sg != vdir:
                        void = 0.0
                        vdir = sg
                    void += h * vg * sg * v
                    if void > vmax:
                        void = vmax
                elif void > 0.0 and vdir * v < speed:  # valve brakes: coast on the void
                    extra = speed - vdir * v
                    if extra * h > void:
                        extra = void / h
                    void -= extra * h
                    v += vdir * extra
                speed = vdir * v
            if sgain != 0.0 and (v >= on_a or v <= on_r):  # supply sag at the flow limit
                sag += h * sgain * v
                if sag > smax:
                    sag = smax
                elif sag < -smax:
                    sag = -smax
            theta += h * v
            if theta > hi:                           # mechanical stops
                theta = hi
                void = speed = 0.0
            elif theta < lo:
                theta = lo
                void = speed = 0.0
        self.theta, self.s, self.play, self.drift = theta, s, play, drift
        self.void, self._void_dir, self._speed = void, vdir, speed
        self.sag = sag
        psi = self.psi + 2.0 * math.pi * rpm / 120.0 * dt_total
        if psi >= 2.0 * math.pi:
            psi = math.fmod(psi, 2.0 * math.pi)
            if p.cycle_jitter > 0.0:
                self.jitter = p.cycle_jitter * self._normal()
        self.psi = psi
        self.noise = p.noise_std * self._normal() if p.noise_std > 0 else 0.0

    def measured(self) -> float:
        """Phase: slow phase plus the cam-torque oscillation (clipped to the stops)
        plus measurement noise, °CA (evaluated at the end of the last advance)."""
        return self._y

    def state(self) -> tuple[float, float, float, float]:
        """``(theta, s, play, drift)``: slow phase °CA, valve opening V, solenoid
        play output V, null drift V."""
        return self.theta, self.s, self.play, self.drift


# --- the bench ---------------------------------------------------------------------------

@dataclass(frozen=True)
class HydraulicBenchParams:
    """Large-signal parameters of the virtual hydraulic bench (defaults = calibration).

    Attributes
    ----------
    null_duty : float
        Command holding mid travel (phase 0), V.  The thesis gives no value;
        2.5 V (50 % duty) is the midpoint of the 0-5 V range.
    adv_rate, ret_rate : dict of float
        Flow-limited phase velocity (°CA/s) advancing / retarding, by oil
        pressure (psi); interpolated linearly in pressure.  Calibrated against
        Fig. 3-9 (open-loop 0 <-> 5 V step: settles in about 1.5 s advancing,
        1.0 s retarding) and Table 3-4 (10-90 % rise 0.25-0.39 s advancing,
        0.14-0.21 s retarding on 20° steps).
    rate_speed_slope : float
        Relative change of both rates per 1000 rpm about 1200 rpm: 0.2, so
        -6 % at 900 and +12 % at 1800 rpm (Table 3-4: the PI's advancing rise
        falls from 0.39 to 0.33 s at 45 psi and from 0.33 to 0.25 s at 60 psi
        between 900 and 1800 rpm).
    knee, dead_band, hysteresis : float
        See :class:`PhaserParams`.
    phase_min, phase_max : float
        Stops, ±30 °CA (§3.5.2).
    cam_amplitude : float
        First-harmonic amplitude of the cam-torque phase oscillation, °CA.
    cam_harmonics : tuple of float
        Relative harmonic amplitudes.
    cam_offset : float
        Cycle angle of the cam-torque pattern at ``t = 0``, rad.
    drift_std, drift_time, noise_std, max_step : float
        See :class:`PhaserParams`.
    transport_delay : dict of float
        Hydraulic lag of the command at low supply pressure, s, by oil
        pressure (interpolated linearly): 20 ms at 45 psi, none at 60 psi.
        Calibrated against Table 3-4's 45 psi rows (PI overshoot and
        settling); at 60 psi any delay moves the P = 0.1 step at 1500 rpm
        out of 15 % of Table 3-3's model (Fig. 3-18).
    void_gain : dict of float
        Void per °CA travelled at the flow limit, by oil pressure
        (interpolated linearly): 0 at 45 psi, 0.4 at 60 psi.  Calibrated
        against Table 3-4's 60 psi PI overshoot (5-6°), which the linear
        Table 3-3 models cannot give (see ``docs/plants.md``).
    void_onset, void_max : float
        See :class:`PhaserParams`: 0.92 of the flow limit, 4.5 °CA.
    sag_gain : dict of float
        Supply sag per °CA travelled at the flow limit, V/°CA, by oil
        pressure (interpolated linearly): 0 at 45 psi, 0.015 at 60 psi.
        Calibrated against Table 3-4's 60 psi PI settling (1.6-2.6 s; without
        it 0.6-1.0 s) together with the void (the sag takes ~1° of the
        overshoot back).
    sag_time, sag_max : float
        See :class:`PhaserParams`: recovery 2.5 s, at most 0.5 V.
    """

    null_duty: float = 2.5
    adv_rate: dict[float, float] = field(default_factory=lambda: {45.0: 40.0, 60.0: 57.0})
    ret_rate: dict[float, float] = field(default_factory=lambda: {45.0: 66.0, 60.0: 75.0})
    rate_speed_slope: float = 0.2
    knee: float = 4.0
    dead_band: float = 0.01
    hysteresis: float = 0.05
    phase_min: float = -30.0
    phase_max: float = 30.0
    cam_amplitude: float = 0.3
    cam_harmonics: tuple[float, ...] = (1.0, 0.3)
    cam_offset: float = 0.0
    drift_std: float = 0.01
    drift_time: float = 10.0
    noise_std: float = 0.05
    transport_delay: dict[float, float] = field(default_factory=lambda: {45.0: 0.02,
                                                                         60.0: 0.0})
    void_gain: dict[float, float] = field(default_factory=lambda: {45.0: 0.0, 60.0: 0.4})
    void_onset: float = 0.92
    void_max: float = 4.5
    sag_gain: dict[float, float] = field(default_factory=lambda: {45.0: 0.0, 60.0: 0.015})
    sag_time: float = 2.5
    sag_max: float = 0.5
    max_step: float = 0.001

    def __post_init__(self) -> None:
        for name in ("adv_rate", "ret_rate", "transport_delay", "void_gain", "sag_gain"):
            table = getattr(self, name)
            if not isinstance(table, dict) or not table or not all(
                    isinstance(k, int | float) and isinstance(v, int | float)
                    and math.isfinite(v) for k, v in table.items()):
                raise TypeError(f"HydraulicBenchParams: {name} must be a non-empty dict "
                                f"{{oil pressure psi: value}}, got {table!r}")


class HydraulicBench:
    """Virtual hydraulic VVT bench (thesis §3.5-3.7) as a :class:`~vvtlab.plants.Plant`.

    Parameters
    ----------
    rpm : float
        Engine (cam-drive motor) speed, rpm, used until :meth:`reset` or
        :meth:`advance` pass another.  Calibrated over 900-1800 rpm.
    oil_psi : float
        Oil pressure, psi, in ``[45, 60]`` (the bench's electric pump).
    params : HydraulicBenchParams, optional
        Large-signal parameters; defaults are the calibration.

    Attributes
    ----------
    n_inputs, n_outputs : int
        1 and 1: command (V) -> cam phase (°CA).
    input_limits : tuple of ndarray
        ``([0.0], [5.0])`` V.

    Raises
    ------
    ValueError
        If ``rpm`` or ``oil_psi`` are out of range.

    Notes
    -----
    See the module docstring for the equations and ``docs/plants.md``
    ("Hydraulic bench") for the calibration of every parameter.  The bench
    needs a *null duty* to hold a phase: :meth:`null_duty` returns the
    nominal command holding a phase (no drift, no hysteresis).  Controllers
    with an integrator find it; a proportional-only loop (the thesis's
    identification and validation, P = 0.1 V/°) needs it as a constant
    feedforward (bias) at the operating point.

    Examples
    --------
    >>> import numpy as np
    >>> b = HydraulicBench(rpm=1500, oil_psi=60)
    >>> b.reset(rng=np.random.default_rng(0), rpm=1500, phase=np.array([-14.0]))
    >>> u = np.array([b.null_duty(-14.0)])
    >>> for k in range(200):
    ...     b.advance(u, 0.005 * k, 0.005 * (k + 1), 1500)
    >>> abs(float(b.phase()[0]) + 14.0) < 2.0
    True
    """

    n_inputs: int = 1
    n_outputs: int = 1

    def __init__(self, *, rpm: float = 1500.0, oil_psi: float = 60.0,
                 params: HydraulicBenchParams | None = None) -> None:
        rpm, oil_psi = _check_point(rpm, oil_psi, "HydraulicBench")
        if params is None:
            params = HydraulicBenchParams()
        if not isinstance(params, HydraulicBenchParams):
            raise TypeError("HydraulicBench: params must be a HydraulicBenchParams, got "
                            f"{type(params).__name__}")
        self.bench_params = params
        self.oil_psi = oil_psi
        self.rpm = rpm
        self.input_limits = (np.array([0.0]), np.array([5.0]))
        self._core = PhaserCore(self._phaser_params(rpm))

    def _phaser_params(self, rpm: float) -> PhaserParams:
        bp = self.bench_params
        a1, a0, b = _family_coefficients(rpm, self.oil_psi)

        def rate(table: dict[float, float], speed: bool = True) -> float:
            ps = sorted(table)
            base = _interp(self.oil_psi, ps, [table[q] for q in ps])
            if not speed:
                return base
            return base * max(0.2, 1.0 + bp.rate_speed_slope * (rpm - 1200.0) / 1000.0)

        return PhaserParams(
            a1=a1, a0=a0, b=b, null_duty=bp.null_duty,
            adv_rate=rate(bp.adv_rate), ret_rate=rate(bp.ret_rate), knee=bp.knee,
            dead_band=bp.dead_band, hysteresis=bp.hysteresis,
            phase_min=bp.phase_min, phase_max=bp.phase_max,
            cam_amplitude=bp.cam_amplitude, cam_harmonics=tuple(bp.cam_harmonics),
            cam_offset=bp.cam_offset, drift_std=bp.drift_std, drift_time=bp.drift_time,
            noise_std=bp.noise_std, transport_delay=rate(bp.transport_delay, speed=False),
            void_gain=rate(bp.void_gain, speed=False), void_onset=bp.void_onset,
            void_max=bp.void_max, sag_gain=rate(bp.sag_gain, speed=False),
            sag_time=bp.sag_time, sag_max=bp.sag_max, max_step=bp.max_step)

    @property
    def phaser_params(self) -> PhaserParams:
        """Parameters of the phaser at the current speed."""
        return self._core.params

    def small_signal_model(self) -> control.TransferFunction:
        """Linearisation at the current speed and oil pressure (see
        :func:`hydraulic_bench_model`; without the transport delay of
        :attr:`phaser_params`, 20 ms at 45 psi, none at 60 psi)."""
        return hydraulic_bench_model(self.rpm, self.oil_psi)

    def null_duty(self, phase: float) -> float:
        """Nominal command (V) that holds ``phase`` (°CA) at the current speed."""
        return self._core.null_duty(float(phase))

    def _set_rpm(self, rpm: float) -> None:
        if rpm != self.rpm:
            if not (math.isfinite(rpm) and rpm > 0):
                raise ValueError(f"HydraulicBench: rpm must be positive, got {rpm!r}")
            self.rpm = rpm
            self._core.set_params(self._phaser_params(rpm))

    # -- Plant protocol ----------------------------------------------------------------
    def reset(self, *, rng: np.random.Generator, rpm: float,
              phase: NDArray[np.float64] | None = None) -> None:
        """Start at ``phase`` (held at its null duty) or at the retard stop (oil drained)."""
        self._set_rpm(float(rpm))
        ph = None if phase is None else float(np.asarray(phase, dtype=float).reshape(-1)[0])
        self._core.reset(rng, ph)

    def advance(self, u: NDArray[np.float64], t0: float, t1: float, rpm: float) -> None:
        """Integrate from ``t0`` to ``t1`` (s) with the command ``u`` (V) held."""
        if t1 < t0:
            raise ValueError(f"HydraulicBench: advance: t1 must be >= t0, got {t0} -> {t1}")
        rpm_f = float(rpm)
        if rpm_f != self.rpm:
            self._set_rpm(rpm_f)
        self._core.advance(float(u[0]), t1 - t0, rpm_f)

    def phase(self) -> NDArray[np.float64]:
        """Cam phase (°CA) including the small measurement noise."""
        return np.array([self._core.measured()])

    def advance_scalar(self, u: float, t0: float, t1: float, rpm: float) -> None:
        """:meth:`advance` with the command as a float (the simulator's float path)."""
        if t1 < t0:
            raise ValueError(f"HydraulicBench: advance: t1 must be >= t0, got {t0} -> {t1}")
        if rpm != self.rpm:
            self._set_rpm(float(rpm))
        self._core.advance(u, t1 - t0, rpm)

    def phase_scalar(self) -> float:
        """:meth:`phase` as a float (the simulator's float path)."""
        return self._core.measured()

    def state(self) -> NDArray[np.float64]:
        """``[theta, s, play, drift]`` (see :meth:`PhaserCore.state`)."""
        return np.array(self._core.state())


def _make_hydraulic_bench(*, rpm: float = 1500.0, oil_psi: float = 60.0) -> HydraulicBench:
    """Registry factory: ``make_plant("hydraulic-bench", rpm=..., oil_psi=...)``."""
    return HydraulicBench(rpm=rpm, oil_psi=oil_psi)

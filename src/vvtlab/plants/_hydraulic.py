"""Virtual hydraulic VVT bench (thesis §3.5-3.7; SPEC §5).

The bench of the thesis is a Ford 5.4 L cylinder head with a vane-type
hydraulic cam phaser, a PWM solenoid spool valve (0-5 V = 1-99 % duty), an
electric oil pump (45 or 60 psi) and an electric motor turning the cam shaft
(900-1800 "engine" rpm).  This module models it as a low-order nonlinear ODE
whose small-signal behaviour follows the identified family and whose large-
signal behaviour (rate limits, stops, hysteresis) follows the open-loop and
closed-loop figures.  The phaser itself (:mod:`vvtlab.plants._phaser`) is
shared with the engine dyno (:mod:`vvtlab.plants._dyno`).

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
the supply recovers.  Calibration round 4 (issue 13) turned its sign
(``gamma_q < 0``): oil compliance of the driving chamber pushes the vane on
after a flow-limited move, which gives the OCC its Table 3-4 overshoot and
rise and keeps the PI settling in 1-3 s, without touching the small-signal
behaviour.

Linearised about the null (``h = d = 0``, ``F`` linear, no oscillation) the
command-to-phase transfer function is::

    G(s) = (k / tau) / (s^2 + s / tau + k g / tau) = b / (s^2 + a1 s + a0)

so ``tau = 1 / a1``, ``k = b / a1``, ``g = a0 / b`` are computed from the
calibrated second-order family (:func:`hydraulic_bench_model`).  Parameters
and their calibration: ``docs/plants.md``, section "Hydraulic bench".
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np
from numpy.typing import NDArray

from vvtlab._thesis_data import EQ_3_27, TABLE_3_3
from vvtlab._thesis_data import TABLE_3_5 as _PRINTED_3_5
from vvtlab._validate import check_number
from vvtlab.plants._evvt import CamTorque
from vvtlab.plants._phaser import (
    PhaserCore,
    PhaserHardware,
    PhaserParams,
    _interp,
    _interp_any,
    _WithPhaser,
    kernel_speed_rows,
)

__all__ = [
    "HydraulicBench",
    "HydraulicBenchParams",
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


def _speed_factor(oil_psi: float, rpm: Any) -> Any:
    row = TABLE_3_5[oil_psi]
    return _interp_any(rpm, list(row), list(row.values()))


def _family_coefficients(rpm: float, oil_psi: float) -> tuple[float, float, float]:
    """``(a1, a0, b)`` of the small-signal model at ``(rpm, oil_psi)``."""
    a1, a0, b = _family_arrays(rpm, oil_psi)
    return float(a1), float(a0), float(b)


def _family_arrays(rpm: Any, oil_psi: float) -> tuple[Any, Any, Any]:
    """:func:`_family_coefficients` at a float or at each speed of an array."""
    # 60 psi: Table 3-3, interpolated in speed between 1000 and 1500 rpm; outside that
    # interval the poles are held and the DC gain follows Table 3-5's speed profile.
    speeds = sorted(TABLE_3_3_60PSI)
    a1s = [TABLE_3_3_60PSI[r][0] for r in speeds]
    a0s = [TABLE_3_3_60PSI[r][1] for r in speeds]
    dcs = [TABLE_3_3_60PSI[r][2] / TABLE_3_3_60PSI[r][1] for r in speeds]
    a1_60 = _interp_any(rpm, speeds, a1s)
    a0_60 = _interp_any(rpm, speeds, a0s)
    r_clamped = np.minimum(np.maximum(rpm, speeds[0]), speeds[-1])
    dc_60 = _interp_any(rpm, speeds, dcs) * _speed_factor(60.0, rpm) / _speed_factor(
        60.0, r_clamped)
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
    r = check_number(rpm, f"{where}: rpm", lo=0.0, lo_open=True, what="a positive speed")
    p = check_number(oil_psi, f"{where}: oil_psi", lo=45.0, hi=60.0,
                     what="an oil pressure (psi) within the calibrated range")
    return r, p


# --- the bench ---------------------------------------------------------------------------

@dataclass(frozen=True)
class HydraulicBenchParams(_WithPhaser):
    """Large-signal parameters of the virtual hydraulic bench (defaults = calibration).

    The per-pressure tables are interpolated linearly in oil pressure (psi); the
    operating-point independent part of the phaser is :attr:`phaser`.

    Attributes
    ----------
    phaser : PhaserHardware
        Valve, stops, noise, void / sag shapes and integration step (the schema
        shared with the dyno); the defaults are the bench's calibration: null duty
        2.5 V at mid travel (50 % duty; the thesis gives no value), stops ±30 °CA
        (§3.5.2), void / push-on onset 0.94 of the advancing and 0.87 of the
        retarding flow limit (round 3: 0.92 both), void at most 4.5 °CA,
        push-on decay 2.0 s and at most 0.5 V.
        ``with_phaser(**changes)`` returns a copy with some of them changed.
    adv_rate, ret_rate : dict of float
        Flow-limited phase velocity (°CA/s) advancing / retarding, by oil
        pressure.  Calibrated against Fig. 3-9 (open-loop 0 <-> 5 V step:
        settles in about 1.5 s advancing, 1.0 s retarding) and Table 3-4 (10-90 %
        rise 0.25-0.39 s advancing, 0.14-0.21 s retarding on 20° steps).
    rate_speed_slope : float
        Relative change of both rates per 1000 rpm about 1200 rpm: 0.2, so
        -6 % at 900 and +12 % at 1800 rpm (Table 3-4: the PI's advancing rise
        falls from 0.39 to 0.33 s at 45 psi and from 0.33 to 0.25 s at 60 psi
        between 900 and 1800 rpm).
    cam_amplitude : float
        First-harmonic amplitude of the cam-torque phase oscillation, °CA.
    cam_offset : float
        Cycle angle of the cam-torque pattern at ``t = 0``, rad.
    cam_torque, cam_torque_gain : CamTorque or None, float
        Issue 23, mechanism (b), off by default: a camshaft load torque at the cam
        angle (crank angle plus phase; the EVVT chapter's four-cylinder model of
        friction, cam-profile sinusoid and valve-spring steps) acting on the phase
        velocity, ``cam_torque_gain`` °CA/s per N·m of its deviation from the mean
        (:class:`~vvtlab.plants._phaser.PhaserParams`).
    transport_delay : dict of float
        Hydraulic lag of the command at low supply pressure, s, by oil
        pressure: 20 ms at 45 psi, none at 60 psi.  Calibrated against Table
        3-4's 45 psi rows (PI overshoot and settling); at 60 psi any delay moves
        the P = 0.1 step at 1500 rpm out of 15 % of Table 3-3's model (Fig. 3-18).
    void_gain : dict of float
        Void per °CA travelled at the flow limit, by oil pressure: 0 at 45 psi,
        0.1 at 60 psi (round 2: 0.4).  Together with the push-on below it gives
        Table 3-4's 60 psi PI overshoot (5-6°), which the linear Table 3-3 models
        cannot give (see ``docs/plants.md``).
    sag_gain : dict of float
        Valve-opening bias per °CA travelled at the flow limit, V/°CA, by oil
        pressure: -0.0175 at 45 psi, -0.04 at 60 psi.  Negative = *push-on*
        (calibration round 4, issue 13): the oil compressed in the driving
        chamber during a flow-limited move keeps pushing the vane on after the
        valve brakes and decays with ``phaser.sag_time`` (2.0 s).  Calibrated
        against Table 3-4's OCC overshoot (3-4°) and rise (within 0.6-1.6x the
        PI's); it also keeps the 60 psi PI settling in 1-3 s.  (Round 3 had
        +0.015 at 60 psi, a supply sag holding the phase back.)
    """

    phaser: PhaserHardware = field(default_factory=PhaserHardware)
    adv_rate: dict[float, float] = field(default_factory=lambda: {45.0: 40.0, 60.0: 57.0})
    ret_rate: dict[float, float] = field(default_factory=lambda: {45.0: 66.0, 60.0: 75.0})
    rate_speed_slope: float = 0.2
    cam_amplitude: float = 0.3
    cam_offset: float = 0.0
    transport_delay: dict[float, float] = field(default_factory=lambda: {45.0: 0.02,
                                                                         60.0: 0.0})
    void_gain: dict[float, float] = field(default_factory=lambda: {45.0: 0.0, 60.0: 0.1})
    sag_gain: dict[float, float] = field(default_factory=lambda: {45.0: -0.0175,
                                                                  60.0: -0.04})
    cam_torque: CamTorque | None = None
    cam_torque_gain: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.phaser, PhaserHardware):
            raise TypeError("HydraulicBenchParams: phaser must be a PhaserHardware, got "
                            f"{type(self.phaser).__name__}")
        for name in ("adv_rate", "ret_rate", "transport_delay", "void_gain", "sag_gain"):
            table = getattr(self, name)
            if not isinstance(table, dict) or not table or not all(
                    isinstance(k, int | float) and isinstance(v, int | float)
                    and math.isfinite(v) for k, v in table.items()):
                raise TypeError(f"HydraulicBenchParams: {name} must be a non-empty dict "
                                f"{{oil pressure psi: value}}, got {table!r}")
        for name in ("rate_speed_slope", "cam_amplitude", "cam_offset"):
            check_number(getattr(self, name), f"HydraulicBenchParams: {name}")
        check_number(self.cam_torque_gain, "HydraulicBenchParams: cam_torque_gain", lo=0.0)
        if self.cam_torque is not None and not isinstance(self.cam_torque, CamTorque):
            raise TypeError("HydraulicBenchParams: cam_torque must be a CamTorque or None, "
                            f"got {type(self.cam_torque).__name__}")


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
        sp = {k: float(v) for k, v in self._speed_fields(rpm).items()}
        return PhaserParams(
            **sp, cam_amplitude=bp.cam_amplitude, cam_offset=bp.cam_offset,
            transport_delay=self._rate(bp.transport_delay),
            void_gain=self._rate(bp.void_gain), sag_gain=self._rate(bp.sag_gain),
            hardware=bp.phaser, cam_torque=bp.cam_torque, cam_torque_gain=bp.cam_torque_gain)

    def _rate(self, table: dict[float, float]) -> float:
        """A table by oil pressure, interpolated at the bench's pressure."""
        ps = sorted(table)
        return _interp(self.oil_psi, ps, [table[q] for q in ps])

    def _speed_fields(self, rpm: Any) -> dict[str, Any]:
        """The phaser parameters that depend on speed (``a1, a0, b, adv_rate,
        ret_rate``) at a float or at each speed of an array (the same floats)."""
        bp = self.bench_params
        a1, a0, b = _family_arrays(rpm, self.oil_psi)
        factor = np.maximum(0.2, 1.0 + bp.rate_speed_slope * (rpm - 1200.0) / 1000.0)
        return {"a1": a1, "a0": a0, "b": b, "adv_rate": self._rate(bp.adv_rate) * factor,
                "ret_rate": self._rate(bp.ret_rate) * factor}

    def kernel_speed_rows(self, rpms: NDArray[np.float64]) -> NDArray[np.float64]:
        """``(n, 1, 35)``: the phaser's kernel parameters (:func:`kernel_params`) at each
        speed, as :meth:`reset` / :meth:`advance` at that speed set them (the compiled
        engine of :mod:`vvtlab.simulation` at a varying speed)."""
        r = np.asarray(rpms, dtype=float)
        return kernel_speed_rows(self._core.params, self._speed_fields(r), r.size)[:, None]

    def set_kernel_speed(self, rpm: float) -> None:
        """Take the speed a compiled run ended at (before the phaser's state)."""
        self._set_rpm(float(rpm))

    @property
    def phaser_params(self) -> PhaserParams:
        """Parameters of the phaser at the current speed."""
        return self._core.params

    def oil_pressure_at(self, rpm: float) -> float:
        """Oil pressure at an engine speed, psi: the electric pump's ``oil_psi`` at every
        speed; what :func:`vvtlab.simulate` schedules a gain-scheduled controller on."""
        del rpm
        return float(self.oil_psi)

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
            self.rpm = check_number(rpm, "HydraulicBench: rpm", lo=0.0, lo_open=True,
                                    what="a positive speed")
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

    def phaser_cores(self) -> list[PhaserCore]:
        """The phaser (one :class:`PhaserCore`: the compiled engine of
        :mod:`vvtlab.simulation` runs its state)."""
        return [self._core]

    def state(self) -> NDArray[np.float64]:
        """``[theta, s, play, drift]`` (see :meth:`PhaserCore.state`)."""
        return np.array(self._core.state())


def _make_hydraulic_bench(*, rpm: float = 1500.0, oil_psi: float = 60.0) -> HydraulicBench:
    """Registry factory: ``make_plant("hydraulic-bench", rpm=..., oil_psi=...)``."""
    return HydraulicBench(rpm=rpm, oil_psi=oil_psi)

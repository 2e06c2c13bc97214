"""Virtual engine dynamometer with intake and exhaust hydraulic phasers (thesis §3.8-3.9).

The thesis's dyno engine is a 0.4 L single-cylinder DI gasoline engine with
two hydraulic VVT phasers "very similar to the one used on the test bench";
the oil pressure comes from the engine's own pump (40-42 psi at 1200-1500 rpm)
and the cyclic cam-torque disturbance is much larger than on the bench when
the engine is combusting.  Each phaser is a :class:`~vvtlab.plants._hydraulic.
PhaserCore` (the bench's model) whose small-signal behaviour follows
Table 3-9 at its speed; the two phasers are independent (diagonal plant).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import control
import numpy as np
from numpy.typing import NDArray

from vvtlab._thesis_data import EQ_3_35
from vvtlab._thesis_data import TABLE_3_9 as _PRINTED_3_9
from vvtlab._validate import check_number
from vvtlab.plants._evvt import CamTorque
from vvtlab.plants._phaser import (
    PhaserCore,
    PhaserHardware,
    PhaserParams,
    _interp_any,
    _WithPhaser,
    kernel_speed_rows,
)

__all__ = [
    "DYNO_PHASER",
    "NOMINAL_3_35",
    "TABLE_3_9",
    "EngineDyno",
    "EngineDynoParams",
    "dyno_oil_pressure",
    "engine_dyno_model",
]

#: Table 3-9 second-order plants ``(n2 s^2 + n1 s + n0) / (s^2 + a1 s + a0)`` keyed by
#: (phaser, rpm) as ``(n2, n1, n0, a1, a0)``, from :data:`vvtlab._thesis_data.TABLE_3_9`
#: (keyed by the printed subscripts; SPEC §9 notes the swapped row labels).
TABLE_3_9: dict[tuple[str, float], tuple[float, float, float, float, float]] = {
    key: (num[0], num[1], num[2], den[1], den[2])
    for key, (num, den) in _PRINTED_3_9.items()}
#: Nominal dyno model (3.35), the average of the identified models.
NOMINAL_3_35: tuple[tuple[float, ...], tuple[float, ...]] = EQ_3_35

_PHASERS = ("intake", "exhaust")


def dyno_oil_pressure(rpm: float) -> float:
    """Engine oil pressure (psi) from speed: 40 psi at 1200 rpm, 42 psi at 1500 rpm
    (§3.8.1: "40~42 psi"), linear in speed, limited to 30..45 psi (relief valve)."""
    return min(45.0, max(30.0, 40.0 + 2.0 * (float(rpm) - 1200.0) / 300.0))


def _oil_pressures(rpm: Any) -> Any:
    """:func:`dyno_oil_pressure` at each speed of an array (the same floats)."""
    return np.minimum(45.0, np.maximum(30.0, 40.0 + 2.0 * (rpm - 1200.0) / 300.0))


def _coefficients(phaser: str, rpm: float) -> tuple[float, float, float]:
    """``(a1, a0, b)``: Table 3-9 interpolated in speed (held outside 1200-1500 rpm)."""
    a1, a0, b = _coefficient_arrays(phaser, rpm)
    return float(a1), float(a0), float(b)


def _coefficient_arrays(phaser: str, rpm: Any) -> tuple[Any, Any, Any]:
    """:func:`_coefficients` at a float or at each speed of an array."""
    speeds = [1200.0, 1500.0]
    rows = [TABLE_3_9[(phaser, r)] for r in speeds]
    a1 = _interp_any(rpm, speeds, [r[3] for r in rows])
    a0 = _interp_any(rpm, speeds, [r[4] for r in rows])
    dc = _interp_any(rpm, speeds, [r[2] / r[4] for r in rows])
    return a1, a0, dc * a0


def engine_dyno_model(phaser: str | None = None, rpm: float = 1500.0
                      ) -> control.TransferFunction:
    """Small-signal model of a dyno phaser, or the thesis's nominal model.

    Parameters
    ----------
    phaser : {"intake", "exhaust"} or None
        ``None`` returns the nominal model (3.35) as printed (with its
        numerator zeros, which lump the identification's sampling delay).
    rpm : float
        Engine speed for a phaser model, rpm.

    Returns
    -------
    control.TransferFunction
        Command (V) -> cam phase (°CA).  For a phaser: ``b / (s^2 + a1 s + a0)``,
        the linearisation of :class:`EngineDyno` about its null duty (Table 3-9
        denominators and DC gains, interpolated linearly in speed between 1200
        and 1500 rpm and held outside; no sampling delay).

    Raises
    ------
    ValueError
        Unknown ``phaser`` or non-positive ``rpm``.

    Examples
    --------
    >>> round(float(engine_dyno_model().dcgain()), 2)
    28.42
    >>> round(float(engine_dyno_model("intake", 1200).dcgain()), 2)
    26.48
    """
    if phaser is None:
        num, den = NOMINAL_3_35
        return control.tf(list(num), list(den))
    if phaser not in _PHASERS:
        raise ValueError(f"engine_dyno_model: phaser must be one of {_PHASERS} or None, "
                         f"got {phaser!r}")
    r = check_number(rpm, "engine_dyno_model: rpm", lo=0.0, lo_open=True,
                     what="a positive speed")
    a1, a0, b = _coefficients(phaser, r)
    return control.tf([b], [1.0, a1, a0])


#: The dyno's phaser hardware: the bench's (§3.8: "very similar to the one used on the
#: test bench") with a 40° travel, ±20° about mid travel -20 °CA (§3.8: "can be advanced
#: or retarded by 20 degrees"; the thesis's test steps run between -10 and -30 °CA), the
#: richer cam-torque pulse of one cylinder (one valve event per cam per cycle), and the
#: void / push-on onset at 0.7 of the flow limit in both directions instead of 0.94 /
#: 0.85 (calibration round 4, issue 13): the engine's own pump feeds aerated crankcase
#: oil through the engine's galleries, so the driving chamber turns compliant at lower
#: flows than on the bench's electric pump.  The push-on is capped at 0.22 V (bench 0.5 V):
#: the compressed volume the chamber can return is bounded, and smaller at the engine
#: pump's 40-42 psi; uncapped, a P = 0.1 V/° 20° step (item fig3-30) overshoots 0.2 of its
#: final value beyond the nominal model (3.35), which the thesis found "very similar".
DYNO_PHASER = PhaserHardware(phase_min=-40.0, phase_max=0.0, cam_harmonics=(1.0, 0.5, 0.25),
                             void_onset=0.7, void_onset_retard=None, sag_max=0.22)


@dataclass(frozen=True)
class EngineDynoParams(_WithPhaser):
    """Large-signal parameters of the virtual dyno (defaults = calibration).

    Attributes
    ----------
    phaser : PhaserHardware
        The operating-point independent part of each phaser (the schema shared
        with the bench): :data:`DYNO_PHASER`, the bench's valve, null duty,
        noise and drift with stops -40 … 0 °CA and cam harmonics (1, 0.5, 0.25).
        ``with_phaser(**changes)`` returns a copy with some of them changed.
    adv_rate, ret_rate : float
        Flow-limited phase velocity at 41 psi, °CA/s, advancing / retarding;
        scaled by ``sqrt(p_oil / 41)``.  Calibrated so that the PI and OCC
        20° steps rise in 2-3 engine cycles (Tables 3-10, 3-11: 0.13-0.3 s).
    cam_amplitude_motoring, cam_amplitude_combusting : float
        First-harmonic amplitude of the cyclic cam-torque phase oscillation,
        °CA, without / with combustion (§3.8: "much greater ... because the
        engine was combusting").
    intake_cam_offset, exhaust_cam_offset : float
        Cycle angle of each phaser's cam-torque pattern at ``t = 0``, rad.
    cycle_jitter_combusting : float
        Cycle-to-cycle random phase offset with combustion, °CA (std).
    intake_delay, exhaust_delay : float
        Command transport delay, s.  Table 3-9's numerators (identified at
        4 samples per cycle) have right-half-plane zeros at +33 / +38 rad/s
        for the intake (≈ 30 / 26 ms of lumped delay at 1200 / 1500 rpm)
        but +49 / +71 rad/s for the exhaust (≈ 20 / 14 ms), which is about
        the sampling delay alone (half the 25 / 20 ms sample period plus the
        tick); the intake's extra ≈ 12 ms is modelled as a transport delay.
    void_gain, sag_gain : float
        Void (°CA per °CA) and oil-compliance push-on (V per °CA, < 0) built
        during travel above 0.7 of the flow limit (``phaser.void_onset``, both
        directions), decaying with ``phaser.sag_time`` (2.0 s) and capped at
        ``phaser.sag_max`` (0.22 V), as on the bench
        (:class:`~vvtlab.plants.HydraulicBenchParams`): 0.02 and -0.02
        (calibration round 4, issue 13: without them the OCC (3.40) stops short
        of 90 % and creeps, rising in up to 29 engine cycles, with 0-0.5°
        overshoot; Tables 3-10/3-11: 2-3 cycles, 1.9-3.4°; void 0.05 without
        the cap made the P = 0.1 step of Fig. 3-30 overshoot beyond the nominal
        model, see docs/plants.md, "Dyno push-on cap").
    cam_torque, cam_torque_gain : CamTorque or None, float
        Issue 23, mechanism (b), off by default: a camshaft load torque at the cam
        angle acting on each phaser's phase velocity (as
        :class:`~vvtlab.plants.HydraulicBenchParams`).
    """

    phaser: PhaserHardware = DYNO_PHASER
    adv_rate: float = 110.0
    ret_rate: float = 140.0
    cam_amplitude_motoring: float = 0.3
    cam_amplitude_combusting: float = 0.8
    intake_cam_offset: float = 0.5
    exhaust_cam_offset: float = 2.3
    cycle_jitter_combusting: float = 0.15
    intake_delay: float = 0.012
    exhaust_delay: float = 0.0
    void_gain: float = 0.02
    sag_gain: float = -0.02
    cam_torque: CamTorque | None = None
    cam_torque_gain: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.phaser, PhaserHardware):
            raise TypeError("EngineDynoParams: phaser must be a PhaserHardware, got "
                            f"{type(self.phaser).__name__}")
        for name in ("adv_rate", "ret_rate", "cam_amplitude_motoring",
                     "cam_amplitude_combusting", "intake_cam_offset", "exhaust_cam_offset",
                     "cycle_jitter_combusting", "intake_delay", "exhaust_delay", "void_gain",
                     "sag_gain"):
            check_number(getattr(self, name), f"EngineDynoParams: {name}")
        check_number(self.cam_torque_gain, "EngineDynoParams: cam_torque_gain", lo=0.0)
        if self.cam_torque is not None and not isinstance(self.cam_torque, CamTorque):
            raise TypeError("EngineDynoParams: cam_torque must be a CamTorque or None, got "
                            f"{type(self.cam_torque).__name__}")


class EngineDyno:
    """Virtual single-cylinder engine with intake and exhaust phasers (thesis §3.8-3.9).

    A :class:`~vvtlab.plants.Plant` with two commands (intake, exhaust; V,
    0-5 V) and two cam phases (intake, exhaust; °CA).

    Parameters
    ----------
    rpm : float
        Engine speed, rpm, until :meth:`reset` / :meth:`advance` pass another.
        Calibrated at 1200-1500 rpm (Table 3-9), held outside.
    combusting : bool
        ``False`` for motoring (Table 3-10), ``True`` for firing (Table 3-11):
        larger cyclic cam-torque oscillation and cycle-to-cycle variation.
    params : EngineDynoParams, optional

    Raises
    ------
    ValueError
        Non-positive ``rpm``.
    TypeError
        ``combusting`` not a bool or ``params`` of the wrong type.

    Notes
    -----
    Each phaser is the bench's phaser model (module
    :mod:`vvtlab.plants._hydraulic`) with its small-signal part from
    Table 3-9 and the oil pressure from :func:`dyno_oil_pressure`.  The
    closed-loop tests of the thesis sample the cam phase once per engine
    cycle (``simulate(..., events_per_cycle=1)``) and identification four
    times per cycle.  With one sample per cycle the cyclic disturbance is
    always sampled at the same cam angle and shows up as a constant offset of
    the measurement from the true mean phase.

    Examples
    --------
    >>> import numpy as np
    >>> d = EngineDyno(rpm=1200)
    >>> d.reset(rng=np.random.default_rng(1), rpm=1200, phase=np.array([-20.0, -20.0]))
    >>> d.n_inputs, d.n_outputs, d.phase().shape
    (2, 2, (2,))
    """

    n_inputs: int = 2
    n_outputs: int = 2

    def __init__(self, *, rpm: float = 1500.0, combusting: bool = False,
                 params: EngineDynoParams | None = None) -> None:
        r = _positive_rpm(rpm)
        if not isinstance(combusting, bool | np.bool_):
            raise TypeError(f"EngineDyno: combusting must be a bool, got {combusting!r}")
        if params is None:
            params = EngineDynoParams()
        if not isinstance(params, EngineDynoParams):
            raise TypeError("EngineDyno: params must be an EngineDynoParams, got "
                            f"{type(params).__name__}")
        self.dyno_params = params
        self.combusting = bool(combusting)
        self.rpm = r
        self.input_limits = (np.array([0.0, 0.0]), np.array([5.0, 5.0]))
        self._cores = [PhaserCore(self._phaser_params(ph, r)) for ph in _PHASERS]

    @property
    def oil_psi(self) -> float:
        """Oil pressure at the current speed, psi."""
        return dyno_oil_pressure(self.rpm)

    def oil_pressure_at(self, rpm: float) -> float:
        """Oil pressure at an engine speed, psi (:func:`dyno_oil_pressure`: the engine's
        pump); what :func:`vvtlab.simulate` schedules a gain-scheduled controller on."""
        return dyno_oil_pressure(rpm)

    def _phaser_params(self, phaser: str, rpm: float) -> PhaserParams:
        dp = self.dyno_params
        sp = {k: float(v) for k, v in self._speed_fields(phaser, rpm).items()}
        amp = dp.cam_amplitude_combusting if self.combusting else dp.cam_amplitude_motoring
        return PhaserParams(
            **sp, cam_amplitude=amp,
            cam_offset=dp.intake_cam_offset if phaser == "intake" else dp.exhaust_cam_offset,
            cycle_jitter=dp.cycle_jitter_combusting if self.combusting else 0.0,
            transport_delay=dp.intake_delay if phaser == "intake" else dp.exhaust_delay,
            void_gain=dp.void_gain, sag_gain=dp.sag_gain, hardware=dp.phaser,
            cam_torque=dp.cam_torque, cam_torque_gain=dp.cam_torque_gain)

    def _speed_fields(self, phaser: str, rpm: Any) -> dict[str, Any]:
        """The phaser parameters that depend on speed (``a1, a0, b, adv_rate,
        ret_rate``) at a float or at each speed of an array (the same floats)."""
        dp = self.dyno_params
        a1, a0, b = _coefficient_arrays(phaser, rpm)
        scale = np.sqrt(_oil_pressures(rpm) / 41.0)
        return {"a1": a1, "a0": a0, "b": b, "adv_rate": dp.adv_rate * scale,
                "ret_rate": dp.ret_rate * scale}

    def kernel_speed_rows(self, rpms: NDArray[np.float64]) -> NDArray[np.float64]:
        """``(n, 2, 35)``: both phasers' kernel parameters (:func:`kernel_params`) at
        each speed, as :meth:`reset` / :meth:`advance` at that speed set them (the
        compiled engine of :mod:`vvtlab.simulation` at a varying speed)."""
        r = np.asarray(rpms, dtype=float)
        return np.stack([kernel_speed_rows(core.params, self._speed_fields(ph, r), r.size)
                         for core, ph in zip(self._cores, _PHASERS, strict=True)], axis=1)

    def set_kernel_speed(self, rpm: float) -> None:
        """Take the speed a compiled run ended at (before the phasers' states)."""
        self._set_rpm(float(rpm))

    def phaser_params(self, phaser: str) -> PhaserParams:
        """Parameters of ``"intake"`` or ``"exhaust"`` at the current speed."""
        if phaser not in _PHASERS:
            raise ValueError(f"EngineDyno: phaser must be one of {_PHASERS}, got {phaser!r}")
        return self._cores[_PHASERS.index(phaser)].params

    def small_signal_model(self) -> control.StateSpace:
        """Diagonal 2x2 linearisation at the current speed (intake, exhaust), as
        :func:`engine_dyno_model`; it leaves out the intake's transport delay
        (``EngineDynoParams.intake_delay``, 12 ms) and the sampling delay."""
        gi = engine_dyno_model("intake", self.rpm)
        ge = engine_dyno_model("exhaust", self.rpm)
        return control.append(control.ss(gi), control.ss(ge))

    def null_duty(self, phase: NDArray[np.float64] | tuple[float, float]
                  ) -> NDArray[np.float64]:
        """Nominal commands (V) holding ``phase`` = (intake, exhaust) °CA."""
        ph = np.asarray(phase, dtype=float).reshape(2)
        return np.array([c.null_duty(float(p)) for c, p in zip(self._cores, ph, strict=True)])

    def _set_rpm(self, rpm: float) -> None:
        if rpm != self.rpm:
            r = _positive_rpm(rpm)
            self.rpm = r
            for core, ph in zip(self._cores, _PHASERS, strict=True):
                core.set_params(self._phaser_params(ph, r))

    # -- Plant protocol ----------------------------------------------------------------
    def reset(self, *, rng: np.random.Generator, rpm: float,
              phase: NDArray[np.float64] | None = None) -> None:
        """Start at ``phase`` (intake, exhaust; held at their null duty) or at the
        retard stops.  The two phasers draw from independent child generators."""
        self._set_rpm(float(rpm))
        seeds = rng.integers(0, 2**63 - 1, size=2)
        if phase is None:
            phs: list[float | None] = [None, None]
        else:
            arr = np.broadcast_to(np.asarray(phase, dtype=float).reshape(-1), (2,))
            phs = [float(arr[0]), float(arr[1])]
        for core, s, p in zip(self._cores, seeds, phs, strict=True):
            core.reset(np.random.default_rng(int(s)), p)

    def advance(self, u: NDArray[np.float64], t0: float, t1: float, rpm: float) -> None:
        """Integrate from ``t0`` to ``t1`` (s) with the commands ``u`` (V) held."""
        if t1 < t0:
            raise ValueError(f"EngineDyno: advance: t1 must be >= t0, got {t0} -> {t1}")
        rpm_f = float(rpm)
        if rpm_f != self.rpm:
            self._set_rpm(rpm_f)
        h = t1 - t0
        self._cores[0].advance(float(u[0]), h, rpm_f)
        self._cores[1].advance(float(u[1]), h, rpm_f)

    def phase(self) -> NDArray[np.float64]:
        """Cam phases (intake, exhaust), °CA, with the cyclic disturbance and noise."""
        return np.array([self._cores[0].measured(), self._cores[1].measured()])

    def phaser_cores(self) -> list[PhaserCore]:
        """The intake and the exhaust phaser (the compiled engine of
        :mod:`vvtlab.simulation` runs their states)."""
        return list(self._cores)

    def state(self) -> NDArray[np.float64]:
        """``[theta, s, play, drift]`` of the intake then the exhaust phaser."""
        return np.array(self._cores[0].state() + self._cores[1].state())


def _positive_rpm(rpm: float) -> float:
    return check_number(rpm, "EngineDyno: rpm", lo=0.0, lo_open=True, what="a positive speed")


def _make_engine_dyno(*, rpm: float = 1500.0, combusting: bool = False) -> EngineDyno:
    """Registry factory: ``make_plant("engine-dyno", rpm=..., combusting=...)`` (the oil
    pressure follows the speed, so there is no ``oil_psi`` option)."""
    return EngineDyno(rpm=rpm, combusting=combusting)

"""Virtual electric VVT test bench, thesis §4.5-4.7.

A nonlinear simulation that behaves like the thesis's EVVT bench: AC motor
with its own speed governor driving the planetary carrier, 45° phasing range,
motor speed above/below half engine speed capped by the oil's viscous drag
(§4.7), and a lightly damped governor at low motor speed that produces the
closed-loop overshoot near 1 Hz the thesis saw at 1000 rpm (Table 4-5,
Fig. 4-13).  The oil's drag limits the motor's *top speed* (§4.7: "friction
of the engine oil limits the top speed of the EVVT motor"), so the advancing
phase rate shrinks and the retarding one grows with engine speed (§5.2).
Imports nothing else from vvtlab.
"""

from __future__ import annotations

import math
from typing import Any, Literal

import control
import numpy as np
from numpy.typing import NDArray

from vvtlab._stepping import evvt_bench_substeps
from vvtlab.plants._evvt import _finite, _pair

__all__ = ["GOVERNOR", "KAPPA", "OIL_SPEED_CAP_UNITS", "RPM_PER_UNIT", "VISCOSITY_TEST_RPM",
           "EVVTBench"]

Oil = Literal["SAE 5W20", "SAE 30"]

#: Motor speed cap above half engine speed at 25 °C in the thesis's
#: normalized units (§4.7, Fig. 4-14): ≈50 with SAE 5W20, ≈30 with SAE 30.
OIL_SPEED_CAP_UNITS: dict[str, float] = {"SAE 5W20": 50.0, "SAE 30": 30.0}

#: Phase rate per rpm of speed difference, °CA/s per rpm.  The mid-band
#: gain ``|G(jω)| ω`` of the identified bench model (4.39) (in °/rpm, i.e.
#: (4.39)/1000) fitted over 0.4-4 Hz is 0.046; the bench uses 0.07 so that,
#: with a speed cap that explains Table 4-5's high-frequency gain roll-off
#: (rate limit ≈ 58 °CA/s with SAE 5W20), the OCC (4.43) 20° step at 1500
#: rpm rises in 0.30 s (§4.7).  See docs/plants.md for the calibration runs.
KAPPA = 0.07

#: rpm of speed difference per normalized unit of §4.7/Fig. 4-14:
#: 50 units (SAE 5W20) = 829 rpm = 58 °CA/s at ``KAPPA``.
RPM_PER_UNIT = 58.0 / (KAPPA * 50.0)

#: Engine speed of the §4.7 test, rpm: the caps were seen "above 750 rpm".
VISCOSITY_TEST_RPM = 1500.0

#: Governor natural frequency (rad/s) and damping at the two speeds the
#: thesis identified.  1500 rpm: fit of (4.39) over 0.4-4 Hz (with the
#: 4-per-cycle sampling delay removed).  1000 rpm: lower and less damped, so
#: the P = 80 loop peaks near 1 Hz (Table 4-5: 1.18 at 0.8 Hz, 1.33 at 1 Hz;
#: Fig. 4-13's seventh-order model); the thesis leaves the physics open (a
#: governor near its low-speed cut-off, §4.5, is our reading).  Linear in
#: engine speed between, constant outside.
GOVERNOR = {1000.0: (13.0, 0.70), 1500.0: (17.8, 0.69)}


class EVVTBench:
    """Virtual EVVT bench (thesis §4.5-4.7); command = motor speed, rpm.

    Parameters
    ----------
    oil : {"SAE 5W20", "SAE 30"}
        Engine oil at 25 °C; sets the motor speed cap (§4.7).
    top_speed : float, optional
        Override the motor's top speed (both directions), rpm.  Default
        ``VISCOSITY_TEST_RPM / 2 + RPM_PER_UNIT * units(oil)``: 1579 rpm
        (SAE 5W20), 1247 rpm (SAE 30).
    kappa : float
        Phase rate per rpm of speed difference, °CA/s per rpm (default
        :data:`KAPPA`).
    governor : dict {rpm: (omega_n, zeta)}, optional
        Governor natural frequency (rad/s) and damping by engine speed;
        default :data:`GOVERNOR`.
    phase_range : (float, float)
        Mechanical stops, °CA from the most retarded position; (0, 45).
    motor_speed_range : (float, float)
        Command saturation, rpm; default (-6000, 6000) (the governor
        controls speed and direction, §4.2.4).
    fine_step : float
        Largest internal RK4 step, s; default 5e-4.

    Notes
    -----
    States: speed difference ``d = ω_motor - rpm/2`` (rpm), its rate, phase::

        d'' = ω_n² (c - d) - 2 ζ ω_n d',   c = clip(u, -top, top) - rpm/2
        Φ'  = κ d,   Φ held at the stops while pushing into them.

    The top speed models viscous drag: the motor's torque balances the oil
    drag at a speed proportional to torque/viscosity, so it cannot follow
    commands beyond it.  At the §4.7 test speed (1500 rpm) the cap above half
    engine speed is ``RPM_PER_UNIT * units`` with the thesis's 50 (5W20) /
    30 (SAE 30) units; at 1000 rpm the same top speed leaves 250 rpm more.
    Small-signal model from the command to the phase (:meth:`linear_model`):
    ``κ ω_n² / (s (s² + 2ζω_n s + ω_n²))``; its shape follows (4.39) in the
    0.4-4 Hz band, with (4.39)'s low-frequency pole pair (an identification
    artefact at ``0.19 ± 0.18j``) replaced by the integrator the kinematics
    (4.5) require, and its gain 1.5 times (4.39)'s (see :data:`KAPPA`).
    Phase is measured from the most retarded position; the simulator adds
    sampling and the 1 °CA resolution.

    References
    ----------
    Z. Ren, PhD thesis, §4.5-4.7, eq. (4.38)-(4.43), Tables 4-4, 4-5,
    Fig. 4-10 to 4-14.

    Examples
    --------
    >>> b = EVVTBench()
    >>> b.reset(rng=np.random.default_rng(0), rpm=1500.0, phase=np.array([10.0]))
    >>> b.advance(np.array([4000.0]), 0.0, 0.2, 1500.0)   # far above the cap
    >>> round(float(b.phase()[0]), 1) > 10.0
    True
    """

    n_inputs = 1
    n_outputs = 1

    def __init__(self, *, oil: Oil = "SAE 5W20", top_speed: float | None = None,
                 kappa: float = KAPPA,
                 governor: dict[float, tuple[float, float]] | None = None,
                 phase_range: tuple[float, float] = (0.0, 45.0),
                 motor_speed_range: tuple[float, float] = (-6000.0, 6000.0),
                 fine_step: float = 5e-4) -> None:
        f = "EVVTBench"
        if oil not in OIL_SPEED_CAP_UNITS:
            raise ValueError(f"{f}: oil must be one of {tuple(OIL_SPEED_CAP_UNITS)}, got {oil!r}")
        self.oil: Oil = oil
        self.top_speed = (VISCOSITY_TEST_RPM / 2.0 + RPM_PER_UNIT * OIL_SPEED_CAP_UNITS[oil]
                          if top_speed is None
                          else _finite(top_speed, "top_speed", f, positive=True))
        self.kappa = _finite(kappa, "kappa", f, positive=True)
        gov = GOVERNOR if governor is None else governor
        if not isinstance(gov, dict) or not gov:
            raise ValueError(f"{f}: governor must be a non-empty dict rpm -> (omega_n, zeta)")
        pts = []
        for k, v in gov.items():
            try:
                wn, z = v
            except (TypeError, ValueError):
                raise ValueError(f"{f}: governor values must be (omega_n, zeta), "
                                 f"got {v!r}") from None
            pts.append((_finite(k, "governor rpm", f, positive=True),
                        _finite(wn, "governor omega_n", f, positive=True),
                        _finite(z, "governor zeta", f, positive=True)))
        pts.sort()
        self._gov_rpm = np.array([p[0] for p in pts])
        self._gov_wn = np.array([p[1] for p in pts])
        self._gov_z = np.array([p[2] for p in pts])
        self.phase_range = _pair(phase_range, "phase_range", f)
        lo, hi = _pair(motor_speed_range, "motor_speed_range", f)
        self.input_limits = (np.array([lo]), np.array([hi]))
        self.fine_step = _finite(fine_step, "fine_step", f, positive=True)
        self._d = 0.0
        self._v = 0.0
        self._phi = self.phase_range[0]
        self._par_rpm = -1.0
        self._wn = 0.0
        self._z = 0.0

    def governor_at(self, rpm: float) -> tuple[float, float]:
        """Governor ``(omega_n rad/s, zeta)`` at engine speed ``rpm``."""
        r = float(rpm)
        wn, z = self._governor(r)
        return float(wn), float(z)

    def _governor(self, rpm: Any) -> tuple[Any, Any]:
        """:meth:`governor_at` at a float or at each speed of an array (the same floats)."""
        return (np.interp(rpm, self._gov_rpm, self._gov_wn),
                np.interp(rpm, self._gov_rpm, self._gov_z))

    def linear_model(self, rpm: float) -> control.TransferFunction:
        """Small-signal model at engine speed ``rpm`` (below the speed cap,
        away from the stops): command deviation ``u - rpm/2`` (rpm) to phase
        (°CA), ``κ ω_n² / (s (s² + 2ζω_n s + ω_n²))``, continuous, without
        the cam sampling (which the simulator adds)."""
        _finite(rpm, "rpm", "EVVTBench.linear_model", positive=True)
        wn, z = self.governor_at(rpm)
        return control.tf([self.kappa * wn * wn], [1.0, 2.0 * z * wn, wn * wn, 0.0])

    def reset(self, *, rng: np.random.Generator | None = None, rpm: float,
              phase: NDArray[np.float64] | None = None) -> None:
        """Motor at half engine speed, phase ``phase`` (°CA, clipped to the
        range; default the most retarded position 0)."""
        _finite(rpm, "rpm", "EVVTBench.reset", positive=True)
        lo, hi = self.phase_range
        phi = lo if phase is None else float(np.asarray(phase, dtype=float).reshape(-1)[0])
        if not math.isfinite(phi):
            raise ValueError(f"EVVTBench.reset: phase must be finite, got {phase!r}")
        self._phi = min(max(phi, lo), hi)
        self._d = 0.0
        self._v = 0.0
        self._par_rpm = -1.0

    def advance(self, u: NDArray[np.float64], t0: float, t1: float, rpm: float) -> None:
        """Integrate over ``[t0, t1]`` with the command ``u`` (rpm) held."""
        h_total = float(t1) - float(t0)
        if h_total < 0:
            raise ValueError(f"EVVTBench.advance: t1 must be >= t0, got {t0!r}, {t1!r}")
        if h_total == 0.0:
            return
        rpm = float(rpm)
        if rpm != self._par_rpm:
            self._wn, self._z = self.governor_at(rpm)
            self._par_rpm = rpm
        top = self.top_speed
        c = min(max(float(np.asarray(u, dtype=float).reshape(-1)[0]), -top), top) - 0.5 * rpm
        n = max(1, math.ceil(h_total / self.fine_step - 1e-9))
        h = h_total / n
        lo, hi = self.phase_range
        d, v, phi = evvt_bench_substeps(n, h, c, self._wn * self._wn, 2.0 * self._z * self._wn,
                                        self.kappa, lo, hi, self._d, self._v, self._phi)
        self._d, self._v, self._phi = d, v, phi

    def kernel_state(self, rpm: float) -> dict[str, object]:
        """The bench as the compiled engine of :mod:`vvtlab.simulation` runs it at the
        constant engine speed ``rpm``: the state ``[Φ, d, v]`` (as :meth:`state`) and
        ``[top_speed, omega_n, zeta, kappa, phase low, phase high, fine_step]``."""
        wn, z = self.governor_at(rpm)
        lo, hi = self.phase_range
        return {"x": [self._phi, self._d, self._v],
                "params": [self.top_speed, wn, z, self.kappa, lo, hi, self.fine_step]}

    def kernel_speed_rows(self, rpms: NDArray[np.float64]) -> NDArray[np.float64]:
        """``(n, 1, 7)``: :meth:`kernel_state`'s ``params`` at each speed (the governor
        by speed, as :meth:`governor_at` gives it; the compiled engine of
        :mod:`vvtlab.simulation` at a varying speed)."""
        r = np.asarray(rpms, dtype=float)
        lo, hi = self.phase_range
        wn, z = self._governor(r)
        cols = [self.top_speed, wn, z, self.kappa, lo, hi, self.fine_step]
        return np.stack([np.broadcast_to(np.asarray(c, dtype=float), r.shape)
                         for c in cols], axis=1)[:, None]

    def set_kernel_state(self, x: list[float], rpm: float) -> None:
        """Take back the state after a compiled run at engine speed ``rpm``."""
        self._phi, self._d, self._v = (float(v) for v in x)
        self._wn, self._z = self.governor_at(rpm)
        self._par_rpm = float(rpm)

    def phase(self) -> NDArray[np.float64]:
        """True cam phase, shape (1,), °CA from the most retarded position."""
        return np.array([self._phi])

    def state(self) -> NDArray[np.float64]:
        """``[phase °CA, speed difference rpm, its rate rpm/s]`` (for
        ``simulate(..., record_states=True)``)."""
        return np.array([self._phi, self._d, self._v])

    def speed_difference(self) -> float:
        """Motor speed minus half engine speed, rpm."""
        return self._d

    def speed_difference_units(self) -> float:
        """The same in the thesis's normalized units of Fig. 4-14."""
        return self._d / RPM_PER_UNIT


def _make_evvt_bench(*, rpm: float | None = None, oil: Oil = "SAE 5W20",
                     top_speed: float | None = None) -> EVVTBench:
    """Registry factory; ``rpm`` is accepted and ignored (speed enters at
    ``reset``/``advance``)."""
    del rpm
    return EVVTBench(oil=oil, top_speed=top_speed)

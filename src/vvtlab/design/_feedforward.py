"""EVVT feedforward terms (thesis eq. 4.32-4.33 and 4.38), run once per controller tick."""

from __future__ import annotations

from typing import Any

import control
import numpy as np

from vvtlab._validate import check_positive
from vvtlab.design._discrete import DiscreteController, Method, discretize

__all__ = ["EVVTFeedforward", "HalfSpeedFeedforward"]


def _scalar(value: Any, name: str) -> float:
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.size != 1 or not np.isfinite(arr[0]):
        raise ValueError(f"{name} must be one finite number, got {value!r}")
    return float(arr[0])


class _Ticked:
    """Checks that ``step`` is called once per tick of period ``dt``."""

    dt: float
    _t_last: float | None

    def _check_tick(self, t: float) -> None:
        t = _scalar(t, "t")
        if not np.isfinite(t):
            raise ValueError(f"t must be a finite time in s, got {t}")
        if self._t_last is not None:
            gap = t - self._t_last
            if abs(gap - self.dt) > 1e-6 * max(1.0, self.dt) + 1e-9:
                raise ValueError(f"t: step() must be called once per tick of dt={self.dt} s; "
                                 f"got t={t} after t={self._t_last} (call reset() to restart)")
        self._t_last = t


class EVVTFeedforward(_Ticked):
    r"""EVVT feedforward (4.32)-(4.33): ``u_ff = gain * rdot_f + speed_ratio * rpm``.

    Parameters
    ----------
    tau : float
        Time constant (s) of the filtered derivative ``rdot_f = s/(tau s + 1) ref``.
        The thesis prints 0.05 s (4.33); SPEC §4.2 shows that Table 4-2 is only
        reproduced with 0.002–0.005 s (0.05 makes the feedforward lag a ramp by
        ~50 ms), so vvtlab's default is 0.005 and every table says which it used.
    gain : float
        ``K_FF`` in rpm per (°/s): 1/6 from (4.31) ``Phi = (6/s)(Omega_c - Omega_r)``.
    speed_ratio : float
        Ring-gear (cam pulley) speed per engine speed, 0.5: ``omega_r = rpm/2``.
    dt : float
        Controller tick, s.
    method : {"tustin", "zoh"}
        Discretization of the derivative filter.

    Notes
    -----
    Interface (the simulator's ``Feedforward`` protocol): call ``reset()`` before a
    run, then ``step(t, r, rpm)`` exactly once per tick, ``t`` advancing by ``dt``
    (a skipped or repeated tick raises ``ValueError``). On the first tick after
    ``reset()`` the filter starts in steady state at that reference, so a run that
    starts at a constant reference has ``rdot_f = 0`` (no start-up kick).

    Examples
    --------
    >>> from vvtlab.design import EVVTFeedforward
    >>> ff = EVVTFeedforward()
    >>> ff.reset()
    >>> round(ff.step(0.0, 20.0, 1500.0), 9)
    750.0
    """

    def __init__(self, *, tau: float = 0.005, gain: float = 1.0 / 6.0,
                 speed_ratio: float = 0.5, dt: float = 0.005, method: Method = "tustin") -> None:
        self.tau = check_positive(tau, "EVVTFeedforward: tau")
        self.gain = float(gain)
        self.speed_ratio = float(speed_ratio)
        self.dt = check_positive(dt, "EVVTFeedforward: dt")
        # s/(tau s + 1) = (1/tau)(1 - 1/(tau s + 1)): state x' = (r - x)/tau, out (r - x)/tau
        filt = control.ss([[-1.0 / self.tau]], [[1.0 / self.tau]], [[-1.0 / self.tau]],
                          [[1.0 / self.tau]])
        self._filter = DiscreteController(discretize(filt, self.dt, method=method))
        a, b = self._filter.A, self._filter.B
        self._x_per_r = np.linalg.solve(np.eye(a.shape[0]) - a, b)[:, 0]
        self._t_last: float | None = None

    def reset(self) -> None:
        """Forget the history; the next ``step`` starts the filter in steady state."""
        self._t_last = None

    def linear_form(self) -> tuple[control.StateSpace, np.ndarray]:
        """The term as one discrete system ``[r, rpm] -> u_ff`` and its start state per ``r``.

        ``u_ff = gain (Cf x + Df r) + speed_ratio rpm``, ``x+ = Af x + Bf r``; after
        ``reset()`` the first tick starts from ``x = x_per_r * r`` (steady state), as
        :meth:`step` does.  The FMU export runs this form.
        """
        f = self._filter
        sys = control.ss(f.A, np.hstack([f.B, np.zeros((f.A.shape[0], 1))]),
                         self.gain * f.C, np.array([[self.gain * f.D[0, 0], self.speed_ratio]]),
                         self.dt, inputs=["r", "rpm"], outputs=["u_ff"])
        return sys, self._x_per_r.copy()

    def kernel_state(self) -> dict[str, Any]:
        """The term as the compiled engine of :mod:`vvtlab.simulation` runs it (the same
        arithmetic as :meth:`step`): the filter's matrices, its start state per ``r``,
        ``gain``, ``speed_ratio``, the state now and whether the next tick is the
        first after :meth:`reset`."""
        f = self._filter
        return {"kind": "filtered-derivative", "A": f.A.copy(), "B": f.B[:, 0].copy(),
                "C": f.C[0].copy(), "D": float(f.D[0, 0]), "x_per_r": self._x_per_r.copy(),
                "gain": self.gain, "speed_ratio": self.speed_ratio, "x": f.x.copy(),
                "first": self._t_last is None}

    def set_kernel_state(self, x: Any, t_last: float) -> None:
        """Take back the filter state and the last tick after a compiled run."""
        self._filter.reset(np.asarray(x, dtype=float))
        self._t_last = float(t_last)

    def step(self, t: float, r: Any, rpm: float) -> float:
        """Feedforward command for this tick (rpm units of the EVVT motor)."""
        first = self._t_last is None
        self._check_tick(t)
        rv = _scalar(r, "r")
        if first:
            self._filter.reset(self._x_per_r * rv)
        rdot = float(self._filter.step(rv))
        return self.gain * rdot + self.speed_ratio * _scalar(rpm, "rpm")


class HalfSpeedFeedforward(_Ticked):
    """EVVT bench feedforward (4.38): ``u_ff = speed_ratio * rpm`` (half engine speed).

    Same interface as :class:`EVVTFeedforward` (``reset()``, ``step(t, r, rpm)``).

    Examples
    --------
    >>> from vvtlab.design import HalfSpeedFeedforward
    >>> ff = HalfSpeedFeedforward()
    >>> ff.reset(); ff.step(0.0, 20.0, 1500.0)
    750.0
    """

    def __init__(self, *, speed_ratio: float = 0.5, dt: float = 0.005) -> None:
        self.speed_ratio = float(speed_ratio)
        self.dt = check_positive(dt, "HalfSpeedFeedforward: dt")
        self._t_last: float | None = None

    def reset(self) -> None:
        """Forget the tick history."""
        self._t_last = None

    def linear_form(self) -> tuple[control.StateSpace, np.ndarray]:
        """The term as a static discrete system ``[r, rpm] -> u_ff`` (no state)."""
        sys = control.ss(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)),
                         np.array([[0.0, self.speed_ratio]]), self.dt, inputs=["r", "rpm"],
                         outputs=["u_ff"])
        return sys, np.zeros(0)

    def kernel_state(self) -> dict[str, Any]:
        """The term as the compiled engine of :mod:`vvtlab.simulation` runs it."""
        return {"kind": "speed", "speed_ratio": self.speed_ratio,
                "first": self._t_last is None}

    def set_kernel_state(self, x: Any, t_last: float) -> None:
        """Take back the last tick after a compiled run (no state)."""
        self._t_last = float(t_last)

    def step(self, t: float, r: Any, rpm: float) -> float:
        """Half engine speed for this tick."""
        self._check_tick(t)
        return self.speed_ratio * _scalar(rpm, "rpm")

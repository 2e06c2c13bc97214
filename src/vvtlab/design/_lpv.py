"""LPV family of the hydraulic bench (3.34, Table 3-5) and a gain-scheduled controller."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import control
import numpy as np
import scipy.signal as ss
from numpy.typing import NDArray

from vvtlab._validate import is_discrete
from vvtlab.design._occ import Integrator, OCCDesign, occ

__all__ = [
    "LPV_DENOMINATOR",
    "LPV_GAINS",
    "LPV_NUMERATORS",
    "GainScheduledController",
    "LPVSchedule",
    "lpv_occ_schedule",
    "lpv_plant",
]

Array = NDArray[np.float64]

#: Common poles of (3.34): z^2 - 1.954698 z + 0.955255.
LPV_DENOMINATOR: tuple[float, float, float] = (1.0, -1.954698, 0.955255)
#: Numerators of (3.34) by oil pressure (psi): b1 z + b0 (before the gain K).
LPV_NUMERATORS: MappingProxyType[float, tuple[float, float]] = MappingProxyType({
    45.0: (0.0859049, -0.0608905),
    60.0: (0.0614708, -0.0364564),
})
#: Table 3-5: plant gain K by (oil pressure psi) -> {engine speed rpm: K}.
LPV_GAINS: MappingProxyType[float, Mapping[float, float]] = MappingProxyType({
    45.0: MappingProxyType({900.0: 0.70, 1500.0: 0.72, 1800.0: 0.68}),
    60.0: MappingProxyType({900.0: 0.95, 1500.0: 0.98, 1800.0: 0.93}),
})
_RPMS = (900.0, 1500.0, 1800.0)
_PSIS = (45.0, 60.0)


def _bracket(grid: Sequence[float], v: float) -> tuple[int, int, float]:
    """Indices i, j and weight w with v = (1-w) grid[i] + w grid[j] (clamped)."""
    g = np.asarray(grid, dtype=float)
    if v <= g[0]:
        return 0, 0, 0.0
    if v >= g[-1]:
        return len(g) - 1, len(g) - 1, 0.0
    j = int(np.searchsorted(g, v))
    i = j - 1
    return i, j, float((v - g[i]) / (g[j] - g[i]))


def _check_range(v: float, lo: float, hi: float, name: str, unit: str) -> float:
    v = float(v)
    if not np.isfinite(v):
        raise ValueError(f"{name} must be finite, got {v}")
    if not lo <= v <= hi:
        raise ValueError(f"{name} = {v:g} {unit} is outside the identified range "
                         f"{lo:g}..{hi:g} {unit} (pass extrapolate=True to extend linearly)")
    return v


def lpv_plant(rpm: float, oil_psi: float, *, dt: float = 0.005,
              extrapolate: bool = False) -> control.StateSpace:
    r"""Hydraulic-bench LPV model (3.34) with the gain of Table 3-5, V -> °CA.

    Parameters
    ----------
    rpm : float
        Engine speed, 900–1800 rpm (Table 3-5 has 900, 1500, 1800; linear in between).
    oil_psi : float
        Oil pressure, 45–60 psi; the numerator (zero) and the gain are linear in it.
    dt : float
        Sample period of (3.34) in s. The thesis does not print it; the identified
        models are at the 5 ms input rate (docs/conventions.md), hence the default.
    extrapolate : bool
        Allow operating points outside the table (linear extrapolation).

    Returns
    -------
    control.StateSpace
        Discrete, 2 states, ``D = 0``.

    Notes
    -----
    :math:`G(z) = K(n, p)\,\frac{b_1(p) z + b_0(p)}{z^2 - 1.954698 z + 0.955255}`.
    The common DC gain of the bracket is 44.9 °/V, so the 45 psi gains give ≈31 °/V
    (the nominal (3.27) is a 45 psi model) and the 60 psi gains ≈44 °/V (SPEC §5).
    """
    if extrapolate:
        n, p = float(rpm), float(oil_psi)
        if not (np.isfinite(n) and np.isfinite(p)):
            raise ValueError("rpm and oil_psi must be finite")
    else:
        n = _check_range(rpm, _RPMS[0], _RPMS[-1], "rpm", "rpm")
        p = _check_range(oil_psi, _PSIS[0], _PSIS[-1], "oil_psi", "psi")
    wp = (p - _PSIS[0]) / (_PSIS[1] - _PSIS[0])
    b45, b60 = np.array(LPV_NUMERATORS[45.0]), np.array(LPV_NUMERATORS[60.0])
    num = (1 - wp) * b45 + wp * b60
    gains = {ps: np.array([LPV_GAINS[ps][r] for r in _RPMS]) for ps in _PSIS}
    if extrapolate:
        def k_at(ps: float) -> float:
            g = gains[ps]
            if n < _RPMS[0] or n > _RPMS[-1]:
                i0 = 0 if n < _RPMS[0] else len(_RPMS) - 2
                w = (n - _RPMS[i0]) / (_RPMS[i0 + 1] - _RPMS[i0])
                return float((1 - w) * g[i0] + w * g[i0 + 1])
            return float(np.interp(n, _RPMS, g))
    else:
        def k_at(ps: float) -> float:
            return float(np.interp(n, _RPMS, gains[ps]))
    k = (1 - wp) * k_at(45.0) + wp * k_at(60.0)
    tf = control.tf(k * num, list(LPV_DENOMINATOR), dt)
    sys = control.ss(tf)
    return control.ss(sys.A, sys.B, sys.C, np.zeros((1, 1)), dt)


def _tf_coeffs(k: control.StateSpace) -> tuple[Array, Array]:
    num, den = ss.ss2tf(np.asarray(k.A), np.asarray(k.B), np.asarray(k.C), np.asarray(k.D))
    num = np.atleast_2d(num)[0]
    den = np.asarray(den, dtype=float)
    n = k.nstates
    num = np.concatenate([np.zeros(n + 1 - num.size), num])[-(n + 1):]
    return num / den[0], den / den[0]


def _observable(num: Array, den: Array) -> tuple[Array, Array, Array, Array]:
    n = den.size - 1
    b0 = num[0]
    bp = num[1:] - den[1:] * b0
    A = np.zeros((n, n))
    A[:, 0] = -den[1:]
    A[: n - 1, 1:] = np.eye(n - 1)
    return A, bp.reshape(n, 1), np.eye(1, n), np.array([[b0]])


@dataclass(frozen=True)
class _GridPoint:
    num: Array
    den: Array


class GainScheduledController:
    """Controller interpolated over (engine speed, oil pressure), run at a fixed tick.

    Parameters
    ----------
    rpms, pressures : sequence of float
        Strictly increasing grid axes (rpm, psi).
    controllers : mapping (rpm, psi) -> control.StateSpace
        One discrete SISO ``e -> u`` controller per grid point, all with the same
        ``dt`` and number of states.

    Notes
    -----
    Each grid controller is written as its transfer function
    ``(b0 z^n + ... + bn)/(z^n + a1 z^(n-1) + ... + an)`` and the coefficients are
    interpolated bilinearly in (rpm, psi) (held at the grid edge outside it). The
    running state lives in the observable canonical form of the interpolated
    coefficients, so it stays meaningful when the operating point moves; a pole
    that every grid design shares (the integrator ``z = 1``) is kept exactly, since
    ``den(1) = 0`` is linear in the coefficients. At a grid point the controller
    equals that design. Interface: ``reset()``, ``schedule(rpm, oil_psi)`` (call when
    the operating point changes), ``step(e) -> u`` once per tick; ``at(rpm, oil_psi)``
    gives the frozen LTI controller of an operating point.
    """

    def __init__(self, rpms: Sequence[float], pressures: Sequence[float],
                 controllers: Mapping[tuple[float, float], control.StateSpace]) -> None:
        self.rpms = tuple(float(v) for v in rpms)
        self.pressures = tuple(float(v) for v in pressures)
        for name, axis in (("rpms", self.rpms), ("pressures", self.pressures)):
            if len(axis) < 1 or np.any(np.diff(axis) <= 0):
                raise ValueError(f"{name} must be a non-empty strictly increasing sequence")
        self._grid: dict[tuple[float, float], _GridPoint] = {}
        dt: float | None = None
        order: int | None = None
        for r in self.rpms:
            for p in self.pressures:
                if (r, p) not in controllers:
                    raise ValueError(f"controllers lacks the grid point ({r:g} rpm, {p:g} psi)")
                k = controllers[(r, p)]
                if not isinstance(k, control.StateSpace) or not is_discrete(k):
                    raise TypeError("controllers must be discrete control.StateSpace models")
                if k.ninputs != 1 or k.noutputs != 1:
                    raise ValueError("controllers must be SISO (e -> u)")
                if dt is None:
                    dt, order = float(k.dt), k.nstates
                elif abs(float(k.dt) - dt) > 1e-12 or k.nstates != order:
                    raise ValueError("controllers must share dt and the number of states")
                self._grid[(r, p)] = _GridPoint(*_tf_coeffs(k))
        assert dt is not None and order is not None
        self.dt, self.n_states = dt, order
        self._op: tuple[float, float] = (self.rpms[0], self.pressures[0])
        self._mats = self._matrices(*self._op)
        self.x = np.zeros(order)

    def _coeffs(self, rpm: float, oil_psi: float) -> tuple[Array, Array]:
        i, j, wr = _bracket(self.rpms, float(rpm))
        a, b, wp = _bracket(self.pressures, float(oil_psi))
        num = np.zeros_like(self._grid[(self.rpms[0], self.pressures[0])].num)
        den = np.zeros_like(self._grid[(self.rpms[0], self.pressures[0])].den)
        for ri, w1 in ((i, 1 - wr), (j, wr)):
            for pi, w2 in ((a, 1 - wp), (b, wp)):
                g = self._grid[(self.rpms[ri], self.pressures[pi])]
                num = num + w1 * w2 * g.num
                den = den + w1 * w2 * g.den
        return num, den

    def _matrices(self, rpm: float, oil_psi: float) -> tuple[Array, Array, Array, Array]:
        return _observable(*self._coeffs(rpm, oil_psi))

    def at(self, rpm: float, oil_psi: float) -> control.StateSpace:
        """The interpolated LTI controller at one operating point (discrete)."""
        A, B, C, D = self._matrices(rpm, oil_psi)
        return control.ss(A, B, C, D, self.dt)

    def schedule(self, rpm: float, oil_psi: float) -> None:
        """Move the operating point; the state carries over."""
        if not (np.isfinite(rpm) and np.isfinite(oil_psi)):
            raise ValueError("rpm and oil_psi must be finite")
        op = (float(rpm), float(oil_psi))
        if op != self._op:
            self._op = op
            self._mats = self._matrices(*op)

    def reset(self) -> None:
        """Zero the state (the operating point is kept)."""
        self.x = np.zeros(self.n_states)

    def kernel_state(self) -> dict[str, Any]:
        """The controller at its operating point as the compiled engine of
        :mod:`vvtlab.simulation` runs it (:meth:`step`'s ``u = C x + D e``, then
        ``x+ = A x + B e``)."""
        A, B, C, D = self._mats
        return {"kind": "state-space", "A": A.copy(), "B": B.copy(), "C": C.copy(),
                "D": D.copy(), "x": self.x.copy()}

    def set_kernel_state(self, x: Any) -> None:
        """Take back the state after a compiled run."""
        self.x = np.array(x, dtype=float).reshape(self.n_states)

    def step(self, e: Any) -> float:
        """One tick: error in, command out."""
        ev = float(np.asarray(e, dtype=float).reshape(-1)[0])
        A, B, C, D = self._mats
        u = float((C @ self.x)[0] + D[0, 0] * ev)
        self.x = A @ self.x + B[:, 0] * ev
        return u


@dataclass(frozen=True)
class LPVSchedule:
    """Result of :func:`lpv_occ_schedule`.

    Attributes
    ----------
    controller : GainScheduledController
        The interpolating controller (a running object; ``reset()`` before a run).
    designs : mapping (rpm, psi) -> OCCDesign
        The discrete OCC design at each grid point.
    """

    controller: GainScheduledController
    designs: Mapping[tuple[float, float], OCCDesign]


def lpv_occ_schedule(*, ybar: float, W: Any = 1.0, V: Any = 0.01, R: Any = (1.0, 20.0),
                     integrator: Integrator = "multi-input",
                     rpms: Sequence[float] = _RPMS, pressures: Sequence[float] = _PSIS,
                     dt: float = 0.005, **occ_options: Any) -> LPVSchedule:
    """Discrete OCC designs on the LPV family at each grid point, gain-scheduled.

    Parameters
    ----------
    ybar : float
        Output-variance bound for every grid design (discrete-time variance: the
        noises are white sequences at ``dt``, so values differ from the continuous
        designs' bounds).
    W, V, R, integrator, **occ_options
        Passed to :func:`vvtlab.design.occ` (``R`` as a tuple is a diagonal).
    rpms, pressures : sequence of float
        Grid (default Table 3-5's 900/1500/1800 rpm × 45/60 psi).
    dt : float
        Controller tick and model period, s.

    Returns
    -------
    LPVSchedule
        ``.controller`` (the schedule) and ``.designs`` keyed by (rpm, psi).
    """
    Rm = np.diag(R) if isinstance(R, tuple) else R
    designs: dict[tuple[float, float], OCCDesign] = {}
    for r in rpms:
        for p in pressures:
            designs[(float(r), float(p))] = occ(lpv_plant(r, p, dt=dt), ybar=ybar, W=W, V=V,
                                                R=Rm, integrator=integrator, **occ_options)
    sched = GainScheduledController(rpms, pressures,
                                    {key: d.controller for key, d in designs.items()})
    return LPVSchedule(controller=sched, designs=MappingProxyType(designs))

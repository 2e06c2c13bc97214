"""Baseline controllers: P, PI, PD, PID with a filtered derivative; the thesis's tunings."""

from __future__ import annotations

from types import MappingProxyType

import control
import numpy as np

from vvtlab._thesis_data import BASELINES
from vvtlab._validate import check_choice, check_number

__all__ = ["THESIS_BASELINES", "p_controller", "pd_controller", "pi_controller",
           "pid_controller", "thesis_baseline"]

#: Default derivative-filter time constant, s: one 5 ms controller tick.
DEFAULT_TAU = 0.005


def _gain(value: float, name: str) -> float:
    return check_number(value, f"pid_controller: {name}")


def pid_controller(kp: float = 0.0, ki: float = 0.0, kd: float = 0.0, *,
                   tau: float = DEFAULT_TAU) -> control.StateSpace:
    r"""PID controller ``kp + ki/s + kd s/(tau s + 1)``, ``e -> u``, continuous time.

    Parameters
    ----------
    kp, ki, kd : float
        Proportional (u/°), integral (u/(° s)) and derivative (u s/°) gains.
    tau : float
        Derivative-filter time constant in s (> 0), used only when ``kd != 0``.
        The default 0.005 s (one 5 ms tick) puts the filter corner at 32 Hz, far
        above the VVT loop bandwidths (≈1–3 Hz) and below the 100 Hz Nyquist
        frequency of the tick; its Tustin image has its pole at ``z = 1/3``.

    Returns
    -------
    control.StateSpace
        States: integrator (if ``ki != 0``), derivative filter (if ``kd != 0``).

    Notes
    -----
    ``kd s/(tau s+1) = kd/tau - (kd/tau)/(tau s+1)``, realized with the filter state
    ``xd' = (e - xd)/tau``: ``u = kp e + ki xi + (kd/tau)(e - xd)``. A pure
    derivative is improper and cannot run on a sampled controller; the thesis's
    PD (4.34) is this with a filter it does not state.

    Examples
    --------
    >>> from vvtlab.design import pid_controller
    >>> k = pid_controller(0.2, 0.1)
    >>> k.nstates
    1
    """
    kp, ki, kd = _gain(kp, "kp"), _gain(ki, "ki"), _gain(kd, "kd")
    tau = _gain(tau, "tau")
    if kd != 0.0 and tau <= 0.0:
        raise ValueError(f"tau must be > 0 s for a filtered derivative, got {tau}")
    B: list[float] = []
    C: list[float] = []
    D = kp
    states = []
    if ki != 0.0:
        states.append("xi")
        B.append(1.0)
        C.append(ki)
    if kd != 0.0:
        states.append("xd")
        B.append(1.0 / tau)
        C.append(-kd / tau)
        D += kd / tau
    n = len(states)
    Am = np.zeros((n, n))
    if kd != 0.0:
        Am[n - 1, n - 1] = -1.0 / tau
    return control.ss(Am, np.array(B).reshape(n, 1), np.array(C).reshape(1, n), [[D]], 0,
                      inputs=["e"], outputs=["u"], states=states or None)


def p_controller(kp: float) -> control.StateSpace:
    """Proportional controller ``kp`` (a static gain StateSpace, ``e -> u``)."""
    return pid_controller(kp)


def pi_controller(kp: float, ki: float) -> control.StateSpace:
    """PI controller ``kp + ki/s`` (``e -> u``); e.g. the bench baseline (3.28) 0.2 + 0.1/s."""
    return pid_controller(kp, ki)


def pd_controller(kp: float, kd: float, *, tau: float = DEFAULT_TAU) -> control.StateSpace:
    """PD controller ``kp + kd s/(tau s + 1)`` (``e -> u``); see :func:`pid_controller`."""
    return pid_controller(kp, 0.0, kd, tau=tau)


#: The thesis's baseline tunings as (kp, ki, kd), keyed by equation (vvtlab._thesis_data).
THESIS_BASELINES: MappingProxyType[str, tuple[float, float, float]] = BASELINES


def thesis_baseline(eq: str, *, tau: float = DEFAULT_TAU) -> control.StateSpace:
    """A baseline controller of the thesis by equation number.

    Parameters
    ----------
    eq : {"3.28", "3.36", "4.34-K1", "4.34-K2", "4.40"}
        (3.36) is printed as ``0.07 + 0.01s``, which would be a PD; the text calls it
        a PI, so vvtlab reads it as ``0.07 + 0.01/s`` (SPEC §9).
    tau : float
        Derivative-filter time constant for the PDs of (4.34), s.
    """
    check_choice(eq, "thesis_baseline: eq", sorted(THESIS_BASELINES))
    kp, ki, kd = THESIS_BASELINES[eq]
    return pid_controller(kp, ki, kd, tau=tau)

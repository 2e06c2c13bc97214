"""Exact single-rate closed-loop data for the thesis's chapter-2 experiments.

The loop of thesis Fig. 2-1 at one sample period: ``u = K (r1 - y) + r2``,
``y = G u``, with the plant ``G`` discretized by zero-order hold (the DAC)
and the controller ``K`` by Tustin (as an ECU would run it).  Then
``y = H1 r1 + H2 r2`` (eq. 2.9) with ``H1 = G K (I + G K)^-1`` and
``H2 = G (I + G K)^-1``; both are formed in discrete time and applied by
recursive filtering (noise free, deterministic).
"""

from __future__ import annotations

import control
import numpy as np
import scipy.signal
from numpy.typing import ArrayLike, NDArray

__all__ = ["closed_loop_response", "discrete_loop"]


def _as_discrete(sys: object, dt: float, method: str, name: str) -> control.StateSpace:
    if isinstance(sys, (int, float, np.floating, np.integer)):
        return control.ss([], [], [], [[float(sys)]], dt)
    if not isinstance(sys, (control.StateSpace, control.TransferFunction)):
        raise TypeError(f"{name} must be a number or a control LTI model, got "
                        f"{type(sys).__name__}")
    lti = control.ss(sys)
    if lti.ninputs != 1 or lti.noutputs != 1:
        raise ValueError(f"{name} must be SISO")
    if lti.dt == 0:
        return control.sample_system(lti, dt, method=method)
    if abs(float(lti.dt) - dt) > 1e-12:
        raise ValueError(f"{name} is discrete with dt={lti.dt}, expected {dt}")
    return lti


def discrete_loop(plant: object, controller: object, dt: float
                  ) -> tuple[control.StateSpace, control.StateSpace]:
    """``(H1, H2)`` of eq. (2.9) at sample period ``dt`` (zoh plant, Tustin controller)."""
    Gd = _as_discrete(plant, dt, "zoh", "plant")
    Kd = _as_discrete(controller, dt, "tustin", "controller")
    H1 = control.feedback(control.tf(Gd) * control.tf(Kd), 1)
    H2 = control.feedback(control.tf(Gd), control.tf(Kd))
    return control.ss(H1), control.ss(H2)


def _filter(sys: control.StateSpace, x: NDArray[np.float64]) -> NDArray[np.float64]:
    tf = control.minreal(control.ss2tf(sys), verbose=False)
    b = np.ravel(np.asarray(tf.num[0][0], dtype=float))
    a = np.ravel(np.asarray(tf.den[0][0], dtype=float))
    b = np.concatenate([np.zeros(a.size - b.size), b])  # powers of z^-1, causal
    return np.asarray(scipy.signal.lfilter(b, a, x), dtype=np.float64)


def closed_loop_response(plant: object, controller: object, *, r1: ArrayLike | None = None,
                         r2: ArrayLike | None = None, dt: float = 0.005
                         ) -> NDArray[np.float64]:
    """Output ``y`` of the loop of thesis Fig. 2-1 for excitations ``r1`` and ``r2``.

    Parameters
    ----------
    plant : control LTI (continuous or discrete at ``dt``)
        ``G``; a continuous one is discretized by zero-order hold.
    controller : number or control LTI
        ``K`` (error to command); continuous ones are discretized by Tustin.
        ``0`` gives the open loop.
    r1, r2 : array_like, shape (N,), optional
        Reference and input excitation (at least one).
    dt : float
        Sample period, s.

    Returns
    -------
    ndarray, shape (N,)
    """
    if r1 is None and r2 is None:
        raise ValueError("closed_loop_response: give r1, r2 or both")
    H1, H2 = discrete_loop(plant, controller, dt)
    y: NDArray[np.float64] | None = None
    for sig, H in ((r1, H1), (r2, H2)):
        if sig is None:
            continue
        arr = np.asarray(sig, dtype=np.float64)
        part = _filter(H, arr)
        y = part if y is None else y + part
    assert y is not None
    return y

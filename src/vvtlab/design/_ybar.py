"""A default OCC output-variance bound ``Ȳ`` from the plant itself (:func:`suggest_ybar`).

OCC (thesis §3.3, eq. 3.13–3.18) needs the bound ``Ȳ`` in the output's units
squared, and which bound gives a useful loop depends on the plant's gain and
on the noise model ``W``, ``V``: the example bench's ``Ȳ = 6`` leaves a
unit-gain plant's loop at 6 of 10 °CA (issue 20).  The scale every bound is
measured against is the Kalman-filter error variance, the floor no controller
beats; :func:`suggest_ybar` puts the bound at a fixed multiple of it and
reports, for comparison, the output variance a baseline controller (the P or
PI the loop runs) reaches on the same plant (:func:`baseline_output_covariance`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import control
import numpy as np
import scipy.linalg as sla
from numpy.typing import ArrayLike, NDArray

from vvtlab._validate import check_number
from vvtlab.design._discrete import discretize
from vvtlab.design._errors import DesignError
from vvtlab.design._lqg import filter_gain, resolve_plant
from vvtlab.design._util import as_psd

__all__ = ["YbarSuggestion", "baseline_output_covariance", "suggest_ybar"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class YbarSuggestion:
    """Result of :func:`suggest_ybar`.

    Attributes
    ----------
    ybar : ndarray, shape (ny,)
        The suggested OCC bound, ``factor * floor``.
    floor : ndarray, shape (ny,)
        Kalman-filter error variance ``diag(Cy X Cy^T)``: no controller gets the
        output variance below it (:class:`~vvtlab.design.OCCInfeasibleError`).
    baseline : ndarray or None, shape (ny,)
        Output variances ``diag(Y)`` of the baseline loop (eq. 3.16 with the
        baseline controller), when a baseline was given and stabilizes the plant.
    factor : float
        The ratio ``ybar / floor`` used.
    reason : str
        One line saying where ``ybar`` came from.
    """

    ybar: Array
    floor: Array
    baseline: Array | None
    factor: float
    reason: str


def _controller_ss(controller: Any, plant_dt: float) -> control.StateSpace:
    """The baseline as a state-space model in the plant's time domain (``e -> u``)."""
    if isinstance(controller, int | float | np.integer | np.floating):
        k = control.ss([], [], [], [[float(controller)]], plant_dt)
        return k
    if not isinstance(controller, control.StateSpace | control.TransferFunction):
        raise TypeError("baseline_ybar: controller must be a number or a control.StateSpace"
                        f"/TransferFunction, got {type(controller).__name__}")
    k = control.ss(controller)
    if plant_dt and not k.dt:
        k = discretize(k, plant_dt, method="tustin")
    elif not plant_dt and k.dt:
        raise ValueError("baseline_ybar: controller is discrete but the plant is continuous; "
                         "give the continuous controller")
    elif plant_dt and k.dt and abs(float(k.dt) - plant_dt) > 1e-12 * plant_dt:
        raise ValueError(f"baseline_ybar: controller dt = {k.dt:g} s differs from the "
                         f"plant's {plant_dt:g} s")
    return k


def baseline_output_covariance(plant: control.StateSpace, controller: Any, *, W: ArrayLike,
                               V: ArrayLike, Dp: ArrayLike | None = None,
                               Cy: ArrayLike | None = None,
                               M: ArrayLike | None = None) -> Array:
    r"""Steady-state output covariance ``Y`` of ``plant`` in a loop with ``controller``.

    The noise model is OCC's (thesis eq. 3.13): ``x' = A x + B u + Dp w``,
    ``y = Cy x``, ``z = M x + v`` with white ``w`` (intensity ``W``) and ``v``
    (``V``); the controller ``xc' = Ac xc + Bc e``, ``u = Cc xc + Dc e`` sees
    ``e = -z`` (regulation, the loop convention ``e = r - z``).  Then

    .. math::

        A_{cl} = \begin{bmatrix} A - B D_c M & B C_c \\ -B_c M & A_c \end{bmatrix},\quad
        B_{cl} = \begin{bmatrix} D_p & -B D_c \\ 0 & -B_c \end{bmatrix}

    and ``Y = Cy P Cy^T`` with ``P`` from the Lyapunov equation (3.16) of
    ``(A_cl, B_cl diag(W, V) B_cl^T)``, continuous or discrete as the plant.

    Parameters
    ----------
    plant : control.StateSpace
        Continuous or discrete, ``D = 0``.
    controller : number, control.StateSpace or TransferFunction
        ``e -> u``; a continuous controller of a discrete plant is discretized by
        Tustin at the plant's ``dt``.  A feedthrough (the ``kp`` of a PI) is allowed.
    W, V, Dp, Cy, M
        As for :func:`vvtlab.design.occ` (defaults ``B``, ``C``, ``C``).

    Returns
    -------
    ndarray, shape (ny, ny)

    Raises
    ------
    DesignError
        If the controller does not stabilize the plant (no steady state).

    Examples
    --------
    >>> import control
    >>> from vvtlab.design import baseline_output_covariance, p_controller
    >>> G = control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    >>> Y = baseline_output_covariance(G, p_controller(1.0), W=1.0, V=0.0)
    >>> round(float(Y[0, 0]), 6)  # x' = -2 x + w: variance 1/4
    0.25
    """
    A, B, Dpm, Cym, Mm, discrete, dt = resolve_plant(plant, Dp, Cy, M)
    Wm = as_psd(W, Dpm.shape[1], "W", definite=False)
    Vm = as_psd(V, Mm.shape[0], "V", definite=False)
    k = _controller_ss(controller, dt)
    Ac, Bc, Cc, Dc = (np.asarray(getattr(k, name), dtype=float) for name in "ABCD")
    nm, nu = Mm.shape[0], B.shape[1]
    if Dc.shape != (nu, nm):
        raise ValueError(f"baseline_output_covariance: controller must map {nm} "
                         f"measurement(s) to {nu} input(s), got {Dc.shape[1]} -> {Dc.shape[0]}")
    n, nc = A.shape[0], Ac.shape[0]
    Acl = np.block([[A - B @ Dc @ Mm, B @ Cc.reshape(nu, nc)],
                    [-Bc.reshape(nc, nm) @ Mm, Ac.reshape(nc, nc)]])
    Bcl = np.block([[Dpm, -B @ Dc], [np.zeros((nc, Dpm.shape[1])), -Bc.reshape(nc, nm)]])
    eig = np.linalg.eigvals(Acl) if Acl.size else np.zeros(0)
    stable = bool(np.all(np.abs(eig) < 1.0)) if discrete else bool(np.all(eig.real < 0.0))
    if not stable:
        raise DesignError("baseline_output_covariance: the controller does not stabilize "
                          "the plant (closed-loop poles "
                          f"{', '.join(f'{p:.3g}' for p in eig[:4])}); no steady-state "
                          "output variance")
    S = Bcl @ sla.block_diag(Wm, Vm) @ Bcl.T
    P = (sla.solve_discrete_lyapunov(Acl, S, method="bilinear") if discrete
         else sla.solve_continuous_lyapunov(Acl, -S))
    Y = Cym @ P[:n, :n] @ Cym.T
    return np.asarray(0.5 * (Y + Y.T), dtype=float)


def suggest_ybar(plant: control.StateSpace, *, W: ArrayLike, V: ArrayLike,
                 Dp: ArrayLike | None = None, Cy: ArrayLike | None = None,
                 M: ArrayLike | None = None, factor: float = 2.0,
                 baseline: Any = None) -> YbarSuggestion:
    """A default OCC bound ``Ȳ = factor * floor`` for ``plant`` under the noise model ``W``, ``V``.

    ``floor`` is the Kalman-filter error variance ``diag(Cy X Cy^T)`` of the
    plant (the lower bound :func:`vvtlab.design.occ` checks): the bound
    scales with the plant's gain and with ``W`` and ``V``, as every feasible
    bound does.  ``factor = 2`` (default) is where OCC's cheapest controller
    still tracks a 10 °CA step into the ±1 °CA band within 3 s on the two
    identified plants the workbench meets first (tests/test_app_first_contact.py):

    * the example HIL record (thesis eq. 3.25 in a P loop): floor 2.69, so
      Ȳ = 5.37, close to the 6 tuned by hand for it; the virtual bench settles;
    * a unit-gain plant ``1/(0.05 s + 1)`` in a P loop: floor 1.81, Ȳ = 3.62
      (final error -0.6 °CA), where the example's 6 ends 2 °CA short.

    Looser bounds give slower loops (2.5× the floor leaves the unit-gain loop
    unsettled after 3 s); on the example record, bounds up to 1.5× its floor
    make the output weight grow without limit (multi-input integrator).  The
    output variance of a ``baseline`` controller is reported for comparison,
    not used: the P/PI loops above reach about 3.7× the floor, and OCC at
    that bound ends 2.5 °CA short of the step (its cheapest controller is
    slower than the baseline).

    Parameters
    ----------
    plant : control.StateSpace
        Continuous or discrete, ``D = 0``.
    W, V, Dp, Cy, M
        As for :func:`vvtlab.design.occ` (defaults ``B``, ``C``, ``C``).
    factor : float, optional
        Ratio of the bound to the floor, > 1.
    baseline : number, control.StateSpace or TransferFunction, optional
        A controller ``e -> u`` whose output variance is reported beside.

    Returns
    -------
    YbarSuggestion

    Raises
    ------
    RiccatiError
        The filter Riccati equation has no stabilizing solution.

    Examples
    --------
    >>> import control
    >>> from vvtlab.design import pi_controller, suggest_ybar
    >>> G = control.ss([[-20.0]], [[20.0]], [[1.0]], [[0.0]])  # 1/(0.05 s + 1)
    >>> s = suggest_ybar(G, W=1.0, V=0.01, baseline=pi_controller(0.5, 10.0))
    >>> bool(abs(s.ybar[0] - 2 * s.floor[0]) < 1e-12), bool(s.baseline[0] > s.ybar[0])
    (True, True)
    """
    factor = check_number(factor, "suggest_ybar: factor", lo=1.0, lo_open=True,
                          what="a ratio above 1")
    A, _B, Dpm, Cym, Mm, discrete, _dt = resolve_plant(plant, Dp, Cy, M)
    X, _F = filter_gain(A, Dpm, Mm, as_psd(W, Dpm.shape[1], "W", definite=False),
                        as_psd(V, Mm.shape[0], "V", definite=True), discrete=discrete)
    floor = np.diag(Cym @ X @ Cym.T).astype(float)
    ybar = factor * floor
    base = None
    compared = ""
    if baseline is not None:
        try:
            base = np.diag(baseline_output_covariance(plant, baseline, W=W, V=V, Dp=Dp,
                                                      Cy=Cy, M=M)).astype(float)
            compared = (f"; the baseline controller reaches "
                        f"{', '.join(f'{v:.4g}' for v in base)}")
        except DesignError:
            compared = "; the baseline controller does not stabilize this model"
    reason = (f"Ȳ = {', '.join(f'{v:.4g}' for v in ybar)}: {factor:g} × the Kalman-filter "
              f"floor {', '.join(f'{v:.4g}' for v in floor)} of this model (the output "
              f"variance no controller beats with these W, V){compared}")
    return YbarSuggestion(ybar=ybar, floor=floor, baseline=base, factor=factor, reason=reason)

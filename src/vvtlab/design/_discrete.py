"""Discretization of controllers and a stepping object for the 5 ms tick."""

from __future__ import annotations

from typing import Any, Literal, get_args

import control
import numpy as np
import scipy.signal as ss
from numpy.typing import ArrayLike, NDArray

from vvtlab._validate import check_choice, check_positive, is_discrete
from vvtlab.design._util import plant_matrices

__all__ = ["DiscreteController", "Method", "discretize"]

Method = Literal["tustin", "zoh"]
_METHODS: tuple[str, ...] = get_args(Method)


def discretize(controller: control.StateSpace | control.TransferFunction, dt: float = 0.005,
               *, method: Method = "tustin",
               prewarp_frequency: float | None = None) -> control.StateSpace:
    r"""A continuous controller as a state-space difference equation at period ``dt``.

    Parameters
    ----------
    controller : control.StateSpace or control.TransferFunction
        Continuous (``dt = 0``) LTI model; a discrete one with the same ``dt`` is
        returned unchanged (as a StateSpace).
    dt : float
        Sample period in s (the 5 ms controller tick by default).
    method : {"tustin", "zoh"}
        Bilinear transform (``s = 2/T (z-1)/(z+1)``, optionally prewarped at
        ``prewarp_frequency``) or zero-order hold on the input.
    prewarp_frequency : float, optional
        rad/s, Tustin only: match the frequency response exactly there.

    Returns
    -------
    control.StateSpace
        ``x[k+1] = Ad x[k] + Bd e[k]``, ``u[k] = Cd x[k] + Dd e[k]``, ``dt`` set.

    Raises
    ------
    ValueError
        Non-positive ``dt``, unknown ``method``, a discrete input with another period.

    Notes
    -----
    Tustin (scipy ``cont2discrete``, ``gbt`` with alpha 1/2):
    :math:`A_d = (I - \tfrac{T}{2}A)^{-1}(I + \tfrac{T}{2}A)`,
    :math:`B_d = (I - \tfrac{T}{2}A)^{-1}BT`,
    :math:`C_d = C(I - \tfrac{T}{2}A)^{-1}`, :math:`D_d = D + \tfrac{T}{2}C_d B`
    (scipy's scaling of B and C; the transfer function is the bilinear image).
    ZOH: :math:`A_d = e^{AT}`, :math:`B_d = \int_0^T e^{A\tau}d\tau B`.

    Examples
    --------
    >>> import control
    >>> from vvtlab.design import discretize
    >>> kd = discretize(control.tf([0.2, 0.1], [1, 0]), 0.005)
    >>> kd.dt
    0.005
    """
    check_choice(method, "discretize: method", _METHODS)
    dt = check_positive(dt, "discretize: dt", what="a positive sample period in s")
    A, B, C, D = plant_matrices(controller, "controller", allow_static=True)
    sys = controller if isinstance(controller, control.StateSpace) else control.ss(controller)
    if A.shape[0] == 0 and not is_discrete(sys):  # static gain: same at any rate
        return control.StateSpace(A, B, C, D, dt, inputs=list(sys.input_labels),
                                  outputs=list(sys.output_labels))
    if is_discrete(sys):
        if abs(float(sys.dt) - dt) > 1e-12 * dt:
            raise ValueError(f"controller is already discrete with dt={sys.dt}, cannot "
                             f"re-discretize at dt={dt}; start from the continuous design")
        return sys
    if prewarp_frequency is not None:
        if method != "tustin":
            raise ValueError("prewarp_frequency applies to method='tustin' only")
        w = float(prewarp_frequency)
        if not (w > 0 and w * dt < np.pi):
            raise ValueError(f"prewarp_frequency must be in (0, pi/dt) rad/s, got {w}")
        # Prewarped bilinear: s = w / tan(w T / 2) (z - 1)/(z + 1), i.e. Tustin at T'.
        teff = 2.0 * np.tan(w * dt / 2.0) / w
        Ad, Bd, Cd, Dd, _ = ss.cont2discrete((A, B, C, D), teff, method="bilinear")
    else:
        Ad, Bd, Cd, Dd, _ = ss.cont2discrete((A, B, C, D), dt,
                                             method="bilinear" if method == "tustin" else "zoh")
    return control.ss(Ad, Bd, Cd, Dd, dt, inputs=list(sys.input_labels),
                      outputs=list(sys.output_labels), states=list(sys.state_labels))


class DiscreteController:
    """Run a discrete state-space controller one tick at a time.

    Parameters
    ----------
    model : control.StateSpace
        Discrete (``dt > 0``) ``e -> u`` controller.

    Notes
    -----
    ``step(e)`` returns ``u[k] = C x[k] + D e[k]`` and then updates
    ``x[k+1] = A x[k] + B e[k]`` — the same order as the exported C code
    (:func:`vvtlab.design.export_c`) and as ``control.forced_response``.
    ``reset()`` returns to ``x = 0``. This satisfies the simulator's
    ``Controller`` protocol (``reset()``, ``step(e) -> u``).

    Examples
    --------
    >>> import control
    >>> from vvtlab.design import DiscreteController, discretize
    >>> k = DiscreteController(discretize(control.tf([0.2, 0.1], [1, 0]), 0.005))
    >>> round(k.step(1.0), 6)
    0.20025
    """

    def __init__(self, model: control.StateSpace) -> None:
        if not isinstance(model, control.StateSpace) or not is_discrete(model):
            raise TypeError("model must be a discrete control.StateSpace (dt > 0); use "
                            "discretize() first")
        A, B, C, D = plant_matrices(model, "model", allow_static=True)
        self.A, self.B, self.C, self.D = A, B, C, D
        self.dt = float(model.dt)
        self.n_states, self.n_inputs, self.n_outputs = A.shape[0], D.shape[1], D.shape[0]
        self.x = np.zeros(self.n_states)

    def reset(self, x0: ArrayLike | None = None) -> None:
        """Set the state to ``x0`` (default zeros)."""
        if x0 is None:
            self.x = np.zeros(self.n_states)
            return
        x = np.asarray(x0, dtype=float).ravel()
        if x.shape != (self.n_states,):
            raise ValueError(f"x0 must have {self.n_states} entries, got {x.shape}")
        self.x = x.copy()

    def kernel_state(self) -> dict[str, Any]:
        """The controller as the compiled engine of :mod:`vvtlab.simulation` runs it
        (:meth:`step`'s ``u = C x + D e``, then ``x+ = A x + B e``)."""
        return {"kind": "state-space", "A": self.A.copy(), "B": self.B.copy(),
                "C": self.C.copy(), "D": self.D.copy(), "x": self.x.copy()}

    def set_kernel_state(self, x: Any) -> None:
        """Take back the state after a compiled run."""
        self.x = np.array(x, dtype=float).reshape(self.n_states)

    def step(self, e: Any) -> Any:
        """One tick: error ``e`` (scalar or ``(p,)``) in, command out (same rank)."""
        ev = np.atleast_1d(np.asarray(e, dtype=float)).ravel()
        if ev.shape != (self.n_inputs,):
            raise ValueError(f"e must have {self.n_inputs} entries, got shape {ev.shape}")
        u = self.C @ self.x + self.D @ ev
        self.x = self.A @ self.x + self.B @ ev
        if np.ndim(e) == 0 and self.n_outputs == 1:
            return float(u[0])
        return u

    def run(self, e: ArrayLike) -> NDArray[np.float64]:
        """Step through a sequence ``(N,)`` or ``(N, p)`` from the current state."""
        arr = np.asarray(e, dtype=float)
        seq = arr.reshape(-1, 1) if arr.ndim == 1 else arr
        out = np.array([np.atleast_1d(self.step(row)) for row in seq])
        out = out.reshape(len(seq), self.n_outputs)
        return out[:, 0] if arr.ndim == 1 and self.n_outputs == 1 else out

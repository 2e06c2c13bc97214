"""Controller and feedforward protocols, and the LTI-controller adapter."""

from __future__ import annotations

from collections.abc import Callable
from numbers import Real
from typing import Any, Protocol, runtime_checkable

import control
import numpy as np
from numpy.typing import NDArray

from vvtlab._kernels import affine_kernel, dot_kernel, fused_step_factory
from vvtlab._validate import MAX_MAGNITUDE, check_magnitude, check_number, real_array

__all__ = ["Controller", "Feedforward", "LinearController", "as_controller"]


@runtime_checkable
class Controller(Protocol):
    """A discrete controller run once per controller tick.

    ``step`` receives the tracking error ``e = r - y_measured`` (shape
    ``(p,)``, °CA) at the tick and returns the command ``u`` (shape ``(m,)``
    or a scalar for one channel) applied (after saturation) until the next
    tick.  Sign: negative feedback, ``e = r - y`` (docs/conventions.md).
    """

    def reset(self) -> None:
        """Return to the initial (zero) state before a run."""
        ...

    def step(self, e: NDArray[np.float64]) -> Any:
        """One tick: error in, command out."""
        ...


@runtime_checkable
class Feedforward(Protocol):
    """A feedforward term added to the controller output each tick.

    ``step(t, r, rpm)`` receives the tick time (s), the reference at the tick
    (float for one channel, ``(p,)`` array otherwise) and the engine speed
    (rpm), and returns ``u_ff`` (scalar or ``(m,)``), e.g. the EVVT
    feedforward (4.32)-(4.33).
    """

    def reset(self) -> None:
        ...

    def step(self, t: float, r: Any, rpm: float) -> Any:
        ...


class LinearController:
    """Discrete state-space controller ``x+ = A x + B e``, ``u = C x + D e``.

    Parameters
    ----------
    A, B, C, D : ndarray
        Discrete-time matrices at the controller tick (``B`` is ``(n, p)``,
        ``D`` is ``(m, p)``).

    Notes
    -----
    The output uses the current error (``D`` feedthrough) and the state
    before the update, so ``step`` reproduces
    ``control.forced_response`` of the same discrete system sample by sample.
    """

    def __init__(self, A: NDArray[np.float64], B: NDArray[np.float64],
                 C: NDArray[np.float64], D: NDArray[np.float64]) -> None:
        self.D = np.atleast_2d(np.asarray(D, dtype=float))
        m, p = self.D.shape
        a = np.asarray(A, dtype=float)
        ns = int(a.shape[0]) if a.ndim == 2 else int(a.size > 0)
        self.A = a.reshape(ns, ns)
        self.B = np.asarray(B, dtype=float).reshape(ns, p)
        self.C = np.asarray(C, dtype=float).reshape(m, ns)
        self.n_states = self.A.shape[0]
        self.n_inputs = self.B.shape[1]   # error channels
        self.n_outputs = self.D.shape[0]  # command channels
        self.x = np.zeros(self.n_states)
        # single-channel controllers of modest order also run on Python floats
        self.scalar = self.n_inputs == 1 and self.n_outputs == 1 and self.n_states <= 12
        self._a = [[float(v) for v in row] for row in self.A]
        self._b = [float(v) for v in self.B[:, 0]] if self.scalar else []
        self._c = [float(v) for v in self.C[0]] if self.scalar else []
        self._d = float(self.D[0, 0]) if self.scalar else 0.0
        self._xs: list[float] = [0.0] * self.n_states
        # [u; x+] = [[C, D], [A, B]] [x; e]: one product per tick
        self._M = np.block([[self.C, self.D], [self.A, self.B]])
        if self.scalar:
            self._af = (tuple(float(v) for v in self.A.ravel()), tuple(self._b))
            self._am, self._ag = self._af
            self._cd = (tuple(self._c), (self._d,))
            self._kernel = affine_kernel(self.n_states)
            self._dot = dot_kernel(self.n_states)

    def reset(self) -> None:
        self.x = np.zeros(self.n_states)
        self._xs = [0.0] * self.n_states

    def step_scalar(self, e: float) -> float:
        """``step`` for a single-channel controller on floats (same arithmetic)."""
        xs = self._xs
        u: float = self._dot(self._cd, xs, e)
        self._xs = self._kernel(self._am, self._ag, xs, e)
        return u

    def scalar_stepper(self) -> Callable[[float], float]:
        """:meth:`step_scalar` as one generated closure with the coefficients bound as
        locals (the simulator's tick loop): the same products and sums in the same
        order, so the same floats; the state stays on the controller, so
        :meth:`reset` still applies."""
        if self.n_states == 0:
            d = self._d
            return lambda e: d * e
        return fused_step_factory(self.n_states)(self, *self._c, self._d,
                                             *self._am, *self._ag)

    def step(self, e: NDArray[np.float64]) -> NDArray[np.float64]:
        if self.scalar:
            return np.array([self.step_scalar(float(np.asarray(e).reshape(-1)[0]))])
        out = self._M @ np.concatenate((self.x, e))
        self.x = out[self.n_outputs:]
        u: NDArray[np.float64] = out[: self.n_outputs]
        return u


def as_controller(controller: Any, dt: float) -> tuple[Controller, str]:
    """Adapt ``controller`` to the :class:`Controller` protocol at tick ``dt``.

    Parameters
    ----------
    controller : control.StateSpace, control.TransferFunction, float, ndarray,
        or an object with ``reset()`` and ``step(e)``
        A discrete LTI controller must have ``dt`` equal to the tick (or
        ``dt=True``, taken as the tick); a continuous one is discretized by
        Tustin (bilinear) at ``dt`` with ``control.sample_system``; a number
        or ``(m, p)`` array is a static gain.
    dt : float
        Controller tick, s.

    Returns
    -------
    controller : Controller
    description : str
        How it was adapted (``"discrete"``, ``"tustin"``, ``"gain"``, ``"object"``).

    Raises
    ------
    ValueError
        Discrete controller at a different sample period.
    TypeError
        Anything else.
    """
    if isinstance(controller, control.StateSpace | control.TransferFunction):
        kdt = controller.dt
        how = "discrete"
        if kdt is None or kdt == 0:
            controller = control.sample_system(controller, dt, method="tustin")
            how = "tustin"
        elif kdt is not True and abs(float(kdt) - dt) > 1e-12 * max(dt, 1.0):
            raise ValueError(f"simulate: controller is discrete at dt={kdt} s but the "
                             f"controller tick is dt={dt} s; resample it first")
        ss = control.ss(controller)
        mats = [real_array(x, f"simulate: controller matrix {k}")
                for k, x in zip("ABCD", (ss.A, ss.B, ss.C, ss.D), strict=True)]
        if not all(np.all(np.isfinite(x)) for x in mats):
            raise ValueError("simulate: the controller's matrices contain NaN or Inf")
        for label, x in zip("ABCD", mats, strict=True):
            check_magnitude(x, f"simulate: controller matrix {label}", what="entries")
        return LinearController(*mats), how
    if isinstance(controller, Real) and not isinstance(controller, bool):
        k = check_number(controller, "simulate: controller gain", lo=-MAX_MAGNITUDE,
                         hi=MAX_MAGNITUDE)  # beyond, the loop's products overflow
        return LinearController(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)),
                                np.array([[k]])), "gain"
    if isinstance(controller, np.ndarray | list | tuple):
        K = np.atleast_2d(real_array(controller, "simulate: controller gain"))
        if not np.all(np.isfinite(K)):
            raise ValueError("simulate: controller gain contains NaN or Inf")
        check_magnitude(K, "simulate: controller gain", what="gains")
        if K.ndim != 2:
            raise TypeError("simulate: a gain controller must be a number or an (m, p) "
                            f"array, got shape {np.shape(controller)}")
        m, p = K.shape
        return LinearController(np.zeros((0, 0)), np.zeros((0, p)), np.zeros((m, 0)),
                                K), "gain"
    if callable(getattr(controller, "step", None)) and callable(
            getattr(controller, "reset", None)):
        return controller, "object"
    raise TypeError("simulate: controller must be a control.StateSpace/TransferFunction, "
                    "a gain, an object with reset() and step(e), or None (open loop); "
                    f"got {type(controller).__name__}")

"""Closed-loop to open-loop conversion (thesis eq. 2.9-2.12, 3.1-3.2)."""

from __future__ import annotations

from numbers import Real
from typing import Literal

import control
import numpy as np
from numpy.typing import NDArray

from vvtlab._validate import is_discrete

__all__ = ["controller_statespace", "open_loop_from_closed_loop"]

Setup = Literal["general", "controller", "compensator"]


def controller_statespace(controller: object, *, dt: float | None, n_in: int, n_out: int,
                          method: Literal["tustin", "zoh"] = "tustin") -> control.StateSpace:
    """A controller as a ``control.StateSpace`` at the wanted time base.

    (Formerly ``vvtlab.identification.as_controller``, a deprecated alias now:
    ``vvtlab.simulation.as_controller`` is another function, returning the
    simulator's ``(Controller, description)`` pair.)

    Parameters
    ----------
    controller : float, array_like, control.StateSpace or control.TransferFunction
        A gain (P controller, scalar or ``(n_out, n_in)`` matrix) or any proper
        LTI controller mapping the error ``e = r - y`` to ``u``.
    dt : float or None
        Wanted sample period (s), or ``None`` for continuous time.
    n_in, n_out : int
        Expected numbers of controller inputs (errors) and outputs (commands).
    method : {"tustin", "zoh"}, optional
        Discretization of a continuous controller (Tustin by default: the usual
        way a PI/lead controller is implemented at 5 ms; it keeps an integrator
        at ``z = 1``).  A discrete controller going to continuous time is
        converted with the matching inverse map.

    Raises
    ------
    TypeError, ValueError
        Wrong type, improper transfer function, wrong shape, or a discrete
        controller whose ``dt`` differs from ``dt``.
    """
    from vvtlab.identification._lti import d2c

    if isinstance(controller, (Real, np.ndarray, list, tuple)) and not isinstance(
            controller, bool):
        Kg = np.atleast_2d(np.asarray(controller, dtype=float))
        if Kg.shape == (1, 1) and (n_in, n_out) != (1, 1):
            Kg = Kg[0, 0] * np.eye(n_out, n_in)
        if Kg.shape != (n_out, n_in):
            raise ValueError(f"controller: gain must have shape ({n_out}, {n_in}), got "
                             f"{Kg.shape}")
        if not np.all(np.isfinite(Kg)):
            raise ValueError("controller: gain contains NaN or Inf")
        return control.StateSpace(np.zeros((0, 0)), np.zeros((0, n_in)),
                                  np.zeros((n_out, 0)), Kg, 0 if dt is None else float(dt))
    if isinstance(controller, control.TransferFunction):
        for i in range(controller.noutputs):
            for j in range(controller.ninputs):
                num = np.trim_zeros(np.atleast_1d(controller.num[i][j]), "f")
                den = np.trim_zeros(np.atleast_1d(controller.den[i][j]), "f")
                if num.size > den.size:
                    raise ValueError("controller: transfer function is improper (numerator "
                                     "degree above denominator); add a derivative filter")
        K = control.tf2ss(controller)
    elif isinstance(controller, control.StateSpace):
        K = controller
    else:
        raise TypeError("controller must be a gain, control.StateSpace or "
                        f"control.TransferFunction, got {type(controller).__name__}")
    if K.dt is True:
        raise ValueError("controller: discrete controller without a sample period (dt=True); "
                         "give it dt in s")
    if (K.ninputs, K.noutputs) != (n_in, n_out):
        raise ValueError(f"controller must map {n_in} error(s) to {n_out} command(s), got "
                         f"{K.ninputs} input(s) and {K.noutputs} output(s)")
    if dt is None:
        if is_discrete(K):
            return d2c(K, method=method)
        return K
    if is_discrete(K):
        if not np.isclose(float(K.dt), float(dt), rtol=1e-9, atol=0.0):
            raise ValueError(f"controller: discrete controller has dt={K.dt} s but the data "
                             f"has dt={dt} s")
        return K
    if K.nstates == 0:
        return control.StateSpace(K.A, K.B, K.C, K.D, float(dt))
    return control.sample_system(K, float(dt), method=method)


def _check_inv(E: NDArray[np.float64], what: str, scale: float = 1.0) -> NDArray[np.float64]:
    """Inverse of a feedthrough matrix; clear error when it is (nearly) singular."""
    if E.size == 0:
        return E
    smin = float(np.linalg.svd(E, compute_uv=False)[-1])
    if smin <= 1e-9 * max(1.0, scale):
        raise ValueError(f"{what} is singular at high frequency (its feedthrough matrix has "
                         f"smallest singular value {smin:.3g}); the closed-loop-to-open-loop "
                         "formula does not exist for this controller and data")
    return np.asarray(np.linalg.inv(E), dtype=float)


def open_loop_from_closed_loop(H: control.StateSpace, setup: Setup,
                               controller: control.StateSpace | None = None, *,
                               n_r1: int | None = None) -> control.StateSpace:
    """Open-loop plant ``G`` from an identified closed-loop model ``H``.

    Parameters
    ----------
    H : control.StateSpace
        Identified closed-loop model (continuous or discrete).  ``"general"``:
        ``[H1 H2]`` with the ``n_r1`` reference inputs first; ``"controller"``:
        ``H1`` (reference to output); ``"compensator"``: ``H2`` (input
        excitation to output).
    setup : {"general", "controller", "compensator"}
        Which formula (thesis §2.3).
    controller : control.StateSpace, optional
        The loop's controller ``K`` (error to command), on ``H``'s time base;
        required except for ``"general"``.
    n_r1 : int, optional
        Number of reference inputs in ``H`` (general setup; default = outputs).

    Returns
    -------
    control.StateSpace
        ``G`` (not reduced: near-cancelling pairs are still in it).

    Raises
    ------
    ValueError
        When ``I - H1``, ``K`` or ``I - K H2`` is not invertible.

    Notes
    -----
    With negative feedback ``u = K (r1 - y) + r2``:
    ``H1 = G K (I + G K)^-1``, ``H2 = (I + G K)^-1 G``.

    - general (2.10): ``G = (I - H1)^-1 H2`` — for SISO the thesis's
      ``H2 (I - H1)^-1``; written with the inverse on the left it also holds
      for non-square MIMO plants.  Since ``H1`` and ``H2`` share the states of
      one joint realization, ``G`` is realized with the same ``n`` states by
      closing ``r1 = y``.
    - controller (2.11 / 3.2): ``G = H1 (I - H1)^-1 K^-1`` (``K`` biproper).
    - compensator (2.12): ``G = H2 (I - K H2)^-1``.
    """
    A, B, C, D = (np.asarray(x, dtype=float) for x in (H.A, H.B, H.C, H.D))
    p = C.shape[0]
    dt = H.dt
    if setup == "general":
        r1 = p if n_r1 is None else int(n_r1)
        if B.shape[1] <= r1:
            raise ValueError("general setup needs both excitations r1 and r2 as inputs of H")
        B1, B2 = B[:, :r1], B[:, r1:]
        D1, D2 = D[:, :r1], D[:, r1:]
        if r1 != p:
            raise ValueError(f"general setup: r1 must have one channel per output ({p}), "
                             f"got {r1}")
        Ei = _check_inv(np.eye(p) - D1, "I - H1", float(np.linalg.norm(D1)))
        Ag = A + B1 @ Ei @ C
        Bg = B2 + B1 @ Ei @ D2
        Cg = Ei @ C
        Dg = Ei @ D2
        return control.StateSpace(Ag, Bg, Cg, Dg, dt)
    if controller is None:
        raise ValueError(f"controller is required for the {setup!r} setup")
    K = controller
    if setup == "controller":
        if B.shape[1] != p:
            raise ValueError("controller setup: H1 must be square (reference per output)")
        Ei = _check_inv(np.eye(p) - D, "I - H1", float(np.linalg.norm(D)))
        # F = H1 (I - H1)^-1
        F = control.StateSpace(A + B @ Ei @ C, B @ Ei, Ei @ C, D @ Ei, dt)
        Ak, Bk, Ck, Dk = (np.asarray(x, dtype=float) for x in (K.A, K.B, K.C, K.D))
        if Dk.shape[0] != Dk.shape[1]:
            raise ValueError("controller setup: K must be square to be inverted")
        if Dk.size == 0 or np.linalg.cond(Dk) > 1e12:
            raise ValueError("controller: K is not invertible (zero gain or strictly "
                             "proper controller); the controller setup (2.11) needs a "
                             "biproper K — use the compensator or general setup")
        Dki = np.linalg.inv(Dk)
        Kinv = control.StateSpace(Ak - Bk @ Dki @ Ck, Bk @ Dki, -Dki @ Ck, Dki, dt)
        return _series(Kinv, F)
    if setup == "compensator":
        Ak, Bk, Ck, Dk = (np.asarray(x, dtype=float) for x in (K.A, K.B, K.C, K.D))
        m = B.shape[1]
        _check_inv(np.eye(m) - Dk @ D, "I - K H2", float(np.linalg.norm(Dk @ D)))
        return _feedback_pos(H, K)
    raise ValueError(f"setup must be one of 'general', 'controller', 'compensator', got "
                     f"{setup!r}")


def _series(first: control.StateSpace, second: control.StateSpace) -> control.StateSpace:
    """``second(first(u))`` as a state-space model."""
    A1, B1, C1, D1 = (np.asarray(x, dtype=float) for x in (first.A, first.B, first.C, first.D))
    A2, B2, C2, D2 = (np.asarray(x, dtype=float) for x in
                      (second.A, second.B, second.C, second.D))
    n1, n2 = A1.shape[0], A2.shape[0]
    A = np.block([[A1, np.zeros((n1, n2))], [B2 @ C1, A2]])
    B = np.vstack([B1, B2 @ D1])
    C = np.hstack([D2 @ C1, C2])
    D = D2 @ D1
    return control.StateSpace(A, B, C, D, first.dt)


def _feedback_pos(H: control.StateSpace, K: control.StateSpace) -> control.StateSpace:
    """``y = H w, w = v + K y``: the map ``v -> y`` = ``H (I - K H)^-1``."""
    A, B, C, D = (np.asarray(x, dtype=float) for x in (H.A, H.B, H.C, H.D))
    Ak, Bk, Ck, Dk = (np.asarray(x, dtype=float) for x in (K.A, K.B, K.C, K.D))
    m = B.shape[1]
    p = C.shape[0]
    # w = v + Ck xk + Dk y ; y = C x + D w  ->  w = (I - Dk D)^-1 (v + Ck xk + Dk C x)
    Ei = np.linalg.inv(np.eye(m) - Dk @ D)
    n, nk = A.shape[0], Ak.shape[0]
    Wx = Ei @ Dk @ C
    Wk = Ei @ Ck
    Wv = Ei
    Yx = C + D @ Wx
    Yk = D @ Wk
    Yv = D @ Wv
    Aa = np.block([[A + B @ Wx, B @ Wk], [Bk @ Yx, Ak + Bk @ Yk]])
    Ba = np.vstack([B @ Wv, Bk @ Yv])
    Ca = np.hstack([Yx, Yk])
    del p, n, nk
    return control.StateSpace(Aa, Ba, Ca, Yv, H.dt)

"""LQG / H2 design in continuous and discrete time from scipy's Riccati solvers."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import control
import numpy as np
import scipy.linalg as sla
from numpy.typing import ArrayLike, NDArray

from vvtlab._validate import is_discrete, real_array
from vvtlab.design._errors import RiccatiError
from vvtlab.design._util import (
    as_matrix,
    as_psd,
    check_detectable,
    check_stabilizable,
    plant_matrices,
    signal_labels,
)

__all__ = ["LQGDesign", "closed_loop_covariance", "filter_gain", "lqg", "regulator_gain",
           "resolve_plant", "riccati_covariances"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class LQGDesign:
    """Result of :func:`lqg` (all matrices float64).

    Attributes
    ----------
    controller : control.StateSpace
        The strictly proper controller in the loop convention ``e -> u`` with
        ``e = r - z``: ``xc' = Ac xc - F e``, ``u = G xc`` (same ``dt`` as the plant).
    Ac, F, G : ndarray
        Controller matrices of thesis eq. (3.14) in the measurement convention
        ``xc' = Ac xc + F z``, ``u = G xc`` (``(n, n)``, ``(n, nm)``, ``(nu, n)``).
    K_riccati, X : ndarray
        Regulator and filter Riccati solutions ``(n, n)``; ``X`` is the estimation
        error covariance (predictor covariance in discrete time).
    Xhat : ndarray
        Covariance of the controller state (the estimate), ``(n, n)``.
    Y : ndarray
        Output covariance ``Cy (X + Xhat) Cy^T``, ``(ny, ny)``.
    U : ndarray
        Control covariance ``G Xhat G^T``, ``(nu, nu)``.
    cost : float
        ``trace(R U)`` (thesis eq. 3.18).
    closed_loop : ndarray
        Covariance of the closed-loop state ``[x; xc]`` from a full Lyapunov solve,
        ``(2n, 2n)``; ``Y`` and ``U`` are taken from it.
    Q, R, W, V, Dp, Cy, M : ndarray
        The weights and matrices the design used.
    dt : float
        0 for continuous time, else the sample period in s.
    """

    controller: control.StateSpace
    Ac: Array
    F: Array
    G: Array
    K_riccati: Array
    X: Array
    Xhat: Array
    Y: Array
    U: Array
    cost: float
    closed_loop: Array
    Q: Array
    R: Array
    W: Array
    V: Array
    Dp: Array
    Cy: Array
    M: Array
    dt: float


def _stable(A: Array, discrete: bool) -> bool:
    ev = np.linalg.eigvals(A)
    return bool(np.all(np.abs(ev) < 1.0)) if discrete else bool(np.all(ev.real < 0.0))


def regulator_gain(A: Array, B: Array, Cy: Array, Q: Array, R: Array, *,
                   discrete: bool) -> tuple[Array, Array]:
    """Regulator Riccati solution ``K`` and gain ``G`` (``u = G x``), validated (private)."""
    Qs = Cy.T @ Q @ Cy
    Qs = 0.5 * (Qs + Qs.T)
    try:
        if discrete:
            K = sla.solve_discrete_are(A, B, Qs, R)
            G = -np.linalg.solve(R + B.T @ K @ B, B.T @ K @ A)
        else:
            K = sla.solve_continuous_are(A, B, Qs, R)
            G = -np.linalg.solve(R, B.T @ K)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise RiccatiError(f"regulator Riccati equation has no stabilizing solution "
                           f"(check that Cy^T Q Cy sees every marginal mode): {exc}") from None
    if not _stable(A + B @ G, discrete):
        raise RiccatiError("regulator Riccati solution is not stabilizing (A+BG unstable); "
                           "the output weight leaves a marginal mode unweighted")
    return np.asarray(K, dtype=float), np.asarray(G, dtype=float)


def filter_gain(A: Array, Dp: Array, M: Array, W: Array, V: Array, *,
                discrete: bool) -> tuple[Array, Array]:
    """Filter Riccati solution ``X`` and gain ``F`` (predictor form if discrete)."""
    S = Dp @ W @ Dp.T
    S = 0.5 * (S + S.T)
    try:
        if discrete:
            X = sla.solve_discrete_are(A.T, M.T, S, V)
            F = A @ X @ M.T @ np.linalg.inv(M @ X @ M.T + V)
        else:
            X = sla.solve_continuous_are(A.T, M.T, S, V)
            F = X @ M.T @ np.linalg.inv(V)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise RiccatiError(f"filter Riccati equation has no stabilizing solution "
                           f"(check that Dp W Dp^T excites every marginal mode): {exc}") from None
    if not _stable(A - F @ M, discrete):
        raise RiccatiError("filter Riccati solution is not stabilizing (A-FM unstable); "
                           "the process noise leaves a marginal mode unexcited")
    return np.asarray(X, dtype=float), np.asarray(F, dtype=float)


def riccati_covariances(A: Array, B: Array, M: Array, X: Array, F: Array, G: Array,
                        V: Array, *, discrete: bool) -> Array:
    """``Xhat`` from the estimate's Lyapunov equation (thesis/SPEC §4.1), ``(n, n)``.

    Continuous: ``(A+BG) Xhat + Xhat (A+BG)^T + F V F^T = 0``; discrete (predictor):
    ``Xhat = (A+BG) Xhat (A+BG)^T + F (M X M^T + V) F^T``.
    """
    Acl = A + B @ G
    if discrete:
        Xh = sla.solve_discrete_lyapunov(Acl, F @ (M @ X @ M.T + V) @ F.T,
                                       method="bilinear")
    else:
        Xh = sla.solve_continuous_lyapunov(Acl, -(F @ V @ F.T))
    return np.asarray(0.5 * (Xh + Xh.T), dtype=float)


def closed_loop_covariance(A: Array, B: Array, Dp: Array, M: Array, Ac: Array, F: Array,
                           G: Array, W: Array, V: Array, *, discrete: bool) -> Array:
    """Steady-state covariance of ``[x; xc]`` for plant + strictly proper controller.

    Parameters
    ----------
    A, B, Dp, M : ndarray
        Plant ``x' = A x + B u + Dp w``, measurement ``z = M x + v``.
    Ac, F, G : ndarray
        Controller ``xc' = Ac xc + F z``, ``u = G xc`` (thesis eq. 3.14).
    W, V : ndarray
        Intensities (continuous) or covariances (discrete) of ``w`` and ``v``.
    discrete : bool
        Solve the discrete (3.16) instead of the continuous Lyapunov equation.

    Returns
    -------
    ndarray, shape (n + nc, n + nc)

    Raises
    ------
    RiccatiError
        If the closed loop is not asymptotically stable.
    """
    n, nc = A.shape[0], Ac.shape[0]
    Acl = np.block([[A, B @ G], [F @ M, Ac]])
    Bcl = np.block([[Dp, np.zeros((n, F.shape[1]))], [np.zeros((nc, Dp.shape[1])), F]])
    Wcl = sla.block_diag(W, V)
    if not _stable(Acl, discrete):
        raise RiccatiError("closed loop is not asymptotically stable; covariances undefined")
    S = Bcl @ Wcl @ Bcl.T
    P = (sla.solve_discrete_lyapunov(Acl, S, method="bilinear") if discrete
         else sla.solve_continuous_lyapunov(Acl, -S))
    return np.asarray(0.5 * (P + P.T), dtype=float)


def resolve_plant(plant: Any, Dp: ArrayLike | None, Cy: ArrayLike | None,
                  M: ArrayLike | None) -> tuple[Array, Array, Array, Array, Array, bool, float]:
    """``(A, B, Dp, Cy, M, discrete, dt)`` of an LQG/OCC plant (``D = 0``), defaults filled."""
    A, B, C, D = plant_matrices(plant)
    if np.any(D != 0.0):
        raise ValueError("plant: D must be zero (the LQG/OCC plant of eq. 3.13 is strictly "
                         f"proper), got max |D| = {np.abs(D).max():.3g}; drop the feedthrough "
                         "explicitly if it is negligible")
    n = A.shape[0]
    Dpm = B.copy() if Dp is None else real_array(Dp, "Dp")
    if Dpm.ndim == 1:
        Dpm = Dpm.reshape(-1, 1)
    Dpm = as_matrix(Dpm, (n, Dpm.shape[1] if Dpm.ndim == 2 else 1), "Dp")
    Cym = C.copy() if Cy is None else np.atleast_2d(real_array(Cy, "Cy"))
    Cym = as_matrix(Cym, (Cym.shape[0], n), "Cy")
    Mm = C.copy() if M is None else np.atleast_2d(real_array(M, "M"))
    Mm = as_matrix(Mm, (Mm.shape[0], n), "M")
    discrete = is_discrete(plant)
    dt = float(plant.dt) if discrete else 0.0
    return A, B, Dpm, Cym, Mm, discrete, dt


def lqg(plant: control.StateSpace, *, Q: ArrayLike, R: ArrayLike, W: ArrayLike, V: ArrayLike,
        Dp: ArrayLike | None = None, Cy: ArrayLike | None = None,
        M: ArrayLike | None = None) -> LQGDesign:
    r"""LQG (H2) controller, strictly proper, continuous or discrete by ``plant.dt``.

    Parameters
    ----------
    plant : control.StateSpace
        ``x' = A x + B u + Dp w``, performance output ``y = Cy x``, measurement
        ``z = M x + v`` (``D`` must be zero). ``dt = 0`` gives the continuous design,
        ``dt > 0`` the discrete one.
    Q : array_like
        Output weight ``(ny, ny)`` (scalar or vector = diagonal), positive semidefinite.
    R : array_like
        Control weight ``(nu, nu)``, positive definite.
    W, V : array_like
        Process-noise ``(nw, nw)`` and measurement-noise ``(nm, nm)`` intensities
        (covariances in discrete time); ``V`` positive definite.
    Dp, Cy, M : array_like, optional
        Disturbance input ``(n, nw)``, performance outputs ``(ny, n)``,
        measurement ``(nm, n)``; default ``B``, ``C``, ``C``.

    Returns
    -------
    LQGDesign

    Raises
    ------
    NotStabilizableError, NotDetectableError
        ``(A, B)`` not stabilizable or ``(A, M)`` not detectable (PBH test).
    RiccatiError
        A Riccati equation has no stabilizing solution (e.g. a marginal mode that
        neither ``Cy^T Q Cy`` nor ``Dp W Dp^T`` sees).
    ValueError
        Wrong shapes, indefinite weights, nonzero ``D``.

    Notes
    -----
    Continuous time (SPEC §4.1, thesis §3.3):

    .. math::

        0 = KA + A^TK - KBR^{-1}B^TK + C_y^TQC_y,\quad G = -R^{-1}B^TK \\
        0 = AX + XA^T - XM^TV^{-1}MX + D_pWD_p^T,\quad F = XM^TV^{-1} \\
        A_c = A + BG - FM,\quad Y = C_y(X+\hat X)C_y^T,\quad U = G\hat XG^T

    with :math:`(A+BG)\hat X + \hat X(A+BG)^T + FVF^T = 0`. Discrete time uses the
    DARE analogues, :math:`G = -(R+B^TKB)^{-1}B^TKA` and the predictor-form filter
    :math:`F = AXM^T(MXM^T+V)^{-1}`, so that ``xc(k+1) = Ac xc(k) + F z(k)``,
    ``u(k) = G xc(k)`` stays strictly proper (3.14). ``Y`` and ``U`` are read from
    the full closed-loop Lyapunov solution (3.16), which the Riccati-based
    ``X + Xhat`` reproduces (tested).

    Examples
    --------
    >>> import control
    >>> from vvtlab.design import lqg
    >>> G = control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    >>> d = lqg(G, Q=1.0, R=1.0, W=1.0, V=0.01)
    >>> bool(d.Y[0, 0] > 0)
    True
    """
    A, B, Dpm, Cym, Mm, discrete, dt = resolve_plant(plant, Dp, Cy, M)
    n, nu = B.shape
    Qm = as_psd(Q, Cym.shape[0], "Q", definite=False)
    Rm = as_psd(R, nu, "R", definite=True)
    Wm = as_psd(W, Dpm.shape[1], "W", definite=False)
    Vm = as_psd(V, Mm.shape[0], "V", definite=True)
    check_stabilizable(A, B, discrete=discrete, what="plant (A, B)")
    check_detectable(A, Mm, discrete=discrete, what="plant (A, M)")
    X, F = filter_gain(A, Dpm, Mm, Wm, Vm, discrete=discrete)
    K, G = regulator_gain(A, B, Cym, Qm, Rm, discrete=discrete)
    Ac = A + B @ G - F @ Mm
    P = closed_loop_covariance(A, B, Dpm, Mm, Ac, F, G, Wm, Vm, discrete=discrete)
    Xhat = P[n:, n:]
    Y = Cym @ P[:n, :n] @ Cym.T
    U = G @ Xhat @ G.T
    cost = float(np.trace(Rm @ U))
    ctrl = control.ss(Ac, -F, G, np.zeros((nu, Mm.shape[0])), dt,
                      inputs=signal_labels("e", Mm.shape[0]), outputs=signal_labels("u", nu),
                      states=[f"xc[{i}]" for i in range(n)])
    return LQGDesign(controller=ctrl, Ac=Ac, F=F, G=G, K_riccati=np.asarray(K), X=np.asarray(X),
                     Xhat=Xhat, Y=0.5 * (Y + Y.T), U=0.5 * (U + U.T), cost=cost,
                     closed_loop=P, Q=Qm, R=Rm, W=Wm, V=Vm, Dp=Dpm, Cy=Cym, M=Mm, dt=dt)

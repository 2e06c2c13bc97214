"""Output-covariance-constrained (OCC) design: iteration on the LQG output weight."""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any, Literal, get_args

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from vvtlab._validate import (
    MAX_MAGNITUDE,
    check_choice,
    check_integer,
    check_number,
    check_positive,
    is_discrete,
    real_array,
)
from vvtlab.design._errors import (
    OCCInactiveBoundWarning,
    OCCInfeasibleError,
    OCCNoAuthorityError,
    OCCNotConvergedError,
    RiccatiError,
)
from vvtlab.design._lqg import LQGDesign, lqg, regulator_gain, riccati_covariances
from vvtlab.design._util import plant_matrices, signal_labels

__all__ = [
    "Integrator",
    "OCCDesign",
    "OCCHistory",
    "OCCProblem",
    "augment_integral_input",
    "augment_series_integrator",
    "occ",
    "occ_problem",
]

Array = NDArray[np.float64]
Integrator = Literal["none", "series", "multi-input"]
_INTEGRATORS: tuple[str, ...] = get_args(Integrator)


@dataclass(frozen=True)
class OCCHistory:
    """Iterates of the OCC algorithm, one row per LQG solve.

    Attributes
    ----------
    q : ndarray, shape (k, ny)
        Output weights tried.
    y : ndarray, shape (k, ny)
        Output variances ``diag(Y)`` they produced.
    cost : ndarray, shape (k,)
        ``trace(R U)`` of each iterate.
    """

    q: Array
    y: Array
    cost: Array


@dataclass(frozen=True)
class OCCDesign:
    """Result of :func:`occ`.

    Attributes
    ----------
    controller : control.StateSpace
        The loop controller ``e -> u`` (``e = r - z``) for the *original* plant input,
        including the integrator of the augmentation: for ``integrator="none"``
        the LQG controller itself, ``"series"`` the LQG controller followed by
        ``1/s`` (eq. 3.32), ``"multi-input"`` ``K1 + K2/s`` as one LTI (3.33, 3.40).
        Discrete designs use the accumulator ``1/(z-1)`` instead of ``1/s``.
    Q : ndarray, shape (ny, ny)
        Diagonal output weight of the final iterate (the design is ``lqg(Q)``).
    Y : ndarray, shape (ny, ny)
        Output covariance of the closed loop; ``diag(Y) <= (1+tol) ybar``.
    U : ndarray, shape (nu_design, nu_design)
        Control covariance of the design plant's inputs.
    cost : float
        ``trace(R U)`` (thesis eq. 3.18).
    iterations : int
        Number of LQG solves.
    converged : bool
        Always True unless ``strict=False`` was passed.
    active : ndarray of bool, shape (ny,)
        Which bounds bind (non-negligible weight ``q_i``).
    history : OCCHistory
        All iterates.
    ybar : ndarray, shape (ny,)
        The bounds.
    integrator : str
        The augmentation used.
    design_plant : control.StateSpace
        The (possibly augmented) plant the LQG was computed for.
    lqg : LQGDesign
        The underlying LQG design on ``design_plant`` (gains, Riccati solutions).
    """

    controller: control.StateSpace
    Q: Array
    Y: Array
    U: Array
    cost: float
    iterations: int
    converged: bool
    active: NDArray[np.bool_]
    history: OCCHistory
    ybar: Array
    integrator: str
    design_plant: control.StateSpace
    lqg: LQGDesign

    @property
    def q(self) -> Array:
        """The output weights ``diag(Q)``, shape (ny,)."""
        return np.diag(self.Q).copy()

    @property
    def bounds_inactive(self) -> bool:
        """True when no bound binds (every weight negligible): ``ybar`` is met without
        control, and the controller is (nearly) zero; :func:`occ` warns
        (:class:`~vvtlab.design.OCCInactiveBoundWarning`)."""
        return not bool(np.any(self.active))

    def __repr__(self) -> str:
        from vvtlab.design._summary import occ_summary

        return occ_summary(self).text()

    def _repr_html_(self) -> str:
        from vvtlab.design._summary import occ_summary

        return occ_summary(self).html()


def _aug_labels(plant: control.StateSpace, extra: list[str]) -> list[str]:
    return [*plant.state_labels, *extra]


def _integrator_states(plant: control.StateSpace) -> tuple[Array, Array, Array]:
    """``(B, Aa, Ca)``: one integrator state ``xi`` per input feeding the plant input,
    ``Aa = [[A, B], [0, 0 or I]]`` (continuous / discrete), ``Ca = [C, 0]``."""
    A, B, C, _D = plant_matrices(plant)
    n, nu = B.shape
    last = np.eye(nu) if is_discrete(plant) else np.zeros((nu, nu))
    Aa = np.block([[A, B], [np.zeros((nu, n)), last]])
    Ca = np.hstack([C, np.zeros((C.shape[0], nu))])
    return B, Aa, Ca


def augment_series_integrator(plant: control.StateSpace) -> control.StateSpace:
    """Plant with an integrator in series at its input (thesis Fig. 3-21, eq. 3.32).

    Parameters
    ----------
    plant : control.StateSpace
        ``(A, B, C, 0)`` with ``n`` states, ``nu`` inputs.

    Returns
    -------
    control.StateSpace
        ``Aa = [[A, B], [0, 0]]``, ``Ba = [[0], [I]]``, ``Ca = [C, 0]``: the new input
        ``v`` is the derivative of the plant input (continuous) or its increment per
        sample, ``xi(k+1) = xi(k) + v(k)`` (discrete; ``Aa[n:, n:] = I``).
    """
    B, Aa, Ca = _integrator_states(plant)
    n, nu = B.shape
    Ba = np.vstack([np.zeros((n, nu)), np.eye(nu)])
    return control.ss(Aa, Ba, Ca, np.zeros((Ca.shape[0], nu)), plant.dt,
                      states=_aug_labels(plant, [f"xi[{i}]" for i in range(nu)]))


def augment_integral_input(plant: control.StateSpace) -> control.StateSpace:
    """Plant with a second, integrated input per plant input (thesis Fig. 3-22, 3.33, 3.38).

    Parameters
    ----------
    plant : control.StateSpace
        ``(A, B, C, 0)`` with ``n`` states, ``nu`` inputs.

    Returns
    -------
    control.StateSpace
        Inputs ``[u1; u2]``, plant input ``u1 + xi``, ``xi' = u2``:
        ``Aa = [[A, B], [0, 0]]``, ``Ba = [[B, 0], [0, I]]``, ``Ca = [C, 0]``
        (SPEC §4.1; the thesis prints (3.38)'s ``Cp`` without the trailing 0 of the
        integrator state, SPEC §9). Discrete: ``xi(k+1) = xi(k) + u2(k)``.
    """
    B, Aa, Ca = _integrator_states(plant)
    n, nu = B.shape
    Ba = np.block([[B, np.zeros((n, nu))], [np.zeros((nu, nu)), np.eye(nu)]])
    return control.ss(Aa, Ba, Ca, np.zeros((Ca.shape[0], 2 * nu)), plant.dt,
                      states=_aug_labels(plant, [f"xi[{i}]" for i in range(nu)]))


def _pad_cols(mat: ArrayLike | None, n: int, extra: int, name: str) -> ArrayLike | None:
    if mat is None or extra == 0:
        return mat
    arr = np.atleast_2d(np.asarray(mat, dtype=float))
    if arr.shape[1] == n:
        return np.hstack([arr, np.zeros((arr.shape[0], extra))])
    if arr.shape[1] == n + extra:
        return arr
    raise ValueError(f"{name} must have {n} (plant) or {n + extra} (augmented) columns, "
                     f"got {arr.shape[1]}")


def _pad_rows(mat: ArrayLike | None, n: int, extra: int, name: str) -> ArrayLike | None:
    if mat is None or extra == 0:
        return mat
    arr = np.asarray(mat, dtype=float)
    if arr.ndim == 1:
        arr = arr.reshape(-1, 1)
    if arr.shape[0] == n:
        return np.vstack([arr, np.zeros((extra, arr.shape[1]))])
    if arr.shape[0] == n + extra:
        return arr
    raise ValueError(f"Dp must have {n} (plant) or {n + extra} (augmented) rows, "
                     f"got {arr.shape[0]}")


def _loop_controller(d: LQGDesign, integrator: str, nu: int) -> control.StateSpace:
    """The controller the loop sees, ``e -> u`` for the original plant input."""
    if integrator == "none":
        return d.controller
    na = d.Ac.shape[0]
    nm = d.F.shape[1]
    acc = np.eye(nu) if d.dt > 0 else np.zeros((nu, nu))
    if integrator == "series":
        Gi, G1 = d.G, np.zeros((nu, na))
    else:
        G1, Gi = d.G[:nu], d.G[nu:]
    A = np.block([[d.Ac, np.zeros((na, nu))], [Gi, acc]])
    B = np.vstack([-d.F, np.zeros((nu, nm))])
    C = np.hstack([G1, np.eye(nu)])
    return control.ss(A, B, C, np.zeros((nu, nm)), d.dt,
                      inputs=signal_labels("e", nm), outputs=signal_labels("u", nu),
                      states=[*[f"xc[{i}]" for i in range(na)], *[f"xi[{i}]" for i in range(nu)]])


def _newton_step(evaluate: Any, q: Array, b: Array, yb: Array, negligible: NDArray[np.bool_],
                 kappa: float) -> Array:
    """Safeguarded Newton step in ``log q`` on ``log(Y/ybar) = 0`` (``accelerate=True``).

    Bounds that are met with a negligible weight are left out of the Newton system
    and decay at ``50 kappa`` times the plain rate. The Jacobian
    ``d log Y_i / d log q_j`` comes from forward differences (one LQG solve per
    bound); the step is limited to a factor 100 in any ``q_i``.
    """
    act = np.logical_not(negligible & (b < 0))
    step = 50.0 * kappa * b
    idx = np.flatnonzero(act)
    if idx.size == 0:
        return step
    h = 1e-5
    J = np.zeros((idx.size, idx.size))
    for col, j in enumerate(idx):
        qp = q.copy()
        qp[j] *= np.exp(h)
        yp, _ = evaluate(qp)
        J[:, col] = (np.log(yp / yb)[idx] - b[idx]) / h
    da = np.linalg.lstsq(J, -b[idx], rcond=1e-12)[0]
    if not np.all(np.isfinite(da)):
        return kappa * b
    big = np.abs(da).max()
    if big > np.log(100.0):
        da *= np.log(100.0) / big
    step[idx] = da

    def merit(bv: Array) -> float:
        return float(np.linalg.norm(np.where(act, bv, np.maximum(bv, 0.0))))

    phi0 = merit(b)
    alpha = 1.0
    for _ in range(10):  # backtracking on ||log(Y/ybar)|| over the bounds in play
        yt, _ = evaluate(q * np.exp(alpha * step))
        if merit(np.log(yt / yb)) < (1.0 - 1e-4 * alpha) * phi0:
            return np.asarray(alpha * step)
        alpha *= 0.5
    return kappa * b


def occ(plant: control.StateSpace, *, ybar: ArrayLike, W: ArrayLike, V: ArrayLike,
        R: ArrayLike, Dp: ArrayLike | None = None, Cy: ArrayLike | None = None,
        M: ArrayLike | None = None, integrator: Integrator = "none", kappa: float = 1.0,
        tol: float = 1e-8, max_iter: int = 500, q0: ArrayLike | None = None,
        q_max_ratio: float = 1e12, strict: bool = True,
        accelerate: bool = False) -> OCCDesign:
    r"""OCC controller: minimum ``trace(R U)`` subject to ``Y_ii <= ybar_i`` (thesis §3.3).

    Parameters
    ----------
    plant : control.StateSpace
        Continuous (``dt = 0``) or discrete plant ``(A, B, C, 0)``; the design is in the
        same time domain.
    ybar : float or array_like, shape (ny,)
        Output-variance bounds, one per row of ``Cy`` (units of the output squared).
    W, V, R : float or array_like
        Process-noise intensity on ``Dp`` (``nw x nw``), measurement-noise intensity
        (``nm x nm``) and control weight (``nu x nu`` of the *design* plant, so 2x2
        for ``integrator="multi-input"`` on a SISO plant). A scalar means a multiple
        of the identity, a vector a diagonal.
    Dp, Cy, M : array_like, optional
        Disturbance input, performance outputs and measurement; default the design
        plant's ``B``, ``C`` and ``C``. With an integrator they may be given for the
        original plant (zero rows/columns are added for the integrator state).
    integrator : {"none", "series", "multi-input"}
        Augmentation: none; an integrator in series with the plant input (3.32);
        an extra integrated input (3.33, 3.38–3.40).
    kappa : float
        Exponent of the update ``q_i <- (Y_i / ybar_i)^kappa q_i``; 1 is safe,
        large values oscillate.
    tol : float
        Stop when every ``Y_i <= (1+tol) ybar_i`` and every bound is either met to
        ``tol`` relative or has a negligible weight (``q_i <= tol max(q)`` or at the
        floor ``tol q0_i``).
    max_iter : int
        Maximum number of LQG solves.
    q0 : array_like, optional
        Initial weights, default ``1 / ybar``.
    q_max_ratio : float
        A weight growing beyond ``q_max_ratio * q0_i`` while its bound is violated
        is reported as infeasible.
    accelerate : bool
        If True, replace the fixed-exponent update by a Newton step on
        ``log(Y_i/ybar_i) = 0`` in ``log q`` (finite-difference Jacobian, step at most
        a factor 100; bounds met with negligible weight decay 50x faster). Same fixed
        point and stopping rule; far fewer iterations when the bounds are coupled or
        ``Y`` is insensitive to ``q``. Off by default (the thesis's algorithm).
    strict : bool
        If True (default) a run that does not converge raises
        :class:`OCCNotConvergedError`; if False the last iterate is returned with
        ``converged=False``.

    Returns
    -------
    OCCDesign

    Raises
    ------
    OCCInfeasibleError
        A bound is below the Kalman-filter error variance ``diag(Cy X Cy^T)`` (no
        strictly proper controller can beat it), or the weight grows beyond
        ``q_max_ratio`` times its start while the bound stays violated, or at
        ``max_iter`` even a 1e6 times larger weight on a violated bound misses it.
    OCCNotConvergedError
        ``max_iter`` reached otherwise (only with ``strict=True``).
    NotStabilizableError, NotDetectableError, RiccatiError
        From :func:`lqg`.
    ValueError
        Bad arguments.

    Notes
    -----
    For a fixed diagonal ``Q`` the OCC optimum is the LQG controller of
    :func:`lqg`; the weights are found by the iteration of Zhu, Rotea and
    Skelton, ``q_i^{k+1} = (Y_i(q^k) / \bar Y_i)^\kappa q_i^k`` started at
    ``q_i = 1/\bar Y_i``, with a floor ``tol q0_i`` on each ``q_i``. Inactive
    bounds drive their ``q_i`` towards 0; an infeasible bound drives it up without
    limit. The thesis controllers (3.31), (3.33), (3.40), (4.37), (4.43) are this
    iteration with ``ybar`` = 50, 200, 500, 70, 300 (SPEC §4.1); see
    :func:`vvtlab.design.thesis_occ`.

    Stages (python-control ``OptimalControlProblem`` style, each callable alone):
    :func:`occ_problem` sets up the design plant, the padded ``Dp``/``Cy``/``M``, the
    bounds and the start weights; :func:`lqg` solves once and gives the Kalman-filter
    floor no controller can beat; the weight iteration then re-solves only the
    regulator Riccati equation per step; a final :func:`lqg` gives the closed-loop
    covariances.

    References
    ----------
    G. Zhu, M. A. Rotea, R. E. Skelton, "A convergent algorithm for the output
    covariance constraint control problem", SIAM J. Control Optim. 35(1), 1997.
    Z. Ren, thesis §3.3, eq. (3.13)–(3.18).

    Examples
    --------
    >>> import control
    >>> from vvtlab.design import occ
    >>> G = control.ss([[-7.62, -20.68], [1, 0]], [[1], [0]], [[-0.063, 647.39]], [[0]])
    >>> d = occ(G, ybar=50, W=1, V=0.01, R=1)
    >>> round(float(d.Y[0, 0]), 3)
    50.0
    """
    integrator = check_choice(integrator, "occ: integrator", _INTEGRATORS)
    kappa = check_positive(kappa, "occ: kappa")
    tol = check_number(tol, "occ: tol", lo=0, lo_open=True, hi=1, what="a number")
    max_iter = check_integer(max_iter, "occ: max_iter", lo=1)
    q_max_ratio = check_number(q_max_ratio, "occ: q_max_ratio", lo=1, lo_open=True)
    # 1. the problem: design plant (with the integrator), padded Dp / Cy / M, bounds, q0
    prob = occ_problem(plant, ybar=ybar, Dp=Dp, Cy=Cy, M=M, integrator=integrator, q0=q0)
    _check_authority(plant)

    def design(q: Array) -> LQGDesign:
        return lqg(prob.plant, Q=np.diag(q), R=R, W=W, V=V, Dp=prob.Dp, Cy=prob.Cy, M=prob.M)

    # 2. the first LQG solve, and the bound no controller can beat (Kalman error variance)
    d = design(prob.q0)
    _check_lower_bound(d, prob.ybar)
    # 3. the weight iteration q <- (Y / ybar)^kappa q (thesis §3.3)
    it = _Iteration(prob, d, tol=tol, kappa=kappa, q_max_ratio=q_max_ratio,
                    accelerate=accelerate)
    converged = it.run(max_iter)
    if not converged:
        it.explain_failure(max_iter, strict)
    # 4. the final design with the full closed-loop Lyapunov covariances
    if len(it.qs) > 1:
        d = design(it.q)
    if not np.any(~it.negligible):
        y = np.diag(d.Y)
        warnings.warn(f"occ: no bound binds: Y = {y.tolist()} <= ybar = {prob.ybar.tolist()} "
                      "with the weights at their floor, so the controller is (nearly) zero "
                      "(OCCDesign.bounds_inactive); lower ybar for a controller that acts",
                      OCCInactiveBoundWarning, stacklevel=2)
    return OCCDesign(controller=_loop_controller(d, integrator, prob.nu), Q=np.diag(it.q),
                     Y=d.Y, U=d.U, cost=d.cost, iterations=len(it.qs), converged=converged,
                     active=~it.negligible, history=it.history(), ybar=prob.ybar,
                     integrator=integrator, design_plant=prob.plant, lqg=d)


@dataclass(frozen=True)
class OCCProblem:
    """The data of one OCC design, as :func:`occ` sets it up (:func:`occ_problem`).

    Attributes
    ----------
    plant : control.StateSpace
        The design plant (with the integrator state for ``integrator != "none"``).
    Dp, Cy, M : array_like or None
        Disturbance input, performance outputs and measurement for the design plant
        (``None``: the design plant's ``B``, ``C``, ``C``).
    ybar : ndarray, shape (ny,)
        Output-variance bounds.
    q0 : ndarray, shape (ny,)
        Starting output weights (default ``1 / ybar``).
    nu : int
        Inputs of the original plant.
    """

    plant: control.StateSpace
    Dp: ArrayLike | None
    Cy: ArrayLike | None
    M: ArrayLike | None
    ybar: Array
    q0: Array
    nu: int


def occ_problem(plant: control.StateSpace, *, ybar: ArrayLike, Dp: ArrayLike | None = None,
                Cy: ArrayLike | None = None, M: ArrayLike | None = None,
                integrator: Integrator = "none", q0: ArrayLike | None = None) -> OCCProblem:
    """Stage 1 of :func:`occ`: the design plant, the padded matrices, bounds and weights.

    Examples
    --------
    >>> import control
    >>> G = control.ss([[-7.62, -20.68], [1, 0]], [[1], [0]], [[-0.063, 647.39]], [[0]])
    >>> occ_problem(G, ybar=50, integrator="series").plant.nstates
    3
    """
    integrator = check_choice(integrator, "occ: integrator", _INTEGRATORS)
    if isinstance(plant, control.TransferFunction):
        plant = control.ss(plant)
    _A, B, C, _ = plant_matrices(plant)
    n, nu = B.shape
    if integrator == "series":
        dplant = augment_series_integrator(plant)
    elif integrator == "multi-input":
        dplant = augment_integral_input(plant)
    else:
        dplant = plant
    extra = 0 if integrator == "none" else nu
    Dp_a = _pad_rows(Dp, n, extra, "Dp")
    Cy_a = _pad_cols(Cy, n, extra, "Cy")
    M_a = _pad_cols(M, n, extra, "M")
    ny = (np.atleast_2d(np.asarray(Cy_a)).shape[0] if Cy_a is not None else C.shape[0])
    yb = np.atleast_1d(real_array(ybar, "occ: ybar")).ravel()
    if yb.size == 1 and ny > 1:
        yb = np.full(ny, float(yb[0]))
    if yb.shape != (ny,) or not np.all(np.isfinite(yb)) or np.any(yb <= 0):
        raise ValueError(f"ybar must be {ny} positive finite bound(s) (one per performance "
                         f"output), got {np.asarray(ybar).tolist()!r}")
    if q0 is None:
        q = 1.0 / yb
    else:
        q = np.atleast_1d(real_array(q0, "occ: q0")).ravel()
        if q.shape != (ny,) or not np.all(np.isfinite(q)) or np.any(q <= 0):
            raise ValueError(f"q0 must be {ny} positive finite weight(s), got "
                             f"{np.asarray(q0).tolist()!r}")
    return OCCProblem(dplant, Dp_a, Cy_a, M_a, yb, q, nu)


def _check_authority(plant: Any) -> None:
    """Refuse a plant whose input does not reach its output in floating point."""
    _A, B, C, _ = plant_matrices(control.ss(plant) if isinstance(
        plant, control.TransferFunction) else plant)
    scale = float(np.max(np.abs(C), initial=0.0) * np.max(np.abs(B), initial=0.0))
    if scale < 1.0 / MAX_MAGNITUDE:  # largest entries: a norm's squares would underflow
        raise OCCNoAuthorityError(
            f"occ: plant has no control authority: max|C| max|B| = {scale:.3g}, below "
            f"{1.0 / MAX_MAGNITUDE:.0e} (every input-to-output term C A^k B carries it, and "
            "the design's products of two gains leave float's normal range); rescale the "
            "plant's units", gain_scale=scale)


def _check_lower_bound(d: LQGDesign, yb: Array) -> None:
    lower = np.diag(d.Cy @ d.X @ d.Cy.T)
    if np.any(yb < lower * (1 - 1e-12)):
        bad = int(np.argmax(lower / yb))
        raise OCCInfeasibleError(
            f"ybar[{bad}] = {yb[bad]:.6g} is infeasible: no strictly proper controller gets "
            f"the output variance below the Kalman-filter error variance {lower[bad]:.6g}",
            lower_bound=lower)


class _Iteration:
    """The OCC weight iteration on one problem: iterates, the cheap evaluation of a
    weight (regulator Riccati plus the filter covariances of the first solve), the
    stopping rule and the diagnosis when it does not converge."""

    def __init__(self, prob: OCCProblem, d: LQGDesign, *, tol: float, kappa: float,
                 q_max_ratio: float, accelerate: bool) -> None:
        self.prob, self.d = prob, d
        self.tol, self.kappa, self.q_max_ratio, self.accelerate = (tol, kappa, q_max_ratio,
                                                                   accelerate)
        self.q = prob.q0.copy()
        self.qinit = prob.q0.copy()
        self.floor = tol * self.qinit
        self.qs: list[Array] = []
        self.ys: list[Array] = []
        self.costs: list[float] = []
        self.negligible = np.zeros(prob.ybar.size, dtype=bool)
        self.Aa = np.asarray(prob.plant.A, dtype=float)
        self.Ba = np.asarray(prob.plant.B, dtype=float)
        self.disc = d.dt > 0

    def history(self) -> OCCHistory:
        ny = self.prob.ybar.size
        return OCCHistory(q=np.array(self.qs).reshape(-1, ny),
                          y=np.array(self.ys).reshape(-1, ny), cost=np.array(self.costs))

    def evaluate(self, qv: Array) -> tuple[Array, float]:
        """Output variances and cost of the weight ``qv``."""
        d, yb = self.d, self.prob.ybar
        try:
            _, Gv = regulator_gain(self.Aa, self.Ba, d.Cy, np.diag(qv), d.R,
                                   discrete=self.disc)
        except RiccatiError as exc:
            ratio_prev = self.ys[-1] / yb if self.ys else np.ones(yb.size)
            if np.any((qv > 1e6 * self.qinit) & (ratio_prev > 1)):
                raise OCCInfeasibleError(
                    f"bounds appear infeasible: the Riccati equation broke down at q = "
                    f"{qv.tolist()} with Y/ybar still {ratio_prev.tolist()} ({exc})",
                    history=self.history()) from None
            raise
        Xh = riccati_covariances(self.Aa, self.Ba, d.M, d.X, d.F, Gv, d.V,
                                 discrete=self.disc)
        yv = np.diag(d.Cy @ (d.X + Xh) @ d.Cy.T).copy()
        return yv, float(np.trace(d.R @ Gv @ Xh @ Gv.T))

    def run(self, max_iter: int) -> bool:
        """Iterate until every bound is met and tight (or its weight negligible)."""
        yb, tol = self.prob.ybar, self.tol
        y, cost = np.diag(self.d.Y).copy(), self.d.cost
        for k in range(max_iter):
            if k > 0:
                y, cost = self.evaluate(self.q)
            self.qs.append(self.q.copy())
            self.ys.append(y)
            self.costs.append(cost)
            ratio = y / yb
            q = self.q
            self.negligible = (q <= tol * q.max()) | (q <= self.floor * (1 + 1e-12))
            tight = np.abs(ratio - 1.0) <= tol
            if np.all(ratio <= 1.0 + tol) and np.all(tight | self.negligible):
                return True
            b = np.log(ratio)
            step = self.kappa * b
            if self.accelerate:
                step = _newton_step(self.evaluate, q, b, yb, self.negligible, self.kappa)
            qn = np.maximum(q * np.exp(step), self.floor)
            blow = (qn > self.q_max_ratio * self.qinit) & (ratio > 1)
            if np.any(blow):
                i = int(np.argmax(blow))
                raise OCCInfeasibleError(
                    f"ybar[{i}] = {yb[i]:.6g} appears infeasible: its weight q grew beyond "
                    f"{self.q_max_ratio:.3g} x its start while Y[{i}] stayed at {y[i]:.6g} "
                    f"(after {k + 1} iterations)", history=self.history())
            self.q = qn
        return False

    def explain_failure(self, max_iter: int, strict: bool) -> None:
        """No convergence: infeasible (a probe with 1e6 x the weight still fails),
        not converged (``strict``), or accepted as the last iterate."""
        yb, tol, h = self.prob.ybar, self.tol, self.history()
        ratio = h.y[-1] / yb
        violated = ratio > 1 + tol
        if np.any(violated):
            # Probe: can a much larger weight on the violated bounds meet them at all?
            probe = np.where(violated, self.q * 1e6, self.q)
            y_probe, _ = self.evaluate(probe)
            still = violated & (y_probe > yb * (1 + tol))
            if np.any(still):
                i = int(np.argmax(still))
                raise OCCInfeasibleError(
                    f"ybar[{i}] = {yb[i]:.6g} appears infeasible: after max_iter={max_iter} "
                    f"iterations Y[{i}] = {h.y[-1][i]:.6g} is above it, and even 1e6 times "
                    f"the weight gives {y_probe[i]:.6g}", history=h)
        if strict:
            raise OCCNotConvergedError(
                f"OCC iteration did not converge in max_iter={max_iter} iterations "
                f"(Y/ybar = {ratio.tolist()}, q = {h.q[-1].tolist()}); raise max_iter, "
                "lower kappa, try accelerate=True, or pass strict=False to inspect the "
                "last iterate", history=h)

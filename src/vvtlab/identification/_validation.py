"""Model validation on data: ``compare`` (fit %) and ``resid`` (residual tests), issue 10."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import stats

from vvtlab._kernels import affine_kernel, dot_kernel
from vvtlab._validate import check_bool, check_choice, check_integer
from vvtlab.identification._closedloop import controller_statespace
from vvtlab.identification._data import as_2d, check_dt, event_ticks
from vvtlab.identification._lti import fit_percent
from vvtlab.identification._pem import predictor, simulate
from vvtlab.io import Summary, format_values

__all__ = ["Comparison", "ResidualAnalysis", "compare", "resid"]

EXCITATIONS = ("reference", "input")

F = NDArray[np.float64]
_Z99 = float(stats.norm.ppf(0.995))  # two-sided 99 % normal quantile, 2.576


@dataclass(frozen=True)
class Comparison:
    """Result of :func:`compare`.

    Attributes
    ----------
    fit : ndarray, shape (p,)
        Normalized fit ``100 (1 - ||y - yhat|| / ||y - mean(y)||)`` per output, %,
        over the samples after ``warmup``.
    simulated : ndarray, shape (K, p)
        Model output at the measured samples (simulation, or ``horizon=1``
        one-step prediction); deviations from its mean with ``remove_means``.
    ticks : ndarray of int, shape (K,)
        Fast-grid index of each measured sample.
    horizon : int or None
        ``None`` for simulation, 1 for one-step-ahead prediction.
    measured : ndarray, shape (K, p)
        The measured samples compared (deviations with ``remove_means``).
    times : ndarray, shape (K,)
        Their times, s: ``output_times`` (those kept), else ``t0 + k dt``.
    """

    fit: F
    simulated: F
    ticks: NDArray[np.int64]
    horizon: int | None
    measured: F
    times: F

    def _summary(self) -> Summary:
        kind = "simulation" if self.horizon is None else f"{self.horizon}-step prediction"
        return Summary("Comparison", (("fit %", format_values(self.fit)), ("kind", kind),
                                      ("samples", str(self.ticks.size))))

    def __repr__(self) -> str:
        return self._summary().text()

    def _repr_html_(self) -> str:
        return self._summary().html()

    def plot(self, **options: Any) -> Any:  # issue 22: drawn by vvtlab.plotting
        """Measured vs model output (:func:`vvtlab.plotting.plot_comparison`); the Axes."""
        from vvtlab._lazy import draw

        return draw("plot_comparison", self, **options)


@dataclass(frozen=True)
class ResidualAnalysis:
    """Result of :func:`resid`.

    Attributes
    ----------
    lags : ndarray of int, shape (L + 1,)
        ``0 .. max_lag`` (autocorrelation lags; cross-correlation uses ``-L .. L``).
    residuals : ndarray, shape (K, p)
        ``y - yhat`` (simulation or one-step prediction error).
    autocorrelation : ndarray, shape (L + 1, p)
        Normalized residual autocorrelation (1 at lag 0).
    crosscorrelation : ndarray, shape (2 L + 1, p, m)
        Normalized input-residual cross-correlation ``r_eu(tau)``,
        ``tau = -L .. L`` (``e(t + tau)`` against ``u(t)``).
    auto_bound : float
        99 % band ``2.576 / sqrt(K)`` of a white residual.
    cross_bound : ndarray, shape (p, m)
        99 % band of ``r_eu`` for independent ``e`` and ``u`` (each ``u``'s own
        autocorrelation taken into account: ``2.576 sqrt(sum_k r_e(k) r_u(k)) / sqrt(K)``).
    whiteness_pvalue, independence_pvalue : ndarray, shape (p,)
        Ljung-Box test of the residual autocorrelation (lags ``1 .. L``) and a
        chi-square test of the cross-correlation between the residual and the
        prewhitened inputs (lags ``0 .. L``, all inputs) per output.
    white, independent : bool
        Verdicts at the 1 % level (every output's p-value above 0.01).
    """

    lags: NDArray[np.int64]
    residuals: F
    autocorrelation: F
    crosscorrelation: F
    auto_bound: float
    cross_bound: F
    whiteness_pvalue: F
    independence_pvalue: F
    white: bool
    independent: bool

    def _summary(self) -> Summary:
        return Summary("ResidualAnalysis", (
            ("white", f"{self.white} (Ljung-Box p = {format_values(self.whiteness_pvalue)})"),
            ("independent of the input", f"{self.independent} (p = "
                                         f"{format_values(self.independence_pvalue)})"),
            ("largest |autocorrelation|, lag ≥ 1",
             f"{float(np.abs(self.autocorrelation[1:]).max()):.3g} "
             f"(99 % band {self.auto_bound:.3g})"),
            ("residuals", str(self.residuals.shape[0]))))

    def __repr__(self) -> str:
        return self._summary().text()

    def _repr_html_(self) -> str:
        return self._summary().html()

    def plot(self, **options: Any) -> Any:  # issue 22: drawn by vvtlab.plotting
        """Correlations with their bands (:func:`vvtlab.plotting.plot_residuals`); the Axes."""
        from vvtlab._lazy import draw

        return draw("plot_residuals", self, **options)


def _discrete(model: object, dt: float) -> control.StateSpace:
    if isinstance(model, control.TransferFunction):
        model = control.ss(model)
    if not isinstance(model, control.StateSpace):
        raise TypeError(f"model must be a control.StateSpace or TransferFunction, got "
                        f"{type(model).__name__}")
    if model.isctime():
        return control.sample_system(model, dt, method="zoh")
    if model.dt is not True and not np.isclose(float(model.dt), dt, rtol=1e-9):
        raise ValueError(f"dt = {dt} does not match the model's sample period {model.dt}")
    return model


def loop_output(model: control.StateSpace, controller: control.StateSpace, U: F,
                ticks: NDArray[np.int64] | None, *, excitation: str = "reference") -> F:
    """Model output ``(N, 1)`` at every tick of the SISO loop it was identified in.

    The controller sees, at each tick, the model output held from the last tick in
    ``ticks`` at or before it (every tick when ``ticks`` is None; 0 before the first):
    ``u(k) = K(r(k) - y_held(k))`` (``excitation="reference"``, ``U`` is ``r``) or
    ``u(k) = K(-y_held(k)) + r2(k)`` (``"input"``, ``U`` is ``r2``); ``y = G u``, both
    discrete at the same period, from rest.  A sample taken at tick ``k`` is held at once
    (the algebraic loop through ``D`` and the controller's direct term is solved).
    """
    A, B, C, D = (np.asarray(M, dtype=float) for M in (model.A, model.B, model.C, model.D))
    Ak, Bk, Ck, Dk = (np.asarray(M, dtype=float) for M in (controller.A, controller.B,
                                                           controller.C, controller.D))
    n, nk = A.shape[0], Ak.shape[0]
    Phi = np.block([[A, B @ Ck], [np.zeros((nk, n)), Ak]])
    ge = np.concatenate([(B @ Dk)[:, 0], Bk[:, 0]])
    gr = ge if excitation == "reference" else np.concatenate([B[:, 0], np.zeros(nk)])
    c = np.concatenate([C[0], (D @ Ck)[0]])
    dd = float((D @ Dk)[0, 0])
    d_r = dd if excitation == "reference" else float(D[0, 0])
    N = U.shape[0]
    ev = np.ones(N, dtype=bool)
    if ticks is not None:
        ev[:] = False
        ev[ticks[(ticks >= 0) & (ticks < N)]] = True
    step, dot = affine_kernel(n + nk), dot_kernel(n + nk)
    M, g, g2 = tuple(Phi.ravel().tolist()), tuple(ge.tolist()), tuple(gr.tolist())
    cd = (tuple(c.tolist()), (0.0,))
    w = U[:, 0].tolist()
    evl = ev.tolist()
    out = [0.0] * N
    s = [0.0] * (n + nk)
    h = 0.0
    ref = excitation == "reference"
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(N):
            cs = dot(cd, s, 0.0)
            if evl[k]:
                h = (cs + d_r * w[k]) / (1.0 + dd)
            if ref:
                e = w[k] - h
                out[k] = cs + dd * e
                s = step(M, g, s, e)
            else:
                out[k] = cs - dd * h + d_r * w[k]
                s = step(M, g, s, -h)
                s = [si + gi * w[k] for si, gi in zip(s, g2, strict=True)]
    return np.asarray(out, dtype=float)[:, None]


def loop_output_mimo(model: control.StateSpace, controller: control.StateSpace, U: F,
                     ticks: NDArray[np.int64] | None, *, excitation: str = "reference"
                     ) -> F:
    """:func:`loop_output` for a ``p x m`` model in a loop with a ``m x p`` controller:
    model output ``(N, p)`` at every tick, the controller seeing every output held from
    the last tick in ``ticks``; ``U`` is the references ``(N, p)`` (``"reference"``) or
    the inputs added to the command ``(N, m)`` (``"input"``).  The algebraic loop through
    ``D`` and the controller's direct term is solved (``(I + D D_K) h = C x + D_r w``)."""
    A, B, C, D = (np.asarray(M, dtype=float) for M in (model.A, model.B, model.C, model.D))
    Ak, Bk, Ck, Dk = (np.asarray(M, dtype=float) for M in (controller.A, controller.B,
                                                           controller.C, controller.D))
    n, nk, p = A.shape[0], Ak.shape[0], C.shape[0]
    Phi = np.block([[A, B @ Ck], [np.zeros((nk, n)), Ak]])
    Ge = np.vstack([B @ Dk, Bk])                       # the error's input to [x; x_K]
    Gr = np.vstack([B, np.zeros((nk, B.shape[1]))])    # an input added to the command
    Ca = np.hstack([C, D @ Ck])
    DD = D @ Dk
    ref = excitation == "reference"
    Dr = DD if ref else D
    S = np.eye(p) + DD
    N = U.shape[0]
    ev = np.ones(N, dtype=bool)
    if ticks is not None:
        ev[:] = False
        ev[ticks[(ticks >= 0) & (ticks < N)]] = True
    out = np.zeros((N, p))
    x = np.zeros(n + nk)
    h = np.zeros(p)
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(N):
            cs = Ca @ x
            w = U[k]
            if ev[k]:
                h = np.linalg.solve(S, cs + Dr @ w)
            if ref:
                e = w - h
                out[k] = cs + DD @ e
                x = Phi @ x + Ge @ e
            else:
                out[k] = cs - DD @ h + D @ w
                x = Phi @ x - Ge @ h + Gr @ w
    return out


def _outputs(model: object, u: ArrayLike, y: ArrayLike, dt: float,
             output_times: ArrayLike | None, t0: float, horizon: int | None,
             kalman_gain: ArrayLike | None, *, remove_means: bool = False,
             outside: str = "raise", controller: object = None,
             excitation: str = "reference") -> tuple[F, F, NDArray[np.int64], F, F]:
    """Simulated/predicted output at the measured samples: (yhat, Y, ticks, U, times)."""
    d = check_dt(dt)
    G = _discrete(model, d)
    check_choice(excitation, "excitation", EXCITATIONS)
    U = as_2d(u, "u")
    Y = as_2d(y, "y")
    N = U.shape[0]
    if U.shape[1] != G.ninputs:
        raise ValueError(f"u has {U.shape[1]} column(s), the model has {G.ninputs} input(s)")
    if Y.shape[1] != G.noutputs:
        raise ValueError(f"y has {Y.shape[1]} column(s), the model has {G.noutputs} "
                         "output(s)")
    if output_times is None:
        if Y.shape[0] != N:
            raise ValueError(f"y has {Y.shape[0]} samples but u has {N}; give output_times "
                             "for a slow or event-based output")
        ticks = np.arange(N, dtype=np.int64)
        times = np.asarray(t0 + d * ticks, dtype=np.float64)
    else:
        times = np.asarray(output_times, dtype=float)
        ticks = event_ticks(times, dt=d, t0=t0)
        if ticks.shape[0] != Y.shape[0]:
            raise ValueError(f"output_times must have {Y.shape[0]} entries to match y, got "
                             f"{ticks.shape[0]}")
        inside = (ticks >= 0) & (ticks < N)
        if outside == "raise" and not np.all(inside):
            raise ValueError("output_times: samples outside the input record")
        ticks, Y, times = ticks[inside], Y[inside], times[inside]
        if ticks.size == 0:
            raise ValueError("output_times: no output sample falls inside the input record")
    A, B, C, D = (np.asarray(M, dtype=float) for M in (G.A, G.B, G.C, G.D))
    if remove_means:
        U = U - U.mean(axis=0)
    if controller is not None:
        if horizon is not None:
            raise ValueError("controller: the closed-loop simulation needs horizon=None")
        if G.ninputs != 1 or G.noutputs != 1:
            raise ValueError(f"controller: the closed-loop simulation is for a SISO model, "
                             f"got {G.noutputs} x {G.ninputs}")
        K = controller_statespace(controller, dt=d, n_in=1, n_out=1)
        grid = None if output_times is None else ticks
        return loop_output(G, K, U, grid, excitation=excitation)[ticks], Y, ticks, U, times
    if horizon is None:
        return simulate(A, B, C, D, U)[ticks], Y, ticks, U, times
    if horizon != 1:
        raise ValueError(f"horizon must be None (simulation) or 1, got {horizon!r}")
    if output_times is not None:
        raise ValueError("horizon=1 needs the output at every fast tick (no output_times)")
    if kalman_gain is None:
        raise ValueError("kalman_gain is required for horizon=1 (e.g. "
                         "Identification.predictor_gain)")
    K = np.asarray(kalman_gain, dtype=float).reshape(A.shape[0], C.shape[0])
    return simulate(*predictor(A, B, C, D, K), np.hstack([U, Y])), Y, ticks, U, times


def compare(model: object, u: ArrayLike, y: ArrayLike, *, dt: float,
            output_times: ArrayLike | None = None, t0: float = 0.0,
            horizon: int | None = None, kalman_gain: ArrayLike | None = None,
            warmup: int = 0, remove_means: bool = False,
            outside: Literal["raise", "drop"] = "raise", controller: object = None,
            excitation: Literal["reference", "input"] = "reference") -> Comparison:
    """Fit % of a model on data, per output (MATLAB's ``compare``).

    Parameters
    ----------
    model : control.StateSpace or control.TransferFunction
        Discrete (sample period ``dt``) or continuous (zoh-discretized at ``dt``).
    u : array_like, shape (N,) or (N, m)
        Input on the fast grid ``t0 + k dt``.
    y : array_like, shape (N,) / (N, p), or (K,) / (K, p) with ``output_times``
        Measured output.
    dt : float
        Fast sample period, s.
    output_times : array_like, shape (K,), optional
        Output sample times (multi-rate); each sample is compared with the model
        output at tick ``ceil((t - t0) / dt)`` (:func:`event_ticks`).
    t0 : float, optional
        Time of the first fast sample, s.
    horizon : {None, 1}, optional
        ``None``: simulation from rest; ``1``: one-step-ahead prediction with the
        innovation-form predictor ``x(k+1) = (A - K C) x + (B - K D) u + K y``,
        ``yhat = C x + D u`` (needs ``kalman_gain``; the way to judge a model of
        an unstable plant).
    kalman_gain : array_like, shape (n, p), optional
        Predictor gain ``K`` (``Identification.predictor_gain``).
    warmup : int, optional
        Leading measured samples used only to settle the state, not in the fit.
    remove_means : bool, optional
        Compare deviations from the means (operating points not modelled): each
        input's mean is removed before simulating, and the measured and the
        model output's means (over the samples after ``warmup``) before the fit.
        Simulation only (``horizon=None``).
    outside : {"raise", "drop"}, optional
        Output samples whose tick lies outside the input record: an error, or
        dropped (as :func:`identify` drops them).
    controller : float or LTI, optional
        The loop's controller ``K`` (SISO): the model is simulated in the closed loop
        it was identified in, from the excitation ``u`` (:func:`loop_output`): the
        controller sees the model output held from the last measured sample (at the
        ticks of ``output_times``, the ceil rule), as the experiment's controller did.
    excitation : {"reference", "input"}, optional
        Where ``u`` enters that loop: the reference ``r`` (controller setup) or the
        plant input ``r2`` (compensator setup).

    Returns
    -------
    Comparison

    Notes
    -----
    Without ``remove_means`` the data are used as given (no offset removal):
    pass deviations from the operating point the model was identified on.

    Examples
    --------
    >>> import numpy as np, control
    >>> from vvtlab.identification import compare
    >>> g = control.ss(0.9, 1.0, 0.1, 0.0, 1.0)
    >>> u = np.random.default_rng(0).normal(size=200)
    >>> y = control.forced_response(g, U=u).outputs
    >>> round(float(compare(g, u, y, dt=1.0).fit[0]), 9)  # y from python-control's recursion
    100.0
    >>> round(float(compare(g, u + 3.0, y + 1.0, dt=1.0, remove_means=True).fit[0]), 1)
    98.9
    """
    w = check_integer(warmup, "compare: warmup", lo=0)
    means = check_bool(remove_means, "compare: remove_means")
    check_choice(outside, "compare: outside", ("raise", "drop"))
    if means and horizon is not None:
        raise ValueError("compare: remove_means needs horizon=None (simulation)")
    yh, Y, ticks, _, times = _outputs(model, u, y, dt, output_times, t0, horizon, kalman_gain,
                                      remove_means=means, outside=outside,
                                      controller=controller, excitation=excitation)
    if w >= Y.shape[0] - 1:
        raise ValueError(f"warmup = {w} leaves fewer than 2 of the {Y.shape[0]} samples")
    if means:
        Y, yh = Y - Y[w:].mean(axis=0), yh - yh[w:].mean(axis=0)
    return Comparison(fit=fit_percent(Y[w:], yh[w:]), simulated=yh, ticks=ticks,
                      horizon=horizon, measured=Y, times=times)


def _ncorr(a: F, b: F, L: int) -> F:
    """``sum_t a(t + tau) b(t) / N / (std a std b)`` for ``tau = -L .. L``."""
    N = a.size
    a = a - a.mean()
    b = b - b.mean()
    den = N * a.std() * b.std()
    full = np.correlate(a, b, mode="full") / (den if den > 0 else 1.0)  # lags -(N-1)..N-1
    mid = N - 1
    return np.asarray(full[mid - L:mid + L + 1])


def _prewhiten(u: F, order: int = 10) -> F:
    """Residual of a least-squares AR(order) fit of ``u`` (zero-mean)."""
    x = u - u.mean()
    if x.size <= 3 * order:
        return x
    Phi = np.column_stack([x[order - i - 1:x.size - i - 1] for i in range(order)])
    a = np.linalg.lstsq(Phi, x[order:], rcond=None)[0]
    return np.asarray(x[order:] - Phi @ a)


def resid(model: object, u: ArrayLike, y: ArrayLike, *, dt: float,
          output_times: ArrayLike | None = None, t0: float = 0.0,
          horizon: int | None = None, kalman_gain: ArrayLike | None = None,
          max_lag: int = 25, warmup: int = 0, controller: object = None,
          excitation: Literal["reference", "input"] = "reference",
          remove_means: bool = False) -> ResidualAnalysis:
    """Residual whiteness and input-residual independence tests (MATLAB's ``resid``).

    Parameters
    ----------
    model, u, y, dt, output_times, t0, horizon, kalman_gain, warmup, controller, excitation
        As in :func:`compare`; the residual is ``y - yhat`` after ``warmup``.
    remove_means : bool, optional
        As in :func:`compare`: deviations from the means (simulation only).
        With a slow output (``output_times``) the inputs are taken at the
        output ticks.
    max_lag : int, optional
        Largest lag ``L`` tested.

    Returns
    -------
    ResidualAnalysis

    Notes
    -----
    Whiteness: Ljung-Box ``Q = K (K + 2) sum_{k=1}^{L} r_e(k)^2 / (K - k)`` against
    chi-square with ``L`` degrees of freedom.  Independence: each input is
    prewhitened by a least-squares AR(10) fit, and
    ``S = K sum_j sum_{tau=0}^{L} r_{e w_j}(tau)^2`` is tested against chi-square
    with ``m (L + 1)`` degrees of freedom (Box-Jenkins; exact for white ``e``).
    Verdicts at the 1 % level; the per-lag bands are 99 %.
    """
    L = check_integer(max_lag, "resid: max_lag", lo=1)
    w = check_integer(warmup, "resid: warmup", lo=0)
    means = check_bool(remove_means, "resid: remove_means")
    yh, Y, ticks, U, _ = _outputs(model, u, y, dt, output_times, t0, horizon, kalman_gain,
                                  remove_means=means, controller=controller,
                                  excitation=excitation)
    if means:
        Y, yh = Y - Y[w:].mean(axis=0), yh - yh[w:].mean(axis=0)
    return residual_tests(Y - yh, U[ticks], L, w)


def residual_tests(E: F, Us: F, L: int, w: int = 0) -> ResidualAnalysis:
    """The tests of :func:`resid` on residuals ``E`` (K, p) and inputs ``Us`` (K, m) at the
    same samples, after the first ``w``."""
    E, Us = E[w:], Us[w:]
    K, p = E.shape
    m = Us.shape[1]
    if K < 3 * L + 10:
        raise ValueError(f"max_lag = {L} needs at least {3 * L + 10} residual samples, "
                         f"got {K}")
    auto = np.stack([_ncorr(E[:, r], E[:, r], L)[L:] for r in range(p)], axis=1)
    cross = np.stack([np.stack([_ncorr(E[:, r], Us[:, j], L) for j in range(m)], axis=1)
                      for r in range(p)], axis=1)
    bound = np.zeros((p, m))
    for j in range(m):
        ru = _ncorr(Us[:, j], Us[:, j], L)
        for r in range(p):
            re = np.concatenate([auto[:0:-1, r], auto[:, r]])
            bound[r, j] = _Z99 * np.sqrt(max(float(np.sum(re * ru)), 1e-12) / K)
    k = np.arange(1, L + 1)
    q_lb = K * (K + 2) * np.sum(auto[1:] ** 2 / (K - k)[:, None], axis=0)
    p_white = np.asarray(stats.chi2.sf(q_lb, L))
    wj = [_prewhiten(Us[:, j]) for j in range(m)]
    p_ind = np.zeros(p)
    for r in range(p):
        s = 0.0
        for j in range(m):
            e = E[E.shape[0] - wj[j].size:, r]
            s += float(np.sum(_ncorr(e, wj[j], L)[L:] ** 2)) * wj[j].size
        p_ind[r] = stats.chi2.sf(s, m * (L + 1))
    return ResidualAnalysis(lags=np.arange(L + 1), residuals=E, autocorrelation=auto,
                            crosscorrelation=cross, auto_bound=_Z99 / np.sqrt(K),
                            cross_bound=bound, whiteness_pvalue=p_white,
                            independence_pvalue=p_ind, white=bool(np.all(p_white > 0.01)),
                            independent=bool(np.all(p_ind > 0.01)))

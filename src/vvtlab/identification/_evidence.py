"""Evidence on an identification: the record's own validation and the trust verdict (issue 21).

``identify`` simulates the identified model in the experiment's own loop (closed-loop
setups through the known controller, the controller seeing the model output held from
the measured samples' ticks, :func:`~vvtlab.identification.compare` with
``controller=``), and judges the fit, the residual tests
(:func:`~vvtlab.identification.resid`) and a model-error model; with the uncertainty
band and a rival estimator it gives a verdict whose reasons a user can act on.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import control
import numpy as np
import scipy.linalg
import scipy.stats
from numpy.typing import NDArray

from vvtlab.identification._band import ResponseBand
from vvtlab.identification._lti import fit_percent, frequency_response_hz
from vvtlab.identification._memo import Recent, digest
from vvtlab.identification._options import TrustOptions
from vvtlab.identification._validation import loop_output, loop_output_mimo, residual_tests
from vvtlab.io import Summary

__all__ = ["RecordValidation", "TrustVerdict", "combine_validations"]

F = NDArray[np.float64]
#: Relative |G| difference below which two estimates never "disagree": two models each
#: within 5 % of the truth (half the 10 % accuracy an identification for design aims
#: at) can differ by that much, and no design decision changes.
DISAGREE_FLOOR = 0.05
#: Lags of the residual tests (as :func:`resid`'s default).
MAX_LAG = 25


@dataclass(frozen=True)
class RecordValidation:
    """The identified model simulated on its own record (``Identification.validation``).

    Attributes
    ----------
    fit : float
        Fit %, ``100 (1 - ||y - y_model|| / ||y - mean y||)``, deviations from the
        means, after ``warmup`` samples.
    kind : str
        How the model was simulated (the loop, the input, the samples).
    warmup : int
        Leading measured samples left out (the discarded transient period).
    samples : int
        Measured samples compared.
    white : bool
        Residual whiteness (Ljung-Box, lags 1..25, 1 % level).  A simulation error
        through a closed loop is coloured by the loop even for the right model, so
        this is reported, not judged.
    independent : bool
        Residual independent of the excitation (prewhitened, lags 0..25, 1 %).
    whiteness_pvalue, independence_pvalue : float
    error_share : float
        Fraction of the output variance that a least-squares FIR from the excitation
        to the residual explains (its expected noise pick-up removed): the model's
        input-driven error.  Near 0 for a model that misses nothing the data show.
        For a one-step prediction (a model of an unstable plant, ``kind`` says so) the
        fraction is of the one-step residual's variance instead, reported and not
        judged (see ``passed``).
    nonlinear_share, nonlinear_pvalue, nonlinear_of_residual : float
        The residual's nonlinear dependence on the input (:func:`nonlinear_test`): the
        fraction of the output variance that Hermite terms of the model output (its
        square and cube: a static nonlinearity after the dynamics, a saturation) and,
        in open loop, the model driven by the input's square and cube (one before the
        dynamics) explain beyond its linear terms; the F-test's p-value of those
        terms; and the same energy as a fraction of the residual's.  ``nan`` where not
        tested (a one-step prediction, too few samples).  Reported, and judged by
        :class:`TrustVerdict` only above ``TrustOptions.error_share``.
    passed : bool
        ``error_share <= TrustOptions.error_share``; for a one-step prediction, the
        residual independent of the excitation (``independent``): the predictor's
        residual is small whether or not the model is right, and the share is biased
        under feedback.
    reading : str
        One line: what the numbers mean and what to do.
    """

    fit: float
    kind: str
    warmup: int
    samples: int
    white: bool
    independent: bool
    whiteness_pvalue: float
    independence_pvalue: float
    error_share: float
    passed: bool
    reading: str
    nonlinear_share: float = float("nan")
    nonlinear_pvalue: float = float("nan")
    nonlinear_of_residual: float = float("nan")

    def _summary(self) -> Summary:
        return Summary("RecordValidation", (
            ("fit", f"{self.fit:.1f} % ({self.kind})"),
            ("input-driven error", f"{100 * self.error_share:.2g} % of the output variance"),
            ("nonlinear part", nonlinear_text(self)),
            ("residual", f"independent of the input: {self.independent} "
                         f"(p = {self.independence_pvalue:.2g}); white: {self.white}"),
            ("reading", self.reading)))

    def __repr__(self) -> str:
        return self._summary().text()

    def _repr_html_(self) -> str:
        return self._summary().html()


@dataclass(frozen=True)
class TrustVerdict:
    """Whether the evidence supports the identified model (``Identification.trust``).

    Attributes
    ----------
    trusted : bool
        No reason against it.
    reasons : tuple of str
        Each failed check, with its number and threshold (also a ``RuntimeWarning``).
    checks : tuple of str
        Every check made and its outcome (what was looked at).
    """

    trusted: bool
    reasons: tuple[str, ...]
    checks: tuple[str, ...]

    def reading(self) -> str:
        """One line for a summary."""
        if self.trusted:
            return "trusted: " + "; ".join(self.checks) if self.checks else "trusted"
        return "NOT trusted: " + "; ".join(self.reasons)


def _fir_gram(Ux: F, kk: NDArray[np.int64], L: int) -> tuple[F, tuple[F, bool] | None]:
    """``(Phi, Cholesky factor of Phi' Phi or None when ill-conditioned)`` of the FIR
    regressor (lags ``0..L-1`` of every input at the ticks ``kk``, then a constant),
    reused while the same excitation, ticks and length come back (the FIR/COVER model
    and its output-error rival are validated on the same record, and a sweep's points
    share the excitation: one Gram for all)."""
    key = digest(L, Ux, kk)
    held = _GRAM.get(key)
    if held is not None:
        return held
    K, m = kk.size, Ux.shape[1]
    Phi = np.empty((K, L * m + 1))
    for j in range(m):
        # row r, column i * m + j: Ux[kk[r] - i, j]; windows of L samples, newest first
        win = np.lib.stride_tricks.sliding_window_view(Ux[:, j], L)[kk - (L - 1)]
        Phi[:, j:L * m:m] = win[:, ::-1]
    Phi[:, -1] = 1.0
    gram = Phi.T @ Phi
    fac: tuple[F, bool] | None = None
    try:
        fac = scipy.linalg.cho_factor(gram, lower=False, check_finite=False)
        rcond, info = scipy.linalg.lapack.dpocon(fac[0], float(np.abs(gram).sum(0).max()))
        if info != 0 or not rcond > _MIN_RCOND:
            fac = None
    except np.linalg.LinAlgError:
        fac = None
    if Phi.nbytes <= _GRAM_BYTES:
        _GRAM.put(key, (Phi, fac))
    return Phi, fac


#: Smallest reciprocal condition number of ``Phi' Phi`` solved by Cholesky: the
#: coefficients' relative error is about ``eps / rcond`` (1e-4 at 1e-12) and the residual
#: energy, stationary at the optimum, moves by its square (1e-8 relative); below it
#: (near-collinear or repeated inputs) the dense SVD least squares on ``Phi``.
_MIN_RCOND = 1e-12


#: The last FIR regressor and its Gram factor (:func:`_fir_gram`), keyed on a digest of
#: the excitation and the ticks: one entry, kept only up to :data:`_GRAM_BYTES` (the
#: demo record's is 17 MB).
_GRAM_BYTES = 64 * 2**20
_GRAM: Recent[tuple[F, tuple[F, bool] | None]] = Recent(1)


def _fir_share(e: F, Ux: F, ticks: NDArray[np.int64], length: int, total: float) -> float:
    """Output-variance fraction of the residual ``e`` (at ``ticks``) that an FIR of
    ``length`` lags from the (fast) excitation ``Ux`` explains, minus ``length / K`` of
    the residual energy (the expected in-sample pick-up of noise).

    The FIR (lags ``0..L-1`` and a constant) is the least-squares fit of
    ``markov_general(Ux, e, L, arx_order=L, output_ticks=ticks)``, solved here by the
    normal equations ``Phi' Phi theta = Phi' e`` (Cholesky) instead of a QR of ``Phi``:
    the same unique solution for a full-rank ``Phi`` (rounding apart, ``cond(Phi)^2 eps``
    relative in ``theta``; the residual energy, stationary at the optimum, moves by the
    square of that), at a fifth of the cost for the 7 000 x 301 regressor of a demo
    record; a rank-deficient or ill-conditioned ``Phi`` (:data:`_MIN_RCOND`) gets the
    minimum-norm solution of a dense SVD least squares instead.
    """
    K, m = e.size, Ux.shape[1]
    # at most (K + 1) / (3 m + 1) lags: the K - L + 1 rows after the FIR's start must be
    # at least 3 L m (the test below); K // (3 m) left too few rows whenever the FIR was
    # cut to it (a 600-sample record: 401 rows for a 200-lag FIR), so no share at all
    L = int(min(length, max(1, (K + 1) // (3 * m + 1))))
    sel = ticks >= L - 1
    kk = ticks[sel]
    if kk.size < 3 * L * m or total <= 0:
        return float("nan")
    es = e[sel]
    if not (np.all(np.isfinite(es)) and np.all(np.isfinite(Ux))):
        return float("nan")
    Phi, fac = _fir_gram(Ux, kk, L)
    b = Phi.T @ es
    theta = (scipy.linalg.cho_solve(fac, b, check_finite=False) if fac is not None
             else np.linalg.lstsq(Phi, es, rcond=None)[0])
    if not np.all(np.isfinite(theta)):
        return float("nan")
    r = es - Phi @ theta
    ee = es - es.mean()
    res = float(np.sum(r ** 2))
    explained = float(np.sum(ee ** 2)) - res
    return (explained - L * m / ee.size * res) / total


def record_validation(sim: F, Y: F, U: F, ticks: NDArray[np.int64], *, warmup: int,
                      kind: str, fir_length: int, options: TrustOptions,
                      relative_to: Literal["output", "residual"] = "output",
                      driven: F | None = None) -> RecordValidation:
    """Judge the model output ``sim`` (at the measured samples) against ``Y`` (SISO).

    ``U`` is the excitation on the fast grid (means removed), ``ticks`` the samples'
    ticks.  Deviations from the means after ``warmup``.  ``relative_to``: the input-driven
    share is of the output's variance (a simulation) or of the residual's (a one-step
    prediction, see :class:`RecordValidation`).  ``driven``: the model's outputs (at the
    samples, one column each) from the Hermite square and cube of each input, for the
    nonlinearity test (:func:`nonlinear_test`); None: the model-output terms alone.
    """
    y, ym = Y[:, 0].astype(float), sim[:, 0].astype(float)
    w = int(min(warmup, max(0, y.size - 3 * MAX_LAG - 10)))
    yc, mc = y - y[w:].mean(), ym - ym[w:].mean()
    fit = float(fit_percent(yc[w:], mc[w:])[0]) if np.ptp(yc[w:]) > 0 else float("nan")
    e = yc - mc
    if y.size - w >= 3 * MAX_LAG + 10:
        ra = residual_tests(e[:, None], U[ticks], MAX_LAG, w)
        pw, pi = float(ra.whiteness_pvalue[0]), float(ra.independence_pvalue[0])
    else:
        pw = pi = float("nan")
    ew = e[w:] - e[w:].mean()
    total = float(np.sum(yc[w:] ** 2)) if relative_to == "output" else float(ew @ ew)
    share = _fir_share(e[w:], U, ticks[w:], fir_length, total) if np.isfinite(fit) \
        else float("nan")
    nl = (float("nan"),) * 3
    if relative_to == "residual":
        passed, reading = _one_step_reading(fit, share, pi)
    else:
        passed, reading = _simulation_reading(fit, share, options)
        if np.isfinite(fit) and y.size - w >= 3 * MAX_LAG + 10:
            nl = nonlinear_test(e[w:], mc[w:], None if driven is None else driven[w:],
                                total, inputs=U[ticks[w:]])
    return RecordValidation(fit=fit, kind=kind, warmup=w, samples=int(y.size - w),
                            white=bool(pw > 0.01), independent=bool(pi > 0.01),
                            whiteness_pvalue=pw, independence_pvalue=pi,
                            error_share=float(share), passed=passed, reading=reading,
                            nonlinear_share=nl[0], nonlinear_pvalue=nl[1],
                            nonlinear_of_residual=nl[2])


#: Lags (0, 1, 2) of each term of :func:`nonlinear_test`: a little dynamics around a
#: static nonlinearity (a sensor or an actuator with its own lag).
NL_LAGS = 3
#: Lags of the linear FIR in :func:`nonlinear_test`'s base model.
NL_FIR = 40
#: Level of :func:`nonlinear_test`'s F-test.
NL_LEVEL = 0.01


def hermite_terms(x: F) -> tuple[F, F]:
    """The probabilists' Hermite polynomials He2, He3 of ``x`` standardized: ``x^2 - 1``
    and ``x^3 - 3 x``, orthogonal to each other and to ``x`` for a Gaussian ``x``, so
    they carry what a linear term cannot."""
    sd = float(np.std(x))
    z = (x - x.mean()) / sd if sd > 0 else np.zeros_like(x)
    return z ** 2 - 1.0, z ** 3 - 3.0 * z


def _lags(b: F) -> list[F]:
    return [np.r_[np.zeros(k), b[:b.size - k]] for k in range(NL_LAGS)]


def nonlinear_test(e: F, model_out: F, driven: F | None, total: float,
                   inputs: F | None = None) -> tuple[float, float, float]:
    """How much of the residual ``e`` is a nonlinear function of the input: (share of the
    output energy ``total``, F-test p-value, share of the residual's energy).

    Nested least squares (a Billings-Voon-style test in regression form): the base is
    a constant, lags 0..2 of the model output ``m`` and an FIR of :data:`NL_FIR` lags of
    each column of ``inputs`` (the input at the samples: a linear misfit stays in the
    base instead of leaking into the nonlinear terms); the full model adds lags 0..2
    of He2(m), He3(m) (a static nonlinearity after the dynamics: a saturation, a
    square law) and of each column of ``driven`` (the model driven by He2/He3 of an
    input: a nonlinearity before the dynamics).  The energy the added terms explain,
    less their expected pick-up of noise (``q / K`` of the base residual), is the
    share.  A binary input (PRBS) has no He2 and its He3 is linear: those terms add
    nothing, as they should.  Measured (``tests/test_identification_nonlinear.py``):
    seeded linear plants at 2-30 % noise, right or under-fitted order, 0.01 % or less of
    the output variance; a square law, a saturation or a square-law input 4-14 %.
    """
    K = e.size
    m = model_out - model_out.mean()
    sd = float(np.std(m))
    if sd == 0 or K < 20 * NL_LAGS:
        return float("nan"), float("nan"), float("nan")
    h2, h3 = hermite_terms(m)
    base = [np.ones(K), *_lags(m / sd)]
    if inputs is not None:
        L = int(min(NL_FIR, K // 20))
        for j in range(inputs.shape[1]):
            x = inputs[:, j] - inputs[:, j].mean()
            base += [np.r_[np.zeros(k), x[:K - k]] for k in range(L)]
    extra = _lags(h2) + _lags(h3)
    if driven is not None:
        for j in range(driven.shape[1]):
            col = driven[:, j] - driven[:, j].mean()
            s = float(np.std(col))
            if s > 0:
                extra += _lags(col / s)
    B, X = np.column_stack(base), np.column_stack(extra)
    # the added terms' share by projection: one QR of the base, the added terms and the
    # residual projected off it, then a small least squares (two dense SVD solves of the
    # whole regressor cost 5x more on the exchanger's 2400 samples); a rank-deficient
    # base (a periodic input shorter than the FIR) is projected by least squares
    Q, R = np.linalg.qr(B)
    d = np.abs(np.diag(R))
    if d.size and d.min() > 1e-10 * d.max():
        rb, Xr = e - Q @ (Q.T @ e), X - Q @ (Q.T @ X)
        nb = B.shape[1]
    else:
        sol, _, nb, _ = np.linalg.lstsq(B, np.column_stack([e, X]), rcond=None)
        both = np.column_stack([e, X]) - B @ sol
        rb, Xr = both[:, 0], both[:, 1:]
    live = np.linalg.norm(Xr, axis=0) > 1e-8 * np.maximum(np.linalg.norm(X, axis=0), 1e-300)
    Xr = Xr[:, live]  # a term the base already holds (He3 of a binary input is linear)
    sb = float(rb @ rb)
    if not Xr.shape[1]:
        return (0.0, 1.0, 0.0) if sb > 0 and total > 0 else (float("nan"),) * 3
    coef, _, q, _ = np.linalg.lstsq(Xr, rb, rcond=None)
    rf = rb - Xr @ coef
    sf = float(rf @ rf)
    dof = K - int(nb) - int(q)
    if sb <= 0 or dof <= 0 or total <= 0 or q == 0:
        return float("nan"), float("nan"), float("nan")
    gain = max(sb - sf, 0.0)
    stat = (gain / q) / max(sf / dof, 1e-300)
    p = float(scipy.stats.f.sf(stat, q, dof))
    return float((gain - q / K * sb) / total), p, float(gain / sb)


def nonlinear_text(v: RecordValidation) -> str:
    """One line on :func:`nonlinear_test`'s numbers of ``v``."""
    if not np.isfinite(v.nonlinear_share):
        return "not tested"
    sig = v.nonlinear_pvalue < NL_LEVEL
    return (f"{100 * max(v.nonlinear_share, 0.0):.2g} % of the output variance "
            f"({100 * v.nonlinear_of_residual:.2g} % of the residual; F-test p = "
            f"{v.nonlinear_pvalue:.2g}: " + ("significant" if sig else "not significant")
            + ")")


def _simulation_reading(fit: float, share: float, options: TrustOptions
                        ) -> tuple[bool, str]:
    """(passed, reading) of a simulation: the input-driven share of the output variance
    at most ``options.error_share``."""
    passed = bool(np.isfinite(share) and share <= options.error_share)
    if not np.isfinite(share):
        return passed, (f"fit {fit:.1f} %; too few samples to test the residual against "
                        "the input: record longer to validate")
    if passed:
        return passed, (f"fit {fit:.1f} %: the residual holds no input-driven error beyond "
                        f"{100 * options.error_share:g} % of the output variance "
                        f"({100 * max(share, 0.0):.2g} %); what is left is noise or "
                        "disturbance, not model error")
    return passed, (f"fit {fit:.1f} %: {100 * share:.2g} % of the output variance is "
                    "input-driven error the model misses (above "
                    f"{100 * options.error_share:g} %): try another order, "
                    "MarkovOptions(event_estimator='output-error'), or a longer FIR "
                    "(MarkovOptions.fir_length)")


#: Level of the one-step residual's independence test (the same 1 % as
#: :attr:`RecordValidation.independent`).
ONE_STEP_LEVEL = 0.01


def _one_step_reading(fit: float, share: float, p_indep: float) -> tuple[bool, str]:
    """(passed, reading) of a one-step prediction: its residual independent of the input
    (the prewhitened cross-correlation test, :data:`ONE_STEP_LEVEL`).

    Why not the FIR share: the predictor leans on the measured output, so its residual
    is far below the output variance whether the model is right or not (a third-order
    unstable plant fitted at order 2: 0.09 % of it), and relative to the residual's own
    variance the share false-alarms under feedback, where past inputs carry past noise
    into a coloured residual (30 seeded closed-loop records of a second-order unstable
    plant, fitted at the right order: 6 above 5 %; the independence test: none below
    1 %, while it caught 27/30 and 19/30 of two under-fitted plants;
    ``tests/test_identification_unstable_evidence.py``).  The share is reported.
    """
    if not np.isfinite(p_indep):
        return False, (f"fit {fit:.1f} % (one-step); too few samples to test the residual "
                       "against the input: record longer to validate")
    what = (f"; the input's FIR explains {100 * max(share, 0.0):.2g} % of the residual's "
            "variance (reported, not judged: feedback biases it)") if np.isfinite(share) \
        else ""
    if p_indep > ONE_STEP_LEVEL:
        return True, (f"fit {fit:.1f} % (one-step): the residual is independent of the "
                      f"input (p = {p_indep:.2g}){what}")
    return False, (f"fit {fit:.1f} % (one-step): the residual still depends on the input "
                   f"(p = {p_indep:.2g} < {ONE_STEP_LEVEL:g}): the model misses input "
                   f"dynamics; try another order{what}")


def combine_validations(per: list[RecordValidation], names: list[str]
                        ) -> RecordValidation:
    """One :class:`RecordValidation` of several outputs, each judged on its own: the
    worst fit, the largest input-driven error, the smallest p-values; passed only when
    every output passes; the reading names each output's."""
    def worst(values: list[float], pick: Callable[[list[float]], float]) -> float:
        finite = [v for v in values if np.isfinite(v)]
        return float(pick(finite)) if finite else float("nan")

    pw = worst([v.whiteness_pvalue for v in per], min)
    pi = worst([v.independence_pvalue for v in per], min)
    reading = f"{len(per)} outputs, each judged: " + " | ".join(
        f"{n}: {v.reading}" for n, v in zip(names, per, strict=True))
    return RecordValidation(fit=worst([v.fit for v in per], min), kind=per[0].kind,
                            warmup=per[0].warmup, samples=min(v.samples for v in per),
                            white=all(v.white for v in per),
                            independent=all(v.independent for v in per),
                            whiteness_pvalue=pw, independence_pvalue=pi,
                            error_share=worst([v.error_share for v in per], max),
                            passed=all(v.passed for v in per), reading=reading,
                            nonlinear_share=worst([v.nonlinear_share for v in per], max),
                            nonlinear_pvalue=worst([v.nonlinear_pvalue for v in per], min),
                            nonlinear_of_residual=worst(
                                [v.nonlinear_of_residual for v in per], max))


def simulate_on_record(G: control.StateSpace, setup: str, route: str,
                       closed: control.StateSpace | None, Kd: control.StateSpace | None,
                       U: F, ticks: NDArray[np.int64] | None
                       ) -> tuple[F, str] | None:
    """Model output at every fast tick as the experiment ran it, and how; ``None`` where
    the loop cannot be simulated (general setup without ``K``)."""
    from vvtlab.identification._pem import simulate

    where = "at the output samples' ticks" if ticks is not None else "at every tick"
    if setup == "open-loop":
        A, B, C, D = (np.asarray(M, dtype=float) for M in (G.A, G.B, G.C, G.D))
        return simulate(A, B, C, D, U), f"plant simulated from the input, {where}"
    siso = G.ninputs == 1 and G.noutputs == 1
    if setup in ("controller", "compensator") and Kd is not None:
        exc = "reference" if setup == "controller" else "input"
        run = loop_output if siso else loop_output_mimo
        return (run(G, Kd, U, ticks, excitation=exc),
                f"closed loop through the known controller from the {exc}, the controller "
                f"holding the model output {where}")
    if setup == "general" and closed is not None and route == "formula":
        A, B, C, D = (np.asarray(M, dtype=float) for M in (closed.A, closed.B, closed.C,
                                                           closed.D))
        return (simulate(A, B, C, D, U),
                f"identified closed-loop model [H1 H2] from both excitations, {where}")
    return None


def band_checks(band: ResponseBand | None, options: TrustOptions, *, loop: bool
                ) -> tuple[list[str], list[str]]:
    """(reasons, checks) of the band's width at DC and, with a known controller (``loop``),
    at the crossover; an open-loop record has no crossover to design around."""
    if band is None:
        return [], ["no band"]
    if band.mimo:
        return _mimo_band_checks(band, options)
    rel = (band.upper - band.magnitude) / np.maximum(band.magnitude, 1e-300)
    i_x = int(np.argmin(np.abs(np.log(band.frequency / band.crossover))))
    out, checks = [], []
    where_all = [(0, f"DC ({band.frequency[0]:.3g} Hz)")]
    if loop:
        where_all.append((i_x, f"the crossover ({band.crossover:.3g} Hz)"))
    for i, where in where_all:
        w = float(rel[i])
        checks.append(f"band ±{100 * w:.2g} % at {where}")
        if not w <= options.band_width:
            out.append(f"the uncertainty band is ±{100 * w:.3g} % of |G| at {where}, wider "
                       f"than ±{100 * options.band_width:g} % (6 dB, a usual gain margin): "
                       "more periods, more excitation or less noise")
    return out, checks


def _mimo_band_checks(band: ResponseBand, options: TrustOptions
                      ) -> tuple[list[str], list[str]]:
    """Width at DC of each pair of a MIMO band, as a share of the plant's gain there.

    A pair's half-width is judged against ``||G(f_0)||_2`` (largest singular value of
    the data's plant response, :attr:`ResponseBand.mean_response`, at the lowest band
    frequency), not the pair's own ``|G_ij|``:
    an element error ``|dG_ij| <= ||dG||_2`` bounds what the pair adds to the matrix
    error a design sees, and a weak cross-coupling known to ±100 % of itself but 1 %
    of the plant's gain is no reason to distrust the model.  For a 1x1 plant the
    measure is the SISO one (with the data's ``|G|`` for the model's).  No crossover
    check: a loop of several channels has no single crossover; its margins are the
    design's and the validation's business.
    """
    gain = float(np.linalg.svd(band.mean_response[0], compute_uv=False)[0])
    half = (band.upper[0] - band.magnitude[0]) / max(gain, 1e-300)
    own = (band.upper[0] - band.magnitude[0]) / np.maximum(band.magnitude[0], 1e-300)
    p, m = half.shape
    where = f"DC ({band.frequency[0]:.3g} Hz)"
    pairs = ", ".join(f"y{i + 1}<-u{j + 1} ±{100 * half[i, j]:.2g} % "
                      f"(±{100 * own[i, j]:.2g} % of its own |G|)"
                      for i in range(p) for j in range(m))
    checks = [f"band at {where} per pair, as a share of the plant's gain "
              f"||G|| = {gain:.3g}: {pairs}",
              "no crossover check (MIMO: no single crossover; left to the design and "
              "the validation)"]
    out = []
    worst = np.unravel_index(int(np.nanargmax(half)), half.shape) if np.any(
        np.isfinite(half)) else (0, 0)
    w = float(half[worst])
    if not w <= options.band_width:
        out.append(f"the uncertainty band of y{worst[0] + 1}<-u{worst[1] + 1} is "
                   f"±{100 * w:.3g} % of the plant's gain ||G|| at {where}, wider than "
                   f"±{100 * options.band_width:g} % (6 dB, a usual gain margin): more "
                   "periods, more excitation or less noise")
    return out, checks


def disagreement(G: control.StateSpace, rival: control.StateSpace, band: ResponseBand,
                 name: str) -> tuple[float, float]:
    """(fraction of the band grid up to the crossover where ``|G| - |rival|`` exceeds
    the band's half-width, the largest relative difference there)."""
    f = band.frequency
    sel = f <= band.crossover
    a = np.abs(frequency_response_hz(G, f[sel])[:, 0, 0])
    b = np.abs(frequency_response_hz(rival, f[sel])[:, 0, 0])
    half = np.maximum((band.upper - band.magnitude)[sel], DISAGREE_FLOOR * a)
    out = np.abs(a - b) > half
    return float(np.mean(out)) if out.size else 0.0, float(np.max(np.abs(a - b) / a))

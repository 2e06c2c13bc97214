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

    def _summary(self) -> Summary:
        return Summary("RecordValidation", (
            ("fit", f"{self.fit:.1f} % ({self.kind})"),
            ("input-driven error", f"{100 * self.error_share:.2g} % of the output variance"),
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
                      relative_to: Literal["output", "residual"] = "output"
                      ) -> RecordValidation:
    """Judge the model output ``sim`` (at the measured samples) against ``Y`` (SISO).

    ``U`` is the excitation on the fast grid (means removed), ``ticks`` the samples'
    ticks.  Deviations from the means after ``warmup``.  ``relative_to``: the input-driven
    share is of the output's variance (a simulation) or of the residual's (a one-step
    prediction, see :class:`RecordValidation`).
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
    if relative_to == "residual":
        passed, reading = _one_step_reading(fit, share, pi)
    else:
        passed, reading = _simulation_reading(fit, share, options)
    return RecordValidation(fit=fit, kind=kind, warmup=w, samples=int(y.size - w),
                            white=bool(pw > 0.01), independent=bool(pi > 0.01),
                            whiteness_pvalue=pw, independence_pvalue=pi,
                            error_share=float(share), passed=passed, reading=reading)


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
                            passed=all(v.passed for v in per), reading=reading)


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

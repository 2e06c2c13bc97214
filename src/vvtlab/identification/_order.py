"""Order selection for ``identify(order=None)``: singular-value gap plus validation fit.

One rule for ``identify``, ``vvtlab identify --order auto`` and the demo.  General
inputs (issue 22 point 4): rolling-origin cross-validation of cheap (unrefined) models
and the one-standard-error rule (:func:`choose_by_folds`); elsewhere an in-sample or
single hold-out score and a tolerance (:func:`choose_order`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import control
import numpy as np
from numpy.typing import NDArray

from vvtlab.identification import _pem
from vvtlab.identification._cover import qmarkov_cover
from vvtlab.identification._general import markov_grow, reflect_unstable
from vvtlab.identification._lti import first_dc_gain, fit_percent
from vvtlab.identification._options import OrderSelection
from vvtlab.identification._pem import not_asymptotically_stable
from vvtlab.identification._stages import simulate_lti

__all__ = ["OrderChoice", "OrderScore"]


@dataclass(frozen=True)
class OrderScore:
    """One candidate order.

    Attributes
    ----------
    order : int
    fit : float
        Fit % (100 (1 - |y - y_model| / |y - mean y|)) of the recorded output,
        simulated from the recorded input (closed-loop model from ``r``, or the
        plant from the command ``u``).  ``"validation"`` criterion: the mean of
        ``fold_fits`` (rolling-origin cross-validation, each block scored by models
        fitted on the samples before it), or for an unstable plant the fit on the
        held-out tail (the model fitted on the rest, means removed); ``"in-sample"``:
        on the whole record, means removed.
    aic : float
        Akaike criterion ``N log(V) + 2 n_par`` of that error (cross-validation: ``V``
        the mean squared error over every held-out sample of the folds).
    stable : bool
        Every plant pole strictly inside the unit circle (cross-validation: of the
        unrefined plant fitted on the whole record, as ``dc``).
    stable_required : bool
        Stability is asked of the candidate: False when the Markov estimate grows
        (the data show an unstable plant).
    dc : float
        Plant DC gain (first channel pair).
    dc_sign_ok : bool
        Its sign equals the data's (the non-parametric DC of the estimate); True when
        that estimate is not credible (not checked, ``OrderChoice.dc_check``).
    fold_fits : tuple of float
        Cross-validation (general inputs, stable plant): the held-out fit % of each
        fold, oldest first; ``fit`` is their mean (over the folds whose output is not
        constant: NaN there).  Empty otherwise.
    standard_error : float
        Cross-validation: standard error of the mean fold-by-fold difference between
        the best order's fits and this order's (0 for the best); NaN otherwise.
    """

    order: int
    fit: float
    aic: float
    stable: bool
    dc: float
    dc_sign_ok: bool
    stable_required: bool = True
    fold_fits: tuple[float, ...] = ()
    standard_error: float = float("nan")

    @property
    def admissible(self) -> bool:
        """Stable (where the data show a stable plant) and with the data's DC sign."""
        return (self.stable or not self.stable_required) and self.dc_sign_ok


@dataclass(frozen=True)
class OrderChoice:
    """How the order was chosen (``Identification.order_choice``).

    Attributes
    ----------
    order : int
        Chosen order.
    suggested : int
        Order at the largest singular-value gap.
    data_dc : float
        Non-parametric DC gain of the plant from the Markov estimate; NaN when that
        estimate is not credible (then no DC sign is checked, ``dc_check`` says why).
    scores : tuple of OrderScore
        Every candidate.
    reason : str
    criterion : str
        How ``OrderScore.fit`` was measured: ``"validation"`` (held-out data: the
        rolling-origin folds, or one held-out tail for an unstable plant) or
        ``"in-sample"``, with the reason in ``reason``.
    dc_check : str
        Whether the DC sign was checked, and why not.
    best : int
        Cross-validation: the admissible order with the best mean fold fit (the
        chosen one is the smallest within one standard error of it); 0 otherwise.
    """

    order: int
    suggested: int
    data_dc: float
    scores: tuple[OrderScore, ...]
    reason: str
    criterion: str = "in-sample"
    dc_check: str = ""
    best: int = 0


def simulated_fit(model: control.StateSpace, U: NDArray[np.float64], Y: NDArray[np.float64],
                  ticks: NDArray[np.int64] | None) -> tuple[float, float]:
    """(fit %, AIC) of ``model`` simulated from ``U`` against ``Y`` (at ``ticks``)."""
    ym = simulate_lti(model, U - U.mean(axis=0))
    if ticks is not None:
        ym = ym[ticks]
    y = Y - Y.mean(axis=0)
    ym = ym - ym.mean(axis=0)
    if not np.all(np.isfinite(ym)):
        return float("-inf"), float("inf")
    fit = float(np.mean(fit_percent(y, ym)))
    v = float(np.mean((y - ym) ** 2))
    n = model.nstates
    npar = n * (n + model.ninputs + model.noutputs) + model.ninputs * model.noutputs
    aic = float(y.size * np.log(max(v, 1e-300)) + 2 * npar)
    return fit, aic


#: The data DC (sum of the Markov estimate) is credible only when its partial sums have
#: settled: over the last quarter of the lags they move by at most this fraction of the
#: final sum.  1/2: what is left then cannot flip the sign of a decaying response, while
#: a growing or still-ringing estimate (an unstable plant, a too short OKID horizon)
#: gives sums that wander by more than their value (-85 770 on the CD-player arm).
DC_SETTLED = 0.5


def dc_credibility(markov: NDArray[np.float64], channels: list[tuple[int, int]]
                   ) -> str | None:
    """Why the sum of ``markov`` (L, p, m) over these channels is no DC gain, or None."""
    L = markov.shape[0]
    if L < 8:
        return f"the Markov estimate has only {L} lags"
    if markov_grow(markov):
        return ("the Markov estimate grows (its last quarter is larger than its first): "
                "an unstable or unsettled response has no DC gain")
    q4 = L // 4
    for i, j in channels:
        ps = np.cumsum(markov[:, i, j])
        move = float(np.ptp(ps[L - q4:]))
        if not move <= DC_SETTLED * abs(float(ps[-1])):
            return (f"its partial sums have not settled (channel {i},{j}: they move by "
                    f"{move:.3g} over the last quarter of the lags, the sum is "
                    f"{float(ps[-1]):.3g})")
    return None


def choose_order(candidates: list[int], suggested: int, data_dc: float,
                 score: Callable[[int], tuple[control.StateSpace, float, float]],
                 rule: OrderSelection, *, criterion: str = "in-sample",
                 dc_check: str = "", how: str = "", require_stable: bool = True
                 ) -> OrderChoice:
    """Score every candidate; pick the admissible one by the rule (see :class:`OrderSelection`).

    ``score(n) -> (plant, fit, aic)``.  Admissible: a stable plant whose DC sign is the
    data's (not checked when ``data_dc`` is NaN: not credible).  Among them the best fit
    ``f*``; the singular-value-gap order is taken when admissible and within the
    tolerance (``rule.validation_tolerance`` for the ``"validation"`` criterion, else
    ``rule.tolerance``) of ``f*``, otherwise the smallest admissible order within it.
    No admissible candidate: the best fit, flagged in ``reason``.  ``how`` (how the
    fit was measured) and ``dc_check`` end the reason.
    """
    check_dc = bool(np.isfinite(data_dc) and data_dc != 0)
    scores = [_score(n, *score(n), data_dc, require_stable) for n in candidates]
    tail = "".join(f"; {x}" for x in (how, dc_check) if x)
    ok = [s for s in scores if s.admissible and np.isfinite(s.fit)]
    sign = ("stable " if require_stable else "") + (
        "order with the data's DC sign " if check_dc else "order ")
    if not ok:
        best = max(scores, key=lambda s: s.fit if np.isfinite(s.fit) else -np.inf)
        return OrderChoice(best.order, suggested, data_dc, tuple(scores),
                           f"no candidate order in {candidates[0]}..{candidates[-1]} is a "
                           f"{sign}"
                           + (f"({data_dc:+.3g}) " if check_dc else "")
                           + f"; order {best.order} has the best fit ({best.fit:.1f} %)"
                           + tail, criterion, dc_check)
    tol = rule.validation_tolerance if criterion == "validation" else rule.tolerance
    top = max(s.fit for s in ok)
    near = [s for s in ok if s.fit >= top - tol]
    gap = [s for s in near if s.order == suggested]
    pick = gap[0] if gap else min(near, key=lambda s: s.order)
    what = "held-out fit" if criterion == "validation" else "fit"
    if gap:
        why = (f"the largest singular-value gap is after state {suggested}, {what} "
               f"{pick.fit:.1f} % within {tol:g} points of the best ({top:.1f} %)")
    elif tol == 0:
        why = (f"the best {what} ({top:.1f} %) of the {'stable ' if require_stable else ''}"
               f"candidates{' with the data DC sign' if check_dc else ''}")
    else:
        why = (f"the smallest {sign}within {tol:g} points of the best {what} "
               f"({top:.1f} %): {pick.fit:.1f} %")
    if not gap:
        g = [s for s in scores if s.order == suggested]
        why += (f"; the gap order {suggested} " + (
            f"{'is not admissible' if not g[0].admissible else 'fits'} {g[0].fit:.1f} %"
            if g else "is above the candidates"))
    return OrderChoice(pick.order, suggested, data_dc, tuple(scores),
                       f"order {pick.order}: {why}{tail}", criterion, dc_check)


def _score(n: int, G: control.StateSpace, fit: float, aic: float, data_dc: float,
           require_stable: bool, **more: object) -> OrderScore:
    """Candidate ``n`` with plant ``G``: its stability and DC sign beside the score."""
    poles = np.asarray(G.poles(), dtype=complex) if G.nstates else np.zeros(0)
    # a pole within UNIT_CIRCLE_MARGIN of |z| = 1 is not stable, whichever side rounding
    # puts it (the same rule as identify's "unstable" warning)
    stable = (not not_asymptotically_stable(float(np.max(np.abs(poles), initial=0.0)))
              if G.dt else bool(np.all(poles.real < 0)))
    dc = first_dc_gain(G)
    check_dc = bool(np.isfinite(data_dc) and data_dc != 0)
    sign_ok = (bool(np.isfinite(dc) and np.sign(dc) == np.sign(data_dc)) if check_dc
               else True)
    return OrderScore(n, fit, aic, stable, dc, sign_ok, require_stable,
                      **more)  # type: ignore[arg-type]


# ------------------------------------------------------------------ cross-validation


def unrefined_response(markov: NDArray[np.float64], q: int, n: int, U: NDArray[np.float64],
                       Y: NDArray[np.float64], *, stable: bool, max_radius: float,
                       feedthrough: bool) -> NDArray[np.float64]:
    """Output over all of ``U`` of the order-``n`` COVER model of ``markov``, its
    unstable poles reflected when ``stable`` (as :func:`refine_general` does), ``B``,
    ``D``, the initial state and an output offset fitted by least squares on the
    ``len(Y)`` first samples (``Y`` is the training output, ``U`` runs beyond it): the
    unrefined model of ``GeneralOptions(refine="none")``, simulated from the record's
    start past the training part.  Raises ``ValueError`` for an order above the
    rank of the Markov estimate."""
    cov = qmarkov_cover(markov, q, n).model
    A, C = np.asarray(cov.A, dtype=float), np.asarray(cov.C, dtype=float)
    if stable:
        A, _ = reflect_unstable(A, max_radius)
    sizes, th, Cb = _pem.to_blocks(A, C)
    m, k = U.shape[1], Y.shape[0]
    lin = _pem.fit_linear(th, sizes, Cb, U[:k], Y, None, feedthrough_inputs=m,
                          feedthrough=feedthrough)
    Phi = _pem.regressors(th, sizes, Cb, U, feedthrough_inputs=m)
    coef = np.concatenate([lin.B.ravel(), lin.D.ravel(), lin.x0])
    with np.errstate(over="ignore", invalid="ignore"):
        return np.asarray(Phi @ coef + lin.offset)


#: A held-out block whose output moves by less than this fraction of the training part's
#: (standard deviations) is constant to rounding (the fit % divides by that motion): 1e-9
#: is far below any measurement's resolution (a 16-bit converter resolves 1.5e-5 of its
#: range) and far above the rounding of removing a mean (1e-16).
QUIET = 1e-9


@dataclass(frozen=True)
class Fold:
    """One rolling origin: the Markov estimate of the first ``n_fit`` samples alone;
    samples ``n_fit .. n_end - 1`` are scored."""

    markov: NDArray[np.float64]
    n_fit: int
    n_end: int


def fold_fits(folds: list[Fold], U: NDArray[np.float64], Y: NDArray[np.float64], q: int,
              candidates: list[int], *, stable: bool, max_radius: float, feedthrough: bool
              ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(fits (folds, candidates) in %, squared errors summed) of every candidate on every
    fold (:func:`unrefined_response`); ``-inf`` for a model that is not finite there
    or whose order exceeds the fold's rank.  Fit as :func:`fit_percent` against the
    block's output about its own mean (a block whose output is constant, to
    :data:`QUIET`: NaN)."""
    fits = np.full((len(folds), len(candidates)), -np.inf)
    sse = np.full(fits.shape, np.inf)
    for i, f in enumerate(folds):
        Uc = U[:f.n_end] - U[:f.n_fit].mean(axis=0)
        y0 = Y[:f.n_fit].mean(axis=0)
        yb = Y[f.n_fit:f.n_end] - y0
        den = np.linalg.norm(yb - yb.mean(axis=0), axis=0)
        ref = np.std(Y[:f.n_fit], axis=0) * np.sqrt(yb.shape[0])
        if np.any(den <= QUIET * ref):
            fits[i] = np.nan
            continue
        for j, n in enumerate(candidates):
            try:
                ym = unrefined_response(f.markov, q, n, Uc, Y[:f.n_fit] - y0, stable=stable,
                                        max_radius=max_radius, feedthrough=feedthrough)
            except (ValueError, np.linalg.LinAlgError):
                continue
            e = yb - ym[f.n_fit:]
            if np.all(np.isfinite(e)):
                fits[i, j] = float(np.mean(100.0 * (1.0 - np.linalg.norm(e, axis=0) / den)))
                sse[i, j] = float(np.sum(e ** 2))
    return fits, sse


def one_standard_error(fits: NDArray[np.float64], admissible: list[bool]
                       ) -> tuple[int | None, int | None, NDArray[np.float64]]:
    """(chosen, best, standard errors): column indices of ``fits`` (folds, candidates).

    The one-standard-error rule (Hastie, Tibshirani & Friedman, *The Elements of
    Statistical Learning*, 2nd ed., sec. 7.10): ``best`` has the largest mean fold fit
    among the admissible candidates; the chosen one is the first (smallest) admissible
    candidate whose mean is at least the best's minus one standard error.  That error
    is of the mean of the fold-by-fold differences ``fits[:, best] - fits[:, j]``
    (``std(ddof=1) / sqrt(folds)``): the blocks of one record differ in how hard they
    are to fit, which moves every order alike and is no uncertainty of the comparison.
    Folds with a NaN (constant output) are dropped; (None, None, ...) when fewer than
    two remain or no admissible candidate has a finite mean.
    """
    F = fits[~np.any(np.isnan(fits), axis=1)]
    se = np.full(fits.shape[1], np.nan)
    if F.shape[0] < 2:
        return None, None, se
    mean = F.mean(axis=0)
    ok = [j for j in range(F.shape[1]) if admissible[j] and np.isfinite(mean[j])]
    if not ok:
        return None, None, se
    best = max(ok, key=lambda j: mean[j])
    for j in ok:
        d = F[:, best] - F[:, j]
        se[j] = float(np.std(d, ddof=1) / np.sqrt(F.shape[0]))
    pick = min(j for j in ok if mean[j] >= mean[best] - se[j])
    return pick, best, se


def choose_by_folds(candidates: list[int], suggested: int, data_dc: float,
                    plant: Callable[[int], control.StateSpace], fits: NDArray[np.float64],
                    sse: NDArray[np.float64], scored: list[int], *, dc_check: str = "",
                    how: str = "", require_stable: bool = True) -> OrderChoice:
    """The order by :func:`one_standard_error` on the fold fits (folds, candidates).

    ``plant(n)`` is the order-``n`` plant fitted on the whole record (unrefined) whose
    stability and DC sign make the candidate admissible, as in :func:`choose_order`.
    ``sse`` (summed squared held-out errors, same shape) and ``scored`` (held-out
    output samples of each fold) give each candidate's AIC.  No admissible candidate with a finite
    score, or fewer than two usable folds: the best mean fit, flagged in ``reason``.
    """
    usable = ~np.any(np.isnan(fits), axis=1)  # a fold with a constant output is dropped
    mean = (np.mean(fits[usable], axis=0) if usable.any()
            else np.full(fits.shape[1], np.nan))
    total = np.sum(sse[usable], axis=0)
    n_scored = max(int(np.sum(np.asarray(scored)[usable])), 1)
    prelim = []
    for j, n in enumerate(candidates):
        G = plant(n)
        npar = n * (n + G.ninputs + G.noutputs) + G.ninputs * G.noutputs
        aic = (float(n_scored * np.log(max(total[j] / n_scored, 1e-300)) + 2 * npar)
               if np.isfinite(total[j]) else float("inf"))
        prelim.append(_score(n, G, float(mean[j]), aic, data_dc, require_stable,
                             fold_fits=tuple(float(x) for x in fits[:, j])))
    pick, best, se = one_standard_error(fits, [s.admissible for s in prelim])
    scores = tuple(OrderScore(**{**s.__dict__, "standard_error": float(se[j])})
                   for j, s in enumerate(prelim))
    dropped = int(np.sum(~usable))
    tail = "".join(f"; {x}" for x in (how, dc_check) if x) + (
        f"; {dropped} of {fits.shape[0]} folds dropped (constant output)" if dropped else "")
    listing = "mean held-out fits " + ", ".join(
        f"{s.order}: {s.fit:.1f} %" for s in scores)
    check_dc = bool(np.isfinite(data_dc) and data_dc != 0)
    adm = ", ".join((["stable"] if require_stable else []) +
                    (["with the data's DC sign"] if check_dc else []))
    cand = f"candidates ({adm})" if adm else "candidates"
    if pick is None or best is None:
        fin = [s for s in scores if np.isfinite(s.fit)]
        top = max(fin, key=lambda s: s.fit) if fin else scores[0]
        why = ("fewer than two folds have a varying output" if not fin or
               np.sum(usable) < 2 else
               f"none of the {cand} in {candidates[0]}..{candidates[-1]} has a finite "
               "score")
        return OrderChoice(top.order, suggested, data_dc, scores,
                           f"order {top.order}: {why}; it has the best mean held-out fit "
                           f"({top.fit:.1f} %); {listing}{tail}", "validation", dc_check,
                           top.order)
    P, B = scores[pick], scores[best]
    if pick == best:
        lower = [s for s in scores[:pick] if s.admissible and np.isfinite(s.fit)]
        why = (f"the best cross-validated held-out fit ({B.fit:.1f} %) of the {cand}"
               + (f"; no smaller order is within one standard error of it (order "
                  f"{lower[-1].order}: {lower[-1].fit:.1f} %, standard error "
                  f"{lower[-1].standard_error:.2g} points)" if lower else ""))
    else:
        why = (f"the smallest of the {cand} whose cross-validated held-out fit "
               f"({P.fit:.1f} %) is within one standard error ({P.standard_error:.2g} "
               f"points, of its fold-by-fold difference) of the best, order {B.order} "
               f"({B.fit:.1f} %)")
    g = [s for s in scores if s.order == suggested]
    gap = (f"the singular-value gap order {suggested} "
           + (f"fits {g[0].fit:.1f} %" if g else "is above the candidates"))
    return OrderChoice(P.order, suggested, data_dc, scores,
                       f"order {P.order}: {why} (one-standard-error rule); {listing}; "
                       f"{gap}{tail}", "validation", dc_check, B.order)

"""Order selection for ``identify(order=None)``: singular-value gap plus validation fit.

One rule for ``identify``, ``vvtlab identify --order auto`` and the demo.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import control
import numpy as np
from numpy.typing import NDArray

from vvtlab.identification._general import markov_grow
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
        plant from the command ``u``), both means removed: on the held-out tail for
        the ``"validation"`` criterion (the model fitted on the rest), else on the
        whole record.
    aic : float
        Akaike criterion ``N log(V) + 2 n_par`` of that simulation error.
    stable : bool
        Every plant pole strictly inside the unit circle.
    stable_required : bool
        Stability is asked of the candidate: False when the Markov estimate grows
        (the data show an unstable plant).
    dc : float
        Plant DC gain (first channel pair).
    dc_sign_ok : bool
        Its sign equals the data's (the non-parametric DC of the estimate); True when
        that estimate is not credible (not checked, ``OrderChoice.dc_check``).
    """

    order: int
    fit: float
    aic: float
    stable: bool
    dc: float
    dc_sign_ok: bool
    stable_required: bool = True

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
        How ``OrderScore.fit`` was measured: ``"validation"`` (held-out tail) or
        ``"in-sample"``, with the reason in ``reason``.
    dc_check : str
        Whether the DC sign was checked, and why not.
    """

    order: int
    suggested: int
    data_dc: float
    scores: tuple[OrderScore, ...]
    reason: str
    criterion: str = "in-sample"
    dc_check: str = ""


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
    scores = []
    for n in candidates:
        G, fit, aic = score(n)
        poles = np.asarray(G.poles(), dtype=complex) if G.nstates else np.zeros(0)
        # a pole within UNIT_CIRCLE_MARGIN of |z| = 1 is not stable, whichever side rounding
        # puts it (the same rule as identify's "unstable" warning)
        stable = (not not_asymptotically_stable(float(np.max(np.abs(poles), initial=0.0)))
                  if G.dt else bool(np.all(poles.real < 0)))
        dc = first_dc_gain(G)
        sign_ok = (bool(np.isfinite(dc) and np.sign(dc) == np.sign(data_dc)) if check_dc
                   else True)
        scores.append(OrderScore(n, fit, aic, stable, dc, sign_ok, require_stable))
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

"""Order selection for ``identify(order=None)``: singular-value gap plus validation fit.

One rule for ``identify``, ``vvtlab identify --order auto`` and the demo.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import control
import numpy as np
from numpy.typing import NDArray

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
        plant from the command ``u``), both means removed.
    aic : float
        Akaike criterion ``N log(V) + 2 n_par`` of that simulation error.
    stable : bool
        Every plant pole strictly inside the unit circle.
    dc : float
        Plant DC gain (first channel pair).
    dc_sign_ok : bool
        Its sign equals the data's (the non-parametric DC of the estimate).
    """

    order: int
    fit: float
    aic: float
    stable: bool
    dc: float
    dc_sign_ok: bool

    @property
    def admissible(self) -> bool:
        """Stable and with the data's DC sign."""
        return self.stable and self.dc_sign_ok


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
        Non-parametric DC gain of the plant from the Markov estimate.
    scores : tuple of OrderScore
        Every candidate.
    reason : str
    """

    order: int
    suggested: int
    data_dc: float
    scores: tuple[OrderScore, ...]
    reason: str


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


def choose_order(candidates: list[int], suggested: int, data_dc: float,
                 score: Callable[[int], tuple[control.StateSpace, float, float]],
                 rule: OrderSelection) -> OrderChoice:
    """Score every candidate; pick the admissible one by the rule (see :class:`OrderSelection`).

    ``score(n) -> (plant, fit, aic)``.  Admissible: a stable plant whose DC sign is the
    data's.  Among them the best fit ``f*``; the singular-value-gap order is taken when
    admissible and within ``rule.tolerance`` of ``f*``, otherwise the smallest admissible
    order within it.  No admissible candidate: the best fit, flagged in ``reason``.
    """
    scores = []
    for n in candidates:
        G, fit, aic = score(n)
        poles = np.asarray(G.poles(), dtype=complex) if G.nstates else np.zeros(0)
        # a pole within UNIT_CIRCLE_MARGIN of |z| = 1 is not stable, whichever side rounding
        # puts it (the same rule as identify's "unstable" warning)
        stable = (not not_asymptotically_stable(float(np.max(np.abs(poles), initial=0.0)))
                  if G.dt else bool(np.all(poles.real < 0)))
        dc = first_dc_gain(G)
        sign_ok = bool(np.isfinite(dc) and np.sign(dc) == np.sign(data_dc))
        scores.append(OrderScore(n, fit, aic, stable, dc, sign_ok))
    ok = [s for s in scores if s.admissible and np.isfinite(s.fit)]
    if not ok:
        best = max(scores, key=lambda s: s.fit if np.isfinite(s.fit) else -np.inf)
        return OrderChoice(best.order, suggested, data_dc, tuple(scores),
                           f"no candidate order in {candidates[0]}..{candidates[-1]} gives a "
                           "stable plant with the data's DC sign "
                           f"({data_dc:+.3g}); order {best.order} has the best fit "
                           f"({best.fit:.1f} %)")
    top = max(s.fit for s in ok)
    near = [s for s in ok if s.fit >= top - rule.tolerance]
    gap = [s for s in near if s.order == suggested]
    pick = gap[0] if gap else min(near, key=lambda s: s.order)
    why = (f"the largest singular-value gap is after state {suggested}" if gap else
           f"the smallest stable order with the data's DC sign within {rule.tolerance:g} "
           f"fit-% of the best ({top:.1f} %)")
    if not gap:
        why += f"; the gap order {suggested} was not admissible or fitted worse"
    return OrderChoice(pick.order, suggested, data_dc, tuple(scores),
                       f"order {pick.order}: {why}")

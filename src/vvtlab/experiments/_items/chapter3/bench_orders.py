"""Item fig3-13: the model-order selection diagram of the bench identification at
1500 rpm (Fig. 3-13), judged on the thesis's three statements about it.

The diagram is the decreasing eigenvalues of the q-Markov COVER data matrix of the Table
3-2 experiment that item table3-2-3-3 runs (``bench_identification._table3_2_runs``,
cached there), with the output covariances measured from the data as the thesis's tool
forms them (issue 23, item table3-3-engine-mode); the diagram of vvtlab's default
covariances (from the Markov parameters,
:attr:`vvtlab.identification.Identification.singular_values`) is shown beside.  A gap is
``log10(s_k / s_(k+1))``, in decades.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from vvtlab.experiments._checklist import Claim, ItemContext, ItemResult, judge, reproduction_item
from vvtlab.experiments._items.chapter3._common import _fig
from vvtlab.experiments._items.chapter3.bench_identification import _table3_2_runs
from vvtlab.experiments._items.chapter3.engine_mode import data_cover_numbers
from vvtlab.identification import suggest_order

__all__ = ["OrderNumbers", "item_fig3_13", "order_claims", "order_numbers"]

#: Orders the thesis's reasoning weighs beyond the dominant first-order one (it compares the
#: gaps after 2 and 4 and keeps "the model order low"; Table 3-2's orders are 2 and 4).
_LOW_ORDERS = (2, 3, 4, 5, 6)
_SPEEDS = (1000.0, 1500.0)


@dataclass(frozen=True)
class OrderNumbers:
    """Data-matrix eigenvalues (decreasing) by rpm, and the order each experiment realized
    (the Table 3-2 setting, not a result)."""

    singular_values: Mapping[float, tuple[float, ...]]
    order_used: Mapping[float, int]
    markov_singular_values: Mapping[float, tuple[float, ...]]

    def gaps(self, rpm: float) -> tuple[float, ...]:
        """``gaps[k - 1]`` = the gap after state ``k``, decades, over the positive
        eigenvalues (the dots of the thesis's log-scale chart: a data matrix formed from
        measured covariances can have eigenvalues at or below 0, which have no dot)."""
        s = np.asarray(self.singular_values[rpm], dtype=float)
        s = s[s > 0]
        return tuple(float(g) for g in np.log10(s[:-1] / s[1:]))

    def largest_gap_order(self, rpm: float) -> int:
        """vvtlab's rule (:func:`vvtlab.identification.suggest_order`): the largest gap
        (between dots of the chart, as :meth:`gaps`)."""
        s = np.asarray(self.singular_values[rpm], dtype=float)
        return suggest_order(s[s > 0])

    def low_order_choice(self, rpm: float) -> int:
        """The thesis's reasoning: the largest gap after an order in :data:`_LOW_ORDERS`."""
        g = self.gaps(rpm)
        return max(_LOW_ORDERS, key=lambda k: g[k - 1])


def order_numbers(seed: int) -> OrderNumbers:
    """The order-selection diagrams of the Table 3-2 experiments."""
    runs = dict(zip(_SPEEDS, _table3_2_runs(seed), strict=True))
    return OrderNumbers(
        singular_values=data_cover_numbers(seed).singular_values,
        order_used={r: int(b.ident.order) for r, b in runs.items()},
        markov_singular_values={r: tuple(float(x) for x in b.ident.singular_values)
                                for r, b in runs.items()})


def order_claims(n: OrderNumbers) -> tuple[Claim, ...]:
    """Fig. 3-13's three statements, judged on vvtlab's 1500 rpm diagram."""
    g = n.gaps(1500.0)
    return (
        Claim("1500 rpm: the diagram's largest gap falls after state", thesis=1,
              vvtlab=n.largest_gap_order(1500.0), rule="within", bound=0,
              reason="§3.6.1: 'a dominant first order dynamic because the order index chart "
                     "has the largest gap between the first and second dots'; an index, so "
                     "exactly"),
        Claim("1500 rpm: gap 4→5 minus gap 2→3, decades", vvtlab=g[3] - g[1],
              rule="at_least", bound=0.0,
              reason="'the gap between fourth and fifth dots is larger than the gap between "
                     "second and third dots'; any positive difference"),
        Claim("1500 rpm: order by the thesis's reasoning (largest gap after orders 2-6)",
              thesis=4, vvtlab=n.low_order_choice(1500.0), rule="within", bound=0,
              reason="'the order of the identified model was selected to be four in order to "
                     "keep the model order low without losing major system dynamics': the "
                     "largest gap beyond the dominant first-order one among orders 2-6; an "
                     "order, so exactly"),
    )


def _order_rows(n: OrderNumbers) -> list[tuple[str, ...]]:
    rows: list[tuple[str, ...]] = [("rpm", "eigenvalues / largest (first 8)",
                                    "gaps after states 1-7, decades", "largest-gap order",
                                    "order by the thesis's reasoning", "order realized")]
    for r in _SPEEDS:
        s = np.asarray(n.singular_values[r][:8])
        rows.append((f"{r:g}", " ".join(f"{x:.3g}" for x in s / s[0]),
                     " ".join(f"{x:.2f}" for x in n.gaps(r)[:7]), str(n.largest_gap_order(r)),
                     str(n.low_order_choice(r)), str(n.order_used[r])))
    for r in _SPEEDS:
        m = np.maximum(np.asarray(n.markov_singular_values[r][:9]), 1e-300)
        rows.append((f"{r:g}, covariances from Markov (vvtlab's default)",
                     " ".join(f"{x:.3g}" for x in m[:8] / m[0]),
                     " ".join(f"{x:.2f}" for x in np.log10(m[:-1] / m[1:])[:7]), "", "",
                     str(n.order_used[r])))
    rows.append(("thesis 1500", "(figure only)", "largest after 1; 4→5 larger than 2→3", "1",
                 "4", "4"))
    return rows


def _order_values(n: OrderNumbers) -> dict[str, float]:
    v: dict[str, float] = {}
    for r in _SPEEDS:
        s = n.singular_values[r]
        v.update({f"{r:g} rpm eigenvalue {k + 1}": s[k] for k in range(min(10, len(s)))})
        v.update({f"{r:g} rpm gap after {k + 1}, decades": x
                  for k, x in enumerate(n.gaps(r)[:9])})
        v[f"{r:g} rpm largest-gap order"] = n.largest_gap_order(r)
        v[f"{r:g} rpm order by the thesis's reasoning"] = n.low_order_choice(r)
        v[f"{r:g} rpm order realized (Table 3-2 setting)"] = n.order_used[r]
    return v


def _order_figure(ctx: ItemContext, n: OrderNumbers) -> tuple[str, ...]:
    def draw(path: Any) -> None:
        from vvtlab.plotting import plot_singular_values

        plot_singular_values(n.singular_values[1500.0], chosen=n.order_used[1500.0],
                             suggested=n.largest_gap_order(1500.0), max_shown=20, path=path,
                             title="Order selection at 1500 rpm, 60 psi (Fig. 3-13), "
                                   "virtual bench")

    return _fig(ctx, "fig3-13_order_selection.png", draw)


def _order_render(n: OrderNumbers, claims: Sequence[Claim],
                  figures: tuple[str, ...]) -> ItemResult:
    g15, g10 = n.gaps(1500.0), n.gaps(1000.0)
    return ItemResult(
        "fig3-13",
        thesis="1500 rpm: largest gap after the 1st dot (a dominant first-order dynamic), the "
               "gap 4→5 larger than 2→3, order 4 chosen",
        vvtlab=f"1500 rpm: largest gap after state {n.largest_gap_order(1500.0)}, gap 4→5 "
               f"{g15[3]:.2f} vs 2→3 {g15[1]:.2f} decades, the thesis's reasoning gives order "
               f"{n.low_order_choice(1500.0)} (1000 rpm: largest gap after state "
               f"{n.largest_gap_order(1000.0)}, 4→5 {g10[3]:.2f} vs 2→3 {g10[1]:.2f}, order "
               f"{n.low_order_choice(1000.0)})",
        verdict=judge(claims), claims=tuple(claims), values=_order_values(n),
        table=tuple(_order_rows(n)), figures=figures,
        explanation=(
            "The diagram of the Table 3-2 experiment of item table3-2-3-3 (PRBS order 13, "
            "P = 0.1 V/°, 60 psi; q = 60 at 1500 rpm, 90 at 1000 rpm): the eigenvalues of "
            "the COVER data matrix, decreasing, the thesis's 'diagonal elements of the Schur "
            "decomposition', with the output covariances measured from the data (the "
            "thesis's tool; the rows 'from Markov' show vvtlab's default, whose diagram "
            "has no engine-cycle pair). Gaps in decades. The thesis's order 4 is the experiment's "
            "setting in vvtlab too, so it is not evidence; what is judged is whether "
            "vvtlab's diagram shows the thesis's shape and would lead the thesis's reasoning "
            "to order 4. "
            + ("It does." if judge(claims) != "differs" else
               "It does not: " + "; ".join(
                   f"{c.name} {c.vvtlab:.3g}" + (f" (thesis {c.thesis:g})"
                                               if np.isfinite(c.thesis) else "")
                   for c in claims if not c.passes) + ".")
            + " The 1000 rpm diagram (the thesis prints none) is shown beside: there the "
              "largest gap falls after state "
            + f"{n.largest_gap_order(1000.0)} and the gap 4→5 is "
            + ("larger" if g10[3] > g10[1] else "smaller") + " than 2→3."))


@reproduction_item("fig3-13")
def item_fig3_13(ctx: ItemContext) -> Sequence[ItemResult]:
    """Fig. 3-13: the order-selection diagram at 1500 rpm."""
    n = order_numbers(ctx.seed)
    return [_order_render(n, order_claims(n), _order_figure(ctx, n))]

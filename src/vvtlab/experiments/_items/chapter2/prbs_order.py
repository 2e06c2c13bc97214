"""Reproduction item (2.16)-(2.17): a higher PRBS order reduces the low-frequency error."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from vvtlab._thesis_data import EQ_2_17
from vvtlab.experiments._checklist import (
    Claim,
    ItemContext,
    ItemResult,
    judge,
    reproduction_item,
)
from vvtlab.experiments._items.chapter2._common import G1, gain_ratio, printed_tf, run_case

_PRBS_ORDERS = (9, 11, 13)


@dataclass(frozen=True)
class _PrbsOrderNumbers:
    """(2.16)-(2.17): |Ĝ/G| at 0.01 Hz of the thesis's n = 11 model and of vvtlab's models
    at each PRBS order (first-order plant, PI, compensator setup)."""

    thesis_n11: float
    vvtlab: Mapping[int, float]


def _prbs_order_compute() -> tuple[_PrbsOrderNumbers, dict[str, object]]:
    thesis_217 = printed_tf(*EQ_2_17)
    bode: dict[str, object] = {"true G1": G1, "thesis (2.17), n = 11": thesis_217}
    ratios: dict[int, float] = {}
    for n in _PRBS_ORDERS:
        res = run_case("G1", "PI", "compensator", prbs_order=n, cancel=False)
        ratios[n] = gain_ratio(res.continuous, G1)
        bode[f"vvtlab, n = {n}"] = res.continuous
    return _PrbsOrderNumbers(gain_ratio(thesis_217, G1), ratios), bode


def _prbs_order_claims(n: _PrbsOrderNumbers) -> list[Claim]:
    """The thesis column: the error falls as the order rises (9 -> 11, and 13 no worse),
    and the n = 11 number against the thesis's 0.949 — on the thesis's own metric, the
    low-frequency error |Ĝ/G - 1| at 0.01 Hz, vvtlab's must be at most the thesis's."""
    e9, e11, e13 = (abs(n.vvtlab[k] - 1) for k in _PRBS_ORDERS)
    th11 = abs(n.thesis_n11 - 1)
    return [
        Claim("error n = 11 minus error n = 9", vvtlab=e11 - e9, rule="at_most", bound=0.0,
              reason="'the error decreases as the PRBS order increases' (Fig. 2-10)"),
        Claim("error n = 13 minus error n = 11", vvtlab=e13 - e11, rule="at_most", bound=1e-9,
              reason="no rise from 11 to 13 (1e-9: round-off of an error already ~1e-5)"),
        Claim("n = 11: |Ĝ/G - 1| at 0.01 Hz", vvtlab=e11, thesis=th11, rule="at_most",
              bound=th11, kind="better",
              reason=f"the thesis's own n = 11 error ({n.thesis_n11:.3f} -> {th11:.3f}); as a "
                     f"match of 0.949 vvtlab's {n.vvtlab[11]:.4f} would differ: its periodic "
                     "estimator has no O(1/m) correlation bias"),
    ]


def _prbs_order_render(n: _PrbsOrderNumbers, claims: list[Claim],
                       figures: tuple[str, ...]) -> ItemResult:
    rows: list[tuple[str, ...]] = [("PRBS order", "thesis |Ĝ/G| at 0.01 Hz",
                                    "vvtlab |Ĝ/G| at 0.01 Hz", "vvtlab error %")]
    values: dict[str, float] = {"|Ĝ/G| n=11.thesis": n.thesis_n11}
    for k, r in n.vvtlab.items():
        values[f"|Ĝ/G| n={k}.vvtlab"] = r
        values[f"error % n={k}"] = 100 * abs(r - 1)
        rows.append((str(k), f"{n.thesis_n11:.3f}" if k == 11 else "", f"{r:.4f}",
                     f"{100 * abs(r - 1):.3g}"))
    return ItemResult(
        "eq2.16-2.17",
        thesis=f"n = 11: |Ĝ/G|(0.01 Hz) = {n.thesis_n11:.3f}; error falls as n rises",
        vvtlab="error " + " → ".join(f"{100 * abs(r - 1):.3g} %" for r in n.vvtlab.values())
               + " for n = 9, 11, 13",
        verdict=judge(claims), claims=tuple(claims), values=values,
        explanation=("The low-frequency error is the folding of the slow closed-loop mode "
                     "beyond one PRBS period (thesis §2.4.5, eq. 2.16-2.17); it falls as the "
                     "order rises, "
                     "as the thesis found. With the exact periodic estimator vvtlab's error "
                     "vanishes at n = 11 where the thesis's (correlation with O(1/m) bias) "
                     "still shows a small drop: at n = 11 vvtlab's |Ĝ/G| at 0.01 Hz is "
                     f"{n.vvtlab[11]:.4f} against the thesis's {n.thesis_n11:.3f}, better on the "
                     "thesis's own metric."),
        table=tuple(rows), figures=figures)


def _prbs_order_figure(ctx: ItemContext, bode: Mapping[str, object]) -> tuple[str, ...]:
    if not ctx.figures:
        return ()
    from vvtlab.plotting import plot_bode_comparison

    fig = "figures/eq2.16-2.17.png"
    plot_bode_comparison(dict(bode), f_min=0.002, f_max=20.0, path=ctx.path(fig),
                         title="Effect of the PRBS order (PI, compensator setup)")
    return (fig,)


@reproduction_item("eq2.16-2.17")
def item_eq2_16_2_17(ctx: ItemContext) -> list[ItemResult]:
    """(2.16)-(2.17): a higher PRBS order reduces the low-frequency error."""
    numbers, bode = _prbs_order_compute()
    figures = _prbs_order_figure(ctx, bode)
    return [_prbs_order_render(numbers, _prbs_order_claims(numbers), figures)]

"""Item fig3-24-effort: the control effort of OCC vs PI (and LPV) on the bench
(Figs 3-24, 3-26) and on the dyno (Fig. 3-32), judged claim by claim.

Effort is :attr:`vvtlab.metrics.StepMetrics.effort_rms`: the RMS of ``u - u_final`` over
each step's window (4 s, ``u_final`` the mean command of its last 0.25 s), averaged over
the two steps of a direction (:class:`vvtlab.metrics.StepSummary`).  It counts the
transient's command and the steady chatter alike.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from vvtlab.experiments._checklist import Claim, ItemContext, ItemResult, judge, reproduction_item
from vvtlab.experiments._items.chapter3._common import _PRESSURES, _SPEEDS, _fig
from vvtlab.experiments._items.chapter3._step_claims import (
    BENCH_CONTROLLERS,
    DIRECTIONS,
    DYNO_ROWS,
    DynoKey,
    bench_summaries,
    dyno_summaries,
    rows_claim,
    summary_field,
)

__all__ = ["EffortNumbers", "effort_claims", "effort_numbers", "item_fig3_24_effort"]

_SIMILAR = 0.2  # 'small' / 'very similar' read as within 20 % of equal (no number printed)


@dataclass(frozen=True)
class EffortNumbers:
    """RMS of ``u - u_final`` per step direction, V: ``bench`` by (controller, psi, rpm,
    direction), ``dyno`` by (controller, (table, direction, rpm, cam))."""

    bench: Mapping[tuple[str, float, float, str], float]
    dyno: Mapping[tuple[str, DynoKey], float]

    def ratio(self, a: str, b: str, psi: float, rpm: float, direction: str | None) -> float:
        """Effort of ``a`` over ``b`` at one point, one direction or (None) their mean."""
        ds = DIRECTIONS if direction is None else (direction,)
        ea = float(np.mean([self.bench[(a, psi, rpm, d)] for d in ds]))
        eb = float(np.mean([self.bench[(b, psi, rpm, d)] for d in ds]))
        return ea / eb if eb else float("nan")

    def dyno_mean(self, name: str) -> float:
        return float(np.mean([self.dyno[(name, row)] for row in DYNO_ROWS]))


def effort_numbers(seed: int) -> EffortNumbers:
    """The efforts of the shared bench and dyno step tests."""
    return EffortNumbers(bench=summary_field(bench_summaries(seed), "effort_rms"),
                         dyno=summary_field(dyno_summaries(seed), "effort_rms"))


def effort_claims(n: EffortNumbers) -> tuple[Claim, ...]:
    """Each effort claim of §3.6.5, §3.7, §3.9 and §3.10, judged from ``n``."""
    adv = n.ratio("OCC", "PI", 45.0, 900.0, "advance")
    ret = n.ratio("OCC", "PI", 45.0, 900.0, "retard")
    occ_less = sum(n.bench[("OCC", p, r, "advance")] < n.bench[("PI", p, r, "advance")]
                   for p in _PRESSURES for r in _SPEEDS)
    lpv_less = sum(n.bench[("LPV", p, r, d)] < n.bench[("PI", p, r, d)]
                   for p in _PRESSURES for r in _SPEEDS for d in DIRECTIONS)
    dyno = n.dyno_mean("OCC") / n.dyno_mean("PI")
    similar = f"within {100 * _SIMILAR:.0f} % of equal (the thesis prints no number)"
    return (
        Claim("Fig. 3-24 (900 rpm, 45 psi) advance: OCC/PI effort", vvtlab=adv,
              rule="at_most", bound=1.0,
              reason="§3.6.5: in the advance step OCC uses less control effort than PI"),
        Claim("Fig. 3-24 retard: OCC/PI effort", vvtlab=ret, thesis=1.0, rule="within",
              bound=_SIMILAR, reason=f"§3.6.5: 'the control effort difference is small': "
                                     f"{similar}"),
        Claim("Fig. 3-24: |1 - OCC/PI| retard minus advance", vvtlab=abs(1 - ret) - abs(1 - adv),
              rule="at_most", bound=0.0,
              reason="§3.6.5 contrasts the directions: the retard difference is the smaller "
                     "(oil pressure works with the actuator when retarding)"),
        Claim("Fig. 3-26 (1200 rpm, 60 psi): OCC/LPV effort",
              vvtlab=n.ratio("OCC", "LPV", 60.0, 1200.0, None), rule="at_most", bound=1.0,
              reason="§3.7: OCC has the lowest control effort (mean of both directions)"),
        Claim("Fig. 3-26: LPV/PI effort", vvtlab=n.ratio("LPV", "PI", 60.0, 1200.0, None),
              rule="at_most", bound=1.0,
              reason="§3.7: PI the highest, LPV in the middle (mean of both directions)"),
        rows_claim("bench advance steps with OCC effort below PI's", occ_less, 8,
                   thesis=float("nan"), what="§3.10: 'the multi-input OCC controller uses less "
                                             "energy' (Fig. 3-24's advance result, stated "
                                             "for the bench)"),
        rows_claim("bench steps with LPV effort below PI's", lpv_less, 16, thesis=float("nan"),
                   what="§3.10: 'the LPV controller has lower control effort ... than PI'"),
        Claim("Fig. 3-32 dyno: OCC/PI effort, mean of the 16 rows of Tables 3-10/3-11",
              vvtlab=dyno, thesis=1.0, rule="within", bound=_SIMILAR,
              reason=f"§3.9: 'both control efforts on the dyno are very similar': {similar}"),
    )


def _effort_rows(n: EffortNumbers) -> list[tuple[str, ...]]:
    rows: list[tuple[str, ...]] = [("psi", "rpm", "direction", "PI effort V", "OCC effort V",
                                    "LPV effort V", "OCC/PI")]
    for psi in _PRESSURES:
        for rpm in _SPEEDS:
            for d in DIRECTIONS:
                e = [n.bench[(c, psi, rpm, d)] for c in BENCH_CONTROLLERS]
                rows.append((f"{psi:g}", f"{rpm:g}", d, *(f"{x:.3f}" for x in e),
                             f"{e[1] / e[0]:.2f}"))
    rows.append(("dyno", "", "mean of 16 rows", f"{n.dyno_mean('PI'):.3f}",
                 f"{n.dyno_mean('OCC'):.3f}", "", f"{n.dyno_mean('OCC') / n.dyno_mean('PI'):.2f}"))
    return rows


def _effort_values(n: EffortNumbers) -> dict[str, float]:
    v = {f"effort rms {c} {psi:g} psi {rpm:g} rpm {d}": x for (c, psi, rpm, d), x in
         n.bench.items()}
    v.update({f"effort rms {c} dyno Table {t} {d} {rpm:g} rpm {cam}": x
              for (c, (t, d, rpm, cam)), x in n.dyno.items()})
    v.update({f"effort rms dyno mean {c}": n.dyno_mean(c) for c in ("PI", "OCC")})
    return v


def _effort_figure(ctx: ItemContext, n: EffortNumbers) -> tuple[str, ...]:
    groups: dict[str, dict[str, float]] = {
        f"900 rpm 45 psi {d}": {c: n.bench[(c, 45.0, 900.0, d)] for c in ("PI", "OCC")}
        for d in DIRECTIONS}
    groups["1200 rpm 60 psi (mean)"] = {
        c: float(np.mean([n.bench[(c, 60.0, 1200.0, d)] for d in DIRECTIONS]))
        for c in BENCH_CONTROLLERS}
    groups["dyno (mean, 16 rows)"] = {c: n.dyno_mean(c) for c in ("PI", "OCC")}

    def draw(path: Any) -> None:
        from vvtlab.plotting import plot_metric_bars

        plot_metric_bars(groups, ylabel="RMS of u - u_final over the step, V", path=path,
                         title="Control effort (Figs 3-24, 3-26, 3-32), virtual bench and dyno")

    return _fig(ctx, "fig3-24_effort.png", draw)


def _effort_explanation(claims: Sequence[Claim]) -> str:
    """The explanation of item fig3-24-effort, from its claims."""
    why = {1: f"the OCC's command is the smaller when retarding too: OCC/PI "
              f"{claims[1].vvtlab:.2f} against {claims[0].vvtlab:.2f} advancing",
           7: f"OCC/PI {claims[7].vvtlab:.2f}: with one cam sample per engine cycle the "
              "OCC's effort is the larger, the thesis's explanation of Fig. 3-32 (the slow "
              "feedback penalizes the higher-order OCC) in a stronger form"}
    failed = [i for i, c in enumerate(claims) if not c.passes]
    return (
        "Effort: RMS of u - u_final over each 4 s step window (vvtlab.metrics effort_rms, "
        "u_final the mean command of the last 0.25 s), the mean of the two steps of a "
        "direction, on the step tests of items table3-4 / table3-6-3-7 (bench) and "
        "table3-10-3-11 (dyno). The thesis's figures show command traces without a "
        "number; 'small' and 'very similar' are read as within 20 % of equal. "
        + ("Every claim holds." if not failed else
           "Claims that fail: " + "; ".join(
               claims[i].name + (f" ({why[i]})" if i in why else "") for i in failed) + "."))


def _effort_render(n: EffortNumbers, claims: Sequence[Claim],
                   figures: tuple[str, ...]) -> ItemResult:
    return ItemResult(
        "fig3-24-effort",
        thesis="bench: OCC uses less effort than PI in the advance step, small difference in "
               "the retard (Fig. 3-24); OCC lowest, PI highest, LPV between (Fig. 3-26); "
               "dyno: efforts very similar (Fig. 3-32)",
        vvtlab=f"900 rpm 45 psi OCC/PI effort advance {claims[0].vvtlab:.2f}, retard "
               f"{claims[1].vvtlab:.2f}; 1200 rpm 60 psi OCC/LPV {claims[3].vvtlab:.2f}, "
               f"LPV/PI {claims[4].vvtlab:.2f}; dyno OCC/PI {claims[7].vvtlab:.2f}",
        verdict=judge(claims), claims=tuple(claims), values=_effort_values(n),
        table=tuple(_effort_rows(n)), figures=figures,
        explanation=_effort_explanation(claims))


@reproduction_item("fig3-24-effort")
def item_fig3_24_effort(ctx: ItemContext) -> Sequence[ItemResult]:
    """Figs 3-24, 3-26, 3-32: control effort of OCC vs PI (and LPV)."""
    n = effort_numbers(ctx.seed)
    return [_effort_render(n, effort_claims(n), _effort_figure(ctx, n))]

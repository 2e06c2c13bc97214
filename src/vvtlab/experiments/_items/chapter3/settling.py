"""Item table3-6-3-7-settling: the settling-time claims of Tables 3-4, 3-6/3-7 and
3-10/3-11 (OCC vs PI, and LPV), judged by counts of rows with the thesis's own numbers
beside.

Settling time: into ±1 °CA of the reference and staying there to the end of the 4 s step
(:func:`vvtlab.metrics.step_metrics`, the thesis's "5 % (within 1 degree)"), the mean of
the two steps of a direction; a direction with a step that never settled has none (NaN),
and counts as slower than any that settled.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from vvtlab._thesis_data import TABLE_3_4, TABLE_3_6_7_TS, TABLE_3_10_11
from vvtlab.experiments._checklist import Claim, ItemContext, ItemResult, judge, reproduction_item
from vvtlab.experiments._items._shared import fmt_number
from vvtlab.experiments._items.chapter3._common import _PRESSURES, _SPEEDS, _UNSETTLED, _fig
from vvtlab.experiments._items.chapter3._step_claims import (
    DIRECTIONS,
    DYNO_ROWS,
    BenchKey,
    DynoKey,
    bench_summaries,
    dyno_summaries,
    rows_claim,
    summary_field,
)

__all__ = ["SettlingNumbers", "item_table3_6_3_7_settling", "settling_claims",
           "settling_numbers"]

#: "Almost identical" settling: OCC within this ratio band of PI's.  The thesis's own
#: Table 3-4 ratios span 0.75-1.15; the band is symmetric in ratio (1/0.75 = 1.33).
_SAME = (0.75, 1.0 / 0.75)
_BENCH_ROWS: tuple[BenchKey, ...] = tuple((p, r, d) for p in _PRESSURES for r in _SPEEDS
                                          for d in DIRECTIONS)


def _slower(a: float, b: float) -> bool:
    """``a`` settles later than ``b`` (NaN: never settled, later than any settled step)."""
    a_inf, b_inf = not math.isfinite(a), not math.isfinite(b)
    return (a_inf and not b_inf) or (not a_inf and not b_inf and a > b)


def _thesis_bench(table: str, name: str, row: BenchKey) -> float:
    """The printed settling time of ``name`` in one row of Table 3-4 or Tables 3-6/3-7."""
    psi, rpm, d = row
    j = DIRECTIONS.index(d)
    if table == "3-4":
        return float(TABLE_3_4[(psi, rpm)][6 * j + (2 if name == "PI" else 3)])
    return float(TABLE_3_6_7_TS[(psi, rpm)][3 * j + ("OCC", "PI", "LPV").index(name)])


def _thesis_dyno(name: str, row: DynoKey) -> float:
    return float(TABLE_3_10_11[row][2 if name == "PI" else 3])


@dataclass(frozen=True)
class SettlingNumbers:
    """vvtlab's settling times, s (NaN: a step of that direction never settled):
    ``bench`` by (controller, psi, rpm, direction), ``dyno`` by (controller, row)."""

    bench: Mapping[tuple[str, float, float, str], float]
    dyno: Mapping[tuple[str, DynoKey], float]

    def bench_of(self, name: str, row: BenchKey) -> float:
        return self.bench[(name, *row)]


def settling_numbers(seed: int) -> SettlingNumbers:
    """The settling times of the shared bench and dyno step tests."""
    return SettlingNumbers(bench=summary_field(bench_summaries(seed), "settling_time"),
                           dyno=summary_field(dyno_summaries(seed), "settling_time"))


def _counts(n: SettlingNumbers) -> dict[str, tuple[int, int]]:
    """(vvtlab, thesis) row counts of each relation the claims judge."""
    def same(a: float, b: float) -> bool:
        return math.isfinite(a) and math.isfinite(b) and _SAME[0] <= a / b <= _SAME[1]

    def both(rel: Any, rows: Sequence[Any], vv: Any, th: Any, x: str, y: str
             ) -> tuple[int, int]:
        return (sum(rel(vv(x, r), vv(y, r)) for r in rows),
                sum(rel(th(x, r), th(y, r)) for r in rows))

    def th34(c: str, r: BenchKey) -> float:
        return _thesis_bench("3-4", c, r)

    def th36(c: str, r: BenchKey) -> float:
        return _thesis_bench("3-6", c, r)

    def dy(c: str, r: DynoKey) -> float:
        return n.dyno[(c, r)]

    return {
        "3-4 same": both(same, _BENCH_ROWS, n.bench_of, th34, "OCC", "PI"),
        "3-6 OCC slower": both(_slower, _BENCH_ROWS, n.bench_of, th36, "OCC", "PI"),
        "3-6 LPV faster": both(_slower, _BENCH_ROWS, n.bench_of, th36, "OCC", "LPV"),
        "3-6 LPV same retard": both(same, [r for r in _BENCH_ROWS if r[2] == "retard"],
                                    n.bench_of, th36, "LPV", "PI"),
        "3-10 OCC slower": both(_slower, DYNO_ROWS, dy, _thesis_dyno, "OCC", "PI"),
        **{f"3-10 {c} settled": (sum(math.isfinite(n.dyno[(c, r)]) for r in DYNO_ROWS),
                                 len(DYNO_ROWS)) for c in ("PI", "OCC")},
    }


def settling_claims(n: SettlingNumbers) -> tuple[Claim, ...]:
    """Each settling claim of §3.6.5, §3.7, §3.9 and §3.10, judged from ``n``."""
    c = _counts(n)
    pi_th = [_thesis_bench("3-4", "PI", r) for r in _BENCH_ROWS]
    ratio_th = [_thesis_bench("3-4", "OCC", r) / _thesis_bench("3-4", "PI", r)
                for r in _BENCH_ROWS]
    pi_mean = float(np.mean([n.bench_of("PI", r) for r in _BENCH_ROWS]))
    return (
        rows_claim(f"Table 3-4: OCC settling within {_SAME[0]:.2f}-{_SAME[1]:.2f}× PI's",
                   c["3-4 same"][0], 16, thesis=c["3-4 same"][1],
                   what="§3.6.5: 'both controllers have almost identical 5 % (within 1 "
                        "degree) settling time' (the thesis's OCC/PI ratios span "
                        f"{min(ratio_th):.3f}-{max(ratio_th):.3f})"),
        Claim("Table 3-4: PI mean settling, s", vvtlab=pi_mean, thesis=float(np.mean(pi_th)),
              rule="relative", bound=0.25, kind="match", calibrated=True,
              reason="the bench's supply sag and transport delay were tuned to Table 3-4's PI "
                     "settling (docs/plants.md, rounds 2-3); 25 %: the spread of the thesis's "
                     f"own rows ({min(pi_th):.2f}-{max(pi_th):.2f} s) about their mean"),
        rows_claim("Tables 3-6/3-7: OCC settles later than PI", c["3-6 OCC slower"][0], 16,
                   thesis=c["3-6 OCC slower"][1],
                   what="§3.7: the OCC settles 'slightly slower' (the thesis's rows: OCC later "
                        "in every one)"),
        rows_claim("Tables 3-6/3-7: LPV settles before OCC", c["3-6 LPV faster"][0], 16,
                   thesis=c["3-6 LPV faster"][1],
                   what="§3.10: the LPV controller 'has faster settling time than the OCC "
                        "controller'"),
        rows_claim("Tables 3-10/3-11: OCC settles later than PI", c["3-10 OCC slower"][0], 16,
                   thesis=c["3-10 OCC slower"][1],
                   what="§3.9: 'compared to the baseline PI controller, the OCC controller has "
                        "a longer settling time'"),
        *(rows_claim(f"Tables 3-10/3-11: {k} steps settled", c[f"3-10 {k} settled"][0], 16,
                     thesis=16, what="the thesis prints a settling time in every row "
                                     "(0.5-2.9 s)") for k in ("PI", "OCC")),
    )


def _means(n: SettlingNumbers) -> dict[str, dict[str, float]]:
    """Mean settling per table and controller, thesis and vvtlab: over the rows that
    settled (NaN if none did)."""
    def m(xs: Sequence[float]) -> float:
        a = np.asarray(xs, dtype=float)
        return float(np.mean(a[np.isfinite(a)])) if np.isfinite(a).any() else float("nan")

    return {
        "Table 3-4 thesis": {c: m([_thesis_bench("3-4", c, r) for r in _BENCH_ROWS])
                             for c in ("PI", "OCC")},
        "Tables 3-6/3-7 thesis": {c: m([_thesis_bench("3-6", c, r) for r in _BENCH_ROWS])
                                  for c in ("PI", "OCC", "LPV")},
        "vvtlab bench": {c: m([n.bench_of(c, r) for r in _BENCH_ROWS])
                         for c in ("PI", "OCC", "LPV")},
        "Tables 3-10/3-11 thesis": {c: m([_thesis_dyno(c, r) for r in DYNO_ROWS])
                                    for c in ("PI", "OCC")},
        "vvtlab dyno": {c: m([n.dyno[(c, r)] for r in DYNO_ROWS]) for c in ("PI", "OCC")},
    }


def _settling_rows(n: SettlingNumbers) -> list[tuple[str, ...]]:
    def f(x: float) -> str:
        return fmt_number(x, 3, _UNSETTLED)

    rows: list[tuple[str, ...]] = [(
        "table", "row", "PI thesis 3-4 / 3-6,7 / vvtlab (s)",
        "OCC thesis 3-4 / 3-6,7 / vvtlab (s)", "LPV thesis 3-6,7 / vvtlab (s)")]
    for r in _BENCH_ROWS:
        cols = [" / ".join(f(x) for x in (
            *((_thesis_bench("3-4", c, r),) if c != "LPV" else ()),
            _thesis_bench("3-6", c, r), n.bench_of(c, r))) for c in ("PI", "OCC", "LPV")]
        rows.append(("3-4, 3-6/3-7", f"{r[0]:g} psi {r[1]:g} rpm {r[2]}", *cols))
    for row in DYNO_ROWS:
        rows.append((row[0], f"{row[1]} {row[2]:g} rpm {row[3]}",
                     *(f"{f(_thesis_dyno(c, row))} / {f(n.dyno[(c, row)])}"
                       for c in ("PI", "OCC")), ""))
    return rows


def _settling_values(n: SettlingNumbers) -> dict[str, float]:
    v: dict[str, float] = {}
    for r in _BENCH_ROWS:
        key = f"{r[0]:g} psi {r[1]:g} rpm {r[2]}"
        for c in ("PI", "OCC", "LPV"):
            v[f"settling {c} {key}.vvtlab"] = n.bench_of(c, r)
            v[f"settling {c} {key}.thesis Tables 3-6/3-7"] = _thesis_bench("3-6", c, r)
            if c != "LPV":
                v[f"settling {c} {key}.thesis Table 3-4"] = _thesis_bench("3-4", c, r)
    for row in DYNO_ROWS:
        for c in ("PI", "OCC"):
            key = f"settling {c} Table {row[0]} {row[1]} {row[2]:g} rpm {row[3]}"
            v[f"{key}.vvtlab"], v[f"{key}.thesis"] = n.dyno[(c, row)], _thesis_dyno(c, row)
    for group, per in _means(n).items():
        v.update({f"mean settling {c} {group} (settled rows)": x for c, x in per.items()})
    vv, th = _counts(n)["3-6 LPV same retard"]
    v["retard rows LPV settling within 0.75-1.33x PI.vvtlab"] = vv
    v["retard rows LPV settling within 0.75-1.33x PI.thesis"] = th
    return v


def _settling_figure(ctx: ItemContext, n: SettlingNumbers) -> tuple[str, ...]:
    groups = _means(n)

    def draw(path: Any) -> None:
        from vvtlab.plotting import plot_metric_bars

        plot_metric_bars(groups, ylabel="mean settling time (±1 °CA), s", path=path,
                         title="Settling times: thesis tables and vvtlab (n/a: never settled)")

    return _fig(ctx, "table3-6-3-7_settling.png", draw)


def _settling_summary(n: SettlingNumbers) -> str:
    """The vvtlab column: the judged counts and the mean settling times."""
    c = _counts(n)
    means = _means(n)
    vb, vd = means["vvtlab bench"], means["vvtlab dyno"]

    def f(x: float) -> str:
        return fmt_number(x, 3, _UNSETTLED)

    return (f"Table 3-4 OCC within 0.75-1.33× PI in {c['3-4 same'][0]}/16 rows; Tables 3-6/3-7 "
            f"OCC later than PI in {c['3-6 OCC slower'][0]}/16, LPV before OCC in "
            f"{c['3-6 LPV faster'][0]}/16; Tables 3-10/3-11 OCC later than PI in "
            f"{c['3-10 OCC slower'][0]}/16 (settled: PI {c['3-10 PI settled'][0]}/16, OCC "
            f"{c['3-10 OCC settled'][0]}/16); mean settling (settled rows) bench PI/OCC/LPV "
            f"{f(vb['PI'])}/{f(vb['OCC'])}/{f(vb['LPV'])} s, dyno PI/OCC {f(vd['PI'])}/"
            f"{f(vd['OCC'])} s")


def _settling_render(n: SettlingNumbers, claims: Sequence[Claim],
                     figures: tuple[str, ...]) -> ItemResult:
    failed = [c.name for c in claims if not c.passes]
    counts = _counts(n)
    lpv_vv, lpv_th = counts["3-6 LPV same retard"]
    th_occ = _means(n)["Tables 3-6/3-7 thesis"]["OCC"]
    vv_occ = _means(n)["vvtlab bench"]["OCC"]
    return ItemResult(
        "table3-6-3-7-settling",
        thesis=f"Table 3-4: OCC and PI settle in almost the same time (≈2 s; OCC within "
               f"0.75-1.33× PI in {counts['3-4 same'][1]}/16 rows); Tables 3-6/3-7: OCC "
               f"slower than PI in {counts['3-6 OCC slower'][1]}/16 rows, LPV faster than OCC "
               f"in {counts['3-6 LPV faster'][1]}/16; Tables 3-10/3-11: OCC slower than PI in "
               f"{counts['3-10 OCC slower'][1]}/16",
        vvtlab=_settling_summary(n),
        verdict=judge(claims), claims=tuple(claims), values=_settling_values(n),
        table=tuple(_settling_rows(n)), figures=figures,
        explanation=(
            "Settling into ±1 °CA of the reference and staying there to the end of the 4 s "
            "step (vvtlab.metrics.step_metrics), the mean of the two steps of a direction, "
            "on the step tests of items table3-4 / table3-6-3-7 (bench: one run serves "
            "Table 3-4 and Tables 3-6/3-7, which the thesis measured separately) and "
            "table3-10-3-11 (dyno). A direction with a step that never settled has no "
            "settling time and counts as later than any that settled. The PI mean settling "
            "of Table 3-4 is a calibration target of the bench, checked but not evidence. "
            + ("Every claim holds." if not failed else "Claims that fail: "
               + "; ".join(failed) + ".")
            + f" The OCC's mean bench settling is {vv_occ:.2f} s against the thesis's "
              f"{th_occ:.2f} s (Tables 3-6/3-7): the virtual bench's OCC settles "
              + (f"{th_occ / vv_occ:.1f}× faster" if vv_occ < th_occ else
                 f"{vv_occ / th_occ:.1f}× slower") + " than the hardware's."
            + f" Not judged: §3.7's 'LPV and PI have similar settling time for the retard "
              f"step' - the thesis's own retard rows have LPV within 0.75-1.33× PI in only "
              f"{lpv_th}/8 (vvtlab {lpv_vv}/8)."))


@reproduction_item("table3-6-3-7-settling")
def item_table3_6_3_7_settling(ctx: ItemContext) -> Sequence[ItemResult]:
    """Tables 3-4, 3-6/3-7, 3-10/3-11: settling of OCC vs PI (and LPV)."""
    n = settling_numbers(ctx.seed)
    return [_settling_render(n, settling_claims(n), _settling_figure(ctx, n))]

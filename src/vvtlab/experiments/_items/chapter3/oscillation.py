"""Item sec3.6.5-oscillation: the steady-state oscillation of OCC vs PI (§3.6.5 on the
bench, §3.9 / Fig. 3-31 on the dyno), judged claim by claim.

Metrics of :func:`vvtlab.metrics.step_metrics` over the last 0.25 s of each 4 s step (the
steady state just before the next step), the mean of the two steps of a direction:
``steady_oscillation``, the peak-to-peak of the measured phase (°CA, 1 °CA resolution),
and ``command_ptp``, the peak-to-peak of the command (V, the command chatter).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from vvtlab.experiments._checklist import Claim, ItemContext, ItemResult, judge, reproduction_item
from vvtlab.experiments._items.chapter3._common import _PRESSURES, _SPEEDS, _fig
from vvtlab.experiments._items.chapter3._step_claims import (
    DIRECTIONS,
    DYNO_ROWS,
    DynoKey,
    bench_summaries,
    dyno_summaries,
    rows_claim,
    summary_field,
)

__all__ = ["OscillationNumbers", "item_sec3_6_5_oscillation", "oscillation_claims",
           "oscillation_numbers"]

_BENCH = tuple((p, r, d) for p in _PRESSURES for r in _SPEEDS for d in DIRECTIONS)
#: The rows of Fig. 3-31: 1800 rpm, combusting (Table 3-11), both cams and directions.
_FIG_3_31 = tuple(row for row in DYNO_ROWS if row[0] == "3-11" and row[2] == 1800.0)


@dataclass(frozen=True)
class OscillationNumbers:
    """Steady-state peak-to-peak per step direction: ``*_phase`` of the measured phase
    (°CA), ``*_command`` of the command (V); bench by (controller, psi, rpm, direction),
    dyno by (controller, row)."""

    bench_phase: Mapping[tuple[str, float, float, str], float]
    bench_command: Mapping[tuple[str, float, float, str], float]
    dyno_phase: Mapping[tuple[str, DynoKey], float]
    dyno_command: Mapping[tuple[str, DynoKey], float]

    def bench_mean(self, which: str, name: str) -> float:
        m = self.bench_phase if which == "phase" else self.bench_command
        return float(np.mean([m[(name, *row)] for row in _BENCH]))

    def dyno_mean(self, which: str, name: str, rows: Sequence[DynoKey] = DYNO_ROWS) -> float:
        m = self.dyno_phase if which == "phase" else self.dyno_command
        return float(np.mean([m[(name, row)] for row in rows]))


def oscillation_numbers(seed: int) -> OscillationNumbers:
    """The steady-state oscillation of the shared bench (PI, OCC) and dyno step tests."""
    b = {k: s for k, s in bench_summaries(seed).items() if k[0] != "LPV"}
    d = dyno_summaries(seed)
    return OscillationNumbers(
        bench_phase=summary_field(b, "steady_oscillation"),
        bench_command=summary_field(b, "command_ptp"),
        dyno_phase=summary_field(d, "steady_oscillation"),
        dyno_command=summary_field(d, "command_ptp"))


def oscillation_claims(n: OscillationNumbers) -> tuple[Claim, ...]:
    """Each steady-oscillation claim of §3.6.5 and §3.9, judged from ``n``."""
    larger = sum(n.bench_command[("OCC", *r)] > n.bench_command[("PI", *r)] for r in _BENCH)
    floor = ("§3.6.5: both controllers have an 'oscillation magnitude of 1 degree (lowest "
             "possible and limited by measurement resolution)'; the bench's cam-torque "
             "amplitude was tuned to it (docs/plants.md); half a 1 °CA quantum either side")
    fig331 = ("§3.9 (Fig. 3-31, 1800 rpm combusting): 'steady-state oscillation of less than "
              "1 degree'; with 1 °CA resolution at most one quantum peak to peak")
    return (
        rows_claim("bench: OCC command chatter (ptp of u) above PI's", larger, 16,
                   thesis=float("nan"),
                   what="§3.6.5: at steady state the dual-input OCC 'shows larger oscillation "
                        "magnitude' than PI (its higher gain on the 1 °CA error resolution)"),
        *(Claim(f"bench: {c} steady phase oscillation (ptp), mean of 16 rows, °CA",
                vvtlab=n.bench_mean("phase", c), thesis=1.0, rule="within", bound=0.5,
                kind="match", calibrated=True, reason=floor) for c in ("PI", "OCC")),
        *(Claim(f"dyno Fig. 3-31: {c} steady phase oscillation (ptp), mean of 4 rows, °CA",
                vvtlab=n.dyno_mean("phase", c, _FIG_3_31), rule="at_most", bound=1.0,
                reason=fig331) for c in ("PI", "OCC")),
    )


def _oscillation_rows(n: OscillationNumbers) -> list[tuple[str, ...]]:
    rows: list[tuple[str, ...]] = [("where", "row", "phase ptp PI / OCC (°CA)",
                                    "command ptp PI / OCC (V)")]
    for r in _BENCH:
        rows.append(("bench", f"{r[0]:g} psi {r[1]:g} rpm {r[2]}",
                     f"{n.bench_phase[('PI', *r)]:.2f} / {n.bench_phase[('OCC', *r)]:.2f}",
                     f"{n.bench_command[('PI', *r)]:.3f} / {n.bench_command[('OCC', *r)]:.3f}"))
    for row in DYNO_ROWS:
        rows.append((f"dyno Table {row[0]}", f"{row[1]} {row[2]:g} rpm {row[3]}",
                     f"{n.dyno_phase[('PI', row)]:.2f} / {n.dyno_phase[('OCC', row)]:.2f}",
                     f"{n.dyno_command[('PI', row)]:.3f} / "
                     f"{n.dyno_command[('OCC', row)]:.3f}"))
    return rows


def _oscillation_values(n: OscillationNumbers) -> dict[str, float]:
    v: dict[str, float] = {}
    for (c, psi, rpm, d), x in n.bench_phase.items():
        v[f"phase ptp {c} {psi:g} psi {rpm:g} rpm {d}"] = x
        v[f"command ptp {c} {psi:g} psi {rpm:g} rpm {d}"] = n.bench_command[(c, psi, rpm, d)]
    for (c, (t, d, rpm, cam)), x in n.dyno_phase.items():
        v[f"phase ptp {c} dyno Table {t} {d} {rpm:g} rpm {cam}"] = x
        v[f"command ptp {c} dyno Table {t} {d} {rpm:g} rpm {cam}"] = \
            n.dyno_command[(c, (t, d, rpm, cam))]
    for c in ("PI", "OCC"):
        for which in ("phase", "command"):
            v[f"mean {which} ptp bench {c}"] = n.bench_mean(which, c)
            v[f"mean {which} ptp dyno {c}"] = n.dyno_mean(which, c)
    return v


def _oscillation_figures(ctx: ItemContext, n: OscillationNumbers) -> tuple[str, ...]:
    def groups(which: str) -> dict[str, dict[str, float]]:
        g = {f"bench {p:g} psi": {c: float(np.mean([
            (n.bench_phase if which == "phase" else n.bench_command)[(c, p, r, d)]
            for r in _SPEEDS for d in DIRECTIONS])) for c in ("PI", "OCC")} for p in _PRESSURES}
        g["dyno (16 rows)"] = {c: n.dyno_mean(which, c) for c in ("PI", "OCC")}
        g["dyno Fig. 3-31 rows"] = {c: n.dyno_mean(which, c, _FIG_3_31) for c in ("PI", "OCC")}
        return g

    def draw(which: str, unit: str) -> Any:
        def d(path: Any) -> None:
            from vvtlab.plotting import plot_metric_bars

            plot_metric_bars(groups(which), ylabel=f"steady {which} peak-to-peak, {unit}",
                             path=path, title=f"Steady-state {which} oscillation (§3.6.5, "
                                              "last 0.25 s of each step)")
        return d

    return (_fig(ctx, "sec3.6.5_command_chatter.png", draw("command", "V"))
            + _fig(ctx, "sec3.6.5_phase_oscillation.png", draw("phase", "°CA")))


def _oscillation_render(n: OscillationNumbers, claims: Sequence[Claim],
                        figures: tuple[str, ...]) -> ItemResult:
    failed = [c.name for c in claims if not c.passes]
    bp = {c: n.bench_mean("phase", c) for c in ("PI", "OCC")}
    bc = {c: n.bench_mean("command", c) for c in ("PI", "OCC")}
    return ItemResult(
        "sec3.6.5-oscillation",
        thesis="bench: at steady state the dual-input OCC oscillates more than PI (§3.6.5), "
               "both at the 1° resolution floor in the phase (Table 3-4 text); dyno: steady "
               "oscillation below 1° for both (Fig. 3-31)",
        vvtlab=f"bench command ptp PI {bc['PI']:.3f} V, OCC {bc['OCC']:.3f} V (OCC larger in "
               f"{claims[0].vvtlab:g}/16 rows); phase ptp PI {bp['PI']:.2f}, OCC "
               f"{bp['OCC']:.2f} °CA; dyno Fig. 3-31 rows phase ptp PI {claims[3].vvtlab:.2f}, "
               f"OCC {claims[4].vvtlab:.2f} °CA",
        verdict=judge(claims), claims=tuple(claims), values=_oscillation_values(n),
        table=tuple(_oscillation_rows(n)), figures=figures,
        explanation=(
            "Peak-to-peak over the last 0.25 s of each 4 s step (vvtlab.metrics.step_metrics "
            "steady_oscillation for the measured phase, command_ptp for the command), the mean "
            "of the two steps of a direction, on the step tests of items table3-4 (bench) and "
            "table3-10-3-11 (dyno). The thesis's 'larger oscillation magnitude' of the OCC is "
            "read as the command's: the cause it gives (a higher controller gain on an error "
            "of 1 °CA resolution) acts on the command, the paragraph is about the control "
            "effort of Fig. 3-24, and the same section gives both controllers a phase "
            "oscillation of 1°, the resolution floor. On the other reading vvtlab's mean "
            f"phase ptp is OCC {bp['OCC']:.2f} vs PI {bp['PI']:.2f} °CA ("
            + ("OCC larger" if bp["OCC"] > bp["PI"] else "OCC not larger") + "). "
            "The thesis says nothing of OCC vs PI oscillation on the dyno; vvtlab's mean "
            f"command ptp there is PI {n.dyno_mean('command', 'PI'):.3f} V, OCC "
            f"{n.dyno_mean('command', 'OCC'):.3f} V. The bench phase floor is a calibration "
            "target, checked but not evidence. "
            + ("Every claim holds." if not failed else
               "Claims that fail: " + "; ".join(failed) + ".")))


@reproduction_item("sec3.6.5-oscillation")
def item_sec3_6_5_oscillation(ctx: ItemContext) -> Sequence[ItemResult]:
    """§3.6.5: OCC's larger steady-state oscillation than PI's."""
    n = oscillation_numbers(ctx.seed)
    return [_oscillation_render(n, oscillation_claims(n), _oscillation_figures(ctx, n))]

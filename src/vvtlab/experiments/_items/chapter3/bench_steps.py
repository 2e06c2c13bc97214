"""Items table3-4, table3-6-3-7: PI, OCC and LPV step tests on the virtual bench."""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np

from vvtlab._thesis_data import (
    TABLE_3_4,
    TABLE_3_6_7_OS,
    TABLE_3_6_7_TR,
    TABLE_3_6_7_TS,
)
from vvtlab.design import (
    THESIS_OCC,
    GainScheduledController,
    discretize,
    lpv_plant,
    occ,
    thesis_baseline,
)
from vvtlab.experiments._checklist import (
    Claim,
    ItemContext,
    ItemResult,
    judge,
    reproduction_item,
)
from vvtlab.experiments._items._shared import fmt_number, or_nan, row_count_claim
from vvtlab.experiments._items.chapter3._common import (
    _F,
    _PRESSURES,
    _SPEEDS,
    _STEP_DURATION,
    _UNSETTLED,
    DT,
    _fig,
    _ratio,
    _step_reference,
    _step_values,
    _thesis_design,
)
from vvtlab.identification import (
    d2c,
)
from vvtlab.metrics import StepReport, step_metrics
from vvtlab.plants import HydraulicBench
from vvtlab.signals import time_grid
from vvtlab.simulation import SimulationResult, simulate

# ----------------------------------------------------------------------------- step tests

_SIMILAR_WHY = ("'almost identical': a ratio OCC/PI within 0.6-1.6, the span of the thesis's "
                "own rise ratios in Table 3-4")


def _similar(ratio: float) -> int:
    """1 if ``ratio`` (OCC/PI) is 'almost identical', 0.6-1.6 (NaN: never)."""
    return int(bool(np.isfinite(ratio)) and 0.6 <= ratio <= 1.6)


def _bench_steps(controller: Any, rpm: float, psi: float, seed: int
                 ) -> tuple[StepReport, SimulationResult, _F]:
    """-20 <-> 0 °CA steps (§3.6.3); the command is offset by the bench's null duty at
    mid travel (-10 °CA), so the loop starts at its operating point."""
    t = time_grid(_STEP_DURATION, DT)
    ref = _step_reference(t, -20.0, 0.0)
    bench = HydraulicBench(rpm=rpm, oil_psi=psi)
    res = simulate(bench, controller, ref, duration=_STEP_DURATION, rpm=rpm, rng=seed,
                   initial_phase=-20.0, bias=bench.null_duty(-10.0))
    return step_metrics(t, res.measured, ref, u=res.command), res, ref


def _lpv_controller() -> tuple[GainScheduledController, dict[tuple[float, float], Any]]:
    """LPV: the (3.33) multi-input OCC design repeated on the LPV family (3.34)/Table 3-5
    at each grid point, Tustin at 5 ms, coefficients interpolated over (rpm, psi)."""
    designs: dict[tuple[float, float], Any] = {}
    ctrls: dict[tuple[float, float], control.StateSpace] = {}
    s = THESIS_OCC["3.33"]
    for rpm in (900.0, 1500.0, 1800.0):
        for psi in _PRESSURES:
            g = d2c(lpv_plant(rpm, psi, dt=DT))
            d = occ(g, ybar=s.ybar, W=s.W, V=s.V, R=np.diag(s.R), integrator=s.integrator,
                    tol=1e-6)
            designs[(rpm, psi)] = d
            ctrls[(rpm, psi)] = discretize(d.controller, DT)
    return GainScheduledController((900.0, 1500.0, 1800.0), _PRESSURES, ctrls), designs


@functools.cache
def _step_runs(seed: int) -> tuple[dict[tuple[str, float, float], StepReport], dict[str, Any]]:
    """PI (3.28), OCC (3.33) and LPV step tests at the eight operating points: the step
    reports by (controller, psi, rpm) and the runs the figures show."""
    k_pi = thesis_baseline("3.28")
    k_occ = _thesis_design("3.33").controller
    lpv, _ = _lpv_controller()
    reps: dict[tuple[str, float, float], StepReport] = {}
    shown: dict[str, Any] = {}
    for psi in _PRESSURES:
        for rpm in _SPEEDS:
            for name, k in (("PI", k_pi), ("OCC", k_occ), ("LPV", lpv)):
                if name == "LPV":
                    lpv.schedule(rpm, psi)
                rep, res, ref = _bench_steps(k, rpm, psi, seed)
                reps[(name, psi, rpm)] = rep
                if (rpm, psi) == (900.0, 45.0) and name != "LPV":
                    shown[name] = res
                    shown["ref"] = ref
                if (rpm, psi) == (1200.0, 60.0):
                    shown[f"lpv {name}"] = res
    return reps, shown


def _table3_4_explanation(*, claims: Sequence[Claim], n_less: Any, n_rows: Any, part2: Any,
                          pi_os: tuple[float, float], th_pi_os: tuple[float, float],
                          occ_settle: tuple[float, float]) -> str:
    """The explanation of item table3-4, from its numbers (``claims``: overshoot, rise,
    settling; the PI overshoot range vvtlab / thesis; the OCC settling range)."""
    failing = [name for name, c in zip(("lower OCC overshoot", "similar rise time",
                                        "similar settling time"), claims[:3], strict=True)
               if not c.passes]
    return (
        "PI (3.28) vs multi-input OCC (3.33), both Tustin at 5 ms, on the virtual bench at "
        "the eight operating points of Table 3-4, -20 ↔ 0 °CA square wave (two steps each "
        "way; the command offset by the null duty at mid travel, -10 °CA, for every "
        "controller), metrics on the measured phase (1 °CA resolution, 4 samples/cycle) "
        "and averaged per direction. Overshoot is ° beyond the reference level, rise "
        "10-90 % (interpolated crossings), settling into ±1 °CA of the reference and "
        "staying there (\"not settled\" otherwise; a direction's mean settling time is "
        "shown only when every step of it settled). The numbers differ as simulated "
        f"hardware must: the virtual bench's PI overshoots more ({pi_os[0]:.1f}-"
        f"{pi_os[1]:.1f}° against the thesis's {th_pi_os[0]:g}-{th_pi_os[1]:g}°) and its OCC "
        f"settles sooner ({occ_settle[0]:.2f}-{occ_settle[1]:.2f} s against ≈ 2 s). The "
        "thesis's conclusion has three parts. Lower OCC overshoot: "
        + ("holds in every row" if n_less == n_rows else
           f"holds in {n_less}/{n_rows} rows") + "; similar rise time: " + part2 + ". "
        "The overshoot and rise parts are calibration targets of the bench (vvtlab.plants "
        "CALIBRATION_TARGETS, round 4), checked but no evidence. "
        + ("All parts hold." if not failing else
           "Failing: " + ", ".join(failing) + (
               " - the virtual bench's OCC settles faster than the real one: the bench has "
               "no slow final creep (stiction) that would not also spoil its small-signal "
               "fit (docs/plants.md, rounds 2-3)." if "similar settling time" in failing
               else ".")))


@dataclass(frozen=True)
class _PiOccCounts:
    """Table 3-4 counted: rows, OCC overshoot below PI's, OCC rise and settling within
    0.6-1.6× PI's — vvtlab's and the thesis's — and the thesis's rise-ratio span."""

    rows: int
    less: int
    rise_similar: int
    settle_similar: int
    thesis_less: int
    thesis_rise: int
    thesis_settle: int
    thesis_rise_span: tuple[float, float]
    half: int = 0
    thesis_half: int = 0
    fig3_23_rise: tuple[float, float] = (float("nan"), float("nan"))
    fig3_23_final_error: float = float("nan")


def _table3_4_table(reps: Mapping[tuple[str, float, float], StepReport]
                    ) -> tuple[list[tuple[str, ...]], dict[str, float], _PiOccCounts]:
    rows: list[tuple[str, ...]] = []
    values: dict[str, float] = {}
    less = rise = settle = half = 0
    fig_rise: list[float] = []
    fig_err = 0.0
    for psi in _PRESSURES:
        for rpm in _SPEEDS:
            th = TABLE_3_4[(psi, rpm)]
            for j, direction in enumerate(("advance", "retard")):
                pi = getattr(reps[("PI", psi, rpm)], direction)
                oc = getattr(reps[("OCC", psi, rpm)], direction)
                t6 = th[6 * j:6 * j + 6]
                values.update(_step_values(
                    f"{psi:g} psi {rpm:g} rpm {direction}", ("PI", "OCC"), (pi, oc),
                    dict(zip(("overshoot PI", "overshoot OCC", "settling PI", "settling OCC",
                              "rise PI", "rise OCC"), t6, strict=True))))
                rows.append((f"{psi:g}", f"{rpm:g}", direction,
                             f"{t6[0]:g} / {pi.overshoot:.1f}", f"{t6[1]:g} / {oc.overshoot:.1f}",
                             f"{t6[2]:g} / {fmt_number(pi.settling_time, 3, _UNSETTLED)}",
                             f"{t6[3]:g} / {fmt_number(oc.settling_time, 3, _UNSETTLED)}",
                             f"{t6[4]:g} / {fmt_number(pi.rise_time, 2)}",
                             f"{t6[5]:g} / {fmt_number(oc.rise_time, 2)}"))
                if (psi, rpm) == (45.0, 900.0):   # Fig. 3-23's operating point
                    fig_rise.append(_ratio(oc.rise_time, pi.rise_time))
                    fig_err = max(fig_err, or_nan(pi.abs_final_error),
                                  or_nan(oc.abs_final_error))
                less += int(oc.overshoot < pi.overshoot)
                half += int(oc.overshoot <= 0.5 * pi.overshoot)
                rise += _similar(_ratio(oc.rise_time, pi.rise_time))
                settle += _similar(_ratio(oc.settling_time, pi.settling_time))
    th_ratio = [v[o + 5] / v[o + 4] for v in TABLE_3_4.values() for o in (0, 6)]
    counts = _PiOccCounts(
        len(rows), less, rise, settle,
        sum(int(v[1] < v[0]) + int(v[7] < v[6]) for v in TABLE_3_4.values()),
        sum(_similar(x) for x in th_ratio),
        sum(_similar(v[o + 3] / v[o + 2]) for v in TABLE_3_4.values() for o in (0, 6)),
        (min(th_ratio), max(th_ratio)), half,
        sum(int(v[o + 1] <= 0.5 * v[o]) for v in TABLE_3_4.values() for o in (0, 6)),
        (fig_rise[0], fig_rise[1]), fig_err)
    return rows, values, counts


def _table3_4_claims(c: _PiOccCounts) -> list[Claim]:
    """Table 3-4: lower OCC overshoot, almost identical rise and settling, by rows."""
    return [
        row_count_claim("rows with OCC overshoot < PI", c.less, c.thesis_less, rows=c.rows),
        row_count_claim("rows with OCC rise within 0.6-1.6x PI's", c.rise_similar,
                        c.thesis_rise, rows=c.rows, what=_SIMILAR_WHY),
        row_count_claim("rows with OCC settling within 0.6-1.6x PI's", c.settle_similar,
                        c.thesis_settle, rows=c.rows, what=_SIMILAR_WHY),
        Claim("rows with OCC overshoot at most half the PI's", vvtlab=c.half,
              thesis=c.thesis_half, rule="at_least", bound=1,
              reason="§3.6.5: 'the OCC reduces the PI overshoot by 50 % in some conditions': "
                     "at least one row of Table 3-4"),
        Claim("Fig. 3-23 (900 rpm, 45 psi): OCC/PI rise, the direction furthest from 1, "
              "|log ratio|", vvtlab=max(abs(math.log(x)) if x > 0 else math.inf
                                        for x in c.fig3_23_rise),
              rule="at_most", bound=math.log(1.6),
              reason="§3.6.3: 'both controllers have very similar response times' at 900 rpm, "
                     "45 psi: a ratio within 1/1.6-1.6 (" + _SIMILAR_WHY + ")"),
        Claim("Fig. 3-23 (900 rpm, 45 psi): largest |final error| of PI and OCC, °CA",
              vvtlab=c.fig3_23_final_error, rule="at_most", bound=1.0,
              reason="'very similar ... steady-state errors': both within the 1 °CA "
                     "resolution of the measured phase"),
    ]


def _table3_4_render(rows: list[tuple[str, ...]], v34: dict[str, float], c: _PiOccCounts,
                     claims: list[Claim], figures: tuple[str, ...]) -> ItemResult:
    header = ("psi", "rpm", "dir", "overshoot PI thesis/vvtlab (°CA)",
              "overshoot OCC thesis/vvtlab (°CA)", "settling PI thesis/vvtlab (s)",
              "settling OCC thesis/vvtlab (s)", "rise PI thesis/vvtlab (s)",
              "rise OCC thesis/vvtlab (s)")
    part2 = (f"the OCC rise time is within 0.6-1.6× the PI's (the thesis's own ratios span "
             f"{c.thesis_rise_span[0]:.2f}-{c.thesis_rise_span[1]:.2f}) in "
             f"{c.rise_similar}/{c.rows} rows")
    return ItemResult(
        "table3-4",
        thesis=f"OCC overshoot < PI in {c.thesis_less}/16 rows (3-4° vs 3-7°), almost "
               "identical rise (0.14-0.39 s) and settling (≈2 s)",
        vvtlab=f"OCC overshoot < PI in {c.less}/{c.rows} rows; OCC rise within 0.6-1.6× PI's "
               f"in {c.rise_similar}/{c.rows}, settling in {c.settle_similar}/{c.rows}",
        verdict=judge(claims), claims=tuple(claims),
        values={**v34, "rows": c.rows, "rows OCC overshoot < PI.vvtlab": c.less,
                "rows OCC settling within 0.6-1.6x PI": c.settle_similar,
                "rows OCC overshoot < PI.thesis": c.thesis_less,
                "rows OCC rise within 0.6-1.6x PI": c.rise_similar},
        explanation=_table3_4_explanation(
            claims=claims, n_less=c.less, n_rows=c.rows, part2=part2,
            pi_os=_range(v34, "overshoot PI", "vvtlab"),
            th_pi_os=_range(v34, "overshoot PI", "thesis"),
            occ_settle=_range(v34, "settling OCC", "vvtlab"))
        + f" Similar settling (≈2 s, OCC within 0.6-1.6× PI's): {c.settle_similar}/{c.rows} "
          f"rows (thesis {c.thesis_settle}/16).",
        table=(header, *rows), figures=figures)


def _range(values: Mapping[str, float], what: str, who: str) -> tuple[float, float]:
    """Smallest and largest finite ``values`` of one quantity over the rows (keys
    ``"<what> <row>.<who>"``)."""
    xs = [v for k, v in values.items()
          if k.startswith(what + " ") and k.endswith("." + who) and np.isfinite(v)]
    return (min(xs), max(xs)) if xs else (float("nan"), float("nan"))


def _table3_4_figures(ctx: ItemContext, sh: Mapping[str, Any]) -> tuple[str, ...]:
    def draw(path: Any) -> None:
        from vvtlab.plotting import plot_step_curves

        plot_step_curves(sh["PI"].time, {"PI (3.28)": sh["PI"].measured,
                                         "OCC (3.33)": sh["OCC"].measured},
                         path=path, reference=sh["ref"],
                         commands={"PI (3.28)": sh["PI"].command,
                                   "OCC (3.33)": sh["OCC"].command},
                         title="Virtual bench, 900 rpm, 45 psi (Fig. 3-23/3-24)")

    return _fig(ctx, "table3-4_900rpm_45psi.png", draw)


@reproduction_item("table3-4")
def item_table3_4(ctx: ItemContext) -> Sequence[ItemResult]:
    """Table 3-4: PI (3.28) vs OCC (3.33) on the virtual bench (compute, claims, render)."""
    reps, shown = _step_runs(ctx.seed)
    rows, values, counts = _table3_4_table(reps)
    return [_table3_4_render(rows, values, counts, _table3_4_claims(counts),
                             _table3_4_figures(ctx, shown))]


def _table3_6_3_7_explanation(*, effort: Any, effort_ok: Any, holds36: Any, n2: Any, order_ok: Any,
                              pi_highest: Any) -> str:
    """The explanation of item table3-6-3-7, from its numbers."""
    return (
        "The thesis does not say how its LPV controller was designed, only that it is "
        "scheduled on the LPV model (3.34)/Table 3-5 (gain by speed and pressure, zero by "
        "pressure, common poles). vvtlab's LPV controller repeats the (3.33) design "
        "(multi-input OCC, W = I2, V = 0.01, R = diag(1, 20), ybar = 200) on the zoh d2c "
        "of (3.34) at each Table 3-5 grid point (900/1500/1800 rpm × 45/60 psi), "
        "discretizes each by Tustin, and interpolates the coefficients over speed and "
        "pressure (GainScheduledController); the OCC and PI are those of Table 3-4, same "
        "steps and metrics. Conclusion checked: the ordering of the mean overshoot, "
        "OCC < LPV < PI, in both directions (Tables 3-6/3-7 report mean performance). "
        + ("It holds in both directions." if holds36 else
           "It fails in the " + " and ".join(d for d, ok in order_ok.items() if not ok)
           + " direction: vvtlab's LPV controller, designed with the OCC method itself "
           "on a model of each operating point, is about as well damped as the single OCC "
           "design (3.33). The thesis's LPV design method is not printed, so this "
           "difference is a design choice, not a hardware effect.")
        + f" PI has the highest overshoot in {pi_highest}/{n2} rows. Not part of the "
        "verdict: the thesis also reports (Fig. 3-26) the lowest control effort for OCC "
        "and the highest for PI; vvtlab's mean RMS of u - u_final over the step windows "
        f"is OCC {effort['OCC']:.3f}, LPV {effort['LPV']:.3f}, PI {effort['PI']:.3f} V, "
        + ("the same ordering." if effort_ok else
           "a different ordering: the OCC's higher gain turns the 1 °CA quantization of "
           "the measured phase into a steady command oscillation (the thesis notes the "
           "larger OCC steady oscillation too, §3.6.5), which dominates the RMS."))


def _table3_6_3_7_claims(c: _LpvCounts) -> list[Claim]:
    """Tables 3-6/3-7: the mean-overshoot order OCC < LPV < PI in each direction (the
    smaller of the two gaps, °CA, must be positive), OCC lowest and PI highest by rows."""
    def margin(m: Mapping[tuple[str, str], float], d: str) -> float:
        return min(m[(d, "LPV")] - m[(d, "OCC")], m[(d, "PI")] - m[(d, "LPV")])

    out = [Claim(f"{d}: smaller gap of the mean-overshoot order OCC < LPV < PI, °CA",
                 vvtlab=margin(c.mean, d), thesis=margin(c.thesis_mean, d), rule="at_least",
                 bound=1e-9, reason="the order must be strict (Tables 3-6/3-7 report the "
                                    "means in this order)")
           for d in ("advance", "retard")]
    out.append(row_count_claim("rows with OCC overshoot lowest", c.occ_lowest,
                               c.thesis_occ_lowest, rows=c.rows))
    # "PI highest" split in its two halves: PI above OCC is a calibration target of the
    # bench (Table 3-4's rows), PI above LPV is evidence (the LPV design is vvtlab's)
    out.append(row_count_claim("rows with PI overshoot above OCC's", c.pi_above["OCC"],
                               c.thesis_pi_above["OCC"], rows=c.rows))
    out.append(row_count_claim("rows with PI overshoot above LPV's", c.pi_above["LPV"],
                               c.thesis_pi_above["LPV"], rows=c.rows))
    out += _section_3_7_claims(c)
    return out


def _log_ratio(a: float, b: float) -> float:
    """``|log(a / b)|`` (inf where either is missing or not positive)."""
    return abs(math.log(a / b)) if a > 0 and b > 0 else math.inf


def _section_3_7_claims(c: _LpvCounts) -> list[Claim]:
    """§3.7 on Tables 3-6/3-7 (means over the 8 operating points): 'all the controllers
    have almost identical rising time for the advance step. LPV and PI controllers have
    similar settling time and rising time for the retard step, while the OCC controller is
    slightly slower'."""
    t, th = c.timing, c.thesis_timing
    similar = ("a ratio within 1/1.6-1.6, " + _SIMILAR_WHY + "; means over the 8 operating "
               "points of Tables 3-6/3-7")
    out = []
    for n in ("OCC", "LPV"):
        out.append(Claim(f"§3.7 advance: mean rise {n}/PI, |log ratio|",
                         vvtlab=_log_ratio(t[("rise", "advance", n)], t[("rise", "advance", "PI")]),
                         thesis=_log_ratio(th[("rise", "advance", n)],
                                           th[("rise", "advance", "PI")]),
                         rule="at_most", bound=math.log(1.6),
                         reason="'almost identical rising time for the advance step': " + similar))
    for metric in ("rise", "settling"):
        out.append(Claim(f"§3.7 retard: mean {metric} LPV/PI, |log ratio|",
                         vvtlab=_log_ratio(t[(metric, "retard", "LPV")],
                                           t[(metric, "retard", "PI")]),
                         thesis=_log_ratio(th[(metric, "retard", "LPV")],
                                           th[(metric, "retard", "PI")]),
                         rule="at_most", bound=math.log(1.6),
                         reason="'LPV and PI controllers have similar settling time and rising "
                                "time for the retard step': " + similar))
        out.append(Claim(f"§3.7 retard: mean {metric} OCC minus PI, s",
                         vvtlab=t[(metric, "retard", "OCC")] - t[(metric, "retard", "PI")],
                         thesis=th[(metric, "retard", "OCC")] - th[(metric, "retard", "PI")],
                         rule="at_least", bound=0.0,
                         reason="'while the OCC controller is slightly slower': its mean "
                                "retard time is not below the PI's"))
    return out


_NAMES36 = ("OCC", "PI", "LPV")


@dataclass(frozen=True)
class _LpvCounts:
    """Tables 3-6/3-7 counted: rows, OCC lowest / PI highest / LPV between (vvtlab's and
    the thesis's), mean overshoot by (direction, controller), mean effort RMS."""

    rows: int
    occ_lowest: int
    pi_highest: int
    lpv_between: int
    thesis_occ_lowest: int
    thesis_pi_highest: int
    mean: Mapping[tuple[str, str], float]
    thesis_mean: Mapping[tuple[str, str], float]
    effort: Mapping[str, float]
    pi_above: Mapping[str, int]
    thesis_pi_above: Mapping[str, int]
    #: mean rise / settling time (s, rows that rose / settled) by (metric, direction,
    #: controller), vvtlab's and the thesis's (§3.7's rise and settling findings)
    timing: Mapping[tuple[str, str, str], float] = field(default_factory=dict)
    thesis_timing: Mapping[tuple[str, str, str], float] = field(default_factory=dict)


def _lpv_row(v: Mapping[str, Any], os_th: Sequence[float], tr_th: Sequence[float],
             o: int, where: tuple[str, str, str]) -> tuple[tuple[str, ...], dict[str, float]]:
    """One row of Tables 3-6/3-7 (text and values)."""
    key = " ".join((f"{where[0]} psi", f"{where[1]} rpm", where[2]))
    values = {f"overshoot {n} {key}.{w}": x for i, n in enumerate(_NAMES36)
              for w, x in (("thesis", os_th[o + i]), ("vvtlab", v[n].overshoot))}
    values.update({f"rise {n} {key}.{w}": x for i, n in enumerate(_NAMES36)
                   for w, x in (("thesis", tr_th[o + i]), ("vvtlab", or_nan(v[n].rise_time)))})
    row = (*where, *(f"{os_th[o + i]:g} / {v[n].overshoot:.1f}" for i, n in enumerate(_NAMES36)),
           *(f"{tr_th[o + i]:g} / {fmt_number(v[n].rise_time, 2)}"
             for i, n in enumerate(_NAMES36)))
    return row, values


def _lpv_table(reps: Mapping[tuple[str, float, float], StepReport]
               ) -> tuple[list[tuple[str, ...]], dict[str, float], _LpvCounts]:
    rows: list[tuple[str, ...]] = []
    values: dict[str, float] = {}
    c = dict.fromkeys(("rows", "occ_lowest", "pi_highest", "lpv_between", "thesis_occ_lowest",
                       "thesis_pi_highest"), 0)
    above = dict.fromkeys(("OCC", "LPV"), 0)
    th_above = dict.fromkeys(("OCC", "LPV"), 0)
    sums: dict[tuple[str, str], list[float]] = {}
    th_sums: dict[tuple[str, str], list[float]] = {}
    for psi in _PRESSURES:
        for rpm in _SPEEDS:
            os_th, tr_th = TABLE_3_6_7_OS[(psi, rpm)], TABLE_3_6_7_TR[(psi, rpm)]
            for j, d in enumerate(("advance", "retard")):
                v = {n: getattr(reps[(n, psi, rpm)], d) for n in _NAMES36}
                row, vals = _lpv_row(v, os_th, tr_th, 3 * j, (f"{psi:g}", f"{rpm:g}", d))
                rows.append(row)
                values.update(vals)
                osv = {n: v[n].overshoot for n in v}
                th = dict(zip(_NAMES36, os_th[3 * j:3 * j + 3], strict=True))
                for n in _NAMES36:
                    sums.setdefault((d, n), []).append(osv[n])
                    th_sums.setdefault((d, n), []).append(th[n])
                c["rows"] += 1
                c["pi_highest"] += int(osv["PI"] >= max(osv["OCC"], osv["LPV"]))
                c["occ_lowest"] += int(osv["OCC"] <= min(osv["PI"], osv["LPV"]))
                c["lpv_between"] += int(osv["OCC"] <= osv["LPV"] <= osv["PI"])
                c["thesis_pi_highest"] += int(th["PI"] >= max(th["OCC"], th["LPV"]))
                for n in ("OCC", "LPV"):
                    above[n] += int(osv["PI"] >= osv[n])
                    th_above[n] += int(th["PI"] >= th[n])
                c["thesis_occ_lowest"] += int(th["OCC"] <= min(th["PI"], th["LPV"]))
    timing: dict[tuple[str, str, str], float] = {}
    th_timing: dict[tuple[str, str, str], float] = {}
    for j, d in enumerate(("advance", "retard")):
        for i, n in enumerate(_NAMES36):
            for metric, attr, table in (("rise", "rise_time", TABLE_3_6_7_TR),
                                        ("settling", "settling_time", TABLE_3_6_7_TS)):
                xs = [or_nan(getattr(getattr(reps[(n, p, r)], d), attr))
                      for p in _PRESSURES for r in _SPEEDS]
                fin = [x for x in xs if np.isfinite(x)]
                timing[(metric, d, n)] = float(np.mean(fin)) if fin else float("nan")
                th_timing[(metric, d, n)] = float(np.mean([v[3 * j + i]
                                                           for v in table.values()]))
    effort = {n: float(np.mean([getattr(reps[(n, p, r)], d).effort_rms for p in _PRESSURES
                                for r in _SPEEDS for d in ("advance", "retard")]))
              for n in ("OCC", "LPV", "PI")}
    return rows, values, _LpvCounts(
        **c, mean={k: float(np.mean(x)) for k, x in sums.items()},
        thesis_mean={k: float(np.mean(x)) for k, x in th_sums.items()}, effort=effort,
        pi_above=above, thesis_pi_above=th_above, timing=timing, thesis_timing=th_timing)


def _table3_6_3_7_render(rows: list[tuple[str, ...]], v36: dict[str, float], c: _LpvCounts,
                         claims: list[Claim], figures: tuple[str, ...]) -> ItemResult:
    header = ("psi", "rpm", "dir", "overshoot OCC thesis/vvtlab (°CA)",
              "overshoot PI thesis/vvtlab (°CA)", "overshoot LPV thesis/vvtlab (°CA)",
              "rise OCC thesis/vvtlab (s)", "rise PI thesis/vvtlab (s)",
              "rise LPV thesis/vvtlab (s)")
    mean, th_mean = c.mean, c.thesis_mean
    means_rows = [("mean", "", d, *(f"{th_mean[(d, n)]:.1f} / {mean[(d, n)]:.1f}"
                                    for n in _NAMES36), "", "", "") for d in ("advance", "retard")]

    def means(m: Mapping[tuple[str, str], float], d: str) -> str:
        return "/".join(f"{m[(d, n)]:.1f}" for n in ("OCC", "LPV", "PI"))

    order_ok = {d: cl.passes for d, cl in zip(("advance", "retard"), claims, strict=False)}
    eff = c.effort
    return ItemResult(
        "table3-6-3-7",
        thesis=f"mean overshoot OCC < LPV < PI (advance {means(th_mean, 'advance')}°, retard "
               f"{means(th_mean, 'retard')}°); OCC lowest in {c.thesis_occ_lowest}/16 rows, PI "
               f"highest in {c.thesis_pi_highest}/16",
        vvtlab=f"mean overshoot OCC/LPV/PI advance {means(mean, 'advance')}°, retard "
               f"{means(mean, 'retard')}°; OCC lowest in {c.occ_lowest}/{c.rows}, PI highest "
               f"in {c.pi_highest}/{c.rows}",
        verdict=judge(claims), claims=tuple(claims),
        values={**v36, **{f"mean overshoot {n} {d}.{w}": m[(d, n)]
                          for w, m in (("thesis", th_mean), ("vvtlab", mean))
                          for d in ("advance", "retard") for n in ("OCC", "LPV", "PI")},
                **{f"mean effort rms {n}": e for n, e in eff.items()},
                "rows": c.rows, "rows OCC lowest.vvtlab": c.occ_lowest,
                "rows OCC lowest.thesis": c.thesis_occ_lowest,
                "rows PI highest.vvtlab": c.pi_highest,
                "rows PI highest.thesis": c.thesis_pi_highest,
                "rows LPV between": c.lpv_between},
        explanation=_table3_6_3_7_explanation(
            effort=eff, effort_ok=eff["OCC"] < eff["LPV"] < eff["PI"],
            holds36=judge(claims) != "differs", n2=c.rows, order_ok=order_ok,
            pi_highest=c.pi_highest),
        table=(header, *rows, *means_rows), figures=figures)


def _table3_6_3_7_figures(ctx: ItemContext, sh: Mapping[str, Any]) -> tuple[str, ...]:
    def draw(path: Any) -> None:
        from vvtlab.plotting import plot_step_curves

        plot_step_curves(sh["lpv PI"].time, {n: sh[f"lpv {n}"].measured for n in _NAMES36},
                         path=path, reference=sh["lpv PI"].reference,
                         commands={n: sh[f"lpv {n}"].command for n in _NAMES36},
                         title="OCC, PI and LPV at 1200 rpm, 60 psi (Fig. 3-25/3-26)")

    return _fig(ctx, "table3-6-3-7_1200rpm_60psi.png", draw)


@reproduction_item("table3-6-3-7")
def item_table3_6_3_7(ctx: ItemContext) -> Sequence[ItemResult]:
    """Tables 3-6/3-7: LPV vs the fixed OCC and PI designs (compute, claims, render)."""
    reps, shown = _step_runs(ctx.seed)
    rows, values, counts = _lpv_table(reps)
    claims = _table3_6_3_7_claims(counts)
    return [_table3_6_3_7_render(rows, values, counts, claims,
                                 _table3_6_3_7_figures(ctx, shown))]

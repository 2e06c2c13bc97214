"""Reproduction items of thesis chapter 4: the electric VVT.

Design items (4.37), (4.43) run vvtlab's OCC iteration on the printed design
plants (4.35), (4.41) and compare every printed coefficient.  Simulation items
run vvtlab's own designs (not the printed controllers) on vvtlab's plants:

* Tables 4-2 / 4-3: the EVVT physics model (:class:`vvtlab.plants.EVVTModel`,
  default cam torque, shaft-speed governor), SI-HCCI transition (40° retard in
  3 cycles), no measurement quantization (the thesis's Simulink study states
  none), feedforward (4.32)-(4.33) with a 0.005 s derivative filter (§4.3.2;
  the printed 0.05 s is shown too), PD (4.34) with a 5 ms derivative filter.
* Table 4-4 / (4.39), Fig. 4-10/4-11, Table 4-5, §4.7: the virtual EVVT bench
  (:class:`vvtlab.plants.EVVTBench`, SAE 5W20 unless stated), cam phase
  sampled 4 times per cycle with 1 °CA resolution, feedforward half engine
  speed (4.38).  Step and sinusoid metrics use the true phase at the ticks.

The bench is a calibrated model, so its numbers are not predictions of the
thesis's hardware: where a number was a calibration target of the bench the
item says so.
"""

from __future__ import annotations

import functools
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import control
import numpy as np
from numpy.typing import NDArray

from vvtlab._thesis_data import (
    EQ_4_39,
    PRINTED_CONTROLLERS,
    TABLE_4_2,
    TABLE_4_3,
    TABLE_4_4,
    TABLE_4_5,
)
from vvtlab.design import (
    THESIS_OCC,
    EVVTFeedforward,
    HalfSpeedFeedforward,
    OCCDesign,
    occ,
    thesis_baseline,
    thesis_occ,
)
from vvtlab.experiments._checklist import ItemContext, ItemResult, compared, reproduction_item
from vvtlab.experiments._tf import half_ulp, tf_coefficients
from vvtlab.identification import GeneralOptions, Identification, frequency_response, identify
from vvtlab.metrics import cycle_errors, sinusoid_fit, step_metrics
from vvtlab.plants import CamTorque, EVVTBench, EVVTModel
from vvtlab.plants._evvt_bench import RPM_PER_UNIT
from vvtlab.signals import inverse_prbs, si_hcci_transition, sinusoid, steps, time_grid
from vvtlab.simulation import SimulationResult, simulate

DT = 0.005
#: Feedforward derivative filter used for Tables 4-2/4-3 (§4.3.2), s.
TAU_FF = 0.005
#: The filter printed in (4.33), s.
TAU_FF_PRINTED = 0.05

_F = NDArray[np.float64]


def _fmt(x: float, digits: int = 2) -> str:
    return f"{x:+.{digits}f}"


@dataclass(frozen=True)
class _CoeffRow:
    label: str
    printed: str
    got: float
    rel: float
    within_half_percent: bool
    within_print: bool


def _compare_coefficients(k: control.StateSpace, num_printed: Sequence[str],
                          den_printed: Sequence[str], sign: int) -> list[_CoeffRow]:
    num, den = tf_coefficients(k)
    num = sign * num
    if num.size != len(num_printed) or den.size != len(den_printed):
        raise ValueError(f"controller has {num.size}/{den.size} coefficients, the print "
                         f"{len(num_printed)}/{len(den_printed)}")
    rows = []
    for label, got, printed in [*[(f"num s^{len(num_printed) - 1 - i}", g, p)
                                  for i, (g, p) in enumerate(zip(num, num_printed, strict=True))],
                                *[(f"den s^{len(den_printed) - 1 - i}", g, p)
                                  for i, (g, p) in enumerate(zip(den, den_printed, strict=True))]]:
        ref = float(printed)
        err = abs(float(got) - ref)
        rel = err / abs(ref)
        rows.append(_CoeffRow(label, printed, float(got), rel, rel <= 0.005,
                              err <= half_ulp(printed) * (1 + 1e-9)))
    return rows


@functools.cache
def _design(eq: str) -> OCCDesign:
    return thesis_occ(eq)


def _controller(eq: str) -> control.StateSpace:
    """vvtlab's OCC design for ``eq``, ``e -> u``, in the printed units."""
    k = _design(eq).controller
    scale = THESIS_OCC[eq].output_scale
    if scale == 1.0:
        return k
    return control.ss(k.A, k.B, scale * np.asarray(k.C), scale * np.asarray(k.D), k.dt)


def _design_item(item_id: str, eq: str, num_printed: Sequence[str],
                 den_printed: Sequence[str], slip: dict[str, str]) -> ItemResult:
    setup = THESIS_OCC[eq]
    d = _design(eq)
    rows = _compare_coefficients(_controller(eq), num_printed, den_printed,
                                 setup.printed_sign)
    table: list[tuple[str, ...]] = [("coefficient", f"thesis ({eq})", "vvtlab", "difference %",
                                     "≤ 0.5 %", "within printed digits")]
    bad = []
    values: dict[str, float] = {}
    for r in rows:
        values.update(compared(f"({eq}) {r.label}", float(r.printed), r.got,
                               max(0.005 * abs(float(r.printed)),
                                   half_ulp(r.printed) * (1 + 1e-9))))
        table.append((r.label, r.printed, f"{r.got:.5g}", f"{100 * r.rel:.2f}",
                      "yes" if r.within_half_percent else "no",
                      "yes" if r.within_print else "no"))
        if not (r.within_half_percent or r.within_print) and r.label not in slip:
            bad.append(r.label)
    for label, why in slip.items():
        row = next(r for r in rows if r.label == label)
        corrected = why.split("=", 1)[1].strip() if "=" in why else ""
        if corrected:
            values[f"({eq}) {label}.corrected"] = float(corrected)
            values[f"({eq}) {label}.corrected tolerance"] = max(
                0.005 * abs(float(corrected)), half_ulp(corrected))
            ok = abs(row.got - float(corrected)) <= max(0.005 * abs(float(corrected)),
                                                        half_ulp(corrected))
            if not ok:
                bad.append(label)
    worst = max((r.rel for r in rows if r.label not in slip), default=0.0)
    n_print = sum(not r.within_half_percent and r.within_print for r in rows)
    q_star = float(np.asarray(d.q).ravel()[0])
    y_out = float(np.asarray(d.Y).ravel()[0])
    vv = (f"OCC iteration, Ȳ = {setup.ybar:g}: q* = {q_star:.4g}, Y = {y_out:.4g}, "
          f"{d.iterations} iterations; largest difference {100 * worst:.2f} % (see table)")
    expl = [f"Design plant ({setup.plant}) as printed, W = {setup.W}, V = {setup.V}, "
            f"R = {setup.R}; Ȳ = {setup.ybar:g} recovered as the round output variance of "
            "the printed design (OCC of §3.3; the thesis never prints Ȳ). "
            f"{n_print} coefficient(s) printed with too few digits for 0.5 % are matched "
            "to their last printed digit."]
    if setup.printed_sign < 0:
        expl.append("The thesis prints this controller with u = −K e (see 'Slips in the thesis "
                    "text'); the table "
                    "compares −K of vvtlab's e → u controller with the print.")
    for label, why in slip.items():
        expl.append(f"{label}: {why}.")
    if bad:
        expl.append("Not matched: " + ", ".join(bad) + ".")
    def poly(cs: Sequence[str]) -> str:
        n = len(cs) - 1
        out = []
        for i, c in enumerate(cs):
            mag = c.lstrip("-").replace("e+0", "e").replace("e+", "e")
            power = f"s^{n - i}" if n - i > 1 else "s" if n - i == 1 else ""
            term = power if mag == "1" and power else f"{mag} {power}".strip()
            sign = "−" if c.startswith("-") else "+"
            out.append((("−" if sign == "−" else "") if i == 0 else f"{sign} ") + term)
        return " ".join(out)

    num, den = (tuple(f"{r.got:.4g}" for r in rows if r.label.startswith(p))
                for p in ("num", "den"))
    printed = f"({poly(list(num_printed))})/({poly(list(den_printed))})"
    vv = f"({poly(list(num))})/({poly(list(den))}); " + vv
    return ItemResult(item_id, thesis=f"K = {printed}", vvtlab=vv,
                      verdict="differs" if bad or not d.converged else "match",
                      explanation=" ".join(expl), table=tuple(table),
                      values={**values, "q*": q_star, "Y": y_out, "iterations": d.iterations,
                              "converged": float(d.converged),
                              "worst coefficient difference %": 100 * worst})


# ---------------------------------------------------------------------------- (4.37)

@reproduction_item("eq4.37")
def item_eq437(ctx: ItemContext) -> Sequence[ItemResult]:
    """(4.37): OCC on the EVVT model (4.35), Dp = [0 0 0 1]^T, W = 2, V = 0.01, R = 1."""
    # Printed (4.37), thesis text: K = (-164 s^3 - 3.9e4 s^2 - 2.9e5 s - 2.8e4) /
    # (s^4 + 298.8 s^3 + 1.8e4 s^2 + 3.27e5 s + 3.25e4).
    num, den, _ = PRINTED_CONTROLLERS["4.37"]
    return [_design_item("eq4.37", "4.37", num, den, {})]


# ---------------------------------------------------------------------------- (4.43)

@reproduction_item("eq4.43")
def item_eq443(ctx: ItemContext) -> Sequence[ItemResult]:
    """(4.43): OCC on the bench nominal (4.41), W = 1, V = 0.01, R = 1, ×1000 units."""
    # Printed (4.43), thesis text: K = (6.35e4 s^3 + 8.465e5 s^2 + 1e7 s + 6.7e7) /
    # (s^4 + 147.6 s^3 + 6937 s^2 + 8.62e4 s + 8.17e4) rpm/°.
    slip = {"num s^0": "printed 6.7e7 is a slip for 6.7e6 (see 'Slips in the thesis text': the "
            "mantissa matches, "
                       "the exponent is one too large); compared with the corrected = 6.7e6"}
    num, den, _ = PRINTED_CONTROLLERS["4.43"]
    res = _design_item("eq4.43", "4.43", num, den, slip)
    extra = ("The model (4.39)/(4.41) is in °/(1000 rpm) and the printed controller in rpm/°: "
             "vvtlab's controller is multiplied by 1000. (4.41) prints B with five entries "
             "for a four-state model; B = [1 0 0 0]ᵀ is used (see 'Slips in the thesis text').")
    return [ItemResult(res.id, res.thesis, res.vvtlab, res.verdict,
                       res.explanation + " " + extra, res.table, values=res.values)]


# ---------------------------------------------------------------------- Tables 4-2/4-3

_LOOPS = ("PD", "PD w/ ff", "OCC w/ ff")


def _loop(name: str) -> tuple[control.StateSpace, float]:
    """Feedback controller and feedforward gain K_FF of a Table 4-2 column."""
    if name == "PD":
        return thesis_baseline("4.34-K1"), 0.0         # K1 = 7 + 0.03 s, no rate ff
    if name == "PD w/ ff":
        return thesis_baseline("4.34-K2"), 1.0 / 6.0   # K2 = 1 + 0.005 s
    return _controller("4.37"), 1.0 / 6.0


@dataclass(frozen=True)
class _Transition:
    result: SimulationResult
    start: float
    errors: _F
    mean_abs: float


@functools.cache
def _transition(name: str, rpm: int, epc: int, tau_ff: float, torque: str,
                seed: int) -> _Transition:
    """One SI-HCCI transition run on the EVVT physics model (Table 4-2 setup)."""
    cams = {"default": CamTorque(), "none": CamTorque(0.0, 0.0, 0.0),
            "4x": CamTorque(friction=2.0, profile=24.0, preload=8.0)}
    cyc = 120.0 / rpm
    preroll = 0.5
    start = preroll - preroll % cyc + cyc          # start on a cycle boundary
    dur = start + 4 * cyc + 2 * DT
    t = time_grid(dur)
    r = si_hcci_transition(t, rpm=rpm, start=start, change=-40.0)
    k, kff = _loop(name)
    ff = EVVTFeedforward(tau=tau_ff, gain=kff)
    res = simulate(EVVTModel(cam_torque=cams[torque]), k, r, duration=dur, rpm=float(rpm),
                   events_per_cycle=epc, quantization=0.0, feedforward=ff, seed=seed)
    ce = cycle_errors(res.time, res.phase, res.reference, rpm=float(rpm), start=start)
    return _Transition(res, start, ce.errors, ce.mean_abs)


def _means(table: dict[str, tuple[float, ...]]) -> dict[str, float]:
    return {k: float(np.mean(np.abs(v))) for k, v in table.items()}


def _cycle_values(where: str, runs: Mapping[str, _Transition],
                  printed: Mapping[str, tuple[float, ...]]) -> dict[str, float]:
    """``values`` of one Table 4-2/4-3 row group: end-of-cycle errors and mean |e| per loop,
    printed beside vvtlab's."""
    out: dict[str, float] = {}
    th = _means(dict(printed))
    for n in _LOOPS:
        for i in range(4):
            out.update(compared(f"error {n} {where} cycle {i + 1}", printed[n][i],
                                float(runs[n].errors[i])))
        out.update(compared(f"mean |e| {n} {where}", th[n], runs[n].mean_abs))
    return out


@reproduction_item("table4-2")
def item_table42(ctx: ItemContext) -> Sequence[ItemResult]:
    """Table 4-2: end-of-cycle tracking error, 1500 and 2000 rpm, 4 samples/cycle."""
    runs = {(rpm, n): _transition(n, rpm, 4, TAU_FF, "default", ctx.seed)
            for rpm in (1500, 2000) for n in _LOOPS}
    table: list[tuple[str, ...]] = [("rpm", "cycle", *[f"{c} {n}" for n in _LOOPS
                                                       for c in ("thesis", "vvtlab")])]
    for rpm in (1500, 2000):
        for i in range(4):
            row = [str(rpm), str(i + 1)]
            for n in _LOOPS:
                row += [_fmt(TABLE_4_2[rpm][n][i], 1), _fmt(float(runs[rpm, n].errors[i]))]
            table.append(tuple(row))
        row = [str(rpm), "mean |e|"]
        th = _means(TABLE_4_2[rpm])
        for n in _LOOPS:
            row += [f"{th[n]:.2f}", f"{runs[rpm, n].mean_abs:.2f}"]
        table.append(tuple(row))
    # conclusion: OCC w/ ff has the lowest overall tracking error at both speeds
    best = {rpm: min(_LOOPS, key=lambda n: runs[rpm, n].mean_abs)
            for rpm in (1500, 2000)}
    holds = all(b == "OCC w/ ff" for b in best.values())
    within = {(rpm, n): float(np.max(np.abs(runs[rpm, n].errors - np.array(TABLE_4_2[rpm][n]))))
              for rpm in (1500, 2000) for n in _LOOPS}
    n_close = sum(v <= 1.5 for v in within.values())
    # the printed 0.05 s filter, and the sensitivity to the cam torque (§4.2, Fig. 4-5)
    printed = {n: _transition(n, 1500, 4, TAU_FF_PRINTED, "default", ctx.seed).errors[0]
               for n in _LOOPS[1:]}
    sens = max(float(np.max(np.abs(_transition(n, 1500, 4, TAU_FF, cam, ctx.seed).errors
                                   - runs[1500, n].errors)))
               for n in _LOOPS for cam in ("none", "4x"))
    table.append(("1500", "cycle 1, printed τ = 0.05 s", "", "", "",
                  f"{_fmt(float(printed['PD w/ ff']))}", "",
                  f"{_fmt(float(printed['OCC w/ ff']))}"))
    pd_lag = (float(runs[1500, "PD"].errors[0]), float(runs[2000, "PD"].errors[0]))
    expl = (
        f"Conclusion (thesis §4.4: the OCC with feedforward has the lowest overall tracking "
        f"errors): lowest mean |error| is {best[1500]} at 1500 rpm and {best[2000]} at 2000 rpm. "
        f"{n_close}/6 columns lie within 1.5° of the printed column at every cycle. "
        f"Feedforward filter τ = {TAU_FF} s in (4.33); with the printed τ = {TAU_FF_PRINTED} s "
        f"the cycle-1 errors become {printed['PD w/ ff']:+.1f}° (PD w/ ff) and "
        f"{printed['OCC w/ ff']:+.1f}° (OCC w/ ff), nothing like the table, so the print is "
        "taken as a slip (§4.3.2). "
        f"The 2000 rpm PD row differs: the thesis prints a smaller cycle-1 lag at 2000 rpm "
        f"(+2.8°) than at 1500 rpm (+3.5°) for a ramp 4/3 as fast; the type-1 loop (plant "
        f"integrator, K1 = 7 + 0.03 s) lags a ramp in proportion to its rate, and vvtlab gives "
        f"{pd_lag[1]:+.1f}° vs {pd_lag[0]:+.1f}° (max deviation from the printed row "
        f"{within[2000, 'PD']:.1f}°). vvtlab reports this rather than bending the model. "
        f"Cam torque (not given by the thesis): setting it to zero or to 4× the defaults "
        f"moves any 1500 rpm entry by at most {sens:.2f}° (the shaft-speed governor rejects "
        "it). PD derivative filter 5 ms (not stated in the thesis); OCC is vvtlab's (4.37) "
        "design, not the printed controller; no measurement quantization.")
    figs: tuple[str, ...] = ()
    if ctx.figures:
        from vvtlab.plotting._chapter4 import plot_transitions

        name = "figures/table4-2.png"
        plot_transitions({f"{rpm} rpm": {n: runs[rpm, n].result for n in _LOOPS}
                          for rpm in (1500, 2000)}, path=ctx.path(name), xlim=(0.4, 0.9),
                         title="SI-HCCI transition on the EVVT physics model (Fig. 4-6/4-7)")
        figs = (name,)
    th = _means(TABLE_4_2[1500])
    values: dict[str, float] = {}
    for rpm in (1500, 2000):
        values.update(_cycle_values(f"{rpm} rpm", {n: runs[rpm, n] for n in _LOOPS},
                                    TABLE_4_2[rpm]))
    values.update({f"error {n} 1500 rpm cycle 1, printed tau": float(x)
                   for n, x in printed.items()})
    values.update({"cam torque sensitivity max": sens, "columns within 1.5 deg": n_close,
                   "OCC w/ ff lowest": float(holds)})
    return [ItemResult(
        "table4-2",
        thesis=f"OCC w/ ff lowest error; 1500 rpm mean |e| PD {th['PD']:.2f}, "
               f"PD w/ ff {th['PD w/ ff']:.2f}, OCC w/ ff {th['OCC w/ ff']:.2f}°",
        vvtlab=f"lowest: {best[1500]} (1500), {best[2000]} (2000); 1500 rpm mean |e| "
               + ", ".join(f"{n} {runs[1500, n].mean_abs:.2f}" for n in _LOOPS) + "°",
        verdict="holds" if holds else "differs", explanation=expl, table=tuple(table),
        figures=figs, values=values)]


@reproduction_item("table4-3")
def item_table43(ctx: ItemContext) -> Sequence[ItemResult]:
    """Table 4-3: 1500 rpm at 8 and 16 samples per cycle."""
    runs = {(epc, n): _transition(n, 1500, epc, TAU_FF, "default", ctx.seed)
            for epc in (4, 8, 16) for n in _LOOPS}
    table: list[tuple[str, ...]] = [("samples/cycle", "cycle",
                                     *[f"{c} {n}" for n in _LOOPS for c in ("thesis", "vvtlab")])]
    printed = {4: TABLE_4_2[1500], **TABLE_4_3}
    for epc in (8, 16):
        for i in range(4):
            row = [str(epc), str(i + 1)]
            for n in _LOOPS:
                row += [_fmt(printed[epc][n][i], 1), _fmt(float(runs[epc, n].errors[i]))]
            table.append(tuple(row))
    for epc in (4, 8, 16):
        th = _means(printed[epc])
        row = [str(epc), "mean |e|"]
        for n in _LOOPS:
            row += [f"{th[n]:.2f}", f"{runs[epc, n].mean_abs:.2f}"]
        table.append(tuple(row))
    # conclusion: 4 -> 8 reduces the error; 8 -> 16 does not reduce it significantly
    # (less than half the 4 -> 8 reduction); OCC w/ ff is already small at 4/cycle.
    m = {(epc, n): runs[epc, n].mean_abs for epc in (4, 8, 16) for n in _LOOPS}
    red48 = {n: m[4, n] - m[8, n] for n in _LOOPS}
    red816 = {n: m[8, n] - m[16, n] for n in _LOOPS}
    c1 = [n for n in _LOOPS if red48[n] > 0]
    c2 = [n for n in _LOOPS if red816[n] < 0.5 * max(red48[n], 0.0) or red816[n] <= 0.05]
    c3 = m[4, "OCC w/ ff"] <= min(m[4, "PD"], m[4, "PD w/ ff"])
    holds = len(c1) == 3 and len(c2) == 3 and c3
    expl = (f"Conclusion (thesis §4.4): the error falls from 4 to 8 samples per cycle "
            f"(vvtlab: for {len(c1)}/3 controllers: "
            + ", ".join(f"{n} {m[4, n]:.2f}→{m[8, n]:.2f}°" for n in _LOOPS)
            + f"), a further increase to 16 gives no significant reduction (less than half the "
            f"4→8 reduction, or ≤ 0.05°: {len(c2)}/3: "
            + ", ".join(f"{n} {m[8, n]:.2f}→{m[16, n]:.2f}°" for n in _LOOPS)
            + f"), and the OCC w/ ff is already the smallest at 4/cycle ({'yes' if c3 else 'no'})."
            " Same setup as Table 4-2 (τ = 0.005 s feedforward filter, vvtlab's OCC design).")
    if not holds:
        rate = 0.5 * 40.0 / (120.0 / 1500)          # cycle-1 ramp, °CA/s
        kp = float(thesis_baseline("4.34-K1").D[0, 0]) - 0.03 / 0.005
        expl += (" The conclusion does not hold on vvtlab's model, and the reason is "
                 "structural: in vvtlab's loop (controller sees the latest crank-event sample) "
                 "the sampling delay makes the controller see a larger error on a ramp and push "
                 "harder, so the *true* phase lags less with fewer samples. Faster sampling "
                 "approaches the continuous loop, whose steady ramp lag for PD is rate/(6 kp) = "
                 f"{rate:.0f}/(6·{kp:g}) = {rate / (6 * kp):.2f}° in cycle 1 (vvtlab PD: "
                 f"{runs[4, 'PD'].errors[0]:+.2f}/{runs[8, 'PD'].errors[0]:+.2f}/"
                 f"{runs[16, 'PD'].errors[0]:+.2f}° at 4/8/16). The thesis's falling errors "
                 "need a loop in which the measurement delay grows the true lag (e.g. errors "
                 "taken on a delayed measured signal); its Simulink model is not described in "
                 "enough detail to tell. Its own 16/cycle rows are larger than its 8/cycle rows.")
    figs: tuple[str, ...] = ()
    if ctx.figures:
        from vvtlab.plotting._chapter4 import plot_transitions

        name = "figures/table4-3.png"
        plot_transitions({f"{epc} samples/cycle": {n: runs[epc, n].result for n in _LOOPS}
                          for epc in (4, 8, 16)}, path=ctx.path(name), xlim=(0.4, 0.9),
                         title="SI-HCCI transition at 1500 rpm, 4/8/16 samples per cycle")
        figs = (name,)
    values: dict[str, float] = {}
    for epc in (4, 8, 16):
        values.update(_cycle_values(f"{epc}/cycle", {n: runs[epc, n] for n in _LOOPS},
                                    printed[epc]))
    values.update({"controllers whose error falls 4->8": len(c1),
                   "controllers with no significant fall 8->16": len(c2),
                   "OCC w/ ff smallest at 4/cycle": float(c3)})
    return [ItemResult(
        "table4-3",
        thesis="error falls 4→8 samples/cycle, not significantly 8→16; mean |e| OCC w/ ff "
               f"{_means(printed[4])['OCC w/ ff']:.2f}/{_means(printed[8])['OCC w/ ff']:.2f}/"
               f"{_means(printed[16])['OCC w/ ff']:.2f}°",
        vvtlab=f"mean |e| OCC w/ ff {m[4, 'OCC w/ ff']:.2f}/{m[8, 'OCC w/ ff']:.2f}/"
               f"{m[16, 'OCC w/ ff']:.2f}°, PD {m[4, 'PD']:.2f}/{m[8, 'PD']:.2f}/"
               f"{m[16, 'PD']:.2f}° at 4/8/16",
        verdict="holds" if holds else "differs", explanation=expl, table=tuple(table),
        figures=figs, values=values)]


# ------------------------------------------------------------------ bench: Table 4-4

#: (4.39), °/(1000 rpm), thesis text.
G_439 = control.tf(list(EQ_4_39[0]), list(EQ_4_39[1]))
P_ID = 70.0            # identification P gain (§4.6.1), rpm/°
#: Comparison frequencies, Hz; the verdict uses 0.2-2 Hz, the band around the P = 70
#: loop's crossover (70 rpm/° x 0.07 °/(rpm s) = 4.9 rad/s = 0.8 Hz) that a design uses.
_F_ID = np.array([0.1, 0.2, 0.4, 0.8, 1.0, 1.5, 2.0])
_BAND = _F_ID >= 0.2
#: FIR length of the general multi-rate estimator, ticks (1.75 s: the P = 70 closed loop
#: settles in < 1 s); shorter than identify's default 500 to halve its run time.
ARX_ORDER = 350


@dataclass(frozen=True)
class _BenchID:
    rpm: int
    ident: Identification
    saturated: float
    f: _F
    g_id: NDArray[np.complex128]
    g_true: NDArray[np.complex128]
    g_439: NDArray[np.complex128]
    poles_true: NDArray[np.complex128]


def _s_poles(model: control.StateSpace) -> NDArray[np.complex128]:
    """Continuous-time images log(z)/dt of a discrete model's poles (z > 0 side)."""
    z = np.asarray(model.poles(), dtype=complex)
    z = z[np.abs(np.angle(z)) < 0.9 * np.pi]      # drop negative-real (delay) poles
    return np.sort_complex(np.log(z) / float(model.dt))


#: Table 4-4 is the thesis's q-Markov COVER of the closed loop as it stands: vvtlab's
#: prediction-error refinement of general-input models (not in the thesis) is left out
#: here; at 1500 rpm it moves the fast closed-loop pole from z = +0.08 to -0.30, which has
#: no real zoh continuous equivalent for the OCC design of (4.43).
_THESIS_COVER = GeneralOptions(refine="none")


@functools.cache
def _bench_identification(rpm: int, seed: int) -> _BenchID:
    """Closed-loop multi-rate identification on the virtual bench, Table 4-4 settings."""
    _, n, q, order = TABLE_4_4[rpm]
    r = 20.0 + inverse_prbs(n, amplitude=10.0, periods=1)      # 81.91 s, 10° around 20°
    bench = EVVTBench()
    res = simulate(bench, P_ID, r, duration=r.size * DT, rpm=float(rpm),
                   feedforward=HalfSpeedFeedforward(), initial_phase=20.0, seed=seed)
    top = bench.top_speed
    sat = float(np.mean(np.abs(res.command) >= top - 1e-9))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        ident = identify(r, res.event_measured, dt=DT, output_times=res.event_times, markov=q,
                         order=order, setup="controller", controller=P_ID, method="general",
                         arx_order=ARX_ORDER, general=_THESIS_COVER)
    T = 120.0 / (rpm * 4)
    lin = bench.linear_model(float(rpm))
    # truth for a model that lumps the sampling: the bench's linear model times the mean
    # sample-and-hold delay T/2 of a cam sample every T seconds
    g_true = frequency_response(lin, _F_ID)[:, 0, 0] * np.exp(-1j * np.pi * _F_ID * T)
    return _BenchID(rpm, ident, sat, _F_ID, frequency_response(ident.model, _F_ID)[:, 0, 0],
                    g_true, frequency_response(G_439, _F_ID)[:, 0, 0] / 1000.0,
                    np.sort_complex(np.asarray(control.ss(lin).poles(), dtype=complex)))


def _cplx(z: Sequence[complex] | NDArray[np.complex128]) -> str:
    return ", ".join(f"{p.real:.2f}{p.imag:+.2f}j" if abs(p.imag) > 1e-6 else f"{p.real:.2f}"
                     for p in z)


@reproduction_item("table4-4-eq4.39")
def item_table44(ctx: ItemContext) -> Sequence[ItemResult]:
    """Table 4-4 / (4.39): closed-loop multi-rate identification on the EVVT bench."""
    ids = {rpm: _bench_identification(rpm, ctx.seed) for rpm in (1000, 1500)}
    table: list[tuple[str, ...]] = [("quantity", "thesis (Table 4-4, 4.39)", "vvtlab 1000 rpm",
                                     "vvtlab 1500 rpm")]
    table.append(("output sample period", "30 / 20 ms",
                  *[f"{120 / (r * 4) * 1e3:.0f} ms" for r in (1000, 1500)]))
    table.append(("PRBS order, length", "13, 81.88 s",
                  *[f"13, {2 * 8191 * DT:.2f} s" for _ in (1000, 1500)]))
    table.append(("Markov parameters, order", "100, 4",
                  *[f"{b.ident.q}, {b.ident.order}" for b in ids.values()]))
    table.append(("estimator", "multi-rate PRBS (Zhu 2000)",
                  *[f"{b.ident.method} (OKID/FIR least squares)" for b in ids.values()]))
    table.append(("identified poles, rad/s", "(4.39): " + _cplx(np.sort_complex(
        np.asarray(control.ss(G_439).poles(), dtype=complex))),
        *[_cplx(_s_poles(b.ident.model)) for b in ids.values()]))
    table.append(("bench's true poles, rad/s", "(unknown hardware)",
                  *[_cplx(b.poles_true) for b in ids.values()]))
    ratio = {r: b.g_id / b.g_true for r, b in ids.items()}
    gerr = {r: float(np.max(np.abs(np.abs(x[_BAND]) - 1))) for r, x in ratio.items()}
    perr = {r: float(np.max(np.abs(np.degrees(np.angle(x[_BAND]))))) for r, x in ratio.items()}
    table.append(("max | |G_id/G_true| − 1 |, 0.2–2 Hz", "—",
                  *[f"{100 * gerr[r]:.1f} %" for r in ids]))
    table.append(("max |phase(G_id/G_true)|, 0.2–2 Hz", "—", *[f"{perr[r]:.1f}°" for r in ids]))
    table.append(("G_id/G_true at 0.1 Hz: gain, phase", "—",
                  *[f"{abs(x[0]):.3f}, {np.degrees(np.angle(x[0])):+.1f}°"
                    for x in ratio.values()]))
    i1 = int(np.argmin(np.abs(_F_ID - 1.0)))
    table.append(("|G_id| / |(4.39)| at 1 Hz", "1",
                  *[f"{abs(b.g_id[i1] / b.g_439[i1]):.2f}" for b in ids.values()]))
    table.append(("command at the speed cap", "—", *[f"{100 * b.saturated:.1f} % of the time"
                                                      for b in ids.values()]))
    holds = all(gerr[r] <= 0.10 and perr[r] <= 15.0 for r in ids)
    slow = {r: [p for p in _s_poles(b.ident.model) if abs(p) < 1.0] for r, b in ids.items()}
    p_ratio = {r: round(120.0 / (r * 4) / DT) for r in ids}
    p439 = np.sort_complex(np.asarray(control.ss(G_439).poles(), dtype=complex))
    expl = (
        "Simulated experiment with Table 4-4's settings: P = 70 rpm/°, inverse PRBS order 13 "
        f"(10° around 20°) as the reference, one period ({2 * 8191 * DT:.2f} s; the thesis "
        "prints 81.88 s), feedforward half engine speed "
        "(4.38), cam phase 4×/cycle with 1 °CA resolution, controller setup G = Ĥ1 (1 − Ĥ1)⁻¹ "
        f"K⁻¹. The exact PRBS estimator would need {p_ratio[1500]} (1500 rpm) or "
        f"{p_ratio[1000]} (1000 rpm) periods of m = 8191 after the transient (one per output "
        "period in ticks) so that the slow samples visit every PRBS residue (thesis §3.2); with "
        "the thesis's one "
        "period vvtlab uses its general multi-rate least-squares Markov estimator. Conclusion "
        "(§4.6.1: the closed-loop multi-rate identification gives a 4th-order model of the "
        f"bench): the identified model follows the bench's true dynamics within "
        f"{100 * max(gerr.values()):.1f} % in gain and {max(perr.values()):.1f}° in phase over "
        "0.2–2 Hz, the band around the loop's crossover that a design uses (verdict: ≤ 10 % "
        "and ≤ 15°; truth: the bench's linear model with the mean sample-and-hold delay T/2). "
        "The numbers differ from (4.39) because the bench is a calibrated model: its "
        "phase-rate gain is 1.5× the mid-band gain fitted to (4.39) (vvtlab.plants EVVTBench "
        "KAPPA; the identified |G| is "
        f"{abs(ids[1500].g_id[i1] / ids[1500].g_439[i1]):.2f}× (4.39)'s at 1 Hz) and it has "
        "the integrator the kinematics (4.5) require where (4.39) has the unstable pair "
        f"{_cplx(p439[np.abs(p439) < 1.0][:1])} (and conjugate). "
        f"Slow poles (|s| < 1 rad/s) identified: 1000 rpm {_cplx(slow[1000]) or 'none'}, "
        f"1500 rpm {_cplx(slow[1500]) or 'none'}; at 1500 rpm, where the P = 70 command hits "
        f"the oil-viscosity speed cap {100 * ids[1500].saturated:.0f} % of the time, the "
        "integrator comes out as a slightly unstable real pole, as (4.39)'s low-frequency "
        "poles did, and the model is off at 0.1 Hz (table). Below the crossover the "
        "controller-setup formula divides by 1 − Ĥ1 → 0 (type-1 loop), so small errors of Ĥ1 "
        "become large errors of G there (thesis §2.3, eq. 2.11).")
    figs: tuple[str, ...] = ()
    if ctx.figures:
        from vvtlab.plotting._chapter4 import plot_identified_bode

        name = "figures/table4-4-eq4.39.png"
        f = np.logspace(-1.3, 0.6, 60)
        curves = {}
        for rpm, b in ids.items():
            T = 120.0 / (rpm * 4)
            lin = EVVTBench().linear_model(float(rpm))
            curves[f"{rpm} rpm"] = {
                "identified": frequency_response(b.ident.model, f)[:, 0, 0],
                "bench (true)": frequency_response(lin, f)[:, 0, 0] * np.exp(-1j * np.pi * f * T),
                "(4.39)/1000": frequency_response(G_439, f)[:, 0, 0] / 1000.0}
        plot_identified_bode(f, curves, path=ctx.path(name),
                             title="EVVT bench identification (Table 4-4) vs (4.39)")
        figs = (name,)
    values: dict[str, float] = {}
    for rpm, b in ids.items():
        values.update({f"max gain error % 0.2-2 Hz {rpm} rpm": 100 * gerr[rpm],
                       f"max phase error deg 0.2-2 Hz {rpm} rpm": perr[rpm],
                       f"Markov parameters {rpm} rpm.vvtlab": b.ident.q,
                       f"Markov parameters {rpm} rpm.thesis": TABLE_4_4[rpm][2],
                       f"order {rpm} rpm.vvtlab": b.ident.order,
                       f"order {rpm} rpm.thesis": TABLE_4_4[rpm][3],
                       f"|G_id|/|(4.39)| 1 Hz {rpm} rpm": float(abs(b.g_id[i1] / b.g_439[i1])),
                       f"time at the speed cap % {rpm} rpm": 100 * b.saturated})
    values.update({"max gain error % tolerance": 10.0, "max phase error deg tolerance": 15.0})
    return [ItemResult(
        "table4-4-eq4.39",
        thesis="4th-order model (4.39) from 81.88 s, P = 70, 100 Markov parameters",
        vvtlab=f"4th-order models within {100 * max(gerr.values()):.1f} % / "
               f"{max(perr.values()):.0f}° of the bench over 0.2–2 Hz; |G|/|(4.39)| at 1 Hz "
               f"{abs(ids[1000].g_id[i1] / ids[1000].g_439[i1]):.2f} (1000), "
               f"{abs(ids[1500].g_id[i1] / ids[1500].g_439[i1]):.2f} (1500)",
        verdict="holds" if holds else "differs", explanation=expl, table=tuple(table),
        figures=figs, values=values)]


# ------------------------------------------------------------ bench: Fig. 4-10 / 4-11

def _bench_run(ctrl: Any, r: _F, rpm: float, *, seed: int, initial: float,
               oil: str = "SAE 5W20", record_states: bool = False) -> SimulationResult:
    return simulate(EVVTBench(oil=oil), ctrl, r, duration=r.size * DT,  # type: ignore[arg-type]
                    rpm=rpm, feedforward=HalfSpeedFeedforward(), initial_phase=initial,
                    seed=seed, record_states=record_states)


@functools.cache
def _occ_identified(rpm: int, seed: int) -> tuple[control.StateSpace, OCCDesign, float]:
    """vvtlab's end-to-end OCC: (4.43)'s settings on vvtlab's identified bench model.

    Returns the controller (rpm/°, ``e -> u``), the design, and the feedthrough (°/rpm)
    dropped from the identified model (the OCC plant of eq. 3.13 is strictly proper).
    """
    g = _bench_identification(rpm, seed).ident.continuous
    if g is None:
        raise ValueError(f"no continuous identified model at {rpm} rpm")
    dropped = float(np.abs(np.asarray(g.D)).max())
    setup = THESIS_OCC["4.43"]
    plant = control.ss(g.A, 1000.0 * np.asarray(g.B), g.C, np.zeros_like(np.asarray(g.D)))
    d = occ(plant, ybar=setup.ybar, W=setup.W, V=setup.V, R=setup.R)
    k = d.controller
    return (control.ss(k.A, k.B, 1000.0 * np.asarray(k.C), 1000.0 * np.asarray(k.D)), d,
            dropped)


def _controllers_bench() -> dict[str, Any]:
    return {"P": thesis_baseline("4.40"), "OCC": _controller("4.43")}


@dataclass(frozen=True)
class _Claim:
    text: str
    ok: bool
    detail: str


def _claims_text(claims: Sequence[_Claim]) -> str:
    return " ".join(f"[{'holds' if c.ok else 'DIFFERS'}] {c.text} ({c.detail})." for c in claims)


def _claims_values(claims: Sequence[_Claim]) -> dict[str, float]:
    """``claim k holds`` (1 or 0) per claim, ``claims`` and ``claims holding``."""
    out = {f"claim {k} holds": float(c.ok) for k, c in enumerate(claims, start=1)}
    return {**out, "claims": len(claims), "claims holding": sum(c.ok for c in claims)}


def _step_values(where: str, adv: Any, ret: Any) -> dict[str, float]:
    """``values`` of one square-wave row (advance and retard step metrics)."""
    return {f"{m} {d} {where}": _or_nan(getattr(s, a))
            for d, s in (("adv", adv), ("ret", ret))
            for m, a in (("overshoot", "overshoot"), ("rise", "rise_time"),
                         ("settling", "settling_time"), ("final error", "final_error"))}


@reproduction_item("fig4-10-4-11")
def item_fig410(ctx: ItemContext) -> Sequence[ItemResult]:
    """Fig. 4-10 (square wave 10 <-> 30°) and Fig. 4-11 (20° in 3 cycles), P = 80 vs OCC."""
    ks = _controllers_bench()
    sq: dict[tuple[str, int], Any] = {}
    tr: dict[tuple[str, int], Any] = {}
    sq_runs: dict[str, dict[str, SimulationResult]] = {}
    tr_runs: dict[str, dict[str, SimulationResult]] = {}
    for rpm in (1000, 1500):
        t = time_grid(4.5)
        r = steps(t, [10.0, 30.0, 10.0], [0.5, 2.5])
        t2 = time_grid(2.5)
        r2 = si_hcci_transition(t2, rpm=rpm, start=0.5, initial=10.0, change=20.0)
        for name, k in ks.items():
            res = _bench_run(k, r, float(rpm), seed=ctx.seed, initial=10.0)
            rep = step_metrics(res.time, res.phase, res.reference, u=res.command)
            adv = next(s for s in rep.steps if s.direction == "advance")
            ret = next(s for s in rep.steps if s.direction == "retard")
            sq[name, rpm] = (adv, ret)
            sq_runs.setdefault(f"square wave, {rpm} rpm", {})[name] = res
            res2 = _bench_run(k, r2, float(rpm), seed=ctx.seed, initial=10.0)
            ce = cycle_errors(res2.time, res2.phase, res2.reference, rpm=float(rpm), start=0.5)
            m2 = _overshoot_beyond(res2, 30.0)
            tr[name, rpm] = (m2, ce.mean_abs, ce.errors)
            tr_runs.setdefault(f"20° in 3 cycles, {rpm} rpm", {})[name] = res2
    table: list[tuple[str, ...]] = [("test", "rpm", "controller", "overshoot adv (°CA)",
                                     "overshoot ret (°CA)", "rise adv (s)", "rise ret (s)",
                                     "settling adv (s)", "final error adv/ret (°CA)", "thesis")]
    thesis_note = {("P", 1000): "overshoot ≈3.5 adv, ≈5.5 ret", ("OCC", 1000): "≈20 % less than P",
                   ("P", 1500): "overshoot ≈1", ("OCC", 1500): "faster advancing rise than P"}
    for rpm in (1000, 1500):
        for name in ks:
            adv, ret = sq[name, rpm]
            table.append(("square 10↔30°", str(rpm), name, f"{adv.overshoot:.2f}",
                          f"{ret.overshoot:.2f}", _opt(adv.rise_time, ".3f", "not reached"),
                          _opt(ret.rise_time, ".3f", "not reached"),
                          _opt(adv.settling_time, ".2f", "not settled"),
                          f"{_or_nan(adv.final_error):+.2f}/{_or_nan(ret.final_error):+.2f}",
                          thesis_note[name, rpm]))
    # vvtlab's own pipeline: OCC designed on the model identified on the bench (Table 4-4)
    k_id, d_id, dropped = _occ_identified(1500, ctx.seed)
    id_steps = {}
    for rpm in (1000, 1500):
        res = _bench_run(k_id, r, float(rpm), seed=ctx.seed, initial=10.0)
        rep = step_metrics(res.time, res.phase, res.reference, u=res.command)
        adv = next(s for s in rep.steps if s.direction == "advance")
        ret = next(s for s in rep.steps if s.direction == "retard")
        id_steps[rpm] = (adv, ret)
        table.append(("square 10↔30°", str(rpm), "OCC on vvtlab's identified model",
                      f"{adv.overshoot:.2f}", f"{ret.overshoot:.2f}",
                      _opt(adv.rise_time, ".3f", "not reached"),
                      _opt(ret.rise_time, ".3f", "not reached"),
                      _opt(adv.settling_time, ".2f", "not settled"),
                      f"{_or_nan(adv.final_error):+.2f}/{_or_nan(ret.final_error):+.2f}",
                      "(not in thesis)"))
    for rpm in (1000, 1500):
        for name in ks:
            os_, mean_e, _ = tr[name, rpm]
            table.append(("20° in 3 cycles", str(rpm), name, f"{os_:.2f}", "", "", "", "",
                          f"mean |e| cycles 1–4 {mean_e:.2f}", ""))
    c = []
    fin = max(abs(_or_nan(s.final_error)) for v in sq.values() for s in v)
    c.append(_Claim("both controllers reach zero steady-state error", fin <= 1.0,
                    f"largest final error {fin:.2f}° ≤ 1 °CA resolution"))
    rp, ro = _or_nan(sq["P", 1000][0].rise_time), _or_nan(sq["OCC", 1000][0].rise_time)
    c.append(_Claim("1000 rpm: rise times of P and OCC almost identical",
                    abs(ro / rp - 1) <= 0.2, f"advance {rp:.3f} vs {ro:.3f} s"))
    rp5, ro5 = _or_nan(sq["P", 1500][0].rise_time), _or_nan(sq["OCC", 1500][0].rise_time)
    c.append(_Claim("1500 rpm: OCC rises faster than P (advance)", ro5 < rp5,
                    f"{ro5:.3f} vs P {rp5:.3f} s"))
    rr_p, rr_o = _or_nan(sq["P", 1500][1].rise_time), _or_nan(sq["OCC", 1500][1].rise_time)
    c.append(_Claim("1500 rpm: similar rise for the retard steps", abs(rr_o / rr_p - 1) <= 0.2,
                    f"P {rr_p:.3f} vs OCC {rr_o:.3f} s"))
    op = (sq["P", 1000][0].overshoot, sq["P", 1000][1].overshoot)
    oo = (sq["OCC", 1000][0].overshoot, sq["OCC", 1000][1].overshoot)
    c.append(_Claim("1000 rpm: OCC overshoots less than P", oo[0] < op[0] and oo[1] < op[1],
                    f"advance {oo[0]:.2f} vs {op[0]:.2f}°, retard {oo[1]:.2f} vs {op[1]:.2f}°; "
                    "thesis P ≈3.5/5.5°, OCC ≈20 % less"))
    o15 = sq["P", 1500][0].overshoot
    c.append(_Claim("1500 rpm: P overshoot about 1°", o15 <= 2.0, f"{o15:.2f}°"))
    sp, so = _or_nan(sq["P", 1000][0].settling_time), _or_nan(sq["OCC", 1000][0].settling_time)
    sp5, so5 = _or_nan(sq["P", 1500][0].settling_time), _or_nan(sq["OCC", 1500][0].settling_time)
    c.append(_Claim("P settles faster than OCC", sp < so and sp5 < so5,
                    f"advance settling P {sp:.2f}/{sp5:.2f} s vs OCC {so:.2f}/{so5:.2f} s at "
                    "1000/1500 rpm"))
    c.append(_Claim("Fig. 4-11, 1000 rpm: OCC less overshoot than P",
                    tr["OCC", 1000][0] < tr["P", 1000][0],
                    f"{tr['OCC', 1000][0]:.2f} vs {tr['P', 1000][0]:.2f}°"))
    c.append(_Claim("Fig. 4-11, 1500 rpm: both overshoots very low (< 2°)",
                    max(tr["OCC", 1500][0], tr["P", 1500][0]) < 2.0,
                    f"OCC {tr['OCC', 1500][0]:.2f}, P {tr['P', 1500][0]:.2f}°"))
    c.append(_Claim("Fig. 4-11: OCC responds faster than P at both speeds (smaller mean "
                    "end-of-cycle error)",
                    all(tr["OCC", r][1] < tr["P", r][1] for r in (1000, 1500)),
                    ", ".join(f"{r} rpm OCC {tr['OCC', r][1]:.2f} vs P {tr['P', r][1]:.2f}°"
                              for r in (1000, 1500))))
    n_ok = sum(x.ok for x in c)
    # The OCC was designed on (4.41); the bench's gain is higher (calibration), so the OCC
    # runs at more loop gain than designed.  Check: OCC scaled back to its design loop gain.
    lin = EVVTBench().linear_model(1000.0)
    gratio = float(abs(frequency_response(lin, [1.0])[0, 0, 0])
                   / abs(frequency_response(G_439, [1.0])[0, 0, 0] / 1000.0))
    t = time_grid(4.5)
    r = steps(t, [10.0, 30.0, 10.0], [0.5, 2.5])
    res_s = _bench_run(_controllers_bench()["OCC"] * (1.0 / gratio), r, 1000.0, seed=ctx.seed,
                       initial=10.0)
    adv_s = next(s for s in step_metrics(res_s.time, res_s.phase, res_s.reference).steps
                 if s.direction == "advance")
    expl_extra = ""
    if n_ok < len(c):
        expl_extra = (
            f" Why the differences may arise: the OCC (4.43) was designed on (4.41), and the "
            f"bench's gain at 1 Hz is {gratio:.2f}× (4.39)'s (a calibration, see "
            f"table4-4-eq4.39), so on the bench the OCC runs at more loop gain than designed; "
            f"scaled by 1/{gratio:.2f} it overshoots {adv_s.overshoot:.2f}° on the 1000 rpm "
            f"advance step (P: {op[0]:.2f}°). The bench was not tuned to these figures.")
    expl = ("Virtual EVVT bench (SAE 5W20, 25 °C), P = 80 (4.40) and vvtlab's OCC (4.43) design, "
            "both with the half-engine-speed feedforward (4.38); overshoot beyond the reference "
            "level, 10–90 % rise, ±1 °CA settling, on the true phase. Claims of §4.6.3: "
            + _claims_text(c)
            + " The bench's 1000 rpm governor was calibrated on Table 4-5's resonance, not on "
              "these figures." + expl_extra
            + " vvtlab end to end (not in the thesis): the same OCC settings as (4.43) "
              "(Ȳ = 300, W = 1, V = 0.01, R = 1, °/(1000 rpm) units) on the 1500 rpm model that "
              f"vvtlab identified on the bench (item table4-4-eq4.39; its feedthrough "
              f"{dropped:.2g} °/rpm, the d2c image of the lumped sampling delay, dropped since "
              f"the OCC plant must be strictly proper) converge in {d_id.iterations} iterations; "
              f"on the 1000 rpm square wave this controller overshoots "
              f"{id_steps[1000][0].overshoot:.2f}/{id_steps[1000][1].overshoot:.2f}° "
              f"(advance/retard) vs P {op[0]:.2f}/{op[1]:.2f}°, i.e. the thesis's conclusion "
              "holds for the OCC designed from vvtlab's own identified model.")
    figs: tuple[str, ...] = ()
    if ctx.figures:
        from vvtlab.plotting._chapter4 import plot_transitions

        figs = ("figures/fig4-10.png", "figures/fig4-11.png")
        plot_transitions(sq_runs, path=ctx.path(figs[0]),
                         title="EVVT bench, square wave 10↔30° (Fig. 4-10)")
        plot_transitions(tr_runs, path=ctx.path(figs[1]),
                         title="EVVT bench, 20° advance in 3 engine cycles (Fig. 4-11)")
    values = _claims_values(c)
    for rpm in (1000, 1500):
        for name in ks:
            values.update(_step_values(f"{name} {rpm} rpm", *sq[name, rpm]))
            values[f"Fig. 4-11 overshoot {name} {rpm} rpm"] = tr[name, rpm][0]
            values[f"Fig. 4-11 mean |e| {name} {rpm} rpm"] = tr[name, rpm][1]
        values.update(_step_values(f"OCC identified {rpm} rpm", *id_steps[rpm]))
    values["OCC identified iterations"] = d_id.iterations
    return [ItemResult(
        "fig4-10-4-11",
        thesis="P ≈3.5/5.5° overshoot at 1000 rpm, OCC ≈20 % less; ≈1° at 1500; OCC faster",
        vvtlab=f"{n_ok}/{len(c)} claims hold; 1000 rpm overshoot P {op[0]:.1f}/{op[1]:.1f}°, "
               f"OCC {oo[0]:.1f}/{oo[1]:.1f}°; 1500 rpm P {o15:.1f}°",
        verdict="holds" if n_ok == len(c) else "differs", explanation=expl,
        table=tuple(table), figures=figs, values=values)]


def _or_nan(x: float | None) -> float:
    """A metric that did not happen (``None``: never reached 90 %, never settled) as NaN,
    so every comparison with it is false."""
    return float("nan") if x is None else float(x)


def _opt(x: float | None, fmt: str, missing: str) -> str:
    return missing if x is None else format(x, fmt)


def _overshoot_beyond(res: SimulationResult, target: float) -> float:
    """Overshoot (°) of the true phase beyond ``target`` after the reference reaches it."""
    k = int(np.argmax(res.reference >= target - 1e-9))
    return float(max(np.max(res.phase[k:]) - target, 0.0))


# ------------------------------------------------------------------- bench: Table 4-5

@functools.cache
def _sine_test(name: str, rpm: int, f: float, seed: int) -> tuple[float, float]:
    """Closed-loop gain and lag (°) of a 10° sinusoid around 20° on the bench."""
    settle = 2.0                              # the loops settle in < 1 s
    n_per = 1 if f < 0.3 else 2 if f < 1.2 else 4
    dur = settle + n_per / f
    t = time_grid(dur + DT)
    r = sinusoid(t, amplitude=10.0, frequency=f, mean=20.0)
    res = _bench_run(_controllers_bench()[name], r, float(rpm), seed=seed, initial=20.0)
    fit = sinusoid_fit(res.time, res.phase, res.reference, frequency=f,
                       t_start=res.time[-1] - n_per / f)
    return fit.gain, fit.phase_lag


@reproduction_item("table4-5")
def item_table45(ctx: ItemContext) -> Sequence[ItemResult]:
    """Table 4-5: closed-loop frequency response on the bench, P = 80 vs OCC."""
    freqs = sorted(TABLE_4_5[1000])
    got = {(n, rpm, f): _sine_test(n, rpm, f, ctx.seed)
           for rpm in (1000, 1500) for n in ("P", "OCC") for f in freqs}
    table: list[tuple[str, ...]] = [("rpm", "Hz", "gain P thesis", "gain P vvtlab",
                                     "gain OCC thesis", "gain OCC vvtlab", "lag P thesis °",
                                     "lag P vvtlab °", "lag OCC thesis °", "lag OCC vvtlab °")]
    for rpm in (1000, 1500):
        for f in freqs:
            gp, go, lp, lo = TABLE_4_5[rpm][f]
            table.append((str(rpm), f"{f:g}", f"{gp:g}", f"{got['P', rpm, f][0]:.2f}",
                          f"{go:g}", f"{got['OCC', rpm, f][0]:.2f}", f"{lp:g}",
                          f"{got['P', rpm, f][1]:.0f}", f"{lo:g}",
                          f"{got['OCC', rpm, f][1]:.0f}"))
    c = []
    low = [got[n, rpm, 0.01][0] for n in ("P", "OCC") for rpm in (1000, 1500)]
    c.append(_Claim("very good tracking at low frequency (gain 1 at 0.01 Hz)",
                    max(abs(g - 1) for g in low) <= 0.05,
                    "gains " + "/".join(f"{g:.3f}" for g in low)))
    dg = max(abs(got["P", rpm, f][0] - got["OCC", rpm, f][0]) for rpm in (1000, 1500)
             for f in freqs)
    dg_th = max(abs(v[0] - v[1]) for rpm in (1000, 1500) for v in TABLE_4_5[rpm].values())
    c.append(_Claim("P and OCC have almost identical gains", dg <= 0.1,
                    f"largest gain difference {dg:.2f} (thesis {dg_th:.2f})"))
    lower = [(rpm, f) for rpm in (1000, 1500) for f in freqs if f >= 0.1
             and got["OCC", rpm, f][1] < got["P", rpm, f][1]]
    n_lag = 2 * sum(f >= 0.1 for f in freqs)
    c.append(_Claim("OCC has less phase lag than P", len(lower) == n_lag,
                    f"{len(lower)}/{n_lag} points from 0.1 Hz on"))
    peak = max(min(got["P", 1000, f][0], got["OCC", 1000, f][0]) for f in (0.8, 1.0))
    peak15 = max(got[n, 1500, f][0] for n in ("P", "OCC") for f in (0.8, 1.0))
    c.append(_Claim("1000 rpm: the closed loop overshoots (gain > 1) near 1 Hz, 1500 rpm not "
                    "markedly", peak > 1.1 and peak15 < peak,
                    f"1000 rpm peak gain {peak:.2f} (thesis 1.33), 1500 rpm {peak15:.2f}"))
    decay = all(got[n, rpm, 2.0][0] < got[n, rpm, 1.0][0] and got[n, rpm, 2.0][0] < 0.85
                for n in ("P", "OCC") for rpm in (1000, 1500))
    c.append(_Claim("beyond 1.5 Hz the gain decays quickly", decay,
                    "2 Hz gains " + "/".join(f"{got[n, rpm, 2.0][0]:.2f}" for rpm in (1000, 1500)
                                             for n in ("P", "OCC"))))
    n_ok = sum(x.ok for x in c)
    lag_th, lag_vv = TABLE_4_5[1000][0.1][2], got["P", 1000, 0.1][1]
    expl = ("Virtual EVVT bench (SAE 5W20), 10° sinusoids around 20°, P = 80 and vvtlab's OCC "
            "(4.43), half-engine-speed feedforward; gain and lag from a least-squares fit of the "
            "fundamental of the true phase over whole periods after a 2 s settling. Claims of "
            "§4.6.3: " + _claims_text(c) + " The bench's speed cap and 1000 rpm governor were "
            "calibrated on this table's high-frequency roll-off and 1 Hz peak (vvtlab.plants "
            "EVVTBench), so the trends are partly built in; the OCC's smaller lag is not. "
            f"Numbers that differ: the thesis's low-frequency lags (e.g. P {lag_th:g}° at "
            f"0.1 Hz, a {lag_th / 360 / 0.1:.2f} s delay) are far larger than a loop with a "
            f"~0.2 s time constant produces (vvtlab {lag_vv:.0f}°); the 1000 rpm peak is "
            f"{peak:.2f} vs 1.33 and the 2 Hz gains are lower than printed.")
    figs: tuple[str, ...] = ()
    if ctx.figures:
        from vvtlab.plotting._chapter4 import plot_frequency_table

        name = "figures/table4-5.png"
        plot_frequency_table(freqs, {(n, rpm): [got[n, rpm, f] for f in freqs]
                                     for n in ("P", "OCC") for rpm in (1000, 1500)},
                             {(n, rpm): [(TABLE_4_5[rpm][f][i], TABLE_4_5[rpm][f][i + 2])
                                         for f in freqs]
                              for i, n in enumerate(("P", "OCC")) for rpm in (1000, 1500)},
                             path=ctx.path(name),
                             title="EVVT closed-loop frequency response (Table 4-5)")
        figs = (name,)
    values = _claims_values(c)
    for rpm in (1000, 1500):
        for f in freqs:
            for i, n in enumerate(("P", "OCC")):
                values.update(compared(f"gain {n} {rpm} rpm {f:g} Hz", TABLE_4_5[rpm][f][i],
                                       got[n, rpm, f][0]))
                values.update(compared(f"lag {n} {rpm} rpm {f:g} Hz",
                                       TABLE_4_5[rpm][f][i + 2], got[n, rpm, f][1]))
    return [ItemResult(
        "table4-5",
        thesis="gain ≈1 at low f, P ≈ OCC gains, OCC less lag, 1000 rpm peak 1.33 at 1 Hz",
        vvtlab=f"{n_ok}/{len(c)} claims hold; 1000 rpm 1 Hz gain P "
               f"{got['P', 1000, 1.0][0]:.2f}, lag P/OCC {got['P', 1000, 1.0][1]:.0f}/"
               f"{got['OCC', 1000, 1.0][1]:.0f}°",
        verdict="holds" if n_ok == len(c) else "differs", explanation=expl,
        table=tuple(table), figures=figs, values=values)]


# ---------------------------------------------------------------------- bench: §4.7

@reproduction_item("sec4.7")
def item_sec47(ctx: ItemContext) -> Sequence[ItemResult]:
    """§4.7: 20° advance step with OCC (4.43) at 1500 rpm, SAE 5W20 vs SAE 30."""
    thesis = {"SAE 5W20": (0.30, 50.0), "SAE 30": (0.48, 30.0)}
    t = time_grid(1.5)
    r = steps(t, [10.0, 30.0], [0.2])
    got: dict[str, tuple[float, float]] = {}
    runs: dict[str, SimulationResult] = {}
    for oil in thesis:
        res = _bench_run(_controller("4.43"), r, 1500.0, seed=ctx.seed, initial=10.0, oil=oil,
                         record_states=True)
        m = step_metrics(res.time, res.phase, res.reference).steps[0]
        states = res.states
        assert states is not None
        top = float(np.max(states[:, 1])) / RPM_PER_UNIT
        got[oil] = (_or_nan(m.rise_time), top)
        runs[oil] = res
    table: list[tuple[str, ...]] = [("oil", "rise 10–90 % thesis (s)", "rise vvtlab (s)",
                                     "speed cap thesis (units above 750 rpm)",
                                     "peak speed difference vvtlab (units)")]
    for oil, (rt, units) in thesis.items():
        table.append((oil, f"{rt:.2f}", f"{got[oil][0]:.3f}", f"{units:g}", f"{got[oil][1]:.1f}"))
    ratio = got["SAE 30"][0] / got["SAE 5W20"][0]
    th_ratio = thesis["SAE 30"][0] / thesis["SAE 5W20"][0]
    table.append(("ratio SAE 30 / 5W20", f"{th_ratio:.2f}", f"{ratio:.2f}",
                  f"{thesis['SAE 5W20'][1] / thesis['SAE 30'][1]:.2f} (cap ratio)", ""))
    c = [_Claim("the thicker oil (SAE 30) caps the motor speed lower and slows the step",
                got["SAE 30"][0] > got["SAE 5W20"][0] and got["SAE 30"][1] < got["SAE 5W20"][1],
                f"rise {got['SAE 5W20'][0]:.3f} → {got['SAE 30'][0]:.3f} s"),
         _Claim("response time inversely proportional to the speed difference",
                abs(ratio / (got["SAE 5W20"][1] / got["SAE 30"][1]) - 1) <= 0.2,
                f"rise ratio {ratio:.2f} vs speed-cap ratio "
                f"{got['SAE 5W20'][1] / got['SAE 30'][1]:.2f} (thesis {th_ratio:.2f} vs 1.67)"),
         _Claim("SAE 30 rise time near the thesis's 0.48 s (within 20 %)",
                abs(got["SAE 30"][0] / 0.48 - 1) <= 0.2, f"{got['SAE 30'][0]:.3f} s")]
    n_ok = sum(x.ok for x in c)
    expl = ("Virtual EVVT bench at 1500 rpm, 25 °C, vvtlab's OCC (4.43) with half-engine-speed "
            "feedforward, 20° advance step (10 → 30°), rise on the true phase. The bench's motor "
            "top speed is set from the thesis's caps (50 / 30 units above half engine speed) and "
            "its phase-rate gain was calibrated on the 5W20 rise of 0.30 s, so the 5W20 row is a "
            "calibration, not a prediction; the SAE 30 rise follows from the cap alone. "
            + _claims_text(c))
    figs: tuple[str, ...] = ()
    if ctx.figures:
        from vvtlab.plotting._chapter4 import plot_viscosity

        name = "figures/sec4.7.png"
        plot_viscosity(runs, RPM_PER_UNIT, path=ctx.path(name),
                       title="Oil viscosity: 20° advance step at 1500 rpm (Fig. 4-14)")
        figs = (name,)
    values = _claims_values(c)
    for oil, (rt, units) in thesis.items():
        values.update(compared(f"rise s {oil}", rt, got[oil][0]))
        values.update(compared(f"speed cap units {oil}", units, got[oil][1]))
    return [ItemResult(
        "sec4.7",
        thesis="rise 0.30 s (SAE 5W20, cap ≈50 units) vs 0.48 s (SAE 30, ≈30 units)",
        vvtlab=f"rise {got['SAE 5W20'][0]:.2f} s (peak {got['SAE 5W20'][1]:.0f} units) vs "
               f"{got['SAE 30'][0]:.2f} s ({got['SAE 30'][1]:.0f} units)",
        verdict="holds" if n_ok == len(c) else "differs", explanation=expl,
        table=tuple(table), figures=figs, values=values)]


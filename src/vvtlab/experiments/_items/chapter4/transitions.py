"""Items table4-2, table4-3: SI-HCCI transitions on the EVVT physics model."""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import control
import numpy as np

from vvtlab._thesis_data import (
    TABLE_4_2,
    TABLE_4_3,
)
from vvtlab.design import (
    EVVTFeedforward,
    thesis_baseline,
)
from vvtlab.experiments._checklist import ItemContext, ItemResult, compared, reproduction_item
from vvtlab.experiments._items._shared import fmt_signed
from vvtlab.experiments._items.chapter4._common import (
    _F,
    DT,
    TAU_FF,
    TAU_FF_PRINTED,
    _controller,
)
from vvtlab.metrics import cycle_errors
from vvtlab.plants import CamTorque, EVVTModel
from vvtlab.signals import si_hcci_transition, time_grid
from vvtlab.simulation import SimulationResult, simulate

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
                   events_per_cycle=epc, quantization=0.0, feedforward=ff, rng=seed)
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
def item_table4_2(ctx: ItemContext) -> Sequence[ItemResult]:
    """Table 4-2: end-of-cycle tracking error, 1500 and 2000 rpm, 4 samples/cycle."""
    runs = {(rpm, n): _transition(n, rpm, 4, TAU_FF, "default", ctx.seed)
            for rpm in (1500, 2000) for n in _LOOPS}
    table: list[tuple[str, ...]] = [("rpm", "cycle", *[f"{c} {n}" for n in _LOOPS
                                                       for c in ("thesis", "vvtlab")])]
    for rpm in (1500, 2000):
        for i in range(4):
            row = [str(rpm), str(i + 1)]
            for n in _LOOPS:
                row += [fmt_signed(TABLE_4_2[rpm][n][i], 1),
                        fmt_signed(float(runs[rpm, n].errors[i]))]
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
                  f"{fmt_signed(float(printed['PD w/ ff']))}", "",
                  f"{fmt_signed(float(printed['OCC w/ ff']))}"))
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
def item_table4_3(ctx: ItemContext) -> Sequence[ItemResult]:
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
                row += [fmt_signed(printed[epc][n][i], 1),
                        fmt_signed(float(runs[epc, n].errors[i]))]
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



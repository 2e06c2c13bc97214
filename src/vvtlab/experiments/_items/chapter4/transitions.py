"""Items table4-2, table4-3: SI-HCCI transitions on the EVVT physics model.

Each item is compute (a frozen dataclass of numbers, cached: :func:`table4_2_numbers`
is shared with ``sec4.4-max-error``) -> claims (a pure function of those numbers)
-> render (table and text) -> figure.

Timing: the thesis's study is a Simulink model (§4.4) whose cam sample reaches the
5 ms controller through the usual unit delay, so these tables run with
``simulate(..., timing="next-tick")``; the same-tick numbers are kept beside them.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

import control
import numpy as np

from vvtlab._thesis_data import TABLE_4_2, TABLE_4_3
from vvtlab.design import EVVTFeedforward, thesis_baseline
from vvtlab.experiments._checklist import (
    Claim,
    ItemContext,
    ItemResult,
    compared,
    judge,
    reproduction_item,
)
from vvtlab.experiments._items._shared import fmt_signed
from vvtlab.experiments._items.chapter4._common import DT, TAU_FF, TAU_FF_PRINTED, _controller
from vvtlab.metrics import cycle_errors, step_response_metrics
from vvtlab.plants import CamTorque, EVVTModel
from vvtlab.signals import si_hcci_transition, time_grid
from vvtlab.simulation import SimulationResult, simulate

__all__ = ["LATE_CYCLES", "LOOPS", "SETTLE_BAND", "TIMING", "Table42", "Table43",
           "TransitionRun", "late_overshoot", "late_settling", "print_deviation",
           "table4_2_numbers", "table4_3_numbers", "transition_run"]

LOOPS = ("PD", "PD w/ ff", "OCC w/ ff")
Timing = Literal["same-tick", "next-tick"]
#: The timing of the thesis's Simulink study (module docstring).
TIMING: Timing = "next-tick"
#: Largest |vvtlab - thesis| of one end-of-cycle entry that still matches, °CA.
ENTRY_TOL = 1.0
_ENTRY_REASON = ("1 °CA: the thesis's cam-sensor resolution; the Simulink model's cam torque, "
                 "friction and PD filter are not printed")
#: A fall 8 -> 16 samples/cycle below this is "not significant" (the print's 0.1° digit).
SIGNIFICANT = 0.1
#: Cycles run for §4.4's reading of Fig. 4-6 (settling after the second cycle): the table's
#: 4 end before the loops settle; at 1500 rpm both PD loops are inside the band within 3
#: cycles of the ramp's end, and 12 leave 9 after it (0.72 s, well over the 0.25 s final
#: window a settled response must stay inside).  The first 4 cycles equal the table's run.
LATE_CYCLES = 12
#: Settling band of Fig. 4-6's reading, ±°CA: the thesis's "5 % (within 1 degree)" settling
#: (Table 3-4, §3.6.3), the band chapter 4's bench claims use too (Fig. 4-11).
SETTLE_BAND = 1.0
_CAMS = {"default": CamTorque(), "none": CamTorque(0.0, 0.0, 0.0),
         "4x": CamTorque(friction=2.0, profile=24.0, preload=8.0)}


def _loop(name: str) -> tuple[control.StateSpace, float]:
    """Feedback controller and feedforward gain K_FF of a Table 4-2 column."""
    if name == "PD":
        return thesis_baseline("4.34-K1"), 0.0         # K1 = 7 + 0.03 s, no rate ff
    if name == "PD w/ ff":
        return thesis_baseline("4.34-K2"), 1.0 / 6.0   # K2 = 1 + 0.005 s
    return _controller("4.37"), 1.0 / 6.0


@dataclass(frozen=True)
class TransitionRun:
    """One SI-HCCI transition: the run, its start, end-of-cycle errors and their mean |e|,
    and the largest |phase - reference| over the four cycles (°CA)."""

    result: SimulationResult
    start: float
    errors: tuple[float, ...]
    mean_abs: float
    peak: float


@functools.cache
def transition_run(name: str, rpm: int, epc: int, *, tau_ff: float = TAU_FF,
                   torque: str = "default", seed: int = 0,
                   timing: Timing = TIMING, cycles: int = 4) -> TransitionRun:
    """One SI-HCCI transition (40° retard in 3 cycles) on the EVVT physics model, run for
    ``cycles`` engine cycles after its start (errors and peak: the first 4)."""
    cyc = 120.0 / rpm
    preroll = 0.5
    start = preroll - preroll % cyc + cyc          # start on a cycle boundary
    dur = start + cycles * cyc + 2 * DT
    t = time_grid(dur)
    r = si_hcci_transition(t, rpm=rpm, start=start, change=-40.0)
    k, kff = _loop(name)
    res = simulate(EVVTModel(cam_torque=_CAMS[torque]), k, r, duration=dur, rpm=float(rpm),
                   events_per_cycle=epc, quantization=0.0,
                   feedforward=EVVTFeedforward(tau=tau_ff, gain=kff), rng=seed,
                   timing=timing)
    ce = cycle_errors(res.time, res.phase, res.reference, rpm=float(rpm), start=start)
    window = (res.time >= start) & (res.time <= start + 4 * cyc)
    peak = float(np.max(np.abs(res.phase - res.reference)[window]))
    return TransitionRun(res, start, tuple(float(e) for e in ce.errors), float(ce.mean_abs),
                         peak)


def _means(table: Mapping[str, Sequence[float]]) -> dict[str, float]:
    return {k: float(np.mean(np.abs(v))) for k, v in table.items()}


def _entry_claims(where: str, runs: Mapping[str, TransitionRun],
                  printed: Mapping[str, Sequence[float]]) -> list[Claim]:
    """One ``match`` claim per printed end-of-cycle entry (tolerance :data:`ENTRY_TOL`)."""
    return [Claim(f"error {n} {where} cycle {i + 1}", vvtlab=runs[n].errors[i],
                  thesis=printed[n][i], rule="within", bound=ENTRY_TOL, kind="match",
                  reason=_ENTRY_REASON)
            for n in LOOPS for i in range(4)]


def _lowest_claim(where: str, runs: Mapping[str, TransitionRun],
                  printed: Mapping[str, Sequence[float]]) -> Claim:
    th = _means(printed)
    return Claim(f"OCC w/ ff mean |e| minus the lowest other, {where} (°)",
                 vvtlab=runs["OCC w/ ff"].mean_abs - min(runs[n].mean_abs for n in LOOPS[:2]),
                 thesis=th["OCC w/ ff"] - min(th[n] for n in LOOPS[:2]), rule="at_most",
                 bound=0.0, reason="thesis §4.4: the OCC with feedforward has the lowest "
                                   "overall tracking errors (mean |e| over the 4 cycles)")


# ------------------------------------------------------------------------- Table 4-2

@dataclass(frozen=True)
class Table42:
    """Table 4-2's runs (thesis timing), the same-tick runs, the printed-τ cycle-1
    errors, the largest entry change under zero / 4× cam torque, and the 1500 rpm PD
    loops run :data:`LATE_CYCLES` cycles for Fig. 4-6's late overshoot and settling."""

    runs: Mapping[tuple[int, str], TransitionRun]
    same_tick: Mapping[tuple[int, str], TransitionRun]
    printed_tau: Mapping[str, float]
    cam_sensitivity: float
    late: Mapping[str, TransitionRun]


@functools.cache
def table4_2_numbers(seed: int = 0) -> Table42:
    """Table 4-2 at 1500 and 2000 rpm, 4 samples per cycle (cached: sec4.4 reads it)."""
    keys = [(rpm, n) for rpm in (1500, 2000) for n in LOOPS]
    runs = {k: transition_run(k[1], k[0], 4, seed=seed) for k in keys}
    same = {k: transition_run(k[1], k[0], 4, seed=seed, timing="same-tick") for k in keys}
    printed = {n: transition_run(n, 1500, 4, tau_ff=TAU_FF_PRINTED, seed=seed).errors[0]
               for n in LOOPS[1:]}
    sens = max(float(np.max(np.abs(np.subtract(
        transition_run(n, 1500, 4, torque=cam, seed=seed).errors, runs[1500, n].errors))))
        for n in LOOPS for cam in ("none", "4x"))
    late = {n: transition_run(n, 1500, 4, seed=seed, cycles=LATE_CYCLES) for n in LOOPS[:2]}
    return Table42(runs, same, printed, sens, late)


def late_overshoot(run: TransitionRun, rpm: int) -> float:
    """Overshoot beyond the final reference after the second cycle, °CA (the transition
    retards, so it is how far the phase goes below the final value; 0 if it never does)."""
    res = run.result
    t2 = run.start + 2 * 120.0 / rpm
    window = res.time >= t2
    final = float(res.reference[-1])
    return max(0.0, float(np.max(final - np.asarray(res.phase)[window])))


def late_settling(run: TransitionRun, rpm: int) -> float:
    """±:data:`SETTLE_BAND` °CA settling time counted from the end of the second cycle, s:
    until the phase stays inside the band around the final reference
    (:func:`vvtlab.metrics.step_response_metrics`, which also asks it to stay inside over
    the last 0.25 s); NaN if it has not settled by the end of the run."""
    res = run.result
    window = res.time >= run.start + 2 * 120.0 / rpm
    m = step_response_metrics(res.time[window], np.asarray(res.phase)[window],
                              target=float(res.reference[-1]), band=SETTLE_BAND)
    return float("nan") if m.settling_time is None else m.settling_time


def table4_2_claims(nums: Table42) -> tuple[Claim, ...]:
    """Every entry of Table 4-2 and its conclusion (OCC w/ ff lowest at both speeds), and
    §4.4's reading of Fig. 4-6 (PD with ff overshoots more and settles later than PD without
    after the second cycle, on the :data:`LATE_CYCLES`-cycle runs)."""
    claims: list[Claim] = []
    for rpm in (1500, 2000):
        runs = {n: nums.runs[rpm, n] for n in LOOPS}
        claims.append(_lowest_claim(f"{rpm} rpm", runs, TABLE_4_2[rpm]))
        claims += _entry_claims(f"{rpm} rpm", runs, TABLE_4_2[rpm])
    late = nums.late
    claims.append(Claim(
        "§4.4 (Fig. 4-6, 1500 rpm): overshoot after cycle 2, PD w/ ff minus PD, °",
        vvtlab=late_overshoot(late["PD w/ ff"], 1500) - late_overshoot(late["PD"], 1500),
        rule="at_least", bound=1e-9,
        reason="§4.4: 'after the second cycle, it has a larger overshoot ... than the PD "
               "controller without feedforward': strictly larger"))
    claims.append(Claim(
        f"§4.4 (Fig. 4-6, 1500 rpm): ±{SETTLE_BAND:g} °CA settling after cycle 2, PD w/ ff "
        "minus PD, s",
        vvtlab=late_settling(late["PD w/ ff"], 1500) - late_settling(late["PD"], 1500),
        rule="at_least", bound=DT,
        reason="§4.4: 'after the second cycle, it has a larger overshoot with longer "
               "settling time than the PD controller without feedforward': later by at least "
               f"one {DT * 1e3:g} ms tick (a smaller difference is not resolved); settling "
               f"within ±{SETTLE_BAND:g} °CA, the thesis's '5 % (within 1 degree)' "
               f"(Table 3-4), on runs of {LATE_CYCLES} cycles (the table's 4 end before "
               "the loops settle)"))
    return tuple(claims)


def _table4_2_rows(nums: Table42) -> tuple[tuple[str, ...], ...]:
    rows: list[tuple[str, ...]] = [("rpm", "cycle", *[f"{c} {n}" for n in LOOPS
                                                      for c in ("thesis", "vvtlab")])]
    for rpm in (1500, 2000):
        for i in range(4):
            rows.append((str(rpm), str(i + 1), *[x for n in LOOPS for x in (
                fmt_signed(TABLE_4_2[rpm][n][i], 1), fmt_signed(nums.runs[rpm, n].errors[i]))]))
        th = _means(TABLE_4_2[rpm])
        rows.append((str(rpm), "mean |e|", *[x for n in LOOPS for x in (
            f"{th[n]:.2f}", f"{nums.runs[rpm, n].mean_abs:.2f}")]))
        rows.append((str(rpm), "mean |e|, same tick", *[x for n in LOOPS for x in (
            "", f"{nums.same_tick[rpm, n].mean_abs:.2f}")]))
    rows.append(("1500", "cycle 1, printed τ = 0.05 s", "", "", "",
                 fmt_signed(nums.printed_tau["PD w/ ff"]), "",
                 fmt_signed(nums.printed_tau["OCC w/ ff"])))
    return tuple(rows)


def print_deviation(runs: Mapping[tuple[int, str], TransitionRun]) -> float:
    """Mean |vvtlab - thesis| over the 24 entries of Table 4-2, °CA."""
    return float(np.mean([abs(runs[rpm, n].errors[i] - TABLE_4_2[rpm][n][i])
                          for rpm in (1500, 2000) for n in LOOPS for i in range(4)]))


def _table4_2_text(nums: Table42, claims: Sequence[Claim]) -> str:
    failed = [c.name for c in claims if not c.passes]
    pd = (nums.runs[1500, "PD"].errors[0], nums.runs[2000, "PD"].errors[0])
    late = nums.late
    return (
        "Timing: the thesis's study is a Simulink model (§4.4: controller output every 5 ms, "
        "feedback updated 4 times per cycle) whose block diagram is not printed; a sampled "
        "sensor signal reaching a 5 ms discrete controller through a unit delay (the usual "
        "1/z or rate transition that breaks the loop) is taken as its setup, so vvtlab runs "
        "timing='next-tick'. The numbers support the choice: mean |vvtlab − print| over the 24 "
        f"entries is {print_deviation(nums.runs):.2f}° with it and "
        f"{print_deviation(nums.same_tick):.2f}° with the sample used at the same tick (mean |e| "
        "there: " + ", ".join(f"{n} {nums.same_tick[1500, n].mean_abs:.2f}" for n in LOOPS)
        + " at 1500 rpm), and Table 4-3's trend comes back only with it (table4-3). "
        f"Every printed entry is judged within {ENTRY_TOL:g}° ({_ENTRY_REASON}); "
        f"{len(failed)} of {len(claims)} claims fail" + (": " + "; ".join(failed) if failed
                                                        else "") + ". "
        f"The 2000 rpm PD row: the thesis prints a smaller cycle-1 lag at 2000 rpm (+2.8°) than at "
        f"1500 rpm (+3.5°) for a ramp 4/3 as fast; the type-1 loop (plant integrator, K1 = 7 + "
        f"0.03 s) lags a ramp in proportion to its rate, and vvtlab gives {pd[1]:+.2f}° vs "
        f"{pd[0]:+.2f}° — reported, not bent. Feedforward filter τ = {TAU_FF} s in (4.33); with "
        f"the printed τ = {TAU_FF_PRINTED} s the cycle-1 errors become "
        f"{nums.printed_tau['PD w/ ff']:+.1f}° (PD w/ ff) and "
        f"{nums.printed_tau['OCC w/ ff']:+.1f}° (OCC w/ ff), so the print is taken as a slip "
        f"(§4.3.2). Cam torque (not given by the thesis): zero or 4× the defaults moves any 1500 "
        f"rpm entry by at most {nums.cam_sensitivity:.2f}°. PD derivative filter 5 ms (not "
        "stated); OCC is vvtlab's (4.37) design; no measurement quantization. "
        f"Fig. 4-6 (§4.4: after the second cycle PD w/ ff has 'a larger overshoot with longer "
        f"settling time' than PD): the two PD loops at 1500 rpm run {LATE_CYCLES} cycles "
        "(the first 4 are the table's run); after cycle 2, PD w/ ff overshoots "
        f"{late_overshoot(late['PD w/ ff'], 1500):.2f}° vs "
        f"{late_overshoot(late['PD'], 1500):.2f}° and settles within ±{SETTLE_BAND:g} °CA "
        f"{late_settling(late['PD w/ ff'], 1500):.3f} s vs "
        f"{late_settling(late['PD'], 1500):.3f} s after the cycle-2 end.")


def _values(where: str, runs: Mapping[str, TransitionRun],
            printed: Mapping[str, Sequence[float]]) -> dict[str, float]:
    out: dict[str, float] = {}
    th = _means(printed)
    for n in LOOPS:
        for i in range(4):
            out.update(compared(f"error {n} {where} cycle {i + 1}", printed[n][i],
                                runs[n].errors[i], ENTRY_TOL))
        out.update(compared(f"mean |e| {n} {where}", th[n], runs[n].mean_abs))
    return out


def _figure(ctx: ItemContext, name: str, groups: Mapping[str, Mapping[str, TransitionRun]],
            what: str) -> tuple[str, ...]:
    """One :func:`vvtlab.plotting.plot_runs` figure per group (the measured phase the
    controller used, and the reference)."""
    if not ctx.figures:
        return ()
    from vvtlab.plotting import plot_runs

    names = []
    for label, runs in groups.items():
        file = f"figures/{name}-{label.split()[0]}.png"
        plot_runs({n: r.result for n, r in runs.items()}, path=ctx.path(file), effort=False,
                  title=f"{what}, {label} (timing {TIMING})")
        names.append(file)
    return tuple(names)


@reproduction_item("table4-2")
def item_table4_2(ctx: ItemContext) -> Sequence[ItemResult]:
    """Table 4-2: end-of-cycle tracking error, 1500 and 2000 rpm, 4 samples/cycle."""
    nums = table4_2_numbers(ctx.seed)
    claims = table4_2_claims(nums)
    values: dict[str, float] = {}
    for rpm in (1500, 2000):
        runs = {n: nums.runs[rpm, n] for n in LOOPS}
        values.update(_values(f"{rpm} rpm", runs, TABLE_4_2[rpm]))
        values.update({f"mean |e| {n} {rpm} rpm, same tick": nums.same_tick[rpm, n].mean_abs
                       for n in LOOPS})
    values.update({f"error {n} 1500 rpm cycle 1, printed tau": x
                   for n, x in nums.printed_tau.items()})
    values["cam torque sensitivity max"] = nums.cam_sensitivity
    for n, run in nums.late.items():
        values[f"Fig. 4-6 overshoot after cycle 2 {n} 1500 rpm"] = late_overshoot(run, 1500)
        values[f"Fig. 4-6 settling after cycle 2 {n} 1500 rpm"] = late_settling(run, 1500)
    values["mean |vvtlab - thesis| entries"] = print_deviation(nums.runs)
    values["mean |vvtlab - thesis| entries, same tick"] = print_deviation(nums.same_tick)
    th = _means(TABLE_4_2[1500])
    figs = _figure(ctx, "table4-2", {f"{rpm} rpm": {n: nums.runs[rpm, n] for n in LOOPS}
                                     for rpm in (1500, 2000)},
                   "SI-HCCI transition on the EVVT physics model")
    return [ItemResult(
        "table4-2",
        thesis=f"OCC w/ ff lowest error; 1500 rpm mean |e| PD {th['PD']:.2f}, "
               f"PD w/ ff {th['PD w/ ff']:.2f}, OCC w/ ff {th['OCC w/ ff']:.2f}°",
        vvtlab="1500 rpm mean |e| " + ", ".join(
            f"{n} {nums.runs[1500, n].mean_abs:.2f}" for n in LOOPS) + "°; "
               f"{sum(c.passes for c in claims)}/{len(claims)} claims hold",
        verdict=judge(claims), explanation=_table4_2_text(nums, claims),
        table=_table4_2_rows(nums), figures=figs, values=values, claims=claims)]


# ------------------------------------------------------------------------- Table 4-3

@dataclass(frozen=True)
class Table43:
    """1500 rpm runs at 4, 8, 16 samples per cycle, thesis timing and same tick."""

    runs: Mapping[tuple[int, str], TransitionRun]
    same_tick: Mapping[tuple[int, str], TransitionRun]


@functools.cache
def table4_3_numbers(seed: int = 0) -> Table43:
    keys = [(epc, n) for epc in (4, 8, 16) for n in LOOPS]
    return Table43({k: transition_run(k[1], 1500, k[0], seed=seed) for k in keys},
                   {k: transition_run(k[1], 1500, k[0], seed=seed, timing="same-tick")
                    for k in keys})


def _printed43() -> dict[int, Mapping[str, tuple[float, ...]]]:
    return {4: TABLE_4_2[1500], **TABLE_4_3}


def table4_3_claims(nums: Table43) -> tuple[Claim, ...]:
    """The thesis's conclusions over 4/8/16 samples per cycle, and every 8/16 entry."""
    m = {k: r.mean_abs for k, r in nums.runs.items()}
    th = {epc: _means(p) for epc, p in _printed43().items()}
    claims = [Claim(f"{n}: mean |e| at 8 minus at 4 samples/cycle (°)", vvtlab=m[8, n] - m[4, n],
                    thesis=th[8][n] - th[4][n], rule="at_most", bound=0.0,
                    reason="thesis §4.4: the tracking error reduces from 4 to 8 samples/cycle")
              for n in LOOPS]
    claims += [Claim(f"{n}: fall of mean |e| from 8 to 16 samples/cycle (°)",
                     vvtlab=m[8, n] - m[16, n], thesis=th[8][n] - th[16][n], rule="at_most",
                     bound=SIGNIFICANT, reason="thesis §4.4: no significant further reduction; "
                     "significant = at least the print's 0.1° digit")
               for n in LOOPS]
    claims.append(_lowest_claim("4 samples/cycle", {n: nums.runs[4, n] for n in LOOPS},
                                TABLE_4_2[1500]))
    for epc in (8, 16):
        claims += _entry_claims(f"{epc}/cycle", {n: nums.runs[epc, n] for n in LOOPS},
                                TABLE_4_3[epc])
    return tuple(claims)


def _table4_3_rows(nums: Table43) -> tuple[tuple[str, ...], ...]:
    printed = _printed43()
    rows: list[tuple[str, ...]] = [("samples/cycle", "cycle", *[
        f"{c} {n}" for n in LOOPS for c in ("thesis", "vvtlab")])]
    for epc in (8, 16):
        for i in range(4):
            rows.append((str(epc), str(i + 1), *[x for n in LOOPS for x in (
                fmt_signed(printed[epc][n][i], 1), fmt_signed(nums.runs[epc, n].errors[i]))]))
    for epc in (4, 8, 16):
        th = _means(printed[epc])
        rows.append((str(epc), "mean |e|", *[x for n in LOOPS for x in (
            f"{th[n]:.2f}", f"{nums.runs[epc, n].mean_abs:.2f}")]))
    for epc in (4, 8, 16):
        rows.append((str(epc), "mean |e|, same tick", *[x for n in LOOPS for x in (
            "", f"{nums.same_tick[epc, n].mean_abs:.2f}")]))
    return tuple(rows)


def _table4_3_text(nums: Table43, claims: Sequence[Claim]) -> str:
    m = {k: r.mean_abs for k, r in nums.runs.items()}
    s = {k: r.mean_abs for k, r in nums.same_tick.items()}
    failed = [c.name for c in claims if not c.passes]
    rate = 0.5 * 40.0 / (120.0 / 1500)          # cycle-1 ramp, °CA/s
    gain = float(np.asarray(control.dcgain(thesis_baseline("4.34-K1"))))
    trend = "; ".join(f"{n} " + "→".join(f"{m[e, n]:.2f}" for e in (4, 8, 16)) for n in LOOPS)
    return (
        f"Thesis timing (sample used one tick later, see table4-2): mean |e| at 4→8→16 "
        f"samples/cycle {trend}°. With the sample used at the same tick the trend reverses "
        f"(OCC w/ ff {s[4, 'OCC w/ ff']:.2f}→{s[8, 'OCC w/ ff']:.2f}→{s[16, 'OCC w/ ff']:.2f}°): "
        "there the age of the held sample makes the controller see a larger error on the ramp "
        "and push harder, so the true phase lags less with fewer samples. "
        f"{len(failed)} of {len(claims)} claims fail" + (": " + "; ".join(failed) if failed
                                                        else "") + ". "
        "The PD loop without feedforward is where vvtlab differs: its error grows with the "
        "sample rate towards the continuous loop's ramp lag, rate/(6·K1(0)) = "
        f"{rate:.0f}/(6·{gain:g}) = {rate / (6 * gain):.2f}° in cycle 1 (vvtlab "
        + "/".join(f"{nums.runs[e, 'PD'].errors[0]:+.2f}" for e in (4, 8, 16)) +
        "° at 4/8/16), while the thesis's 8 and 16/cycle rows (+2.6°) imply a loop about "
        f"{rate / (6 * gain) / 2.6:.1f}× stiffer than (4.34)'s K1 on the model (4.31); the "
        "feedforward loops, which carry the ramp, follow the thesis's trend. Significance: a "
        f"fall of at least {SIGNIFICANT:g}° (the print's last digit).")


@reproduction_item("table4-3")
def item_table4_3(ctx: ItemContext) -> Sequence[ItemResult]:
    """Table 4-3: 1500 rpm at 4, 8 and 16 samples per cycle."""
    nums = table4_3_numbers(ctx.seed)
    claims = table4_3_claims(nums)
    printed = _printed43()
    values: dict[str, float] = {}
    for epc in (4, 8, 16):
        values.update(_values(f"{epc}/cycle", {n: nums.runs[epc, n] for n in LOOPS},
                              printed[epc]))
        values.update({f"mean |e| {n} {epc}/cycle, same tick": nums.same_tick[epc, n].mean_abs
                       for n in LOOPS})
    m = {k: r.mean_abs for k, r in nums.runs.items()}
    th = {epc: _means(p)["OCC w/ ff"] for epc, p in printed.items()}
    figs = _figure(ctx, "table4-3", {f"{epc} samples/cycle": {n: nums.runs[epc, n]
                                                              for n in LOOPS}
                                     for epc in (4, 8, 16)}, "SI-HCCI transition at 1500 rpm")
    return [ItemResult(
        "table4-3",
        thesis="error falls 4→8 samples/cycle, not significantly 8→16; mean |e| OCC w/ ff "
               f"{th[4]:.2f}/{th[8]:.2f}/{th[16]:.2f}°",
        vvtlab=f"mean |e| OCC w/ ff {m[4, 'OCC w/ ff']:.2f}/{m[8, 'OCC w/ ff']:.2f}/"
               f"{m[16, 'OCC w/ ff']:.2f}°, PD {m[4, 'PD']:.2f}/{m[8, 'PD']:.2f}/"
               f"{m[16, 'PD']:.2f}° at 4/8/16",
        verdict=judge(claims), explanation=_table4_3_text(nums, claims),
        table=_table4_3_rows(nums), figures=figs, values=values, claims=claims)]

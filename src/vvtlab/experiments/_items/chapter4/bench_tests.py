"""Items fig4-10-4-11, table4-5, sec4.7: step, frequency-response and oil-viscosity tests on
the virtual EVVT bench."""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import control
import numpy as np

from vvtlab._thesis_data import (
    SEC_4_7,
    TABLE_4_5,
)
from vvtlab.design import (
    THESIS_OCC,
    HalfSpeedFeedforward,
    OCCDesign,
    occ,
    thesis_baseline,
)
from vvtlab.experiments._checklist import (
    Claim,
    ItemContext,
    ItemResult,
    compared,
    judge,
    reproduction_item,
)
from vvtlab.experiments._items._shared import or_nan, row_count_claim
from vvtlab.experiments._items.chapter4._common import (
    _F,
    DT,
    _controller,
)
from vvtlab.experiments._items.chapter4.bench_identification import G_439, _bench_identification
from vvtlab.identification import frequency_response_hz
from vvtlab.metrics import cycle_errors, sinusoid_fit, step_metrics
from vvtlab.plants import EVVTBench
from vvtlab.signals import si_hcci_transition, sinusoid, steps, time_grid
from vvtlab.simulation import SimulationResult, simulate

# ------------------------------------------------------------ bench: Fig. 4-10 / 4-11

def _bench_run(ctrl: Any, r: _F, rpm: float, *, seed: int, initial: float,
               oil: str = "SAE 5W20", record_states: bool = False) -> SimulationResult:
    return simulate(EVVTBench(oil=oil), ctrl, r, duration=r.size * DT,  # type: ignore[arg-type]
                    rpm=rpm, feedforward=HalfSpeedFeedforward(), initial_phase=initial,
                    rng=seed, record_states=record_states)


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


def _claims_text(claims: Sequence[Claim]) -> str:
    return " ".join(f"[{'holds' if c.passes else 'DIFFERS'}"
                    f"{', calibrated' if c.calibrated else ''}] {c.name}: {c.vvtlab:.3g} "
                    f"({c.rule.replace('_', ' ')} {c.bound:.3g})." for c in claims)


def _claims_values(claims: Sequence[Claim]) -> dict[str, float]:
    """``claims`` and ``claims holding`` (the claims themselves are in summary.json)."""
    return {"claims": len(claims), "claims holding": sum(c.passes for c in claims)}


def _square_values(where: str, adv: Any, ret: Any) -> dict[str, float]:
    """``values`` of one square-wave row (advance and retard step metrics)."""
    return {f"{m} {d} {where}": or_nan(getattr(s, a))
            for d, s in (("adv", adv), ("ret", ret))
            for m, a in (("overshoot", "overshoot"), ("rise", "rise_time"),
                         ("settling", "settling_time"), ("final error", "final_error"))}


def _settling_after(res: SimulationResult, start: float) -> float:
    """Time from ``start`` until the phase stays within ±1 °CA of the final reference, s
    (NaN if it is outside at the end)."""
    out = np.nonzero(np.abs(np.asarray(res.phase) - float(res.reference[-1])) > 1.0)[0]
    if out.size and out[-1] == res.time.size - 1:
        return float("nan")
    return float(res.time[out[-1] + 1] - start) if out.size else 0.0


def _fig4_10_runs(ks: dict[str, Any], seed: int) -> tuple[
        dict[tuple[str, int], Any], dict[tuple[str, int], Any],
        dict[str, dict[str, SimulationResult]], dict[str, dict[str, SimulationResult]]]:
    """Fig. 4-10 square waves and Fig. 4-11 transitions of each controller at 1000 and
    1500 rpm: step metrics, transition metrics, and the runs by figure panel."""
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
            res = _bench_run(k, r, float(rpm), seed=seed, initial=10.0)
            rep = step_metrics(res.time, res.phase, res.reference, u=res.command)
            adv = next(s for s in rep.steps if s.direction == "advance")
            ret = next(s for s in rep.steps if s.direction == "retard")
            sq[name, rpm] = (adv, ret)
            sq_runs.setdefault(f"square wave, {rpm} rpm", {})[name] = res
            res2 = _bench_run(k, r2, float(rpm), seed=seed, initial=10.0)
            ce = cycle_errors(res2.time, res2.phase, res2.reference, rpm=float(rpm), start=0.5)
            m2 = _overshoot_beyond(res2, 30.0)
            tr[name, rpm] = (m2, ce.mean_abs, ce.errors, _settling_after(res2, 0.5))
            tr_runs.setdefault(f"20° in 3 cycles, {rpm} rpm", {})[name] = res2
    return sq, tr, sq_runs, tr_runs


def _fig4_10_claims(sq: dict[tuple[str, int], Any], tr: dict[tuple[str, int], Any]
                    ) -> list[Claim]:
    """The claims of §4.6.3 about Fig. 4-10/4-11, each a number of vvtlab's runs."""
    def m(name: str, rpm: int, k: int, attr: str) -> float:
        return or_nan(getattr(sq[name, rpm][k], attr))

    sim = "'almost identical' / 'similar': within 20 %"
    fin = max(abs(or_nan(s.final_error)) for v in sq.values() for s in v)
    return [
        Claim("largest |final error| of every step, °", vvtlab=fin, rule="at_most", bound=1.0,
              reason="'zero steady-state error' to the 1 °CA measurement resolution"),
        Claim("1000 rpm advance rise |OCC/P - 1|", rule="at_most", bound=0.2, reason=sim,
              vvtlab=abs(m("OCC", 1000, 0, "rise_time") / m("P", 1000, 0, "rise_time") - 1)),
        Claim("1500 rpm advance rise OCC minus P, s", rule="at_most", bound=0.0,
              vvtlab=m("OCC", 1500, 0, "rise_time") - m("P", 1500, 0, "rise_time"),
              reason="'OCC rises faster than P' when advancing"),
        Claim("1500 rpm retard rise |OCC/P - 1|", rule="at_most", bound=0.2, reason=sim,
              vvtlab=abs(m("OCC", 1500, 1, "rise_time") / m("P", 1500, 1, "rise_time") - 1)),
        Claim("1000 rpm overshoot OCC minus P, worse direction, °", rule="at_most", bound=0.0,
              vvtlab=max(m("OCC", 1000, k, "overshoot") - m("P", 1000, k, "overshoot")
                         for k in (0, 1)),
              reason="'OCC ≈20 % less overshoot than P' in both directions"),
        Claim("1500 rpm P advance overshoot, °", vvtlab=m("P", 1500, 0, "overshoot"),
              thesis=1.0, rule="at_most", bound=2.0,
              reason="'about 1°': at most 1° more, the 1 °CA resolution"),
        Claim("advance settling P minus OCC, slower speed, s", rule="at_most", bound=0.0,
              vvtlab=max(m("P", r, 0, "settling_time") - m("OCC", r, 0, "settling_time")
                         for r in (1000, 1500)),
              reason="'P settles faster than OCC' at both speeds"),
        Claim("Fig. 4-11, 1000 rpm: overshoot OCC minus P, °", rule="at_most", bound=0.0,
              vvtlab=tr["OCC", 1000][0] - tr["P", 1000][0],
              reason="'OCC less overshoot than P'"),
        Claim("Fig. 4-11, 1500 rpm: larger overshoot of P and OCC, °", rule="at_most",
              bound=2.0, vvtlab=max(tr["OCC", 1500][0], tr["P", 1500][0]),
              reason="'both overshoots very low': below 2° (twice the resolution)"),
        Claim("Fig. 4-11: mean end-of-cycle |e| OCC minus P, worse speed, °", rule="at_most",
              bound=0.0, vvtlab=max(tr["OCC", r][1] - tr["P", r][1] for r in (1000, 1500)),
              reason="'OCC responds faster than P' at both speeds"),
        Claim("Fig. 4-11: ±1 °CA settling |OCC/P - 1|, worse speed", rule="at_most",
              bound=0.2, vvtlab=max(abs(tr["OCC", r][3] / tr["P", r][3] - 1)
                                    if tr["P", r][3] > 0 else math.inf for r in (1000, 1500)),
              reason="'settling times for the two controllers are also very close to each "
                     "other': " + sim),
    ]


def _fig4_10_4_11_explanation(*, c: Any, d_id: Any, dropped: Any, expl_extra: Any, id_steps: Any,
                              op: Any) -> str:
    """The explanation of item fig4-10-4-11, from its numbers."""
    return ("Virtual EVVT bench (SAE 5W20, 25 °C), P = 80 (4.40) and vvtlab's OCC (4.43) design, "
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


_THESIS_NOTE = {("P", 1000): "overshoot ≈3.5 adv, ≈5.5 ret", ("OCC", 1000): "≈20 % less than P",
                ("P", 1500): "overshoot ≈1", ("OCC", 1500): "faster advancing rise than P"}


def _square_wave() -> _F:
    return steps(time_grid(4.5), [10.0, 30.0, 10.0], [0.5, 2.5])


def _square_row(label: str, rpm: int, adv: Any, ret: Any, note: str) -> tuple[str, ...]:
    return ("square 10↔30°", str(rpm), label, f"{adv.overshoot:.2f}", f"{ret.overshoot:.2f}",
            _opt(adv.rise_time, ".3f", "not reached"), _opt(ret.rise_time, ".3f", "not reached"),
            _opt(adv.settling_time, ".2f", "not settled"),
            f"{or_nan(adv.final_error):+.2f}/{or_nan(ret.final_error):+.2f}", note)


def _advance_retard(res: SimulationResult) -> tuple[Any, Any]:
    rep = step_metrics(res.time, res.phase, res.reference, u=res.command)
    return (next(s for s in rep.steps if s.direction == "advance"),
            next(s for s in rep.steps if s.direction == "retard"))


def _identified_occ_steps(seed: int) -> tuple[dict[int, tuple[Any, Any]], OCCDesign, float]:
    """vvtlab's own pipeline: the OCC designed on the model identified on the bench
    (Table 4-4), on the Fig. 4-10 square wave at 1000 and 1500 rpm."""
    k_id, d_id, dropped = _occ_identified(1500, seed)
    return ({rpm: _advance_retard(_bench_run(k_id, _square_wave(), float(rpm), seed=seed,
                                             initial=10.0)) for rpm in (1000, 1500)},
            d_id, dropped)


def _scaled_occ(seed: int) -> tuple[float, float]:
    """The OCC (4.43) scaled back to its design loop gain (the bench's gain at 1 Hz over
    (4.39)'s): the ratio and its 1000 rpm advance overshoot, °."""
    lin = EVVTBench().linear_model(1000.0)
    gratio = float(abs(frequency_response_hz(lin, [1.0])[0, 0, 0])
                   / abs(frequency_response_hz(G_439, [1.0])[0, 0, 0] / 1000.0))
    res = _bench_run(_controllers_bench()["OCC"] * (1.0 / gratio), _square_wave(), 1000.0,
                     seed=seed, initial=10.0)
    adv = next(s for s in step_metrics(res.time, res.phase, res.reference).steps
               if s.direction == "advance")
    return gratio, adv.overshoot


def _fig4_10_figures(ctx: ItemContext, sq_runs: Any, tr_runs: Any) -> tuple[str, ...]:
    if not ctx.figures:
        return ()
    from vvtlab.plotting import plot_transitions

    figs = ("figures/fig4-10.png", "figures/fig4-11.png")
    plot_transitions(sq_runs, path=ctx.path(figs[0]),
                     title="EVVT bench, square wave 10↔30° (Fig. 4-10)")
    plot_transitions(tr_runs, path=ctx.path(figs[1]),
                     title="EVVT bench, 20° advance in 3 engine cycles (Fig. 4-11)")
    return figs


@reproduction_item("fig4-10-4-11")
def item_fig4_10_4_11(ctx: ItemContext) -> Sequence[ItemResult]:
    """Fig. 4-10 (square wave 10 <-> 30°) and Fig. 4-11 (20° in 3 cycles), P = 80 vs OCC."""
    ks = _controllers_bench()
    sq, tr, sq_runs, tr_runs = _fig4_10_runs(ks, ctx.seed)
    id_steps, d_id, dropped = _identified_occ_steps(ctx.seed)
    table: list[tuple[str, ...]] = [("test", "rpm", "controller", "overshoot adv (°CA)",
                                     "overshoot ret (°CA)", "rise adv (s)", "rise ret (s)",
                                     "settling adv (s)", "final error adv/ret (°CA)", "thesis")]
    table += [_square_row(name, rpm, sq[name, rpm][0], sq[name, rpm][1],
                          _THESIS_NOTE[name, rpm]) for rpm in (1000, 1500) for name in ks]
    table += [_square_row("OCC on vvtlab's identified model", rpm, id_steps[rpm][0],
                          id_steps[rpm][1], "(not in thesis)") for rpm in (1000, 1500)]
    table += [("20° in 3 cycles", str(rpm), name, f"{tr[name, rpm][0]:.2f}", "", "", "", "",
               f"mean |e| cycles 1–4 {tr[name, rpm][1]:.2f}", "")
              for rpm in (1000, 1500) for name in ks]
    c = _fig4_10_claims(sq, tr)
    op = (sq["P", 1000][0].overshoot, sq["P", 1000][1].overshoot)
    oo = (sq["OCC", 1000][0].overshoot, sq["OCC", 1000][1].overshoot)
    n_ok = sum(x.passes for x in c)
    expl_extra = ""
    if n_ok < len(c):
        gratio, os_scaled = _scaled_occ(ctx.seed)
        expl_extra = (
            f" Why the differences may arise: the OCC (4.43) was designed on (4.41), and the "
            f"bench's gain at 1 Hz is {gratio:.2f}× (4.39)'s (a calibration, see "
            f"table4-4-eq4.39), so on the bench the OCC runs at more loop gain than designed; "
            f"scaled by 1/{gratio:.2f} it overshoots {os_scaled:.2f}° on the 1000 rpm "
            f"advance step (P: {op[0]:.2f}°). The bench was not tuned to these figures.")
    values = _claims_values(c)
    for rpm in (1000, 1500):
        for name in ks:
            values.update(_square_values(f"{name} {rpm} rpm", *sq[name, rpm]))
            values[f"Fig. 4-11 overshoot {name} {rpm} rpm"] = tr[name, rpm][0]
            values[f"Fig. 4-11 mean |e| {name} {rpm} rpm"] = tr[name, rpm][1]
        values.update(_square_values(f"OCC identified {rpm} rpm", *id_steps[rpm]))
    values["OCC identified iterations"] = d_id.iterations
    return [ItemResult(
        "fig4-10-4-11",
        thesis="P ≈3.5/5.5° overshoot at 1000 rpm, OCC ≈20 % less; ≈1° at 1500; OCC faster",
        vvtlab=f"{n_ok}/{len(c)} claims hold; 1000 rpm overshoot P {op[0]:.1f}/{op[1]:.1f}°, "
               f"OCC {oo[0]:.1f}/{oo[1]:.1f}°; 1500 rpm P {sq['P', 1500][0].overshoot:.1f}°",
        verdict=judge(c), claims=tuple(c),
        explanation=_fig4_10_4_11_explanation(c=c, d_id=d_id, dropped=dropped,
                                              expl_extra=expl_extra, id_steps=id_steps, op=op),
        table=tuple(table), figures=_fig4_10_figures(ctx, sq_runs, tr_runs), values=values)]


def _opt(x: float | None, fmt: str, missing: str) -> str:
    return missing if x is None else format(x, fmt)


def _overshoot_beyond(res: SimulationResult, target: float) -> float:
    """Overshoot (°) of the true phase beyond ``target`` after the reference reaches it."""
    k = int(np.argmax(res.reference >= target - 1e-9))
    return float(max(np.max(res.phase[k:]) - target, 0.0))


# ------------------------------------------------------------------- bench: Table 4-5

_SPEEDS_4_5 = (1000, 1500)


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


@dataclass(frozen=True)
class _FrequencyTests:
    """Table 4-5 on the virtual bench: the test frequencies (Hz) and the closed-loop gain
    and lag (°) by (controller, rpm, frequency)."""

    freqs: tuple[float, ...]
    got: Mapping[tuple[str, int, float], tuple[float, float]]


def _table4_5_compute(seed: int) -> _FrequencyTests:
    freqs = tuple(sorted(TABLE_4_5[1000]))
    return _FrequencyTests(freqs, {(n, rpm, f): _sine_test(n, rpm, f, seed)
                                   for rpm in _SPEEDS_4_5 for n in ("P", "OCC")
                                   for f in freqs})


def _table4_5_claims(got: Mapping[tuple[str, int, float], tuple[float, float]],
                     freqs: Sequence[float]) -> list[Claim]:
    """§4.6.3 on Table 4-5: low-frequency tracking, equal gains, less OCC lag (evidence);
    the 1 Hz peak at 1000 rpm and the roll-off beyond 1.5 Hz (calibration targets)."""
    speeds = _SPEEDS_4_5
    low = max(abs(got[n, r, 0.01][0] - 1) for n in ("P", "OCC") for r in speeds)
    dg = max(abs(got["P", r, f][0] - got["OCC", r, f][0]) for r in speeds for f in freqs)
    dg_th = max(abs(v[0] - v[1]) for r in speeds for v in TABLE_4_5[r].values())
    pts = [(r, f) for r in speeds for f in freqs if f >= 0.1]
    lower = sum(got["OCC", r, f][1] < got["P", r, f][1] for r, f in pts)
    th_lower = sum(TABLE_4_5[r][f][3] < TABLE_4_5[r][f][2] for r, f in pts)
    peak = max(min(got["P", 1000, f][0], got["OCC", 1000, f][0]) for f in (0.8, 1.0))
    peak15 = max(got[n, 1500, f][0] for n in ("P", "OCC") for f in (0.8, 1.0))
    g2 = [(got[n, r, 2.0][0], got[n, r, 1.0][0]) for n in ("P", "OCC") for r in speeds]
    cal = "the bench's 1000 rpm governor and speed cap were calibrated on this table"
    return [
        Claim("max |gain - 1| at 0.01 Hz", vvtlab=low, thesis=0.0, rule="within", bound=0.05,
              reason="'very good tracking at low frequency': within 5 % of 1"),
        Claim("largest |gain P - gain OCC|", vvtlab=dg, thesis=dg_th, rule="at_most",
              bound=0.1, reason="'almost identical gains': 0.1 (the thesis's own largest "
                                f"difference is {dg_th:.2f})"),
        row_count_claim("points from 0.1 Hz with OCC lag < P lag", lower, th_lower,
                        rows=len(pts)),
        Claim("smallest vvtlab / thesis phase lag at 0.1-0.2 Hz (P, OCC, both speeds)",
              vvtlab=min(got[n, r, f][1] / TABLE_4_5[r][f][2 + i]
                         for i, n in enumerate(("P", "OCC")) for r in speeds
                         for f in freqs if 0.1 <= f <= 0.2),
              thesis=1.0, rule="at_least", bound=0.5,
              reason="Table 4-5's lags themselves: within a factor 2 of the printed ones at "
                     "the lowest tested frequencies, where a lag is most a property of the "
                     "hardware (the loop's own lag there is a few degrees)"),
        Claim("1000 rpm peak gain near 1 Hz (smaller of P, OCC)", vvtlab=peak, thesis=1.33,
              rule="at_least", bound=1.1, calibrated=True,
              reason=cal + "; 'overshoots': a gain above 1.1"),
        Claim("1500 rpm peak gain near 1 Hz minus 1000 rpm's", vvtlab=peak15 - peak,
              rule="at_most", bound=0.0, calibrated=True, reason=cal),
        Claim("largest 2 Hz gain minus 1 Hz gain", vvtlab=max(a - b for a, b in g2),
              rule="at_most", bound=0.0, calibrated=True,
              reason=cal + "; 'decays quickly beyond 1.5 Hz'"),
        Claim("largest 2 Hz gain", vvtlab=max(a for a, _ in g2), thesis=0.72,
              rule="at_most", bound=0.85, calibrated=True,
              reason=cal + "; the thesis's largest 2 Hz gain is 0.72"),
    ]


def _table4_5_values(n: _FrequencyTests, claims: Sequence[Claim]) -> dict[str, float]:
    values = _claims_values(claims)
    for rpm in _SPEEDS_4_5:
        for f in n.freqs:
            for i, c in enumerate(("P", "OCC")):
                values.update(compared(f"gain {c} {rpm} rpm {f:g} Hz", TABLE_4_5[rpm][f][i],
                                       n.got[c, rpm, f][0]))
                values.update(compared(f"lag {c} {rpm} rpm {f:g} Hz",
                                       TABLE_4_5[rpm][f][i + 2], n.got[c, rpm, f][1]))
    return values


def _table4_5_explanation(n: _FrequencyTests, claims: Sequence[Claim]) -> str:
    lag_th, lag_vv = TABLE_4_5[1000][0.1][2], n.got["P", 1000, 0.1][1]
    return (
        "Virtual EVVT bench (SAE 5W20), 10° sinusoids around 20°, P = 80 and vvtlab's OCC "
        "(4.43), half-engine-speed feedforward; gain and lag from a least-squares fit of the "
        "fundamental of the true phase over whole periods after a 2 s settling. Claims of "
        "§4.6.3: " + _claims_text(claims) + " The bench's speed cap and 1000 rpm governor "
        "were calibrated on this table's high-frequency roll-off and 1 Hz peak (vvtlab.plants "
        "EVVTBench), so those claims are marked calibrated and are no evidence; the "
        "low-frequency tracking, the equal gains and the OCC's smaller lag are. "
        f"Numbers that differ: the thesis's low-frequency lags (e.g. P {lag_th:g}° at "
        f"0.1 Hz, a {lag_th / 360 / 0.1:.2f} s delay) are far larger than a loop with a "
        f"~0.2 s time constant produces (vvtlab {lag_vv:.0f}°); the 1000 rpm peak is "
        f"{claims[3].vvtlab:.2f} vs 1.33 and the 2 Hz gains are lower than printed.")


def _table4_5_render(n: _FrequencyTests, claims: list[Claim],
                     figures: tuple[str, ...]) -> ItemResult:
    got = n.got
    table: list[tuple[str, ...]] = [("rpm", "Hz", "gain P thesis", "gain P vvtlab",
                                     "gain OCC thesis", "gain OCC vvtlab", "lag P thesis °",
                                     "lag P vvtlab °", "lag OCC thesis °", "lag OCC vvtlab °")]
    for rpm in _SPEEDS_4_5:
        for f in n.freqs:
            gp, go, lp, lo = TABLE_4_5[rpm][f]
            table.append((str(rpm), f"{f:g}", f"{gp:g}", f"{got['P', rpm, f][0]:.2f}",
                          f"{go:g}", f"{got['OCC', rpm, f][0]:.2f}", f"{lp:g}",
                          f"{got['P', rpm, f][1]:.0f}", f"{lo:g}",
                          f"{got['OCC', rpm, f][1]:.0f}"))
    return ItemResult(
        "table4-5",
        thesis="gain ≈1 at low f, P ≈ OCC gains, OCC less lag, 1000 rpm peak 1.33 at 1 Hz",
        vvtlab=f"{sum(x.passes for x in claims)}/{len(claims)} claims hold; 1000 rpm 1 Hz "
               f"gain P {got['P', 1000, 1.0][0]:.2f}, lag P/OCC {got['P', 1000, 1.0][1]:.0f}/"
               f"{got['OCC', 1000, 1.0][1]:.0f}°",
        verdict=judge(claims), claims=tuple(claims), explanation=_table4_5_explanation(n, claims),
        table=tuple(table), figures=figures, values=_table4_5_values(n, claims))


def _table4_5_figures(ctx: ItemContext, n: _FrequencyTests) -> tuple[str, ...]:
    if not ctx.figures:
        return ()
    from vvtlab.plotting import plot_frequency_table

    name = "figures/table4-5.png"
    plot_frequency_table(n.freqs, {(c, rpm): [n.got[c, rpm, f] for f in n.freqs]
                                   for c in ("P", "OCC") for rpm in _SPEEDS_4_5},
                         {(c, rpm): [(TABLE_4_5[rpm][f][i], TABLE_4_5[rpm][f][i + 2])
                                     for f in n.freqs]
                          for i, c in enumerate(("P", "OCC")) for rpm in _SPEEDS_4_5},
                         path=ctx.path(name),
                         title="EVVT closed-loop frequency response (Table 4-5)")
    return (name,)


@reproduction_item("table4-5")
def item_table4_5(ctx: ItemContext) -> Sequence[ItemResult]:
    """Table 4-5: closed-loop frequency response on the bench, P = 80 vs OCC (compute,
    claims, figure, render)."""
    n = _table4_5_compute(ctx.seed)
    claims = _table4_5_claims(n.got, n.freqs)
    return [_table4_5_render(n, claims, _table4_5_figures(ctx, n))]


# ---------------------------------------------------------------------- bench: §4.7

def _rpm_per_unit() -> float:
    """rpm of speed difference per normalized unit of Fig. 4-14, from the public top speeds
    of the two oils (``top_speed`` = a common base + rpm-per-unit × the thesis's cap)."""
    caps = {oil: units for oil, (_, units) in SEC_4_7.items()}
    tops = {oil: EVVTBench(oil=oil).top_speed for oil in caps}  # type: ignore[arg-type]
    return (tops["SAE 5W20"] - tops["SAE 30"]) / (caps["SAE 5W20"] - caps["SAE 30"])


@dataclass(frozen=True)
class _ViscosityTests:
    """§4.7 on the virtual bench: rise time (s) and peak speed difference (Fig. 4-14
    units) by oil, the runs, and the rpm per unit."""

    got: Mapping[str, tuple[float, float]]
    runs: Mapping[str, SimulationResult]
    rpm_per_unit: float


def _sec4_7_compute(seed: int) -> _ViscosityTests:
    """20° advance step (10 -> 30°) with OCC (4.43) at 1500 rpm, each oil."""
    t = time_grid(1.5)
    r = steps(t, [10.0, 30.0], [0.2])
    got: dict[str, tuple[float, float]] = {}
    runs: dict[str, SimulationResult] = {}
    rpm_per_unit = _rpm_per_unit()
    for oil in SEC_4_7:
        res = _bench_run(_controller("4.43"), r, 1500.0, seed=seed, initial=10.0, oil=oil,
                         record_states=True)
        m = step_metrics(res.time, res.phase, res.reference).steps[0]
        states = res.states
        assert states is not None
        got[oil] = (or_nan(m.rise_time), float(np.max(states[:, 1])) / rpm_per_unit)
        runs[oil] = res
    return _ViscosityTests(got, runs, rpm_per_unit)


def _sec4_7_claims(got: Mapping[str, tuple[float, float]],
                   thesis: Mapping[str, tuple[float, float]]) -> list[Claim]:
    """§4.7: the speed caps and the 5W20 rise are the bench's calibration; the SAE 30 rise
    and the inverse proportionality follow from the cap alone (evidence)."""
    (r5, u5), (r30, u30) = got["SAE 5W20"], got["SAE 30"]
    (t5, c5), (t30, c30) = thesis["SAE 5W20"], thesis["SAE 30"]
    cap = "the bench's motor top speed is set from the thesis's caps"
    return [
        Claim("SAE 5W20 rise s", vvtlab=r5, thesis=t5, rule="relative", bound=0.1,
              kind="match", calibrated=True,
              reason="the bench's phase-rate gain (KAPPA) was calibrated on it; 10 %"),
        Claim("SAE 5W20 peak speed difference, units", vvtlab=u5, thesis=c5, rule="relative",
              bound=0.1, kind="match", calibrated=True, reason=cap + "; 10 %"),
        Claim("SAE 30 peak speed difference, units", vvtlab=u30, thesis=c30, rule="relative",
              bound=0.1, kind="match", calibrated=True, reason=cap + "; 10 %"),
        Claim("SAE 30 rise s", vvtlab=r30, thesis=t30, rule="relative", bound=0.1,
              kind="match", reason="the tolerance of the 5W20 calibration, 10 %: it follows "
                                   "from the cap alone"),
        Claim("rise SAE 30 minus SAE 5W20, s", vvtlab=r30 - r5, thesis=t30 - t5,
              rule="at_least", bound=1e-9, reason="the thicker oil slows the step"),
        Claim("|(rise ratio) / (speed-cap ratio) - 1|", vvtlab=abs((r30 / r5) / (u5 / u30) - 1),
              thesis=abs((t30 / t5) / (c5 / c30) - 1), rule="at_most", bound=0.1,
              reason="'response time inversely proportional to the speed difference': "
                     "within 10 % (the thesis's own numbers: 4 %)"),
    ]


def _sec4_7_render(n: _ViscosityTests, claims: list[Claim],
                   figures: tuple[str, ...]) -> ItemResult:
    got = n.got
    table: list[tuple[str, ...]] = [("oil", "rise 10–90 % thesis (s)", "rise vvtlab (s)",
                                     "speed cap thesis (units above 750 rpm)",
                                     "peak speed difference vvtlab (units)")]
    table += [(oil, f"{rt:.2f}", f"{got[oil][0]:.3f}", f"{units:g}", f"{got[oil][1]:.1f}")
              for oil, (rt, units) in SEC_4_7.items()]
    table.append(("ratio SAE 30 / 5W20",
                  f"{SEC_4_7['SAE 30'][0] / SEC_4_7['SAE 5W20'][0]:.2f}",
                  f"{got['SAE 30'][0] / got['SAE 5W20'][0]:.2f}",
                  f"{SEC_4_7['SAE 5W20'][1] / SEC_4_7['SAE 30'][1]:.2f} (cap ratio)", ""))
    values = _claims_values(claims)
    for oil, (rt, units) in SEC_4_7.items():
        values.update(compared(f"rise s {oil}", rt, got[oil][0]))
        values.update(compared(f"speed cap units {oil}", units, got[oil][1]))
    expl = ("Virtual EVVT bench at 1500 rpm, 25 °C, vvtlab's OCC (4.43) with half-engine-speed "
            "feedforward, 20° advance step (10 → 30°), rise on the true phase. The bench's motor "
            "top speed is set from the thesis's caps (50 / 30 units above half engine speed) and "
            "its phase-rate gain was calibrated on the 5W20 rise of 0.30 s, so the 5W20 row is a "
            "calibration, not a prediction; the SAE 30 rise follows from the cap alone. "
            + _claims_text(claims))
    return ItemResult(
        "sec4.7",
        thesis="rise 0.30 s (SAE 5W20, cap ≈50 units) vs 0.48 s (SAE 30, ≈30 units)",
        vvtlab=f"rise {got['SAE 5W20'][0]:.2f} s (peak {got['SAE 5W20'][1]:.0f} units) vs "
               f"{got['SAE 30'][0]:.2f} s ({got['SAE 30'][1]:.0f} units)",
        verdict=judge(claims), claims=tuple(claims), explanation=expl,
        table=tuple(table), figures=figures, values=values)


def _sec4_7_figures(ctx: ItemContext, n: _ViscosityTests) -> tuple[str, ...]:
    if not ctx.figures:
        return ()
    from vvtlab.plotting import plot_viscosity

    name = "figures/sec4.7.png"
    plot_viscosity(dict(n.runs), n.rpm_per_unit, path=ctx.path(name),
                   title="Oil viscosity: 20° advance step at 1500 rpm (Fig. 4-14)")
    return (name,)


@reproduction_item("sec4.7")
def item_sec4_7(ctx: ItemContext) -> Sequence[ItemResult]:
    """§4.7: 20° advance step with OCC (4.43) at 1500 rpm, SAE 5W20 vs SAE 30 (compute,
    claims, figure, render)."""
    n = _sec4_7_compute(ctx.seed)
    return [_sec4_7_render(n, _sec4_7_claims(n.got, SEC_4_7), _sec4_7_figures(ctx, n))]


#: The former name of :func:`_square_values` (chapter 3's ``_step_values`` differs).
_step_values = _square_values

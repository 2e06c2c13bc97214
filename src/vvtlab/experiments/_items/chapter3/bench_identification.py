"""Items table3-2-3-3, fig3-19, eq3.27: the hydraulic bench identification, its model
family and the nominal model (3.27)."""

from __future__ import annotations

import functools
import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import control
import numpy as np

from vvtlab._thesis_data import (
    EQ_3_27,
    TABLE_3_3,
)
from vvtlab.design import (
    lpv_plant,
)
from vvtlab.experiments._checklist import (
    Claim,
    ItemContext,
    ItemResult,
    compared,
    judge,
    reproduction_item,
)
from vvtlab.experiments._items._shared import fmt_number, s_poles
from vvtlab.experiments._items.chapter3._common import (
    _F,
    _PRESSURES,
    DT,
    ID_TOL,
    ID_TOL_REASON,
    _bode_fig,
    _coefficient_mean,
    _dominant,
    _fig,
    _nominal_claims,
    _pct,
    _poles_text,
)
from vvtlab.identification import (
    Identification,
    LoopOptions,
    PrbsOptions,
    dc_gain,
    frequency_response_hz,
    identify,
)
from vvtlab.io import Record
from vvtlab.metrics import step_metrics
from vvtlab.plants import HydraulicBench, LinearPlant
from vvtlab.signals import inverse_prbs, square_wave, time_grid
from vvtlab.simulation import SimulationResult, simulate

# ----------------------------------------------------------------------------- bench ID

@dataclass(frozen=True)
class _HydraulicID:
    rpm: float
    psi: float
    prbs_order: int
    q: int
    ident: Identification          # the identification at the full (closed-loop) order
    second: control.StateSpace     # the 2nd-order open-loop model (discrete, 5 ms)
    linear_dc: tuple[float, float]  # same experiment on the linearization: DC without /
                                    # with 1 degCA quantization
    true: control.TransferFunction  # the bench's small-signal model (no sampling delay)
    sim: SimulationResult
    r: _F


@functools.cache
def _bench_prbs(rpm: float, psi: float, n: int, q: int, order: int, seed: int, *,
                center: float = -14.0, amp: float = 12.0, kp: float = 0.1,
                linear_check: bool = True) -> _HydraulicID:
    """Thesis §3.6.1: closed-loop PRBS experiment with P = 0.1 V/° about -14 °CA."""
    r = inverse_prbs(n, amplitude=amp, periods=4)
    bench = HydraulicBench(rpm=rpm, oil_psi=psi)
    bias = bench.null_duty(center)
    res = simulate(bench, kp, r + center, duration=r.size * DT, rpm=rpm,
                   bias=bias, rng=seed, initial_phase=center)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        # 4 periods, the first discarded (thesis §3.6.1; the estimator's default skips
        # only the measured transient, issue 22, which on this bench lowers the DC ~2 %)
        idr = identify(Record.from_arrays(r, res.event_measured, dt=DT,
                                          output_times=res.event_times),
                       input="u", output="y", q=q, order=order, setup="controller",
                       controller=kp,
                       options=(PrbsOptions(prbs_order=n, discard_periods=1),
                                LoopOptions(loop_method="formula")))  # the thesis's (3.2)
        second = _dominant(idr.model, 2)
        lin_dc: tuple[float, float] = (float("nan"), float("nan"))
        if linear_check:
            g_lin = control.ss(bench.small_signal_model())
            vals = []
            for quant in (0.0, 1.0):
                rl = simulate(LinearPlant(g_lin), kp, r, duration=r.size * DT, rpm=rpm,
                              rng=seed, quantization=quant)
                il = identify(Record.from_arrays(r, rl.event_measured, dt=DT,
                                                 output_times=rl.event_times),
                              input="u", output="y", q=q, order=order, setup="controller",
                              controller=kp,
                              options=(PrbsOptions(prbs_order=n, discard_periods=1),
                                       LoopOptions(loop_method="formula")))
                vals.append(float(dc_gain(_dominant(il.model, 2)).item()))
            lin_dc = (vals[0], vals[1])
    return _HydraulicID(rpm=rpm, psi=psi, prbs_order=n, q=q, ident=idr, second=second,
                    linear_dc=lin_dc, true=bench.small_signal_model(), sim=res, r=r)


def _validation_steps(b: _HydraulicID, seed: int
                      ) -> tuple[dict[str, Any], dict[str, _F], _F]:
    """Fig. 3-17/3-18: P = 0.1 closed-loop 12° steps, bench vs identified model; metrics,
    normalized responses (by the 12° step) and the normalized reference."""
    kp, lo, hi = 0.1, -14.0, -2.0
    dur = 8.0
    t = time_grid(dur, DT)
    ref = square_wave(t, lo, hi, 4.0, delay=0.5)
    bench = HydraulicBench(rpm=b.rpm, oil_psi=b.psi)
    bias = bench.null_duty(0.5 * (lo + hi))
    rb = simulate(bench, kp, ref, duration=dur, rpm=b.rpm, bias=bias,
                  rng=seed, initial_phase=lo)
    # the identified model in the same loop (deviation from lo; linear -> no bias needed)
    rm = simulate(LinearPlant(b.second), kp, ref - lo, duration=dur, rpm=b.rpm, rng=seed,
                  quantization=0.0)
    out: dict[str, Any] = {}
    for name, y in (("bench", rb.measured - lo), ("model", rm.measured)):
        # a P loop keeps a steady-state error: gain and rise refer to where each response
        # ended (final="response"), the comparison is of the two shapes
        rep = step_metrics(t, y, ref - lo, final="response")
        adv, ret = rep.advance, rep.retard
        out[f"{name}_adv_gain"] = float(np.mean([abs(s.step) for s in rep.steps
                                                 if s.direction == "advance"])) / (hi - lo)
        out[f"{name}_ret_gain"] = float(np.mean([abs(s.step) for s in rep.steps
                                                 if s.direction == "retard"])) / (hi - lo)
        out[f"{name}_adv_rise"] = adv.rise_time
        out[f"{name}_ret_rise"] = ret.rise_time
    curves = {"bench": (rb.measured - lo) / (hi - lo), "model": rm.measured / (hi - lo)}
    return out, curves, (ref - lo) / (hi - lo)


def _table3_2_runs(seed: int) -> tuple[_HydraulicID, _HydraulicID]:
    """Table 3-2 settings: order 13, 60 psi; 1000 rpm q = 90, 1500 rpm q = 60."""
    return (_bench_prbs(1000.0, 60.0, 13, 90, 4, seed),
            _bench_prbs(1500.0, 60.0, 13, 60, 4, seed))


def _family(seed: int) -> dict[tuple[float, float], _HydraulicID]:
    """Fig. 3-19: the Table 3-2 runs and four more over speed and oil pressure."""
    b1000, b1500 = _table3_2_runs(seed)
    family: dict[tuple[float, float], _HydraulicID] = {(1000.0, 60.0): b1000, (1500.0, 60.0): b1500}
    for rpm, psi in ((1000.0, 45.0), (1200.0, 45.0), (1500.0, 45.0), (1200.0, 60.0)):
        family[(rpm, psi)] = _bench_prbs(rpm, psi, 11, 60, 3, seed, linear_check=False)
    return family


def _table3_3_figures(ctx: ItemContext, b1000: _HydraulicID, b1500: _HydraulicID,
                      val_curves: dict[str, _F], vref: _F) -> tuple[str, ...]:
    """Figures of item table3-2-3-3: order selection, Bode, validation steps."""
    sv = {"1000 rpm": b1000.ident.singular_values, "1500 rpm": b1500.ident.singular_values}

    def draw_sv(path: Any) -> None:
        from vvtlab.plotting import plot_order_selection

        plot_order_selection(sv, path=path, title="Order selection (Fig. 3-13): data-matrix "
                             "eigenvalues, bench 60 psi")

    f_plot = np.logspace(-2, np.log10(40.0), 200)
    bode: dict[str, Any] = {}
    for b, key in ((b1000, "1000 rpm"), (b1500, "1500 rpm")):
        bode[f"bench linearization {key}"] = frequency_response_hz(b.true, f_plot)[:, 0, 0]
        bode[f"vvtlab 2nd order {key}"] = frequency_response_hz(b.second, f_plot)[:, 0, 0]
        num, den = TABLE_3_3[f"{key} 4th"]
        bode[f"thesis 4th order {key}"] = frequency_response_hz(
            control.tf(list(num), list(den)), f_plot)[:, 0, 0]


    def draw_val(path: Any) -> None:
        from vvtlab.plotting import plot_step_curves

        plot_step_curves(time_grid(8.0, DT), val_curves, path=path, reference=vref,
                         title="P = 0.1 closed-loop 12° steps, 60 psi (Fig. 3-17/3-18)",
                         ylabel="normalized phase")

    return (_fig(ctx, "table3-3_order_selection.png", draw_sv)
            + _bode_fig(ctx, "table3-3_bode.png", f_plot, bode,
                        "Bench open-loop plants, 60 psi (Fig. 3-14/3-16)")
            + _fig(ctx, "table3-3_validation_steps.png", draw_val))


def _gap_text(claims: Sequence[Claim]) -> str:
    failed = [c.name for c in claims if not c.passes]
    return (" Claims that fail: " + "; ".join(failed) + "." if failed else "")


def _table3_3_explanation(holds: Sequence[bool], lin_oks: Sequence[bool],
                          eng_modes: Sequence[bool]) -> str:
    return (
        "Table 3-2 settings (PRBS order 13, 12 °CA about -14 °CA, P = 0.1 V/°, 60 psi, q = 90 "
        "at 1000 rpm and 60 at 1500 rpm; 4 periods, 1 discarded: at 30 ms output sampling "
        "every residue of the 8191-period needs 6 periods of m) on the virtual bench, whose "
        "small-signal model is calibrated to Table 3-3 - so the thesis's models are the "
        "bench's truth here. The same experiment on the bench's linearization without "
        "quantization recovers its DC gain "
        + ("within 2 % (the method matches). " if all(lin_oks) else
           "only outside 2 % at some speed (see table). ")
        + "The identified DC gains of the virtual bench come out lower for two reasons the "
        "table separates: the 1 °CA quantization (periodic with the PRBS in a deterministic "
        "loop, so it is not averaged out, and the closed-to-open-loop step (3.2) amplifies "
        "a closed-loop DC error by 1/(1 - H1(0)) ≈ 4.5), and the spool hysteresis and dead "
        "band, which reduce the effective small-signal gain of a ±1.2 V excitation. The "
        "thesis's validation conclusion (Fig. 3-17/3-18: closed-loop P = 0.1 12° steps of "
        "the identified model and the bench end at nearly the same level) "
        + ("holds: normalized step sizes agree within 10 % in both directions. "
           if all(holds) else "does not hold within 10 % at every speed (see table). ")
        + "The 2nd-order models come from the full-order fit by dropping its fastest "
        "mode(s) (a pole near z = -1, the Nyquist mode of the 4-6 tick hold of the slow "
        "output) with remove_mode, as the thesis removed the engine-cycle pair. "
        + ("vvtlab's full-order fits show no engine-cycle mode: the virtual bench's cam "
           "torque is an additive disturbance uncorrelated with the PRBS, so the periodic "
           "cross-correlation averages it out; the thesis's 8.3/12.5 Hz modes are not "
           "reproduced." if not any(eng_modes) else
           "vvtlab's full-order fit has a mode near the engine-cycle frequency."))


def _table3_3_claims(v: Mapping[str, float]) -> list[Claim]:
    """The thesis column of Tables 3-2/3-3 from the item's values: the bench's
    linearization is Table 3-3 (a calibration, not evidence); the method recovers it on
    the linearization; the identified DC gains of the bench against Table 3-3; the
    validation steps; the engine-cycle mode of the 4th-order fits; the order-selection gap
    (Fig. 3-13, 1500 rpm: after state 1)."""
    out: list[Claim] = []
    for key in ("1000 rpm", "1500 rpm"):
        th = v[f"DC gain 2nd order {key}.thesis"]
        lin = v[f"DC gain {key}.linearization"]
        out += [
            Claim(f"{key}: bench linearization DC °/V", vvtlab=lin, thesis=th,
                  rule="relative", bound=0.01, kind="match", calibrated=True,
                  reason="the virtual bench's small-signal model is calibrated to Table 3-3"),
            Claim(f"{key}: identified DC of the linearization (no quantization) °/V",
                  vvtlab=v[f"DC gain {key}.linearization identified"], thesis=lin,
                  rule="relative", bound=0.02,
                  reason="the same experiment on a noise-free linear plant: the exact "
                         "periodic estimator's error only"),
            Claim(f"{key}: identified 2nd-order DC of the bench °/V",
                  vvtlab=v[f"DC gain 2nd order {key}.vvtlab"], thesis=th, rule="relative",
                  bound=ID_TOL, reason=ID_TOL_REASON + "; Table 3-3 is the bench's truth"),
        ]
        for d in ("adv", "ret"):
            ratio = (v[f"validation model {d} gain {key}"]
                     / v[f"validation bench {d} gain {key}"])
            out.append(Claim(f"{key}: validation step size model/bench ({d}), |ratio - 1|",
                             vvtlab=abs(ratio - 1), rule="at_most", bound=ID_TOL,
                             reason="Fig. 3-17/3-18: the steps end at nearly the same level; "
                                    "10 %"))
    out.append(Claim("1500 rpm validation: advancing 10-90 % rise, bench minus model, s",
                     vvtlab=v["validation bench adv rise 1500 rpm"]
                     - v["validation model adv rise 1500 rpm"], rule="at_least", bound=DT,
                     reason="§3.6.2: 'the step up of the model at 1500 rpm is faster than the "
                            "actual system': later by more than one 5 ms controller tick "
                            "(the timing resolution of the runs)"))
    out.append(Claim("full-order fits with an engine-cycle mode (±20 % of rpm/120 Hz)",
                     vvtlab=v["full-order fits with an engine-cycle mode"], thesis=2.0,
                     rule="at_least", bound=2.0,
                     reason="Table 3-3: both 4th-order fits carry the mode (8.3/12.5 Hz)"))
    out.append(Claim("1500 rpm: largest singular-value gap after state", thesis=1.0,
                     vvtlab=v["suggested order 1500 rpm"], rule="within", bound=0.0,
                     reason="Fig. 3-13: a position in a list, an integer: equal or not"))
    return out


@dataclass(frozen=True)
class _Condition:
    """One condition of Table 3-3 (60 psi, one speed): its two table rows, its values,
    its Fig. 3-17/3-18 validation row and normalized curves, and the verdict pieces the
    explanation names (validation gains within 10 %, the linearization recovered)."""

    rows: tuple[tuple[str, ...], tuple[str, ...]]
    values: dict[str, float]
    validation_row: tuple[str, ...]
    curves: dict[str, _F]
    reference: _F
    gain_close: bool
    linear_ok: bool


def _table3_3_condition(b: _HydraulicID, key: str, seed: int) -> _Condition:
    num, den = TABLE_3_3[f"{key} 2nd"]
    g_th = control.tf(list(num), list(den))
    dc_th = float(np.real(control.dcgain(g_th)))
    dc_id = float(dc_gain(b.second).item())
    dc_true = float(np.real(control.dcgain(b.true)))
    values = {**compared(f"DC gain 2nd order {key}", dc_th, dc_id),
              f"DC gain {key}.linearization": dc_true,
              f"DC gain {key}.linearization identified": b.linear_dc[0],
              f"DC gain {key}.linearization identified, quantized": b.linear_dc[1]}
    n4, d4 = TABLE_3_3[f"{key} 4th"]
    g4 = control.tf(list(n4), list(d4))
    rows = ((f"{key}, 60 psi, 2nd order", f"({num[2]:g})/(s²+{den[1]:g}s+{den[2]:g})",
             f"{dc_th:.1f}", _poles_text(np.sort_complex(g_th.poles())), f"{dc_id:.1f}",
             _poles_text(s_poles(b.second)), f"{dc_true:.1f}",
             f"{b.linear_dc[0]:.1f} / {b.linear_dc[1]:.1f}"),
            (f"{key}, 60 psi, full order {b.ident.order} (closed loop)",
             "4th order (Table 3-3)", f"{float(np.real(control.dcgain(g4))):.1f}",
             _poles_text(np.sort_complex(g4.poles())),
             f"{float(dc_gain(b.ident.model).item()):.1f}",
             _poles_text(s_poles(b.ident.model)), "", ""))
    v, vc, vref = _validation_steps(b, seed)
    values.update({f"validation {k.replace('_', ' ')} {key}": (np.nan if x is None else x)
                   for k, x in v.items()})
    val_row = (key, f"{v['bench_adv_gain']:.3f} / {v['model_adv_gain']:.3f}",
               f"{v['bench_ret_gain']:.3f} / {v['model_ret_gain']:.3f}",
               *(f"{fmt_number(v[f'bench_{d}_rise'], 2)} / "
                 f"{fmt_number(v[f'model_{d}_rise'], 2)}" for d in ("adv", "ret")))
    gain_close = (abs(v["model_adv_gain"] / v["bench_adv_gain"] - 1) <= ID_TOL
                  and abs(v["model_ret_gain"] / v["bench_ret_gain"] - 1) <= ID_TOL)
    return _Condition(rows, values, val_row,
                      {f"bench {key}": vc["bench"], f"identified model {key}": vc["model"]},
                      vref, gain_close, abs(b.linear_dc[0] / dc_true - 1) <= 0.02)


def _engine_modes(b: _HydraulicID) -> bool:
    """Whether the full-order fit has a mode within 20 % of the engine-cycle frequency."""
    fs = np.abs(s_poles(b.ident.model)) / (2 * np.pi)
    return bool(np.any(np.abs(fs / (b.rpm / 120.0) - 1) < 0.2))


@reproduction_item("table3-2-3-3")
def item_table3_2_3_3(ctx: ItemContext) -> Sequence[ItemResult]:
    """Tables 3-2/3-3: the bench identification at 60 psi, 1000 and 1500 rpm."""
    b1000, b1500 = _table3_2_runs(ctx.seed)
    conds = [_table3_3_condition(b, key, ctx.seed)
             for b, key in ((b1000, "1000 rpm"), (b1500, "1500 rpm"))]
    eng_modes = [_engine_modes(b) for b in (b1000, b1500)]
    values: dict[str, float] = {}
    for c in conds:
        values.update(c.values)
    values.update({"suggested order 1000 rpm": b1000.ident.suggested_order,
                   "suggested order 1500 rpm": b1500.ident.suggested_order,
                   "full-order fits with an engine-cycle mode": sum(eng_modes)})
    claims = _table3_3_claims(values)
    blank = ("",) * 8
    rows = [("condition", "thesis model (Table 3-3)", "thesis DC °/V", "thesis poles rad/s",
             "vvtlab DC °/V", "vvtlab poles rad/s", "bench linearization DC °/V",
             "same experiment on the linearization: DC °/V without / with 1 °CA "
             "quantization"), *(r for c in conds for r in c.rows), blank,
            ("Fig. 3-17/3-18 validation", "P = 0.1, 12° steps: bench / identified model",
             "advance: normalized step", "retard: normalized step", "advance rise (s)",
             "retard rise (s)", "", ""),
            *((vr[0], "", vr[1], vr[2], vr[3], vr[4], "", "")
              for vr in (c.validation_row for c in conds)),
            ("order selection (Fig. 3-13)",
             "thesis, 1500 rpm: largest gap after state 1, order 4 chosen",
             "vvtlab largest-gap order 1000 / 1500 rpm",
             f"{b1000.ident.suggested_order} / {b1500.ident.suggested_order}", "", "", "", "")]
    curves = {k: x for c in conds for k, x in c.curves.items()}
    figs = _table3_3_figures(ctx, b1000, b1500, curves, conds[-1].reference)
    dcs = [float(dc_gain(b.second).item()) for b in (b1000, b1500)]
    return [ItemResult(
        "table3-2-3-3",
        thesis="Table 3-3 2nd-order DC 35.5 °/V (1000 rpm), 45.4 °/V (1500 rpm); 4th-order fits "
               "carry an engine-cycle mode (8.3/12.5 Hz)",
        vvtlab=f"2nd-order DC {dcs[0]:.1f} / {dcs[1]:.1f} °/V from the virtual bench; the same "
               f"experiment on its linearization {b1000.linear_dc[0]:.1f} / "
               f"{b1500.linear_dc[0]:.1f} °/V; "
               + ("no engine-cycle mode in the full-order fits" if not any(eng_modes) else
                  "an engine-cycle mode in the full-order fit"),
        verdict=judge(claims), claims=tuple(claims), values=values,
        explanation=_table3_3_explanation([c.gain_close and c.linear_ok for c in conds],
                                          [c.linear_ok for c in conds], eng_modes)
        + _gap_text(claims),
        table=tuple(rows), figures=figs)]


def _second_order_shape(model: Any) -> tuple[float, bool]:
    """Natural frequency (rad/s, the geometric mean of the two slow poles' moduli) and
    whether the pair is complex, of a 2nd-order model (continuous or discrete)."""
    p = s_poles(model)[:2]
    return float(np.sqrt(np.prod(np.abs(p)))), bool(np.any(np.abs(p.imag) > 1e-6))


#: The thesis's own printed 2nd-order bench models: Table 3-3 (60 psi) and (3.27) (45 psi).
_THESIS_FAMILY = {(1000.0, 60.0): TABLE_3_3["1000 rpm 2nd"],
                  (1500.0, 60.0): TABLE_3_3["1500 rpm 2nd"], (None, 45.0): EQ_3_27}


def _fig3_19_claims(shape: Mapping[tuple[float, float], tuple[float, bool]],
                    ranks: int) -> list[Claim]:
    """Fig. 3-19's 'poles close' against the thesis's own printed 2nd-order models; 'the
    gain set mainly by pressure' is built into the bench's calibration."""
    th = {k: _second_order_shape(control.ss(control.tf(list(n), list(d))))
          for k, (n, d) in _THESIS_FAMILY.items()}
    th_wn = [w for w, _ in th.values()]
    wn = [w for w, _ in shape.values()]
    kind_th = {psi: c for (_, psi), (_, c) in th.items()}
    same = sum(c == kind_th[psi] for (_, psi), (_, c) in shape.items())
    return [
        Claim("DC 60 psi > 45 psi, speeds of 3", vvtlab=ranks, thesis=3.0, rule="at_least",
              bound=3.0, calibrated=True,
              reason="the virtual bench's gain rises with oil pressure by construction "
                     "(calibrated to (3.34)/Table 3-5)"),
        Claim("natural-frequency spread over the family, max/min", vvtlab=max(wn) / min(wn),
              thesis=max(th_wn) / min(th_wn), rule="at_most", bound=max(th_wn) / min(th_wn),
              reason="'poles close': no wider than the thesis's own printed 2nd-order models "
                     "(Table 3-3 and (3.27))"),
        Claim("models whose pole pair is complex/real as the thesis's at that pressure",
              vvtlab=same, thesis=float(len(shape)), rule="at_least", bound=float(len(shape)),
              reason="the thesis's 45 psi model (3.27) has complex poles, its 60 psi models "
                     "(Table 3-3) real ones; every model of the family must agree"),
    ]


_F_FAMILY = np.logspace(-2, np.log10(20.0), 150)


@dataclass(frozen=True)
class _FamilyPoint:
    """One Fig. 3-19 model: its PRBS order, the bench linearization's, vvtlab's and the LPV
    (3.34)'s DC gains, vvtlab's poles, slowest pole, natural frequency, whether the pair is
    complex, and its frequency response."""

    rpm: float
    psi: float
    prbs_order: int
    dc_linear: float
    dc: float
    dc_lpv: float
    poles: np.ndarray
    slowest: float
    wn: float
    complex_pair: bool
    curve: np.ndarray


@dataclass(frozen=True)
class _FamilyNumbers:
    """Fig. 3-19: the points (sorted by pressure, then speed) and the number of speeds at
    which the 60 psi DC gain exceeds the 45 psi one."""

    points: tuple[_FamilyPoint, ...]
    ranks: int


def _fig3_19_compute(seed: int) -> _FamilyNumbers:
    """The numbers of item fig3-19. Not cached itself: the runs it reads are
    (:func:`_bench_prbs`), and a run that fails then fails every item sharing it."""
    family = _family(seed)
    points = []
    for (rpm, psi), b in sorted(family.items(), key=lambda kv: (kv[0][1], kv[0][0])):
        wn, cplx = _second_order_shape(b.second)
        points.append(_FamilyPoint(
            rpm, psi, b.prbs_order, float(np.real(control.dcgain(b.true))),
            float(dc_gain(b.second).item()), float(np.real(control.dcgain(lpv_plant(rpm, psi)))),
            s_poles(b.second), float(np.min(np.abs(s_poles(b.second)))), wn, cplx,
            frequency_response_hz(b.second, _F_FAMILY)[:, 0, 0]))
    ranks = sum(float(dc_gain(family[(r, 60.0)].second).item())
                > float(dc_gain(family[(r, 45.0)].second).item()) for r in (1000.0, 1200.0, 1500.0))
    return _FamilyNumbers(tuple(points), ranks)


def _fig3_19_values(n: _FamilyNumbers) -> dict[str, float]:
    values: dict[str, float] = {}
    for p in n.points:
        point = f"{p.rpm:g} rpm {p.psi:g} psi"
        values.update({f"DC gain {point}.vvtlab": p.dc, f"DC gain {point}.linearization":
                       p.dc_linear, f"DC gain {point}.LPV (3.34)": p.dc_lpv,
                       f"slowest pole rad/s {point}": p.slowest,
                       f"natural frequency rad/s {point}": p.wn,
                       f"complex poles {point}": float(p.complex_pair)})
    values["speeds with DC 60 psi > 45 psi"] = n.ranks
    return values


_FIG3_19_EXPLANATION = (
    "Closed-loop PRBS identification (order 11 at the extra points to keep the run "
    "short, order 13 at the Table 3-2 points) at 1000/1200/1500 rpm × 45/60 psi, the "
    "speeds whose 4-per-cycle output period is a whole number of 5 ms ticks (900 and "
    "1800 rpm would need the slower general estimator). The gain rising with pressure is "
    "built into the bench's calibration, so it is checked but is no evidence. 'Poles "
    "close' is judged against the thesis's own printed 2nd-order models (Table 3-3 at "
    "60 psi: real poles; (3.27) at 45 psi: complex poles): the natural frequencies must "
    "spread no wider than theirs and the pole pairs be of the same kind at each "
    "pressure; {holds} These are calibration targets too (issue 23, vvtlab.plants "
    "CALIBRATION_TARGETS): the bench's 60 psi models are those Table 3-3 rows and its "
    "45 psi model is (3.27), so the spread and the pole types are built in, and the item "
    "is no evidence for the thesis. As for Table 3-3, the identified DC gains sit below "
    "the bench's linearization by the hysteresis/dead-band loss.")


def _fig3_19_render(n: _FamilyNumbers, claims: list[Claim],
                    figures: tuple[str, ...]) -> ItemResult:
    rows: list[tuple[str, ...]] = [("rpm", "psi", "PRBS order", "bench linearization DC °/V",
                                    "vvtlab DC °/V", "difference", "vvtlab poles rad/s",
                                    "LPV (3.34)/Table 3-5 DC °/V")]
    rows += [(f"{p.rpm:g}", f"{p.psi:g}", str(p.prbs_order), f"{p.dc_linear:.1f}",
              f"{p.dc:.1f}", _pct(p.dc, p.dc_linear), _poles_text(p.poles), f"{p.dc_lpv:.1f}")
             for p in n.points]
    slowest = [p.slowest for p in n.points]
    verdict = judge(claims)
    return ItemResult(
        "fig3-19",
        thesis="a family of 2nd-order models over speed and oil pressure; poles close, the "
               "gain set mainly by pressure (Fig. 3-19, §3.7)",
        vvtlab=f"{len(n.points)} identified models; DC 60 psi > 45 psi at {n.ranks}/3 speeds "
               f"(calibrated); natural frequency {claims[1].vvtlab:.2f}× spread (thesis "
               f"{claims[1].thesis:.2f}×); pole type as the thesis's in {claims[2].vvtlab:.0f}/"
               f"{len(n.points)}; slowest pole {min(slowest):.2f}..{max(slowest):.2f} rad/s",
        verdict=verdict, claims=tuple(claims), values=_fig3_19_values(n),
        explanation=_FIG3_19_EXPLANATION.format(
            holds="it holds." if verdict != "differs" else "it does not hold (see claims)."),
        table=tuple(rows), figures=figures)


def _fig3_19_figures(ctx: ItemContext, n: _FamilyNumbers) -> tuple[str, ...]:
    curves = {f"{p.rpm:g} rpm {p.psi:g} psi": p.curve
              for p in sorted(n.points, key=lambda p: (p.rpm, p.psi))}

    def draw_family(path: Any) -> None:
        from vvtlab.plotting import plot_bode_curves

        plot_bode_curves(_F_FAMILY, curves, path=path,
                         title="Identified model family (Fig. 3-19), virtual bench")

    return _fig(ctx, "fig3-19_family.png", draw_family)


@reproduction_item("fig3-19")
def item_fig3_19(ctx: ItemContext) -> Sequence[ItemResult]:
    """Fig. 3-19: the identified model family over speed and oil pressure (compute,
    claims, figure, render)."""
    n = _fig3_19_compute(ctx.seed)
    claims = _fig3_19_claims({(p.rpm, p.psi): (p.wn, p.complex_pair) for p in n.points},
                             n.ranks)
    return [_fig3_19_render(n, claims, _fig3_19_figures(ctx, n))]


@dataclass(frozen=True)
class _Nominal45:
    """(3.27) against vvtlab: the coefficient mean of its 45 psi models (``s²`` first),
    its DC gain, poles and zeros, the 45 psi DC gains, the bench linearization's DC at
    1000 rpm, 45 psi, and the mean DC gap (%) to the linearization at each pressure."""

    num: _F
    den: _F
    dc: float
    poles: np.ndarray
    zeros: np.ndarray
    dcs45: _F
    dc_linear: float
    gap: Mapping[float, float]


def _eq3_27_compute(seed: int) -> _Nominal45:
    """The numbers of item eq3.27 (from the cached family runs, as fig3-19's)."""
    family = _family(seed)
    m45 = [family[(r, 45.0)].second for r in (1000.0, 1200.0, 1500.0)]
    num, den = _coefficient_mean(m45)
    gap = {p: 100.0 * float(np.mean([float(dc_gain(b.second).item())
                                     / float(np.real(control.dcgain(b.true))) - 1.0
                                     for (_, pp), b in family.items() if pp == p]))
           for p in _PRESSURES}
    return _Nominal45(
        num, den, float(np.real(control.dcgain(control.tf(list(num), list(den))))),
        np.sort_complex(np.roots(den)),
        np.roots(num) if abs(num[0]) > 0 else np.roots(num[1:]),
        np.array([float(dc_gain(g).item()) for g in m45]),
        float(np.real(control.dcgain(family[(1000.0, 45.0)].true))), gap)


def _destabilizing_gain(num: Sequence[float] | np.ndarray, den: Sequence[float] | np.ndarray
                        ) -> float:
    """The smallest P gain k (V/°, 0.01-1e4 on a 0.1 % log grid) for which ``den + k num``
    has a root with a non-negative real part; inf if none (a gain margin, (3.27)'s text)."""
    n = np.asarray(num, dtype=float)
    d = np.asarray(den, dtype=float)
    n = np.pad(n, (d.size - n.size, 0)) if n.size < d.size else n
    for k in np.logspace(-2, 4, 6001):
        if np.any(np.roots(d + k * n).real >= 0):
            return float(k)
    return math.inf


_G_327 = control.tf(list(EQ_3_27[0]), list(EQ_3_27[1]))
_DC_327 = float(np.real(control.dcgain(_G_327)))
_WN_327 = float(np.sqrt(EQ_3_27[1][2]))


def _eq3_27_claims(n: _Nominal45) -> list[Claim]:
    return [Claim("bench linearization at 1000 rpm, 45 psi: DC °/V", vvtlab=n.dc_linear,
                  thesis=_DC_327, rule="relative", bound=0.02, kind="match", calibrated=True,
                  reason="the virtual bench is calibrated to (3.27) at 45 psi; 2 %: "
                         "(3.34)/Table 3-5's speed dependence at 45 psi"),
            *_nominal_claims("(3.27)", EQ_3_27[1], n.den.tolist(), dc=(_DC_327, n.dc)),
            Claim("(3.27): P gain that destabilizes vvtlab's nominal 45 psi model, V/°",
                  vvtlab=_destabilizing_gain(n.num, n.den),
                  thesis=_destabilizing_gain(EQ_3_27[0], EQ_3_27[1]), rule="at_most",
                  bound=_destabilizing_gain(EQ_3_27[0], EQ_3_27[1]),
                  reason="§3.6.2: '(3.27) has a pair of non-minimal phase zeros, indicating "
                         "that high control gain will destabilize the closed-loop system': a "
                         "finite destabilizing gain, no larger than the printed (3.27)'s "
                         "(where its s coefficient 7.615 - 0.06 k changes sign)")]


def _eq3_27_values(n: _Nominal45) -> dict[str, float]:
    return {**compared("DC gain", _DC_327, n.dc, ID_TOL * _DC_327),
            **compared("natural frequency rad/s", _WN_327, float(np.sqrt(n.den[2])),
                       ID_TOL * _WN_327),
            **compared("den s^1", EQ_3_27[1][1], n.den[1]),
            **compared("den s^0", EQ_3_27[1][2], n.den[2]),
            "45 psi family DC min": float(n.dcs45.min()),
            "45 psi family DC max": float(n.dcs45.max()),
            **{f"DC gap to linearization % {p:g} psi": g for p, g in n.gap.items()}}


def _eq3_27_table(n: _Nominal45) -> tuple[tuple[str, ...], ...]:
    p327 = np.sort_complex(_G_327.poles())
    p327 = p327[np.abs(p327) < 1e3]
    wnm = float(np.sqrt(n.den[2]))
    rhp = bool(np.any(np.roots(n.num).real > 0)) and bool(np.any(np.roots(EQ_3_27[0]).real > 0))
    return (("quantity", "thesis (3.27)", "vvtlab: mean of the 45 psi family", "difference"),
            ("DC gain °/V", f"{_DC_327:.2f}", f"{n.dc:.2f}", _pct(n.dc, _DC_327)),
            ("denominator s^1", f"{EQ_3_27[1][1]:g}", f"{n.den[1]:.3f}",
             _pct(n.den[1], EQ_3_27[1][1])),
            ("denominator s^0", f"{EQ_3_27[1][2]:g}", f"{n.den[2]:.3f}",
             _pct(n.den[2], EQ_3_27[1][2])),
            ("poles rad/s", _poles_text(p327), _poles_text(n.poles), ""),
            ("natural frequency rad/s", f"{_WN_327:.3f}", f"{wnm:.3f}", _pct(wnm, _WN_327)),
            ("zeros rad/s (lumped sampling delay)", _poles_text(np.roots(EQ_3_27[0])),
             _poles_text(n.zeros), "right-half-plane zero(s) in both" if rhp else ""),
            ("45 psi family DC range °/V", "", f"{n.dcs45.min():.1f}..{n.dcs45.max():.1f}", ""),
            ("bench linearization at 45 psi", "(3.27) is its calibration",
             f"DC {n.dc_linear:.1f} °/V", ""))


def _eq3_27_explanation(n: _Nominal45, holds: bool) -> str:
    return (
        "The thesis picked (3.27) from its family without saying how; its DC gain 31.3 °/V "
        "places it at 45 psi ((3.34) with Table 3-5 gives ≈31 °/V at 45 psi), "
        "where the virtual bench is calibrated to it. vvtlab averages the coefficients of "
        "its identified 45 psi models (continuous, zoh d2c) as the thesis averaged for "
        "(3.35). Criterion for the conclusion 'a second-order model with this DC gain and "
        "bandwidth represents the 45 psi bench': DC gain, natural frequency and damping "
        "ratio within 10 % (the tolerance of every identification item, see claims). "
        + ("It holds; the DC gain is low by the quantization and hysteresis/dead-band loss "
           "measured for Table 3-3." if holds else
           "It does not hold: the natural frequency agrees, but the identified DC gain of "
           "the virtual bench at 45 psi is low by more than 10 % and its poles are less "
           "damped (see claims). The DC loss is the "
           "same identification loss that table3-2-3-3 separates at 60 psi (1 °CA "
           "quantization amplified by the closed-to-open-loop step, plus the spool "
           "hysteresis and dead band reducing the small-signal gain); against the bench's "
           f"linearization it averages {n.gap[45.0]:+.1f} % at 45 psi and {n.gap[60.0]:+.1f} % "
           "at 60 psi over the family. vvtlab reports the identified value rather than "
           "correcting it."))


@reproduction_item("eq3.27")
def item_eq3_27(ctx: ItemContext) -> Sequence[ItemResult]:
    """(3.27): the nominal (45 psi) model vs the mean of vvtlab's 45 psi family (compute,
    claims, render)."""
    n = _eq3_27_compute(ctx.seed)
    claims = _eq3_27_claims(n)
    return [ItemResult(
        "eq3.27",
        thesis="(3.27) 647.2/(s²+7.615s+20.67), DC 31.3 °/V (a 45 psi model, see below)",
        vvtlab=f"mean identified 45 psi model DC {n.dc:.1f} °/V, poles {_poles_text(n.poles)}",
        verdict=judge(claims), claims=tuple(claims), values=_eq3_27_values(n),
        explanation=_eq3_27_explanation(n, judge(claims) != "differs"),
        table=_eq3_27_table(n))]

"""Reproduction items of thesis chapter 3; registered on import.

Every number on the vvtlab side is computed here from scratch: closed-loop
multi-rate PRBS experiments are simulated on the virtual plants
(:mod:`vvtlab.plants`) with :func:`vvtlab.simulation.simulate`, identified with
:func:`vvtlab.identification.identify`, controllers are designed with
:mod:`vvtlab.design`, and step tests are run on the virtual benches and scored
with :func:`vvtlab.metrics.step_metrics`.  The thesis's printed numbers are
copied from the thesis text (Z. Ren) with their table/equation number.

Choices not fixed by the thesis (documented in each item's explanation):

* HIL (3.26): order-11 inverse PRBS (Fig. 3-5 says "eleventh-order"), 5 °CA,
  4 periods (1 discarded), no quantization, crank events 10° off the ticks.
* Bench (Table 3-2): order 13, 12 °CA about -14 °CA, P = 0.1 V/°, a constant
  bias at the null duty of -14 °CA (a P-only loop needs one), 4 periods so that
  every PRBS residue is visited at 30 ms output sampling.  The family
  (Fig. 3-19) uses order 11 to keep the run short.
* Step tests: square-wave references, metrics on the measured (held,
  quantized) phase as the thesis's controller saw it; overshoot in ° beyond the
  reference level, 10-90 % rise (interpolated crossings), settling into ±1 °CA of the
  reference and staying there (the definitions of :func:`vvtlab.metrics.step_metrics`,
  the same as the demo's).
"""

from __future__ import annotations

import functools
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import control
import numpy as np
from numpy.typing import NDArray

from vvtlab._thesis_data import (
    EQ_3_26,
    EQ_3_27,
    EQ_3_35,
    PRINTED_CONTROLLERS,
    TABLE_3_3,
    TABLE_3_4,
    TABLE_3_6_7_OS,
    TABLE_3_6_7_TR,
    TABLE_3_9,
    TABLE_3_10_11,
)
from vvtlab.design import (
    THESIS_OCC,
    GainScheduledController,
    OCCDesign,
    discretize,
    lpv_plant,
    occ,
    thesis_baseline,
    thesis_occ,
    thesis_plant,
)
from vvtlab.experiments._checklist import ItemContext, ItemResult, compared, reproduction_item
from vvtlab.experiments._tf import half_ulp, tf_coefficients
from vvtlab.identification import (
    Identification,
    d2c,
    dc_gain,
    fit_percent,
    frequency_response,
    identify,
    remove_mode,
)
from vvtlab.metrics import StepReport, step_metrics
from vvtlab.plants import EngineDyno, HILPlant, HydraulicBench, LinearPlant, hil_reference_model
from vvtlab.signals import inverse_prbs, square_wave, steps, time_grid
from vvtlab.simulation import SimulationResult, simulate

__all__: list[str] = []

DT = 0.005
_F = NDArray[np.float64]


# ----------------------------------------------------------------------------- helpers


def _fmt(x: float | None, digits: int = 4, missing: str = "n/a") -> str:
    return f"{x:.{digits}g}" if x is not None and np.isfinite(x) else missing


#: How a table shows a step that never entered and stayed in the ±1 °CA band.
_UNSETTLED = "not settled"


def _num(x: float | None) -> float:
    """A metric as a number for ``ItemResult.values``: NaN where it was not measured."""
    return float("nan") if x is None else float(x)


def _step_values(where: str, names: Sequence[str], reps: Sequence[Any],
                 printed: Mapping[str, float]) -> dict[str, float]:
    """``values`` of one step-test row: ``"<metric> <controller> <where>"`` with the printed
    number (``printed["<metric> <controller>"]``, where there is one) beside vvtlab's."""
    out: dict[str, float] = {}
    for name, rep in zip(names, reps, strict=True):
        for metric, got in (("overshoot", rep.overshoot), ("settling", rep.settling_time),
                            ("rise", rep.rise_time)):
            key = f"{metric} {name} {where}"
            out[f"{key}.vvtlab"] = _num(got)
            if f"{metric} {name}" in printed:
                out[f"{key}.thesis"] = printed[f"{metric} {name}"]
    return out


def _ratio(a: float | None, b: float | None) -> float:
    """``a / b``, NaN when either is missing (a step that never reached 90 %)."""
    return float("nan") if a is None or b is None or b == 0 else a / b


def _pct(a: float, b: float) -> str:
    return f"{100.0 * (a / b - 1.0):+.1f} %" if b != 0 and np.isfinite(a) else "n/a"


def _fig(ctx: ItemContext, name: str, draw: Callable[[Any], Any]) -> tuple[str, ...]:
    """Draw one figure into ``ctx.out_dir/figures/name`` if figures are wanted."""
    if not ctx.figures:
        return ()
    (ctx.out_dir / "figures").mkdir(parents=True, exist_ok=True)
    draw(ctx.out_dir / "figures" / name)
    return (f"figures/{name}",)


def _s_poles(model: control.StateSpace) -> NDArray[np.complex128]:
    """Poles in the s-plane (discrete poles mapped by log(z)/dt), sorted by |s|."""
    p = np.asarray(model.poles(), dtype=complex)
    if model.dt not in (0, None):
        p = np.log(p) / float(model.dt)
    return p[np.argsort(np.abs(p))]


def _poles_text(p: Any) -> str:
    """Poles as text; a conjugate pair as ``a±bj``.  A discrete pole on the negative real
    axis maps to ``log|z|/dt + j pi/dt`` (no conjugate) and is shown as ``a+bj``."""
    zs = np.asarray(p, dtype=complex).reshape(-1)
    out = []
    for z in zs:
        tol = 1e-6 * max(1.0, abs(z))
        if abs(z.imag) < tol:
            out.append(f"{z.real:.3g}")
        elif z.imag > 0:
            paired = bool(np.any(np.abs(zs - np.conj(z)) < 1e-6 * max(1.0, abs(z))))
            out.append(f"{z.real:.3g}{'±' if paired else '+'}{z.imag:.3g}j")
    return ", ".join(out)


def _dominant(model: control.StateSpace, n: int, *, f_min: float = 5.0) -> control.StateSpace:
    """Drop modes faster than ``f_min`` Hz (pole and nearest zero, :func:`remove_mode`, DC
    kept), fastest first, until ``n`` states remain: the engine-cycle / sampling modes of
    Table 3-3 (the bench's own dynamics are below 3 Hz)."""
    g = model
    while g.nstates > n:
        ps = _s_poles(g)
        f_hz = float(np.abs(ps[-1])) / (2 * np.pi)
        if f_hz < f_min:
            break
        g = remove_mode(g, f_hz)
    return g


@dataclass(frozen=True)
class _CoefCheck:
    rows: list[tuple[str, ...]]
    ok: bool
    worst_pct: float
    n_printed_precision: int
    values: dict[str, float]


def _compare_printed(k: control.StateSpace, num_printed: Sequence[str],
                     den_printed: Sequence[str], *, sign: int, label: str) -> _CoefCheck:
    """Each printed coefficient vs vvtlab's: match if within 0.5 % (design issue's
    tolerance) or, for coefficients printed with fewer digits, within half a unit of the
    last printed digit."""
    num, den = tf_coefficients(k)
    num = sign * num
    rows: list[tuple[str, ...]] = []
    ok = num.size == len(num_printed) and den.size == len(den_printed)
    worst = 0.0
    n_ulp = 0
    values: dict[str, float] = {}
    scale = float(np.abs(den).max())
    pairs = [(f"num s^{len(num_printed) - 1 - i}", g, p)
             for i, (g, p) in enumerate(zip(num, num_printed, strict=False))]
    pairs += [(f"den s^{len(den_printed) - 1 - i}", g, p)
              for i, (g, p) in enumerate(zip(den, den_printed, strict=False))]
    for name, got, printed in pairs:
        ref = float(printed)
        if ref == 0.0:
            good = abs(got) <= 1e-9 * scale
            values.update(compared(f"{label} {name}", ref, got, 1e-9 * scale))
            rows.append((label, name, printed, f"{got:.4g}", "exact 0" if good else "≠ 0",
                         "match" if good else "differs"))
            ok &= good
            continue
        err = abs(got - ref)
        rel = 100.0 * err / abs(ref)
        values.update(compared(f"{label} {name}", ref, got,
                               max(0.005 * abs(ref), half_ulp(printed) * (1 + 1e-9))))
        if err <= 0.005 * abs(ref):
            verdict = "match"
        elif err <= half_ulp(printed) * (1 + 1e-9):
            verdict = "match (printed precision)"
            n_ulp += 1
        else:
            verdict = "differs"
            ok = False
        worst = max(worst, rel)
        rows.append((label, name, printed, f"{got:.5g}", f"{rel:.2f} %", verdict))
    return _CoefCheck(rows=rows, ok=bool(ok), worst_pct=worst, n_printed_precision=n_ulp,
                      values=values)


@functools.cache
def _thesis_design(eq: str) -> OCCDesign:
    """:func:`thesis_occ` once per process (the items share the printed designs)."""
    return thesis_occ(eq)


def _step_linear(G: control.StateSpace, K: control.StateSpace, t: _F) -> _F:
    T = control.feedback(G * K, 1)
    return np.asarray(np.squeeze(control.step_response(T, t).outputs), dtype=float)




# ----------------------------------------------------------------------------- (3.26) HIL



@reproduction_item("eq3.26")
def item_eq3_26(ctx: ItemContext) -> Sequence[ItemResult]:
    n, amp, q, order, kp = 11, 5.0, 60, 4, 0.5
    r = inverse_prbs(n, amplitude=amp, periods=4)
    g_true = control.ss(hil_reference_model())
    f_check = np.array([0.5, 1.0, 2.0])
    f_plot = np.logspace(-2, np.log10(40.0), 200)
    rows: list[tuple[str, ...]] = [("rpm", "thesis DC (3.26)", "vvtlab DC", "vvtlab DC error",
                                    "thesis |G/G0| @1 Hz", "vvtlab |G/G0| @1 Hz",
                                    "vvtlab extra delay @0.5/1/2 Hz, ms", "cam period, ms",
                                    "fit % of the PRBS response (Fig. 3-5)")]
    better = []
    curves: dict[str, Any] = {"true (3.25)": frequency_response(g_true, f_plot)[:, 0, 0]}
    dcs: list[float] = []
    values: dict[str, float] = {}
    for rpm in (1000, 1500, 2000):
        res = simulate(HILPlant(), kp, r, duration=r.size * DT, rpm=float(rpm),
                       events_per_cycle=4, quantization=0.0, seed=ctx.seed,
                       event_offset=10.0)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            idr = identify(r, res.event_measured, output_times=res.event_times, dt=DT,
                           markov=q, order=order, setup="controller", controller=kp,
                           prbs_order=n)
        dc = float(dc_gain(idr.model).item())
        dcs.append(dc)
        num, den = EQ_3_26[rpm]
        g_th = control.tf(list(num), list(den))
        dc_th = float(np.real(control.dcgain(g_th)))
        h_id = frequency_response(idr.model, f_check)[:, 0, 0]
        h_0 = frequency_response(g_true, f_check)[:, 0, 0]
        h_th = frequency_response(g_th, f_check)[:, 0, 0]
        lag = -(np.unwrap(np.angle(h_id)) - np.unwrap(np.angle(h_0)))
        delay_ms = 1e3 * lag / (2 * np.pi * f_check)
        cam = 120.0 / (rpm * 4)
        # Fig. 3-5: the identified closed-loop model H (fast rate, sampling delay lumped in)
        # driven by the PRBS, read at the tick at which each cam sample is seen, vs the
        # recorded samples, over the last (undiscarded) PRBS period
        assert idr.closed_loop is not None
        y_fast = np.asarray(control.forced_response(idr.closed_loop, U=r).outputs).ravel()
        tick = np.ceil(res.event_times / DT - 1e-9).astype(int)
        last = (tick >= r.size - 2 * (2**n - 1)) & (tick < r.size)
        fit = float(fit_percent(res.event_measured[last], y_fast[tick[last]])[0])
        values.update(compared(f"DC gain {rpm} rpm", dc_th, dc))
        values[f"DC gain {rpm} rpm.true"] = 1.0
        values.update(compared(f"|G/G0| 1 Hz {rpm} rpm", float(abs(h_th[1] / h_0[1])),
                               float(abs(h_id[1] / h_0[1]))))
        values.update({f"extra delay ms {f:g} Hz {rpm} rpm": float(dm)
                       for f, dm in zip(f_check, delay_ms, strict=True)})
        values[f"cam period ms {rpm} rpm"] = 1e3 * cam
        values[f"fit % {rpm} rpm"] = fit
        rows.append((str(rpm), f"{dc_th:.3f}", f"{dc:.3f}", _pct(dc, 1.0),
                     f"{abs(h_th[1] / h_0[1]):.3f}", f"{abs(h_id[1] / h_0[1]):.3f}",
                     " / ".join(f"{d:.1f}" for d in delay_ms), f"{1e3 * cam:.1f}",
                     f"{fit:.1f}"))
        better.append(abs(dc - 1.0) <= 0.05 and abs(dc - 1.0) < abs(dc_th - 1.0)
                      and bool(np.all((delay_ms >= 0) & (delay_ms <= 1e3 * (cam + DT)))))
        curves[f"vvtlab {rpm} rpm"] = frequency_response(idr.model, f_plot)[:, 0, 0]
        curves[f"thesis (3.26) {rpm} rpm"] = frequency_response(g_th, f_plot)[:, 0, 0]

    def draw(path: Any) -> None:
        from vvtlab.plotting._chapter3 import plot_bode_curves

        plot_bode_curves(f_plot, curves, path=path,
                         title="HIL (3.25): identified open-loop plants (Fig. 3-3/3-4)",
                         styles={k: "--" for k in curves if k.startswith("thesis")})

    figs = _fig(ctx, "eq3.26_hil_bode.png", draw)
    ok = all(better)
    return [ItemResult(
        "eq3.26",
        thesis="(3.26) DC gains 0.725 / 0.804 / 0.893 at 1000/1500/2000 rpm (truth 1.0)",
        vvtlab="DC gains " + " / ".join(f"{d:.3f}" for d in dcs)
               + f"; order {order}, q = {q}, PRBS n = {n}",
        verdict="better" if ok else "differs", values=values,
        explanation=(
            "Closed-loop multi-rate identification of the HIL model (3.25) with P = 0.5, "
            "cam phase at 4 crank events per cycle (20/15/10 ms output period, 5 ms input), "
            "controller setup (3.2). The thesis's own models (3.26) lose 11-28 % of the DC "
            "gain (its DC gains are computed from the printed coefficients); vvtlab's exact "
            "periodic PRBS estimator has no such bias and recovers DC within 5 % of 1.0 at "
            "every speed. The phase lag beyond (3.25) is a delay between 0 and one cam "
            "period plus one tick, the sampling-and-hold delay lumped into the model "
            "(Fig. 3-4)." if ok else
            "vvtlab's identified DC gain is not within 5 % of 1.0 (or not closer than the "
            "thesis's) at every speed, or the lumped delay is outside [0, cam period + 5 ms]; "
            "see the table."),
        table=tuple(rows), figures=figs)]


# ----------------------------------------------------------------------------- bench ID


@dataclass(frozen=True)
class _BenchID:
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
                linear_check: bool = True) -> _BenchID:
    """Thesis §3.6.1: closed-loop PRBS experiment with P = 0.1 V/° about -14 °CA."""
    r = inverse_prbs(n, amplitude=amp, periods=4)
    bench = HydraulicBench(rpm=rpm, oil_psi=psi)
    bias = bench.null_duty(center)
    res = simulate(bench, kp, r + center, duration=r.size * DT, rpm=rpm,
                   bias=bias, seed=seed, initial_phase=center)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        idr = identify(r, res.event_measured, output_times=res.event_times, dt=DT, markov=q,
                       order=order, setup="controller", controller=kp, prbs_order=n)
        second = _dominant(idr.model, 2)
        lin_dc: tuple[float, float] = (float("nan"), float("nan"))
        if linear_check:
            g_lin = control.ss(bench.small_signal_model())
            vals = []
            for quant in (0.0, 1.0):
                rl = simulate(LinearPlant(g_lin), kp, r, duration=r.size * DT, rpm=rpm,
                              seed=seed, quantization=quant)
                il = identify(r, rl.event_measured, output_times=rl.event_times, dt=DT,
                              markov=q, order=order, setup="controller", controller=kp,
                              prbs_order=n)
                vals.append(float(dc_gain(_dominant(il.model, 2)).item()))
            lin_dc = (vals[0], vals[1])
    return _BenchID(rpm=rpm, psi=psi, prbs_order=n, q=q, ident=idr, second=second,
                    linear_dc=lin_dc, true=bench.small_signal_model(), sim=res, r=r)


def _validation_steps(b: _BenchID, seed: int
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
                  seed=seed, initial_phase=lo)
    # the identified model in the same loop (deviation from lo; linear -> no bias needed)
    rm = simulate(LinearPlant(b.second), kp, ref - lo, duration=dur, rpm=b.rpm, seed=seed,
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


def _table3_2_runs(seed: int) -> tuple[_BenchID, _BenchID]:
    """Table 3-2 settings: order 13, 60 psi; 1000 rpm q = 90, 1500 rpm q = 60."""
    return (_bench_prbs(1000.0, 60.0, 13, 90, 4, seed),
            _bench_prbs(1500.0, 60.0, 13, 60, 4, seed))


def _family(seed: int) -> dict[tuple[float, float], _BenchID]:
    """Fig. 3-19: the Table 3-2 runs and four more over speed and oil pressure."""
    b1000, b1500 = _table3_2_runs(seed)
    family: dict[tuple[float, float], _BenchID] = {(1000.0, 60.0): b1000, (1500.0, 60.0): b1500}
    for rpm, psi in ((1000.0, 45.0), (1200.0, 45.0), (1500.0, 45.0), (1200.0, 60.0)):
        family[(rpm, psi)] = _bench_prbs(rpm, psi, 11, 60, 3, seed, linear_check=False)
    return family


def _table3_3_figures(ctx: ItemContext, b1000: _BenchID, b1500: _BenchID,
                      val_curves: dict[str, _F], vref: _F) -> tuple[str, ...]:
    """Figures of item table3-2-3-3: order selection, Bode, validation steps."""
    sv = {"1000 rpm": b1000.ident.singular_values, "1500 rpm": b1500.ident.singular_values}

    def draw_sv(path: Any) -> None:
        from vvtlab.plotting._chapter3 import plot_order_selection

        plot_order_selection(sv, path=path, title="Order selection (Fig. 3-13): data-matrix "
                             "eigenvalues, bench 60 psi")

    f_plot = np.logspace(-2, np.log10(40.0), 200)
    bode: dict[str, Any] = {}
    for b, key in ((b1000, "1000 rpm"), (b1500, "1500 rpm")):
        bode[f"bench linearization {key}"] = frequency_response(b.true, f_plot)[:, 0, 0]
        bode[f"vvtlab 2nd order {key}"] = frequency_response(b.second, f_plot)[:, 0, 0]
        num, den = TABLE_3_3[f"{key} 4th"]
        bode[f"thesis 4th order {key}"] = frequency_response(
            control.tf(list(num), list(den)), f_plot)[:, 0, 0]

    def draw_bode(path: Any) -> None:
        from vvtlab.plotting._chapter3 import plot_bode_curves

        plot_bode_curves(f_plot, bode, path=path,
                         title="Bench open-loop plants, 60 psi (Fig. 3-14/3-16)",
                         styles={k: "--" for k in bode if k.startswith("thesis")})

    def draw_val(path: Any) -> None:
        from vvtlab.plotting._chapter3 import plot_step_curves

        plot_step_curves(time_grid(8.0, DT), val_curves, path=path, reference=vref,
                         title="P = 0.1 closed-loop 12° steps, 60 psi (Fig. 3-17/3-18)",
                         ylabel="normalized phase")

    return (_fig(ctx, "table3-3_order_selection.png", draw_sv)
            + _fig(ctx, "table3-3_bode.png", draw_bode)
            + _fig(ctx, "table3-3_validation_steps.png", draw_val))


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


@reproduction_item("table3-2-3-3")
def item_table3_2_3_3(ctx: ItemContext) -> Sequence[ItemResult]:
    """Tables 3-2/3-3: the bench identification at 60 psi, 1000 and 1500 rpm."""
    b1000, b1500 = _table3_2_runs(ctx.seed)
    rows: list[tuple[str, ...]] = [("condition", "thesis model (Table 3-3)", "thesis DC °/V",
                                    "thesis poles rad/s", "vvtlab DC °/V", "vvtlab poles rad/s",
                                    "bench linearization DC °/V",
                                    "same experiment on the linearization: DC °/V without / "
                                    "with 1 °CA quantization")]
    holds: list[bool] = []
    lin_oks: list[bool] = []
    val_rows: list[tuple[str, ...]] = []
    val_curves: dict[str, _F] = {}
    vref = np.zeros(1)
    values: dict[str, float] = {}
    for b, key in ((b1000, "1000 rpm"), (b1500, "1500 rpm")):
        num, den = TABLE_3_3[f"{key} 2nd"]
        g_th = control.tf(list(num), list(den))
        dc_th = float(np.real(control.dcgain(g_th)))
        dc_id = float(dc_gain(b.second).item())
        dc_true = float(np.real(control.dcgain(b.true)))
        values.update(compared(f"DC gain 2nd order {key}", dc_th, dc_id))
        values[f"DC gain {key}.linearization"] = dc_true
        values[f"DC gain {key}.linearization identified"] = b.linear_dc[0]
        values[f"DC gain {key}.linearization identified, quantized"] = b.linear_dc[1]
        rows.append((f"{key}, 60 psi, 2nd order", f"({num[2]:g})/(s²+{den[1]:g}s+{den[2]:g})",
                     f"{dc_th:.1f}", _poles_text(np.sort_complex(g_th.poles())),
                     f"{dc_id:.1f}", _poles_text(_s_poles(b.second)), f"{dc_true:.1f}",
                     f"{b.linear_dc[0]:.1f} / {b.linear_dc[1]:.1f}"))
        n4, d4 = TABLE_3_3[f"{key} 4th"]
        g4 = control.tf(list(n4), list(d4))
        p4 = np.sort_complex(g4.poles())
        rows.append((f"{key}, 60 psi, full order {b.ident.order} (closed loop)",
                     "4th order (Table 3-3)", f"{float(np.real(control.dcgain(g4))):.1f}",
                     _poles_text(p4), f"{float(dc_gain(b.ident.model).item()):.1f}",
                     _poles_text(_s_poles(b.ident.model)), "", ""))
        v, vc, vref = _validation_steps(b, ctx.seed)
        values.update({f"validation {k.replace('_', ' ')} {key}": (np.nan if x is None else x)
                       for k, x in v.items()})
        val_curves[f"bench {key}"] = vc["bench"]
        val_curves[f"identified model {key}"] = vc["model"]
        val_rows.append((key, f"{v['bench_adv_gain']:.3f} / {v['model_adv_gain']:.3f}",
                         f"{v['bench_ret_gain']:.3f} / {v['model_ret_gain']:.3f}",
                         f"{_fmt(v['bench_adv_rise'], 2)} / {_fmt(v['model_adv_rise'], 2)}",
                         f"{_fmt(v['bench_ret_rise'], 2)} / {_fmt(v['model_ret_rise'], 2)}"))
        gain_close = (abs(v["model_adv_gain"] / v["bench_adv_gain"] - 1) <= 0.1
                      and abs(v["model_ret_gain"] / v["bench_ret_gain"] - 1) <= 0.1)
        lin_ok = abs(b.linear_dc[0] / dc_true - 1) <= 0.02
        holds.append(gain_close and lin_ok)
        lin_oks.append(lin_ok)
    rows.append(("", "", "", "", "", "", "", ""))
    rows.append(("Fig. 3-17/3-18 validation", "P = 0.1, 12° steps: bench / identified model",
                 "advance: normalized step", "retard: normalized step",
                 "advance rise (s)", "retard rise (s)", "", ""))
    for vr in val_rows:
        rows.append((vr[0], "", vr[1], vr[2], vr[3], vr[4], "", ""))
    rows.append(("order selection (Fig. 3-13)",
                 "thesis, 1500 rpm: largest gap after state 1, order 4 chosen",
                 "vvtlab largest-gap order 1000 / 1500 rpm",
                 f"{b1000.ident.suggested_order} / {b1500.ident.suggested_order}",
                 "", "", "", ""))
    figs = _table3_3_figures(ctx, b1000, b1500, val_curves, vref)
    eng_modes = []
    for b in (b1000, b1500):
        fc = b.rpm / 120.0
        fs = np.abs(_s_poles(b.ident.model)) / (2 * np.pi)
        eng_modes.append(bool(np.any(np.abs(fs / fc - 1) < 0.2)))
    dcs = [float(dc_gain(b.second).item()) for b in (b1000, b1500)]
    values.update({"suggested order 1000 rpm": b1000.ident.suggested_order,
                   "suggested order 1500 rpm": b1500.ident.suggested_order,
                   "full-order fits with an engine-cycle mode": sum(eng_modes)})
    return [ItemResult(
        "table3-2-3-3",
        thesis="Table 3-3 2nd-order DC 35.5 °/V (1000 rpm), 45.4 °/V (1500 rpm); 4th-order fits "
               "carry an engine-cycle mode (8.3/12.5 Hz)",
        vvtlab=f"2nd-order DC {dcs[0]:.1f} / {dcs[1]:.1f} °/V from the virtual bench; the same "
               f"experiment on its linearization {b1000.linear_dc[0]:.1f} / "
               f"{b1500.linear_dc[0]:.1f} °/V; "
               + ("no engine-cycle mode in the full-order fits" if not any(eng_modes) else
                  "an engine-cycle mode in the full-order fit"),
        verdict="holds" if all(holds) else "differs", values=values,
        explanation=_table3_3_explanation(holds, lin_oks, eng_modes),
        table=tuple(rows), figures=figs)]


@reproduction_item("fig3-19")
def item_fig3_19(ctx: ItemContext) -> Sequence[ItemResult]:
    """Fig. 3-19: the identified model family over speed and oil pressure."""
    family = _family(ctx.seed)
    frows: list[tuple[str, ...]] = [("rpm", "psi", "PRBS order", "bench linearization DC °/V",
                                     "vvtlab DC °/V", "difference", "vvtlab poles rad/s",
                                     "LPV (3.34)/Table 3-5 DC °/V")]
    fvalues: dict[str, float] = {}
    for (rpm, psi), b in sorted(family.items(), key=lambda kv: (kv[0][1], kv[0][0])):
        dct = float(np.real(control.dcgain(b.true)))
        dci = float(dc_gain(b.second).item())
        dclpv = float(np.real(control.dcgain(lpv_plant(rpm, psi))))
        point = f"{rpm:g} rpm {psi:g} psi"
        fvalues.update({f"DC gain {point}.vvtlab": dci, f"DC gain {point}.linearization": dct,
                        f"DC gain {point}.LPV (3.34)": dclpv,
                        f"slowest pole rad/s {point}": float(np.min(np.abs(_s_poles(b.second))))})
        frows.append((f"{rpm:g}", f"{psi:g}", str(b.prbs_order), f"{dct:.1f}", f"{dci:.1f}",
                      _pct(dci, dct), _poles_text(_s_poles(b.second)), f"{dclpv:.1f}"))
    ranks = [float(dc_gain(family[(r, 60.0)].second).item())
             > float(dc_gain(family[(r, 45.0)].second).item()) for r in (1000.0, 1200.0, 1500.0)]
    dom = {k: float(np.min(np.abs(_s_poles(b.second)))) for k, b in family.items()}
    fam_holds = all(ranks)
    f_plot2 = np.logspace(-2, np.log10(20.0), 150)
    fcurves = {f"{rpm:g} rpm {psi:g} psi": frequency_response(b.second, f_plot2)[:, 0, 0]
               for (rpm, psi), b in sorted(family.items())}

    def draw_family(path: Any) -> None:
        from vvtlab.plotting._chapter3 import plot_bode_curves

        plot_bode_curves(f_plot2, fcurves, path=path,
                         title="Identified model family (Fig. 3-19), virtual bench")

    ffigs = _fig(ctx, "fig3-19_family.png", draw_family)
    return [ItemResult(
        "fig3-19",
        thesis="a family of 2nd-order models over speed and oil pressure; poles close, the "
               "gain set mainly by pressure (Fig. 3-19, §3.7)",
        vvtlab=f"{len(family)} identified models; DC 60 psi > 45 psi at {sum(ranks)}/3 speeds; "
               f"slowest pole {min(dom.values()):.2f}..{max(dom.values()):.2f} rad/s",
        verdict="holds" if fam_holds else "differs",
        values={**fvalues, "speeds with DC 60 psi > 45 psi": sum(ranks)},
        explanation=(
            "Closed-loop PRBS identification (order 11 at the extra points to keep the run "
            "short, order 13 at the Table 3-2 points) at 1000/1200/1500 rpm × 45/60 psi, the "
            "speeds whose 4-per-cycle output period is a whole number of 5 ms ticks (900 and "
            "1800 rpm would need the slower general estimator). The thesis's conclusion - a "
            "family whose gain rises with oil pressure while the slow dynamics stay similar - "
            + ("holds." if fam_holds else "does not hold at every speed (see table).")
            + " As for Table 3-3, the identified DC gains sit below the bench's linearization "
            "by the hysteresis/dead-band loss."),
        table=tuple(frows), figures=ffigs)]


@reproduction_item("eq3.27")
def item_eq3_27(ctx: ItemContext) -> Sequence[ItemResult]:
    """(3.27): the nominal (45 psi) model vs the mean of vvtlab's 45 psi family."""
    family = _family(ctx.seed)
    g327 = control.tf(list(EQ_3_27[0]), list(EQ_3_27[1]))
    dc327 = float(np.real(control.dcgain(g327)))
    p327 = np.sort_complex(g327.poles())
    p327 = p327[np.abs(p327) < 1e3]
    m45 = [family[(r, 45.0)].second for r in (1000.0, 1200.0, 1500.0)]
    dcs45 = np.array([float(dc_gain(g).item()) for g in m45])
    cont = [d2c(g) for g in m45]
    nums, dens = zip(*(tf_coefficients(c) for c in cont), strict=True)
    den_mean = np.mean(np.array([d[-3:] for d in dens]), axis=0)
    num_mean = np.mean(np.array([np.pad(nm, (3 - min(nm.size, 3), 0))[-3:] for nm in nums]),
                       axis=0)
    g_mean = control.tf(list(num_mean), list(den_mean))
    dc_mean = float(np.real(control.dcgain(g_mean)))
    p_mean = np.sort_complex(np.roots(den_mean))
    wn327, wnm = float(np.sqrt(EQ_3_27[1][2])), float(np.sqrt(den_mean[2]))
    nrows = [("quantity", "thesis (3.27)", "vvtlab: mean of the 45 psi family", "difference"),
             ("DC gain °/V", f"{dc327:.2f}", f"{dc_mean:.2f}", _pct(dc_mean, dc327)),
             ("denominator s^1", f"{EQ_3_27[1][1]:g}", f"{den_mean[1]:.3f}",
              _pct(den_mean[1], EQ_3_27[1][1])),
             ("denominator s^0", f"{EQ_3_27[1][2]:g}", f"{den_mean[2]:.3f}",
              _pct(den_mean[2], EQ_3_27[1][2])),
             ("poles rad/s", _poles_text(p327), _poles_text(p_mean), ""),
             ("natural frequency rad/s", f"{wn327:.3f}", f"{wnm:.3f}", _pct(wnm, wn327)),
             ("zeros rad/s (lumped sampling delay)", _poles_text(np.roots(EQ_3_27[0])),
              _poles_text(np.roots(num_mean) if abs(num_mean[0]) > 0 else np.roots(num_mean[1:])),
              "right-half-plane zero(s) in both" if bool(np.any(np.roots(num_mean).real > 0))
              and bool(np.any(np.roots(EQ_3_27[0]).real > 0)) else ""),
             ("45 psi family DC range °/V", "", f"{dcs45.min():.1f}..{dcs45.max():.1f}", ""),
             ("bench linearization at 45 psi", "(3.27) is its calibration",
              f"DC {float(np.real(control.dcgain(family[(1000.0, 45.0)].true))):.1f} °/V", "")]
    nom_holds = abs(dc_mean / dc327 - 1) <= 0.15 and abs(wnm / wn327 - 1) <= 0.15
    gap = {p: 100.0 * float(np.mean([float(dc_gain(b.second).item())
                                     / float(np.real(control.dcgain(b.true))) - 1.0
                                     for (_, pp), b in family.items() if pp == p]))
           for p in _PRESSURES}
    v327 = {**compared("DC gain", dc327, dc_mean, 0.15 * dc327),
            **compared("natural frequency rad/s", wn327, wnm, 0.15 * wn327),
            **compared("den s^1", EQ_3_27[1][1], den_mean[1]),
            **compared("den s^0", EQ_3_27[1][2], den_mean[2]),
            "45 psi family DC min": float(dcs45.min()), "45 psi family DC max": float(dcs45.max()),
            **{f"DC gap to linearization % {p:g} psi": g for p, g in gap.items()}}
    return [ItemResult(
        "eq3.27",
        thesis="(3.27) 647.2/(s²+7.615s+20.67), DC 31.3 °/V (a 45 psi model, see below)",
        vvtlab=f"mean identified 45 psi model DC {dc_mean:.1f} °/V, poles {_poles_text(p_mean)}",
        verdict="holds" if nom_holds else "differs", values=v327,
        explanation=(
            "The thesis picked (3.27) from its family without saying how; its DC gain 31.3 °/V "
            "places it at 45 psi ((3.34) with Table 3-5 gives ≈31 °/V at 45 psi), "
            "where the virtual bench is calibrated to it. vvtlab averages the coefficients of "
            "its identified 45 psi models (continuous, zoh d2c) as the thesis averaged for "
            "(3.35). Criterion for the conclusion 'a second-order model with this DC gain and "
            "bandwidth represents the 45 psi bench': DC gain and natural frequency within 15 %. "
            + ("It holds; the DC gain is low by the quantization and hysteresis/dead-band loss "
               "measured for Table 3-3." if nom_holds else
               "It does not hold: the bandwidth (natural frequency) agrees, but the identified "
               "DC gain of the virtual bench at 45 psi is low by more than 15 %. This is the "
               "same identification loss that table3-2-3-3 separates at 60 psi (1 °CA "
               "quantization amplified by the closed-to-open-loop step, plus the spool "
               "hysteresis and dead band reducing the small-signal gain); against the bench's "
               f"linearization it averages {gap[45.0]:+.1f} % at 45 psi and {gap[60.0]:+.1f} % "
               "at 60 psi over the family. vvtlab reports the identified value rather than "
               "correcting it.")),
        table=tuple(nrows))]


# ----------------------------------------------------------------------------- designs



@reproduction_item("eq3.31", "eq3.32", "eq3.33", "eq3.40")
def item_eq3_31_3_32_3_33_3_40(ctx: ItemContext) -> Sequence[ItemResult]:
    out: list[ItemResult] = []
    G = thesis_plant("3.29")
    t = np.linspace(0.0, 10.0, 4001)
    steps: dict[str, _F] = {}
    info: dict[str, Any] = {}
    for eq in ("3.31", "3.32", "3.33", "3.40"):
        d = _thesis_design(eq)
        # the printed units are the design's for these four (output_scale 1)
        assert THESIS_OCC[eq].output_scale == 1.0
        k = d.controller
        num_p, den_p, sign = PRINTED_CONTROLLERS[eq]
        chk = _compare_printed(k, num_p, den_p, sign=sign, label=f"({eq})")
        info[eq] = (d, k, chk)
        if eq != "3.40":
            steps[f"OCC ({eq})"] = _step_linear(G, k, t)
    steps["PI (3.28)"] = _step_linear(G, thesis_baseline("3.28"), t)
    header = ("design", "coefficient", "thesis", "vvtlab", "difference", "verdict")

    def draw(path: Any) -> None:
        from vvtlab.plotting._chapter3 import plot_step_curves

        plot_step_curves(t, steps, path=path, reference=np.ones_like(t),
                         title="Unit steps on the design plant (3.29) (Fig. 3-20/3-23)",
                         ylabel="normalized phase")

    figs = _fig(ctx, "fig3-20_occ_steps.png", draw)
    y32, y33 = steps["OCC (3.32)"], steps["OCC (3.33)"]
    ypi = steps["PI (3.28)"]
    T31 = float(np.real(control.dcgain(control.feedback(G * info["3.31"][1], 1))))
    os32 = max(0.0, 100 * (float(y32.max()) - 1.0))
    os33 = max(0.0, 100 * (float(y33.max()) - 1.0))
    ospi = max(0.0, 100 * (float(ypi.max()) - 1.0))
    texts = {
        "3.31": ("(3.31) (194.8 s + 2701)/(s² + 131 s + 8582); leaves a steady-state error "
                 "(Fig. 3-20)",
                 f"every coefficient within {info['3.31'][2].worst_pct:.2f} %; closed-loop DC "
                 f"{T31:.3f} (error {100 * (1 - T31):.1f} %)",
                 "Design plant (3.29), W = 1, V = 0.01, R = 1, ybar = 50 (vvtlab's finding, "
                 "thesis §3.3 OCC: never "
                 "printed; recovered as the round output variance), q* = "
                 f"{info['3.31'][0].q[0]:.4g}, "
                 f"{info['3.31'][0].iterations} OCC iterations (κ = 1 from q = 1/ybar). "
                 f"Steady-state error of the linear loop: {100 * (1 - T31):.1f} % (Fig. 3-20's "
                 "conclusion holds)."),
        "3.32": ("(3.32) -(239.9 s² + 2751 s + 1.1e4)/(s (s³ + 51.3 s² + 1305 s + 1.97e4)), "
                 "printed with u = -K e; large overshoot (Fig. 3-20)",
                 f"every coefficient within printed precision (worst "
                 f"{info['3.32'][2].worst_pct:.2f} %); linear step overshoot {os32:.0f} %",
                 "Series integrator (Fig. 3-21), ybar = 10 (found by vvtlab: the output "
                 "variance at the q* that reproduces the print). The thesis prints "
                 "the controller with u = -K e; vvtlab's e -> u controller is its negative, "
                 "compared with sign -1. 1.1e4 is printed with two digits. Unit-step overshoot "
                 f"on (3.29): {os32:.0f} % with oscillation vs {os33:.0f} % for (3.33) - the "
                 "thesis's negative example holds."),
        "3.33": ("(3.33) (84.5 s³ + 935.2 s² + 1164.5 s + 220)/(s⁴ + 122.2 s³ + 7464.7 s² + "
                 "3022 s)",
                 f"every coefficient within {info['3.33'][2].worst_pct:.2f} %; overshoot "
                 f"{os33:.0f} % vs PI (3.28) {ospi:.0f} % on (3.29)",
                 "Multi-input design (Fig. 3-22): integral input augmentation, W = I2, "
                 "V = 0.01, R = diag(1, 20), ybar = 200 (the output variance of the printed "
                 "design; the thesis never prints Ȳ), q* = "
                 f"{info['3.33'][0].q[0]:.4g}, {info['3.33'][0].iterations} iterations. "
                 "Fig. 3-23's conclusion (less overshoot than the PI at a similar response "
                 f"time) on the design plant: {os33:.0f} % vs {ospi:.0f} %."),
        "3.40": ("(3.40) (119.2 s³ + 1083 s² + 1503 s + 292.4)/(s⁴ + 265.8 s³ + 1.43e4 s² + "
                 "5281 s)",
                 f"every coefficient within {info['3.40'][2].worst_pct:.2f} %",
                 "Dyno nominal (3.35) as (3.37), multi-input augmentation (3.38), W = I2, "
                 "V = 0.01, R = diag(1, 20) (3.39), ybar = 500 (the output variance of the "
                 "printed design), q* = "
                 f"{info['3.40'][0].q[0]:.4g}, {info['3.40'][0].iterations} iterations. "
                 "(3.38) prints Cp without the trailing 0 of the integrator state (a slip, see "
                 "'Slips in the thesis text')."),
    }
    extra = {"3.31": {"closed-loop DC gain (3.29)": T31},
             "3.32": {"step overshoot % (3.29)": os32},
             "3.33": {"step overshoot % (3.29)": os33, "PI (3.28) step overshoot % (3.29)": ospi},
             "3.40": {}}
    for eq in ("3.31", "3.32", "3.33", "3.40"):
        d, k, chk = info[eq]
        th, vv, ex = texts[eq]
        out.append(ItemResult(
            f"eq{eq}", thesis=th, vvtlab=vv, verdict="match" if chk.ok else "differs",
            explanation=ex if chk.ok else ex + " Some coefficients differ beyond 0.5 % and "
            "beyond the printed precision (see table).",
            table=(header, *chk.rows), figures=figs if eq != "3.40" else (),
            values={**chk.values, **extra[eq], "worst coefficient difference %": chk.worst_pct,
                    "q*": float(np.asarray(d.q).ravel()[0]), "iterations": d.iterations}))
    return out


# ----------------------------------------------------------------------------- step tests

_SPEEDS = (900.0, 1200.0, 1500.0, 1800.0)
_PRESSURES = (45.0, 60.0)



def _step_reference(t: _F, low: float, high: float) -> _F:
    """Two advance and two retard steps, 4 s each, after 2 s at ``low``."""
    return steps(t, [low, high, low, high, low], [2.0, 6.0, 10.0, 14.0])


_STEP_DURATION = 18.0


def _bench_steps(controller: Any, rpm: float, psi: float, seed: int
                 ) -> tuple[StepReport, SimulationResult, _F]:
    """-20 <-> 0 °CA steps (§3.6.3); the command is offset by the bench's null duty at
    mid travel (-10 °CA), so the loop starts at its operating point."""
    t = time_grid(_STEP_DURATION, DT)
    ref = _step_reference(t, -20.0, 0.0)
    bench = HydraulicBench(rpm=rpm, oil_psi=psi)
    res = simulate(bench, controller, ref, duration=_STEP_DURATION, rpm=rpm, seed=seed,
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


@reproduction_item("table3-4")
def item_table3_4(ctx: ItemContext) -> Sequence[ItemResult]:
    """Table 3-4: PI (3.28) vs OCC (3.33) on the virtual bench."""
    reps, shown = _step_runs(ctx.seed)
    rows: list[tuple[str, ...]] = [(
        "psi", "rpm", "dir", "overshoot PI thesis/vvtlab (°CA)",
        "overshoot OCC thesis/vvtlab (°CA)",
        "settling PI thesis/vvtlab (s)", "settling OCC thesis/vvtlab (s)",
        "rise PI thesis/vvtlab (s)", "rise OCC thesis/vvtlab (s)")]
    n_less, n_rows, rise_similar = 0, 0, 0
    v34: dict[str, float] = {}
    for psi in _PRESSURES:
        for rpm in _SPEEDS:
            th = TABLE_3_4[(psi, rpm)]
            for j, direction in enumerate(("advance", "retard")):
                pi = getattr(reps[("PI", psi, rpm)], direction)
                oc = getattr(reps[("OCC", psi, rpm)], direction)
                o = 6 * j
                v34.update(_step_values(
                    f"{psi:g} psi {rpm:g} rpm {direction}", ("PI", "OCC"), (pi, oc),
                    dict(zip(("overshoot PI", "overshoot OCC", "settling PI", "settling OCC",
                              "rise PI", "rise OCC"), th[o:o + 6], strict=True))))
                rows.append((f"{psi:g}", f"{rpm:g}", direction,
                             f"{th[o]:g} / {pi.overshoot:.1f}",
                             f"{th[o + 1]:g} / {oc.overshoot:.1f}",
                             f"{th[o + 2]:g} / {_fmt(pi.settling_time, 3, _UNSETTLED)}",
                             f"{th[o + 3]:g} / {_fmt(oc.settling_time, 3, _UNSETTLED)}",
                             f"{th[o + 4]:g} / {_fmt(pi.rise_time, 2)}",
                             f"{th[o + 5]:g} / {_fmt(oc.rise_time, 2)}"))
                n_rows += 1
                n_less += int(oc.overshoot < pi.overshoot)
                ratio = _ratio(oc.rise_time, pi.rise_time)
                rise_similar += int(np.isfinite(ratio) and 0.6 <= ratio <= 1.6)
    sh = shown

    def draw34(path: Any) -> None:
        from vvtlab.plotting._chapter3 import plot_step_curves

        plot_step_curves(sh["PI"].time, {"PI (3.28)": sh["PI"].measured,
                                         "OCC (3.33)": sh["OCC"].measured},
                         path=path, reference=sh["ref"],
                         commands={"PI (3.28)": sh["PI"].command,
                                   "OCC (3.33)": sh["OCC"].command},
                         title="Virtual bench, 900 rpm, 45 psi (Fig. 3-23/3-24)")

    figs34 = _fig(ctx, "table3-4_900rpm_45psi.png", draw34)
    holds34 = n_less == n_rows and rise_similar == n_rows
    th_less = sum(int(v[1] < v[0]) + int(v[7] < v[6]) for v in TABLE_3_4.values())
    th_ratio = [v[o + 5] / v[o + 4] for v in TABLE_3_4.values() for o in (0, 6)]
    part2 = (f"the OCC rise time is within 0.6-1.6× the PI's (the thesis's own ratios span "
             f"{min(th_ratio):.2f}-{max(th_ratio):.2f}) in {rise_similar}/{n_rows} rows")
    return [ItemResult(
        "table3-4",
        thesis=f"OCC overshoot < PI in {th_less}/16 rows (3-4° vs 3-7°), almost identical "
               "rise (0.14-0.39 s) and settling (≈2 s)",
        vvtlab=f"OCC overshoot < PI in {n_less}/{n_rows} rows; OCC rise within 0.6-1.6× PI's "
               f"in {rise_similar}/{n_rows}",
        verdict="holds" if holds34 else "differs",
        values={**v34, "rows": n_rows, "rows OCC overshoot < PI.vvtlab": n_less,
                "rows OCC overshoot < PI.thesis": th_less,
                "rows OCC rise within 0.6-1.6x PI": rise_similar},
        explanation=(
            "PI (3.28) vs multi-input OCC (3.33), both Tustin at 5 ms, on the virtual bench at "
            "the eight operating points of Table 3-4, -20 ↔ 0 °CA square wave (two steps each "
            "way; the command offset by the null duty at mid travel, -10 °CA, for every "
            "controller), metrics on the measured phase (1 °CA resolution, 4 samples/cycle) "
            "and averaged per direction. Overshoot is ° beyond the reference level, rise "
            "10-90 % (interpolated crossings), settling into ±1 °CA of the reference and "
            "staying there (\"not settled\" otherwise; a direction's mean settling time is "
            "shown only when every step of it settled). The numbers differ as simulated "
            "hardware must (the virtual "
            "bench overshoots less and settles faster than the real one). The thesis's "
            "conclusion has two parts. Lower OCC overshoot: "
            + ("holds in every row" if n_less == n_rows else
               f"holds in {n_less}/{n_rows} rows") + "; similar rise time: " + part2 + ". "
            + ("Both parts hold." if holds34 else
               "Where the rise-time part fails, the OCC (designed on the 45 psi nominal model "
               "(3.27)) retards markedly slower than the PI at 60 psi on the virtual bench, "
               "which the thesis's bench did not show - a calibration difference of the "
               "virtual bench's retard dynamics at high oil pressure.")),
        table=tuple(rows), figures=figs34)]


@reproduction_item("table3-6-3-7")
def item_table3_6_3_7(ctx: ItemContext) -> Sequence[ItemResult]:
    """Tables 3-6/3-7: LPV vs the fixed OCC and PI designs."""
    reps, shown = _step_runs(ctx.seed)
    sh = shown
    rows2: list[tuple[str, ...]] = [(
        "psi", "rpm", "dir", "overshoot OCC thesis/vvtlab (°CA)",
        "overshoot PI thesis/vvtlab (°CA)", "overshoot LPV thesis/vvtlab (°CA)",
        "rise OCC thesis/vvtlab (s)", "rise PI thesis/vvtlab (s)",
        "rise LPV thesis/vvtlab (s)")]
    pi_highest, occ_lowest, lpv_between, n2 = 0, 0, 0, 0
    th_pi_highest, th_occ_lowest = 0, 0
    sums: dict[tuple[str, str], list[float]] = {}
    th_sums: dict[tuple[str, str], list[float]] = {}
    v36: dict[str, float] = {}
    for psi in _PRESSURES:
        for rpm in _SPEEDS:
            os_th = TABLE_3_6_7_OS[(psi, rpm)]
            tr_th = TABLE_3_6_7_TR[(psi, rpm)]
            for j, direction in enumerate(("advance", "retard")):
                v = {n: getattr(reps[(n, psi, rpm)], direction) for n in ("OCC", "PI", "LPV")}
                o = 3 * j
                v36.update({f"overshoot {n} {psi:g} psi {rpm:g} rpm {direction}.{w}": x
                            for i, n in enumerate(("OCC", "PI", "LPV"))
                            for w, x in (("thesis", os_th[o + i]), ("vvtlab", v[n].overshoot))})
                v36.update({f"rise {n} {psi:g} psi {rpm:g} rpm {direction}.{w}": x
                            for i, n in enumerate(("OCC", "PI", "LPV"))
                            for w, x in (("thesis", tr_th[o + i]),
                                         ("vvtlab", _num(v[n].rise_time)))})
                rows2.append((f"{psi:g}", f"{rpm:g}", direction,
                              *(f"{os_th[o + i]:g} / {v[n].overshoot:.1f}"
                                for i, n in enumerate(("OCC", "PI", "LPV"))),
                              *(f"{tr_th[o + i]:g} / {_fmt(v[n].rise_time, 2)}"
                                for i, n in enumerate(("OCC", "PI", "LPV")))))
                n2 += 1
                osv = {n: v[n].overshoot for n in v}
                for i, n in enumerate(("OCC", "PI", "LPV")):
                    sums.setdefault((direction, n), []).append(osv[n])
                    th_sums.setdefault((direction, n), []).append(os_th[o + i])
                pi_highest += int(osv["PI"] >= max(osv["OCC"], osv["LPV"]))
                occ_lowest += int(osv["OCC"] <= min(osv["PI"], osv["LPV"]))
                lpv_between += int(osv["OCC"] <= osv["LPV"] <= osv["PI"])
                th_pi_highest += int(os_th[o + 1] >= max(os_th[o], os_th[o + 2]))
                th_occ_lowest += int(os_th[o] <= min(os_th[o + 1], os_th[o + 2]))

    def draw36(path: Any) -> None:
        from vvtlab.plotting._chapter3 import plot_step_curves

        curves = {n: sh[f"lpv {n}"].measured for n in ("OCC", "PI", "LPV")}
        plot_step_curves(sh["lpv PI"].time, curves, path=path,
                         reference=sh["lpv PI"].reference,
                         commands={n: sh[f"lpv {n}"].command for n in ("OCC", "PI", "LPV")},
                         title="OCC, PI and LPV at 1200 rpm, 60 psi (Fig. 3-25/3-26)")

    figs36 = _fig(ctx, "table3-6-3-7_1200rpm_60psi.png", draw36)
    mean = {k: float(np.mean(v)) for k, v in sums.items()}
    th_mean = {k: float(np.mean(v)) for k, v in th_sums.items()}
    order_ok = {d: mean[(d, "OCC")] < mean[(d, "LPV")] < mean[(d, "PI")]
                for d in ("advance", "retard")}
    holds36 = all(order_ok.values())

    def means(m: Mapping[tuple[str, str], float], d: str) -> str:
        return "/".join(f"{m[(d, n)]:.1f}" for n in ("OCC", "LPV", "PI"))

    effort = {n: float(np.mean([getattr(reps[(n, p, r)], d).effort_rms
                                for p in _PRESSURES for r in _SPEEDS
                                for d in ("advance", "retard")])) for n in ("OCC", "LPV", "PI")}
    effort_ok = effort["OCC"] < effort["LPV"] < effort["PI"]
    for d in ("advance", "retard"):
        rows2.append(("mean", "", d, f"{th_mean[(d, 'OCC')]:.1f} / {mean[(d, 'OCC')]:.1f}",
                      f"{th_mean[(d, 'PI')]:.1f} / {mean[(d, 'PI')]:.1f}",
                      f"{th_mean[(d, 'LPV')]:.1f} / {mean[(d, 'LPV')]:.1f}", "", "", ""))
    return [ItemResult(
        "table3-6-3-7",
        thesis=f"mean overshoot OCC < LPV < PI (advance {means(th_mean, 'advance')}°, retard "
               f"{means(th_mean, 'retard')}°); OCC lowest in {th_occ_lowest}/16 rows, PI highest "
               f"in {th_pi_highest}/16",
        vvtlab=f"mean overshoot OCC/LPV/PI advance {means(mean, 'advance')}°, retard "
               f"{means(mean, 'retard')}°; OCC lowest in {occ_lowest}/{n2}, PI highest in "
               f"{pi_highest}/{n2}",
        verdict="holds" if holds36 else "differs",
        values={**v36, **{f"mean overshoot {n} {d}.{w}": m[(d, n)]
                          for w, m in (("thesis", th_mean), ("vvtlab", mean))
                          for d in ("advance", "retard") for n in ("OCC", "LPV", "PI")},
                **{f"mean effort rms {n}": e for n, e in effort.items()},
                "rows": n2, "rows OCC lowest.vvtlab": occ_lowest,
                "rows OCC lowest.thesis": th_occ_lowest, "rows PI highest.vvtlab": pi_highest,
                "rows PI highest.thesis": th_pi_highest, "rows LPV between": lpv_between},
        explanation=(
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
               "larger OCC steady oscillation too, §3.6.5), which dominates the RMS.")),
        table=tuple(rows2), figures=figs36)]


# ----------------------------------------------------------------------------- dyno ID



@functools.cache
def _dyno_models(seed: int) -> tuple[dict[tuple[str, float], control.StateSpace],
                                     dict[tuple[str, float], control.TransferFunction]]:
    """Table 3-8 experiment on the virtual dyno: vvtlab's 2nd-order models and the dyno's
    linearization, by (phaser, rpm)."""
    n, amp, kp, q, center = 13, 15.0, 0.1, 100, -20.0
    r = inverse_prbs(n, amplitude=amp, periods=4)
    models: dict[tuple[str, float], control.StateSpace] = {}
    truth: dict[tuple[str, float], control.TransferFunction] = {}
    for rpm in (1200.0, 1500.0):
        dyno = EngineDyno(rpm=rpm, combusting=False)
        bias = dyno.null_duty((center, center))
        R = np.column_stack([r + center, r + center])
        res = simulate(dyno, np.diag([kp, kp]), R, duration=r.size * DT, rpm=rpm,
                       events_per_cycle=4, bias=bias, seed=seed,
                       initial_phase=np.array([center, center]))
        for j, ph in enumerate(("intake", "exhaust")):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                idr = identify(r, res.event_measured[:, j], output_times=res.event_times,
                               dt=DT, markov=q, order=3, setup="controller", controller=kp,
                               prbs_order=n)
            models[(ph, rpm)] = _dominant(idr.model, 2)
            s = control.ss(dyno.small_signal_model())
            truth[(ph, rpm)] = control.tf(control.ss(s.A, s.B[:, j:j + 1], s.C[j:j + 1, :],
                                                     s.D[j:j + 1, j:j + 1]))
    return models, truth


@reproduction_item("table3-8-3-9")
def item_table3_8_3_9(ctx: ItemContext) -> Sequence[ItemResult]:
    """Tables 3-8/3-9: the dyno identification."""
    models, truth = _dyno_models(ctx.seed)
    rows: list[tuple[str, ...]] = [("phaser", "rpm", "thesis DC °/V (Table 3-9)",
                                    "thesis poles rad/s", "vvtlab DC °/V", "vvtlab poles rad/s",
                                    "DC difference", "virtual dyno linearization DC °/V")]
    ok = []
    vdyno: dict[str, float] = {}
    for key in (("intake", 1200.0), ("exhaust", 1200.0), ("intake", 1500.0),
                ("exhaust", 1500.0)):
        num, den = TABLE_3_9[key]
        g = control.tf(list(num), list(den))
        dth = float(np.real(control.dcgain(g)))
        did = float(dc_gain(models[key]).item())
        vdyno.update(compared(f"DC gain {key[0]} {key[1]:g} rpm", dth, did, 0.15 * dth))
        vdyno[f"DC gain {key[0]} {key[1]:g} rpm.linearization"] = float(
            np.real(control.dcgain(truth[key])))
        rows.append((key[0], f"{key[1]:g}", f"{dth:.1f}",
                     _poles_text(np.sort_complex(g.poles()[np.abs(g.poles()) < 1e3])),
                     f"{did:.1f}", _poles_text(_s_poles(models[key])), _pct(did, dth),
                     f"{float(np.real(control.dcgain(truth[key]))):.1f}"))
        ok.append(abs(did / dth - 1) <= 0.15)
    f_plot = np.logspace(-2, np.log10(20.0), 150)
    curves: dict[str, Any] = {}
    for key, m in models.items():
        curves[f"vvtlab {key[0]} {key[1]:g}"] = frequency_response(m, f_plot)[:, 0, 0]
        num, den = TABLE_3_9[key]
        curves[f"thesis {key[0]} {key[1]:g}"] = frequency_response(
            control.tf(list(num), list(den)), f_plot)[:, 0, 0]

    def draw(path: Any) -> None:
        from vvtlab.plotting._chapter3 import plot_bode_curves

        plot_bode_curves(f_plot, curves, path=path,
                         title="Dyno intake/exhaust models (Fig. 3-29)",
                         styles={k: "--" for k in curves if k.startswith("thesis")})

    figs = _fig(ctx, "table3-9_dyno_bode.png", draw)
    hold = all(ok)
    return [ItemResult(
        "table3-8-3-9",
        thesis="Table 3-9 DC 26.5 / 33.4 / 25.8 / 37.0 °/V (intake 1200, exhaust 1200, "
               "intake 1500, exhaust 1500; subscripts, a slip)",
        vvtlab="DC " + " / ".join(f"{float(dc_gain(models[k]).item()):.1f}" for k in (
            ("intake", 1200.0), ("exhaust", 1200.0), ("intake", 1500.0), ("exhaust", 1500.0)))
        + " °/V",
        verdict="holds" if hold else "differs", values=vdyno,
        explanation=(
            "Table 3-8 settings on the virtual dyno (motoring): PRBS order 13, magnitude 15 "
            "about -20 °CA, P = 0.1 V/°, 4 samples per cycle (25/20 ms), q = 100, 2nd-order "
            "open-loop models (closed-loop order 3, the z ≈ -1 sampling mode dropped). Both "
            "phasers are excited at once: the virtual dyno's two loops are independent, so "
            "this equals the thesis's separate runs. Table 3-9's row labels of rows 2 and 3 "
            "contradict their subscripts; vvtlab follows the subscripts (see 'Slips in the "
            "thesis text'). The "
            "virtual dyno is calibrated to Table 3-9, so the thesis's models are its truth; "
            "the conclusion checked is that the identified models stay close to each other "
            "and to Table 3-9 (DC within 15 %): "
            + ("it holds." if hold else "it does not hold in every row (see table).")
            + " As on the bench, the identified DC gains come out below the linearization "
            "(hysteresis and dead band of the spool); the thesis notes the same direction "
            "(§3.8.3: its nominal model's DC gain is smaller than the real system's)."),
        table=tuple(rows), figures=figs)]


@reproduction_item("eq3.35")
def item_eq3_35(ctx: ItemContext) -> Sequence[ItemResult]:
    """(3.35): the nominal dyno model vs the mean of vvtlab's four models."""
    models, _ = _dyno_models(ctx.seed)
    nums, dens = [], []
    for m in models.values():
        c = d2c(m)
        nm, dn = tf_coefficients(c)
        nums.append(np.pad(nm, (3 - nm.size, 0)) if nm.size < 3 else nm[-3:])
        dens.append(dn[-3:])
    num_mean = np.mean(np.array(nums), axis=0)
    den_mean = np.mean(np.array(dens), axis=0)
    dc_mean = float(num_mean[-1] / den_mean[-1])
    dc335 = EQ_3_35[0][2] / EQ_3_35[1][2]
    # the thesis's own average of its four printed rows
    th_num = np.mean(np.array([v[0] for v in TABLE_3_9.values()]), axis=0)
    th_den = np.mean(np.array([v[1] for v in TABLE_3_9.values()]), axis=0)
    rows2 = [("coefficient", "thesis (3.35)", "mean of the printed Table 3-9 rows",
              "vvtlab: mean of its 4 identified models", "vvtlab difference"),
             ("num s^1", f"{EQ_3_35[0][1]:g}", f"{th_num[1]:.4g}", f"{num_mean[1]:.4g}",
              _pct(num_mean[1], EQ_3_35[0][1])),
             ("num s^0", f"{EQ_3_35[0][2]:g}", f"{th_num[2]:.4g}", f"{num_mean[2]:.4g}",
              _pct(num_mean[2], EQ_3_35[0][2])),
             ("den s^1", f"{EQ_3_35[1][1]:g}", f"{th_den[1]:.4g}", f"{den_mean[1]:.4g}",
              _pct(den_mean[1], EQ_3_35[1][1])),
             ("den s^0", f"{EQ_3_35[1][2]:g}", f"{th_den[2]:.4g}", f"{den_mean[2]:.4g}",
              _pct(den_mean[2], EQ_3_35[1][2])),
             ("DC gain °/V", f"{dc335:.2f}", f"{th_num[2] / th_den[2]:.2f}", f"{dc_mean:.2f}",
              _pct(dc_mean, dc335))]
    wn_ok = abs(np.sqrt(den_mean[2] / EQ_3_35[1][2]) - 1) <= 0.15
    h335 = abs(dc_mean / dc335 - 1) <= 0.15 and wn_ok
    v335 = {**compared("DC gain", dc335, dc_mean, 0.15 * dc335),
            **compared("natural frequency rad/s", float(np.sqrt(EQ_3_35[1][2])),
                       float(np.sqrt(den_mean[2])), 0.15 * float(np.sqrt(EQ_3_35[1][2]))),
            "DC gain.mean of printed Table 3-9": float(th_num[2] / th_den[2]),
            **{f"{c}.{w}": x for c, i, j in (("num s^1", 0, 1), ("num s^0", 0, 2),
                                            ("den s^1", 1, 1), ("den s^0", 1, 2))
               for w, x in (("thesis", EQ_3_35[i][j]),
                            ("mean of printed Table 3-9", (th_num, th_den)[i][j]),
                            ("vvtlab", (num_mean, den_mean)[i][j]))}}
    return [ItemResult(
        "eq3.35",
        thesis="(3.35) (0.003585 s² - 21.69 s + 900.4)/(s² + 6.928 s + 31.68), DC 28.4 °/V",
        vvtlab=f"mean of vvtlab's models: DC {dc_mean:.1f} °/V, denominator s² + "
               f"{den_mean[1]:.3g} s + {den_mean[2]:.3g}",
        verdict="holds" if h335 else "differs", values=v335,
        explanation=(
            "The thesis averaged twelve identified models (three per phaser and speed) of "
            "which Table 3-9 prints four; the mean of the four printed rows reproduces "
            "(3.35)'s denominator to 0.2 % and its constant to 3.6 %. vvtlab averages the "
            "coefficients of its four identified models (zoh d2c). Conclusion checked: one "
            "nominal second-order model with this DC gain and bandwidth (DC and natural "
            "frequency within 15 %) represents both phasers at both speeds: "
            + ("holds." if h335 else "does not hold (see table).")),
        table=tuple(rows2))]


# ----------------------------------------------------------------------------- dyno steps



@reproduction_item("table3-10-3-11")
def item_table3_10_3_11(ctx: ItemContext) -> Sequence[ItemResult]:
    k_pi = control.ss(thesis_baseline("3.36"))
    k_occ = control.ss(_thesis_design("3.40").controller)
    dur = _STEP_DURATION
    t = time_grid(dur, DT)
    ref = _step_reference(t, -30.0, -10.0)
    R = np.column_stack([ref, ref])
    reps: dict[tuple[str, str, float, str], StepReport] = {}
    shown: dict[str, SimulationResult] = {}
    for table, comb in (("3-10", False), ("3-11", True)):
        for rpm in (1200.0, 1800.0):
            for name, k in (("PI", k_pi), ("OCC", k_occ)):
                dyno = EngineDyno(rpm=rpm, combusting=comb)
                res = simulate(dyno, control.append(k, k), R, duration=dur, rpm=rpm,
                               events_per_cycle=1, seed=ctx.seed,
                               initial_phase=np.array([-30.0, -30.0]),
                               bias=dyno.null_duty((-20.0, -20.0)))
                for j, cam in enumerate(("intake", "exhaust")):
                    reps[(table, name, rpm, cam)] = step_metrics(
                        t, res.measured[:, j], ref, u=res.command[:, j])
                if table == "3-11" and rpm == 1800.0:
                    shown[name] = res
    rows: list[tuple[str, ...]] = [(
        "table", "dir", "rpm", "cam", "overshoot PI thesis/vvtlab (°CA)",
        "overshoot OCC thesis/vvtlab (°CA)",
        "settling PI thesis/vvtlab (s)", "settling OCC thesis/vvtlab (s)",
        "rise PI thesis/vvtlab (s)", "rise OCC thesis/vvtlab (s)")]
    n_less, n_tie, n_rows, n_th_less, rise_similar = 0, 0, 0, 0, 0
    vsteps: dict[str, float] = {}
    for key, th in TABLE_3_10_11.items():
        table, direction, rpm, cam = key
        pi = getattr(reps[(table, "PI", rpm, cam)], direction)
        oc = getattr(reps[(table, "OCC", rpm, cam)], direction)
        vsteps.update(_step_values(
            f"Table {table} {direction} {rpm:g} rpm {cam}", ("PI", "OCC"), (pi, oc),
            dict(zip(("overshoot PI", "overshoot OCC", "settling PI", "settling OCC",
                      "rise PI", "rise OCC"), th, strict=True))))
        rows.append((table, direction, f"{rpm:g}", cam,
                     f"{th[0]:.2f} / {pi.overshoot:.1f}", f"{th[1]:.2f} / {oc.overshoot:.1f}",
                     f"{th[2]:.2f} / {_fmt(pi.settling_time, 3, _UNSETTLED)}",
                     f"{th[3]:.2f} / {_fmt(oc.settling_time, 3, _UNSETTLED)}",
                     f"{th[4]:.2f} / {_fmt(pi.rise_time, 2)}",
                     f"{th[5]:.2f} / {_fmt(oc.rise_time, 2)}"))
        n_rows += 1
        n_th_less += int(th[1] < th[0])
        ratio = _ratio(oc.rise_time, pi.rise_time)
        rise_similar += int(np.isfinite(ratio) and 0.6 <= ratio <= 1.6)
        if oc.overshoot < pi.overshoot:
            n_less += 1
        elif oc.overshoot - pi.overshoot <= 1.0:
            n_tie += 1
    sh = shown

    def draw(path: Any) -> None:
        from vvtlab.plotting._chapter3 import plot_step_curves

        curves = {f"{n} {cam}": sh[n].measured[:, j] for n in ("PI", "OCC")
                  for j, cam in enumerate(("intake", "exhaust"))}
        plot_step_curves(sh["PI"].time, curves, path=path, reference=ref,
                         title="Virtual dyno, 1800 rpm, combusting (Fig. 3-31)")

    figs = _fig(ctx, "table3-10-3-11_1800rpm_combusting.png", draw)
    eff = {n: float(np.mean([getattr(reps[(tb, n, rp, cm)], d).effort_rms
                             for (tb, d, rp, cm) in TABLE_3_10_11])) for n in ("PI", "OCC")}
    over_ok = n_less + n_tie == n_rows and n_less > n_rows // 2
    holds = over_ok and rise_similar == n_rows
    settled = {n: sum(getattr(reps[(tb, n, rp, cm)], d).n_unsettled == 0
                      for (tb, d, rp, cm) in TABLE_3_10_11) for n in ("PI", "OCC")}
    fin_err = {n: float(np.mean([getattr(reps[(tb, n, rp, cm)], d).abs_final_error
                                 for (tb, d, rp, cm) in TABLE_3_10_11])) for n in ("PI", "OCC")}
    return [ItemResult(
        "table3-10-3-11",
        thesis=f"OCC overshoot < PI in {n_th_less}/16 rows (1.9-3.4° vs 5.6-10.6°), similar "
               "rise (2-3 cycles), OCC settles slower",
        vvtlab=f"OCC overshoot < PI in {n_less}/{n_rows} rows"
               + (f", within the 1 °CA resolution of PI in {n_tie}" if n_tie else "")
               + f"; OCC rise within 0.6-1.6× PI's in {rise_similar}/{n_rows}",
        verdict="holds" if holds else "differs",
        values={**vsteps, "rows": n_rows, "rows OCC overshoot < PI.vvtlab": n_less,
                "rows OCC overshoot < PI.thesis": n_th_less,
                "rows OCC overshoot within 1 °CA of PI": n_tie,
                "rows OCC rise within 0.6-1.6x PI": rise_similar,
                **{f"mean effort rms {n}": e for n, e in eff.items()},
                **{f"rows settled {n}": float(x) for n, x in settled.items()},
                **{f"mean abs final error {n}": e for n, e in fin_err.items()}},
        explanation=(
            "PI (3.36) read as 0.07 + 0.01/s (printed '0.07 + 0.01s', a slip) vs OCC (3.40), "
            "Tustin at 5 ms, on the "
            "virtual dyno, -30 ↔ -10 °CA steps on both phasers (two each way), one cam sample "
            "per engine cycle, motoring (Table 3-10) and combusting (Table 3-11: larger cyclic "
            "cam torque and cycle-to-cycle variation). The command is offset by the null duty "
            "at mid travel (-20 °CA): the PI's 0.01/s integrator would need minutes to find "
            "it. The virtual dyno's PI overshoot is smaller than the thesis's 6-11° (its "
            "phasers are calibrated to the small-signal Table 3-9 and the bench's large-signal "
            "behaviour, not to the dyno's PI runs), so the numbers differ. The thesis's "
            "conclusion has two parts. Lower OCC overshoot (a row where OCC exceeds PI by no "
            "more than the 1 °CA resolution counts as a tie): "
            + ("holds" if over_ok else "does not hold") + f" (OCC lower in {n_less}/{n_rows}"
            + (f", tie in {n_tie}" if n_tie else "") + "). Similar rise time (OCC within "
            f"0.6-1.6× the PI's): {rise_similar}/{n_rows} rows"
            + ("." if rise_similar == n_rows else
               " - with one sample per engine cycle and 1 °CA resolution the virtual phasers "
               "reach ~90 % within 2-3 cycles but then creep, so the 10-90 % rise time of "
               "either controller can jump to ~1 s; the thesis's 'similar rise of 2-3 cycles' "
               "is not reproduced in every row.")
            + " Not part of the verdict: the thesis finds the two control efforts very "
            "similar on the dyno (Fig. 3-32); vvtlab's mean RMS of u - u_final over the step "
            f"windows is PI {eff['PI']:.3f} V, OCC {eff['OCC']:.3f} V. Settling (into ±1 °CA "
            "of the reference and staying there): " + ", ".join(
                f"{n} settled in {settled[n]}/{n_rows} rows (mean |final error| "
                f"{fin_err[n]:.2f} °CA)" for n in ("PI", "OCC"))
            + ("; the PI's 0.01/s integrator has not removed the offset of the mid-travel "
               "null duty within the 4 s steps, so its response stops short of the reference"
               if fin_err["PI"] > 1.0 else "") + "."),
        table=tuple(rows), figures=figs)]

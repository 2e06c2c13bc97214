"""The main job: ``vvtlab demo`` — the whole loop on the built-in virtual bench.

1. Closed-loop multi-rate PRBS experiment on the virtual hydraulic bench
   (1500 rpm, 60 psi): inverse PRBS of order 13, 12 °CA around −14 °CA
   (thesis §3.6.1), P = 0.1 V/° plus the null-duty bias, command at 5 ms,
   cam phase sampled at 4 crank events per engine cycle and quantized to 1 °CA.
2. PRBS q-Markov COVER identification in the controller setup (3.2) with
   q = 60 (Table 3-2); the order is chosen from the data-matrix singular
   values and the closed-loop fit (printed), the open-loop plant follows.
3. Multi-input OCC design on the identified plant with the thesis's (3.33)
   settings: Ȳ = 200, W = I₂, V = 0.01, R = diag(1, 20).
4. Step tests −20 ↔ 0 °CA of the PI baseline (3.28) and the new OCC on the
   same bench, with metrics (Table 3-4 definitions, thesis §3.6.5).
5. A report (Markdown + HTML) with the model, the controller, the metrics
   table and figures.
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
from dataclasses import dataclass
from pathlib import Path

import control
import numpy as np

from vvtlab.design import OCCDesign, occ, thesis_baseline
from vvtlab.experiments._progress import ProgressCallback, null_progress
from vvtlab.experiments._report import markdown_table, write_report
from vvtlab.experiments._tf import tf_text
from vvtlab.identification import (
    Identification,
    OrderSelection,
    dc_gain,
    identify,
)
from vvtlab.io import atomic_write_text, save_model, write_record
from vvtlab.metrics import StepReport, step_metrics
from vvtlab.plants import hydraulic_bench_model, make_plant
from vvtlab.signals import inverse_prbs, square_wave, time_grid
from vvtlab.simulation import SimulationResult, simulate

__all__ = ["DemoResult", "run_demo"]

DT = 0.005
PRBS_ORDER = 13
PRBS_AMPLITUDE = 12.0  # °CA (thesis §3.6.1)
PRBS_CENTER = -14.0  # °CA (thesis §3.6.1)
P_GAIN = 0.1  # V/° (thesis §3.6.1)
MARKOV = 60  # Table 3-2, 1500 rpm
MAX_ORDER = 6
STEP_LOW, STEP_HIGH, STEP_PERIOD, STEP_DURATION = -20.0, 0.0, 4.0, 10.0


@dataclass(frozen=True)
class DemoResult:
    """What :func:`run_demo` produced.

    Attributes
    ----------
    out_dir, report, html : Path
        Output folder and the report files.
    identification : Identification
        The identified model (``.continuous`` is the design plant).
    order : int
        Model order chosen.
    order_fits : dict of int to float
        Closed-loop fit % of the recorded cam phase for each candidate order.
    design : OCCDesign
        The OCC design.
    metrics : dict of str to StepReport
        Step metrics of the PI baseline and of the OCC controller.
    occ_beats_pi : bool
        OCC's mean overshoot is below PI's with a mean rise time within 25 %
        (False if a step of either never reached 90 %).
    seconds : float
        Wall time of the run.
    files : tuple of Path
        Every file written.
    """

    out_dir: Path
    report: Path
    html: Path
    identification: Identification
    order: int
    order_fits: dict[int, float]
    design: OCCDesign
    metrics: dict[str, StepReport]
    occ_beats_pi: bool
    seconds: float
    files: tuple[Path, ...]


#: The step-metric definitions, as the report states them (thesis §3.6.5, Table 3-4).
_METRIC_DEFINITIONS = (
    "Metrics (thesis §3.6.5, Table 3-4), all against the reference level: overshoot = ° "
    "beyond the reference; 10–90 % rise time between the interpolated crossings; settling "
    "into ±1 °CA of the reference and staying there (\"not settled\" otherwise); final error "
    "= response − reference, mean over the last 0.25 s of each step; steady oscillation = "
    "peak-to-peak of the phase over those 0.25 s; effort = RMS of u − u_final and peak |u| "
    "over the step; command chatter = peak-to-peak and RMS of u − u_final over the last "
    "0.25 s of each step.")


def _num(x: float | None, fmt: str, missing: str = "n/a") -> str:
    return missing if x is None else format(x, fmt)


def _metrics_tables(metrics: dict[str, StepReport]) -> list[str]:
    """Summary (per controller and direction) and per-step tables, units in every header."""
    summary = [[name, sm.direction, str(sm.count), _num(sm.overshoot, ".2f"),
                _num(sm.rise_time, ".3f"),
                _num(sm.settling_time, ".3f", f"not settled ({sm.n_unsettled})"),
                _num(sm.abs_final_error, ".2f"), _num(sm.effort_rms, ".3f"),
                _num(sm.command_ptp, ".2f"), _num(sm.command_rms, ".3f")]
               for name, rep in metrics.items() for sm in (rep.advance, rep.retard)]
    rows = [[name, s.direction, f"{s.t_start:.2f}", f"{s.overshoot:.2f}",
             _num(s.rise_time, ".3f", "not reached"),
             _num(s.settling_time, ".3f", "not settled"), _num(s.final_error, "+.2f"),
             f"{s.steady_oscillation:.1f}", _num(s.effort_rms, ".3f"),
             _num(s.peak_command, ".2f"), _num(s.command_ptp, ".2f"),
             _num(s.command_rms, ".3f")]
            for name, rep in metrics.items() for s in rep.steps]
    return [markdown_table(["controller", "direction", "steps", "mean overshoot (°CA)",
                            "mean rise (s)", "mean settling (s)", "mean |final error| (°CA)",
                            "mean effort RMS (V)", "mean chatter p-p (V)",
                            "mean chatter RMS (V)"], summary), "",
            markdown_table(["controller", "direction", "t (s)", "overshoot (°CA)", "rise (s)",
                            "settling (s)", "final error (°CA)", "steady osc. (°CA)",
                            "effort RMS (V)", "peak |u| (V)", "chatter p-p (V)",
                            "chatter RMS (V)"], rows)]


def _beats(occ_rep: StepReport, pi_rep: StepReport) -> bool:
    """OCC's mean overshoot below PI's with a mean rise time within 25 % of PI's."""
    def mean(rep: StepReport, attr: str) -> float | None:
        vals = [getattr(s, attr) for s in rep.steps]
        return None if any(v is None for v in vals) else float(np.mean(vals))

    os_o, os_p = mean(occ_rep, "overshoot"), mean(pi_rep, "overshoot")
    tr_o, tr_p = mean(occ_rep, "rise_time"), mean(pi_rep, "rise_time")
    if None in (os_o, os_p, tr_o, tr_p):
        return False
    return bool(os_o < os_p and tr_o <= 1.25 * tr_p)  # type: ignore[operator]


def run_demo(out_dir: str | os.PathLike[str], *, rpm: float = 1500.0, oil_psi: float = 60.0,
             seed: int = 0, figures: bool = True,
             progress: ProgressCallback = null_progress) -> DemoResult:
    """Run the main job on the virtual hydraulic bench and write a report.

    Parameters
    ----------
    out_dir : path-like
        Output folder (created if needed): ``report.md``, ``report.html``,
        ``experiment.npz`` (the PRBS record), ``model.json`` (identified
        plant), ``controller.json`` (OCC, e → u), ``metrics.json``,
        ``figures/*.png``.
    rpm, oil_psi : float
        Bench operating point (engine speed, rpm; oil pressure, psi).
    seed : int
        Seed of the bench's disturbances and noise.
    figures : bool
        Draw the PNG figures.
    progress : callable
        ``progress(step, total, message)``.

    Returns
    -------
    DemoResult
    """
    start = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if figures:
        (out / "figures").mkdir(exist_ok=True)
    total = 6
    files: list[Path] = []

    # 1. closed-loop PRBS experiment ------------------------------------------------
    m = 2**PRBS_ORDER - 1
    periods = 3  # 1 transient period + 4 m-periods: every residue seen at p = 4 (thesis §3.2)
    progress(1, total, f"PRBS experiment: inverse PRBS n={PRBS_ORDER}, ±{PRBS_AMPLITUDE:g}° "
                       f"around {PRBS_CENTER:g}°, P = {P_GAIN} V/°, {periods * 2 * m * DT:.0f} s "
                       f"at {rpm:g} rpm / {oil_psi:g} psi")
    bench = make_plant("hydraulic-bench", rpm=rpm, oil_psi=oil_psi)
    r = inverse_prbs(PRBS_ORDER, amplitude=PRBS_AMPLITUDE, periods=periods, offset=PRBS_CENTER)
    null = float(bench.null_duty(PRBS_CENTER))
    exp = simulate(bench, P_GAIN, r, duration=r.size * DT, dt=DT, rpm=rpm,
                   bias=null, initial_phase=PRBS_CENTER, rng=seed)
    record = exp.to_record()
    files.append(write_record(out / "experiment.npz", record))
    phase = record.events["phase"]

    # 2. identification -------------------------------------------------------------
    progress(2, total, f"q-Markov COVER identification (controller setup, q = {MARKOV})")
    # order=None: identification's rule (the same as `vvtlab identify --order auto`):
    # candidates 1..MAX_ORDER scored by the fit of the recorded phase, only stable models
    # with the data's DC sign; the singular-value-gap order if it fits within 2 fit-% of
    # the best, else the smallest such order
    ident = identify(record["r"], phase.values, output_times=phase.times, dt=DT,
                     markov=MARKOV, order=None, setup="controller", controller=P_GAIN,
                     prbs_order=PRBS_ORDER, feedthrough=False,
                     order_selection=OrderSelection(max_order=MAX_ORDER))
    first = ident
    assert ident.order_choice is not None
    order = ident.order
    fits = {sc.order: sc.fit for sc in ident.order_choice.scores}
    if ident.continuous is None:
        raise ValueError("demo: the identified model has no continuous-time equivalent: "
                         + "; ".join(ident.notes))
    plant = ident.continuous
    truth = hydraulic_bench_model(rpm, oil_psi)
    files.append(save_model(out / "model.json", plant, metadata={
        "created_by": "vvtlab demo", "setup": "controller", "controller": f"P:{P_GAIN}",
        "markov": MARKOV, "order": order, "prbs_order": PRBS_ORDER, "feedthrough": False,
        "rpm": rpm, "oil_psi": oil_psi,
        "units": {"inputs": ["V"], "outputs": ["degCA"]}}))

    # 3. OCC design -----------------------------------------------------------------
    progress(3, total, "multi-input OCC design (Ȳ = 200, W = I, V = 0.01, R = diag(1, 20))")
    m0 = float(np.abs(first.estimate.markov[0]).max())
    design = occ(plant, ybar=200.0, W=np.eye(2), V=0.01, R=np.diag([1.0, 20.0]),
                 integrator="multi-input")
    files.append(save_model(out / "controller.json", design.controller, metadata={
        "created_by": "vvtlab demo", "design": "OCC multi-input", "ybar": 200.0,
        "sign": "e = r - y -> u",
        "units": {"inputs": ["degCA"], "outputs": ["V"]}}))

    # 4. step tests ------------------------------------------------------------------
    progress(4, total, "step tests −20 ↔ 0 °CA: PI (3.28) vs OCC on the bench")
    t = time_grid(STEP_DURATION, DT)
    ref = square_wave(t, STEP_LOW, STEP_HIGH, STEP_PERIOD)
    runs: dict[str, SimulationResult] = {}
    metrics: dict[str, StepReport] = {}
    for name, K in (("PI (3.28)", thesis_baseline("3.28")), ("OCC (vvtlab)", design.controller)):
        b = make_plant("hydraulic-bench", rpm=rpm, oil_psi=oil_psi)
        run = simulate(b, K, ref, duration=STEP_DURATION, dt=DT, rpm=rpm,
                       bias=float(b.null_duty(STEP_LOW)),
                       initial_phase=STEP_LOW, rng=seed + 1)
        runs[name] = run
        metrics[name] = step_metrics(run.time, run.measured, run.reference, u=run.command)
    occ_beats_pi = _beats(metrics["OCC (vvtlab)"], metrics["PI (3.28)"])

    # 5. figures ------------------------------------------------------------------------
    progress(5, total, "figures")
    figs: dict[str, str] = {}
    if figures:
        from vvtlab.plotting import plot_bode_comparison, plot_runs, plot_singular_values

        figs["sv"] = "figures/singular_values.png"
        plot_singular_values(ident.singular_values, chosen=order,
                             suggested=ident.suggested_order, path=out / figs["sv"],
                             title="Data-matrix singular values (order selection, Fig. 3-13)")
        figs["bode"] = "figures/bode.png"
        plot_bode_comparison({"identified (vvtlab)": plant,
                              f"bench small-signal model ({rpm:g} rpm, {oil_psi:g} psi)": truth},
                             f_min=0.05, f_max=50.0, path=out / figs["bode"],
                             title="Open-loop plant: identified vs bench")
        figs["steps"] = "figures/steps.png"
        plot_runs(runs, path=out / figs["steps"], effort=True,
                  title="Step tests on the virtual bench: PI (3.28) vs OCC")
        files += [out / f for f in figs.values()]

    # 6. report -----------------------------------------------------------------------
    progress(6, total, "report")
    seconds = time.perf_counter() - start
    dc_id, dc_true = float(np.real(dc_gain(plant)).ravel()[0]), \
        float(np.real(dc_gain(truth)).ravel()[0])
    sv = ident.singular_values
    lines = [
        "# vvtlab demo: identify, design and test on the virtual hydraulic bench", "",
        f"Operating point {rpm:g} rpm, {oil_psi:g} psi; controller tick {DT * 1e3:g} ms; cam "
        f"phase sampled at 4 crank events per cycle ({120 / (rpm * 4) * 1e3:g} ms), quantized "
        f"to 1 °CA. Run time {seconds:.1f} s.", "",
        "## 1. Closed-loop PRBS experiment", "",
        f"Inverse PRBS of order {PRBS_ORDER} (period {2 * m} samples = {2 * m * DT:.2f} s), "
        f"amplitude {PRBS_AMPLITUDE:g} °CA around {PRBS_CENTER:g} °CA, proportional controller "
        f"{P_GAIN} V/° plus the null-duty bias {null:.3f} V (thesis §3.6.1). {periods} periods "
        f"({r.size * DT:.1f} s): the first is discarded as transient; with one cam sample every "
        "4 ticks the remaining 4·m samples visit every residue of the PRBS period (thesis "
        "§3.2, multi-rate PRBS q-Markov COVER). "
        f"{len(phase)} cam samples; command range {exp.command.min():.2f}–"
        f"{exp.command.max():.2f} V.", "",
        "## 2. Identification", "",
        f"PRBS q-Markov COVER, controller setup G = Ĥ1 (I − Ĥ1)⁻¹ K⁻¹ (3.2), q = {MARKOV} "
        "Markov parameters at the 5 ms input rate.", "",
        "Largest data-matrix singular values: "
        + ", ".join(f"{x:.3g}" for x in sv[:8]) + f". Largest gap after order "
        f"{ident.suggested_order}.", "",
        markdown_table(["order", "fit of the recorded phase, %", "stable", "DC gain, °/V"],
                       [[sc.order, f"{sc.fit:.2f}", "yes" if sc.stable else "no",
                         f"{sc.dc:.3g}"] for sc in ident.order_choice.scores]), "",
        f"**Order chosen: {order}** — {ident.order_choice.reason}.", "",
        f"Identified open-loop plant (continuous, °CA/V): `{tf_text(plant)}`", "",
        f"Bench small-signal model at this operating point: `{tf_text(truth)}`", "",
        markdown_table(["", "identified", "bench model"],
                       [["DC gain, °/V", f"{dc_id:.2f}", f"{dc_true:.2f}"],
                        ["poles", ", ".join(f"{p:.3g}" for p in control.poles(plant)),
                         ", ".join(f"{p:.3g}" for p in control.poles(truth))]]), "",
        "The bench is nonlinear (rate-limited, hysteretic, cam-torque disturbed, quantized); "
        "its small-signal model is the reference, not an exact truth.", "",
    ]
    if figures:
        lines += [f"![singular values]({figs['sv']})", "", f"![bode]({figs['bode']})", ""]
    lines += [
        "## 3. OCC design", "",
        "Multi-input OCC (thesis §3.6.3, eq. 3.33 settings): output-variance bound Ȳ = 200, "
        "W = I₂, V = 0.01, R = diag(1, 20); the loop controller is K1 + K2/s. OCC's plant "
        "(3.13) is strictly proper: the closed loop cannot answer within the tick it is "
        "excited, so identification was told `feedthrough=False` (the estimated M₀, "
        f"|M₀| = {m0:.2g}, is noise and was set to 0).", "",
        markdown_table(["", "value"], [
            ["converged", str(design.converged)], ["iterations", str(design.iterations)],
            ["output weight q*", f"{float(np.ravel(design.Q)[0]):.5g}"],
            ["output variance Y", f"{float(np.ravel(design.Y)[0]):.5g}"],
            ["control cost trace(RU)", f"{design.cost:.5g}"]]), "",
        f"Controller (e → u, V/°): `{tf_text(design.controller)}`", "",
        "## 4. Step tests: PI (3.28) vs OCC", "",
        f"Square wave {STEP_LOW:g} ↔ {STEP_HIGH:g} °CA, period {STEP_PERIOD:g} s, on a fresh "
        "bench at the same operating point; metrics on the measured (held, quantized) cam "
        "phase. " + _METRIC_DEFINITIONS, "",
        *_metrics_tables(metrics), "",
        f"**OCC overshoot below PI's at similar rise time: {'yes' if occ_beats_pi else 'no'}.**",
        "",
    ]
    if figures:
        lines += [f"![steps]({figs['steps']})", ""]
    lines += ["## Files", "",
              "- `experiment.npz` — the PRBS experiment record (`vvtlab.read_record`)",
              "- `model.json` — the identified plant (`vvtlab.load_model`)",
              "- `controller.json` — the OCC controller; export it for an ECU with "
              "`vvtlab export controller.json --dt 0.005 --method tustin --lang c -o k.c`",
              "- `metrics.json` — the step metrics", ""]
    metrics_json = {name: {"steps": [dataclasses.asdict(s) for s in rep.steps],
                           "advance": dataclasses.asdict(rep.advance),
                           "retard": dataclasses.asdict(rep.retard)}
                    for name, rep in metrics.items()}
    mpath = out / "metrics.json"
    atomic_write_text(mpath, json.dumps(metrics_json, indent=1) + "\n")
    report, html = write_report(out, "\n".join(lines), title="vvtlab demo")
    files += [mpath, report, html]
    return DemoResult(out_dir=out, report=report, html=html, identification=ident, order=order,
                      order_fits=fits, design=design, metrics=metrics,
                      occ_beats_pi=occ_beats_pi, seconds=time.perf_counter() - start,
                      files=tuple(files))

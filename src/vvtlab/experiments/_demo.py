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
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from vvtlab.design import OCCDesign, occ, thesis_baseline
from vvtlab.experiments._progress import ProgressCallback, null_progress
from vvtlab.experiments._report import markdown_table, write_report
from vvtlab.experiments._tf import tf_text
from vvtlab.identification import (
    Identification,
    MarkovOptions,
    OrderSelection,
    PrbsOptions,
    dc_gain,
    identify,
)
from vvtlab.io import Record, atomic_write_text, save_model, write_record
from vvtlab.metrics import StepReport, step_metrics
from vvtlab.plants import hydraulic_bench_model, make_plant
from vvtlab.signals import inverse_prbs, square_wave, time_grid
from vvtlab.simulation import SimulationResult, simulate

__all__ = [
    "DemoExperiment",
    "DemoResult",
    "DemoStepTests",
    "demo_design",
    "demo_experiment",
    "demo_identify",
    "demo_step_tests",
    "demo_verdict",
    "run_demo",
    "write_demo_report",
]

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
    verdict : str
        The report's one-line verdict, :func:`demo_verdict` of ``metrics``:
        rise, settling, overshoot and command chatter of OCC against PI.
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
    verdict: str
    seconds: float
    files: tuple[Path, ...]


@dataclass(frozen=True)
class DemoExperiment:
    """The closed-loop PRBS experiment of :func:`demo_experiment`.

    Attributes
    ----------
    record : Record
        What the bench logged (``r``, ``u``, ..., the event channel ``phase``).
    simulation : SimulationResult
        The bench run itself.
    reference : ndarray
        The inverse PRBS around ``PRBS_CENTER`` (°CA).
    null_duty : float
        The bias added to the P controller's command (V).
    periods : int
        PRBS periods run (the first is discarded as transient).
    rpm, oil_psi : float
        The bench's operating point.
    seed : int
        Seed of the bench's disturbances and noise.
    """

    record: Record
    simulation: SimulationResult
    reference: NDArray[np.float64]
    null_duty: float
    periods: int
    rpm: float
    oil_psi: float
    seed: int


@dataclass(frozen=True)
class DemoStepTests:
    """The step tests of :func:`demo_step_tests`: one bench run and its metrics per controller.

    Attributes
    ----------
    runs : dict of str to SimulationResult
    metrics : dict of str to StepReport
    occ_beats_pi : bool
        See :attr:`DemoResult.occ_beats_pi`.
    """

    runs: dict[str, SimulationResult]
    metrics: dict[str, StepReport]
    occ_beats_pi: bool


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


PI_NAME, OCC_NAME = "PI (3.28)", "OCC (vvtlab)"


def _versus(occ: float | None, base: float | None, fmt: str, words: tuple[str, str],
            missing: str) -> tuple[str, str]:
    """``"occ/base"`` as printed and the word for how OCC compares, judged on the printed
    numbers (so the word never contradicts them)."""
    a = missing if occ is None else format(occ, fmt)
    b = missing if base is None else format(base, fmt)
    if occ is None or base is None:
        return f"{a}/{b}", ""
    x, y = float(a), float(b)
    return f"{a}/{b}", "same" if x == y else words[0] if x < y else words[1]


def _chatter(occ: float | None, base: float | None) -> tuple[str, str]:
    text, word = _versus(occ, base, ".2f", ("less", "more"), "n/a")
    if not word or word == "same" or occ is None or base is None:
        return text, word
    lo, hi = sorted((float(format(occ, ".2f")), float(format(base, ".2f"))))
    return text, (f"{hi / lo:.1f}× {word}" if lo > 0 else word)


def demo_verdict(metrics: Mapping[str, StepReport], *, controller: str = OCC_NAME,
                 baseline: str = PI_NAME, command_unit: str = "V") -> str:
    """The demo's one-line verdict: OCC against the baseline, per step direction, as measured.

    For each direction with steps: the mean rise time, settling time,
    overshoot and command chatter (peak-to-peak over the final window) of
    OCC / the baseline (thesis §3.6.5, Table 3-4 definitions,
    :func:`vvtlab.metrics.step_metrics`), each with the word saying which way
    OCC differs (``faster``/``slower``, ``earlier``/``later``,
    ``lower``/``higher``, ``N× more``/``N× less``; ``same`` when equal as
    printed).  A mean that does not exist (a step never reached 90 % or
    never settled) is said so, never replaced by a number.

    Parameters
    ----------
    metrics : mapping of str to StepReport
        :attr:`DemoResult.metrics` (or :attr:`DemoStepTests.metrics`).
    controller, baseline : str
        Keys of OCC and of the baseline in ``metrics``.
    command_unit : str
        Unit of the command, for the chatter.

    Returns
    -------
    str

    Examples
    --------
    >>> import numpy as np
    >>> from vvtlab.metrics import step_metrics
    >>> t = np.arange(0, 4, 0.005)
    >>> r = np.where(t >= 1.0, 10.0, 0.0)
    >>> e = np.where(t >= 1.0, np.exp(-(t - 1.0) / 0.1), 1.0)
    >>> slow = step_metrics(t, 10 * (1 - e), r, u=0.01 * np.sin(90 * t))
    >>> fast = step_metrics(t, 10 * (1 - e ** 2) + 0.5 * (t > 1.2), r, u=0 * t)
    >>> demo_verdict({"OCC": slow, "PI": fast}, controller="OCC", baseline="PI")
    'OCC vs PI: advance: rise 0.22/0.11 s (slower), settling 0.24/0.12 s (later), \
overshoot 0.0/0.5 °CA (lower), chatter 0.02/0.00 V p-p (more)'
    """
    parts = []
    for direction in ("advance", "retard"):
        o = getattr(metrics[controller], direction)
        b = getattr(metrics[baseline], direction)
        if not (o.count or b.count):
            continue
        fields = [("rise", *_versus(o.rise_time, b.rise_time, ".2f", ("faster", "slower"),
                                    "not reached"), "s"),
                  ("settling", *_versus(o.settling_time, b.settling_time, ".2f",
                                        ("earlier", "later"), "not settled"), "s"),
                  ("overshoot", *_versus(o.overshoot, b.overshoot, ".1f",
                                         ("lower", "higher"), "n/a"), "°CA"),
                  ("chatter", *_chatter(o.command_ptp, b.command_ptp),
                   f"{command_unit} p-p")]
        parts.append(f"{direction}: " + ", ".join(
            f"{name} {text} {unit}" + (f" ({word})" if word else "")
            for name, text, word, unit in fields))
    return f"{controller} vs {baseline}: " + "; ".join(parts)
PRBS_PERIODS = 3  # 1 transient period + 4 m-periods: every residue seen at p = 4 (§3.2)


def demo_experiment(*, rpm: float = 1500.0, oil_psi: float = 60.0,
                    seed: int = 0) -> DemoExperiment:
    """Stage 1: the closed-loop PRBS experiment on the virtual hydraulic bench.

    Inverse PRBS of order ``PRBS_ORDER``, ``±PRBS_AMPLITUDE`` °CA around
    ``PRBS_CENTER`` (thesis §3.6.1), P = ``P_GAIN`` V/° plus the null-duty
    bias, ``rng=seed``.

    Examples
    --------
    >>> exp = demo_experiment()
    >>> exp.record.dt, "phase" in exp.record.events
    (0.005, True)
    """
    bench = make_plant("hydraulic-bench", rpm=rpm, oil_psi=oil_psi)
    periods = PRBS_PERIODS
    r = inverse_prbs(PRBS_ORDER, amplitude=PRBS_AMPLITUDE, periods=periods, offset=PRBS_CENTER)
    null = float(bench.null_duty(PRBS_CENTER))
    exp = simulate(bench, P_GAIN, r, duration=r.size * DT, dt=DT, rpm=rpm,
                   bias=null, initial_phase=PRBS_CENTER, rng=seed)
    return DemoExperiment(record=exp.to_record(), simulation=exp, reference=r,
                          null_duty=null, periods=periods, rpm=rpm, oil_psi=oil_psi,
                          seed=seed)


def demo_identify(experiment: DemoExperiment | Record, *, q: int = MARKOV,
                  order: int | None = None, max_order: int = MAX_ORDER,
                  p_gain: float = P_GAIN, prbs_order: int = PRBS_ORDER) -> Identification:
    """Stage 2: q-Markov COVER identification in the controller setup (3.2).

    ``experiment`` is stage 1's result or any record of the same experiment (the
    command ``r``, the event channel ``phase``): the sweep's points run this stage on
    their own experiments.  ``order=None``: identification's rule (the same as
    ``vvtlab identify --order auto``): candidates 1..``max_order`` scored by the fit
    of the recorded phase, only stable models with the data's DC sign; the
    singular-value-gap order if it fits within 2 fit-% of the best, else the
    smallest such order.  ``MarkovOptions(feedthrough=False)``: OCC's plant is strictly
    proper.

    Raises
    ------
    ValueError
        When the identified model has no continuous-time equivalent (the design plant).
    """
    record = experiment.record if isinstance(experiment, DemoExperiment) else experiment
    # thesis §3.6.1's protocol: the first period is discarded (the estimator's default
    # skips only the measured linear transient; on the hydraulic bench the hysteresis and
    # dead band settle over the first period below the noise: with it the identified DC
    # comes out 1-5 % lower, demo seeds 0-5, issue 22)
    whole = record.n_samples // (2 * (2 ** prbs_order - 1))
    ident = identify(record, input="r", output="phase", q=q, order=order,
                     setup="controller", controller=p_gain,
                     options=(PrbsOptions(prbs_order=prbs_order,
                                          discard_periods=1 if whole >= 2 else None),
                              MarkovOptions(feedthrough=False),
                              OrderSelection(max_order=max_order)))
    if ident.continuous is None:
        raise ValueError("demo_identify: the identified model has no continuous-time equivalent: "
                         + "; ".join(ident.notes))
    return ident


def demo_design(plant: control.StateSpace, *, ybar: float = 200.0, W: ArrayLike | None = None,
                V: float = 0.01, R: ArrayLike | None = None) -> OCCDesign:
    """Stage 3: multi-input OCC, by default with the thesis's (3.33) settings.

    Ȳ = 200, W = I₂, V = 0.01, R = diag(1, 20), integral input (3.33); the sweep's
    points pass their own.
    """
    return occ(plant, ybar=ybar, W=np.eye(2) if W is None else W, V=V,
               R=np.diag([1.0, 20.0]) if R is None else R, integrator="multi-input")


def demo_step_tests(controller: object, *, rpm: float = 1500.0, oil_psi: float = 60.0,
                    seed: int = 0) -> DemoStepTests:
    """Stage 4: square-wave steps ``STEP_LOW`` ↔ ``STEP_HIGH`` °CA, PI (3.28) vs ``controller``.

    Each controller runs on a fresh bench at the operating point (``rng=seed + 1``,
    the null-duty bias of ``STEP_LOW``); metrics by :func:`vvtlab.metrics.step_metrics`.
    """
    t = time_grid(STEP_DURATION, DT)
    ref = square_wave(t, STEP_LOW, STEP_HIGH, STEP_PERIOD)
    runs: dict[str, SimulationResult] = {}
    metrics: dict[str, StepReport] = {}
    for name, K in ((PI_NAME, thesis_baseline("3.28")), (OCC_NAME, controller)):
        b = make_plant("hydraulic-bench", rpm=rpm, oil_psi=oil_psi)
        run = simulate(b, K, ref, duration=STEP_DURATION, dt=DT, rpm=rpm,
                       bias=float(b.null_duty(STEP_LOW)),
                       initial_phase=STEP_LOW, rng=seed + 1)
        runs[name] = run
        metrics[name] = step_metrics(run.time, run.measured, run.reference, u=run.command)
    return DemoStepTests(runs=runs, metrics=metrics,
                         occ_beats_pi=_beats(metrics[OCC_NAME], metrics[PI_NAME]))


def _demo_figures(out: Path, ident: Identification, truth: control.StateSpace,
                  steps: DemoStepTests, experiment: DemoExperiment) -> dict[str, str]:
    """The three PNG figures under ``out/figures``; their paths relative to ``out``."""
    from vvtlab.plotting import plot_bode_comparison, plot_runs, plot_singular_values

    figs = {"sv": "figures/singular_values.png", "bode": "figures/bode.png",
            "steps": "figures/steps.png"}
    plot_singular_values(ident.singular_values, chosen=ident.order,
                         suggested=ident.suggested_order, path=out / figs["sv"],
                         title="Data-matrix singular values (order selection, Fig. 3-13)")
    op = f"{experiment.rpm:g} rpm, {experiment.oil_psi:g} psi"
    plot_bode_comparison({"identified (vvtlab)": ident.continuous,
                          f"bench small-signal model ({op})": truth},
                         f_min=0.05, f_max=50.0, path=out / figs["bode"],
                         title="Open-loop plant: identified vs bench")
    plot_runs(steps.runs, path=out / figs["steps"], effort=True,
              title="Step tests on the virtual bench: PI (3.28) vs OCC")
    return figs


def _experiment_lines(exp: DemoExperiment, seconds: float) -> list[str]:
    m = 2**PRBS_ORDER - 1
    rpm, r, phase = exp.rpm, exp.reference, exp.record.events["phase"]
    return [
        "# vvtlab demo: identify, design and test on the virtual hydraulic bench", "",
        f"Operating point {rpm:g} rpm, {exp.oil_psi:g} psi; controller tick {DT * 1e3:g} ms; "
        f"cam phase sampled at 4 crank events per cycle ({120 / (rpm * 4) * 1e3:g} ms), "
        f"quantized to 1 °CA. Run time {seconds:.1f} s.", "",
        "## 1. Closed-loop PRBS experiment", "",
        f"Inverse PRBS of order {PRBS_ORDER} (period {2 * m} samples = {2 * m * DT:.2f} s), "
        f"amplitude {PRBS_AMPLITUDE:g} °CA around {PRBS_CENTER:g} °CA, proportional controller "
        f"{P_GAIN} V/° plus the null-duty bias {exp.null_duty:.3f} V (thesis §3.6.1). "
        f"{exp.periods} periods ({r.size * DT:.1f} s): the first is discarded as transient; "
        "with one cam sample every 4 ticks the remaining 4·m samples visit every residue of "
        "the PRBS period (thesis §3.2, multi-rate PRBS q-Markov COVER). "
        f"{len(phase)} cam samples; command range {exp.simulation.command.min():.2f}–"
        f"{exp.simulation.command.max():.2f} V.", ""]


def _evidence_lines(ident: Identification) -> list[str]:
    """The record's own validation, the band and the trust verdict (issue 21)."""
    out = []
    if ident.validation is not None:
        out += [f"Validation on the record ({ident.validation.kind}): "
                f"{ident.validation.reading}.", ""]
    if ident.band is not None:
        b = ident.band
        out += [f"Uncertainty band of |G|: {b.source}, ±{b.factor:.2g} standard errors; "
                f"crossover {b.crossover:.3g} Hz.", ""]
    if ident.trust is not None:
        out += [f"**Trust: {'trusted' if ident.trust.trusted else 'NOT trusted'}** — "
                + ("; ".join(ident.trust.reasons) if ident.trust.reasons else
                   "; ".join(ident.trust.checks)) + ".", ""]
    return out


def _identification_lines(ident: Identification, truth: control.StateSpace) -> list[str]:
    plant = ident.continuous
    assert plant is not None and ident.order_choice is not None
    dc_id = float(np.real(dc_gain(plant)).ravel()[0])
    dc_true = float(np.real(dc_gain(truth)).ravel()[0])
    sv = ident.singular_values
    return [
        "## 2. Identification", "",
        f"PRBS q-Markov COVER, controller setup G = Ĥ1 (I − Ĥ1)⁻¹ K⁻¹ (3.2), q = {MARKOV} "
        "Markov parameters at the 5 ms input rate.", "",
        "Largest data-matrix singular values: "
        + ", ".join(f"{x:.3g}" for x in sv[:8]) + f". Largest gap after order "
        f"{ident.suggested_order}.", "",
        markdown_table(["order", "fit of the recorded phase, %", "stable", "DC gain, °/V"],
                       [[sc.order, f"{sc.fit:.2f}", "yes" if sc.stable else "no",
                         f"{sc.dc:.3g}"] for sc in ident.order_choice.scores]), "",
        f"**Order chosen: {ident.order}** — {ident.order_choice.reason}.", "",
        *_evidence_lines(ident),
        f"Identified open-loop plant (continuous, °CA/V): `{tf_text(plant)}`", "",
        f"Bench small-signal model at this operating point: `{tf_text(truth)}`", "",
        markdown_table(["", "identified", "bench model"],
                       [["DC gain, °/V", f"{dc_id:.2f}", f"{dc_true:.2f}"],
                        ["poles", ", ".join(f"{p:.3g}" for p in control.poles(plant)),
                         ", ".join(f"{p:.3g}" for p in control.poles(truth))]]), "",
        "The bench is nonlinear (rate-limited, hysteretic, cam-torque disturbed, quantized); "
        "its small-signal model is the reference, not an exact truth.", ""]


def _design_and_step_lines(ident: Identification, design: OCCDesign,
                           steps: DemoStepTests) -> list[str]:
    m0 = float(np.abs(ident.estimate.markov[0]).max())
    return [
        "## 3. OCC design", "",
        "Multi-input OCC (thesis §3.6.3, eq. 3.33 settings): output-variance bound Ȳ = 200, "
        "W = I₂, V = 0.01, R = diag(1, 20); the loop controller is K1 + K2/s. OCC's plant "
        "(3.13) is strictly proper: the closed loop cannot answer within the tick it is "
        "excited, so identification was told `MarkovOptions(feedthrough=False)` (the "
        "estimated M₀, "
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
        *_metrics_tables(steps.metrics), "",
        f"**{demo_verdict(steps.metrics)}.**", ""]


_FILES_SECTION = [
    "## Files", "",
    "- `experiment.npz` — the PRBS experiment record (`vvtlab.read_record`)",
    "- `model.json` — the identified plant (`vvtlab.load_model`)",
    "- `controller.json` — the OCC controller; export it for an ECU with "
    "`vvtlab export controller.json --dt 0.005 --method tustin --lang c -o k.c`",
    "- `metrics.json` — the step metrics", ""]


def write_demo_report(out_dir: str | os.PathLike[str], experiment: DemoExperiment,
                      ident: Identification, design: OCCDesign, steps: DemoStepTests, *,
                      figures: dict[str, str] | None = None,
                      seconds: float = 0.0) -> tuple[Path, Path, Path]:
    """Stage 5: ``metrics.json``, ``report.md`` and ``report.html`` in ``out_dir``.

    ``figures`` maps ``"sv"``, ``"bode"``, ``"steps"`` to figure paths relative to
    ``out_dir`` (linked from the report when given); ``seconds`` is the run time
    the report states.  Returns the paths (report, html, metrics).
    """
    out = Path(out_dir)
    truth = hydraulic_bench_model(experiment.rpm, experiment.oil_psi)
    lines = [*_experiment_lines(experiment, seconds), *_identification_lines(ident, truth)]
    if figures:
        lines += [f"![singular values]({figures['sv']})", "", f"![bode]({figures['bode']})", ""]
    lines += _design_and_step_lines(ident, design, steps)
    if figures:
        lines += [f"![steps]({figures['steps']})", ""]
    lines += _FILES_SECTION
    metrics_json = {name: {"steps": [dataclasses.asdict(s) for s in rep.steps],
                           "advance": dataclasses.asdict(rep.advance),
                           "retard": dataclasses.asdict(rep.retard)}
                    for name, rep in steps.metrics.items()}
    mpath = out / "metrics.json"
    atomic_write_text(mpath, json.dumps(metrics_json, indent=1) + "\n")
    report, html = write_report(out, "\n".join(lines), title="vvtlab demo")
    return report, html, mpath


def run_demo(out_dir: str | os.PathLike[str], *, rpm: float = 1500.0, oil_psi: float = 60.0,
             seed: int = 0, figures: bool = True,
             progress: ProgressCallback = null_progress) -> DemoResult:
    """Run the main job on the virtual hydraulic bench and write a report.

    A short composition of the stages, each callable on its own:
    :func:`demo_experiment` → :func:`demo_identify` → :func:`demo_design` →
    :func:`demo_step_tests` → :func:`write_demo_report`.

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
    m = 2**PRBS_ORDER - 1
    progress(1, total, f"PRBS experiment: inverse PRBS n={PRBS_ORDER}, ±{PRBS_AMPLITUDE:g}° "
                       f"around {PRBS_CENTER:g}°, P = {P_GAIN} V/°, "
                       f"{PRBS_PERIODS * 2 * m * DT:.0f} s at {rpm:g} rpm / {oil_psi:g} psi")
    experiment = demo_experiment(rpm=rpm, oil_psi=oil_psi, seed=seed)
    files = [write_record(out / "experiment.npz", experiment.record)]
    progress(2, total, f"q-Markov COVER identification (controller setup, q = {MARKOV})")
    ident = demo_identify(experiment)
    plant = ident.continuous
    assert plant is not None and ident.order_choice is not None
    files.append(save_model(out / "model.json", plant, metadata={
        "created_by": "vvtlab demo", "setup": "controller", "controller": f"P:{P_GAIN}",
        "markov": MARKOV, "order": ident.order, "prbs_order": PRBS_ORDER,
        "feedthrough": False, "rpm": rpm, "oil_psi": oil_psi,
        "units": {"inputs": ["V"], "outputs": ["degCA"]}}))
    progress(3, total, "multi-input OCC design (Ȳ = 200, W = I, V = 0.01, R = diag(1, 20))")
    design = demo_design(plant)
    files.append(save_model(out / "controller.json", design.controller, metadata={
        "created_by": "vvtlab demo", "design": "OCC multi-input", "ybar": 200.0,
        "sign": "e = r - y -> u", "units": {"inputs": ["degCA"], "outputs": ["V"]}}))
    progress(4, total, "step tests −20 ↔ 0 °CA: PI (3.28) vs OCC on the bench")
    steps = demo_step_tests(design.controller, rpm=rpm, oil_psi=oil_psi, seed=seed)
    progress(5, total, "figures")
    figs: dict[str, str] = {}
    if figures:
        figs = _demo_figures(out, ident, hydraulic_bench_model(rpm, oil_psi), steps,
                             experiment)
        files += [out / f for f in figs.values()]
    progress(6, total, "report")
    report, html, mpath = write_demo_report(out, experiment, ident, design, steps,
                                            figures=figs, seconds=time.perf_counter() - start)
    files += [mpath, report, html]
    return DemoResult(out_dir=out, report=report, html=html, identification=ident,
                      order=ident.order,
                      order_fits={sc.order: sc.fit for sc in ident.order_choice.scores},
                      design=design, metrics=steps.metrics, occ_beats_pi=steps.occ_beats_pi,
                      verdict=demo_verdict(steps.metrics),
                      seconds=time.perf_counter() - start, files=tuple(files))

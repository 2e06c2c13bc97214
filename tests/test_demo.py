"""``vvtlab demo`` (issues 2 and 6): the whole loop on the virtual bench."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import vvtlab as v
from vvtlab.experiments import demo_verdict, run_demo
from vvtlab.identification import dc_gain
from vvtlab.metrics import step_metrics
from vvtlab.plants import hydraulic_bench_model


@pytest.fixture(scope="module")
def demo(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    return run_demo(tmp_path_factory.mktemp("demo"), figures=False)


def test_demo_pipeline_and_report(demo) -> None:  # type: ignore[no-untyped-def]
    assert 1 <= demo.order <= 6
    assert demo.design.converged
    # the identified plant is close to the bench's small-signal model (SPEC §5: DC within ~15 %)
    dc_id = float(np.real(dc_gain(demo.identification.continuous)).ravel()[0])
    dc_true = float(np.real(dc_gain(hydraulic_bench_model(1500, 60))).ravel()[0])
    assert abs(dc_id / dc_true - 1) < 0.2
    # issue 6: OCC overshoot below PI's at similar rise time
    assert demo.occ_beats_pi
    text = demo.report.read_text()
    # issue 20.8: the report's verdict is the measured comparison, not a yes/no
    assert demo.verdict == demo_verdict(demo.metrics) and f"**{demo.verdict}.**" in text
    assert "similar rise time: yes" not in text
    assert demo.html.read_text().startswith("<!DOCTYPE html>")


def test_demo_files_load_back(demo) -> None:  # type: ignore[no-untyped-def]
    out: Path = demo.out_dir
    g = v.load_model(out / "model.json")
    k = v.load_model(out / "controller.json")
    assert g.dt == 0 and k.dt == 0
    rec = v.read_record(out / "experiment.npz")
    assert "phase" in rec.events and rec.dt == 0.005
    # units everywhere (issue 15): record headers and model files
    assert rec.units["u"] == "V" and rec.units["phase"] == "degCA"
    assert all(rec.units[c] for c in (*rec.fast, *rec.events))
    from vvtlab.io import load_model_metadata

    assert load_model_metadata(out / "model.json")["units"] == {
        "inputs": ["V"], "outputs": ["degCA"]}
    assert load_model_metadata(out / "controller.json")["units"] == {
        "inputs": ["degCA"], "outputs": ["V"]}


def test_demo_reports_the_occ_command_chatter(demo) -> None:  # type: ignore[no-untyped-def]
    """Issue 15: the OCC's steady-state command chatter (≈0.9 V peak to peak on this bench,
    the issue's own measurement) is measured per step and appears in the report."""
    occ_steps = demo.metrics["OCC (vvtlab)"].steps
    assert all(s.command_ptp is not None and s.command_rms is not None for s in occ_steps)
    ptp = [s.command_ptp for s in occ_steps]
    assert 0.3 < min(ptp) and max(ptp) < 2.0           # chatter, not a transient (≤ 5 V)
    pi_ptp = [s.command_ptp for s in demo.metrics["PI (3.28)"].steps]
    assert min(ptp) > max(pi_ptp)                       # OCC chatters more than the PI
    text = demo.report.read_text()
    assert "chatter p-p (V)" in text
    for s in occ_steps:
        assert f"| {s.command_ptp:.2f} | {s.command_rms:.3f} |" in text
    # the metrics refer to the reference: every step settled and its final error is small
    for rep in demo.metrics.values():
        for s in rep.steps:
            assert s.level == s.target and s.settled
            assert abs(s.final_error) <= 1.0


def test_demo_cli_prints_every_file(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                    monkeypatch: pytest.MonkeyPatch,
                                    demo) -> None:  # type: ignore[no-untyped-def]
    import io
    import sys

    from vvtlab.cli._main import main

    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    term = Terminal()  # issue 20.9: the progress bar, on a (pretend) terminal's stderr
    monkeypatch.setattr(sys, "stderr", term)
    assert main(["demo", "-o", str(tmp_path / "d")]) == 0
    out = capsys.readouterr().out
    for name in ("report.md", "report.html", "model.json", "controller.json",
                 "experiment.npz", "metrics.json"):
        assert str(tmp_path / "d" / name) in out
    assert demo.verdict.split(":")[0] in out.splitlines()[-1]  # the verdict, printed last
    bar = term.getvalue()
    assert "vvtlab demo" in bar and "q-Markov COVER identification" in bar and "6/6" in bar
    assert "[1/6]" not in bar  # no second, hand-written display


def test_demo_stages_compose_to_run_demo(demo, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    """run_demo is the composition of its stages: called one by one they give its numbers."""
    import control

    from vvtlab.experiments import (
        demo_design,
        demo_experiment,
        demo_identify,
        demo_step_tests,
        write_demo_report,
    )

    exp = demo_experiment(seed=0)
    assert exp.record.dt == 0.005 and exp.periods == 3
    ident = demo_identify(exp)
    assert ident.order == demo.order
    g, g_demo = ident.continuous, demo.identification.continuous
    np.testing.assert_allclose(np.sort_complex(control.poles(g)),
                               np.sort_complex(control.poles(g_demo)), rtol=1e-12)
    np.testing.assert_allclose(dc_gain(g), dc_gain(g_demo), rtol=1e-12)
    design = demo_design(g)
    assert design.iterations == demo.design.iterations
    assert design.cost == pytest.approx(demo.design.cost, rel=1e-12)
    steps = demo_step_tests(design.controller, seed=0)
    assert steps.occ_beats_pi == demo.occ_beats_pi
    for name, rep in demo.metrics.items():
        assert [s.overshoot for s in steps.metrics[name].steps] == pytest.approx(
            [s.overshoot for s in rep.steps], rel=1e-9)
    report, html, metrics = write_demo_report(tmp_path, exp, ident, design, steps)
    assert {report.name, html.name, metrics.name} == {"report.md", "report.html",
                                                       "metrics.json"}
    text = report.read_text()
    assert f"**{demo_verdict(steps.metrics)}.**" in text
    assert "![steps]" not in text  # no figures given, none linked


def _square_runs() -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(0.0, 8.0, 0.005)
    r = np.where((t // 2.0) % 2 == 1, 0.0, -20.0)  # -20 -> 0 at 2 s, 0 -> -20 at 4 s, ...
    return t, r


def _response(t: np.ndarray, r: np.ndarray, tau: float, ring: float) -> np.ndarray:
    """First order towards each level, plus a decaying overshoot ``ring`` (°CA)."""
    y = np.empty_like(t)
    level, start, y0 = r[0], t[0], r[0]
    for k in range(t.size):
        if r[k] != level:
            y0, level, start = y[k - 1], r[k], t[k]
        s = t[k] - start
        y[k] = level + (y0 - level) * np.exp(-s / tau) \
            + np.sign(level - y0) * ring * np.sin(np.pi * min(s / (4 * tau), 1.0))
    return y


def test_demo_verdict_states_each_quantity_as_measured_per_direction() -> None:
    """Issue 20.8: a case where OCC is worse (slower rise, later settling, more chatter)
    and better (no overshoot); every number is the StepReport's own mean."""
    t, r = _square_runs()
    rng = np.random.default_rng(5)
    occ = step_metrics(t, _response(t, r, 0.3, 0.0), r, u=0.4 * rng.standard_normal(t.size))
    pi = step_metrics(t, _response(t, r, 0.1, 3.0), r, u=0.05 * rng.standard_normal(t.size))
    verdict = demo_verdict({"OCC (vvtlab)": occ, "PI (3.28)": pi})
    assert verdict.startswith("OCC (vvtlab) vs PI (3.28): advance: ") and "; retard: " in verdict
    adv, ret = verdict.split(": ", 1)[1].split("; ")
    for part, o, b in ((adv, occ.advance, pi.advance), (ret, occ.retard, pi.retard)):
        assert o.rise_time > b.rise_time and o.settling_time > b.settling_time
        assert o.overshoot < b.overshoot and o.command_ptp > 2 * b.command_ptp
        ratio = round(o.command_ptp, 2) / round(b.command_ptp, 2)
        assert part == (
            f"{o.direction}: rise {o.rise_time:.2f}/{b.rise_time:.2f} s (slower), "
            f"settling {o.settling_time:.2f}/{b.settling_time:.2f} s (later), "
            f"overshoot {o.overshoot:.1f}/{b.overshoot:.1f} °CA (lower), "
            f"chatter {o.command_ptp:.2f}/{b.command_ptp:.2f} V p-p ({ratio:.1f}× more)")
    # swapped roles: every word turns round
    back = demo_verdict({"OCC (vvtlab)": pi, "PI (3.28)": occ})
    for word in ("(faster)", "(earlier)", "(higher)", "× less)"):
        assert word in back


def test_demo_verdict_says_what_did_not_happen() -> None:
    t, r = _square_runs()
    never = step_metrics(t, np.where(r == 0.0, -15.0, -20.0), r, u=0 * t)  # 25 % of the way
    pi = step_metrics(t, _response(t, r, 0.1, 0.0), r, u=0 * t)
    verdict = demo_verdict({"OCC (vvtlab)": never, "PI (3.28)": pi})
    assert "rise not reached/" in verdict and "settling not settled/" in verdict
    assert "chatter 0.00/0.00 V p-p (same)" in verdict

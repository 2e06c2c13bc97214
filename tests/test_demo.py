"""``vvtlab demo`` (issues 2 and 6): the whole loop on the virtual bench."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import vvtlab as v
from vvtlab.experiments import run_demo
from vvtlab.identification import dc_gain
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
    # issue 6: the report shows OCC overshoot below PI's at similar rise time
    assert demo.occ_beats_pi
    text = demo.report.read_text()
    assert "OCC overshoot below PI's at similar rise time: yes" in text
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
                                    demo) -> None:  # type: ignore[no-untyped-def]
    from vvtlab.cli._main import main

    assert main(["demo", "-o", str(tmp_path / "d"), "--quiet"]) == 0
    out = capsys.readouterr().out
    for name in ("report.md", "report.html", "model.json", "controller.json",
                 "experiment.npz", "metrics.json"):
        assert str(tmp_path / "d" / name) in out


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
    assert "OCC overshoot below PI's at similar rise time: yes" in text
    assert "![steps]" not in text  # no figures given, none linked

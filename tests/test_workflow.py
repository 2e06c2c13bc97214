"""The README's engineer workflow, command by command (issue 6, item 4).

A bench log is simulated on the virtual hydraulic bench (a user brings a real
one), then every CLI step of the README runs on it: identify -> design ->
simulate -> metrics -> export C (compiled with gcc when present).
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import control
import numpy as np
import pytest

import vvtlab as v
from vvtlab.cli import main
from vvtlab.plants import make_plant
from vvtlab.signals import inverse_prbs
from vvtlab.simulation import simulate


@pytest.fixture(scope="module")
def bench_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("workflow")
    bench = make_plant("hydraulic-bench", rpm=1500, oil_psi=60)
    r = inverse_prbs(11, amplitude=12.0, periods=3, offset=-14.0)
    run = simulate(bench, 0.1, r, duration=r.size * 0.005, rpm=1500,
                   bias=float(bench.null_duty(-14.0)),  # type: ignore[attr-defined]
                   initial_phase=-14.0, rng=3)
    path = folder / "bench_log.csv"
    v.write_record(path, run.to_record())
    return path


def test_readme_workflow(bench_log: Path, capsys: pytest.CaptureFixture[str]) -> None:
    d = bench_log.parent
    assert main(["prbs", "--order", "11", "--amplitude", "12", "--offset", "-14",
                 "-o", str(d / "prbs.csv")]) == 0
    assert main(["identify", str(bench_log), "--input", "r", "--output", "phase",
                 "--dt", "0.005", "--markov", "60", "--order", "2", "--setup", "controller",
                 "--controller", "P:0.1", "--prbs-order", "11", "--no-feedthrough",
                 "-o", str(d / "model.json")]) == 0
    g = v.load_model(d / "model.json")
    assert g.dt == 0.005 and g.nstates >= 1
    assert main(["design", "occ", str(d / "model.json"), "--ybar", "200", "--w", "1",
                 "--v", "0.01", "--r", "1,20", "--integrator", "multi-input", "--continuous",
                 "-o", str(d / "K.json")]) == 0
    meta = json.loads((d / "K.json").read_text())["metadata"]
    assert meta["domain"] == "continuous" and meta["integrator"] == "multi-input"
    assert main(["simulate", "--plant", "hydraulic-bench", "--rpm", "1500", "--oil-psi", "60",
                 "--controller", str(d / "K.json"), "--reference", "square:-20,0,4",
                 "--duration", "8", "-o", str(d / "run.csv")]) == 0
    capsys.readouterr()
    assert main(["metrics", str(d / "run.csv")]) == 0
    out = capsys.readouterr().out
    assert "mean advance" in out and "mean retard" in out
    run = v.read_record(d / "run.csv")
    # the designed loop tracks: the phase ends within 2° of the last reference level
    # (2 s holds, as in the README walkthrough: since the issue-13 bench calibration the
    # OCC overshoots 3-4° and settles in about 2 s, as Table 3-4's hardware; after 1 s
    # holds it was still 2.4° off)
    assert abs(run["y"][-40:].mean() - run["r"][-1]) < 2.0
    assert main(["export", str(d / "K.json"), "--dt", "0.005", "--method", "tustin",
                 "--lang", "c", "-o", str(d / "k.c")]) == 0
    if shutil.which("gcc"):
        subprocess.run(["gcc", "-std=c99", "-Wall", "-Werror", "-c", str(d / "k.c"), "-o",
                        str(d / "k.o")], check=True)


def test_design_refuses_a_feedthrough_unless_told(bench_log: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    d = bench_log.parent
    assert main(["identify", str(bench_log), "--input", "r", "--output", "phase",
                 "--dt", "0.005", "--markov", "60", "--order", "2", "--setup", "controller",
                 "--controller", "P:0.1", "-o", str(d / "m2.json")]) == 0
    g = v.load_model(d / "m2.json")
    # the estimated M_0 is noise, but not exactly zero: force a visible one to be sure
    g = control.ss(g.A, g.B, g.C, np.asarray(g.D) + 1e-3, g.dt)
    v.save_model(d / "m2.json", g)
    capsys.readouterr()
    assert main(["design", "occ", str(d / "m2.json"), "--ybar", "200", "--continuous",
                 "-o", str(d / "K2.json")]) == 2
    assert "--drop-feedthrough" in capsys.readouterr().err
    assert not (d / "K2.json").exists()
    assert main(["design", "occ", str(d / "m2.json"), "--ybar", "200", "--continuous",
                 "--drop-feedthrough", "-o", str(d / "K2.json")]) == 0
    assert "feedthrough dropped" in capsys.readouterr().out


def test_output_time_may_name_the_event_time_column(bench_log: Path) -> None:
    # In a CSV the event channel 'phase' is stored as columns phase_t, phase; naming the
    # time column explicitly gives the same model as letting the event channel carry it.
    d = bench_log.parent
    common = [str(bench_log), "--input", "r", "--output", "phase", "--dt", "0.005",
              "--markov", "40", "--order", "2", "--setup", "controller", "--controller", "P:0.1"]
    assert main(["identify", *common, "-o", str(d / "a.json")]) == 0
    assert main(["identify", *common, "--output-time", "phase_t", "-o", str(d / "b.json")]) == 0
    a, b = (json.loads((d / n).read_text()) for n in ("a.json", "b.json"))
    assert all(a[k] == b[k] for k in "ABCD")

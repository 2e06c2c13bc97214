"""``vvtlab identify`` command line (issue 3)."""

from __future__ import annotations

import json

import control
import numpy as np
import pytest

import vvtlab
from vvtlab.cli import main
from vvtlab.identification import dc_gain
from vvtlab.io import EventChannel, Record, load_model, write_record

DT = 0.005


def _hil_record(tmp_path, fmt="csv"):
    from test_identification_thesis import hil_sim

    r = vvtlab.inverse_prbs(11, amplitude=5.0, periods=4)
    te, ye = hil_sim(r, 1500)
    rec = Record(dt=DT, fast={"r": r - 14.0},
                 events={"phase": EventChannel(te, ye - 14.0)},
                 units={"r": "degCA", "phase": "degCA"})
    path = tmp_path / f"hil.{fmt}"
    write_record(path, rec)
    return path


def _open_loop_record(tmp_path):
    g = control.c2d(control.ss(control.tf([1.0], [0.3, 1.0])), DT)
    u = vvtlab.inverse_prbs(8, periods=2)
    y = np.asarray(control.forced_response(g, U=u).outputs)
    path = tmp_path / "ol.npz"
    write_record(path, Record(dt=DT, fast={"u": u, "y": y}))
    return path


@pytest.mark.parametrize("fmt", ["csv", "npz"])
def test_identify_hil_record_writes_model_and_plots(tmp_path, capsys, fmt):
    data = _hil_record(tmp_path, fmt)
    out = tmp_path / "model.json"
    plots = ["--plots", str(tmp_path / "plots")] if fmt == "csv" else []
    mode = [] if fmt == "csv" else ["--output-mode", "samples"]
    rc = main(["identify", str(data), "--input", "r", "--output", "phase", "--dt", "0.005",
               "--markov", "60", "--order", "4", "--setup", "controller",
               "--controller", "P:0.5", "--prbs-order", "11", "-o", str(out), *plots, *mode])
    assert rc == 0
    text = capsys.readouterr().out
    assert "identified controller (prbs estimator)" in text
    g = load_model(out)
    assert g.dt == DT
    assert dc_gain(g).item() == pytest.approx(1.0, rel=0.05)
    meta = json.loads(out.read_text())["metadata"]
    assert meta["setup"] == "controller" and meta["markov"] == 60 and meta["order"] == 4
    assert meta["prbs_order"] == 11 and meta["output_ratio"] == 4
    assert meta["controller"] == "P:0.5" and meta["created_by"].startswith("vvtlab identify")
    assert meta["output_mode"] == "samples"
    for name in ("singular-values.png", "bode.png", "step.png") if plots else ():
        assert (tmp_path / "plots" / name).stat().st_size > 1000


def test_identify_open_loop_auto_order_and_pi_and_file_controller(tmp_path):
    data = _open_loop_record(tmp_path)
    out = tmp_path / "g.json"
    assert main(["identify", str(data), "--input", "u", "--output", "y", "--dt", "0.005",
                 "--markov", "10", "--order", "auto", "-o", str(out)]) == 0
    g = load_model(out)
    assert g.nstates == 1
    assert dc_gain(g).item() == pytest.approx(0.9857, abs=1e-3)  # folding at n = 8, (2.14)
    # controller given as a model file is accepted (compensator setup on the same data
    # just exercises the parsing; K = 0 makes H2 = G)
    k = tmp_path / "k.json"
    vvtlab.save_model(k, control.ss([], [], [], [[0.0]], DT))
    assert main(["identify", str(data), "--input", "u", "--output", "y", "--dt", "0.005",
                 "--markov", "10", "--order", "1", "--setup", "compensator",
                 "--controller", str(k), "-o", str(tmp_path / "g2.json")]) == 0
    assert dc_gain(load_model(tmp_path / "g2.json")).item() == pytest.approx(0.9857, abs=1e-3)


@pytest.mark.parametrize(("extra", "msg"), [
    (["--input", "nope"], "--input: 'nope' is not a fast channel"),
    (["--output", "nope"], "--output: 'nope' is not a channel"),
    (["--controller", "PI:0.2"], "PI takes two gains"),
    (["--controller", "Q:1"], "expected P:KP, PI:KP,KI or a model file"),
    (["--order", "two"], "--order must be an integer or 'auto'"),
    (["--prbs-order", "6"], "check prbs_order"),
    (["--prbs-order", "9"], "shorter than one period"),
    (["--markov", "1"], "markov must be an integer >= 2"),
    (["--dt", "0.004"], "dt"),
])
def test_identify_bad_input_exit_2_no_file(tmp_path, capsys, extra, msg):
    data = _open_loop_record(tmp_path)
    out = tmp_path / "bad.json"
    args = {"--input": "u", "--output": "y", "--dt": "0.005", "--markov": "10",
            "--order": "1", "--setup": "controller", "--controller": "P:0.5"}
    for i in range(0, len(extra), 2):
        args[extra[i]] = extra[i + 1]
    argv = ["identify", str(data), "-o", str(out)]
    for k_, v in args.items():
        argv += [k_, v]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert msg in err and err.count("\n") == 1, err
    assert not out.exists()
    assert list(tmp_path.glob("*.json")) == []


def test_identify_missing_file_exit_2(tmp_path, capsys):
    assert main(["identify", str(tmp_path / "none.csv"), "--input", "u", "--output", "y",
                 "--dt", "0.005", "--markov", "10", "--order", "1",
                 "-o", str(tmp_path / "m.json")]) == 2
    assert "none.csv" in capsys.readouterr().err


def test_identify_output_time_column(tmp_path, capsys):
    """--output-time: the output's sample times come from another channel (here an
    event channel whose values are the times, shifted by 1 ms so they differ from
    the phase channel's own stamps); same model as with the phase's own times
    shifted alike."""
    from test_identification_thesis import hil_sim

    r = vvtlab.inverse_prbs(11, amplitude=5.0, periods=4)
    te, ye = hil_sim(r, 2000)
    rec = Record(dt=DT, fast={"r": r}, events={"phase": EventChannel(te, ye),
                                                "stamp": EventChannel(te, te + 0.001)})
    data = tmp_path / "hil.npz"
    write_record(data, rec)
    base = ["identify", str(data), "--input", "r", "--output", "phase", "--dt", "0.005",
            "--markov", "60", "--order", "4", "--setup", "controller", "--controller",
            "P:0.5", "--prbs-order", "11"]
    assert main([*base, "--output-time", "stamp", "-o", str(tmp_path / "a.json")]) == 0
    meta = json.loads((tmp_path / "a.json").read_text())["metadata"]
    assert meta["output_time"] == "stamp" and meta["output_ratio"] == 3
    ga = load_model(tmp_path / "a.json")
    res = vvtlab.identify(r, ye, dt=DT, output_times=te + 0.001, markov=60, order=4,
                          setup="controller", controller=0.5, prbs_order=11)
    assert np.allclose(dc_gain(ga), dc_gain(res.model), rtol=1e-12)
    assert main([*base, "--output-mode", "held", "-o", str(tmp_path / "h.json")]) == 0
    gh = load_model(tmp_path / "h.json")
    assert json.loads((tmp_path / "h.json").read_text())["metadata"]["output_mode"] == "held"
    assert dc_gain(gh).item() == pytest.approx(1.0, rel=0.02)
    assert main([*base, "--output-time", "nope", "-o", str(tmp_path / "b.json")]) == 2
    assert "--output-time: 'nope'" in capsys.readouterr().err

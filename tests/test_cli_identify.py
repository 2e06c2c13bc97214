"""``vvtlab identify`` command line (issue 3)."""

from __future__ import annotations

import json

import control
import numpy as np
import pytest

import vvtlab
from vvtlab.cli import main
from vvtlab.identification import PrbsOptions, dc_gain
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
    (["--controller", "Q:1"], "--controller must be P:KP, PI:KP,KI"),
    (["--controller", "Q:1"], "nor a model file (no such file)"),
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
    res = vvtlab.identify(Record.from_arrays(r, ye, dt=DT, output_times=te + 0.001), input="u",
                          output="y", q=60, order=4, setup="controller", controller=0.5,
                          options=PrbsOptions(prbs_order=11))
    assert np.allclose(dc_gain(ga), dc_gain(res.model), rtol=1e-12)
    assert main([*base, "--output-mode", "held", "-o", str(tmp_path / "h.json")]) == 0
    gh = load_model(tmp_path / "h.json")
    assert json.loads((tmp_path / "h.json").read_text())["metadata"]["output_mode"] == "held"
    assert dc_gain(gh).item() == pytest.approx(1.0, rel=0.02)
    assert main([*base, "--output-time", "nope", "-o", str(tmp_path / "b.json")]) == 2
    assert "--output-time: 'nope'" in capsys.readouterr().err


# ----------------------------------------------------------------- issue 15: sanity checks


def _bench_record(path, kp, *, bias=True, n=11, periods=3):
    """The demo's closed-loop PRBS experiment on the virtual hydraulic bench (1500 rpm,
    60 psi, 12 °CA about -14 °CA, P = kp); without the null-duty bias the phase sits at
    its -30 °CA stop (the walkthrough's flat record)."""
    from vvtlab.plants import make_plant

    bench = make_plant("hydraulic-bench", rpm=1500, oil_psi=60)
    r = vvtlab.inverse_prbs(n, amplitude=12.0, periods=periods, offset=-14.0)
    exp = vvtlab.simulate(bench, kp, r, duration=r.size * DT, dt=DT, rpm=1500,
                          bias=float(bench.null_duty(-14.0)) if bias else None,
                          initial_phase=-14.0 if bias else None, rng=0)
    write_record(path, exp.to_record())
    return path


_BENCH = ["--input", "r", "--output", "phase", "--dt", "0.005", "--markov", "60",
          "--setup", "controller"]


def test_order_auto_on_the_demo_data_gives_a_stable_model_with_the_right_dc_sign(
        tmp_path, capsys):
    """Issue 15: `--order auto` on the demo's data picked order 1 (the largest gap) and
    returned DC -65 °/V with a pole at +0.72 rad/s.  Now: stable, DC sign of the data
    (the bench's small-signal DC is +45 °/V), the candidates' scores printed."""
    data = _bench_record(tmp_path / "experiment.npz", 0.1, n=13)
    out = tmp_path / "m.json"
    assert main(["identify", str(data), *_BENCH, "--order", "auto", "--controller", "P:0.1",
                 "--prbs-order", "13", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "order 1: fit" in text and "order 6: fit" in text and "order selection" in text
    g = load_model(out)
    assert np.all(np.abs(g.poles()) < 1.0)
    assert dc_gain(g).item() > 0
    assert dc_gain(g).item() == pytest.approx(45.4, rel=0.2)  # Table 3-3, 1500 rpm
    meta = json.loads(out.read_text())["metadata"]
    assert meta["order"] == g.nstates and meta["loop_method"] == "command"


def test_flat_output_record_warns(tmp_path, capsys):
    """The walkthrough's record without the null-duty bias: the phase hugs the -30 °CA
    stop; identify used to exit 0 with DC 0.755 °/V and no word."""
    data = _bench_record(tmp_path / "flat.npz", 0.1, bias=False)
    assert main(["identify", str(data), *_BENCH, "--order", "2", "--controller", "P:0.1",
                 "--prbs-order", "11", "-o", str(tmp_path / "f.json")]) == 0
    err = capsys.readouterr().err
    assert "WARNING: output y takes only 3 distinct values" in err


def test_wrong_controller_gain_warns_when_the_command_is_logged(tmp_path, capsys):
    """The loop ran P = 0.1 but the spec says 0.2: with the recorded command the
    mismatch is named and the plant no longer depends on the wrong gain."""
    data = _bench_record(tmp_path / "gain.npz", 0.1)
    models = {}
    for spec in ("P:0.2", "P:0.1"):
        out = tmp_path / f"{spec[2:]}.json"
        assert main(["identify", str(data), *_BENCH, "--order", "2", "--controller", spec,
                     "--prbs-order", "11", "--command", "u", "-o", str(out)]) == 0
        models[spec] = dc_gain(load_model(out)).item()
        err = capsys.readouterr().err
        assert ("disagrees with the controller spec: it is 0.5 x K(r - y)" in err) == \
            (spec == "P:0.2")
    assert models["P:0.2"] == pytest.approx(models["P:0.1"], rel=1e-9)
    assert main(["identify", str(data), *_BENCH, "--order", "2", "--controller", "P:0.1",
                 "--command", "nope", "-o", str(tmp_path / "x.json")]) == 2
    assert "--command: 'nope' is not a fast channel" in capsys.readouterr().err


def test_plots_carry_the_per_period_uncertainty_band(tmp_path, capsys):
    g = control.c2d(control.ss(control.tf([1.0], [0.3, 1.0])), DT)
    u = vvtlab.inverse_prbs(9, periods=5)
    y = np.asarray(control.forced_response(g, U=u).outputs).ravel()
    y = y + 0.05 * np.random.default_rng(4).standard_normal(y.size)
    data = tmp_path / "ol.npz"
    write_record(data, Record(dt=DT, fast={"u": u, "y": y}))
    assert main(["identify", str(data), "--input", "u", "--output", "y", "--dt", "0.005",
                 "--markov", "60", "--order", "1", "-o", str(tmp_path / "m.json"),
                 "--plots", str(tmp_path / "figs")]) == 0
    out = capsys.readouterr().out
    # 4 estimates: the Student-t factor 3.3 of a +-2-sigma (95.4 %) band (issue 21)
    assert "uncertainty band of |G|: ±3.3 standard errors from 4 steady PRBS periods" in out
    assert "drawn in bode.png" in out and (tmp_path / "figs" / "bode.png").is_file()

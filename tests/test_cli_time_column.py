"""Issue 20.5: every command that reads a record takes ``--time-column``; ``metrics``
measures each step from the reference; no ``%%`` in any help text."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pytest
from scipy.signal import lfilter

from vvtlab.cli import main
from vvtlab.cli._main import build_parser
from vvtlab.io import load_model, load_model_metadata
from vvtlab.metrics import step_metrics
from vvtlab.signals import prbs

DT = 0.005


def _write_csv(path: Path, columns: dict[str, np.ndarray]) -> Path:
    names = list(columns)
    rows = np.column_stack([columns[n] for n in names])
    lines = [",".join(names)] + [",".join(repr(float(x)) for x in row) for row in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


def _square_run(tmp_path: Path) -> tuple[Path, dict[str, np.ndarray]]:
    """A -20 <-> 0 °CA square wave; the response lags by one first-order filter and is
    quantized to 1 °CA, so before each step it sits at -19 or 1, not at the reference."""
    t = np.arange(1200) * DT
    r = np.where((t // 1.0) % 2 == 1, 0.0, -20.0)
    r[:100] = -20.0
    a = np.exp(-DT / 0.3)  # slow enough that the response is still 1 °CA short at each step
    y = np.round(lfilter([1 - a], [1.0, -a], r, zi=[-20.0 * a])[0])
    cols = {"time_s": t, "r": r, "y": y, "u": 0.1 * (r - y)}
    return _write_csv(tmp_path / "run.csv", cols), cols


def test_metrics_needs_and_takes_the_time_column(tmp_path, capsys):
    path, cols = _square_run(tmp_path)
    assert main(["metrics", str(path)]) == 2
    err = capsys.readouterr().err
    # the library's keyword (time_column=) is not what the CLI user can type
    assert "--time-column NAME" in err and "time_column=" not in err, err
    assert "time_s" in err  # the columns are listed, so the user sees the name to give
    assert main(["metrics", str(path), "--time-column", "nope"]) == 2
    assert "--time-column: " in capsys.readouterr().err
    assert main(["metrics", str(path), "--time-column", "time_s", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    lib = step_metrics(cols["time_s"], cols["y"], cols["r"], u=cols["u"])
    assert [s["rise_time"] for s in out["steps"]] == [s.rise_time for s in lib.steps]
    assert out["steps"][0]["t_start"] == cols["time_s"][np.argmax(np.diff(cols["r"]) != 0) + 1]


def test_metrics_step_size_comes_from_the_reference(tmp_path, capsys):
    path, cols = _square_run(tmp_path)
    r, y = cols["r"], cols["y"]
    starts = np.nonzero(np.diff(r))[0] + 1
    before = y[starts - 1]
    # the case of the issue: the quantized response is not at the reference before a step
    assert np.any(before != r[starts - 1])
    rep = step_metrics(cols["time_s"], y, r)
    # exact: 0 - (-20) and -20 - 0 in floating point
    assert [s.step for s in rep.steps] == [20.0, -20.0, 20.0, -20.0, 20.0, -20.0][:len(starts)]
    assert [s.initial for s in rep.steps] == before.tolist()  # still the response before
    assert main(["metrics", str(path), "--time-column", "time_s"]) == 0
    table = capsys.readouterr().out.splitlines()
    assert [line.split()[2] for line in table[1:1 + len(starts)]] == \
        ["20.00", "-20.00"] * (len(starts) // 2) + ["20.00"] * (len(starts) % 2)


def test_step_from_the_reference_keeps_the_exponential_rise_time():
    # y = target + (y0 - target) exp(-t/tau) from y0 = -19 (1 °CA short of r0 = -20):
    # crossing of level L at tau ln((y0 - target) / (L - target)); the reference's
    # 10 % / 90 % levels are -18 and -2 -> tau ln(19/2) - tau ln(19/18) = tau ln 9
    tau, dt = 0.05, 1e-4
    t = np.arange(0.0, 1.0, dt)
    r = np.where(t >= 0.1, 0.0, -20.0)
    y = np.where(t >= 0.1, -19.0 * np.exp(-(t - 0.1 + dt) / tau), -19.0)
    s = step_metrics(t, y, r).steps[0]
    assert s.step == 20.0 and s.initial == -19.0
    # the 10 % crossing: t - 0.1 + dt = tau ln(19/18); linear interpolation of an
    # exponential on a 0.1 ms grid errs by < dt^2 / (8 tau) ~ 3e-8 s per crossing
    assert s.rise_time == pytest.approx(tau * np.log(9.0), abs=1e-6)


def _identification_csv(tmp_path: Path) -> Path:
    u = prbs(7, periods=3)
    y = lfilter([0.0, 0.5], [1.0, -0.5], u)  # y+ = 0.5 y + 0.5 u: DC gain 1, exact data
    return _write_csv(tmp_path / "id.csv", {"time_s": 3.0 + np.arange(u.size) * DT,
                                            "u": u, "y": y})


def test_identify_takes_the_time_column_and_stores_it(tmp_path, capsys):
    data = _identification_csv(tmp_path)
    out = tmp_path / "m.json"
    argv = ["identify", str(data), "--input", "u", "--output", "y", "--dt", repr(DT),
            "--markov", "20", "--order", "1", "--prbs-order", "7", "-o", str(out)]
    assert main([*argv, "--time-column", "time_s"]) == 0, capsys.readouterr().err
    model, meta = load_model(out), load_model_metadata(out)
    assert meta["time_column"] == "time_s" and meta["data"] == str(data)
    # an exact first-order map with DC gain 1 (the data's own arithmetic, to rounding)
    assert float(np.squeeze(np.asarray(model.dcgain()))) == pytest.approx(1.0, rel=1e-6)
    out.unlink()
    assert main([*argv, "--time-column", "t"]) == 2
    assert "--time-column: " in capsys.readouterr().err and not out.exists()


def test_simulate_reads_a_file_reference_with_its_time_column(tmp_path, capsys):
    t = np.arange(200) * DT
    ref = _write_csv(tmp_path / "ref.csv", {"time_s": t, "r": np.where(t >= 0.2, 10.0, 0.0)})
    out = tmp_path / "run.npz"
    argv = ["simulate", "--plant", "hydraulic-bench", "--gain", "0.1", "--duration", "1",
            "--reference", f"file:{ref}", "-o", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "--time-column NAME" in err and "time_column=" not in err and not out.exists()
    assert main([*argv, "--time-column", "time_s"]) == 0, capsys.readouterr().err
    from vvtlab.io import read_record

    r = read_record(out)["r"]
    assert r[0] == 0.0 and r[60] == 10.0  # the file's step at 0.2 s, on the 5 ms grid


def _parsers() -> list[tuple[str, argparse.ArgumentParser]]:
    """Every (sub-)command's parser, walked from the CLI's own parser."""
    found = []
    todo = [("vvtlab", build_parser())]
    while todo:
        name, p = todo.pop()
        found.append((name, p))
        for action in p._actions:
            if isinstance(action, argparse._SubParsersAction):
                todo += [(f"{name} {k}", sub) for k, sub in action.choices.items()]
    return found


def test_no_help_text_prints_a_doubled_percent(capsys):
    parsers = _parsers()
    names = {n for n, _ in parsers}
    assert {"vvtlab metrics", "vvtlab identify", "vvtlab design occ"} <= names
    for name, _ in parsers:
        with pytest.raises(SystemExit):
            main([*name.split()[1:], "--help"])
        text = capsys.readouterr().out
        assert text.startswith("usage:") and "%%" not in text, name
    metrics_help = dict(parsers)["vvtlab metrics"].format_help()
    assert "10-90 % rise" in metrics_help and "--time-column" in metrics_help

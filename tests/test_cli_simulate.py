"""Tests of ``vvtlab simulate`` and ``vvtlab metrics`` (issue 5, CLI)."""

from __future__ import annotations

import json
from pathlib import Path

import control as ct
import numpy as np
import pytest

from vvtlab.cli import main
from vvtlab.io import read_record, save_model
from vvtlab.plants import HILPlant
from vvtlab.signals import square_wave, time_grid
from vvtlab.simulation import simulate


def test_simulate_cli_matches_library_and_writes_record(tmp_path: Path,
                                                        capsys: pytest.CaptureFixture[str]
                                                        ) -> None:
    K = ct.ss(ct.sample_system(ct.tf([0.2, 0.1], [1.0, 0.0]), 0.005, method="tustin"))
    kpath = tmp_path / "K.json"
    save_model(kpath, K)
    out = tmp_path / "run.csv"
    png = tmp_path / "run.png"
    rc = main(["simulate", "--plant", "hil", "--rpm", "1800", "--controller", str(kpath),
               "--reference", "square:-20,0,2", "--duration", "3", "-o", str(out),
               "--plot", str(png)])
    assert rc == 0
    assert out.exists() and png.stat().st_size > 1000
    assert "cam events" in capsys.readouterr().out
    rec = read_record(out)
    t = time_grid(3.0)
    lib = simulate(HILPlant(), K, square_wave(t, -20.0, 0.0, 2.0), duration=3.0, rpm=1800)
    np.testing.assert_allclose(rec.fast["u"], lib.command, atol=1e-12)
    np.testing.assert_allclose(rec.events["phase"].times, lib.event_times, atol=1e-12)
    np.testing.assert_allclose(rec.events["phase"].values, lib.event_measured)
    assert rec.metadata["created_by"] == "vvtlab simulate"

    rc = main(["metrics", str(out), "--json"])
    assert rc == 0
    data = json.loads(capsys.readouterr().out)
    assert [s["direction"] for s in data["steps"]] == ["advance", "retard"]
    rc = main(["metrics", str(out)])
    assert rc == 0 and "mean advance" in capsys.readouterr().out


def test_simulate_cli_open_loop_and_cycles(tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "ol.npz"
    assert main(["simulate", "--plant", "hil", "--open-loop", "--reference",
                 "hcci:0,-20,0.1", "--duration", "1", "--quantization", "0",
                 "-o", str(out)]) == 0
    capsys.readouterr()
    assert main(["metrics", str(out), "--cycles", "4", "--signal", "phase_true"]) == 0
    text = capsys.readouterr().out
    assert "cycle 4" in text
    assert main(["metrics", str(out), "--sine-hz", "0.5"]) == 2   # no whole period of r


def test_simulate_cli_bad_input_exit_2_and_no_file(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "x.csv"
    base = ["simulate", "--plant", "hil", "--gain", "0.5", "--duration", "1", "-o", str(out)]
    assert main([*base, "--reference", "square:1"]) == 2
    assert "--reference square" in capsys.readouterr().err
    assert main([*base, "--reference", "wobble:1"]) == 2
    assert "unknown kind" in capsys.readouterr().err
    assert main(["simulate", "--plant", "no-such", "--gain", "1", "--reference", "const:1",
                 "--duration", "1", "-o", str(out)]) == 2
    assert "--plant" in capsys.readouterr().err
    assert main([*base, "--reference", "const:1", "--rpm", "-3"]) == 2
    assert main([*base, "--reference", "const:1", "--plot",
                 str(tmp_path / "nodir" / "a.png")]) == 2
    assert "--plot" in capsys.readouterr().err
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []


def test_metrics_cli_on_event_channel(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                      ) -> None:
    out = tmp_path / "run.csv"
    assert main(["simulate", "--plant", "hil", "--gain", "0.5", "--reference",
                 "step:0,10,0.2", "--duration", "1", "-o", str(out)]) == 0
    capsys.readouterr()
    assert main(["metrics", str(out), "--signal", "phase", "--json"]) == 0
    ev = json.loads(capsys.readouterr().out)
    assert main(["metrics", str(out), "--signal", "y", "--json"]) == 0
    fast = json.loads(capsys.readouterr().out)
    assert ev["steps"][0]["rise_time"] == fast["steps"][0]["rise_time"]
    assert main(["metrics", str(out), "--signal", "nope"]) == 2


def test_issue_command_hydraulic_bench(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                       ) -> None:
    # the command line of issue 5, with the bench PI (3.28) as the controller file
    kpath = tmp_path / "K.json"
    save_model(kpath, ct.ss(ct.tf([0.2, 0.1], [1.0, 0.0])))
    out = tmp_path / "run.csv"
    assert main(["simulate", "--plant", "hydraulic-bench", "--rpm", "1500", "--oil-psi", "60",
                 "--controller", str(kpath), "--reference", "square:-20,0,2",
                 "--duration", "8", "-o", str(out)]) == 0
    rec = read_record(out)
    assert rec.n_samples == 1600
    assert rec.events["phase"].times.size == 400         # 20 ms events at 0..7.98 s
    u = rec.fast["u"]
    assert u.min() >= 0.0 and u.max() <= 5.0             # the bench's 0-5 V saturation
    capsys.readouterr()
    assert main(["metrics", str(out), "--skip-first", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["advance"]["count"] == 3 and data["retard"]["count"] == 3

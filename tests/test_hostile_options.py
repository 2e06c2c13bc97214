"""Issue 16, no silent nonsense: complex data, NaN options, impossible frequencies, bad
reference specs and oversized requests are refused with a one-line message that says why."""

from __future__ import annotations

import json
from pathlib import Path

import control
import numpy as np
import pytest

from vvtlab.cli import main
from vvtlab.design import occ
from vvtlab.identification import identify
from vvtlab.io import Record, write_record
from vvtlab.metrics import sinusoid_fit
from vvtlab.plants import HILPlant
from vvtlab.signals import inverse_prbs, prbs, square_wave, time_grid
from vvtlab.simulation import simulate

G = control.ss([[-7.62, -20.68], [1, 0]], [[1], [0]], [[-0.063, 647.39]], [[0]])


def _err(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err and "usage:" not in err, err
    return err


# ----------------------------------------------------------------------------- complex

def test_complex_data_is_refused_not_cast() -> None:
    u = inverse_prbs(5, amplitude=1.0, periods=4).astype(complex)
    with pytest.raises(ValueError, match="u must be real"):
        identify(u, u.real, dt=0.005, q=5, order=2)
    with pytest.raises(ValueError, match="must be real"):
        occ(G, ybar=50, W=1j, V=0.01, R=1)
    with pytest.raises(ValueError, match="reference must be real"):
        simulate(HILPlant(), 0.5, np.ones(200) * (1 + 1j), duration=1.0)


def test_nan_controller_gain_is_refused() -> None:
    with pytest.raises(ValueError, match="controller gain must be a finite number"):
        simulate(HILPlant(), float("nan"), 10.0, duration=1.0)


def test_numpy_scalars_are_numbers() -> None:
    d = occ(G, ybar=50, W=1, V=0.01, R=1, kappa=np.float32(1))
    assert np.isclose(d.Y[0, 0], 50.0, rtol=1e-3)


# ----------------------------------------------------------------------------- sine metrics

def test_sine_metrics_refuse_frequencies_the_run_does_not_contain() -> None:
    t = time_grid(10.0, 0.005)
    r = square_wave(t, 0.0, 10.0, 2.0)  # 0.5 Hz
    with pytest.raises(ValueError, match=r"does not oscillate at 1 Hz.*near 0\.5 Hz"):
        sinusoid_fit(t, r, r, frequency=1.0)
    with pytest.raises(ValueError, match="Nyquist"):
        sinusoid_fit(t, r, r, frequency=1e9)
    fit = sinusoid_fit(t, r, r, frequency=0.5)  # a square wave at its own frequency: fine
    assert fit.gain == pytest.approx(1.0)


# ----------------------------------------------------------------------------- CLI options

@pytest.fixture()
def run_csv(tmp_path: Path) -> Path:
    out = tmp_path / "run.csv"
    # gain 0.01: the output stays within the quantization (NaN rise times)
    assert main(["simulate", "--plant", "hil", "--gain", "0.01", "--duration", "3",
                 "--reference", "square:0,10,2", "-o", str(out)]) == 0
    return out


def test_metrics_json_is_strict_for_unsettled_steps(run_csv: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    capsys.readouterr()
    assert main(["metrics", str(run_csv), "--json"]) == 0

    def refuse(const: str) -> None:
        raise AssertionError(f"non-standard JSON constant {const}")

    data = json.loads(capsys.readouterr().out, parse_constant=refuse)
    assert any(v is None for s in data["steps"] for v in s.values())


@pytest.mark.parametrize("args", [
    ["metrics", "{run}", "--cycles", "3", "--start", "nan"],
    ["metrics", "{run}", "--band", "nan"],
    ["metrics", "{run}", "--sine-hz", "inf"],
    ["simulate", "--plant", "hil", "--gain", "0.5", "--duration", "1", "--reference",
     "const:1", "--initial-phase", "nan", "-o", "{out}"],
    ["design", "pi", "--kp", "nan", "--ki", "1", "-o", "{out}"],
])
def test_nan_options_are_refused(args: list[str], run_csv: Path, tmp_path: Path,
                                 capsys: pytest.CaptureFixture[str]) -> None:
    capsys.readouterr()
    argv = [a.format(run=run_csv, out=tmp_path / "o.json") for a in args]
    with pytest.raises(SystemExit) as exc:  # argparse: before any work
        main(argv)
    assert exc.value.code == 2
    assert "expected a finite number" in _err(capsys)
    assert not (tmp_path / "o.json").exists()


@pytest.mark.parametrize(("spec", "match"), [
    ("step:0,10,nan", "numbers must be finite"),
    ("hcci:0,1,-1", "START"),
    ("square:0,1,0", "PERIOD"),
    ("sine:0,1,500", "Nyquist"),
])
def test_reference_specs_are_validated(spec: str, match: str, tmp_path: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", "--plant", "hil", "--gain", "0.5", "--duration", "1",
                 "--reference", spec, "-o", str(tmp_path / "r.csv")]) == 2
    assert match in _err(capsys)


@pytest.mark.parametrize(("args", "match"), [
    (["simulate", "--duration", "1e9"], "2e+11 samples; the limit is 2e+06"),
    (["simulate", "--duration", "1", "--dt", "1e-7"], "1e+07 samples"),
    (["simulate", "--duration", "1", "--rpm", "1e9"], "rpm 1e+09 is beyond"),
    (["prbs", "--order", "20", "--periods", "100000"], "2.1e+11 samples"),
])
def test_oversized_requests_say_how_large(args: list[str], match: str, tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    if args[0] == "simulate":
        argv = [*args, "--plant", "hil", "--gain", "0.5", "--reference", "const:1"]
    else:
        argv = [*args, "--amplitude", "1"]
    assert main([*argv, "-o", str(tmp_path / "r.csv")]) == 2
    assert match in _err(capsys)
    assert list(tmp_path.iterdir()) == []


def test_library_size_limits() -> None:
    with pytest.raises(ValueError, match="samples; the limit"):
        prbs(20, periods=100_000)
    with pytest.raises(ValueError, match="samples; the limit"):
        simulate(HILPlant(), 0.5, 1.0, duration=1e9)


# ----------------------------------------------------------------------------- messages

def test_one_bad_flag_is_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["identify", "x.csv", "--dt", "fast"])
    assert exc.value.code == 2
    err = _err(capsys)
    assert "argument --dt: expected a number, got 'fast'" in err and "--help" in err


def test_empty_input_list_names_the_option(tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    data = tmp_path / "d.csv"
    write_record(data, Record(dt=0.005, fast={"r": np.arange(10.0), "y": np.arange(10.0)}))
    assert main(["identify", str(data), "--input", ",", "--output", "y", "--dt", "0.005",
                 "--markov", "3", "--order", "1", "-o", str(tmp_path / "g.json")]) == 2
    assert "--input: expected a column name" in _err(capsys)


def test_unexpected_errors_are_one_line_with_exit_1(monkeypatch: pytest.MonkeyPatch,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    import vvtlab.cli._prbs as cli_prbs

    def bug(*_a: object, **_k: object) -> int:
        return 1 // 0

    monkeypatch.setattr(cli_prbs, "_run", bug)
    assert main(["prbs", "--order", "5", "--amplitude", "1", "-o", "x.csv"]) == 1
    err = _err(capsys)
    assert "internal error: ZeroDivisionError" in err and "report" in err


def test_temporary_names_never_reach_a_message() -> None:
    from vvtlab.cli._main import _message

    msg = _message(OSError("[Errno 28] No space left on device: '/d/.r.csv.4242.ab_cd3fg.csv'"))
    assert msg.endswith("'/d/r.csv'")
    assert len(_message(ValueError("x" * 20_000))) <= 400

"""The Python API is as forgiving as the CLI (issue 15): reference strings in
``simulate`` (one parser, shared with ``vvtlab simulate``), the event-channel naming
rule in ``read_record``'s message, a bias for the null duty."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import vvtlab as v
from vvtlab.plants import HILPlant, make_plant
from vvtlab.signals import parse_reference, square_wave, time_grid


def test_simulate_takes_the_clis_reference_strings() -> None:
    t = time_grid(8.0)
    a = v.simulate(HILPlant(), 0.5, "square:-20,0,4", duration=8.0, rpm=1500)
    b = v.simulate(HILPlant(), 0.5, square_wave(t, -20.0, 0.0, 4.0), duration=8.0, rpm=1500)
    np.testing.assert_array_equal(a.reference, b.reference)
    np.testing.assert_array_equal(a.phase, b.phase)
    with pytest.raises(ValueError, match="reference square: expected 3 numbers"):
        v.simulate(HILPlant(), 0.5, "square:-20,0", duration=1.0)
    with pytest.raises(ValueError, match="unknown kind 'wobble'"):
        v.simulate(HILPlant(), 0.5, "wobble:1", duration=1.0)


def test_file_references_read_channel_r_of_a_record(tmp_path: Path) -> None:
    t = time_grid(2.0)
    r = parse_reference("prbs:7,5,-10", t)
    v.write_record(tmp_path / "r.csv", v.Record(dt=0.005, fast={"r": r}))
    res = v.simulate(HILPlant(), 0.5, f"file:{tmp_path / 'r.csv'}", duration=2.0)
    np.testing.assert_allclose(res.reference, r)
    with pytest.raises(ValueError, match="has 400 samples, the run needs 600"):
        v.simulate(HILPlant(), 0.5, f"file:{tmp_path / 'r.csv'}", duration=3.0)


def test_the_cli_uses_the_library_parser() -> None:
    import vvtlab.cli._simulate as cli_sim

    src = Path(cli_sim.__file__).read_text()
    assert "def _floats" not in src and "signals import parse_reference" in src


def test_bias_is_the_null_duty_that_keeps_the_phase_off_the_stop() -> None:
    bench = make_plant("hydraulic-bench", rpm=1500, oil_psi=60)
    r = np.full(time_grid(3.0).size, -14.0)
    without = v.simulate(bench, 0.1, r, duration=3.0, initial_phase=-14.0)
    bench = make_plant("hydraulic-bench", rpm=1500, oil_psi=60)
    with_bias = v.simulate(bench, 0.1, r, duration=3.0, initial_phase=-14.0,
                           bias=bench.null_duty(-14.0))  # type: ignore[attr-defined]
    assert without.phase[-1] <= -29.0                # P alone: the phase runs to the stop
    assert abs(with_bias.phase[-100:].mean() + 14.0) < 2.0
    assert with_bias.feedforward is not None
    with pytest.raises(ValueError, match="bias must be a number"):
        v.simulate(HILPlant(), 0.5, 1.0, duration=0.1, bias="high")


def test_read_record_names_the_event_time_column_rule(tmp_path: Path) -> None:
    p = tmp_path / "log.csv"
    p.write_text("t,r,cam_time,cam\n0,1,0.001,5\n0.005,1,0.021,6\n0.01,1,,\n0.015,1,,\n")
    with pytest.raises(ValueError, match=r"NAME_t .*rename column 'cam_time' to 'cam_t'"):
        v.read_record(p)
    p.write_text("t,r,cam_t,cam\n0,1,0.001,5\n0.005,1,0.021,6\n0.01,1,,\n0.015,1,,\n")
    assert list(v.read_record(p).events) == ["cam"]

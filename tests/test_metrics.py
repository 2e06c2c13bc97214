"""Tests of vvtlab.metrics (issue 5: metrics agree with control.step_info)."""

from __future__ import annotations

import control as ct
import numpy as np
import pytest

from vvtlab.metrics import cycle_errors, sinusoid_fit, step_metrics, step_response_metrics
from vvtlab.signals import si_hcci_transition, square_wave, time_grid

SYSTEMS = [
    ct.tf([1.0], [0.3, 1.0]),                          # first order (thesis G1, Table 2-4)
    ct.tf([1.0], [1.0, 1.0, 1.0]),                     # G2 = 1/(s^2+s+1): 16 % overshoot
    ct.tf([-2.5], [0.04, 0.2, 1.0]),                   # negative gain, underdamped
    ct.tf([-0.01348, 26.96], [1.0, 26.96]),            # HIL (3.25): RHP zero, feedthrough
    ct.tf([5.0, 40.0], [1.0, 6.0, 40.0]),              # zero -> large overshoot
]


# --- Must show: metrics agree with control.step_info on linear responses ------------

@pytest.mark.parametrize("sys", SYSTEMS)
def test_step_metrics_match_control_step_info_time_series(sys: ct.TransferFunction) -> None:
    T = np.linspace(0, 20, 8001)
    _, y = ct.step_response(sys, T)
    info = ct.step_info(y, T)                 # time-series form: final value = y[-1]
    yf = float(y[-1])
    m = step_response_metrics(T, y, initial=0.0, final_window=0.0, band=0.02 * abs(yf),
                              interpolate=False)
    assert m.rise_time == pytest.approx(info["RiseTime"], abs=1e-12)
    # vvtlab's default interpolates the crossings: within one sample of step_info's
    mi = step_response_metrics(T, y, initial=0.0, final_window=0.0, band=0.02 * abs(yf))
    assert mi.rise_time is not None and abs(mi.rise_time - info["RiseTime"]) <= T[1] - T[0]
    assert m.settling_time == pytest.approx(info["SettlingTime"], abs=1e-12)
    assert m.overshoot_percent == pytest.approx(info["Overshoot"], rel=1e-9, abs=1e-9)
    assert abs(m.peak) == pytest.approx(info["Peak"], rel=1e-12) or m.overshoot == 0
    assert m.final == pytest.approx(info["SteadyStateValue"], rel=1e-12)
    # overshoot in degrees is the percentage of the step
    assert m.overshoot == pytest.approx(m.overshoot_percent / 100 * abs(yf), rel=1e-9)


@pytest.mark.parametrize("sys", SYSTEMS[:3])
def test_step_metrics_match_control_step_info_model_form(sys: ct.TransferFunction) -> None:
    T = np.linspace(0, 20, 4001)
    info = ct.step_info(sys, T)               # model form: final value = DC gain
    _, y = ct.step_response(sys, T)
    dc = float(np.real(sys.dcgain()))
    m = step_response_metrics(T, y, initial=0.0, final=dc, band=0.02 * abs(dc),
                              interpolate=False)
    assert m.rise_time == pytest.approx(info["RiseTime"], abs=1e-12)
    assert m.settling_time == pytest.approx(info["SettlingTime"], abs=1e-12)
    assert m.overshoot_percent == pytest.approx(info["Overshoot"], rel=1e-9, abs=1e-9)


def test_step_metrics_on_simulated_closed_loop_match_step_info() -> None:
    from vvtlab.simulation import simulate

    G = ct.tf([40.0], [0.15, 1.0]) * ct.tf([1.0], [0.02, 1.0])
    K = ct.tf([0.05, 0.6], [1.0, 0.0])
    res = simulate(G, K, 1.0, duration=4.0, rpm=6000, quantization=0)
    info = ct.step_info(res.phase, res.time)
    m = step_response_metrics(res.time, res.phase, initial=0.0, final_window=0.0,
                              band=0.02 * abs(res.phase[-1]), interpolate=False)
    assert info["Overshoot"] > 1.0
    assert m.overshoot_percent == pytest.approx(info["Overshoot"], rel=1e-9)
    assert m.rise_time == pytest.approx(info["RiseTime"], abs=1e-12)
    assert m.settling_time == pytest.approx(info["SettlingTime"], abs=1e-12)


# --- per-transition metrics ---------------------------------------------------------

def test_step_metrics_per_transition_and_directions() -> None:
    t = time_grid(12.0)
    r = square_wave(t, -20.0, 0.0, 6.0)              # -20 -> 0 at 3 s, 0 -> -20 at 6 s, ...
    # response: first order 0.2 s towards r, computed exactly per segment
    y = np.empty_like(t)
    y[0] = -20.0
    a = np.exp(-0.005 / 0.2)
    for k in range(1, t.size):
        y[k] = a * y[k - 1] + (1 - a) * r[k - 1]
    u = 0.1 * (r - y) + 2.5
    rep = step_metrics(t, y, r, u=u, final="reference", final_window=0.5)
    assert [s.direction for s in rep.steps] == ["advance", "retard", "advance"]
    for s in rep.steps:
        # first-order: rise 0.2 ln 9 = 0.439 s (+ one sample of delay, sampled at 5 ms)
        assert s.rise_time == pytest.approx(0.2 * np.log(9), abs=0.011)
        assert s.overshoot == pytest.approx(0.0, abs=1e-9)
        # within 1 degree of a 20 degree step: 0.2 ln 20 = 0.599 s (+ one sample)
        assert s.settling_time == pytest.approx(0.2 * np.log(20) + 0.005, abs=0.0051)
        # u = 0.1 e + 2.5: 4.5 V right after an advance step; on a retard step |u| is
        # largest at rest (2.5 V) since u dips to 0.5 V
        assert s.peak_command == pytest.approx(4.5 if s.direction == "advance" else 2.5,
                                               abs=1e-5)
        assert s.effort_rms > 0
    assert rep.advance.count == 2 and rep.retard.count == 1
    assert rep.advance.rise_time == pytest.approx(rep.steps[0].rise_time)
    one = step_metrics(t, y, r, skip_first=True)
    assert one.steps[0].t_start == rep.steps[1].t_start


def test_overshoot_in_degrees_and_quantized_band() -> None:
    t = time_grid(4.0)
    # second-order step -20 -> 0 with 5 degrees of overshoot, then a +-1 quantized ripple
    wn, z = 8.0, 0.4
    wd = wn * np.sqrt(1 - z * z)
    y = -20 + 20 * (1 - np.exp(-z * wn * t) * (np.cos(wd * t) + z / np.sqrt(1 - z * z)
                                               * np.sin(wd * t)))
    yq = np.floor(y + 0.5) + np.where(t > 3, np.where(np.arange(t.size) % 7 < 3, 1.0, 0.0), 0)
    expected_os = 20 * np.exp(-z * np.pi / np.sqrt(1 - z * z))   # 5.08 degrees
    m = step_response_metrics(t, y, final=0.0, initial=-20.0)
    assert m.overshoot == pytest.approx(expected_os, rel=1e-3)
    mq = step_response_metrics(t, yq, final=0.0, initial=-20.0)
    assert np.isfinite(mq.settling_time)          # |y - final| <= 1 counts as settled
    assert mq.steady_oscillation == 1.0


def test_step_metrics_bad_inputs() -> None:
    t = time_grid(1.0)
    with pytest.raises(ValueError, match="final must be one of"):
        step_metrics(t, t, t, final="last")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="no transitions"):
        step_metrics(t, t, np.zeros_like(t))
    with pytest.raises(ValueError, match="length of t"):
        step_response_metrics(t, t[:-1])
    with pytest.raises(ValueError, match="band"):
        step_response_metrics(t, t, band=0)
    with pytest.raises(ValueError, match="strictly increasing"):
        step_response_metrics(t[::-1], t)


# --- tracking error at the end of each cycle ----------------------------------------

def test_cycle_errors_against_analytic_lag() -> None:
    rpm = 1500.0                                   # cycle 80 ms
    t = time_grid(1.0)
    r = si_hcci_transition(t, rpm=rpm, start=0.1, initial=0.0, change=-40.0)
    d = 0.012                                      # output = reference delayed 12 ms
    y = si_hcci_transition(t - d, rpm=rpm, start=0.1, initial=0.0, change=-40.0)
    ce = cycle_errors(t, y, r, rpm=rpm)
    assert ce.start == pytest.approx(0.1)
    np.testing.assert_allclose(ce.times, 0.1 + 0.08 * np.arange(1, 5))
    # slopes per cycle: -20, -13.33, -6.67 degrees per 80 ms; at the end of cycle i the
    # delayed output is still on cycle i's slope: error = -slope_i * d
    slopes = -40 * np.array([0.5, 1 / 3, 1 / 6]) / 0.08
    expected = np.concatenate([-slopes * d, [0.0]])
    expected[3] = -slopes[2] * 0 + 0.0             # cycle 4: both flat at -40 after 12 ms
    np.testing.assert_allclose(ce.errors, expected, atol=1e-9)
    assert ce.mean_abs == pytest.approx(np.mean(np.abs(expected)))
    with pytest.raises(ValueError, match="do not cover"):
        cycle_errors(t, y, r, rpm=rpm, n_cycles=20)
    with pytest.raises(ValueError, match="never changes"):
        cycle_errors(t, y, np.zeros_like(t), rpm=rpm)


# --- sinusoid gain and phase --------------------------------------------------------

@pytest.mark.parametrize("f", [0.01, 0.4, 2.0])
def test_sinusoid_fit_first_order_lag(f: float) -> None:
    tau = 0.1
    w = 2 * np.pi * f
    t = time_grid(3.0 / f + 0.005)                 # three whole periods
    r = 20 + 10 * np.sin(w * t)
    g = 1 / np.sqrt(1 + (w * tau) ** 2)
    lag = np.arctan(w * tau)
    # steady-state output plus a harmonic and a little quantization-like ripple
    y = 20 + 10 * g * np.sin(w * t - lag) + 0.5 * np.sin(3 * w * t)
    fit = sinusoid_fit(t, y, r, frequency=f)
    assert fit.gain == pytest.approx(g, rel=1e-6)
    assert fit.phase_lag == pytest.approx(np.degrees(lag), abs=1e-4)
    assert fit.offset_out == pytest.approx(20.0, abs=1e-6)
    assert fit.periods >= 2


def test_sinusoid_fit_large_lag_and_errors() -> None:
    t = time_grid(5.0)
    r = np.sin(2 * np.pi * 2.0 * t)
    y = 0.7 * np.sin(2 * np.pi * 2.0 * t - np.radians(202))     # Table 4-5's 2 Hz P lag
    fit = sinusoid_fit(t, y, r, frequency=2.0)
    assert fit.phase_lag == pytest.approx(202.0, abs=1e-6)
    assert fit.gain == pytest.approx(0.7, rel=1e-9)
    with pytest.raises(ValueError, match="less than one period"):
        sinusoid_fit(t, y, r, frequency=0.1)
    with pytest.raises(ValueError, match="frequency"):
        sinusoid_fit(t, y, r, frequency=-1)


def test_held_on_grid_reproduces_simulator_view() -> None:
    from vvtlab.metrics import held_on_grid
    from vvtlab.plants import HILPlant
    from vvtlab.simulation import simulate

    res = simulate(HILPlant(), 0.5, 10.0, duration=1.0, rpm=1800)   # events between ticks
    np.testing.assert_array_equal(held_on_grid(res.event_times, res.event_measured,
                                               res.time), res.measured)
    with pytest.raises(ValueError, match="strictly increasing"):
        held_on_grid([0.0, 0.0], [1.0, 2.0], [0.0, 1.0])


# --- issue 15: metrics that cannot contradict the plot -------------------------------

def _first_order_to(t: np.ndarray, t0: float, start: float, end: float, tau: float
                    ) -> np.ndarray:
    return np.where(t >= t0, start + (end - start) * (1 - np.exp(-(t - t0) / tau)), start)


def test_a_response_that_reaches_30_percent_is_not_settled() -> None:
    """The workbench case of issue 15: a 10 °CA step of which 3 °CA are reached."""
    t = time_grid(3.5)
    r = np.where(t >= 0.5, 10.0, 0.0)
    y = _first_order_to(t, 0.5, 0.0, 3.0, 0.1)     # settles (flat) at 30 % of the step
    s = step_metrics(t, y, r).steps[0]
    assert s.target == 10.0 and s.level == 10.0
    assert not s.settled and s.settling_time is None
    assert s.rise_time is None                      # 90 % of the step is never reached
    assert s.final_error == pytest.approx(-7.0, abs=1e-6)
    rep = step_metrics(t, y, r)
    assert rep.advance.settling_time is None and rep.advance.n_unsettled == 1
    # the same with one call for the single step
    m = step_response_metrics(t[100:], y[100:], initial=0.0, target=10.0)
    assert m.settling_time is None and m.rise_time is None
    # only asked for explicitly, the old "final = where the response ended" view settles
    assert step_metrics(t, y, r, final="response").steps[0].settled


def test_a_response_that_enters_the_band_only_at_the_end_is_not_settled() -> None:
    t = time_grid(2.0)
    y = np.clip(12.0 * t, 0.0, 20.0)               # 20 °CA only at t = 1.67 s
    y = np.where(t > 1.95, 19.5, np.minimum(y, 18.5))   # in the band for the last 50 ms
    m = step_response_metrics(t, y, initial=0.0, target=20.0, final_window=0.25)
    assert not m.settled and m.settling_time is None


def test_a_saturating_ramp_has_a_positive_rise_time() -> None:
    """A rate-limited (saturated) response ramps at 40 °/s: 10-90 % of 20 °CA takes 0.4 s,
    also seen through the held, quantized cam samples (20 ms at 1500 rpm)."""
    from vvtlab.metrics import held_on_grid

    t = time_grid(2.0)
    y = np.clip(-20.0 + 40.0 * (t - 0.2), -20.0, 0.0)
    y[t < 0.2] = -20.0
    r = np.where(t >= 0.2, 0.0, -20.0)
    s = step_metrics(t, y, r).steps[0]
    assert s.rise_time == pytest.approx(0.4, abs=1e-9)     # exact: linear interpolation
    te = np.arange(0.0, 2.0, 0.02)
    ye = np.floor(np.interp(te, t, y) + 0.5)
    yh = held_on_grid(te, ye, t)
    sh = step_metrics(t, yh, r).steps[0]
    assert sh.rise_time is not None and abs(sh.rise_time - 0.4) <= 0.02 + 0.005
    assert sh.settled and sh.overshoot == 0.0


def test_rise_time_is_zero_only_for_a_true_jump() -> None:
    t = time_grid(1.0)
    # a jump between two samples: interpolated crossings 0.8 of a sample apart, not 0
    y = np.where(t >= 0.5, 20.0, 0.0)
    r = np.where(t >= 0.495, 20.0, 0.0)
    s = step_metrics(t, y, r).steps[0]
    assert s.rise_time == pytest.approx(0.8 * 0.005)
    # sample-based (control.step_info's) would call it 0
    assert step_metrics(t, y, r, interpolate=False).steps[0].rise_time == 0.0
    # already at the target at the first sample of the window: a true jump
    m = step_response_metrics(t, np.full(t.size, 20.0), initial=0.0, target=20.0)
    assert m.rise_time == 0.0


def test_the_final_error_is_the_distance_to_the_reference() -> None:
    """Issue 15's Python case: an OCC (Ȳ = 1000) step to -20 °CA that ends at -27.06."""
    t = time_grid(4.0)
    r = np.where(t >= 0.5, -20.0, -30.0)
    y = _first_order_to(t, 0.5, -30.0, -27.06, 0.05)
    s = step_metrics(t, y, r).steps[0]
    assert s.final == pytest.approx(-27.06, abs=1e-6)
    assert s.final_error == pytest.approx(s.final - s.target) == pytest.approx(-7.06, abs=1e-6)
    assert abs(s.final_error) == pytest.approx(abs(-27.06 - -20.0), abs=1e-6)
    assert s.settling_time is None and not s.settled   # never within 1 °CA of -20
    assert step_metrics(t, y, r).retard.count == 0     # -30 -> -20 °CA is an advance
    assert step_metrics(t, y, r).advance.abs_final_error == pytest.approx(7.06, abs=1e-6)


def test_command_chatter_over_the_last_part_of_each_step() -> None:
    t = time_grid(8.0)
    r = square_wave(t, -20.0, 0.0, 4.0)
    y = r.copy()
    # 12.5 Hz chatter of ±0.4 V around 2.5 V in steady state, a 5 V kick at each step
    u = 2.5 + 0.4 * np.sin(2 * np.pi * 12.5 * t)
    u[np.isin(np.arange(t.size), np.nonzero(np.diff(r))[0] + 1)] = 5.0
    rep = step_metrics(t, y, r, u=u, final_window=0.4)   # 0.4 s = 5 periods of 12.5 Hz
    for s in rep.steps:
        assert s.command_ptp == pytest.approx(0.8, abs=2e-3)
        assert s.command_rms == pytest.approx(0.4 / np.sqrt(2), rel=1e-3)
        assert s.peak_command == 5.0                     # the kick is not chatter
    assert rep.advance.command_ptp == pytest.approx(0.8, abs=2e-3)
    no_u = step_metrics(t, y, r).steps[0]
    assert no_u.command_ptp is None and no_u.effort_rms is None


def test_vvtlab_metrics_has_units_and_a_final_error_column(
        tmp_path, capsys: pytest.CaptureFixture[str]) -> None:  # type: ignore[no-untyped-def]
    import json

    import vvtlab as v
    from vvtlab.cli import main

    t = time_grid(4.0)
    r = np.where(t >= 1.0, 10.0, 0.0)
    y = _first_order_to(t, 1.0, 0.0, 3.0, 0.1)                # reaches 3 of 10 °CA
    u = 0.1 * (r - y) + 2.5
    rec = v.Record(dt=0.005, fast={"r": r, "y": y, "u": u},
                   units={"r": "degCA", "y": "degCA", "u": "V"})
    v.write_record(tmp_path / "run.csv", rec)
    assert main(["metrics", str(tmp_path / "run.csv")]) == 0
    header, row = capsys.readouterr().out.splitlines()[:2]
    for col in ("step (°CA)", "overshoot (°CA)", "rise (s)", "settling (s)",
                "final error (°CA)", "effort RMS (V)", "chatter p-p (V)", "chatter RMS (V)"):
        assert col in header
    assert "not settled" in row and "-7.00" in row
    assert main(["metrics", str(tmp_path / "run.csv"), "--json"]) == 0
    step = json.loads(capsys.readouterr().out)["steps"][0]     # valid JSON: None -> null
    assert step["settling_time"] is None and step["final_error"] == pytest.approx(-7.0)

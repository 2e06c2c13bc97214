"""Virtual hydraulic VVT bench (thesis §3.5-3.7, SPEC §5): calibration tests.

Every calibration assertion carries the thesis value it is checked against.
Runs use ``vvtlab.simulate`` (5 ms ticks, 4 cam samples per engine cycle,
1 °CA quantization) and ``vvtlab.metrics.step_metrics``.
"""

from __future__ import annotations

import math
from functools import cache

import control
import numpy as np
import pytest

from vvtlab.identification import LoopOptions, PrbsOptions
from vvtlab.io import Record
from vvtlab.metrics import StepReport, step_metrics
from vvtlab.plants import (
    HydraulicBench,
    HydraulicBenchParams,
    LinearPlant,
    Plant,
    hydraulic_bench_model,
    make_plant,
)
from vvtlab.plants._phaser import PhaserHardware, PhaserParams
from vvtlab.simulation import simulate

S = control.tf("s")
#: PI baseline (3.28): K = 0.2 + 0.1/s (e -> u, V/°).
PI_3_28 = 0.2 + 0.1 / S
#: Multi-input OCC (3.33) as printed; it already maps e -> u with the loop's sign
#: (positive numerator for a plant with positive DC gain; SPEC §9 lists only (3.32)
#: and (4.37) as printed with u = -K e).
OCC_3_33 = control.tf([84.5, 935.2, 1164.5, 220.0], [1.0, 122.2, 7464.7, 3022.0, 0.0])
#: Table 3-3 models, as printed (the numerator zeros lump the sampling delay).
TABLE_3_3_FULL = {
    1000: control.tf([3.56e-4, -5.27, 592.2], [1.0, 11.63, 16.7]),
    1500: control.tf([0.0124, -2.04, 1582.0], [1.0, 16.78, 34.82]),
}
#: Table 3-4 operating points (rpm, oil psi).
TABLE_3_4_POINTS = [(r, p) for p in (45.0, 60.0) for r in (900.0, 1200.0, 1500.0, 1800.0)]


class ConstantBias:
    """Feedforward: a constant command (the bench's null duty at the operating point)."""

    def __init__(self, value: float) -> None:
        self.value = float(value)

    def reset(self) -> None:
        pass

    def step(self, t: float, r: float, rpm: float) -> float:
        return self.value


def quiet_params(**kw: object) -> HydraulicBenchParams:
    """Bench with every non-smooth or random element switched off (for the linearisation)."""
    base: dict[str, object] = dict(cam_amplitude=0.0, transport_delay={45.0: 0.0, 60.0: 0.0})
    base.update(kw)
    return HydraulicBenchParams(**base).with_phaser(  # type: ignore[arg-type]
        hysteresis=0.0, dead_band=0.0, drift_std=0.0, noise_std=0.0)


# --- family, protocol, errors ----------------------------------------------------------

def test_protocol_and_registry() -> None:
    b = make_plant("hydraulic-bench", rpm=1500, oil_psi=60)
    assert isinstance(b, HydraulicBench)
    assert isinstance(b, Plant)
    assert (b.n_inputs, b.n_outputs) == (1, 1)
    np.testing.assert_array_equal(b.input_limits[0], [0.0])
    np.testing.assert_array_equal(b.input_limits[1], [5.0])


@pytest.mark.parametrize(("rpm", "psi", "dc"), [
    (1000, 60, 592.2 / 16.7),    # Table 3-3, 1000 rpm second-order model: 35.46 °/V
    (1500, 60, 1582.0 / 34.82),  # Table 3-3, 1500 rpm second-order model: 45.43 °/V
    (900, 45, 647.2 / 20.67),    # nominal (3.27): 31.31 °/V (a 45 psi model, SPEC §5)
])
def test_family_dc_gain_at_anchor_points(rpm: float, psi: float, dc: float) -> None:
    assert float(hydraulic_bench_model(rpm, psi).dcgain()) == pytest.approx(dc, rel=1e-12)


def test_family_consistent_with_lpv_table_3_5() -> None:
    # (3.34): common DC gain 0.0250144 / 0.000557 = 44.9 °/V times Table 3-5's factors.
    lpv_dc = (0.0859049 - 0.0608905) / (1 - 1.954698 + 0.955255)
    assert lpv_dc == pytest.approx(44.9, abs=0.05)
    for rpm, factor in ((900, 0.70), (1500, 0.72), (1800, 0.68)):       # 45 psi row
        dc = float(hydraulic_bench_model(rpm, 45).dcgain())
        assert dc == pytest.approx(factor * lpv_dc, rel=0.02)
    # 60 psi, 1500 rpm: 0.98 * 44.9 = 44.0 vs Table 3-3's 45.4 (3 % apart in the thesis)
    assert float(hydraulic_bench_model(1500, 60).dcgain()) == pytest.approx(
        0.98 * lpv_dc, rel=0.04)


def test_small_signal_linearisation_matches_family() -> None:
    # A 0.02 V command step from the null, every nonlinearity off, no sampling:
    # the phase must follow the step response of hydraulic_bench_model.
    for rpm, psi in ((1000, 60), (1500, 60), (900, 45), (1200, 52)):
        bench = HydraulicBench(rpm=rpm, oil_psi=psi, params=quiet_params())
        bench.reset(rng=np.random.default_rng(0), rpm=rpm, phase=np.array([-14.0]))
        u = np.array([bench.null_duty(-14.0) + 0.02])
        t = np.arange(601) * 0.005
        y = []
        for k in range(600):
            bench.advance(u, 0.005 * k, 0.005 * (k + 1), rpm)
            y.append(float(bench.phase()[0]) + 14.0)
        _, ref = control.step_response(0.02 * hydraulic_bench_model(rpm, psi), t)
        ref = np.asarray(ref)[1:]
        err = np.max(np.abs(np.array(y) - ref)) / np.max(np.abs(ref))
        assert err < 2e-3      # explicit Euler at 1 ms on the phase, exact spool lag


def test_low_pressure_transport_delay() -> None:
    # HydraulicBenchParams.transport_delay: 20 ms at 45 psi (calibrated on Table 3-4's
    # 45 psi rows), 10 ms at 52.5 psi, none at 60 psi.
    for psi, delay in ((45.0, 0.02), (52.5, 0.01), (60.0, 0.0)):
        bench = HydraulicBench(rpm=1500, oil_psi=psi, params=HydraulicBenchParams(
            cam_amplitude=0.0).with_phaser(noise_std=0.0, drift_std=0.0))
        assert bench.phaser_params.transport_delay == pytest.approx(delay)
        bench.reset(rng=np.random.default_rng(0), rpm=1500, phase=np.array([-14.0]))
        u = np.array([5.0])
        if delay > 0:
            bench.advance(u, 0.0, delay - 1e-4, 1500)
            assert float(bench.phase()[0]) == -14.0
        bench.advance(u, max(0.0, delay - 1e-4), delay + 0.005, 1500)
        assert float(bench.phase()[0]) > -14.0


def test_null_duty_holds_phase_and_depends_on_phase() -> None:
    bench = HydraulicBench(rpm=1500, oil_psi=60, params=quiet_params())
    g = 1.0 / float(hydraulic_bench_model(1500, 60).dcgain())
    assert bench.null_duty(0.0) == pytest.approx(2.5)
    assert bench.null_duty(-14.0) == pytest.approx(2.5 - 14.0 * g)
    bench.reset(rng=np.random.default_rng(0), rpm=1500, phase=np.array([-14.0]))
    u = np.array([bench.null_duty(-14.0)])
    for k in range(400):
        bench.advance(u, 0.005 * k, 0.005 * (k + 1), 1500)
    assert float(bench.phase()[0]) == pytest.approx(-14.0, abs=1e-9)


@pytest.mark.parametrize(("kw", "match"), [
    (dict(rpm=1500, oil_psi=70), "oil_psi"),
    (dict(rpm=1500, oil_psi=40), "oil_psi"),
    (dict(rpm=-5, oil_psi=60), "rpm"),
    (dict(rpm=float("nan"), oil_psi=60), "rpm"),
])
def test_bad_operating_point(kw: dict[str, float], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        HydraulicBench(**kw)


def test_bad_arguments() -> None:
    with pytest.raises(TypeError, match="params"):
        HydraulicBench(params={"hysteresis": 0.1})  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="adv_rate"):
        PhaserParams(a1=1.0, a0=1.0, b=1.0, adv_rate=-1.0)
    with pytest.raises(TypeError, match="adv_rate"):
        HydraulicBenchParams(adv_rate=40.0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="ret_rate"):
        HydraulicBench(oil_psi=45, params=HydraulicBenchParams(ret_rate={45.0: -1.0, 60.0: 70.0}))
    with pytest.raises(ValueError, match="phase_min"):
        PhaserHardware(phase_min=5.0, phase_max=-5.0)
    with pytest.raises(ValueError, match="void_onset"):
        PhaserHardware(void_onset=0.0)
    with pytest.raises(ValueError, match="void_gain"):
        PhaserParams(a1=1.0, a0=1.0, b=1.0, void_gain=-0.1)
    with pytest.raises(TypeError, match="void_gain"):
        HydraulicBenchParams(void_gain=0.25)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="make_plant"):
        make_plant("hydraulic-bench", rpm=1500, combusting=True)
    bench = HydraulicBench()
    bench.reset(rng=np.random.default_rng(0), rpm=1500)
    with pytest.raises(ValueError, match="t1"):
        bench.advance(np.array([2.5]), 1.0, 0.5, 1500)


def test_phaser_schema_is_one_dataclass_shared_with_the_dyno() -> None:
    # Issue 12: the bench and the dyno compose the same PhaserHardware; the dyno's
    # differs from the bench's only in its stops (-40..0 °CA), cam harmonics and the
    # void / push-on onsets (0.7 of the flow limit both ways: aerated engine oil, issue 13)
    # and the push-on cap (0.22 V: the dyno's lower oil pressure stores less, fig3-30).
    from dataclasses import asdict

    from vvtlab.plants import EngineDynoParams
    bench, dyno = HydraulicBenchParams().phaser, EngineDynoParams().phaser
    assert type(bench) is type(dyno) is PhaserHardware
    diff = {k for k, v in asdict(bench).items() if asdict(dyno)[k] != v}
    assert diff == {"phase_min", "phase_max", "cam_harmonics", "void_onset", "void_onset_retard",
                    "sag_max"}
    quiet = HydraulicBenchParams().with_phaser(hysteresis=0.0)
    assert quiet.phaser.hysteresis == 0.0
    assert quiet.adv_rate == HydraulicBenchParams().adv_rate
    assert HydraulicBench(params=quiet).phaser_params.hardware is quiet.phaser
    with pytest.raises(TypeError, match="phaser"):
        HydraulicBenchParams(phaser={"hysteresis": 0.0})  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="PhaserHardware: knee"):
        PhaserHardware(knee=0.0)
    with pytest.raises(TypeError, match="hysteresis"):
        PhaserHardware(hysteresis="0.1")  # type: ignore[arg-type]


def test_deterministic_given_seed_and_seed_matters() -> None:
    r = np.where(np.arange(1200) < 600, -20.0, 0.0)

    def run(seed: int) -> np.ndarray:
        res = simulate(HydraulicBench(rpm=1500, oil_psi=60), PI_3_28, r, duration=6.0,
                       rpm=1500, rng=seed, initial_phase=-20.0)
        return res.phase

    np.testing.assert_array_equal(run(3), run(3))
    assert not np.array_equal(run(3), run(4))


def test_stops_and_rest_position() -> None:
    bench = HydraulicBench(rpm=1500, oil_psi=60)
    res = simulate(bench, None, np.full(600, 5.0), duration=3.0, rpm=1500)
    assert res.phase[0] == pytest.approx(-30.0, abs=0.6)       # rest: retard stop (oil drained)
    assert np.max(res.phase) <= 30.0 + 0.2                       # stop + 0.05° noise
    assert np.mean(res.phase[-100:]) == pytest.approx(30.0, abs=0.3)


# --- open loop (Fig. 3-9, Fig. 3-11) ---------------------------------------------------

def _settling(t: np.ndarray, y: np.ndarray, final: float, band: float = 1.0) -> float:
    out = np.nonzero(np.abs(y - final) > band)[0]
    return float(t[out[-1] + 1] - t[0]) if out.size else 0.0


def test_open_loop_full_scale_step_settling_fig_3_9() -> None:
    # Fig. 3-9 / §3.5.2: 0 <-> 5 V open-loop step settles in about 1.5 s advancing and
    # 1.0 s retarding.  Checked at 900 rpm, 45 psi (the operating point of Fig. 3-23; the
    # thesis does not state Fig. 3-9's); settling = into ±1 °CA of the stop.
    t = np.arange(1600) * 0.005
    u = np.where(t < 0.5, 0.0, np.where(t < 4.5, 5.0, 0.0))
    res = simulate(HydraulicBench(rpm=900, oil_psi=45), None, u, duration=8.0, rpm=900,
                   rng=1)
    up = (t >= 0.5) & (t < 4.5)
    down = t >= 4.5
    ts_adv = _settling(t[up], res.phase[up], 30.0)
    ts_ret = _settling(t[down], res.phase[down], -30.0)
    assert ts_adv == pytest.approx(1.5, rel=0.25)     # thesis: ≈ 1.5 s advancing
    assert ts_ret == pytest.approx(1.0, rel=0.25)     # thesis: ≈ 1.0 s retarding
    assert ts_adv > ts_ret                            # advance slower (asymmetric loop)


def test_open_loop_static_curve_has_hysteresis_and_saturates() -> None:
    # Fig. 3-11: constant commands in 0.1 V steps; the phase sits at the stops except in a
    # narrow band of commands and the up and down sweeps differ (hysteresis).
    def sweep(levels: np.ndarray) -> np.ndarray:
        bench = HydraulicBench(rpm=1500, oil_psi=60, params=HydraulicBenchParams(
            cam_amplitude=0.0).with_phaser(drift_std=0.0, noise_std=0.0))
        bench.reset(rng=np.random.default_rng(0), rpm=1500)
        out = []
        t = 0.0
        for lv in levels:
            for _ in range(400):                     # hold 2 s per level
                bench.advance(np.array([lv]), t, t + 0.005, 1500)
                t += 0.005
            out.append(float(bench.phase()[0]))
        return np.array(out)

    up_levels = np.round(np.arange(0.0, 5.01, 0.1), 10)
    up = sweep(up_levels)
    down = sweep(up_levels[::-1])[::-1]   # start at the retard stop, go to 5 V first
    at_stop = (np.abs(up) >= 29.5).mean()
    assert at_stop > 0.7                              # "almost binary" (see docs: 1.3 V band)
    assert np.all(np.diff(up) >= -1e-9)              # monotone in the command
    # hysteresis: at the same command the down sweep sits higher (play of ±0.1 V)
    mid = (np.abs(up) < 29.0) & (np.abs(down) < 29.0)
    assert mid.any()
    assert np.all(down[mid] - up[mid] > 0.5)


def test_cam_torque_disturbance_at_engine_cycle_frequency() -> None:
    # Table 3-3 / §3.6.1: the 4th-order fits show a mode at the engine-cycle frequency,
    # 8.3 Hz at 1000 rpm and 12.5 Hz at 1500 rpm (the cyclic cam-torque disturbance).
    for rpm in (1000.0, 1500.0):
        bench = HydraulicBench(rpm=rpm, oil_psi=60, params=HydraulicBenchParams(
            ).with_phaser(drift_std=0.0, noise_std=0.0))
        bench.reset(rng=np.random.default_rng(0), rpm=rpm, phase=np.array([-14.0]))
        u = np.array([bench.null_duty(-14.0)])
        n, h = 4096, 0.001
        y = np.empty(n)
        for k in range(n):
            bench.advance(u, k * h, (k + 1) * h, rpm)
            y[k] = bench.phase()[0]
        spec = np.abs(np.fft.rfft((y - y.mean()) * np.hanning(n)))
        f = np.fft.rfftfreq(n, h)
        assert f[np.argmax(spec)] == pytest.approx(rpm / 120.0, abs=0.3)


# --- closed loop: P = 0.1 validation (Fig. 3-17, 3-18) -------------------------------------

def _p_step_runs(rpm: float) -> tuple[np.ndarray, np.ndarray, list[tuple[float, int]]]:
    """True phase of the P = 0.1 V/° loop on 12° steps about -14° (the identification's
    operating point, §3.6.1), with the null duty at -14° as a constant bias."""
    bench = HydraulicBench(rpm=rpm, oil_psi=60)
    t = np.arange(int(14.0 / 0.005)) * 0.005
    r = np.where((t < 2.0) | (((t - 2.0) % 6.0) >= 3.0), -20.0, -8.0)
    res = simulate(bench, 0.1, r, duration=14.0, rpm=rpm, rng=2, initial_phase=-19.0,
                   feedforward=ConstantBias(bench.null_duty(-14.0)))
    steps = [(2.0, 1), (5.0, -1), (8.0, 1), (11.0, -1)]
    return res.time, res.phase, steps


def _t50(t: np.ndarray, x: np.ndarray) -> float:
    k = int(np.argmax(x >= 0.5 * 0.8))        # half of the ~0.8 closed-loop DC gain
    return float(t[k - 1] + (0.4 - x[k - 1]) / (x[k] - x[k - 1]) * (t[k] - t[k - 1]))


@cache
def _p_step_deviation(rpm: int) -> dict[str, tuple[float, float, float]]:
    """For ``"advance"`` and ``"retard"``: (max |bench - model|, bench final - model
    final, t50 bench - t50 model) of the mean of the two normalized bench responses in
    that direction (true phase, 2.5 s after each 12° step) against the model's
    closed-loop step response; t50 = time to 0.4 (half the ~0.8 closed-loop DC gain,
    linear interpolation), s (> 0: the bench is slower than the model)."""
    _, y, steps = _p_step_runs(float(rpm))
    gd = control.c2d(TABLE_3_3_FULL[rpm], 0.005, "zoh")
    cl = control.feedback(0.1 * gd, 1)
    n = 500
    tm = np.arange(n) * 0.005
    _, ym = control.step_response(cl, tm)
    ym = np.asarray(ym)
    out = {}
    for name, sgn in (("advance", 1), ("retard", -1)):
        resps = []
        for t0, sign in steps:
            if sign != sgn:
                continue
            i0 = round(t0 / 0.005)
            base = float(np.mean(y[i0 - 40:i0]))
            resps.append((y[i0:i0 + n] - base) * sign / 12.0)
        resp = np.mean(resps, axis=0)
        out[name] = (float(np.max(np.abs(resp - ym))),
                     float(np.mean(resp[-100:]) - np.mean(ym[-100:])),
                     _t50(tm, resp) - _t50(tm, ym))
    return out


@pytest.mark.parametrize("rpm", [1000, 1500])
def test_p_control_12deg_step_matches_identified_model(rpm: int) -> None:
    # §3.6.2, Fig. 3-17 (1000 rpm) / Fig. 3-18 (1500 rpm), 60 psi: P = 0.1 V/°, 12° steps;
    # "DC gains of both the actual system and the identified model are fairly close".
    # "Within 15 %": in each direction the mean of two bench responses (true phase,
    # normalized by the 12° step) stays within 0.15 of the Table 3-3 model's closed-loop
    # step response (P = 0.1, zoh at 5 ms; the model lumps the sampling delay) at every
    # tick of the 2.5 s after the step -- so DC (model: 0.78 / 0.82) agrees too.
    for dev, _, _ in _p_step_deviation(rpm).values():
        assert dev <= 0.15


# --- closed loop: PI (3.28) vs OCC (3.33), Table 3-4 -----------------------------------

@cache
def _table_3_4_report(rpm: float, psi: float, which: str) -> StepReport:
    """Three -20 -> 0 -> -20 cycles (3 s per level), on the measured phase (1 °CA
    resolution, as recorded by the thesis's controller)."""
    k = PI_3_28 if which == "PI" else OCC_3_33
    t = np.arange(int(23.0 / 0.005)) * 0.005
    r = np.where((t < 5.0) | (((t - 5.0) % 6.0) >= 3.0), -20.0, 0.0)
    res = simulate(HydraulicBench(rpm=rpm, oil_psi=psi), k, r, duration=23.0, rpm=rpm,
                   rng=5, initial_phase=-20.0)
    # calibrated with the metrics relative to the final response (pinned, issue 15)
    return step_metrics(res.time, res.measured, res.reference, u=res.command,
                        final="response")


def _table_3_4_row(rpm: float, psi: float, which: str) -> tuple[object, object]:
    """Advance / retard means of :func:`_table_3_4_report`."""
    rep = _table_3_4_report(rpm, psi, which)
    return rep.advance, rep.retard


def _settled_mean(rpm: float, psi: float, which: str, direction: str) -> float:
    """Mean settling time over the steps of one direction that settled (at least one)."""
    times = [s.settling_time for s in _table_3_4_report(rpm, psi, which).steps
             if s.direction == direction and s.settling_time is not None]
    assert times, f"no {direction} step settled"
    return float(np.mean(times))


@pytest.mark.parametrize(("rpm", "psi"), TABLE_3_4_POINTS)
def test_occ_overshoot_below_pi_every_row(rpm: float, psi: float) -> None:
    # Table 3-4: OCC overshoot below PI's in every row (PI 3-7°, OCC 3-4°).
    for d in (0, 1):
        pi = _table_3_4_row(rpm, psi, "PI")[d]
        occ = _table_3_4_row(rpm, psi, "OCC")[d]
        assert occ.overshoot < pi.overshoot          # type: ignore[attr-defined]


@pytest.mark.parametrize(("rpm", "psi"), TABLE_3_4_POINTS)
def test_rise_time_and_steady_oscillation(rpm: float, psi: float) -> None:
    # Table 3-4: 10-90 % rise 0.18-0.39 s (both controllers, both directions) -> 0.15-0.45;
    # §3.6.5: steady oscillation of 1 degree (one quantum) -> peak-to-peak <= 2 °CA.
    for which in ("PI", "OCC"):
        for s in _table_3_4_row(rpm, psi, which):
            assert 0.15 <= s.rise_time <= 0.45      # type: ignore[attr-defined]
            assert s.steady_oscillation <= 2.0     # type: ignore[attr-defined]


@pytest.mark.parametrize(("rpm", "psi"), TABLE_3_4_POINTS)
def test_pi_overshoot_and_settling(rpm: float, psi: float) -> None:
    # Table 3-4: PI overshoot 5-7° advancing / 3-5° retarding at 45 psi, 5-6° both ways
    # at 60 psi (-> 4-8° for the mean of the two directions); PI settling (±1 °CA),
    # adv / ret: 45 psi 2.16/2.38, 2.39/1.86, 2.01/1.91, 2.10/1.82 s; 60 psi 2.26/2.57,
    # 2.49/1.82, 1.71/1.84, 1.61/1.84 s at 900/1200/1500/1800 rpm (1.61-2.57 s -> 1-3 s,
    # both directions).  Measured (round 4, seed 5): 2.01-2.73 s (45 psi), 1.28-2.63 s
    # (60 psi; held by the oil-compliance push-on, next tests).
    adv, ret = _table_3_4_row(rpm, psi, "PI")
    mean_os = 0.5 * (adv.overshoot + ret.overshoot)  # type: ignore[attr-defined]
    assert 4.0 <= mean_os <= 8.0
    # mean over the steps that settle (±1 °CA and staying there over the last 0.25 s);
    # at 45 psi some PI steps end in a 2 °CA limit cycle that leaves the band (issue 15)
    for direction in ("advance", "retard"):
        assert 1.0 <= _settled_mean(rpm, psi, "PI", direction) <= 3.0


def test_compliance_push_on_gives_the_60_psi_settling_and_occ_overshoot() -> None:
    # Calibration round 4 (issue 13): after flow-limited travel the compressed oil of the
    # driving chamber keeps pushing the vane on (sag_gain < 0) and decays with sag_time.
    # Same three-cycle run as the Table 3-4 rows (1500 rpm, 60 psi, seed 5): with it the
    # PI settles (±1 °CA) in 1.88 / 1.98 s adv / ret (thesis Table 3-4: 1.71 / 1.84 s;
    # without it the retarding steps settle in 0.61 s) and the OCC (3.33) overshoots
    # 4.2 / 4.3° (thesis 3 / 3°; without it 0.3 / 0.4°).
    t = np.arange(int(23.0 / 0.005)) * 0.005
    r = np.where((t < 5.0) | (((t - 5.0) % 6.0) >= 3.0), -20.0, 0.0)

    def report(k: control.TransferFunction) -> StepReport:
        res = simulate(HydraulicBench(rpm=1500, oil_psi=60, params=HydraulicBenchParams(
            sag_gain={45.0: 0.0, 60.0: 0.0})), k, r, duration=23.0, rpm=1500, rng=5,
            initial_phase=-20.0)
        return step_metrics(res.time, res.measured, res.reference, final="response")

    without = report(PI_3_28).retard.settling_time
    with_push = tuple(_settled_mean(1500.0, 60.0, "PI", d) for d in ("advance", "retard"))
    assert min(with_push) >= 1.0
    assert without is not None and without < 1.0
    assert with_push[1] - without > 0.4
    occ_with = _table_3_4_row(1500.0, 60.0, "OCC")
    occ_without = report(OCC_3_33)
    assert min(s.overshoot for s in occ_with) >= 2.5     # type: ignore[attr-defined]
    assert max(occ_without.advance.overshoot, occ_without.retard.overshoot) < 1.0


def test_void_and_push_on_give_the_60_psi_pi_overshoot() -> None:
    # Calibration rounds 2 and 4: the void (cavitation at the flow limit, coasting when
    # the valve brakes) and the oil-compliance push-on are the mechanisms behind Table
    # 3-4's 60 psi PI overshoot (6° / 5° at 1500 rpm).  The same bench without either
    # overshoots less than 4°, as the linear Table 3-3 models do (test below).
    t = np.arange(int(11.0 / 0.005)) * 0.005
    r = np.where((t < 5.0) | (t >= 8.0), -20.0, 0.0)

    def mean_os(params: HydraulicBenchParams) -> float:
        res = simulate(HydraulicBench(rpm=1500, oil_psi=60, params=params), PI_3_28, r,
                       duration=11.0, rpm=1500, rng=5, initial_phase=-20.0)
        rep = step_metrics(res.time, res.measured, res.reference, final="response")
        return 0.5 * (rep.advance.overshoot + rep.retard.overshoot)

    assert mean_os(HydraulicBenchParams()) >= 4.0
    assert mean_os(HydraulicBenchParams(void_gain={45.0: 0.0, 60.0: 0.0},
                                        sag_gain={45.0: 0.0, 60.0: 0.0})) < 4.0


def test_void_coasts_only_after_flow_limited_motion() -> None:
    # Open loop, 1500 rpm, 60 psi, from -20°: a full-speed advance (5 V for 0.2 s, at the
    # flow limit) then the null command of -20°; the void lets the phase run on by up to
    # void_max = 4.5 °CA further (peak) than without it (supply sag off, see below).  A
    # small move (null + 0.3 V, well below the flow limit) is identical with and without
    # the void.
    def run(cmd: float, t_on: float, void: float) -> float:
        bench = HydraulicBench(rpm=1500, oil_psi=60, params=quiet_params(
            void_gain={45.0: 0.0, 60.0: void}, sag_gain={45.0: 0.0, 60.0: 0.0}))
        bench.reset(rng=np.random.default_rng(0), rpm=1500, phase=np.array([-20.0]))
        null = bench.null_duty(-20.0)
        peak = -20.0
        for k in range(400):
            u = cmd if k * 0.005 < t_on else null
            bench.advance(np.array([u]), 0.005 * k, 0.005 * (k + 1), 1500)
            peak = max(peak, float(bench.phase()[0]))
        return peak

    coast = run(5.0, 0.2, 0.25) - run(5.0, 0.2, 0.0)
    assert 0.5 < coast <= HydraulicBenchParams().phaser.void_max + 1e-9
    small_on, small_off = run(2.5 - 20.0 / 45.4 + 0.3, 0.2, 0.25), run(
        2.5 - 20.0 / 45.4 + 0.3, 0.2, 0.0)
    assert small_on == small_off


def test_sag_builds_only_at_the_flow_limit_and_recovers() -> None:
    # Open loop, 1500 rpm, 60 psi, from -20°: a full-speed advance (5 V for 0.2 s) builds
    # a sag of sag_gain per °CA travelled at the flow limit (negative since round 4: the
    # oil compliance pushes on), which then decays with sag_time (exp(-1) after one time
    # constant); it carries the phase further (higher peak than without it).  A small
    # move (null + 0.3 V, below the flow limit) builds none and is identical with and
    # without it.
    bp = HydraulicBenchParams()

    def run(cmd: float, sag: float, n: int = 400) -> tuple[float, list[float]]:
        bench = HydraulicBench(rpm=1500, oil_psi=60, params=quiet_params(
            sag_gain={45.0: 0.0, 60.0: sag}))
        bench.reset(rng=np.random.default_rng(0), rpm=1500, phase=np.array([-20.0]))
        null = bench.null_duty(-20.0)
        peak, sags = -20.0, []
        for k in range(n):
            u = cmd if k * 0.005 < 0.2 else null
            bench.advance(np.array([u]), 0.005 * k, 0.005 * (k + 1), 1500)
            peak = max(peak, float(bench.phase()[0]))
            sags.append(bench._core.sag)
        return peak, sags

    n_tau = round(bp.phaser.sag_time / 0.005)
    peak_on, sags = run(5.0, bp.sag_gain[60.0], n=200 + n_tau)
    peak_off, _ = run(5.0, 0.0)
    # end of the flow-limited motion: the last tick at the largest (negative: push-on) sag
    k = len(sags) - 1 - int(np.argmin(sags[::-1]))
    assert k < 200
    assert -bp.phaser.sag_max <= sags[k] < -0.05
    assert sags[k + n_tau] == pytest.approx(sags[k] * math.exp(-1.0), rel=0.01)
    assert peak_on > peak_off
    small = 2.5 - 20.0 / 45.4 + 0.3
    assert run(small, bp.sag_gain[60.0]) == run(small, 0.0)
    assert max(run(small, bp.sag_gain[60.0])[1]) == 0.0


def test_table_3_3_models_cannot_give_table_3_4_pi_overshoot_at_60_psi() -> None:
    # Why a nonlinear mechanism is needed for the 60 psi rows of Table 3-4 (PI overshoot
    # 5-6°): the *linear* Table 3-3 models (60 psi, dropping only the delay-lumping
    # numerator terms) with PI (3.28), the 0-5 V saturation, exact sampling and no
    # quantization give PI overshoots below 4° on the -20 -> 0 step (round 1's bench,
    # which follows them, gave 2.2-3.1°).  The 45 psi nominal (3.27) gives more than 5°.
    t = np.arange(int(6.0 / 0.005)) * 0.005
    r = np.where(t < 1.0, 0.0, 20.0)               # deviation from the -20° operating point

    def pi_overshoot(g: control.TransferFunction, rpm: float) -> float:
        # command limits about the null duty at -20° (2.5 V at 0°, slope 1/DC)
        u0 = 2.5 - 20.0 / float(g.dcgain())
        plant = LinearPlant(g, input_limits=(-u0, 5.0 - u0))
        res = simulate(plant, PI_3_28, r, duration=6.0, rpm=rpm, quantization=0.0)
        return step_metrics(res.time, res.phase, res.reference,
                            final="response").steps[0].overshoot

    for rpm in (1000, 1500):
        num = TABLE_3_3_FULL[rpm].num[0][0]
        g0 = control.tf([float(num[-1])], TABLE_3_3_FULL[rpm].den[0][0])
        assert pi_overshoot(g0, rpm) < 4.0
    assert pi_overshoot(control.tf([647.2], [1.0, 7.615, 20.67]), 900) > 5.0


def test_speed_change_during_run_is_supported() -> None:
    # The simulator may vary the speed; the bench re-evaluates its operating point.
    # (The PI starts with an empty integrator, so the null duty is given as a bias.)
    t = np.arange(1200) * 0.005
    rpm = 900.0 + 900.0 * t / t[-1]
    bench = HydraulicBench(rpm=900, oil_psi=45)
    res = simulate(bench, PI_3_28, -14.0, duration=6.0, rpm=rpm, initial_phase=-14.0,
                   feedforward=ConstantBias(bench.null_duty(-14.0)))
    assert np.all(np.abs(res.phase[200:] + 14.0) < 3.0)
    assert math.isfinite(float(res.phase[-1]))


@pytest.mark.parametrize(("rpm", "markov", "periods"), [(1500.0, 60, 5), (1000.0, 90, 7)])
def test_closed_loop_identification_recovers_table_3_3(rpm: float, markov: int,
                                                       periods: int) -> None:
    # The thesis's experiment on the virtual bench (Table 3-2): inverse PRBS n = 13,
    # 12° about -14°, P = 0.1 V/° (with the null-duty bias), cam phase at 4 events per
    # cycle, q = 60 / 90 Markov parameters, second-order model, controller setup (3.2),
    # approach (b).  (Periods: 4 / 6 after the transient so that every PRBS residue is
    # seen with an output every 4 / 6 ticks.)  The identified plant must match
    # Table 3-3's model in magnitude within 15 % and phase within 10° over 0.05-3 Hz.
    from vvtlab.identification import identify
    from vvtlab.signals import inverse_prbs

    r = inverse_prbs(13, amplitude=12.0, periods=periods, offset=-14.0)
    bench = HydraulicBench(rpm=rpm, oil_psi=60)
    res = simulate(bench, 0.1, r, duration=r.size * 0.005, rpm=rpm, initial_phase=-14.0,
                   feedforward=ConstantBias(bench.null_duty(-14.0)), rng=3)
    idn = identify(Record.from_arrays(r, res.event_measured, dt=0.005,
                                      output_times=res.event_times),
                   input="u", output="y", q=markov, order=2, setup="controller", controller=0.1,
                   options=(PrbsOptions(prbs_order=13), LoopOptions(approach="b")))
    w = 2 * np.pi * np.array([0.05, 0.1, 0.3, 1.0, 2.0, 3.0])
    g_id = np.array([complex(np.squeeze(idn.continuous(1j * x))) for x in w])
    g_th = np.array([complex(np.squeeze(TABLE_3_3_FULL[int(rpm)](1j * x))) for x in w])
    np.testing.assert_array_less(np.abs(np.abs(g_id) / np.abs(g_th) - 1.0), 0.15)
    np.testing.assert_array_less(np.abs(np.degrees(np.angle(g_id / g_th))), 10.0)

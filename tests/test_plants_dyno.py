"""Virtual engine dyno, intake + exhaust hydraulic phasers (thesis §3.8-3.9, SPEC §5).

Closed-loop runs sample the cam phase once per engine cycle (§3.8: "the cam phase is
calculated every engine cycle"), 1 °CA resolution, PI (3.36) vs OCC (3.40) on
-10 <-> -30 °CA steps at 1200 and 1800 rpm, motoring and combusting (Tables 3-10, 3-11).
"""

from __future__ import annotations

from functools import cache

import control
import numpy as np
import pytest

from vvtlab.metrics import StepSummary, step_metrics
from vvtlab.plants import EngineDyno, EngineDynoParams, Plant, engine_dyno_model, make_plant
from vvtlab.plants._dyno import TABLE_3_9, dyno_oil_pressure
from vvtlab.simulation import simulate

S = control.tf("s")
#: Dyno PI (3.36), printed "0.07 + 0.01s"; read as 0.07 + 0.01/s (SPEC §4.2, §9).
PI_3_36 = 0.07 + 0.01 / S
#: OCC with integrator input (3.40) as printed (e -> u; positive numerator).
OCC_3_40 = control.tf([119.2, 1083.0, 1503.0, 292.4], [1.0, 265.8, 1.43e4, 5281.0, 0.0])
CASES = [(rpm, comb) for comb in (False, True) for rpm in (1200.0, 1800.0)]


def diag(k: control.TransferFunction) -> control.StateSpace:
    """The same SISO controller on the intake and on the exhaust loop."""
    return control.append(control.ss(k), control.ss(k))


#: The alternative reading of (3.36), 0.07 + 0.1/s (a dropped "/" and a misplaced digit
#: would both give the printed "0.07 + 0.01s"); compared in one test below.
PI_ALT = 0.07 + 0.1 / S


@cache
def _run(rpm: float, combusting: bool, which: str) -> tuple[tuple[StepSummary, ...],
                                                             tuple[float, ...]]:
    """(advance, retard) summaries of intake then exhaust, and the mean |final - target|
    per cam, over three -30 -> -10 -> -30 cycles with 3 s per level."""
    k = {"PI": PI_3_36, "OCC": OCC_3_40, "PI_ALT": PI_ALT}[which]
    t = np.arange(int(23.0 / 0.005)) * 0.005
    r = np.where((t < 5.0) | (((t - 5.0) % 6.0) >= 3.0), -30.0, -10.0)
    res = simulate(EngineDyno(rpm=rpm, combusting=combusting), diag(k),
                   np.column_stack([r, r]), duration=23.0, rpm=rpm, events_per_cycle=1,
                   initial_phase=[-30.0, -30.0], rng=11)
    summaries: list[StepSummary] = []
    sse: list[float] = []
    for j in range(2):
        rep = step_metrics(res.time, res.measured[:, j], res.reference[:, j],
                           u=res.command[:, j], skip_first=True,
                           final="response")  # as calibrated (pinned, issue 15)
        summaries += [rep.advance, rep.retard]
        sse.append(float(np.mean([abs(s.final - s.target) for s in rep.steps])))
    return tuple(summaries), tuple(sse)


# --- model, protocol, errors --------------------------------------------------------------

def test_protocol_registry_and_oil_pressure() -> None:
    d = make_plant("engine-dyno", rpm=1200, combusting=True)
    assert isinstance(d, EngineDyno)
    assert isinstance(d, Plant)
    assert (d.n_inputs, d.n_outputs) == (2, 2)
    # §3.8.1: "the engine oil pressure was 40~42 psi" at 1200 and 1500 rpm
    assert dyno_oil_pressure(1200) == pytest.approx(40.0)
    assert dyno_oil_pressure(1500) == pytest.approx(42.0)
    assert d.oil_psi == pytest.approx(40.0)
    with pytest.raises(ValueError, match="oil_psi"):
        make_plant("engine-dyno", rpm=1200, oil_psi=60)


def test_bad_arguments() -> None:
    with pytest.raises(ValueError, match="rpm"):
        EngineDyno(rpm=0)
    with pytest.raises(TypeError, match="combusting"):
        EngineDyno(combusting="yes")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="params"):
        EngineDyno(params=object())  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="phaser"):
        engine_dyno_model("cam", 1200)


def test_table_3_9_models_by_subscript() -> None:
    # Table 3-9 (SPEC §9: rows 2/3 labels and subscripts swapped); vvtlab keys the models
    # by subscript: intake DC 911/34.4 = 26.5 and 1191/46.1 = 25.8 °/V, exhaust
    # 675/20.2 = 33.4 and 954/25.8 = 37.0 °/V.
    for (ph, rpm), (_, _, n0, _, a0) in TABLE_3_9.items():
        assert float(engine_dyno_model(ph, rpm).dcgain()) == pytest.approx(n0 / a0, rel=1e-12)
    intake = [TABLE_3_9[("intake", r)][2] / TABLE_3_9[("intake", r)][4] for r in (1200, 1500)]
    exhaust = [TABLE_3_9[("exhaust", r)][2] / TABLE_3_9[("exhaust", r)][4]
               for r in (1200, 1500)]
    assert max(intake) < min(exhaust)


def test_nominal_3_35_is_the_average_of_table_3_9() -> None:
    # (3.35) "was obtained by averaging all the calculated plant models": the average of
    # the four printed Table 3-9 models reproduces its denominator to 0.3 % and its
    # constant numerator term to 4 % (the thesis averaged twelve models, printed four).
    rows = np.array(list(TABLE_3_9.values()))
    mean = rows.mean(axis=0)
    num, den = engine_dyno_model().num[0][0], engine_dyno_model().den[0][0]
    assert mean[3] == pytest.approx(den[1], rel=3e-3)        # 6.92 vs 6.928
    assert mean[4] == pytest.approx(den[2], rel=3e-3)        # 31.63 vs 31.68
    assert mean[2] == pytest.approx(num[2], rel=0.04)        # 932.8 vs 900.4
    assert mean[1] == pytest.approx(num[1], rel=0.01)        # -21.55 vs -21.69


def test_small_signal_linearisation_matches_table_3_9() -> None:
    quiet = EngineDynoParams(cam_amplitude_motoring=0.0, intake_delay=0.0).with_phaser(
        hysteresis=0.0, dead_band=0.0, drift_std=0.0, noise_std=0.0)
    for rpm in (1200.0, 1350.0, 1500.0):
        d = EngineDyno(rpm=rpm, params=quiet)
        d.reset(rng=np.random.default_rng(0), rpm=rpm, phase=np.array([-20.0, -20.0]))
        u = d.null_duty([-20.0, -20.0]) + np.array([0.02, -0.01])
        y = np.empty((600, 2))
        for k in range(600):
            d.advance(u, 0.005 * k, 0.005 * (k + 1), rpm)
            y[k] = d.phase() + 20.0
        t = np.arange(601) * 0.005
        for j, (ph, du) in enumerate((("intake", 0.02), ("exhaust", -0.01))):
            _, ref = control.step_response(du * engine_dyno_model(ph, rpm), t)
            ref = np.asarray(ref)[1:]
            assert np.max(np.abs(y[:, j] - ref)) < 2e-3 * np.max(np.abs(ref))


def test_intake_transport_delay() -> None:
    # The intake phaser sees its command 12 ms late (Table 3-9's intake zeros, see docs).
    quiet = EngineDynoParams(cam_amplitude_motoring=0.0).with_phaser(drift_std=0.0,
                                                                      noise_std=0.0)
    d = EngineDyno(rpm=1200, params=quiet)
    d.reset(rng=np.random.default_rng(0), rpm=1200, phase=np.array([-20.0, -20.0]))
    u = d.null_duty([-20.0, -20.0]) + 1.0
    d.advance(u, 0.0, 0.011, 1200)
    assert d.phase()[0] == pytest.approx(-20.0, abs=1e-12)
    assert d.phase()[1] > -20.0 + 1e-4
    d.advance(u, 0.011, 0.05, 1200)
    assert d.phase()[0] > -20.0 + 1e-4


def test_combustion_disturbance_larger_than_motoring() -> None:
    # §3.8: the cyclic cam load "was much greater than ... on the VVT test bench because
    # the engine was combusting": open loop at the null duty, 2 s at 1200 rpm.
    def spread(comb: bool) -> np.ndarray:
        d = EngineDyno(rpm=1200, combusting=comb,
                       params=EngineDynoParams().with_phaser(drift_std=0.0, hysteresis=0.0))
        d.reset(rng=np.random.default_rng(0), rpm=1200, phase=np.array([-20.0, -20.0]))
        u = d.null_duty([-20.0, -20.0])
        y = np.empty((2000, 2))
        for k in range(2000):
            d.advance(u, 0.001 * k, 0.001 * (k + 1), 1200)
            y[k] = d.phase()
        return np.std(y, axis=0)

    assert np.all(spread(True) > 2.0 * spread(False))


def test_deterministic_given_seed() -> None:
    r = np.full((400, 2), -20.0)

    def run(seed: int) -> np.ndarray:
        return simulate(EngineDyno(rpm=1500, combusting=True), diag(OCC_3_40), r,
                        duration=2.0, rpm=1500, events_per_cycle=1,
                        initial_phase=[-20.0, -20.0], rng=seed).phase

    np.testing.assert_array_equal(run(1), run(1))
    assert not np.array_equal(run(1), run(2))


# --- closed loop: PI (3.36) vs OCC (3.40), Tables 3-10 and 3-11 ----------------------------

def test_occ_overshoot_much_lower_than_pi() -> None:
    # Tables 3-10 / 3-11 and §3.8.4: "the OCC controller has much less overshoot than that
    # of the PI controller ... reduces the response overshoot by more than 50 % compared to
    # the PI controller in most cases" (PI 5.6-10.6°, OCC 1.9-3.4°; below half in 14 of
    # the 16 printed rows).  Checked for intake and exhaust, advance and retard, 1200 and
    # 1800 rpm, motoring and combusting: OCC below PI in every case and below half of PI's
    # in at least 14 of the 16 (until issue 13 every case was required below half, which
    # the thesis's own rows 3-10/3-11 advance 1800 rpm exhaust do not meet either).
    n_half = 0
    for rpm, combusting in CASES:
        pi, _ = _run(rpm, combusting, "PI")
        occ, _ = _run(rpm, combusting, "OCC")
        for p, o in zip(pi, occ, strict=True):
            assert o.overshoot < p.overshoot
            n_half += int(o.overshoot < 0.5 * p.overshoot)
    assert n_half >= 14


@pytest.mark.parametrize("combusting", [False, True])
def test_occ_overshoot_below_pi_also_for_the_alternative_pi_reading(combusting: bool) -> None:
    # The conclusion does not hinge on the reading of (3.36): with 0.07 + 0.1/s the PI
    # reaches the target (mean |final - target| < 2°) and still overshoots more than twice
    # as much as the OCC, at 1200 rpm (Table 3-10 / 3-11 rows at 1200 rpm).
    pi, sse = _run(1200.0, combusting, "PI_ALT")
    occ, _ = _run(1200.0, combusting, "OCC")
    assert max(sse) < 2.0
    for p, o in zip(pi, occ, strict=True):
        assert o.overshoot < 0.5 * p.overshoot


@pytest.mark.parametrize(("rpm", "combusting"), CASES)
def test_occ_zero_steady_state_error_and_small_oscillation(rpm: float,
                                                           combusting: bool) -> None:
    # §3.8.4: "both controllers lead to zero steady-state error, with the steady-state
    # oscillation of less than 1 degree" -- for the OCC: mean |final - target| at the end
    # of the 3 s holds below 1.5 °CA (1 °CA quantization plus the cam-torque offset seen
    # at one sample per cycle) and peak-to-peak oscillation of the measurement <= 1 °CA.
    occ, sse = _run(rpm, combusting, "OCC")
    assert max(sse) < 1.5
    for s in occ:
        assert s.steady_oscillation <= 1.0 + 1e-9


@pytest.mark.parametrize(("rpm", "combusting"), CASES)
def test_pi_3_36_read_as_0_07_plus_0_01_over_s_does_not_reach_the_target(
        rpm: float, combusting: bool) -> None:
    # Under the SPEC reading of (3.36) (0.07 + 0.01/s) the PI's integrator is too weak to
    # remove the error within the thesis's 3 s holds: the thesis's "zero steady-state error"
    # does NOT hold for this reading (reported, not bent); see the linear check below.
    _, sse = _run(rpm, combusting, "PI")
    assert min(sse) > 3.0


def test_pi_3_36_reading_on_the_linear_nominal_model() -> None:
    # Same on the thesis's own nominal model (3.35), linear, 1 sample per cycle, no
    # quantization: after 3 s the PI 0.07 + 0.01/s is still > 4° short of a 20° step.
    t = np.arange(int(4.0 / 0.005)) * 0.005
    r = np.where(t < 1.0, 0.0, 20.0)
    res = simulate(engine_dyno_model(), PI_3_36, r, duration=4.0, rpm=1200,
                   events_per_cycle=1, quantization=0.0)
    assert 20.0 - float(np.mean(res.phase[-50:])) > 4.0


@pytest.mark.parametrize("combusting", [False, True])
def test_rise_within_three_engine_cycles_at_1200(combusting: bool) -> None:
    # §3.8.4: "both controllers have similar 10~90 % rising time of 2 to 3 engine cycles"
    # (Tables 3-10/3-11 at 1200 rpm: 0.2-0.3 s; one cycle is 0.1 s).
    for which in ("PI", "OCC"):
        for s in _run(1200.0, combusting, which)[0]:
            assert s.rise_time <= 3 * 0.1 + 1e-9

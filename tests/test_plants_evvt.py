"""Electric VVT physics model (thesis §4.2-4.4) and virtual EVVT bench (§4.5-4.7).

Controllers here are written from the thesis's printed formulas (the tests
compose control + simulation + plants; the plant modules themselves import
nothing but signals/io):

* PD (4.34) with a first-order derivative filter ``kd s / (TAU_D s + 1)``,
  ``TAU_D = 5 ms`` (one controller tick; Table 4-2 moves < 0.1° for 2-10 ms).
* OCC (4.37) as printed, sign flipped to ``e -> u`` (thesis prints u = -K e,
  SPEC §9).
* Bench OCC (4.43) as printed except the constant term 6.5e6 instead of the
  printed 6.7e7 (SPEC §4.1/§9: the printed value is a typo; with 6.7e7 the
  bench loop slams into the stops).
* Feedforward (4.32)-(4.33) as a tiny object with reset()/step(t, r, rpm):
  ``u_ff = rdot/6 + rpm/2`` with ``rdot = s/(TAU_FF s + 1) ref`` (Tustin,
  5 ms).  Table 4-2/4-3 use TAU_FF = 0.005 s, not the printed 0.05 s
  (SPEC §4.2, and test_printed_feedforward_filter_is_too_slow).
* The bench feedforward is half engine speed (4.38).
"""

from __future__ import annotations

import control
import numpy as np
import pytest

import vvtlab._thesis_data as _thesis_data
from vvtlab.identification import PrbsOptions
from vvtlab.io import Record
from vvtlab.plants import (
    CamTorque,
    EVVTBench,
    EVVTLinear,
    EVVTModel,
    Plant,
    evvt_linear_model,
    make_plant,
    plant_names,
)
from vvtlab.plants._evvt_bench import RPM_PER_UNIT
from vvtlab.signals import si_hcci_transition, sinusoid, steps, time_grid
from vvtlab.simulation import simulate

DT = 0.005
TAU_D = 0.005
TAU_FF = 0.005

# Thesis Table 4-2 (4 samples/cycle) and Table 4-3 (1500 rpm), error at the end
# of each engine cycle, °CA, positive = lagging behind the 40° retard: as printed, from
# vvtlab._thesis_data (columns "PD", "PD w/ ff", "OCC w/ ff" named "PD", "PD+ff", "OCC+ff").
TABLE_4_2 = {rpm: {k.replace(" w/ ", "+"): list(v) for k, v in cols.items()}
             for rpm, cols in _thesis_data.TABLE_4_2.items()}
TABLE_4_3 = {epc: {k.replace(" w/ ", "+"): list(v) for k, v in cols.items()}
             for epc, cols in _thesis_data.TABLE_4_3.items()}


def pd(kp: float, kd: float) -> control.TransferFunction:
    """kp + kd s / (TAU_D s + 1)."""
    return control.tf([kd + kp * TAU_D, kp], [TAU_D, 1.0])


# (4.37) printed: K = -(164 s^3 + 3.9e4 s^2 + 2.9e5 s + 2.8e4)/den with u = -K e
OCC_437 = control.tf([164.0, 3.9e4, 2.9e5, 2.8e4], [1.0, 298.8, 1.8e4, 3.27e5, 3.25e4])
# (4.43) printed, constant 6.5e6 (SPEC §9), rpm/°
OCC_443 = control.tf([6.35e4, 8.465e5, 1e7, 6.5e6], [1.0, 147.6, 6937.0, 8.62e4, 8.17e4])

CONTROLLERS = {"PD": pd(7.0, 0.03), "PD+ff": pd(1.0, 0.005), "OCC+ff": OCC_437}


class Feedforward:
    """(4.32)-(4.33): u_ff = (1/6) rdot + rpm/2, rdot = s/(tau s + 1) ref, Tustin."""

    def __init__(self, tau: float = TAU_FF, *, rate: bool = True) -> None:
        d = control.c2d(control.ss(control.tf([1.0, 0.0], [tau, 1.0])), DT, "tustin")
        self.a, self.b = float(d.A[0, 0]), float(d.B[0, 0])
        self.c, self.d = float(d.C[0, 0]), float(d.D[0, 0])
        self.rate = rate
        self.x = 0.0

    def reset(self) -> None:
        self.x = 0.0

    def step(self, t: float, r: float, rpm: float) -> float:
        rdot = self.c * self.x + self.d * float(r)
        self.x = self.a * self.x + self.b * float(r)
        return (rdot / 6.0 if self.rate else 0.0) + rpm / 2.0


def transition_errors(plant: Plant, name: str, rpm: float, *, epc: int = 4,
                      tau_ff: float = TAU_FF, preroll: float = 0.5,
                      quantization: float = 0.0) -> np.ndarray:
    """Table 4-2 run: y - r at the end of each of the 4 cycles after the start."""
    cyc = 120.0 / rpm
    start = preroll - preroll % cyc + cyc   # transition starts at a cycle boundary
    dur = start + 4 * cyc + 2 * DT
    t = time_grid(dur)
    r = si_hcci_transition(t, rpm=rpm, start=start, change=-40.0)
    ff = Feedforward(tau_ff, rate=name != "PD")
    res = simulate(plant, CONTROLLERS[name], r, duration=dur, rpm=rpm,
                   events_per_cycle=epc, quantization=quantization, feedforward=ff)
    idx = [round((start + i * cyc) / DT) for i in range(1, 5)]
    return res.phase[idx] - r[idx]


def table(plant_factory, rpm: float, **kw) -> dict[str, np.ndarray]:
    return {n: transition_errors(plant_factory(), n, rpm, **kw) for n in CONTROLLERS}


# ----------------------------------------------------------------------------------
# physics model: structure and blocks
# ----------------------------------------------------------------------------------

def test_linear_model_is_printed_4_35():
    g = evvt_linear_model(with_torque_input=True)
    # (4.35) as printed
    np.testing.assert_array_equal(g.A, [[0, 225, 0, -25], [0, -230, 0.1, 0],
                                        [0, -225, 0, 0], [0, 0, 0, -5]])
    np.testing.assert_array_equal(g.B, [[0, 0], [1, 0], [1, 0], [0, 1]])
    np.testing.assert_array_equal(g.C, [[6, 0, 0, 0]])
    # invariants: u -> phase is 6/s times the governor loop 225(s+0.1)/(s^2+230s+22.5)
    tf_u = control.tf(evvt_linear_model())
    ref = control.tf([6 * 225.0, 6 * 22.5], [1.0, 230.0, 22.5, 0.0])
    for w in (0.05, 1.0, 20.0, 300.0):
        assert complex(tf_u(1j * w)) == pytest.approx(complex(ref(1j * w)), rel=1e-9)
    # torque -> phase is (6/s) G_m, G_m = -5/(0.2 s + 1) (4.29)
    tf_t = control.tf(g[0, 1])
    gm = control.tf([-5.0 * 6.0], [0.2, 1.0, 0.0])
    assert complex(tf_t(2j)) == pytest.approx(complex(gm(2j)), rel=1e-9)


@pytest.mark.parametrize("feedback", ["shaft", "electrical"])
def test_physics_model_without_torque_equals_4_35(feedback):
    # Same command sequence through the RK4 physics model and the exact (4.35).
    rng = np.random.default_rng(5)
    rpm = 1500.0
    a = EVVTModel(cam_torque=CamTorque(0.0, 0.0, 0.0), governor_feedback=feedback)
    b = EVVTLinear()
    for p in (a, b):
        p.reset(rng=rng, rpm=rpm)
    t = 0.0
    worst = 0.0
    for _ in range(200):
        u = np.array([rpm / 2 + rng.normal(0.0, 20.0)])
        h = float(rng.uniform(0.001, 0.005))
        a.advance(u, t, t + h, rpm)
        b.advance(u, t, t + h, rpm)
        t += h
        worst = max(worst, abs(a.phase()[0] - b.phase()[0]))
    assert worst < 1e-6


def test_kinematics_4_31_and_governor_dc():
    # u = rpm/2 + 10 rpm: governor DC gain 1 (PI), phase rate -> 6 * 10 °CA/s (4.31).
    # The PI zero at 0.1 rad/s leaves a 2.2 % creep with a 10 s time constant, so
    # wait 60 s (coarser internal step; RK4 is accurate to 1e-6 here).
    p = EVVTModel(cam_torque=CamTorque(0.0, 0.0, 0.0), fine_step=0.002)
    p.reset(rng=np.random.default_rng(0), rpm=2000.0)
    p.advance(np.array([1010.0]), 0.0, 60.0, 2000.0)
    ph0 = p.phase()[0]
    p.advance(np.array([1010.0]), 60.0, 61.0, 2000.0)
    assert p.phase()[0] - ph0 == pytest.approx(60.0, rel=2e-3)
    assert p.motor_speed() == pytest.approx(1010.0, abs=0.02)


def test_cam_torque_profile_fig_4_5():
    cam = CamTorque()
    ang = np.linspace(0.0, 720.0, 7201)[:-1]
    tq = cam.evaluate(ang)
    # vectorised and scalar agree
    assert tq[1234] == pytest.approx(cam(float(ang[1234])))
    # four cylinders 180° apart: period 180 °CA; mean = 4 * friction
    np.testing.assert_allclose(tq, cam.evaluate(ang + 180.0), atol=1e-9)
    assert tq.mean() == pytest.approx(cam.mean, abs=5e-3)   # grid error at the steps
    assert cam.mean == pytest.approx(2.0)
    # preload step: a jump of 2 * preload * (number of overlapping windows) at window centre
    single = CamTorque(friction=0.0, n_cylinders=1)
    assert single(119.999) - single(120.001) == pytest.approx(2 * single.preload, abs=1e-3)
    assert single(300.0) == 0.0          # valve closed: base circle, no load
    with pytest.raises(ValueError, match="lift_duration"):
        CamTorque(lift_duration=720.0)
    with pytest.raises(ValueError, match="n_cylinders"):
        CamTorque(n_cylinders=0)


def test_governor_feedback_changes_torque_rejection():
    # (4.29): mean cam torque -> -5 rpm/N·m of motor speed when it bypasses the
    # governor ("electrical", as in (4.35)); the shaft-speed governor's integral
    # rejects it.  Start both at the no-torque equilibrium, then load 1 N·m.
    rpm = 1500.0
    torque = CamTorque(friction=0.25, profile=0.0, preload=0.0)  # 1 N·m total
    out, dip = {}, {}
    for fb in ("shaft", "electrical"):
        p = EVVTModel(cam_torque=CamTorque(0.0, 0.0, 0.0), governor_feedback=fb,
                      fine_step=0.002)
        p.reset(rng=np.random.default_rng(0), rpm=rpm)
        p.cam_torque = torque
        p.advance(np.array([rpm / 2]), 0.0, 1.0, rpm)
        dip[fb] = p.motor_speed() - rpm / 2
        p.advance(np.array([rpm / 2]), 1.0, 40.0, rpm)
        out[fb] = p.motor_speed() - rpm / 2
    # shaft: -25 s/(s^2 + 230 s + 22.5) per N·m -> about -25/230 = -0.11 rpm, then back to 0
    assert dip["shaft"] == pytest.approx(-25.0 / 230.0, rel=0.1)
    assert out["shaft"] == pytest.approx(0.0, abs=0.005)
    assert out["electrical"] == pytest.approx(-5.0, abs=1e-3)


def test_hold_with_default_cam_torque_is_quiet():
    # With the shaft governor started at its equilibrium the cyclic cam torque
    # only ripples the phase: < 0.05 °CA over 2 s at 1500 rpm.
    p = EVVTModel()
    p.reset(rng=np.random.default_rng(0), rpm=1500.0, phase=np.array([10.0]))
    lo, hi = 10.0, 10.0
    for k in range(400):
        p.advance(np.array([750.0]), k * DT, (k + 1) * DT, 1500.0)
        lo, hi = min(lo, p.phase()[0]), max(hi, p.phase()[0])
    assert hi - lo < 0.05


def test_bad_parameters_are_named():
    with pytest.raises(ValueError, match="governor_feedback"):
        EVVTModel(governor_feedback="motor")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="cam_torque"):
        EVVTModel(cam_torque=3.0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="time_constant"):
        EVVTModel(time_constant=0.0)
    with pytest.raises(ValueError, match="phase_range"):
        EVVTModel(phase_range=(10.0, 0.0))
    with pytest.raises(ValueError, match="rpm"):
        EVVTModel().reset(rpm=-1.0)
    with pytest.raises(ValueError, match="oil"):
        EVVTBench(oil="SAE 40")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="top_speed"):
        EVVTBench(top_speed=-3.0)


def test_registry_and_protocol():
    names = plant_names()
    for n in ("evvt-model", "evvt-linear", "evvt-bench"):
        assert n in names
    for p in (make_plant("evvt-model", rpm=1500), make_plant("evvt-linear"),
              make_plant("evvt-bench", oil="SAE 30")):
        assert isinstance(p, Plant)
    bench = make_plant("evvt_bench", oil="SAE 30")
    assert bench.top_speed == pytest.approx(750 + 30 * RPM_PER_UNIT)
    with pytest.raises(ValueError, match="oil_psi"):
        make_plant("evvt-bench", oil_psi=60)


def test_phase_stops():
    p = EVVTModel(phase_range=(0.0, 45.0))
    p.reset(rng=np.random.default_rng(0), rpm=1500.0, phase=np.array([40.0]))
    p.advance(np.array([900.0]), 0.0, 1.0, 1500.0)
    assert p.phase()[0] == 45.0
    b = EVVTBench()
    b.reset(rng=np.random.default_rng(0), rpm=1500.0, phase=np.array([5.0]))
    b.advance(np.array([-3000.0]), 0.0, 2.0, 1500.0)
    assert b.phase()[0] == 0.0


# ----------------------------------------------------------------------------------
# Table 4-2 / 4-3 on the physics model
# ----------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def table_4_2():
    return {rpm: table(EVVTModel, rpm) for rpm in (1500, 2000)}


@pytest.mark.parametrize("rpm", [1500, 2000])
def test_table_4_2_occ_ff_has_smallest_mean_error(table_4_2, rpm):
    got = table_4_2[rpm]
    mean = {k: float(np.mean(np.abs(v))) for k, v in got.items()}
    print(rpm, {k: np.round(v, 2).tolist() for k, v in got.items()}, mean)
    assert mean["OCC+ff"] < mean["PD+ff"] < mean["PD"]
    # thesis's own means (Table 4-2) have the same ordering
    thesis = {k: float(np.mean(np.abs(v))) for k, v in TABLE_4_2[rpm].items()}
    assert thesis["OCC+ff"] < thesis["PD+ff"] < thesis["PD"]


def test_table_4_2_within_1p5_deg_at_1500(table_4_2):
    got = table_4_2[1500]
    for name, thesis in TABLE_4_2[1500].items():
        diff = np.abs(got[name] - np.array(thesis))
        print(name, np.round(got[name], 2).tolist(), "thesis", thesis,
              "max diff", round(float(diff.max()), 2))
        assert diff.max() <= 1.5, name


def test_table_4_2_conclusion_survives_1deg_quantization():
    # The thesis's Simulink study has no sensor resolution; with the benches' 1 °CA
    # the 1500 rpm rows move by < 0.3° and the conclusions stand.
    got = table(EVVTModel, 1500, quantization=1.0)
    mean = {k: float(np.mean(np.abs(v))) for k, v in got.items()}
    print({k: np.round(v, 2).tolist() for k, v in got.items()}, mean)
    assert mean["OCC+ff"] < mean["PD+ff"] < mean["PD"]
    for name, thesis in TABLE_4_2[1500].items():
        assert np.max(np.abs(got[name] - np.array(thesis))) <= 1.5, name


def test_table_4_2_pd_row_at_2000_rpm_is_a_reported_difference(table_4_2):
    # The thesis's 2000 rpm PD row (+2.8 in cycle 1) shows *less* lag than at
    # 1500 rpm (+3.5) for a ramp that is 4/3 as fast.  For the type-1 loop
    # (plant integrator, PD K1 = 7 + 0.03 s) the ramp lag grows with the ramp
    # rate (steady lag = rate / (6*7) s), so vvtlab does not reproduce that
    # row; this test pins the physically expected ordering, not the thesis value.
    pd1500, pd2000 = table_4_2[1500]["PD"], table_4_2[2000]["PD"]
    assert pd2000[0] > pd1500[0]
    assert pd2000[0] - TABLE_4_2[2000]["PD"][0] > 2.0   # the reported difference


@pytest.mark.parametrize("epc", [8, 16])
def test_table_4_3_occ_ff_stays_best(epc):
    got = table(EVVTModel, 1500, epc=epc)
    mean = {k: float(np.mean(np.abs(v))) for k, v in got.items()}
    print(epc, {k: np.round(v, 2).tolist() for k, v in got.items()}, mean)
    assert mean["OCC+ff"] < mean["PD+ff"] < mean["PD"]
    # with feedforward the thesis's rows are matched to within 1.5° (Table 4-2's bar)
    for name in ("PD+ff", "OCC+ff"):
        assert np.max(np.abs(got[name] - np.array(TABLE_4_3[epc][name]))) <= 1.5


def test_printed_feedforward_filter_is_too_slow():
    # SPEC §4.2: with the printed 0.05 s filter (4.33) the feedforward lags the
    # 40°/3-cycle ramp; cycle-1 errors come out 6-10°, not Table 4-2's ~1°.
    for name in ("PD+ff", "OCC+ff"):
        e = transition_errors(EVVTModel(), name, 1500, tau_ff=0.05)
        assert e[0] > 5.0


def test_cam_torque_sensitivity():
    """How Table 4-2 (1500 rpm) depends on the cam torque (docs/plants.md)."""
    base = table(lambda: EVVTModel(cam_torque=CamTorque(0.0, 0.0, 0.0)), 1500)
    # shaft governor: mean rejected, ripple filtered -> < 0.1° even for 4x the defaults
    strong = table(lambda: EVVTModel(cam_torque=CamTorque(friction=2.0, profile=20.0,
                                                         preload=6.0)), 1500)
    for name in CONTROLLERS:
        assert np.max(np.abs(strong[name] - base[name])) < 0.1
    # (4.35)-style governor: the mean torque T bypasses the speed loop and offsets the
    # settled phase by -(5 T)/K(0) (K(0) = 7, 1, 2.8e4/3.25e4) -> 0.1 N·m total already
    # shifts PD+ff by 0.5°.  Check the shift against that formula (loop settled first).
    k0 = {"PD": 7.0, "PD+ff": 1.0, "OCC+ff": 2.8e4 / 3.25e4}
    mean_t = 0.1
    cam = CamTorque(friction=mean_t / 4, profile=0.0, preload=0.0)   # the mean alone
    for name in CONTROLLERS:
        e0 = transition_errors(EVVTModel(cam_torque=CamTorque(0, 0, 0),
                                         governor_feedback="electrical"), name, 1500,
                               preroll=3.0)
        e1 = transition_errors(EVVTModel(cam_torque=cam, governor_feedback="electrical"),
                               name, 1500, preroll=3.0)
        shift = float(np.mean(e1 - e0))
        print(name, "shift", round(shift, 3), "formula", round(-5.0 * mean_t / k0[name], 3))
        # 10 %: the governor's PI zero at 0.1 rad/s leaves a 10 s creep in the settling
        assert shift == pytest.approx(-5.0 * mean_t / k0[name], rel=0.1, abs=0.01), name


# ----------------------------------------------------------------------------------
# EVVT bench (§4.5-4.7)
# ----------------------------------------------------------------------------------

class HalfEngineSpeed:
    """(4.38): feedforward = half engine speed."""

    def reset(self) -> None:
        pass

    def step(self, t: float, r: float, rpm: float) -> float:
        return rpm / 2.0


def rise_10_90(t: np.ndarray, y: np.ndarray, y0: float, y1: float) -> float:
    f = (y - y0) / (y1 - y0)
    return float(t[np.argmax(f >= 0.9)] - t[np.argmax(f >= 0.1)])


def test_bench_oil_viscosity_section_4_7():
    # 20° advance step, OCC (4.43), 1500 rpm, 25 °C: thesis rise 0.30 s (SAE 5W20,
    # motor ≈50 units above 750 rpm) vs 0.48 s (SAE 30, ≈30 units).  The 5W20 cap is
    # calibrated on the 0.30 s; the SAE 30 value follows from the 30/50 cap ratio.
    dur = 1.5
    t = time_grid(dur)
    r = steps(t, [10.0, 30.0], [0.2])
    got = {}
    for oil, thesis_rise, units in (("SAE 5W20", 0.30, 50.0), ("SAE 30", 0.48, 30.0)):
        res = simulate(EVVTBench(oil=oil), OCC_443, r, duration=dur, rpm=1500,
                       feedforward=HalfEngineSpeed(), initial_phase=10.0,
                       record_states=True)
        rise = rise_10_90(res.time, res.phase, 10.0, 30.0)
        top = float(np.max(res.states[:, 1])) / RPM_PER_UNIT
        got[oil] = rise
        print(oil, "rise", rise, "thesis", thesis_rise, "max speed units", round(top, 1))
        assert rise == pytest.approx(thesis_rise, rel=0.2)
        assert top == pytest.approx(units, rel=0.1)
    assert got["SAE 30"] / got["SAE 5W20"] > 1.35     # thesis: 1.6 times slower


def _bench_step(ctrl, rpm: float):
    dur = 4.5
    t = time_grid(dur)
    r = steps(t, [10.0, 30.0, 10.0], [0.5, 2.5])
    res = simulate(EVVTBench(), ctrl, r, duration=dur, rpm=rpm,
                   feedforward=HalfEngineSpeed(), initial_phase=10.0)
    adv = (res.time >= 0.5) & (res.time < 2.5)
    ret = res.time >= 2.5
    return {"os_adv": float(res.phase[adv].max() - 30.0),
            "os_ret": float(10.0 - res.phase[ret].min()),
            "rise_adv": rise_10_90(res.time[adv], res.phase[adv], 10.0, 30.0),
            "final_adv": float(res.measured[adv][-1] - 30.0),
            "final_ret": float(res.measured[ret][-1] - 10.0)}


def test_bench_square_wave_p80_vs_occ_fig_4_10():
    # Fig. 4-10 (10 <-> 30°): both reach zero steady-state error; at 1000 rpm P
    # overshoots ~3.5° advancing and OCC ~20 % less; at 1500 rpm P overshoots
    # about 1°; rise times P vs OCC almost identical at 1000 rpm.
    m = {(n, rpm): _bench_step(k, rpm) for n, k in (("P", 80.0), ("OCC", OCC_443))
         for rpm in (1000, 1500)}
    for k, v in m.items():
        print(k, {a: round(b, 2) for a, b in v.items()})
        assert abs(v["final_adv"]) <= 1.0 and abs(v["final_ret"]) <= 1.0
    assert 2.5 <= m["P", 1000]["os_adv"] <= 7.0
    assert m["OCC", 1000]["os_adv"] < m["P", 1000]["os_adv"]
    assert m["P", 1500]["os_adv"] <= 2.0
    assert m["OCC", 1000]["rise_adv"] == pytest.approx(m["P", 1000]["rise_adv"], rel=0.2)


def test_bench_trajectory_p80_vs_occ_fig_4_11():
    # Fig. 4-11: 20° advance in 3 cycles; OCC less overshoot than P at 1000 rpm,
    # both low at 1500 rpm, OCC faster (smaller tracking error) at both speeds.
    for rpm in (1000, 1500):
        cyc = 120.0 / rpm
        dur = 2.5
        t = time_grid(dur)
        r = si_hcci_transition(t, rpm=rpm, start=0.5, initial=10.0, change=20.0)
        out = {}
        for n, k in (("P", 80.0), ("OCC", OCC_443)):
            res = simulate(EVVTBench(), k, r, duration=dur, rpm=rpm,
                           feedforward=HalfEngineSpeed(), initial_phase=10.0)
            idx = [round((0.5 + i * cyc) / DT) for i in (1, 2, 3, 4)]
            out[n] = (float(res.phase.max() - 30.0),
                      float(np.mean(np.abs(res.phase[idx] - r[idx]))))
        print(rpm, out)
        assert out["OCC"][1] < out["P"][1]
        if rpm == 1000:
            assert out["OCC"][0] < out["P"][0]
        else:
            assert out["P"][0] < 2.0 and out["OCC"][0] < 2.0


def _gain_phase(ctrl, rpm: float, f: float) -> tuple[float, float]:
    per = 1.0 / f
    n_per = 2 if f < 0.5 else 4
    dur = (n_per + 1) * per
    t = time_grid(dur)
    r = sinusoid(t, amplitude=10.0, frequency=f, mean=20.0)
    res = simulate(EVVTBench(), ctrl, r, duration=dur, rpm=rpm,
                   feedforward=HalfEngineSpeed(), initial_phase=20.0)
    m = res.time >= dur - n_per * per
    tt = res.time[m]
    x = np.c_[np.sin(2 * np.pi * f * tt), np.cos(2 * np.pi * f * tt), np.ones_like(tt)]
    a, b, _ = np.linalg.lstsq(x, res.phase[m], rcond=None)[0]
    return float(np.hypot(a, b) / 10.0), float(-np.degrees(np.arctan2(b, a)))


def test_bench_frequency_response_table_4_5_trends():
    # Table 4-5 (10° around 20°): gain ≈ 1 at low frequency; OCC has less phase
    # lag than P; at 1000 rpm the loop overshoots near 1 Hz (1.18 at 0.8 Hz, 1.33 at
    # 1 Hz), at 1500 rpm it does not (<= 1.02); gain has decayed by 2 Hz at 1500 rpm
    # (0.60).
    res = {(n, rpm, f): _gain_phase(k, rpm, f)
           for n, k in (("P", 80.0), ("OCC", OCC_443))
           for rpm in (1000, 1500) for f in (0.1, 0.4, 1.0, 2.0)}
    for k, v in sorted(res.items()):
        print(k, np.round(v, 2))
    for rpm in (1000, 1500):
        for n in ("P", "OCC"):
            assert res[n, rpm, 0.1][0] == pytest.approx(1.0, abs=0.06)
        for f in (0.4, 1.0):
            assert res["OCC", rpm, f][1] < res["P", rpm, f][1]
    assert res["P", 1000, 1.0][0] > 1.1 and res["OCC", 1000, 1.0][0] > 1.1
    assert max(res[n, 1500, f][0] for n in ("P", "OCC") for f in (0.1, 0.4, 1.0)) < 1.05
    assert res["P", 1500, 2.0][0] < 0.8


def test_bench_small_signal_model_vs_4_39():
    # The bench's small-signal model vs the identified nominal (4.39) (°/1000 rpm ->
    # divide by 1000): same shape in the 0.4-3 Hz band (phase within 30° after
    # removing the ~17.5 ms sampling delay (4.39) lumps at 20 ms sampling), gain
    # KAPPA / 0.046 = 1.5 times higher by calibration (see KAPPA's note).
    g439 = control.tf([-9.72, 139.0, 5760.0, 5785.0], [1.0, 12.17, 158.9, -62.33, 11.2]) / 1000
    gb = EVVTBench().linear_model(1500.0)
    ratios, dph = [], []
    for f in np.linspace(0.4, 3.0, 14):
        w = 2 * np.pi * f
        a = complex(gb(1j * w)) * np.exp(-1j * w * 0.0175)
        b = complex(g439(1j * w))
        ratios.append(abs(a) / abs(b))
        dph.append(np.degrees(np.angle(a / b)))
    print("gain ratio", np.round(ratios, 2), "phase diff", np.round(dph, 1))
    assert 1.0 < min(ratios) and max(ratios) < 2.3
    assert max(abs(x) for x in dph) < 30.0


# ----------------------------------------------------------------------------------
# composition with the design and identification packages
# ----------------------------------------------------------------------------------

def test_table_4_2_with_design_package_controllers():
    # The design package's (4.34) PDs, its re-designed OCC (4.37) (q-iteration on
    # (4.35), Ybar = 70, SPEC §4.1) and its EVVTFeedforward (tau = 0.005 s) give the
    # same conclusions on the physics model as the printed controllers above.
    from vvtlab.design import EVVTFeedforward, thesis_baseline, thesis_controller

    ctrls = {"PD": thesis_baseline("4.34-K1", tau=TAU_D),
             "PD+ff": thesis_baseline("4.34-K2", tau=TAU_D),
             "OCC+ff": thesis_controller("4.37")}
    for rpm in (1500, 2000):
        cyc = 120.0 / rpm
        start = 0.5 - 0.5 % cyc + cyc
        dur = start + 4 * cyc + 2 * DT
        t = time_grid(dur)
        r = si_hcci_transition(t, rpm=rpm, start=start, change=-40.0)
        idx = [round((start + i * cyc) / DT) for i in range(1, 5)]
        got = {}
        for name, k in ctrls.items():
            ff = EVVTFeedforward(tau=TAU_FF, gain=0.0 if name == "PD" else 1.0 / 6.0)
            res = simulate(EVVTModel(), k, r, duration=dur, rpm=rpm, quantization=0.0,
                           feedforward=ff)
            got[name] = res.phase[idx] - r[idx]
        mean = {k: float(np.mean(np.abs(v))) for k, v in got.items()}
        print(rpm, {k: np.round(v, 2).tolist() for k, v in got.items()})
        assert mean["OCC+ff"] < mean["PD+ff"] < mean["PD"]
        if rpm == 1500:
            for name, thesis in TABLE_4_2[1500].items():
                assert np.max(np.abs(got[name] - np.array(thesis))) <= 1.5, name


@pytest.mark.parametrize("rpm", [1000, 1500])
def test_bench_closed_loop_identification_table_4_4(rpm):
    # Table 4-4 / (4.39): PRBS order 13 reference, 10° around 20°, P = 70, feedforward
    # half engine speed, 4 samples/cycle (30 ms at 1000 rpm, 20 ms at 1500 rpm),
    # 100 Markov parameters, order 4, controller setup.  vvtlab's identify needs
    # every PRBS residue visited (p = 6 at 1000 rpm -> 4 inverse periods, p = 4 ->
    # 3), longer than the thesis's 81.9 s.  The identified plant must match the
    # bench's small-signal model where the PRBS excites it well (0.5-3 Hz).
    from vvtlab.identification import identify
    from vvtlab.signals import inverse_prbs

    periods = 4 if rpm == 1000 else 3
    r = 20.0 + inverse_prbs(13, 10.0, periods=periods)
    res = simulate(EVVTBench(), 70.0, r, duration=r.size * DT, rpm=rpm,
                   feedforward=HalfEngineSpeed(), initial_phase=20.0)
    idn = identify(Record.from_arrays(r, res.event_measured, dt=DT, output_times=res.event_times),
                   input="u", output="y", q=100, order=4, setup="controller", controller=70.0,
                   options=PrbsOptions(prbs_order=13))
    gi = idn.continuous if idn.continuous is not None else idn.model
    gb = EVVTBench().linear_model(rpm)
    for f in (0.5, 1.0, 2.0, 3.0):
        w = 2 * np.pi * f
        zi = complex(gi(1j * w)) if gi.dt == 0 else complex(gi(np.exp(1j * w * gi.dt)))
        zb = complex(gb(1j * w))
        print(rpm, f, "identified |G|w", round(abs(zi) * w, 4), "bench", round(abs(zb) * w, 4),
              "phase diff", round(float(np.degrees(np.angle(zi / zb))), 1))
        assert 0.75 < abs(zi) / abs(zb) < 1.3
        assert abs(np.degrees(np.angle(zi / zb))) < 15.0

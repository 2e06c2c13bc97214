"""Baselines, discretization, feedforward, LPV family and gain scheduling."""

from __future__ import annotations

import control
import numpy as np
import pytest

from vvtlab.design import (
    DiscreteController,
    EVVTFeedforward,
    GainScheduledController,
    HalfSpeedFeedforward,
    discretize,
    lpv_occ_schedule,
    lpv_plant,
    pd_controller,
    pi_controller,
    pid_controller,
    thesis_baseline,
    thesis_occ,
)


def _freqresp(sys, w):
    return np.asarray(control.frequency_response(sys, w).complex).ravel()


# ---------------------------------------------------------------------------
# Baselines
# ---------------------------------------------------------------------------

def test_pid_transfer_function():
    w = np.array([0.1, 1.0, 10.0, 100.0])
    s = 1j * w
    k = pid_controller(0.7, 0.3, 0.02, tau=0.004)
    np.testing.assert_allclose(_freqresp(k, w), 0.7 + 0.3 / s + 0.02 * s / (0.004 * s + 1),
                               rtol=1e-12)
    assert pid_controller(80.0).nstates == 0
    assert pi_controller(0.2, 0.1).nstates == 1 and pd_controller(7, 0.03).nstates == 1


def test_thesis_baselines():
    w = np.array([0.5, 5.0])
    s = 1j * w
    # (3.28) bench PI 0.2 + 0.1/s
    np.testing.assert_allclose(_freqresp(thesis_baseline("3.28"), w), 0.2 + 0.1 / s,
                               rtol=1e-12)
    # (3.36) printed "0.07 + 0.01s", read as the PI 0.07 + 0.01/s (SPEC §9)
    np.testing.assert_allclose(_freqresp(thesis_baseline("3.36"), w), 0.07 + 0.01 / s,
                               rtol=1e-12)
    # (4.34) K1 = 7 + 0.03 s with the default 5 ms derivative filter
    np.testing.assert_allclose(_freqresp(thesis_baseline("4.34-K1"), w),
                               7 + 0.03 * s / (0.005 * s + 1), rtol=1e-12)
    assert control.dcgain(thesis_baseline("4.40")) == pytest.approx(80.0)


def test_baseline_errors():
    with pytest.raises(ValueError, match="tau"):
        pd_controller(1.0, 0.1, tau=0.0)
    with pytest.raises(ValueError, match="kp"):
        pid_controller(float("nan"))
    with pytest.raises(ValueError, match="eq"):
        thesis_baseline("9.99")


# ---------------------------------------------------------------------------
# Discretization
# ---------------------------------------------------------------------------

def test_tustin_is_the_bilinear_image():
    k = thesis_occ("3.33").controller
    T = 0.005
    kd = discretize(k, T, method="tustin")
    assert kd.dt == T
    w = np.array([0.3, 3.0, 30.0, 300.0])  # rad/s, below Nyquist 628
    z = np.exp(1j * w * T)
    s = 2 / T * (z - 1) / (z + 1)
    expected = np.array([complex(np.squeeze(control.evalfr(k, x))) for x in s])
    np.testing.assert_allclose(_freqresp(kd, w), expected, rtol=1e-9)


def test_tustin_prewarp_exact_at_frequency():
    k = pi_controller(0.2, 0.1) * control.ss(control.tf([1.0], [0.05, 1.0]))
    w0 = 200.0
    kd = discretize(k, 0.005, method="tustin", prewarp_frequency=w0)
    np.testing.assert_allclose(_freqresp(kd, [w0]), _freqresp(k, [w0]), rtol=1e-10)


def test_zoh_matches_step_response_at_samples():
    k = control.ss(control.tf([3.0, 2.0], [1.0, 4.0, 5.0]))
    kd = discretize(k, 0.005, method="zoh")
    t = np.arange(200) * 0.005
    yc = np.squeeze(control.step_response(k, t).outputs)
    yd = DiscreteController(kd).run(np.ones(200))
    np.testing.assert_allclose(yd, yc, atol=1e-9)


def test_discrete_controller_matches_forced_response():
    kd = discretize(thesis_occ("3.31").controller, 0.005)
    e = np.random.default_rng(3).normal(size=300)
    u_ref = np.squeeze(control.forced_response(kd, U=e).outputs)
    dc = DiscreteController(kd)
    np.testing.assert_allclose(dc.run(e), u_ref, rtol=1e-10, atol=1e-12)
    dc.reset()
    assert dc.step(e[0]) == pytest.approx(u_ref[0])


def test_discretize_errors():
    k = pi_controller(0.2, 0.1)
    with pytest.raises(ValueError, match="method"):
        discretize(k, 0.005, method="euler")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="dt"):
        discretize(k, 0.0)
    with pytest.raises(ValueError, match="already discrete"):
        discretize(discretize(k, 0.005), 0.01)
    with pytest.raises(TypeError, match="discrete"):
        DiscreteController(k)


# ---------------------------------------------------------------------------
# Feedforward
# ---------------------------------------------------------------------------

def test_evvt_feedforward_on_a_ramp():
    # ramp of 40 °/s (the SI-HCCI transition's first cycle is 20° in 80 ms = 250 °/s;
    # any slope works): u_ff -> slope/6 + rpm/2 once the filter has settled.
    for tau in (0.005, 0.05):
        ff = EVVTFeedforward(tau=tau)
        ff.reset()
        t = np.arange(400) * 0.005
        r = 10.0 + 40.0 * t
        u = np.array([ff.step(ti, ri, 1500.0) for ti, ri in zip(t, r, strict=True)])
        assert u[0] == pytest.approx(750.0, abs=1e-9)  # starts in steady state
        assert u[-1] == pytest.approx(40.0 / 6.0 + 750.0, abs=1e-6)
        # lag: 63 % of the slope term reached after about tau
        k63 = int(np.argmax(u - 750.0 >= 0.632 * 40.0 / 6.0))
        assert abs(k63 * 0.005 - tau) <= 0.0051


def test_feedforward_tick_checks_and_half_speed():
    ff = EVVTFeedforward()
    ff.reset()
    ff.step(0.0, 0.0, 1000.0)
    with pytest.raises(ValueError, match="once per tick"):
        ff.step(0.02, 0.0, 1000.0)
    ff.reset()
    assert ff.step(5.0, 3.0, 1000.0) == pytest.approx(500.0)
    h = HalfSpeedFeedforward()
    h.reset()
    assert h.step(0.0, 20.0, 1500.0) == 750.0
    assert h.step(0.005, 20.0, 1000.0) == 500.0
    with pytest.raises(ValueError, match="tau"):
        EVVTFeedforward(tau=0.0)
    # the simulator passes r as a (1,) array
    ff.reset()
    assert ff.step(0.0, np.array([20.0]), np.float64(1500.0)) == pytest.approx(750.0)
    with pytest.raises(ValueError, match="rpm"):
        h.step(0.01, 0.0, [1.0, 2.0])


# ---------------------------------------------------------------------------
# LPV family and gain scheduling
# ---------------------------------------------------------------------------

def test_lpv_family_gains():
    # (3.34): common DC gain (0.0859049 - 0.0608905)/(1 - 1.954698 + 0.955255) = 44.9 °/V;
    # Table 3-5 scales it: 0.70 at 900 rpm/45 psi, 0.98 at 1500 rpm/60 psi (SPEC §5).
    bracket = (0.0859049 - 0.0608905) / (1 - 1.954698 + 0.955255)
    assert bracket == pytest.approx(44.9, abs=0.05)
    assert control.dcgain(lpv_plant(900, 45)) == pytest.approx(0.70 * bracket, rel=1e-9)
    g60 = (0.0614708 - 0.0364564) / (1 - 1.954698 + 0.955255)
    assert control.dcgain(lpv_plant(1500, 60)) == pytest.approx(0.98 * g60, rel=1e-9)
    # 1200 rpm is halfway between the 900 and 1500 rpm gains
    assert control.dcgain(lpv_plant(1200, 45)) == pytest.approx(0.71 * bracket, rel=1e-9)
    poles = np.sort(np.abs(lpv_plant(1800, 52).poles()))
    np.testing.assert_allclose(poles ** 2, [0.955255, 0.955255], rtol=1e-9)
    with pytest.raises(ValueError, match="rpm"):
        lpv_plant(2500, 45)
    with pytest.raises(ValueError, match="oil_psi"):
        lpv_plant(1500, 30)
    assert control.dcgain(lpv_plant(2000, 45, extrapolate=True)) > 0


def test_gain_schedule_over_speed_and_pressure():
    result = lpv_occ_schedule(ybar=20.0)
    sched, designs = result.controller, result.designs
    assert len(designs) == 6 and all(d.converged for d in designs.values())
    w = np.array([1.0, 10.0, 100.0])
    for (rpm, psi), d in designs.items():  # exact at the grid points
        np.testing.assert_allclose(_freqresp(sched.at(rpm, psi), w),
                                   _freqresp(d.controller, w), rtol=1e-7)
    for rpm, psi in [(1200.0, 52.0), (1650.0, 45.0), (900.0, 58.0)]:
        T = control.feedback(lpv_plant(rpm, psi) * sched.at(rpm, psi), 1)
        assert np.abs(T.poles()).max() < 1.0  # stable in between
        assert float(np.real(control.dcgain(T))) == pytest.approx(1.0, abs=1e-6)
    # stepping at a fixed operating point equals the frozen LTI controller
    sched.schedule(1200.0, 52.0)
    sched.reset()
    e = np.random.default_rng(0).normal(size=100)
    u = np.array([sched.step(x) for x in e])
    ref = DiscreteController(sched.at(1200.0, 52.0)).run(e)
    np.testing.assert_allclose(u, ref, rtol=1e-10, atol=1e-12)


def test_gain_schedule_validation():
    k = discretize(pi_controller(0.2, 0.1), 0.005)
    with pytest.raises(ValueError, match="lacks"):
        GainScheduledController([900.0, 1500.0], [45.0], {(900.0, 45.0): k})
    with pytest.raises(TypeError, match="discrete"):
        GainScheduledController([900.0], [45.0], {(900.0, 45.0): pi_controller(0.2, 0.1)})

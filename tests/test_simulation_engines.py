"""The compiled engine gives the reference engine's run (issue 26).

``simulate(..., engine="compiled")`` runs the tick loop compiled by numba;
``engine="python"`` the pure-Python reference loop.  For every plant the compiled
engine runs, both give the same run to <= 1e-12 °CA / V in every result array (the
issue's bound: far below the 1e-6 °CA anything downstream resolves, and above the
rounding differences of a matrix product summed in another order, ~1e-14 on these
magnitudes).  The single-channel loops are in fact bit-identical (the compiled loop
sums in the reference's order), and the tests say so where it holds.
"""

from __future__ import annotations

import functools
from typing import Any

import control as ct
import numpy as np
import pytest

from vvtlab.plants import (
    CamTorque,
    EVVTBench,
    EVVTLinear,
    EVVTModel,
    HILPlant,
    LinearPlant,
    make_plant,
)
from vvtlab.signals import square_wave, time_grid
from vvtlab.simulation import EngineUnavailableError, SimulationResult, _compiled, simulate

numba = pytest.importorskip("numba", reason="the compiled engine needs numba (vvtlab[fast])")

PI = ct.tf([0.2, 0.1], [1.0, 0.0])                     # PI (3.28), Tustin at 5 ms
FIELDS = ("reference", "command", "measured", "phase", "rpm", "event_times",
          "event_measured", "event_phase", "event_tick", "controller_output",
          "feedforward", "states")
TOL = 1e-12


def _both(*args: Any, **kwargs: Any) -> tuple[SimulationResult, SimulationResult]:
    fast = simulate(*args, engine="compiled", **kwargs)
    ref = simulate(*args, engine="python", **kwargs)
    assert fast.metadata["engine"].startswith("compiled: numba ")
    assert ref.metadata["engine"] == "python: asked for (engine='python')"
    return fast, ref


def _assert_same(fast: SimulationResult, ref: SimulationResult, *, exact: bool) -> None:
    for f in FIELDS:
        a, b = getattr(fast, f), getattr(ref, f)
        if b is None:
            assert a is None, f
            continue
        assert a.shape == b.shape, f"{f}: {a.shape} vs {b.shape}"
        _close(a, b, f)


def _close(a: Any, b: Any, what: str = "") -> None:
    """The engines agree to 1e-12 of the field's scale (issue 26's bound).  Measured here
    they are equal bit for bit (``exact`` cases: same IEEE operations in the same order),
    but the compiled code is numba's/LLVM's, a dependency whose releases may differ in
    ``pow`` or instruction selection, so the test holds the stated bound, not the bits
    (docs/conventions.md, "Tests across releases")."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    scale = max(1.0, float(np.max(np.abs(b), initial=0.0)))
    np.testing.assert_allclose(a, b, rtol=0.0, atol=TOL * scale, err_msg=what)


def _hil_p(**kw: Any) -> tuple[Any, ...]:
    t = time_grid(3.0, 0.005)
    return (HILPlant(), 0.5, square_wave(t, -20.0, 0.0, 1.0)), dict(
        duration=3.0, rpm=1800.0, event_offset=22.5, record_states=True, **kw)


@pytest.mark.parametrize("timing", ["same-tick", "next-tick"])
def test_hil_p_between_ticks_bit_identical(timing: str) -> None:
    args, kw = _hil_p(timing=timing)
    _assert_same(*_both(*args, **kw), exact=True)


def test_hil_pi_varying_speed_quantized_bit_identical() -> None:
    fast, ref = _both(HILPlant(input_limits=(-3.0, 3.0)), PI, "square:-20,0,1",
                      duration=3.0, rpm=lambda t: 1200.0 + 400.0 * np.sin(2.0 * t),
                      quantization=0.5, bias=0.1)
    _assert_same(fast, ref, exact=True)
    assert np.any(ref.command == 3.0) or np.any(ref.command == -3.0)  # saturation ran


def test_linear_single_rate_discrete_plant_bit_identical() -> None:
    g = ct.tf([45.0], [0.1, 1.0]) * ct.tf([1.0], [0.02, 1.0])
    gd = ct.ss(ct.sample_system(g, 0.005, method="zoh"))
    kd = ct.ss(ct.sample_system(PI * 0.1, 0.005, method="tustin"))
    t = time_grid(2.0, 0.005)
    _assert_same(*_both(LinearPlant(gd), kd, square_wave(t, -20.0, 0.0, 0.5),
                        duration=2.0, rpm=6000.0, quantization=0), exact=True)


def test_discrete_plant_slower_than_the_tick_open_loop() -> None:
    gd = ct.ss(ct.sample_system(ct.tf([2.0], [0.05, 1.0]), 0.0125, method="zoh"))
    t = time_grid(1.0, 0.005)
    _assert_same(*_both(LinearPlant(gd), None, np.sin(7.0 * t), duration=1.0,
                        rpm=1500.0, record_states=True), exact=True)


def test_mimo_linear_plant_with_stops_to_rounding() -> None:
    # 2 x 2, 4 states, phase limits: the array paths (numpy products in the reference)
    a = np.diag([-10.0, -3.3, -5.0, -10.0])
    b = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 0.0], [0.0, 1.0]])
    c = np.array([[300.0, 10.0, 0.0, 0.0], [0.0, 0.0, 10.0, 250.0]])
    g = ct.ss(a, b, c, np.zeros((2, 2)))
    plant = LinearPlant(g, input_limits=(-1.0, 1.0), phase_limits=(-25.0, 22.0))
    k = ct.append(ct.ss(PI * 2.0), ct.ss(PI * 2.0))
    t = time_grid(2.0, 0.005)
    r = np.column_stack([square_wave(t, -20.0, 0.0, 0.5), square_wave(t, 0.0, 30.0, 0.7)])
    fast, ref = _both(plant, k, r, duration=2.0, rpm=1700.0, events_per_cycle=3,
                      record_states=True)
    _assert_same(fast, ref, exact=False)
    assert np.max(ref.phase) == 22.0                  # the stop was reached


def test_high_order_controller_to_rounding() -> None:
    # 14 states: the reference's array path (numpy's matrix product) for the controller
    k = ct.ss(PI) * ct.ss(ct.tf([1.0], [0.001, 1.0])) ** 13
    t = time_grid(2.0, 0.005)
    _assert_same(*_both(HILPlant(), k, square_wave(t, -10.0, 10.0, 0.5), duration=2.0,
                        rpm=1500.0), exact=False)


def test_the_plant_is_left_in_the_same_state() -> None:
    args, kw = _hil_p()
    a, b = HILPlant(), HILPlant()
    simulate(a, *args[1:], engine="compiled", **kw)
    simulate(b, *args[1:], engine="python", **kw)
    _close(a.state(), b.state(), "state")
    _close(a.phase(), b.phase(), "phase")


class _Object:
    def reset(self) -> None:
        pass

    def step(self, e: Any) -> Any:
        return 0.5 * np.asarray(e)


def test_auto_says_which_engine_ran_and_why() -> None:
    args, kw = _hil_p()
    assert simulate(*args, **kw).metadata["engine"].startswith("compiled: numba ")
    slow = simulate(args[0], _Object(), args[2], **kw)
    assert slow.metadata["engine"] == "python: the controller _Object has no compiled step"
    fast = simulate(*args, **kw)
    _close(fast.phase, slow.phase, "phase")   # the same loop either way


def test_quantizer_beyond_int64_and_divergence_alike() -> None:
    # the sensor reads q floor(y/q + 1/2) in floats on both engines: a phase beyond 2**63
    # (an integer floor would wrap to -9.2e18) is quantized alike, and an unstable loop
    # whose phase leaves float's range is the same named error on both
    G = ct.tf([1], [0.1, 1])
    fast, ref = _both(G, 1e100, "square:-20,0,4", duration=0.06, dt=0.005, rpm=1500.0)
    assert np.max(np.abs(ref.measured)) > 1e100
    _assert_same(fast, ref, exact=True)
    for engine in ("compiled", "python"):
        with pytest.raises(ValueError, match=r"simulate: the loop diverged: .* \(tick 13\)"):
            simulate(G, 1e100, "square:-20,0,4", duration=1.0, dt=0.005, rpm=1500.0,
                     engine=engine)  # type: ignore[arg-type]


@pytest.mark.parametrize("speed", ["constant", "varying"])
def test_bench_with_the_coupled_cam_torque_matches(speed: str) -> None:
    # HydraulicBenchParams.cam_torque: the vane slowed by the cam load at the cam angle
    # (4 cylinders, Fig. 4-5), the crank advancing 6 rpm h °CA per sub-step
    from vvtlab.plants import CamTorque, HydraulicBench, HydraulicBenchParams

    t = time_grid(2.0, 0.005)
    mk = lambda: HydraulicBench(  # noqa: E731
        rpm=1200.0, oil_psi=45.0,
        params=HydraulicBenchParams(cam_torque=CamTorque(), cam_torque_gain=15.0))
    rpm = 1200.0 if speed == "constant" else _ramp(t)
    fast, ref = _both(mk(), PI, square_wave(t, -24.0, -4.0, 1.0), duration=2.0, rpm=rpm,
                      bias=mk().null_duty(-14.0), initial_phase=-14.0, rng=9,
                      record_states=True)
    _assert_same(fast, ref, exact=True)
    plain = simulate(HydraulicBench(rpm=1200.0, oil_psi=45.0), PI,
                     square_wave(t, -24.0, -4.0, 1.0), duration=2.0, rpm=rpm,
                     bias=mk().null_duty(-14.0), initial_phase=-14.0, rng=9)
    assert np.max(np.abs(plain.phase - fast.phase)) > 0.1   # the torque is felt


def test_dyno_with_the_coupled_cam_torque_matches() -> None:
    from vvtlab.plants import CamTorque, EngineDyno, EngineDynoParams

    t = time_grid(2.0, 0.005)
    dyno = EngineDyno(rpm=1500.0, combusting=True,
                      params=EngineDynoParams(cam_torque=CamTorque(), cam_torque_gain=10.0))
    r = np.column_stack([-20.0 + square_wave(t, -5.0, 5.0, 1.0), np.full(t.size, -15.0)])
    pi = ct.tf([0.05, 0.04], [1.0, 0.0])
    _assert_same(*_both(dyno, ct.append(ct.ss(pi), ct.ss(pi)), r, duration=2.0, rpm=1500.0,
                        rng=3, initial_phase=(-20.0, -15.0)), exact=False)


def test_compiled_refuses_what_it_cannot_run() -> None:
    args, kw = _hil_p()
    with pytest.raises(EngineUnavailableError,
                       match="simulate: engine='compiled' cannot run this loop: the "
                             "controller _Object has no compiled step"):
        simulate(args[0], _Object(), args[2], engine="compiled", **kw)
    with pytest.raises(ValueError, match="simulate: engine must be one of"):
        simulate(*args, engine="fast", **kw)  # type: ignore[arg-type]


def test_without_numba_auto_runs_the_reference_and_says_so(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(_compiled, "_STATUS", (False, "numba not installed"))
    args, kw = _hil_p()
    assert simulate(*args, **kw).metadata["engine"] == "python: numba not installed"
    with pytest.raises(EngineUnavailableError, match="numba not installed"):
        simulate(*args, engine="compiled", **kw)


# --- the hydraulic bench and the engine dyno (vvtlab._stepping's phaser, compiled) ---

def test_bench_pi_bit_identical_over_many_blocks_of_normals() -> None:
    # 30 s: ~12 000 normals, so the compiled loop takes a dozen fresh blocks of 1024
    t = time_grid(30.0, 0.005)
    mk = lambda: make_plant("hydraulic-bench", rpm=1500.0, oil_psi=60.0)  # noqa: E731
    fast = simulate(mk(), PI, square_wave(t, -20.0, 0.0, 1.0), duration=30.0, rpm=1500.0,
                    rng=0, engine="compiled", event_offset=17.0)
    ref = simulate(mk(), PI, square_wave(t, -20.0, 0.0, 1.0), duration=30.0, rpm=1500.0,
                   rng=0, engine="python", event_offset=17.0)
    _assert_same(fast, ref, exact=True)


@pytest.mark.parametrize("timing", ["same-tick", "next-tick"])
def test_bench_45_psi_transport_delay_bias_bit_identical(timing: str) -> None:
    # 45 psi: a 20 ms transport delay (the queue of pending commands), bias, states
    t = time_grid(3.0, 0.005)
    bench = make_plant("hydraulic-bench", rpm=1000.0, oil_psi=45.0)
    fast, ref = _both(bench, 0.1, square_wave(t, -24.0, -4.0, 1.0), duration=3.0,
                      rpm=1000.0, bias=bench.null_duty(-14.0), initial_phase=-14.0, rng=7,
                      record_states=True, timing=timing)
    _assert_same(fast, ref, exact=True)
    assert ref.states is not None and ref.states.shape == (600, 4)


@pytest.mark.parametrize("speed", ["constant", "ramp"])
@pytest.mark.parametrize("ahead", [0, 1, 64])
def test_bench_same_generator_state_and_plant_state_after_the_run(
        ahead: int, speed: str, monkeypatch: pytest.MonkeyPatch) -> None:
    # the compiled loop draws blocks of normals ahead (none: it stops and resumes a tick
    # each time it runs out) and gives the generator back the ones the run did not take;
    # at a varying speed the re-run tick goes back to its speed, parameters and step
    # cache too, and the plant ends at the reference's speed and parameters
    monkeypatch.setattr(_compiled, "_AHEAD_MAX", ahead)
    t = time_grid(6.0, 0.005)
    runs = []
    for engine in ("compiled", "python"):
        bench = make_plant("hydraulic-bench", rpm=1500.0, oil_psi=45.0)
        gen = np.random.default_rng(11)
        res = simulate(bench, PI, square_wave(t, -20.0, 0.0, 1.0), duration=6.0,
                       rpm=1500.0 if speed == "constant" else _ramp(t), rng=gen,
                       engine=engine)  # type: ignore[arg-type]
        runs.append((res.phase, res.event_measured, gen.standard_normal(3), bench.state(),
                     bench.phase(), np.array(bench.phaser_cores()[0].kernel_state()["params"]),
                     np.array([bench.rpm])))
    for a, b in zip(*runs, strict=True):
        _close(a, b)


def test_dyno_combusting_mimo_pi_bit_identical() -> None:
    t = time_grid(3.0, 0.005)
    pi = ct.tf([0.07, 0.01], [1.0, 0.0])
    r = np.column_stack([square_wave(t, -30.0, -10.0, 1.0), square_wave(t, -20.0, -5.0, 1.5)])
    fast, ref = _both(make_plant("engine-dyno", rpm=1800.0, combusting=True),
                      ct.append(ct.ss(pi), ct.ss(pi)), r, duration=3.0, rpm=1800.0,
                      events_per_cycle=1, rng=2, record_states=True)
    _assert_same(fast, ref, exact=True)


def test_dyno_open_loop_and_scalar_gain_with_bias_bit_identical() -> None:
    t = time_grid(2.0, 0.005)
    u = np.column_stack([2.5 + 0.5 * square_wave(t, -1.0, 1.0, 0.5), np.full(t.size, 2.4)])
    _assert_same(*_both(make_plant("engine-dyno", rpm=1500.0), None, u, duration=2.0,
                        rpm=1500.0, rng=1), exact=True)
    dyno = make_plant("engine-dyno", rpm=1500.0)
    _assert_same(*_both(dyno, 0.05, -15.0, duration=2.0, rpm=1500.0, events_per_cycle=4,
                        bias=dyno.null_duty((-15.0, -15.0)), rng=4), exact=True)


#: A drive-cycle-like speed: a ramp through the bench's calibrated range with a dip, as
#: samples per tick (linear between them: a new speed, new phaser parameters and an
#: emptied step cache in nearly every interval) and as a few held steps.
def _ramp(t: np.ndarray) -> np.ndarray:
    return 900.0 + 900.0 * t / t[-1] - 250.0 * np.exp(-((t - 0.6 * t[-1]) / 0.3) ** 2)


def _steps(t: float | np.ndarray) -> Any:
    return np.where(np.asarray(t) < 1.0, 1000.0, np.where(np.asarray(t) < 2.0, 1600.0,
                                                          1300.0))


@pytest.mark.parametrize("speed", ["ramp", "steps"])
@pytest.mark.parametrize("psi", [45.0, 60.0])
def test_bench_at_a_varying_speed_runs_compiled_and_matches(speed: str, psi: float) -> None:
    # 45 psi: the transport delay's queue; quantized; the states recorded
    t = time_grid(3.0, 0.005)
    rpm = _ramp(t) if speed == "ramp" else _steps
    bench = make_plant("hydraulic-bench", rpm=1000.0, oil_psi=psi)
    fast, ref = _both(bench, PI, square_wave(t, -24.0, -4.0, 1.0), duration=3.0, rpm=rpm,
                      bias=bench.null_duty(-14.0), initial_phase=-14.0, rng=5,
                      record_states=True)
    _assert_same(fast, ref, exact=True)
    assert np.ptp(ref.rpm) > 500.0


def test_dyno_at_a_varying_speed_runs_compiled_and_matches() -> None:
    t = time_grid(3.0, 0.005)
    r = np.column_stack([-20.0 + square_wave(t, -5.0, 5.0, 1.0), np.full(t.size, -15.0)])
    pi = ct.tf([0.05, 0.04], [1.0, 0.0])
    fast, ref = _both(make_plant("engine-dyno", rpm=1200.0, combusting=True),
                      ct.append(ct.ss(pi), ct.ss(pi)), r, duration=3.0,
                      rpm=lambda tt: 1200.0 + 300.0 * np.sin(2.0 * tt), rng=2,
                      initial_phase=(-20.0, -15.0), record_states=True)
    _assert_same(fast, ref, exact=False)


def test_evvt_plants_at_a_varying_speed_match() -> None:
    # the EVVT bench (its governor by speed), the physics model (the ring speed rpm/2
    # and the crank angle per step) and the linear model (u - rpm/2), each with the
    # half-speed feedforward taking the tick's speed
    from vvtlab.design import HalfSpeedFeedforward

    t = time_grid(2.0, 0.005)
    r = 20.0 + square_wave(t, -10.0, 10.0, 1.0)
    rpm = 1000.0 + 800.0 * t / t[-1]
    for plant, k, kw in ((EVVTBench(), 70.0, {"initial_phase": 20.0}),
                         (EVVTModel(), ct.tf([40.0, 10.0], [1.0, 0.0]),
                          {"events_per_cycle": 12, "quantization": 0.0}),
                         (EVVTLinear(torque=2.0), ct.tf([40.0, 10.0], [1.0, 0.0]),
                          {"events_per_cycle": 12})):
        fast, ref = _both(plant, k, r, duration=2.0, rpm=rpm,
                          feedforward=HalfSpeedFeedforward(), rng=3, **kw)
        _assert_same(fast, ref, exact=False)
        assert np.ptp(ref.feedforward) > 300.0


# --- the EVVT physics model and the EVVT bench ------------------------------------

def test_evvt_bench_p_with_bias_bit_identical() -> None:
    t = time_grid(3.0, 0.005)
    r = 20.0 + square_wave(t, -10.0, 10.0, 1.0)
    _assert_same(*_both(EVVTBench(), 70.0, r, duration=3.0, rpm=1500.0, bias=750.0,
                        initial_phase=20.0, rng=3, record_states=True), exact=True)


@pytest.mark.parametrize("model", ["cam torque", "stops", "no torque"])
def test_evvt_model_pi_with_bias_bit_identical(model: str) -> None:
    plant = {"cam torque": EVVTModel, "stops": lambda: EVVTModel(phase_range=(-30.0, 10.0)),
             "no torque": lambda: EVVTModel(cam_torque=CamTorque(0.0, 0.0, 0.0))}[model]
    t = time_grid(2.0, 0.005)
    fast = simulate(plant(), ct.tf([40.0, 10.0], [1.0, 0.0]), square_wave(t, 0.0, -40.0, 0.6),
                    duration=2.0, rpm=2000.0, events_per_cycle=12, quantization=0.0,
                    bias=1000.0, rng=5, record_states=True, engine="compiled")
    ref = simulate(plant(), ct.tf([40.0, 10.0], [1.0, 0.0]), square_wave(t, 0.0, -40.0, 0.6),
                   duration=2.0, rpm=2000.0, events_per_cycle=12, quantization=0.0,
                   bias=1000.0, rng=5, record_states=True, engine="python")
    _assert_same(fast, ref, exact=True)


def test_evvt_linear_with_torque_to_rounding() -> None:
    # the design model (4.35): numpy products in the reference, so equal to rounding
    t = time_grid(2.0, 0.005)
    _assert_same(*_both(EVVTLinear(torque=2.0), ct.tf([40.0, 10.0], [1.0, 0.0]),
                        square_wave(t, 0.0, -40.0, 0.6), duration=2.0, rpm=2000.0,
                        events_per_cycle=12, bias=1000.0, timing="next-tick"), exact=False)


@pytest.mark.parametrize("bias", [None, 30.0])
def test_evvt_bench_half_speed_feedforward_matches(bias: float | None) -> None:
    # Fig. 4-10's loop: the bench with u_ff = rpm / 2 (4.38), with and without a bias
    from vvtlab.design import HalfSpeedFeedforward

    t = time_grid(2.0, 0.005)
    _assert_same(*_both(EVVTBench(), 70.0, 20.0 + square_wave(t, -10.0, 10.0, 1.0),
                        duration=2.0, rpm=1500.0, feedforward=HalfSpeedFeedforward(),
                        bias=bias, initial_phase=20.0, rng=3), exact=True)


@pytest.mark.parametrize("timing", ["same-tick", "next-tick"])
def test_evvt_model_derivative_feedforward_matches(timing: str) -> None:
    # the SI/HCCI transition loop: u_ff = K_FF rdot_f + rpm / 2 (4.32-4.33), the filter
    # started in steady state on the first tick, the cam torque on
    from vvtlab.design import EVVTFeedforward

    t = time_grid(1.5, 0.005)
    ff = EVVTFeedforward(tau=0.005, gain=1.0 / 6.0)
    r = 20.0 - 40.0 * np.clip((t - 0.5) / 0.2, 0.0, 1.0)          # a -40 °CA ramp
    fast, ref = _both(EVVTModel(), ct.tf([40.0, 10.0], [1.0, 0.0]), r, duration=1.5,
                      rpm=2000.0, events_per_cycle=12, quantization=0.0, feedforward=ff,
                      rng=1, timing=timing)
    _assert_same(fast, ref, exact=True)
    assert fast.feedforward is not None and np.ptp(fast.feedforward) > 10.0
    # the compiled run hands the term's state back as the reference leaves it (_both
    # ran the reference last)
    st = ff.kernel_state()
    simulate(EVVTModel(), ct.tf([40.0, 10.0], [1.0, 0.0]), r, duration=1.5, rpm=2000.0,
             events_per_cycle=12, quantization=0.0, feedforward=ff, rng=1, timing=timing,
             engine="compiled")
    after = ff.kernel_state()
    _close(after["x"], st["x"])
    assert not st["first"] and not after["first"]


def test_a_users_feedforward_runs_the_reference_and_says_why() -> None:
    class Ramp:
        def reset(self) -> None:
            pass

        def step(self, t: float, r: Any, rpm: float) -> float:
            return 700.0 + 10.0 * t

    res = simulate(EVVTBench(), 70.0, 20.0, duration=0.5, rpm=1500.0, feedforward=Ramp())
    assert res.metadata["engine"] == "python: the feedforward Ramp has no compiled step"


# --- simulate_batch on the same compiled loop ---------------------------------------

def _batch_plants(b: int) -> list[Any]:
    rng = np.random.default_rng(0)
    return [ct.ss(ct.sample_system(ct.tf([45.0 * rng.uniform(0.8, 1.2)],
                                         [0.1 * rng.uniform(0.7, 1.3), 1.0])
                                   * ct.tf([1.0], [0.02, 1.0]), 0.005, method="zoh"))
            for _ in range(b)]


BATCH_FIELDS = ("phase", "measured", "command", "controller_output", "event_phase",
                "event_measured", "event_times", "event_tick")


@pytest.mark.parametrize("kw", [dict(rpm=1500.0, input_limits=(-2.5, 2.5)),
                                dict(rpm=6000.0, quantization=0),
                                dict(rpm=1700.0, timing="next-tick", event_offset=33.0)])
def test_batch_compiled_equals_batch_reference_and_simulate(kw: dict[str, Any]) -> None:
    from vvtlab.simulation import simulate_batch

    plants = _batch_plants(6)
    t = time_grid(4.0, 0.005)
    r = square_wave(t, -20.0, 0.0, 1.0)
    fast = simulate_batch(plants, 0.1 * PI, r, duration=4.0, engine="compiled", **kw)
    ref = simulate_batch(plants, 0.1 * PI, r, duration=4.0, engine="python", **kw)
    assert fast.metadata["engine"].startswith("compiled: numba ")
    assert ref.metadata["engine"] == "python: asked for (engine='python')"
    for f in BATCH_FIELDS:
        _close(getattr(fast, f), getattr(ref, f), f)
    lim = kw.pop("input_limits", None)
    one = simulate(LinearPlant(plants[4], input_limits=lim), 0.1 * PI, r, duration=4.0,
                   engine="python", **kw)
    _assert_same(fast.result(4), one, exact=True)  # type: ignore[arg-type]


def test_batch_without_numba(monkeypatch: pytest.MonkeyPatch) -> None:
    from vvtlab.simulation import simulate_batch

    monkeypatch.setattr(_compiled, "_STATUS", (False, "numba not installed"))
    plants = _batch_plants(2)
    res = simulate_batch(plants, 0.1 * PI, -10.0, duration=0.5)
    assert res.metadata["engine"] == "python: numba not installed"
    with pytest.raises(EngineUnavailableError, match="numba not installed"):
        simulate_batch(plants, 0.1 * PI, -10.0, duration=0.5, engine="compiled")


# --- the recorded reference runs (tests/test_simulation_reference.py) on both engines ---

_recorded = pytest.importorskip("test_simulation_reference")
#: Recorded cases the compiled engine gives to rounding only: a 14-state controller,
#: whose product the reference computes with numpy (BLAS, its own order of summation).
_ROUNDING = {"high_order_controller"}


@pytest.mark.parametrize("name", sorted(_recorded.CASES))
def test_recorded_cases_the_same_on_both_engines(name: str,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    runs = {}
    for engine in ("auto", "python"):
        monkeypatch.setattr(_recorded, "simulate", functools.partial(simulate, engine=engine))
        runs[engine] = _recorded.CASES[name]()
    _assert_same(runs["auto"], runs["python"], exact=name not in _ROUNDING)


def test_numba_is_imported_only_when_a_run_needs_it() -> None:
    import subprocess
    import sys

    probe = ("import sys, vvtlab.simulation, vvtlab.plants\n"
             "print('numba' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", probe], check=True, capture_output=True,
                         text=True).stdout.strip()
    assert out == "False"


def test_derivative_feedforward_on_a_bench_that_runs_out_of_normals(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # no normals drawn ahead: every block end re-runs a tick, the feedforward's filter
    # state and first-tick flag restored with it (a rate feedforward in V per °CA/s)
    from vvtlab.design import EVVTFeedforward

    monkeypatch.setattr(_compiled, "_AHEAD_MAX", 0)
    t = time_grid(3.0, 0.005)
    bench = make_plant("hydraulic-bench", rpm=1500.0, oil_psi=60.0)
    fast, ref = _both(bench, PI, square_wave(t, -20.0, 0.0, 1.0), duration=3.0, rpm=1500.0,
                      feedforward=EVVTFeedforward(tau=0.02, gain=0.002, speed_ratio=0.0),
                      bias=bench.null_duty(-20.0), initial_phase=-20.0, rng=4)
    _assert_same(fast, ref, exact=True)
    assert fast.feedforward is not None and np.ptp(fast.feedforward) > 0.5


def test_vvtlabs_controller_objects_run_compiled_and_match() -> None:
    # DiscreteController and the gain-scheduled (LPV) controller at its operating point
    # state their arithmetic (kernel_state); the compiled loop runs it and hands the
    # state back as the reference leaves it
    from vvtlab.design import DiscreteController, GainScheduledController, discretize

    t = time_grid(2.0, 0.005)
    r = square_wave(t, -24.0, -4.0, 1.0)
    pis = {(rpm, 45.0): ct.ss(discretize(ct.tf([g, 0.1], [1.0, 0.0]), 0.005))
           for rpm, g in ((900.0, 0.15), (1800.0, 0.25))}
    for make in (lambda: DiscreteController(discretize(PI, 0.005)),
                 lambda: GainScheduledController((900.0, 1800.0), (45.0,), pis)):
        states = []
        runs = []
        for engine in ("compiled", "python"):
            k = make()
            if isinstance(k, GainScheduledController):
                k.schedule(1200.0, 45.0)
            bench = make_plant("hydraulic-bench", rpm=1200.0, oil_psi=45.0)
            res = simulate(bench, k, r, duration=2.0, rpm=1200.0,
                           bias=bench.null_duty(-14.0), initial_phase=-14.0, rng=6,
                           engine=engine)  # type: ignore[arg-type]
            runs.append(res)
            states.append(k.kernel_state()["x"])
        fast, ref = runs
        assert fast.metadata["engine"].startswith("compiled: numba ")
        _assert_same(fast, ref, exact=True)
        _close(states[0], states[1])


def test_a_gain_scheduled_controller_on_a_drive_cycle_runs_compiled_and_matches() -> None:
    # the compiled loop switches the controller's coefficients per tick from a table of
    # the schedule at each distinct tick speed (the state stays in the observable form,
    # as the reference's schedule() keeps it); gains 10x apart across the speed, 0.6x
    # across the pressure, the bench at 52 psi (between the grid's pressures)
    from vvtlab.design import GainScheduledController, discretize

    t = time_grid(2.0, 0.005)
    r = square_wave(t, -24.0, -4.0, 1.0)
    pis = {(rpm, psi): ct.ss(discretize(ct.tf([g * s, 2 * g * s], [1.0, 0.0]), 0.005))
           for rpm, g in ((900.0, 0.03), (1800.0, 0.3)) for psi, s in ((45.0, 1.0), (60.0, 0.6))}
    ramp = np.interp(t, [0.0, 0.8, 1.4, 2.0], [900.0, 1800.0, 1800.0, 1100.0])
    bias = make_plant("hydraulic-bench", rpm=900.0, oil_psi=52.0).null_duty(-14.0)
    runs, mats = [], []
    for engine in ("compiled", "python"):
        k = GainScheduledController((900.0, 1800.0), (45.0, 60.0), pis)
        bench = make_plant("hydraulic-bench", rpm=900.0, oil_psi=52.0)
        res = simulate(bench, k, r, duration=2.0, rpm=ramp, bias=bias, initial_phase=-14.0,
                       rng=6, engine=engine)  # type: ignore[arg-type]
        runs.append(res)
        mats.append(k.kernel_state())
    fast, ref = runs
    assert fast.metadata["engine"].startswith("compiled: numba ")
    assert fast.metadata["scheduling"] == ref.metadata["scheduling"] == \
        "rpm per tick, oil 52 psi (the HydraulicBench's)"
    _assert_same(fast, ref, exact=True)
    for key in "ABCDx":                       # left at the last tick's point and state
        _close(mats[0][key], mats[1][key], key)
    # and it is the schedule that ran: frozen at the first tick's point it is another run
    frozen = simulate(make_plant("hydraulic-bench", rpm=900.0, oil_psi=52.0),
                      GainScheduledController((900.0, 1800.0), (45.0, 60.0), pis).at(
                          900.0, 52.0), r, duration=2.0, rpm=ramp,
                      bias=bias, initial_phase=-14.0, rng=6)
    # (measured 2.7 V apart at the peak: the gains are 10x apart; 0.1 V is far below
    # that and far above rounding)
    assert np.max(np.abs(frozen.command - fast.command)) > 0.1

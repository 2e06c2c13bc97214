"""A gain-scheduled controller in :func:`vvtlab.simulate` follows the operating point
(issue 26's gap): the loop calls its ``schedule(rpm, oil_psi)`` at each tick's engine
speed and the plant's oil pressure.  The references are the controller's own
interface stepped by hand (``schedule`` then ``step`` per tick) and its frozen LTI
controller of one point (``at``)."""

from __future__ import annotations

import control as ct
import numpy as np
import pytest

from vvtlab.design import GainScheduledController, discretize
from vvtlab.plants import HILPlant, make_plant
from vvtlab.simulation import SimulationResult, simulate

DT = 0.005
N = 400                       # 2 s of ticks
#: PI gains (kp, ki) of the grid designs: 10x apart in speed, 0.6x at 60 psi, so a
#: schedule frozen at one corner commands something else than the moving one.
GAINS = {(900.0, 45.0): (0.03, 0.05), (1800.0, 45.0): (0.3, 0.5),
         (900.0, 60.0): (0.018, 0.03), (1800.0, 60.0): (0.18, 0.3)}


def _controller(pressures: tuple[float, ...] = (45.0, 60.0)) -> GainScheduledController:
    ks = {(r, p): ct.ss(discretize(ct.tf([kp, ki], [1.0, 0.0]), DT))
          for (r, p), (kp, ki) in GAINS.items() if p in pressures}
    return GainScheduledController((900.0, 1800.0), pressures, ks)


def _bench_run(k: object, rpm: object, *, engine: str = "python",
               quantization: float = 1.0) -> SimulationResult:
    bench = make_plant("hydraulic-bench", rpm=900.0, oil_psi=52.0)
    return simulate(bench, k, -8.0, duration=N * DT, rpm=rpm, bias=bench.null_duty(-14.0),
                    initial_phase=-14.0, rng=6, quantization=quantization,
                    engine=engine)  # type: ignore[arg-type]


def _by_hand(k: GainScheduledController, res: SimulationResult, psi: float) -> np.ndarray:
    """The controller stepped by its own interface on the run's errors, scheduled at each
    tick's speed (``res.rpm``) and ``psi``."""
    k.reset()
    out = np.empty(res.time.size)
    for j in range(res.time.size):
        k.schedule(float(res.rpm[j]), psi)
        out[j] = k.step(float(res.reference[j] - res.measured[j]))
    return out


def test_a_drive_cycle_schedules_the_controller_at_each_ticks_speed() -> None:
    ramp = np.linspace(900.0, 1800.0, N)          # a speed ramp over the run
    k = _controller()
    res = _bench_run(k, ramp)
    assert res.metadata["scheduling"] == "rpm per tick, oil 52 psi (the HydraulicBench's)"
    assert res.feedforward is not None
    expected = _by_hand(_controller(), res, 52.0)
    # the same controller arithmetic on the same floats in the same process, plus the
    # bias as the loop adds it: equal
    np.testing.assert_array_equal(res.controller_output, expected + res.feedforward)
    # the old behaviour, the schedule frozen at its first point, commands something else
    # on the same errors (python-control's forced_response of the frozen LTI controller):
    # PI gains 10x apart across the ramp, so the difference is of the order of the
    # command itself (measured 0.31 V here, 0.30 V for the closed frozen run below, on a
    # 0.49 V command range); 0.1 V is a third of that and 1e14 roundings away
    frozen = ct.ss(_controller().at(900.0, 52.0))
    e = res.reference - res.measured
    u_frozen = ct.forced_response(frozen, T=res.time, U=e).outputs
    assert np.max(np.abs(u_frozen - expected)) > 0.1
    # the frozen run itself differs too (the loop closes on another controller)
    assert np.max(np.abs(_bench_run(frozen, ramp).command - res.command)) > 0.1


def test_a_constant_speed_runs_the_frozen_controller_of_that_point() -> None:
    # scheduled by hand somewhere else first: the run moves it to its own point
    k = _controller()
    k.schedule(1800.0, 45.0)
    for engine in ("python", "compiled"):
        if engine == "compiled":
            pytest.importorskip("numba", reason="the compiled engine needs numba")
        res = _bench_run(k, 1200.0, engine=engine, quantization=0.0)
        ref = _bench_run(k.at(1200.0, 52.0), 1200.0, engine=engine, quantization=0.0)
        assert res.metadata["scheduling"] == ("at 1200 rpm (constant), oil 52 psi "
                                              "(the HydraulicBench's)")
        assert "scheduling" not in ref.metadata
        # the frozen LTI controller runs through LinearController's arithmetic (other
        # summation order): equal to rounding; 1e-12 of scale bounds a few ulps carried
        # through a stable 400-tick loop (quantization 0: no rounding boundary to cross)
        for f in ("command", "phase", "controller_output"):
            a, b = getattr(res, f), getattr(ref, f)
            np.testing.assert_allclose(a, b, rtol=0.0, atol=1e-12 * max(1.0, np.abs(b).max()),
                                       err_msg=f"{engine}: {f}")


def test_a_plant_without_oil_pressure_takes_the_controllers_one_pressure() -> None:
    ramp = np.linspace(900.0, 1800.0, N)
    res = simulate(HILPlant(), _controller((45.0,)), -8.0, duration=N * DT, rpm=ramp,
                   rng=1, engine="python")
    assert res.metadata["scheduling"] == "rpm per tick, oil 45 psi (the controller's one pressure)"
    np.testing.assert_array_equal(res.controller_output, _by_hand(_controller((45.0,)), res,
                                                                   45.0))
    with pytest.raises(ValueError, match=r"simulate: controller GainScheduledController is "
                       r"gain-scheduled over oil pressure \(45, 60 psi\) but the plant "
                       r"HILPlant has no oil pressure"):
        simulate(HILPlant(), _controller(), -8.0, duration=N * DT, rpm=ramp)


class _Recording:
    """A controller with an operating point that records where it is scheduled."""

    def __init__(self) -> None:
        self.points: list[tuple[float, float]] = []

    def reset(self) -> None:
        pass

    def schedule(self, rpm: float, oil_psi: float) -> None:
        self.points.append((rpm, oil_psi))

    def step(self, e: np.ndarray) -> np.ndarray:
        return 0.01 * np.asarray(e, dtype=float)


def test_the_dyno_schedules_on_its_engine_oil_pressure_only_when_the_speed_moves() -> None:
    from vvtlab.plants import EngineDyno

    n = 200
    speeds = np.concatenate([np.full(50, 1200.0), np.linspace(1200.0, 1500.0, 100),
                             np.full(50, 1500.0)])
    k = _Recording()
    res = simulate(EngineDyno(rpm=1200.0), k, -10.0, duration=n * DT, rpm=speeds, rng=2)
    distinct = [1200.0, *speeds[51:150].tolist()]     # each change of speed, once
    assert [r for r, _ in k.points] == distinct
    # the engine's pump, thesis §3.8.1: 40 psi at 1200 rpm, 42 psi at 1500 rpm, linear
    # in between (the dyno's model of it; 1e-12: rounding of that line)
    assert [p for _, p in k.points] == pytest.approx(
        [40.0 + 2.0 * (r - 1200.0) / 300.0 for r in distinct], rel=1e-12)
    assert res.metadata["scheduling"] == ("rpm per tick, oil 40..42 psi by the speed "
                                          "(the EngineDyno's)")
    assert res.metadata["engine"].startswith("python: the controller _Recording")

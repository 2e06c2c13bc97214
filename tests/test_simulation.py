"""Tests of vvtlab.simulate (issue 5: simulator Must-show points)."""

from __future__ import annotations

import control as ct
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray

from vvtlab.io import read_record, write_record
from vvtlab.plants import HILPlant, LinearPlant
from vvtlab.signals import square_wave, time_grid
from vvtlab.simulation import (
    Sensor,
    SimulationResult,
    crank_event_times,
    simulate,
    speed_profile,
)

DT = 0.005


# --- Must show: single-rate loop equals python-control's closed loop ---------------

def _pc_closed_loop(Gd: ct.StateSpace, Kd: ct.StateSpace, t: NDArray[np.float64],
                    r: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Independent reference: python-control's discrete feedback loop (e = r - y)."""
    y = ct.forced_response(ct.feedback(Gd * Kd, np.eye(Gd.noutputs)), T=t, U=r.T).y
    u = ct.forced_response(ct.feedback(Kd, Gd), T=t, U=r.T).y
    return y, u


def test_single_rate_matches_python_control_siso() -> None:
    # 6000 rpm, 4 events/cycle: event period 120/(6000*4) = 5 ms = one event per tick.
    G = ct.tf([2.0], [0.1, 1.0]) * ct.tf([1.0], [0.05, 1.0])
    K = ct.tf([0.8, -0.7], [1.0, -1.0], DT)               # discrete PI at the tick
    t = time_grid(3.0, DT)
    r = square_wave(t, -5.0, 5.0, 1.0) + 0.3 * np.sin(7 * t)
    res = simulate(G, K, r, duration=3.0, rpm=6000, quantization=0)
    Gd = ct.sample_system(ct.ss(G), DT, method="zoh")
    y, u = _pc_closed_loop(Gd, ct.ss(K), t, r)
    assert res.event_times.size == t.size
    np.testing.assert_allclose(res.phase, y[0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(res.measured, y[0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(res.command, u[0], rtol=0, atol=1e-9)


def test_single_rate_matches_python_control_continuous_controller_tustin() -> None:
    G = ct.tf([-0.01348, 26.96], [1.0, 26.96])            # HIL model (3.25)
    Kc = ct.tf([0.2, 0.1], [1.0, 0.0])                     # PI (3.28), continuous
    t = time_grid(2.0, DT)
    r = np.where(t > 0.2, 10.0, 0.0)
    res = simulate(G, Kc, r, duration=2.0, rpm=3000, events_per_cycle=8, quantization=0)
    assert res.metadata["controller"] == "tustin"
    # The HIL plant has feedthrough D = -0.01348.  The simulator samples the phase at a
    # tick before that tick's update, while the previous command is still held:
    # y[k] = C x[k] + D u[k-1].  As a discrete plant: z = [x; u_prev],
    # z[k+1] = [A x + B u[k]; u[k]], y = [C D] z (strictly proper, no algebraic loop).
    Gd = ct.sample_system(ct.ss(G), DT, method="zoh")
    A, B, C, D = (np.asarray(M) for M in (Gd.A, Gd.B, Gd.C, Gd.D))
    n = A.shape[0]
    Ga = ct.ss(np.block([[A, np.zeros((n, 1))], [np.zeros((1, n)), np.zeros((1, 1))]]),
               np.vstack([B, np.ones((1, 1))]), np.hstack([C, D]), np.zeros((1, 1)), DT)
    Kd = ct.ss(ct.sample_system(Kc, DT, method="tustin"))
    y, u = _pc_closed_loop(Ga, Kd, t, r)
    np.testing.assert_allclose(res.phase, y[0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(res.command, u[0], rtol=0, atol=1e-9)


def test_single_rate_matches_python_control_mimo() -> None:
    # two phasers (dyno-like): 2x2 plant with coupling, diagonal discrete PI
    G = ct.ss([[-10.0, 1.0], [0.5, -6.0]], [[10.0, 0.0], [1.0, 6.0]], np.eye(2),
              np.zeros((2, 2)))
    pi = ct.ss(ct.tf([0.5, -0.45], [1.0, -1.0], DT))
    K = ct.append(pi, pi)
    t = time_grid(1.5, DT)
    r = np.column_stack([np.where(t > 0.1, -10.0, -30.0), np.where(t > 0.4, 5.0, 0.0)])
    res = simulate(G, K, r, duration=1.5, rpm=6000, quantization=0)
    Gd = ct.sample_system(G, DT, method="zoh")
    y, u = _pc_closed_loop(Gd, K, t, r)
    assert res.phase.shape == (t.size, 2) and res.command.shape == (t.size, 2)
    np.testing.assert_allclose(res.phase, y.T, rtol=0, atol=1e-9)
    np.testing.assert_allclose(res.command, u.T, rtol=0, atol=1e-9)


def test_discrete_plant_matches_python_control() -> None:
    # an identified (discrete, 5 ms) model used as the plant
    Gd = ct.ss(ct.tf([0.02, 0.015], [1.0, -1.954698, 0.955255], DT))  # poles of (3.34)
    K = ct.ss(ct.tf([0.2], [1.0], DT))
    t = time_grid(2.0, DT)
    r = np.where(t > 0.05, 12.0, 0.0)
    res = simulate(Gd, K, r, duration=2.0, rpm=6000, quantization=0)
    y, u = _pc_closed_loop(Gd, K, t, r)
    np.testing.assert_allclose(res.phase, y[0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(res.command, u[0], rtol=0, atol=1e-9)


# --- Must show: event times ---------------------------------------------------------

class _Integrator:
    """Plant y' = u (exact at any time) -- an independent clock for event checks."""

    n_inputs = 1
    n_outputs = 1
    input_limits = (np.array([-np.inf]), np.array([np.inf]))

    def reset(self, *, rng: np.random.Generator, rpm: float,
              phase: NDArray[np.float64] | None = None) -> None:
        self.y = 0.0
        self.calls: list[tuple[float, float, float]] = []

    def advance(self, u: NDArray[np.float64], t0: float, t1: float, rpm: float) -> None:
        assert t1 > t0
        self.calls.append((t0, t1, rpm))
        self.y += float(u[0]) * (t1 - t0)

    def phase(self) -> NDArray[np.float64]:
        return np.array([self.y])


@pytest.mark.parametrize("rpm", [1000, 1500, 1800, 2000])
def test_event_times_constant_speed(rpm: float) -> None:
    duration = 1.0
    res = simulate(_Integrator(), None, 1.0, duration=duration, rpm=rpm, quantization=0)
    period = 120.0 / (rpm * 4)                 # conventions.md: 120/(rpm*events_per_cycle)
    n_ticks = round(duration / DT)
    last_tick = (n_ticks - 1) * DT
    expected = np.arange(int(np.floor(last_tick / period + 1e-9)) + 1) * period
    np.testing.assert_allclose(res.event_times, expected, rtol=0, atol=1e-12)
    # the phase at an event is u * t_event (unit command into an integrator)
    np.testing.assert_allclose(res.event_phase, expected, rtol=0, atol=1e-12)
    # the controller sees each event at the next tick at or after it (ceil)
    ceil_tick = np.ceil(expected / DT - 1e-9).astype(int)
    np.testing.assert_array_equal(res.event_tick, ceil_tick)
    # held measurement at tick k = sample of the latest event at or before t_k
    latest = np.searchsorted(expected, res.time + 1e-12, side="right") - 1
    np.testing.assert_allclose(res.measured, expected[latest], rtol=0, atol=1e-12)
    if rpm == 1800:   # 16.67 ms: not a multiple of 5 ms, events fall between ticks
        off = np.abs(expected / DT - np.rint(expected / DT)) > 1e-6
        assert off.sum() > expected.size // 2


def test_event_times_1800rpm_plant_is_split_at_events() -> None:
    plant = _Integrator()
    res = simulate(plant, None, 1.0, duration=0.1, rpm=1800, quantization=0)
    bounds = sorted({c[0] for c in plant.calls} | {c[1] for c in plant.calls})
    for te in res.event_times[1:]:
        assert np.min(np.abs(np.array(bounds) - te)) < 1e-15


def _ramp_events(a: float, b: float, t_end: float, epc: int = 4) -> NDArray[np.float64]:
    # crank angle 6 (a t + b t^2 / 2) degrees; events every 720/epc degrees; solved exactly
    th_end = 6 * (a * t_end + b * t_end**2 / 2)
    j = np.arange(int(np.floor(th_end / (720 / epc) + 1e-9)) + 1)
    d = j * 720 / epc / 6
    return (-a + np.sqrt(a * a + 2 * b * d)) / b


@pytest.mark.parametrize("form", ["callable", "array"])
def test_event_times_speed_ramp(form: str) -> None:
    # 1000 -> 2000 rpm over 2 s (and a deceleration below)
    duration = 2.0
    t = time_grid(duration, DT)
    rpm = (lambda tt: 1000.0 + 500.0 * np.asarray(tt)) if form == "callable" \
        else 1000.0 + 500.0 * t
    res = simulate(_Integrator(), None, 1.0, duration=duration, rpm=rpm, quantization=0)
    expected = _ramp_events(1000.0, 500.0, t[-1])
    assert res.event_times.size == expected.size
    np.testing.assert_allclose(res.event_times, expected, rtol=0, atol=1e-9)
    np.testing.assert_allclose(res.rpm, 1000.0 + 500.0 * t, rtol=1e-12)
    # event period shrinks from 30 ms (1000 rpm) towards 15 ms (2000 rpm)
    gaps = np.diff(res.event_times)
    assert gaps[0] == pytest.approx(0.03, rel=0.01) and gaps[-1] == pytest.approx(0.015,
                                                                                   rel=0.01)
    assert np.all(np.diff(gaps) < 0)


def test_event_times_deceleration_and_nonlinear_speed() -> None:
    t_end = 1.5
    res = simulate(_Integrator(), None, 1.0, duration=t_end + DT, rpm=lambda s: 2000 - 600 * s,
                   quantization=0)
    np.testing.assert_allclose(res.event_times, _ramp_events(2000.0, -600.0, t_end),
                               atol=1e-9, rtol=0)
    # sinusoidal speed: compare with an independent quadrature + root finding
    from scipy.integrate import quad
    from scipy.optimize import brentq

    def f(s: float) -> float:
        return 1500 + 300 * np.sin(2 * np.pi * s)

    res = simulate(_Integrator(), None, 1.0, duration=1.0, rpm=f, quantization=0)
    # a callable is sampled 8x per tick (h = dt/8) and interpolated linearly: the crank
    # angle error is <= 6 t h^2 max|f''| / 8, i.e. a time error <= t h^2 max|f''| / (8 min f)
    h = DT / 8
    bound = h**2 * 300 * (2 * np.pi) ** 2 / (8 * 1200)
    for j, te in enumerate(res.event_times[:40]):
        ref = 0.0 if j == 0 else brentq(lambda s, j=j: 6 * quad(f, 0, s)[0] - 180 * j,
                                        0, 1.0, xtol=1e-14)
        assert abs(te - ref) <= bound * max(te, DT)


def test_crank_event_times_offset_and_events_per_cycle() -> None:
    prof = speed_profile(1500.0, time_grid(1.0))
    ev = crank_event_times(prof, 0.5, events_per_cycle=1, offset=360.0)
    np.testing.assert_allclose(ev, 0.04 + 0.08 * np.arange(6), atol=1e-12)
    with pytest.raises(ValueError, match="event_offset"):
        crank_event_times(prof, 0.5, events_per_cycle=4, offset=180.0)
    with pytest.raises(ValueError, match="events_per_cycle"):
        crank_event_times(prof, 0.5, events_per_cycle=0)


# --- semantics ----------------------------------------------------------------------

def test_quantization_hold_and_before_first_event() -> None:
    res = simulate(_Integrator(), None, 10.0, duration=0.5, rpm=1500, quantization=1.0,
                   event_offset=90.0)       # first event at 10 ms
    assert res.event_times[0] == pytest.approx(0.01)
    assert np.all(res.measured == np.floor(res.measured))
    np.testing.assert_allclose(res.event_measured, np.floor(res.event_phase + 0.5))
    assert res.measured[0] == 0.0 and res.measured[2] == 0.0   # shown before first event
    assert res.measured[3] == 0.0 + np.floor(10.0 * 0.01 + 0.5)
    with pytest.raises(ValueError, match="quantization"):
        simulate(_Integrator(), None, 1.0, duration=0.1, quantization=-1)


def test_saturation_uses_plant_input_limits() -> None:
    plant = LinearPlant(ct.tf([40.0], [0.2, 1.0]), input_limits=(0.0, 5.0))
    res = simulate(plant, 2.0, 30.0, duration=1.0, rpm=1500)
    assert res.controller_output.max() > 5.0
    assert res.command.max() == 5.0 and res.command.min() >= 0.0
    np.testing.assert_allclose(res.command, np.clip(res.controller_output, 0, 5))


def test_open_loop_reference_is_command() -> None:
    G = ct.tf([1.0], [0.3, 1.0])
    t = time_grid(2.0)
    u = np.where(t > 0.5, 1.0, 0.0)
    res = simulate(G, None, u, duration=2.0, rpm=1500, quantization=0)
    assert not res.closed_loop
    np.testing.assert_array_equal(res.command, u)
    exact = np.where(t > 0.5, 1 - np.exp(-(t - np.ceil(0.5 / DT + 1e-9) * DT) / 0.3), 0)
    np.testing.assert_allclose(res.phase, np.maximum(exact, 0), atol=1e-12)


def test_feedforward_added_before_saturation() -> None:
    class FF:
        def reset(self) -> None:
            self.calls = 0

        def step(self, t: float, r: float, rpm: float) -> float:
            self.calls += 1
            return 0.01 * rpm + 0 * r

    ff = FF()
    res = simulate(ct.tf([1.0], [1.0, 0.0]), 0.0, 0.0, duration=0.5, rpm=1500,
                   feedforward=ff, quantization=0)
    assert ff.calls == 100
    assert res.feedforward is not None
    np.testing.assert_allclose(res.feedforward, 15.0)
    np.testing.assert_allclose(res.command, 15.0)
    with pytest.raises(TypeError, match="feedforward"):
        simulate(ct.tf([1.0], [1.0, 1.0]), 1.0, 0.0, duration=0.1, feedforward=object())


class _NoisyPlant(_Integrator):
    def reset(self, *, rng: np.random.Generator, rpm: float,
              phase: NDArray[np.float64] | None = None) -> None:
        super().reset(rng=rng, rpm=rpm)
        self.rng = rng

    def phase(self) -> NDArray[np.float64]:
        return np.array([self.y + self.rng.normal(0, 0.5)])


def test_deterministic_given_seed() -> None:
    a = simulate(_NoisyPlant(), 0.5, 5.0, duration=1.0, rng=3)
    b = simulate(_NoisyPlant(), 0.5, 5.0, duration=1.0, rng=3)
    c = simulate(_NoisyPlant(), 0.5, 5.0, duration=1.0, rng=4)
    np.testing.assert_array_equal(a.measured, b.measured)
    assert not np.array_equal(a.measured, c.measured)
    g = simulate(_NoisyPlant(), 0.5, 5.0, duration=1.0, rng=np.random.default_rng(3))
    np.testing.assert_array_equal(g.measured, a.measured)
    assert a.metadata["seed"] == "3" and g.metadata["seed"] == "Generator(PCG64)"


def test_seed_is_a_deprecated_alias_of_rng() -> None:
    a = simulate(_NoisyPlant(), 0.5, 5.0, duration=1.0, rng=3)
    with pytest.warns(DeprecationWarning, match="seed= is deprecated, pass rng="):
        b = simulate(_NoisyPlant(), 0.5, 5.0, duration=1.0, seed=3)
    np.testing.assert_array_equal(a.measured, b.measured)
    with pytest.warns(DeprecationWarning), pytest.raises(ValueError, match="not both"):
        simulate(_NoisyPlant(), 0.5, 5.0, duration=1.0, seed=3, rng=4)
    with pytest.raises(TypeError, match="simulate: rng"):
        simulate(_NoisyPlant(), 0.5, 5.0, duration=1.0, rng=1.5)  # type: ignore[arg-type]


def test_sensor_dataclass_equals_the_keywords() -> None:
    t = time_grid(1.0, DT)
    r = square_wave(t, -10.0, 10.0, 0.25)
    kw = simulate(HILPlant(), 0.5, r, duration=1.0, rpm=1800.0, events_per_cycle=2,
                  quantization=0.5, event_offset=90.0)
    sn = simulate(HILPlant(), 0.5, r, duration=1.0, rpm=1800.0,
                  sensor=Sensor(events_per_cycle=2, quantization=0.5, event_offset=90.0))
    for f in ("measured", "phase", "command", "event_times", "event_measured"):
        np.testing.assert_array_equal(getattr(kw, f), getattr(sn, f))
    assert (sn.events_per_cycle, sn.quantization) == (2, 0.5)
    assert sn.event_times[0] == pytest.approx(90.0 / (6.0 * 1800.0))
    with pytest.raises(ValueError, match="not both"):
        simulate(HILPlant(), 0.5, r, duration=1.0, sensor=Sensor(), quantization=0.0)
    with pytest.raises(TypeError, match="sensor"):
        simulate(HILPlant(), 0.5, r, duration=1.0, sensor=4)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="Sensor: quantization"):
        Sensor(quantization=-1.0)
    with pytest.raises(TypeError, match="Sensor: events_per_cycle"):
        Sensor(events_per_cycle=2.5)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="simulate: event_offset"):
        simulate(HILPlant(), 0.5, r, duration=1.0, events_per_cycle=8, event_offset=90.0)


def test_controller_object_and_gain_and_continuous_equivalence() -> None:
    class P:
        def reset(self) -> None:
            pass

        def step(self, e: NDArray[np.float64]) -> float:
            return 0.5 * float(e[0])

    a = simulate(HILPlant(), P(), 10.0, duration=1.0, rpm=1800)
    b = simulate(HILPlant(), 0.5, 10.0, duration=1.0, rpm=1800)
    c = simulate(HILPlant(), ct.tf([0.5], [1.0]), 10.0, duration=1.0, rpm=1800)
    np.testing.assert_array_equal(a.measured, b.measured)
    np.testing.assert_allclose(b.phase, c.phase, atol=1e-12)
    Kc = ct.tf([0.2, 0.1], [1.0, 0.0])
    d = simulate(HILPlant(), Kc, 10.0, duration=1.0, rpm=1800)
    e = simulate(HILPlant(), ct.sample_system(Kc, DT, method="tustin"), 10.0, duration=1.0,
                 rpm=1800)
    np.testing.assert_allclose(d.command, e.command, atol=1e-12)


def test_bad_inputs_raise_clear_errors() -> None:
    G = ct.tf([1.0], [1.0, 1.0])
    with pytest.raises(ValueError, match="reference must have shape"):
        simulate(G, 1.0, np.zeros(10), duration=1.0)
    with pytest.raises(ValueError, match="rpm"):
        simulate(G, 1.0, 0.0, duration=1.0, rpm=-5)
    with pytest.raises(ValueError, match="rpm array must have shape"):
        simulate(G, 1.0, 0.0, duration=1.0, rpm=np.ones(3))
    with pytest.raises(ValueError, match="duration"):
        simulate(G, 1.0, 0.0, duration=0.0)
    with pytest.raises(ValueError, match="dt="):
        simulate(G, ct.tf([1.0], [1.0, -0.5], 0.01), 0.0, duration=1.0)
    with pytest.raises(TypeError, match="plant"):
        simulate("hil", 1.0, 0.0, duration=1.0)
    with pytest.raises(TypeError, match="controller"):
        simulate(G, "P", 0.0, duration=1.0)
    with pytest.raises(ValueError, match="controller maps"):
        simulate(G, np.ones((2, 2)), 0.0, duration=1.0)


def test_to_record_roundtrip(tmp_path: object) -> None:
    res = simulate(HILPlant(), 0.5, lambda t: 10.0 * (t > 0.1), duration=0.6, rpm=1800)
    assert isinstance(res, SimulationResult)
    rec = res.to_record()
    assert rec.dt == DT and rec.n_samples == res.time.size
    np.testing.assert_array_equal(rec.fast["u"], res.command)
    np.testing.assert_array_equal(rec.events["phase"].times, res.event_times)
    np.testing.assert_array_equal(rec.events["phase"].values, res.event_measured)
    import pathlib
    for ext in ("csv", "npz"):
        path = pathlib.Path(str(tmp_path)) / f"run.{ext}"
        write_record(path, rec)
        back = read_record(path)
        np.testing.assert_allclose(back.events["phase"].times, res.event_times, atol=1e-12)
        np.testing.assert_allclose(back.fast["r"], res.reference)


def test_record_states_and_mimo_record_names() -> None:
    G = ct.ss([[-10.0, 0.0], [0.0, -6.0]], [[10.0, 0.0], [0.0, 6.0]], np.eye(2),
              np.zeros((2, 2)))
    res = simulate(G, np.eye(2) * 0.5, np.array([-10.0, -30.0]) * np.ones((200, 1)),
                   duration=1.0, rpm=1200, events_per_cycle=1, record_states=True)
    assert res.states is not None and res.states.shape == (200, 2)
    np.testing.assert_allclose(res.phase, res.states, atol=1e-12)     # C = I
    # 1 event per cycle at 1200 rpm: every 100 ms (the dyno's closed-loop rate)
    np.testing.assert_allclose(np.diff(res.event_times), 0.1, atol=1e-12)
    rec = res.to_record()
    assert {"r1", "r2", "u1", "u2", "y1", "y2"} <= set(rec.fast)
    assert set(rec.events) == {"phase1", "phase2"}


def test_plant_gets_speed_at_interval_midpoints_on_a_ramp() -> None:
    plant = _Integrator()
    simulate(plant, None, 1.0, duration=0.5, rpm=lambda s: 1000.0 + 500.0 * np.asarray(s),
             quantization=0)
    for t0, t1, rpm in plant.calls:
        assert rpm == pytest.approx(1000.0 + 500.0 * 0.5 * (t0 + t1), rel=1e-12)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(rpm=st.floats(600.0, 7000.0), epc=st.sampled_from([1, 2, 4, 8, 16]),
       frac=st.floats(0.0, 0.999))
def test_event_grid_properties(rpm: float, epc: int, frac: float) -> None:
    offset = frac * 720.0 / epc
    res = simulate(_Integrator(), None, 1.0, duration=0.4, rpm=rpm, events_per_cycle=epc,
                   quantization=0, event_offset=offset)
    period = 120.0 / (rpm * epc)
    ev = res.event_times
    # evenly spaced, starting at the offset, up to the last tick
    # events within 1e-9 dt of a tick are snapped onto it (documented in simulate)
    np.testing.assert_allclose(ev, (np.arange(ev.size) + frac) * period, rtol=0,
                               atol=1e-9 * DT + 1e-12)
    assert ev[-1] <= res.time[-1] + 1e-12 and ev[-1] + period > res.time[-1] - 1e-12
    # seen at the next tick at or after the event; held value = the sample's value
    assert np.all(res.time[res.event_tick] >= ev - 1e-12)
    assert np.all(res.time[res.event_tick] - ev < DT + 1e-12)
    np.testing.assert_allclose(res.measured[res.event_tick[-1]], ev[-1], atol=1e-12)

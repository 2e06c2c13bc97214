"""vvtlab.simulate_batch (issue 14 point 6): each loop of a batch equals the
one-at-a-time vvtlab.simulate of the same loop (to 1e-12; single-channel loops bit
for bit), over the simulator's multi-rate semantics: events between ticks, at ticks,
several per tick, quantization, saturation, both controller timings."""

from __future__ import annotations

import control as ct
import numpy as np
import pytest

from vvtlab.plants import LinearPlant
from vvtlab.signals import square_wave, time_grid
from vvtlab.simulation import simulate, simulate_batch

DT = 0.005
FIELDS = ("command", "measured", "phase", "controller_output", "event_measured",
          "event_phase")


def _plants(rng: np.random.Generator, b: int) -> list[ct.StateSpace]:
    """Second-order bench-like plants k / ((tau1 s + 1)(tau2 s + 1)), zoh at the tick."""
    out = []
    for _ in range(b):
        k, t1, t2 = rng.uniform(20, 60), rng.uniform(0.05, 0.2), rng.uniform(0.01, 0.04)
        g = ct.tf([k], [t1, 1.0]) * ct.tf([1.0], [t2, 1.0])
        out.append(ct.ss(ct.sample_system(g, DT, method="zoh")))
    return out


def _compare(batch, runs, atol: float) -> None:
    for i, one in enumerate(runs):
        got = batch.result(i)
        np.testing.assert_array_equal(got.event_times, one.event_times)
        np.testing.assert_array_equal(got.event_tick, one.event_tick)
        for f in FIELDS:
            a, b = getattr(got, f), getattr(one, f)
            assert a.shape == b.shape, (f, a.shape, b.shape)
            if atol == 0:
                assert a.tobytes() == b.tobytes(), (i, f, float(np.max(np.abs(a - b))))
            else:
                np.testing.assert_allclose(a, b, rtol=0, atol=atol, err_msg=f"{i} {f}")


@pytest.mark.parametrize(("rpm", "epc", "q", "timing"), [
    (1500.0, 4, 1.0, "same-tick"),       # events every 4 ticks, on ticks
    (1800.0, 4, 1.0, "same-tick"),       # 16.7 ms: events between ticks
    (1800.0, 4, 0.0, "next-tick"),
    (13000.0, 4, 0.5, "same-tick"),      # several events within one tick
    (1000.0, 1, 1.0, "next-tick"),       # one per cycle, as on the dyno
])
def test_batch_equals_one_at_a_time_siso(rpm, epc, q, timing) -> None:
    rng = np.random.default_rng(11)
    plants = _plants(rng, 6)
    ctrls = [ct.tf([kp, ki], [1.0, 0.0]) for kp, ki in rng.uniform(0.005, 0.03, (6, 2))]
    t = time_grid(3.0, DT)
    r = square_wave(t, -20.0, 0.0, 1.0) + 0.3 * np.sin(3.0 * t)
    kw = dict(duration=3.0, rpm=rpm, events_per_cycle=epc, quantization=q, timing=timing)
    batch = simulate_batch(plants, ctrls, r, input_limits=(-0.5, 0.5), **kw)
    runs = [simulate(LinearPlant(g, input_limits=(-0.5, 0.5)), k, r, **kw)
            for g, k in zip(plants, ctrls, strict=True)]
    assert batch.size == 6 and batch.phase.shape == (t.size, 6)
    assert np.any(np.abs(batch.command) == 0.5)           # saturation was exercised
    _compare(batch, runs, atol=0.0)                        # bit for bit


def test_batch_shared_controller_and_linear_plants_with_limits() -> None:
    rng = np.random.default_rng(3)
    plants = [LinearPlant(g, input_limits=(0.0, 5.0)) for g in _plants(rng, 4)]
    t = time_grid(2.0, DT)
    r = square_wave(t, 1.0, 20.0, 0.5)
    batch = simulate_batch(plants, 0.1, r, duration=2.0, rpm=1200.0)
    runs = [simulate(pl, 0.1, r, duration=2.0, rpm=1200.0) for pl in plants]
    _compare(batch, runs, atol=0.0)
    assert batch.command.min() == 0.0


def test_batch_equals_one_at_a_time_mimo() -> None:
    rng = np.random.default_rng(5)
    plants = []
    for _ in range(4):
        a = np.array([[-5.0, 1.0], [0.0, -8.0]]) * rng.uniform(0.7, 1.3)
        g = ct.ss(a, [[10.0, 0.0], [1.0, 6.0]], [[1.0, 0.0], [0.3, 1.0]], np.zeros((2, 2)))
        plants.append(ct.ss(ct.sample_system(g, DT, method="zoh")))
    pi = ct.tf([0.3, 0.2], [1.0, 0.0])
    k = ct.append(ct.ss(pi), ct.ss(0.5 * pi))
    t = time_grid(2.0, DT)
    r = np.column_stack([square_wave(t, 0.0, 5.0, 0.7), 2.0 * np.sin(3.0 * t)])
    batch = simulate_batch(plants, k, r, duration=2.0, rpm=1800.0)
    runs = [simulate(g, k, r, duration=2.0, rpm=1800.0) for g in plants]
    assert batch.command.shape == (t.size, 4, 2)
    _compare(batch, runs, atol=1e-12)                      # numpy's matmul in simulate


def test_batch_refuses_what_it_cannot_run() -> None:
    g = _plants(np.random.default_rng(0), 2)
    with pytest.raises(ValueError, match="plants\\[0\\] must be discrete at the tick"):
        simulate_batch([ct.tf([1.0], [0.1, 1.0])], 0.1, 1.0, duration=0.1)
    with pytest.raises(ValueError, match="same state, input and output sizes"):
        simulate_batch([g[0], ct.ss(ct.sample_system(ct.tf([1.0], [0.1, 1.0]), DT))], 0.1,
                       1.0, duration=0.1)
    with pytest.raises(ValueError, match="controllers must be one controller or 2"):
        simulate_batch(g, [0.1, 0.2, 0.3], 1.0, duration=0.1)
    with pytest.raises(ValueError, match="timing must be one of"):
        simulate_batch(g, 0.1, 1.0, duration=0.1, timing="soon")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="plants must be a non-empty sequence"):
        simulate_batch([], 0.1, 1.0, duration=0.1)

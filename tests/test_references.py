"""Reference trajectories (SPEC §6; thesis §4.4)."""

from __future__ import annotations

import numpy as np
import pytest

from vvtlab.signals import si_hcci_transition, sinusoid, square_wave, steps, time_grid


def test_time_grid() -> None:
    t = time_grid(1.0, 0.005)
    assert t.size == 200 and t[0] == 0.0 and abs(t[-1] - 0.995) < 1e-12


def test_steps_and_square() -> None:
    t = time_grid(4.0)
    r = steps(t, [0.0, -20.0, 0.0], [1.0, 3.0])
    assert r[t < 1.0].max() == 0.0 and np.all(r[(t >= 1.0) & (t < 3.0)] == -20.0)
    sq = square_wave(t, -20.0, 0.0, 2.0)
    assert np.all(sq[t < 1.0] == -20.0) and np.all(sq[(t >= 1.0) & (t < 2.0)] == 0.0)
    with pytest.raises(ValueError, match="levels"):
        steps(t, [0.0], [1.0])


@pytest.mark.parametrize("rpm", [1500.0, 2000.0])
def test_si_hcci_transition_thesis_shape(rpm: float) -> None:
    # thesis §4.4: 40° retard in 3 engine cycles, 50 % / 33.3 % / 16.7 % per cycle
    cycle = 120.0 / rpm
    t = np.array([0.0, cycle, 2 * cycle, 3 * cycle, 4 * cycle])
    r = si_hcci_transition(t, rpm=rpm)
    np.testing.assert_allclose(r, [0.0, -20.0, -20.0 - 40.0 / 3, -40.0, -40.0], atol=1e-12)
    # bench version: 20° in 3 cycles
    rb = si_hcci_transition(t, rpm=rpm, change=-20.0)
    np.testing.assert_allclose(rb[3], -20.0)


def test_sinusoid() -> None:
    t = time_grid(1.0)
    s = sinusoid(t, amplitude=10.0, frequency=1.0, mean=20.0)
    assert abs(s.mean() - 20.0) < 1e-9 and abs(s.max() - 30.0) < 1e-3
    with pytest.raises(ValueError, match="frequency"):
        sinusoid(t, amplitude=1.0, frequency=0.0)

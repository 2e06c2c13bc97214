"""Controller timing of vvtlab.simulate (issue 13 point 3): ``timing="next-tick"``.

Invariant: a one-tick delay between a sample and the controller using it is the same
loop as the same-tick loop of a plant with an extra unit delay ``1/z`` on its
measurement.  With one crank event per tick (6000 rpm, 4 events per cycle: 5 ms) the
delayed plant is ``z^-1 G`` as a discrete LTI model at the tick, so the two runs must
give the same commands and the same controller inputs (up to the rounding of the
augmented state-space products).
"""

from __future__ import annotations

import control as ct
import numpy as np
import pytest

from vvtlab.plants import HILPlant
from vvtlab.signals import square_wave, time_grid
from vvtlab.simulation import simulate

DT = 0.005


def _unit_delay(p: int) -> ct.StateSpace:
    """``p`` parallel unit delays ``1/z`` at the tick."""
    return ct.ss(np.zeros((p, p)), np.eye(p), np.eye(p), np.zeros((p, p)), DT)


def _pair(G: ct.StateSpace, K: object, r: np.ndarray, duration: float):
    delayed_plant = ct.ss(_unit_delay(G.noutputs) * G)
    late = simulate(G, K, r, duration=duration, rpm=6000.0, quantization=0,
                    timing="next-tick")
    same = simulate(delayed_plant, K, r, duration=duration, rpm=6000.0, quantization=0)
    return late, same


def test_next_tick_equals_a_unit_delay_on_the_measurement_siso() -> None:
    G = ct.sample_system(ct.ss(ct.tf([45.0], [0.1, 1.0]) * ct.tf([1.0], [0.02, 1.0])), DT,
                         method="zoh")
    K = ct.sample_system(ct.tf([0.02, 0.01], [1.0, 0.0]), DT, method="tustin")
    t = time_grid(3.0, DT)
    r = square_wave(t, -20.0, 0.0, 1.0) + 0.5 * np.sin(5.0 * t)
    late, same = _pair(G, K, r, 3.0)
    assert late.event_times.size == t.size                 # one event per tick
    np.testing.assert_allclose(late.command, same.command, rtol=0, atol=1e-12)
    np.testing.assert_allclose(late.measured, same.measured, rtol=0, atol=1e-12)
    # and the timing matters: the same-tick loop on G is a different loop
    now = simulate(G, K, r, duration=3.0, rpm=6000.0, quantization=0)
    assert np.max(np.abs(now.command - late.command)) > 1e-3
    assert late.metadata["timing"] == "next-tick" and now.metadata["timing"] == "same-tick"


def test_next_tick_equals_a_unit_delay_on_the_measurement_mimo() -> None:
    G = ct.sample_system(ct.ss([[-5.0, 1.0], [0.0, -8.0]], [[10.0, 0.0], [1.0, 6.0]],
                               [[1.0, 0.0], [0.3, 1.0]], np.zeros((2, 2))), DT, method="zoh")
    pi = ct.sample_system(ct.tf([0.3, 0.2], [1.0, 0.0]), DT, method="tustin")
    K = ct.append(ct.ss(pi), ct.ss(0.5 * pi))
    t = time_grid(2.0, DT)
    r = np.column_stack([square_wave(t, 0.0, 5.0, 0.7), 2.0 * np.sin(3.0 * t)])
    late, same = _pair(G, K, r, 2.0)
    assert late.command.shape == (t.size, 2)
    np.testing.assert_allclose(late.command, same.command, rtol=0, atol=1e-12)
    np.testing.assert_allclose(late.measured, same.measured, rtol=0, atol=1e-12)


def test_next_tick_uses_the_reading_held_one_tick_earlier_multirate() -> None:
    # 1800 rpm: events every 16.7 ms, between ticks; 1 degree quantization.
    t = time_grid(1.0, DT)
    r = square_wave(t, 0.0, 10.0, 0.5)
    res = simulate(HILPlant(), 0.5, r, duration=1.0, rpm=1800.0, timing="next-tick")
    seen = np.ceil(res.event_times / DT - 1e-9).astype(int)
    np.testing.assert_array_equal(res.event_tick, seen + 1)
    # the reading the same-tick controller would hold at tick k-1, from the events alone
    held = np.empty(t.size)
    for k in range(t.size):
        j = np.nonzero(seen <= k)[0]
        held[k] = res.event_measured[j[-1]]
    np.testing.assert_array_equal(res.measured[1:], held[:-1])
    assert res.measured[0] == res.event_measured[0]        # the reading at t = 0
    np.testing.assert_allclose(res.controller_output, 0.5 * (r - res.measured), atol=1e-12)


def test_timing_is_checked() -> None:
    with pytest.raises(ValueError, match=r"simulate: timing must be one of 'same-tick', "
                                         r"'next-tick', got 'late'"):
        simulate(HILPlant(), 0.5, 1.0, duration=0.1, timing="late")  # type: ignore[arg-type]


class _ArrayOnly:
    """The hydraulic bench seen only through the Plant protocol (no float interface)."""

    def __init__(self, inner: object) -> None:
        self._p = inner
        self.n_inputs, self.n_outputs = inner.n_inputs, inner.n_outputs
        self.input_limits = inner.input_limits

    def reset(self, *, rng, rpm, phase=None):
        self._p.reset(rng=rng, rpm=rpm, phase=phase)

    def advance(self, u, t0, t1, rpm):
        self._p.advance(u, t0, t1, rpm)

    def phase(self):
        return self._p.phase()


@pytest.mark.parametrize("timing", ["same-tick", "next-tick"])
def test_float_interface_gives_the_array_path_bit_for_bit(timing) -> None:
    from vvtlab.plants import make_plant

    t = time_grid(3.0, DT)
    r = square_wave(t, -20.0, 0.0, 1.0)
    pi = ct.tf([0.2, 0.1], [1.0, 0.0])
    runs = [simulate(plant, pi, r, duration=3.0, rpm=1300.0, rng=4, timing=timing)
            for plant in (make_plant("hydraulic-bench", rpm=1300.0, oil_psi=45.0),
                          _ArrayOnly(make_plant("hydraulic-bench", rpm=1300.0, oil_psi=45.0)))]
    assert hasattr(make_plant("hydraulic-bench"), "advance_scalar")
    for f in ("command", "measured", "phase", "event_measured", "controller_output"):
        assert getattr(runs[0], f).tobytes() == getattr(runs[1], f).tobytes(), f

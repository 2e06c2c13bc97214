"""The simulator reproduces the recorded reference runs, to rounding.

``tests/data/sim_reference.npz`` was written by this module
(``python tests/test_simulation_reference.py --write``) on the simulator as it
was before the tick loop was made one (commit cc7691c, two loops: a SISO loop
on floats and a multichannel loop on arrays; the cases then said ``seed=N``,
now ``rng=N``, the same ``default_rng(N)``).  For each case it holds, per
result array, the SHA-256 of the full float64/int64 bytes (kept as the
recording's fingerprint, not compared), the first ``HEAD`` rows, and summary
statistics (size, sum, min, max).

The comparison is to rounding, not to the bit (docs/conventions.md, "Tests across
releases"): the recording was made on another machine, and part of every case's
arithmetic is a dependency's -- the discretized plants and controllers
(``control.sample_system`` -> scipy's ``expm``, ``tf2ss``), numpy's ``sin``/``exp``
(SIMD kernels that differ by an ulp between CPUs).  On numpy 2.4.6 / scipy 1.17.1 /
control 0.10.2 ``linear_single_rate``'s ZOH plant differs from the recording's in
the last bit, and 293 of its 300 recorded commands by up to 8.6e-16 (3.5e-15 of
the phase's scale).  Each float field is held to ``RTOL`` = 1e-12 of its scale
(the largest recorded magnitude, at least 1 °CA / 1 V): an LTI recursion over N
ticks accumulates ~N eps cond (400-800 ticks, eps 2.2e-16, loop gain ~10:
~1e-12); measured, a 64-ulp (1.4e-14) relative perturbation of every case's
reference moves no field by more than 8.6e-14 of its scale (12x below RTOL),
while the recording and today's releases differ by 3.5e-15 at most (300x below);
any change of the loop's semantics (a tick of delay, another discretization, a
different random draw) moves fields by 1e-3 or more of their scale.  The sums hold
to ``N * RTOL * scale``.  ``event_tick`` (integers) is compared exactly: ticks come
from event times snapped within 1e-9 dt of a tick (vvtlab's integer logic).  A
quantized ``measured`` value could jump by a quantizer step if the phase lay within
rounding of a step boundary; none of the recorded runs does (the perturbation above
moves no quantized sample).

Re-recorded cases (only these; every other case is still the cc7691c recording):
``hydraulic``, ``hydraulic_bias``, ``dyno``, ``dyno_open_loop`` and ``dyno_scalar_gain``
after the issue-13 calibration round of the bench and the dyno (oil-compliance
"push-on" after flow-limited travel, void onset 0.94 on the bench and 0.7 on the dyno,
branch ``bench``; see docs/plants.md, "Calibration round (issue 13)"), which changes
their large-signal behaviour by design; ``dyno``, ``dyno_open_loop`` and
``dyno_scalar_gain`` once more after the dyno's push-on was capped at 0.22 V and its void
gain set to 0.02 (branch ``dyno2``: fig3-30's P = 0.1 step no longer overshoots beyond
the nominal model; docs/plants.md, "Dyno push-on cap").  ``python tests/test_simulation_reference.py
--write NAME ...`` re-records the named cases only.
"""

from __future__ import annotations

import hashlib
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import control as ct
import numpy as np
import pytest

from vvtlab.design import EVVTFeedforward, HalfSpeedFeedforward
from vvtlab.plants import EVVTBench, EVVTModel, HILPlant, LinearPlant, make_plant
from vvtlab.signals import square_wave, time_grid
from vvtlab.simulation import SimulationResult, simulate

DATA = Path(__file__).parent / "data" / "sim_reference.npz"
HEAD = 300
FIELDS = ("reference", "command", "measured", "phase", "rpm", "event_times",
          "event_measured", "event_phase", "event_tick", "controller_output",
          "feedforward", "states")
PI = ct.tf([0.2, 0.1], [1.0, 0.0])                     # PI (3.28), Tustin at 5 ms


class _Integrating:
    """A controller object (not LinearController): ``u = 0.3 e + sum(0.01 e)``."""

    def __init__(self) -> None:
        self.acc = np.zeros(1)

    def reset(self) -> None:
        self.acc = np.zeros(1)

    def step(self, e: Any) -> Any:
        self.acc = self.acc + 0.01 * np.asarray(e, dtype=float)
        return 0.3 * np.asarray(e, dtype=float) + self.acc


def _hydraulic() -> SimulationResult:
    t = time_grid(4.0, 0.005)
    bench = make_plant("hydraulic-bench", rpm=1500.0, oil_psi=60.0)
    return simulate(bench, PI, square_wave(t, -20.0, 0.0, 1.0), duration=4.0, rpm=1500.0,
                    rng=0)


def _hydraulic_bias() -> SimulationResult:
    t = time_grid(3.0, 0.005)
    bench = make_plant("hydraulic-bench", rpm=1000.0, oil_psi=45.0)
    return simulate(bench, 0.1, square_wave(t, -24.0, -4.0, 1.0), duration=3.0, rpm=1000.0,
                    bias=bench.null_duty(-14.0), initial_phase=-14.0, rng=7,
                    record_states=True)


def _dyno() -> SimulationResult:
    t = time_grid(3.0, 0.005)
    pi = ct.tf([0.07, 0.01], [1.0, 0.0])
    r = np.column_stack([square_wave(t, -30.0, -10.0, 1.0), square_wave(t, -20.0, -5.0, 1.5)])
    return simulate(make_plant("engine-dyno", rpm=1800.0, combusting=True),
                    ct.append(ct.ss(pi), ct.ss(pi)), r, duration=3.0, rpm=1800.0,
                    events_per_cycle=1, rng=2, record_states=True)


def _dyno_gain_open() -> SimulationResult:
    dyno = make_plant("engine-dyno", rpm=1500.0)
    t = time_grid(2.0, 0.005)
    u = np.column_stack([2.5 + 0.5 * square_wave(t, -1.0, 1.0, 0.5),
                         np.full(t.size, 2.4)])
    return simulate(dyno, None, u, duration=2.0, rpm=1500.0, rng=1)


def _dyno_scalar_gain() -> SimulationResult:
    dyno = make_plant("engine-dyno", rpm=1500.0)
    return simulate(dyno, 0.05, -15.0, duration=2.0, rpm=1500.0, events_per_cycle=4,
                    bias=dyno.null_duty((-15.0, -15.0)), rng=4)


def _hil() -> SimulationResult:
    t = time_grid(3.0, 0.005)
    return simulate(HILPlant(), 0.5, square_wave(t, -20.0, 0.0, 1.0), duration=3.0,
                    rpm=1800.0, event_offset=22.5, record_states=True)


def _hil_varying_rpm() -> SimulationResult:
    return simulate(HILPlant(), PI, "square:-20,0,1", duration=3.0,
                    rpm=lambda t: 1200.0 + 400.0 * np.sin(2.0 * t), quantization=0.5)


def _hil_object_controller() -> SimulationResult:
    t = time_grid(2.0, 0.005)
    rpm = np.linspace(1000.0, 2500.0, t.size)
    return simulate(HILPlant(), _Integrating(), lambda tt: 10.0 * np.sin(3.0 * tt),
                    duration=2.0, rpm=rpm, events_per_cycle=2, quantization=0.25)


def _high_order_controller() -> SimulationResult:
    # 14 states: LinearController's array path (not its float path)
    k = ct.ss(PI) * ct.ss(ct.tf([1.0], [0.001, 1.0])) ** 13
    t = time_grid(2.0, 0.005)
    return simulate(HILPlant(), k, square_wave(t, -10.0, 10.0, 0.5), duration=2.0,
                    rpm=1500.0)


def _evvt_bench_ff() -> SimulationResult:
    t = time_grid(3.0, 0.005)
    r = 20.0 + square_wave(t, -10.0, 10.0, 1.0)
    return simulate(EVVTBench(), 70.0, r, duration=3.0, rpm=1500.0,
                    feedforward=HalfSpeedFeedforward(), initial_phase=20.0, rng=3,
                    record_states=True)


def _evvt_model_ff() -> SimulationResult:
    t = time_grid(2.0, 0.005)
    r = square_wave(t, 0.0, -40.0, 0.6)
    return simulate(EVVTModel(), ct.tf([40.0, 10.0], [1.0, 0.0]), r, duration=2.0,
                    rpm=2000.0, events_per_cycle=12, quantization=0.0,
                    feedforward=EVVTFeedforward(tau=0.01, gain=1.0 / 6.0), rng=5)


def _open_loop_rng() -> SimulationResult:
    t = time_grid(3.0, 0.005)
    bench = make_plant("hydraulic-bench", rpm=1500.0, oil_psi=60.0)
    u = bench.null_duty(-14.0) + 0.2 * square_wave(t, -1.0, 1.0, 0.5)
    return simulate(bench, None, u, duration=3.0, rpm=np.linspace(1200.0, 1800.0, t.size),
                    rng=np.random.default_rng(11))


def _linear_single_rate() -> SimulationResult:
    g = ct.tf([45.0], [0.1, 1.0]) * ct.tf([1.0], [0.02, 1.0])
    gd = ct.ss(ct.sample_system(g, 0.005, method="zoh"))
    kd = ct.ss(ct.sample_system(PI * 0.1, 0.005, method="tustin"))
    t = time_grid(2.0, 0.005)
    return simulate(LinearPlant(gd), kd, square_wave(t, -20.0, 0.0, 0.5), duration=2.0,
                    rpm=6000.0, quantization=0)


CASES: dict[str, Callable[[], SimulationResult]] = {
    "hydraulic": _hydraulic, "hydraulic_bias": _hydraulic_bias, "dyno": _dyno,
    "dyno_open_loop": _dyno_gain_open, "dyno_scalar_gain": _dyno_scalar_gain, "hil": _hil,
    "hil_varying_rpm": _hil_varying_rpm, "hil_object_controller": _hil_object_controller,
    "high_order_controller": _high_order_controller, "evvt_bench_ff": _evvt_bench_ff,
    "evvt_model_ff": _evvt_model_ff, "open_loop_rng": _open_loop_rng,
    "linear_single_rate": _linear_single_rate,
}


def _arrays(res: SimulationResult) -> dict[str, np.ndarray]:
    out = {}
    for f in FIELDS:
        a = getattr(res, f)
        if a is not None:
            a = np.asarray(a)
            out[f] = np.ascontiguousarray(a, dtype=np.int64 if f == "event_tick"
                                          else np.float64)
    return out


def _digest(a: np.ndarray) -> str:
    return hashlib.sha256(a.tobytes() + repr(a.shape).encode()).hexdigest()


def _record(name: str, res: SimulationResult) -> dict[str, np.ndarray]:
    rows: dict[str, np.ndarray] = {}
    for f, a in _arrays(res).items():
        rows[f"{name}__{f}__sha256"] = np.array(_digest(a))
        rows[f"{name}__{f}__head"] = a[:HEAD]
        rows[f"{name}__{f}__stats"] = np.array(
            [a.size, float(np.sum(a)), float(np.min(a)) if a.size else 0.0,
             float(np.max(a)) if a.size else 0.0])
    return rows


def _write(names: list[str] | None = None) -> None:
    """Record every case, or only ``names`` (keeping the other recorded cases)."""
    rows: dict[str, np.ndarray] = {}
    if names:
        with np.load(DATA) as z:
            rows = {k: z[k] for k in z.files if k.split("__")[0] not in names}
    for name, case in CASES.items():
        if not names or name in names:
            rows.update(_record(name, case()))
    DATA.parent.mkdir(exist_ok=True)
    np.savez_compressed(DATA, **rows)


@pytest.fixture(scope="module")
def reference() -> dict[str, np.ndarray]:
    with np.load(DATA) as z:
        return {k: z[k] for k in z.files}


#: Float fields: at most this fraction of the field's scale from the recording (module
#: docstring: ~N eps cond for 400-800 ticks; 12x the effect of a 64-ulp input perturbation).
RTOL = 1e-12
#: Fields whose values are vvtlab's integer or quantizer logic: compared exactly.
EXACT = ("event_tick",)


def _scale(a: np.ndarray) -> float:
    """The field's magnitude, at least 1 (°CA, V, rpm: an absolute floor of RTOL units)."""
    return max(float(np.max(np.abs(a))) if a.size else 0.0, 1.0)


@pytest.mark.parametrize("name", sorted(CASES))
def test_matches_recorded_reference(name: str, reference: dict[str, np.ndarray]) -> None:
    got = _arrays(CASES[name]())
    want = sorted(k.split("__")[1] for k in reference if k.startswith(name + "__")
                  and k.endswith("__sha256"))
    assert sorted(got) == want, f"{name}: fields {sorted(got)} vs reference {want}"
    for f, a in got.items():
        head = reference[f"{name}__{f}__head"]
        size, total, lo, hi = reference[f"{name}__{f}__stats"]
        assert a.size == int(size), f"{name}.{f}: {a.size} values, recorded {int(size)}"
        assert a[:HEAD].shape == head.shape, f"{name}.{f}: shape"
        if f in EXACT:
            np.testing.assert_array_equal(a[:HEAD], head, err_msg=f"{name}.{f} (first rows)")
            stats = [float(np.sum(a)), float(np.min(a)), float(np.max(a))] if a.size else \
                [0.0, 0.0, 0.0]
            assert stats == [total, lo, hi], f"{name}.{f} (sum, min, max)"
            continue
        tol = RTOL * max(_scale(head), abs(lo), abs(hi), 1.0)
        np.testing.assert_allclose(a[:HEAD], head, rtol=0, atol=tol,
                                   err_msg=f"{name}.{f} (first rows)")
        if a.size:
            assert abs(float(np.sum(a)) - total) <= a.size * tol, f"{name}.{f} (sum)"
            assert abs(float(np.min(a)) - lo) <= tol and abs(float(np.max(a)) - hi) <= tol, \
                f"{name}.{f} (min, max)"


def test_reference_comparison_sees_a_one_tick_delay(reference: dict[str, np.ndarray]) -> None:
    """The tolerance is not a blanket: shifting a case's command by one tick (the smallest
    change of the loop's semantics) is far outside it."""
    a = _arrays(CASES["linear_single_rate"]())["command"]
    head = reference["linear_single_rate__command__head"]
    shifted = np.r_[a[:1], a[:-1]][:HEAD]
    assert np.max(np.abs(shifted - head)) > 1e6 * RTOL * _scale(head)


if __name__ == "__main__" and "--write" in sys.argv:
    _write([a for a in sys.argv[1:] if a != "--write"] or None)

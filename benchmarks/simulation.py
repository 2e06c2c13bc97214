"""Simulator speed: simulated seconds per wall-clock second (issue 5).

Run:  .venv/bin/python benchmarks/simulation.py [--seconds 82] [--cpu]

``--cpu`` times CPU seconds of this process (``time.process_time``) instead of
wall time: steadier on a shared machine when comparing two versions of the loop.

1. The bench loop: 82 s (n = 13 PRBS length, 2 * 8191 * 5 ms) of the virtual
   hydraulic bench at 1500 rpm / 60 psi with the PI controller (3.28) on
   -20 <-> 0 degree steps, if the ``hydraulic-bench`` plant is registered; the
   engine dyno's two-phaser loop (if registered); and the HIL loop (3.25) with
   P = 0.5 at 1800 rpm (events between ticks).
   Target (issue 5): 82 s of the bench loop in under 1 s; issue 14: >= 1000x real
   time (``benchmarks/simulation_batch.py`` prints it beside the batch speed-up).
2. The same linear single-rate loop (plant zoh-sampled at 5 ms, discrete PI,
   one cam event per tick) three ways: vvtlab.simulate, python-control's
   ``input_output_response`` on the closed-loop system, and python-control's
   ``forced_response`` (vectorized LTI simulation), with their max difference.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import control as ct
import numpy as np
from _timing import best_of as _best_of  # benchmarks/_timing.py (scripts run from this folder)

from vvtlab.plants import HILPlant, make_plant, plant_names
from vvtlab.signals import square_wave, time_grid
from vvtlab.simulation import simulate

DT = 0.005


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=82.0, help="simulated seconds (82)")
    ap.add_argument("--repeat", type=int, default=3, help="best of N runs (3)")
    ap.add_argument("--cpu", action="store_true",
                    help="CPU time of this process instead of wall time")
    a = ap.parse_args()
    T = a.seconds
    clock = time.process_time if a.cpu else time.perf_counter

    def best_of(fn: Any, repeat: int) -> tuple[float, Any]:
        return _best_of(fn, repeat, clock)
    t = time_grid(T, DT)
    r = square_wave(t, -20.0, 0.0, 4.0)
    pi = ct.tf([0.2, 0.1], [1.0, 0.0])                    # PI (3.28), Tustin at 5 ms

    what = "cpu" if a.cpu else "wall"
    print(f"vvtlab simulator benchmark: {T:g} simulated s, {t.size} ticks of {DT * 1e3:g} ms, "
          f"best of {a.repeat}, {what} time")
    print(f"{'loop':58s} {what + ' (s)':>9} {'sim s / ' + what + ' s':>15}")
    rows: list[tuple[str, float]] = []
    if "hydraulic-bench" in plant_names():
        def bench() -> Any:
            return simulate(make_plant("hydraulic-bench", rpm=1500.0, oil_psi=60.0), pi, r,
                            duration=T, rpm=1500.0)
        w, _ = best_of(bench, a.repeat)
        rows.append(("hydraulic bench, 1500 rpm, 60 psi, PI (3.28), 4 events/cycle", w))
    else:
        print("  (hydraulic-bench plant not registered yet: bench loop skipped)")
    if "engine-dyno" in plant_names():
        pi_dyno = ct.tf([0.07, 0.01], [1.0, 0.0])       # (3.36) read as 0.07 + 0.01/s
        k2 = ct.append(ct.ss(pi_dyno), ct.ss(pi_dyno))
        r2 = np.column_stack([square_wave(t, -30.0, -10.0, 8.0)] * 2)

        def dyno() -> Any:
            return simulate(make_plant("engine-dyno", rpm=1800.0, combusting=True), k2, r2,
                            duration=T, rpm=1800.0, events_per_cycle=1)
        w, _ = best_of(dyno, a.repeat)
        rows.append(("engine dyno (2 phasers), 1800 rpm, PI (3.36), 1 event/cycle", w))
    w, _ = best_of(lambda: simulate(HILPlant(), 0.5, r, duration=T, rpm=1800.0), a.repeat)
    rows.append(("HIL (3.25), 1800 rpm (16.7 ms events), P = 0.5", w))
    w, _ = best_of(lambda: simulate(HILPlant(), pi, r, duration=T, rpm=1500.0), a.repeat)
    rows.append(("HIL (3.25), 1500 rpm, PI (3.28)", w))
    for name, w in rows:
        print(f"{name:58s} {w:9.3f} {T / w:15.0f}")
    if rows and rows[0][0].startswith("hydraulic"):
        verdict = "meets" if rows[0][1] < 1.0 else "MISSES"
        print(f"  -> bench loop {verdict} the < 1 s target for 82 s ({rows[0][1]:.3f} s "
              f"for {T:g} s); {T / rows[0][1]:.0f}x real time "
              f"({'meets' if T / rows[0][1] >= 1000 else 'MISSES'} issue 14's >= 1000x)")

    # --- linear single-rate loop side by side with python-control -----------------
    G = ct.tf([45.0], [0.1, 1.0]) * ct.tf([1.0], [0.02, 1.0])   # ~45 deg/V bench-like
    Gd = ct.ss(ct.sample_system(G, DT, method="zoh"))
    Kd = ct.ss(ct.sample_system(pi * 0.1, DT, method="tustin"))
    L = ct.feedback(Gd * Kd, 1)
    print()
    print(f"linear single-rate loop (one event per tick, no quantization), {T:g} s:")
    w_v, res = best_of(lambda: simulate(Gd, Kd, r, duration=T, rpm=6000.0, quantization=0),
                        a.repeat)
    w_io, io = best_of(lambda: ct.input_output_response(L, t, r), 1)
    w_fr, fr = best_of(lambda: ct.forced_response(L, t, r), a.repeat)
    d_io = float(np.max(np.abs(res.phase - np.ravel(io.outputs))))
    d_fr = float(np.max(np.abs(res.phase - np.ravel(fr.outputs))))
    print(f"{'tool':58s} {what + ' (s)':>9} {'sim s / ' + what + ' s':>15} {'max |dy|':>10}")
    print(f"{'vvtlab.simulate (multi-rate engine, tick loop)':58s} {w_v:9.3f} {T / w_v:15.0f}"
          f" {'-':>10}")
    print(f"{'control.input_output_response (closed loop)':58s} {w_io:9.3f} "
          f"{T / w_io:15.0f} {d_io:10.1e}")
    print(f"{'control.forced_response (closed loop, vectorized LTI)':58s} {w_fr:9.3f} "
          f"{T / w_fr:15.0f} {d_fr:10.1e}")


if __name__ == "__main__":
    main()

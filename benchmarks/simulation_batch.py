"""Batch simulation speed (issue 14 point 6): the bench loop's real-time factor, and many
linear loops simulated together vs one at a time.

Run:  .venv/bin/python benchmarks/simulation_batch.py [--seconds 82] [--loops 50,200,1000]
      [--cpu]

1. The 82 s hydraulic-bench loop at 1500 rpm / 60 psi, 4 events per cycle, PI (3.28)
   on -20 <-> 0 degree steps: simulated seconds per second (target >= 1000x).
2. B perturbed bench-like plants (45 deg/V +-20 %, 0.1 s +-30 %, 20 ms, zoh at 5 ms)
   under PI 0.1 x (3.28), 82 s each, saturation +-2.5 V, 1 degree quantization, at
   1500 rpm (4 events per cycle, every 4th tick): ``simulate_batch`` on all B at once
   vs ``simulate`` one loop at a time (timed on 10 loops, per loop), with the
   largest difference between the two (target: batch >= 10x faster per loop), each on
   the compiled engine (numba, when installed) and the reference (``engine="python"``:
   numpy over the batch for ``simulate_batch``, the pure-Python loop for ``simulate``).
   Issue 26: the compiled batch's cost per loop at 50 loops within 2x of its cost at
   1000 (printed at the end).
3. The same loops single-rate (one event per tick, no quantization, no saturation),
   where python-control's ``forced_response`` on each closed loop is the peer.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import time
from typing import Any

import control as ct
import numpy as np
from _timing import best_of as _best_of  # benchmarks/_timing.py (scripts run from this folder)

from vvtlab.plants import LinearPlant, make_plant
from vvtlab.signals import square_wave, time_grid
from vvtlab.simulation import simulate, simulate_batch

DT = 0.005
PI = ct.tf([0.2, 0.1], [1.0, 0.0])                     # PI (3.28)


def _plants(b: int, seed: int = 0) -> list[ct.StateSpace]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(b):
        g = (ct.tf([45.0 * rng.uniform(0.8, 1.2)], [0.1 * rng.uniform(0.7, 1.3), 1.0])
             * ct.tf([1.0], [0.02, 1.0]))
        out.append(ct.ss(ct.sample_system(g, DT, method="zoh")))
    return out


def _row(name: str, per_loop: float, seconds: float, ratio: str, diff: str) -> None:
    print(f"{name:52s} {per_loop * 1e3:10.2f} {seconds / per_loop:10.0f} {ratio:>8s} {diff:>10s}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=82.0, help="simulated seconds (82)")
    ap.add_argument("--loops", default="50,200,1000", help="batch sizes (50,200,1000)")
    ap.add_argument("--repeat", type=int, default=3, help="best of N runs (3)")
    ap.add_argument("--cpu", action="store_true", help="CPU time instead of wall time")
    a = ap.parse_args()
    T = a.seconds
    clock = time.process_time if a.cpu else time.perf_counter

    def best_of(fn: Any, repeat: int = a.repeat) -> tuple[float, Any]:
        return _best_of(fn, repeat, clock)

    t = time_grid(T, DT)
    r = square_wave(t, -20.0, 0.0, 4.0)
    what = "cpu" if a.cpu else "wall"
    print(f"vvtlab batch simulation benchmark: {T:g} simulated s per loop, best of {a.repeat}, "
          f"{what} time")
    w, _ = best_of(lambda: simulate(make_plant("hydraulic-bench", rpm=1500.0, oil_psi=60.0),
                                    PI, r, duration=T, rpm=1500.0), max(a.repeat, 7))
    verdict = "meets" if T / w >= 1000 else "MISSES"
    print(f"hydraulic bench 1500 rpm, 4 events/cycle, PI (3.28): {w:.3f} s, "
          f"{T / w:.0f}x real time ({verdict} the >= 1000x target)")
    k = 0.1 * PI
    print(f"\n{'loops (per loop)':52s} {'ms/loop':>10s} {'x real':>10s} {'ratio':>8s} "
          f"{'max |dy|':>10s}")
    for b in [int(s) for s in a.loops.split(",")]:
        plants = _plants(b)
        _multi_rate(plants, k, r, T, best_of)
        _single_rate(plants, k, t, r, T, best_of)


ENGINES = ("compiled", "python") if importlib.util.find_spec("numba") else ("python",)
PER_LOOP: dict[int, float] = {}


def _multi_rate(plants: list[ct.StateSpace], k: ct.TransferFunction, r: Any, T: float,
                best_of: Any) -> None:
    """The loops at 1500 rpm with quantization and saturation, batch vs one at a time."""
    b, n1 = len(plants), min(10, len(plants))
    kw: dict[str, Any] = dict(duration=T, rpm=1500.0)
    print(f"-- {b} loops, 1500 rpm (multi-rate), 1 deg quantization, +-2.5 V")
    w1: dict[str, float] = {}
    for eng in ENGINES:
        w1[eng], ones = best_of(lambda eng=eng: [
            simulate(LinearPlant(g, input_limits=(-2.5, 2.5)), k, r, engine=eng, **kw)
            for g in plants[:n1]], 1)
    base = w1["python"] / n1
    for eng in ENGINES:
        _row(f"  vvtlab.simulate, one loop at a time, {eng}", w1[eng] / n1, T,
             f"{base / (w1[eng] / n1):.1f}", "-")
    for eng in ENGINES:
        wb, res = best_of(lambda eng=eng: simulate_batch(plants, k, r, input_limits=(-2.5, 2.5),
                                                         engine=eng, **kw),
                          1 if b > 200 else 3)
        d = max(float(np.max(np.abs(res.phase[:, i] - one.phase)))
                for i, one in enumerate(ones))
        _row(f"  vvtlab.simulate_batch, {b} together, {eng}", wb / b, T,
             f"{base / (wb / b):.1f}", f"{d:.1e}")
        if eng == "compiled":
            PER_LOOP[b] = wb / b


def _single_rate(plants: list[ct.StateSpace], k: ct.TransferFunction, t: Any, r: Any,
                 T: float, best_of: Any) -> None:
    """The same loops single-rate, beside python-control's forced_response."""
    b = len(plants)
    kd = ct.ss(ct.sample_system(k, DT, method="tustin"))
    kw: dict[str, Any] = dict(duration=T, rpm=6000.0, quantization=0)
    n1 = min(10, b)
    loops = [ct.feedback(g * kd, 1) for g in plants[:n1]]
    wf, outs = best_of(lambda: [ct.forced_response(cl, t, r) for cl in loops], 1)
    print(f"-- {b} loops, single rate (one event per tick), python-control as the peer")
    w1, _ = best_of(lambda: [simulate(g, kd, r, engine="python", **kw) for g in plants[:n1]], 1)
    _row("  control.forced_response, one closed loop at a time", wf / n1, T,
         f"{w1 / wf:.1f}", "-")
    _row("  vvtlab.simulate, one loop at a time, python", w1 / n1, T, "1.0", "-")
    for eng in ENGINES:
        wb, res = best_of(lambda eng=eng: simulate_batch(plants, kd, r, engine=eng, **kw), 1)
        d = max(float(np.max(np.abs(res.phase[:, i] - np.ravel(o.outputs))))
                for i, o in enumerate(outs))
        _row(f"  vvtlab.simulate_batch, {b} together, {eng}", wb / b, T,
             f"{w1 / n1 / (wb / b):.1f}", f"{d:.1e}")


def _verdict() -> None:
    if 50 in PER_LOOP and 1000 in PER_LOOP:
        ratio = PER_LOOP[50] / PER_LOOP[1000]
        print(f"\ncompiled simulate_batch per loop: {PER_LOOP[50] * 1e3:.3f} ms at 50 loops, "
              f"{PER_LOOP[1000] * 1e3:.3f} ms at 1000: ratio {ratio:.2f} "
              f"({'meets' if ratio <= 2.0 else 'MISSES'} issue 26's <= 2); load average "
              f"{os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
    _verdict()

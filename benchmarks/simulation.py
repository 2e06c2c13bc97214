"""Simulator speed: simulated seconds per CPU/wall second, compiled and reference engine
side by side (issues 5, 14, 26).

Run:  .venv/bin/python benchmarks/simulation.py [--seconds 82] [--cpu] [--repeat 5] [--cold]

``--cpu`` times CPU seconds of this process (``time.process_time``) instead of
wall time: steadier on a shared machine.  ``--cold`` compiles the kernels from
scratch (an empty numba cache in a temporary folder) so the compile time printed is
the full one; otherwise it is the one-per-process load of the cached machine code.

1. Each loop with ``engine="compiled"`` (numba; printed only when numba is installed)
   and ``engine="python"`` (the pure-Python reference), with the maximum difference
   between the two runs: 82 s (n = 13 PRBS length, 2 * 8191 * 5 ms) of the virtual
   hydraulic bench at 1500 rpm / 60 psi with the PI controller (3.28) on
   -20 <-> 0 degree steps; the engine dyno's two-phaser loop (PI (3.36), 1800 rpm,
   one event per cycle); the bench at a drive-cycle speed (a per-tick profile between
   800 and 1900 rpm: the phaser's parameters change in nearly every interval); the EVVT
   model with the EVVT feedforward (4.32-4.33) and a PI; the HIL loop (3.25) with
   P = 0.5 at 1800 rpm (events between ticks) and with PI at 1500 rpm.  Targets
   (issue 26, CPU time on an idle core): bench >= 10 000x real time, dyno >= 3 000x.
2. The same linear single-rate loop (plant zoh-sampled at 5 ms, discrete PI,
   one cam event per tick): vvtlab.simulate on both engines, python-control's
   ``input_output_response`` on the closed-loop system, and python-control's
   ``forced_response`` (vectorized LTI simulation), with their max difference.
   Target (issue 26): the compiled loop >= 10x ``forced_response``.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import tempfile
import time
from typing import Any

import control as ct
import numpy as np
from _timing import best_of as _best_of  # benchmarks/_timing.py (scripts run from this folder)

from vvtlab.plants import HILPlant, make_plant, plant_names
from vvtlab.signals import square_wave, time_grid
from vvtlab.simulation import simulate

DT = 0.005


def _cold_cache() -> None:
    """An empty numba cache for this process (set before numba is imported)."""
    os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="vvtlab-numba-")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=82.0, help="simulated seconds (82)")
    ap.add_argument("--repeat", type=int, default=3, help="best of N runs (3)")
    ap.add_argument("--cpu", action="store_true",
                    help="CPU time of this process instead of wall time")
    ap.add_argument("--cold", action="store_true",
                    help="compile the kernels from scratch (empty numba cache)")
    a = ap.parse_args()
    if a.cold:
        _cold_cache()
    T = a.seconds
    clock = time.process_time if a.cpu else time.perf_counter

    def best_of(fn: Any, repeat: int) -> tuple[float, Any]:
        return _best_of(fn, repeat, clock)
    t = time_grid(T, DT)
    r = square_wave(t, -20.0, 0.0, 4.0)
    pi = ct.tf([0.2, 0.1], [1.0, 0.0])                    # PI (3.28), Tustin at 5 ms
    have_numba = importlib.util.find_spec("numba") is not None
    engines = ("compiled", "python") if have_numba else ("python",)

    what = "cpu" if a.cpu else "wall"
    print(f"vvtlab simulator benchmark: {T:g} simulated s, {t.size} ticks of {DT * 1e3:g} ms, "
          f"best of {a.repeat}, {what} time; load average {os.getloadavg()[0]:.1f} on "
          f"{os.cpu_count()} cores")
    if have_numba:
        t0 = time.perf_counter()
        first = simulate(HILPlant(), 0.5, 0.0, duration=0.1, engine="compiled")
        print(f"compiled engine ({first.metadata['engine']}): first call in this process "
              f"{time.perf_counter() - t0:.2f} s wall "
              f"({'compiling from scratch' if a.cold else 'import numba + load the cached kernels'}"
              "; paid once per process, not in the times below)")
        t0 = time.perf_counter()
        simulate(make_plant("hydraulic-bench"), 0.1, -10.0, duration=0.1, engine="compiled")
        print(f"  + the phaser kernels' first call: {time.perf_counter() - t0:.2f} s wall")
    else:
        print("compiled engine: numba not installed (pip install numba): reference only")
    loops: list[tuple[str, Any]] = []
    pi_dyno = ct.tf([0.07, 0.01], [1.0, 0.0])           # (3.36) read as 0.07 + 0.01/s
    k2 = ct.append(ct.ss(pi_dyno), ct.ss(pi_dyno))
    r2 = np.column_stack([square_wave(t, -30.0, -10.0, 8.0)] * 2)
    if "hydraulic-bench" in plant_names():
        loops.append(("hydraulic bench, 1500 rpm, 60 psi, PI (3.28), 4 events/cycle",
                      lambda eng: simulate(make_plant("hydraulic-bench", rpm=1500.0,
                                                      oil_psi=60.0), pi, r, duration=T,
                                           rpm=1500.0, engine=eng)))
        # a drive-cycle-like speed, one sample per tick (linear between): new phaser
        # parameters and an emptied step cache in nearly every interval
        drive = 900.0 + 450.0 * (1.0 - np.cos(2.0 * np.pi * t / T)) + 100.0 * np.sin(
            2.0 * np.pi * t / 7.0)
        loops.append(("hydraulic bench, varying speed 800-1900 rpm (drive cycle), PI",
                      lambda eng: simulate(make_plant("hydraulic-bench", rpm=900.0,
                                                      oil_psi=60.0), pi, r, duration=T,
                                           rpm=drive, engine=eng)))
    if "engine-dyno" in plant_names():
        loops.append(("engine dyno (2 phasers), 1800 rpm, PI (3.36), 1 event/cycle",
                      lambda eng: simulate(make_plant("engine-dyno", rpm=1800.0,
                                                      combusting=True), k2, r2, duration=T,
                                           rpm=1800.0, events_per_cycle=1, engine=eng)))
    if "evvt-model" in plant_names():
        from vvtlab.design import EVVTFeedforward

        r_evvt = 20.0 + square_wave(t, -20.0, 20.0, 2.0)
        loops.append(("EVVT model, 2000 rpm, PI + EVVTFeedforward (4.32), 12 ev/cycle",
                      lambda eng: simulate(make_plant("evvt-model"),
                                           ct.tf([40.0, 10.0], [1.0, 0.0]), r_evvt,
                                           duration=T, rpm=2000.0, events_per_cycle=12,
                                           quantization=0.0, feedforward=EVVTFeedforward(),
                                           engine=eng)))
    loops.append(("HIL (3.25), 1800 rpm (16.7 ms events), P = 0.5",
                  lambda eng: simulate(HILPlant(), 0.5, r, duration=T, rpm=1800.0,
                                       engine=eng)))
    loops.append(("HIL (3.25), 1500 rpm, PI (3.28)",
                  lambda eng: simulate(HILPlant(), pi, r, duration=T, rpm=1500.0,
                                       engine=eng)))
    print(f"{'loop':62s} {'engine':>8} {what + ' (s)':>9} {'x real time':>12} "
          f"{'speed-up':>9} {'max |dy|':>9}")
    factors: dict[str, float] = {}
    for name, run in loops:
        res: dict[str, Any] = {}
        w: dict[str, float] = {}
        for eng in engines:
            w[eng], res[eng] = best_of(lambda eng=eng, run=run: run(eng), a.repeat)
        for eng in engines:
            sp = f"{w['python'] / w[eng]:9.1f}" if eng == "compiled" else f"{'':9s}"
            dy = (f"{float(np.max(np.abs(res[eng].phase - res['python'].phase))):9.1e}"
                  if eng == "compiled" else f"{'':9s}")
            print(f"{name if eng == engines[0] else '':62s} {eng:>8} {w[eng]:9.4f} "
                  f"{T / w[eng]:12.0f} {sp} {dy}")
        factors[name] = T / w[engines[0]]
    for name, target in (("hydraulic bench", 10_000.0), ("engine dyno", 3_000.0)):
        got = [f for n, f in factors.items() if n.startswith(name)]
        if got:
            print(f"  -> {name}: {got[0]:.0f}x real time on the {engines[0]} engine "
                  f"({'meets' if got[0] >= target else 'MISSES'} issue 26's >= {target:.0f}x;"
                  " the target is for an idle core)")

    # --- linear single-rate loop side by side with python-control -----------------
    G = ct.tf([45.0], [0.1, 1.0]) * ct.tf([1.0], [0.02, 1.0])   # ~45 deg/V bench-like
    Gd = ct.ss(ct.sample_system(G, DT, method="zoh"))
    Kd = ct.ss(ct.sample_system(pi * 0.1, DT, method="tustin"))
    L = ct.feedback(Gd * Kd, 1)
    print()
    print(f"linear single-rate loop (one event per tick, no quantization), {T:g} s:")
    w_io, _ = best_of(lambda: ct.input_output_response(L, t, r), 1)
    w_fr, fr = best_of(lambda: ct.forced_response(L, t, r), a.repeat)
    print(f"{'tool':62s} {what + ' (s)':>9} {'x real time':>12} {'vs forced':>9} "
          f"{'max |dy|':>9}")
    for eng in engines:
        w_v, res_v = best_of(lambda eng=eng: simulate(Gd, Kd, r, duration=T, rpm=6000.0,
                                                      quantization=0, engine=eng), a.repeat)
        d_fr = float(np.max(np.abs(res_v.phase - np.ravel(fr.outputs))))
        print(f"{'vvtlab.simulate, engine=' + repr(eng):62s} {w_v:9.4f} {T / w_v:12.0f} "
              f"{w_fr / w_v:9.1f} {d_fr:9.1e}")
    print(f"{'control.input_output_response (closed loop)':62s} {w_io:9.4f} "
          f"{T / w_io:12.0f} {w_fr / w_io:9.2f}")
    print(f"{'control.forced_response (closed loop, vectorized LTI)':62s} {w_fr:9.4f} "
          f"{T / w_fr:12.0f} {1.0:9.1f}")
    print("  (max |dy|: against forced_response; target (issue 26): compiled >= 10x "
          "forced_response)")


if __name__ == "__main__":
    main()

"""The exact PRBS estimator at N ~ 1e5 beside python-control's ``control.markov`` (issue 22).

Run:  .venv/bin/python benchmarks/identification_prbs.py [--repeat 5] [--seeds 5]

The thesis plant G1 = 1/(0.3 s + 1) at 5 ms (the same as ``identification.py`` part 1),
output noise sigma = 0.01, inverse PRBS of order 11 (24 periods) and 13 (6 periods),
about 98 k samples each.  vvtlab: ``markov_prbs`` (skips only the measured start-up
transient, column 'skipped'); python-control: ``control.markov(y, u, 60)`` (least squares
on an N x 60 Toeplitz matrix).  Printed: the Markov error of the first 60 parameters
against the true ones (max |M_k - M_k,true| / max |M_true|, mean over ``--seeds`` noise
draws), the warm time (best of ``--repeat`` in this process) and the cold time (the first
call in a fresh interpreter, after the imports).  Targets: error no worse than
control.markov's, warm ratio >= 10x.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import warnings
from typing import Any

import control
import numpy as np
import scipy.signal as sig
from _timing import best_of  # benchmarks/_timing.py (scripts run from this folder)

import vvtlab
from vvtlab.identification import markov_prbs

DT = 0.005


_COLD = """
import time, warnings, numpy as np, scipy.signal as sig, control, vvtlab
from vvtlab.identification import markov_prbs
u = vvtlab.inverse_prbs({n}, periods={per})
y = sig.lfilter([0.0, {cb!r}], [1.0, -{a!r}], u)
y = y + 0.01 * np.random.default_rng(2026).standard_normal(u.size)
t0 = time.perf_counter(); markov_prbs(u, y, prbs_order={n}); t1 = time.perf_counter()
with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    t2 = time.perf_counter(); control.markov(y, u, 60); t3 = time.perf_counter()
print(t1 - t0, t3 - t2)
"""


def run(repeat: int, seeds: int) -> None:
    g = control.c2d(control.ss(control.tf([1.0], [0.3, 1.0])), DT)
    a, b, c = float(g.A[0, 0]), float(g.B[0, 0]), float(g.C[0, 0])
    q = 60
    M_true = np.array([0.0] + [c * a ** (k - 1) * b for k in range(1, q)])
    scale = float(np.max(np.abs(M_true)))
    print(f"exact PRBS estimator vs control.markov(m=60) at N ~ 1e5, noise 0.01, "
          f"Markov err: mean over {seeds} draws (issue 22)")
    hdr = (f"{'PRBS':>5} {'periods':>8} {'N':>7} {'vvtlab err':>11} {'markov err':>11} "
           f"{'vvtlab warm':>12} {'markov warm':>12} {'ratio':>6} {'vvtlab cold':>12} "
           f"{'markov cold':>12} {'skipped':>8} {'paired diff':>15}")
    print(hdr)
    print("-" * len(hdr))
    for n, per in ((11, 24), (13, 6)):
        u = vvtlab.inverse_prbs(n, periods=per)
        y0 = sig.lfilter([0.0, c * b], [1.0, -a], u)
        ys = [y0 + 0.01 * np.random.default_rng(2026 + i).standard_normal(u.size)
              for i in range(seeds)]
        ev, em = [], []
        for y in ys:
            ev.append(np.max(np.abs(markov_prbs(u, y, prbs_order=n).markov[:q, 0, 0]
                                    - M_true)) / scale)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                em.append(np.max(np.abs(np.asarray(control.markov(y, u, q)).ravel()
                                        - M_true)) / scale)
        d = (np.array(ev) - np.array(em)) / np.mean(em)
        diff, se = float(d.mean()), float(d.std(ddof=1) / np.sqrt(d.size))
        y = ys[0]
        tv, est = best_of(lambda u=u, y=y, n=n: markov_prbs(u, y, prbs_order=n), repeat)

        def run_markov(u: np.ndarray = u, y: np.ndarray = y) -> Any:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                return control.markov(y, u, q)

        tm, _ = best_of(run_markov, repeat)
        out = subprocess.run([sys.executable, "-c", _COLD.format(n=n, per=per, cb=c * b, a=a)],
                             capture_output=True, text=True, check=True)
        cv, cm = (float(x) for x in out.stdout.split())
        print(f"{n:>5} {per:>8} {u.size:>7} {np.mean(ev):>11.2e} {np.mean(em):>11.2e} "
              f"{tv:>12.4f} {tm:>12.4f} {tm / tv:>6.1f} {cv:>12.4f} {cm:>12.4f} "
              f"{est.discarded:>8} {diff:>+7.1%} ± {se:<5.1%}")
    print("   paired diff: mean of (vvtlab err - markov err) over the draws, relative to markov's, "
          "± its standard error (same records).")
    print("   times in s (wall; warm: best of --repeat in this process, cold: the first call in "
          "a fresh interpreter after the imports).\n   Before issue 22 vvtlab dropped the "
          "whole first period (order 13: 16382 samples, err 5.7e-3 vs 4.1e-3); now only the "
          "measured\n   start-up transient ('skipped'), and the weak Nyquist term's pretest works "
          "with any number of periods.")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="best of R runs (default 5)")
    ap.add_argument("--seeds", type=int, default=20, help="noise draws for the Markov error")
    args = ap.parse_args()
    run(max(1, args.repeat), max(1, args.seeds))


if __name__ == "__main__":
    main()

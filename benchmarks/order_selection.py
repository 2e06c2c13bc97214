"""Order selection (``identify(order=None)``) on seeded random plants whose truth is known.

Run:  .venv/bin/python benchmarks/order_selection.py [seeds]

Issue 22 point 4 on cases nobody tuned for: stable SISO plants of order 2..6
(:func:`random_plant`), 1500 samples of a filtered white-noise input, output noise 2,
10 and 30 % of the output's standard deviation, ``seeds`` plants per order and noise
(default 1).  Reference: the same ``identify(..., method="general", q=40)`` call at
every fixed order 1..8; every model is judged on a fresh input against the noise-free
output (the truth).  "ok" needs the chosen order within 1 fit point of the best fixed
order and at most 2 states above the true order (parsimony).  "x" is the CPU time of
``order=None`` over that of the fixed-order fit of the order it picked (target <= 3).
The machine may be shared: read the ratios, not the seconds.  The DaISy records are
in ``benchmarks/identification_general.py`` ("auto" lines).
"""

from __future__ import annotations

import os
import sys
import time
import warnings
from collections import Counter

import control
import numpy as np
import scipy.signal as sig

from vvtlab.identification import OrderSelection, fit_percent, identify

N = 1500
NOISES = (0.02, 0.10, 0.30)


def random_plant(seed: int, n0: int) -> tuple[np.ndarray, np.ndarray]:
    """(numerator, denominator) in z^-1 of a seeded stable order-``n0`` plant: complex
    pole pairs of radius 0.6-0.95 and angle 0.2-2 rad (a real pole 0.3-0.9 when ``n0``
    is odd), a one-sample delay and random numerator coefficients (also used by the
    tests)."""
    rng = np.random.default_rng(seed)
    poles: list[complex] = []
    for _ in range(n0 // 2):
        r, th = rng.uniform(0.6, 0.95), rng.uniform(0.2, 2.0)
        poles += [r * np.exp(1j * th), r * np.exp(-1j * th)]
    if n0 % 2:
        poles.append(complex(rng.uniform(0.3, 0.9)))
    return np.r_[0.0, rng.standard_normal(n0)], np.real(np.poly(poles))


def record(seed: int, n0: int, noise: float, n: int = N
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(u, y, y0) of 2 n samples: the first n identify, the rest validate against the
    noise-free y0 (also used by the tests)."""
    num, den = random_plant(seed, n0)
    rng = np.random.default_rng(1000 + seed)
    u = sig.lfilter([1.0], [1.0, -0.5], rng.standard_normal(2 * n))
    y0 = sig.lfilter(num, den, u)
    return u, y0 + noise * np.std(y0) * rng.standard_normal(2 * n), y0


def fresh_fit(u: np.ndarray, y: np.ndarray, y0: np.ndarray, order: int | None,
              n: int = N) -> tuple[float, int, float]:
    """(fit % on the fresh half against the truth, order, CPU s) of one identify call."""
    t = time.process_time()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = identify(u[:n], y[:n], dt=1.0, q=40, order=order, method="general",
                       options=OrderSelection(max_order=8))
    cpu = time.process_time() - t
    ym = np.asarray(control.forced_response(res.model, U=u).outputs)
    fit = float(fit_percent(y0[n:], ym[n:])[0]) if np.all(np.isfinite(ym)) else -np.inf
    return fit, res.order, cpu


def main(seeds: int = 1) -> None:
    print(__doc__.splitlines()[0])
    print("load average " + " ".join(f"{x:.2f}" for x in os.getloadavg()))
    print(f"{'noise':>5} {'n0':>3} {'seed':>4}  fixed orders 1..8 (fit %)"
          f"{'':>24} {'auto':>4} {'fit':>5} {'-best':>6} {'x':>4} ok")
    tally: Counter[tuple[float, str]] = Counter()
    for noise in NOISES:
        for n0 in range(2, 7):
            for s in range(seeds):
                seed = 22 + 10 * s + n0
                u, y, y0 = record(seed, n0, noise)
                fixed = {k: fresh_fit(u, y, y0, k) for k in range(1, 9)}
                fa, order, ta = fresh_fit(u, y, y0, None)
                best = max(f for f, _, _ in fixed.values())
                ok = fa >= best - 1.0 and order <= n0 + 2
                tally[noise, "cases"] += 1
                tally[noise, "within 1 point"] += fa >= best - 1.0
                tally[noise, "order <= n0 + 2"] += order <= n0 + 2
                tally[noise, "cost <= 3x"] += ta <= 3 * fixed[order][2]
                print(f"{noise:>5.2f} {n0:>3} {seed:>4}  "
                      + " ".join(f"{fixed[k][0]:5.1f}" for k in range(1, 9))
                      + f" {order:>4} {fa:>5.1f} {fa - best:>6.1f} "
                      f"{ta / fixed[order][2]:>4.1f} {'yes' if ok else 'NO'}")
    for noise in NOISES:
        c = tally[noise, "cases"]
        print(f"noise {noise:.2f}: " + ", ".join(
            f"{what} {tally[noise, what]}/{c}"
            for what in ("within 1 point", "order <= n0 + 2", "cost <= 3x")))
    print("load average " + " ".join(f"{x:.2f}" for x in os.getloadavg()))


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 1)

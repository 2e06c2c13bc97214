"""Design speed: OCC iterations and LQG solves, side by side with python-control (issue 4).

Run:  .venv/bin/python benchmarks/design.py

1. The five thesis OCC designs (3.31, 3.33, 3.40, 4.37, 4.43): iterations and wall time
   of the thesis's fixed-exponent update (kappa = 1) and of ``accelerate=True``.
2. One continuous LQG (regulator + filter gains) on the 4.43 plant: vvtlab's
   ``regulator_gain``/``filter_gain`` vs ``control.lqr`` + ``control.lqe``
   (method="scipy": no slycot), and the max gain difference.
3. Running a 5 ms discrete controller for 82 s (16382 ticks): ``DiscreteController.step``
   in a Python loop vs ``control.forced_response`` (vectorized), and the max difference.
"""

from __future__ import annotations

import control as ct
import numpy as np
from _timing import best_of  # benchmarks/_timing.py (scripts run from this folder)

from vvtlab.design import DiscreteController, discretize, thesis_occ, thesis_plant
from vvtlab.design._lqg import filter_gain, regulator_gain


def main() -> None:
    print("1. OCC iteration (from q = 1/ybar, tol 1e-8)")
    print(f"{'eq':>6} {'iter k=1':>9} {'time k=1':>10} {'iter acc':>9} {'time acc':>10} "
          f"{'q*':>10}")
    for eq in ("3.31", "3.33", "3.40", "4.37", "4.43"):
        t1, d1 = best_of(lambda eq=eq: thesis_occ(eq), 3)
        t2, d2 = best_of(lambda eq=eq: thesis_occ(eq, accelerate=True), 3)
        assert abs(d1.q[0] / d2.q[0] - 1) < 1e-6
        print(f"{eq:>6} {d1.iterations:>9} {t1 * 1e3:>8.1f}ms {d2.iterations:>9} "
              f"{t2 * 1e3:>8.1f}ms {d1.q[0]:>10.5g}")

    print("\n2. continuous LQG gains, plant (4.41), q = 0.0139")
    G = thesis_plant("4.41")
    A, B, C = (np.asarray(x) for x in (G.A, G.B, G.C))
    q, V = 0.013925, 0.01 * np.eye(1)

    def ours() -> tuple[np.ndarray, np.ndarray]:
        _, g = regulator_gain(A, B, C, q * np.eye(1), np.eye(1), discrete=False)
        _, f = filter_gain(A, B, C, np.eye(1), V, discrete=False)
        return g, f

    def peer() -> tuple[np.ndarray, np.ndarray]:
        Qs = q * C.T @ C
        k, _, _ = ct.lqr(A, B, 0.5 * (Qs + Qs.T), np.eye(1), method="scipy")
        lq, _, _ = ct.lqe(A, B, C, np.eye(1), V, method="scipy")
        return -np.asarray(k), np.asarray(lq)

    ta, (g1, f1) = best_of(ours, 50)
    tb, (g2, f2) = best_of(peer, 50)
    diff = max(np.abs(g1 - g2).max() / np.abs(g2).max(), np.abs(f1 - f2).max() / np.abs(f2).max())
    print(f"   vvtlab {ta * 1e3:.3f} ms   python-control lqr+lqe {tb * 1e3:.3f} ms   "
          f"max relative gain difference {diff:.2e}")

    print("\n3. discrete controller (3.33, Tustin 5 ms), 16382 ticks")
    kd = discretize(thesis_occ("3.33").controller, 0.005)
    e = np.random.default_rng(0).normal(size=16382)

    def loop() -> np.ndarray:
        return DiscreteController(kd).run(e)

    tl, u1 = best_of(loop, 3)
    tf, r = best_of(lambda: ct.forced_response(kd, U=e), 3)
    u2 = np.squeeze(r.outputs)
    print(f"   DiscreteController.step loop {tl * 1e3:.1f} ms ({tl / e.size * 1e6:.2f} us/tick)"
          f"   control.forced_response {tf * 1e3:.1f} ms   max |diff| "
          f"{np.abs(u1 - u2).max():.2e}")


if __name__ == "__main__":
    main()

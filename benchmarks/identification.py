"""Identification speed and accuracy: vvtlab vs python-control, and vs N4SID (issue 3).

Run:  .venv/bin/python benchmarks/identification.py [--full] [--repeat 3]

1. Same data, two tool chains: the thesis plant G1 = 1/(0.3 s + 1) at 5 ms, driven
   by an inverse PRBS (order chosen so that N = 1e4 / 1e5 / 1e6 samples hold
   whole periods), output noise sigma = 0.01.
   vvtlab: exact periodic PRBS estimator (FFT) + q-Markov COVER (q = 60, order 1).
   python-control: ``control.markov`` (least squares on an N x m Toeplitz
   matrix, m = 60 and m = 300) + ``control.eigensys_realization`` (ERA, r = 1,
   Hankel over all m Markov parameters).
   Printed: wall time (best of ``--repeat``), error of the first 60 Markov
   parameters (relative to max |M_k|), DC-gain error and pole error of the
   order-1 model.  ``control.markov`` holds an N x m float64 matrix (and copies),
   so its N = 1e6, m = 60 run (~1.1 GB) only runs with ``--full`` and m = 300
   (~5.7 GB) never.
2. DaISy flexible robot arm (measured data, first 600 samples identify, rest
   validate; fits from a simulation of the whole record from rest): vvtlab's
   general-input estimator (OKID/ARX, order 10) + COVER (q = 30) against
   nfoursid's N4SID (block rows 10) at the same orders 4, 6, 8.
"""

from __future__ import annotations

import argparse
import warnings
from pathlib import Path
from typing import Any

import control
import numpy as np
import scipy.signal as sig
from _timing import best_of  # benchmarks/_timing.py (scripts run from this folder)

import vvtlab
from vvtlab.identification import dc_gain, fit_percent, markov_prbs, qmarkov_cover

DT = 0.005
HERE = Path(__file__).resolve().parent


def _orders_for(N: int) -> tuple[int, int]:
    """PRBS order and whole periods (>= 2) closest to N samples."""
    best = (9, 2)
    for n in range(6, 18):
        per = N // (2 * (2 ** n - 1))
        if per >= 2:
            best = (n, per)
    return best


def part1(Ns: list[int], repeat: int, full: bool) -> None:
    g = control.c2d(control.ss(control.tf([1.0], [0.3, 1.0])), DT)
    a, b = float(g.A[0, 0]), float(g.B[0, 0])
    c = float(g.C[0, 0])
    q = 60
    M_true = np.array([0.0] + [c * a ** (k - 1) * b for k in range(1, q)])
    pole = a
    rng = np.random.default_rng(2026)
    print("1. G1 = 1/(0.3 s + 1) at 5 ms, inverse PRBS, output noise 0.01; q = 60, order 1")
    hdr = (f"{'N':>9} {'PRBS':>6} {'tool':<34} {'time s':>9} {'Markov err':>11} "
           f"{'DC err':>9} {'pole err':>9}")
    print(hdr)
    print("-" * len(hdr))
    for N in Ns:
        n, per = _orders_for(N)
        u = vvtlab.inverse_prbs(n, periods=per)
        y = sig.lfilter([0.0, c * b], [1.0, -a], u) + 0.01 * rng.standard_normal(u.size)
        Nn = u.size

        def run_vvtlab(u: np.ndarray = u, y: np.ndarray = y, n: int = n
                       ) -> control.StateSpace:
            est = markov_prbs(u, y, prbs_order=n)
            return qmarkov_cover(est.markov, q, 1, dt=DT).model

        def markov_vvtlab(u: np.ndarray = u, y: np.ndarray = y, n: int = n) -> np.ndarray:
            return markov_prbs(u, y, prbs_order=n).markov[:q, 0, 0]

        tv, mv = best_of(run_vvtlab, repeat)
        Mv = markov_vvtlab()
        _row(Nn, n, "vvtlab PRBS exact + COVER", tv, Mv, M_true, mv, pole)
        for mm in (60, 300):
            need_gb = 3 * Nn * mm * 8 / 1e9
            label = f"control.markov(m={mm}) + ERA"
            if (need_gb > 1.0 and not full) or need_gb > 3.0:
                why = "--full runs it" if need_gb <= 3.0 else "not run on a shared machine"
                print(f"{Nn:>9} {n:>6} {label:<34} {'skipped':>9}  (needs ~{need_gb:.1f} GB; "
                      f"{why})")
                continue

            def run_control(mm: int = mm, u: np.ndarray = u, y: np.ndarray = y
                            ) -> tuple[control.StateSpace, np.ndarray]:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    H = control.markov(y, u, mm)
                    # dt=True: no impulse-area scaling of B (Markov parameters as is)
                    # Hankel of all mm Markov parameters (not the default 2r x 2r)
                    hk = (mm - 2) // 2
                    era, _ = control.eigensys_realization(
                        np.asarray(H).reshape(1, 1, -1), 1, m=hk, n=hk, dt=True)
                sysd = control.ss(era.A, era.B, era.C, era.D, DT)
                return sysd, np.asarray(H).ravel()

            tc, (mc, Hc) = best_of(run_control, repeat)
            _row(Nn, n, label, tc, Hc[:q], M_true, mc, pole)
    print("   Markov err: max |M_k - M_k,true| / max |M_true| over k < 60.  control.markov fits "
          "an FIR of length m by least squares\n   over all N samples (the tail beyond m "
          "acts as extra noise); vvtlab averages the steady-state PRBS periods after\n"
          "   discarding the first (1 of 2, 2 of 3, 5 of 6 periods used here): exact up to "
          "folding and noise, at FFT cost.")


def _row(N: int, n: int, label: str, t: float, M: np.ndarray, Mt: np.ndarray,
         model: control.StateSpace, pole: float) -> None:
    err = float(np.max(np.abs(M - Mt)) / np.max(np.abs(Mt)))
    dc = float(dc_gain(model).item())
    p = float(np.real(model.poles()[0]))
    print(f"{N:>9} {n:>6} {label:<34} {t:>9.4f} {err:>11.2e} {abs(dc - 1.0):>9.2e} "
          f"{abs(p - pole):>9.2e}")


def _robot_arm() -> np.ndarray | None:
    for shared in (HERE.parent.parent / "shared", HERE.parent / "shared"):
        f = shared / "data" / "daisy" / "robot-arm.csv"
        if f.is_file():
            return np.loadtxt(f, delimiter=",", skiprows=1)
    return None


def part2(repeat: int) -> None:
    print("\n2. DaISy robot arm: validation fit % (samples 600..1023), same split and orders")
    d = _robot_arm()
    if d is None:
        print("   skipped: ../shared/data/daisy/robot-arm.csv not found")
        return
    u, y = d[:, 0], d[:, 1]
    ni = 600
    mu, my = u[:ni].mean(), y[:ni].mean()
    try:
        import pandas as pd
        from nfoursid.nfoursid import NFourSID
    except ImportError:
        NFourSID = None
    print(f"{'order':>6} {'vvtlab fit %':>13} {'time s':>8} "
          f"{'N4SID br=10':>12} {'br=20':>8} {'br=40':>8} {'time s (40)':>12}")
    for order in (4, 6, 8):
        def run_v(order: int = order) -> control.StateSpace:
            return vvtlab.identify(u[:ni] - mu, y[:ni] - my, dt=1.0, markov=30, order=order,
                                   method="general", arx_order=10).model

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            tv, gv = best_of(run_v, repeat)
        yv = np.asarray(control.forced_response(gv, U=u - mu).outputs) + my
        fv = float(fit_percent(y[ni:], yv[ni:])[0])
        if NFourSID is None:
            print(f"{order:>6} {fv:>13.1f} {tv:>8.4f} {'(nfoursid not installed)':>21}")
            continue
        df = pd.DataFrame({"u": u[:ni] - mu, "y": y[:ni] - my})
        fits, tn = [], 0.0
        for br in (10, 20, 40):
            def run_n(order: int = order, df: Any = df, br: int = br) -> Any:
                nf = NFourSID(df, output_columns=["y"], input_columns=["u"],
                              num_block_rows=br)
                nf.subspace_identification()
                ss, _ = nf.system_identification(rank=order)
                return ss

            tn, ssn = best_of(run_n, repeat)
            gn = control.ss(ssn.a, ssn.b, ssn.c, ssn.d, 1.0)
            if np.max(np.abs(np.linalg.eigvals(gn.A))) >= 1.0:
                fits.append("unstable")
                continue
            yn = np.asarray(control.forced_response(gn, U=u - mu).outputs) + my
            fits.append(f"{float(fit_percent(y[ni:], yn[ni:])[0]):.1f}")
        print(f"{order:>6} {fv:>13.1f} {tv:>8.4f} {fits[0]:>12} {fits[1]:>8} {fits[2]:>8} "
              f"{tn:>12.4f}")
    print("   N4SID (nfoursid) does not enforce stability; an unstable model has no "
          "simulation fit. br = block rows.")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--full", action="store_true",
                    help="also run control.markov at N = 1e6 (~1.5 GB of memory)")
    ap.add_argument("--repeat", type=int, default=3, help="best of R runs (default 3)")
    ap.add_argument("--sizes", default="1e4,1e5,1e6", help="record lengths N")
    args = ap.parse_args()
    Ns = [int(float(x)) for x in args.sizes.split(",")]
    part1(Ns, max(1, args.repeat), args.full)
    part2(max(1, args.repeat))


if __name__ == "__main__":
    main()

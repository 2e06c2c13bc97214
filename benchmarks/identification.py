"""Identification speed and accuracy: vvtlab vs python-control, and vs N4SID (issues 3, 10).

Run:  .venv/bin/python benchmarks/identification.py [--full] [--repeat 3] [--seeds 5]

1. Same data, two tool chains: the thesis plant G1 = 1/(0.3 s + 1) at 5 ms, driven
   by an order-11 inverse PRBS (period 20.5 s, ten times G1's settling time; as many
   whole periods as N = 1e4 / 1e5 / 1e6 samples hold), output noise sigma = 0.01.
   vvtlab: exact periodic PRBS estimator (FFT) + q-Markov COVER (q = 60, order 1).
   python-control: ``control.markov`` (least squares on an N x m Toeplitz
   matrix, m = 60 and m = 300) + ``control.eigensys_realization`` (ERA, r = 1,
   Hankel over all m Markov parameters).
   Printed: wall time (best of ``--repeat``), error of the first 60 Markov
   parameters (max |M_k - M_k,true| relative to max |M_k|, mean over ``--seeds``
   noise draws), DC-gain error and pole error of the order-1 model.
   ``control.markov`` holds an N x m float64 matrix (and copies), so its N = 1e6,
   m = 60 run (~1.1 GB) only runs with ``--full`` and m = 300 (~5.7 GB) never.
   Repeated at N = 1e5 with sigma = 0.001, where control.markov's truncation bias
   (the impulse response beyond m lags) and not the noise sets its error.
2. DaISy flexible robot arm (measured data, first 600 samples identify, rest
   validate; fits from a simulation of the whole record from rest): vvtlab's
   general-input estimator (OKID/ARX, order 10) + COVER (q = 30) against
   nfoursid's N4SID (block rows 10) at the same orders 4, 6, 8.
3. Jittered multi-rate closed loop (issue 10): the HIL plant (3.25) with P = 0.5 at
   5 ms (vvtlab.simulate, HILPlant), cam phase at 4 crank events per cycle, the
   engine speed rippling randomly by +-3 % so that the events fall at irregular
   fractions of a tick, 4 periods of an order-11 inverse PRBS, 1000/1500/1800/2000
   rpm.  The default ``identify(..., order=2, setup="controller", controller=0.5,
   prbs_order=11)`` against the thesis's formula route (3.2) with the general
   estimator: DC error and max |G| error from 0.05 to 2 Hz against (3.25).
4. Evidence on an event-sampled record (issue 21): the lightly damped plant
   8 wn^2 / ((s^2 + 0.1 wn s + wn^2)(s + 8)), wn = 2 pi 3, in the P = 0.2 loop at 1500
   rpm (vvtlab.simulate, speed ripple +-1 %), 4 periods of an order-11 inverse PRBS,
   q = 60, order 3: wall time of the default call (record validation in the loop,
   output-error estimator, band from per-period refits, verdict) beside the call
   without them and the time measured before issue 21.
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
from vvtlab.identification import (
    LoopOptions,
    MarkovOptions,
    PrbsOptions,
    dc_gain,
    fit_percent,
    markov_prbs,
    qmarkov_cover,
)
from vvtlab.io import Record

DT = 0.005
HERE = Path(__file__).resolve().parent


PRBS_ORDER = 11


def _orders_for(N: int) -> tuple[int, int]:
    """PRBS order and whole periods (>= 2) in about N samples."""
    return PRBS_ORDER, max(2, N // (2 * (2 ** PRBS_ORDER - 1)))


def part1(Ns: list[int], repeat: int, full: bool, seeds: int = 5, noise: float = 0.01,
          explain: bool = True) -> None:
    g = control.c2d(control.ss(control.tf([1.0], [0.3, 1.0])), DT)
    a, b = float(g.A[0, 0]), float(g.B[0, 0])
    c = float(g.C[0, 0])
    q = 60
    M_true = np.array([0.0] + [c * a ** (k - 1) * b for k in range(1, q)])
    pole = a
    print(f"\n1. G1 = 1/(0.3 s + 1) at 5 ms, order-11 inverse PRBS, output noise {noise:g}; "
          f"q = 60, order 1; Markov err: mean over {seeds} noise draws")
    hdr = (f"{'N':>9} {'PRBS':>6} {'tool':<34} {'time s':>9} {'Markov err':>11} "
           f"{'DC err':>9} {'pole err':>9}")
    print(hdr)
    print("-" * len(hdr))
    for N in Ns:
        n, per = _orders_for(N)
        u = vvtlab.inverse_prbs(n, periods=per)
        y0 = sig.lfilter([0.0, c * b], [1.0, -a], u)
        ys = [y0 + noise * np.random.default_rng(2026 + i).standard_normal(u.size)
              for i in range(seeds)]
        y = ys[0]
        Nn = u.size

        def run_vvtlab(u: np.ndarray = u, y: np.ndarray = y, n: int = n
                       ) -> control.StateSpace:
            est = markov_prbs(u, y, prbs_order=n)
            return qmarkov_cover(est.markov, q, 1, dt=DT).model

        def markov_vvtlab(u: np.ndarray = u, y: np.ndarray = y, n: int = n) -> np.ndarray:
            return markov_prbs(u, y, prbs_order=n).markov[:q, 0, 0]

        tv, mv = best_of(run_vvtlab, repeat)
        Mv = [markov_vvtlab(y=yi) for yi in ys]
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
            Hs = [Hc] + [run_control(y=yi)[1] for yi in ys[1:]]
            _row(Nn, n, label, tc, [h[:q] for h in Hs], M_true, mc, pole)
    if not explain:
        return
    print("   Markov err: max |M_k - M_k,true| / max |M_true| over k < 60.  control.markov fits "
          "an FIR of length m by least squares\n   over all N samples (bias from the tail "
          "beyond m); vvtlab averages the steady-state PRBS periods after discarding\n"
          "   the first: exact up to folding and noise, at FFT cost.  At sigma = 0.01 both "
          "sit at the noise floor sigma / (a sqrt N);\n   vvtlab's weakly excited Nyquist "
          "term comes from the period's tail (3-s.e. pretest), else its noise would double "
          "the variance.")


def _row(N: int, n: int, label: str, t: float, M: list[np.ndarray], Mt: np.ndarray,
         model: control.StateSpace, pole: float) -> None:
    err = float(np.mean([np.max(np.abs(Mi - Mt)) for Mi in M]) / np.max(np.abs(Mt)))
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
            return vvtlab.identify(u[:ni] - mu, y[:ni] - my, dt=1.0, q=30, order=order,
                                   method="general", options=MarkovOptions(arx_order=10)).model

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


def part3(seed: int = 0) -> None:
    from vvtlab.identification import frequency_response_hz
    from vvtlab.plants import HILPlant, hil_reference_model

    print("\n3. Jittered multi-rate HIL loop (3.25), P = 0.5, 4 events/cycle, speed ripple "
          "+-3 %, 4 periods of an order-11 inverse PRBS")
    f = np.logspace(np.log10(0.05), np.log10(2.0), 40)
    g0 = frequency_response_hz(hil_reference_model(), f)[:, 0, 0]
    print(f"{'rpm':>6} {'tick steps':>10}  {'default (auto)':<34} {'formula (3.2) + general':<30}")
    for rpm in (1000, 1500, 1800, 2000):
        rng = np.random.default_rng(seed + rpm)
        r = vvtlab.inverse_prbs(11, amplitude=5.0, periods=4)
        # random speed ripple, smoothed over ~50 ms: crank events at irregular fractions
        ripple = np.convolve(rng.standard_normal(r.size), np.ones(10) / np.sqrt(10), "same")
        speed = rpm * (1.0 + 0.03 * np.clip(ripple, -1.0, 1.0))
        sim = vvtlab.simulate(HILPlant(), 0.5, r, duration=r.size * DT, rpm=speed,
                              quantization=0.0, event_offset=float(rng.uniform(0, 180)),
                              rng=seed)
        ticks = np.ceil(sim.event_times / DT - 1e-9)
        steps = np.diff(ticks)
        cells = []
        rec = Record.from_arrays(r, sim.event_measured, dt=DT, output_times=sim.event_times)
        for kw in ({}, {"method": "general"}):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                res = vvtlab.identify(
                    rec, input="u", output="y", q=60, order=2, setup="controller",
                    controller=0.5, **kw,  # type: ignore[arg-type]
                    options=(PrbsOptions(prbs_order=11),
                             LoopOptions(loop_method="formula" if kw else "auto")))
            dc = float(dc_gain(res.model).item())
            err = float(np.max(np.abs(np.abs(frequency_response_hz(res.model, f)[:, 0, 0])
                                      / np.abs(g0) - 1)))
            cells.append(f"DC {100 * (dc - 1):+6.2f} %, |G| {100 * err:5.2f} %"
                         + (f" ({res.method})" if not kw else ""))
        print(f"{rpm:>6} {int(steps.min()):>4}..{int(steps.max()):<5}  {cells[0]:<34} "
              f"{cells[1]:<30}")
    print("   DC and |G| errors against (3.25) (DC gain 1), |G| max from 0.05 to 2 Hz.  The "
          "formula route mixes the sampled output with\n   the held feedback the controller "
          "saw; the default 'command' route takes the plant from r -> y and r -> u.")


#: identify(..., order=3) on this record before issue 21 (commit cfbb665, no validation,
#: no band, FIR/COVER model), best of 5 on the shared 2-core machine at load ~2.
BEFORE_ISSUE_21_S = 0.118


def part4(repeat: int) -> None:
    from vvtlab.identification import MarkovOptions, TrustOptions, frequency_response_hz

    print("\n4. Evidence on an event-sampled record: 3 Hz plant (damping 0.05), P = 0.2, "
          "1500 rpm, 4 periods of PRBS 11")
    wn = 2 * np.pi * 3.0
    plant = control.tf([8 * wn ** 2], np.polymul([1.0, 0.1 * wn, wn ** 2], [1.0, 8.0]))
    rng = np.random.default_rng(21)
    r = vvtlab.inverse_prbs(11, periods=4)
    ripple = np.convolve(rng.standard_normal(r.size), np.ones(10) / np.sqrt(10), "same")
    speed = 1500.0 * (1.0 + 0.01 * np.clip(ripple, -1.0, 1.0))
    sim = vvtlab.simulate(plant, 0.2, r, duration=r.size * DT, rpm=speed, quantization=0.0,
                          event_offset=float(rng.uniform(0, 180)), rng=21)
    te, ye = sim.event_times + 0.0015, sim.event_measured  # 1.5 ms event lateness
    rec = Record.from_arrays(r, ye, dt=DT, output_times=te)
    kw = dict(input="u", output="y", q=60, order=3, setup="controller", controller=0.2)
    f = np.logspace(np.log10(0.05), np.log10(2.0), 40)
    g0 = np.abs(frequency_response_hz(control.c2d(control.ss(plant), DT), f)[:, 0, 0])
    print(f"{'call':<46} {'time s':>8} {'|G| err':>8}  verdict")
    prbs = PrbsOptions(prbs_order=11)
    for label, extra in (("default (validation, output-error, band)", (prbs,)),
                         ("FIR/COVER, no validation (the old pipeline)",
                          (prbs, MarkovOptions(event_estimator="fir"),
                           TrustOptions(validate=False)))):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            t, res = best_of(lambda extra=extra: vvtlab.identify(rec, **kw, options=extra),
                             repeat)
        err = float(np.max(np.abs(np.abs(frequency_response_hz(res.model, f)[:, 0, 0])
                                  / g0 - 1)))
        verdict = res.trust.reading()[:60] if res.trust is not None else "-"
        print(f"{label:<46} {t:>8.3f} {100 * err:>7.2f}%  {verdict}")
    print(f"{'before issue 21 (commit cfbb665, measured)':<46} {BEFORE_ISSUE_21_S:>8.3f}")
    print("   Times are best of --repeat on a shared machine; |G| err: max over 0.05-2 Hz "
          "against the zoh plant.")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--full", action="store_true",
                    help="also run control.markov at N = 1e6 (~1.5 GB of memory)")
    ap.add_argument("--repeat", type=int, default=3, help="best of R runs (default 3)")
    ap.add_argument("--sizes", default="1e4,1e5,1e6", help="record lengths N")
    ap.add_argument("--seeds", type=int, default=5, help="noise draws for the Markov error")
    args = ap.parse_args()
    Ns = [int(float(x)) for x in args.sizes.split(",")]
    part1(Ns, max(1, args.repeat), args.full, max(1, args.seeds))
    # where the exactness shows: a tenth of the noise, control.markov's truncation bias
    # (the impulse response beyond m lags) dominates its error
    part1([100000], max(1, args.repeat), args.full, max(1, args.seeds), noise=0.001,
          explain=False)
    part2(max(1, args.repeat))
    part3()
    part4(max(1, args.repeat))


if __name__ == "__main__":
    main()

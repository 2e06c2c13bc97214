"""General-input identification on measured DaISy data: vvtlab vs N4SID (nfoursid) vs ARX.

Run:  .venv/bin/python benchmarks/identification_general.py

Robot arm, heat exchanger (simulation fit) and ball-and-beam (unstable plant:
one-step-ahead prediction fit) from ../shared/data/daisy; first 60 % identify,
the rest validates; identification means removed; models run from rest over the
whole record (identification part as warm-up), the fit is on the validation
part.  vvtlab: ``identify(..., method="general", q=40)`` with default
``GeneralOptions`` (OKID -> COVER -> stability step -> prediction-error
refinement), one-step predictor from ``Identification.predictor_gain``.
N4SID: nfoursid, block rows 10 / 20 / 40, its Kalman gain for the prediction.
ARX: plain least squares, na = nb = 2 and 4.  "U" marks an unstable model
(no simulation fit) or, for prediction, an unstable predictor A - K C; "(U)" after
a vvtlab prediction fit marks an unstable plant model (expected here); "need" is
the issue-10 target, the best of ARX and N4SID at that order minus 1.5 points,
and "ok" says whether vvtlab reaches it; time is the vvtlab identification CPU
time (process time: the machine is shared).
"""

from __future__ import annotations

import time
import warnings
from pathlib import Path

import control
import numpy as np
import scipy.signal as sig

import vvtlab
from vvtlab.identification import fit_percent

HERE = Path(__file__).resolve().parent


def load_daisy(name: str) -> tuple[np.ndarray, np.ndarray] | None:
    """(u, y) of a DaISy record beside the repository, or None (also used by the tests)."""
    for shared in (HERE.parent.parent / "shared", HERE.parent / "shared"):
        f = shared / "data" / "daisy" / f"{name}.csv"
        if f.is_file():
            d = np.loadtxt(f, delimiter=",", skiprows=1)
            return (d[:, 1], d[:, 2]) if name == "exchanger" else (d[:, 0], d[:, 1])
    return None


def arx(u: np.ndarray, y: np.ndarray, na: int) -> tuple[np.ndarray, np.ndarray]:
    """Plain least-squares ARX reference, na = nb, one-sample delay: (a, b) for lfilter
    (also used by the tests)."""
    k = np.arange(na, len(y))
    Phi = np.column_stack([-y[k - i] for i in range(1, na + 1)] +
                          [u[k - i] for i in range(1, na + 1)])
    th = np.linalg.lstsq(Phi, y[k], rcond=None)[0]
    return np.r_[1.0, th[:na]], np.r_[0.0, th[na:]]


def _fmt(x: float | None) -> str:
    return "U" if x is None else f"{x:.1f}"


def run(name: str, predict: bool) -> None:
    data = load_daisy(name)
    if data is None:
        print(f"{name}: skipped (../shared/data/daisy/{name}.csv not found)")
        return
    u, y = data
    ni = int(0.6 * len(u))
    u, y = u - u[:ni].mean(), y - y[:ni].mean()
    kind = "one-step prediction" if predict else "simulation"
    print(f"\n{name}: validation {kind} fit %, samples {ni}..{len(u) - 1}")
    arx = []
    for na in (2, 4):
        a, b = arx(u[:ni], y[:ni], na)
        yh = (sig.lfilter(b, [1.0], u) + sig.lfilter(np.r_[0.0, -a[1:]], [1.0], y)
              if predict else sig.lfilter(b, a, u))
        stable = bool(np.all(np.abs(np.roots(a)) < 1))
        arx.append(float(fit_percent(y[ni:], yh[ni:])[0]) if stable or predict else None)
    print(f"   ARX na=nb=2: {_fmt(arx[0])}   ARX na=nb=4: {_fmt(arx[1])}")
    try:
        import pandas as pd
        from nfoursid.nfoursid import NFourSID
        nfs = []
        for br in (10, 20, 40):
            nf = NFourSID(pd.DataFrame({"u": u[:ni], "y": y[:ni]}), output_columns=["y"],
                          input_columns=["u"], num_block_rows=br)
            nf.subspace_identification()
            nfs.append(nf)
    except ImportError:
        nfs = []
    print(f"{'order':>6} {'vvtlab':>8} {'cpu s':>6} {'N4SID br=10':>12} {'br=20':>7} "
          f"{'br=40':>7} {'need':>6} {'ok':>3}")
    for n in range(2, 9):
        t = time.process_time()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = vvtlab.identify(u[:ni], y[:ni], dt=1.0, q=40, order=n,
                                  method="general")
        tv = time.process_time() - t
        g = res.model
        if predict:
            K = res.predictor_gain
            fv: float | None = float(vvtlab.compare(g, u, y, dt=1.0, horizon=1, warmup=ni,
                                                    kalman_gain=K).fit[0]) \
                if K is not None else None
        else:
            st = bool(np.max(np.abs(np.linalg.eigvals(g.A))) < 1)
            fv = float(vvtlab.compare(g, u, y, dt=1.0, warmup=ni).fit[0]) if st else None
        cols = []
        for nf in nfs:
            ss, _ = nf.system_identification(rank=n)
            gn = control.ss(ss.a, ss.b, ss.c, ss.d, 1.0)
            if predict and np.max(np.abs(np.linalg.eigvals(ss.a - ss.k @ ss.c))) >= 1:
                cols.append(None)  # its innovation-form predictor A - K C is unstable
            elif predict:
                cols.append(float(vvtlab.compare(gn, u, y, dt=1.0, horizon=1, warmup=ni,
                                                 kalman_gain=ss.k).fit[0]))
            elif np.max(np.abs(np.linalg.eigvals(ss.a))) < 1:
                cols.append(float(vvtlab.compare(gn, u, y, dt=1.0, warmup=ni).fit[0]))
            else:
                cols.append(None)
        unst = "" if bool(np.max(np.abs(np.linalg.eigvals(g.A))) < 1) else " (U)"
        need = max(c for c in [*arx, *cols] if c is not None) - 1.5
        ok = "yes" if fv is not None and round(fv, 1) >= round(need, 1) else "NO"
        print(f"{n:>6} {_fmt(fv) + unst:>8} {tv:>6.2f} " +
              " ".join(f"{_fmt(c):>{w}}" for c, w in zip(cols, (12, 7, 7), strict=False)) +
              f" {need:>6.1f} {ok:>3}")


def main() -> None:
    print(__doc__.splitlines()[0])
    run("robot-arm", predict=False)
    run("exchanger", predict=False)
    run("ball-and-beam", predict=True)
    print("\nball-and-beam: the plant is unstable, so vvtlab's model is unstable by design "
          "(a warning says so); (U) marks it.")


if __name__ == "__main__":
    main()

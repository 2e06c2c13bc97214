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
and "ok" says whether vvtlab reaches it.

Speed (issue 22 point 1): "cpu ms" is vvtlab's identification CPU time (process time,
evidence included: validation, band, verdict), "n4 ms" nfoursid's CPU time for the
same order on the same data (its whole pipeline, block rows 20: construction,
subspace step, ``system_identification(rank=n)``) at its faster BLAS setting (the
default thread count or one thread), "x" their ratio (target <= 2).
nfoursid gives no evidence, so the like-for-like columns split vvtlab's time: "fit ms"
is the estimation alone (ARX/OKID, COVER, stability step, refinement: "cpu ms" minus
the evidence), "x fit" its ratio to nfoursid, "ev ms" the evidence (the time spent in
``identify``'s evidence step: validation, band, verdict, timed around it here).  Every
time is the best of ``REPEAT`` runs.  vvtlab runs its identification with one BLAS
thread (``vvtlab._blas``); the "BLAS threads" lines show what that limit is worth.
"auto" is ``order=None`` (orders 1..8 scored), its time against the fixed-order fit
of the order it picks (target <= 3x) and the fit it reaches against the best fixed
order (target within 1 point).  Random SISO plants (seeded; N = 2000, order 4, filtered
white-noise input) follow, and ``markov_general`` (the OKID least squares every
general-input fit starts with) beside one ``lstsq`` of a regressor of its size closes the
run.  The load average is printed first and last: the
machine is shared, so read the ratios, not the seconds.
"""

from __future__ import annotations

import os
import time
import warnings
from pathlib import Path

import control
import numpy as np
import scipy.signal as sig

import vvtlab
from vvtlab.identification import OrderSelection, fit_percent, markov_general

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


def _n4sid_once(u: np.ndarray, y: np.ndarray, n: int, br: int):  # type: ignore[no-untyped-def]
    import pandas as pd
    from nfoursid.nfoursid import NFourSID
    cols = {f"u{j}": u[:, j] for j in range(u.shape[1])}
    cols.update({f"y{j}": y[:, j] for j in range(y.shape[1])})
    nf = NFourSID(pd.DataFrame(cols), output_columns=[f"y{j}" for j in range(y.shape[1])],
                  input_columns=[f"u{j}" for j in range(u.shape[1])], num_block_rows=br)
    nf.subspace_identification()
    ss, _ = nf.system_identification(rank=n)
    return ss


def _n4sid(u: np.ndarray, y: np.ndarray, n: int, br: int):  # type: ignore[no-untyped-def]
    """nfoursid's whole pipeline for one order: (its state-space result, CPU s), the best
    of :data:`REPEAT` runs at the BLAS's default thread count and of as many with one
    BLAS thread (``threadpoolctl``), so nfoursid is timed at its faster setting as vvtlab
    is (vvtlab limits itself to one BLAS thread: ``vvtlab._blas``)."""
    from threadpoolctl import threadpool_limits
    best = float("inf")
    ss = None
    for limit in (None, 1):
        with threadpool_limits(limit, user_api="blas"):
            for _ in range(REPEAT):
                t = time.process_time()
                ss = _n4sid_once(u, y, n, br)
                best = min(best, time.process_time() - t)
    return ss, best


def _load() -> str:
    return "load average " + " ".join(f"{x:.2f}" for x in os.getloadavg())


_EVIDENCE = [0.0]  # CPU s spent in identify's evidence step during the last _vv call
_TIMED = [False]    # the evidence step is timed (main() wraps it; importing does not)


def _time_evidence() -> bool:
    """Time identify's evidence step (validation, band, verdict) by wrapping its methods;
    False when this version of vvtlab has no such step to wrap (then "n/a")."""
    from vvtlab.identification import _identify
    ev = getattr(_identify, "_Evidence", None)
    names = ("choose", "band", "verdict")
    if ev is None or not all(callable(getattr(ev, k, None)) for k in names):
        return False
    for k in names:
        def timed(*a: object, _f: object = getattr(ev, k), **kw: object) -> object:
            t = time.process_time()
            try:
                return _f(*a, **kw)  # type: ignore[operator]
            finally:
                _EVIDENCE[0] += time.process_time() - t
        setattr(ev, k, timed)
    return True


#: Every timing is the best of this many runs (CPU time; the machine is shared: the best
#: run is the one least disturbed), the evidence time that of the same run.
REPEAT = 5


def _vv(u: np.ndarray, y: np.ndarray, order: int | None
        ) -> tuple[vvtlab.Identification, float]:
    best, ev = float("inf"), 0.0
    for _ in range(REPEAT):
        _EVIDENCE[0] = 0.0
        t = time.process_time()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = vvtlab.identify(u, y, dt=1.0, q=40, order=order, method="general",
                                  options=OrderSelection(max_order=8))
        t = time.process_time() - t
        if t < best:
            best, ev = t, _EVIDENCE[0]
    _EVIDENCE[0] = ev
    return res, best


def _split(total: float, tn: float) -> str:
    """The "fit ms", "x fit" and "ev ms" columns of the last _vv call."""
    if not _TIMED[0]:
        return f"{'n/a':>6} {'n/a':>5} {'n/a':>6}"
    fit = total - _EVIDENCE[0]
    return f"{1e3 * fit:>6.1f} {fit / tn:>5.1f} {1e3 * _EVIDENCE[0]:>6.1f}"


def _valfit(g: control.StateSpace, K: np.ndarray | None, u: np.ndarray, y: np.ndarray,
            ni: int, predict: bool) -> float | None:
    if predict:
        return float(vvtlab.compare(g, u, y, dt=1.0, horizon=1, warmup=ni,
                                    kalman_gain=K).fit[0]) if K is not None else None
    st = bool(np.max(np.abs(np.linalg.eigvals(g.A))) < 1)
    return float(vvtlab.compare(g, u, y, dt=1.0, warmup=ni).fit[0]) if st else None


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
    refs = []
    for na in (2, 4):
        a, b = arx(u[:ni], y[:ni], na)
        yh = (sig.lfilter(b, [1.0], u) + sig.lfilter(np.r_[0.0, -a[1:]], [1.0], y)
              if predict else sig.lfilter(b, a, u))
        stable = bool(np.all(np.abs(np.roots(a)) < 1))
        refs.append(float(fit_percent(y[ni:], yh[ni:])[0]) if stable or predict else None)
    print(f"   ARX na=nb=2: {_fmt(refs[0])}   ARX na=nb=4: {_fmt(refs[1])}")
    print(f"{'order':>6} {'vvtlab':>8} {'cpu ms':>6} {'n4 ms':>6} {'x':>5} "
          f"{'fit ms':>6} {'x fit':>5} {'ev ms':>6} "
          f"{'N4SID br=10':>12} {'br=20':>7} {'br=40':>7} {'need':>6} {'ok':>3}")
    U, Yi = u[:ni, None], y[:ni, None]
    fixed: dict[int, tuple[float | None, float]] = {}
    for n in range(2, 9):
        res, tv = _vv(u[:ni], y[:ni], n)
        g = res.model
        fv = _valfit(g, res.predictor_gain, u, y, ni, predict)
        fixed[n] = (fv, tv)
        cols, tn = [], float("nan")
        for br in (10, 20, 40):
            ss, t_br = _n4sid(U, Yi, n, br)
            tn = t_br if br == 20 else tn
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
        need = max(c for c in [*refs, *cols] if c is not None) - 1.5
        ok = "yes" if fv is not None and round(fv, 1) >= round(need, 1) else "NO"
        split = _split(tv, tn)
        print(f"{n:>6} {_fmt(fv) + unst:>8} {1e3 * tv:>6.1f} {1e3 * tn:>6.1f} {tv / tn:>5.1f} "
              f"{split} " +
              " ".join(f"{_fmt(c):>{w}}" for c, w in zip(cols, (12, 7, 7), strict=False)) +
              f" {need:>6.1f} {ok:>3}")
    res, ta = _vv(u[:ni], y[:ni], None)
    fa = _valfit(res.model, res.predictor_gain, u, y, ni, predict)
    best = max((f for f, _ in fixed.values() if f is not None), default=float("nan"))
    t_fix = fixed.get(res.order, (None, float("nan")))[1]
    print(f"  auto: order {res.order}, fit {_fmt(fa)} (best fixed 2..8: {best:.1f}), "
          f"cpu {1e3 * ta:.1f} ms = {ta / t_fix:.1f}x the fixed order-{res.order} fit")
    assert res.order_choice is not None
    print(f"        {res.order_choice.reason}")


def random_plant(rng: np.random.Generator, n: int) -> control.StateSpace:
    """A random stable SISO plant from ``rng``: Gaussian ``A`` scaled to a spectral radius
    drawn from [0.5, 0.95], Gaussian ``B``, ``C``, ``D`` (``control.drss`` draws from
    numpy's global generator, so its plants changed from run to run)."""
    A = rng.standard_normal((n, n))
    A *= rng.uniform(0.5, 0.95) / np.max(np.abs(np.linalg.eigvals(A)))
    return control.ss(A, rng.standard_normal((n, 1)), rng.standard_normal((1, n)),
                      rng.standard_normal((1, 1)), 1.0)


def random_plants(count: int = 5, N: int = 2000, n: int = 4) -> None:
    """Random stable SISO plants (seeded), filtered white-noise input, output noise 1 %."""
    print(f"\nrandom SISO plants, N = {N}, order {n}: fit % of the noise-free output on a "
          "fresh input")
    rng = np.random.default_rng(22)
    print(f"{'plant':>6} {'vvtlab':>8} {'cpu ms':>6} {'N4SID':>7} {'n4 ms':>6} {'x':>5} "
          f"{'fit ms':>6} {'x fit':>5} {'ev ms':>6}")
    for k in range(count):
        g = random_plant(rng, n)
        fu = sig.lfilter([1.0], [1.0, -0.5], rng.standard_normal(2 * N))
        y0 = np.asarray(control.forced_response(g, U=fu).outputs)
        y = y0 + 0.01 * np.std(y0) * rng.standard_normal(2 * N)
        res, tv = _vv(fu[:N], y[:N], n)
        ss, tn = _n4sid(fu[:N, None], y[:N, None], n, 20)
        split = _split(tv, tn)
        fv = float(fit_percent(y0[N:], np.asarray(control.forced_response(
            res.model, U=fu).outputs)[N:])[0])
        gn = control.ss(ss.a, ss.b, ss.c, ss.d, 1.0)
        fn = float(fit_percent(y0[N:], np.asarray(control.forced_response(
            gn, U=fu).outputs)[N:])[0])
        print(f"{k:>6} {fv:>8.2f} {1e3 * tv:>6.1f} {fn:>7.2f} {1e3 * tn:>6.1f} {tv / tn:>5.1f} "
              f"{split}")


def markov_speed() -> None:
    """``markov_general`` (the OKID / ARX least squares of every general-input fit) beside
    its arithmetic: one ``numpy.linalg.lstsq`` of a prebuilt regressor of the same size
    (no regressor build, no Markov recovery)."""
    print("\nmarkov_general (OKID/ARX least squares, L = 500 Markov parameters): CPU ms, "
          "best of 3, beside one lstsq of a prebuilt regressor of its size")
    print(f"{'record':>22} {'N':>7} {'cols':>5} {'markov ms':>10} {'lstsq ms':>9}")
    rng = np.random.default_rng(22)
    cases = []
    for name, lo in (("robot-arm", 16), ("exchanger", 16)):
        data = load_daisy(name)
        if data is not None:
            ni = int(0.6 * len(data[0]))
            cases.append((name, data[0][:ni, None], data[1][:ni, None], lo))
    big = rng.standard_normal((100_000, 4))
    cases.append(("random 2x2 (blocks)", big[:, :2], big[:, 2:], 20))
    for name, u, y, lo in cases:
        cols = (lo + 1) * u.shape[1] + lo * y.shape[1] + 1
        phi = rng.standard_normal((u.shape[0] - lo, cols))
        rhs = rng.standard_normal((u.shape[0] - lo, y.shape[1]))
        tm = tl = float("inf")
        for _ in range(REPEAT):
            t = time.process_time()
            markov_general(u, y, 500, arx_order=lo)
            tm = min(tm, time.process_time() - t)
            t = time.process_time()
            np.linalg.lstsq(phi, rhs, rcond=None)
            tl = min(tl, time.process_time() - t)
        print(f"{name:>22} {u.shape[0]:>7} {cols:>5} {1e3 * tm:>10.2f} {1e3 * tl:>9.2f}")


def _kernels_line() -> str:
    """The refinement's compiled kernels (numba, extra ``fast``): which ran, and the cold
    cost every timing below excludes (best of ``REPEAT`` runs): importing numba and
    loading the cached kernels, paid once per process (compiling them, once per
    installation, is not timed here)."""
    from vvtlab.identification import _pem
    t = time.perf_counter()
    kern = _pem._kernels()
    if kern is None:
        return "refinement: numpy path (numba not installed)"
    rng = np.random.default_rng(0)
    u = rng.standard_normal(200)
    y = sig.lfilter([0.0, 1.0, 0.5], [1.0, -1.2, 0.5], u) + 0.01 * rng.standard_normal(200)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        vvtlab.identify(u, y, dt=1.0, q=10, order=2, method="general")
    import numba
    return (f"refinement: compiled kernels (numba {numba.__version__}); cold cost, once per "
            f"process: {time.perf_counter() - t:.2f} s wall (numba import, cached kernels "
            "loaded, one small identify)")


def blas_threads() -> None:
    """vvtlab with its one-BLAS-thread limit and without it (the BLAS's default count),
    same data, same order: what ``vvtlab._blas`` is worth on this machine."""
    from _timing import best_of  # benchmarks/_timing.py (here: the tests import this file)
    from threadpoolctl import threadpool_info

    from vvtlab import _blas
    counts = sorted({d["num_threads"] for d in threadpool_info() if d["user_api"] == "blas"})
    print(f"\nBLAS threads (default here: {counts}): vvtlab CPU and wall ms, best of {REPEAT}")
    for name, n in (("exchanger", 6), ("robot-arm", 8)):
        data = load_daisy(name)
        if data is None:
            continue
        u, y = data
        ni = int(0.6 * len(u))
        u, y = u[:ni] - u[:ni].mean(), y[:ni] - y[:ni].mean()
        row = []
        for keep in (False, True):
            _blas._KEEP = keep
            try:
                tc, _ = best_of(lambda u=u, y=y, n=n: _quiet(u, y, n), REPEAT, time.process_time)
                tw, _ = best_of(lambda u=u, y=y, n=n: _quiet(u, y, n), REPEAT)
            finally:
                _blas._KEEP = False
            row.append(f"{1e3 * tc:7.1f} cpu {1e3 * tw:7.1f} wall")
        print(f"   {name} order {n}: one thread {row[0]}   default threads {row[1]}")


def _quiet(u: np.ndarray, y: np.ndarray, n: int) -> vvtlab.Identification:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return vvtlab.identify(u, y, dt=1.0, q=40, order=n, method="general")


def main() -> None:
    _TIMED[0] = _time_evidence()
    print(__doc__.splitlines()[0])
    print(_load())
    print(_kernels_line())
    run("robot-arm", predict=False)
    run("exchanger", predict=False)
    run("ball-and-beam", predict=True)
    print("\nball-and-beam: the plant is unstable, so vvtlab's model is unstable by design "
          "(a warning says so); (U) marks it.")
    random_plants()
    markov_speed()
    blas_threads()
    print(_load())


if __name__ == "__main__":
    main()

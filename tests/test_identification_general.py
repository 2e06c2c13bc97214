"""General-input identification (issue 10, Build item 3): MIMO, stability, refinement.

DaISy data (real measurements, ../shared/data/daisy): first 60 % identify, the rest
validates; models are simulated from rest over the whole record (identification
part as warm-up) with the identification means removed, as in
test_identification_daisy.py.  The references are computed here, on the same
split: nfoursid's N4SID (block rows 10, 20, 40; best stable one per order) and a
plain least-squares ARX (na = nb = 2 and 4).
"""

from __future__ import annotations

import functools
import warnings
from pathlib import Path

import control
import numpy as np
import pytest
import scipy.signal as sig

from _daisy import daisy, reference
from vvtlab.identification import GeneralOptions, compare, fit_percent, identify

REPO = Path(__file__).resolve().parents[1]


def _stable(g: control.StateSpace) -> bool:
    return bool(np.max(np.abs(np.linalg.eigvals(g.A))) < 1.0)


def _true_2x2() -> control.StateSpace:
    A = np.diag([0.95, 0.8, -0.6, 0.5])
    A[0, 1], A[1, 0] = 0.25, -0.25
    B = np.array([[1.0, 0.2], [0.0, 1.0], [0.5, -0.5], [1.0, 1.0]])
    C = np.array([[1.0, 0.0, 0.5, 0.0], [0.0, 1.0, 0.0, 0.7]])
    return control.ss(A, B, C, np.zeros((2, 2)), 1.0)


def _markov(g: control.StateSpace, L: int) -> np.ndarray:
    M = [np.asarray(g.D)]
    Ak = np.eye(g.nstates)
    for _ in range(1, L):
        M.append(g.C @ Ak @ g.B)
        Ak = Ak @ g.A
    return np.array(M)


def test_mimo_coloured_inputs_and_noise_markov_frequency_response_stable():
    g = _true_2x2()
    rng = np.random.default_rng(11)
    N = 3000
    # coloured, non-PRBS inputs: low-pass noise plus a slow sine on input 2
    u = sig.lfilter([1.0], [1.0, -0.7], rng.normal(size=(N, 2)), axis=0)
    u[:, 1] += 0.5 * np.sin(2 * np.pi * np.arange(N) / 97.0)
    _, y0, _ = sig.dlsim((g.A, g.B, g.C, g.D, 1.0), u)
    noise = sig.lfilter([1.0, 0.5], [1.0, -0.6], rng.normal(size=(N, 2)), axis=0)
    y = y0 + 0.05 * np.std(y0, axis=0) * noise / np.std(noise, axis=0)
    w = np.linspace(0.01, 3.0, 40)
    Gt = np.asarray(g.frequency_response(w, squeeze=False).complex)
    Mt = _markov(g, 40)
    for n in (2, 4, 6, 8):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # d2c note: the true pole -0.6 has no zoh log
            warnings.filterwarnings("error", message=".*unstable", category=RuntimeWarning)
            res = identify(u, y, dt=1.0, q=20, order=n, method="general")
        assert _stable(res.model), n
        if n >= 4:
            Ge = np.asarray(res.model.frequency_response(w, squeeze=False).complex)
            rel = np.abs(Ge - Gt).max() / np.abs(Gt).max()
            Me = _markov(res.model, 40)
            mrel = np.abs(Me - Mt).max() / np.abs(Mt).max()
            assert rel < 0.05 and mrel < 0.05, (n, rel, mrel)


def test_unstable_model_warns_and_options_are_checked():
    rng = np.random.default_rng(5)
    u = rng.normal(size=400)
    y = np.cumsum(np.cumsum(u)) * 0.01  # double integrator: Markov parameters grow
    # vvtlab's own warnings, whatever else a dependency warns about (python-control's
    # "singular matrix" for the pole at z = 1 used to be the only one on some builds: the
    # double pole came out at |z| = 1 - 1.1e-16, and the check was a bare ``>= 1``)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = identify(u, y, dt=1.0, q=10, order=2, method="general")
    ours = [str(w.message) for w in caught if str(w.message).startswith("identify: ")]
    assert any(m.startswith("identify: the identified model is unstable") for m in ours), ours
    assert any(m.startswith("identify: the identified plant is unstable") for m in ours), ours
    assert not [w for w in caught if "singular matrix" in str(w.message)]  # not passed on
    assert any("grow" in s for s in res.notes)
    with pytest.raises(ValueError, match=r"GeneralOptions\.stability"):
        GeneralOptions(stability="always")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"GeneralOptions\.max_radius"):
        GeneralOptions(max_radius=1.0)
    with pytest.raises(ValueError, match=r"GeneralOptions\.rest_weight"):
        GeneralOptions(rest_weight=-0.1)
    with pytest.raises(ValueError, match=r"GeneralOptions\.holdout"):
        GeneralOptions(holdout=0.9)
    with pytest.raises(TypeError, match=r"GeneralOptions\.drift must be True or False"):
        GeneralOptions(drift=1)  # type: ignore[arg-type]


def test_marginal_pole_counts_as_unstable_on_either_side_of_the_circle():
    """The rounding of a pole on the unit circle does not decide vvtlab's warning: a
    spectral radius within ``UNIT_CIRCLE_MARGIN`` (1e-6, see its comment) of 1 is not
    asymptotically stable whichever side it lands on; a clearly stable one is."""
    from vvtlab.identification._pem import UNIT_CIRCLE_MARGIN, not_asymptotically_stable

    eps = np.finfo(float).eps
    for rho in (1.0 - eps, 1.0, 1.0 + eps, 1.0 - 2e-8, 1.02):
        assert not_asymptotically_stable(rho), rho
    for rho in (0.0, 0.9, 1.0 - 10 * UNIT_CIRCLE_MARGIN):
        assert not not_asymptotically_stable(rho), rho


def test_order_selection_refuses_a_marginal_pole_on_either_side_of_the_circle():
    """choose_order's admissibility uses the same rule: a candidate whose pole lies within
    rounding of z = 1 is not stable (and its DC gain is NaN, with no python-control
    warning), so the stable candidate is picked whatever the rounding."""
    from vvtlab.identification import OrderSelection
    from vvtlab.identification._order import choose_order

    eps = np.finfo(float).eps
    for pole in (1.0 - 4 * eps, 1.0, 1.0 + 4 * eps):
        marginal = control.ss([[pole]], [[1.0]], [[0.1]], [[0.0]], 1.0)
        stable = control.ss([[0.9]], [[1.0]], [[0.1]], [[0.0]], 1.0)
        models = {1: (marginal, 95.0, 0.0), 2: (stable, 94.9, 0.0)}
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            choice = choose_order([1, 2], 1, 1.0, models.__getitem__, OrderSelection())
        assert choice.order == 2, (pole, choice.reason)
        assert not choice.scores[0].stable and choice.scores[1].stable, pole


def test_overparametrized_model_of_a_record_started_mid_operation_holds_from_rest():
    """Lightly damped 4th-order plant (poles at radius 0.995 and 0.99), band-limited
    input (nothing above 0.2 cycles/sample), the record starting mid-operation (its
    initial state is not zero), 2 % white output noise.  At orders 4..8 the default
    general path gives a stable model whose frequency response in the excited band
    is within 2 % of the truth and whose from-rest fit on fresh data is at the
    noise limit.  (With ``rest_weight=0`` the order-8 fit parks a mode on the unit
    circle that its fitted initial state cancels: it fails from rest.)"""
    rng = np.random.default_rng(3)
    pz = [0.995 * np.exp(0.35j), 0.99 * np.exp(0.8j)]
    den = np.real(np.poly([pz[0], np.conj(pz[0]), pz[1], np.conj(pz[1])]))
    g = control.ss(control.tf([0, 0.02, -0.01, 0.015, 0.0], den, 1.0))
    b, a = sig.butter(6, 0.4)
    u = sig.lfilter(b, a, rng.normal(size=4200))
    y0 = sig.dlsim((g.A, g.B, g.C, g.D, 1.0), u)[1][:, 0]
    u, y0 = u[3000:], y0[3000:]  # drop the first 3000 samples: the record starts mid-way
    y = y0 + 0.02 * np.std(y0) * rng.normal(size=y0.size)
    ni = 720
    w = np.linspace(0.05, 1.0, 60)
    Gt = np.asarray(g(np.exp(1j * w))).ravel()
    for n in (4, 6, 8):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # d2c notes
            warnings.filterwarnings("error", message=".*unstable", category=RuntimeWarning)
            res = identify(u[:ni], y[:ni], dt=1.0, q=40, order=n, method="general")
        assert _stable(res.model), n
        Ge = np.array([np.asarray(res.model(np.exp(1j * x))).ravel()[0] for x in w])
        rel = np.abs(Ge - Gt).max() / np.abs(Gt).max()
        fit = float(compare(res.model, u, y, dt=1.0, warmup=ni).fit[0])
        assert rel < 0.02 and fit > 97.0, (n, rel, fit)


# ---------------------------------------------------------------- DaISy records
_REF = reference()
arx = _REF.arx
_daisy = daisy


@functools.cache
def _n4sid(name: str, br: int) -> object:
    pd = pytest.importorskip("pandas")
    nf_mod = pytest.importorskip("nfoursid.nfoursid")
    u, y, ni = _split(name)
    nf = nf_mod.NFourSID(pd.DataFrame({"u": u[:ni], "y": y[:ni]}), output_columns=["y"],
                         input_columns=["u"], num_block_rows=br)
    nf.subspace_identification()
    return nf


def n4sid_models(name: str, order: int) -> list[object]:
    """nfoursid's N4SID models (block rows 10, 20, 40) of the identification part."""
    return [_n4sid(name, br).system_identification(rank=order)[0]  # type: ignore[attr-defined]
            for br in (10, 20, 40)]


def _split(name: str) -> tuple[np.ndarray, np.ndarray, int]:
    u, y = _daisy(name)
    ni = int(0.6 * len(u))
    return u - u[:ni].mean(), y - y[:ni].mean(), ni


@functools.cache
def daisy_rows(name: str) -> tuple[tuple[int, float, float, bool], ...]:
    """(order, vvtlab validation fit %, best reference fit %, stable) at orders 2..8."""
    u, y, ni = _split(name)
    arx_fit = max(float(fit_percent(y[ni:], sig.lfilter(b, a, u)[ni:])[0])
                  for a, b in (arx(u[:ni], y[:ni], na) for na in (2, 4)))
    rows = []
    for n in range(2, 9):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # d2c notes (negative real poles)
            res = identify(u[:ni], y[:ni], dt=1.0, q=40, order=n, method="general")
        fit = float(compare(res.model, u, y, dt=1.0, warmup=ni).fit[0])
        n4 = [float(compare(control.ss(s.a, s.b, s.c, s.d, 1.0), u, y, dt=1.0,
                            warmup=ni).fit[0])
              for s in n4sid_models(name, n)
              if np.max(np.abs(np.linalg.eigvals(s.a))) < 1.0]
        rows.append((n, round(fit, 1), round(max([arx_fit, *n4]), 1), _stable(res.model)))
    print(name, "(order, vvtlab fit %, best reference %, stable):", rows)
    return tuple(rows)


@pytest.mark.parametrize("name", ["robot-arm", "exchanger"])
def test_daisy_stable_model_at_every_order(name: str):
    rows = daisy_rows(name)
    assert all(st for *_, st in rows), rows


@pytest.mark.parametrize("name", ["robot-arm", "exchanger"])
def test_daisy_fit_at_least_best_reference_minus_1_5(name: str):
    rows = daisy_rows(name)
    assert all(f >= r - 1.5 for _, f, r, _ in rows), rows


@functools.cache
def ball_rows() -> tuple[float, tuple[tuple[int, float, bool], ...]]:
    u, y, ni = _split("ball-and-beam")
    ref = 0.0
    for na in (2, 4):
        a, b = arx(u[:ni], y[:ni], na)
        yp = sig.lfilter(b, [1.0], u) + sig.lfilter(np.r_[0.0, -a[1:]], [1.0], y)
        ref = max(ref, float(fit_percent(y[ni:], yp[ni:])[0]))
    rows = []
    for n in range(2, 9):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the plant is unstable: warned
            res = identify(u[:ni], y[:ni], dt=1.0, q=40, order=n, method="general")
        K = res.predictor_gain
        ok = K is not None and bool(
            np.max(np.abs(np.linalg.eigvals(res.model.A - K @ res.model.C))) < 1.0)
        fit = float(compare(res.model, u, y, dt=1.0, horizon=1, warmup=ni,
                            kalman_gain=K).fit[0]) if K is not None else -np.inf
        rows.append((n, round(fit, 1), ok))
    print("ball-and-beam one-step prediction fit % (order, vvtlab, stable predictor); "
          "ARX best", round(ref, 1), rows)
    return ref, tuple(rows)


def test_ball_and_beam_prediction_model_has_stable_predictor():
    _, rows = ball_rows()
    assert all(ok for *_, ok in rows), rows


def test_ball_and_beam_one_step_prediction_fit():
    ref, rows = ball_rows()
    assert all(f >= ref - 1.5 for _, f, _ in rows), rows

"""Markov estimators, q-Markov COVER, multi-rate PRBS, LTI tools, bad input (issue 3)."""

from __future__ import annotations

import warnings

import control
import numpy as np
import pytest
import scipy.signal as sig

import vvtlab
from vvtlab.identification import (
    MarkovOptions,
    PrbsOptions,
    balanced_truncation,
    cancel_pole_zero,
    d2c,
    dc_gain,
    event_ticks,
    fit_percent,
    frequency_response_hz,
    identify,
    markov_general,
    markov_prbs,
    markov_white,
    qmarkov_cover,
    remove_mode,
    suggest_order,
)
from vvtlab.io import Record

DT = 0.005

# the random test systems have poles on the negative real axis: no zoh d2c (noted)
pytestmark = pytest.mark.filterwarnings("ignore:identify. no continuous model:RuntimeWarning")


# ----------------------------------------------------------------- helpers


def random_stable(rng: np.random.Generator, n: int, p: int, m: int):
    """Random stable discrete system: random poles in 0.3 <= |z| <= 0.9 (real or
    complex pairs), random B, C, D, random similarity transform."""
    A = np.zeros((n, n))
    i = 0
    while i < n:
        r = rng.uniform(0.3, 0.9)
        if n - i >= 2 and rng.uniform() < 0.5:
            th = rng.uniform(0.1, 2.5)
            a, b = r * np.cos(th), r * np.sin(th)
            A[i:i + 2, i:i + 2] = [[a, b], [-b, a]]
            i += 2
        else:
            A[i, i] = r * rng.choice([-1.0, 1.0])
            i += 1
    T = rng.standard_normal((n, n)) + 2 * np.eye(n)
    A = T @ A @ np.linalg.inv(T)
    B = rng.standard_normal((n, m))
    C = rng.standard_normal((p, n))
    D = rng.standard_normal((p, m))
    return A, B, C, D


def true_markov(A, B, C, D, L):
    out = [np.asarray(D, dtype=float)]
    x = np.asarray(B, dtype=float)
    for _ in range(1, L):
        out.append(C @ x)
        x = A @ x
    return np.array(out)


def simulate(A, B, C, D, u):
    u = np.atleast_2d(np.asarray(u, dtype=float).T).T
    x = np.zeros(A.shape[0])
    y = np.empty((u.shape[0], C.shape[0]))
    for k in range(u.shape[0]):
        y[k] = C @ x + D @ u[k]
        x = A @ x + B @ u[k]
    return y


def dlsim(A, B, C, D, u):
    """Fast exact simulation of a discrete SISO/MIMO state-space model (lfilter per pair)."""
    u = np.atleast_2d(np.asarray(u, dtype=float).T).T
    p, m = C.shape[0], B.shape[1]
    y = np.zeros((u.shape[0], p))
    for i in range(p):
        for j in range(m):
            num, den = sig.ss2tf(A, B[:, [j]], C[[i]], D[[i]][:, [j]])
            y[:, i] += sig.lfilter(num[0], den, u[:, j])
    return y


def rel_err(Mhat, M):
    return float(np.max(np.abs(Mhat - M)) / np.max(np.abs(M)))


# ----------------------------------------------------------------- Must show 1


@pytest.mark.parametrize("kind", ["inverse", "plain"])
def test_random_siso_orders_1_to_8_first_100_markov_exact(kind):
    rng = np.random.default_rng(20260312)
    gen = vvtlab.inverse_prbs if kind == "inverse" else vvtlab.prbs
    u = gen(10, periods=3)
    for n in range(1, 9):
        A, B, C, D = random_stable(rng, n, 1, 1)
        y = simulate(A, B, C, D, u)
        est = markov_prbs(u, y, prbs_order=10, kind=kind)
        res = qmarkov_cover(est.markov, 3 * n + 2, n)
        assert res.suggested_order == n
        s = res.model
        M = true_markov(A, B, C, D, 100)
        Mi = true_markov(s.A, s.B, s.C, s.D, 100)
        assert rel_err(Mi, M) < 1e-8, (kind, n)
        assert np.max(np.abs(np.linalg.eigvals(s.A))) < 1.0


def test_random_2x2_orders_1_to_8_first_100_markov_exact():
    """2x2: each input excited by its own PRBS record (the exact estimator is
    single-input), stacked; and both inputs at once through identify(general)."""
    rng = np.random.default_rng(7)
    u = vvtlab.inverse_prbs(10, periods=3)
    for n in range(1, 9):
        A, B, C, D = random_stable(rng, n, 2, 2)
        cols = []
        for j in range(2):
            uj = np.zeros((u.size, 2))
            uj[:, j] = u
            y = simulate(A, B, C, D, uj)
            cols.append(markov_prbs(u, y, prbs_order=10).markov)
        Mest = np.concatenate(cols, axis=2)
        res = qmarkov_cover(Mest, 2 * n + 2, n)
        M = true_markov(A, B, C, D, 100)
        s = res.model
        assert rel_err(true_markov(s.A, s.B, s.C, s.D, 100), M) < 1e-8, n
        # joint two-input record (independent random binary inputs), OKID estimator
        uu = rng.choice([-1.0, 1.0], size=(3000, 2))
        yy = simulate(A, B, C, D, uu)
        r = identify(uu, yy, dt=1.0, q=2 * n + 2, order=n, method="general",
                     options=MarkovOptions(arx_order=n + 2))
        g = r.model
        assert rel_err(true_markov(g.A, g.B, g.C, g.D, 100), M) < 1e-8, n


def test_two_simultaneous_prbs_inverse_and_plain_exact():
    """An inverse and a plain PRBS of the same order at once (odd / even harmonics):
    both columns' Markov parameters exact, single-rate and with an odd output ratio."""
    rng = np.random.default_rng(31)
    u1 = vvtlab.inverse_prbs(9, periods=4)
    u2 = vvtlab.prbs(9, periods=8, offset=2.0)
    u = np.column_stack([u1, u2])
    for n in (2, 5):
        A, B, C, D = random_stable(rng, n, 2, 2)
        y = simulate(A, B, C, D, np.column_stack([u1, u2 - 2.0]))
        M = true_markov(A, B, C, D, 100)
        est = markov_prbs(u, y, prbs_order=9)
        assert est.markov.shape == (511, 2, 2)
        assert rel_err(est.markov[:100], M) < 1e-10
        ticks = np.arange(0, u1.size, 3)
        est3 = markov_prbs(u, y[ticks], prbs_order=9, output_ticks=ticks)
        assert rel_err(est3.markov[:100], M) < 1e-10
    with pytest.raises(ValueError, match="p must be odd"):
        t4 = np.arange(0, u1.size, 4)
        markov_prbs(u, y[t4], prbs_order=9, output_ticks=t4)
    with pytest.raises(ValueError, match="one inverse and one plain"):
        markov_prbs(np.column_stack([u1, -u1]), y, prbs_order=9)


def test_output_noise_error_shrinks_as_periods_grow():
    rng = np.random.default_rng(3)
    A, B, C, D = random_stable(rng, 4, 1, 1)
    M = true_markov(A, B, C, D, 100)
    errs, errs_markov = [], []
    for periods in (2, 8, 32):
        u = vvtlab.inverse_prbs(9, periods=periods)
        y = dlsim(A, B, C, D, u) + 0.02 * rng.standard_normal((u.size, 1))
        est = markov_prbs(u, y, prbs_order=9)
        errs_markov.append(rel_err(est.markov[:100], M))
        r = qmarkov_cover(est.markov, 12, 4)
        s = r.model
        errs.append(rel_err(true_markov(s.A, s.B, s.C, s.D, 100), M))
    assert errs_markov[0] > errs_markov[1] > errs_markov[2], errs_markov
    assert errs[0] > errs[1] > errs[2], errs
    # about 1/sqrt(periods - 1): 31/1 periods averaged -> at least 3x smaller error
    assert errs[2] < errs[0] / 3.0, errs
    # (with 10x the noise the weakest mode, singular value 2.5e-5 of the first,
    # sinks below the noise floor and the order-4 error stalls near 4e-3: the
    # realization error then shrinks only once the floor drops below that mode.)


def test_white_noise_estimator_converges():
    rng = np.random.default_rng(11)
    A, B, C, D = random_stable(rng, 3, 1, 1)
    u = rng.standard_normal(200_000)
    y = dlsim(A, B, C, D, u)
    est = markov_white(u, y, 60)
    M = true_markov(A, B, C, D, 60)
    assert est.markov.shape == (60, 1, 1)
    # statistical error ~ ||M|| / sqrt(N) ~ 3e-3 relative
    assert rel_err(est.markov, M) < 0.02


def test_white_and_fir_estimators_from_slow_samples():
    """Multi-rate without a PRBS: slow output every 4 ticks (plus an irregular
    event pattern), white fast input; the correlation estimator converges
    statistically and the multi-rate FIR least squares is exact (noise-free) up to
    the FIR truncation."""
    rng = np.random.default_rng(17)
    A, B, C, D = random_stable(rng, 3, 1, 1)
    u = rng.standard_normal(120_000)
    y = dlsim(A, B, C, D, u)[:, 0]
    M = true_markov(A, B, C, D, 40)
    ticks = np.arange(3, u.size, 4)
    w = markov_white(u, y[ticks], 40, output_ticks=ticks)
    assert w.output_ratio == 4
    assert rel_err(w.markov, M) < 0.05  # ~ 1/sqrt(30000) statistical error
    # FIR truncation after 120 lags is below 1e-9 for this system
    assert np.max(np.abs(np.linalg.eigvals(A))) ** 120 < 1e-9
    irregular = np.cumsum(rng.integers(2, 6, size=20_000))
    irregular = irregular[irregular < u.size]
    g = markov_general(u, y[irregular], 40, arx_order=120, output_ticks=irregular,
                       offset=False)
    assert rel_err(g.markov, M) < 1e-8


def test_general_estimator_with_coloured_input_beats_white_estimator():
    rng = np.random.default_rng(5)
    A, B, C, D = random_stable(rng, 3, 1, 1)
    u = sig.lfilter([1.0], [1.0, -0.8], rng.standard_normal(20_000))  # coloured
    y = dlsim(A, B, C, D, u)
    M = true_markov(A, B, C, D, 50)
    e_gen = rel_err(markov_general(u, y, 50, arx_order=6).markov, M)
    e_white = rel_err(markov_white(u, y, 50).markov, M)
    assert e_gen < 1e-8
    assert e_white > 0.1


def test_suggest_order_largest_gap_and_override():
    assert suggest_order([10.0, 5.0, 0.01, 0.005]) == 2
    assert suggest_order([1.0, 1e-3, 5e-4, 4e-4, 1e-9]) == 4
    rng = np.random.default_rng(1)
    A, B, C, D = random_stable(rng, 3, 1, 1)
    u = vvtlab.inverse_prbs(8, periods=2)
    y = simulate(A, B, C, D, u)
    res = identify(u, y, dt=DT, q=12, order=None)
    assert res.suggested_order == 3 and res.order == 3
    res2 = identify(u, y, dt=DT, q=12, order=2)
    assert res2.order == 2 and res2.model.nstates == 2
    assert np.all(np.diff(res.singular_values) <= 0)


# ----------------------------------------------------------------- multi-rate


def test_event_ticks_ceil_rule():
    t = np.array([0.0, 0.005, 0.0051, 0.0166667, 0.02 - 1e-13])
    assert event_ticks(t, dt=DT).tolist() == [0, 1, 2, 4, 4]
    assert event_ticks([0.0123], dt=DT, t0=0.01).tolist() == [1]
    with pytest.raises(ValueError, match="strictly increasing"):
        event_ticks([0.0, 0.0], dt=DT)


@pytest.mark.parametrize("p", [3, 4, 6])
def test_multirate_prbs_fast_markov_exact_from_slow_samples(p):
    rng = np.random.default_rng(p)
    A, B, C, D = random_stable(rng, 3, 1, 1)
    n = 9  # m = 511 = 7 * 73: gcd(p, m) = 1 for p = 3, 4, 6
    u = vvtlab.inverse_prbs(n, periods=1 + p)
    y = simulate(A, B, C, D, u)[:, 0]
    ticks = np.arange(1, u.size, p)
    times = ticks * DT - 0.0013  # events between ticks, assigned to the tick after
    assert np.array_equal(event_ticks(times, dt=DT), ticks)
    est = identify(Record.from_arrays(u, y[ticks], dt=DT, output_times=times), input="u",
                   output="y", q=10, order=3,
                   options=PrbsOptions(prbs_order=n, output_offset=0.0))
    assert est.output_ratio == p
    g = est.model
    M = true_markov(A, B, C, D, 100)
    assert rel_err(true_markov(g.A, g.B, g.C, g.D, 100), M) < 1e-8


@pytest.mark.parametrize("p", [3, 4])
def test_multirate_output_offset(p):
    """Unknown constant output offset: exact when the output period p is odd
    (residues are sampled in both halves of the inverse PRBS period); for even p
    the offset is not identifiable and the mean removal leaves the documented
    O(a |H(-1)| / m) bias, tiny for a low-pass plant sampled fast."""
    g = control.c2d(control.ss(control.tf([1.0], [0.05, 1.0])), DT)
    A, B, C, D = (np.asarray(x) for x in (g.A, g.B, g.C, g.D))
    u = vvtlab.inverse_prbs(9, periods=1 + p)
    y = simulate(A, B, C, D, u)[:, 0] + 3.0
    ticks = np.arange(0, u.size, p)
    est = markov_prbs(u, y[ticks], prbs_order=9, output_ticks=ticks)
    M = true_markov(A, B, C, D, 100)
    err = float(np.max(np.abs(est.markov[:100] - M)))
    if p % 2:
        assert err < 1e-10 * np.max(np.abs(M))
    else:
        h_nyq = abs(complex(np.squeeze(g(-1.0))))  # |H(-1)| = 0.050
        assert err < 1.5 * 1.0 * h_nyq / 511  # a = 1, m = 511
    assert bool(est.notes) == (p % 2 == 0)
    exact = markov_prbs(u, y[ticks], prbs_order=9, output_ticks=ticks, output_offset=3.0)
    assert rel_err(exact.markov[:100], M) < 1e-10


def test_multirate_plain_prbs_exact():
    rng = np.random.default_rng(9)
    A, B, C, D = random_stable(rng, 2, 1, 1)
    u = vvtlab.prbs(9, periods=6)
    y = simulate(A, B, C, D, u)[:, 0]
    ticks = np.arange(0, u.size, 4)
    est = markov_prbs(u, y[ticks], prbs_order=9, output_ticks=ticks)
    assert rel_err(est.markov[:100], true_markov(A, B, C, D, 100)) < 1e-10


def test_rate_ratio_sharing_a_factor_with_prbs_period_is_an_error():
    u = vvtlab.inverse_prbs(12, periods=4)  # m = 4095 = 3^2 * 5 * 7 * 13
    y = sig.lfilter([0, 0.1], [1, -0.9], u)
    ticks = np.arange(0, u.size, 6)
    with pytest.raises(ValueError, match=r"gcd\(6, 4095\) = 3"):
        identify(Record.from_arrays(u, y[ticks], dt=DT, output_times=ticks * DT), input="u",
                 output="y", q=10, order=1, method="prbs", options=PrbsOptions(prbs_order=12))
    # method="auto" never refuses what another estimator identifies: it says why it
    # left the exact estimator and uses the multi-rate FIR least squares
    res = identify(Record.from_arrays(u, y[ticks], dt=DT, output_times=ticks * DT), input="u",
                   output="y", q=10, order=1, options=PrbsOptions(prbs_order=12))
    assert res.method == "general"
    assert any("gcd(6, 4095) = 3" in n for n in res.notes)
    assert dc_gain(res.model).item() == pytest.approx(1.0, rel=1e-3)


# ----------------------------------------------------------------- bad input


def test_record_shorter_than_one_prbs_period():
    u = vvtlab.inverse_prbs(10)[:1500]
    y = sig.lfilter([0, 0.1], [1, -0.9], u)
    with pytest.raises(ValueError, match="shorter than one period"):
        identify(u, y, dt=DT, q=10, order=1, options=PrbsOptions(prbs_order=10))


def test_nan_in_data_is_an_error():
    u = vvtlab.inverse_prbs(8, periods=2)
    y = sig.lfilter([0, 0.1], [1, -0.9], u)
    y[100] = np.nan
    with pytest.raises(ValueError, match=r"y contains NaN.*sample 100"):
        identify(u, y, dt=DT, q=10, order=1)
    u2 = u.copy()
    u2[5] = np.inf
    with pytest.raises(ValueError, match="u contains NaN"):
        identify(u2, np.nan_to_num(y), dt=DT, q=10, order=1)


def test_controller_making_closed_loop_inversion_singular():
    u = vvtlab.inverse_prbs(8, periods=2)
    # plant with feedthrough 0.5 in open loop, treated as compensator data (K = 2):
    y = sig.lfilter([0.5, 0.1], [1, -0.5], u)
    with pytest.raises(ValueError, match="I - K H2"):
        identify(u, y, dt=DT, q=10, order=1, setup="compensator", controller=2.0)
    # controller setup with K = 0 (K^-1 does not exist)
    y1 = sig.lfilter([0, 0.1], [1, -0.9], u)
    with pytest.raises(ValueError, match="not invertible"):
        identify(u, y1, dt=DT, q=10, order=1, setup="controller", controller=0.0)
    # identified H1 with unit feedthrough: I - H1 singular
    y2 = sig.lfilter([1.0, 0.1], [1, -0.5], u)
    with pytest.raises(ValueError, match="I - H1"):
        identify(u, y2, dt=DT, q=10, order=1, setup="controller", controller=0.5)


def test_bad_options_name_the_argument():
    u = vvtlab.inverse_prbs(6, periods=2)
    y = sig.lfilter([0, 0.1], [1, -0.9], u)
    with pytest.raises(ValueError, match="setup must be one of"):
        identify(u, y, dt=DT, q=10, order=1, setup="closed")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="method must be one of"):
        identify(u, y, dt=DT, q=10, order=1, method="n4sid")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="identify: q must be an integer >= 2"):
        identify(u, y, dt=DT, q=1, order=1)
    with pytest.raises(TypeError, match="identify: q must be an integer, got float"):
        identify(u, y, dt=DT, q=10.5, order=1)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="'q'"):  # required: Python's own message
        identify(u, y, dt=DT, order=1)  # type: ignore[call-arg]
    # markov= (the array on Identification), the old name of q: a TypeError naming q=
    # (tests/test_identify_signature.py)
    with pytest.raises(ValueError, match="dt must be a positive"):
        identify(u, y, dt=-1.0, q=10, order=1)
    with pytest.raises(ValueError, match="controller is required"):
        identify(u, y, dt=DT, q=10, order=1, setup="controller")
    with pytest.raises(ValueError, match=r"order must be an integer in 1\.\.9"):
        identify(u, y, dt=DT, q=10, order=12)
    with pytest.raises(ValueError, match="y has 10 samples"):
        identify(u, y[:10], dt=DT, q=10, order=1)
    with pytest.raises(ValueError, match=r"not the autocorrelation|neither an order-6"):
        markov_prbs(np.sign(np.random.default_rng(0).standard_normal(200)), np.zeros(200),
                    prbs_order=6)
    with pytest.raises(ValueError, match="without a sample period"):
        identify(u, y, dt=DT, q=10, order=1, setup="controller",
                 controller=control.tf([0.5], [1.0], True))
    with pytest.raises(ValueError, match=r"dt=0\.01 s but the data"):
        identify(u, y, dt=DT, q=10, order=1, setup="controller",
                 controller=control.tf([0.5], [1.0], 0.01))
    with pytest.raises(TypeError, match="controller must be"):
        identify(u, y, dt=DT, q=10, order=1, setup="controller", controller="P")


# ----------------------------------------------------------------- LTI tools


def test_d2c_zoh_and_tustin_invert_c2d():
    g = control.ss(control.tf([2.0, 3.0], [1.0, 0.4, 9.0]))
    for method in ("zoh", "tustin"):
        gd = control.sample_system(g, 0.01, method=method)
        gc = d2c(gd, method=method)
        w = np.array([0.1, 1.0, 3.0, 10.0])
        assert np.allclose(gc(1j * w), g(1j * w), rtol=1e-9)
        assert np.allclose(np.sort_complex(gc.poles()), np.sort_complex(g.poles()))


def test_d2c_negative_real_pole_is_an_error():
    gd = control.ss([[-0.5]], [[1.0]], [[1.0]], [[0.0]], DT)
    with pytest.raises(ValueError, match="negative real axis"):
        d2c(gd)
    ok = d2c(gd, method="tustin")  # Tustin exists for z = -0.5
    assert ok.dt == 0
    with pytest.raises(ValueError, match="discrete model"):
        d2c(control.ss(control.tf([1], [1, 1])))


def test_balanced_truncation_error_bound():
    g = control.ss(control.tf([1.0], [1.0, 1.0]) * control.tf([1.0], [0.01, 1.0])
                   * control.tf([1.0, 2.0], [1.0, 3.0]))
    gr = balanced_truncation(g, 1)
    assert gr.nstates == 1
    # H-infinity bound 2 * sum of discarded Hankel singular values (computed here
    # independently from the gramians of the full model)
    import scipy.linalg as la
    P = la.solve_continuous_lyapunov(g.A, -g.B @ g.B.T)
    Q = la.solve_continuous_lyapunov(g.A.T, -g.C.T @ g.C)
    hsv = np.sort(np.sqrt(np.abs(np.linalg.eigvals(P @ Q))))[::-1]
    w = np.logspace(-2, 3, 400)
    err = np.max(np.abs(g(1j * w) - gr(1j * w)))
    assert err <= 2 * hsv[1:].sum() * (1 + 1e-9)
    gd = control.c2d(g, DT)
    assert balanced_truncation(gd, 2).nstates == 2
    with pytest.raises(ValueError, match="stable"):
        balanced_truncation(control.ss(control.tf([1], [1, -1])), 1)


def test_balanced_truncation_keeps_integrator():
    # EVVT-like: integrator times a slow and a fast lag; keep the integrator,
    # drop the fast mode (discrete at 5 ms as identified, and continuous)
    g = control.ss(control.tf([6.0], [1.0, 0.0]) * control.tf([1.0], [0.2, 1.0])
                   * control.tf([1.0], [0.002, 1.0]))
    for sys in (g, control.c2d(g, DT)):
        gr = balanced_truncation(sys, 2, unstable="keep")
        assert gr.nstates == 2
        ev = np.linalg.eigvals(gr.A)
        assert np.min(np.abs(ev - (1.0 if sys.dt else 0.0))) < 1e-9  # integrator kept
        f = np.array([0.01, 0.1, 1.0])
        assert np.allclose(frequency_response_hz(gr, f), frequency_response_hz(sys, f), rtol=0.02)
    two_unstable = control.ss(control.tf([1.0], [1.0, 0.0]) * control.tf([1.0], [1.0, -1.0])
                              * control.tf([1.0], [1.0, 5.0]))
    with pytest.raises(ValueError, match="below the 2 unstable"):
        balanced_truncation(two_unstable, 1, unstable="keep")
    assert balanced_truncation(two_unstable, 2, unstable="keep").nstates == 2


def test_remove_mode_engine_cycle_12_5_hz():
    w0 = 2 * np.pi * 12.5
    base = control.tf([-2.0, 1582.0], [1.0, 16.78, 34.82])  # Table 3-3 2nd-order shape
    res = control.tf([1.0, 0.3 * w0, w0 ** 2 * 1.05], [1.0, 0.1 * w0, w0 ** 2])
    g4 = control.ss(base * res)
    for g in (g4, control.c2d(g4, DT)):
        g2 = remove_mode(g, 12.5)
        assert g2.nstates == 2
        assert np.isclose(dc_gain(g2).item(), dc_gain(g).item(), rtol=1e-8)
        gc = d2c(g2) if g2.dt else g2
        assert np.allclose(np.sort_complex(gc.poles()),
                           np.sort_complex(control.ss(base).poles()), rtol=1e-6)
    with pytest.raises(ValueError, match="no pole of sys near"):
        remove_mode(g4, 200.0)


def test_cancel_pole_zero_exact_pair_keeps_response():
    g = control.tf([1.0, 1.001], [1.0, 1.0]) * control.tf([3.0], [1.0, 0.5, 4.0])
    gr, pairs = cancel_pole_zero(g)
    assert len(pairs) == 1 and gr.nstates == 2
    w = np.array([0.01, 1.0, 10.0])
    assert np.allclose(gr(1j * w), g(1j * w), rtol=2e-3)


def test_cancel_pole_zero_keeps_distinct_dynamics_and_conjugates():
    # lightly damped resonance with a mirror (non-minimum-phase) zero pair: kept
    w0 = 2 * np.pi * 8.3
    g = control.tf([1.0, -0.05 * w0, w0 ** 2], [1.0, 0.05 * w0, w0 ** 2])
    gr, pairs = cancel_pole_zero(g)
    assert pairs == () and gr.nstates == 2
    # a complex pole pair 0.5 % from a zero pair cancels as a pair
    h = control.tf([1.0, 0.2, 25.1], [1.0, 0.2, 25.0]) * control.tf([2.0], [1.0, 2.0])
    hr, pairs = cancel_pole_zero(h)
    assert len(pairs) == 2 and hr.nstates == 1
    assert np.isclose(np.conj(pairs[0][0]), pairs[1][0])
    assert dc_gain(hr).item() == pytest.approx(1.0, rel=1e-9)  # leading gain kept
    with pytest.raises(ValueError, match="rtol must be"):
        cancel_pole_zero(h, rtol=-1.0)


def test_fit_percent_and_frequency_response():
    y = np.sin(np.linspace(0, 10, 500))
    assert fit_percent(y, y)[0] == pytest.approx(100.0)
    assert fit_percent(y, np.full_like(y, y.mean()))[0] == pytest.approx(0.0)
    assert fit_percent(y, y + 0.1 * np.linalg.norm(y - y.mean()) / np.sqrt(500)
                       )[0] == pytest.approx(90.0, abs=0.5)
    g = control.tf([1.0], [0.3, 1.0])
    fr = frequency_response_hz(g, [0.0, 1 / (2 * np.pi * 0.3)])
    assert fr.shape == (2, 1, 1)
    assert abs(fr[1, 0, 0]) == pytest.approx(1 / np.sqrt(2))
    with pytest.raises(ValueError, match="same shape"):
        fit_percent(y, y[:-1])


def test_renamed_functions_keep_a_deprecated_alias():
    # issue 12 point 6: identification.as_controller (a StateSpace) collided with
    # simulation.as_controller (a (Controller, str) pair), and frequency_response (Hz,
    # (F, p, m)) with python-control's (rad/s, (p, m, F)); the old names warn, are the
    # new functions, and are not part of the curated namespace
    import vvtlab.identification as ident
    import vvtlab.simulation as sim

    for old, new in (("as_controller", "controller_statespace"),
                     ("frequency_response", "frequency_response_hz")):
        with pytest.warns(DeprecationWarning, match=new):
            assert getattr(ident, old) is getattr(ident, new)
        assert old not in ident.__all__ and new in ident.__all__
    assert "as_controller" in sim.__all__  # the simulator's keeps its name


def test_identify_result_is_frozen_and_complete():
    g = control.c2d(control.ss(control.tf([1], [0.3, 1])), DT)
    r = vvtlab.inverse_prbs(8, periods=2)
    y = control.forced_response(g, U=r).outputs
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # clean data: no warning from identify
        for cat in (DeprecationWarning, PendingDeprecationWarning, FutureWarning):
            warnings.simplefilter("default", cat)  # a newer release's notices about itself
        res = vvtlab.identify(r, y, dt=DT, q=10, order=1, options=PrbsOptions(prbs_order=8))
    assert isinstance(res, vvtlab.Identification)
    assert res.model.dt == DT and res.continuous is not None and res.continuous.dt == 0
    assert res.markov.shape == (10, 1, 1)
    assert res.closed_loop is None and res.method == "prbs"
    with pytest.raises(AttributeError):
        res.order = 3  # type: ignore[misc]


def test_minimal_realization_and_mimo_controller_setup():
    from vvtlab.identification import minimal_realization

    rng = np.random.default_rng(21)
    A, B, C, D = random_stable(rng, 3, 2, 2)
    D = np.zeros((2, 2))
    # non-minimal: append an uncontrollable and an unobservable state
    Ab = np.block([[A, np.zeros((3, 2))], [np.zeros((2, 3)), np.diag([0.3, -0.2])]])
    Bb = np.vstack([B, [[0.0, 0.0], [1.0, 0.5]]])
    Cb = np.hstack([C, [[0.0, 0.0], [0.0, 0.0]]])
    Bb[3] = 0.0  # state 3 uncontrollable, state 4 unobservable
    big = control.ss(Ab, Bb, Cb, D, 1.0)
    small = minimal_realization(big)
    assert small.nstates == 3
    M = true_markov(A, B, C, D, 50)
    assert rel_err(true_markov(small.A, small.B, small.C, small.D, 50), M) < 1e-10
    # 2x2 controller setup with a dynamic diagonal controller: H1 from a joint 2-input
    # record (OKID), G = H1 (I - H1)^-1 K^-1 has G's 3 + K's 2 states -> minimal 3.
    # Loop: u = K (r - y), y = G u (G strictly proper), built by hand.
    kd = control.ss(np.diag([0.5, 0.2]), np.eye(2), np.diag([0.1, 0.2]), np.eye(2) * 0.4, 1.0)
    Ak, Bk, Ck, Dk = (np.asarray(x) for x in (kd.A, kd.B, kd.C, kd.D))
    Acl = np.block([[A - B @ Dk @ C, B @ Ck], [-Bk @ C, Ak]])
    Bcl = np.vstack([B @ Dk, Bk])
    Ccl = np.hstack([C, np.zeros((2, 2))])
    r = rng.choice([-1.0, 1.0], size=(4000, 2))
    y = simulate(Acl, Bcl, Ccl, np.zeros((2, 2)), r)
    res = identify(r, y, dt=1.0, q=12, order=5, method="general", setup="controller", controller=kd,
                   options=MarkovOptions(arx_order=6))
    assert res.model.nstates == 3
    assert rel_err(true_markov(res.model.A, res.model.B, res.model.C, res.model.D, 50),
                   M) < 1e-7

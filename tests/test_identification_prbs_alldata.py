"""Issue 22 point 2: the exact PRBS estimator uses all the data — only the measured
start-up transient is skipped, not a whole period — and its Markov error is no worse
than python-control's ``markov`` (least squares) on the same record."""

from __future__ import annotations

import warnings

import control
import numpy as np
import pytest
import scipy.signal as sig

import vvtlab
from vvtlab.identification import markov_prbs

DT = 0.005
# the benchmark's plant: G1 = 1/(0.3 s + 1) at 5 ms (thesis Table 2-4), 60-sample time constant
_G = control.c2d(control.ss(control.tf([1.0], [0.3, 1.0])), DT)
A, B, C = float(_G.A[0, 0]), float(_G.B[0, 0]), float(_G.C[0, 0])
Q = 60
M_TRUE = np.array([0.0] + [C * A ** (k - 1) * B for k in range(1, Q)])


def _errors(n: int, periods: int, seeds: int) -> tuple[np.ndarray, np.ndarray]:
    """Max |M_k - M_k,true| / max |M_true| over k < 60 for vvtlab and control.markov
    (m = 60) on the same records (noise 0.01, seeds 2026 + i, as benchmarks/)."""
    u = vvtlab.inverse_prbs(n, periods=periods)
    y0 = sig.lfilter([0.0, C * B], [1.0, -A], u)
    ev, em = [], []
    for i in range(seeds):
        y = y0 + 0.01 * np.random.default_rng(2026 + i).standard_normal(u.size)
        ev.append(np.max(np.abs(markov_prbs(u, y, prbs_order=n).markov[:Q, 0, 0] - M_TRUE)))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            H = np.asarray(control.markov(y, u, Q)).ravel()
        em.append(np.max(np.abs(H - M_TRUE)))
    scale = np.max(np.abs(M_TRUE))
    return np.array(ev) / scale, np.array(em) / scale


def _no_worse(ev: np.ndarray, em: np.ndarray) -> None:
    """Mean error no worse than control.markov's, within 3 standard errors of the
    paired difference (both estimators sit at the same noise floor sigma / (a sqrt N):
    a strict '<' would fail half the time on equal estimators)."""
    d = ev - em
    se = d.std(ddof=1) / np.sqrt(d.size)
    assert d.mean() <= 3 * se, (ev.mean(), em.mean(), se)


@pytest.mark.parametrize(("n", "periods"), [(9, 2), (11, 3), (10, 8)])
def test_markov_error_no_worse_than_control_markov(n, periods):
    """Before issue 22 the whole first period was dropped: at 2 periods vvtlab's error
    was ~2x control.markov's (half the data, and the weak Nyquist term's noise with no
    pretest), at 3 periods ~1.4x."""
    ev, em = _errors(n, periods, seeds=20)
    _no_worse(ev, em)


@pytest.mark.slow
@pytest.mark.parametrize(("n", "periods"), [(13, 6), (11, 24)])
def test_markov_error_no_worse_than_control_markov_at_1e5_samples(n, periods):
    """The issue's records (98 k samples): inverse PRBS order 13 x 6 periods (vvtlab
    5.7e-3 against 4.1e-3 before) and order 11 x 24 periods."""
    ev, em = _errors(n, periods, seeds=6)
    _no_worse(ev, em)


def test_only_the_transient_is_skipped_and_noise_free_data_stay_exact():
    """From rest, noise-free: the skip ends where the transient falls below 1e-12 of the
    output RMS (pole 0.983: ln(1e12) / 0.017 ~ 1600 samples), less than the 4094-sample
    period; the estimate is exact; a record that starts in periodic steady state skips
    nothing."""
    P = 4094
    u = vvtlab.inverse_prbs(11, periods=3)
    y = sig.lfilter([0.0, C * B], [1.0, -A], u)
    est = markov_prbs(u, y, prbs_order=11)
    assert 1200 < est.discarded < 2047, est.discarded
    assert est.periods_used == pytest.approx((u.size - est.discarded) / P)
    assert np.max(np.abs(est.markov[:Q, 0, 0] - M_TRUE)) < 1e-10 * np.max(M_TRUE)
    # periodic steady state from the first sample (the record cut one period in)
    y_ss = sig.lfilter([0.0, C * B], [1.0, -A], np.tile(u[:P], 4))[P:]
    steady = markov_prbs(u, y_ss, prbs_order=11)
    assert steady.discarded == 0 and steady.periods_used == 3.0


def test_an_initial_state_transient_is_measured_and_skipped():
    """A large free response at the start (an initial state far from the periodic
    orbit: +5 decaying with 60 samples): the skip covers it and the estimate is as good as
    on the same record without it (the noise draw is shared)."""
    rng = np.random.default_rng(7)
    u = vvtlab.inverse_prbs(10, periods=4)
    y = sig.lfilter([0.0, C * B], [1.0, -A], u) + 0.01 * rng.standard_normal(u.size)
    k = np.arange(u.size)
    clean = markov_prbs(u, y, prbs_order=10)
    hit = markov_prbs(u, y + 5.0 * A ** k, prbs_order=10)
    # 5 A^k falls below the noise (0.01) after ln(500) / (1 - A) ~ 370 samples
    assert 300 <= hit.discarded <= 800, hit.discarded
    e_clean = np.max(np.abs(clean.markov[:Q, 0, 0] - M_TRUE))
    e_hit = np.max(np.abs(hit.markov[:Q, 0, 0] - M_TRUE))
    assert e_hit < 1.3 * e_clean, (e_hit, e_clean)
    # without the skip (the transient kept), the same record is visibly worse
    kept = markov_prbs(u, y + 5.0 * A ** k, prbs_order=10, discard_periods=0)
    assert np.max(np.abs(kept.markov[:Q, 0, 0] - M_TRUE)) > 1e-3


def test_a_transient_into_the_second_half_discards_the_first_period():
    """A plant slower than half the period: the old rule (one period), with a note."""
    u = vvtlab.inverse_prbs(7, periods=4)  # period 254
    y = sig.lfilter([0.0, 0.002], [1.0, -0.998], u)  # 500-sample time constant
    est = markov_prbs(u, y, prbs_order=7)
    assert est.discarded == 254
    assert any("first input period discarded" in note for note in est.notes)


def test_explicit_discard_periods_keeps_whole_periods():
    u = vvtlab.inverse_prbs(9, periods=4)
    y = sig.lfilter([0.0, C * B], [1.0, -A], u)
    est = markov_prbs(u, y, prbs_order=9, discard_periods=2)
    assert est.discarded == 2 * 1022 and est.periods_used == 2.0

"""Issue 10/15: identification stages one by one, option groups, order selection,
sanity warnings and the per-period uncertainty band."""

from __future__ import annotations

import warnings

import control
import numpy as np
import pytest
import scipy.signal as sig

import vvtlab
from vvtlab.identification import (
    CancelRule,
    LoopOptions,
    MarkovOptions,
    PrbsOptions,
    dc_gain,
    estimate_markov,
    frequency_response_hz,
    identify,
    markov_ratio,
    open_loop,
    qmarkov_cover,
)

DT = 0.005
G1 = control.c2d(control.ss(control.tf([1.0], [0.3, 1.0])), DT)  # thesis (2.14)
G2 = control.c2d(control.ss(control.tf([1.0], [1.0, 1.0, 1.0])), DT)
G3 = control.c2d(control.ss(control.tf([1.0], [0.03, 0.4, 1.0])), DT)  # poles -3.3, -10


def closed_loop_data(K, r, noise=0.0, seed=0, G=G2):
    """Single-rate P loop at 5 ms (exact, linear): y = G u, u = K (r - y)."""
    cl = control.feedback(G * K, 1)
    y = np.asarray(control.forced_response(cl, U=r).outputs).ravel()
    return y + noise * np.random.default_rng(seed).standard_normal(y.size)


def test_stages_compose_to_identify():
    r = vvtlab.inverse_prbs(11, periods=2)
    y = closed_loop_data(2.0, r)
    est = estimate_markov(r, y, dt=DT, prbs_order=11)
    assert est.method == "prbs" and "exact periodic estimator" in est.notes[0]
    H = qmarkov_cover(est.markov, 60, 2, dt=DT).model
    ol = open_loop(H, "controller", 2.0)
    res = identify(r, y, dt=DT, q=60, order=2, setup="controller", controller=2.0,
                   options=PrbsOptions(prbs_order=11))
    f = np.array([0.01, 0.1, 0.5, 1.0, 10.0])
    np.testing.assert_allclose(frequency_response_hz(ol.model, f),
                               frequency_response_hz(res.model, f), rtol=1e-9)
    assert res.loop_method == "formula"
    np.testing.assert_allclose(frequency_response_hz(res.model, f[:3]),
                               frequency_response_hz(G2, f[:3]), rtol=0.02)


def test_markov_options_lengths_have_named_defaults():
    # the keywords that moved into MarkovOptions last release (now removed: see
    # tests/test_identify_signature.py) keep their defaults as named formulas
    assert MarkovOptions().arx_for(None, 3000, 1, 1) == 14  # round(3000^(1/3))
    assert MarkovOptions().fir_for(60) == 300  # max(5 q, 100)
    assert MarkovOptions(arx_order=12).fir_for(60) == 12  # arx_order= always meant both
    assert MarkovOptions().n_markov_for(60, 3000) == 500  # max(3 q, 500), at most N - 1


def test_option_objects_check_their_fields():
    with pytest.raises(ValueError, match="discard_periods must be an integer >= 0"):
        PrbsOptions(discard_periods=-1)
    with pytest.raises(ValueError, match="cancel_tol must be a number > 0"):
        CancelRule(tol=0.0)


def test_markov_ratio_recovers_the_plant_from_a_closed_loop():
    r = vvtlab.inverse_prbs(10, periods=3)
    K = 1.5
    y = closed_loop_data(K, r, G=G1)
    u = K * (r - y)
    T = estimate_markov(r, y, dt=DT).markov
    S = estimate_markov(r, u, dt=DT).markov
    g = markov_ratio(T, S)[:200, 0, 0]
    A, B, C = (np.asarray(x, dtype=float) for x in (G1.A, G1.B, G1.C))
    true = np.array([0.0] + [(C @ np.linalg.matrix_power(A, k - 1) @ B).item()
                             for k in range(1, 200)])
    assert np.max(np.abs(g - true)) < 1e-3 * np.max(np.abs(true))
    # vvtlab's message (numpy's LinAlgError is a ValueError too: match the function's name)
    with pytest.raises(ValueError, match="markov_ratio: the denominator's first Markov "
                                         "parameter is singular"):
        markov_ratio(T, np.zeros_like(S))


# ----------------------------------------------------------------- order


def test_order_larger_than_markov_or_data_support_is_an_error():
    r = vvtlab.inverse_prbs(8, periods=2)
    y = sig.lfilter([0, 0.1], [1, -0.9], r)  # first order, noise free: rank 1
    with pytest.raises(ValueError, match=r"order must be an integer in 1\.\.9 \(\(q - 1\)"):
        identify(r, y, dt=DT, q=10, order=10)
    with pytest.raises(ValueError, match="exceeds the rank of the data matrix"):
        identify(r, y, dt=DT, q=10, order=3)


def test_order_auto_reports_candidates_and_picks_a_stable_model_with_the_data_dc_sign():
    r = vvtlab.inverse_prbs(10, periods=3)
    y = closed_loop_data(2.0, r, noise=0.05, G=G3)
    res = identify(r, y, dt=DT, q=60, order="auto", setup="controller", controller=2.0)
    ch = res.order_choice
    assert ch is not None and ch.order == res.order == 2  # second-order plant, P loop
    assert [s.order for s in ch.scores] == list(range(1, 7))
    assert all(np.isfinite(s.fit) for s in ch.scores)
    chosen = next(s for s in ch.scores if s.order == res.order)
    assert chosen.admissible
    assert chosen.fit >= max(s.fit for s in ch.scores if s.admissible) - 0.5
    assert np.sign(dc_gain(res.model).item()) == np.sign(ch.data_dc) == 1
    assert np.all(np.abs(res.model.poles()) < 1)
    assert any(n.startswith("order selection: order") for n in res.notes)


# ----------------------------------------------------------------- sanity warnings


def test_flat_output_warns():
    r = vvtlab.inverse_prbs(9, amplitude=12.0, periods=2) - 14.0
    y = np.full(r.size, -30.0)  # phase at its stop for 70 % of the record
    k0 = int(0.7 * r.size)
    y[k0:] = np.round(-30.0 + 3.0 * np.abs(np.sin(np.arange(r.size - k0) / 9.0)))
    with pytest.warns(RuntimeWarning, match="sits at its lower limit -30"):
        identify(r, y, dt=DT, q=20, order=1, setup="controller", controller=0.1)
    with pytest.warns(RuntimeWarning, match="barely moves"):
        identify(r, 0.001 * closed_loop_data(0.5, r), dt=DT, q=20, order=1,
                 setup="controller", controller=0.5)


def test_recorded_command_disagreeing_with_the_controller_warns_and_is_used():
    r = vvtlab.inverse_prbs(10, periods=3)
    y = closed_loop_data(0.1, r, G=G1)  # the loop ran K = 0.1
    u = 0.1 * (r - y)
    kw = dict(dt=DT, q=60, order=1, setup="controller", controller=0.2)  # spec says 0.2
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        blind = identify(r, y, **kw)
    assert dc_gain(blind.model).item() == pytest.approx(0.5, rel=0.02)  # halved, silently
    with pytest.warns(RuntimeWarning, match=r"recorded command disagrees .* 0\.5 x K\(r - y\)"):
        res = identify(r, y, **kw, options=LoopOptions(command=u))
    assert res.loop_method == "command"
    assert dc_gain(res.model).item() == pytest.approx(1.0, rel=0.02)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # the right spec: no warning
        ok = identify(r, y, **{**kw, "controller": 0.1}, options=LoopOptions(command=u))
    assert dc_gain(ok.model).item() == pytest.approx(1.0, rel=0.02)


def test_unstable_result_is_never_silent():
    rng = np.random.default_rng(5)
    u = rng.standard_normal(600)
    y = sig.lfilter([0, 0.1], [1, -1.02], u)  # an unstable plant, identified as is
    with pytest.warns(RuntimeWarning, match="identified plant is unstable"):
        identify(u, y, dt=DT, q=20, order=1, method="general")


# ----------------------------------------------------------------- uncertainty band


@pytest.mark.parametrize("setup", ["open-loop", "controller"])
def test_band_from_per_period_estimates_covers_the_truth_and_scales_with_noise(setup):
    r = vvtlab.inverse_prbs(9, periods=9)  # 8 steady periods after the discarded one
    widths = []
    for sigma in (0.02, 0.04):
        if setup == "open-loop":
            y = np.asarray(control.forced_response(G1, U=r).outputs).ravel()
            y = y + sigma * np.random.default_rng(11).standard_normal(y.size)
            res = identify(r, y, dt=DT, q=60, order=1, options=PrbsOptions(prbs_order=9))
        else:
            y = closed_loop_data(2.0, r, noise=sigma, seed=11, G=G1)
            res = identify(r, y, dt=DT, q=60, order=1, setup="controller", controller=2.0,
                           options=PrbsOptions(prbs_order=9))
        b = res.band
        assert b is not None and b.periods == 8 and b.coverage == 2.0
        true = np.abs(frequency_response_hz(G1, b.frequency)[:, 0, 0])
        inside = (true >= b.lower) & (true <= b.upper)
        assert np.mean(inside) > 0.8
        assert np.all(b.lower <= b.magnitude) and np.all(b.magnitude <= b.upper)
        widths.append(np.median(b.std_error))
    assert widths[1] / widths[0] == pytest.approx(2.0, rel=0.25)  # linear in the noise
    one = identify(r[:2 * 2 * 511], y[:2 * 2 * 511], dt=DT, q=60, order=1,
                   **({} if setup == "open-loop" else dict(setup="controller",
                                                            controller=2.0)),
                   options=PrbsOptions(prbs_order=9))
    # a single steady period has no period-to-period spread: the band comes from four
    # segments of the record instead (issue 21), and says so
    assert one.band is not None and "4 equal record segments" in one.band.source
    assert one.band.periods == 4 and one.band.factor > one.band.coverage


def test_weak_term_from_the_tail_halves_the_noise_and_keeps_noise_free_data_exact():
    """The inverse PRBS excites the Nyquist harmonic with power a^2/m only; the exact
    formula's term for it doubles the variance of every Markov parameter.  Taken from
    the tail of the period (when consistent), the error falls by ~1/sqrt(2)."""
    g = control.c2d(control.ss(control.tf([1.0], [0.3, 1.0])), DT)
    A, B, C = (np.asarray(x, dtype=float) for x in (g.A, g.B, g.C))
    true = np.array([0.0] + [(C @ np.linalg.matrix_power(A, k - 1) @ B).item()
                             for k in range(1, 60)])
    u = vvtlab.inverse_prbs(10, periods=12)
    y0 = np.asarray(control.forced_response(g, U=u).outputs).ravel()
    exact = estimate_markov(u, y0, dt=DT)
    assert not any("weakly excited" in n for n in exact.notes)
    assert np.max(np.abs(exact.markov[:60, 0, 0] - true)) < 1e-9  # folding: 0.0165 a^1023
    e_tail, e_exact = [], []
    for seed in range(6):
        y = y0 + 0.01 * np.random.default_rng(seed).standard_normal(u.size)
        est = estimate_markov(u, y, dt=DT)
        assert any("weakly excited Nyquist term" in n for n in est.notes)
        e_tail.append(est.markov[:60, 0, 0] - true)
        e_exact.append(est.per_period[:, :60, 0, 0].mean(axis=0) - true)  # exact formula
    ratio = np.sqrt(np.mean(np.square(e_tail)) / np.mean(np.square(e_exact)))
    assert 0.55 < ratio < 0.85  # 1/sqrt(2) = 0.71 in expectation


def test_command_from_a_dynamic_controller_matches_a_direct_simulation():
    from vvtlab.identification import command_from_controller, controller_statespace

    K = controller_statespace(control.tf([0.2, 0.1], [1.0, 0.0]), dt=DT, n_in=1, n_out=1)  # (3.28)
    rng = np.random.default_rng(8)
    r, yh = rng.standard_normal(500), rng.standard_normal(500)
    u = command_from_controller(r, yh, K)[:, 0]
    ref = np.asarray(control.forced_response(K, U=r - yh).outputs).ravel()
    np.testing.assert_allclose(u, ref, rtol=1e-9, atol=1e-12)


def test_cover_factor_is_remembered_and_gives_the_same_models():
    """The candidate orders of an order selection realize one Markov estimate: its
    Hankel SVD is computed once (identification._cover._factor) and every order's model
    is the one a fresh factorization gives (the same floats: the same computation)."""
    from vvtlab.identification import _cover

    rng = np.random.default_rng(7)
    mk = np.array([0.0] + [0.8 ** k * np.cos(0.3 * k) for k in range(120)])[:, None, None]
    mk = mk + 1e-6 * rng.standard_normal(mk.shape)
    _cover._FACTORS.clear()
    first = [qmarkov_cover(mk, 12, n).model for n in (1, 2, 3)]
    assert len(_cover._FACTORS) == 1  # one factorization for the three orders
    Uu, sv = _cover._FACTORS.values()[0]
    for shared in (Uu, sv):
        with pytest.raises(ValueError):  # shared by every caller: read-only
            shared[0] = 0.0
    _cover._FACTORS.clear()
    for n, m0 in zip((1, 2, 3), first, strict=True):
        m1 = qmarkov_cover(mk, 12, n).model
        for X0, X1 in ((m0.A, m1.A), (m0.B, m1.B), (m0.C, m1.C)):
            np.testing.assert_allclose(X1, X0, rtol=0, atol=1e-15)
        _cover._FACTORS.clear()
    other = mk.copy()
    other[5] += 1e-3  # other data: another factorization, never a stale one
    qmarkov_cover(mk, 12, 2)
    qmarkov_cover(other, 12, 2)
    assert len(_cover._FACTORS) == 2


def test_open_loop_without_the_continuous_model_keeps_the_discrete_plant():
    """Order scoring needs only the discrete plant: continuous=False skips the d2c and
    leaves the discrete plant as it is."""
    H = control.ss(control.c2d(control.tf([2.0], [0.3, 1.0]), 0.005))
    full = open_loop(H, "controller", 0.5)
    bare = open_loop(H, "controller", 0.5, continuous=False)
    assert full.continuous is not None and bare.continuous is None
    for X0, X1 in ((full.model.A, bare.model.A), (full.model.B, bare.model.B),
                   (full.model.C, bare.model.C), (full.model.D, bare.model.D)):
        np.testing.assert_allclose(X1, X0, rtol=0, atol=1e-15)
    with pytest.raises(TypeError, match="open_loop: continuous"):
        open_loop(H, "controller", 0.5, continuous="no")  # type: ignore[arg-type]


def test_memo_keys_tell_shapes_and_dtypes_apart_and_drop_the_oldest():
    """identification._memo: a key differs when only the shape or the dtype does (the
    same bytes), and a full memo drops its oldest entry first."""
    from vvtlab.identification._memo import Recent, digest

    a = np.arange(6.0)
    assert digest(a) == digest(a.copy())
    assert digest(a) != digest(a.reshape(2, 3))
    assert digest(np.zeros(2, dtype=np.int64)) != digest(np.zeros(2))
    assert digest(3, a) != digest(4, a)
    memo: Recent[int] = Recent(2)
    for k in (b"x", b"y", b"z"):
        memo.put(k, len(memo))
    assert memo.get(b"x") is None and memo.get(b"y") == 1 and memo.get(b"z") == 2

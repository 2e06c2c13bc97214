"""Order selection by validation (issue 22 point 4): rolling-origin cross-validation
with the one-standard-error rule beside the singular-value gap, its reason printed, and
a DC-sign check that refuses a data DC estimate that is not credible."""

from __future__ import annotations

import warnings
from pathlib import Path

import control
import numpy as np
import pytest

import vvtlab
from _daisy import daisy as _daisy
from vvtlab.identification import OrderSelection, PrbsOptions, identify
from vvtlab.identification._order import (
    DC_SETTLED,
    choose_by_folds,
    choose_order,
    dc_credibility,
    one_standard_error,
)

REPO = Path(__file__).resolve().parents[1]


# ------------------------------------------------------------- DC credibility


def test_dc_estimate_of_a_decaying_response_is_credible():
    k = np.arange(200)
    mk = (0.5 * 0.9 ** k)[:, None, None]
    assert dc_credibility(mk, [(0, 0)]) is None


def test_dc_estimate_of_a_growing_response_is_refused():
    """A growing OKID estimate (an unstable plant, issue 22: -85 770 on the CD-player
    arm) sums to a number that is no DC gain."""
    k = np.arange(200)
    mk = (-0.01 * 1.05 ** k)[:, None, None]
    why = dc_credibility(mk, [(0, 0)])
    assert why is not None and "grows" in why


def test_dc_estimate_whose_partial_sums_still_swing_is_refused():
    """A decaying but still ringing tail whose partial sums move by more than
    DC_SETTLED of their final value over the last quarter: its sign is not known."""
    k = np.arange(200)
    mk = 0.2 * 0.995 ** k * np.cos(0.3 * k)
    mk[0] += 0.01
    ps = np.cumsum(mk)
    assert np.ptp(ps[150:]) > DC_SETTLED * abs(ps[-1])  # the case is what it claims
    why = dc_credibility(mk[:, None, None], [(0, 0)])
    assert why is not None and "not settled" in why


def test_unchecked_dc_sign_does_not_reject_candidates():
    """With no credible data DC (NaN), a candidate of either DC sign stays admissible and
    the reason says the sign was not checked; with a credible one the wrong sign is
    rejected."""
    plus = control.ss([[0.5]], [[1.0]], [[1.0]], [[0.0]], 1.0)
    minus = control.ss([[0.5]], [[1.0]], [[-1.0]], [[0.0]], 1.0)
    models = {1: (minus, 90.0, 0.0), 2: (plus, 80.0, 0.0)}
    ch = choose_order([1, 2], 2, float("nan"), models.__getitem__, OrderSelection(),
                      criterion="validation", dc_check="DC sign not checked: test")
    assert ch.order == 1 and all(s.admissible for s in ch.scores)
    assert "DC sign not checked" in ch.reason
    ch = choose_order([1, 2], 2, 1.0, models.__getitem__, OrderSelection(),
                      criterion="validation")
    assert ch.order == 2 and not ch.scores[0].admissible


def test_unstable_plant_record_gets_no_dc_sign_check():
    """DaISy ball-and-beam (an unstable plant): its OKID Markov estimate grows, so the
    data DC is not used (before issue 22 the +2.6e6 sum rejected every order)."""
    u, y = _daisy("ball-and-beam")
    ni = 600
    u, y = u[:ni] - u[:ni].mean(), y[:ni] - y[:ni].mean()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = identify(u, y, dt=1.0, q=40, order=None, method="general")
    ch = res.order_choice
    assert ch is not None and np.isnan(ch.data_dc)
    assert ch.dc_check.startswith("DC sign not checked: the Markov estimate grows")
    assert any(n.startswith("data DC estimate") and "not used" in n for n in res.notes)
    assert any(s.admissible for s in ch.scores)


# ------------------------------------------------------------- validation criterion


def _general_record(seed: int) -> tuple[np.ndarray, np.ndarray]:
    g = control.ss(control.tf([0.0, 0.3, 0.2], [1.0, -1.2, 0.5], 1.0))
    rng = np.random.default_rng(seed)
    u = rng.standard_normal(1200)
    y = np.asarray(control.forced_response(g, U=u).outputs)
    return u, y + 0.05 * np.std(y) * rng.standard_normal(u.size)


def test_reason_names_the_held_out_fit_and_the_gap_order():
    u, y = _general_record(1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = identify(u, y, dt=1.0, q=20, order=None, method="general")
    ch = res.order_choice
    assert ch is not None and ch.criterion == "validation"
    # 1200 samples: the last half scored in 4 rolling-origin blocks of 150
    assert "held-out fit" in ch.reason and "rolling-origin cross-validation" in ch.reason
    assert "last 4 blocks of about 150 samples" in ch.reason
    assert "one-standard-error rule" in ch.reason
    assert f"gap order {ch.suggested}" in ch.reason
    assert ch.order == 2  # a second-order plant, 5 % noise: the held-out fit says 2
    assert ch.best >= ch.order
    for sc in ch.scores:  # the fit is the mean of the 4 fold fits, each reported
        assert len(sc.fold_fits) == 4 and sc.fit == pytest.approx(np.mean(sc.fold_fits))
    assert [sc.standard_error for sc in ch.scores if sc.order == ch.best] == [0.0]
    assert "order choice" in repr(res) and "held-out fit" in repr(res)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ins = identify(u, y, dt=1.0, q=20, order=None, method="general",
                       options=OrderSelection(criterion="in-sample"))
    assert ins.order_choice is not None and ins.order_choice.criterion == "in-sample"
    assert "criterion 'in-sample' asked for" in ins.order_choice.reason


def test_a_held_out_block_with_a_constant_output_is_dropped_and_named():
    """The last of the 4 blocks (samples 1050..1199) holds a constant output: its fit %
    divides by zero motion (rounding: 1e-16), so that fold is dropped from the means and
    the rule, and the reason says so; the other three still say order 2."""
    g = control.ss(control.tf([0.0, 0.3, 0.2], [1.0, -1.2, 0.5], 1.0))
    rng = np.random.default_rng(0)
    u = rng.standard_normal(1200)
    u[900:] = 0.0
    y = np.asarray(control.forced_response(g, U=u).outputs)
    y[950:] = y[950]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = identify(u, y, dt=1.0, q=20, order=None, method="general")
    ch = res.order_choice
    assert ch is not None and ch.order == 2
    assert "1 of 4 folds dropped (constant output)" in ch.reason
    for sc in ch.scores:
        assert np.isnan(sc.fold_fits[-1]) and np.isfinite(sc.fit)
        assert sc.fit == pytest.approx(np.mean(sc.fold_fits[:3]))


def test_prbs_record_falls_back_to_the_in_sample_score_and_says_why():
    r = vvtlab.inverse_prbs(8, periods=3)
    g = control.c2d(control.ss(control.tf([1.0], [0.05, 1.0])), 0.005)
    y = np.asarray(control.forced_response(g, U=r).outputs)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = identify(r, y, dt=0.005, q=10, order=None, options=PrbsOptions(prbs_order=8))
    ch = res.order_choice
    assert ch is not None and ch.criterion == "in-sample"
    assert "the hold-out needs the general estimator" in ch.reason


def test_order_selection_options_are_checked():
    with pytest.raises(ValueError, match=r"OrderSelection\.criterion"):
        OrderSelection(criterion="aic")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"OrderSelection\.holdout"):
        OrderSelection(holdout=0.9)
    with pytest.raises(ValueError, match=r"OrderSelection\.folds"):
        OrderSelection(folds=1)  # a standard error needs two folds


# ------------------------------------------------------------- the one-standard-error rule


def test_one_standard_error_rule_on_a_known_table():
    """Hand-computed (rows: folds, columns: orders 1..4).  Order 3 has the best mean
    (60.0).  Order 1's fold-by-fold differences to it are 0.5, 0.3, 0.4, 0.4: mean 0.4,
    standard error 0.082 / 2 = 0.041, so it is not within one standard error, nor is
    order 2 (differences 1, 0, 2, 1: mean 1.0, standard error 0.41): order 3 is taken.
    The folds differ in difficulty by 10 points, alike for every order: the unpaired
    standard error of the best (std of 50, 60, 70, 60 over 2: 4.1) would take order 1."""
    best_col = np.array([50.0, 60.0, 70.0, 60.0])
    fits = np.column_stack([best_col - [0.5, 0.3, 0.4, 0.4], best_col - [1.0, 0.0, 2.0, 1.0],
                            best_col, best_col - [0.2, 0.1, -0.1, 0.2]])
    pick, best, se = one_standard_error(fits, [True] * 4)
    assert best == 2 and pick == 2 and se[2] == 0.0
    assert se[0] == pytest.approx(np.sqrt(0.02 / 3) / 2)
    assert se[1] == pytest.approx(np.sqrt(2.0 / 3) / 2)
    # order 2 with differences 1.0, -0.6, 0.8, 0.0: mean 0.3, standard error
    # sqrt(1.64 / 3) / 2 = 0.37 -> within one standard error: the smaller order 2 is taken
    fits[:, 1] = best_col - [1.0, -0.6, 0.8, 0.0]
    pick, best, se = one_standard_error(fits, [True] * 4)
    assert best == 2 and pick == 1 and se[1] == pytest.approx(np.sqrt(1.64 / 3) / 2)
    # an inadmissible candidate is neither the best nor chosen: among orders 1 and 4,
    # order 4 is best (59.9) and order 1 (59.6, standard error 0.071) is not within
    pick, best, _ = one_standard_error(fits, [True, False, False, True])
    assert best == 3 and pick == 3
    # a fold with a constant output (NaN) is dropped; one fold left: no standard error
    one = np.vstack([fits[:1], np.full((1, 4), np.nan)])
    assert one_standard_error(one, [True] * 4)[0] is None


def test_choose_by_folds_reason_names_the_rule_the_scores_and_the_best():
    """Order 3 beats order 2 by 0.5, -0.3, 0.7 on three folds (mean 0.3, standard error
    0.53 / sqrt 3 = 0.31): order 2 is within one standard error and taken."""
    plant = control.ss([[0.5]], [[1.0]], [[1.0]], [[0.0]], 1.0)
    fits = np.array([[50.0, 60.0, 60.5], [52.0, 61.0, 60.7], [51.0, 59.0, 59.7]])
    sse = np.ones_like(fits)
    ch = choose_by_folds([1, 2, 3], 5, 1.0, lambda n: plant, fits, sse, [100] * 3,
                         how="test scoring")
    assert ch.order == 2 and ch.best == 3 and ch.criterion == "validation"
    assert "one-standard-error rule" in ch.reason and "of the best, order 3" in ch.reason
    assert "1: 51.0 %, 2: 60.0 %, 3: 60.3 %" in ch.reason
    assert "gap order 5 is above the candidates" in ch.reason and "test scoring" in ch.reason


def _validation_fit(name: str, order: int | None) -> tuple[float, int]:
    """The benchmark's protocol (benchmarks/identification_general.py): first 60 %
    identify, models run from rest over the record, fit on the rest (one-step prediction
    for the unstable ball-and-beam)."""
    u, y = _daisy(name)
    ni = int(0.6 * len(u))
    u, y = u - u[:ni].mean(), y - y[:ni].mean()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = identify(u[:ni], y[:ni], dt=1.0, q=40, order=order, method="general",
                       options=OrderSelection(max_order=8))
        if name == "ball-and-beam":
            fit = vvtlab.compare(res.model, u, y, dt=1.0, horizon=1, warmup=ni,
                                 kalman_gain=res.predictor_gain).fit[0]
        else:
            fit = vvtlab.compare(res.model, u, y, dt=1.0, warmup=ni).fit[0]
    return float(fit), res.order


@pytest.mark.slow
@pytest.mark.parametrize("name", [
    "robot-arm",
    "ball-and-beam",
    pytest.param("exchanger", marks=pytest.mark.xfail(strict=True, reason=(
        "the heat exchanger's fixed-order validation fits are flat (54.8-55.7 %) but for "
        "order 8 (56.2 %); on the identification part the rolling-origin cross-validated "
        "fits put order 2 first (58.4 %, orders 3-8 57.3-57.9 %), and the same rule on "
        "a blocked 5-fold cross-validation of unrefined or of refined models also takes "
        "order 2: 55.0 % on the later data, 1.2 points behind"))),
])
def test_chosen_order_is_within_one_point_of_the_best_fixed_order_up_to_8(name):
    """Issue 22 point 4: order=None within 1 fit point of the best fixed order 2..8 on
    the later data it never saw."""
    fits = {n: _validation_fit(name, n)[0] for n in range(2, 9)}
    auto, order = _validation_fit(name, None)
    assert auto >= max(fits.values()) - 1.0, (order, auto, fits)


# ------------------------------------------------------------- random plants, truth known


def _order_bench():  # type: ignore[no-untyped-def]
    """benchmarks/order_selection.py (the random plants' one home), loaded by path."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("order_selection",
                                                  REPO / "benchmarks" / "order_selection.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.slow
@pytest.mark.parametrize("n0", [2, 4, 6])
def test_random_plants_chosen_order_is_near_the_best_and_not_needlessly_high(n0):
    """Cases nobody tuned for (benchmarks/order_selection.py's plant seed 22 + n0, the
    first of its table): 1500 samples of a filtered white-noise input, 5 % output
    noise.  The reference is the same identify call at every fixed order 1..8, judged
    on a fresh input against the noise-free output (the truth); order=None must be
    within 1 fit point of the best (issue 22 point 4) and at most 2 states above the
    true order (parsimony: a held-out score that cannot separate orders must not buy
    states)."""
    bench = _order_bench()
    u, y, y0 = bench.record(22 + n0, n0, 0.05)
    fits = {n: bench.fresh_fit(u, y, y0, n)[0] for n in range(1, 9)}
    auto, order, _ = bench.fresh_fit(u, y, y0, None)
    assert auto >= max(fits.values()) - 1.0, (order, auto, fits)
    assert order <= n0 + 2, (order, fits)

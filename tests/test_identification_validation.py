"""compare / resid (issue 10, Build item 5) against independent simulations and known models."""

from __future__ import annotations

import control
import numpy as np
import pytest
import scipy.signal as sig

import vvtlab
from vvtlab.identification import compare, resid


def _plant() -> control.StateSpace:
    # 4th order, two lightly damped modes, 2 inputs x 2 outputs, dt = 1
    A = np.diag([0.9, 0.7, -0.5, 0.3])
    A[0, 1], A[1, 0] = 0.3, -0.3
    B = np.array([[1.0, 0.0], [0.5, 1.0], [0.0, 1.0], [1.0, -1.0]])
    C = np.array([[1.0, 0.0, 1.0, 0.0], [0.0, 1.0, 0.0, 1.0]])
    D = np.array([[0.1, 0.0], [0.0, 0.0]])
    return control.ss(A, B, C, D, 1.0)


def test_compare_agrees_with_dlsim_to_1e10():
    g = _plant()
    rng = np.random.default_rng(1)
    u = rng.normal(size=(500, 2))
    _, yd, _ = sig.dlsim((g.A, g.B, g.C, g.D, 1.0), u)
    y = yd + 0.1 * rng.normal(size=yd.shape)
    c = compare(g, u, y, dt=1.0)
    assert np.max(np.abs(c.simulated - yd)) < 1e-10
    # the fit is the normalized fit of that simulation
    ref = 100 * (1 - np.linalg.norm(y - yd, axis=0) / np.linalg.norm(y - y.mean(0), axis=0))
    assert np.allclose(c.fit, ref, atol=1e-10)
    # multi-rate: output every 3rd tick, compared at those ticks
    t = np.arange(0, 500, 3) * 1.0
    cm = compare(g, u, y[::3], dt=1.0, output_times=t)
    assert np.max(np.abs(cm.simulated - yd[::3])) < 1e-10
    # a module in vvtlab (top-level export)
    assert vvtlab.compare is compare and vvtlab.resid is resid


def test_compare_one_step_prediction_matches_kalman_filter_recursion():
    g = control.ss([[1.02]], [[1.0]], [[1.0]], [[0.0]], 1.0)  # unstable
    K = np.array([[0.6]])
    rng = np.random.default_rng(2)
    u = rng.normal(size=300)
    y = rng.normal(size=300).cumsum()
    x, yh = 0.0, np.zeros(300)
    for k in range(300):  # independent loop: yhat = C x; x+ = A x + B u + K (y - yhat)
        yh[k] = x
        x = 1.02 * x + u[k] + 0.6 * (y[k] - yh[k])
    c = compare(g, u, y, dt=1.0, horizon=1, kalman_gain=K)
    assert np.max(np.abs(c.simulated[:, 0] - yh)) < 1e-10


def test_resid_white_for_true_model_and_not_for_too_low_order():
    g = _plant()
    rng = np.random.default_rng(3)
    # coloured input (low-pass filtered noise), white output noise
    u = sig.lfilter([1.0], [1.0, -0.8], rng.normal(size=(4000, 2)), axis=0)
    _, yd, _ = sig.dlsim((g.A, g.B, g.C, g.D, 1.0), u)
    y = yd + 0.2 * rng.normal(size=yd.shape)
    r = resid(g, u, y, dt=1.0)
    assert r.white and r.independent, (r.whiteness_pvalue, r.independence_pvalue)
    assert np.all(np.abs(r.autocorrelation[1:]) < 1.5 * r.auto_bound)
    low = _truncate(g, 1)
    r1 = resid(low, u, y, dt=1.0)
    assert not r1.white and not r1.independent
    assert r1.crosscorrelation.shape == (51, 2, 2)


def _truncate(g: control.StateSpace, n: int) -> control.StateSpace:
    from vvtlab.identification import balanced_truncation
    return balanced_truncation(g, n)


def test_bad_input_errors():
    g = _plant()
    u = np.zeros((50, 2))
    with pytest.raises(ValueError, match="kalman_gain"):
        compare(g, u, np.zeros((50, 2)), dt=1.0, horizon=1)
    with pytest.raises(ValueError, match="u has 1 column"):
        compare(g, np.zeros(50), np.zeros((50, 2)), dt=1.0)
    with pytest.raises(ValueError, match="dt"):
        compare(g, u, np.zeros((50, 2)), dt=0.5)
    with pytest.raises(ValueError, match="max_lag"):
        resid(g, u, np.zeros((50, 2)), dt=1.0, max_lag=0)
    with pytest.raises(ValueError, match="warmup"):
        compare(g, u, np.zeros((50, 2)), dt=1.0, warmup=-1)


def test_compare_remove_means_is_the_fit_of_deviations():
    # reference: python-control's simulation on the mean-removed input, means removed after
    g = _plant()[0, :]
    rng = np.random.default_rng(5)
    u = rng.normal(size=(400, 2)) + np.array([2.0, -1.0])
    y = np.asarray(control.forced_response(g, U=u.T).outputs).reshape(-1) + 4.0
    y = y + 0.05 * rng.normal(size=y.size)
    t = np.arange(0.5, 400.0, 3.0)  # events between ticks: used at ceil(t)
    k = np.ceil(t).astype(int)
    keep = k < 400
    c = compare(g, u, y[np.minimum(k, 399)], dt=1.0, output_times=t, remove_means=True,
                outside="drop")
    sim = np.asarray(control.forced_response(g, U=(u - u.mean(0)).T).outputs).reshape(-1)
    ym, yh = y[k[keep]], sim[k[keep]]
    ym, yh = ym - ym.mean(), yh - yh.mean()
    assert np.array_equal(c.ticks, k[keep]) and np.array_equal(c.times, t[keep])
    assert np.max(np.abs(c.measured[:, 0] - ym)) < 1e-12
    assert np.max(np.abs(c.simulated[:, 0] - yh)) < 1e-10
    ref = 100 * (1 - np.linalg.norm(ym - yh) / np.linalg.norm(ym))
    assert abs(float(c.fit[0]) - ref) < 1e-9
    # the offsets (y + 4, u's means) ruin the plain fit, not this one
    plain = compare(g, u, y[np.minimum(k, 399)], dt=1.0, output_times=t, outside="drop")
    assert plain.fit[0] < 0 < 80 < c.fit[0]
    # without dropping, the sample past the record is an error, as before
    with pytest.raises(ValueError, match="outside the input record"):
        compare(g, u, y[np.minimum(k, 399)], dt=1.0, output_times=t, remove_means=True)
    # a fast output: times are the tick times
    cf = compare(g, u, y, dt=1.0, t0=2.0)
    assert np.array_equal(cf.times, 2.0 + np.arange(400)) and np.array_equal(cf.measured[:, 0], y)


@pytest.mark.parametrize(("kwargs", "err", "match"), [
    ({"remove_means": 1}, TypeError, "compare: remove_means"),
    ({"outside": "keep"}, ValueError, "compare: outside"),
    ({"remove_means": True, "horizon": 1, "kalman_gain": np.zeros((4, 1))}, ValueError,
     "compare: remove_means"),
])
def test_compare_new_options_checked(kwargs, err, match):
    g = _plant()[0, :]
    u = np.random.default_rng(0).normal(size=(50, 2))
    with pytest.raises(err, match=match):
        compare(g, u, np.arange(50.0), dt=1.0, **kwargs)

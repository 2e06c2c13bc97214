"""Issue 22 point 5: nonparametric frequency response with coherence, delay estimate,
record detrending, and the ``.plot()`` methods of identification results."""

from __future__ import annotations

import subprocess
import sys

import control
import numpy as np
import pytest
import scipy.signal as sig

import vvtlab
from vvtlab.identification import (
    DelayEstimate,
    FrequencyResponseEstimate,
    PrbsOptions,
    compare,
    estimate_delay,
    estimate_frequency_response,
    frequency_response_hz,
    identify,
    resid,
)
from vvtlab.io import EventChannel, Record

DT = 0.01
# G(z) = 0.05 / (z - 0.95): first-order low-pass, DC gain 1, |G| = 0.026 at Nyquist
G1 = control.ss(0.95, 1.0, 0.05, 0.0, DT)


def _true(model: control.StateSpace, f: np.ndarray) -> np.ndarray:
    return frequency_response_hz(model, f)


def _sim(model: control.StateSpace, u: np.ndarray) -> np.ndarray:
    return np.asarray(control.forced_response(model, U=u.T).outputs).T.reshape(u.shape[0], -1)


# ---------------------------------------------------------------- frequency response


def test_etfe_of_a_known_system_within_its_own_random_error_where_coherent():
    """White input, output noise: where the coherence is high the estimate lies within
    6 predicted random errors of the true response (Bendat & Piersol eq. 9.90; 6 and not 3:
    the complex error combines magnitude and phase, ~900 bins are tested, and 50 %
    overlapping Hann segments make the formula optimistic by up to ~1.2x), and the
    coherence follows the analytic |G|^2 s_u^2 / (|G|^2 s_u^2 + s_n^2)."""
    rng = np.random.default_rng(22)
    N, sn = 2 ** 15, 0.05
    u = rng.standard_normal(N)
    y = _sim(G1, u)[:, 0] + sn * rng.standard_normal(N)
    est = estimate_frequency_response(u, y, dt=DT)
    assert isinstance(est, FrequencyResponseEstimate)
    assert est.response.shape == (est.frequency.size, 1, 1)
    assert est.averages == 8 and est.segment == 2 * N // 9
    h = _true(G1, est.frequency)[:, 0, 0]
    rel = np.abs(est.response[:, 0, 0] / h - 1)
    coh = est.coherence[:, 0]
    good = coh > 0.9
    assert good.sum() > 100  # the low-frequency half of the band
    assert np.all(rel[good] <= 6 * est.magnitude_error[good, 0])
    # unbiased: the error in units of the predicted random error is Rayleigh-like
    # (median ~1.2 for an exact prediction, ~1.4 for the 1.2x optimistic overlap case)
    assert np.median(rel[good] / est.magnitude_error[good, 0]) < 2.0
    c_true = np.abs(h) ** 2 / (np.abs(h) ** 2 + sn ** 2)  # white u and n, unit / sn^2
    # coherence estimate of 8 (overlapping) averages: bias + spread ~ (1 - C) / sqrt(n),
    # small where the true coherence is high
    high = c_true > 0.9
    # standard deviation of the estimate sqrt(2 C (1 - C)^2 / n) (Carter, Knapp & Nuttall
    # 1973), n = 8: within 5 of them (+0.01 for the overlap's bias) in every bin
    sd = np.sqrt(2 * c_true * (1 - c_true) ** 2 / est.averages)
    assert np.all(np.abs(coh - c_true)[high] <= 5 * sd[high] + 0.01)
    # near Nyquist |G| = 0.026 < noise 0.05: the estimate says it does not know
    assert np.mean(coh[est.frequency > 40]) < 0.4


def test_periodic_prbs_with_boxcar_whole_periods_is_exact():
    """Periodic steady state, a whole period per segment, no window: every DFT bin of
    the m-sequence is excited and the ratio is G(e^{jw}) exactly (rounding only)."""
    G = control.ss([[0.5, 0.2], [-0.1, 0.7]], [[1.0], [0.5]], [[1.0, -0.3]], [[0.2]], DT)
    u = vvtlab.prbs(8, periods=5)
    y = _sim(G, u)[:, 0]
    m = 255
    est = estimate_frequency_response(u[m:], y[m:], dt=DT, segment=m, overlap=0.0,
                                      window="boxcar", detrend="none")
    assert est.averages == 4
    np.testing.assert_allclose(est.frequency, np.arange(1, 128) / (m * DT), rtol=1e-12)
    h = _true(G, est.frequency)[:, 0, 0]
    assert np.max(np.abs(est.response[:, 0, 0] - h)) < 1e-10 * np.max(np.abs(h))
    assert np.min(est.coherence) > 1 - 1e-9


def test_two_by_two_estimate_separates_the_inputs():
    """Independent white inputs: the 2x2 estimate matches each entry of G (the solve of
    S_xy = S_xu G^T per frequency), within 6 random errors of the smaller coherence."""
    rng = np.random.default_rng(5)
    G = control.ss(np.diag([0.9, 0.6]), [[1.0, 0.5], [0.0, 1.0]], [[0.1, 0.0], [0.2, 0.4]],
                   np.zeros((2, 2)), DT)
    N = 2 ** 15
    u = rng.standard_normal((N, 2))
    y = _sim(G, u) + 0.01 * rng.standard_normal((N, 2))
    est = estimate_frequency_response(u, y, dt=DT, segment=1024)
    assert est.response.shape[1:] == (2, 2) and est.coherence.shape[1] == 2
    h = _true(G, est.frequency)
    err = np.abs(est.response - h) / np.abs(h).max(axis=0)
    # relative to the entry's largest gain: 1024-sample Hann segments, 63 averages
    assert np.max(err) < 0.1
    assert np.median(err) < 0.01


def test_closed_loop_reference_removes_the_feedback_bias():
    """u = r - K y with output noise: S_uy / S_uu is pulled towards -1/K where the noise
    dominates; the reference estimate S_ry / S_ru is not (Ljung §13.5)."""
    rng = np.random.default_rng(9)
    N, K = 2 ** 15, 2.0
    r = rng.standard_normal(N)
    n = 0.2 * rng.standard_normal(N)  # H1 -> (G - K s_n^2) / (1 + K^2 s_n^2): -21 % at DC
    a, b, c = 0.95, 1.0, 0.05
    # y = c x + n, u = r - K y, x+ = a x + b u  ->  x+ = (a - b K c) x + b (r - K n)
    x = sig.lfilter([0.0, b], [1.0, -(a - b * K * c)], r - K * n)
    y = c * x + n
    u = r - K * y
    direct = estimate_frequency_response(u, y, dt=DT, segment=2048)
    indirect = estimate_frequency_response(u, y, dt=DT, segment=2048, reference=r)
    assert indirect.excitation == "reference" and direct.excitation == "input"
    h = _true(G1, indirect.frequency)[:, 0, 0]
    low = indirect.frequency < 1.0  # 20 bins where the loop passes r to y (coherence 0.94)
    bias_ind = np.mean(indirect.response[low, 0, 0] / h[low] - 1)
    bias_dir = np.mean(direct.response[low, 0, 0] / h[low] - 1)
    # H1's bias from u = S r - K S n, y = G S r + S n: (G - K s_n^2) / ((1 + K^2 s_n^2) G) - 1
    theory = np.mean((h[low] - K * 0.04) / ((1 + K ** 2 * 0.04) * h[low]) - 1)
    # the mean error of those 20 (correlated, Hann-overlapped) bins spreads by ~0.03 from
    # seed to seed (12 seeds measured: |mean| 0.016 .. 0.071): 0.1 is ~3 of that spread,
    # and half the direct estimate's bias, so the two cannot be mistaken
    assert abs(bias_ind) < 0.1, bias_ind
    assert abs(bias_dir - theory) < 0.1, (bias_dir, theory)
    assert abs(theory) > 0.2


def test_frequency_estimate_refuses_bad_input():
    u = np.zeros(100)
    with pytest.raises(ValueError, match="estimate_frequency_response: y has 99 samples"):
        estimate_frequency_response(u, np.zeros(99), dt=DT)
    with pytest.raises(ValueError, match="estimate_frequency_response: segment must be at most"):
        estimate_frequency_response(u, u, dt=DT, segment=200)
    with pytest.raises(ValueError, match="estimate_frequency_response: window must be one of"):
        estimate_frequency_response(u, u, dt=DT, window="kaiser")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="estimate_frequency_response: overlap must be < 1"):
        estimate_frequency_response(u, u, dt=DT, overlap=1.0)
    with pytest.raises(ValueError, match="reference must have one channel per input"):
        estimate_frequency_response(u, u, dt=DT, reference=np.zeros((100, 2)))


# ---------------------------------------------------------------- delay


@pytest.mark.parametrize("method", ["impulse", "xcorr"])
@pytest.mark.parametrize("delay", [0, 1, 7])
def test_delay_of_a_delayed_fir_recovered_exactly(method, delay):
    rng = np.random.default_rng(100 + delay)
    u = rng.standard_normal(3000)
    taps = np.r_[np.zeros(delay), 0.6, 0.3, -0.2]
    y = sig.lfilter(taps, [1.0], u) + 0.05 * rng.standard_normal(u.size)
    est = estimate_delay(u, y, dt=0.005, max_lag=20, method=method)
    assert isinstance(est, DelayEstimate)
    assert est.delay == delay
    assert est.seconds == pytest.approx(delay * 0.005)
    assert np.all(np.abs(est.values[:delay]) <= est.bound[:delay])


def test_delay_impulse_method_on_a_colored_input_and_a_lagged_plant():
    """A low-pass input smears the cross-correlation over earlier lags (the xcorr onset
    comes too early); the least-squares impulse response is not fooled.  Plant: 4 samples
    of dead time then a first-order lag (peak at the onset, the response lasts)."""
    rng = np.random.default_rng(3)
    u = sig.lfilter([1.0], [1.0, -0.8], rng.standard_normal(4000))  # colored
    y = sig.lfilter(np.r_[np.zeros(4), 0.1], [1.0, -0.9], u) + 0.01 * rng.standard_normal(4000)
    assert estimate_delay(u, y, dt=1.0, max_lag=40).delay == 4
    assert estimate_delay(u, y, dt=1.0, max_lag=40, method="xcorr").delay < 4


def test_delay_refuses_no_response_and_mimo():
    rng = np.random.default_rng(0)
    u = rng.standard_normal(1000)
    with pytest.raises(ValueError, match="estimate_delay: no lag up to max_lag = 10"):
        estimate_delay(u, rng.standard_normal(1000), dt=1.0, max_lag=10)
    with pytest.raises(ValueError, match="estimate_delay: u and y must be one channel"):
        estimate_delay(np.zeros((100, 2)), np.zeros(100), dt=1.0)
    with pytest.raises(ValueError, match="estimate_delay: max_lag = 400 needs"):
        estimate_delay(u, u, dt=1.0, max_lag=400)


# ---------------------------------------------------------------- detrend


def test_record_detrend_constant_and_linear_on_fast_and_event_channels():
    t_ev = np.array([0.0, 0.013, 0.05, 0.051, 0.2])  # irregular event times
    rec = Record(dt=0.01, fast={"r": 3.0 + np.arange(10.0), "u": np.full(10, 2.0)},
                 events={"phase": EventChannel(t_ev, 40.0 + 100.0 * t_ev)},
                 units={"r": "degCA"}, metadata={"rig": "A"})
    c = rec.detrend()
    assert abs(c["r"].mean()) < 1e-12 and abs(c["phase"].mean()) < 1e-12
    np.testing.assert_allclose(c["r"], np.arange(10.0) - 4.5)
    np.testing.assert_array_equal(c.events["phase"].times, t_ev)
    assert c.units == rec.units and c.metadata == rec.metadata and c.dt == rec.dt
    lin = rec.detrend("linear")
    # lines in time (the event channel against its own irregular times) vanish exactly
    assert np.max(np.abs(lin["r"])) < 1e-12 and np.max(np.abs(lin["phase"])) < 1e-12
    only = rec.detrend(channels=["phase"])
    np.testing.assert_array_equal(only["r"], rec["r"])
    assert rec["r"][0] == 3.0  # the original is untouched (frozen)
    with pytest.raises(ValueError, match=r"Record\.detrend: kind must be one of"):
        rec.detrend("quadratic")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"Record\.detrend: channels \['y'\] are not in"):
        rec.detrend(channels=["y"])


# ---------------------------------------------------------------- plots


@pytest.fixture(scope="module")
def noisy_siso():
    rng = np.random.default_rng(1)
    u = rng.standard_normal(4000)
    y = _sim(G1, u)[:, 0] + 0.02 * rng.standard_normal(u.size)
    return u, y


def _axes_ok(axes, n):
    axes = axes if isinstance(axes, tuple) else (axes,)
    assert len(axes) == n
    assert all(hasattr(a, "plot") and hasattr(a, "figure") for a in axes)
    return axes


def test_frequency_estimate_plot_returns_axes_and_writes(noisy_siso, tmp_path):
    u, y = noisy_siso
    est = estimate_frequency_response(u, y, dt=DT)
    axes = _axes_ok(est.plot(path=tmp_path / "etfe.png"), 3)
    assert (tmp_path / "etfe.png").stat().st_size > 1000
    assert axes[2].get_ylabel() == "coherence"
    # the coherence curve drawn is the estimate's
    np.testing.assert_allclose(axes[2].lines[0].get_ydata(), est.coherence[:, 0])


def test_comparison_and_residual_plots(noisy_siso, tmp_path):
    from matplotlib.figure import Figure

    u, y = noisy_siso
    cmp = compare(G1, u, y, dt=DT)
    ax = _axes_ok(cmp.plot(path=tmp_path / "compare.svg"), 1)[0]
    assert (tmp_path / "compare.svg").read_text().lstrip().startswith("<?xml")
    np.testing.assert_allclose(ax.lines[0].get_ydata(), cmp.measured[:, 0])
    np.testing.assert_allclose(ax.lines[1].get_ydata(), cmp.simulated[:, 0])
    ra = resid(G1, u, y, dt=DT)
    fig = Figure()
    mine = fig.subplots(2, 1)
    got = _axes_ok(ra.plot(ax=mine, path=tmp_path / "resid.png"), 2)
    assert got[0] is mine[0] and got[1] is mine[1]  # drawn where asked
    assert (tmp_path / "resid.png").is_file()
    # the band drawn is the analysis's own
    box = got[0].patches[0].get_bbox()  # axhspan: y in data coordinates
    assert box.y1 == pytest.approx(ra.auto_bound) and box.y0 == pytest.approx(-ra.auto_bound)


def test_identification_plot_with_band_and_data_estimate(tmp_path):
    rng = np.random.default_rng(4)
    g = control.c2d(control.ss(control.tf([1.0], [0.3, 1.0])), 0.005)
    u = vvtlab.inverse_prbs(9, periods=6)
    y = _sim(g, u)[:, 0] + 0.01 * rng.standard_normal(u.size)
    ident = identify(u, y, dt=0.005, q=30, order=1, options=PrbsOptions(prbs_order=9))
    assert ident.band is not None
    data = estimate_frequency_response(u, y, dt=0.005, segment=1022, window="boxcar",
                                       overlap=0.0)
    axes = _axes_ok(ident.plot(data=data, path=tmp_path / "ident.pdf"), 2)
    assert (tmp_path / "ident.pdf").read_bytes().startswith(b"%PDF")
    labels = [t.get_text() for t in axes[0].get_legend().get_texts()]
    assert any("band" in s for s in labels) and any("data estimate" in s for s in labels)
    # the data points drawn agree with the identified model (a good first-order fit)
    pts = next(ln for ln in axes[0].lines if ln.get_label().startswith("data estimate"))
    f = np.asarray(pts.get_xdata())
    model_db = 20 * np.log10(np.abs(frequency_response_hz(ident.model, f)[:, 0, 0]))
    # below 5 Hz (|G| > -10 dB, SNR > 30 per harmonic): within 0.5 dB of the model
    low = f < 5.0  # the odd harmonics of the 1022-sample period: 12 of them
    assert low.sum() >= 10
    assert np.median(np.abs(np.asarray(pts.get_ydata())[low] - model_db[low])) < 0.5  # dB


def test_results_import_no_vvtlab_plotting_until_drawn():
    code = ("import sys, numpy as np, control\n"
            "from vvtlab.identification import estimate_frequency_response, compare, resid\n"
            "u = np.random.default_rng(0).standard_normal(600)\n"
            "g = control.ss(0.5, 1.0, 1.0, 0.0, 1.0)\n"
            "y = np.ravel(control.forced_response(g, U=u).outputs)\n"
            "estimate_frequency_response(u, y, dt=1.0); compare(g, u, y, dt=1.0)\n"
            "resid(g, u, y + 0.1 * np.random.default_rng(1).standard_normal(600), dt=1.0)\n"
            "assert 'vvtlab.plotting' not in sys.modules\n")  # (python-control imports mpl)
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


def test_draw_returns_only_the_new_axes_and_refuses_unknown_plots(noisy_siso):
    from matplotlib.figure import Figure

    from vvtlab._lazy import draw

    u, y = noisy_siso
    est = estimate_frequency_response(u, y, dt=DT)
    fig = Figure()
    old = fig.add_axes((0.0, 0.0, 0.1, 0.1))
    axes = _axes_ok(est.plot(fig=fig), 3)
    assert old not in axes and all(a.figure is fig for a in axes)
    with pytest.raises(AttributeError, match=r"vvtlab\.plotting has no function 'plot_nothing'"):
        draw("plot_nothing", est)

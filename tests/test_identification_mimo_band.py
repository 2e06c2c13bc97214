"""Uncertainty band of a MIMO identification, per input/output pair (issue 21).

The band of a ``p x m`` plant comes from the same per-segment Markov estimates as the
SISO band, each mapped through the setup's formula as a matrix at every frequency; the
SISO results are unchanged (the 1x1 case of the matrix formulas is checked against the
SISO code path below).
"""

from __future__ import annotations

import warnings

import control
import numpy as np
import pytest

from vvtlab.identification import (
    GeneralOptions,
    LoopOptions,
    ResponseBand,
    TrustOptions,
    frequency_response_hz,
    identify,
)
from vvtlab.identification._band import mimo_band, response_band
from vvtlab.identification._evidence import band_checks

# A stable 2x2 plant, dt = 1: a complex pole pair 0.8 ± 0.2j (|z| = 0.82) and a real
# pole 0.5, every pair coupled; DC gains ~ [[3.5, 3.5], [1, 5.5]] (y2 <- u1 is the weak pair).
A = np.array([[0.8, 0.2, 0.0], [-0.2, 0.8, 0.0], [0.0, 0.0, 0.5]])
B = np.array([[1.0, 0.0], [0.5, 1.0], [0.0, 1.0]])
C = np.array([[1.0, 0.0, 0.5], [0.0, 1.0, 1.0]])
PLANT = control.ss(A, B, C, np.zeros((2, 2)), 1.0)
FAST = GeneralOptions(refine="none")  # the band does not depend on the refinement


def _quiet(u, y, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return identify(u, y, **kw)


def _open_loop(seed: int, *, n: int = 1600, noise: float = 0.3):
    """White inputs, white output noise of ``noise`` times each output's std."""
    rng = np.random.default_rng(seed)
    u = rng.standard_normal((n, 2))
    y = np.asarray(control.forced_response(PLANT, U=u.T).outputs).T
    return u, y + noise * np.std(y, axis=0) * rng.standard_normal(y.shape)


def _on_grid(b: ResponseBand, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The band's lower and upper bounds (F, p, m), interpolated in log f onto ``f``."""
    p, m = b.magnitude.shape[1:]
    lo = np.empty((f.size, p, m))
    hi = np.empty((f.size, p, m))
    for i in range(p):
        for j in range(m):
            lo[:, i, j] = np.interp(np.log(f), np.log(b.frequency), b.lower[:, i, j])
            hi[:, i, j] = np.interp(np.log(f), np.log(b.frequency), b.upper[:, i, j])
    return lo, hi


def test_monte_carlo_mimo_band_covers_the_true_response_per_pair():
    """20 noise draws (30 % of each output's std, white inputs, 1600 samples, open loop,
    general-input estimator): the true |G_ij| lies inside the band at >= 90 % of a
    40-point log grid (lowest band frequency -> 0.45 Hz), averaged over draws, for every
    pair — and the band is informative: the truth scaled by 1.2 (a 20 % gain error, half
    the band's 6 dB trust limit) is outside it on most of the grid for the three strong
    pairs (the weak coupling y2 <- u1, ~1/5 of the others at DC, is known to ~±45 %)."""
    cover, wrong = [], []
    for d in range(20):
        u, y = _open_loop(100 + d)
        res = _quiet(u, y, dt=1.0, q=20, order=3, method="general", options=FAST)
        b = res.band
        assert b is not None and b.mimo and b.magnitude.shape == (b.frequency.size, 2, 2)
        f = np.logspace(np.log10(b.frequency[0]), np.log10(0.45), 40)
        g = np.abs(frequency_response_hz(PLANT, f))
        lo, hi = _on_grid(b, f)
        cover.append(np.mean((g >= lo) & (g <= hi), axis=0))
        wrong.append(np.mean((1.2 * g >= lo) & (1.2 * g <= hi), axis=0))
    cover_mean, wrong_mean = np.mean(cover, axis=0), np.mean(wrong, axis=0)
    print("coverage per pair:", cover_mean.round(3).tolist(),
          "| 1.2 x truth inside:", wrong_mean.round(3).tolist())
    assert np.all(cover_mean >= 0.9)
    # measured 0.35, 0.42, 0.28 (seeds 100..119): 0.6 leaves room for other BLAS
    assert wrong_mean[0, 0] < 0.6 and wrong_mean[0, 1] < 0.6 and wrong_mean[1, 1] < 0.6
    assert "per input/output pair" in b.source and np.isnan(b.crossover)


def test_mimo_verdict_checks_dc_per_pair_and_says_there_is_no_crossover():
    u, y = _open_loop(3, noise=0.1)
    res = _quiet(u, y, dt=1.0, q=20, order=3, method="general", options=FAST)
    assert res.trust is not None and res.trust.trusted, res.trust.reasons
    checks = " ".join(res.trust.checks)
    assert "per pair" in checks and all(f"y{i}<-u{j}" in checks for i in (1, 2)
                                        for j in (1, 2))
    assert "no crossover check (MIMO" in checks


def _band(half: np.ndarray, mag: np.ndarray) -> ResponseBand:
    """A two-frequency MIMO band of magnitudes ``mag`` (p, m), half-widths ``half``."""
    f = np.array([0.01, 0.1])
    M = np.broadcast_to(mag, (2, *mag.shape)).copy()
    H = np.broadcast_to(half, (2, *mag.shape)).copy()
    return ResponseBand(frequency=f, magnitude=M, lower=np.maximum(M - H, 0), upper=M + H,
                        std_error=H / 3, mean_response=M.astype(complex), periods=4,
                        coverage=2.0, factor=3.0)


def test_band_checks_judge_a_pair_against_the_plant_gain():
    """A weak coupling (1 % of the plant) known to ±100 % of itself is 1 % of the
    plant's gain: not a reason; a strong pair at ±60 % of ||G|| is (limit ±50 %)."""
    opt = TrustOptions()
    mag = np.array([[10.0, 0.1], [0.1, 10.0]])  # ||G|| = 10.1
    reasons, checks = band_checks(_band(np.array([[1.0, 0.1], [0.1, 1.0]]), mag), opt,
                                  loop=True)
    assert reasons == [] and "±1e+02 % of its own |G|" in checks[0]
    reasons, _ = band_checks(_band(np.array([[1.0, 0.1], [0.1, 6.0]]), mag), opt,
                             loop=True)
    assert len(reasons) == 1 and "y2<-u2" in reasons[0] and "±59.4 %" in reasons[0]


def _p_loop(*, noise: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(r, y, u) of the 2x2 loop u = K (r - y), K = 0.3 I, white references (seeded),
    output noise ``noise`` x its standard deviation."""
    rng = np.random.default_rng(7)
    K = control.ss([], [], [], 0.3 * np.eye(2), 1.0)
    r = rng.standard_normal((3000, 2))
    y = np.asarray(control.forced_response(control.feedback(PLANT * K, np.eye(2)),
                                           U=r.T).outputs).T
    u = np.asarray(control.forced_response(control.feedback(K, PLANT), U=r.T).outputs).T
    return r, y + noise * np.std(y, axis=0) * rng.standard_normal(y.shape), u


def test_mimo_controller_setup_band_through_the_matrix_formula():
    """2x2 closed loop u = K (r - y), K = 0.3 I, white references, the recorded command
    (two-stage route G = T S^-1): a band per pair, the truth inside it on >= 90 % of the
    band grid (single draw: the Monte Carlo above is the coverage claim)."""
    r, y, u = _p_loop(noise=0.2)
    res = _quiet(u=r, y=y, dt=1.0, q=20, order=3, setup="controller",
                 controller=0.3 * np.eye(2), options=LoopOptions(command=u))
    assert res.loop_method == "command" and res.band is not None and res.band.mimo
    g = np.abs(frequency_response_hz(PLANT, res.band.frequency))
    inside = np.mean((g >= res.band.lower) & (g <= res.band.upper), axis=0)
    assert np.all(inside >= 0.9), inside


def test_too_short_a_mimo_record_says_why_it_has_no_band():
    """40 samples: four segments of 10, fewer than the 2 (2 m + 1) = 10 output samples an
    FIR of the shortest length (2 lags, 2 inputs) needs on each after its first lag."""
    u, y = _open_loop(4, n=40)
    res = _quiet(u, y, dt=1.0, q=4, order=1, method="general", options=FAST)
    assert res.band is None
    why = [n for n in res.notes if n.startswith("no uncertainty band")]
    assert len(why) == 1 and "segments of" in why[0] and "record longer" in why[0]
    assert "no band" in res.trust.checks


@pytest.mark.parametrize("setup", ["open-loop", "controller", "compensator", "general",
                                   "command"])
def test_matrix_formulas_reduce_to_the_siso_ones(setup):
    """A 1x1 plant through the MIMO path gives the SISO path's numbers (to rounding):
    (I - H1)^-1 H2, H1 (I - H1)^-1 K^-1, H2 (I - K H2)^-1 and T S^-1 are the SISO
    H2 / (1 - H1), H1 / ((1 - H1) K), H2 / (1 - K H2) and T / S."""
    rng = np.random.default_rng(11)
    k, L = 5, 12
    decay = 0.6 ** np.arange(L)[None, :, None, None]
    mH = 2 if setup == "general" else 1
    per = 0.3 * decay * (1 + 0.1 * rng.standard_normal((k, L, 1, mH)))
    den = decay * (1 + 0.1 * rng.standard_normal((k, L, 1, 1)))
    den[:, 0] = 1.0
    model = control.ss([[0.6]], [[1.0]], [[0.3]], [[0.0]], 0.01)
    K = control.ss([], [], [], [[0.5]], 0.01)
    kw = dict(setup=setup, dt=0.01, controller=K, denominator=den)
    siso = response_band(model, per, **kw)
    mimo = mimo_band(model, per, **kw)
    assert siso is not None and mimo is not None and mimo.mimo and not siso.mimo
    for name in ("magnitude", "lower", "upper", "std_error", "mean_response"):
        np.testing.assert_allclose(getattr(mimo, name)[:, 0, 0], getattr(siso, name),
                                   rtol=1e-10, atol=1e-14, err_msg=name)
    assert mimo.pair(0, 0).magnitude.shape == siso.magnitude.shape
    assert siso.pair(0, 0) is siso


def test_pair_refuses_a_pair_the_plant_lacks():
    b = _band(np.ones((2, 3)), np.ones((2, 3)))
    assert b.pair(1, 2).lower.shape == (2,)
    with pytest.raises(ValueError, match=r"ResponseBand\.pair: input"):
        b.pair(0, 3)
    with pytest.raises(TypeError, match=r"ResponseBand\.pair: output"):
        b.pair(0.5, 0)


def test_mimo_identification_plot_draws_every_pair_with_its_band(tmp_path):
    from vvtlab.plotting import plot_bode_comparison

    u, y = _open_loop(5, noise=0.1)
    res = _quiet(u, y, dt=1.0, q=20, order=3, method="general", options=FAST)
    a1, a2 = res.plot()
    labels = [c.get_label() for c in a1.collections]
    assert len(labels) == 4 and all(f"band y{i}<-u{j}" in " ".join(labels)
                                    for i in (1, 2) for j in (1, 2))
    assert sum(ln.get_label().startswith("identified y") for ln in a1.lines) == 4
    assert len(a2.lines) >= 4
    with pytest.raises(ValueError, match="band is a MIMO band"):
        plot_bode_comparison({"g": res.model[0, 0]}, band=res.band)


def _markov(sys: control.StateSpace, n: int) -> np.ndarray:
    """Markov parameters (n, p, m) of a discrete state-space model: D, CB, CAB, ..."""
    A_, B_, C_, D_ = (np.asarray(x, dtype=float) for x in (sys.A, sys.B, sys.C, sys.D))
    out, X = [D_], B_
    for _ in range(n - 1):
        out.append(C_ @ X)
        X = A_ @ X
    return np.stack(out)


@pytest.mark.parametrize("setup", ["controller", "compensator", "general", "command"])
def test_matrix_formulas_recover_a_2x2_plant_from_its_exact_closed_loop(setup):
    """Noise-free Markov parameters of the 2x2 loop (python-control's ``feedback``, a
    non-diagonal, non-commuting controller K) through the band's matrix formula give
    the plant's response: the mean estimate equals ``frequency_response_hz(PLANT)``
    to 1e-8 relative (300 lags: the loop's slowest pole has |z| < 0.9, 0.9^300 ~ 1e-14)."""
    K = control.ss([], [], [], np.array([[0.1, 0.05], [-0.03, 0.12]]), 1.0)
    I2 = control.ss([], [], [], np.eye(2), 1.0)
    if setup == "controller":
        H = control.feedback(PLANT * K, I2)  # r1 -> y
    elif setup == "compensator":
        H = control.feedback(PLANT, K)  # r2 -> y, u = r2 - K y
    elif setup == "general":
        H = control.feedback(PLANT, K) * control.ss([], [], [], np.hstack([K.D, np.eye(2)]),
                                                    1.0)  # [r1 r2] -> y
    else:
        H = control.feedback(PLANT * K, I2)  # r -> y; the denominator r -> u
    assert np.max(np.abs(control.feedback(PLANT * K, I2).poles())) < 0.9
    L = 300
    per = np.repeat(_markov(H, L)[None], 3, axis=0)
    den = np.repeat(_markov(control.feedback(K, PLANT), L)[None], 3, axis=0)
    b = mimo_band(PLANT, per, setup=setup, dt=1.0, controller=K, denominator=den,
                  lowest=0.005)
    assert b is not None
    g = frequency_response_hz(PLANT, b.frequency)
    np.testing.assert_allclose(b.mean_response, g, rtol=1e-8, atol=1e-10)
    assert np.all(b.std_error < 1e-10)  # identical estimates: no spread


def test_siso_band_is_still_the_documented_siso_band():
    """A SISO result keeps its (F,) arrays and its source text, and its numbers are the
    documented formula on the per-period exact estimates (open loop, 5 PRBS-9 periods):
    ``|G_model| ± t se``, ``se = sqrt(sum |G_i - mean|^2 / (k (k - 1)))``, ``t`` the
    Student-t (k - 1 dof) of ± 2 Gaussian."""
    from scipy import stats

    import vvtlab
    from vvtlab.identification import markov_frequency_response

    dt = 0.005
    g = control.c2d(control.ss(control.tf([8.0], [0.3, 1.0])), dt)
    u = vvtlab.inverse_prbs(9, periods=6)
    y = np.asarray(control.forced_response(g, U=u).outputs).ravel()
    y = y + 0.05 * np.random.default_rng(0).standard_normal(u.size)
    res = _quiet(u, y, dt=dt, q=30, order=1)
    b = res.band
    assert b is not None and not b.mimo and b.magnitude.shape == b.frequency.shape
    assert b.source == f"{b.periods} steady PRBS periods, the exact estimate of each"
    per = res.estimate.per_period
    k = per.shape[0]
    G = markov_frequency_response(per[:, :, 0, 0].T, b.frequency, dt=dt).T  # (k, F)
    se = np.sqrt(np.sum(np.abs(G - G.mean(axis=0)) ** 2, axis=0) / (k * (k - 1)))
    t = stats.t.ppf(stats.norm.cdf(2.0), k - 1)
    mag = np.abs(frequency_response_hz(res.model, b.frequency)[:, 0, 0])
    np.testing.assert_allclose(b.std_error, se, rtol=1e-12)
    np.testing.assert_allclose(b.upper, mag + t * se, rtol=1e-12)
    np.testing.assert_allclose(b.lower, np.maximum(mag - t * se, 0.0), rtol=1e-12, atol=0)
    assert np.isfinite(b.crossover)


def test_a_mimo_record_is_validated_output_by_output() -> None:
    # issue 21: the validation on the record for several outputs judges each output on
    # its own (the fields hold the worst); the right order passes, a too-low one fails
    import warnings

    import control as ct

    rng = np.random.default_rng(3)
    A, B = np.diag([0.7, 0.5, 0.3]), np.array([[1.0, 0.0], [0.0, 1.0], [0.5, 0.5]])
    C = np.array([[0.5, 0.0, 0.2], [0.1, 0.8, 0.0]])
    G = ct.ss(A, B, C, np.zeros((2, 2)), dt=1.0)
    u = rng.standard_normal((1600, 2))
    y = ct.forced_response(G, U=u.T).outputs.T + 0.05 * rng.standard_normal((1600, 2))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # the low order's "not trusted"
        right = identify(u, y, dt=1.0, q=20, order=3, method="general")
        low = identify(u, y, dt=1.0, q=20, order=1, method="general")
    assert right.validation is not None and low.validation is not None
    assert right.validation.passed and right.trust.trusted
    assert right.validation.reading.startswith("2 outputs, each judged: output 0:")
    assert not low.validation.passed and not low.trust.trusted
    assert low.validation.fit < right.validation.fit - 20


def test_a_mimo_controller_loop_is_validated_through_the_known_controller():
    # issue 21: the 2x2 loop u = K (r - y) simulated on its own record through the known
    # K: the right model passes output by output; a model of too low an order fails
    r, y, u = _p_loop(noise=0.05)
    right = _quiet(u=r, y=y, dt=1.0, q=20, order=3, setup="controller",
                   controller=0.3 * np.eye(2), options=LoopOptions(command=u))
    low = _quiet(u=r, y=y, dt=1.0, q=20, order=1, setup="controller",
                 controller=0.3 * np.eye(2), options=LoopOptions(command=u))
    assert right.validation is not None and low.validation is not None
    assert right.validation.kind.startswith("closed loop through the known controller")
    assert right.validation.passed, right.validation.reading
    assert not low.validation.passed
    assert low.validation.fit < right.validation.fit


def test_the_mimo_loop_simulation_reduces_to_the_siso_one():
    # loop_output_mimo on a 1x1 loop is loop_output (both excitations, held samples)
    from vvtlab.identification._validation import loop_output, loop_output_mimo

    rng = np.random.default_rng(2)
    G = control.ss([[0.8, 0.1], [0.0, 0.5]], [[1.0], [0.5]], [[1.0, 0.3]], [[0.2]], 1.0)
    Kc = control.ss([[0.9]], [[1.0]], [[0.05]], [[0.4]], 1.0)
    w = rng.standard_normal((400, 1))
    ticks = np.arange(0, 400, 3)
    for exc in ("reference", "input"):
        a = loop_output(G, Kc, w, ticks, excitation=exc)
        b = loop_output_mimo(G, Kc, w, ticks, excitation=exc)
        np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-12)

"""markov_frequency_response: the FIR filter of Markov parameters, against python-control."""

from __future__ import annotations

import control
import numpy as np
import pytest

from vvtlab.identification import PrbsOptions, frequency_response_hz, markov_frequency_response


def _fir_response(taps: np.ndarray, f_hz: np.ndarray, dt: float) -> np.ndarray:
    """python-control's response of the FIR ``sum_k taps[k] z^-k`` (an independent solver)."""
    fir = control.tf(taps.tolist(), [1.0] + [0.0] * (taps.size - 1), dt)
    return np.asarray(control.frequency_response(fir, 2 * np.pi * f_hz).complex).reshape(-1)


def test_equals_python_control_fir_response_to_1e12():
    rng = np.random.default_rng(7)
    dt = 0.005
    f = np.logspace(-2, np.log10(0.98 * 0.5 / dt), 300)
    markov = rng.normal(size=(60, 2, 3))  # (L, p, m), as MarkovEstimate.markov
    h = markov_frequency_response(markov, f, dt=dt)
    assert h.shape == (300, 2, 3)
    for i in range(2):
        for j in range(3):
            ref = _fir_response(markov[:, i, j], f, dt)
            assert np.max(np.abs(h[:, i, j] - ref)) < 1e-12 * max(1.0, np.max(np.abs(ref)))
    # a 1-D set gives (F,)
    h1 = markov_frequency_response(markov[:, 0, 0], f, dt=dt)
    assert h1.shape == (300,) and np.allclose(h1, h[:, 0, 0], rtol=0, atol=1e-12)


def test_long_markov_set_of_a_stable_model_is_its_frequency_response():
    # invariant: the Markov parameters D, CB, CAB, ... of a model define its response
    g = control.ss([[0.5, 0.2], [-0.2, 0.6]], [[1.0], [0.5]], [[1.0, -1.0]], [[0.3]], 0.01)
    L = 300  # spectral radius ~0.6: the truncated tail is ~0.6^300
    A, B, C, D = (np.asarray(x) for x in (g.A, g.B, g.C, g.D))
    markov = np.array([D] + [C @ np.linalg.matrix_power(A, k - 1) @ B for k in range(1, L)])
    f = np.linspace(0.0, 49.0, 50)
    assert np.max(np.abs(markov_frequency_response(markov, f, dt=0.01)
                         - frequency_response_hz(g, f))) < 1e-12


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"markov": [1.0, 0.5], "frequencies": [1.0], "dt": 0.0}, "markov_frequency_response: dt"),
    ({"markov": [], "frequencies": [1.0], "dt": 0.1}, "markov_frequency_response: markov"),
    ({"markov": [1.0, np.nan], "frequencies": [1.0], "dt": 0.1},
     "markov_frequency_response: markov"),
    ({"markov": [1.0], "frequencies": [[1.0, 2.0]], "dt": 0.1},
     "markov_frequency_response: frequencies"),
    ({"markov": [1.0], "frequencies": [np.inf], "dt": 0.1},
     "markov_frequency_response: frequencies"),
])
def test_bad_input_names_the_argument(kwargs, match):
    with pytest.raises(ValueError, match=match):
        markov_frequency_response(kwargs.pop("markov"), kwargs.pop("frequencies"), **kwargs)


def test_the_uncertainty_band_uses_it():
    # the band's per-period responses are this function's (one home for the DTFT)
    from vvtlab.identification import identify
    from vvtlab.signals import prbs

    rng = np.random.default_rng(3)
    g = control.ss(0.8, 1.0, 0.5, 0.0, 1.0)
    u = prbs(7, amplitude=1.0, periods=5)
    y = np.asarray(control.forced_response(g, U=u).outputs) + 0.01 * rng.normal(size=u.size)
    res = identify(u, y, dt=1.0, q=20, order=1, setup="open-loop",
                   options=PrbsOptions(prbs_order=7))
    band = res.band
    assert band is not None
    per = res.estimate.per_period  # (k, L, 1, 1)
    G = markov_frequency_response(per[:, :, 0, 0].T, band.frequency, dt=1.0).T  # (k, F)
    assert np.allclose(band.mean_response, G.mean(axis=0), rtol=0, atol=1e-14)

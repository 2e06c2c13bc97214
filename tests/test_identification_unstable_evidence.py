"""Evidence for a model of an unstable plant, and the FIR share on short records (issue 22).

A general-input fit of an unstable plant is refined on the one-step prediction error
(an innovation-form model with a predictor gain).  Its evidence used to be computed as
for a stable model: the record's validation simulated the unstable model from the input
(the DaISy ball-and-beam at order 4: "validation fit -15116535.4 %") and the band's
segment fits first reflected the unstable poles into the unit circle, so they described
another plant.  Now the validation runs the model's own predictor on the record and the
band repeats the one-step prediction-error fit on each segment.

Separately, the validation's FIR share (the input-driven part of the residual) was
``nan`` on every record shorter than about 3 FIR lengths: the FIR was cut to K // 3
lags, which then left fewer rows than its own test asks for.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from vvtlab.identification import TrustOptions, identify
from vvtlab.identification._evidence import record_validation


def _unstable_record(seed: int, N: int = 1000) -> tuple[np.ndarray, np.ndarray]:
    """An unstable second-order plant (poles 1.05 and 0.8, zero -0.5) held by a
    proportional feedback ``u = r - 0.8 y_measured`` (an unstable plant is run stabilized),
    r seeded white, output noise 0.02 (about 2 % of the output's standard deviation):
    (u, y) as recorded."""
    rng = np.random.default_rng(seed)
    a = np.poly([1.05, 0.8])
    r, e = rng.standard_normal(N), rng.standard_normal(N)
    x = np.zeros(N)
    u, y = np.zeros(N), np.zeros(N)
    for t in range(N):
        if t >= 2:
            x[t] = -a[1] * x[t - 1] - a[2] * x[t - 2] + 0.1 * u[t - 1] + 0.05 * u[t - 2]
        y[t] = x[t] + 0.02 * e[t]
        u[t] = r[t] - 0.8 * y[t]
    return u, y


def _identify(u: np.ndarray, y: np.ndarray, order: int):  # type: ignore[no-untyped-def]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # an unstable model is warned of
        return identify(u, y, dt=1.0, q=30, order=order, method="general")


@pytest.mark.parametrize("seed", [1, 2])
def test_an_unstable_plant_is_validated_on_its_one_step_prediction(seed: int) -> None:
    u, y = _unstable_record(seed)
    res = _identify(u, y, 2)
    poles = np.sort(np.abs(np.linalg.eigvals(res.model.A)))
    np.testing.assert_allclose(poles, [0.8, 1.05], atol=0.03)  # the plant's, unstable one kept
    assert res.predictor_gain is not None
    val = res.validation
    assert val is not None and "one-step prediction" in val.kind
    # the simulation of this unstable model from the input diverges (1.05^1000); the
    # predictor follows the output: with 2 % noise its fit is above 85 %
    assert val.fit > 85.0
    assert np.isfinite(val.error_share) and val.passed
    band = res.band
    assert band is not None and "one-step prediction-error fit" in band.source
    assert np.all(np.isfinite(band.upper))
    # the band is about the model it is drawn around (the segment fits keep the unstable
    # pole: an output-error fit would have reflected it and moved |G| away)
    assert np.all(np.abs(band.mean_response) <= band.upper + 1e-12)


def test_a_model_that_misses_the_unstable_pole_fails_its_validation() -> None:
    """Order 1 on the same record: the fit takes the stable branch (its Markov estimate
    does not grow at that order), simulated from the input it misses the output, and the
    validation says so."""
    u, y = _unstable_record(3)
    good, bad = _identify(u, y, 2), _identify(u, y, 1)
    assert good.validation is not None and good.validation.passed
    assert bad.validation is not None and not bad.validation.passed
    assert not bad.trust.trusted


def test_the_ball_and_beam_record_is_judged_on_prediction() -> None:
    """DaISy ball-and-beam (unstable; ../shared/data/daisy): at order 4 the validation
    fit was -15 116 535 % (a diverging simulation); now a one-step prediction fit."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    try:
        from identification_general import load_daisy
    finally:
        sys.path.pop(0)
    data = load_daisy("ball-and-beam")
    if data is None:
        pytest.skip("../shared/data/daisy/ball-and-beam.csv not found")
    u, y = data
    ni = int(0.6 * len(u))
    res = _identify(u[:ni] - u[:ni].mean(), y[:ni] - y[:ni].mean(), 4)
    assert res.validation is not None and "one-step prediction" in res.validation.kind
    assert res.validation.fit > 90.0
    assert res.band is not None and "one-step prediction-error fit" in res.band.source


def test_the_fir_share_exists_on_a_record_shorter_than_three_fir_lengths() -> None:
    """600 samples, a 400-lag FIR asked for (the default for a long Markov estimate):
    the share is computed with a shorter FIR, finite, small for white noise and large for
    a residual that is the input filtered."""
    rng = np.random.default_rng(7)
    N = 600
    u = rng.standard_normal((N, 1))
    ticks = np.arange(N)
    y = rng.standard_normal((N, 1))
    opts = TrustOptions()
    noise = record_validation(y - 0.3 * rng.standard_normal((N, 1)), y, u, ticks, warmup=0,
                              kind="test", fir_length=400, options=opts)
    assert np.isfinite(noise.error_share) and noise.error_share < opts.error_share
    filt = np.convolve(u[:, 0], 0.7 ** np.arange(20))[:N, None]
    missed = record_validation(y, y + filt, u, ticks, warmup=0, kind="test",
                               fir_length=400, options=opts)
    assert np.isfinite(missed.error_share) and missed.error_share > opts.error_share
    assert not missed.passed

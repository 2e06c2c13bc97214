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

from _daisy import identification_part
from vvtlab.identification import TrustOptions, identify
from vvtlab.identification._evidence import record_validation


def _unstable_record(seed: int, N: int = 1000, poles: tuple[float, ...] = (1.05, 0.8),
                     b: tuple[float, ...] = (0.1, 0.05)) -> tuple[np.ndarray, np.ndarray]:
    """An unstable plant (by default poles 1.05 and 0.8, zero -0.5) held by a
    proportional feedback ``u = r - 0.8 y_measured`` (an unstable plant is run stabilized),
    r seeded white, output noise 0.02 (a few % of the output's standard deviation):
    (u, y) as recorded.  ``b`` are the numerator's coefficients of z^-1, z^-2, ..."""
    rng = np.random.default_rng(seed)
    a = np.poly(poles)
    na, nb = len(a) - 1, len(b)
    r, e = rng.standard_normal(N), rng.standard_normal(N)
    x = np.zeros(N)
    u, y = np.zeros(N), np.zeros(N)
    for t in range(N):
        if t >= max(na, nb):
            x[t] = (-sum(a[i] * x[t - i] for i in range(1, na + 1))
                    + sum(b[i - 1] * u[t - i] for i in range(1, nb + 1)))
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


def test_a_one_step_residual_that_the_input_still_explains_fails() -> None:
    """A third-order unstable plant (poles 1.05, 0.8, -0.6) fitted at order 2: the model
    keeps the unstable and the 0.8 pole and misses -0.6; its one-step fit is still 96 %
    (the predictor leans on the measured output), but its residual depends on the input
    (the cross-correlation test), so the validation fails and the model is not trusted.
    At order 3 it passes.  Judged as before by the FIR share of the output variance,
    the wrong model's share was 0.09 % and it passed."""
    u, y = _unstable_record(2, poles=(1.05, 0.8, -0.6), b=(0.1, 0.05, 0.04))
    wrong, right = _identify(u, y, 2), _identify(u, y, 3)
    assert wrong.validation is not None and right.validation is not None
    assert "one-step prediction" in wrong.validation.kind
    assert wrong.validation.fit > 90.0
    assert wrong.validation.independence_pvalue < 0.01 and not wrong.validation.passed
    assert "still depends on the input" in wrong.validation.reading
    assert not wrong.trust.trusted
    assert right.validation.passed and right.validation.independence_pvalue > 0.01


def test_the_one_step_rule_on_seeded_records_it_was_not_tuned_on() -> None:
    """Records the rule's level was not chosen on (seeds 101-110; the docstring of
    ``_one_step_reading`` reports seeds 1-30): right-order fits pass, the order-2 fits
    of the third-order plant mostly fail.  Bounds: at most 1 false alarm in 10 at a 1 %
    level (a binomial tail of 4e-3 for independent tests), at least 7 of 10 caught (27/30
    on seeds 1-30)."""
    false_alarm = caught = 0
    for seed in range(101, 111):
        u, y = _unstable_record(seed)
        v = _identify(u, y, 2).validation
        assert v is not None and "one-step prediction" in v.kind
        false_alarm += not v.passed
        u, y = _unstable_record(seed, poles=(1.05, 0.8, -0.6), b=(0.1, 0.05, 0.04))
        w = _identify(u, y, 2).validation
        assert w is not None
        caught += not w.passed
    assert false_alarm <= 1
    assert caught >= 7


def test_an_unstable_model_without_a_stable_predictor_is_not_validated() -> None:
    """Seed 26: the order-2 fit's predictor has a pole at 0.999999 (within the 1e-6 unit
    circle margin), so there is no one-step validation; the simulation from the input
    used to stand in (fit -1e22 %, and the FIR share read its residual as "no
    input-driven error", passed).  Now there is no validation, and the verdict says why."""
    u, y = _unstable_record(26)
    res = _identify(u, y, 2)
    rho = np.max(np.abs(np.linalg.eigvals(res.model.A - res.predictor_gain @ res.model.C)))
    if rho < 1.0 - 1e-6:
        pytest.skip(f"this machine's fit has a stable predictor (radius {rho:.8f})")
    assert res.validation is None
    assert not res.trust.trusted
    assert any("cannot validate it" in r for r in res.trust.reasons)


def test_the_ball_and_beam_record_is_judged_on_prediction() -> None:
    """DaISy ball-and-beam (unstable; ../shared/data/daisy): at order 4 the validation
    fit was -15 116 535 % (a diverging simulation); now a one-step prediction fit."""
    u, y = identification_part("ball-and-beam")
    res = _identify(u, y, 4)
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

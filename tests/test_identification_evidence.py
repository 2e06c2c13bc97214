"""Issue 21: identification that says when it is wrong.

The loops are simulated by tests/_event_loop.py (exact integration between ticks and
crank events, nothing from vvtlab.simulation); the references are the true plants'
zoh discretizations (python-control ``c2d``).
"""

from __future__ import annotations

import warnings

import control
import numpy as np
import pytest

import vvtlab
from _event_loop import DT, event_loop, event_times, resonant_plant
from vvtlab.identification import (
    ExcitationError,
    GeneralOptions,
    MarkovOptions,
    OutputTimesError,
    PrbsOptions,
    RecordTooShortError,
    compare,
    dc_gain,
    frequency_response_hz,
    identify,
)
from vvtlab.io import Record

F_GRID = np.logspace(np.log10(0.05), np.log10(2.0), 40)
#: The issue's accuracy: DC within 5 %, |G| within 10 % over 0.05-2 Hz.
DC_TOL, G_TOL = 0.05, 0.10


def loop_record(plant, *, rpm=1500.0, Kp=0.2, noise=0.0, seed=0, periods=4):
    """Inverse PRBS 11, 4 events/cycle, 1 % speed ripple, 1.5 ms mean lateness."""
    rng = np.random.default_rng(seed)
    r = vvtlab.inverse_prbs(11, periods=periods)
    te, ye, _ = event_loop(plant, Kp, r, event_times(r.size, rpm, rng=rng))
    ye = ye + noise * np.std(ye) * rng.standard_normal(ye.size)
    return r, te, ye


def errors(model, plant):
    g0 = frequency_response_hz(control.c2d(control.ss(plant), DT), F_GRID)[:, 0, 0]
    g = frequency_response_hz(model, F_GRID)[:, 0, 0]
    dc = dc_gain(model).item() / dc_gain(plant).item() - 1.0
    return abs(dc), float(np.max(np.abs(np.abs(g) / np.abs(g0) - 1.0)))


def run(r, te, ye, Kp=0.2, **kw):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = identify(Record.from_arrays(r, ye, dt=DT, output_times=te), input="u", output="y",
                       q=60, setup="controller", controller=Kp, **{"order": 3, **kw},
                       options=PrbsOptions(prbs_order=11))
    return res, [str(w.message) for w in caught if issubclass(w.category, RuntimeWarning)]


# ------------------------------------------------------------------ the 3 Hz plant


@pytest.mark.parametrize("order", [3, None])
def test_lightly_damped_plant_in_the_jittered_loop_default_call(order):
    """8 wn^2 / ((s^2 + 2 0.05 wn s + wn^2)(s + 8)), wn = 2 pi 3: the FIR estimate cut
    at 300 lags (1.5 s, the mode decays in 1.1 s) lost 12-16 % of the gain unflagged;
    the default call now keeps the output-error model, validated on the record."""
    plant = resonant_plant()
    for seed, noise in ((0, 0.0), (1, 0.1)):
        res, warned = run(*loop_record(plant, seed=seed, noise=noise), order=order)
        dc, g = errors(res.model, plant)
        print(f"seed {seed} noise {noise} order {order}->{res.order}: DC {dc:.4f}, |G| "
              f"{g:.4f}, fit {res.validation.fit:.1f} %, {res.trust.reading()[:60]}")
        assert any("output-error model kept" in n for n in res.notes)
        assert dc <= DC_TOL and g <= G_TOL
        assert res.trust.trusted and not any("not trusted" in w for w in warned)
        assert res.band is not None and res.validation is not None


def test_the_fir_model_of_that_plant_is_flagged_with_its_reason():
    """Selected by name, the FIR/COVER model is 12-16 % off: the verdict says so."""
    plant = resonant_plant()
    for seed in (0, 1):
        res, warned = run(*loop_record(plant, seed=seed),
                          estimator=MarkovOptions(event_estimator="fir"))
        _, g = errors(res.model, plant)
        assert g > G_TOL  # the failure the issue reports, still there when asked for
        assert not res.trust.trusted and res.trust.reasons
        assert any(w.startswith("identify: not trusted: ") for w in warned)
        assert any(("validation fails" in x) or ("band" in x) for x in res.trust.reasons)


@pytest.mark.parametrize("zeta, rpm, Kp, noise", [
    (0.1, 1500.0, 0.2, 0.1),    # another damping
    (0.02, 1000.0, 0.1, 0.1),   # lighter damping, another rpm and gain
    (0.05, 2000.0, 0.1, 0.3),   # another rpm, gain and noise
])
def test_cases_not_tuned_for_are_right_or_flagged(zeta, rpm, Kp, noise):
    plant = resonant_plant(zeta=zeta)
    res, _ = run(*loop_record(plant, rpm=rpm, Kp=Kp, noise=noise, seed=7), Kp=Kp)
    dc, g = errors(res.model, plant)
    print(f"zeta {zeta}, {rpm} rpm, P {Kp}, noise {noise}: DC {dc:.4f}, |G| {g:.4f}, "
          f"{res.trust.reading()[:80]}")
    assert (dc <= DC_TOL and g <= G_TOL) or not res.trust.trusted


def test_the_hil_plant_in_the_jittered_loop_is_not_flagged():
    """The thesis's HIL plant (3.25) (a direct term), P = 0.5, 1000 and 2000 rpm."""
    plant = control.tf([-0.01348, 0.01348 * 2000.0], [1.0, 26.96])
    for rpm in (1000.0, 2000.0):
        res, _ = run(*loop_record(plant, rpm=rpm, Kp=0.5, noise=0.02, seed=3), Kp=0.5,
                     order=2)
        dc, g = errors(res.model, plant)
        print(f"HIL {rpm} rpm: DC {dc:.4f}, |G| {g:.4f}, {res.trust.reading()[:90]}")
        assert dc <= DC_TOL and g <= G_TOL and res.trust.trusted, res.trust.reasons


@pytest.mark.slow
def test_monte_carlo_band_covers_the_true_response_to_the_crossover():
    """20 noise draws (10 % of the output's std) on one jittered record: the true
    response lies inside the band at >= 90 % of a log grid 0.05 Hz -> crossover."""
    plant = resonant_plant()
    g_true = control.c2d(control.ss(plant), DT)
    r, te, y0 = loop_record(plant, seed=5)
    cover = []
    for i in range(20):
        y = y0 + 0.1 * np.std(y0) * np.random.default_rng(100 + i).standard_normal(y0.size)
        res, _ = run(r, te, y)
        b = res.band
        f = np.logspace(np.log10(0.05), np.log10(b.crossover), 30)
        t = np.abs(frequency_response_hz(g_true, f)[:, 0, 0])
        lo = np.interp(np.log(f), np.log(b.frequency), b.lower)
        hi = np.interp(np.log(f), np.log(b.frequency), b.upper)
        cover.append(float(np.mean((t >= lo) & (t <= hi))))
    print("band coverage per draw:", np.round(cover, 2), "crossover", round(b.crossover, 2))
    assert b.frequency[0] <= 0.05 and "output-error" in b.source
    assert min(cover) >= 0.9


# ------------------------------------------------------------------ validation machinery


def test_compare_in_the_loop_is_the_closed_loop_response():
    """With the output at every tick the held-output loop is the plain discrete loop
    (python-control feedback): the true model fits its own noise-free record 100 %."""
    g = control.c2d(control.ss(resonant_plant(zeta=0.3)), DT)
    r = vvtlab.inverse_prbs(9, periods=2)
    y = np.asarray(control.forced_response(control.feedback(0.2 * g, 1), U=r).outputs)
    c = compare(g, r, y, dt=DT, controller=0.2)
    assert c.fit[0] == pytest.approx(100.0, abs=1e-6)
    assert compare(1.1 * g, r, y, dt=DT, controller=0.2).fit[0] < 99.0


def test_compare_in_the_compensator_loop_and_the_summary_shows_the_verdict():
    """Input excitation (compensator setup): u = r2 - K y, the loop of python-control's
    feedback(G, K); and the notebook summary carries validation, band and trust rows."""
    from vvtlab.identification._summary import identification_summary

    g = control.c2d(control.ss(resonant_plant(zeta=0.3)), DT)
    r2 = vvtlab.inverse_prbs(9, periods=5)
    y = np.asarray(control.forced_response(control.feedback(g, 0.2), U=r2).outputs)
    c = compare(g, r2, y, dt=DT, controller=0.2, excitation="input")
    assert c.fit[0] == pytest.approx(100.0, abs=1e-6)
    res = identify(r2, y, dt=DT, q=60, order=4, setup="compensator", controller=0.2,
                   options=PrbsOptions(prbs_order=9))
    assert res.validation is not None and "from the input" in res.validation.kind
    rows = dict(identification_summary(res).rows)
    assert {"validation", "band", "trust"} <= set(rows)
    assert (rows["trust"] == "trusted") == res.trust.trusted


def test_every_event_sampled_result_carries_a_band_and_a_validation():
    """Regular timing too (the exact periodic estimator), and a band source per case."""
    plant = control.tf([1.0], [0.3, 1.0])
    r = vvtlab.inverse_prbs(9, periods=4)
    te = np.arange(0.0013, r.size * DT, 0.02)  # regular, every 4 ticks
    _, ye, _ = event_loop(plant, 0.5, r, te)
    rec = Record.from_arrays(r, ye, dt=DT, output_times=te[:ye.size])
    kw = dict(input="u", output="y", q=30, setup="controller", controller=0.5,
              options=PrbsOptions(prbs_order=9))
    res = identify(rec, order=None, **kw)
    assert res.band is not None and res.band.source
    assert res.validation is not None and res.validation.reading
    assert res.trust is not None and res.trust.trusted, res.trust.reasons
    # order 1 cannot lump the 1.3 ms event offset and hold: in the loop its response is
    # 16 % off (fit 84 % against 99.8 % at order 2; |G| 4.4 % off, inside the 10 %, so
    # not flagged): the validation shows it
    one = identify(rec, order=1, **kw)
    assert one.validation.fit < res.validation.fit - 10.0
    assert one.validation.error_share > 0.01 > res.validation.error_share


# ------------------------------------------------------------------ refinement (point 4)


def _random_plant(rng):
    n = int(rng.integers(3, 5))
    poles: list[complex] = []
    while len(poles) < n:
        if n - len(poles) >= 2 and rng.uniform() < 0.5:
            rad, ang = rng.uniform(0.5, 0.97), rng.uniform(0.1, 2.5)
            poles += [rad * np.exp(1j * ang), rad * np.exp(-1j * ang)]
        else:
            poles.append(rng.uniform(0.05, 0.97))  # no negative real pole
    return control.ss(control.tf(rng.standard_normal(n), np.real(np.poly(poles)), 1.0)), n


def _neg_real(G):
    p = np.asarray(G.poles(), dtype=complex)
    return int(np.sum((np.abs(p.imag) < 1e-9) & (p.real < -1e-9)))


@pytest.mark.slow
def test_refinement_adds_no_negative_real_pole_and_never_fits_worse():
    """20 random stable plants (order 3-4, white input, 10 % output noise), at the true
    order: the default refinement has no more negative-real z-poles than
    refine="none", and the kept model's fit of the record (from rest, means removed)
    is never below the unrefined model's."""
    rng = np.random.default_rng(21)
    rows = []
    for _ in range(20):
        g, n = _random_plant(rng)
        u = rng.standard_normal(600)
        y0 = np.asarray(control.forced_response(g, U=u).outputs)
        y = y0 + 0.1 * np.std(y0) * rng.standard_normal(u.size)
        for order in (n,):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                plain = identify(u, y, dt=1.0, q=20, order=order, method="general",
                                 options=GeneralOptions(refine="none"))
                kept = identify(u, y, dt=1.0, q=20, order=order, method="general")
            f0 = compare(plain.model, u, y, dt=1.0, remove_means=True).fit[0]
            f1 = compare(kept.model, u, y, dt=1.0, remove_means=True).fit[0]
            rows.append((_neg_real(plain.model), _neg_real(kept.model), f0, f1))
            assert any("model kept" in x for x in kept.notes)
    print("(neg-real none, neg-real kept, fit none, fit kept):",
          [(a, b, round(c, 1), round(d, 1)) for a, b, c, d in rows])
    assert all(b <= a for a, b, _, _ in rows)
    assert all(d >= c - 0.05 for _, _, c, d in rows)  # 0.05: the printed rounding


# ------------------------------------------------------------------ refusals (point 5)


def test_refuses_a_constant_or_collinear_excitation():
    with pytest.raises(ExcitationError, match="identify: u is constant"):
        identify(np.ones(2000), np.arange(2000.0), dt=DT, q=10, order=1)
    rng = np.random.default_rng(0)
    a = rng.standard_normal(2000)
    with pytest.raises(ExcitationError, match="rank 1 of 2"):
        identify(np.column_stack([a, 2 * a]), rng.standard_normal(2000), dt=DT, q=10,
                 order=1, setup="general")


def test_refuses_a_record_too_short_and_names_the_minimum():
    rng = np.random.default_rng(1)
    with pytest.raises(RecordTooShortError, match="at least 31 samples"):
        identify(rng.standard_normal(10), rng.standard_normal(10), dt=1.0, q=10, order=1)


def test_refuses_event_times_outside_the_input_record():
    r = vvtlab.inverse_prbs(8, periods=2)
    t = np.arange(0.0, r.size * DT, 0.02)
    y = np.zeros(t.size) + np.sin(t)
    with pytest.raises(OutputTimesError, match="before and 0 after the input record"):
        identify(Record.from_arrays(r, y, dt=DT, output_times=t - 1.0), input="u", output="y", q=10,
                 order=1)

"""Thesis must-shows for identification: (2.14), §2.4.5, Tables 2-5/2-6, HIL §3.4.

All data are simulated here with a small self-contained loop (linear plant,
discrete controller at 5 ms, event-sampled held output); nothing from
vvtlab.simulation is used.
"""

from __future__ import annotations

import itertools
import warnings

import control
import numpy as np
import pytest

import vvtlab
from vvtlab.identification import (
    CancelRule,
    LoopOptions,
    MarkovOptions,
    PrbsOptions,
    controller_statespace,
    dc_gain,
    frequency_response_hz,
    identify,
)
from vvtlab.io import Record

DT = 0.005


# ------------------------------------------------------------------ simulation helpers


def loop_sim(G, K, r1, r2):
    """Single-rate loop at 5 ms: u = K(r1 - y) + r2, y = G u (G zoh-discretized,
    K a discrete (Tustin) controller). Exact linear simulation of the loop."""
    gd = control.c2d(control.ss(G), DT)
    kd = controller_statespace(K, dt=DT, n_in=1, n_out=1)
    A, B, C = (np.asarray(x, dtype=float) for x in (gd.A, gd.B, gd.C))
    Ak, Bk, Ck, Dk = (np.asarray(x, dtype=float) for x in (kd.A, kd.B, kd.C, kd.D))
    nk = Ak.shape[0]
    Acl = np.block([[A - B @ Dk @ C, B @ Ck], [-Bk @ C, Ak]])
    Bcl = np.block([[B @ Dk, B], [Bk, np.zeros((nk, 1))]])
    Ccl = np.hstack([C, np.zeros((1, nk))])
    cl = control.ss(Acl, Bcl, Ccl, np.zeros((1, 2)), DT)
    return np.asarray(control.forced_response(cl, U=np.vstack([r1, r2])).outputs).ravel()


def hil_sim(r, rpm, *, Kp=0.5, events_per_cycle=4, phase=0.0013, late=None):
    """HIL loop of thesis §3.4: plant (3.25) G = -0.01348 (s - 2000)/(s + 26.96),
    continuous, integrated exactly; controller u = Kp (r - y_held) at every 5 ms
    tick (zero-order hold on u); the cam phase is sampled at crank events,
    ``events_per_cycle`` per engine cycle (120/rpm s), first event at ``phase``,
    each event ``late[j]`` s after its nominal instant (jitter; default none);
    the controller uses the latest sample at or before its tick.

    Returns event times and values (the y channel a bench would record)."""
    a = 26.96
    b = 0.01348 * (2000.0 + a)  # G = -0.01348 + b/(s + a)
    dg = -0.01348
    n = r.size
    T = 120.0 / (rpm * events_per_cycle)
    te = np.arange(phase, n * DT, T)
    if late is not None:
        te = te + np.asarray(late)[:te.size]
    ye = np.empty(te.size)
    ed = np.exp(-a * DT)
    x = 0.0
    x_prev = 0.0
    u_prev = 0.0
    yh = 0.0
    j = 0
    for k in range(n):
        tk = k * DT
        while j < te.size and te[j] <= tk + 1e-12:
            tau = te[j] - (tk - DT)  # time since the previous tick, u_prev held
            e = np.exp(-a * tau)
            xe = e * x_prev + (1.0 - e) / a * b * u_prev
            ye[j] = xe + dg * u_prev
            yh = ye[j]
            j += 1
        u = Kp * (r[k] - yh)
        x_prev, u_prev = x, u
        x = ed * x + (1.0 - ed) / a * b * u
    return te[:j], ye[:j]


def ratio_to_true(model, G, f):
    g0 = frequency_response_hz(control.c2d(control.ss(G), DT), f)[:, 0, 0]
    return np.abs(frequency_response_hz(model, f)[:, 0, 0] / g0)


G1 = control.tf([1.0], [0.3, 1.0])
G2 = control.tf([1.0], [1.0, 1.0, 1.0])


# ------------------------------------------------------------------ (2.14), §2.4.5


def test_open_loop_2_14_table_2_4_settings_dc_and_poles_within_2_percent():
    # Table 2-4: G1 n=8, q=10, order 1; G2 n=11, q=60, order 2; a = 1, 5 ms.
    for G, n, q, order in ((G1, 8, 10, 1), (G2, 11, 60, 2)):
        gd = control.c2d(control.ss(G), DT)
        r = vvtlab.inverse_prbs(n, periods=2)
        y = control.forced_response(gd, U=r).outputs
        res = identify(r, y, dt=DT, q=q, order=order, options=PrbsOptions(prbs_order=n))
        assert res.suggested_order == order
        gc = res.continuous
        assert gc is not None
        dc = dc_gain(gc).item()
        assert dc == pytest.approx(1.0, rel=0.02)
        p_true = np.sort_complex(control.ss(G).poles())
        p_id = np.sort_complex(gc.poles())
        assert np.all(np.abs(p_id - p_true) <= 0.02 * np.abs(p_true))
        print(f"(2.14) n={n}: DC {dc:.4f} (thesis {0.984 if n == 8 else 0.993}), poles "
              f"{np.round(p_id, 4)}")


def test_folding_error_falls_as_prbs_order_rises():
    """§2.4.5: a short PRBS folds the impulse response (M_tau = g_tau - g_tau+m + ...)
    and loses low-frequency gain; the error falls as the order rises."""
    gd = control.c2d(control.ss(G1), DT)
    errs = []
    for n in (5, 6, 7, 8, 10):
        r = vvtlab.inverse_prbs(n, periods=2)
        y = control.forced_response(gd, U=r).outputs
        res = identify(r, y, dt=DT, q=10, order=1, options=PrbsOptions(prbs_order=n))
        errs.append(abs(dc_gain(res.model).item() - 1.0))
    print("DC gain error by PRBS order 5,6,7,8,10:", np.round(errs, 5))
    assert all(a > b for a, b in itertools.pairwise(errs)), errs
    assert errs[0] > 0.2 and errs[-1] < 1e-4
    # (2.16)/(2.17): compensator setup, PI: order 9 -> 11 shrinks the low-frequency error
    K = control.tf([0.2, 5.0], [1.0, 0.0])
    lo = []
    for n in (9, 11):
        r = vvtlab.inverse_prbs(n, periods=2)
        y = loop_sim(G1, K, np.zeros_like(r), r)
        res = identify(r, y, dt=DT, q=60, order=2, setup="compensator", controller=K,
                       options=LoopOptions(cancel=False))
        lo.append(ratio_to_true(res.model, G1, [0.01])[0])
    print("compensator/PI |G_id/G| at 0.01 Hz, n = 9, 11:", np.round(lo, 4))
    assert abs(1 - lo[1]) < abs(1 - lo[0]) / 5


# ------------------------------------------------------------------ Tables 2-5 / 2-6


def _three_setups(G, K, n, q, order, cancel=True):
    loop = LoopOptions(cancel=cancel)
    m = 2 ** n - 1
    r = vvtlab.inverse_prbs(n, periods=2)
    z = np.zeros_like(r)
    r2 = np.roll(r, m // 2)  # second excitation for the general setup
    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        out["controller"] = identify(r, loop_sim(G, K, r, z), dt=DT, q=q, order=order,
                                     setup="controller", controller=K,
                                     options=(PrbsOptions(prbs_order=n), loop))
        out["compensator"] = identify(r, loop_sim(G, K, z, r), dt=DT, q=q, order=order,
                                      setup="compensator", controller=K,
                                      options=(PrbsOptions(prbs_order=n), loop))
        out["general"] = identify(np.column_stack([r, r2]), loop_sim(G, K, r, r2), dt=DT,
                                  q=q, order=order, setup="general", options=loop)
    return out


@pytest.mark.parametrize(("G", "n", "q", "order"), [(G1, 8, 10, 1), (G2, 11, 60, 2)])
def test_p_controller_all_three_setups_recover_dc_within_2_percent(G, n, q, order):
    # Table 2-2/2-3: K_P = 0.2; Table 2-4 settings
    res = _three_setups(G, 0.2, n, q, order)
    for setup, r in res.items():
        dc = dc_gain(r.model).item()
        print(f"P, {setup}: DC {dc:.4f}, method {r.method}")
        assert dc == pytest.approx(1.0, rel=0.02), setup
        assert r.closed_loop is not None


@pytest.mark.parametrize(("G", "n", "q", "order"), [(G1, 10, 60, 2), (G2, 11, 60, 3)])
def test_dynamic_controller_all_three_setups(G, n, q, order):
    """Tables 2-5/2-6, dynamic controller K = (s + 0.5)/(s + 1), Table 2-4 settings:
    the thesis finds all setups close (small DC deviation); after cancelling the
    controller's pole/zero pairs the plant order and DC gain are recovered."""
    K = control.tf([1.0, 0.5], [1.0, 1.0])
    raw = _three_setups(G, K, n, q, order, cancel=False)
    res = _three_setups(G, K, n, q, order)
    for setup in res:
        dc_raw = dc_gain(raw[setup].model).item()
        dc = dc_gain(res[setup].model).item()
        print(f"dynamic K, n={n}, {setup}: DC raw {dc_raw:.4f} -> {dc:.4f} "
              f"({len(res[setup].cancelled)} pair(s) cancelled)")
        assert dc_raw == pytest.approx(1.0, rel=0.03)
        assert dc == pytest.approx(1.0, rel=0.01)
        assert res[setup].model.nstates == control.ss(G).nstates


# Table 2-2/2-3 PI controllers, Table 2-4 PI settings
PI_CASES = [
    (G1, control.tf([0.2, 5.0], [1.0, 0.0]), 9, 60, 2),
    (G2, control.tf([0.5, 0.2], [1.0, 0.0]), 13, 60, 3),
]


@pytest.mark.parametrize(("G", "K", "n", "q", "order"), PI_CASES)
def test_pi_controller_controller_and_compensator_lose_low_frequency_gain(G, K, n, q, order):
    """The thesis's phenomenon (no cancellation): (I - H1)^-1 K^-1 divides a tiny DC
    error of H1 by a near zero (SPEC §3.4) -> spurious pole near s = 0 and lost
    low-frequency gain; the general setup (joint realization of [H1 H2], OKID
    estimator on the two simultaneous excitations) stays accurate."""
    res = _three_setups(G, K, n, q, order, cancel=False)
    f = np.logspace(-4, -2, 21)
    worst = {s: float(np.min(ratio_to_true(r.model, G, f))) for s, r in res.items()}
    print("PI, min |G_id/G| over 1e-4..1e-2 Hz:", {k: round(v, 4) for k, v in worst.items()})
    assert worst["controller"] < 0.9
    assert worst["compensator"] < 0.9
    assert worst["compensator"] < worst["controller"]  # compensator worst, as in the thesis
    g_ratio = ratio_to_true(res["general"].model, G, np.logspace(-4, 0, 21))
    assert np.all(np.abs(g_ratio - 1) < 0.02)
    # the culprit: H1(0) is ~1 but not exactly (folding), SPEC §3.4
    h1 = dc_gain(res["controller"].closed_loop).item()
    assert h1 != pytest.approx(1.0, abs=1e-6)
    assert h1 == pytest.approx(1.0, abs=0.01)
    if G is G1:
        # SPEC §3.4 (verified there): H1(0) ~ 1.005, a spurious pole at ~ +0.025 rad/s
        # and ~7 % low gain at 0.01 Hz for the controller setup at n = 9
        assert h1 == pytest.approx(1.005, abs=0.002)
        poles_s = np.log(res["controller"].model.poles().astype(complex)) / DT
        spur = poles_s[np.abs(poles_s) < 0.1]
        assert spur.size == 1 and 0.01 < spur[0].real < 0.05
        g001 = ratio_to_true(res["controller"].model, G, [0.01])[0]
        assert 0.88 < g001 < 0.95
        print(f"G1/PI n=9 controller setup: H1(0) = {h1:.4f}, spurious pole "
              f"{spur[0].real:+.4f} rad/s, |G_id/G| at 0.01 Hz = {g001:.3f}")


@pytest.mark.parametrize(("G", "K", "n", "q", "order"), PI_CASES)
def test_pi_controller_near_pole_zero_cancellation_repairs(G, K, n, q, order):
    """What cancellation repairs (default tolerance 0.05 rad/s + 2 %): the controller
    setup for both plants and the compensator setup for G2; the first-order
    compensator case has its spurious pairs at ~0.2 rad/s and needs a 0.3 rad/s
    tolerance."""
    res = _three_setups(G, K, n, q, order)
    for setup, r in res.items():
        dc = dc_gain(r.model).item()
        print(f"PI n={n}, {setup}, cancelled {len(r.cancelled)}: DC {dc:.4f}")
        if setup == "compensator" and G is G1:
            assert dc == pytest.approx(0.0, abs=0.05)  # not repaired at default tol
            continue
        assert dc == pytest.approx(1.0, rel=0.02), setup
        assert r.model.nstates == control.ss(G).nstates
    if G is G1:
        r = vvtlab.inverse_prbs(n, periods=2)
        y = loop_sim(G, K, np.zeros_like(r), r)
        fix = identify(r, y, dt=DT, q=q, order=order, setup="compensator", controller=K,
                       options=LoopOptions(cancel=CancelRule(tol=0.3)))
        assert dc_gain(fix.model).item() == pytest.approx(1.0, rel=0.02)


def test_general_setup_with_the_exact_prbs_estimator():
    """General setup with the thesis's estimator: r1 an inverse PRBS, r2 a plain PRBS
    of the same order at the same time (odd/even harmonics of the 2m period separate
    them exactly).  P controller: DC within 2 %.  PI: at G2/n = 13 the general setup
    stays accurate down to 1e-3 Hz; at G1/n = 9 the folded H1 and H2 (folded with
    opposite signs) make it lose low-frequency gain too (measured 0.92 at 0.01 Hz,
    like the controller setup), and the near pole/zero cancellation repairs both."""
    out = {}
    for G, K, n, q, order in [(G1, 0.2, 8, 10, 1), (G2, 0.2, 11, 60, 2), *PI_CASES]:
        r1 = vvtlab.inverse_prbs(n, periods=2)
        r2 = vvtlab.prbs(n, periods=4)  # same 2m span: 4 periods of m
        y = loop_sim(G, K, r1, r2)
        u = np.column_stack([r1, r2])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            raw = identify(u, y, dt=DT, q=q, order=order, setup="general",
                           options=(PrbsOptions(prbs_order=n), LoopOptions(cancel=False)))
            fix = identify(u, y, dt=DT, q=q, order=order, setup="general",
                           options=PrbsOptions(prbs_order=n))
        assert raw.method == "prbs" and raw.estimate.prbs_kind == "inverse+plain"
        lo = ratio_to_true(raw.model, G, [1e-3, 1e-2])
        out[(n, K == 0.2)] = lo
        print(f"general/PRBS n={n} {'P' if K == 0.2 else 'PI'}: raw |G_id/G| at 1e-3, "
              f"1e-2 Hz = {np.round(lo, 4)}, DC after cancellation "
              f"{dc_gain(fix.model).item():.4f}")
        assert dc_gain(fix.model).item() == pytest.approx(1.0, rel=0.02)
        if K == 0.2:
            assert dc_gain(raw.model).item() == pytest.approx(1.0, rel=0.02)
    assert np.all(np.abs(out[(13, False)] - 1) < 0.01)
    assert out[(9, False)][1] < 0.95  # G1, n = 9: low-frequency gain lost


def test_approach_a_and_b_almost_identical():
    """§2.4.1: (a) solve in discrete time then d2c; (b) d2c then solve in continuous time."""
    K = control.tf([0.2, 5.0], [1.0, 0.0])
    r = vvtlab.inverse_prbs(11, periods=2)
    y = loop_sim(G1, K, r, np.zeros_like(r))
    ra = identify(r, y, dt=DT, q=60, order=2, setup="controller", controller=K,
                  options=LoopOptions(approach="a"))
    rb = identify(r, y, dt=DT, q=60, order=2, setup="controller", controller=K,
                  options=LoopOptions(approach="b"))
    assert ra.continuous is not None and rb.continuous is not None
    f = np.logspace(-2, 1, 13)
    fa = frequency_response_hz(ra.continuous, f)[:, 0, 0]
    fb = frequency_response_hz(rb.continuous, f)[:, 0, 0]
    # (b) inverts the continuous K while the loop ran the Tustin K: ~1 % apart
    assert np.max(np.abs(fa / fb - 1)) < 0.02
    assert dc_gain(rb.continuous).item() == pytest.approx(1.0, rel=0.02)


# ------------------------------------------------------------------ HIL (3.25), §3.4


G_HIL = control.tf([-0.01348, 0.01348 * 2000.0], [1.0, 26.96])


@pytest.mark.parametrize("rpm", [1000, 1500, 2000])
def test_hil_multirate_closed_loop_dc_and_delay(rpm):
    """P = 0.5 at 5 ms, cam phase 4x/cycle (events 1.3 ms off the ticks), order-11
    inverse PRBS (4 periods: 1 discarded, 3 cover all residues for p <= 6).
    Open-loop DC within 5 % of 1.0 (the thesis's (3.26): 0.72/0.80/0.89) and a
    phase lag beyond the plant's equal to a delay in [0, cam period + 5 ms]."""
    n = 11
    r = vvtlab.inverse_prbs(n, amplitude=5.0, periods=4)
    te, ye = hil_sim(r, rpm)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        res = identify(Record.from_arrays(r, ye, dt=DT, output_times=te), input="u", output="y",
                       q=60, order=4, setup="controller", controller=0.5,
                       options=PrbsOptions(prbs_order=n))
    T = 120.0 / (rpm * 4)
    assert res.output_ratio == round(T / DT)
    dc = dc_gain(res.model).item()
    f = np.array([0.5, 1.0, 2.0])
    fr = frequency_response_hz(res.model, f)[:, 0, 0]
    f0 = frequency_response_hz(G_HIL, f)[:, 0, 0]
    lag = -(np.unwrap(np.angle(fr)) - np.unwrap(np.angle(f0)))
    delay = lag / (2 * np.pi * f)
    print(f"HIL {rpm} rpm: DC {dc:.4f}, extra delay {np.round(delay * 1e3, 2)} ms "
          f"(cam period {T * 1e3:.1f} ms)")
    assert dc == pytest.approx(1.0, rel=0.05)
    assert np.all(delay >= 0.0)
    assert np.all(delay <= T + DT)


@pytest.mark.parametrize("rpm", [1000, 1500, 2000])
def test_hil_held_output_includes_sample_and_hold_delay(rpm):
    """output_mode='held': identify from the signal the controller acts on (event
    samples held on the 5 ms grid).  The plant then carries the sample-and-hold
    delay that the thesis's Fig. 3-4 shows growing as the speed falls: about half
    a cam period plus the 3.7 ms from each event (1.3 ms after a tick) to the next
    tick, where the controller sees it; DC within 2 %.  (With the default
    output_mode='samples' the extra lag is only 1.7-5.6 ms, test above: the loop
    formula (3.2) then mixes the sampled output with the held feedback.)"""
    n = 11
    r = vvtlab.inverse_prbs(n, amplitude=5.0, periods=4)
    te, ye = hil_sim(r, rpm)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        res = identify(Record.from_arrays(r, ye, dt=DT, output_times=te), input="u", output="y",
                       q=60, order=4, setup="controller", controller=0.5,
                       options=(PrbsOptions(prbs_order=n), MarkovOptions(output_mode="held")))
    T = 120.0 / (rpm * 4)
    f = np.array([0.5, 1.0, 2.0])
    fr = frequency_response_hz(res.model, f)[:, 0, 0]
    f0 = frequency_response_hz(G_HIL, f)[:, 0, 0]
    delay = -(np.unwrap(np.angle(fr)) - np.unwrap(np.angle(f0))) / (2 * np.pi * f)
    expected = T / 2 + (DT - 0.0013)  # hold (T/2 on average) + event-to-tick 3.7 ms
    dc = dc_gain(res.model).item()
    print(f"HIL held {rpm} rpm: DC {dc:.4f}, extra delay {np.round(delay * 1e3, 2)} ms, "
          f"T/2 + 3.7 ms = {expected * 1e3:.1f} ms")
    assert dc == pytest.approx(1.0, rel=0.02)
    assert np.all(np.abs(delay - expected) < 0.25 * expected)
    assert np.all(delay <= T + DT)


def test_hil_1800_rpm_events_between_ticks():
    """1800 rpm: 16.67 ms events, not a multiple of 5 ms; ticks by the ceil rule. The
    irregular slow output does not visit every PRBS residue in 3 periods: the forced
    PRBS estimator says so, the default picks the general (multi-rate FIR) estimator
    and says why, and the general estimator works."""
    n = 11
    r = vvtlab.inverse_prbs(n, amplitude=5.0, periods=4)
    te, ye = hil_sim(r, 1800)
    with pytest.raises(ValueError, match="residues"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        identify(Record.from_arrays(r, ye, dt=DT, output_times=te), input="u", output="y", q=60,
                 order=4, setup="controller", controller=0.5, method="prbs",
                 options=PrbsOptions(prbs_order=n))
    with pytest.warns(RuntimeWarning, match="tick spacing of the output samples is irregular"):
        with pytest.raises(ValueError, match="residues"):
            identify(Record.from_arrays(r, ye, dt=DT, output_times=te), input="u", output="y", q=60,
                     order=4, setup="controller", controller=0.5, method="prbs",
                     options=PrbsOptions(prbs_order=n))
    auto = identify(Record.from_arrays(r, ye, dt=DT, output_times=te), input="u", output="y", q=60,
                    order=4, setup="controller", controller=0.5, options=PrbsOptions(prbs_order=n))
    assert auto.method == "general"
    assert "irregular" in auto.notes[0] or any("irregular" in x for x in auto.notes)
    assert dc_gain(auto.model).item() == pytest.approx(1.0, rel=0.03)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        res = identify(Record.from_arrays(r, ye, dt=DT, output_times=te), input="u", output="y",
                       q=60, order=4, setup="controller", controller=0.5, method="general")
    assert res.output_ratio is None
    assert dc_gain(res.model).item() == pytest.approx(1.0, rel=0.05)


# ------------------------------------------------------------------ jittered events (issue 10)


@pytest.mark.parametrize("rpm", [1000, 1500, 1800, 2000])
@pytest.mark.parametrize("periods", [2, 3, 4])
def test_hil_jittered_events_default_call_identifies(rpm, periods):
    """Real event timing: every crank event a random fraction of a 5 ms tick late
    (uniform in [0, 1) tick, seeded), random first-event phase, 2 to 4 order-11
    inverse-PRBS periods.  The default call picks the robust estimator (irregular
    tick spacing, says why in notes) and the consistent loop method, and gets DC
    within 3 % and |G| within 5 % of (3.25) from 0.05 to 2 Hz; with 2 % output noise
    (sigma = 2 % of the output's peak-to-peak range) |G| within 10 %.
    (Before: 'visits 1706 of the 2047 residues' at 1000/1500 rpm, +19 % DC at 2000.)"""
    rng = np.random.default_rng(1000 * periods + rpm)
    n = 11
    r = vvtlab.inverse_prbs(n, amplitude=5.0, periods=periods)
    T = 120.0 / (rpm * 4)
    k_max = int(r.size * DT / T) + 2
    te, ye = hil_sim(r, rpm, phase=float(rng.uniform(0.0, T)),
                     late=rng.uniform(0.0, DT, k_max))
    assert np.ptp(np.diff(np.ceil(te / DT - 1e-9))) >= 1  # tick spacing is irregular
    f = np.logspace(np.log10(0.05), np.log10(2.0), 40)
    g0 = np.abs(frequency_response_hz(G_HIL, f)[:, 0, 0])
    kw = dict(input="u", output="y", q=60, order=2, setup="controller",
              controller=0.5, options=PrbsOptions(prbs_order=11))
    noisy = ye + 0.02 * np.ptp(ye) * rng.standard_normal(ye.size)
    for y, tol in ((ye, 0.05), (noisy, 0.10)):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # e.g. "no continuous model"
            res = identify(Record.from_arrays(r, y, dt=0.005, output_times=te), **kw)
        dc = dc_gain(res.model).item()
        err = np.max(np.abs(np.abs(frequency_response_hz(res.model, f)[:, 0, 0]) / g0 - 1))
        print(f"jitter {rpm} rpm, {periods} periods, tol {tol}: DC {dc:.4f}, max |G| err "
              f"{err:.4f} ({res.method}, {res.loop_method})")
        assert res.method == "general" and "irregular" in " ".join(res.notes)
        assert dc == pytest.approx(1.0, rel=0.03)
        assert err < tol


def test_forcing_prbs_on_jittered_events_warns_with_the_reason():
    rng = np.random.default_rng(7)
    r = vvtlab.inverse_prbs(11, amplitude=5.0, periods=8)
    te, ye = hil_sim(r, 2000, late=rng.uniform(0.0, DT, 20000) *
                     (rng.uniform(size=20000) < 0.2))  # now and then late across a tick
    with pytest.warns(RuntimeWarning, match="biased here: the tick spacing .* irregular"):
        try:
            identify(Record.from_arrays(r, ye, dt=DT, output_times=te), input="u", output="y", q=60,
                     order=2, setup="controller", controller=0.5, method="prbs",
                     options=PrbsOptions(prbs_order=11))
        except ValueError as exc:  # and, if residues are missing, the error says so too
            assert "residues" in str(exc)

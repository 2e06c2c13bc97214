"""OCC design: the thesis's printed controllers, Fig. 3-20 behaviour, random plants,
infeasible bounds, named errors."""

from __future__ import annotations

import functools

import control
import numpy as np
import pytest
import scipy.signal as ss

from vvtlab.design import (
    NotDetectableError,
    NotStabilizableError,
    OCCInfeasibleError,
    OCCNotConvergedError,
    lqg,
    occ,
    thesis_baseline,
    thesis_controller,
    thesis_occ,
    thesis_plant,
)


@functools.cache
def _design(eq: str):
    return thesis_occ(eq)


# ---------------------------------------------------------------------------
# Printed coefficients, copied from the thesis text (Z. Ren), highest power first.
# Each is a string so the number of printed digits is known.
# ---------------------------------------------------------------------------


def _half_ulp(text: str) -> float:
    """Half a unit in the last printed digit of a coefficient such as '1.1e4'."""
    mant, _, exp = text.lower().partition("e")
    decimals = len(mant.split(".")[1]) if "." in mant else 0
    return 0.5 * 10.0 ** (int(exp or 0) - decimals)


def _coefficients(k: control.StateSpace) -> tuple[np.ndarray, np.ndarray]:
    num, den = ss.ss2tf(np.asarray(k.A), np.asarray(k.B), np.asarray(k.C), np.asarray(k.D))
    num, den = np.atleast_2d(num)[0] / den[0], den / den[0]
    scale = np.abs(num).max()
    while num.size > 1 and abs(num[0]) <= 1e-9 * scale:
        num = num[1:]
    return num, den


def _compare(k: control.StateSpace, num_printed: list[str], den_printed: list[str],
             sign: int) -> set[str]:
    """Assert every printed coefficient is matched within 0.5 % or, failing that, within
    half a unit of its last printed digit; return the names of those that needed the
    printed-precision allowance (> 0.5 %)."""
    num, den = _coefficients(k)
    num = sign * num
    assert num.size == len(num_printed), (num, num_printed)
    assert den.size == len(den_printed), (den, den_printed)
    beyond = set()
    scale = np.abs(den).max()
    for label, got, printed in [*[(f"num[{i}]", g, p) for i, (g, p) in
                                  enumerate(zip(num, num_printed, strict=True))],
                                *[(f"den[{i}]", g, p) for i, (g, p) in
                                  enumerate(zip(den, den_printed, strict=True))]]:
        ref = float(printed)
        if ref == 0.0:  # the printed s factor of an integrating controller
            assert abs(got) <= 1e-9 * scale, (label, got)
            continue
        err = abs(got - ref)
        if err > 0.005 * abs(ref):
            beyond.add(label)
            assert err <= _half_ulp(printed) * (1 + 1e-9), (
                f"{label}: {got:.6g} vs printed {printed} ({100 * err / abs(ref):.2f} %)")
    return beyond


def test_occ_3_31_direct_bench():
    # (3.31): K = (194.8 s + 2701)/(s^2 + 131 s + 8582), plant (3.29), W=1, V=0.01, R=1,
    # ybar = 50 (SPEC §4.1).
    d = _design("3.31")
    assert d.converged and d.integrator == "none"
    assert d.history.q[0, 0] == pytest.approx(1 / 50)  # started from q = 1/ybar
    assert abs(d.Y[0, 0] / 50 - 1) <= 1e-8
    beyond = _compare(d.controller, ["194.8", "2701"], ["1", "131", "8582"], +1)
    assert beyond == set()
    assert d.q[0] == pytest.approx(0.2103, rel=0.01)  # SPEC §4.1: q* ~ 0.2103


def test_occ_3_32_series_integrator_bench():
    # (3.32), printed with u = -K e (SPEC §9):
    # K = (-239.9 s^2 - 2751 s - 1.1e4) / (s (s^3 + 51.3 s^2 + 1305 s + 1.97e4)).
    # ybar = 10 is vvtlab's finding (the output variance at the q* that reproduces it).
    k = thesis_controller("3.32")
    beyond = _compare(k, ["-239.9", "-2751", "-1.1e4"],
                      ["1", "51.3", "1305", "1.97e4", "0"], -1)
    # 1.1e4 is printed with two digits; the design gives 1.110e4 (0.9 %).
    assert beyond == {"num[2]"}


def test_occ_3_33_multi_input_bench():
    # (3.33): K = (84.5 s^3 + 935.2 s^2 + 1164.5 s + 220)/(s^4 + 122.2 s^3 + 7464.7 s^2
    # + 3022 s), K1 + K2/s from the integral-input plant, R = diag(1, 20), ybar = 200.
    d = _design("3.33")
    assert d.converged and d.history.q[0, 0] == pytest.approx(1 / 200)
    beyond = _compare(d.controller, ["84.5", "935.2", "1164.5", "220"],
                      ["1", "122.2", "7464.7", "3022", "0"], +1)
    assert beyond == set()
    assert d.q[0] == pytest.approx(0.02311, rel=0.01)  # SPEC §4.1


def test_occ_3_40_multi_input_dyno():
    # (3.40): K = (119.2 s^3 + 1083 s^2 + 1503 s + 292.4)/(s^4 + 265.8 s^3 + 1.43e4 s^2
    # + 5281 s), plant (3.37)/(3.38), R = diag(1, 20), ybar = 500.
    d = _design("3.40")
    assert d.converged and d.history.q[0, 0] == pytest.approx(1 / 500)
    beyond = _compare(d.controller, ["119.2", "1083", "1503", "292.4"],
                      ["1", "265.8", "1.43e4", "5281", "0"], +1)
    assert beyond == set()


def test_occ_4_37_evvt_model():
    # (4.37), printed with u = -K e: K = (-164 s^3 - 3.9e4 s^2 - 2.9e5 s - 2.8e4)/
    # (s^4 + 298.8 s^3 + 1.8e4 s^2 + 3.27e5 s + 3.25e4); plant (4.35), Dp = [0 0 0 1]^T,
    # W = 2, V = 0.01, R = 1, ybar = 70.
    d = _design("4.37")
    assert d.converged and d.history.q[0, 0] == pytest.approx(1 / 70)
    beyond = _compare(d.controller, ["-164", "-3.9e4", "-2.9e5", "-2.8e4"],
                      ["1", "298.8", "1.8e4", "3.27e5", "3.25e4"], -1)
    # 1.8e4 is printed with two digits; the design gives 1.819e4 (1.05 %).
    assert beyond == {"den[2]"}


def test_occ_4_43_evvt_bench():
    # (4.43): K = (6.35e4 s^3 + 8.465e5 s^2 + 1e7 s + 6.7e7)/(s^4 + 147.6 s^3 + 6937 s^2
    # + 8.62e4 s + 8.17e4) rpm/°, from (4.41) in °/(1000 rpm) (x1000 unit change),
    # W = 1, V = 0.01, R = 1, ybar = 300. The printed constant 6.7e7 is a slip: the
    # design gives 6.667e6, i.e. the printed mantissa with exponent 6 (SPEC §4.1's
    # "~6.5e6" is the value at its rounded q* = 0.013, not at ybar = 300).
    d = _design("4.43")
    assert d.converged and d.history.q[0, 0] == pytest.approx(1 / 300)
    k = thesis_controller("4.43", accelerate=True)
    beyond = _compare(k, ["6.35e4", "8.465e5", "1e7", "6.7e6"],
                      ["1", "147.6", "6937", "8.62e4", "8.17e4"], +1)
    # 1e7 is printed with one digit; the design gives 1.011e7 (1.1 %).
    assert beyond == {"num[2]"}


def test_iterations_counts_match_spec():
    # SPEC §4.1: kappa = 1 from q = 1/ybar converges in 8-54 iterations.
    for eq in ("3.31", "3.33", "3.40", "4.37", "4.43"):
        assert 8 <= _design(eq).iterations <= 54, eq


# ---------------------------------------------------------------------------
# Fig. 3-20 / 3-23 on the linear closed loop (no simulator)
# ---------------------------------------------------------------------------


def _closed_loop_step(eq: str, t_end: float) -> tuple[float, np.ndarray]:
    G = thesis_plant("3.29")
    K = _design(eq).controller
    T = control.feedback(G * K, 1)
    t = np.linspace(0.0, t_end, 4001)
    y = np.squeeze(control.step_response(T, t).outputs)
    return float(np.real(control.dcgain(T))), y


def test_3_31_leaves_steady_state_error():
    dc, y = _closed_loop_step("3.31", 10.0)
    # DC loop gain K(0) G(0) = (2699/8580)(647.39/20.68) = 9.85 -> T(0) = 0.908.
    assert dc == pytest.approx(0.908, abs=0.002)
    assert 1 - y[-1] > 0.08


def test_3_32_series_integrator_overshoots():
    dc, y = _closed_loop_step("3.32", 10.0)
    assert dc == pytest.approx(1.0, abs=1e-9)
    overshoot = y.max() - 1.0
    assert overshoot > 0.4  # 55 % overshoot with oscillation (Fig. 3-20)
    assert abs(y[-1] - 1.0) < 1e-3


def test_3_33_removes_error_without_overshoot_of_pi():
    dc, y = _closed_loop_step("3.33", 40.0)
    assert dc == pytest.approx(1.0, abs=1e-9)
    assert abs(y[-1] - 1.0) < 1e-3
    # smaller overshoot than the PI (3.28) on the same model (Fig. 3-23)
    G = thesis_plant("3.29")
    T = control.feedback(G * thesis_baseline("3.28"), 1)
    t = np.linspace(0.0, 40.0, 4001)
    ypi = np.squeeze(control.step_response(T, t).outputs)
    assert y.max() - 1.0 < ypi.max() - 1.0
    _, y32 = _closed_loop_step("3.32", 10.0)
    assert y.max() < y32.max()


# ---------------------------------------------------------------------------
# Random stabilizable plants
# ---------------------------------------------------------------------------


def _random_case(rng: np.random.Generator):
    while True:
        n = int(rng.integers(2, 7))
        ny = int(rng.integers(1, 3))
        A = rng.normal(size=(n, n))
        A -= (np.max(np.linalg.eigvals(A).real) + rng.uniform(-1.0, 0.5)) * np.eye(n)
        B = rng.normal(size=(n, 1))
        Cy = rng.normal(size=(ny, n))
        M = Cy[:1] + 0.1 * rng.normal(size=(1, n))
        plant = control.ss(A, B, M, np.zeros((1, 1)))
        kw = {"W": 1.0, "V": 0.01, "R": 1.0, "Dp": rng.normal(size=(n, 2)), "Cy": Cy}
        q_ref = 10.0 ** rng.uniform(-1, 2, size=ny)
        try:
            ref = lqg(plant, Q=np.diag(q_ref), **kw)
        except ValueError:
            continue
        y_ref = np.diag(ref.Y)
        factors = np.ones(ny)
        if ny == 2:
            factors[1] = rng.choice([1.0, 3.0])
        return plant, kw, y_ref * factors


@pytest.mark.parametrize("seed", range(8))
def test_random_plants_kkt_and_cost(seed):
    rng = np.random.default_rng(1000 + seed)
    plant, kw, ybar = _random_case(rng)
    d = occ(plant, ybar=ybar, accelerate=True, **kw)
    assert d.converged
    y = np.diag(d.Y)
    q = d.q
    for i in range(len(ybar)):
        if d.active[i]:
            assert abs(y[i] / ybar[i] - 1) <= 1e-6
        else:
            assert y[i] <= ybar[i] * (1 + 1e-8)
            assert q[i] <= 1e-6 * q.max()  # inactive weight driven to ~0
    assert np.any(d.active)
    # No LQG with a scaled Q that also meets the bounds costs less.
    factors = [0.5, 0.9, 0.99, 1.01, 1.1, 2.0]
    grid = ([(f,) for f in factors] if len(ybar) == 1 else
            [(f, g) for f in factors for g in [0.0, *factors]])
    met = 0
    for s in grid:
        alt = lqg(plant, Q=np.diag(q * np.array(s)), **kw)
        if np.all(np.diag(alt.Y) <= ybar * (1 + 1e-9)):
            met += 1
            assert alt.cost >= d.cost * (1 - 1e-6), (s, alt.cost, d.cost)
    assert met > 0


# ---------------------------------------------------------------------------
# Infeasible bounds and named errors
# ---------------------------------------------------------------------------


def test_bound_below_kalman_limit_is_infeasible():
    G = thesis_plant("3.29")
    limit = (G.C @ lqg(G, Q=1.0, R=1.0, W=1.0, V=0.01).X @ G.C.T).item()
    with pytest.raises(OCCInfeasibleError, match="ybar") as info:
        occ(G, ybar=0.5 * limit, W=1, V=0.01, R=1)
    assert info.value.lower_bound[0] == pytest.approx(limit)


def test_unreachable_bound_above_kalman_limit_detected_within_max_iter():
    # Non-minimum-phase plant (s - 1)/((s + 1)(s + 2)): the infimum of Y over all
    # controllers is above the Kalman-filter error variance, so a bound in between
    # passes the pre-check and must be caught by the iteration.
    G = control.ss(control.tf([1.0, -1.0], [1.0, 3.0, 2.0]))
    G = control.ss(G.A, G.B, G.C, [[0.0]])
    kw = {"W": 1.0, "V": 0.01, "R": 1.0}
    limit = (G.C @ lqg(G, Q=1.0, **kw).X @ G.C.T).item()
    y_big_q = lqg(G, Q=1e8, **kw).Y[0, 0]
    assert y_big_q > 1.5 * limit  # the gap exists
    ybar = 0.5 * (limit + y_big_q) / 1.2
    ybar = max(ybar, 1.05 * limit)
    assert limit < ybar < y_big_q
    with pytest.raises(OCCInfeasibleError, match="infeasible") as info:
        occ(G, ybar=ybar, max_iter=500, **kw)
    assert len(info.value.history.q) <= 500
    assert np.all(np.diff(info.value.history.q[:, 0]) > 0)  # q driven up


def test_not_stabilizable_and_not_detectable():
    A = np.diag([1.0, -1.0])
    with pytest.raises(NotStabilizableError, match="stabilizable"):
        occ(control.ss(A, [[0.0], [1.0]], [[1.0, 1.0]], [[0.0]]), ybar=1, W=1, V=1, R=1)
    with pytest.raises(NotDetectableError, match="detectable"):
        occ(control.ss(A, [[1.0], [1.0]], [[0.0, 1.0]], [[0.0]]), ybar=1, W=1, V=1, R=1)


def test_not_converged_is_an_error_unless_asked():
    G = thesis_plant("3.29")
    with pytest.raises(OCCNotConvergedError, match="max_iter"):
        occ(G, ybar=50, W=1, V=0.01, R=1, max_iter=3)
    d = occ(G, ybar=50, W=1, V=0.01, R=1, max_iter=3, strict=False)
    assert not d.converged and d.iterations == 3


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"ybar": -1.0}, "ybar"),
    ({"ybar": [1.0, 2.0]}, "ybar"),
    ({"ybar": 50.0, "kappa": 0.0}, "kappa"),
    ({"ybar": 50.0, "tol": 2.0}, "tol"),
    ({"ybar": 50.0, "max_iter": 0}, "max_iter"),
    ({"ybar": 50.0, "integrator": "double"}, "integrator"),
    ({"ybar": 50.0, "R": -1.0}, "R must be positive definite"),
    ({"ybar": 50.0, "V": 0.0}, "V must be positive definite"),
    ({"ybar": 50.0, "Dp": np.ones((3, 1))}, "Dp"),
])
def test_bad_arguments_name_the_argument(kwargs, match):
    base = {"W": 1.0, "V": 0.01, "R": 1.0}
    base.update(kwargs)
    with pytest.raises(ValueError, match=match):
        occ(thesis_plant("3.29"), **base)


def test_feedthrough_rejected_and_type_checked():
    G = control.ss(control.tf([0.0003, -0.06, 647.2], [1.0, 7.615, 20.67]))
    with pytest.raises(ValueError, match="D must be zero"):
        occ(G, ybar=50, W=1, V=0.01, R=1)
    with pytest.raises(TypeError, match="plant"):
        occ("G", ybar=50, W=1, V=0.01, R=1)  # type: ignore[arg-type]


def test_transfer_function_plant_accepted():
    # (3.27) without its negligible s^2 term (the thesis's D ~ 0): same design as (3.29)
    # up to the thesis's rounding of the realization (coefficients differ by < 0.1 %).
    G = control.tf([-0.06, 647.2], [1.0, 7.615, 20.67])
    d = occ(G, ybar=50, W=1, V=0.01, R=1, integrator="multi-input")
    assert d.converged and d.controller.nstates == 4
    assert d.Y[0, 0] == pytest.approx(50.0, rel=1e-6)


def test_discrete_multi_input_design_has_integrator():
    # Discrete OCC (DARE) with the accumulator 1/(z - 1): loop DC gain infinite.
    Gd = control.sample_system(thesis_plant("3.29"), 0.005, method="zoh")
    Gd = control.ss(Gd.A, Gd.B, Gd.C, [[0.0]], 0.005)
    d = occ(Gd, ybar=2.0, W=1.0, V=0.01, R=np.diag([1.0, 20.0]), integrator="multi-input")
    assert d.converged and abs(d.Y[0, 0] / 2.0 - 1) <= 1e-6
    T = control.feedback(Gd * d.controller, 1)
    assert np.all(np.abs(T.poles()) < 1)
    assert float(np.real(control.dcgain(T))) == pytest.approx(1.0, abs=1e-9)


@pytest.mark.parametrize("seed", range(4))
def test_plain_iteration_never_returns_a_wrong_design(seed):
    # kappa = 1 (the thesis's update) is slow on coupled or flat problems: within a
    # small budget it either converges to the accelerated solution or says it did not.
    rng = np.random.default_rng(1000 + seed)
    plant, kw, ybar = _random_case(rng)
    ref = occ(plant, ybar=ybar, accelerate=True, **kw)
    try:
        d = occ(plant, ybar=ybar, max_iter=100, **kw)
    except OCCNotConvergedError as exc:
        assert len(exc.history.q) == 100
        return
    assert d.cost == pytest.approx(ref.cost, rel=1e-6)


def test_accelerated_iteration_reaches_the_thesis_designs():
    for eq in ("3.31", "3.33", "3.40", "4.37", "4.43"):
        fast = thesis_occ(eq, accelerate=True)
        assert fast.iterations < _design(eq).iterations or fast.iterations <= 8
        assert fast.q[0] == pytest.approx(_design(eq).q[0], rel=1e-6)


def test_infeasible_reported_by_probe_at_max_iter():
    # With the divergence guard disabled, the end-of-run probe (1e6 x the weight still
    # misses the bound) must report infeasibility rather than non-convergence.
    G = control.ss(control.tf([1.0, -1.0], [1.0, 3.0, 2.0]))
    G = control.ss(G.A, G.B, G.C, [[0.0]])
    kw = {"W": 1.0, "V": 0.01, "R": 1.0}
    with pytest.raises(OCCInfeasibleError, match="even 1e6 times"):
        occ(G, ybar=0.15, max_iter=20, q_max_ratio=1e300, **kw)

"""Tests of the LTI plant wrapper, the HIL plant (3.25) and the plant registry."""

from __future__ import annotations

import itertools

import control as ct
import numpy as np
import pytest

from vvtlab.plants import (
    HILPlant,
    LinearPlant,
    Plant,
    hil_reference_model,
    make_plant,
    plant_names,
    register_plant,
)

RNG = np.random.default_rng(0)


def _run_splits(p: LinearPlant, u: float, bounds: np.ndarray) -> float:
    p.reset(rng=RNG, rpm=1500.0)
    for a, b in itertools.pairwise(bounds):
        p.advance(np.array([u]), float(a), float(b), 1500.0)
    return float(p.phase()[0])


def test_linear_plant_exact_over_arbitrary_intervals() -> None:
    tau1, tau2 = 0.3, 0.05
    G = ct.tf([1.0], [tau1 * tau2, tau1 + tau2, 1.0])       # 1/((0.3s+1)(0.05s+1))
    p = LinearPlant(G)
    assert isinstance(p, Plant)
    rng = np.random.default_rng(1)
    bounds = np.concatenate([[0.0], np.sort(rng.uniform(0, 0.7, 57)), [0.7]])
    y = _run_splits(p, 2.0, bounds)
    t = 0.7
    # analytic unit-step response of two real poles, times 2
    exact = 2 * (1 - (tau1 * np.exp(-t / tau1) - tau2 * np.exp(-t / tau2)) / (tau1 - tau2))
    assert y == pytest.approx(exact, abs=1e-12)
    assert _run_splits(p, 2.0, np.array([0.0, 0.7])) == pytest.approx(exact, abs=1e-12)
    # numpy path (phase limits turn off the float path) gives the same numbers
    q = LinearPlant(G, phase_limits=(-1e9, 1e9))
    assert _run_splits(q, 2.0, bounds) == pytest.approx(y, abs=1e-13)


def test_discrete_plant_updates_at_its_own_sample_times() -> None:
    Gd = ct.ss(ct.tf([0.5], [1.0, -0.5], 0.005))
    p = LinearPlant(Gd)
    p.reset(rng=RNG, rpm=1500.0)
    # 1.2 steps in three pieces: only one update, with the command held at t=0
    p.advance(np.array([1.0]), 0.0, 0.002, 1500.0)
    p.advance(np.array([9.0]), 0.002, 0.005, 1500.0)   # not sampled (mid-step)
    assert p.phase()[0] == pytest.approx(0.5)          # x1 = 0.5 * 1
    p.advance(np.array([2.0]), 0.005, 0.006, 1500.0)
    assert p.phase()[0] == pytest.approx(0.5)
    p.advance(np.array([5.0]), 0.006, 0.010, 1500.0)
    assert p.phase()[0] == pytest.approx(0.5 * 0.5 + 0.5 * 2.0)
    q = LinearPlant(Gd, phase_limits=(-1e9, 1e9))      # numpy path, same semantics
    q.reset(rng=RNG, rpm=1500.0)
    for a, b, u in ((0, 0.002, 1.0), (0.002, 0.005, 9.0), (0.005, 0.006, 2.0),
                    (0.006, 0.01, 5.0)):
        q.advance(np.array([u]), a, b, 1500.0)
    assert q.phase()[0] == pytest.approx(p.phase()[0], abs=1e-15)


def test_linear_plant_initial_phase_and_limits() -> None:
    G = ct.tf([45.0], [0.1, 1.0])
    p = LinearPlant(G, input_limits=(0.0, 5.0), phase_limits=(-30.0, 30.0))
    p.reset(rng=RNG, rpm=1500.0, phase=np.array([-20.0]))
    assert p.phase()[0] == pytest.approx(-20.0)
    p.advance(np.array([-20.0 / 45.0]), 0.0, 1.0, 1500.0)  # equilibrium input: stays
    assert p.phase()[0] == pytest.approx(-20.0)
    p.advance(np.array([5.0]), 1.0, 5.0, 1500.0)
    assert p.phase()[0] == 30.0                             # clipped at the stop
    np.testing.assert_array_equal(p.input_limits[1], [5.0])
    # an integrating actuator rests at any phase with zero command
    integ = LinearPlant(ct.tf([1.0], [1.0, 0.0]))
    integ.reset(rng=RNG, rpm=1.0, phase=np.array([7.0]))
    assert integ.phase()[0] == pytest.approx(7.0)
    with pytest.raises(ValueError, match="no unique equilibrium"):      # DC gain 0
        LinearPlant(ct.tf([1.0, 0.0], [1.0, 1.0])).reset(rng=RNG, rpm=1.0,
                                                          phase=np.array([1.0]))
    with pytest.raises(TypeError, match="StateSpace"):
        LinearPlant("G")
    with pytest.raises(ValueError, match="input_limits"):
        LinearPlant(G, input_limits=(5.0, 0.0))
    with pytest.raises(ValueError, match="unspecified"):
        LinearPlant(ct.tf([1.0], [1.0, 0.5], True))


def test_hil_reference_model_3_25() -> None:
    G = hil_reference_model()
    # (3.25): DC gain -0.01348 * (-2000) / 26.96 = 1; pole -26.96; RHP zero +2000
    assert float(np.real(G.dcgain())) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(G.poles(), [-26.96])
    np.testing.assert_allclose(G.zeros(), [2000.0])
    p = HILPlant()
    p.reset(rng=RNG, rpm=1000.0)
    p.advance(np.array([1.0]), 0.0, 0.0, 1000.0)
    assert p.phase()[0] == pytest.approx(-0.01348)     # direct feedthrough right away
    p.advance(np.array([1.0]), 0.0, 2.0, 1000.0)
    assert p.phase()[0] == pytest.approx(1.0, abs=1e-12)


def test_registry() -> None:
    assert "hil" in plant_names()
    assert isinstance(make_plant("HIL", rpm=1500.0), HILPlant)
    with pytest.raises(ValueError, match=r"unknown plant 'nope'; known plants: .*hil"):
        make_plant("nope")
    with pytest.raises(ValueError, match="does not take oil_psi"):
        make_plant("hil", oil_psi=60.0)
    assert isinstance(make_plant("hil", oil_psi=None), HILPlant)   # None is dropped
    with pytest.raises(ValueError, match="already registered"):
        register_plant("hil", lambda: None)
    with pytest.raises(TypeError, match="callable"):
        register_plant("x-plant", 3)  # type: ignore[arg-type]

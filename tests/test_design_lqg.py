"""LQG / H2: Riccati-based covariances against the full closed-loop Lyapunov solve,
optimality against perturbed gains, continuous and discrete."""

from __future__ import annotations

import control
import numpy as np
import pytest
import scipy.linalg as sla

from vvtlab.design import (
    RiccatiError,
    closed_loop_covariance,
    lqg,
    thesis_plant,
)


def _random_plant(rng: np.random.Generator, n: int, discrete: bool) -> control.StateSpace:
    A = rng.normal(size=(n, n))
    if discrete:
        A *= 1.1 / max(np.abs(np.linalg.eigvals(A)))  # some modes unstable
        return control.ss(A, rng.normal(size=(n, 2)), rng.normal(size=(1, n)),
                          np.zeros((1, 2)), 0.005)
    A -= (np.max(np.linalg.eigvals(A).real) - 0.3) * np.eye(n)  # one unstable mode
    return control.ss(A, rng.normal(size=(n, 2)), rng.normal(size=(1, n)), np.zeros((1, 2)))


@pytest.mark.parametrize("discrete", [False, True])
@pytest.mark.parametrize("seed", range(3))
def test_riccati_covariances_match_full_lyapunov(discrete, seed):
    rng = np.random.default_rng(seed)
    n = 3 + seed
    G = _random_plant(rng, n, discrete)
    Cy = rng.normal(size=(2, n))
    Dp = rng.normal(size=(n, 2))
    d = lqg(G, Q=np.diag([1.0, 3.0]), R=np.diag([1.0, 2.0]), W=np.diag([1.0, 0.5]), V=0.1,
            Dp=Dp, Cy=Cy)
    A, B, M = (np.asarray(x) for x in (G.A, G.B, G.C))
    AG = A + B @ d.G
    if discrete:
        # predictor form: Xhat = (A+BG) Xhat (A+BG)^T + F (M X M^T + V) F^T
        Xh = sla.solve_discrete_lyapunov(AG, d.F @ (M @ d.X @ M.T + d.V) @ d.F.T)
    else:
        Xh = sla.solve_continuous_lyapunov(AG, -d.F @ d.V @ d.F.T)
    Y_formula = Cy @ (d.X + Xh) @ Cy.T
    U_formula = d.G @ Xh @ d.G.T
    scale = np.abs(d.Y).max()
    np.testing.assert_allclose(d.Y, Y_formula, rtol=1e-8, atol=1e-10 * scale)
    np.testing.assert_allclose(d.U, U_formula, rtol=1e-8, atol=1e-10 * np.abs(d.U).max())
    np.testing.assert_allclose(d.Xhat, Xh, rtol=1e-7, atol=1e-10 * np.abs(Xh).max())
    # the controller object realizes (3.14) in the e -> u convention
    np.testing.assert_array_equal(np.asarray(d.controller.B), -d.F)
    assert d.controller.dt == (0.005 if discrete else 0)


@pytest.mark.parametrize("discrete", [False, True])
def test_lqg_is_optimal_against_perturbed_gains(discrete):
    # J = trace(Cy^T Q Cy Xp) + trace(R U) is minimal at the LQG gains: any
    # perturbation of F or G (keeping the loop stable) costs more.
    rng = np.random.default_rng(7)
    G = _random_plant(rng, 4, discrete)
    A, B, M = (np.asarray(x) for x in (G.A, G.B, G.C))
    Q, R, W, V = 2.0, np.eye(2), 1.0, 0.05
    d = lqg(G, Q=Q, R=R, W=W, V=V)

    def cost(F, Gk):
        Ac = A + B @ Gk - F @ M
        P = closed_loop_covariance(A, B, d.Dp, M, Ac, F, Gk, d.W, d.V, discrete=discrete)
        n = A.shape[0]
        return float(np.trace(d.Cy.T @ d.Q @ d.Cy @ P[:n, :n]) +
                     np.trace(d.R @ Gk @ P[n:, n:] @ Gk.T))

    j0 = cost(d.F, d.G)
    for _ in range(20):
        dF = 1e-3 * rng.normal(size=d.F.shape) * np.abs(d.F).max()
        dG = 1e-3 * rng.normal(size=d.G.shape) * np.abs(d.G).max()
        assert cost(d.F + dF, d.G + dG) > j0 * (1 - 1e-12)


def test_continuous_design_matches_spec_formulas_on_thesis_plant():
    # SPEC §4.1: F = X M^T V^-1, G = -R^-1 B^T K; Ac = A + BG - FM.
    G = thesis_plant("3.29")
    d = lqg(G, Q=0.2103, R=1.0, W=1.0, V=0.01)
    A, B, C = (np.asarray(x) for x in (G.A, G.B, G.C))
    np.testing.assert_allclose(d.F, d.X @ C.T / 0.01, rtol=1e-12)
    np.testing.assert_allclose(d.G, -B.T @ d.K_riccati, rtol=1e-12)
    np.testing.assert_allclose(d.Ac, A + B @ d.G - d.F @ C, rtol=1e-12)
    res = d.K_riccati @ A + A.T @ d.K_riccati - d.K_riccati @ B @ B.T @ d.K_riccati \
        + 0.2103 * C.T @ C
    assert np.abs(res).max() <= 1e-8 * np.abs(C.T @ C).max()
    assert d.cost == pytest.approx(float(np.trace(d.U)))


def test_unweighted_marginal_mode_is_a_riccati_error():
    # integrator invisible to Cy (Q weights only the stable state) and unexcited by Dp
    A = np.array([[0.0, 0.0], [0.0, -1.0]])
    G = control.ss(A, [[1.0], [1.0]], [[1.0, 1.0]], [[0.0]])
    with pytest.raises(RiccatiError, match="Riccati"):
        lqg(G, Q=1.0, R=1.0, W=1.0, V=0.01, Cy=[[0.0, 1.0]])
    with pytest.raises(RiccatiError, match="Riccati"):
        lqg(G, Q=1.0, R=1.0, W=1.0, V=0.01, Dp=[[0.0], [1.0]])


def test_weights_validated():
    G = thesis_plant("3.29")
    with pytest.raises(ValueError, match="Q must be positive semidefinite"):
        lqg(G, Q=-1.0, R=1.0, W=1.0, V=0.01)
    with pytest.raises(ValueError, match="R"):
        lqg(G, Q=1.0, R=[[1.0, 2.0], [0.0, 1.0]], W=1.0, V=0.01)
    with pytest.raises(ValueError, match="Cy"):
        lqg(G, Q=1.0, R=1.0, W=1.0, V=0.01, Cy=[[1.0, 2.0, 3.0]])

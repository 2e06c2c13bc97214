"""The validation's nonlinearity test (``RecordValidation.nonlinear_*``, issue 22 evidence).

A linear model of a nonlinear plant fitted the record's best linear approximation and
its validation passed: the FIR share (a linear map from the input to the residual) is
blind to a residual that is the input's square.  A square law on the output
(``x + 0.3 x^2``: fit 78 %) and a saturation (``clip(x, -0.5, 0.5)``: fit 67 %) were
both "trusted".  Now Hermite terms of the model output and of the input (through the
model) are tested against the residual in a nested least squares; above the 5 % bound
of the linear test the verdict says the plant is nonlinear over the record.

The plants and noise levels below were not the ones the terms were chosen on (those
were seed 5, one second-order plant): seeds 41-44 and random fourth-order plants.
"""

from __future__ import annotations

import warnings

import control
import numpy as np
import pytest
import scipy.signal as sig

from _daisy import identification_part
from vvtlab.identification import identify

G2 = control.ss(control.tf([0.0, 0.2, 0.1], [1.0, -1.2, 0.5], 1.0))  # poles 0.6 +- 0.37j


def _run(u: np.ndarray, y: np.ndarray, order: int):  # type: ignore[no-untyped-def]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return identify(u, y, dt=1.0, q=30, order=order, method="general")


def _out(g: control.StateSpace, u: np.ndarray) -> np.ndarray:
    return np.asarray(control.forced_response(g, U=u).outputs)


def _nl_reasons(res) -> list[str]:  # type: ignore[no-untyped-def]
    return [r for r in res.trust.reasons if "follows the input nonlinearly" in r]


@pytest.mark.parametrize("seed", [41, 42])
@pytest.mark.parametrize("binary", [False, True])
def test_linear_plants_show_no_nonlinear_part(seed: int, binary: bool) -> None:
    """Linear plants, Gaussian or binary input, 2 % and 30 % noise, the right and an
    under-fitted order: the nonlinear share stays at 0.1 % of the output variance or
    less (measured at most 0.01 % on the terms' own cases), never a reason."""
    rng = np.random.default_rng(seed)
    N = 2000
    for g in (G2, _random_plant(rng)):
        u = rng.standard_normal(N)
        u = np.sign(u) if binary else sig.lfilter([1.0], [1.0, -0.5], u)
        x = _out(g, u)
        for noise in (0.02, 0.3):
            y = x + noise * np.std(x) * rng.standard_normal(N)
            for order in (g.nstates, 1):
                res = _run(u, y, order)
                v = res.validation
                assert v is not None
                assert v.nonlinear_share < 1e-3, (g.nstates, noise, order, v.nonlinear_share)
                assert not _nl_reasons(res)


def _random_plant(rng: np.random.Generator) -> control.StateSpace:
    A = rng.standard_normal((4, 4))
    A *= rng.uniform(0.5, 0.9) / np.max(np.abs(np.linalg.eigvals(A)))
    return control.ss(A, rng.standard_normal((4, 1)), rng.standard_normal((1, 4)),
                      np.zeros((1, 1)), 1.0)


@pytest.mark.parametrize("seed", [43, 44])
def test_a_saturation_and_a_square_law_input_are_found(seed: int) -> None:
    """A saturation at about one standard deviation of the output and a square law
    before the dynamics: the nonlinear part is most of the residual and above 5 % of the
    output variance, the F-test is significant, and the verdict says so."""
    rng = np.random.default_rng(seed)
    N = 2000
    u = rng.standard_normal(N)
    x = _out(G2, u)
    cases = {"saturation": np.clip(x, -0.9 * np.std(x), 0.9 * np.std(x)),
             "square-law input": _out(G2, u + 0.3 * u ** 2)}
    for name, y0 in cases.items():
        res = _run(u, y0 + 0.02 * rng.standard_normal(N), 2)
        v = res.validation
        assert v is not None
        assert v.passed, name  # the linear test alone still passes: it cannot see this
        assert v.nonlinear_share > 0.05 and v.nonlinear_pvalue < 0.01, (name, v)
        assert v.nonlinear_of_residual > 0.5, name
        assert _nl_reasons(res) and not res.trust.trusted, name


def test_a_square_law_on_the_output_is_reported_below_the_bound() -> None:
    """``x + 0.1 x^2``: fit about 92 %, the nonlinear part nearly all of the residual
    but under 1 % of the output variance: reported as significant in the checks, not a
    reason (the same 5 % bound as the linear input-driven error)."""
    rng = np.random.default_rng(45)
    N = 2000
    u = rng.standard_normal(N)
    x = _out(G2, u)
    res = _run(u, x + 0.1 * x ** 2 + 0.02 * rng.standard_normal(N), 2)
    v = res.validation
    assert v is not None
    assert v.nonlinear_pvalue < 0.01 and v.nonlinear_of_residual > 0.5
    assert v.nonlinear_share < 0.05
    assert any("nonlinear part of the residual" in c and "significant" in c
               for c in res.trust.checks)
    assert not _nl_reasons(res)


def test_a_static_input_nonlinearity_on_a_binary_input_is_invisible() -> None:
    """A PRBS takes two values, so any static map of it is affine: ``u + 0.3 u^2`` on a
    +-1 input is ``u + 0.3``, a linear plant with an offset.  The test must not (and
    cannot) see it."""
    rng = np.random.default_rng(46)
    N = 2000
    u = np.sign(rng.standard_normal(N))
    y = _out(G2, u + 0.3 * u ** 2) + 0.02 * rng.standard_normal(N)
    v = _run(u, y, 2).validation
    assert v is not None and v.nonlinear_share < 1e-3


def test_the_heat_exchanger_record_shows_its_nonlinear_part() -> None:
    """DaISy 97-002 (a steam heat exchanger; its DaISy reference is a nonlinear
    identification study, Bittanti and Piroddi 1997): at orders 2-8 about 60 % of the
    linear model's residual follows the input nonlinearly (2.5 % of the output
    variance, under the bound: reported, not a reason)."""
    u, y = identification_part("exchanger")
    for order in (2, 8):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            res = identify(u, y, dt=1.0, q=40, order=order, method="general")
        v = res.validation
        assert v is not None
        assert v.nonlinear_pvalue < 1e-6 and v.nonlinear_of_residual > 0.4
        assert 0.01 < v.nonlinear_share < 0.05


def test_the_projection_equals_two_nested_least_squares() -> None:
    """``nonlinear_test`` projects the added terms off one QR of the base; the reference is
    the textbook form, two dense least squares (base, base + terms) and the F statistic
    from their residual energies, written out here independently.  Full-rank terms: the
    share and the residual fraction agree to 1e-9 relative, the p-values to 1e-6."""
    import scipy.stats

    from vvtlab.identification._evidence import NL_FIR, hermite_terms, nonlinear_test

    rng = np.random.default_rng(47)
    for K, a in ((600, 0.3), (2400, 0.05)):
        u = rng.standard_normal((K, 1))
        m = np.convolve(u[:, 0], 0.8 ** np.arange(20))[:K]
        e = a * (m ** 2 - np.mean(m ** 2)) + 0.1 * rng.standard_normal(K)
        drv = np.column_stack([np.convolve(h, 0.8 ** np.arange(20))[:K]
                               for h in hermite_terms(u[:, 0])])
        total = float(np.sum((m - m.mean()) ** 2))
        got = nonlinear_test(e, m, drv, total, inputs=u)

        def lag(b: np.ndarray, L: int = 3) -> list[np.ndarray]:
            return [np.r_[np.zeros(k), b[:b.size - k]] for k in range(L)]

        mc = m - m.mean()
        h2, h3 = hermite_terms(mc)
        base = [np.ones(K), *lag(mc / np.std(mc)),
                *lag(u[:, 0] - u[:, 0].mean(), min(NL_FIR, K // 20))]
        extra = lag(h2) + lag(h3)
        for j in range(2):
            c = drv[:, j] - drv[:, j].mean()
            extra += lag(c / np.std(c))
        Bm, Fm = np.column_stack(base), np.column_stack(base + extra)
        rb = e - Bm @ np.linalg.lstsq(Bm, e, rcond=None)[0]
        rf = e - Fm @ np.linalg.lstsq(Fm, e, rcond=None)[0]
        sb, sf, q = rb @ rb, rf @ rf, len(extra)
        stat = ((sb - sf) / q) / (sf / (K - Fm.shape[1]))
        want = ((sb - sf - q / K * sb) / total, scipy.stats.f.sf(stat, q, K - Fm.shape[1]),
                (sb - sf) / sb)
        np.testing.assert_allclose([got[0], got[2]], [want[0], want[2]], rtol=1e-9)
        np.testing.assert_allclose(got[1], want[1], rtol=1e-6, atol=1e-300)

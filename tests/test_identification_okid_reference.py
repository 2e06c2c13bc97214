"""markov_general against a textbook OKID / FIR least squares written out here.

Reference: the observer/Kalman filter identification (OKID) of Juang, Phan, Horta and
Longman (1993), as in J.-N. Juang, *Applied System Identification* (Prentice Hall,
1994), ch. 6: the regressor row at sample ``k`` is ``[u(k), v(k-1), ..., v(k-l)]`` with
``v = [u; y]``, plain ``numpy.linalg.lstsq`` gives the observer Markov parameters
``Ybar_i = [Ybar_i^(1), Ybar_i^(2)]`` (the coefficients of ``u(k-i)`` and ``y(k-i)``),
and the system Markov parameters follow as ``Y_0 = D``,
``Y_k = Ybar_k^(1) + sum_{i=1}^{min(k, l)} Ybar_i^(2) Y_{k-i}`` (``Ybar_k^(1) = 0`` past
``l``).  Juang writes the coefficient of ``y(k-i)`` as ``-Ybar_i^(2)`` and the recovery
with a minus sign; here the regression coefficient itself is used, hence the plus.
The slow-output path is the FIR least squares ``y(k_j) = sum_{tau<l} M_tau u(k_j - tau)``
on the slow samples.  Both references build the regressor row by row in Python, in
Juang's interleaved column order (vvtlab groups by signal), and solve the normal
least-squares problem directly, so they share no code path with vvtlab's.

Tolerance: 1e-10 of the largest Markov parameter.  The data are built so that the
regressor's condition number (vvtlab's note, checked below) is under 1e3; two backward
stable least-squares solvers then agree to ``eps (kappa + kappa^2 rho)`` (rho, the
residual-to-fit ratio, is about the 5 % output noise): ``2.2e-16 (1e3 + 5e4) ~ 1e-11``,
and the recursion through a stable observer (gain well under 10 here) keeps that below
1e-10.  Any change to the estimator itself (a lag, the offset, the recursion) moves the
Markov parameters by a sizeable fraction of their scale.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from vvtlab.identification import _markov_ls, markov_general

TOL = 1e-10  # relative to max |M| (module docstring)
COND_MAX = 1e3  # the bound the tolerance is derived for


def _plant_data(rng: np.random.Generator, N: int, m: int, p: int
                ) -> tuple[np.ndarray, np.ndarray]:
    """A stable order-4 plant, coloured input, 5 % output noise and an output offset."""
    n = 4
    A = np.diag([0.8, -0.5, 0.6, 0.3]) + 0.1 * rng.standard_normal((n, n))
    A *= 0.85 / max(1.0, float(np.max(np.abs(np.linalg.eigvals(A)))))
    B = rng.standard_normal((n, m))
    C = rng.standard_normal((p, n))
    D = 0.5 * rng.standard_normal((p, m))
    w = rng.standard_normal((N, m))
    u = np.empty((N, m))
    u[0] = w[0]
    for k in range(1, N):
        u[k] = 0.5 * u[k - 1] + w[k]
    x = np.zeros(n)
    y = np.empty((N, p))
    for k in range(N):
        y[k] = C @ x + D @ u[k]
        x = A @ x + B @ u[k]
    y += 0.05 * np.std(y, axis=0) * rng.standard_normal((N, p)) + 1.5
    return u, y


def _okid_reference(u: np.ndarray, y: np.ndarray, L: int, lo: int, *, offset: bool,
                    feedthrough: bool) -> np.ndarray:
    """Juang's OKID, row by row (module docstring)."""
    N, m = u.shape
    p = y.shape[1]
    rows, rhs = [], []
    for k in range(lo, N):
        v = [u[k]] if feedthrough else []
        for i in range(1, lo + 1):
            v += [u[k - i], y[k - i]]
        if offset:
            v.append(np.ones(1))
        rows.append(np.concatenate(v))
        rhs.append(y[k])
    theta = np.linalg.lstsq(np.array(rows), np.array(rhs), rcond=None)[0].T
    pos = m if feedthrough else 0
    D = theta[:, :m] if feedthrough else np.zeros((p, m))
    yb1, yb2 = [], []
    for _ in range(lo):
        yb1.append(theta[:, pos:pos + m])
        yb2.append(theta[:, pos + m:pos + m + p])
        pos += m + p
    M = [D]
    for k in range(1, L):
        acc = yb1[k - 1].copy() if k <= lo else np.zeros((p, m))
        for i in range(1, min(k, lo) + 1):
            acc = acc + yb2[i - 1] @ M[k - i]
        M.append(acc)
    return np.array(M)


def _fir_reference(u: np.ndarray, ys: np.ndarray, ticks: np.ndarray, L: int, lo: int, *,
                   offset: bool, feedthrough: bool) -> np.ndarray:
    """FIR least squares on the slow samples at ticks >= lo - 1, row by row."""
    m, p = u.shape[1], ys.shape[1]
    j0 = 0 if feedthrough else 1
    rows, rhs = [], []
    for j, k in enumerate(ticks):
        if k < lo - 1:
            continue
        row = [u[k - i] for i in range(j0, lo)] + ([np.ones(1)] if offset else [])
        rows.append(np.concatenate(row))
        rhs.append(ys[j])
    theta = np.linalg.lstsq(np.array(rows), np.array(rhs), rcond=None)[0].T
    M = np.zeros((max(L, lo), p, m))
    for idx, i in enumerate(range(j0, lo)):
        M[i] = theta[:, idx * m:(idx + 1) * m]
    return M[:L]


def _cond(notes: tuple[str, ...]) -> float:
    hit = re.search(r"condition number ([0-9.e+]+)", " ".join(notes))
    assert hit is not None, notes
    return float(hit.group(1))


def _check(est_markov: np.ndarray, ref: np.ndarray) -> None:
    assert est_markov.shape == ref.shape
    scale = float(np.max(np.abs(ref)))
    assert scale > 0.1  # a real signal, not a vanishing one compared at an absolute floor
    assert float(np.max(np.abs(est_markov - ref))) <= TOL * scale


CASES = [  # (m, p, offset, feedthrough)
    (1, 1, True, True),
    (1, 1, False, False),
    (2, 2, True, True),
    (2, 2, False, True),
    (2, 2, True, False),
]


@pytest.mark.parametrize(("m", "p", "offset", "feedthrough"), CASES)
def test_fast_output_equals_textbook_okid(m: int, p: int, offset: bool,
                                          feedthrough: bool) -> None:
    rng = np.random.default_rng(2210 + 10 * m + p)
    u, y = _plant_data(rng, 1200, m, p)
    if not offset:
        y -= y.mean(axis=0)
    lo, L = 8, 120  # L past lo: the recursion's pure-feedback tail is compared too
    est = markov_general(u, y, L, arx_order=lo, offset=offset, feedthrough=feedthrough)
    assert _cond(est.notes) < COND_MAX
    _check(est.markov, _okid_reference(u, y, L, lo, offset=offset, feedthrough=feedthrough))


@pytest.mark.parametrize(("m", "p", "offset", "feedthrough"), CASES)
def test_event_sampled_output_equals_fir_least_squares(m: int, p: int, offset: bool,
                                                       feedthrough: bool) -> None:
    rng = np.random.default_rng(2230 + 10 * m + p)
    u, y = _plant_data(rng, 3000, m, p)
    ticks = np.sort(rng.choice(np.arange(3000), 900, replace=False))  # irregular events
    lo = 15
    for L in (25, 10):  # longer than the FIR (zero-padded) and shorter (truncated)
        est = markov_general(u, y[ticks], L, arx_order=lo, offset=offset,
                             feedthrough=feedthrough, output_ticks=ticks)
        assert _cond(est.notes) < COND_MAX
        _check(est.markov, _fir_reference(u, y[ticks], ticks, L, lo, offset=offset,
                                          feedthrough=feedthrough))


def test_row_blocks_give_the_dense_answer(monkeypatch: pytest.MonkeyPatch) -> None:
    # the block-by-block (TSQR) path long records take, forced here with 97-row blocks
    # (uneven, last one partial) on a short record, against the same references
    rng = np.random.default_rng(2250)
    u, y = _plant_data(rng, 1500, 2, 2)
    ticks = np.sort(rng.choice(np.arange(1500), 700, replace=False))
    monkeypatch.setattr(_markov_ls, "CHUNK_ROWS", 97)
    est = markov_general(u, y, 60, arx_order=6)
    _check(est.markov, _okid_reference(u, y, 60, 6, offset=True, feedthrough=True))
    est = markov_general(u, y[ticks], 12, arx_order=12, output_ticks=ticks)
    _check(est.markov, _fir_reference(u, y[ticks], ticks, 12, 12, offset=True,
                                      feedthrough=True))


def test_noise_free_data_give_the_true_markov_parameters() -> None:
    # invariant (Juang 1994, ch. 6): with l p >= n the ARX model is exact on noise-free
    # data, so the Markov parameters are D, CB, CAB, ... of the plant itself.  SISO with
    # l = n the ARX coefficients are unique (condition number < 1e4 checked); the 2x2
    # case (l p = 4 > n = 3) is rank deficient, and any exact ARX solution, the
    # minimum-norm one included, has the plant's impulse response.  1e-8 of the scale
    # covers the least squares' rounding at these condition numbers.
    rng = np.random.default_rng(2260)
    for m, p in ((1, 1), (2, 2)):
        n = 3
        A = np.array([[0.7, 0.2, 0.0], [-0.2, 0.7, 0.1], [0.0, 0.0, -0.4]])
        B = rng.standard_normal((n, m))
        C = rng.standard_normal((p, n))
        D = rng.standard_normal((p, m))
        u = rng.standard_normal((600, m))
        x = np.zeros(n)
        y = np.empty((600, p))
        for k in range(600):
            y[k] = C @ x + D @ u[k]
            x = A @ x + B @ u[k]
        est = markov_general(u, y + 0.7, 40, arx_order=3 if p == 1 else 2)
        assert p > 1 or _cond(est.notes) < 1e4
        true = np.array([D] + [C @ np.linalg.matrix_power(A, k - 1) @ B
                               for k in range(1, 40)])
        assert np.max(np.abs(est.markov - true)) <= 1e-8 * np.max(np.abs(true))

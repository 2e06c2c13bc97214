"""The validation's input-driven error share (``_fir_share``, issue 21) solved by the
normal equations with a cached Gram (issue 26) is the FIR least-squares estimator of
``markov_general(..., output_ticks=...)`` (a QR of the dense regressor).

Reference: the share computed from that QR path (vvtlab's own multi-rate FIR least
squares, :func:`vvtlab.identification.markov_general`), the model output rebuilt by
``scipy.signal.lfilter`` as the previous implementation did.  Tolerance 1e-9 relative:
for a full-rank regressor both solve the same normal equations; the normal equations
add ``cond(Phi)^2 eps`` relative rounding in the coefficients (cond ~ 10 for these
white and PRBS inputs: ~1e-14), and the residual energy, stationary at the
least-squares optimum, moves by the square of that; 1e-9 leaves room for any BLAS's
summation order while a wrong lag, a missing constant or a stale cached Gram changes
the share at the 1e-2 level.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal as sig

from vvtlab.identification import markov_general
from vvtlab.identification._evidence import _fir_share

RTOL = 1e-9


def _qr_share(e, Ux, ticks, length, total):
    """The share through markov_general's QR least squares (the previous path)."""
    K, m = e.size, Ux.shape[1]
    L = int(min(length, max(1, K // (3 * m))))
    sel = ticks >= L - 1
    est = markov_general(Ux, e[sel][:, None], L, arx_order=L, output_ticks=ticks[sel])
    ehat = np.zeros(int(np.sum(sel)))
    for j in range(m):
        ehat += sig.lfilter(est.markov[:, 0, j], [1.0], Ux[:, j])[ticks[sel]]
    ee = e[sel] - e[sel].mean()
    res = float(np.sum((ee - (ehat - ehat.mean())) ** 2))
    return (float(np.sum(ee ** 2)) - res - L * m / ee.size * res) / total


def _record(rng, m, N=6000, every=5, L=40):
    Ux = rng.standard_normal((N, m))
    ticks = np.sort(rng.choice(np.arange(N), size=N // every, replace=False))
    taps = rng.standard_normal((L, m)) * np.exp(-np.arange(L) / 8.0)[:, None]
    y = sum(sig.lfilter(taps[:, j], [1.0], Ux[:, j]) for j in range(m))[ticks]
    e = 0.3 * y + rng.standard_normal(ticks.size) + 0.7   # part input-driven, offset
    return e, Ux, ticks


@pytest.mark.parametrize("m", [1, 2])
def test_normal_equations_share_is_the_qr_estimators(m):
    rng = np.random.default_rng(26)
    e, Ux, ticks = _record(rng, m)
    total = float(np.sum((e - e.mean()) ** 2))
    got = _fir_share(e, Ux, ticks, 40, total)
    want = _qr_share(e, Ux, ticks, 40, total)
    assert 0.01 < want < 1.0          # a share the check can see, not a 0 == 0
    assert got == pytest.approx(want, rel=RTOL)


def test_the_cached_gram_follows_the_excitation_and_the_ticks():
    """Same shapes, other data: the cache key is the data, not the shape."""
    rng = np.random.default_rng(7)
    e1, U1, t1 = _record(rng, 1)
    e2, U2, t2 = _record(rng, 1)
    for e, U, t in ((e1, U1, t1), (e2, U2, t2), (e1, U2, t1), (e1, U1, t2[: t1.size])):
        e = e[: t.size]
        total = float(np.sum((e - e.mean()) ** 2))
        assert _fir_share(e, U, t, 40, total) == pytest.approx(
            _qr_share(e, U, t, 40, total), rel=RTOL)


def test_a_rank_deficient_regressor_gets_the_minimum_norm_fit():
    """Two identical inputs: no Cholesky factor; the residual (unique whatever solution
    is picked) is that of numpy's SVD least squares on the dense regressor."""
    rng = np.random.default_rng(3)
    e, U, ticks = _record(rng, 1)
    U2 = np.hstack([U, U])
    total = float(np.sum((e - e.mean()) ** 2))
    L = 40
    kk = ticks[ticks >= L - 1]
    es = e[ticks >= L - 1]
    Phi = np.column_stack([U2[kk - i, j] for i in range(L) for j in range(2)]
                          + [np.ones(kk.size)])
    theta = np.linalg.lstsq(Phi, es, rcond=None)[0]
    res = float(np.sum((es - Phi @ theta) ** 2))
    ssq = float(np.sum((es - es.mean()) ** 2))
    want = (ssq - res - L * 2 / kk.size * res) / total
    assert _fir_share(e, U2, ticks, L, total) == pytest.approx(want, rel=RTOL)

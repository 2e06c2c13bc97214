"""q-Markov COVER with the output covariances measured from data (covariance-equivalent
realization of Liu & Skelton), beside :func:`qmarkov_cover`'s covariances formed from the
Markov parameters.

A disturbance uncorrelated with the input never reaches :func:`qmarkov_cover`: its data
matrix ``D_q = H_k H_k^T`` is built from the estimated Markov parameters alone.  Formed
from the measured output's sample covariances, ``D_q = R_q(y) - H_q (I (x) W) H_q^T`` holds
whatever the output carries beyond the input's share (a cyclic disturbance, noise), as a
tool that estimates ``R_i`` from the record (the thesis's PRBS GUI) sees it.
"""

from __future__ import annotations

import control
import numpy as np
from numpy.typing import ArrayLike

from vvtlab._validate import check_integer, check_positive
from vvtlab.identification._cover import CoverRealization, suggest_order

__all__ = ["qmarkov_cover_data"]


def qmarkov_cover_data(markov: ArrayLike, y: ArrayLike, q: int, order: int | None = None, *,
                       dt: float = 1.0, W: ArrayLike | float = 1.0) -> CoverRealization:
    """q-Markov COVER matching ``q`` Markov parameters and the *measured* output covariances.

    Parameters
    ----------
    markov : array_like, shape (L, p, m)
        Markov parameters ``M_0 .. M_(L-1)`` (``L >= q``).
    y : array_like, shape (N,) or (N, p)
        The measured output the Markov parameters describe, sampled at ``dt`` (its mean
        is removed); ``N > q``.
    q : int
        Markov and covariance parameters to match, ``q >= 2``.
    order : int, optional
        State dimension; default the suggested order (largest gap).
    dt : float
        Sample period, s.
    W : float or array_like, shape (m, m)
        Covariance of the (white) input, e.g. ``a**2`` for a PRBS of amplitude ``a``.

    Returns
    -------
    CoverRealization
        ``singular_values`` are the eigenvalues of ``D_q`` (largest first; negative ones,
        where the measured covariances fall short of the input's share, set to 0; the
        suggested order is the largest gap among the positive ones).

    Notes
    -----
    ``R_i = (1/N) sum_t y(t+i) y(t)^T``; ``R_q`` is the block Toeplitz matrix of
    ``R_0 .. R_(q-1)``, ``H_q`` the block lower-triangular Toeplitz matrix of
    ``M_0 .. M_(q-1)`` and ``D_q = R_q - H_q (I (x) W) H_q^T = U S U^T``; then
    ``P = U_n S_n^(1/2)``, ``C`` its first block row, ``[B A] = P_(q-1)^+ [M_1; ..;
    M_(q-1) | P rows 2..q]``, ``D = M_0`` (thesis §3.2; K. Liu, R. E. Skelton, J. Guidance
    16(2), 1993).  With noise-free data of an order-``n`` system driven by white input
    this is :func:`qmarkov_cover`'s realization.

    Examples
    --------
    >>> import numpy as np, control
    >>> from vvtlab.identification import qmarkov_cover_data
    >>> g = control.ss(control.tf([0.5], [1, -0.9], 1.0))
    >>> u = np.random.default_rng(0).standard_normal(20000)
    >>> y = control.forced_response(g, U=u).outputs
    >>> M = np.array([0.0] + [0.5 * 0.9 ** k for k in range(200)])[:, None, None]
    >>> r = qmarkov_cover_data(M, y, 10, 1, W=1.0)
    >>> abs(float(r.model.A[0, 0]) - 0.9) < 0.01
    True
    """
    Mk = np.asarray(markov, dtype=float)
    if Mk.ndim == 1:
        Mk = Mk[:, None, None]
    if Mk.ndim != 3 or not np.all(np.isfinite(Mk)):
        raise ValueError(f"qmarkov_cover_data: markov must be a finite (L, p, m) array, got "
                         f"shape {Mk.shape}")
    L, p, m = Mk.shape
    q = check_integer(q, "qmarkov_cover_data: q (number of Markov parameters)", lo=2)
    if L < q:
        raise ValueError(f"qmarkov_cover_data: markov holds {L} Markov parameters; q = {q} "
                         f"needs at least {q}")
    Y = np.asarray(y, dtype=float)
    Y = Y.reshape(-1, 1) if Y.ndim == 1 else Y
    if Y.ndim != 2 or Y.shape[1] != p or Y.shape[0] <= q or not np.all(np.isfinite(Y)):
        raise ValueError(f"qmarkov_cover_data: y must be a finite (N, {p}) array with N > q "
                         f"= {q}, got shape {np.shape(y)}")
    dt = check_positive(dt, "qmarkov_cover_data: dt")
    Wm = np.atleast_2d(np.asarray(W, dtype=float))
    if Wm.shape == (1, 1) and m > 1:
        Wm = Wm[0, 0] * np.eye(m)
    if Wm.shape != (m, m) or not np.all(np.isfinite(Wm)):
        raise ValueError(f"qmarkov_cover_data: W must be a number or a finite ({m}, {m}) "
                         f"array, got shape {Wm.shape}")
    Y = Y - Y.mean(axis=0)
    N = Y.shape[0]
    R = [Y[i:].T @ Y[:N - i] / N for i in range(q)]
    Rq = np.zeros((q * p, q * p))
    Hq = np.zeros((q * p, q * m))
    for i in range(q):
        for j in range(q):
            Rq[i * p:(i + 1) * p, j * p:(j + 1) * p] = R[i - j] if i >= j else R[j - i].T
            if i >= j:
                Hq[i * p:(i + 1) * p, j * m:(j + 1) * m] = Mk[i - j]
    Dq = Rq - Hq @ np.kron(np.eye(q), Wm) @ Hq.T
    S, U = np.linalg.eigh(0.5 * (Dq + Dq.T))
    idx = np.argsort(S)[::-1]
    S, U = np.maximum(S[idx], 0.0), U[:, idx]
    nmax = (q - 1) * p
    pos = S[S > 0]   # eigenvalues at or below 0 carry no order information
    sugg = suggest_order(pos, max_order=min(nmax, max(pos.size - 1, 1)), floor=1e-26) \
        if pos.size >= 2 else 1
    n = sugg if order is None else order
    n = check_integer(n, f"qmarkov_cover_data: order ((q - 1) * p = {nmax} for q = {q})",
                      lo=1, hi=nmax)
    if S[n - 1] <= 1e-26 * max(S[0], 1e-300):
        raise ValueError(f"qmarkov_cover_data: order {n} exceeds the rank of the data matrix "
                         "(the measured covariances add nothing beyond the input's share "
                         "there); choose a lower order")
    P = U[:, :n] * np.sqrt(S[:n])[None, :]
    rhs = np.hstack([Mk[1:q].reshape((q - 1) * p, m), P[p:]])
    BA, *_ = np.linalg.lstsq(P[:(q - 1) * p], rhs, rcond=None)
    sys = control.StateSpace(BA[:, m:], BA[:, :m], P[:p], Mk[0], float(dt))
    return CoverRealization(model=sys, singular_values=S, suggested_order=sugg, order=n, q=q)

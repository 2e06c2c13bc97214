"""Markov parameters from any input: white-noise correlation and OKID / ARX least squares."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from vvtlab._validate import check_integer
from vvtlab.identification._data import (
    MarkovEstimate,
    as_2d,
    check_dt,
    check_ticks,
    output_ratio,
)

__all__ = ["markov_general", "markov_white"]


def _xcorr_lin(y: NDArray[np.float64], u: NDArray[np.float64], L: int) -> NDArray[np.float64]:
    """Linear cross-correlation sums ``S[tau] = sum_k y(k) u(k - tau)^T`` for tau < L."""
    N = y.shape[0]
    nfft = 1 << int(np.ceil(np.log2(N + L)))
    Y = np.fft.rfft(y, n=nfft, axis=0)
    Uf = np.fft.rfft(u, n=nfft, axis=0)
    out = np.fft.irfft(Y[:, :, None] * np.conj(Uf)[:, None, :], n=nfft, axis=0)
    return out[:L]


def markov_white(u: ArrayLike, y: ArrayLike, n_markov: int, *, dt: float = 1.0,
                 output_ticks: ArrayLike | None = None) -> MarkovEstimate:
    """Markov parameters by correlation with a white input.

    Parameters
    ----------
    u : array_like, shape (N,) or (N, m)
        Fast-rate input, assumed white (uncorrelated over lags).
    y : array_like, shape (N, p), or (K, p) with ``output_ticks``
        Output.
    n_markov : int
        Number of Markov parameters ``L`` to estimate.
    dt : float, optional
        Fast sample period, s.
    output_ticks : array_like of int, optional
        Fast-grid index of each output sample (multi-rate).

    Returns
    -------
    MarkovEstimate

    Notes
    -----
    ``M_tau = R_yu(tau) R_uu(0)^-1`` with ``R_yu(tau) = E[y(k) u(k - tau)^T]``
    (means removed), each lag averaged over the samples where both exist.
    Unbiased only for a white input; cheap (FFT) and robust to output noise,
    but a coloured input (a sweep, a closed-loop ``u``) biases every lag —
    use :func:`markov_general` there.  With multi-rate output the slow samples
    are correlated with the fast input at every fast lag.
    """
    d = check_dt(dt)
    U = as_2d(u, "u")
    Y = as_2d(y, "y")
    L = check_integer(n_markov, "markov_white: n_markov", lo=1)
    ticks = check_ticks(output_ticks, U.shape[0], Y.shape[0])
    N = U.shape[0]
    u0 = U.mean(axis=0)
    Uc = U - u0
    Yc = Y - Y.mean(axis=0)
    if ticks is None:
        yf = Yc
        mask = np.ones(N)
    else:
        yf = np.zeros((N, Y.shape[1]))
        np.add.at(yf, ticks, Yc)
        mask = np.zeros(N)
        np.add.at(mask, ticks, 1.0)
    if L > N:
        raise ValueError(f"n_markov = {L} exceeds the record length {N}")
    S = _xcorr_lin(yf, Uc, L)
    cnt = np.cumsum(mask[::-1])[::-1][np.arange(L)]  # samples with index >= tau
    if np.any(cnt == 0):
        raise ValueError("output_times: too few output samples for the requested n_markov")
    Ryu = S / cnt[:, None, None]
    Ruu = Uc.T @ Uc / N
    try:
        Rinv = np.linalg.inv(Ruu)
    except np.linalg.LinAlgError as exc:
        raise ValueError("u: input covariance is singular (an input is constant or two "
                         "inputs are collinear)") from exc
    M = Ryu @ Rinv
    return MarkovEstimate(markov=M, method="white", dt=d, periods_used=N / L,
                          input_offset=u0, output_ratio=output_ratio(ticks))


def _chunked_lstsq(build: object, n_rows: int, n_cols: int, rhs_cols: int,
                   chunk: int = 20000) -> tuple[NDArray[np.float64], float]:
    """Least squares over row blocks (TSQR); ``build(i0, i1) -> (Phi, Y)``."""
    R: NDArray[np.float64] | None = None
    assert callable(build)
    for i0 in range(0, n_rows, chunk):
        i1 = min(n_rows, i0 + chunk)
        Phi, Yb = build(i0, i1)
        blk = np.hstack([Phi, Yb])
        if R is not None:
            blk = np.vstack([R, blk])
        R = np.asarray(np.linalg.qr(blk, mode="r"), dtype=float)
    assert R is not None
    Rp = R[:n_cols, :n_cols]
    Ry = R[:n_cols, n_cols:]
    s = np.linalg.svd(Rp, compute_uv=False)
    cond = float(s[0] / s[-1]) if s[-1] > 0 else float("inf")
    theta = np.asarray(np.linalg.lstsq(Rp, Ry, rcond=None)[0], dtype=float)
    return theta, cond


def markov_general(u: ArrayLike, y: ArrayLike, n_markov: int, *, dt: float = 1.0,
                   arx_order: int = 10, feedthrough: bool = True, offset: bool = True,
                   output_ticks: ArrayLike | None = None) -> MarkovEstimate:
    """System Markov parameters from any input by observer/ARX least squares (OKID).

    Parameters
    ----------
    u : array_like, shape (N,) or (N, m)
        Input (need not be white or periodic, but persistently exciting).
    y : array_like, shape (N, p), or (K, p) with ``output_ticks``
        Output.
    n_markov : int
        Number of system Markov parameters ``L`` to return.
    dt : float, optional
        Fast sample period, s.
    arx_order : int, optional
        Observer (ARX) order ``l``: ``l * p`` must be at least the system order;
        larger values reduce the noise bias and cost variance.  With a slow
        (multi-rate) output this is the FIR length instead (see Notes).
    feedthrough : bool, optional
        Estimate ``D = M_0`` (otherwise ``D = 0``).
    offset : bool, optional
        Fit a constant (operating-point offset) alongside.
    output_ticks : array_like of int, optional
        Fast-grid index of each output sample (multi-rate).

    Returns
    -------
    MarkovEstimate

    Notes
    -----
    Fast-rate output (OKID, Juang et al. 1993): least squares for the ARX form
    ``y(k) = sum_{i=1}^{l} a_i y(k-i) + sum_{i=0}^{l} b_i u(k-i) + c``, whose
    coefficients are the observer Markov parameters; the system Markov
    parameters follow from ``M_0 = b_0`` and
    ``M_k = b_k + sum_{i=1}^{min(k, l)} a_i M_{k-i}`` (``b_k = 0`` for ``k > l``).
    Trade-offs: no assumption on the input spectrum (sweeps, operator moves,
    closed-loop ``u``), exact on noise-free data of order ``<= l p``; with
    output noise the ARX noise model biases the estimate unless ``l`` is large,
    and the cost is a least-squares problem with ``(l+1)(m+p)`` unknowns
    (solved by blocks, memory independent of ``N``).  The PRBS estimator is
    exact for steady-state PRBS data and far cheaper.

    Slow output (``output_ticks``): past outputs are not available at every
    tick, so an FIR model ``y(k_j) = sum_{tau < l} M_tau u(k_j - tau) + c`` is
    fitted on the slow samples instead; ``l`` must cover the settling time.
    """
    d = check_dt(dt)
    U = as_2d(u, "u")
    Y = as_2d(y, "y")
    L = check_integer(n_markov, "markov_general: n_markov", lo=1)
    lo = check_integer(arx_order, "markov_general: arx_order", lo=1)
    ticks = check_ticks(output_ticks, U.shape[0], Y.shape[0])
    N, m = U.shape
    p = Y.shape[1]
    notes: list[str] = []
    j0 = 0 if feedthrough else 1
    if ticks is not None and np.all(np.diff(ticks) == 1) and ticks.size == N:
        ticks = None
    if ticks is None:
        n_cols = (lo + 1 - j0) * m + lo * p + (1 if offset else 0)
        rows = N - lo
        if rows < 2 * n_cols:
            raise ValueError(f"u: record of {N} samples too short for arx_order={lo} "
                             f"({n_cols} unknowns per output); shorten arx_order or record "
                             "more data")

        def build(i0: int, i1: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
            k = np.arange(lo + i0, lo + i1)
            cols = [U[k - i] for i in range(j0, lo + 1)]
            cols += [Y[k - i] for i in range(1, lo + 1)]
            if offset:
                cols.append(np.ones((k.size, 1)))
            return np.hstack(cols), Y[k]

        theta, cond = _chunked_lstsq(build, rows, n_cols, p)
        th = theta.T  # (p, n_cols)
        b = np.zeros((lo + 1, p, m))
        for idx, i in enumerate(range(j0, lo + 1)):
            b[i] = th[:, idx * m:(idx + 1) * m]
        base = (lo + 1 - j0) * m
        a_ = np.stack([th[:, base + (i - 1) * p: base + i * p] for i in range(1, lo + 1)])
        M = np.zeros((L, p, m))
        for k in range(L):  # M_k = b_k + sum_i a_i M_(k-i): one contraction per lag
            j = min(k, lo)
            acc = b[k].copy() if k <= lo else np.zeros((p, m))
            if j:
                acc += np.einsum("ipq,iqm->pm", a_[:j], M[k - j:k][::-1])
            M[k] = acc
        notes.append(f"OKID/ARX order {lo}, condition number {cond:.3g}")
    else:
        n_cols = (lo - j0) * m + (1 if offset else 0)
        sel = ticks >= lo - 1
        kk = ticks[sel]
        Ys = Y[sel]
        if kk.size < 2 * n_cols:
            raise ValueError(f"output_times: {kk.size} usable slow samples are too few for a "
                             f"multi-rate FIR fit of length arx_order={lo}")

        def build_fir(i0: int, i1: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
            k = kk[i0:i1]
            cols = [U[k - i] for i in range(j0, lo)]
            if offset:
                cols.append(np.ones((k.size, 1)))
            return np.hstack(cols), Ys[i0:i1]

        theta, cond = _chunked_lstsq(build_fir, kk.size, n_cols, p)
        th = theta.T
        M = np.zeros((max(L, lo), p, m))
        for idx, i in enumerate(range(j0, lo)):
            M[i] = th[:, idx * m:(idx + 1) * m]
        M = M[:L] if L <= M.shape[0] else np.concatenate(
            [M, np.zeros((L - M.shape[0], p, m))])
        notes.append(f"multi-rate FIR least squares, length {lo}, condition number {cond:.3g}")
    if not feedthrough:
        M[0] = 0.0
    return MarkovEstimate(markov=M, method="general", dt=d, periods_used=N / max(L, 1),
                          input_offset=U.mean(axis=0), output_ratio=output_ratio(ticks),
                          notes=tuple(notes))

"""Markov parameters from any input: white-noise correlation and OKID / ARX least squares."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import lapack

from vvtlab._blas import one_blas_thread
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


#: Rows of the regressor built and factored at a time.  A record with at most this many
#: regression rows is one dense block (one QR); a longer one is reduced block by block
#: (TSQR: each block is stacked under the triangular factor so far), so memory is
#: ``CHUNK_ROWS x (unknowns + outputs)`` doubles whatever ``N`` is (26 MB at the largest
#: default observer, ``l = 40`` with ``m + p = 4``).
CHUNK_ROWS = 20000

Build = Callable[[int, int, NDArray[np.float64]], None]


def _qr_r(a: NDArray[np.float64]) -> NDArray[np.float64]:
    """Triangular factor ``R`` (``min(rows, cols)`` rows) of a Fortran-ordered block,
    overwritten (LAPACK ``dgeqrf`` with its optimal workspace, no copy)."""
    work, _ = lapack.dgeqrf_lwork(*a.shape)  # the blocked algorithm's workspace
    qr, _, _, info = lapack.dgeqrf(a, lwork=max(1, int(work)), overwrite_a=True)
    if info != 0:  # pragma: no cover - only an argument error can land here
        raise np.linalg.LinAlgError(f"dgeqrf failed (info {info})")
    return np.triu(qr[:min(a.shape)])


def _chunked_lstsq(build: Build, n_rows: int, n_cols: int, rhs_cols: int,
                   chunk: int | None = None) -> tuple[NDArray[np.float64], float]:
    """Least squares over row blocks (TSQR): ``(theta, condition number)``.

    ``build(i0, i1, out)`` writes rows ``i0:i1`` of ``[Phi, Y]`` into ``out``
    (shape ``(i1 - i0, n_cols + rhs_cols)``, Fortran order), ``chunk`` rows at
    a time (:data:`CHUNK_ROWS` when None, read at the call).  The solution is
    the minimum-norm least-squares one of ``numpy.linalg.lstsq`` with its default
    cutoff (singular values of ``Phi``'s triangular factor at most
    ``eps n_cols`` times the largest count as zero), from one SVD of that factor
    (as LAPACK's ``gelsd`` behind ``lstsq`` solves it) that also gives the
    condition number.  Back substitution would save 50 us a call but departs from
    ``lstsq`` by up to 2e-9 relative on the robot-arm record's Markov parameters
    (observer order 16, condition number 6e6), against 9e-11 with the SVD.
    """
    k = n_cols + rhs_cols
    chunk = CHUNK_ROWS if chunk is None else chunk
    R: NDArray[np.float64] | None = None
    for i0 in range(0, n_rows, chunk):
        i1 = min(n_rows, i0 + chunk)
        top = 0 if R is None else R.shape[0]
        blk = np.empty((top + i1 - i0, k), order="F")
        if R is not None:
            blk[:top] = R
        build(i0, i1, blk[top:])
        R = _qr_r(blk)
    assert R is not None
    Rp = R[:n_cols, :n_cols]
    Ry = R[:n_cols, n_cols:]
    W, s, Vt = np.linalg.svd(Rp)
    cond = float(s[0] / s[-1]) if s[-1] > 0 else float("inf")
    keep = s > np.finfo(float).eps * n_cols * s[0]
    theta = Vt[keep].T @ ((W[:, keep].T @ Ry) / s[keep, None])
    return np.asarray(theta, dtype=float), cond


def _observer_to_system(a: NDArray[np.float64], b: NDArray[np.float64], L: int
                        ) -> NDArray[np.float64]:
    """System Markov parameters ``M_0..M_{L-1}`` from the observer's (OKID recovery).

    ``a`` (shape ``(l, p, p)``) and ``b`` (``(l + 1, p, m)``) are the ARX
    coefficients; ``M_k = b_k + sum_{i=1}^{min(k, l)} a_i M_{k-i}`` (``b_k = 0``
    for ``k > l``) is the block lower-triangular Toeplitz system
    ``T M = B`` with unit diagonal blocks and ``-a_i`` on the ``i``-th block
    subdiagonal, solved by forward substitution on its band (LAPACK ``dtbtrs``:
    the same recursion, summed in a different order).
    """
    lo, p, m = a.shape[0], a.shape[1], b.shape[2]
    B = np.zeros((L, p, m))
    nb = min(L, lo + 1)
    B[:nb] = b[:nb]
    li = min(lo, L - 1)
    if li < 1:
        return B
    kd = li * p + p - 1
    # band storage (uplo L): ab[d, j] = T[j + d, j]; abt is its transpose, C order, so
    # that abt.reshape(L, p, kd + 1)[k', c, d] is column j = k' p + c.  T[(k) p + r,
    # (k - i) p + c] = -a_i[r, c] sits at d = i p + r - c for every column of colour c
    # (entries past the matrix's end are not referenced).
    abt = np.zeros((L * p, kd + 1))
    abt[:, 0] = 1.0
    i = np.arange(1, li + 1)[:, None, None]
    r = np.arange(p)[None, :, None]
    c = np.arange(p)[None, None, :]
    d = np.broadcast_to(i * p + r - c, (li, p, p))
    cc = np.broadcast_to(c, (li, p, p))
    abt.reshape(L, p, kd + 1)[:, cc, d] = -a[:li]
    x, info = lapack.dtbtrs(abt.T, B.reshape(L * p, m), uplo="L", trans="N", diag="U",
                            overwrite_b=True)
    if info != 0:  # pragma: no cover - unit diagonal: only an argument error can land here
        raise np.linalg.LinAlgError(f"dtbtrs failed (info {info})")
    return np.asarray(x, dtype=float).reshape(L, p, m)


@one_blas_thread()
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

    Examples
    --------
    Noise-free ``y(k) = 0.8 y(k-1) + u(k-1)`` (order 1, observer order 1): the
    Markov parameters ``0, 1, 0.8, 0.8^2, ...`` are recovered exactly.

    >>> import numpy as np
    >>> from vvtlab.identification import markov_general
    >>> u = np.random.default_rng(0).standard_normal(400)
    >>> y = np.zeros(400)
    >>> for k in range(1, 400):
    ...     y[k] = 0.8 * y[k - 1] + u[k - 1]
    >>> est = markov_general(u, y, 5, arx_order=1)
    >>> np.round(est.markov[:, 0, 0], 6) + 0.0
    array([0.   , 1.   , 0.8  , 0.64 , 0.512])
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

        base = (lo + 1 - j0) * m

        def build(i0: int, i1: int, out: NDArray[np.float64]) -> None:
            # row k = lo + i0 .. lo + i1 - 1: [u(k - j0) .. u(k - lo), y(k - 1) .. y(k - lo),
            # 1 | y(k)], one window view per channel: W[k - lo, t] = x(k - lo + t)
            for c in range(m):
                W = sliding_window_view(U[i0:lo + i1, c], lo + 1)
                out[:, c:base:m] = W[:, lo - j0::-1]
            for c in range(p):
                W = sliding_window_view(Y[i0:lo + i1, c], lo + 1)
                out[:, base + c:base + lo * p:p] = W[:, lo - 1::-1]
            if offset:
                out[:, n_cols - 1] = 1.0
            out[:, n_cols:] = Y[lo + i0:lo + i1]

        theta, cond = _chunked_lstsq(build, rows, n_cols, p)
        th = theta.T  # (p, n_cols)
        b = np.zeros((lo + 1, p, m))
        b[j0:] = th[:, :base].reshape(p, lo + 1 - j0, m).transpose(1, 0, 2)
        a_ = th[:, base:base + lo * p].reshape(p, lo, p).transpose(1, 0, 2)
        M = _observer_to_system(a_, b, L)
        notes.append(f"OKID/ARX order {lo}, condition number {cond:.3g}")
    else:
        n_cols = (lo - j0) * m + (1 if offset else 0)
        sel = ticks >= lo - 1
        kk = ticks[sel]
        Ys = Y[sel]
        if kk.size < 2 * n_cols:
            raise ValueError(f"output_times: {kk.size} usable slow samples are too few for a "
                             f"multi-rate FIR fit of length arx_order={lo}")

        nf = (lo - j0) * m

        def build_fir(i0: int, i1: int, out: NDArray[np.float64]) -> None:
            # slow sample j at tick k_j >= lo - 1: [u(k_j - j0) .. u(k_j - lo + 1), 1 | y_j]
            k = kk[i0:i1] - (lo - 1)
            for c in range(m):
                W = sliding_window_view(U[:, c], lo)
                out[:, c:nf:m] = W[k, lo - 1 - j0::-1]
            if offset:
                out[:, n_cols - 1] = 1.0
            out[:, n_cols:] = Ys[i0:i1]

        theta, cond = _chunked_lstsq(build_fir, kk.size, n_cols, p)
        th = theta.T
        M = np.zeros((max(L, lo), p, m))
        M[j0:lo] = th[:, :nf].reshape(p, lo - j0, m).transpose(1, 0, 2)
        M = M[:L]
        notes.append(f"multi-rate FIR least squares, length {lo}, condition number {cond:.3g}")
    if not feedthrough:
        M[0] = 0.0
    return MarkovEstimate(markov=M, method="general", dt=d, periods_used=N / max(L, 1),
                          input_offset=U.mean(axis=0), output_ratio=output_ratio(ticks),
                          notes=tuple(notes))

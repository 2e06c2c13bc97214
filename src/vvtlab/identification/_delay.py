"""Input-output delay from the impulse response or the cross-correlation (MATLAB's
``delayest`` / ``finddelay``)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import stats

from vvtlab._validate import check_choice, check_integer, check_number
from vvtlab.identification._data import as_2d, check_dt
from vvtlab.io import Summary

__all__ = ["DelayEstimate", "estimate_delay"]

DelayMethod = Literal["impulse", "xcorr"]


@dataclass(frozen=True)
class DelayEstimate:
    """Result of :func:`estimate_delay`.

    Attributes
    ----------
    delay : int
        Dead time in samples: the first lag whose coefficient is significant.
    seconds : float
        ``delay * dt``, s.
    method : str
        ``"impulse"`` or ``"xcorr"``.
    lags : ndarray of int, shape (L + 1,)
        ``0 .. max_lag``.
    values : ndarray, shape (L + 1,)
        Impulse-response coefficients (``"impulse"``) or the normalized
        cross-correlation ``r_yu`` (``"xcorr"``) at each lag.
    bound : ndarray, shape (L + 1,)
        Significance threshold at each lag (``confidence`` two-sided; on noise-free
        data a relative floor of 1e-9 of the largest coefficient).
    confidence : float
        Confidence level of ``bound``.
    """

    delay: int
    seconds: float
    method: str
    lags: NDArray[np.int64]
    values: NDArray[np.float64]
    bound: NDArray[np.float64]
    confidence: float

    def _summary(self) -> Summary:
        return Summary("DelayEstimate", (
            ("delay", f"{self.delay} samples ({self.seconds:.6g} s)"),
            ("method", self.method),
            ("first significant lag", f"|value| {abs(float(self.values[self.delay])):.4g} > "
                                      f"bound {float(self.bound[self.delay]):.4g} "
                                      f"({100 * self.confidence:g} %)")))

    def __repr__(self) -> str:
        return self._summary().text()

    def _repr_html_(self) -> str:
        return self._summary().html()


#: Noise-free data: a coefficient counts when above this fraction of the largest.
RELATIVE_FLOOR = 1e-9


def estimate_delay(u: ArrayLike, y: ArrayLike, *, dt: float, max_lag: int = 50,
                   method: DelayMethod = "impulse", confidence: float = 0.999
                   ) -> DelayEstimate:
    """Dead time of ``u -> y``: the first significant lag of the impulse response.

    Parameters
    ----------
    u, y : array_like, shape (N,)
        Input and output on one grid (SISO; remove operating points first, e.g.
        :meth:`vvtlab.io.Record.detrend`).
    dt : float
        Sample period, s.
    max_lag : int, optional
        Largest lag considered ``L`` (samples); the impulse response is fitted over
        ``0 .. L``, so ``L`` should also cover the response's main part.
    method : {"impulse", "xcorr"}, optional
        ``"impulse"``: least-squares FIR fit of ``L + 1`` taps, each tested against
        its own standard error (any input that excites the lags; colored inputs
        are handled by the least squares).  ``"xcorr"``: the normalized
        cross-correlation ``r_yu(tau)`` against the band of independent signals,
        ``z sqrt(sum_k r_u(k) r_y(k)) / sqrt(N)`` (Bartlett) — the input should be
        white (PRBS, noise), else the correlation smears over neighbouring lags.
    confidence : float, optional
        Two-sided confidence of the significance test, ``0.5 <= c < 1``.

    Returns
    -------
    DelayEstimate

    Raises
    ------
    ValueError
        More than one channel, lengths that differ, ``max_lag`` too large for the
        record, or no significant lag up to ``max_lag`` (no response found).

    Notes
    -----
    FIR model ``y(t) = sum_{k=0}^{L} g_k u(t - k) + c + e(t)`` by least squares over
    ``t = L .. N - 1``; ``g_k`` is significant when ``|g_k| > z s_k`` with ``s_k`` its
    standard error (``sigma^2 (Phi^T Phi)^-1``) and ``z`` the normal quantile of
    ``confidence``.  The delay is the first significant lag (the onset, not the
    peak), the quantity a dead-time model ``e^{-s T}`` needs.  With ``L + 1`` lags
    tested at 99.9 %, about ``(L + 1) / 1000`` false onsets per record are
    expected from noise alone.

    Examples
    --------
    >>> import numpy as np, scipy.signal as sig
    >>> from vvtlab.identification import estimate_delay
    >>> u = np.random.default_rng(1).standard_normal(2000)
    >>> y = sig.lfilter([0, 0, 0, 0.5, 0.3], [1.0], u)  # 3 samples of dead time
    >>> estimate_delay(u, y, dt=0.005).delay
    3
    """
    d = check_dt(dt)
    check_choice(method, "estimate_delay: method", ("impulse", "xcorr"))
    U = as_2d(u, "estimate_delay: u")
    Y = as_2d(y, "estimate_delay: y")
    if U.shape[1] != 1 or Y.shape[1] != 1:
        raise ValueError(f"estimate_delay: u and y must be one channel each (SISO), got "
                         f"{U.shape[1]} and {Y.shape[1]}; estimate each pair separately")
    N = U.shape[0]
    if Y.shape[0] != N:
        raise ValueError(f"estimate_delay: y has {Y.shape[0]} samples but u has {N}")
    L = check_integer(max_lag, "estimate_delay: max_lag", lo=0)
    if N < 3 * (L + 1) + 10:
        raise ValueError(f"estimate_delay: max_lag = {L} needs at least {3 * (L + 1) + 10} "
                         f"samples, got {N}")
    conf = check_number(confidence, "estimate_delay: confidence", lo=0.5, hi=1.0)
    if conf >= 1.0:
        raise ValueError(f"estimate_delay: confidence must be < 1, got {conf}")
    z = float(stats.norm.ppf(0.5 + conf / 2.0))
    x, v = U[:, 0], Y[:, 0]
    if method == "impulse":
        values, se = _fir(x, v, L)
    else:
        values, se = _xcorr(x, v, L)
    bound = np.maximum(z * se, RELATIVE_FLOOR * float(np.max(np.abs(values))))
    hit = np.flatnonzero(np.abs(values) > bound)
    if hit.size == 0:
        raise ValueError(f"estimate_delay: no lag up to max_lag = {L} is significant at "
                         f"{100 * conf:g} %: no response of y to u found (raise max_lag, "
                         "or check that u excites y)")
    k = int(hit[0])
    return DelayEstimate(delay=k, seconds=k * d, method=method,
                         lags=np.arange(L + 1, dtype=np.int64), values=values,
                         bound=bound, confidence=conf)


def _fir(u: NDArray[np.float64], y: NDArray[np.float64], L: int
         ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """FIR taps ``g_0 .. g_L`` (with a constant) and their standard errors."""
    from numpy.lib.stride_tricks import sliding_window_view

    Phi = sliding_window_view(u, L + 1)[:, ::-1]  # row t: u(t + L), ..., u(t)
    Phi = np.column_stack([Phi, np.ones(Phi.shape[0])])
    target = y[L:]
    theta, _, rank, _ = np.linalg.lstsq(Phi, target, rcond=None)
    if rank < Phi.shape[1]:
        raise ValueError("estimate_delay: u does not excite all lags up to max_lag (its "
                         "lagged copies are linearly dependent); use a richer input or a "
                         "smaller max_lag")
    r = target - Phi @ theta
    sigma2 = float(r @ r) / max(target.size - Phi.shape[1], 1)
    cov = np.linalg.inv(Phi.T @ Phi) * sigma2
    return (np.asarray(theta[:L + 1], dtype=float),
            np.sqrt(np.maximum(np.diag(cov)[:L + 1], 0.0)))


def _xcorr(u: NDArray[np.float64], y: NDArray[np.float64], L: int
           ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Normalized ``r_yu(tau) = sum_t y(t + tau) u(t) / (N s_y s_u)``, ``tau = 0 .. L``,
    and the standard error of each under independence (Bartlett's formula)."""
    N = u.size
    a, b = y - y.mean(), u - u.mean()
    den = N * a.std() * b.std()
    if den == 0:
        raise ValueError("estimate_delay: u or y is constant; nothing to correlate")
    r = np.array([a[k:] @ b[:N - k] for k in range(L + 1)]) / den
    ra = np.array([a[k:] @ a[:N - k] for k in range(L + 1)]) / (N * a.var())
    rb = np.array([b[k:] @ b[:N - k] for k in range(L + 1)]) / (N * b.var())
    s = float(1.0 + 2.0 * np.sum(ra[1:] * rb[1:]))
    return np.asarray(r, dtype=float), np.full(L + 1, np.sqrt(max(s, 1e-12) / N))

"""Markov-parameter estimators: exact periodic PRBS, white-noise correlation, OKID / ARX.

All estimators return the Markov parameters of the map from the input ``u`` (fast
grid, period ``dt``) to the output ``y`` as an array ``(L, p, m)`` with
``markov[0] = D`` and ``markov[k] = C A^(k-1) B`` (docs/conventions.md).

Multi-rate data: the output may be given only at some fast ticks
(``output_ticks``, integer indices into the fast grid, see :func:`event_ticks`).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from vvtlab._validate import real_array
from vvtlab.signals import mseq_period

__all__ = [
    "MarkovEstimate",
    "event_ticks",
    "markov_general",
    "markov_prbs",
    "markov_white",
]

PrbsKind = Literal["auto", "inverse", "plain"]


@dataclass(frozen=True)
class MarkovEstimate:
    """Estimated Markov parameters of ``u -> y``.

    Attributes
    ----------
    markov : ndarray, shape (L, p, m)
        ``markov[0] = D``, ``markov[k] = C A^(k-1) B``.
    method : str
        ``"prbs"``, ``"white"`` or ``"general"``.
    dt : float
        Fast (input) sample period, s.
    prbs_order : int or None
        PRBS order ``n`` (``"prbs"`` only).
    prbs_kind : str or None
        ``"inverse"`` or ``"plain"`` (``"prbs"`` only).
    period : int or None
        Input period in fast samples (``2m`` inverse, ``m`` plain).
    periods_used : float
        Number of steady-state input periods averaged (``"prbs"``); for the
        other methods the record length in periods of ``L`` samples.
    discarded : int
        Fast samples dropped at the start as transient.
    amplitude : float or None
        PRBS level ``a`` found in the data.
    input_offset : ndarray, shape (m,)
        Constant removed from the input (operating point).
    output_ratio : int or None
        Output period in fast ticks when the output is regular and slower
        than the input; ``None`` when single-rate or irregular.
    notes : tuple of str
        Warnings and choices made (e.g. ARX order).
    per_period : ndarray, shape (k, L, p, m), or None
        ``"prbs"``: the estimate of each of the ``k >= 2`` steady-state periods
        alone (for single-rate data their mean is ``markov``), when every period visits every
        residue; the spread gives the uncertainty band of the response.
    """

    markov: NDArray[np.float64]
    method: str
    dt: float
    prbs_order: int | None = None
    prbs_kind: str | None = None
    period: int | None = None
    periods_used: float = 0.0
    discarded: int = 0
    amplitude: float | None = None
    input_offset: NDArray[np.float64] = field(default_factory=lambda: np.zeros(1))
    output_ratio: int | None = None
    notes: tuple[str, ...] = ()
    per_period: NDArray[np.float64] | None = None


# --------------------------------------------------------------------------- helpers


def _as_2d(x: ArrayLike, name: str) -> NDArray[np.float64]:
    try:
        arr = real_array(x, name)  # complex data refused, not cast to its real part
    except TypeError as exc:
        if type(x).__name__ not in ("Record", "TimeResponseData"):
            raise
        raise TypeError(f"{name} must be a numeric array, got {type(x).__name__} (identify_record "
                        "takes a Record or a TimeResponseData by channel name)") from exc
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2 or arr.shape[0] == 0 or arr.shape[1] == 0:
        raise ValueError(f"{name} must have shape (N,) or (N, channels) with N > 0, "
                         f"got shape {np.shape(x)}")
    if arr.shape[0] < arr.shape[1]:
        raise ValueError(f"{name} has shape {arr.shape}: fewer samples than channels, it "
                         f"looks transposed (python-control's (channels, N) layout); vvtlab "
                         f"takes time along axis 0, (N, channels): pass {name}.T")
    if not np.all(np.isfinite(arr)):
        bad = int(np.argmax(~np.all(np.isfinite(arr), axis=1)))
        raise ValueError(f"{name} contains NaN or Inf (first at sample {bad}); remove or "
                         "interpolate them before identification")
    return arr


def _check_dt(dt: float) -> float:
    if isinstance(dt, bool) or not isinstance(dt, (int, float, np.floating, np.integer)):
        raise TypeError(f"dt must be a positive sample period in s, got {dt!r}")
    d = float(dt)
    if not (np.isfinite(d) and d > 0):
        raise ValueError(f"dt must be a positive sample period in s, got {dt!r}")
    return d


def _check_ticks(ticks: ArrayLike | None, n_fast: int, n_out: int) -> NDArray[np.int64] | None:
    if ticks is None:
        if n_out != n_fast:
            raise ValueError(f"y has {n_out} samples but u has {n_fast}; give output_times "
                             "(or output_ticks) when the output is sampled at its own rate")
        return None
    k = np.asarray(ticks)
    if k.ndim != 1 or k.shape[0] != n_out:
        raise ValueError(f"output_ticks must have shape ({n_out},) to match y, got {k.shape}")
    if not np.issubdtype(k.dtype, np.integer):
        if not np.all(np.isfinite(k)) or np.any(k != np.round(k)):
            raise ValueError("output_ticks must be integer indices into the fast grid")
        k = np.round(k)
    k = k.astype(np.int64)
    if np.any(np.diff(k) < 0):
        raise ValueError("output_ticks must be non-decreasing (event times strictly increasing)")
    if k.size and (k[0] < 0 or k[-1] >= n_fast):
        raise ValueError(f"output_ticks must lie in 0..{n_fast - 1} (the input's fast grid); "
                         f"got {k[0]}..{k[-1]}: output samples outside the input record")
    return k


def event_ticks(output_times: ArrayLike, *, dt: float, t0: float = 0.0,
                tol: float = 1e-9) -> NDArray[np.int64]:
    """Fast-grid tick at which each event-based output sample is used.

    Parameters
    ----------
    output_times : array_like, shape (K,)
        Event times in s, strictly increasing.
    dt : float
        Fast (controller) period, s.
    t0 : float, optional
        Time of fast tick 0, s.
    tol : float, optional
        Relative tolerance (fraction of ``dt``) within which an event counts as
        falling on a tick (protects against floating-point round-off).

    Returns
    -------
    ndarray of int64, shape (K,)
        ``ceil((t - t0) / dt)``: an event between two ticks is seen by the
        controller at the next tick at or after it (docs/conventions.md), and
        identification assigns it to that same tick, so the sample-and-hold
        delay becomes part of the identified fast-rate model (thesis Fig. 3-4).

    Raises
    ------
    ValueError
        If the times are not finite and strictly increasing, or ``dt <= 0``.

    Examples
    --------
    >>> from vvtlab.identification import event_ticks
    >>> event_ticks([0.0, 0.0166667, 0.0333333, 0.05], dt=0.005).tolist()
    [0, 4, 7, 10]
    """
    d = _check_dt(dt)
    t = np.asarray(output_times, dtype=float)
    if t.ndim != 1 or t.size == 0:
        raise ValueError(f"output_times must have shape (K,) with K > 0, got {t.shape}")
    if not np.all(np.isfinite(t)):
        raise ValueError("output_times contains NaN or Inf")
    if t.size > 1 and np.any(np.diff(t) <= 0):
        raise ValueError("output_times must be strictly increasing (s)")
    x = (t - float(t0)) / d
    return np.ceil(x - tol).astype(np.int64)


def _circ_xcorr(y: NDArray[np.float64], u: NDArray[np.float64]) -> NDArray[np.float64]:
    """Periodic cross-correlation ``R(tau) = (1/P) sum_k y(k) u(k - tau)``; y (P, p), u (P,).

    Computed as a zero-padded linear correlation at a fast FFT length (periods
    ``2(2^n - 1)`` are often awkward FFT sizes), folded back onto the period."""
    import scipy.fft as sfft

    P = y.shape[0]
    L = sfft.next_fast_len(2 * P, real=True)
    Y = sfft.rfft(y, n=L, axis=0)
    U = sfft.rfft(u, n=L)
    c = sfft.irfft(Y * np.conj(U)[:, None], n=L, axis=0)
    R = c[:P].copy()
    R[1:] += c[L - P + 1:]
    return np.asarray(R / P, dtype=float)


def _detect_prbs(u: NDArray[np.float64], prbs_order: int | None, kind: PrbsKind
                 ) -> tuple[int, str, int, float, float]:
    """Find (order, kind, period, amplitude, offset) of a one-channel PRBS record."""
    N = u.shape[0]
    lo, hi = float(np.min(u)), float(np.max(u))
    a = (hi - lo) / 2.0
    mid = (hi + lo) / 2.0
    if not a > 0:
        raise ValueError("u: the input is constant; a PRBS input with two levels is expected")
    two_level = np.all(np.minimum(np.abs(u - hi), np.abs(u - lo)) <= 1e-9 * max(1.0, abs(a)))
    if not two_level:
        raise ValueError("u: method 'prbs' needs a two-level PRBS input (thesis eq. 2.3/2.5); "
                         "use method='white' or 'general' for other inputs")
    v = np.where(u > mid, 1.0, -1.0)
    found: tuple[int, str] | None = None
    if prbs_order is not None:
        n = int(prbs_order)
        m = mseq_period(n)
        if kind == "auto":
            if N < 2 * m:
                if N >= m:
                    raise ValueError(f"u: record of {N} samples is shorter than one period of "
                                     f"the order-{n} inverse PRBS (2m = {2 * m} samples); "
                                     "record a whole period (pass kind='plain' if it is one "
                                     f"period of a plain PRBS, m = {m})")
                raise ValueError(f"u: record of {N} samples is shorter than one period of "
                                 f"the order-{n} PRBS (m = {m}, inverse period 2m = {2 * m} "
                                 "samples); record at least one whole period")
            kd = "inverse" if np.array_equal(v[m:], -v[:-m]) else "plain"
        else:
            kd = kind
        per = 2 * m if kd == "inverse" else m
        if N < per:
            raise ValueError(f"u: record of {N} samples is shorter than one period of the "
                             f"order-{n} {kd} PRBS ({per} samples); record at least one "
                             "whole period")
        ok = (np.array_equal(v[m:], -v[:-m]) if kd == "inverse"
              else (N < 2 * m or np.array_equal(v[m:], v[:-m])))
        if not ok:
            what = (f"neither an order-{n} inverse PRBS (u(k + m) = -u(k)) nor a plain one "
                    f"(period m)" if kind == "auto" else
                    f"not periodic like an order-{n} {kd} PRBS")
            raise ValueError(f"u: the input is {what}, m = {m}; check prbs_order")
        found = (n, kd)
    else:
        for n in range(2, 21):
            m = mseq_period(n)
            if N < 2 * m:
                break
            if kind in ("auto", "inverse") and np.array_equal(v[m:], -v[:-m]):
                found = (n, "inverse")
                break
            if kind in ("auto", "plain") and np.array_equal(v[m:], v[:-m]):
                found = (n, "plain")
                break
        if found is None:
            raise ValueError("u: no PRBS period found in the input (needs at least two "
                             "periods of m = 2**n - 1 samples of an m-sequence); pass "
                             "prbs_order, or use method='general'")
    n, kd = found
    m = mseq_period(n)
    period = 2 * m if kd == "inverse" else m
    if kd == "inverse":
        offset = float(np.mean(u[:period]))
    else:
        offset = mid
    # m-sequence check: periodic autocorrelation of one period (thesis eq. 2.8)
    w = (u[:period] - offset) / a
    r = np.fft.irfft(np.abs(np.fft.rfft(w)) ** 2, n=period) / period
    expect = np.full(period, -1.0 / m)
    expect[0] = 1.0
    if kd == "inverse":
        lags = np.arange(period)
        expect = np.where(lags % 2 == 1, 1.0 / m, -1.0 / m)
        expect[0], expect[m] = 1.0, -1.0
    if not np.allclose(r, expect, atol=1e-6):
        raise ValueError(f"u: the input has the period of an order-{n} PRBS but not the "
                         "autocorrelation of an m-sequence (eq. 2.8); it is not a PRBS of "
                         "that order")
    return n, kd, period, a, offset


def _output_ratio(ticks: NDArray[np.int64] | None) -> int | None:
    if ticks is None or ticks.size < 2:
        return None
    d = np.diff(ticks)
    if np.all(d == d[0]) and d[0] > 1:
        return int(d[0])
    return None


# --------------------------------------------------------------------------- PRBS


def markov_prbs(u: ArrayLike, y: ArrayLike, *, dt: float = 1.0,
                prbs_order: int | None = None, kind: PrbsKind = "auto",
                discard_periods: int | None = None,
                output_ticks: ArrayLike | None = None,
                output_offset: float | ArrayLike | None = None) -> MarkovEstimate:
    """Exact Markov parameters from steady-state periods of PRBS data (SPEC §2).

    Parameters
    ----------
    u : array_like, shape (N,), (N, 1) or (N, 2)
        Fast-rate PRBS input (plain m-sequence or inverse PRBS, any offset).
        Two columns: one inverse and one plain PRBS of the same order applied
        at the same time (e.g. ``r1`` and ``r2`` of the general setup), see Notes.
    y : array_like, shape (N, p), or (K, p) with ``output_ticks``
        Output, at every fast tick or only at ``output_ticks``.
    dt : float, optional
        Fast sample period, s (stored in the result).
    prbs_order : int, optional
        PRBS order ``n``; detected from the input's period when omitted.
    kind : {"auto", "inverse", "plain"}, optional
        PRBS kind; ``"auto"`` tells them apart by ``u(k + m) = -u(k)``.
    discard_periods : int, optional
        Whole input periods dropped at the start as transient.  Default: 1
        when the record holds at least two periods, else 0 (with a warning).
    output_ticks : array_like of int, shape (K,), optional
        Fast-grid index of each output sample (multi-rate data, see
        :func:`event_ticks`).
    output_offset : float or array_like, shape (p,), optional
        Known output operating point, subtracted before folding.  Default:
        none for the plain PRBS; estimated for the inverse PRBS (see Notes).

    Returns
    -------
    MarkovEstimate
        ``markov`` has ``m = 2**n - 1`` entries (the folded impulse response).

    Raises
    ------
    ValueError
        Record shorter than one period, input not a PRBS, NaN in the data,
        or slow output samples that do not visit every residue of the PRBS
        period (``gcd(p, m) > 1`` for an output every ``p`` ticks).

    Notes
    -----
    With the periodic cross-correlation ``R(tau)`` of one steady-state period
    (``(1/P) sum_k y(k) u(k - tau)``, ``P`` the input period), the plain
    m-sequence of level ``a`` and period ``m`` gives exactly

    ``M_tau = m / (a^2 (m + 1)) [R(tau) + sum_j R(j)]``

    and the inverse PRBS (period ``2m``, ``u(k + m) = -u(k)``)

    ``M_tau = m / (a^2 (m + 1)) [R(tau) + (-1)^tau sum_{j<m} (-1)^j R(j)]``,

    free of the ``O(1/m)`` bias of plain correlation.  What remains is the
    folding of the impulse response beyond one period,
    ``M_tau = g_tau + g_{tau+m} + ...`` (plain) or ``g_tau - g_{tau+m} + ...``
    (inverse), which costs low-frequency gain when ``m`` is short (thesis
    §2.4.5).  Periods are averaged to reduce noise.  The inverse PRBS rejects a
    constant output offset (the output mean is removed); the plain PRBS has a
    DC component, so ``y`` must be given as a deviation from its operating
    point.

    Multi-rate: every slow sample at tick ``k`` is assigned to the residue
    ``k mod m`` of one period (with the sign ``(-1)^(k div m)`` for the inverse
    PRBS, which is antiperiodic); samples of the same residue are averaged.
    This reconstructs one fast-rate steady-state period exactly when every
    residue is visited, which for a regular output every ``p`` ticks requires
    ``gcd(p, m) = 1`` and at least ``p`` periods of ``m`` samples (G. Zhu, 2000).
    Output offset with the inverse PRBS: ``y = y0 + s x_r`` (``s = ±1`` by half
    period), so ``y0`` is exact from any residue sampled in both halves (always
    for single-rate data or odd ``p``).  With an even ``p`` every residue is
    sampled in one half only and ``y0`` is not identifiable from the data; the
    mean of the slow samples is used then, which leaves a bias of order
    ``a |H(-1)| / m`` (negligible for low-pass plants sampled fast) — pass
    ``output_offset`` when it is known.

    Two simultaneous excitations: over the common period ``2m`` an inverse
    PRBS (antiperiodic) has only odd harmonics and a plain PRBS (period ``m``)
    only even ones, so correlating one steady-state ``2m`` period of ``y`` with
    either input cancels the other's response exactly; each column then gets
    its own formula above.  The slow output must visit every residue of ``2m``
    (``p`` odd), and ``y`` must be a deviation from its operating point.

    References
    ----------
    Z. Ren, thesis §2.2, eq. (2.1)-(2.8); G. Zhu, "Weighted multirate q-Markov
    Cover identification using PRBS", Math. Probl. Eng. 6 (2000) 201-224.

    Examples
    --------
    >>> import numpy as np, scipy.signal as sig, vvtlab as v
    >>> from vvtlab.identification import markov_prbs
    >>> u = v.inverse_prbs(7, periods=3)
    >>> y = sig.lfilter([0.0, 0.5], [1.0, -0.5], u)
    >>> est = markov_prbs(u, y, prbs_order=7)
    >>> (np.round(est.markov[:4, 0, 0], 6) + 0.0).tolist()  # + 0.0: no "-0.0"
    [0.0, 0.5, 0.25, 0.125]
    """
    d = _check_dt(dt)
    if kind not in ("auto", "inverse", "plain"):
        raise ValueError(f"kind must be one of 'auto', 'inverse', 'plain', got {kind!r}")
    U = _as_2d(u, "u")
    Y = _as_2d(y, "y")
    ticks = _check_ticks(output_ticks, U.shape[0], Y.shape[0])
    if prbs_order is not None and (isinstance(prbs_order, bool)
                                   or not isinstance(prbs_order, (int, np.integer))
                                   or not 2 <= int(prbs_order) <= 20):
        raise ValueError(f"prbs_order must be an integer in 2..20, got {prbs_order!r}")
    if U.shape[1] == 2:
        return _markov_prbs_pair(U, Y, ticks, d, prbs_order, discard_periods, output_offset)
    if U.shape[1] != 1:
        raise ValueError(f"u: method 'prbs' takes one input channel, or two (an inverse and "
                         f"a plain PRBS of the same order), got {U.shape[1]}; excite the "
                         "inputs in separate records or use method='general'")
    u1 = U[:, 0]
    N = u1.shape[0]
    n, kd, period, a, offset = _detect_prbs(u1, prbs_order, kind)
    m = mseq_period(n)
    n_per = N // period
    notes: list[str] = []
    if discard_periods is None:
        disc = 1 if n_per >= 2 else 0
        if disc == 0:
            msg = ("markov_prbs: only one input period recorded; it is used without "
                   "discarding a transient period (the estimate includes the start-up "
                   "transient)")
            warnings.warn(msg, RuntimeWarning, stacklevel=2)
            notes.append(msg)
    else:
        if isinstance(discard_periods, bool) or not isinstance(discard_periods,
                                                               (int, np.integer)) \
                or discard_periods < 0:
            raise ValueError(f"discard_periods must be a non-negative integer, got "
                             f"{discard_periods!r}")
        disc = int(discard_periods)
    if n_per - disc < 1:
        raise ValueError(f"u: record holds {n_per} whole period(s) of {period} samples; "
                         f"with discard_periods={disc} nothing is left")
    start, stop = disc * period, n_per * period
    w = (u1[start:start + period] - offset) / a  # unit-level one period (phase start)
    p = Y.shape[1]
    ratio = _output_ratio(ticks)
    sign_fold = kd == "inverse"
    if ticks is None:
        ys = Y[start:stop]
        kk = np.arange(start, stop)
    else:
        sel = (ticks >= start) & (ticks < stop)
        ys = Y[sel]
        kk = ticks[sel]
        if ys.shape[0] == 0:
            raise ValueError("output_times: no output sample falls in the steady-state "
                             "periods of the input")
    rel = kk - start
    res = rel % m
    sgn = np.where((rel // m) % 2 == 1, -1.0, 1.0) if sign_fold else np.ones(rel.shape)
    if output_offset is not None:
        y0 = np.broadcast_to(np.asarray(output_offset, dtype=float), (p,))
        if not np.all(np.isfinite(y0)):
            raise ValueError("output_offset must be finite")
        ys = ys - y0
    elif sign_fold:
        # y = y0 + s x_r: y0 is exact from residues sampled in both half periods
        pos, neg = sgn > 0, sgn < 0
        cp = np.bincount(res[pos], minlength=m)
        cn = np.bincount(res[neg], minlength=m)
        both = (cp > 0) & (cn > 0)
        if np.any(both):
            sp = np.stack([np.bincount(res[pos], weights=ys[pos, j], minlength=m)
                           for j in range(p)], axis=1)
            sn = np.stack([np.bincount(res[neg], weights=ys[neg, j], minlength=m)
                           for j in range(p)], axis=1)
            y0 = 0.5 * (sp[both] / cp[both, None] + sn[both] / cn[both, None]).mean(axis=0)
        else:
            y0 = ys.mean(axis=0)
            notes.append("output offset estimated by the mean of the slow samples (every "
                         "residue is sampled in one half period only): bias of order "
                         "a |H(-1)| / m; pass output_offset if it is known")
        ys = ys - y0
    count = np.bincount(res, minlength=m)
    missing = int(np.sum(count == 0))
    if missing:
        detail = ""
        if ratio is not None:
            g = math.gcd(ratio, m)
            if g > 1:
                detail = (f" The output comes every p = {ratio} fast ticks and gcd(p, m) = "
                          f"gcd({ratio}, {m}) = {g}, so only every {g}-th residue is ever "
                          f"sampled; choose a PRBS order with gcd(p, 2**n - 1) = 1 (p = 6 "
                          "needs odd n, p = 5 needs n not a multiple of 4) or another "
                          "output rate.")
            else:
                detail = (f" With an output every p = {ratio} ticks all residues need at "
                          f"least {ratio} periods of m = {m} samples after the discarded "
                          "transient; record more periods.")
        else:
            detail = (" The event-based output does not visit every residue of the period; "
                      "record more periods or use method='general'.")
        raise ValueError(f"output_times: the slow output samples visit {m - missing} of the "
                         f"{m} residues of the order-{n} PRBS period.{detail}")
    per_used = (stop - start) / period
    M, blocks, note = _fold_prbs(rel // period, res, sgn[:, None] * ys, m, w, a, sign_fold,
                                 round(per_used))
    if note:
        notes.append(note)
    return MarkovEstimate(markov=M, method="prbs", dt=d, prbs_order=n,
                          prbs_kind=kd, period=period, periods_used=float(per_used),
                          discarded=start, amplitude=a, input_offset=np.array([offset]),
                          output_ratio=ratio, notes=tuple(notes), per_period=blocks)


#: Pretest of the weakly excited term: the tail estimate replaces the exact one when the
#: two agree within this many standard errors (from the per-period spread).
WEAK_TERM_SE = 3.0


def _fold_prbs(blk: NDArray[np.int64], res: NDArray[np.int64], ys: NDArray[np.float64],
               m: int, w: NDArray[np.float64], a: float, sign_fold: bool, n_blocks: int
               ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None, str]:
    """Markov parameters ``(m, p, 1)`` from signed samples folded onto the m residues,
    the per-period estimates ``(k, m, p, 1)`` (``None`` if fewer than two periods or a
    period alone misses a residue) and a note.

    The exact formula's correction term ``T`` (inverse PRBS: ``sum (-1)^j R(j)``, the
    response at the Nyquist frequency; plain: ``sum R(j)``, at DC) is carried by the one
    harmonic the PRBS excites with power ``a^2 / m`` only, so its noise doubles the
    variance of every lag.  Where the response has died out (second half of the period)
    ``M_tau = 0`` gives ``T`` from many lags instead; it is used when it agrees with the
    exact ``T`` within ``WEAK_TERM_SE`` standard errors of their per-period difference
    (never on noise-free data, where the exact value is kept)."""
    p = ys.shape[1]
    k = max(int(n_blocks), 1)
    flat = np.minimum(blk, k - 1) * m + res
    cnt = np.bincount(flat, minlength=k * m).reshape(k, m).astype(float)
    acc = np.stack([np.bincount(flat, weights=ys[:, j], minlength=k * m)
                    for j in range(p)], axis=-1).reshape(k, m, p)
    x_all = acc.sum(axis=0) / cnt.sum(axis=0)[:, None]
    per_ok = k >= 2 and bool(np.all(cnt > 0))
    cols = [x_all] + ([acc[i] / cnt[i][:, None] for i in range(k)] if per_ok else [])
    X = np.concatenate(cols, axis=1)  # (m, p (1 + k))
    yper = np.concatenate([X, -X], axis=0) if sign_fold else X
    R = _circ_xcorr(yper, w)[:m]  # unit-level input
    alt = np.where(np.arange(m) % 2 == 0, 1.0, -1.0) if sign_fold else np.ones(m)
    T = alt @ R
    tail = slice(m // 2, m)
    T_tail = -(alt[tail] @ R[tail]) / (m - m // 2)
    c = m / (m + 1.0)
    note = ""
    T_use = T.copy()
    if per_ok:
        d = (T - T_tail)[p:].reshape(k, p)
        se = d.std(axis=0, ddof=1) / np.sqrt(k)
        dm = d.mean(axis=0)
        noisy = se > 1e-9 * np.abs(R[:, :p]).max(axis=0)  # noise-free data: keep exact
        ok = noisy & (np.abs(dm) <= WEAK_TERM_SE * se)
        if np.any(ok):
            T_use[:p] = np.where(ok, T_tail[:p], T[:p])
            what = "Nyquist" if sign_fold else "DC"
            note = (f"the weakly excited {what} term of the exact formula was taken from "
                    f"the second half of the period (agrees with the exact value within "
                    f"{WEAK_TERM_SE:g} standard errors; half the noise variance)")
    M = c * (R + alt[:, None] * T_use[None, :]) / a  # the input had level a, not 1
    main = M[:, :p, None]
    blocks = M[:, p:].reshape(m, k, p).transpose(1, 0, 2)[..., None] if per_ok else None
    return np.asarray(main, dtype=float), blocks, note


def _markov_prbs_pair(U: NDArray[np.float64], Y: NDArray[np.float64],
                      ticks: NDArray[np.int64] | None, d: float, prbs_order: int | None,
                      discard_periods: int | None,
                      output_offset: float | ArrayLike | None) -> MarkovEstimate:
    """Two simultaneous excitations: one inverse and one plain PRBS of the same order.

    Over the common period ``2m`` the inverse PRBS (antiperiodic) lives on the odd
    harmonics and the plain PRBS (period ``m``) on the even ones, so the two
    responses separate exactly: correlating one ``2m`` steady-state period of
    ``y`` with either input cancels the other's contribution identically."""
    N = U.shape[0]
    info = []
    for j in range(2):
        try:
            info.append(_detect_prbs(U[:, j], prbs_order, "auto"))
        except ValueError as exc:
            raise ValueError(f"u[:, {j}]: {exc}") from exc
    kinds = [i[1] for i in info]
    orders = [i[0] for i in info]
    if sorted(kinds) != ["inverse", "plain"] or orders[0] != orders[1]:
        raise ValueError("u: two simultaneous PRBS excitations must be one inverse and one "
                         "plain PRBS of the same order (they occupy the odd and the even "
                         f"harmonics of the 2m period); got {kinds[0]} order {orders[0]} "
                         f"and {kinds[1]} order {orders[1]} — use method='general'")
    n = orders[0]
    m = mseq_period(n)
    P = 2 * m
    if N < P:
        raise ValueError(f"u: record of {N} samples is shorter than one common period "
                         f"2m = {P} of the two order-{n} PRBS")
    n_per = N // P
    disc = (1 if n_per >= 2 else 0) if discard_periods is None else int(discard_periods)
    if disc < 0:
        raise ValueError(f"discard_periods must be a non-negative integer, got "
                         f"{discard_periods!r}")
    notes: list[str] = []
    if n_per - disc < 1:
        raise ValueError(f"u: record holds {n_per} whole period(s) of {P} samples; with "
                         f"discard_periods={disc} nothing is left")
    if disc == 0:
        notes.append("only one common period: no transient period discarded")
    start, stop = disc * P, n_per * P
    p = Y.shape[1]
    if ticks is None:
        ys, kk = Y[start:stop], np.arange(start, stop)
    else:
        sel = (ticks >= start) & (ticks < stop)
        ys, kk = Y[sel], ticks[sel]
    if output_offset is not None:
        ys = ys - np.broadcast_to(np.asarray(output_offset, dtype=float), (p,))
    res = (kk - start) % P
    count = np.bincount(res, minlength=P)
    missing = int(np.sum(count == 0))
    ratio = _output_ratio(ticks)
    if missing:
        extra = ""
        if ratio is not None and math.gcd(ratio, P) > 1:
            extra = (f" The output comes every p = {ratio} ticks and gcd(p, 2m) = "
                     f"{math.gcd(ratio, P)}: with an inverse and a plain PRBS together every "
                     "residue of 2m is needed, so p must be odd and coprime to m.")
        raise ValueError(f"output_times: the slow output samples visit {P - missing} of the "
                         f"{P} residues of the common 2m period.{extra}")
    acc = np.zeros((P, p))
    np.add.at(acc, res, ys)
    yper = acc / count[:, None]
    c = m / (m + 1.0)
    Ms = []
    for j in range(2):
        _, kd, _, a, off = info[j]
        w = (U[start:start + P, j] - off) / a
        R = _circ_xcorr(yper, w)
        if kd == "inverse":
            alt = np.where(np.arange(m) % 2 == 0, 1.0, -1.0)
            Mj = c * (R[:m] + alt[:, None] * (alt @ R[:m])[None, :])
        else:
            Mj = c * (R[:m] + R[:m].sum(axis=0)[None, :])
        Ms.append(Mj / a)
    M = np.stack(Ms, axis=2)
    notes.append("two excitations: inverse and plain PRBS separated on odd/even harmonics; "
                 "the plain PRBS has a DC component, so y must be a deviation from the "
                 "operating point (or pass output_offset)")
    return MarkovEstimate(markov=M, method="prbs", dt=d, prbs_order=n,
                          prbs_kind="+".join(kinds), period=P,
                          periods_used=float((stop - start) / P), discarded=start,
                          amplitude=float(info[0][3]),
                          input_offset=np.array([info[0][4], info[1][4]]),
                          output_ratio=ratio, notes=tuple(notes))


# --------------------------------------------------------------------------- white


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
    d = _check_dt(dt)
    U = _as_2d(u, "u")
    Y = _as_2d(y, "y")
    L = _check_count(n_markov, "n_markov")
    ticks = _check_ticks(output_ticks, U.shape[0], Y.shape[0])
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
                          input_offset=u0, output_ratio=_output_ratio(ticks))


# --------------------------------------------------------------------------- general


def _check_count(n: object, name: str, lo: int = 1) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or int(n) < lo:
        raise ValueError(f"{name} must be an integer >= {lo}, got {n!r}")
    return int(n)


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
    d = _check_dt(dt)
    U = _as_2d(u, "u")
    Y = _as_2d(y, "y")
    L = _check_count(n_markov, "n_markov")
    lo = _check_count(arx_order, "arx_order")
    ticks = _check_ticks(output_ticks, U.shape[0], Y.shape[0])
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
        for k in range(L):
            acc = b[k].copy() if k <= lo else np.zeros((p, m))
            for i in range(1, min(k, lo) + 1):
                acc += a_[i - 1] @ M[k - i]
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
                          input_offset=U.mean(axis=0), output_ratio=_output_ratio(ticks),
                          notes=tuple(notes))

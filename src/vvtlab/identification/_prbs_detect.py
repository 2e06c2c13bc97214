"""PRBS recognition: order, kind, period, level and offset of a recorded input.

Orders are those of the m-sequence taps table (:data:`vvtlab.signals.MSEQ_TAPS`).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import NDArray

from vvtlab.signals import MSEQ_TAPS, mseq_period

__all__ = ["PRBS_ORDERS", "PrbsKind", "circ_xcorr", "detect_prbs"]

PrbsKind = Literal["auto", "inverse", "plain"]
#: PRBS orders vvtlab generates and recognizes: the taps table's.
PRBS_ORDERS = range(min(MSEQ_TAPS), max(MSEQ_TAPS) + 1)


def circ_xcorr(y: NDArray[np.float64], u: NDArray[np.float64]) -> NDArray[np.float64]:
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


def detect_prbs(u: NDArray[np.float64], prbs_order: int | None, kind: PrbsKind
                ) -> tuple[int, str, int, float, float]:
    """Find (order, kind, period, amplitude, offset) of a one-channel PRBS record.

    Stages: two levels -> the order and kind (checked when given, else the shortest
    period found) -> the offset -> the m-sequence autocorrelation (thesis eq. 2.8).
    """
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
    n, kd = (_search_order(v, kind) if prbs_order is None
             else _check_order(v, int(prbs_order), kind))
    m = mseq_period(n)
    period = 2 * m if kd == "inverse" else m
    offset = float(np.mean(u[:period])) if kd == "inverse" else mid
    _check_autocorrelation((u[:period] - offset) / a, n, kd)
    return n, kd, period, a, offset


def _check_order(v: NDArray[np.float64], n: int, kind: PrbsKind) -> tuple[int, str]:
    """The given order: the kind (told apart by ``u(k + m) = -u(k)`` for ``"auto"``),
    a whole period recorded, and the record periodic like that PRBS."""
    N = v.shape[0]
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
    return n, kd


def _search_order(v: NDArray[np.float64], kind: PrbsKind) -> tuple[int, str]:
    """The lowest order of the taps table whose period the record repeats twice."""
    N = v.shape[0]
    for n in PRBS_ORDERS:
        m = mseq_period(n)
        if N < 2 * m:
            break
        if kind in ("auto", "inverse") and np.array_equal(v[m:], -v[:-m]):
            return n, "inverse"
        if kind in ("auto", "plain") and np.array_equal(v[m:], v[:-m]):
            return n, "plain"
    raise ValueError("u: no PRBS period found in the input (needs at least two "
                     "periods of m = 2**n - 1 samples of an m-sequence); pass "
                     "prbs_order, or use method='general'")


def _check_autocorrelation(w: NDArray[np.float64], n: int, kd: str) -> None:
    """Periodic autocorrelation of one unit-level period ``w`` is an m-sequence's (2.8)."""
    period, m = w.shape[0], mseq_period(n)
    r = circ_xcorr(w[:, None], w)[:, 0]  # padded FFT: the period 2^n - 1 is awkward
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

"""PRBS and inverse PRBS: thesis §2.2, eq. (2.3)-(2.8), Table 2-1."""

from __future__ import annotations

import numpy as np
import pytest

import vvtlab as v
from vvtlab.signals import MSEQ_TAPS, mseq_period

ORDERS = list(range(2, 21))


def _prime_factors(n: int) -> set[int]:
    out, p = set(), 2
    while p * p <= n:
        while n % p == 0:
            out.add(p)
            n //= p
        p += 1
    if n > 1:
        out.add(n)
    return out


def _circular_autocorr_sums(u: np.ndarray) -> np.ndarray:
    """sum_k u(k+tau) u(k) over one period, every tau, exact for integer-valued u."""
    f = np.fft.rfft(u)
    return np.fft.irfft(f * np.conj(f), n=u.size)


def test_table_2_1_taps_are_the_thesis_taps() -> None:
    # Thesis Table 2-1: non-zero coefficients a_i for n = 2..11.
    table_2_1 = {2: (1, 2), 3: (2, 3), 4: (3, 4), 5: (3, 5), 6: (5, 6), 7: (4, 7),
                 8: (2, 3, 4, 8), 9: (5, 9), 10: (7, 10), 11: (9, 11)}
    for n, taps in table_2_1.items():
        assert MSEQ_TAPS[n] == taps


@pytest.mark.parametrize("order", ORDERS)
def test_mseq_is_maximal_length(order: int) -> None:
    m = 2**order - 1
    s = v.mseq(order)
    assert s.shape == (m,) and mseq_period(order) == m
    # an m-sequence has 2^(n-1) ones and 2^(n-1) - 1 zeros per period
    assert int(s.sum()) == 2 ** (order - 1)
    # the recursion continued past one period reproduces it: period divides m ...
    taps = MSEQ_TAPS[order]
    ext = np.concatenate([s, np.zeros(order, dtype=np.int8)])
    for k in range(m, m + order):
        ext[k] = np.bitwise_xor.reduce([ext[k - t] for t in taps])
    assert np.array_equal(ext[m:], s[:order])
    # ... and no proper divisor of m is a period (checked at every maximal divisor m/p)
    for p in _prime_factors(m):
        d = m // p
        if d >= 1 and d < m:
            assert not np.array_equal(np.roll(s, d), s), f"period {d} < m"


def test_mseq_start_follows_eq_2_3() -> None:
    # û(0) = 1, û(-1..-n) = 0 -> û(1..n-?) from the recursion; n = 3, taps (2, 3):
    # û(1) = û(-1)^û(-2) = 0, û(2) = û(0)^û(-1) = 1, û(3) = û(1)^û(0) = 1, ...
    assert v.mseq(3).tolist() == [1, 0, 1, 1, 1, 0, 0]


@pytest.mark.parametrize("order", ORDERS)
def test_inverse_prbs_eq_2_7_and_2_8_exactly(order: int) -> None:
    m = 2**order - 1
    u = v.inverse_prbs(order, amplitude=1.0)
    assert u.shape == (2 * m,)
    assert set(np.unique(u).tolist()) <= {-1.0, 1.0}
    # u(k + m) = -u(k)
    assert np.array_equal(u[m:], -u[:m])
    # (2.7): mean over a period is exactly 0
    assert int(u.sum()) == 0
    # (2.8): 2m R_uu(tau) = 2m a^2 (tau=0), -2m a^2 (tau=m), -2a^2 (even), +2a^2 (odd)
    sums = np.rint(_circular_autocorr_sums(u)).astype(np.int64)
    expect = np.where(np.arange(2 * m) % 2 == 0, -2, 2)
    expect[0], expect[m] = 2 * m, -2 * m
    assert np.array_equal(sums, expect)


@pytest.mark.parametrize("order", [2, 5, 9])
def test_inverse_prbs_autocorrelation_scales_with_amplitude(order: int) -> None:
    a, m = 2.5, 2**order - 1
    u = v.inverse_prbs(order, amplitude=a)
    lags = np.arange(2 * m)
    r = np.array([np.mean(np.roll(u, -tau) * u) for tau in lags])
    expect = np.where(lags % 2 == 0, -a * a / m, a * a / m)
    expect[0], expect[m] = a * a, -a * a
    np.testing.assert_allclose(r, expect, rtol=0, atol=1e-12)


def test_inverse_prbs_length_of_the_thesis_bench_signal() -> None:
    # SPEC §2: n = 13, two periods of 2m = 16382 samples -> 81.9 s at 5 ms
    assert len(v.inverse_prbs(13, periods=2)) == 32764


@pytest.mark.parametrize("order", [3, 8, 12])
def test_plain_prbs_autocorrelation(order: int) -> None:
    m = 2**order - 1
    u = v.prbs(order)
    sums = np.rint(_circular_autocorr_sums(u)).astype(np.int64)
    expect = np.full(m, -1)
    expect[0] = m
    assert np.array_equal(sums, expect)


def test_offset_periods_and_amplitude() -> None:
    u = v.inverse_prbs(4, amplitude=3.0, periods=3, offset=-20.0)
    assert u.size == 3 * 30
    assert set(np.unique(u).tolist()) == {-23.0, -17.0}
    assert np.array_equal(u[:30], u[30:60])


@pytest.mark.parametrize("bad", [1, 21, 0, -3])
def test_bad_order_names_the_argument(bad: int) -> None:
    with pytest.raises(ValueError, match="order"):
        v.inverse_prbs(bad)


def test_bad_amplitude_and_periods() -> None:
    with pytest.raises(ValueError, match="amplitude"):
        v.prbs(5, amplitude=-1.0)
    with pytest.raises(ValueError, match="amplitude"):
        v.inverse_prbs(5, amplitude=float("nan"))
    with pytest.raises(ValueError, match="periods"):
        v.inverse_prbs(5, periods=0)
    with pytest.raises(TypeError, match="order"):
        v.mseq(5.0)  # type: ignore[arg-type]

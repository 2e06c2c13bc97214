"""Maximum-length sequences, PRBS and inverse PRBS (thesis §2.2, eq. 2.1-2.8)."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from vvtlab._validate import check_integer, check_number, check_positive, check_samples

__all__ = ["MSEQ_TAPS", "inverse_prbs", "mseq", "mseq_period", "prbs"]

#: Non-zero coefficients ``a_i`` of the PRBS polynomial for each order ``n``:
#: the m-sequence obeys ``u(k) = XOR_{i in taps} u(k - i)``.  Orders 2..11 are
#: thesis Table 2-1; orders 12..20 are maximal-length tap sets (primitive
#: polynomials), each one proven maximal by ``tests/test_prbs.py`` rather
#: than trusted.
MSEQ_TAPS: dict[int, tuple[int, ...]] = {
    2: (1, 2),
    3: (2, 3),
    4: (3, 4),
    5: (3, 5),
    6: (5, 6),
    7: (4, 7),
    8: (2, 3, 4, 8),
    9: (5, 9),
    10: (7, 10),
    11: (9, 11),
    12: (1, 4, 6, 12),
    13: (1, 3, 4, 13),
    14: (1, 3, 5, 14),
    15: (14, 15),
    16: (4, 13, 15, 16),
    17: (14, 17),
    18: (11, 18),
    19: (1, 2, 6, 19),
    20: (17, 20),
}

_MIN_ORDER = min(MSEQ_TAPS)
_MAX_ORDER = max(MSEQ_TAPS)


def _check_order(order: object, func: str) -> int:
    # the range is the taps table's, nowhere typed again
    return check_integer(order, f"{func}: order", lo=_MIN_ORDER, hi=_MAX_ORDER)


def _check_periods(periods: object, func: str) -> int:
    return check_integer(periods, f"{func}: periods", lo=1)


def _check_amplitude(amplitude: float, func: str) -> float:
    return check_positive(amplitude, f"{func}: amplitude")


def mseq_period(order: int) -> int:
    """Period ``m = 2**order - 1`` of the m-sequence of the given order."""
    return (1 << _check_order(order, "mseq_period")) - 1


@lru_cache(maxsize=32)
def _mseq_cached(order: int) -> bytes:
    taps = MSEQ_TAPS[order]
    m = (1 << order) - 1
    # state bit j holds u(k-1-j); u(-1..-n) = 0 and u(0) = 1 (thesis eq. 2.3).
    out = bytearray(m)
    out[0] = 1
    state = 1  # u(0) in bit 0 after the first step
    mask = (1 << order) - 1
    tap_bits = [t - 1 for t in taps]
    for k in range(1, m):
        bit = 0
        for tb in tap_bits:
            bit ^= (state >> tb) & 1
        out[k] = bit
        state = ((state << 1) | bit) & mask
    return bytes(out)


def mseq(order: int) -> NDArray[np.int8]:
    """One period of the maximum-length sequence of the given order.

    Parameters
    ----------
    order : int
        PRBS order ``n``, 2..20.

    Returns
    -------
    ndarray of int8, shape (2**n - 1,)
        The 0/1 sequence ``û(0), ..., û(m-1)`` with ``û(0) = 1``.

    Raises
    ------
    ValueError
        If ``order`` is outside 2..20.

    Notes
    -----
    Thesis eq. (2.3): ``û(k) = ⊕_{i} a_i û(k-i)`` over the taps of Table 2-1
    (orders 2..11) or :data:`MSEQ_TAPS` (orders 12..20), with ``û(0) = 1``
    and ``û(-1) = ... = û(-n) = 0``.  The period is ``m = 2**n - 1`` and a
    period holds ``2**(n-1)`` ones.

    Examples
    --------
    >>> import vvtlab as v
    >>> v.mseq(3).tolist()
    [1, 0, 1, 1, 1, 0, 0]
    """
    n = _check_order(order, "mseq")
    return np.frombuffer(_mseq_cached(n), dtype=np.int8).copy()


def prbs(order: int, amplitude: float = 1.0, periods: int = 1,
         offset: float = 0.0) -> NDArray[np.float64]:
    """Plain (non-inverse) PRBS: the m-sequence mapped to ``±amplitude``.

    Parameters
    ----------
    order : int
        PRBS order ``n``, 2..20; period ``m = 2**n - 1`` samples.
    amplitude : float, optional
        Level ``a > 0``: ``û = 1 -> +a``, ``û = 0 -> -a``.
    periods : int, optional
        Number of whole periods.
    offset : float, optional
        Constant added to every sample (e.g. the operating point, °CA).

    Returns
    -------
    ndarray, shape (periods * m,)

    Notes
    -----
    ``u(k) = offset - a + 2 a û(k)``; mean ``offset + a/m``; periodic
    autocorrelation of ``u - offset``: ``a²`` at lag 0 and ``-a²/m`` elsewhere.

    Examples
    --------
    >>> import vvtlab as v
    >>> v.prbs(3, amplitude=2.0).tolist()
    [2.0, -2.0, 2.0, 2.0, 2.0, -2.0, -2.0]
    """
    n = _check_order(order, "prbs")
    a = _check_amplitude(amplitude, "prbs")
    p = _check_periods(periods, "prbs")
    check_samples(float(p) * ((1 << n) - 1), "prbs", f"order {n} x {p} periods")
    off = check_number(offset, "prbs: offset")
    one = (-a + 2.0 * a * mseq(n).astype(np.float64))
    return np.tile(one, p) + off


def inverse_prbs(order: int, amplitude: float = 1.0, periods: int = 1,
                 offset: float = 0.0) -> NDArray[np.float64]:
    """Inverse PRBS (thesis eq. 2.4-2.6), period ``2m``.

    Parameters
    ----------
    order : int
        PRBS order ``n``, 2..20; ``m = 2**n - 1``.
    amplitude : float, optional
        Level ``a > 0`` (signal takes the values ``±a``).
    periods : int, optional
        Number of whole periods of length ``2m``.
    offset : float, optional
        Constant added to every sample.

    Returns
    -------
    ndarray, shape (periods * 2 * m,)

    Notes
    -----
    With ``s(k) = a`` for even and ``-a`` for odd ``k`` (2.4),
    ``u(k) = s(k) ⊗ (-a + 2 a û(k))`` (2.5), where ``⊗`` gives ``-a`` for equal
    and ``+a`` for unequal operands (2.6).  Then ``u(k + m) = -u(k)``, the mean
    over a period is 0 (2.7) and the periodic autocorrelation is (2.8):
    ``a²`` at lag 0, ``-a²`` at lag ``m``, ``-a²/m`` at other even lags and
    ``+a²/m`` at odd lags.

    References
    ----------
    Z. Ren, *System Identification and Control Design for Internal Combustion
    Engine Variable Valve Timing Systems*, §2.2.

    Examples
    --------
    >>> import vvtlab as v
    >>> len(v.inverse_prbs(13, periods=2))
    32764
    """
    n = _check_order(order, "inverse_prbs")
    a = _check_amplitude(amplitude, "inverse_prbs")
    p = _check_periods(periods, "inverse_prbs")
    check_samples(2.0 * p * ((1 << n) - 1), "inverse_prbs", f"order {n} x {p} periods")
    m = (1 << n) - 1
    u_hat = np.tile(mseq(n), 2)  # 2m samples of the m-periodic sequence
    s_pos = (np.arange(2 * m) % 2) == 0  # s(k) = +a
    v_pos = u_hat == 1  # -a + 2a û = +a
    one = np.where(s_pos == v_pos, -a, a)
    return np.tile(one, p) + check_number(offset, "inverse_prbs: offset")

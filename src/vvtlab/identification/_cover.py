"""q-Markov COVER realization (Liu & Skelton; SPEC §3.1) with order selection."""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from vvtlab._validate import check_integer
from vvtlab.identification._memo import Recent, digest

__all__ = ["CoverRealization", "qmarkov_cover", "suggest_order"]


@dataclass(frozen=True)
class CoverRealization:
    """Result of :func:`qmarkov_cover`.

    Attributes
    ----------
    model : control.StateSpace
        Discrete realization ``(A, B, C, D)`` of the chosen order.
    singular_values : ndarray, shape (q p,)
        Eigenvalues of the data matrix ``D_q``, sorted decreasingly (the
        "Markov singular values" of thesis Fig. 3-13).
    suggested_order : int
        Order at the largest gap of ``singular_values`` (log scale).
    order : int
        Order used for ``model``.
    q : int
        Number of Markov parameters matched.
    """

    model: control.StateSpace
    singular_values: NDArray[np.float64]
    suggested_order: int
    order: int
    q: int


def suggest_order(singular_values: ArrayLike, *, max_order: int | None = None,
                  floor: float = 1e-12) -> int:
    """Order at the largest gap between consecutive sorted singular values.

    Parameters
    ----------
    singular_values : array_like, shape (k,)
        Non-negative values sorted decreasingly.
    max_order : int, optional
        Largest order considered.
    floor : float, optional
        Values below ``floor * max`` are treated as numerical zero (a rank
        deficient data matrix then suggests its rank).

    Returns
    -------
    int
        ``n`` maximising ``log(s_n / s_{n+1})``.

    Examples
    --------
    >>> from vvtlab.identification import suggest_order
    >>> suggest_order([10.0, 5.0, 0.01, 0.005])
    2
    """
    s = np.asarray(singular_values, dtype=float).ravel()
    if s.size == 0:
        raise ValueError("singular_values must not be empty")
    if s[0] <= 0:
        return 1
    s = np.maximum(s, floor * s[0])
    kmax = s.size - 1 if max_order is None else min(int(max_order), s.size - 1)
    if kmax < 1:
        return 1
    gaps = np.log(s[:kmax]) - np.log(s[1:kmax + 1])
    return int(np.argmax(gaps)) + 1


def qmarkov_cover(markov: ArrayLike, q: int, order: int | None = None, *, dt: float = 1.0,
                  W: ArrayLike | None = None, covariance_lags: int | None = None,
                  ) -> CoverRealization:
    """q-Markov COVER: a stable realization matching ``q`` Markov and covariance parameters.

    Parameters
    ----------
    markov : array_like, shape (L, p, m)
        Markov parameters ``M_0 = D, M_k = C A^(k-1) B`` (``L >= q``; more
        entries improve the covariance parameters).
    q : int
        Number of Markov parameters to match (``M_0 .. M_(q-1)``), ``q >= 2``.
    order : int, optional
        State dimension; default the suggested order (largest gap).
    dt : float, optional
        Sample period of the model, s.
    W : array_like, shape (m, m), optional
        Covariance of the white input (default identity).
    covariance_lags : int, optional
        Markov parameters used to form the output covariances (default all).

    Returns
    -------
    CoverRealization

    Raises
    ------
    ValueError
        Bad shapes, ``q < 2``, ``order`` outside ``1 .. (q-1) p``, or non-finite
        Markov parameters.

    Notes
    -----
    For white input of covariance ``W`` the output covariances are
    ``R_i = sum_k M_(k+i) W M_k^T``.  With ``H_q`` the block lower-triangular
    Toeplitz matrix of ``M_0..M_(q-1)`` and ``R_q`` the block Toeplitz matrix of
    ``R_0..R_(q-1)``, the data matrix

    ``D_q = R_q - H_q (I (x) W) H_q^T = O_q X O_q^T``

    equals ``Hk (I (x) W) Hk^T`` for the block Hankel matrix
    ``Hk[i, k] = M_(i+k+1)`` (computed that way: positive semidefinite by
    construction, and exactly rank ``n`` for order-``n`` data even when the
    covariance sums are truncated).  With ``D_q = U S U^T``,
    ``P = U_n S_n^(1/2)``, ``C`` is the first block row of ``P`` and
    ``[B A] = P_(q-1)^+ [M_1; ..; M_(q-1) | P rows 2..q]``, ``D = M_0``.

    References
    ----------
    K. Liu, R. E. Skelton, "Q-Markov covariance equivalent realization and its
    application to flexible structure identification", J. Guidance, Control,
    and Dynamics 16(2) (1993); thesis §3.2.

    Examples
    --------
    >>> import numpy as np
    >>> from vvtlab.identification import qmarkov_cover
    >>> M = np.array([0.0] + [0.5 * 0.9 ** k for k in range(200)])[:, None, None]
    >>> r = qmarkov_cover(M, 10, 1)
    >>> float(np.round(r.model.A[0, 0], 10))
    0.9
    """
    Mk = np.asarray(markov, dtype=float)
    if Mk.ndim == 1:
        Mk = Mk[:, None, None]
    if Mk.ndim != 3:
        raise ValueError(f"markov must have shape (L, p, m), got {Mk.shape}")
    if not np.all(np.isfinite(Mk)):
        raise ValueError("markov contains NaN or Inf")
    L, p, m = Mk.shape
    q = check_integer(q, "qmarkov_cover: q (number of Markov parameters)", lo=2)
    if L < q + 1:
        raise ValueError(f"markov holds {L} Markov parameters; q = {q} needs at least {q + 1}")
    Lc = L if covariance_lags is None else int(covariance_lags)
    if Lc < q + 1 or Lc > L:
        raise ValueError(f"covariance_lags must be in {q + 1}..{L}, got {covariance_lags!r}")
    Wm = np.eye(m) if W is None else np.asarray(W, dtype=float)
    if Wm.shape != (m, m):
        raise ValueError(f"W must have shape ({m}, {m}), got {Wm.shape}")
    K = Lc - q  # Hankel block columns: M_(i+k+1), i < q, k < K  -> index up to Lc - 1
    # block Hankel (q p) x (K m)
    idx = np.arange(q)[:, None] + np.arange(K)[None, :] + 1
    Hk = Mk[idx]  # (q, K, p, m)
    Hk = Hk.transpose(0, 2, 1, 3).reshape(q * p, K * m)
    if not np.allclose(Wm, np.eye(m)):
        try:
            Lw = np.linalg.cholesky(Wm)
        except np.linalg.LinAlgError as exc:
            raise ValueError("W must be symmetric positive definite") from exc
        Hk = (Hk.reshape(q * p, K, m) @ Lw).reshape(q * p, K * m)
    Uu, sv = _factor(Hk)
    S = sv ** 2
    nmax = (q - 1) * p
    sugg = suggest_order(S, max_order=nmax, floor=1e-26)
    n = sugg if order is None else order
    n = check_integer(n, f"qmarkov_cover: order ((q - 1) * p = {nmax} for q = {q})", lo=1,
                      hi=nmax)
    if sv[n - 1] <= 1e-13 * max(sv[0], 1e-300):
        raise ValueError(f"order {n} exceeds the rank of the data matrix (singular values "
                         f"beyond {int(np.sum(sv > 1e-13 * sv[0]))} are numerically zero); "
                         "choose a lower order")
    P = Uu[:, :n] * np.sqrt(S[:n])[None, :]
    C = P[:p]
    Pq1 = P[: (q - 1) * p]
    rhs = np.hstack([Mk[1:q].reshape((q - 1) * p, m), P[p:]])
    BA, *_ = np.linalg.lstsq(Pq1, rhs, rcond=None)
    B = BA[:, :m]
    A = BA[:, m:]
    D = Mk[0]
    sys = control.StateSpace(A, B, C, D, float(dt))
    return CoverRealization(model=sys, singular_values=S, suggested_order=sugg, order=n, q=q)


#: The last few factorizations of block Hankel matrices: the candidate orders of an order
#: selection (and of each of its folds) realize the same Markov estimate, so its SVD is
#: computed once, not once per order (the same floats).
_FACTORS: Recent[tuple[NDArray[np.float64], NDArray[np.float64]]] = Recent(8)


def _factor(Hk: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Left singular vectors and singular values of ``Hk`` (remembered, see _FACTORS)."""
    key = digest(Hk)
    hit = _FACTORS.get(key)
    if hit is not None:
        return hit
    # eigen-decomposition of D_q = Hk Hk^T via the SVD of Hk (better conditioned than
    # forming D_q); a wide Hk (long PRBS periods) is first compressed by a QR of Hk^T
    # (Hk = R^T Q^T, same left singular vectors and values), O(K (q p)^2)
    # A very wide Hk (K m > 2e6 entries per row block, e.g. order-15+ PRBS periods)
    # uses the Gram matrix D_q itself: eigenvalues below ~1e-16 of the largest lose
    # accuracy there, far below the noise floor of such records.
    if Hk.shape[1] * Hk.shape[0] > 2e6 and Hk.shape[1] > 4 * Hk.shape[0]:
        Dq = Hk @ Hk.T
        S_, V_ = np.linalg.eigh(0.5 * (Dq + Dq.T))
        idx_ = np.argsort(S_)[::-1]
        Uu = V_[:, idx_]
        sv = np.sqrt(np.maximum(S_[idx_], 0.0))
    elif Hk.shape[1] > 4 * Hk.shape[0]:
        Rt = np.asarray(np.linalg.qr(Hk.T, mode="r"), dtype=float).T
        Uu, sv, _ = np.linalg.svd(Rt, full_matrices=False)
    else:
        Uu, sv, _ = np.linalg.svd(Hk, full_matrices=False)
    Uu.flags.writeable = sv.flags.writeable = False  # shared by every caller
    _FACTORS.put(key, (Uu, sv))
    return Uu, sv

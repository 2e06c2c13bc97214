"""numba-compiled block recursions of :mod:`vvtlab.identification._pem` (optional extra
``fast``: imported only when :func:`vvtlab.identification._pem.refine` runs and numba
imports; without numba the numpy code of ``_pem`` runs, and it stays the reference).

Two kernels, each one call per evaluation instead of a few dozen ``lfilter`` calls and
their numpy glue (the per-call overhead is what costs at a few hundred samples):

- :func:`regressors`: the columns of ``_pem.regressors`` (the residual's linear system);
- :func:`sensitivities`: ``_pem.output_sensitivity`` and ``_pem._columns_gradient``
  at once (the Jacobian's two variable-projection terms).

They evaluate the same expressions as the numpy code (``_pem._unit_sensitivity``'s
docstring derives them): per block ``P = [z^-1 u, delta] / den`` and ``Q = z^-1 P /
den`` by the plain recursion, then the same linear combinations of ``P``, ``Q`` and
their delays; only the rounding order differs (``tests/test_identification_refine.py``
checks agreement to ``1e-12`` of scale).  ``cache=True``: the machine code is cached on
disk beside this file and numba checks it against this file's source, which calls
nothing else of vvtlab.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["regressors", "sensitivities", "simulate"]


@numba.njit(cache=True, nogil=True)
def _filter(a1: float, a0: float, s: int, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``P = X / den`` and ``Q = z^-1 P / den``, ``den = 1 + a1 z^-1 + a0 z^-2`` (2x2
    block) or ``1 - a1 z^-1`` (1x1 block, ``a1`` the pole), column by column."""
    N, k = X.shape
    P = np.zeros((N, k))
    Q = np.zeros((N, k))
    for c in range(k):
        if s == 2:
            p1 = p2 = q1 = q2 = 0.0
            for t in range(N):
                pt = X[t, c] - a1 * p1 - a0 * p2
                qt = p1 - a1 * q1 - a0 * q2
                P[t, c], Q[t, c] = pt, qt
                p2, p1, q2, q1 = p1, pt, q1, qt
        else:
            p1 = q1 = 0.0
            for t in range(N):
                pt = X[t, c] + a1 * p1
                qt = p1 + a1 * q1
                P[t, c], Q[t, c] = pt, qt
                p1, q1 = pt, qt
    return P, Q


@numba.njit(cache=True, nogil=True)
def regressors(th: np.ndarray, sizes: np.ndarray, C: np.ndarray, X: np.ndarray,
               U: np.ndarray, mf: int) -> np.ndarray:
    """``_pem.regressors(th, sizes, C, U, feedthrough_inputs=mf)``; ``X`` is
    ``_pem._drive(U)``, ``sizes`` an integer array."""
    N, m = U.shape
    p = C.shape[0]
    n = 0
    for s in sizes:
        n += s
    ox = n * m + p * mf
    Phi = np.zeros((N, p, ox + n))
    i = 0
    for s in sizes:
        a1 = th[i]
        a0 = th[i + 1] if s == 2 else 0.0
        P, _ = _filter(a1, a0, s, X)
        if s != 2:
            a1 = 0.0
        for r in range(p):
            c1 = C[r, i]
            c2 = C[r, i + 1] if s == 2 else 0.0
            for t in range(N):
                for k in range(m + 1):
                    f1 = P[t, k]
                    f2 = P[t - 1, k] if t > 0 else 0.0
                    if s == 2:
                        v0 = c1 * f1 - c2 * a0 * f2
                        v1 = c2 * f1 + (c1 + c2 * a1) * f2
                        if k < m:
                            Phi[t, r, i * m + k] = v0
                            Phi[t, r, (i + 1) * m + k] = v1
                        else:
                            Phi[t, r, ox + i] = v0
                            Phi[t, r, ox + i + 1] = v1
                    elif k < m:
                        Phi[t, r, i * m + k] = c1 * f1
                    else:
                        Phi[t, r, ox + i] = c1 * f1
        i += s
    for r in range(p):
        for j in range(mf):
            for t in range(N):
                Phi[t, r, n * m + r * mf + j] = U[t, j]
    return Phi


@numba.njit(cache=True, nogil=True)
def sensitivities(th: np.ndarray, sizes: np.ndarray, C: np.ndarray, X: np.ndarray,
                  B: np.ndarray, x0: np.ndarray, r_meas: np.ndarray, r_rest: np.ndarray,
                  rest_w: float, free_c: bool
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(dY, dR, TB, TX)``: ``_pem.output_sensitivity``'s ``dY``, ``dR`` (every fast
    tick) and ``_pem._columns_gradient``'s rows against the ``B`` columns (``TB``,
    ``n m`` of them) and the ``x0`` columns (``TX``, ``n``).  ``r_meas`` and ``r_rest``
    (N, p) are the measured and the (weighted) from-rest residuals scattered to the fast
    ticks they belong to, zero elsewhere; ``rest_w`` weights the latter (``B`` columns
    only: the ``x0`` columns are zero from rest)."""
    N = X.shape[0]
    m = X.shape[1] - 1
    p, n = C.shape
    npar = n + (p * n if free_c else 0)
    dY = np.zeros((N, p, npar))
    dR = np.zeros((N, p, npar))
    TB = np.zeros((npar, n * m))
    TX = np.zeros((npar, n))
    i = 0
    for s in sizes:
        a1 = th[i]
        a0 = th[i + 1] if s == 2 else 0.0
        P, Q = _filter(a1, a0, s, X)
        for r in range(p):
            c1 = C[r, i]
            c2 = C[r, i + 1] if s == 2 else 0.0
            pc = n + r * n + i  # C[r, i] in theta (free_c)
            for k in range(m + 1):
                if k < m:
                    w0 = B[i, k]
                    w1 = B[i + 1, k] if s == 2 else 0.0
                    col0, col1 = i * m + k, (i + 1) * m + k
                else:
                    w0 = x0[i]
                    w1 = x0[i + 1] if s == 2 else 0.0
                    col0, col1 = i, i + 1
                g00 = g01 = g10 = g11 = h00 = h01 = h10 = h11 = 0.0
                for t in range(N):
                    P0 = P[t, k]
                    Pd = P[t - 1, k] if t > 0 else 0.0
                    Q0 = Q[t, k]
                    Qd = Q[t - 1, k] if t > 0 else 0.0
                    rt = r_meas[t, r]
                    if k < m:
                        rt += rest_w * r_rest[t, r]
                    if s == 2:
                        Qdd = Q[t - 2, k] if t > 1 else 0.0
                        # d[t, r, q, a]: parameter q (a1, a0), unit input into state a
                        d00 = -(c1 * Q0 - c2 * a0 * Qd)
                        d10 = -(c1 * Qd - c2 * a0 * Qdd) - c2 * Pd
                        d01 = -(c2 * Q0 + (c1 + c2 * a1) * Qd) + c2 * Pd
                        d11 = -(c2 * Qd + (c1 + c2 * a1) * Qdd)
                        v0 = d00 * w0 + d01 * w1
                        v1 = d10 * w0 + d11 * w1
                        g00 += rt * d00
                        g01 += rt * d01
                        g10 += rt * d10
                        g11 += rt * d11
                        if free_c:  # C[r, i] (a: P, Pd), C[r, i + 1] (-a0 Pd, P + a1 Pd)
                            e0 = P0 * w0 + Pd * w1
                            e1 = -a0 * Pd * w0 + (P0 + a1 * Pd) * w1
                            h00 += rt * P0
                            h01 += rt * Pd
                            h10 += rt * (-a0 * Pd)
                            h11 += rt * (P0 + a1 * Pd)
                    else:
                        d00 = c1 * Q0
                        v0 = d00 * w0
                        v1 = 0.0
                        g00 += rt * d00
                        if free_c:
                            e0 = P0 * w0
                            e1 = 0.0
                            h00 += rt * P0
                    if k < m:
                        dR[t, r, i] += v0
                        if s == 2:
                            dR[t, r, i + 1] += v1
                    dY[t, r, i] += v0
                    if s == 2:
                        dY[t, r, i + 1] += v1
                    if free_c:
                        if k < m:
                            dR[t, r, pc] += e0
                            if s == 2:
                                dR[t, r, pc + 1] += e1
                        dY[t, r, pc] += e0
                        if s == 2:
                            dY[t, r, pc + 1] += e1
                T = TB if k < m else TX
                T[i, col0] += g00
                if free_c:
                    T[pc, col0] += h00
                if s == 2:
                    T[i, col1] += g01
                    T[i + 1, col0] += g10
                    T[i + 1, col1] += g11
                    if free_c:
                        T[pc, col1] += h01
                        T[pc + 1, col0] += h10
                        T[pc + 1, col1] += h11
        i += s
    return dY, dR, TB, TX


@numba.njit(cache=True, nogil=True)
def simulate(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, U: np.ndarray,
             x0: np.ndarray) -> np.ndarray:
    """``_pem.simulate(A, B, C, D, U, x0)``: ``x(k+1) = A x + B u``, ``y = C x + D u``."""
    N, m = U.shape
    n, p = A.shape[0], C.shape[0]
    Y = np.zeros((N, p))
    x = x0.copy()
    xn = np.zeros(n)
    for t in range(N):
        for r in range(p):
            acc = 0.0
            for a in range(n):
                acc += C[r, a] * x[a]
            for j in range(m):
                acc += D[r, j] * U[t, j]
            Y[t, r] = acc
        for a in range(n):
            acc = 0.0
            for b in range(n):
                acc += A[a, b] * x[b]
            for j in range(m):
                acc += B[a, j] * U[t, j]
            xn[a] = acc
        x[:] = xn
    return Y

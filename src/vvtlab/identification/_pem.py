"""Prediction-error refinement of a discrete state-space model (general inputs).

Variable projection over ``(A, C)`` (pole pairs of ``A``; ``C`` free for
several outputs): ``B``, ``D``, the initial state and the output offset (and
drift) enter the simulated output linearly and are solved by least squares
inside the residual, so the nonlinear least squares (MINPACK) only searches ``A``
and ``C``.  Two criteria:

- ``"simulation"`` (output error): ``y - G u`` from the fitted initial state,
  optionally plus a weighted from-rest term (``rest_weight``); the iterate is
  kept stable (an unstable ``A`` is rejected by a penalty), so a stable start
  stays stable.
- ``"prediction"`` (one-step prediction error, innovation form): the predictor
  ``x(k+1) = (A - K C) x + (B - K D) u + K y``, ``yhat = C x + D u`` is a stable
  system with inputs ``[u, y]``; its matrices are the parameters, so ``A`` may
  be unstable (an unstable plant) while the predictor is not.

Speed: the block recursions of one evaluation (the regressors of the linear system,
the output sensitivities and the columns' derivative of the Jacobian) and the plain
state recursion :func:`simulate` run as compiled kernels
(:mod:`vvtlab.identification._pem_jit`) when numba imports (the optional extra
``fast``), else as the numpy code here, which is the reference.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
import scipy.linalg as sla
import scipy.signal as sig
from numpy.typing import NDArray
from scipy.optimize import least_squares, leastsq

from vvtlab.identification._memo import Recent, digest

__all__: list[str] = []

F = NDArray[np.float64]
_RHO_MAX = 1.0 - 1e-7  # spectral radius above which an iterate counts as unstable
#: Convergence tests of the Gauss-Newton (trust-region) iteration, relative.  The cost
#: test is stated in fit terms: with the cost ``F = ||r||^2 / 2`` and the fit
#: ``100 (1 - ||r|| / ||y - mean y||)``, an iteration that lowers ``F`` by the fraction
#: ``FTOL`` raises the fit by ``50 FTOL (1 - fit / 100)`` points at most, so ``FTOL =
#: 1e-4`` stops once an iteration buys less than 0.005 fit points (the tables read 0.1).
#: With Kaufman's approximate Jacobian that test stopped a crawl (DaISy robot arm, order
#: 3: fit 3.9 % instead of 79.1 %), so the Jacobian is the exact one throughout.  The
#: step and projected-gradient tests stay at 1e-8 (they end a noise-free fit, where the
#: cost keeps falling by large fractions down to rounding).
FTOL = 1e-4
XTOL = GTOL = 1e-8
#: The iteration is MINPACK's Levenberg-Marquardt (``scipy.optimize.leastsq`` with the
#: Jacobian: compiled, no Python per iteration beyond the residual and the Jacobian;
#: ``least_squares(method="trf")`` spent ~40 % of a refinement in its own Python).  Its
#: cost test is the same relative decrease of ``F`` (actual and predicted both at most
#: ``FTOL``: the same fit terms); its step test bounds the trust region by ``XTOL`` of
#: the scaled iterate, its gradient test the cosine between the residual and every
#: Jacobian column by ``GTOL``; the scaling is the Jacobian's column norms (as
#: ``x_scale="jac"``).  The trust-region iteration (``"trf"``) runs where MINPACK
#: cannot (fewer residuals than parameters: a record shorter than the state; no bounds
#: are used) and for a run of at most ``SHORT_NFEV`` evaluations: a race head
#: (``_general.RACE_NFEV``), whose criterion after those few evaluations ranks the
#: starts.  Why: with MINPACK's first steps the balanced truncation on the DaISy robot
#: arm, order 3, has not converged within 5 evaluations and ranks above the COVER start
#: (41.5 vs 42.1), so the COVER start never goes on and the fit is 3.9 % instead of
#: 79.1 %; with the race heads on "trf" no DaISy benchmark fit (robot arm, exchanger,
#: ball and beam, orders 2-8) nor random-plant fit is lower than with "trf" alone by more
#: than 0.03 points (robot arm order 7: 0.7 higher), at 10-65 % less refinement time.
SHORT_NFEV = 5
#: ``scipy.optimize.least_squares`` status -> the test that ended the iteration.
STOP_TESTS = {1: "gradient", 2: "cost", 3: "step", 4: "cost and step"}
#: The residual's least squares by QR when the column-scaled system's ``R`` has
#: ``min |R_ii| > QR_RCOND max |R_ii|`` (a condition number below about 1e10: the residual
#: is then accurate to ~1e-6 relative, far below any fit difference read); else the
#: minimum-norm solution (``numpy.linalg.lstsq``) of a rank-deficient system.
QR_RCOND = 1e-10

#: The compiled kernels (:mod:`vvtlab.identification._pem_jit`, numba: the optional extra
#: ``fast``) once resolved, ``False`` without numba, ``None`` before the first use.  The
#: numpy code below is the reference; the kernels evaluate the same expressions.
_JIT: Any = None


def _kernels() -> Any:
    """The compiled kernels' module, or None when numba does not import."""
    global _JIT
    if _JIT is None:
        try:
            from vvtlab.identification import _pem_jit
        except ImportError:
            _JIT = False
        else:
            _JIT = _pem_jit
    return _JIT or None


@dataclass(frozen=True)
class _Fit:
    A: F
    B: F
    C: F
    D: F
    K: F | None
    x0: F
    offset: F
    drift: F
    cost: float
    nfev: int
    stop: str = "not refined"
    #: Some evaluated iterate had a pole on the negative real axis (with
    #: ``positive_real=False``): only then can a run kept off that axis differ.
    visited_negative_real: bool = False


def spectral_radius(A: F) -> float:
    """Largest pole magnitude of ``A`` (0 for an empty matrix)."""
    return float(np.max(np.abs(np.linalg.eigvals(A)))) if A.size else 0.0


#: A discrete model whose spectral radius is at least ``1 - UNIT_CIRCLE_MARGIN`` is treated
#: as not asymptotically stable (unstable, or a pole on the unit circle).  Why this bound:
#: a marginal pole (an integrator, ``z = 1``) comes out of the eigenvalue arithmetic on
#: either side of ``|z| = 1`` by rounding -- a double pole (Jordan block) by about
#: ``sqrt(eps * ||A||) ~ 2e-8`` -- and which side depends on the LAPACK build and the CPU,
#: so a bare ``>= 1`` makes vvtlab's warning a coin toss; ``1e-6`` is 50x that rounding,
#: and a pole at ``1 - 1e-6`` has a time constant of 10**6 samples (83 min at 5 ms), longer
#: than any record: for the user it is an integrator.
UNIT_CIRCLE_MARGIN = 1e-6


def not_asymptotically_stable(rho: float) -> bool:
    """True when a spectral radius ``rho`` is on or outside the unit circle, within
    :data:`UNIT_CIRCLE_MARGIN` (the same answer on every LAPACK build and CPU)."""
    return bool(rho >= 1.0 - UNIT_CIRCLE_MARGIN)


def predictor(A: F, B: F, C: F, D: F, K: F) -> tuple[F, F, F, F]:
    """The innovation-form one-step predictor of ``(A, B, C, D)`` with gain ``K``, as a
    system driven by ``[u, y]``: ``x+ = (A - K C) x + (B - K D) u + K y``,
    ``yhat = C x + D u``; returns ``(A - K C, [B - K D, K], C, [D, 0])``."""
    return (A - K @ C, np.hstack([B - K @ D, K]), C,
            np.hstack([D, np.zeros((C.shape[0], K.shape[1]))]))


def simulate(A: F, B: F, C: F, D: F, U: F, x0: F | None = None) -> F:
    """Plain state recursion ``x(k+1) = A x + B u``, ``y = C x + D u`` (exact)."""
    N = U.shape[0]
    x = np.zeros(A.shape[0]) if x0 is None else np.asarray(x0, dtype=float).copy()
    kern = _kernels()
    if kern is not None:  # the same recursion compiled
        c = np.ascontiguousarray
        return np.asarray(kern.simulate(c(A, dtype=float), c(B, dtype=float),
                                        c(C, dtype=float), c(D, dtype=float),
                                        c(U, dtype=float), x))
    X = np.empty((N, A.shape[0]))
    Bu = U @ B.T
    with np.errstate(over="ignore", invalid="ignore"):
        for t in range(N):
            X[t] = x
            x = A @ x + Bu[t]
    return np.asarray(X @ C.T + U @ D.T)


def block_sizes(n: int) -> list[int]:
    """2x2 blocks, and one 1x1 block when ``n`` is odd."""
    return [2] * (n // 2) + [1] * (n % 2)


def block_matrix(th: F, sizes: list[int]) -> F:
    """Block-diagonal ``A`` of observable companions ``[[-a1, 1], [-a0, 0]]`` / ``[lam]``."""
    n = sum(sizes)
    A = np.zeros((n, n))
    i = j = 0
    for s in sizes:
        if s == 2:
            A[i, i], A[i, i + 1], A[i + 1, i] = -th[j], 1.0, -th[j + 1]
        else:
            A[i, i] = th[j]
        i, j = i + s, j + s
    return A


def blocks_stable(th: F, sizes: list[int]) -> bool:
    """Every block's poles strictly inside ``|z| < _RHO_MAX`` (Jury test for 2x2)."""
    j = 0
    for s in sizes:
        if s == 2:
            a1, a0 = th[j], th[j + 1]
            r2 = _RHO_MAX ** 2
            # z^2 + a1 z + a0 with roots in |z| < rho  <=>  scaled Jury conditions
            if not (abs(a0) < r2 and abs(a1) < _RHO_MAX + a0 / _RHO_MAX):
                return False
        elif abs(th[j]) >= _RHO_MAX:
            return False
        j += s
    return True


def blocks_positive(th: F, sizes: list[int]) -> bool:
    """No block has a pole on the negative real axis (a real root below 0): every pole
    then has a real continuous-time (zoh logarithm) equivalent."""
    j = 0
    for s in sizes:
        if s == 2:
            a1, a0 = th[j], th[j + 1]
            disc = a1 * a1 - 4.0 * a0
            if disc >= 0.0 and (-a1 - np.sqrt(disc)) / 2.0 < 0.0:
                return False
        elif th[j] < 0.0:
            return False
        j += s
    return True


def to_blocks(A: F, C: F) -> tuple[list[int], F, F]:
    """Similarity transform of ``(A, C)`` to the block-companion form (poles paired).

    Complex poles keep their conjugate; real poles are paired in sorted order.
    """
    n = A.shape[0]
    lam, V = np.linalg.eig(A)
    CV = C @ V
    cplx = [k for k in range(n) if lam[k].imag > 1e-12 * max(1.0, abs(lam[k]))]
    real = sorted((k for k in range(n) if abs(lam[k].imag) <= 1e-12 * max(1.0, abs(lam[k]))),
                  key=lambda k: lam[k].real)
    pairs: list[tuple[int, ...]] = []
    for k in cplx:
        kc = int(np.argmin(np.abs(lam - np.conj(lam[k])) + 1e9 * (np.arange(n) == k)))
        pairs.append((k, kc))
    pairs += [tuple(real[i:i + 2]) for i in range(0, len(real) - 1, 2)]
    if len(real) % 2:
        pairs.append((real[-1],))
    pairs.sort(key=len, reverse=True)
    sizes = [len(pr) for pr in pairs]
    th = np.zeros(n)
    Cb = np.zeros((C.shape[0], n))
    i = 0
    for pr in pairs:
        if len(pr) == 1:
            th[i] = lam[pr[0]].real
            Cb[:, i] = CV[:, pr[0]].real
        else:
            l1, l2 = lam[pr[0]], lam[pr[1]]
            if abs(l1 - l2) < 1e-8 * max(1.0, abs(l1)):
                l2 = l2 * (1 - 1e-6) - 1e-9  # repeated pole: nudge to keep Vc invertible
            a1, a0 = -(l1 + l2).real, (l1 * l2).real
            th[i:i + 2] = a1, a0
            Vc = np.array([[l1, l2], [-a0, -a0]], dtype=complex)
            Cb[:, i:i + 2] = np.real(CV[:, list(pr)] @ np.linalg.inv(Vc))
        i += len(pr)
    return sizes, th, Cb


def _den(th: F, i: int, s: int) -> F:
    """Denominator ``[1, a1, a0]`` (2x2 block) or ``[1, -lam]`` (1x1) of block ``i``."""
    return np.array([1.0, th[i], th[i + 1]]) if s == 2 else np.array([1.0, -th[i]])


def _drive(U: F) -> F:
    """``[z^-1 u, delta]`` (N, m + 1): filtered by ``1 / den`` it gives a block's state
    driven by each input and its impulse response (the initial-state column) at once."""
    N, m = U.shape
    X = np.zeros((N, m + 1))
    X[1:, :m] = U[:-1]
    X[0, m] = 1.0
    return X


def regressors(th: F, sizes: list[int], C: F, U: F, *, feedthrough_inputs: int) -> F:
    """Columns of the simulated output that multiply ``vec B``, ``vec D``, ``x0``.

    ``A = block_matrix(th, sizes)``.  Returns ``Phi`` of shape
    ``(N, p, n m + p mf + n)``, ``mf = feedthrough_inputs`` (the first ``mf``
    inputs have a direct term): ``y(t) = Phi(t) @ [B.ravel(); D.ravel(); x0]``.
    Per 2x2 block ``C_b (zI - A_b)^-1 e_1 = (c1 z^-1 - c2 a0 z^-2) / den`` and
    ``e_2 -> (c2 z^-1 + (c1 + c2 a1) z^-2) / den``, ``den = 1 + a1 z^-1 + a0 z^-2``:
    one second-order filter per block and input (exact, real arithmetic).
    """
    N, m = U.shape
    n, p = sum(sizes), C.shape[0]
    mf = feedthrough_inputs
    Phi = np.zeros((N, p, n * m + p * mf + n))
    ox = n * m + p * mf
    X = _drive(U)
    i = 0
    for s in sizes:
        a1, a0 = (th[i], th[i + 1]) if s == 2 else (0.0, 0.0)
        P = sig.lfilter([1.0], _den(th, i, s), X, axis=0)  # [z^-1 u, delta] / den
        P2 = _delay(P)
        f1, g1, f2, g2 = P[:, :m], P[:, m], P2[:, :m], P2[:, m]
        for r in range(p):
            if s == 2:
                c1, c2 = C[r, i], C[r, i + 1]
                Phi[:, r, i * m:(i + 1) * m] = c1 * f1 - c2 * a0 * f2
                Phi[:, r, (i + 1) * m:(i + 2) * m] = c2 * f1 + (c1 + c2 * a1) * f2
                Phi[:, r, ox + i] = c1 * g1 - c2 * a0 * g2
                Phi[:, r, ox + i + 1] = c2 * g1 + (c1 + c2 * a1) * g2
            else:
                Phi[:, r, i * m:(i + 1) * m] = C[r, i] * f1
                Phi[:, r, ox + i] = C[r, i] * g1
        i += s
    for r in range(p):
        for j in range(mf):
            Phi[:, r, n * m + r * mf + j] = U[:, j]
    return Phi


class _Linear(NamedTuple):
    B: F
    D: F
    x0: F
    offset: F
    drift: F
    residual: F  # flat: measured samples, then the weighted from-rest block


def _nuisance(rows: NDArray[np.int64] | None, K: int, p: int, drift: bool) -> F:
    """Offset (and linear drift, time scaled to [-1/2, 1/2]) columns, shape (K, p, p | 2p)."""
    one = np.broadcast_to(np.eye(p), (K, p, p))
    if not drift:
        return np.asarray(one)
    t = (np.arange(K) if rows is None else rows).astype(float)
    t = (t - t[0]) / max(float(t[-1] - t[0]), 1.0) - 0.5 if K else t
    return np.concatenate([one, t[:, None, None] * np.eye(p)], axis=2)


def fit_linear(th: F, sizes: list[int], C: F, U: F, Y: F, rows: NDArray[np.int64] | None, *,
               feedthrough_inputs: int, feedthrough: bool = True, drift: bool = False,
               rest_weight: float = 0.0) -> _Linear:
    """Least-squares ``B``, ``D``, ``x0`` and output nuisance terms for fixed ``A``, ``C``.

    ``A`` is ``block_matrix(th, sizes)``; ``rows`` selects the fast samples where
    ``Y`` is measured (multi-rate); ``feedthrough=False`` keeps ``D = 0``.  The
    nuisance terms are an output offset and, with ``drift``, a linear drift.
    ``rest_weight > 0`` adds ``rest_weight`` times the squared error of the same
    model simulated from rest (``x0 = 0``) over the second half of the measured
    samples: a fitted initial state that cancels a persistent mode there costs.
    """
    G, rhs, keep, nk = _linear_system(th, sizes, C, U, Y, rows,
                                      feedthrough_inputs=feedthrough_inputs,
                                      feedthrough=feedthrough, drift=drift,
                                      rest_weight=rest_weight)
    Gs, scale = _scaled(G)
    sol = np.linalg.lstsq(Gs, rhs, rcond=None)[0] / scale
    return _unpack_linear(sol, keep, nk, sum(sizes), C.shape[0], U.shape[1],
                          feedthrough_inputs, drift, rhs - G @ sol)


def _scaled(G: F) -> tuple[F, F]:
    scale = np.sqrt(np.einsum("ij,ij->j", G, G))  # column norms (one pass, no temporaries)
    scale[scale == 0] = 1.0
    return G / scale, scale


def _qr(G: F) -> tuple[F, F]:
    """Reduced QR of a tall ``G`` by LAPACK's ``geqrf``/``orgqr`` called directly (what
    ``numpy.linalg.qr`` runs, without its per-call overhead; ``numpy`` for a wide one)."""
    M, K = G.shape
    if M < K or K == 0:
        Q, R = np.linalg.qr(G)
        return Q, R
    qr, tau, _, info = sla.lapack.dgeqrf(G)
    if info != 0:
        raise np.linalg.LinAlgError(f"_qr: dgeqrf failed (info {info})")
    R = np.triu(qr[:K])
    Q, _, info = sla.lapack.dorgqr(qr, tau)
    if info != 0:
        raise np.linalg.LinAlgError(f"_qr: dorgqr failed (info {info})")
    return Q, R


def _unpack_linear(sol: F, keep: NDArray[np.bool_], nk: int, n: int, p: int, m: int, mf: int,
                   drift: bool, residual: F) -> _Linear:
    full = np.zeros(keep.size)
    full[keep] = sol[:nk]
    nu = sol[nk:]
    return _Linear(B=full[:n * m].reshape(n, m), D=full[n * m:n * m + p * mf].reshape(p, mf),
                   x0=full[n * m + p * mf:], offset=nu[:p],
                   drift=nu[p:] if drift else np.zeros(p), residual=residual)


class _Plan(NamedTuple):
    """The parts of :func:`_linear_system` that do not depend on ``(A, C)``."""
    rhs: F
    keep: NDArray[np.bool_]  # kept regressor columns (all but ``D`` without feedthrough)
    nk: int                  # their number
    nuisance: F              # (K, p, p | 2p) offset (and drift) columns
    half: int                # first measured row of the from-rest block; -1 without it
    w: float                 # its weight, sqrt(rest_weight)
    n: int


def _plan(n: int, p: int, m: int, Y: F, rows: NDArray[np.int64] | None, *,
          feedthrough_inputs: int, feedthrough: bool, drift: bool,
          rest_weight: float) -> _Plan:
    mf = feedthrough_inputs
    K = Y.shape[0]
    keep = np.ones(n * m + p * mf + n, dtype=bool)
    if not feedthrough:
        keep[n * m:n * m + p * mf] = False
    rhs = Y.ravel()
    half = -1
    if rest_weight > 0.0 and n:
        half = K // 2
        rhs = np.concatenate([rhs, np.sqrt(rest_weight) * Y[half:].ravel()])
    return _Plan(rhs=rhs, keep=keep, nk=int(keep.sum()), nuisance=_nuisance(rows, K, p, drift),
                 half=half, w=float(np.sqrt(rest_weight)), n=n)


def _assemble(Phi: F, plan: _Plan, rows: NDArray[np.int64] | None) -> F:
    """``G`` of :func:`_linear_system` from the regressors ``Phi`` (every fast tick)."""
    if rows is not None:
        Phi = Phi[rows]
    K, p = Phi.shape[:2]
    nk, nu, h = plan.nk, plan.nuisance, plan.half
    nc = nk + nu.shape[2]
    G = np.empty((K * p + (0 if h < 0 else (K - h) * p), nc))
    G3 = G[:K * p].reshape(K, p, nc)
    G3[:, :, :nk] = Phi if nk == Phi.shape[2] else Phi[:, :, plan.keep]
    G3[:, :, nk:] = nu
    if h >= 0:
        Gr = G[K * p:].reshape(K - h, p, nc)
        np.multiply(G3[h:], plan.w, out=Gr)
        Gr[:, :, nk - plan.n:nk] = 0.0  # x0 columns (last of the kept model columns)
    return G


def _phi(th: F, sizes: list[int], C: F, U: F, mf: int, X: F | None = None) -> F:
    """:func:`regressors` (compiled when numba imports; ``X``: ``_drive(U)``)."""
    kern = _kernels()
    if kern is None:
        return regressors(th, sizes, C, U, feedthrough_inputs=mf)
    c = np.ascontiguousarray  # one compiled layout (C order) for every call
    return np.asarray(kern.regressors(c(th, dtype=float), np.asarray(sizes, dtype=np.int64),
                                      c(C, dtype=float), _drive(U) if X is None else c(X),
                                      c(U, dtype=float), mf))


def _linear_system(th: F, sizes: list[int], C: F, U: F, Y: F, rows: NDArray[np.int64] | None,
                   *, feedthrough_inputs: int, feedthrough: bool, drift: bool,
                   rest_weight: float) -> tuple[F, F, NDArray[np.bool_], int]:
    """(G, rhs, kept regressor columns, their number) of :func:`fit_linear`."""
    plan = _plan(sum(sizes), C.shape[0], U.shape[1], Y, rows,
                 feedthrough_inputs=feedthrough_inputs, feedthrough=feedthrough,
                 drift=drift, rest_weight=rest_weight)
    G = _assemble(_phi(th, sizes, C, U, feedthrough_inputs), plan, rows)
    return G, plan.rhs, plan.keep, plan.nk


def _delay(x: F) -> F:
    """One-sample delay along axis 0 (zero first row)."""
    out = np.empty_like(x)
    out[0] = 0.0
    out[1:] = x[:-1]
    return out


_Units = list[tuple[F, list[int]]]


def _unit_sensitivity(th: F, i: int, s: int, C: F, U: F, *, free_c: bool,
                      X: F | None = None) -> tuple[F, list[int]]:
    """Derivative of one block's output w.r.t. its pole (and ``C``) parameters for each
    unit state input: input ``j`` into state ``a`` (column ``a m + j``) and the initial
    state ``e_a`` (column ``s m + a``).

    Returns ``(d, params)``: ``d`` of shape (N, p, len(params), s (m + 1)), ``params``
    the indices of those parameters in ``theta = [poles; C.ravel()]``.  With ``v = (z^-1
    w + x0 delta) / den``, ``d(1/den)/da_1 = -z^-1 / den^2``: ``dv/da_1 = -(z^-1/den) v``,
    ``dv/da_0 = -(z^-2/den) v`` (exact).  Every unit input drives one state with ``u_j``
    or an impulse, so two filters of the ``m + 1`` signals ``[z^-1 u, delta]`` give them
    all: ``P = 1/den [z^-1 u, delta]`` (the state) and ``Q = z^-1/den P`` (``X``: the
    :func:`_drive` of ``U``, precomputed).
    """
    N, m = U.shape
    p, n = C.shape
    den = _den(th, i, s)
    P = sig.lfilter([1.0], den, _drive(U) if X is None else X, axis=0)
    Q = sig.lfilter([0.0, 1.0], den, P, axis=0)
    params = list(range(i, i + s))
    if free_c:
        params += [n + r * n + i + j for r in range(p) for j in range(s)]
    d = np.zeros((N, p, len(params), s, m + 1))
    if s == 2:
        a1, a0 = th[i], th[i + 1]
        Pd, Qd = _delay(P), _delay(Q)
        Qdd = _delay(Qd)
        for r in range(p):
            c1, c2 = C[r, i], C[r, i + 1]
            # state 1 driven (v_1 = P, s_1 = Q, state 2 at rest), then state 2
            d[:, r, 0, 0] = -(c1 * Q - c2 * a0 * Qd)
            d[:, r, 1, 0] = -(c1 * Qd - c2 * a0 * Qdd) - c2 * Pd
            d[:, r, 0, 1] = -(c2 * Q + (c1 + c2 * a1) * Qd) + c2 * Pd
            d[:, r, 1, 1] = -(c2 * Qd + (c1 + c2 * a1) * Qdd)
            if free_c:
                d[:, r, 2 + 2 * r, 0] = P
                d[:, r, 3 + 2 * r, 0] = -a0 * Pd
                d[:, r, 2 + 2 * r, 1] = Pd
                d[:, r, 3 + 2 * r, 1] = P + a1 * Pd
    else:
        for r in range(p):
            d[:, r, 0, 0] = C[r, i] * Q
            if free_c:
                d[:, r, 1 + r, 0] = P
    order = [a * (m + 1) + j for a in range(s) for j in range(m)] + \
        [a * (m + 1) + m for a in range(s)]
    return d.reshape(N, p, len(params), s * (m + 1))[..., order], params


def _units(th: F, sizes: list[int], C: F, U: F, *, free_c: bool) -> _Units:
    """:func:`_unit_sensitivity` of every block (shared by the Jacobian's two terms)."""
    out, i = [], 0
    X = _drive(U)
    for s in sizes:
        out.append(_unit_sensitivity(th, i, s, C, U, free_c=free_c, X=X))
        i += s
    return out


def output_sensitivity(th: F, sizes: list[int], C: F, U: F, B: F, x0: F, *, free_c: bool,
                       units: _Units | None = None) -> tuple[F, F]:
    """Exact derivative of the simulated output w.r.t. the pole and ``C`` parameters.

    The model of :func:`regressors` with ``B``, ``x0`` fixed: returns
    ``(dY, dY_rest)``, each shape ``(N, p, n_par)``, ``n_par = n`` (+ ``p n`` with
    ``free_c``), ``dY_rest`` for the same model from rest (``x0 = 0``): per block the
    unit sensitivities of :func:`_unit_sensitivity` (the sensitivity recursion, linear
    in the state input) weighted by ``B`` and ``x0`` (``units``: those, precomputed).
    """
    N, m = U.shape
    n, p = sum(sizes), C.shape[0]
    npar = n + (p * n if free_c else 0)
    dY = np.zeros((N, p, npar))
    dR = np.zeros((N, p, npar))
    units = _units(th, sizes, C, U, free_c=free_c) if units is None else units
    i = 0
    for s, (d, params) in zip(sizes, units, strict=True):
        b = B[i:i + s].ravel()
        dR[:, :, params] = d[..., :s * m] @ b
        dY[:, :, params] = dR[:, :, params] + d[..., s * m:] @ x0[i:i + s]
        i += s
    return dY, dR


def _columns_gradient(th: F, sizes: list[int], C: F, U: F, rows: NDArray[np.int64] | None,
                      r: F, n_cols: int, nk: int, *, free_c: bool, rest_w: float,
                      units: _Units | None = None) -> F:
    """``T[k, j] = (dG_j / d theta_k)^T r``: the derivative of every column of the
    linear system of :func:`_linear_system` (``B`` columns, and ``x0`` columns) against
    the residual ``r``; the Golub-Pereyra term of the variable-projection Jacobian
    (``units``: :func:`_units`, precomputed)."""
    N, m = U.shape
    n, p = sum(sizes), C.shape[0]
    npar = n + (p * n if free_c else 0)
    T = np.zeros((npar, n_cols))
    Kr = N if rows is None else rows.size
    r_meas = r[:Kr * p].reshape(Kr, p)
    h = Kr // 2
    r_rest = r[Kr * p:].reshape(-1, p) if r.size > Kr * p else None
    units = _units(th, sizes, C, U, free_c=free_c) if units is None else units
    i = 0
    for s, (d, params) in zip(sizes, units, strict=True):
        if rows is not None:
            d = d[rows]
        g = np.einsum("tp,tpqk->qk", r_meas, d)
        if r_rest is not None:  # B columns only: x0 columns are zero from rest
            g[:, :s * m] += rest_w * np.einsum("tp,tpqk->qk", r_rest, d[h:, :, :, :s * m])
        cols = [(i + a) * m + j for a in range(s) for j in range(m)] + \
            [nk - n + i + a for a in range(s)]
        T[np.ix_(params, cols)] = g
        i += s
    return T


def _scatter(r: F, rows: NDArray[np.int64] | None, N: int, p: int) -> tuple[F, F]:
    """The residual of :func:`_linear_system` as two (N, p) arrays over the fast ticks:
    the measured samples and the (weighted) from-rest block (second half of the measured
    samples), zero where a part has no sample (the compiled kernels' layout)."""
    ticks = np.arange(N) if rows is None else rows
    Kr = ticks.size
    meas, rest = np.zeros((N, p)), np.zeros((N, p))
    meas[ticks] = r[:Kr * p].reshape(Kr, p)
    if r.size > Kr * p:
        rest[ticks[Kr // 2:]] = r[Kr * p:].reshape(-1, p)
    return meas, rest


def refine(A0: F, C0: F, U: F, Y: F, rows: NDArray[np.int64] | None, *,
           criterion: str, D0: F, B0: F, feedthrough: bool, max_nfev: int,
           regularization: float, drift: bool = False, rest_weight: float = 0.0,
           K0: F | None = None, positive_real: bool = False, spent: int = 0) -> _Fit:
    """Minimize the simulation or one-step prediction error over ``A`` (and ``C``).

    ``A`` is parametrized by its pole pairs (block companion form, ``n``
    numbers); ``C`` is fixed to ``[1, 0]`` per block for one output (no
    redundancy) and free otherwise (with the ``regularization`` term).  ``B``,
    ``D``, the initial state and the nuisance terms are the least-squares
    solution for each iterate (variable projection, :func:`fit_linear`, where
    ``drift`` and ``rest_weight`` act).  For ``"prediction"`` the start gain is
    ``K0``, by default :func:`kalman_gain` of the start model.  ``max_nfev=0``
    keeps the start's poles and only solves the linear parameters.
    ``positive_real``: the iterate stays off the negative real axis (a start there is
    not refined), so the result keeps a real continuous-time equivalent.
    ``spent``: evaluations already spent on this fit (it continues an earlier run from
    that run's result): counted in ``nfev`` and in the stop reason, whose cap is then
    ``spent + max_nfev``.
    """
    n, p, m = A0.shape[0], C0.shape[0], U.shape[1]
    Uin = U
    Ab0 = A0
    if criterion == "prediction":
        if rows is not None:
            raise ValueError("criterion='prediction' needs the output at every fast tick")
        if K0 is None:
            K0 = kalman_gain(A0, B0, C0, Y)
        Ab0 = A0 - K0 @ C0
        Uin = np.hstack([U, Y])
    sizes, tha, Cb = to_blocks(Ab0, C0)
    free_c = p > 1
    if not free_c:
        Cb = np.zeros((1, n))
        Cb[0, np.cumsum([0, *sizes[:-1]])] = 1.0
    th0 = np.concatenate([tha, Cb.ravel()]) if free_c else tha
    scale_y = float(np.linalg.norm(Y)) or 1.0
    w = np.sqrt(regularization) * scale_y / max(float(np.linalg.norm(th0)), 1e-12)
    lin = {"feedthrough_inputs": m, "feedthrough": feedthrough, "drift": drift,
           "rest_weight": rest_weight}
    n_res = Y.size + (Y.shape[0] - Y.shape[0] // 2) * p * (rest_weight > 0.0 and n > 0)
    bad = np.full(n_res, 10.0 * scale_y / np.sqrt(max(n_res, 1)))

    def unpack(th: F) -> tuple[F, F]:
        return th[:n], (th[n:].reshape(p, n) if free_c else Cb)

    plan = _plan(n, p, Uin.shape[1], Y, rows, **lin)
    X_drive = _drive(Uin)
    # the linear system and its solution at the last residual evaluation: the Jacobian
    # is asked for at an accepted iterate, which is the last point evaluated
    last: dict[str, object] = {}
    seen_negative = [False]

    def resid(th: F) -> F:
        seen = last.get("th")
        if isinstance(seen, np.ndarray) and np.array_equal(seen, th):  # the same point
            out = last["out"]
            assert isinstance(out, np.ndarray)
            return out.copy()
        ta, C = unpack(th)
        reg = w * (th - th0) if free_c else np.zeros(0)
        if not blocks_stable(ta, sizes):
            return np.concatenate([bad, reg])
        if not blocks_positive(ta, sizes):
            if positive_real:
                return np.concatenate([bad, reg])
            seen_negative[0] = True
        G = _assemble(_phi(ta, sizes, C, Uin, m, X_drive), plan, rows)
        rhs, keep, nk = plan.rhs, plan.keep, plan.nk
        Gs, scale = _scaled(G)
        if not np.all(np.isfinite(Gs)):
            return np.concatenate([bad, reg])
        Q, R = _qr(Gs)
        dg = np.abs(np.diag(R))
        if dg.size and dg.min() > QR_RCOND * dg.max():
            sol = sla.solve_triangular(R, Q.T @ rhs, check_finite=False) / scale
        else:  # rank deficient: the minimum-norm solution; Q then spans a superset
            sol = np.linalg.lstsq(Gs, rhs, rcond=None)[0] / scale
        r = rhs - G @ sol
        if not np.all(np.isfinite(r)):
            return np.concatenate([bad, reg])
        last.update(th=th.copy(), Q=Q, R=R, scale=scale, nk=nk,
                    lin=_unpack_linear(sol, keep, nk, n, p, Uin.shape[1], m, drift, r))
        last["out"] = out = np.concatenate([r, reg])
        return out.copy()

    wr = np.sqrt(rest_weight)
    sizes_arr = np.asarray(sizes, dtype=np.int64)

    def jac(th: F) -> F:
        # variable projection (Golub-Pereyra): Kaufman's J = -(I - P_G) dyhat/dtheta at
        # the solved linear parameters (dyhat from the exact sensitivity recursion) and
        # the term of the columns' derivative against the residual
        seen = last.get("th")
        if not (isinstance(seen, np.ndarray) and np.array_equal(seen, th)):
            resid(th)
        done = last.get("J")  # asked twice at the start (leastsq checks its shape first)
        if isinstance(done, tuple) and np.array_equal(done[0], th):
            return np.array(done[1])
        ta, C = unpack(th)
        Q, fl = last["Q"], last["lin"]
        assert isinstance(Q, np.ndarray) and isinstance(fl, _Linear)
        kern = _kernels()
        if kern is None:
            units = _units(ta, sizes, C, Uin, free_c=free_c)
            dY, dR = output_sensitivity(ta, sizes, C, Uin, fl.B, fl.x0, free_c=free_c,
                                        units=units)
        else:  # both terms' sensitivities in one compiled pass
            r_meas, r_rest = _scatter(fl.residual, rows, Uin.shape[0], p)
            c = np.ascontiguousarray
            dY, dR, TB, TX = kern.sensitivities(c(ta), sizes_arr, c(C), X_drive, c(fl.B),
                                                c(fl.x0), r_meas, r_rest, wr, free_c)
        if rows is not None:
            dY, dR = dY[rows], dR[rows]
        S = dY.reshape(-1, dY.shape[2])
        if Q.shape[0] > S.shape[0]:
            S = np.vstack([S, wr * dR[dR.shape[0] // 2:].reshape(-1, dR.shape[2])])
        J = -(S - Q @ (Q.T @ S))  # Q spans range(G) (a superset if G is rank deficient)
        # Golub-Pereyra's second term -(G^+)^T dG^T r, G = Q R diag(scale); left out
        # where R is singular (rank-deficient G: Kaufman's Jacobian alone)
        R, sc, nk = last["R"], last["scale"], last["nk"]
        assert isinstance(R, np.ndarray) and isinstance(sc, np.ndarray)
        dg = np.abs(np.diag(R))
        if dg.size and dg.min() > QR_RCOND * dg.max():
            if kern is None:
                Tg = _columns_gradient(ta, sizes, C, Uin, rows, fl.residual, Q.shape[1],
                                       int(nk), free_c=free_c, rest_w=wr,  # type: ignore[call-overload]
                                       units=units)
            else:
                Tg = np.zeros((TB.shape[0], Q.shape[1]))
                Tg[:, :n * Uin.shape[1]] = TB
                Tg[:, int(nk) - n:int(nk)] = TX  # type: ignore[call-overload]
            J2 = Q @ sla.solve_triangular(R, (Tg / sc).T, trans="T", check_finite=False)
            if np.all(np.isfinite(J2)):
                J = J - J2
        if free_c:
            J = np.vstack([J, w * np.eye(th.size)])
        last["J"] = (th.copy(), J.copy())
        return np.asarray(J)

    nfev = spent
    th = th0
    stop = "not refined"
    if max_nfev > 0 and blocks_stable(tha, sizes) and (
            not positive_real or blocks_positive(tha, sizes)):
        r0 = resid(th0)
        x_end, cost_end, used, status = _iterate(resid, jac, th0, r0.size, max_nfev)
        nfev = 1 + used + spent
        stop = (f"stopped at the cap of {max_nfev + spent} evaluations "
                "(GeneralOptions.max_nfev)"
                if status == 0 else f"converged after {nfev} evaluations ("
                + STOP_TESTS.get(status, "converged") + " test)")
        if 2.0 * cost_end <= float(np.sum(r0 ** 2)):
            th = x_end
        else:
            stop += "; the start kept (no decrease)"
    ta, C = unpack(th)
    seen, fl = last.get("th"), last.get("lin")
    if not (isinstance(seen, np.ndarray) and np.array_equal(seen, th)
            and isinstance(fl, _Linear)):  # else the last evaluation solved it at th
        fl = fit_linear(ta, sizes, C, Uin, Y, rows, **lin)
    Ab = block_matrix(ta, sizes)
    if criterion == "prediction":
        K = fl.B[:, m:]
        B = fl.B[:, :m] + K @ fl.D
        A = Ab + K @ C
    else:
        K, B, A = None, fl.B, Ab
    return _Fit(A=A, B=B, C=C, D=fl.D, K=K, x0=fl.x0, offset=fl.offset, drift=fl.drift,
                cost=float(np.sum(fl.residual ** 2)), nfev=nfev, stop=stop,
                visited_negative_real=seen_negative[0])


#: MINPACK's ``info`` -> ``least_squares``' status (the keys of :data:`STOP_TESTS`, 0 for
#: the cap): 1 the cost test, 2 the step test, 3 both, 4 the gradient test, 5 the cap;
#: 6, 7, 8 the cost, step, gradient test at rounding level (no further progress possible).
_FROM_MINPACK = {1: 2, 2: 3, 3: 4, 4: 1, 5: 0, 6: 2, 7: 3, 8: 1}


def _iterate(resid: Any, jac: Any, th0: F, n_res: int, max_nfev: int
             ) -> tuple[F, float, int, int]:
    """The Gauss-Newton iteration from ``th0``: (end point, its cost ``||r||^2 / 2``,
    residual evaluations, status as in :data:`STOP_TESTS`, 0 at the cap)."""
    if n_res >= th0.size and max_nfev > SHORT_NFEV:
        x, _, info, _, ier = leastsq(resid, th0, Dfun=jac, full_output=True, ftol=FTOL,
                                     xtol=XTOL, gtol=GTOL, maxfev=max_nfev)
        r = np.asarray(info["fvec"])
        return (np.asarray(x, dtype=float), 0.5 * float(r @ r), int(info["nfev"]),
                _FROM_MINPACK[int(ier)])
    sol = least_squares(resid, th0, jac=jac, method="trf", x_scale="jac",
                        max_nfev=max_nfev, xtol=XTOL, ftol=FTOL, gtol=GTOL)
    return np.asarray(sol.x), float(sol.cost), int(sol.nfev), int(sol.status)


#: :func:`kalman_gain`'s last results by their inputs (the prediction refinement asks for
#: the gain of the same start twice: refined and kept); handed out as copies.
_GAINS: Recent[F] = Recent(8)


def kalman_gain(A: F, B: F, C: F, Y: F) -> F:
    """Steady-state predictor gain ``K`` (``Q = B B^T + 1e-6 I``, ``R`` = output variance)."""
    n, p = A.shape[0], C.shape[0]
    var = np.var(Y, axis=0)
    key = digest(*(np.asarray(x, dtype=float) for x in (A, B, C, var)))
    hit = _GAINS.get(key)
    if hit is not None:
        return hit.copy()
    K = _kalman_gain(A, B, C, var, n, p)
    _GAINS.put(key, K.copy())
    return K


def _kalman_gain(A: F, B: F, C: F, var: F, n: int, p: int) -> F:
    R = np.diag(np.maximum(var, 1e-12))
    Q = B @ B.T * float(np.mean(np.diag(R))) + 1e-6 * np.eye(n) * float(np.trace(B @ B.T) + 1)
    try:
        P = sla.solve_discrete_are(A.T, C.T, Q, R)
        K = A @ P @ C.T @ np.linalg.inv(C @ P @ C.T + R)
        if spectral_radius(A - K @ C) < _RHO_MAX:
            return np.asarray(K)
    except (np.linalg.LinAlgError, ValueError):
        pass
    return np.zeros((n, p))  # (A, C) not detectable: the plain simulator as predictor

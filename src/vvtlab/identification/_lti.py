"""LTI helpers: d2c, zeros, pole/zero cancellation, named-mode removal, balanced
truncation, fit %, frequency responses (no slycot)."""

from __future__ import annotations

import warnings
from typing import Literal

import control
import numpy as np
import scipy.linalg as la
from numpy.typing import ArrayLike, NDArray

from vvtlab._validate import check_choice, check_integer, check_number, check_positive, is_discrete

__all__ = [
    "balanced_truncation",
    "cancel_pole_zero",
    "d2c",
    "dc_gain",
    "fit_percent",
    "frequency_response_hz",
    "minimal_realization",
    "remove_mode",
    "siso_zeros",
]


def _ss(sys: object, name: str = "sys") -> control.StateSpace:
    if isinstance(sys, control.TransferFunction):
        return control.tf2ss(sys)
    if not isinstance(sys, control.StateSpace):
        raise TypeError(f"{name} must be a control.StateSpace or TransferFunction, got "
                        f"{type(sys).__name__}")
    return sys


def d2c(sys: control.StateSpace | control.TransferFunction, *,
        method: Literal["zoh", "tustin"] = "zoh") -> control.StateSpace:
    """Continuous-time equivalent of a discrete model.

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        Discrete model with ``dt > 0`` (s).
    method : {"zoh", "tustin"}, optional
        ``"zoh"`` inverts the zero-order-hold discretization by the matrix
        logarithm; ``"tustin"`` inverts the bilinear map.

    Returns
    -------
    control.StateSpace
        Continuous model (``dt = 0``).

    Raises
    ------
    ValueError
        ``"zoh"``: a pole on the closed negative real axis (``z <= 0``) has no
        real continuous-time counterpart.  ``"tustin"``: a pole at ``z = -1``.

    Notes
    -----
    zoh: ``expm([[Ac, Bc], [0, 0]] dt) = [[A, B], [0, I]]``, so
    ``[[Ac, Bc], [0, 0]] = logm([[A, B], [0, I]]) / dt``; ``Cc = C``, ``Dc = D``.
    Tustin (inverse of ``z = (1 + s dt/2) / (1 - s dt/2)`` as in
    ``scipy.signal.cont2discrete(..., "bilinear")``):
    ``Ac = (2/dt)(A - I)(A + I)^-1``, ``Bc = (2/dt)(A + I)^-1 B``,
    ``Cc = 2 C (A + I)^-1``, ``Dc = D - C (A + I)^-1 B``.

    Examples
    --------
    >>> import control
    >>> from vvtlab.identification import d2c
    >>> g = control.c2d(control.ss(control.tf([1], [0.3, 1])), 0.005)
    >>> round(float(d2c(g).A[0, 0]), 9)
    -3.333333333
    """
    s = _ss(sys)
    if not is_discrete(s):
        raise ValueError(f"sys must be a discrete model with dt > 0, got dt={s.dt!r}")
    if method not in ("zoh", "tustin"):
        raise ValueError(f"method must be 'zoh' or 'tustin', got {method!r}")
    dt = float(s.dt)
    A, B, C, D = (np.asarray(x, dtype=float) for x in (s.A, s.B, s.C, s.D))
    n, m = B.shape
    if n == 0:
        return control.StateSpace(A, B, C, D, 0)
    ev = np.linalg.eigvals(A)
    if method == "zoh":
        bad = ev[(np.abs(ev.imag) <= 1e-9 * np.maximum(1.0, np.abs(ev))) & (ev.real <= 0)]
        if bad.size:
            raise ValueError(f"sys: pole(s) {np.round(bad.real, 6).tolist()} on the negative "
                             "real axis (z <= 0) have no real zoh continuous-time equivalent; "
                             "use method='tustin', reduce the order, or raise the sample rate")
        Mx = np.zeros((n + m, n + m))
        Mx[:n, :n] = A
        Mx[:n, n:] = B
        Mx[n:, n:] = np.eye(m)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            Lg = la.logm(Mx)
        if np.max(np.abs(np.imag(Lg))) > 1e-8 * max(1.0, np.max(np.abs(Lg))):
            raise ValueError("sys: the matrix logarithm is not real (poles on the negative "
                             "real axis); use method='tustin'")
        Lg = np.real(Lg) / dt
        return control.StateSpace(Lg[:n, :n], Lg[:n, n:], C, D, 0)
    if np.any(np.abs(ev + 1.0) < 1e-10):
        raise ValueError("sys: a pole at z = -1 has no Tustin continuous-time equivalent")
    I = np.eye(n)
    Ainv = np.linalg.inv(A + I)
    # inverse of scipy's bilinear map (cont2discrete 'bilinear', alpha = 1/2)
    Ac = (2.0 / dt) * (A - I) @ Ainv
    Bc = (2.0 / dt) * Ainv @ B
    Cc = 2.0 * C @ Ainv
    Dc = D - C @ Ainv @ B
    return control.StateSpace(Ac, Bc, Cc, Dc, 0)


def siso_zeros(sys: control.StateSpace) -> NDArray[np.complex128]:
    """Finite transmission zeros of a SISO state-space model (Rosenbrock pencil)."""
    s = _ss(sys)
    if s.ninputs != 1 or s.noutputs != 1:
        raise ValueError("siso_zeros: sys must be SISO")
    A, B, C, D = (np.asarray(x, dtype=float) for x in (s.A, s.B, s.C, s.D))
    n = A.shape[0]
    if n == 0:
        return np.zeros(0, dtype=complex)
    Mtop = np.block([[A, B], [C, D]])
    N = np.zeros((n + 1, n + 1))
    N[:n, :n] = np.eye(n)
    with np.errstate(all="ignore"):
        w = la.eigvals(Mtop, N)
    w = w[np.isfinite(w)]
    return w[np.abs(w) < 1e12]


def _zpk(sys: control.StateSpace) -> tuple[NDArray[np.complex128], NDArray[np.complex128]]:
    A = np.asarray(sys.A, dtype=float)
    return siso_zeros(sys), np.linalg.eigvals(A) if A.size else np.zeros(0, dtype=complex)


def _real_poly(roots: NDArray[np.complex128]) -> NDArray[np.float64]:
    c = np.poly(roots) if roots.size else np.array([1.0])
    return np.real(c)


def _root_blocks(roots: NDArray[np.complex128]) -> list[NDArray[np.complex128]]:
    """Roots grouped into real-coefficient blocks: conjugate pairs, pairs of reals, a
    leftover real."""
    r = _conj_clean(np.asarray(roots, dtype=complex))
    cplx = sorted([x for x in r if x.imag > 0], key=lambda x: (abs(x), x.real))
    reals = sorted([x.real for x in r if x.imag == 0])
    blocks: list[NDArray[np.complex128]] = [np.array([x, np.conj(x)]) for x in cplx]
    for i in range(0, len(reals) - 1, 2):
        blocks.append(np.array(reals[i:i + 2], dtype=complex))
    if len(reals) % 2:
        blocks.append(np.array([reals[-1]], dtype=complex))
    return blocks


def _from_zp(zeros: NDArray[np.complex128], poles: NDArray[np.complex128], ref: complex,
             target: complex, dt: float) -> control.StateSpace:
    """Real state-space model with the given zeros and poles, scaled so that its value
    at ``ref`` is ``target``: a series of first/second-order sections (no high-degree
    polynomials, which lose accuracy)."""
    pb = _root_blocks(poles)
    zb = sorted(_root_blocks(zeros), key=len, reverse=True)
    if len(zeros) > len(poles):
        raise ValueError("model would be improper (more zeros than poles)")
    cap = [len(x) for x in pb]
    assigned: list[list[NDArray[np.complex128]]] = [[] for _ in pb]
    for blk in zb:
        j = next((i for i in range(len(pb)) if cap[i] >= len(blk)), None)
        if j is None:  # a complex zero pair and only first-order sections left: merge
            i1 = [i for i in range(len(pb)) if cap[i] >= 1][:2]
            merged = np.concatenate([pb[i1[0]], pb[i1[1]]])
            zs_m = assigned[i1[0]] + assigned[i1[1]]
            cap_m = cap[i1[0]] + cap[i1[1]]
            for i in sorted(i1, reverse=True):
                del pb[i], cap[i], assigned[i]
            pb.append(merged)
            cap.append(cap_m)
            assigned.append(zs_m)
            j = len(pb) - 1
        assigned[j].append(blk)
        cap[j] -= len(blk)
    sys: control.StateSpace | None = None
    for pbk, zbl in zip(pb, assigned, strict=True):
        zr = np.concatenate(zbl) if zbl else np.zeros(0, dtype=complex)
        sec = control.tf2ss(control.TransferFunction(_real_poly(zr), _real_poly(pbk), dt))
        sys = sec if sys is None else control.series(sys, sec)
    if sys is None:
        sys = control.StateSpace(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)),
                                 [[1.0]], dt)
    val = complex(np.squeeze(sys(ref)))
    k = float(np.real(target / val)) if val != 0 else 0.0
    return control.StateSpace(sys.A, sys.B, k * np.asarray(sys.C), k * np.asarray(sys.D), dt)


def _to_s(roots: NDArray[np.complex128], dt: float) -> NDArray[np.complex128]:
    if dt > 0:
        with np.errstate(divide="ignore"):
            return np.log(roots.astype(complex)) / dt
    return roots.astype(complex)


def cancel_pole_zero(sys: control.StateSpace | control.TransferFunction, *,
                     tol: float = 0.05, rtol: float = 0.1
                     ) -> tuple[control.StateSpace, tuple[tuple[complex, complex], ...]]:
    """Remove near-cancelling pole/zero pairs of a SISO model.

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        SISO model, continuous or discrete.
    tol : float, optional
        Band around the origin, rad/s: a pole and a zero both within ``tol`` of
        ``s = 0`` cancel (the integrator-type pairs of the closed-loop to
        open-loop step).  Discrete roots are mapped by ``s = log(z) / dt``.
    rtol : float, optional
        Elsewhere a pair cancels when ``|s_p - s_z| <= rtol * |Re s_p|``: its
        factor then changes the frequency response by at most ``rtol``
        (relative) at any frequency.

    Returns
    -------
    model : control.StateSpace
        The model without the pairs (minimal order), same ``dt``.
    pairs : tuple of (pole, zero)
        The cancelled pairs (in the model's own plane: z for discrete).

    Notes
    -----
    Poles and zeros are matched by minimum total distance (assignment
    problem), and complex pairs cancel only together with their conjugates.
    Each pair factor ``(x - z0)/(x - p0)`` (monic, tends to 1 away from the
    pair) is divided out and the leading gain is kept, so the response is
    unchanged wherever the pair's factor is close to 1 and repaired where it
    was not: for a pair near ``s = 0`` that is the band below ``|s_p|``, where
    the thesis's PI phenomenon lives (§2.4.5, SPEC §3.4).  An exact pair leaves
    the transfer function unchanged.  Since
    ``|F(jw) - 1| = |s_p - s_z| / |jw - s_p| <= |s_p - s_z| / |Re s_p|``, the
    relative rule never removes a lightly damped resonance next to a distinct
    anti-resonance or a non-minimum-phase mirror zero.
    """
    from scipy.optimize import linear_sum_assignment

    s = _ss(sys)
    if s.ninputs != 1 or s.noutputs != 1:
        raise ValueError("cancel_pole_zero: sys must be SISO (use minimal realizations for "
                         "MIMO)")
    for name, v in (("tol", tol), ("rtol", rtol)):
        check_number(v, f"cancel_pole_zero: {name}", lo=0)
    dt = float(s.dt) if is_discrete(s) else 0.0
    zs, ps = _zpk(s)
    zs_s, ps_s = _to_s(zs, dt), _to_s(ps, dt)
    accepted: dict[int, int] = {}
    if zs.size and ps.size:
        dist = np.abs(ps_s[:, None] - zs_s[None, :])
        ok = ((np.abs(ps_s)[:, None] <= tol) & (np.abs(zs_s)[None, :] <= tol)) | (
            dist <= rtol * np.abs(ps_s.real)[:, None])
        # most acceptable pairs first, then least total distance
        big = 1.0 + 2.0 * float(np.sum(np.where(ok, dist, 0.0)))
        ri, ci = linear_sum_assignment(np.where(ok, dist, big))
        for i, j in zip(ri, ci, strict=True):
            if ok[i, j]:
                accepted[int(i)] = int(j)
        # complex roots cancel only with their conjugates
        for i in list(accepted):
            if abs(ps[i].imag) <= 1e-9 * max(1.0, abs(ps[i])):
                continue
            mate = [k for k in accepted if k != i and abs(ps[k] - np.conj(ps[i])) <=
                    1e-7 * max(1.0, abs(ps[i]))]
            if not mate:
                accepted.pop(i, None)
    pairs = [(complex(ps[i]), complex(zs[j])) for i, j in sorted(accepted.items())]
    used_z = set(accepted.values())
    keep_p = [i for i in range(ps.size) if i not in accepted]
    if not pairs:
        return s, ()
    kz = np.array([zs[j] for j in range(zs.size) if j not in used_z], dtype=complex)
    kp = ps[np.array(sorted(keep_p), dtype=int)] if keep_p else np.zeros(0, dtype=complex)
    kz = _conj_clean(kz)
    kp = _conj_clean(kp)
    # each pair factor is monic, (x - z0)/(x - p0) -> 1 far from the pair, so the
    # leading gain k of G = k prod(x - z)/prod(x - p) is kept: evaluate at a
    # point away from every root.
    allr = np.concatenate([zs, ps])
    rad = 2.0 * (float(np.max(np.abs(allr))) if allr.size else 1.0) + 1.0
    ref = rad * np.exp(0.7j)
    k = complex(np.squeeze(s(ref))) * np.prod(ref - ps) / np.prod(ref - zs)
    return _from_zp(kz, kp, ref, k * np.prod(ref - kz) / np.prod(ref - kp), dt), tuple(pairs)


def _orth_krylov(A: NDArray[np.float64], B: NDArray[np.float64],
                 tol: float) -> NDArray[np.float64]:
    """Orthonormal basis of the Krylov space span[B, AB, A^2 B, ...] (rank by SVD)."""
    n = A.shape[0]
    scale = max(1.0, float(np.linalg.norm(A, 2)))

    def orth(M: NDArray[np.float64], ref: float) -> NDArray[np.float64]:
        if M.size == 0:
            return np.zeros((n, 0))
        U, sv, _ = np.linalg.svd(M, full_matrices=False)
        return U[:, sv > tol * max(ref, 1e-300)]

    ref = float(np.linalg.norm(B, 2)) if B.size else 0.0
    V = orth(B, ref)
    while V.shape[1] < n:
        W = orth(np.hstack([V, A @ V]), max(ref, 1.0) * scale)
        if W.shape[1] == V.shape[1]:
            break
        V = W
    return V


def minimal_realization(sys: control.StateSpace | control.TransferFunction, *,
                        tol: float = 1e-8) -> control.StateSpace:
    """Remove uncontrollable and unobservable states (MIMO; no slycot).

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        Continuous or discrete model.
    tol : float, optional
        Relative singular-value threshold of the rank decisions.

    Returns
    -------
    control.StateSpace
        Same transfer function (to ``tol``), fewer states.

    Notes
    -----
    Kalman decomposition by orthonormal Krylov bases: the reachable subspace
    ``span[B, AB, ...]`` of ``(A, B)``, then the observable subspace of the
    result via ``(A^T, C^T)``.  Exact (or ``tol``-near) pole/zero cancellations of
    MIMO closed-loop-to-open-loop results, such as the controller's states in
    the controller setup, disappear; near cancellations in the SISO sense are
    :func:`cancel_pole_zero`'s job.
    """
    s = _ss(sys)
    A, B, C, D = (np.asarray(x, dtype=float) for x in (s.A, s.B, s.C, s.D))
    if A.shape[0] == 0:
        return s
    check_positive(tol, "minimal_realization: tol")
    V = _orth_krylov(A, B, tol)
    A1, B1, C1 = V.T @ A @ V, V.T @ B, C @ V
    if A1.shape[0]:
        Wo = _orth_krylov(A1.T, C1.T, tol)
        A1, B1, C1 = Wo.T @ A1 @ Wo, Wo.T @ B1, C1 @ Wo
    return control.StateSpace(A1, B1, C1, D, s.dt)


def _conj_clean(r: NDArray[np.complex128]) -> NDArray[np.complex128]:
    """Snap near-real roots to real so the polynomials stay real."""
    r = r.copy()
    small = np.abs(r.imag) < 1e-9 * np.maximum(1.0, np.abs(r))
    r[small] = r[small].real
    return r


def remove_mode(sys: control.StateSpace | control.TransferFunction, frequency: float, *,
                keep: Literal["dc", "hf"] = "dc") -> control.StateSpace:
    """Remove a named mode (a pole pair and its nearest zero pair) from a SISO model.

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        SISO model, continuous or discrete.
    frequency : float
        Natural frequency of the mode to remove, Hz (e.g. the engine-cycle mode
        at 8.3 Hz at 1000 rpm or 12.5 Hz at 1500 rpm, thesis Table 3-3).
    keep : {"dc", "hf"}, optional
        Keep the DC gain (default) or the gain at the highest frequency.

    Returns
    -------
    control.StateSpace
        Model without the mode (two fewer states for a complex pair).

    Raises
    ------
    ValueError
        If the model has no pole near the frequency (within a factor 2).
    """
    s = _ss(sys)
    if s.ninputs != 1 or s.noutputs != 1:
        raise ValueError("remove_mode: sys must be SISO")
    f = check_positive(frequency, "remove_mode: frequency", what="a frequency in Hz")
    check_choice(keep, "remove_mode: keep", ("dc", "hf"))
    dt = float(s.dt) if is_discrete(s) else 0.0
    zs, ps = _zpk(s)
    ps_s = _to_s(ps, dt)
    w0 = 2 * np.pi * f
    wn = np.abs(ps_s)
    i = int(np.argmin(np.abs(np.log(np.maximum(wn, 1e-300) / w0))))
    if not 0.5 <= wn[i] / w0 <= 2.0:
        raise ValueError(f"frequency: no pole of sys near {f} Hz (nearest natural frequency "
                         f"{wn[i] / (2 * np.pi):.3g} Hz)")
    rm_p = [i]
    if abs(ps[i].imag) > 1e-9:
        j = int(np.argmin(np.abs(ps - np.conj(ps[i])) + (np.arange(ps.size) == i) * 1e300))
        rm_p.append(j)
    zs_s = _to_s(zs, dt)
    rm_z: list[int] = []
    for _ in rm_p:
        if len(rm_z) >= zs.size:
            break
        d = np.abs(zs_s - ps_s[i])
        d[rm_z] = np.inf
        rm_z.append(int(np.argmin(d)))
    kp = np.delete(ps, rm_p)
    kz = np.delete(zs, rm_z)
    if keep == "dc":
        ref = 1.0 + 0j if dt > 0 else 0j
        target = complex(np.squeeze(s(ref))) if dt > 0 else complex(
            np.squeeze(control.dcgain(s)))
    else:
        wr = 0.9 * np.pi / dt if dt > 0 else 100 * np.max(np.abs(ps_s))
        ref = np.exp(1j * wr * dt) if dt > 0 else 1j * wr
        target = complex(np.squeeze(s(ref)))
    return _from_zp(_conj_clean(kz), _conj_clean(kp), ref, target, dt)


def balanced_truncation(sys: control.StateSpace | control.TransferFunction, order: int, *,
                        unstable: Literal["error", "keep"] = "error",
                        margin: float = 1e-6) -> control.StateSpace:
    """Square-root balanced truncation (no slycot).

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        Continuous or discrete model.
    order : int
        States kept, ``1 <= order <= n`` (including kept unstable modes).
    unstable : {"error", "keep"}, optional
        With unstable or marginal modes (integrators, ``|z| >= 1 - margin`` or
        ``Re s >= -margin``): raise, or keep them untouched and reduce only the
        stable part (additive stable/unstable split).
    margin : float, optional
        Stability margin defining the split.

    Returns
    -------
    control.StateSpace

    Raises
    ------
    ValueError
        Unstable modes with ``unstable="error"``, ``order`` out of range or below
        the number of unstable modes.

    Notes
    -----
    Gramians from the Lyapunov equations (``A P + P A^T + B B^T = 0`` or
    ``A P A^T - P + B B^T = 0``), factors ``P = R R^T``, ``Q = L L^T``,
    SVD ``L^T R = U S V^T``; ``T = R V_r S_r^-1/2``, ``T^+ = S_r^-1/2 U_r^T L^T``.
    H-infinity error bound ``2 sum_{i>r} s_i`` (of the stable part).  The split
    uses an ordered real Schur form and a Sylvester equation to decouple the
    blocks: ``G = G_stable + G_unstable``.

    Examples
    --------
    >>> import control
    >>> from vvtlab.identification import balanced_truncation
    >>> g = control.ss(control.tf([1], [1, 1]) * control.tf([1], [0.01, 1]))
    >>> balanced_truncation(g, 1).nstates
    1
    """
    s = _ss(sys)
    n = s.nstates
    check_integer(order, "balanced_truncation: order", lo=1, hi=n)
    check_choice(unstable, "balanced_truncation: unstable", ("error", "keep"))
    A, B, C, D = (np.asarray(x, dtype=float) for x in (s.A, s.B, s.C, s.D))
    disc = is_discrete(s)

    def is_stable(ev: NDArray[np.complex128]) -> NDArray[np.bool_]:
        return np.abs(ev) < 1.0 - margin if disc else ev.real < -margin

    ev = np.linalg.eigvals(A)
    n_uns = int(np.sum(~is_stable(ev)))
    if n_uns and unstable == "error":
        raise ValueError("balanced_truncation: sys must be stable (it has "
                         f"{n_uns} unstable or marginal mode(s)); pass unstable='keep' to "
                         "reduce only the stable part")
    r = int(order)
    if n_uns == 0:
        As, Bs, Cs = A, B, C
        Au = np.zeros((0, 0))
        Bu = np.zeros((0, B.shape[1]))
        Cu = np.zeros((C.shape[0], 0))
    else:
        if r < n_uns:
            raise ValueError(f"order {r} is below the {n_uns} unstable/marginal mode(s) kept")
        if n_uns == n:
            return s
        sort = ((lambda x: abs(x) < 1.0 - margin) if disc
                else (lambda x: x.real < -margin))
        Ts, Z, k = la.schur(A, output="real", sort=sort)
        # Ts = [[A11, A12], [0, A22]], A11 stable (k states); decouple with X:
        # A11 X - X A22 = -A12  ->  blocks diag(A11, A22) under [[I, X], [0, I]]
        A11, A12, A22 = Ts[:k, :k], Ts[:k, k:], Ts[k:, k:]
        X = la.solve_sylvester(A11, -A22, -A12)
        Bz = Z.T @ B
        Cz = C @ Z
        Bs = Bz[:k] - X @ Bz[k:]
        Bu = Bz[k:]
        Cs = Cz[:, :k]
        Cu = Cz[:, :k] @ X + Cz[:, k:]
        As, Au = A11, A22
    rs = r - Au.shape[0]
    if rs == 0:
        Ar, Br, Cr = np.zeros((0, 0)), np.zeros((0, B.shape[1])), np.zeros((C.shape[0], 0))
    else:
        if disc:
            P = la.solve_discrete_lyapunov(As, Bs @ Bs.T)
            Q = la.solve_discrete_lyapunov(As.T, Cs.T @ Cs)
        else:
            P = la.solve_continuous_lyapunov(As, -Bs @ Bs.T)
            Q = la.solve_continuous_lyapunov(As.T, -Cs.T @ Cs)
        R = _psd_factor(P)
        L = _psd_factor(Q)
        U, sv, Vt = np.linalg.svd(L.T @ R)
        Sr = sv[:rs]
        if Sr[-1] <= 1e-14 * max(sv[0], 1e-300):
            raise ValueError(f"order {r} exceeds the minimal order of sys")
        T = R @ Vt[:rs].T / np.sqrt(Sr)[None, :]
        Ti = (U[:, :rs] / np.sqrt(Sr)[None, :]).T @ L.T
        Ar, Br, Cr = Ti @ As @ T, Ti @ Bs, Cs @ T
    nu = Au.shape[0]
    Af = np.block([[Ar, np.zeros((rs, nu))], [np.zeros((nu, rs)), Au]])
    return control.StateSpace(Af, np.vstack([Br, Bu]), np.hstack([Cr, Cu]), D, s.dt)


def _psd_factor(X: NDArray[np.float64]) -> NDArray[np.float64]:
    X = 0.5 * (X + X.T)
    w, V = np.linalg.eigh(X)
    w = np.maximum(w, 0.0)
    return V * np.sqrt(w)[None, :]


def dc_gain(sys: control.StateSpace | control.TransferFunction) -> NDArray[np.float64]:
    """DC gain matrix ``(p, m)`` (``G(1)`` discrete, ``G(0)`` continuous)."""
    s = _ss(sys)
    return np.atleast_2d(np.real(np.asarray(s(1.0 if is_discrete(s) else 0.0))))


def first_dc_gain(sys: control.StateSpace | control.TransferFunction) -> float:
    """``dc_gain(sys)[0, 0]``, NaN when it does not exist (a pole at ``z = 1`` or
    ``s = 0``), without python-control's "singular matrix" warning: the callers (order
    selection, identify's alarms) name such a model in their own words."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            dc = float(np.real(dc_gain(sys)).ravel()[0])
    except (ValueError, np.linalg.LinAlgError):
        return float("nan")
    return dc if np.isfinite(dc) else float("nan")


def frequency_response_hz(sys: control.StateSpace | control.TransferFunction,
                          frequencies: ArrayLike) -> NDArray[np.complex128]:
    """Complex frequency response at ``frequencies`` in Hz, shape ``(F, p, m)``.

    Named for its units and layout: python-control's ``frequency_response`` takes
    rad/s and returns ``(p, m, F)`` arrays (``vvtlab.identification.frequency_response``
    is a deprecated alias of this function).

    Examples
    --------
    >>> import control, numpy as np
    >>> from vvtlab.identification import frequency_response_hz
    >>> g = control.tf([1], [1 / (2 * np.pi), 1])  # corner at 1 Hz
    >>> round(float(abs(frequency_response_hz(g, [1.0])[0, 0, 0])), 4)
    0.7071
    """
    s = _ss(sys)
    f = np.atleast_1d(np.asarray(frequencies, dtype=float))
    w = 2 * np.pi * f
    pts = np.exp(1j * w * float(s.dt)) if is_discrete(s) else 1j * w
    A, B, C, D = (np.asarray(x, dtype=float) for x in (s.A, s.B, s.C, s.D))
    n = A.shape[0]
    out = np.broadcast_to(D.astype(complex), (f.size, *D.shape)).copy()
    if n and f.size:
        # one batched solve for every frequency (F, n, n) \ (F, n, m)
        M = pts[:, None, None] * np.eye(n) - A
        out += C @ np.linalg.solve(M, np.broadcast_to(B.astype(complex), (f.size, *B.shape)))
    return out


def fit_percent(y: ArrayLike, y_model: ArrayLike) -> NDArray[np.float64]:
    """Normalized fit ``100 (1 - ||y - y_model|| / ||y - mean(y)||)`` per channel, %.

    Parameters
    ----------
    y, y_model : array_like, shape (N,) or (N, p)
        Measured and simulated outputs.

    Returns
    -------
    ndarray, shape (p,)
        100 is a perfect fit, 0 is no better than the mean; can be negative.
    """
    a = np.asarray(y, dtype=float)
    b = np.asarray(y_model, dtype=float)
    if a.shape != b.shape:
        raise ValueError(f"y and y_model must have the same shape, got {a.shape} and {b.shape}")
    if a.ndim == 1:
        a, b = a[:, None], b[:, None]
    den = np.linalg.norm(a - a.mean(axis=0), axis=0)
    if np.any(den == 0):
        raise ValueError("y: a constant output channel has no defined fit")
    return np.asarray(100.0 * (1.0 - np.linalg.norm(a - b, axis=0) / den))

"""General-input identification options and the post-COVER steps (issue 10, SPEC §3.3).

``identify(..., method="general")`` estimates Markov parameters by OKID/ARX least
squares and realizes them by q-Markov COVER (as before); then, by default:

1. **Stability.**  The record is taken to come from a stable system unless the
   OKID system Markov parameters grow (largest ``|M_k|`` over the last quarter of
   the estimated lags above that over the first quarter).  For a stable system an
   unstable COVER model has its unstable poles reflected into the unit circle
   (``z -> 1 / conj(z)``, radius at most ``max_radius``), and ``B``, ``D`` are
   re-fitted by least squares.  A model that is still unstable at the end gives
   a ``RuntimeWarning`` that says so.
2. **Prediction-error refinement** (:mod:`vvtlab.identification._pem`): the
   simulation error (stable systems) or the one-step prediction error of the
   innovation form (unstable systems) minimized over the state-space matrices
   with ``scipy.optimize.least_squares``, started from the (stabilized) COVER
   model in balanced coordinates.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any, Literal

import control
import numpy as np
from numpy.typing import NDArray

from vvtlab.identification import _pem
from vvtlab.identification._cover import qmarkov_cover
from vvtlab.identification._lti import balanced_truncation

__all__ = ["GeneralOptions", "default_arx_order"]

F = NDArray[np.float64]
STABILITY = ("auto", "enforce", "free")
REFINE = ("auto", "simulation", "prediction", "none")


@dataclass(frozen=True)
class GeneralOptions:
    """Options of the general-input estimator (``identify(..., method="general")``).

    Attributes
    ----------
    stability : {"auto", "enforce", "free"}
        ``"auto"``: enforce a stable model unless the estimated Markov
        parameters grow (an unstable plant); ``"enforce"``: always; ``"free"``:
        never (an unstable result still gives a warning).
    refine : {"auto", "simulation", "prediction", "none"}
        Prediction-error refinement criterion.  ``"auto"``: ``"simulation"``
        for a stable model, ``"prediction"`` (one-step, innovation form) for an
        unstable one at the fast rate; none for an unstable one with a slow
        output.
    max_radius : float
        Largest pole magnitude after reflecting an unstable pole.
    max_nfev : int
        Residual evaluations allowed to ``scipy.optimize.least_squares``.
    regularization : float
        Weight of ``||theta - theta_0||^2`` relative to ``||y||^2 / ||theta_0||^2``
        (fixes the similarity-transform freedom of the full parametrization;
        small enough not to move the fit).
    """

    stability: Literal["auto", "enforce", "free"] = "auto"
    refine: Literal["auto", "simulation", "prediction", "none"] = "auto"
    max_radius: float = 0.999
    max_nfev: int = 200
    regularization: float = 1e-8

    def __post_init__(self) -> None:
        if self.stability not in STABILITY:
            raise ValueError(f"GeneralOptions.stability must be one of {STABILITY}, got "
                             f"{self.stability!r}")
        if self.refine not in REFINE:
            raise ValueError(f"GeneralOptions.refine must be one of {REFINE}, got "
                             f"{self.refine!r}")
        if not 0.0 < float(self.max_radius) < 1.0:
            raise ValueError(f"GeneralOptions.max_radius must be in (0, 1), got "
                             f"{self.max_radius!r}")
        if isinstance(self.max_nfev, bool) or not isinstance(self.max_nfev, int) \
                or self.max_nfev < 1:
            raise ValueError(f"GeneralOptions.max_nfev must be an integer >= 1, got "
                             f"{self.max_nfev!r}")
        if not float(self.regularization) >= 0.0:
            raise ValueError(f"GeneralOptions.regularization must be >= 0, got "
                             f"{self.regularization!r}")


def default_arx_order(n_samples: int, n_inputs: int, n_outputs: int, order: int | None
                      ) -> int:
    """Observer (ARX) order of the OKID step from the record length.

    ``l = clip(round(N^(1/3)), 10, 40)``, and at least ``2 order``, reduced so
    that the ``(l + 1)(m + p)`` unknowns are at most ``N / 10``.  The observer
    must cover the system order (``l p >= n``) and its bias falls as ``l``
    grows, while its variance grows with ``l / N``: the cube-root rule is the
    usual compromise for ARX approximations of ARMAX data.
    """
    lo = int(np.clip(round(n_samples ** (1.0 / 3.0)), 10, 40))
    lo = max(lo, 2 * (order or 0))
    cap = max(1, n_samples // (10 * (n_inputs + n_outputs)) - 1)
    return max(1, min(lo, cap))


def markov_grow(markov: F) -> bool:
    """True when the tail of a Markov sequence is larger than its head (unstable)."""
    L = markov.shape[0]
    if L < 8:
        return False
    mags = np.abs(markov.reshape(L, -1)).max(axis=1)
    q4 = L // 4
    return bool(mags[L - q4:].max() > mags[1:q4 + 1].max())


def reflect_unstable(A: F, max_radius: float) -> tuple[F, int]:
    """Reflect poles with ``|z| >= 1`` to ``1/conj(z)`` (radius ``<= max_radius``)."""
    lam, V = np.linalg.eig(A)
    bad = np.abs(lam) >= 1.0
    if not np.any(bad):
        return A, 0
    new = lam.copy()
    r = np.minimum(1.0 / np.abs(lam[bad]), max_radius)
    new[bad] = r * np.exp(1j * np.angle(lam[bad]))
    An = np.real(V @ np.diag(new) @ np.linalg.inv(V))
    return An, int(bad.sum())


def _starts(A: F, B: F, C: F, D: F, markov: F, q: int, max_radius: float
            ) -> list[tuple[str, F, F, F, F]]:
    """Start models: the (stabilized) COVER model and, when it exists, the balanced
    truncation of a COVER model of twice the order (a different basin)."""
    out = [("COVER", A, B, C, D)]
    n, p = A.shape[0], C.shape[0]
    nh = min(2 * n, (q - 1) * p)
    if nh > n:
        try:
            hi = qmarkov_cover(markov, q, nh).model
            Ah, _ = reflect_unstable(np.asarray(hi.A), max_radius)
            bt = balanced_truncation(control.StateSpace(Ah, hi.B, hi.C, hi.D, 1.0), n)
            Ab, Bb, Cb, Db = (np.asarray(M, dtype=float) for M in (bt.A, bt.B, bt.C, bt.D))
            out.append((f"balanced truncation of COVER order {nh}", Ab, Bb, Cb, Db))
        except ValueError:
            pass
    return out


def _sim_score(fit: _pem._Fit, U: F, Y: F, ticks: NDArray[np.int64] | None) -> float:
    """From-rest simulation error over the last two thirds of the record."""
    ys = _pem.simulate(fit.A, fit.B, fit.C, fit.D, U) + fit.offset
    if ticks is not None:
        ys = ys[ticks]
    k0 = Y.shape[0] // 3
    err = Y[k0:] - ys[k0:]
    return float(np.sum(err ** 2)) if np.all(np.isfinite(err)) else np.inf


def refine_general(H: control.StateSpace, U: F, Y: F, ticks: NDArray[np.int64] | None, *,
                   markov: F, q: int, options: GeneralOptions, feedthrough: bool
                   ) -> tuple[control.StateSpace, F | None, list[str]]:
    """Stabilize and refine a COVER model on the data; returns (model, gain K, notes).

    ``U`` (N, m) is on the fast grid; ``Y`` (N, p), or (K, p) at fast-grid
    indices ``ticks``.  Means are removed (the model maps deviations).
    Simulation error: each start of :func:`_starts` is refined with the initial
    state estimated, and the COVER start also from rest with the first third of
    the record as warm-up; the candidate with the smallest from-rest simulation
    error on the last two thirds of the record is returned (a model whose fit
    relies on a large fitted initial state does not win).
    """
    notes: list[str] = []
    A, B, C, D = (np.asarray(M, dtype=float) for M in (H.A, H.B, H.C, H.D))
    n = A.shape[0]
    Ud = U - U.mean(axis=0)
    Yd = Y - Y.mean(axis=0)
    stable = {"auto": not markov_grow(markov), "enforce": True,
              "free": False}[options.stability]
    if options.stability == "auto":
        notes.append("general: Markov parameters " + ("decay: stable system assumed" if stable
                                                      else "grow: unstable system assumed"))
    if stable:
        A, nref = reflect_unstable(A, options.max_radius)
        if nref:
            notes.append(f"general: {nref} unstable COVER pole(s) reflected into the unit "
                         "circle")
    crit = options.refine
    if crit == "auto":
        crit = "simulation" if stable or _pem.spectral_radius(A) < 1.0 else (
            "prediction" if ticks is None else "none")
    if n and crit == "simulation" and _pem.spectral_radius(A) >= 1.0:
        notes.append("general: simulation-error refinement skipped (unstable start model)")
        crit = "none"
    K: F | None = None
    kw: dict[str, Any] = {"feedthrough": feedthrough, "max_nfev": options.max_nfev,
          "regularization": options.regularization}
    if n and crit == "none" and stable:
        sizes, th, Cb = _pem.to_blocks(A, C)
        B, D, *_ = _pem.fit_linear(th, sizes, Cb, Ud, Yd, ticks,
                                     feedthrough_inputs=U.shape[1], feedthrough=feedthrough)
        A, C = _pem.block_matrix(th, sizes), Cb
        notes.append("general: B, D re-fitted by least squares (no refinement)")
    elif n and crit == "prediction":
        fit = _pem.refine(A, C, Ud, Yd, ticks, criterion=crit, B0=B, D0=D, **kw)
        A, B, C, D, K = fit.A, fit.B, fit.C, fit.D, fit.K
        notes.append(f"general: prediction-error refinement ({fit.nfev} evaluations), "
                     f"one-step residual RMS {np.sqrt(fit.cost / Yd.size):.4g}")
    elif n and crit == "simulation":
        cands = []
        k0 = Yd.shape[0] // 3
        rows = np.arange(k0, Yd.shape[0]) if ticks is None else ticks[k0:]
        for name, A0, B0, C0, D0 in _starts(A, B, C, D, markov, q, options.max_radius):
            f = _pem.refine(A0, C0, Ud, Yd, ticks, criterion=crit, B0=B0, D0=D0, **kw)
            cands.append((_sim_score(f, Ud, Yd, ticks), name + ", initial state fitted", f))
            if name == "COVER":
                f = _pem.refine(A0, C0, Ud, Yd[k0:], rows, criterion=crit, B0=B0, D0=D0,
                                x0=False, **kw)
                cands.append((_sim_score(f, Ud, Yd, ticks), name + ", from rest", f))
        score, name, fit = min(cands, key=lambda c: c[0])
        A, B, C, D = fit.A, fit.B, fit.C, fit.D
        notes.append(f"general: simulation-error refinement, {len(cands)} candidates, "
                     f"chosen: {name} (from-rest RMS error "
                     f"{np.sqrt(score / max(Yd[Yd.shape[0] // 3:].size, 1)):.4g})")
    rho = _pem.spectral_radius(A)
    if rho >= 1.0:
        msg = (f"the identified model is unstable (spectral radius {rho:.4g})" +
               ("" if not stable else "; the data suggested a stable system"))
        notes.append("general: " + msg)
        warnings.warn(f"identify: {msg}", RuntimeWarning, stacklevel=3)
    return control.StateSpace(A, B, C, D, H.dt), K, notes

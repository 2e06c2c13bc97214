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
2. **Prediction-error refinement** (:mod:`vvtlab.identification._pem`), started
   from the (stabilized) COVER model and from the balanced truncation of a
   COVER model of twice the order (unless its poles are all within
   :data:`SAME_START` of COVER's: the same basin).

   - Stable systems: the simulation error with a fitted initial state, plus
     ``rest_weight`` times the simulation error *from rest* over the second
     half of the record (a fitted initial state must not carry the fit: without
     this term, at higher orders the optimizer parks a mode on the unit circle
     and cancels its response with the initial state, a model that fails from
     rest), with an output offset and linear drift as nuisance terms; the starts
     race (:data:`RACE_NFEV` evaluations each, then the best one still going goes
     on), and the start whose refined criterion is smallest wins.
   - Unstable systems: the one-step prediction error of the innovation form;
     its many linear parameters over-fit, so the candidates (each start,
     refined or not) are fitted on the first ``1 - holdout`` of the record and
     chosen by their one-step error on the held-out tail, and the linear
     parameters are re-estimated on the whole record.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, replace
from typing import Any, Literal

import control
import numpy as np
from numpy.typing import NDArray

from vvtlab._validate import check_bool, check_choice, check_integer
from vvtlab.identification import _pem
from vvtlab.identification._cover import qmarkov_cover
from vvtlab.identification._keep import keep_rival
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
    rest_weight : float
        Simulation error: weight of the from-rest error over the second half of
        the record relative to the fitted-initial-state error over all of it.
        0 leaves the initial state free; large values bias the fit by the
        record's own initial transient (the true state at the first sample is
        not zero).
    drift : bool
        Simulation error: fit a linear output drift besides the offset (nuisance
        terms, not part of the model).
    holdout : float
        One-step prediction error: trailing fraction of the record that chooses
        the predictor poles (in (0, 0.5]).
    keep_margin : float
        Simulation-error refinement keeps what the data support: the refined model
        replaces the unrefined one (COVER poles, ``B``, ``D`` by least squares, as
        ``refine="none"``) only if its fit of the record (initial state, offset, drift
        fitted by least squares) is not lower, and a new negative-real z-pole (no
        continuous equivalent) or a pole moved toward the unit circle buys more
        than ``keep_margin`` fit-% points (2: the :class:`OrderSelection` tolerance).
        ``notes`` say which was kept.
    """

    stability: Literal["auto", "enforce", "free"] = "auto"
    refine: Literal["auto", "simulation", "prediction", "none"] = "auto"
    max_radius: float = 0.999
    max_nfev: int = 200
    regularization: float = 1e-8
    rest_weight: float = 0.1
    drift: bool = True
    holdout: float = 0.25
    keep_margin: float = 2.0

    def __post_init__(self) -> None:
        check_choice(self.stability, "GeneralOptions.stability", STABILITY)
        check_choice(self.refine, "GeneralOptions.refine", REFINE)
        if not 0.0 < float(self.max_radius) < 1.0:
            raise ValueError(f"GeneralOptions.max_radius must be in (0, 1), got "
                             f"{self.max_radius!r}")
        check_integer(self.max_nfev, "GeneralOptions.max_nfev", lo=1)
        if not float(self.regularization) >= 0.0:
            raise ValueError(f"GeneralOptions.regularization must be >= 0, got "
                             f"{self.regularization!r}")
        if not 0.0 <= float(self.rest_weight) < np.inf:
            raise ValueError(f"GeneralOptions.rest_weight must be finite and >= 0, got "
                             f"{self.rest_weight!r}")
        check_bool(self.drift, "GeneralOptions.drift")
        if not float(self.keep_margin) >= 0.0:
            raise ValueError(f"GeneralOptions.keep_margin must be >= 0 fit-% points, got "
                             f"{self.keep_margin!r}")
        if not 0.0 < float(self.holdout) <= 0.5:
            raise ValueError(f"GeneralOptions.holdout must be in (0, 0.5], got "
                             f"{self.holdout!r}")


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


#: Two start models whose poles are all this close (:func:`pole_distance`) start in the
#: same basin: the second is not refined.  Why 0.02: on the shared DaISy records (orders
#: 2..8, both starts refined to convergence) every balanced-truncation start within 0.015
#: of the COVER start refined to COVER's simulation-error criterion to 6 digits (robot
#: arm orders 2, 6, 7, exchanger 2..8); those 0.84 .. 1.47 apart ended in other basins
#: (robot arm 3, 4, 5), one 0.2 apart in the same (robot arm 8: both are refined); the
#: ball-and-beam starts (prediction error) are 0.043 .. 0.052 apart: both are kept.
SAME_START = 0.02


def pole_distance(A1: F, A2: F) -> float:
    """Largest distance from a pole of either matrix to the nearest pole of the other
    (the Hausdorff distance of the two pole sets in the z-plane)."""
    p1, p2 = np.linalg.eigvals(A1), np.linalg.eigvals(A2)
    d = np.abs(p1[:, None] - p2[None, :])
    return float(max(d.min(axis=1).max(), d.min(axis=0).max())) if d.size else 0.0


def _starts(A: F, B: F, C: F, D: F, markov: F, q: int, max_radius: float
            ) -> list[tuple[str, F, F, F, F]]:
    """Start models: the (stabilized) COVER model and, when it exists and its poles are
    not all within :data:`SAME_START` of COVER's, the balanced truncation of a COVER
    model of twice the order (a different basin)."""
    out = [("COVER", A, B, C, D)]
    n, p = A.shape[0], C.shape[0]
    nh = min(2 * n, (q - 1) * p)
    if nh > n:
        try:
            hi = qmarkov_cover(markov, q, nh).model
            Ah, _ = reflect_unstable(np.asarray(hi.A), max_radius)
            bt = balanced_truncation(control.StateSpace(Ah, hi.B, hi.C, hi.D, 1.0), n)
            Ab, Bb, Cb, Db = (np.asarray(M, dtype=float) for M in (bt.A, bt.B, bt.C, bt.D))
            if pole_distance(A, Ab) > SAME_START:
                out.append((f"balanced truncation of COVER order {nh}", Ab, Bb, Cb, Db))
        except ValueError:
            pass
    return out


#: Evaluations each start gets before only the start with the smaller criterion goes on
#: (the others go on only if that one's result is rejected by the keep rule).  Why 5:
#: after 5 evaluations the DaISy robot arm's starts are 110x apart where they end in
#: different basins (order 5; the better one goes on), and equal to 4 digits where they
#: end in the same one (order 8), while each fit's first evaluations buy the most.  A
#: start that has converged within them does not end the race: at order 3 the COVER
#: start, still going at a criterion 3 % above the converged balanced truncation's, ends
#: 25x below it (a crawl), so the best start still going always goes on.
RACE_NFEV = 5


def _refine_simulation(starts: list[tuple[str, F, F, F, F]], U: F, Y: F,
                       ticks: NDArray[np.int64] | None, options: GeneralOptions,
                       kw: dict[str, Any],
                       admit: Any = None) -> tuple[_pem._Fit, str]:
    """Simulation-error refinement from the starts; the smallest criterion wins.

    Every start is refined on the same criterion (fitted initial state, the
    from-rest term weighted by ``options.rest_weight``, offset and drift), so
    their criterion values compare directly.  With several starts each gets
    :data:`RACE_NFEV` evaluations first; those that converged are candidates as they
    are, and of those still going the one with the smallest criterion goes on, the next
    only while no candidate is admitted.  ``admit(fit) -> bool`` (the keep rule) passes
    over fits it rejects; a rejected fit whose iterates went onto the negative real
    axis is also refined off it.
    """
    cap = int(kw["max_nfev"])

    def run(A0: F, B0: F, C0: F, D0: F, nfev: int, positive: bool = False, spent: int = 0
            ) -> _pem._Fit:
        return _pem.refine(A0, C0, U, Y, ticks, criterion="simulation", B0=B0, D0=D0,
                           drift=options.drift, rest_weight=options.rest_weight,
                           positive_real=positive, spent=spent, **{**kw, "max_nfev": nfev})

    race = len(starts) > 1 and cap > RACE_NFEV + 1  # the race itself spends RACE_NFEV + 1
    heads = [run(A0, B0, C0, D0, RACE_NFEV) if race else None
             for _, A0, B0, C0, D0 in starts]
    going = [k for k, h in enumerate(heads) if h is None or h.stop.startswith("stopped at")]
    going.sort(key=lambda k: heads[k].cost if heads[k] is not None else 0.0)  # type: ignore[union-attr]
    fits: list[tuple[str, _pem._Fit]] = []

    def add(k: int, f: _pem._Fit) -> None:
        name, A0, B0, C0, D0 = starts[k]
        fits.append((name, f))
        if admit is not None and f.visited_negative_real and not admit(f):
            fits.append((f"{name}, kept off the negative real axis",
                         run(A0, B0, C0, D0, cap, positive=True)))

    for k, h in enumerate(heads):  # converged (or not refinable) within RACE_NFEV
        if h is not None and k not in going:
            add(k, h)
    went_on = 0
    for k in going:  # the rest go on from where they are, best first
        if race and went_on and (admit is None or any(admit(g) for _, g in fits)):
            break
        went_on += 1
        h = heads[k]
        if h is None:
            _, A0, B0, C0, D0 = starts[k]
            add(k, run(A0, B0, C0, D0, cap))
        else:
            f = run(h.A, h.B, h.C, h.D, cap - h.nfev, spent=h.nfev)
            add(k, replace(f, visited_negative_real=f.visited_negative_real
                           or h.visited_negative_real))
    ranked = sorted(fits, key=lambda c: c[1].cost)
    ok = [c for c in ranked if admit is None or admit(c[1])]
    name, fit = (ok or ranked)[0]
    rms = np.sqrt(fit.cost / Y.size)
    how = (f"{len(starts)} starts, {RACE_NFEV} evaluations each, {went_on} going on"
           if race else f"{len(fits)} start{'s' if len(fits) > 1 else ''}")
    return fit, (f"general: simulation-error refinement ({how}; initial state "
                 f"fitted, from-rest weight {options.rest_weight:g} on the second half"
                 f"{', offset and drift' if options.drift else ', offset'}), chosen: {name} "
                 f"(criterion RMS {rms:.4g}; {fit.stop})")


def _predict(fit: _pem._Fit, U: F, Y: F) -> F:
    """One-step prediction of the innovation-form fit from its own initial state."""
    assert fit.K is not None
    return _pem.simulate(*_pem.predictor(fit.A, fit.B, fit.C, fit.D, fit.K),
                         np.hstack([U, Y]), fit.x0) + fit.offset


def _refine_prediction(starts: list[tuple[str, F, F, F, F]], U: F, Y: F,
                       options: GeneralOptions, kw: dict[str, Any]
                       ) -> tuple[_pem._Fit, str]:
    """One-step prediction-error refinement with the predictor poles chosen on held-out data.

    The predictor's linear parameters (``B``, ``K``, ``D``, initial state) are
    many and the one-step criterion rewards fitting noise, so each start is
    refined on the first ``1 - holdout`` of the record, and also kept with only
    its linear parameters solved (no refinement); the candidate with the
    smallest one-step error on the held-out tail (predictor run from its fitted
    initial state over the whole record) gives the predictor poles, and the
    linear parameters are then re-estimated on the whole record.
    """
    N = Y.shape[0]
    nf = N - round(options.holdout * N)
    n = starts[0][1].shape[0]
    if nf < 10 * (n + 1) or N - nf < 10:
        fits = [(name, _pem.refine(A0, C0, U, Y, None, criterion="prediction", B0=B0,
                                   D0=D0, **kw)) for name, A0, B0, C0, D0 in starts]
        name, fit = min(fits, key=lambda c: c[1].cost)
        return fit, (f"general: prediction-error refinement ({len(fits)} starts, record too "
                     f"short for a hold-out), chosen: {name}, one-step residual RMS "
                     f"{np.sqrt(fit.cost / Y.size):.4g}")
    cands = []
    for name, A0, B0, C0, D0 in starts:
        for nfev, how in ((kw["max_nfev"], "refined"), (0, "not refined")):
            f = _pem.refine(A0, C0, U[:nf], Y[:nf], None, criterion="prediction", B0=B0,
                            D0=D0, **{**kw, "max_nfev": nfev})
            e = Y[nf:] - _predict(f, U, Y)[nf:]
            score = float(np.sum(e ** 2)) if np.all(np.isfinite(e)) else np.inf
            cands.append((score, f"{name}, {how}", f))
    score, name, best = min(cands, key=lambda c: c[0])
    assert best.K is not None
    fit = _pem.refine(best.A, best.C, U, Y, None, criterion="prediction", B0=best.B,
                      D0=best.D, K0=best.K, **{**kw, "max_nfev": 0})
    return fit, (f"general: prediction-error refinement on the first {nf} of {N} samples, "
                 f"{len(cands)} candidates, chosen by the one-step error on the last "
                 f"{N - nf}: {name} (held-out RMS {np.sqrt(score / Y[nf:].size):.4g}); B, D, "
                 f"K re-estimated on the whole record, one-step residual RMS "
                 f"{np.sqrt(fit.cost / Y.size):.4g}")


def _unrefined(A: F, C: F, Ud: F, Yd: F, ticks: NDArray[np.int64] | None, feedthrough: bool
               ) -> tuple[F, F, F, F]:
    """The COVER poles kept, ``B`` and ``D`` by least squares (``refine="none"``)."""
    sizes, th, Cb = _pem.to_blocks(A, C)
    lin = _pem.fit_linear(th, sizes, Cb, Ud, Yd, ticks, feedthrough_inputs=Ud.shape[1],
                          feedthrough=feedthrough)
    return _pem.block_matrix(th, sizes), lin.B, Cb, lin.D


def _record_fit(M: tuple[F, F, F, F], Ud: F, Yd: F, ticks: NDArray[np.int64] | None,
                feedthrough: bool, drift: bool) -> float:
    """Fit % of the model on the record with its initial state (and the offset, drift)
    fitted by least squares, poles and ``C`` as given, ``B``, ``D`` re-solved: a record
    that starts mid-operation is judged on the dynamics, not on a state nobody knows."""
    A, _, C, _ = M
    if _pem.spectral_radius(A) >= 1.0:
        return float("-inf")
    sizes, th, Cb = _pem.to_blocks(A, C)
    r = _pem.fit_linear(th, sizes, Cb, Ud, Yd, ticks, feedthrough_inputs=Ud.shape[1],
                        feedthrough=feedthrough, drift=drift).residual
    den = float(np.linalg.norm(Yd - Yd.mean(axis=0)))
    return 100.0 * (1.0 - float(np.linalg.norm(r)) / den) if den > 0 else float("nan")


class _KeepRule:
    """The keep rule (:func:`keep_rival`) of refined fits against the unrefined ``base``:
    ``rule(fit) -> (keep, why)``, the base's record fit computed once and each fit's
    verdict once (the start race asks about the same fit several times)."""

    def __init__(self, base: tuple[F, F, F, F], Ud: F, Yd: F,
                 ticks: NDArray[np.int64] | None, options: GeneralOptions, feedthrough: bool,
                 dt: float) -> None:
        self.args = (Ud, Yd, ticks, feedthrough, options.drift)
        self.base = control.StateSpace(*base, dt)
        self.fb = _record_fit(base, *self.args)
        self.margin, self.dt = options.keep_margin, dt
        self.seen: dict[int, tuple[_pem._Fit, tuple[bool, str]]] = {}

    def __call__(self, f: _pem._Fit) -> tuple[bool, str]:
        if id(f) not in self.seen:  # the fit is kept with its verdict: its id stays unique
            cand = (f.A, f.B, f.C, f.D)
            self.seen[id(f)] = (f, keep_rival(
                self.base, self.fb, control.StateSpace(*cand, self.dt),
                _record_fit(cand, *self.args), self.margin, "refined"))
        return self.seen[id(f)][1]


def refine_general(H: control.StateSpace, U: F, Y: F, ticks: NDArray[np.int64] | None, *,
                   markov: F, q: int, options: GeneralOptions, feedthrough: bool,
                   quick: bool = False) -> tuple[control.StateSpace, F | None, list[str]]:
    """Stabilize and refine a COVER model on the data; returns (model, gain K, notes).

    ``U`` (N, m) is on the fast grid; ``Y`` (N, p), or (K, p) at fast-grid
    indices ``ticks``.  Means are removed (the model maps deviations).  The
    starts are those of :func:`_starts`; simulation error:
    :func:`_refine_simulation`, one-step prediction error:
    :func:`_refine_prediction`.  ``quick`` (order scoring): the COVER start alone, no
    second pass off the negative real axis (the keep rule still judges the result).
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
        crit = "simulation" if stable or not _pem.not_asymptotically_stable(
            _pem.spectral_radius(A)) else (
            "prediction" if ticks is None else "none")
    if n and crit == "simulation" and _pem.not_asymptotically_stable(_pem.spectral_radius(A)):
        notes.append("general: simulation-error refinement skipped (unstable start model)")
        crit = "none"
    K: F | None = None
    kw: dict[str, Any] = {"feedthrough": feedthrough, "max_nfev": options.max_nfev,
                          "regularization": options.regularization}
    if n and crit == "none" and stable:
        A, B, C, D = _unrefined(A, C, Ud, Yd, ticks, feedthrough)
        notes.append("general: B, D re-fitted by least squares (no refinement)")
    elif n and crit in ("prediction", "simulation"):
        starts = (_starts(A, B, C, D, markov, q, options.max_radius) if not quick
                  else [("COVER", A, B, C, D)])
        judged = crit == "simulation" and _pem.spectral_radius(A) < 1.0
        base = _unrefined(A, C, Ud, Yd, ticks, feedthrough) if judged else (A, B, C, D)
        rule = _KeepRule(base, Ud, Yd, ticks, options, feedthrough, float(H.dt)) \
            if judged else None

        def admit(f: _pem._Fit) -> bool:
            assert rule is not None
            return rule(f)[0]

        fit, note = (_refine_prediction(starts, Ud, Yd, options, kw) if crit == "prediction"
                     else _refine_simulation(starts, Ud, Yd, ticks, options, kw,
                                             admit if judged and not quick else None))
        notes.append(note)
        keep = True
        if rule is not None:
            keep, why = rule(fit)
            notes.append(f"general: {'refined' if keep else 'unrefined'} model kept ({why})")
        if keep:
            A, B, C, D, K = fit.A, fit.B, fit.C, fit.D, fit.K
        else:
            A, B, C, D = base
    rho = _pem.spectral_radius(A)
    if _pem.not_asymptotically_stable(rho):
        msg = (f"the identified model is unstable (spectral radius {rho:.4g}, on or outside "
               f"the unit circle within {_pem.UNIT_CIRCLE_MARGIN:g})" +
               ("" if not stable else "; the data suggested a stable system"))
        notes.append("general: " + msg)
        warnings.warn(f"identify: {msg}", RuntimeWarning, stacklevel=3)
    return control.StateSpace(A, B, C, D, H.dt), K, notes

"""Stages of :func:`identify`, callable one by one.

``estimate_markov`` (with the data-driven estimator choice), ``markov_ratio`` and
``command_from_controller`` (the two-stage closed-loop route), ``open_loop`` (the
setup formulas and the pole/zero cancellation).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Literal

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from vvtlab._validate import check_bool, check_choice, check_integer, renamed_argument
from vvtlab.identification._closedloop import controller_statespace, open_loop_from_closed_loop
from vvtlab.identification._data import MarkovEstimate, as_2d, check_dt, event_ticks
from vvtlab.identification._errors import OutputTimesError
from vvtlab.identification._lti import cancel_pole_zero, d2c, minimal_realization
from vvtlab.identification._markov_ls import markov_general, markov_white
from vvtlab.identification._markov_prbs import markov_prbs
from vvtlab.identification._options import CancelRule, MarkovOptions, PrbsOptions
from vvtlab.identification._prbs_detect import detect_prbs
from vvtlab.signals import mseq_period

__all__ = ["OpenLoop", "command_from_controller", "estimate_markov", "held_output",
           "markov_ratio", "open_loop"]

METHODS = ("auto", "prbs", "white", "general")
Method = Literal["auto", "prbs", "white", "general"]


# --------------------------------------------------------------------------- estimator choice


def _residues_visited(ticks: NDArray[np.int64], N: int, period: int, m: int,
                      discard: int | None) -> tuple[int, int]:
    n_per = N // period
    disc = (1 if n_per >= 2 else 0) if discard is None else int(discard)
    start, stop = disc * period, n_per * period
    k = ticks[(ticks >= start) & (ticks < stop)]
    return int(np.unique((k - start) % m).size), m


def _choose_method(U: NDArray[np.float64], ticks: NDArray[np.int64] | None,
                   prbs_order: int | None, prbs: PrbsOptions
                   ) -> tuple[str, str, str | None]:
    """(method, why, bias) for ``method="auto"``; ``bias`` names why the exact periodic
    estimator is not exact on this record (``None`` when it is)."""
    N, m_in = U.shape
    if m_in > 2:
        return "general", f"{m_in} excitation columns: OKID/ARX least squares", None
    try:
        infos = [detect_prbs(U[:, j], prbs_order, "auto") for j in range(m_in)]
    except ValueError as exc:
        if prbs_order is not None:  # the user says it is one: a wrong order is an error
            raise
        return "general", f"no PRBS found in the input ({exc}): general-input estimator", None
    if m_in == 2 and sorted(i[1] for i in infos) != ["inverse", "plain"]:
        return "general", "two excitations that are not an inverse and a plain PRBS", None
    n, kd, period = infos[0][0], infos[0][1], infos[0][2]
    m = mseq_period(n)
    n_per = N // (2 * m if m_in == 2 else period)
    if prbs.discard_periods is not None:
        kept = f"{n_per - prbs.discard_periods} steady"
    else:
        kept = "the measured start-up transient skipped" if n_per >= 2 else "none dropped"
    what = f"{kd} PRBS of order {n} detected ({n_per} whole periods, {kept})"
    if ticks is None:
        return "prbs", f"{what}, output at every tick: exact periodic estimator", None
    steps = np.diff(ticks)
    per = 2 * m if m_in == 2 else period
    nres = per if m_in == 2 else m
    seen, _ = _residues_visited(ticks, N, per, nres, prbs.discard_periods)
    if steps.size and np.any(steps != steps[0]):
        bias = (f"the tick spacing of the output samples is irregular ({int(steps.min())} to "
                f"{int(steps.max())} ticks: events between ticks or jittered), so the "
                "samples folded onto one residue were taken at different fractions of a "
                "tick and the exact periodic estimator mixes them with unequal weights")
        return "general", (f"{what}, but {bias}: robust multi-rate FIR least squares "
                           "used"), bias
    if seen < nres:
        p = int(steps[0]) if steps.size else 0
        return "general", (f"{what}, but the output (every {p} ticks) visits {seen} of "
                           f"{nres} residues (gcd({p}, {nres}) = {math.gcd(p, nres)}): "
                           "multi-rate FIR least squares used"), None
    return "prbs", (f"{what}, output every {int(steps[0])} ticks visits all {nres} residues: "
                    "exact periodic estimator"), None


def run_estimator(U: NDArray[np.float64], Y: NDArray[np.float64],
              ticks: NDArray[np.int64] | None, *, dt: float, method: str, q: int,
              order: int | None, prbs_order: int | None, prbs: PrbsOptions,
              estimator: MarkovOptions, what: str = "") -> MarkovEstimate:
    """The estimator stage on arrays already on the fast grid (``ticks`` checked)."""
    check_choice(method, "method", METHODS)
    N = U.shape[0]
    notes: list[str] = []
    meth = method
    if method == "auto":
        meth, why, _ = _choose_method(U, ticks, prbs_order, prbs)
        notes.append(f"method 'auto' -> '{meth}'{what}: {why}")
    elif method == "prbs":
        if U.shape[1] > 2:
            raise ValueError(f"method='prbs' takes one excitation column, or two (an inverse "
                             f"and a plain PRBS of the same order), got {U.shape[1]}; use "
                             "method='general'")
        _, _, bias = _choose_method(U, ticks, prbs_order, prbs)
        if bias is not None:
            msg = f"method='prbs'{what} is biased here: {bias}; use method='auto' or 'general'"
            warnings.warn(msg, RuntimeWarning, stacklevel=3)
            notes.append(msg)
    if meth == "prbs":
        est = markov_prbs(U, Y, dt=dt, prbs_order=prbs_order,
                          discard_periods=prbs.discard_periods, output_ticks=ticks,
                          output_offset=prbs.output_offset)
        if estimator.n_markov is not None:
            est = _truncate(est, int(estimator.n_markov))
    else:
        nm = estimator.n_markov_for(q, N)
        if meth == "white":
            est = markov_white(U, Y, nm, dt=dt, output_ticks=ticks)
        else:
            lo = (estimator.arx_for(order, N, U.shape[1], Y.shape[1]) if ticks is None
                  else estimator.fir_for(q))
            est = markov_general(U, Y, nm, dt=dt, arx_order=lo, offset=estimator.offset,
                                 output_ticks=ticks)
    return _with_notes(est, tuple(notes) + est.notes)


def _truncate(est: MarkovEstimate, n: int) -> MarkovEstimate:
    pp = None if est.per_period is None else est.per_period[:, :n]
    return _replace(est, markov=est.markov[:n], per_period=pp)


def _with_notes(est: MarkovEstimate, notes: tuple[str, ...]) -> MarkovEstimate:
    return _replace(est, notes=notes)


def _replace(est: MarkovEstimate, **kw: object) -> MarkovEstimate:
    from dataclasses import replace

    return replace(est, **kw)  # type: ignore[arg-type]


def fast_ticks(output_times: ArrayLike | None, Y: NDArray[np.float64], N: int, *, dt: float,
               t0: float) -> tuple[NDArray[np.int64] | None, NDArray[np.float64], list[str]]:
    """Ticks (ceil rule) of the output samples inside the record, the kept samples, notes."""
    if output_times is None:
        if Y.shape[0] != N:
            raise ValueError(f"y has {Y.shape[0]} samples but u has {N}; give output_times "
                             "for a slow or event-based output")
        return None, Y, []
    tt = np.asarray(output_times, dtype=float)
    if tt.ndim != 1 or tt.shape[0] != Y.shape[0]:
        raise ValueError(f"output_times must have shape ({Y.shape[0]},) to match y, got "
                         f"{tt.shape}")
    ticks = event_ticks(tt, dt=dt, t0=t0)
    tol = 1e-9 * dt
    before, after = tt < t0 - tol, tt > t0 + N * dt + tol
    if np.any(before) or np.any(after):
        span = f"[{t0:.6g}, {t0 + N * dt:.6g}] s"
        raise OutputTimesError(
            f"output_times: {int(before.sum())} sample(s) before and {int(after.sum())} "
            f"after the input record {span} (first {tt[0]:.6g} s, last {tt[-1]:.6g} s); the "
            "input there is unknown, so they cannot be used: check t0 and the time base "
            "of the event times, or cut the output to the input's span")
    keep = (ticks >= 0) & (ticks < N)
    notes = []
    if not np.all(keep):
        notes.append(f"{int(np.sum(~keep))} output sample(s) in the last tick of the input "
                     "record (seen by no controller tick) were dropped")
        ticks, Y = ticks[keep], Y[keep]
    if ticks.size == 0:
        raise ValueError("output_times: no output sample falls inside the input record")
    if ticks.size == N and np.all(ticks == np.arange(N)):
        return None, Y, notes
    off = (tt[keep] - t0) / dt - ticks
    on_grid = bool(np.all(np.abs(off) <= 1e-9))
    notes.append(f"output: {ticks.size} event samples, " + (
        "on the tick grid" if on_grid else
        f"{int(np.sum(np.abs(off) > 1e-9))} between ticks (each assigned to the tick at or "
        "after it, the ceil rule)"))
    return ticks, Y, notes


def estimate_markov(u: ArrayLike, y: ArrayLike, *, dt: float,
                    output_times: ArrayLike | None = None, t0: float = 0.0,
                    method: Method = "auto", prbs_order: int | None = None,
                    q: int | None = None, order: int | None = None,
                    prbs: PrbsOptions | None = None,
                    estimator: MarkovOptions | None = None,
                    markov: int | None = None) -> MarkovEstimate:
    """Markov parameters of ``u -> y`` at the fast rate, estimator chosen from the data.

    Parameters
    ----------
    u : array_like, shape (N,) or (N, m)
        Input on the fast grid ``t0 + k dt``.
    y : array_like, shape (N,) / (N, p), or (K,) / (K, p) with ``output_times``
        Output.
    dt : float
        Fast sample period, s.
    output_times : array_like, shape (K,), optional
        Output sample times, s (event-based output); each sample goes to the
        tick ``ceil((t - t0) / dt)`` (:func:`event_ticks`).
    t0 : float, optional
        Time of the first fast sample, s.
    method : {"auto", "prbs", "white", "general"}
        ``"auto"`` looks at the record: a PRBS input (given ``prbs_order`` or
        detected), a fast output or a regular slow output that visits every
        residue of the period -> the exact periodic estimator
        (:func:`markov_prbs`); an irregular tick spacing (events between
        ticks, jitter), missing residues or a non-PRBS input -> the general
        estimator (:func:`markov_general`, multi-rate FIR for a slow output).
        The choice and the reason are the first entry of ``notes``.  Forcing
        ``"prbs"`` on an irregularly sampled output warns and names the reason.
    prbs_order : int, optional
        PRBS order of the excitation (checked; detected when omitted).
    q : int, optional
        Number of Markov parameters that will be matched (default 60); sets the
        general estimator's default lengths (:class:`MarkovOptions`).
    order : int, optional
        Model order, for the default ARX order.
    prbs, estimator : PrbsOptions, MarkovOptions, optional
        Estimator options (named defaults); ``PrbsOptions.prbs_order`` is the
        ``prbs_order`` (give one of the two).
    markov : int, optional
        Deprecated name of ``q`` (``MarkovEstimate.markov`` is the array); warns.

    Returns
    -------
    MarkovEstimate

    Examples
    --------
    >>> import scipy.signal as sig, vvtlab as v
    >>> u = v.inverse_prbs(7, periods=3)
    >>> est = v.estimate_markov(u, sig.lfilter([0.0, 0.5], [1.0, -0.5], u), dt=0.005)
    >>> est.method, [round(float(x), 6) + 0.0 for x in est.markov[:3, 0, 0]]
    ('prbs', [0.0, 0.5, 0.25])
    """
    d = check_dt(dt)
    U, Y = as_2d(u, "u"), as_2d(y, "y")
    ticks, Y, notes = fast_ticks(output_times, Y, U.shape[0], dt=d, t0=t0)
    q = check_integer(renamed_argument(q, markov, "estimate_markov: q", "markov", default=60),
                      "estimate_markov: markov" if markov is not None else "estimate_markov: q",
                      lo=2)
    popt = prbs or PrbsOptions()
    if prbs_order is not None and popt.prbs_order is not None:
        raise TypeError("estimate_markov: prbs_order= and prbs=PrbsOptions(prbs_order=...) "
                        "both given; give one")
    est = run_estimator(U, Y, ticks, dt=d, method=method, q=q, order=order,
                        prbs_order=popt.prbs_order if prbs_order is None else prbs_order,
                        prbs=popt, estimator=estimator or MarkovOptions())
    return _with_notes(est, tuple(notes) + est.notes)


# --------------------------------------------------------------------------- command route


def held_output(Y: NDArray[np.float64], ticks: NDArray[np.int64] | None, N: int
                ) -> NDArray[np.float64]:
    """The output the controller sees at each of the ``N`` ticks: the latest sample at or
    before the tick (before the first sample: the first sample)."""
    if ticks is None:
        return Y
    last = np.searchsorted(ticks, np.arange(N), side="right") - 1
    return Y[np.maximum(last, 0)]


def command_from_controller(r: ArrayLike, y_held: ArrayLike, controller: control.StateSpace
                            ) -> NDArray[np.float64]:
    """The command ``u = K(r - y_held)`` a discrete controller computes, ``(N, m)``.

    Parameters
    ----------
    r, y_held : array_like, shape (N,) or (N, p)
        Reference and the held output on the fast grid.
    controller : control.StateSpace
        Discrete controller at the grid's period (e.g. from :func:`controller_statespace`),
        started from rest.
    """
    R, Yh = as_2d(r, "r"), as_2d(y_held, "y_held")
    E = R - Yh
    K = controller
    if K.nstates == 0:
        return np.asarray(E @ np.asarray(K.D, dtype=float).T, dtype=float)
    return simulate_lti(K, E)


def simulate_lti(model: control.StateSpace, U: NDArray[np.float64]) -> NDArray[np.float64]:
    """Response ``(N, p)`` of a discrete model from rest, by one IIR filter per channel
    pair (``scipy.signal.lfilter``: C speed, unlike a time-stepping loop)."""
    import scipy.signal as sig

    A, B, C, D = (np.asarray(x, dtype=float) for x in (model.A, model.B, model.C, model.D))
    out = np.zeros((U.shape[0], C.shape[0]))
    for j in range(B.shape[1]):
        for i in range(C.shape[0]):
            if A.shape[0] == 0:
                out[:, i] += D[i, j] * U[:, j]
                continue
            num, den = sig.ss2tf(A, B[:, j:j + 1], C[i:i + 1], D[i:i + 1, j:j + 1])
            out[:, i] += sig.lfilter(np.ravel(num), den, U[:, j])
    return out


def markov_ratio(numerator: ArrayLike, denominator: ArrayLike) -> NDArray[np.float64]:
    """Markov parameters of ``N D^-1`` from those of ``N`` (p x r) and ``D`` (m x r).

    Parameters
    ----------
    numerator : array_like, shape (L, p, r)
    denominator : array_like, shape (L, m, r)
        ``D_0`` must have full row rank ``m = r`` (square, invertible).

    Returns
    -------
    ndarray, shape (L, p, m)
        ``G_k`` with ``sum_i G_i D_(k-i) = N_k``: the plant from the reference->output
        and reference->command maps of a closed loop (``y = G u``, both driven by ``r``).

    Examples
    --------
    >>> import numpy as np
    >>> from vvtlab.identification import markov_ratio
    >>> g = np.array([0.0, 1.0, 0.5, 0.25])
    >>> s = np.array([2.0, -1.0, 0.0, 0.0])
    >>> t = np.convolve(g, s)[:4]
    >>> markov_ratio(t, s).ravel().tolist()
    [0.0, 1.0, 0.5, 0.25]
    """
    T = np.asarray(numerator, dtype=float)
    S = np.asarray(denominator, dtype=float)
    T = T[:, None, None] if T.ndim == 1 else T
    S = S[:, None, None] if S.ndim == 1 else S
    L = min(T.shape[0], S.shape[0])
    if T.ndim != 3 or S.ndim != 3 or T.shape[2] != S.shape[2] or S.shape[1] != S.shape[2]:
        raise ValueError(f"markov_ratio: need numerator (L, p, r) and a square denominator "
                         f"(L, r, r), got {T.shape} and {S.shape}")
    try:
        S0i = np.linalg.inv(S[0])
    except np.linalg.LinAlgError as exc:
        raise ValueError("markov_ratio: the denominator's first Markov parameter is singular "
                         "(a strictly proper controller?)") from exc
    G = np.zeros((L, T.shape[1], S.shape[1]))
    for k in range(L):
        acc = T[k].copy()
        if k:
            acc -= np.einsum("ipm,imr->pr", G[:k], S[k:0:-1])
        G[k] = acc @ S0i
    return G


# --------------------------------------------------------------------------- open loop


@dataclass(frozen=True)
class OpenLoop:
    """Result of :func:`open_loop`.

    Attributes
    ----------
    model : control.StateSpace
        Discrete open-loop plant at ``dt``.
    continuous : control.StateSpace or None
        Continuous plant (approach ``"b"``: solved in continuous time).
    raw : control.StateSpace or None
        Plant straight from the setup formula, before cancellation.
    cancelled : tuple of (pole, zero)
        Pairs removed.
    controller : control.StateSpace or None
        Controller used (discrete for approach ``"a"``).
    notes : tuple of str
    """

    model: control.StateSpace
    continuous: control.StateSpace | None
    raw: control.StateSpace | None
    cancelled: tuple[tuple[complex, complex], ...]
    controller: control.StateSpace | None
    notes: tuple[str, ...] = ()


def open_loop(closed_loop_model: control.StateSpace,
              setup: Literal["open-loop", "general", "controller", "compensator"],
              controller: object = None, *, approach: Literal["a", "b"] = "a",
              cancel: CancelRule | None = None,
              discretization: Literal["tustin", "zoh"] = "tustin",
              n_r1: int | None = None, continuous: bool = True) -> OpenLoop:
    """Open-loop plant from an identified discrete closed-loop model (eq. 2.10-2.12, 3.2).

    Parameters
    ----------
    closed_loop_model : control.StateSpace
        Discrete model ``H`` (``[H1 H2]`` for the general setup; the plant itself
        for ``"open-loop"``).
    setup : {"open-loop", "general", "controller", "compensator"}
    controller : float or LTI, optional
        The loop's ``K`` (controller and compensator setups).
    approach : {"a", "b"}
        (a) solve in discrete time, then d2c; (b) d2c ``H``, solve in continuous time.
    cancel : CancelRule, optional
        Near pole/zero cancellation (default :class:`CancelRule`).
    discretization : {"tustin", "zoh"}
        How a continuous controller goes to ``H.dt`` for approach ``"a"``.
    n_r1 : int, optional
        Number of reference inputs (general setup; default the outputs).
    continuous : bool
        Approach ``"a"`` and open loop: also the continuous-time plant (d2c, a matrix
        logarithm); ``False`` leaves ``OpenLoop.continuous`` None (order scoring needs
        only the discrete plant).  Approach ``"b"`` works in continuous time anyway.

    Returns
    -------
    OpenLoop
    """
    check_bool(continuous, "open_loop: continuous")
    rule = cancel or CancelRule()
    H = closed_loop_model
    to_c = continuous_or_none if continuous else _no_continuous
    d = float(H.dt)
    p = H.noutputs
    if setup == "open-loop":
        return OpenLoop(H, to_c(H, []), None, (), None)
    if setup in ("controller", "compensator") and controller is None:
        raise ValueError(f"controller is required for setup={setup!r}")
    Kd = None
    if setup != "general":
        n_e, n_u = (p, p) if setup == "controller" else (p, H.ninputs)
        Kd = controller_statespace(controller, dt=d if approach == "a" else None, n_in=n_e,
                                   n_out=n_u, method=discretization)
    r1 = p if n_r1 is None else n_r1
    notes: list[str] = []
    if approach == "a":
        raw = open_loop_from_closed_loop(H, setup, Kd, n_r1=r1)
        G, pairs = _cancel(raw, rule, notes)
        return OpenLoop(G, to_c(G, notes), raw, pairs, Kd, tuple(notes))
    try:
        Hc = d2c(H, method="zoh")
    except ValueError as exc:
        raise ValueError(f"approach 'b': the identified closed-loop model has no "
                         f"continuous-time equivalent ({exc}); use approach='a'") from exc
    raw = open_loop_from_closed_loop(Hc, setup, Kd, n_r1=r1)
    Gc, pairs = _cancel(raw, rule, notes)
    G = control.sample_system(Gc, d, method="zoh") if Gc.nstates else \
        control.StateSpace(Gc.A, Gc.B, Gc.C, Gc.D, d)
    return OpenLoop(G, Gc, raw, pairs, Kd, tuple(notes))


def _cancel(raw: control.StateSpace, rule: CancelRule, notes: list[str]
            ) -> tuple[control.StateSpace, tuple[tuple[complex, complex], ...]]:
    if not rule.enabled:
        return raw, ()
    if raw.ninputs == 1 and raw.noutputs == 1:
        G, pairs = cancel_pole_zero(raw, tol=rule.tol, rtol=rule.rtol)
        if pairs:
            notes.append(f"cancelled {len(pairs)} near pole/zero pair(s)")
        return G, pairs
    G = minimal_realization(raw)
    notes.append(f"MIMO plant: minimal realization {raw.nstates} -> {G.nstates} states (no "
                 "near pole/zero pairing)")
    return G, ()


def _no_continuous(G: control.StateSpace, notes: list[str]) -> control.StateSpace | None:
    return None


def continuous_or_none(G: control.StateSpace, notes: list[str]) -> control.StateSpace | None:
    try:
        return d2c(G, method="zoh") if G.nstates else control.StateSpace(G.A, G.B, G.C, G.D,
                                                                         0)
    except ValueError as exc:
        notes.append(f"no continuous model: {exc}")
        return None

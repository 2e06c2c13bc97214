"""``identify``: Markov parameters -> q-Markov COVER -> closed-loop to open-loop -> d2c."""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Literal

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from vvtlab.identification._closedloop import as_controller, open_loop_from_closed_loop
from vvtlab.identification._cover import qmarkov_cover
from vvtlab.identification._general import GeneralOptions, default_arx_order, refine_general
from vvtlab.identification._labels import label_identification, signal_names
from vvtlab.identification._lti import cancel_pole_zero, d2c, minimal_realization
from vvtlab.identification._markov import (
    MarkovEstimate,
    _as_2d,
    _check_dt,
    _detect_prbs,
    event_ticks,
    markov_general,
    markov_prbs,
    markov_white,
)

__all__ = ["Identification", "identify"]

SETUPS = ("open-loop", "general", "controller", "compensator")
METHODS = ("auto", "prbs", "white", "general")
APPROACHES = ("a", "b")


@dataclass(frozen=True)
class Identification:
    """Result of :func:`identify`.

    Attributes
    ----------
    model : control.StateSpace
        Identified open-loop plant, discrete, ``dt`` = input (fast) rate.
        For closed-loop setups: after removing near-cancelling pole/zero
        pairs (when ``cancel=True``).
    continuous : control.StateSpace or None
        ``d2c`` (zoh, matrix logarithm) of ``model`` — for approach ``"b"``
        the continuous-time plant solved directly; ``None`` when no real
        continuous equivalent exists (reason in ``notes``).
    markov : ndarray, shape (q, p, m)
        The ``q`` Markov parameters matched (of the closed-loop map for a
        closed-loop setup).
    singular_values : ndarray
        Eigenvalues of the COVER data matrix, decreasing (order selection).
    suggested_order : int
        Order at the largest gap of ``singular_values``.
    order : int
        Order of the identified (closed-loop for closed-loop setups) model.
    q : int
        Number of Markov parameters matched.
    closed_loop : control.StateSpace or None
        Identified discrete closed-loop model ``H`` (``[H1 H2]`` for the
        general setup) when a closed-loop setup was used.
    open_loop_raw : control.StateSpace or None
        The plant straight from the closed-loop-to-open-loop formula, before
        pole/zero cancellation (shows the thesis's PI phenomenon, §2.4.5).
    cancelled : tuple of (pole, zero)
        Pairs removed from ``open_loop_raw`` (z-plane, or s-plane for ``"b"``).
    controller : control.StateSpace or None
        Controller used in the formula (discretized for approach ``"a"``).
    setup, method, approach : str
        The choices made (``method`` resolved from ``"auto"``).
    dt : float
        Fast sample period, s.
    estimate : MarkovEstimate
        The full Markov-parameter estimate (all lags, PRBS details).
    output_ratio : int or None
        Output period in fast ticks for a regular slow output.
    notes : tuple of str
        Choices and warnings.
    predictor_gain : ndarray or None
        Gain ``K`` of the one-step predictor (innovation form) when the general
        estimator refined the model on the prediction error (unstable plant).
    """

    model: control.StateSpace
    continuous: control.StateSpace | None
    markov: NDArray[np.float64]
    singular_values: NDArray[np.float64]
    suggested_order: int
    order: int
    q: int
    closed_loop: control.StateSpace | None
    open_loop_raw: control.StateSpace | None
    cancelled: tuple[tuple[complex, complex], ...]
    controller: control.StateSpace | None
    setup: str
    method: str
    approach: str
    dt: float
    estimate: MarkovEstimate
    output_ratio: int | None
    notes: tuple[str, ...]
    predictor_gain: NDArray[np.float64] | None = None

    def __repr__(self) -> str:
        from vvtlab.identification._summary import identification_summary

        return identification_summary(self).text()

    def _repr_html_(self) -> str:
        from vvtlab.identification._summary import identification_summary

        return identification_summary(self).html()


def _int_arg(x: object, name: str, lo: int) -> int:
    if isinstance(x, bool) or not isinstance(x, (int, np.integer)) or int(x) < lo:
        raise ValueError(f"{name} must be an integer >= {lo}, got {x!r}")
    return int(x)


def identify(u: ArrayLike, y: ArrayLike, *, dt: float, markov: int, order: int | None,
             output_times: ArrayLike | None = None,
             setup: Literal["open-loop", "general", "controller", "compensator"] = "open-loop",
             controller: object = None, prbs_order: int | None = None,
             method: Literal["auto", "prbs", "white", "general"] = "auto",
             t0: float = 0.0, discard_periods: int | None = None,
             arx_order: int | None = None, n_markov: int | None = None,
             approach: Literal["a", "b"] = "a", cancel: bool = True,
             cancel_tol: float = 0.05, cancel_rtol: float = 0.1,
             controller_discretization: Literal["tustin", "zoh"] = "tustin",
             output_offset: float | None = None,
             output_mode: Literal["samples", "held"] = "samples",
             feedthrough: bool = True,
             general: GeneralOptions | None = None,
             ) -> Identification:
    """Identify a fast-rate plant model from (closed-loop, multi-rate) data.

    Parameters
    ----------
    u : array_like, shape (N,) or (N, m)
        Excitation on the fast grid ``t0 + k dt``: the plant input
        (open-loop), the reference ``r1`` (controller setup), the input
        excitation ``r2`` (compensator setup), or ``[r1 | r2]`` as columns
        (general setup: ``p`` reference columns first).
    y : array_like, shape (N,) / (N, p), or (K,) / (K, p) with ``output_times``
        Measured output (cam phase).
    dt : float
        Fast (input) sample period, s (0.005 on the VVT setups).
    markov : int
        ``q``, the number of Markov parameters matched (thesis Table 2-4).
    order : int or None
        Order of the identified (closed-loop) model; ``None`` takes the
        suggested order (largest gap of the singular values).
    output_times : array_like, shape (K,), optional
        Output sample times in s (event-based or slow output).  Each sample is
        assigned to the fast tick ``ceil((t - t0)/dt)`` at which the controller
        sees it (:func:`event_ticks`), so the model lumps the sampling delay.
    setup : {"open-loop", "general", "controller", "compensator"}
        Thesis §2.3: general (2.10), controller (2.11 / 3.2), compensator (2.12).
    controller : float, control.StateSpace or control.TransferFunction, optional
        The loop's controller ``K`` (error ``r - y`` to command), needed for
        the controller and compensator setups.  A continuous controller is
        discretized at ``dt`` with ``controller_discretization`` (Tustin by
        default) for approach ``"a"``; approach ``"b"`` uses it in continuous
        time (a discrete one is converted back with the same map).
    prbs_order : int, optional
        PRBS order ``n`` of the excitation (checked; detected when omitted).
    method : {"auto", "prbs", "white", "general"}
        Markov estimator: exact periodic PRBS, white-noise correlation, or
        OKID / ARX least squares (FIR least squares for a slow output).
        ``"auto"``: ``"prbs"`` when ``prbs_order`` is given or a single input
        is detected to be a PRBS, else ``"general"``.  The general setup can use
        ``"prbs"`` with ``r1`` an inverse and ``r2`` a plain PRBS of the same
        order (separated exactly on odd/even harmonics, :func:`markov_prbs`).
    t0 : float, optional
        Time of the first fast sample, s.
    discard_periods : int, optional
        PRBS periods dropped as transient (default 1 when at least two).
    arx_order : int, optional
        ARX order (``"general"``, default from the record length,
        :func:`~vvtlab.identification.default_arx_order`) or FIR length
        (``"general"`` with a slow output, default ``max(5 q, 100)``).
    n_markov : int, optional
        Markov parameters estimated and used for the covariances (default: all
        ``m`` for PRBS, ``max(3 q, 500)`` otherwise).
    approach : {"a", "b"}, optional
        §2.4.1: (a) solve for the plant in discrete time, then d2c; (b) d2c the
        closed-loop model, then solve in continuous time (the thesis's choice).
    cancel : bool, optional
        Remove near-cancelling pole/zero pairs after the closed-loop-to-
        open-loop step (SISO: :func:`cancel_pole_zero`; MIMO: only
        uncontrollable/unobservable states, :func:`minimal_realization`).
    cancel_tol, cancel_rtol : float, optional
        Cancellation rule of :func:`cancel_pole_zero`: pole and zero both within
        ``cancel_tol`` rad/s of the origin, or ``|s_p - s_z| <= cancel_rtol |Re s_p|``.
    controller_discretization : {"tustin", "zoh"}, optional
        How a continuous controller is put on the ``dt`` grid.
    output_offset : float, optional
        Known output operating point (``"prbs"`` only; see :func:`markov_prbs`).
    output_mode : {"samples", "held"}, optional
        How an event-based output is used.  ``"samples"`` (SPEC §3.2, Zhu's
        multirate estimator): each slow sample at its tick; checks the
        ``gcd(p, m)`` condition.  ``"held"``: the zero-order-held signal the
        controller sees at every tick, identified at the fast rate; no residue
        condition, and the model contains the sample-and-hold delay (about
        half an event period plus the tick offset, thesis Fig. 3-4).  In a
        closed loop the controller acts on the held signal, so ``"held"`` is
        the output the closed-loop-to-open-loop formulas are consistent with;
        ``"samples"`` yields a plant whose extra lag is only a few ms (see
        tests/test_identification_thesis.py).

    feedthrough : bool, optional
        ``False`` states that the identified map has no direct feedthrough
        (``M_0 = D = 0``): the estimated ``M_0`` (noise and round-off, e.g.
        ``-2e-5`` for an event-sampled loop that cannot respond within the
        tick) is set to zero before the realization, so the model is strictly
        proper, as LQG/OCC design (thesis eq. 3.13) needs.  Default ``True``
        keeps the estimate.
    general : GeneralOptions, optional
        Stability enforcement and prediction-error refinement after the COVER
        step of ``method="general"`` (defaults: :class:`GeneralOptions`).

    Returns
    -------
    Identification

    Raises
    ------
    ValueError
        Bad options, NaN in the data, a record shorter than one PRBS period,
        slow output samples that miss PRBS residues (``gcd(p, m) > 1``), or a
        controller for which ``I - H1``, ``K`` or ``I - K H2`` is singular.
    TypeError
        Wrong argument types.

    Notes
    -----
    Pipeline: Markov parameters of ``u -> y`` at the fast rate (SPEC §2, §3.2,
    §3.3) -> q-Markov COVER realization ``H`` (SPEC §3.1) -> for closed-loop
    setups ``G`` from ``H`` and ``K`` (eq. 2.10-2.12), near pole/zero pairs
    removed -> ``d2c``.  Offsets: the input's operating point is removed; the
    output's is removed by the inverse PRBS (or the ``offset`` term of the
    general estimator).

    Examples
    --------
    >>> import numpy as np, control, vvtlab as v
    >>> g = control.c2d(control.ss(control.tf([1], [0.3, 1])), 0.005)
    >>> r = v.inverse_prbs(8, periods=2)
    >>> yy = control.forced_response(g, U=r).outputs
    >>> res = v.identify(r, yy, dt=0.005, markov=10, order=1, prbs_order=8)
    >>> round(float(res.continuous.poles()[0].real), 3)
    -3.333
    """
    d = _check_dt(dt)
    if setup not in SETUPS:
        raise ValueError(f"setup must be one of {', '.join(map(repr, SETUPS))}, got {setup!r}")
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(map(repr, METHODS))}, got "
                         f"{method!r}")
    if approach not in APPROACHES:
        raise ValueError(f"approach must be 'a' or 'b', got {approach!r}")
    if controller_discretization not in ("tustin", "zoh"):
        raise ValueError("controller_discretization must be 'tustin' or 'zoh', got "
                         f"{controller_discretization!r}")
    if output_mode not in ("samples", "held"):
        raise ValueError(f"output_mode must be 'samples' or 'held', got {output_mode!r}")
    q = _int_arg(markov, "markov", 2)
    if order is not None:
        order = _int_arg(order, "order", 1)
    if setup in ("controller", "compensator") and controller is None:
        raise ValueError(f"controller is required for setup={setup!r}")
    U = _as_2d(u, "u")
    Y = _as_2d(y, "y")
    N, m_in = U.shape
    p = Y.shape[1]
    notes: list[str] = []
    ticks = None
    if output_times is not None:
        tt = np.asarray(output_times, dtype=float)
        if tt.ndim != 1 or tt.shape[0] != Y.shape[0]:
            raise ValueError(f"output_times must have shape ({Y.shape[0]},) to match y, got "
                             f"{tt.shape}")
        ticks = event_ticks(tt, dt=d, t0=t0)
        keep = (ticks >= 0) & (ticks < N)
        if not np.all(keep):
            notes.append(f"{int(np.sum(~keep))} output sample(s) outside the input record "
                         "were dropped")
            ticks, Y = ticks[keep], Y[keep]
        if ticks.size == 0:
            raise ValueError("output_times: no output sample falls inside the input record")
        if output_mode == "held":
            # the signal the controller sees: latest sample at or before each tick
            last = np.searchsorted(ticks, np.arange(N), side="right") - 1
            Y = Y[np.maximum(last, 0)]
            notes.append("output_mode='held': event samples held on the fast grid (ceil "
                         "rule); the model includes the sample-and-hold delay")
            ticks = None
    elif Y.shape[0] != N:
        raise ValueError(f"y has {Y.shape[0]} samples but u has {N}; give output_times for a "
                         "slow or event-based output")
    if setup == "general" and m_in <= p:
        raise ValueError(f"u: the general setup takes both excitations [r1 | r2] as columns "
                         f"({p} reference column(s) plus the input excitation), got {m_in}")
    if setup in ("controller",) and m_in != p:
        raise ValueError(f"u: the controller setup takes the reference r1 ({p} column(s)), "
                         f"got {m_in}")
    # ---- method
    meth = method
    if meth == "auto":
        if prbs_order is not None:
            meth = "prbs"
        elif m_in == 1:
            try:
                _detect_prbs(U[:, 0], None, "auto")
                meth = "prbs"
            except ValueError:
                meth = "general"
        else:
            meth = "general"
    if meth == "prbs" and m_in > 2:
        raise ValueError(f"method='prbs' takes one excitation column, or two (an inverse "
                         f"and a plain PRBS of the same order), got {m_in}; use "
                         "method='general'")
    # ---- Markov parameters
    if meth == "prbs":
        est = markov_prbs(U, Y, dt=d, prbs_order=prbs_order, discard_periods=discard_periods,
                          output_ticks=ticks, output_offset=output_offset)
        if n_markov is not None:
            nm = _int_arg(n_markov, "n_markov", q + 1)
            est_markov = est.markov[:nm]
        else:
            est_markov = est.markov
    else:
        nm = _int_arg(n_markov, "n_markov", q + 1) if n_markov is not None else \
            min(max(3 * q, 500), N - 1)
        if meth == "white":
            est = markov_white(U, Y, nm, dt=d, output_ticks=ticks)
        else:
            if ticks is None:
                lo = arx_order if arx_order is not None else default_arx_order(
                    N, m_in, p, order)
            else:
                lo = arx_order if arx_order is not None else max(5 * q, 100)
            est = markov_general(U, Y, nm, dt=d, arx_order=lo, output_ticks=ticks)
        est_markov = est.markov
    notes.extend(est.notes)
    if est_markov.shape[0] < q + 1:
        raise ValueError(f"markov: q = {q} needs at least {q + 1} estimated Markov "
                         f"parameters, the {meth} estimate has {est_markov.shape[0]} (raise "
                         "the PRBS order or n_markov)")
    if not isinstance(feedthrough, bool):
        raise TypeError(f"feedthrough must be True or False, got {feedthrough!r}")
    if not feedthrough:
        m0 = float(np.abs(est_markov[0]).max())
        est_markov = est_markov.copy()
        est_markov[0] = 0.0
        notes.append(f"feedthrough=False: estimated M_0 (max |M_0| = {m0:.3g}) set to 0")
    cov = qmarkov_cover(est_markov, q, order, dt=d)
    H = cov.model
    gain = None
    if meth == "general":  # stability step + prediction-error refinement (_general.py)
        H, gain, more = refine_general(H, U, Y, ticks, markov=est_markov, q=q,
                                       feedthrough=feedthrough, options=general
                                       if general is not None else GeneralOptions())
        notes.extend(more)
    K = None
    raw = None
    pairs: tuple[tuple[complex, complex], ...] = ()
    cont: control.StateSpace | None = None
    if setup == "open-loop":
        G = H
        closed = None
    else:
        closed = H
        if setup == "general":
            Kd = None
        else:
            n_e, n_u = (p, p) if setup == "controller" else (p, m_in)
            Kd = as_controller(controller, dt=d if approach == "a" else None, n_in=n_e,
                               n_out=n_u, method=controller_discretization)
        K = Kd
        if approach == "a":
            raw = open_loop_from_closed_loop(H, setup, Kd, n_r1=p)
            G = raw
            if cancel and raw.ninputs == 1 and raw.noutputs == 1:
                G, pairs = cancel_pole_zero(raw, tol=cancel_tol, rtol=cancel_rtol)
            elif cancel:
                G = minimal_realization(raw)
                notes.append(f"MIMO plant: minimal realization {raw.nstates} -> "
                             f"{G.nstates} states (no near pole/zero pairing)")
        else:
            try:
                Hc = d2c(H, method="zoh")
            except ValueError as exc:
                raise ValueError(f"approach 'b': the identified closed-loop model has no "
                                 f"continuous-time equivalent ({exc}); use approach='a'"
                                 ) from exc
            raw = open_loop_from_closed_loop(Hc, setup, Kd, n_r1=p)
            Gc = raw
            if cancel and raw.ninputs == 1 and raw.noutputs == 1:
                Gc, pairs = cancel_pole_zero(raw, tol=cancel_tol, rtol=cancel_rtol)
            elif cancel:
                Gc = minimal_realization(raw)
            cont = Gc
            G = control.sample_system(Gc, d, method="zoh") if Gc.nstates else \
                control.StateSpace(Gc.A, Gc.B, Gc.C, Gc.D, d)
    if cont is None:
        try:
            cont = d2c(G, method="zoh") if G.nstates else control.StateSpace(
                G.A, G.B, G.C, G.D, 0)
        except ValueError as exc:
            notes.append(f"no continuous model: {exc}")
            cont = None
    if pairs:
        notes.append(f"cancelled {len(pairs)} near pole/zero pair(s)")
    for msg in notes:
        if msg.startswith("no continuous"):
            warnings.warn(f"identify: {msg}", RuntimeWarning, stacklevel=2)
    res = Identification(model=G, continuous=cont, markov=est_markov[:q],
                          singular_values=cov.singular_values,
                          suggested_order=cov.suggested_order, order=cov.order, q=q,
                          closed_loop=closed, open_loop_raw=raw, cancelled=pairs,
                          controller=K, setup=setup, method=meth, approach=approach, dt=d,
                          estimate=est, output_ratio=est.output_ratio, notes=tuple(notes),
                          predictor_gain=gain)
    return label_identification(res, inputs=signal_names(u), outputs=signal_names(y))

"""``identify``: Markov parameters -> q-Markov COVER -> closed-loop to open-loop -> d2c.

A short composition of the stages in :mod:`._stages` (estimate_markov, markov_ratio,
open_loop), :mod:`._order` (order selection) and :mod:`._band` (uncertainty band).
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any, Literal

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from vvtlab._blas import one_blas_thread
from vvtlab._validate import check_choice, check_integer
from vvtlab.identification._band import (
    MIN_ESTIMATES,
    ResponseBand,
    model_band,
    response_band,
    segment_markov,
    segments,
)
from vvtlab.identification._checks import command_check, output_checks, refuse_record
from vvtlab.identification._closedloop import controller_statespace
from vvtlab.identification._cover import CoverRealization, qmarkov_cover
from vvtlab.identification._data import MarkovEstimate, as_2d, check_dt
from vvtlab.identification._evidence import (
    NL_LEVEL,
    RecordValidation,
    TrustVerdict,
    band_checks,
    combine_validations,
    disagreement,
    hermite_terms,
    nonlinear_text,
    record_validation,
    simulate_on_record,
)
from vvtlab.identification._general import GeneralOptions, markov_grow, refine_general
from vvtlab.identification._keep import keep_rival
from vvtlab.identification._labels import label_identification, signal_names
from vvtlab.identification._lti import first_dc_gain, fit_percent
from vvtlab.identification._options import (
    GROUPS,
    CancelRule,
    IdentifyOptions,
    LoopOptions,
    MarkovOptions,
    OrderSelection,
    PrbsOptions,
    TrustOptions,
    option_groups,
)
from vvtlab.identification._order import (
    Fold,
    OrderChoice,
    choose_by_folds,
    choose_order,
    dc_credibility,
    fold_fits,
    simulated_fit,
)
from vvtlab.identification._pem import UNIT_CIRCLE_MARGIN, not_asymptotically_stable, predictor
from vvtlab.identification._sources import is_record_like, record_channels
from vvtlab.identification._stages import (
    METHODS,
    OpenLoop,
    command_from_controller,
    continuous_or_none,
    fast_ticks,
    held_output,
    markov_ratio,
    open_loop,
    run_estimator,
    simulate_lti,
)
from vvtlab.io import Record

__all__ = ["Identification", "identify"]

SETUPS = ("open-loop", "general", "controller", "compensator")
#: Why a SISO result has no band (after any other reason): too few samples per segment.
NO_SEGMENTS = "the record is too short for separate segment estimates"
#: Plant Markov parameters computed by the "command" loop method (the recursion of
#: markov_ratio costs L^2): 4096 lags = 20 s at 5 ms.
RATIO_LAGS = 4096


@dataclass(frozen=True)
class Identification:
    """Result of :func:`identify`.

    Attributes
    ----------
    model : control.StateSpace
        Identified open-loop plant, discrete, ``dt`` = input (fast) rate.
        For closed-loop setups: after removing near-cancelling pole/zero
        pairs (unless ``LoopOptions(cancel=False)``).
    continuous : control.StateSpace or None
        ``d2c`` (zoh, matrix logarithm) of ``model`` — for approach ``"b"``
        the continuous-time plant solved directly; ``None`` when no real
        continuous equivalent exists (reason in ``notes``).
    markov : ndarray, shape (q, p, m)
        The ``q`` Markov parameters matched: of the closed-loop map for the
        ``"formula"`` loop method, of the plant for ``"command"`` and
        ``"open-loop"``.
    singular_values : ndarray
        Eigenvalues of the COVER data matrix, decreasing (order selection).
    suggested_order : int
        Order at the largest gap of ``singular_values``.
    order : int
        Order of the realized model (the closed-loop model for the
        ``"formula"`` loop method, the plant for ``"command"``).
    q : int
        Number of Markov parameters matched.
    closed_loop : control.StateSpace or None
        Identified discrete closed-loop model ``H`` (``[H1 H2]`` for the
        general setup); for ``"command"`` the loop of ``model`` and the
        controller at the fast rate.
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
        The Markov-parameter estimate of the input-to-output map (all lags,
        PRBS details, the estimator choice in its ``notes``).
    output_ratio : int or None
        Output period in fast ticks for a regular slow output.
    notes : tuple of str
        Choices and warnings.
    loop_method : str
        ``"formula"`` (setup formula on the closed-loop model), ``"command"``
        (two-stage: plant Markov parameters from ``r -> y`` and ``r -> u``) or
        ``"open-loop"``.
    order_choice : OrderChoice or None
        Candidates' scores and the reason, when ``order`` was chosen.
    band : ResponseBand or None
        Uncertainty band of ``|G|`` from the per-period PRBS estimates (two or
        more steady periods, each visiting every residue) or per-segment estimates;
        arrays ``(F,)`` for a SISO plant, ``(F, p, m)`` per input/output pair for a
        MIMO one (:meth:`ResponseBand.pair`).  ``None`` with the reason in ``notes``.
    command_estimate : MarkovEstimate or None
        ``r -> u`` estimate of the ``"command"`` loop method.
    predictor_gain : ndarray or None
        Gain ``K`` of the one-step predictor (innovation form) when the general
        estimator refined the model on the prediction error (unstable plant).
    validation : RecordValidation or None
        The model simulated on its own record, as the experiment ran (closed-loop
        setups through the known controller, holding the model output at the
        measured samples' ticks): fit, residual tests, input-driven error and a
        one-line reading; for several outputs each is judged and the fields hold the
        worst (``reading`` names every output).  ``None`` where the loop cannot be
        simulated (the general setup without a realized closed loop, a controller that
        cannot be put in state space) or with ``TrustOptions(validate=False)``.
    trust : TrustVerdict or None
        The verdict: the reasons against the model (validation failed, band wide at
        DC or at the crossover, two estimators disagreeing beyond the band), each
        also a ``RuntimeWarning``.
    options : IdentifyOptions or None
        The option groups the run used, defaults filled in: ``identify(...,
        options=res.options)`` repeats it (with the same data and arguments).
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
    loop_method: str = "formula"
    order_choice: OrderChoice | None = None
    band: ResponseBand | None = None
    command_estimate: MarkovEstimate | None = None
    predictor_gain: NDArray[np.float64] | None = None
    validation: RecordValidation | None = None
    trust: TrustVerdict | None = None
    options: IdentifyOptions | None = None

    def __repr__(self) -> str:
        from vvtlab.identification._summary import identification_summary

        return identification_summary(self).text()

    def _repr_html_(self) -> str:
        from vvtlab.identification._summary import identification_summary

        return identification_summary(self).html()

    def plot(self, data: object = None, **options: object) -> object:  # issue 22
        """Bode plot with the band and ``data`` (a FrequencyResponseEstimate), see
        :func:`vvtlab.plotting.plot_identification`; returns the two Axes."""
        from vvtlab._lazy import draw  # vvtlab.plotting is resolved when drawing

        return draw("plot_identification", self, data=data, **options)


#: One option group of ``identify(..., options=...)``.
OptionGroup = (PrbsOptions | MarkovOptions | LoopOptions | GeneralOptions | OrderSelection
               | TrustOptions)

#: Keywords of ``identify`` moved into ``options=`` this release: old keyword -> (its
#: option class, the field; ``None``: the keyword was the whole group).  They still work
#: for this release and warn (``DeprecationWarning``) with the new spelling.
MOVED: dict[str, tuple[type, str | None]] = {
    "prbs_order": (PrbsOptions, "prbs_order"),
    "output_mode": (MarkovOptions, "output_mode"),
    "feedthrough": (MarkovOptions, "feedthrough"),
    "command": (LoopOptions, "command"),
    "loop_method": (LoopOptions, "loop_method"),
    "approach": (LoopOptions, "approach"),
    "cancel": (LoopOptions, "cancel"),
    "controller_discretization": (LoopOptions, "discretization"),
    "prbs": (PrbsOptions, None),
    "estimator": (MarkovOptions, None),
    "general": (GeneralOptions, None),
    "order_selection": (OrderSelection, None),
    "trust": (TrustOptions, None),
}
#: Moved this release too: an event-sampled or slow output comes as a record.
RECORD_ONLY = ("output_times", "t0")
#: The spelling of an event-sampled output this release asks for.
RECORD_SPELLING = ("a Record: identify(Record.from_arrays(u, y, dt=dt, output_times=times, "
                   "t0=t0), input='u', output='y', ...)")
#: Keywords deprecated in the previous release, now removed: old -> the new spelling.
REMOVED: dict[str, str] = {
    "discard_periods": "options=PrbsOptions(discard_periods=...)",
    "output_offset": "options=PrbsOptions(output_offset=...)",
    "arx_order": "options=MarkovOptions(arx_order=...)",
    "n_markov": "options=MarkovOptions(n_markov=...)",
    "cancel_tol": "options=LoopOptions(cancel=CancelRule(tol=...))",
    "cancel_rtol": "options=LoopOptions(cancel=CancelRule(rtol=...))",
    "markov": "q=...",
}


def _spelling(value: object) -> str:
    return repr(value) if value is None or isinstance(value, (str, bool, int, float,
                                                              CancelRule)) else "..."


def _normalize(options: object, moved: Mapping[str, object], setup: str,
               is_record: bool) -> tuple[IdentifyOptions, dict[str, Any]]:
    """The option groups of one run from ``options`` and the moved keywords (each warns
    with its new spelling; beside its group a ``TypeError``), and ``output_times`` /
    ``t0`` when given the old way.  Removed and unknown keywords are ``TypeError``s."""
    for old in moved:
        if old in REMOVED:
            raise TypeError(f"identify: {old}= was removed; use {REMOVED[old]}")
        if old not in MOVED and old not in RECORD_ONLY:
            raise TypeError(f"identify: got an unexpected keyword argument {old!r}")
    reused = isinstance(options, IdentifyOptions)
    groups = option_groups(options)
    from_options = set(groups)
    given = {c for c, g in groups.items() if not reused or g != c()}
    fields: dict[type, dict[str, object]] = {}
    for old, value in moved.items():
        if old in RECORD_ONLY:
            warnings.warn(f"identify: {old}= is deprecated; use {RECORD_SPELLING}",
                          DeprecationWarning, stacklevel=3)
            continue
        cls, name = MOVED[old]
        new = (f"options={value!r}" if name is None and value is not None else
               f"options={cls.__name__}({name}={_spelling(value)})" if name else
               f"options={cls.__name__}(...)")
        if cls in from_options:
            raise TypeError(f"identify: {old}= and options={cls.__name__}(...) both given; "
                            f"use only {new}")
        warnings.warn(f"identify: {old}= is deprecated; use {new}", DeprecationWarning,
                      stacklevel=3)
        if name is None:
            if value is not None:
                if not isinstance(value, cls):
                    raise TypeError(f"identify: {old}: expected a {cls.__name__}, got "
                                    f"{type(value).__name__}")
                if fields.get(cls):
                    raise TypeError(f"identify: {old}= and {cls.__name__} fields given as "
                                    f"keywords; use only {new}")
                groups[cls] = value
        elif value is not None:
            if cls in groups:
                raise TypeError(f"identify: {old}= and {cls.__name__}(...) both given; use "
                                f"only {new}")
            fields.setdefault(cls, {})[name] = value
    for cls, kw in fields.items():
        groups[cls] = cls(**kw)
    if setup == "open-loop" and LoopOptions in groups:
        if LoopOptions in given:
            raise ValueError("identify: options: LoopOptions is for a closed-loop setup, "
                             "setup='open-loop' has no loop")
        del groups[LoopOptions]  # the old loop keywords were ignored in open loop
    loop = groups.get(LoopOptions, LoopOptions() if setup != "open-loop" else None)
    if isinstance(loop, LoopOptions) and isinstance(loop.command, str) and not is_record:
        raise TypeError(f"identify: LoopOptions.command: the channel name "
                        f"{loop.command!r} needs a Record as data; give the recorded "
                        "command as an array")
    opts = IdentifyOptions(
        prbs=groups.get(PrbsOptions, PrbsOptions()),  # type: ignore[arg-type]
        markov=groups.get(MarkovOptions, MarkovOptions()),  # type: ignore[arg-type]
        loop=loop,  # type: ignore[arg-type]
        general=groups.get(GeneralOptions, GeneralOptions()),
        order_selection=groups.get(OrderSelection, OrderSelection()),  # type: ignore[arg-type]
        trust=groups.get(TrustOptions, TrustOptions()),  # type: ignore[arg-type]
        given=tuple(c.__name__ for c in (*GROUPS, GeneralOptions) if c in given))
    return opts, {k: moved[k] for k in RECORD_ONLY if k in moved}


def _unused(opts: IdentifyOptions, estimator: str, refined: bool, chose: bool
            ) -> list[str]:
    """Notes naming the option groups given that this run did not use."""
    out = []
    if "PrbsOptions" in opts.given and estimator != "prbs":
        out.append(f"options: PrbsOptions not used by the '{estimator}' estimator (only its "
                   "band_coverage applies, to a per-segment band)")
    if "GeneralOptions" in opts.given and not refined:
        out.append("options: GeneralOptions not used (they refine the general estimator's "
                   f"model; this run: '{estimator}' estimator"
                   + (", 'command' loop method)" if estimator == "general" else ")"))
    if "OrderSelection" in opts.given and not chose:
        out.append("options: OrderSelection not used (order was given)")
    return out


def identify(data: ArrayLike | Record | Any, y: ArrayLike | None = None, *,
             dt: float | None = None, q: int, order: int | Literal["auto"] | None,
             setup: Literal["open-loop", "general", "controller", "compensator"] = "open-loop",
             controller: object = None,
             method: Literal["auto", "prbs", "white", "general"] = "auto",
             input: Sequence[str] | str | None = None,
             output: Sequence[str] | str | None = None,
             options: OptionGroup | Sequence[OptionGroup] | IdentifyOptions = (),
             **moved: Any) -> Identification:
    """Identify a fast-rate plant model from (closed-loop, multi-rate) data.

    ``identify(u, y, dt=...)`` on arrays, or ``identify(record, input="r",
    output="phase")`` on a :class:`vvtlab.io.Record` or a python-control
    ``TimeResponseData`` (the time base and the output times come from the data,
    the models are named after the channels).

    Parameters
    ----------
    data : array_like, shape (N,) or (N, m); Record; or control.TimeResponseData
        As an array (``u``): the excitation on the fast grid ``k dt``: the
        plant input (open-loop), the reference ``r1`` (controller setup), the
        input excitation ``r2`` (compensator setup), or ``[r1 | r2]`` as columns
        (general setup: ``p`` reference columns first).  A ``Record``: ``input``
        names its fast excitation channel(s), ``output`` a fast or an event
        channel (an event channel carries its own sample times; ``dt`` and ``t0``
        are the record's): the only way to give an event-sampled or slow output
        (:meth:`vvtlab.io.Record.from_arrays` builds one from arrays).  A
        ``TimeResponseData`` (e.g. from
        ``control.forced_response``): ``input`` / ``output`` select its signals
        by label (default all); ``dt`` from its uniform time vector.
    y : array_like, shape (N,) or (N, p)
        Measured output at every fast tick, when ``data`` is the array ``u``
        (required then; not given with a record or a response).
    dt : float
        Fast (input) sample period, s (0.005 on the VVT setups).  Required with
        arrays; with a record it is checked against the record's period, with a
        response it overrides the time step.
    q : int
        The number of Markov parameters matched (thesis Table 2-4; ``q`` of the
        q-Markov COVER, kept in ``Identification.q``; the matched parameters
        themselves are the array ``Identification.markov``).  Required.
    order : int, None or "auto"
        Order of the realized model (the closed-loop model for the
        ``"formula"`` loop method, as in thesis Table 2-4; the plant for
        ``"command"``).  ``None`` / ``"auto"``: every order up to
        ``OrderSelection.max_order`` is realized from one ARX/OKID stage.  General
        estimator with the output at every tick (stable plant): rolling-origin
        cross-validation of the unrefined COVER models on the last
        ``OrderSelection.holdout`` of the record (``folds`` blocks, each scored
        by models fitted on everything before it), and the smallest admissible
        order whose mean held-out fit is within one standard error of the best
        (the one-standard-error rule); an unstable plant: one hold-out of the
        refined predictors; PRBS periods and event samples: in-sample, with the
        singular-value-gap order taken when it fits within the tolerance of the
        best.  Admissible: stable (unless the Markov estimate grows) and with the
        data's DC sign when the data DC is credible.  Only the chosen order is
        then refined on the whole record (``order_choice`` has the scores and the
        reason).  At most
        ``(q - 1) p`` and the data matrix's rank.
    setup : {"open-loop", "general", "controller", "compensator"}
        Thesis §2.3: general (2.10), controller (2.11 / 3.2), compensator (2.12).
    controller : float, control.StateSpace or control.TransferFunction, optional
        The loop's controller ``K`` (error ``r - y`` to command), needed for
        the controller and compensator setups.  A continuous controller is
        discretized at ``dt`` with ``LoopOptions.discretization`` (Tustin by
        default) for approach ``"a"``; approach ``"b"`` uses it in continuous
        time (a discrete one is converted back with the same map).
    method : {"auto", "prbs", "white", "general"}
        Markov estimator: exact periodic PRBS, white-noise correlation, or
        OKID / ARX least squares (FIR least squares for a slow output).
        ``"auto"`` looks at the record (:func:`estimate_markov`): the exact
        periodic estimator for a PRBS with a fast output or a regular slow
        output visiting every residue, the robust general estimator otherwise
        (irregular tick spacing, missing residues, other inputs); the choice
        and the reason are in ``notes``.  Forcing ``"prbs"`` where it is biased
        warns and names the reason.  The general setup can use
        ``"prbs"`` with ``r1`` an inverse and ``r2`` a plain PRBS of the same
        order (separated exactly on odd/even harmonics, :func:`markov_prbs`).
    input, output : str or sequence of str, optional
        Channel names when ``data`` is a record (both required: ``input`` its
        fast channel(s), e.g. ``"r"``; ``output`` one channel, e.g. ``"phase"``)
        or a response (signal labels, default all).  Not used with arrays.
    options : option object or tuple of them, optional
        The mode-specific groups, each class at most once (defaults where not given):
        :class:`PrbsOptions` (the exact PRBS estimator: ``prbs_order``, periods
        discarded, a known output offset, the band coverage); :class:`MarkovOptions`
        (the Markov estimate: ARX / FIR lengths, ``n_markov``, the event-output
        estimator, ``output_mode`` of an event output, ``feedthrough=False`` to set
        ``M_0`` to 0); :class:`LoopOptions` (closed-loop setups only: ``approach``,
        pole/zero ``cancel``, controller ``discretization``, ``loop_method``, the
        recorded ``command``); :class:`GeneralOptions` (stability and refinement after
        the COVER step of the general estimator); :class:`OrderSelection` (``order``
        None / "auto"); :class:`TrustOptions` (the record's validation and the
        verdict).  ``res.options`` (an :class:`IdentifyOptions`) repeats a run.  A
        group given that the run does not use is named in ``notes``.
    **moved
        This release only, each with a ``DeprecationWarning`` naming the new spelling:
        ``prbs_order`` -> ``options=PrbsOptions(prbs_order=...)``; ``output_mode``,
        ``feedthrough`` -> ``MarkovOptions``; ``command``, ``loop_method``,
        ``approach``, ``cancel``, ``controller_discretization`` -> ``LoopOptions``
        (``command``, ``loop_method``, ``approach``, ``cancel``, ``discretization``);
        ``prbs``, ``estimator``, ``general``, ``order_selection``, ``trust`` -> the
        object itself in ``options``; ``output_times``, ``t0`` -> a
        :class:`~vvtlab.io.Record` as ``data`` (:meth:`Record.from_arrays`).  Beside
        its option group a moved keyword is a ``TypeError``; the keywords removed
        after their release of warnings (``discard_periods``, ``output_offset``,
        ``arx_order``, ``n_markov``, ``cancel_tol``, ``cancel_rtol``, ``markov``)
        are a ``TypeError`` naming the new spelling.

    Returns
    -------
    Identification

    Raises
    ------
    ValueError
        Bad options, ``order`` above ``(q - 1) p`` or the data's rank, NaN
        in the data, a record shorter than one PRBS period,
        slow output samples that miss PRBS residues (``gcd(p, m) > 1``), or a
        controller for which ``I - H1``, ``K`` or ``I - K H2`` is singular.
    TypeError
        Wrong argument types; an option class given twice; a moved keyword beside its
        option group; a removed or an unknown keyword.

    Notes
    -----
    Pipeline: Markov parameters of ``u -> y`` at the fast rate (thesis §2.2,
    Zhu's multirate estimator) -> q-Markov COVER realization ``H`` (thesis
    §3.2) -> for closed-loop setups ``G`` from ``H`` and ``K`` (eq. 2.10-2.12),
    near pole/zero pairs removed -> ``d2c``.  Stages: :func:`estimate_markov`,
    :func:`qmarkov_cover`, :func:`open_loop`.  Warnings (``RuntimeWarning``,
    also in ``notes``) name an output that barely moves or sits at a limit, a
    recorded command that disagrees with the controller, and an unstable plant
    or one whose DC sign differs from the data's.  Offsets: the input's
    operating point is removed; the
    output's is removed by the inverse PRBS (or the ``offset`` term of the
    general estimator).

    Examples
    --------
    >>> import numpy as np, control, vvtlab as v
    >>> g = control.c2d(control.ss(control.tf([1], [0.3, 1])), 0.005)
    >>> r = v.inverse_prbs(8, periods=2)
    >>> yy = control.forced_response(g, U=r).outputs
    >>> res = v.identify(r, yy, dt=0.005, q=10, order=1,
    ...                  options=v.identification.PrbsOptions(prbs_order=8))
    >>> round(float(res.continuous.poles()[0].real), 3)
    -3.333

    The same from a python-control response (its time base and signal names):

    >>> resp = control.forced_response(g, T=np.arange(r.size) * 0.005, U=r)
    >>> same = v.identify(resp, q=10, order=1, options=res.options)
    >>> bool(np.allclose(same.markov, res.markov)), same.model.output_labels
    (True, ['y[0]'])
    """
    with one_blas_thread():  # small tall solves: one BLAS thread (vvtlab._blas)
        check_choice(setup, "identify: setup", SETUPS)
        check_choice(method, "identify: method", METHODS)
        opts, old = _normalize(options, moved, setup, isinstance(data, Record))
        popt, gopt, osel, topt = opts.prbs, opts.markov, opts.order_selection, opts.trust
        gen_opt: GeneralOptions = opts.general
        loop = opts.loop if opts.loop is not None else LoopOptions()
        approach, controller_discretization = loop.approach, loop.discretization
        rule, prbs_order, feedthrough = loop.rule, popt.prbs_order, gopt.feedthrough
        command = loop.command
        if isinstance(data, Record) and isinstance(command, str):
            if command not in data.fast:
                raise ValueError(f"identify: LoopOptions.command: {command!r} is not a fast "
                                 f"channel of the record (fast channels: {list(data.fast)})")
            command = data.fast[command]
        u, y, dt, t0, output_times, names = _arrays(data, y, dt, old.get("t0"),
                                                    old.get("output_times"), input, output)
        d = check_dt(dt)
        q = check_integer(q, "identify: q", lo=2)
        want = _order_arg(order)
        if setup in ("controller", "compensator") and controller is None:
            raise ValueError(f"identify: controller is required for setup={setup!r}")
        U, Y, ticks, cmd, notes = _data(u, y, output_times, command, d, t0, gopt.output_mode,
                                        setup)
        _check_shapes(setup, U.shape[1], Y.shape[1], q, want)
        refuse_record(U, Y.shape[1], ticks, q, want)
        route = _route(loop.loop_method, setup, ticks, cmd, approach)
        # order=None: one ARX/OKID stage for every candidate, its observer sized for the
        # largest (default_arx_order: at least 2 max_order)
        kw = dict(dt=d, method=method, q=q, order=want if want is not None else osel.max_order,
                  prbs_order=prbs_order, prbs=popt, estimator=gopt)
        st = _markov_stage(U, Y, ticks, cmd, route, setup, controller, controller_discretization,
                           kw)
        notes += st.notes
        mk = st.markov
        if mk.shape[0] < q + 1:
            raise ValueError(f"q: q = {q} needs at least {q + 1} estimated Markov "
                             f"parameters, the estimate has {mk.shape[0]} (raise the PRBS order "
                             "or n_markov)")
        if not feedthrough:
            notes.append(f"feedthrough=False: estimated M_0 (max |M_0| = "
                         f"{float(np.abs(mk[0]).max()):.3g}) set to 0")
            mk = np.concatenate([np.zeros_like(mk[:1]), mk[1:]])
        refine = None
        if route != "command" and st.estimate.method == "general":
            refine = (U, Y, ticks, gen_opt, feedthrough)
        real = _Realizer(mk, q, d, route, setup, controller, approach, rule,
                         controller_discretization, st.controller, refine)
        first = qmarkov_cover(mk, q, None, dt=d)
        dc_setup = setup if route != "command" else "open-loop"
        data_dc = _data_dc(mk, dc_setup, controller, d, controller_discretization)
        dc_why = dc_credibility(mk, _dc_channels(dc_setup, mk))
        if dc_why is not None and np.isfinite(data_dc):
            notes.append(f"data DC estimate {data_dc:.4g} not used ({dc_why}): no DC-sign check")
            data_dc = float("nan")
        choice = None
        if want is None:
            held = None
            if osel.criterion == "validation":
                held, why_not = _holdout_scorer(U, Y, ticks, st, route, setup, controller,
                                                controller_discretization, kw, real, osel)
            else:
                why_not = "criterion 'in-sample' asked for"
            # a growing Markov estimate is an unstable plant: stability is not asked of it
            choice = _pick_order(real, first, data_dc, st.sim_input, Y, ticks, osel, held,
                                 why_not, dc_why, require_stable=not markov_grow(mk))
            notes.append(f"order selection: {choice.reason}")
            want = choice.order
        rz = real(want)
        ol = rz.open_loop
        G = ol.model
        notes.extend(rz.notes)
        ev = _Evidence(U, Y, ticks, st, setup, route, controller, controller_discretization, d,
                       est_len=gopt.fir_for(q), options=topt, prbs_order=prbs_order,
                       predictor=rz.gain)
        G, evid, rival, more = ev.choose(G, rz.closed_loop, gopt.event_estimator, gen_opt)
        notes.extend(more)
        kept_fir = rival is None or rival[0] == "output-error"
        cont = (ol.continuous if ol.continuous is not None and kept_fir
                else continuous_or_none(G, notes))
        notes.extend(ol.notes)
        closed = None if setup == "open-loop" else (
            control.feedback(G * ol.controller, np.eye(Y.shape[1])) if route == "command"
            else rz.closed_loop)
        try:
            band, why = ev.band(G, ol.controller, popt, output_error=not kept_fir, gen=gen_opt)
        except (ValueError, np.linalg.LinAlgError) as exc:  # evidence must not break a result
            band, why = None, NO_SEGMENTS if G.ninputs == 1 and G.noutputs == 1 else ""
            notes.append(f"no uncertainty band: {exc}")
        if band is None and why:
            notes.append(f"no uncertainty band: {why}")
        notes.extend(_unused(opts, st.estimate.method, refine is not None, choice is not None))
        verdict = ev.verdict(G, evid, band, rival)
        alarms = st.alarms + _model_alarms(G, choice, data_dc)
        direct = ev.feedthrough_alarm(G) if st.estimate.method == "general" else None
        if direct is not None:
            alarms.append(direct)
        for msg in alarms + [n for n in notes if n.startswith("no continuous")]:
            warnings.warn(f"identify: {msg}", RuntimeWarning, stacklevel=2)
        for msg in verdict.reasons:
            warnings.warn(f"identify: not trusted: {msg}", RuntimeWarning, stacklevel=2)
        res = Identification(
            model=G, continuous=cont, markov=mk[:q], singular_values=first.singular_values,
            suggested_order=first.suggested_order, order=want, q=q, closed_loop=closed,
            open_loop_raw=ol.raw, cancelled=ol.cancelled, controller=ol.controller, setup=setup,
            method=st.estimate.method, approach=approach, dt=d, estimate=st.estimate,
            output_ratio=st.estimate.output_ratio, notes=tuple(notes + alarms),
            loop_method="open-loop" if setup == "open-loop" else route, order_choice=choice,
            band=band, command_estimate=st.command_estimate, predictor_gain=rz.gain,
            validation=evid, trust=verdict, options=opts)
        return label_identification(res, inputs=names[0] or signal_names(u),
                                    outputs=names[1] or signal_names(y))


def _arrays(data: object, y: ArrayLike | None, dt: float | None, t0: float | None,
            output_times: ArrayLike | None, input: Sequence[str] | str | None,
            output: Sequence[str] | str | None
            ) -> tuple[Any, Any, float, float, ArrayLike | None,
                       tuple[list[str] | None, list[str] | None]]:
    """``u, y, dt, t0, output_times`` and the channel names, from arrays or a record."""
    if not is_record_like(data):
        if input is not None or output is not None:
            raise TypeError("identify: input and output name the channels of a Record or "
                            f"a TimeResponseData; data is a {type(data).__name__} (give "
                            "the arrays as identify(u, y, dt=...))")
        if y is None:
            raise TypeError("identify: y is required when data is the input array u")
        if dt is None:
            raise TypeError("identify: dt is required when data is an array")
        return data, y, dt, 0.0 if t0 is None else t0, output_times, (None, None)
    kind = type(data).__name__
    for given, name in ((y, "y"), (output_times, "output_times"), (t0, "t0")):
        if given is not None:
            raise TypeError(f"identify: {name} comes from the {kind}; name the channels "
                            "with input= and output=")
    ch = record_channels(data, input, output, dt)
    return ch.u, ch.y, ch.dt, ch.t0, ch.output_times, (ch.inputs, ch.outputs)


def _data(u: ArrayLike, y: ArrayLike, output_times: ArrayLike | None,
          command: ArrayLike | None, d: float, t0: float, output_mode: str, setup: str
          ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64] | None,
                     NDArray[np.float64] | None, list[str]]:
    """Arrays on the fast grid: input, output, output ticks, recorded command, notes."""
    U, Y = as_2d(u, "u"), as_2d(y, "y")
    N = U.shape[0]
    ticks, Y, notes = fast_ticks(output_times, Y, N, dt=d, t0=t0)
    if output_mode == "held" and ticks is not None:
        Y, ticks = held_output(Y, ticks, N), None
        notes.append("output_mode='held': event samples held on the fast grid (ceil "
                     "rule); the model includes the sample-and-hold delay")
    cmd = None if command is None else as_2d(command, "command")
    if cmd is not None and (setup != "controller" or cmd.shape[0] != N):
        raise ValueError(f"command: the recorded command must be on the fast grid ({N} "
                         f"samples) of a controller-setup record, got {cmd.shape[0]} "
                         f"samples with setup={setup!r}")
    return U, Y, ticks, cmd, notes


@dataclass(frozen=True)
class _MarkovStage:
    estimate: MarkovEstimate
    command_estimate: MarkovEstimate | None
    markov: NDArray[np.float64]
    sim_input: NDArray[np.float64]
    controller: control.StateSpace | None
    notes: list[str]
    alarms: list[str]


def _markov_stage(U: NDArray[np.float64], Y: NDArray[np.float64],
                  ticks: NDArray[np.int64] | None, cmd: NDArray[np.float64] | None,
                  route: str, setup: str, controller: object,
                  how: Literal["tustin", "zoh"], kw: Mapping[str, object]) -> _MarkovStage:
    """Markov parameters to realize: of ``u -> y`` (formula), or of the plant from
    ``r -> y`` and ``r -> u`` (command route), with the record's sanity warnings."""
    alarms = output_checks(U, Y, setup)
    est = run_estimator(U, Y, ticks, **kw)  # type: ignore[arg-type]
    if route != "command":
        return _MarkovStage(est, None, est.markov, U, None, list(est.notes), alarms)
    p = Y.shape[1]
    Kd = controller_statespace(controller, dt=float(kw["dt"]),  # type: ignore[arg-type]
                               n_in=p, n_out=p, method=how)
    u_spec = command_from_controller(U, held_output(Y, ticks, U.shape[0]), Kd)
    if cmd is not None:
        alarms += command_check(cmd, u_spec, start=est.discarded)
    uu = cmd if cmd is not None else u_spec
    est_u = run_estimator(U, uu, None, **kw, what=" (r -> u)")  # type: ignore[arg-type]
    L = min(est.markov.shape[0], est_u.markov.shape[0], RATIO_LAGS)
    notes = list(est.notes) + list(est_u.notes) + [
        "loop method 'command': plant Markov parameters from r -> y and r -> u "
        + ("(recorded command)" if cmd is not None else
           "(u = K(r - y_held) reconstructed from the controller spec)")]
    return _MarkovStage(est, est_u, markov_ratio(est.markov[:L], est_u.markov[:L]), uu, Kd,
                        notes, alarms)


class _Realizer:
    """``realize(n) -> _Realized``: COVER of order ``n``, for ``method="general"`` the
    stability step and refinement (:func:`refine_general`), then the plant."""

    def __init__(self, mk: NDArray[np.float64], q: int, dt: float, route: str, setup: str,
                 controller: object, approach: Literal["a", "b"], rule: CancelRule,
                 how: Literal["tustin", "zoh"], Kd: control.StateSpace | None,
                 refine: tuple[NDArray[np.float64], NDArray[np.float64],
                               NDArray[np.int64] | None, GeneralOptions, bool] | None,
                 *, quick: bool = False, continuous: bool = True) -> None:
        self.args = (mk, q, dt, route, setup, controller, approach, rule, how, Kd)
        self.refine = refine
        self.quick = quick  # order scoring: one start (refine_general(quick=True))
        self.continuous = continuous  # False: no d2c (the plant is only scored)
        self.done: dict[int | None, _Realized] = {}

    def __call__(self, n: int | None) -> _Realized:
        if n not in self.done:  # order selection and the final fit share each order
            self.done[n] = self._realize(n)
        return self.done[n]

    def _realize(self, n: int | None) -> _Realized:
        mk, q, dt, route, setup, controller, approach, rule, how, Kd = self.args
        cov = qmarkov_cover(mk, q, n, dt=dt)
        if route == "command":
            return _Realized(OpenLoop(cov.model, None, None, (), Kd), cov.model, cov,
                             cov.model, None, [])
        H, gain, more = cov.model, None, list[str]()
        if self.refine is not None:
            U, Y, ticks, opts, feedthrough = self.refine
            H, gain, more = refine_general(H, U, Y, ticks, markov=mk, q=q, options=opts,
                                           feedthrough=feedthrough, quick=self.quick)
        ol = open_loop(H, setup, controller,  # type: ignore[arg-type]
                       approach=approach, cancel=rule, discretization=how, n_r1=mk.shape[1],
                       continuous=self.continuous)
        return _Realized(ol, ol.model if setup == "open-loop" else H, cov, H, gain, more)


@dataclass(frozen=True)
class _Realized:
    open_loop: OpenLoop
    sim_model: control.StateSpace   # simulated for the order score
    cover: CoverRealization
    closed_loop: control.StateSpace  # the realized (refined) model of the estimated map
    gain: NDArray[np.float64] | None
    notes: list[str]


def _pick_order(real: _Realizer, first: CoverRealization, data_dc: float,
                sim_in: NDArray[np.float64], Y: NDArray[np.float64],
                ticks: NDArray[np.int64] | None, rule: OrderSelection,
                held: _HoldOut | _Forward | None, why_not: str, dc_why: str | None,
                require_stable: bool) -> OrderChoice:
    """Score orders ``1..min(max_order, rank, (q - 1) p)``: by rolling-origin
    cross-validation (:func:`choose_by_folds`) or on one held-out tail
    (:func:`choose_order`) when ``held`` is given, else in-sample (``why_not`` says
    why)."""
    def score(n: int) -> tuple[control.StateSpace, float, float]:
        if isinstance(held, _HoldOut):
            return held(n)
        rz = real(n)
        return (rz.open_loop.model, *simulated_fit(rz.sim_model, sim_in, Y, ticks))

    sv = first.singular_values
    rank = int(np.sum(sv > 1e-13 * max(float(sv[0]), 1e-300)))
    top = max(1, min(rule.max_order, rank, (first.q - 1) * Y.shape[1]))
    cands = list(range(1, top + 1))
    dc = ("DC sign not checked: " + dc_why) if dc_why is not None else ""
    if isinstance(held, _Forward):
        fits, sse = held.fits(cands)
        blk = held.folds[0].n_end - held.folds[0].n_fit
        how = (f"rolling-origin cross-validation (criterion 'validation'): each of the "
               f"last {len(held.folds)} blocks of about {blk} samples scored by the "
               f"simulation fit of the models fitted on every sample before it (own "
               f"OKID/ARX stage, unrefined COVER model, B, D, initial state and offset "
               f"by least squares, simulated from the start); only the chosen order is "
               f"refined, on the whole record")
        return choose_by_folds(cands, first.suggested_order, data_dc, held.plant, fits, sse,
                               held.scored, dc_check=dc, how=how,
                               require_stable=require_stable)
    if held is not None:
        kind = ("simulation fit (one-step prediction fit of the models refined as "
                "predictors: the Markov estimate grows, an unstable plant)"
                if not require_stable else "simulation fit")
        how = (f"scored by the {kind} of the last {held.n_out} samples, each order "
               f"fitted on the first {held.n_fit} alone (criterion 'validation')")
    else:
        how = f"scored in-sample on the whole record ({why_not})"
    return choose_order(cands, first.suggested_order, data_dc, score, rule,
                        criterion="validation" if held is not None else "in-sample",
                        dc_check=dc, how=how, require_stable=require_stable)


class _Forward:
    """Rolling-origin folds (:func:`fold_fits`) and, for admissibility, each order's
    unrefined plant fitted on the whole record (``plant(n)``)."""

    def __init__(self, folds: list[Fold], sim_in: NDArray[np.float64],
                 Y: NDArray[np.float64], q: int, stable: bool, gen: GeneralOptions,
                 feedthrough: bool, whole: _Realizer) -> None:
        self.folds, self.U, self.Y, self.q = folds, sim_in, Y, q
        self.stable, self.gen, self.feedthrough, self.whole = stable, gen, feedthrough, whole
        self.scored = [(f.n_end - f.n_fit) * Y.shape[1] for f in folds]

    def fits(self, cands: list[int]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return fold_fits(self.folds, self.U, self.Y, self.q, cands, stable=self.stable,
                         max_radius=self.gen.max_radius, feedthrough=self.feedthrough)

    def plant(self, n: int) -> control.StateSpace:
        return self.whole(n).open_loop.model


class _HoldOut:
    """``score(n)``: the order-``n`` model fitted on the first ``n_fit`` samples, simulated
    from rest over the whole record, its fit on the last ``n_out`` (means of the tail
    removed)."""

    def __init__(self, real: _Realizer, sim_in: NDArray[np.float64], Y: NDArray[np.float64],
                 n_fit: int) -> None:
        self.real, self.n_fit, self.n_out = real, n_fit, Y.shape[0] - n_fit
        self.Uc = sim_in - sim_in[:n_fit].mean(axis=0)
        self.Y = Y

    def __call__(self, n: int) -> tuple[control.StateSpace, float, float]:
        rz = self.real(n)
        M = rz.sim_model
        if rz.gain is not None:  # unstable plant: its one-step predictor, from [u, y]
            K = rz.gain
            A, B, C, D = (np.asarray(X, dtype=float) for X in (M.A, M.B, M.C, M.D))
            pred = control.StateSpace(*predictor(A, B, C, D, K), M.dt)
            Yc = self.Y - self.Y[:self.n_fit].mean(axis=0)
            ym = simulate_lti(pred, np.hstack([self.Uc, Yc]))[self.n_fit:]
        else:
            ym = simulate_lti(M, self.Uc)[self.n_fit:]
        y = self.Y[self.n_fit:]
        if not np.all(np.isfinite(ym)):
            return rz.open_loop.model, float("-inf"), float("inf")
        ym, y = ym - ym.mean(axis=0), y - y.mean(axis=0)
        fit = float(np.mean(fit_percent(y, ym)))
        v = float(np.mean((y - ym) ** 2))
        npar = n * (n + M.ninputs + M.noutputs) + M.ninputs * M.noutputs
        return rz.open_loop.model, fit, float(y.size * np.log(max(v, 1e-300)) + 2 * npar)


def _holdout_scorer(U: NDArray[np.float64], Y: NDArray[np.float64],
                    ticks: NDArray[np.int64] | None, st: _MarkovStage, route: str, setup: str,
                    controller: object, how: Literal["tustin", "zoh"],
                    kw: Mapping[str, object], real: _Realizer, rule: OrderSelection
                    ) -> tuple[_HoldOut | _Forward | None, str]:
    """The held-out scorer where it applies, else (None, why not): rolling-origin folds
    for a stable plant, one held-out tail with refined predictors when the Markov
    estimate grows (an unstable plant)."""
    if st.estimate.method != "general":
        return None, (f"the hold-out needs the general estimator; the {st.estimate.method!r} "
                      "estimator uses whole periods")
    if ticks is not None or route == "command":
        return None, "the hold-out needs the output at every fast tick (formula route)"
    N = U.shape[0]
    q = int(kw["q"])  # type: ignore[call-overload]
    assert real.refine is not None  # the general estimator at every tick refines
    _, _, _, gen, feedthrough = real.refine
    grows = markov_grow(st.markov)
    origins = ([N - round(rule.holdout * N)] if grows else
               [N - round(rule.holdout * N * (1 - i / rule.folds)) for i in range(rule.folds)])
    marks = []
    for nf in origins:
        try:
            sub = _markov_stage(U[:nf], Y[:nf], None, None, route, setup, controller, how, kw)
        except ValueError as exc:
            return None, f"the first {nf} samples alone cannot be estimated ({exc})"
        mk_s = sub.markov
        if mk_s.shape[0] < q + 1:
            return None, f"the first {nf} samples give fewer than q + 1 Markov parameters"
        if not feedthrough:
            mk_s = np.concatenate([np.zeros_like(mk_s[:1]), mk_s[1:]])
        marks.append(mk_s)
    args = real.args
    if grows:
        sub_real = _Realizer(marks[0], *args[1:], (U[:origins[0]], Y[:origins[0]], None, gen,
                                                   feedthrough), quick=True,
                             continuous=False)
        return _HoldOut(sub_real, st.sim_input, Y, origins[0]), ""
    ends = [*origins[1:], N]
    folds = [Fold(mk, nf, ne) for mk, nf, ne in zip(marks, origins, ends, strict=True)]
    stable = gen.stability != "free"
    whole = _Realizer(*args, (U, Y, None, replace(gen, refine="none"), feedthrough),
                      continuous=False)  # only scored: stability, DC sign
    return _Forward(folds, st.sim_input, Y, q, stable, gen, feedthrough, whole), ""


def _order_arg(order: object) -> int | None:
    if order is None or (isinstance(order, str) and order.strip().lower() == "auto"):
        return None
    if isinstance(order, str):
        raise ValueError(f"order must be a positive integer, None or 'auto', got {order!r}")
    return check_integer(order, "order", lo=1)


def _check_shapes(setup: str, m_in: int, p: int, q: int, order: int | None) -> None:
    if setup == "general" and m_in <= p:
        raise ValueError(f"u: the general setup takes both excitations [r1 | r2] as columns "
                         f"({p} reference column(s) plus the input excitation), got {m_in}")
    if setup == "controller" and m_in != p:
        raise ValueError(f"u: the controller setup takes the reference r1 ({p} column(s)), "
                         f"got {m_in}")
    if order is not None and order > (q - 1) * p:
        raise ValueError(f"order must be an integer in 1..{(q - 1) * p} ((q - 1) p: "
                         f"q = {q} Markov parameters support at most that many states), got "
                         f"{order}; raise q or lower the order")


def _route(loop_method: str, setup: str, ticks: object, cmd: object, approach: str) -> str:
    if loop_method == "command":
        if setup != "controller":
            raise ValueError(f"loop_method='command' needs setup='controller', got {setup!r}")
        return "command"
    if loop_method == "formula" or setup != "controller" or approach == "b":
        return "formula"
    return "command" if (ticks is not None or cmd is not None) else "formula"


def _dc_channels(setup: str, mk: NDArray[np.float64]) -> list[tuple[int, int]]:
    """Markov channels whose sums make the data DC of :func:`_data_dc`."""
    if setup == "general":
        p = mk.shape[1]
        return [(0, 0), (0, p)] if mk.shape[2] > p else [(0, 0)]
    return [(0, 0)]


def _data_dc(mk: NDArray[np.float64], setup: str, controller: object, dt: float,
             how: Literal["tustin", "zoh"]) -> float:
    """Non-parametric plant DC (first channel) from the Markov estimate; nan if undefined."""
    h = mk.sum(axis=0)
    with np.errstate(all="ignore"):
        if setup == "open-loop":
            return float(h[0, 0])
        if setup == "general":
            p = h.shape[0]
            return float(h[0, p] / (1.0 - h[0, 0])) if h.shape[1] > p else float("nan")
        K = controller_statespace(controller, dt=dt, n_in=h.shape[0],
                                  n_out=h.shape[0] if setup == "controller" else h.shape[1],
                                  method=how)
        try:
            k0 = float(np.real(np.asarray(control.dcgain(K))).ravel()[0])
        except (ValueError, np.linalg.LinAlgError):
            return float("nan")
        h0 = np.float64(h[0, 0])
        k0 = np.float64(k0)
        g = h0 / ((1.0 - h0) * k0) if setup == "controller" else h0 / (1.0 - k0 * h0)
    return float(g) if np.isfinite(g) else float("nan")


class _Evidence:
    """The record's validation, the rival output-error model, the band and the verdict."""

    def __init__(self, U: NDArray[np.float64], Y: NDArray[np.float64],
                 ticks: NDArray[np.int64] | None, st: _MarkovStage, setup: str, route: str,
                 controller: object, how: Literal["tustin", "zoh"], dt: float, *,
                 est_len: int, options: TrustOptions, prbs_order: int | None,
                 predictor: NDArray[np.float64] | None = None) -> None:
        self.U, self.Y, self.ticks, self.st = U, Y, ticks, st
        self.setup, self.route, self.dt, self.opt = setup, route, dt, options
        self.Kd = None
        self._controller, self._how = controller, how
        if setup in ("controller", "compensator") and Y.shape[1] == 1 and U.shape[1] == 1:
            self.Kd = controller_statespace(controller, dt=dt, n_in=1, n_out=1, method=how)
        self.fir_len = int(min(est_len, st.estimate.markov.shape[0]))
        self.prbs_order = prbs_order
        self.Uc = U - U.mean(axis=0)
        self.tk = np.arange(U.shape[0]) if ticks is None else ticks
        #: the one-step predictor gain of the model being judged (a prediction-error fit of
        #: an unstable plant, open loop, output at every tick), or None
        self.predictor = predictor
        #: why the record could not validate the model, when that is itself a finding
        self.unvalidated: str | None = None

    def feedthrough_alarm(self, G: control.StateSpace) -> str | None:
        """One line when an open-loop model's direct term ``D`` carries more than
        ``TrustOptions.error_share`` of its output's variance (SISO, output at every tick).

        A record taken in closed loop, analysed as open loop, fits ``D`` to the feedback:
        the input reacts to the same sample's output, noise included.  Measured on a
        second-order plant under ``u = r - 1.5 y``: with output noise 0.3 (1.0) ``D``
        carried 8.9 % (76 %) of the model's output and ``|G|`` was 24 % (102 %) wrong;
        the same fits with ``MarkovOptions(feedthrough=False)`` were within 2 %.  In open
        loop the same plant's ``D`` carried at most 0.01 %; the DaISy robot arm (an
        accelerometer under a torque, a real feedthrough) 1.3 %, the heat exchanger 4.3 %.
        A plant that truly answers within the sample also raises it, so this is a
        warning, not a reason in the verdict.
        """
        if (self.setup != "open-loop" or self.ticks is not None or G.ninputs != 1
                or G.noutputs != 1 or not np.any(np.asarray(G.D) != 0)):
            return None
        from vvtlab.identification._pem import simulate

        A, B, C, D = (np.asarray(M, dtype=float) for M in (G.A, G.B, G.C, G.D))
        ym = simulate(A, B, C, D, self.Uc)
        v = float(np.var(ym))
        share = float(np.var(D[0, 0] * self.Uc[:, 0])) / v if v > 0 else 0.0
        if not share > self.opt.error_share:
            return None
        return (f"the model's direct term D = {D[0, 0]:.4g} carries {100 * share:.2g} % of its "
                "output's variance: right for a plant that answers within the sample, but "
                "a record taken in closed loop (the input reacting to the same sample's "
                "output) fits D to the feedback and biases the whole model; if this record "
                "is closed loop, identify with setup='controller' or "
                "MarkovOptions(feedthrough=False)")

    def _driven(self, G: control.StateSpace) -> NDArray[np.float64] | None:
        """The plant model driven by the Hermite square and cube of each input alone, at
        the output samples: ``(K, p, 2 m)`` (the nonlinearity test's terms for a
        nonlinearity before the dynamics, :func:`nonlinear_test`); None if unstable."""
        from vvtlab.identification._pem import simulate, spectral_radius

        A, B, C, D = (np.asarray(M, dtype=float) for M in (G.A, G.B, G.C, G.D))
        if G.nstates and not_asymptotically_stable(spectral_radius(A)):
            return None
        cols = []
        for i in range(self.Uc.shape[1]):
            for h in hermite_terms(self.Uc[:, i]):
                cols.append(simulate(A, B[:, [i]], C, D[:, [i]], h[:, None])[self.tk])
        return np.stack(cols, axis=2)

    def _one_step(self, G: control.StateSpace) -> tuple[NDArray[np.float64], str] | None:
        """The innovation-form model's one-step prediction of the record (its predictor
        ``A - K C`` run from rest on the input and the measured output) when the plant
        model is unstable (its simulation would diverge); None when it is stable, has no
        gain, or its predictor is unstable."""
        K = self.predictor
        if (K is None or self.setup != "open-loop" or self.ticks is not None
                or K.shape != (G.nstates, G.noutputs)):
            return None
        from vvtlab.identification._pem import simulate, spectral_radius

        A, B, C, D = (np.asarray(M, dtype=float) for M in (G.A, G.B, G.C, G.D))
        P = predictor(A, B, C, D, K)
        if (not not_asymptotically_stable(spectral_radius(A))
                or not_asymptotically_stable(spectral_radius(P[0]))):
            return None
        pred = simulate(*P, np.hstack([self.Uc, self.Y - self.Y.mean(axis=0)]))
        return pred, ("one-step prediction of the innovation-form model (its predictor "
                      "A - K C from rest, on the input and the measured output): the plant "
                      "model is unstable, so a free-run simulation would diverge")

    def validate(self, G: control.StateSpace, closed: control.StateSpace | None
                 ) -> RecordValidation | None:
        if not self.opt.validate:
            return None
        Kd = self.Kd
        if Kd is None and self.setup in ("controller", "compensator") and not (
                G.ninputs == 1 and G.noutputs == 1):
            try:  # a MIMO loop: the known controller maps the p outputs' errors to m inputs
                Kd = controller_statespace(self._controller, dt=self.dt, n_in=G.noutputs,
                                           n_out=G.ninputs, method=self._how)
            except (ValueError, TypeError):
                Kd = None
        one = self._one_step(G)
        if one is None and self.setup == "open-loop" and G.nstates and \
                not_asymptotically_stable(float(np.max(np.abs(np.linalg.eigvals(G.A))))):
            # its simulation from the input diverges: a fit of -1e22 % whose residual the
            # FIR share read as "no input-driven error" (a 1e-6-margin predictor fell here)
            self.unvalidated = ("the model is unstable and has no stable one-step "
                                "predictor, so the record cannot validate it (its "
                                "simulation from the input diverges)")
            return None
        out = one or simulate_on_record(G, self.setup, self.route, closed, Kd, self.Uc,
                                        self.ticks)
        if out is None or not np.all(np.isfinite(out[0])):
            return None
        sim, kind = out
        warm = int(np.sum(self.tk < max(self.st.estimate.discarded, self.U.shape[0] // 20)))
        p = self.Y.shape[1]
        if sim.ndim != 2 or sim.shape[1] != p:
            return None
        of: Literal["output", "residual"] = (
            "residual" if kind.startswith("one-step prediction") else "output")
        driven = self._driven(G) if of == "output" and self.setup == "open-loop" else None
        per = [record_validation(sim[self.tk][:, [j]], self.Y[:, [j]], self.Uc, self.tk,
                                 warmup=warm, kind=kind, fir_length=self.fir_len,
                                 options=self.opt, relative_to=of,
                                 driven=None if driven is None else driven[:, j, :])
               for j in range(p)]
        return per[0] if p == 1 else combine_validations(per, [f"output {j}" for j in range(p)])

    def choose(self, G: control.StateSpace, closed: control.StateSpace | None, which: str,
               gen: GeneralOptions
               ) -> tuple[control.StateSpace, RecordValidation | None,
                          tuple[str, control.StateSpace, float] | None, list[str]]:
        """(kept plant, its validation, (name, rival model) or None, notes)."""
        from vvtlab.identification._output_error import output_error_fit

        val = self.validate(G, closed)
        ok = (self.ticks is not None and self.Y.shape[1] == 1 and self.U.shape[1] == 1
              and (self.route == "command" or self.setup == "open-loop")
              and self.st.estimate.method == "general" and G.nstates > 0)
        if not ok:
            if which == "output-error":
                return G, val, None, ["event_estimator='output-error' applies to an "
                                      "event-sampled SISO output (open loop or the 'command' "
                                      "loop method); FIR/COVER model kept"]
            return G, val, None, []
        if which == "auto" and val is None:
            return G, val, None, ["event_estimator 'auto': no validation to choose by "
                                  "(TrustOptions(validate=False)); FIR/COVER model kept"]
        try:
            Go, note = output_error_fit(G, self.st.sim_input, self.Y, self.ticks, gen)
        except (ValueError, np.linalg.LinAlgError) as exc:
            return G, val, None, [f"output-error fit failed ({exc}); FIR/COVER model kept"]
        vo = self.validate(Go, None)
        f_fir = val.fit if val is not None else float("nan")
        f_oe = vo.fit if vo is not None else float("nan")
        keep, why = keep_rival(G, f_fir, Go, f_oe, self.opt.keep_margin, "output-error")
        if which == "output-error" or (keep and which == "auto"):
            why = "selected by name" if which == "output-error" else why
            return Go, vo, ("FIR/COVER", G, f_fir), [f"event_estimator '{which}': {note}; "
                                                     f"output-error model kept ({why})"]
        why = "selected by name; the output-error fit is the evidence" if which == "fir" \
            else why
        return G, val, ("output-error", Go, f_oe), [
            f"event_estimator '{which}': {note}; FIR/COVER model kept ({why})"]

    def _period(self) -> int | None:
        """PRBS period of the excitation in fast ticks (from the estimate or the record)."""
        if self.st.estimate.period:
            return int(self.st.estimate.period)
        if self.U.shape[1] != 1:
            return None
        from vvtlab.identification._prbs_detect import detect_prbs

        try:
            return int(detect_prbs(self.U[:, 0], self.prbs_order, "auto")[2])
        except ValueError:
            return None

    def band(self, G: control.StateSpace, K: control.StateSpace | None, popt: PrbsOptions,
             *, output_error: bool, gen: GeneralOptions) -> tuple[ResponseBand | None, str]:
        """(the band, or None and the one-line reason why there is none)."""
        est, est_u = self.st.estimate, self.st.command_estimate
        siso = G.ninputs == 1 and G.noutputs == 1
        short = NO_SEGMENTS
        setup = "command" if self.route == "command" else self.setup
        k = 0 if est.per_period is None else est.per_period.shape[0]
        refit = self.route == "command" or self.setup == "open-loop"
        if siso and self._one_step(G) is not None and k < MIN_ESTIMATES:
            return self._prediction_band(G, popt, gen), short
        if siso and (output_error or (refit and k < MIN_ESTIMATES)):
            return self._oe_band(G, popt, gen), short
        unformed = short if siso else (
            f"the {setup} setup's formula cannot map the {G.noutputs}x{G.ninputs} "
            "estimates to the plant (a non-square controller or r -> u map)")
        if k >= MIN_ESTIMATES and est.per_period is not None and (setup != "command" or (
                est_u is not None and est_u.per_period is not None
                and est_u.per_period.shape[0] == est.per_period.shape[0])):
            den = est_u.per_period if (setup == "command" and est_u is not None) else None
            return response_band(G, est.per_period, setup=setup, dt=self.dt, controller=K,
                                 denominator=den, coverage=popt.band_coverage), unformed
        N = self.U.shape[0]
        exact_u = (setup == "command" and est_u is not None and est_u.per_period is not None
                   and est_u.period is not None)
        start = est_u.discarded if exact_u and est_u is not None else est.discarded
        bounds, source = segments(N, start, self._period())
        n_seg = min(int(np.sum((self.tk >= a) & (self.tk < b))) for a, b in bounds)
        # a quarter of a segment's samples per unknown lag and input (MIMO: per input)
        L = int(min(self.fir_len, max(2, n_seg // (4 if siso else 4 * self.U.shape[1]))))
        num = segment_markov(self.U, self.Y, self.ticks, bounds, L, self.dt)
        few = short if siso else (
            f"{len(bounds)} segments of {n_seg} output samples are too short for a "
            f"separate FIR of {L} lags from {self.U.shape[1]} inputs on each (it needs "
            f"{2 * (L * self.U.shape[1] + 1)} output samples in each, after the record's "
            f"first {L - 1} ticks): record longer")
        if num is None:
            return None, few
        den = None
        if setup == "command":
            # r -> u at every tick: the exact per-period PRBS estimates when the segments
            # are those periods (same k), else FIR least squares on the same segments
            if exact_u and est_u is not None and est_u.per_period is not None and \
                    est_u.per_period.shape[0] == len(bounds):
                den = est_u.per_period
            else:
                den = segment_markov(self.U, self.st.sim_input, None, bounds, L, self.dt)
            if den is None:
                return None, few
        return response_band(G, num, setup=setup, dt=self.dt, controller=K, denominator=den,
                             coverage=popt.band_coverage,
                             lowest=1.0 / (min(b - a for a, b in bounds) * self.dt),
                             source=f"{source} (length {L})"), unformed

    def _oe_band(self, G: control.StateSpace, popt: PrbsOptions, gen: GeneralOptions
                 ) -> ResponseBand | None:
        """Band of the output-error model: the same fit repeated on each period (or
        segment) alone, started from the whole-record model (its initial state fitted)."""
        from vvtlab.identification._output_error import output_error_fit

        bounds, source = segments(self.U.shape[0], 0, self._period())
        models = []
        fast = self.ticks is None
        for a, b in bounds:
            rows = np.flatnonzero((self.tk >= a) & (self.tk < b))
            if rows.size < 10 * (G.nstates + 1):
                return None
            try:
                Gi, _ = output_error_fit(G, self.st.sim_input[a:b], self.Y[rows],
                                         None if fast else self.tk[rows] - a, gen,
                                         feedthrough=fast and bool(np.any(G.D != 0)))
            except (ValueError, np.linalg.LinAlgError):
                return None
            models.append(Gi)
        return model_band(G, models, dt=self.dt, K=self.Kd, coverage=popt.band_coverage,
                          lowest=1.0 / (min(b - a for a, b in bounds) * self.dt),
                          source=source.replace("FIR least squares", "output-error fit"))

    def _prediction_band(self, G: control.StateSpace, popt: PrbsOptions,
                         gen: GeneralOptions) -> ResponseBand | None:
        """Band of an innovation-form model of an unstable plant: the one-step
        prediction-error fit repeated on each period (or segment) alone, started from the
        whole-record model and its gain (the criterion that model was refined on; an
        output-error fit would first reflect the unstable poles, a different plant)."""
        from vvtlab.identification import _pem

        K = self.predictor
        assert K is not None
        bounds, source = segments(self.U.shape[0], 0, self._period())
        A, B, C, D = (np.asarray(M, dtype=float) for M in (G.A, G.B, G.C, G.D))
        models = []
        for a, b in bounds:
            if b - a < 10 * (G.nstates + 1):
                return None
            Us, Ys = self.U[a:b], self.Y[a:b]
            try:
                fit = _pem.refine(A, C, Us - Us.mean(axis=0), Ys - Ys.mean(axis=0), None,
                                  criterion="prediction", B0=B, D0=D, K0=K,
                                  feedthrough=bool(np.any(D != 0)), max_nfev=gen.max_nfev,
                                  regularization=gen.regularization)
            except (ValueError, np.linalg.LinAlgError):
                return None
            models.append(control.StateSpace(fit.A, fit.B, fit.C, fit.D, self.dt))
        return model_band(G, models, dt=self.dt, K=self.Kd, coverage=popt.band_coverage,
                          lowest=1.0 / (min(b - a for a, b in bounds) * self.dt),
                          source=source.replace("FIR least squares",
                                                "one-step prediction-error fit"))

    def verdict(self, G: control.StateSpace, val: RecordValidation | None,
                band: ResponseBand | None,
                rival: tuple[str, control.StateSpace, float] | None) -> TrustVerdict:
        reasons: list[str] = []
        checks: list[str] = []
        if val is not None and val.kind.startswith("one-step prediction"):
            checks.append(f"validation fit {val.fit:.1f} % (one-step), residual against the "
                          f"input: p = {val.independence_pvalue:.2g}")
            if not val.passed and np.isfinite(val.independence_pvalue):
                reasons.append(f"the record's own validation fails: {val.reading}")
        elif val is not None:
            checks.append(f"validation fit {val.fit:.1f} %, input-driven error "
                          f"{100 * val.error_share:.2g} %")
            if not val.passed and np.isfinite(val.error_share):
                reasons.append(f"the record's own validation fails: {val.reading}")
            if np.isfinite(val.nonlinear_share):
                checks.append(f"nonlinear part of the residual: {nonlinear_text(val)}")
                if val.nonlinear_share > self.opt.error_share and \
                        val.nonlinear_pvalue < NL_LEVEL:
                    reasons.append(
                        f"the residual follows the input nonlinearly "
                        f"({100 * val.nonlinear_share:.2g} % of the output variance, above "
                        f"{100 * self.opt.error_share:g} %; {100 * val.nonlinear_of_residual:.2g}"
                        " % of the residual): the plant is nonlinear over this record's "
                        "range (a saturation, a square law); the linear model is an "
                        "approximation: excite less, or identify around one operating "
                        "point")
        else:
            checks.append("no validation on the record")
            if self.unvalidated is not None:
                reasons.append(self.unvalidated)
        r, c = band_checks(band, self.opt, loop=self.setup in ("controller", "compensator"))
        reasons += r
        checks += c
        if rival is not None and val is not None and rival[2] > val.fit + self.opt.keep_margin:
            reasons.append(f"the {rival[0]} model fits the record better ({rival[2]:.1f} % "
                           f"against {val.fit:.1f} %, more than {self.opt.keep_margin:g} "
                           "points): the kept model misses what the data show")
        if rival is not None and band is not None:
            frac, worst = disagreement(G, rival[1], band, rival[0])
            checks.append(f"{rival[0]} model differs beyond the band at {100 * frac:.0f} % "
                          "of the grid to the crossover")
            kept_better = val is not None and val.fit > rival[2] + self.opt.keep_margin
            if frac > DISAGREE_SHARE and not kept_better:
                reasons.append(
                    f"the {rival[0]} estimate disagrees with the kept model beyond the band "
                    f"at {100 * frac:.0f} % of the grid up to the crossover (largest "
                    f"|G| difference {100 * worst:.3g} %), and the validation does not tell "
                    "them apart: look at both (MarkovOptions(event_estimator=...))")
        return TrustVerdict(trusted=not reasons, reasons=tuple(reasons), checks=tuple(checks))


#: Two estimates "disagree" when their |G| differ by more than the band's half-width (and
#: by more than DISAGREE_FLOOR of |G|) on more than this share of the band grid up to the
#: crossover: each may leave the band at a sharp resonance peak it cannot follow, a
#: quarter of the grid is systematic.
DISAGREE_SHARE = 0.25


def _model_alarms(G: control.StateSpace, choice: OrderChoice | None, data_dc: float
                  ) -> list[str]:
    out = []
    if np.isfinite(data_dc) and data_dc != 0 and (choice is None or any(
            s.admissible for s in choice.scores)):
        dc = first_dc_gain(G)  # NaN for a pole at z = 1: the alarm below names it
        if np.isfinite(dc) and np.sign(dc) != np.sign(data_dc):
            out.append(f"the identified plant's DC gain {dc:.4g} has the opposite sign of the "
                       f"data's ({data_dc:.4g}, from the Markov estimate); check the order")
    if G.nstates:
        rad = float(np.max(np.abs(G.poles())))
        if not_asymptotically_stable(rad):
            out.append(f"the identified plant is unstable (largest pole modulus {rad:.4g} at "
                       f"dt = {G.dt} s, on or outside the unit circle within "
                       f"{UNIT_CIRCLE_MARGIN:g}); check the order, the setup and the "
                       "controller")
    if choice is not None and not any(s.admissible for s in choice.scores):
        out.append(choice.reason)
    return out

"""Option groups of :func:`~vvtlab.identification.identify` (small frozen dataclasses).

Every default that used to be a formula inside ``identify`` is a named field here,
so a user can see it, change it, and pass it to the stage functions
(:func:`~vvtlab.identification.estimate_markov`, :func:`~vvtlab.identification.open_loop`)
as well.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from vvtlab._validate import (
    check_bool,
    check_choice,
    check_integer,
    check_number,
    check_positive,
)

__all__ = ["CancelRule", "IdentifyOptions", "LoopOptions", "MarkovOptions", "OrderSelection",
           "PrbsOptions", "TrustOptions"]

#: Plant estimators for an event-sampled output (``MarkovOptions.event_estimator``).
EVENT_ESTIMATORS = ("auto", "fir", "output-error")
#: How an event-sampled output is used (``MarkovOptions.output_mode``).
OUTPUT_MODES = ("samples", "held")
#: Closed-loop-to-open-loop choices (``LoopOptions``).
APPROACHES = ("a", "b")
DISCRETIZATIONS = ("tustin", "zoh")
LOOP_METHODS = ("auto", "formula", "command")
#: Scores of the order selection (``OrderSelection.criterion``).
ORDER_CRITERIA = ("validation", "in-sample")


def _check_int(x: object, name: str, lo: int, *, none_ok: bool = True) -> None:
    if not (x is None and none_ok):
        check_integer(x, name, lo=lo)


@dataclass(frozen=True)
class PrbsOptions:
    """Options of the exact periodic PRBS estimator (:func:`markov_prbs`).

    Attributes
    ----------
    prbs_order : int or None
        PRBS order ``n`` of the excitation (period ``2^n - 1``; checked against the
        record); ``None``: detected from the input.  (Spelled as everywhere in vvtlab,
        ``markov_prbs(prbs_order=)``, ``MarkovEstimate.prbs_order``: ``order`` is
        :func:`identify`'s model order.)
    discard_periods : int or None
        Whole input periods dropped as transient; ``None``: only the measured
        start-up transient is skipped when the record holds at least two periods
        (:func:`~vvtlab.identification.markov_prbs`), else nothing (with a warning).
    output_offset : float or None
        Known output operating point; ``None``: removed by the inverse PRBS.
    band_coverage : float
        Coverage of the uncertainty band from the per-period (or per-segment)
        estimates, as a normal factor: ``2`` is the 95.4 % of ``± 2`` standard
        errors of a Gaussian.  With ``k`` estimates the standard error has
        ``k - 1`` degrees of freedom, so the band uses the Student-t quantile of
        that same probability (``ResponseBand.factor``; 4.5 for ``k = 3``, 2.5
        for ``k = 8``): a normal factor would cover far less for few periods.
    """

    prbs_order: int | None = None
    discard_periods: int | None = None
    output_offset: float | None = None
    band_coverage: float = 2.0

    def __post_init__(self) -> None:
        _check_int(self.prbs_order, "PrbsOptions.prbs_order", 2)
        _check_int(self.discard_periods, "discard_periods", 0)
        check_positive(self.band_coverage, "band_coverage")


#: Named defaults of the Markov-estimate lengths of the general estimator.
FIR_LENGTH_MIN = 100
FIR_LENGTH_PER_MARKOV = 5
N_MARKOV_MIN = 500
N_MARKOV_PER_Q = 3


@dataclass(frozen=True)
class MarkovOptions:
    """Lengths of the general-input Markov estimate (:func:`markov_general`, OKID / ARX).

    The stability step and prediction-error refinement that follow the COVER step
    of ``method="general"`` are :class:`GeneralOptions`.

    Attributes
    ----------
    arx_order : int or None
        ARX (observer) order for a fast output; ``None``: from the record length,
        :func:`default_arx_order` (``clip(round(N^(1/3)), 10, 40)``, at least
        ``2 order``).
    fir_length : int or None
        FIR length for a slow (event-sampled) output; ``None``: ``arx_order`` if
        given, else ``max(FIR_LENGTH_PER_MARKOV * q, FIR_LENGTH_MIN)`` = ``max(5 q, 100)``.
    n_markov : int or None
        Markov parameters estimated (and used for the COVER covariances);
        ``None``: ``max(N_MARKOV_PER_Q * q, N_MARKOV_MIN)`` = ``max(3 q, 500)``,
        at most ``N - 1``; for the PRBS estimator all ``m`` of the period.
    offset : bool
        Fit a constant output offset alongside.
    event_estimator : {"auto", "fir", "output-error"}
        The plant model of an event-sampled (or slow) output, controller setup
        (``"command"`` loop method) or open loop.  ``"fir"``: the COVER realization
        of the multi-rate FIR least-squares Markov parameters.  ``"output-error"``:
        that model refined on the simulation error of the output samples at their
        ticks (the plant driven by the recorded or reconstructed command; poles by
        Gauss-Newton, ``B``, ``D`` by least squares, :mod:`._pem`), which keeps
        lightly damped modes a finite FIR cuts off.  ``"auto"``: both, and the
        output-error model is kept when the record's own validation fit (closed
        loop through the controller) is better by more than
        :attr:`TrustOptions.keep_margin` points.
    output_mode : {"samples", "held"}
        How an event-based output is used.  ``"samples"`` (SPEC §3.2, Zhu's
        multirate estimator): each slow sample at its tick; checks the
        ``gcd(p, m)`` condition.  ``"held"``: the zero-order-held signal the
        controller sees at every tick, identified at the fast rate; no residue
        condition, and the model contains the sample-and-hold delay (about
        half an event period plus the tick offset, thesis Fig. 3-4).  In a
        closed loop the controller acts on the held signal, so ``"held"`` is
        the output the closed-loop-to-open-loop formulas are consistent with;
        ``"samples"`` yields a plant whose extra lag is only a few ms (see
        tests/test_identification_thesis.py).  With ``"samples"`` the
        controller setup uses the ``"command"`` loop method by default.
    feedthrough : bool
        ``False`` states that the identified map has no direct feedthrough
        (``M_0 = D = 0``): the estimated ``M_0`` (noise and round-off, e.g.
        ``-2e-5`` for an event-sampled loop that cannot respond within the
        tick) is set to zero before the realization, so the model is strictly
        proper, as LQG/OCC design (thesis eq. 3.13) needs.  ``True`` keeps the
        estimate.
    """

    arx_order: int | None = None
    fir_length: int | None = None
    n_markov: int | None = None
    offset: bool = True
    event_estimator: Literal["auto", "fir", "output-error"] = "auto"
    output_mode: Literal["samples", "held"] = "samples"
    feedthrough: bool = True

    def __post_init__(self) -> None:
        _check_int(self.arx_order, "arx_order", 1)
        _check_int(self.fir_length, "fir_length", 1)
        _check_int(self.n_markov, "n_markov", 2)
        check_bool(self.offset, "MarkovOptions.offset")
        check_choice(self.event_estimator, "MarkovOptions.event_estimator", EVENT_ESTIMATORS)
        check_choice(self.output_mode, "MarkovOptions.output_mode", OUTPUT_MODES)
        check_bool(self.feedthrough, "MarkovOptions.feedthrough")

    def arx_for(self, order: int | None, n_samples: int, n_inputs: int,
                n_outputs: int) -> int:
        """ARX order used for a fast output."""
        from vvtlab.identification._general import default_arx_order

        if self.arx_order is not None:
            return int(self.arx_order)
        return default_arx_order(n_samples, n_inputs, n_outputs, order)

    def fir_for(self, q: int) -> int:
        """FIR length used for a slow output (``arx_order`` when only that is given, as
        the ``identify(arx_order=...)`` keyword always meant)."""
        if self.fir_length is not None:
            return int(self.fir_length)
        if self.arx_order is not None:
            return int(self.arx_order)
        return max(FIR_LENGTH_PER_MARKOV * q, FIR_LENGTH_MIN)

    def n_markov_for(self, q: int, n_samples: int) -> int:
        """Number of Markov parameters estimated."""
        if self.n_markov is not None:
            return int(self.n_markov)
        return min(max(N_MARKOV_PER_Q * q, N_MARKOV_MIN), n_samples - 1)


@dataclass(frozen=True)
class CancelRule:
    """Near pole/zero cancellation after the closed-loop-to-open-loop step.

    Attributes
    ----------
    enabled : bool
        Cancel at all (SISO: :func:`cancel_pole_zero`; MIMO: minimal realization).
    tol : float
        Pole and zero both within ``tol`` rad/s of the origin cancel.
    rtol : float
        Elsewhere a pair cancels when ``|s_p - s_z| <= rtol |Re s_p|``.
    """

    enabled: bool = True
    tol: float = 0.05
    rtol: float = 0.1

    def __post_init__(self) -> None:
        check_bool(self.enabled, "cancel")
        check_positive(self.tol, "cancel_tol")
        check_positive(self.rtol, "cancel_rtol")


def _command_key(command: object) -> object:
    """What ``LoopOptions`` compares and hashes its ``command`` by: a channel name as it
    is, an array by its shape and a digest of its bytes (an ndarray is not hashable)."""
    if command is None or isinstance(command, str):
        return command
    arr = np.ascontiguousarray(command, dtype=float)
    return (arr.shape, hashlib.blake2b(arr.tobytes()).hexdigest())


@dataclass(frozen=True)
class LoopOptions:
    """Closed loop to open loop (:func:`identify` with a closed-loop ``setup``).

    Attributes
    ----------
    approach : {"a", "b"}
        §2.4.1: (a) solve for the plant in discrete time, then d2c; (b) d2c the
        closed-loop model, then solve in continuous time (the thesis's choice).
    cancel : bool or CancelRule
        Remove near-cancelling pole/zero pairs after the closed-loop-to-open-loop
        step (SISO: :func:`cancel_pole_zero`; MIMO: only uncontrollable/unobservable
        states, :func:`minimal_realization`).  ``True`` is ``CancelRule()`` (pole and
        zero both within ``tol`` = 0.05 rad/s of the origin, or
        ``|s_p - s_z| <= rtol |Re s_p|``, ``rtol`` = 0.1); another rule:
        ``cancel=CancelRule(tol=0.1)``; ``False`` keeps every pair.
    discretization : {"tustin", "zoh"}
        How a continuous controller is put on the ``dt`` grid.
    loop_method : {"auto", "formula", "command"}
        (``Identification.loop_method``; ``method`` is :func:`identify`'s estimator.)
        ``"formula"``: realize ``H`` and apply the setup formula (eq. 2.10-2.12).
        ``"command"`` (controller setup): the plant's Markov parameters from those of
        ``r -> y`` and ``r -> u`` (:func:`markov_ratio`), ``u`` the recorded command or
        ``K(r - y_held)`` with the held output the controller saw; consistent for an
        event-sampled output, where the formula mixes the sampled output with the held
        feedback (4 % DC error at 1000 rpm on the HIL loop).  ``"auto"``:
        ``"command"`` for the controller setup with an event-sampled output
        (``MarkovOptions.output_mode="samples"``) or a recorded ``command``, else
        ``"formula"``.
    command : str, array_like or None
        The recorded command ``u`` (controller setup): the name of a fast channel when
        the data is a record, else an array on the fast grid, shape ``(N,)`` or
        ``(N, m)``.  Checked against ``K(r - y)`` from the controller (a warning names a
        disagreement) and used by the ``"command"`` loop method instead of the reconstructed
        command.  Compared and hashed by its name or by a digest of the array's bytes;
        not in the ``repr``.

    Examples
    --------
    >>> from vvtlab.identification import CancelRule, LoopOptions
    >>> LoopOptions(approach="b", cancel=CancelRule(tol=0.1)).rule.tol
    0.1
    >>> LoopOptions(command="u") == LoopOptions(command="u")
    True
    """

    approach: Literal["a", "b"] = "a"
    cancel: bool | CancelRule = True
    discretization: Literal["tustin", "zoh"] = "tustin"
    loop_method: Literal["auto", "formula", "command"] = "auto"
    command: Any = field(default=None, compare=False, repr=False)
    _command_key: object = field(init=False, default=None, repr=False)

    def __post_init__(self) -> None:
        check_choice(self.approach, "LoopOptions.approach", APPROACHES)
        if not isinstance(self.cancel, CancelRule):
            check_bool(self.cancel, "LoopOptions.cancel")
        check_choice(self.discretization, "LoopOptions.discretization", DISCRETIZATIONS)
        check_choice(self.loop_method, "LoopOptions.loop_method", LOOP_METHODS)
        object.__setattr__(self, "_command_key", _command_key(self.command))

    @property
    def rule(self) -> CancelRule:
        """``cancel`` as a :class:`CancelRule` (``True`` -> ``CancelRule()``)."""
        return self.cancel if isinstance(self.cancel, CancelRule) else CancelRule(
            bool(self.cancel))


@dataclass(frozen=True)
class OrderSelection:
    """How ``order=None`` (or ``"auto"``) is chosen by :func:`identify`.

    Attributes
    ----------
    max_order : int
        Largest candidate order.
    tolerance : float
        Fit-% points.  Admissible orders give a stable plant whose DC sign is
        the data's; the chosen one is the singular-value-gap order when it is
        admissible and fits within ``tolerance`` of the best admissible fit,
        else the smallest admissible order that does: a state must buy more
        than ``tolerance`` points of fit (on a nonlinear bench, higher orders
        fit slow drift and noise by a point or so while their DC drifts).
        This is the tolerance of the in-sample score.
    criterion : {"validation", "in-sample"}
        ``"validation"`` (general-input estimator, output at every tick, not the
        ``"command"`` loop method): rolling-origin cross-validation.  The last
        ``holdout`` of the record is cut into ``folds`` blocks; each block is scored
        by the models fitted on every sample before it (their own OKID/ARX stage,
        unrefined COVER model, ``B``, ``D``, initial state and offset by least
        squares), simulated from the record's start, so no held-out output is used.
        The score is the mean fold fit; the chosen order is the smallest admissible
        one within one standard error of the best (the one-standard-error rule, the
        standard error that of its fold-by-fold difference to the best), and only it
        is then fitted and refined on the whole record.  When the Markov estimate
        grows (an unstable plant: one-step predictors) every candidate is instead
        fitted on the first ``1 - holdout`` alone, refined, and scored on the tail
        (``validation_tolerance``).  Elsewhere (PRBS periods, event samples) and
        with ``"in-sample"``: each candidate fitted on the whole record and scored
        on it.  The reason names which was used.
    holdout : float
        Trailing fraction of the record that is scored for ``"validation"``.  1/2:
        the first fold still fits on half the record (the ARX stage needs
        ``(l + 1)(m + p) <= N / 10``), and the scored half gives each fold enough
        samples for a fit.
    folds : int
        Blocks of the scored part (rolling origins), at least 2 (a standard error
        needs two).  4: blocks of ``N / 8`` samples, each long against the settling
        of the models it scores.
    validation_tolerance : float
        Unstable plants only (the single hold-out): fit-% points on the held-out
        tail within which the gap order (else the smallest admissible order) is
        taken.  0: held-out data do not reward over-fitting, so the best held-out
        fit decides.
    """

    max_order: int = 6
    tolerance: float = 2.0
    criterion: Literal["validation", "in-sample"] = "validation"
    holdout: float = 0.5
    folds: int = 4
    validation_tolerance: float = 0.0

    def __post_init__(self) -> None:
        _check_int(self.max_order, "max_order", 1, none_ok=False)
        check_number(self.tolerance, "OrderSelection.tolerance", lo=0,
                     what="a number of fit-% points")
        check_choice(self.criterion, "OrderSelection.criterion", ORDER_CRITERIA)
        check_number(self.holdout, "OrderSelection.holdout", lo=0.05, hi=0.5,
                     what="a fraction of the record in [0.05, 0.5]")
        _check_int(self.folds, "OrderSelection.folds", 2, none_ok=False)
        check_number(self.validation_tolerance, "OrderSelection.validation_tolerance", lo=0,
                     what="a number of fit-% points")


@dataclass(frozen=True)
class TrustOptions:
    """Evidence and trust verdict of :func:`identify` (``Identification.validation``,
    ``.band``, ``.trust``).

    Attributes
    ----------
    validate : bool
        Simulate the identified model on the record itself (in the experiment's loop)
        and judge it.  ``False`` skips the validation and the verdict's use of it.
    error_share : float
        The validation fails when the part of the output that the input explains in
        the residual (a least-squares FIR "model-error model" from the excitation to
        the residual, its expected noise pick-up ``L/K`` removed) exceeds this
        fraction of the output's variance.  0.05: an RMS closed-loop response error
        of about 22 % of the response, twice the 10 % ``|G|`` accuracy an
        identification for design aims at; below it the error model's own pick-up
        of noise that is not independent of the input (1 °CA quantization reaches
        2.5 % on correct HIL models at 1000 rpm) would flag correct models.  A
        model error the error model cannot represent (a mode longer than its FIR)
        is caught by the rival estimator instead (``trust`` reasons).  The same bound
        applies to the residual's nonlinear part (``RecordValidation.nonlinear_share``).
        A one-step prediction (a model of an unstable plant) is judged by its
        residual's independence of the input instead (see ``RecordValidation.passed``).
    band_width : float
        The band is "wide" when its half-width exceeds this fraction of ``|G|`` at
        the lowest band frequency (DC) or at the crossover.  0.5: ±50 % is ±6 dB,
        the usual gain margin; a controller designed on the model may then
        destabilise the loop.
    keep_margin : float
        Fit-% points by which a rival model (output-error fit, refinement) must
        beat the one it replaces on the record's validation; 2 points, the
        :class:`OrderSelection` tolerance (what slow drift and noise buy on a bench).
    """

    validate: bool = True
    error_share: float = 0.05
    band_width: float = 0.5
    keep_margin: float = 2.0

    def __post_init__(self) -> None:
        check_bool(self.validate, "TrustOptions.validate")
        check_number(self.error_share, "TrustOptions.error_share", lo=0,
                     what="a fraction of the output variance")
        check_positive(self.band_width, "TrustOptions.band_width")
        check_number(self.keep_margin, "TrustOptions.keep_margin", lo=0,
                     what="a number of fit-% points")


#: The option groups :func:`identify` takes (``options=``), in ``IdentifyOptions`` order.
GROUPS: tuple[type, ...] = (PrbsOptions, MarkovOptions, LoopOptions, OrderSelection,
                            TrustOptions)


@dataclass(frozen=True)
class IdentifyOptions:
    """The option groups one :func:`identify` run used, each filled in (defaults where
    not given), kept on the result as ``Identification.options``: ``identify(...,
    options=res.options)`` repeats the run.

    Attributes
    ----------
    prbs : PrbsOptions
    markov : MarkovOptions
    loop : LoopOptions or None
        ``None`` for ``setup="open-loop"``.
    general : GeneralOptions
    order_selection : OrderSelection
    trust : TrustOptions
    given : tuple of str
        Class names of the groups given explicitly (an ``IdentifyOptions`` passed on
        counts its groups that differ from their defaults): those the run did not use
        are named in ``Identification.notes``.  Not compared.
    """

    prbs: PrbsOptions = PrbsOptions()
    markov: MarkovOptions = MarkovOptions()
    loop: LoopOptions | None = None
    general: Any = None  # GeneralOptions (in _general), filled in by __post_init__
    order_selection: OrderSelection = OrderSelection()
    trust: TrustOptions = TrustOptions()
    given: tuple[str, ...] = field(default=(), compare=False)

    def __post_init__(self) -> None:
        from vvtlab.identification._general import GeneralOptions

        if self.general is None:
            object.__setattr__(self, "general", GeneralOptions())
        for name, cls in (("prbs", PrbsOptions), ("markov", MarkovOptions),
                          ("general", GeneralOptions), ("order_selection", OrderSelection),
                          ("trust", TrustOptions), ("loop", LoopOptions)):
            value = getattr(self, name)
            if not (isinstance(value, cls) or (name == "loop" and value is None)):
                raise TypeError(f"IdentifyOptions: {name}: expected a {cls.__name__}, got "
                                f"{type(value).__name__}")

    def groups(self) -> tuple[object, ...]:
        """The groups as a tuple (what ``options=`` takes)."""
        out = (self.prbs, self.markov, self.loop, self.general, self.order_selection,
               self.trust)
        return tuple(g for g in out if g is not None)


def option_groups(options: object, where: str = "identify") -> dict[type, object]:
    """``options`` (one group, a tuple/list of them, or an ``IdentifyOptions``) by class;
    a class given twice or anything else is a ``TypeError`` naming it."""
    from vvtlab.identification._general import GeneralOptions

    accepted = (*GROUPS, GeneralOptions)
    names = ", ".join(c.__name__ for c in (*accepted, IdentifyOptions))
    if isinstance(options, IdentifyOptions):
        return {type(g): g for g in options.groups()}
    items = list(options) if isinstance(options, (tuple, list)) else [options]
    out: dict[type, object] = {}
    for item in items:
        if isinstance(item, IdentifyOptions):
            raise TypeError(f"{where}: options: an IdentifyOptions is given alone, not "
                            "inside a tuple")
        if type(item) not in accepted:
            raise TypeError(f"{where}: options: expected an option object ({names}) or a "
                            f"tuple of them, got {type(item).__name__}")
        if type(item) in out:
            raise TypeError(f"{where}: options: {type(item).__name__} given twice")
        out[type(item)] = item
    return out

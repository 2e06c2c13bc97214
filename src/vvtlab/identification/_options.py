"""Option groups of :func:`~vvtlab.identification.identify` (small frozen dataclasses).

Every default that used to be a formula inside ``identify`` is a named field here,
so a user can see it, change it, and pass it to the stage functions
(:func:`~vvtlab.identification.estimate_markov`, :func:`~vvtlab.identification.open_loop`)
as well.
"""

from __future__ import annotations

from dataclasses import dataclass

from vvtlab._validate import check_bool, check_integer, check_number, check_positive

__all__ = ["CancelRule", "MarkovOptions", "OrderSelection", "PrbsOptions"]


def _check_int(x: object, name: str, lo: int, *, none_ok: bool = True) -> None:
    if not (x is None and none_ok):
        check_integer(x, name, lo=lo)


@dataclass(frozen=True)
class PrbsOptions:
    """Options of the exact periodic PRBS estimator (:func:`markov_prbs`).

    Attributes
    ----------
    discard_periods : int or None
        Input periods dropped as transient; ``None``: 1 when the record holds
        at least two periods, else 0 (with a warning).
    output_offset : float or None
        Known output operating point; ``None``: removed by the inverse PRBS.
    band_coverage : float
        Coverage factor of the uncertainty band from the per-period estimates:
        the band is the mean response ``± band_coverage`` standard errors
        (2 ≈ 95 % for Gaussian errors).
    """

    discard_periods: int | None = None
    output_offset: float | None = None
    band_coverage: float = 2.0

    def __post_init__(self) -> None:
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
    """

    arx_order: int | None = None
    fir_length: int | None = None
    n_markov: int | None = None
    offset: bool = True

    def __post_init__(self) -> None:
        _check_int(self.arx_order, "arx_order", 1)
        _check_int(self.fir_length, "fir_length", 1)
        _check_int(self.n_markov, "n_markov", 2)
        check_bool(self.offset, "MarkovOptions.offset")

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


@dataclass(frozen=True)
class OrderSelection:
    """How ``order=None`` (or ``"auto"``) is chosen (:func:`select_order`).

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
    """

    max_order: int = 6
    tolerance: float = 2.0

    def __post_init__(self) -> None:
        _check_int(self.max_order, "max_order", 1, none_ok=False)
        check_number(self.tolerance, "OrderSelection.tolerance", lo=0,
                     what="a number of fit-% points")

"""Named errors of :mod:`vvtlab.design`.

Every error subclasses :class:`DesignError`, itself a :class:`ValueError`, so
the CLI reports them as bad input (exit code 2) with their one-line message.
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "DesignError",
    "NotDetectableError",
    "NotStabilizableError",
    "OCCInactiveBoundWarning",
    "OCCInfeasibleError",
    "OCCNoAuthorityError",
    "OCCNotConvergedError",
    "RiccatiError",
]


class DesignError(ValueError):
    """Base class: a control design that cannot be returned as a good design."""


class NotStabilizableError(DesignError):
    """A mode that must be moved (unstable or marginal) is not reachable from the input."""


class NotDetectableError(DesignError):
    """A mode that must be observed (unstable or marginal) is invisible in the measurement."""


class RiccatiError(DesignError):
    """A Riccati equation has no stabilizing solution (or the solver failed)."""


class OCCInfeasibleError(DesignError):
    """The output-variance bounds cannot be met by any strictly proper controller.

    Attributes
    ----------
    history : OCCHistory or None
        The iterates up to the point where infeasibility was detected.
    lower_bound : ndarray or None
        A proven lower bound on each output variance (the Kalman-filter error
        variance ``diag(Cy X Cy^T)``) when the bound was rejected before iterating.
    """

    def __init__(self, message: str, *, history: Any = None, lower_bound: Any = None) -> None:
        super().__init__(message)
        self.history = history
        self.lower_bound = lower_bound


class OCCNotConvergedError(DesignError):
    """The OCC iteration did not settle within ``max_iter`` (and was not shown infeasible)."""

    def __init__(self, message: str, *, history: Any = None) -> None:
        super().__init__(message)
        self.history = history


class OCCNoAuthorityError(DesignError):
    """The plant's input does not reach its output in floating point (no control authority).

    Raised by :func:`~vvtlab.design.occ` before any solve when ``max|C| max|B|`` (largest
    entries), the factor every input-to-output term ``C A^k B`` carries, is below
    ``1 / MAX_MAGNITUDE`` = 1e-150: the design's products of two gains (``B R^-1 B^T``,
    ``C^T Q C``) fall below float's normal range and the "optimal" controller is zero.

    Attributes
    ----------
    gain_scale : float
        ``max|C| max|B|`` of the plant.
    """

    def __init__(self, message: str, *, gain_scale: float) -> None:
        super().__init__(message)
        self.gain_scale = gain_scale


class OCCInactiveBoundWarning(RuntimeWarning):
    """No output-variance bound binds: the loop meets every ``ybar`` with (numerically) no
    control, so the minimum-effort OCC controller is (nearly) zero
    (``OCCDesign.bounds_inactive``, ``OCCDesign.active`` all False)."""

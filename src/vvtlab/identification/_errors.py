"""Named errors of :mod:`vvtlab.identification` (refusals of records that cannot identify).

Every error subclasses :class:`IdentificationError`, itself a :class:`ValueError`, so
the CLI reports them as bad input (exit code 2) with their one-line message.
"""

from __future__ import annotations

__all__ = ["ExcitationError", "IdentificationError", "OutputTimesError", "RecordTooShortError"]


class IdentificationError(ValueError):
    """Base class: a record from which no model can be identified as asked."""


class ExcitationError(IdentificationError):
    """The excitation is zero (constant) or rank-deficient (inputs collinear)."""


class RecordTooShortError(IdentificationError):
    """The record is shorter than the requested ``q`` (and order) need; the message
    names the minimum."""


class OutputTimesError(IdentificationError):
    """Output sample times outside the input record."""

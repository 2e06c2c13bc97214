"""HIL reference plant of the thesis (eq. 3.25)."""

from __future__ import annotations

import control
from numpy.typing import ArrayLike

from vvtlab.plants._linear import LinearPlant

__all__ = ["HIL_REFERENCE_TF", "HILPlant", "hil_reference_model"]

#: Numerator and denominator of (3.25), G(s) = -0.01348 (s - 2000) / (s + 26.96).
HIL_REFERENCE_TF: tuple[tuple[float, float], tuple[float, float]] = (
    (-0.01348, -0.01348 * -2000.0), (1.0, 26.96))


def hil_reference_model() -> control.TransferFunction:
    """The HIL reference model (3.25) as a continuous transfer function.

    Returns
    -------
    control.TransferFunction
        ``G(s) = -0.01348 (s - 2000) / (s + 26.96)``, command -> cam phase.
        DC gain ``0.01348 * 2000 / 26.96 = 1`` exactly; a right-half-plane
        zero at ``s = 2000`` rad/s (non-minimum phase, direct feedthrough
        ``-0.01348``).

    References
    ----------
    Z. Ren, thesis, §3.4, eq. (3.25); the model is from the thesis's ref. [52].

    Examples
    --------
    >>> round(float(hil_reference_model().dcgain()), 12)
    1.0
    """
    num, den = HIL_REFERENCE_TF
    return control.tf(list(num), list(den))


class HILPlant(LinearPlant):
    """The HIL simulator's plant (3.25) as a :class:`~vvtlab.plants.Plant`.

    The thesis's dSPACE HIL generated four cam pulses per engine cycle and
    was identified in closed loop with a proportional controller ``K = 0.5``
    at 1000/1500/2000 rpm (eq. 3.26).  The event sampling is the
    simulator's (``vvtlab.simulate(..., events_per_cycle=4)``); the plant is
    the linear model integrated exactly.

    Parameters
    ----------
    input_limits : (low, high), optional
        Command saturation; the thesis states none for the HIL (default: none).

    Notes
    -----
    ``G(s) = -0.01348 (s - 2000) / (s + 26.96)`` (3.25); calibrated against
    nothing but the printed equation: DC gain 1, pole at -26.96 rad/s
    (4.29 Hz), zero at +2000 rad/s.
    """

    def __init__(self, *, input_limits: tuple[ArrayLike, ArrayLike] | None = None) -> None:
        super().__init__(hil_reference_model(), input_limits=input_limits, name="hil")


def _make_hil(*, rpm: float | None = None,
              input_limits: tuple[ArrayLike, ArrayLike] | None = None) -> HILPlant:
    """Registry factory: ``rpm`` is accepted and ignored (the model (3.25) does
    not depend on speed; speed enters through the cam-event sampling)."""
    del rpm
    return HILPlant(input_limits=input_limits)

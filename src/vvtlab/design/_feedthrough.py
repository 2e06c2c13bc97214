"""Drop a negligible direct feedthrough before a design that needs a strictly proper plant."""

from __future__ import annotations

import control
import numpy as np

from vvtlab._validate import check_number

__all__ = ["drop_feedthrough"]


def drop_feedthrough(plant: control.StateSpace, *,
                     rtol: float | None = None) -> control.StateSpace:
    """The plant ``(A, B, C, 0)``: its direct feedthrough ``D`` set to zero.

    OCC's plant (3.13) is strictly proper.  An identified model carries a
    small ``D`` when the estimated first Markov parameter ``M_0`` is noise
    (the thesis's loops lump at least one tick of delay, so the true ``M_0``
    is 0).  With ``rtol`` the drop is refused when ``max |D|`` exceeds
    ``rtol`` times the largest DC gain magnitude, i.e. when ``D`` is a real
    feedthrough rather than noise; without it ``D`` is always dropped (the
    caller has decided, e.g. ``vvtlab design occ --drop-feedthrough``).

    Parameters
    ----------
    plant : control.StateSpace
        Continuous or discrete; its time base is kept.
    rtol : float, optional
        Largest ``max |D| / max |dcgain|`` that is dropped (positive), or None.

    Returns
    -------
    control.StateSpace
        ``plant`` itself when ``D`` is already zero, else a new system.

    Raises
    ------
    ValueError
        When ``rtol`` is given and ``D`` is larger than it allows.

    Examples
    --------
    >>> import control
    >>> g = control.ss([[-1.0]], [[1.0]], [[1.0]], [[1e-6]])
    >>> drop_feedthrough(g, rtol=1e-3).D
    array([[0.]])
    >>> g = control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.5]])
    >>> drop_feedthrough(g, rtol=1e-3)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: drop_feedthrough: max |D| = 0.5 is above rtol = 0.001 times the DC gain 1.5; ...
    """
    if not isinstance(plant, control.StateSpace):
        raise TypeError(f"drop_feedthrough: plant must be a control.StateSpace, got "
                        f"{type(plant).__name__}")
    d = np.asarray(plant.D, dtype=float)
    if not np.any(d != 0.0):
        return plant
    if rtol is not None:
        rtol = check_number(rtol, "drop_feedthrough: rtol", lo=0.0, lo_open=True,
                            what="a positive number")
        dc = float(np.max(np.abs(np.asarray(control.dcgain(plant), dtype=float))))
        big = float(np.max(np.abs(d)))
        if big > rtol * max(dc, 1e-12):
            raise ValueError(f"drop_feedthrough: max |D| = {big:.3g} is above rtol = {rtol:g} "
                             f"times the DC gain {dc:.3g}; the plant has a real feedthrough "
                             "(identify with a delay or another order)")
    return control.ss(plant.A, plant.B, plant.C, np.zeros_like(d), plant.dt)

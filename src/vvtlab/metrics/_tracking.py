"""Tracking error at the end of each engine cycle (thesis Tables 4-2, 4-3)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vvtlab._validate import check_integer
from vvtlab.metrics._common import as_series, as_time, positive

__all__ = ["CycleErrors", "cycle_errors"]


@dataclass(frozen=True)
class CycleErrors:
    """Output-minus-reference at the end of engine cycles after a transition starts.

    Attributes
    ----------
    start : float
        Start of the transition, s.
    rpm : float
        Engine speed used for the cycle length ``120 / rpm`` s.
    times : ndarray, shape (n_cycles,)
        Ends of cycles 1..n, s.
    errors : ndarray, shape (n_cycles,)
        ``y - r`` there, °CA (positive: the phase has not yet retarded as
        far as the reference on a retarding transition).
    mean_abs, max_abs : float
        Mean and largest ``|error|`` over the cycles.
    """

    start: float
    rpm: float
    times: NDArray[np.float64]
    errors: NDArray[np.float64]
    mean_abs: float
    max_abs: float


def cycle_errors(t: Any, y: Any, r: Any, *, rpm: float, start: float | None = None,
                 n_cycles: int = 4) -> CycleErrors:
    """Tracking error ``y - r`` at the end of each engine cycle.

    Parameters
    ----------
    t : array (N,)
        Time, s.
    y : array (N,)
        Cam phase, °CA (Table 4-2 uses the simulated phase itself).
    r : array (N,)
        Reference, °CA.
    rpm : float
        Engine speed; a cycle lasts ``120 / rpm`` s.
    start : float, optional
        Time the transition starts, s; default the first tick at which ``r``
        changes, minus one tick (the reference leaves its level between the
        two ticks; :func:`vvtlab.signals.si_hcci_transition` starts its ramp
        at ``start`` exactly).
    n_cycles : int
        Number of cycles (4 in the thesis's tables).

    Returns
    -------
    CycleErrors

    Raises
    ------
    ValueError
        Bad lengths, a cycle end beyond the data, or no transition to find.

    Notes
    -----
    Definition (SPEC §7, Tables 4-2/4-3: "output comparison at end of each
    cycle"): ``e_i = y(t_i) - r(t_i)``, ``t_i = start + i 120 / rpm``,
    ``i = 1..n_cycles``, with ``y`` and ``r`` linearly interpolated when
    ``t_i`` falls between samples.  The sign follows the thesis's table: a
    lagging phase on a retarding (negative) ramp gives positive errors.
    """
    func = "cycle_errors"
    tt = as_time(t, func)
    yy = as_series(y, "y", func, tt.size)
    rr = as_series(r, "r", func, tt.size)
    rpm = positive(rpm, "rpm", func)
    n_cycles = check_integer(n_cycles, f"{func}: n_cycles", lo=1)
    if start is None:
        tol = 1e-9 * (1.0 + float(np.max(np.abs(rr))))
        ch = np.nonzero(np.abs(np.diff(rr)) > tol)[0]
        if ch.size == 0:
            raise ValueError(f"{func}: r never changes; give start")
        start = float(tt[ch[0]])
    start = float(start)
    times = np.asarray(start + 120.0 / rpm * np.arange(1, int(n_cycles) + 1), dtype=float)
    if times[-1] > tt[-1] + 1e-9 or start < tt[0] - 1e-9:
        raise ValueError(f"{func}: the data ({tt[0]}..{tt[-1]} s) do not cover "
                         f"{n_cycles} cycles after start={start} s (need up to {times[-1]} s)")
    err = np.interp(times, tt, yy) - np.interp(times, tt, rr)
    return CycleErrors(start=start, rpm=rpm, times=times, errors=err,
                       mean_abs=float(np.mean(np.abs(err))),
                       max_abs=float(np.max(np.abs(err))))

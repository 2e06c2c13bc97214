"""Step-response metrics per reference transition (SPEC §7, thesis Table 3-4)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from vvtlab.metrics._common import as_series, as_time, positive

__all__ = ["StepMetrics", "StepReport", "StepSummary", "step_metrics",
           "step_response_metrics"]

FinalMode = Literal["response", "reference"]
_FINAL_MODES = ("response", "reference")


@dataclass(frozen=True)
class StepMetrics:
    """Metrics of one step (or one reference transition).

    Attributes
    ----------
    t_start, t_end : float
        Start of the transition and end of the window analysed, s.
    initial : float
        Response at the start, °CA.
    final : float
        Final value the metrics refer to, °CA (see ``final`` of
        :func:`step_response_metrics`).
    target : float
        Reference level after the transition (NaN if no reference given).
    step : float
        ``final - initial``, °CA.
    direction : str
        ``"advance"`` (step > 0) or ``"retard"`` (step < 0); ``"none"`` if 0.
    overshoot : float
        Largest excursion beyond ``final`` in the direction of the step, °CA
        (0 if none).
    overshoot_percent : float
        ``100 * overshoot / |step|``.
    peak, peak_time : float
        Extreme value in the step direction (°CA) and its time after
        ``t_start`` (s).
    rise_time : float
        10-90 % rise time, s: from the first sample at or beyond
        ``initial + 0.1 step`` to the first sample at or beyond
        ``initial + 0.9 step`` (NaN if not reached).
    settling_time : float
        Time after ``t_start`` from which the response stays within
        ``±band`` of ``final``, s (NaN if it never does in the window).
    band : float
        Settling band, °CA.
    steady_oscillation : float
        Peak-to-peak of the response over the final window, °CA.
    effort_rms : float
        RMS of ``u - u_final`` over the window (NaN without ``u``).
    peak_command : float
        ``max |u|`` over the window (NaN without ``u``).
    u_final : float
        Final command (same definition of "final" as for the response).
    """

    t_start: float
    t_end: float
    initial: float
    final: float
    target: float
    step: float
    direction: str
    overshoot: float
    overshoot_percent: float
    peak: float
    peak_time: float
    rise_time: float
    settling_time: float
    band: float
    steady_oscillation: float
    effort_rms: float
    peak_command: float
    u_final: float


def _final_value(t: NDArray[np.float64], x: NDArray[np.float64], window: float) -> float:
    if window <= 0:
        return float(x[-1])
    sel = t >= t[-1] - window + 1e-12 * max(1.0, abs(t[-1]))
    return float(np.mean(x[sel]))


def step_response_metrics(t: Any, y: Any, *, u: Any = None, initial: float | None = None,
                          final: float | None = None, target: float | None = None,
                          band: float = 1.0, final_window: float = 0.25,
                          rise_limits: tuple[float, float] = (0.1, 0.9)) -> StepMetrics:
    """Metrics of one step response ``y(t)`` starting at ``t[0]``.

    Parameters
    ----------
    t : array (N,)
        Time, s, strictly increasing; the step happens at ``t[0]``.
    y : array (N,)
        Response, °CA.
    u : array (N,), optional
        Command over the same window, for the control-effort figures.
    initial : float, optional
        Value before the step; default ``y[0]``.
    final : float, optional
        Final value; default the mean of ``y`` over the last
        ``final_window`` seconds (the last sample if ``final_window`` is 0,
        as ``control.step_info`` does).
    target : float, optional
        Reference level, reported only.
    band : float
        Settling band ±``band`` around ``final``, °CA (thesis Table 3-4:
        "5 % (within 1 degree)", i.e. 1 °CA on its 20° steps).
    final_window : float
        Length of the averaging window for ``final``, ``u_final`` and the
        steady oscillation, s.
    rise_limits : (float, float)
        Fractions of the step for the rise time (10 %, 90 %).

    Returns
    -------
    StepMetrics

    Raises
    ------
    ValueError
        Mismatched lengths, non-finite data, bad ``band``/``final_window``.

    Notes
    -----
    Definitions (SPEC §7): with ``s = sign(final - initial)``,
    overshoot ``= max(0, max_k s (y_k - final))`` °CA; rise time from
    the first sample with ``s (y_k - initial - 0.1 Δ) >= 0`` to the first
    with ``s (y_k - initial - 0.9 Δ) >= 0``, ``Δ = final - initial``
    (samples, no interpolation, as ``control.step_info``); settling time
    ``t_j - t_0`` with ``j`` one past the last sample where
    ``|y_k - final| > band``; control effort ``sqrt(mean((u - u_final)^2))``
    and ``max |u|``.  With ``initial = 0``, ``final_window = 0`` and
    ``band = 0.02 |final|`` these equal ``control.step_info``'s RiseTime,
    SettlingTime and Overshoot (in %).

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(0, 5, 0.005)
    >>> m = step_response_metrics(t, 20 * (1 - np.exp(-t / 0.3)), final=20.0)
    >>> round(m.rise_time, 2), m.overshoot
    (0.66, 0.0)
    """
    func = "step_response_metrics"
    tt = as_time(t, func)
    yy = as_series(y, "y", func, tt.size)
    band = positive(band, "band", func)
    final_window = positive(final_window, "final_window", func, allow_zero=True)
    lo_f, hi_f = (float(v) for v in rise_limits)
    if not 0 <= lo_f < hi_f <= 1:
        raise ValueError(f"{func}: rise_limits must satisfy 0 <= low < high <= 1, "
                         f"got {rise_limits!r}")
    y0 = float(yy[0]) if initial is None else float(initial)
    yf = _final_value(tt, yy, final_window) if final is None else float(final)
    delta = yf - y0
    s = float(np.sign(delta))
    rel = tt - tt[0]
    if s != 0:
        dev = s * (yy - yf)
        overshoot = max(0.0, float(np.max(dev)))
        ipk = int(np.argmax(s * yy))
        lo_hits = np.nonzero(s * (yy - (y0 + lo_f * delta)) >= 0)[0]
        hi_hits = np.nonzero(s * (yy - (y0 + hi_f * delta)) >= 0)[0]
        rise = (float(tt[hi_hits[0]] - tt[lo_hits[0]]) if lo_hits.size and hi_hits.size
                else float("nan"))
        pct = 100.0 * overshoot / abs(delta)
    else:
        overshoot, pct, rise = 0.0, 0.0, float("nan")
        ipk = int(np.argmax(np.abs(yy - yf)))
    outside = np.nonzero(np.abs(yy - yf) > band)[0]
    j = 0 if outside.size == 0 else int(outside[-1]) + 1
    settling = float(rel[j]) if j < tt.size else float("nan")
    win = tt >= tt[-1] - final_window + 1e-12 * max(1.0, abs(tt[-1]))
    osc = float(np.ptp(yy[win])) if final_window > 0 else 0.0
    if u is not None:
        uu = as_series(u, "u", func, tt.size)
        uf = _final_value(tt, uu, final_window)
        effort = float(np.sqrt(np.mean((uu - uf) ** 2)))
        upk = float(np.max(np.abs(uu)))
    else:
        uf = effort = upk = float("nan")
    return StepMetrics(
        t_start=float(tt[0]), t_end=float(tt[-1]), initial=y0, final=yf,
        target=float("nan") if target is None else float(target), step=delta,
        direction="advance" if s > 0 else ("retard" if s < 0 else "none"),
        overshoot=overshoot, overshoot_percent=pct, peak=float(yy[ipk]),
        peak_time=float(rel[ipk]), rise_time=rise, settling_time=settling, band=band,
        steady_oscillation=osc, effort_rms=effort, peak_command=upk, u_final=uf)


@dataclass(frozen=True)
class StepSummary:
    """Means over the steps of one direction (as Table 3-4 / 3-6 report them).

    NaN entries (a step that never settled, say) are left out of each mean;
    ``n_unsettled`` counts the steps without a settling time.
    """

    direction: str
    count: int
    overshoot: float
    rise_time: float
    settling_time: float
    steady_oscillation: float
    effort_rms: float
    peak_command: float
    n_unsettled: int


@dataclass(frozen=True)
class StepReport:
    """Step metrics of every transition of a reference, and per-direction means."""

    steps: tuple[StepMetrics, ...]
    advance: StepSummary
    retard: StepSummary


def _summary(direction: str, steps: list[StepMetrics]) -> StepSummary:
    def mean(name: str) -> float:
        v = np.array([getattr(s, name) for s in steps], dtype=float)
        v = v[np.isfinite(v)]
        return float(np.mean(v)) if v.size else float("nan")

    return StepSummary(direction=direction, count=len(steps), overshoot=mean("overshoot"),
                       rise_time=mean("rise_time"), settling_time=mean("settling_time"),
                       steady_oscillation=mean("steady_oscillation"),
                       effort_rms=mean("effort_rms"), peak_command=mean("peak_command"),
                       n_unsettled=sum(1 for s in steps if not np.isfinite(s.settling_time)))


def transition_indices(r: NDArray[np.float64], *, tol: float | None = None
                       ) -> list[tuple[int, int]]:
    """``(first, last)`` tick indices of each transition of ``r``.

    A transition is a run of consecutive ticks at which ``r`` changes (a step
    is one tick, a ramp such as the SI-HCCI transition is several).
    """
    if tol is None:
        tol = 1e-9 * (1.0 + float(np.max(np.abs(r)))) if r.size else 0.0
    ch = np.nonzero(np.abs(np.diff(r)) > tol)[0] + 1
    groups: list[tuple[int, int]] = []
    for k in ch.tolist():
        if groups and k == groups[-1][1] + 1:
            groups[-1] = (groups[-1][0], k)
        else:
            groups.append((k, k))
    return groups


def step_metrics(t: Any, y: Any, r: Any, *, u: Any = None, band: float = 1.0,
                 final: FinalMode = "response", final_window: float = 0.25,
                 skip_first: bool = False) -> StepReport:
    """Step metrics for every transition of the reference ``r``.

    Parameters
    ----------
    t : array (N,)
        Time, s.
    y : array (N,)
        Cam phase, °CA (the measured or the true phase: the caller chooses).
    r : array (N,)
        Reference, °CA; each run of consecutive changes is one transition.
    u : array (N,), optional
        Command, for the control-effort figures.
    band : float
        Settling band, °CA (default 1, thesis Table 3-4).
    final : {"response", "reference"}
        Final value of each transition: the mean response over the last
        ``final_window`` s before the next transition (default), or the
        reference level after the transition.
    final_window : float
        Averaging window, s.
    skip_first : bool
        Leave out the first transition (e.g. the move from the rest position
        to the first level).

    Returns
    -------
    StepReport
        ``steps`` in time order; ``advance`` / ``retard`` means.

    Raises
    ------
    ValueError
        Mismatched lengths, bad options, or a reference without transitions.

    Notes
    -----
    Each transition's window runs from its first changing tick ``k0`` to the
    tick before the next transition (or the end).  ``initial`` is the
    response at ``k0 - 1`` (just before the reference moves), rise and
    overshoot refer to ``final`` as in :func:`step_response_metrics`, and
    times count from ``t[k0]``.
    """
    func = "step_metrics"
    tt = as_time(t, func)
    yy = as_series(y, "y", func, tt.size)
    rr = as_series(r, "r", func, tt.size)
    uu = None if u is None else as_series(u, "u", func, tt.size)
    if final not in _FINAL_MODES:
        raise ValueError(f"{func}: final must be one of {_FINAL_MODES}, got {final!r}")
    groups = transition_indices(rr)
    if skip_first:
        groups = groups[1:]
    if not groups:
        raise ValueError(f"{func}: r has no transitions to analyse")
    starts = [g[0] for g in transition_indices(rr)]
    out: list[StepMetrics] = []
    for k0, k1 in groups:
        nxt = [s for s in starts if s > k1]
        end = nxt[0] if nxt else tt.size
        if end - k0 < 2:
            continue
        sl = slice(k0, end)
        target = float(rr[k1])
        out.append(step_response_metrics(
            tt[sl], yy[sl], u=None if uu is None else uu[sl],
            initial=float(yy[k0 - 1]) if k0 > 0 else float(yy[0]),
            final=target if final == "reference" else None, target=target, band=band,
            final_window=final_window))
    return StepReport(steps=tuple(out),
                      advance=_summary("advance", [s for s in out if s.direction == "advance"]),
                      retard=_summary("retard", [s for s in out if s.direction == "retard"]))

"""Step-response metrics per reference transition (thesis §3.6.3, Table 3-4)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from vvtlab._validate import check_choice
from vvtlab.metrics._common import as_series, as_time, positive

__all__ = ["StepMetrics", "StepReport", "StepSummary", "step_metrics",
           "step_response_metrics"]

FinalMode = Literal["reference", "response"]
_FINAL_MODES = ("reference", "response")


@dataclass(frozen=True)
class StepMetrics:
    """Metrics of one step (or one reference transition).

    ``None`` marks something that did not happen (the response never reached
    90 % of the step, never settled) or could not be measured (no reference,
    no command recorded); it is never replaced by a number.

    Attributes
    ----------
    t_start, t_end : float
        Start of the transition and end of the window analysed, s.
    initial : float
        Response just before the step, °CA.
    target : float or None
        Reference level after the transition, °CA.
    final : float
        Where the response ended: its mean over the last ``final_window``
        s of the window, °CA.
    final_error : float or None
        ``final - target``, °CA: the distance of the final response from
        the reference, signed as ``y - r`` (None without a reference).
    level : float
        Level the step metrics refer to, °CA: ``target`` by default,
        ``final`` when asked (``final="response"``) or without a reference.
    step : float
        Size of the step, °CA: with a reference (:func:`step_metrics`, the
        default ``final="reference"``) the reference's change, ``target``
        minus the reference just before the transition (a -20 <-> 0 °CA square
        wave is a 20 °CA step both ways, whatever the quantized response
        started from); else ``level - initial``.
    direction : str
        ``"advance"`` (step > 0) or ``"retard"`` (step < 0); ``"none"`` if 0.
    overshoot : float
        Largest excursion beyond ``level`` in the direction of the step, °CA
        (0 if none).
    overshoot_percent : float
        ``100 * overshoot / |step|``.
    peak, peak_time : float
        Extreme value in the step direction (°CA) and its time after
        ``t_start`` (s).
    rise_time : float or None
        10-90 % rise time, s, between the interpolated crossings of
        ``start + 0.1 step`` and ``start + 0.9 step`` (None if 90 % is
        never reached), ``start`` being where the step starts: the reference
        before the transition when ``step`` is the reference's change, else
        ``initial``.
    settled : bool
        The response enters the ``±band`` band around ``level`` and stays in
        it until the end of the window, over at least the final window.
    settling_time : float or None
        Time after ``t_start`` from which the response stays within the band,
        s; None if it has not settled.
    band : float
        Settling band, °CA.
    steady_oscillation : float
        Peak-to-peak of the response over the final window, °CA.
    effort_rms : float or None
        RMS of ``u - u_final`` over the window (None without ``u``).
    peak_command : float or None
        ``max |u|`` over the window.
    u_final : float or None
        Mean command over the final window.
    command_ptp, command_rms : float or None
        Command chatter: peak-to-peak of ``u`` and RMS of ``u - u_final``
        over the final window (the last ``final_window`` s of the step), in
        the command's unit (V on the hydraulic benches).
    """

    t_start: float
    t_end: float
    initial: float
    target: float | None
    final: float
    final_error: float | None
    level: float
    step: float
    direction: str
    overshoot: float
    overshoot_percent: float
    peak: float
    peak_time: float
    rise_time: float | None
    settled: bool
    settling_time: float | None
    band: float
    steady_oscillation: float
    effort_rms: float | None
    peak_command: float | None
    u_final: float | None
    command_ptp: float | None
    command_rms: float | None


def _final_window(t: NDArray[np.float64], window: float) -> NDArray[np.bool_]:
    if window <= 0:
        sel = np.zeros(t.size, dtype=bool)
        sel[-1] = True
        return sel
    return np.asarray(t >= t[-1] - window + 1e-12 * max(1.0, abs(t[-1])))


def _crossing(t: NDArray[np.float64], y: NDArray[np.float64], s: float, level: float,
              start: int, interpolate: bool) -> tuple[float, int] | None:
    """Time and index of the first sample at or beyond ``level`` (direction ``s``) from
    ``start`` on, the time linearly interpolated from the sample before it."""
    hits = np.nonzero(s * (y[start:] - level) >= 0)[0]
    if not hits.size:
        return None
    k = start + int(hits[0])
    if not interpolate or k == 0 or y[k] == y[k - 1]:
        return float(t[k]), k
    frac = (level - y[k - 1]) / (y[k] - y[k - 1])
    return float(t[k - 1] + min(max(frac, 0.0), 1.0) * (t[k] - t[k - 1])), k


def _rise(t: NDArray[np.float64], y: NDArray[np.float64], y0: float, delta: float,
          limits: tuple[float, float], interpolate: bool) -> float | None:
    s = float(np.sign(delta))
    lo = _crossing(t, y, s, y0 + limits[0] * delta, 0, interpolate)
    if lo is None:
        return None
    hi = _crossing(t, y, s, y0 + limits[1] * delta, lo[1], interpolate)
    return None if hi is None else max(0.0, hi[0] - lo[0])


def _command(tt: NDArray[np.float64], uu: NDArray[np.float64] | None,
             win: NDArray[np.bool_]) -> dict[str, float | None]:
    if uu is None:
        return dict.fromkeys(("effort_rms", "peak_command", "u_final", "command_ptp",
                              "command_rms"))
    uf = float(np.mean(uu[win]))
    return {"effort_rms": float(np.sqrt(np.mean((uu - uf) ** 2))),
            "peak_command": float(np.max(np.abs(uu))), "u_final": uf,
            "command_ptp": float(np.ptp(uu[win])),
            "command_rms": float(np.sqrt(np.mean((uu[win] - uf) ** 2)))}


def _metrics(tt: NDArray[np.float64], yy: NDArray[np.float64], uu: NDArray[np.float64] | None,
             *, y0: float, target: float | None, final: float | None, use_target: bool,
             band: float, final_window: float, rise_limits: tuple[float, float],
             interpolate: bool, origin: float | None = None) -> StepMetrics:
    """``origin``: the reference before the transition; with ``use_target`` the step
    runs from it to ``target`` (else from the response ``y0`` to the level)."""
    win = _final_window(tt, final_window)
    yf = float(np.mean(yy[win])) if final is None else float(final)
    level = target if (use_target and target is not None) else yf
    base = origin if (use_target and target is not None and origin is not None) else y0
    delta = level - base
    s = float(np.sign(delta))
    rel = tt - tt[0]
    if s != 0:
        overshoot = max(0.0, float(np.max(s * (yy - level))))
        ipk = int(np.argmax(s * yy))
        rise = _rise(tt, yy, base, delta, rise_limits, interpolate)
        pct = 100.0 * overshoot / abs(delta)
    else:
        overshoot, pct, rise = 0.0, 0.0, None
        ipk = int(np.argmax(np.abs(yy - level)))
    outside = np.nonzero(np.abs(yy - level) > band)[0]
    j = 0 if outside.size == 0 else int(outside[-1]) + 1
    # settled: inside the band from t_j to the end, and over the whole final window
    settled = j < tt.size and bool(win[j:].sum() == win.sum())
    return StepMetrics(
        t_start=float(tt[0]), t_end=float(tt[-1]), initial=y0, target=target, final=yf,
        final_error=None if target is None else yf - target, level=level, step=delta,
        direction="advance" if s > 0 else ("retard" if s < 0 else "none"),
        overshoot=overshoot, overshoot_percent=pct, peak=float(yy[ipk]),
        peak_time=float(rel[ipk]), rise_time=rise, settled=settled,
        settling_time=float(rel[j]) if settled else None, band=band,
        steady_oscillation=float(np.ptp(yy[win])), **_command(tt, uu, win))


def _options(func: str, band: float, final_window: float, rise_limits: tuple[float, float]
             ) -> tuple[float, float, tuple[float, float]]:
    band = positive(band, "band", func)
    final_window = positive(final_window, "final_window", func, allow_zero=True)
    lo_f, hi_f = (float(v) for v in rise_limits)
    if not 0 <= lo_f < hi_f <= 1:
        raise ValueError(f"{func}: rise_limits must satisfy 0 <= low < high <= 1, "
                         f"got {rise_limits!r}")
    return band, final_window, (lo_f, hi_f)


def step_response_metrics(t: Any, y: Any, *, u: Any = None, initial: float | None = None,
                          target: float | None = None, final: float | None = None,
                          band: float = 1.0, final_window: float = 0.25,
                          rise_limits: tuple[float, float] = (0.1, 0.9),
                          interpolate: bool = True) -> StepMetrics:
    """Metrics of one step response ``y(t)`` starting at ``t[0]``.

    Parameters
    ----------
    t : array (N,)
        Time, s, strictly increasing; the step happens at ``t[0]``.
    y : array (N,)
        Response, °CA.
    u : array (N,), optional
        Command over the same window, for the control-effort and chatter
        figures.
    initial : float, optional
        Value before the step; default ``y[0]``.
    target : float, optional
        Reference level after the step, °CA.  When given, overshoot, rise and
        settling refer to it; without it they refer to ``final`` (as
        ``control.step_info``, which has no reference).
    final : float, optional
        Final value of the response; default its mean over the last
        ``final_window`` seconds (the last sample if ``final_window`` is 0).
    band : float
        Settling band ±``band`` around the level, °CA (thesis Table 3-4:
        "5 % (within 1 degree)", i.e. 1 °CA on its 20° steps).
    final_window : float
        Length of the final window, s: ``final``, ``u_final``, the steady
        oscillation and the command chatter are taken over it, and a settled
        response is inside the band over all of it.
    rise_limits : (float, float)
        Fractions of the step for the rise time (10 %, 90 %).
    interpolate : bool
        Interpolate the rise-time crossings linearly between samples
        (default); False takes the first sample at or beyond each level, as
        ``control.step_info`` does.

    Returns
    -------
    StepMetrics

    Raises
    ------
    ValueError
        Mismatched lengths, non-finite data, bad ``band``/``final_window``.

    Notes
    -----
    Definitions (thesis Table 3-4, §3.6.3): with ``L`` the level (``target``
    or ``final``), ``Δ = L - initial`` and ``s = sign(Δ)``: overshoot
    ``= max(0, max_k s (y_k - L))`` °CA; rise time from the crossing of
    ``initial + 0.1 Δ`` to the next crossing of ``initial + 0.9 Δ``, each
    interpolated between the two samples around it, so it is 0 only when the
    response is already past 90 % at ``t[0]``; settling time ``t_j - t_0``
    with ``j`` one past the last sample where ``|y_k - L| > band``, and only
    if ``j`` is before the final window (a response that ends outside the band,
    or comes into it only at the very end, has not settled: ``None``);
    control effort ``sqrt(mean((u - u_final)^2))`` and ``max |u|``; command
    chatter ``ptp(u)`` and ``RMS(u - u_final)`` over the final window.  With
    ``initial = 0``, ``final_window = 0``, ``band = 0.02 |final|`` and
    ``interpolate=False`` these equal ``control.step_info``'s RiseTime,
    SettlingTime and Overshoot (in %).

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(0, 5, 0.005)
    >>> m = step_response_metrics(t, 20 * (1 - np.exp(-t / 0.3)), target=20.0)
    >>> round(m.rise_time, 3), m.overshoot, m.settled
    (0.659, 0.0, True)
    >>> m = step_response_metrics(t, 6 * (1 - np.exp(-t / 0.3)), target=20.0)
    >>> m.rise_time, m.settling_time, round(m.final_error, 2)
    (None, None, -14.0)
    """
    func = "step_response_metrics"
    tt = as_time(t, func)
    yy = as_series(y, "y", func, tt.size)
    uu = None if u is None else as_series(u, "u", func, tt.size)
    band, final_window, limits = _options(func, band, final_window, rise_limits)
    return _metrics(tt, yy, uu, y0=float(yy[0]) if initial is None else float(initial),
                    target=None if target is None else float(target),
                    final=None if final is None else float(final), use_target=True,
                    band=band, final_window=final_window, rise_limits=limits,
                    interpolate=bool(interpolate))


@dataclass(frozen=True)
class StepSummary:
    """Means over the steps of one direction (as Table 3-4 / 3-6 report them).

    A mean is ``None`` when any step of the direction lacks the value (it never
    reached 90 %, never settled, no command was recorded), so a summary never
    hides a step that failed; ``n_unsettled`` counts the steps that did not
    settle.  ``abs_final_error`` is the mean of ``|final - target|``, °CA.
    """

    direction: str
    count: int
    overshoot: float | None
    rise_time: float | None
    settling_time: float | None
    abs_final_error: float | None
    steady_oscillation: float | None
    effort_rms: float | None
    peak_command: float | None
    command_ptp: float | None
    command_rms: float | None
    n_unsettled: int


@dataclass(frozen=True)
class StepReport:
    """Step metrics of every transition of a reference, and per-direction means."""

    steps: tuple[StepMetrics, ...]
    advance: StepSummary
    retard: StepSummary


def _summary(direction: str, steps: list[StepMetrics]) -> StepSummary:
    def mean(values: list[float | None]) -> float | None:
        if not values or any(v is None for v in values):
            return None
        return float(np.mean(np.asarray(values, dtype=float)))

    def col(name: str) -> float | None:
        return mean([getattr(s, name) for s in steps])

    return StepSummary(
        direction=direction, count=len(steps), overshoot=col("overshoot"),
        rise_time=col("rise_time"), settling_time=col("settling_time"),
        abs_final_error=mean([None if s.final_error is None else abs(s.final_error)
                              for s in steps]),
        steady_oscillation=col("steady_oscillation"), effort_rms=col("effort_rms"),
        peak_command=col("peak_command"), command_ptp=col("command_ptp"),
        command_rms=col("command_rms"), n_unsettled=sum(1 for s in steps if not s.settled))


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
                 final: FinalMode = "reference", final_window: float = 0.25,
                 skip_first: bool = False, interpolate: bool = True) -> StepReport:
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
        Command, for the control-effort and command-chatter figures.
    band : float
        Settling band, °CA (default 1, thesis Table 3-4).
    final : {"reference", "response"}
        Level the overshoot, rise and settling of each transition refer to:
        the reference level after the transition (default), or where the
        response ended (its mean over the last ``final_window`` s before the
        next transition).  ``final_error`` is reported either way.
    final_window : float
        Final window of each step, s (see :func:`step_response_metrics`).
    skip_first : bool
        Leave out the first transition (e.g. the move from the rest position
        to the first level).
    interpolate : bool
        Interpolate the rise-time crossings between samples.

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
    response at ``k0 - 1`` (just before the reference moves), the definitions
    are those of :func:`step_response_metrics`, and times count from
    ``t[k0]``.  The command chatter of a step is taken over its last
    ``final_window`` s, just before the next transition.  With
    ``final="reference"`` a step runs from the reference before the
    transition to the one after it: ``step`` and the 10 % / 90 % levels of
    the rise time come from the reference, not from the (quantized) response
    before the step.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(0, 4, 0.005)
    >>> r = np.where(t >= 1.0, 10.0, 0.0)
    >>> y = np.where(t >= 1.0, 3.0 * (1 - np.exp(-(t - 1.0) / 0.1)), 0.0)
    >>> s = step_metrics(t, y, r).steps[0]          # reaches 3 of 10 °CA
    >>> s.settled, s.settling_time, round(s.final_error, 2)
    (False, None, -7.0)
    """
    func = "step_metrics"
    tt = as_time(t, func)
    yy = as_series(y, "y", func, tt.size)
    rr = as_series(r, "r", func, tt.size)
    uu = None if u is None else as_series(u, "u", func, tt.size)
    check_choice(final, f"{func}: final", _FINAL_MODES)
    band, final_window, limits = _options(func, band, final_window, (0.1, 0.9))
    groups = transition_indices(rr)
    starts = [g[0] for g in groups]
    if skip_first:
        groups = groups[1:]
    if not groups:
        raise ValueError(f"{func}: r has no transitions to analyse")
    out: list[StepMetrics] = []
    for k0, k1 in groups:
        nxt = [s for s in starts if s > k1]
        end = nxt[0] if nxt else tt.size
        if end - k0 < 2:
            continue
        sl = slice(k0, end)
        out.append(_metrics(
            tt[sl], yy[sl], None if uu is None else uu[sl],
            y0=float(yy[k0 - 1]) if k0 > 0 else float(yy[0]), target=float(rr[k1]),
            origin=float(rr[k0 - 1]) if k0 > 0 else None, final=None,
            use_target=final == "reference", band=band,
            final_window=final_window, rise_limits=limits, interpolate=bool(interpolate)))
    return StepReport(steps=tuple(out),
                      advance=_summary("advance", [s for s in out if s.direction == "advance"]),
                      retard=_summary("retard", [s for s in out if s.direction == "retard"]))

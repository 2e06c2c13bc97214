"""The fast grid of a foreign file: which raster is fast, snapping its time stamps.

A bench log holds channels on several rasters (5 ms, 1 ms, 100 ms, crank
synchronous).  :func:`build_record` takes every channel read as a
:class:`Series` (its own times), chooses the fast raster (``fast=``, else the
raster whose period is ``dt``, else the uniform raster holding the most
channels, a tie being an error that lists the rasters), fits the grid
``t0 + k dt`` to its time stamps, snaps stamps within ``snap * dt`` of it (the
largest deviation goes to the metadata), and keeps the other rasters as event
channels with their own times.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vvtlab.io._errors import RecordReadError
from vvtlab.io._record import EventChannel, Record

__all__ = ["SNAP_KEY", "Series", "build_record", "fit_grid"]

#: Metadata key of the largest time-stamp deviation snapped away, s.
SNAP_KEY = "snap_max_s"
_UNIFORM = 1e-6  # stamps within this fraction of dt are on the grid already (print rounding)
_RESOLUTION = 1e-6  # a scattered raster's period and origin are rounded to the microsecond


@dataclass(frozen=True, eq=False)
class Series:
    """One channel as read: alias, source (for messages), raster label, times, values."""

    alias: str
    source: str
    raster: str
    times: NDArray[np.float64]
    values: NDArray[np.float64]
    unit: str = ""


def _fail(path: Any, reader: str, problem: str) -> RecordReadError:
    return RecordReadError(path, reader, problem)


def _check_series(s: Series, path: Any, reader: str) -> None:
    if s.times.size != s.values.size:
        raise _fail(path, reader, f"channel '{s.source}': {s.values.size} values but "
                    f"{s.times.size} time stamps")
    for what, arr in (("value", s.values), ("time stamp", s.times)):
        bad = ~np.isfinite(arr)
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise _fail(path, reader, f"channel '{s.source}': NaN or Inf {what} at sample {k}"
                        + (f" (t = {s.times[k]:.6g} s)" if what == "value" else ""))
    d = np.diff(s.times)
    if np.any(d <= 0):
        k = int(np.flatnonzero(d <= 0)[0])
        raise _fail(path, reader, f"channel '{s.source}': time stamps not increasing at "
                    f"sample {k + 1} (t = {s.times[k + 1]:.9g} s)")


def fit_grid(t: NDArray[np.float64], *, dt: float | None, snap: float, what: str,
             path: Any, reader: str) -> tuple[float, float, float]:
    """``(dt, t0, largest deviation)`` of the grid ``t0 + k dt`` through stamps ``t``.

    Stamps uniform to ``1e-6 dt`` keep ``t0 = t[0]`` (and ``dt`` from the end
    points); scattered stamps get the least-squares period and the mid-range
    origin, rounded to the microsecond when they scatter by more than that.
    """
    n = t.size
    if n < 2 and dt is None:
        raise _fail(path, reader, f"{what} needs at least 2 samples to give dt (or pass dt=)")
    if n < 2:
        return float(dt), float(t[0]), 0.0  # type: ignore[arg-type]
    steps = np.diff(t)
    if np.any(steps <= 0):
        k = int(np.flatnonzero(steps <= 0)[0])
        raise _fail(path, reader, f"{what} is not increasing at row {k + 1}")
    step = float(dt) if dt is not None else float(np.median(steps))
    k = np.rint((t - t[0]) / step)
    jumps = np.diff(k)
    if np.any(jumps != 1):
        i = int(np.flatnonzero(jumps != 1)[0])
        told = f"dt = {dt:g} s" if dt is not None else f"its median step {step:.6g} s"
        raise _fail(path, reader, f"{what} is not uniform: the step at row {i + 1} is "
                    f"{steps[i]:.6g} s against {told} (a gap, a repeated stamp or another "
                    "raster; pass fast= or dt= to choose the fast raster)")
    period = float(dt) if dt is not None else float((t[-1] - t[0]) / (n - 1))
    dev = float(np.max(np.abs(t - (t[0] + k * period))))
    if dev <= _UNIFORM * period:  # whole microseconds if they fit as well (0.001, not 0.000999..)
        p_r = period if dt is not None else round(period / _RESOLUTION) * _RESOLUTION
        t0_r = round(float(t[0]) / _RESOLUTION) * _RESOLUTION
        if p_r > 0 and float(np.max(np.abs(t - (t0_r + k * p_r)))) <= _UNIFORM * period:
            return p_r, t0_r, 0.0
        return period, float(t[0]), 0.0
    if dt is None:
        period = float(np.polyfit(k, t, 1)[0])
    t0, dev = _origin(t, k, period)
    if dev >= _RESOLUTION:  # scattered by a microsecond or more: whole microseconds
        p_r = period if dt is not None else round(period / _RESOLUTION) * _RESOLUTION
        t0_r = round(_origin(t, k, p_r)[0] / _RESOLUTION) * _RESOLUTION
        dev_r = float(np.max(np.abs(t - (t0_r + k * p_r)))) if p_r > 0 else np.inf
        if dev_r <= dev + _RESOLUTION:
            period, t0, dev = p_r, t0_r, dev_r
    if dev > snap * period:
        i = int(np.argmax(np.abs(t - (t0 + k * period))))
        raise _fail(path, reader, f"{what}: time stamp {t[i]:.9g} s is {dev * 1e3:.4g} ms off "
                    f"the {period * 1e3:.6g} ms grid, more than snap = {snap:g} dt allows "
                    f"({snap * period * 1e3:.4g} ms)")
    return period, t0, dev


def _origin(t: NDArray[np.float64], k: NDArray[np.float64], period: float
            ) -> tuple[float, float]:
    """Mid-range origin of stamps ``t`` at ticks ``k`` and their largest deviation."""
    r = t - k * period
    t0 = float(0.5 * (r.max() + r.min()))
    return t0, float(0.5 * (r.max() - r.min()))


def _rasters(series: Sequence[Series]) -> dict[str, list[Series]]:
    out: dict[str, list[Series]] = {}
    for s in series:
        out.setdefault(s.raster, []).append(s)
    return out


def _uniform_period(t: NDArray[np.float64], snap: float) -> float | None:
    if t.size < 2:
        return None
    step = float(np.median(np.diff(t)))
    if step <= 0:
        return None
    k = np.rint((t - t[0]) / step)
    if np.any(np.diff(k) != 1):
        return None
    dev = np.abs(t - t[0] - k * float((t[-1] - t[0]) / (t.size - 1)))
    return step if float(dev.max()) <= 2 * snap * step else None


def _describe(rasters: dict[str, list[Series]], snap: float) -> str:
    parts = []
    for label, members in rasters.items():
        p = _uniform_period(members[0].times, snap)
        rate = f"{p * 1e3:.4g} ms" if p is not None else "not uniform"
        names = ", ".join(s.alias for s in members[:3]) + (", ..." if len(members) > 3 else "")
        parts.append(f"{label} ({rate}: {names})")
    return "; ".join(parts)


def _fast_raster(rasters: dict[str, list[Series]], *, fast: str | None, dt: float | None,
                 snap: float, path: Any, reader: str) -> str:
    if fast is not None:
        for label, members in rasters.items():
            if any(s.alias == fast for s in members):
                return label
        raise _fail(path, reader, f"fast={fast!r} is not among the channels read "
                    f"({[s.alias for m in rasters.values() for s in m]})")
    periods = {label: _uniform_period(m[0].times, snap) for label, m in rasters.items()}
    uniform = [label for label, p in periods.items() if p is not None]
    if dt is not None:
        match = [label for label in uniform
                 if abs(periods[label] - dt) <= snap * dt]  # type: ignore[operator]
        if match:
            return max(match, key=lambda lab: rasters[lab][0].times.size)
        raise _fail(path, reader, f"no raster has the period dt = {dt:g} s; rasters: "
                    f"{_describe(rasters, snap)}; pass fast=NAME")
    most = max((len(rasters[lab]) for lab in uniform), default=0)
    busiest = [lab for lab in uniform if len(rasters[lab]) == most]
    if len(busiest) == 1:  # the task raster holding most of the channels read
        return busiest[0]
    what = "no uniform raster" if not uniform else "several uniform rasters"
    raise _fail(path, reader, f"{what} to take as the fast grid: {_describe(rasters, snap)}; "
                "pass fast=NAME (or dt=, the fast period in s)")


def build_record(path: Any, reader: str, series: Sequence[Series], *,
                 fast: str | None, dt: float | None, snap: float,
                 default_raster: str | None = None,
                 metadata: dict[str, str] | None = None) -> Record:
    """Fast grid from one raster, event channels from the others (module docstring).

    ``default_raster`` is the reader's fast raster when ``fast`` is not given
    (a CSV's time column ``t``).
    """
    if not series:
        raise _fail(path, reader, "no numeric channels to read")
    for s in series:
        _check_series(s, path, reader)
    rasters = _rasters(series)
    if fast is None and default_raster in rasters:
        label = str(default_raster)
    else:
        label = _fast_raster(rasters, fast=fast, dt=dt, snap=snap, path=path, reader=reader)
    lead = rasters[label][0]
    period, t0, dev = fit_grid(lead.times, dt=dt, snap=snap, what=f"the time stamps of "
                               f"'{lead.source}' ({label})", path=path, reader=reader)
    n = lead.times.size
    grid = t0 + np.arange(n) * period
    fast_ch: dict[str, NDArray[np.float64]] = {}
    events: dict[str, EventChannel] = {}
    for other, members in rasters.items():
        t = members[0].times
        off = float(np.max(np.abs(t - grid))) if t.size == n else np.inf
        on_grid = other == label or off <= snap * period
        if on_grid:
            dev = max(dev, off)
        for s in members:
            if on_grid:
                fast_ch[s.alias] = s.values
            else:
                events[s.alias] = EventChannel(s.times, s.values)
    meta = dict(metadata or {})
    if dev > _UNIFORM * period:
        meta[SNAP_KEY] = repr(dev)
    renamed = {s.alias: s.source for s in series if s.alias != s.source}
    if renamed:
        meta["source_channels"] = json.dumps(renamed, ensure_ascii=False)
    units = {s.alias: s.unit for s in series if s.unit}
    return Record(dt=period, t0=t0, fast=fast_ch, events=events, units=units, metadata=meta)

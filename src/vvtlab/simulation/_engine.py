"""Engine speed profiles and crank-event times."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from numbers import Real
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vvtlab._validate import check_integer, check_number, real_array

__all__ = ["SpeedProfile", "crank_event_times", "speed_profile"]

#: Crank degrees per second per rpm (360 / 60).
_DEG_PER_S_PER_RPM = 6.0


@dataclass(frozen=True)
class SpeedProfile:
    """Engine speed as a piecewise-linear function of time.

    Attributes
    ----------
    knot_times : ndarray, shape (K,)
        Knot times, s, increasing; one knot means constant speed.
    knot_rpm : ndarray, shape (K,)
        Speed at the knots, rpm (> 0); held constant outside the knots.
    constant : bool
        True if the speed never changes.
    """

    knot_times: NDArray[np.float64]
    knot_rpm: NDArray[np.float64]
    constant: bool

    def __call__(self, t: NDArray[np.float64] | float) -> NDArray[np.float64]:
        """Speed at ``t`` (rpm), linear between knots."""
        if self.constant:
            return np.full(np.shape(t), self.knot_rpm[0])
        return np.asarray(np.interp(t, self.knot_times, self.knot_rpm), dtype=float)

    def crank_angle(self, t: NDArray[np.float64] | float) -> NDArray[np.float64]:
        """Crank angle since ``t = knot_times[0]`` (0 for constant speed: since t = 0), °."""
        tt = np.asarray(t, dtype=float)
        if self.constant:
            return _DEG_PER_S_PER_RPM * self.knot_rpm[0] * tt
        tk, vk = self.knot_times, self.knot_rpm
        theta_k = np.concatenate([[0.0], np.cumsum(
            _DEG_PER_S_PER_RPM * 0.5 * (vk[1:] + vk[:-1]) * np.diff(tk))])
        i = np.clip(np.searchsorted(tk, tt, side="right") - 1, 0, tk.size - 2)
        tau = tt - tk[i]
        slope = (vk[i + 1] - vk[i]) / (tk[i + 1] - tk[i])
        v0 = np.where(tt < tk[0], vk[0], vk[i])
        slope = np.where((tt < tk[0]) | (tt > tk[-1]), 0.0, slope)
        tau_end = np.where(tt > tk[-1], tt - tk[-1], 0.0)
        inside = np.where(tt > tk[-1], tk[-1] - tk[i], tau)
        out = theta_k[i] + _DEG_PER_S_PER_RPM * (
            v0 * inside + 0.5 * slope * inside**2)
        out = out + _DEG_PER_S_PER_RPM * vk[-1] * tau_end
        return np.where(tt < tk[0], _DEG_PER_S_PER_RPM * vk[0] * (tt - tk[0]), out)


def _check_rpm_values(v: NDArray[np.float64]) -> None:
    if v.size == 0 or not np.all(np.isfinite(v)) or np.any(v <= 0):
        raise ValueError("simulate: rpm must be finite and > 0 everywhere, got values in "
                         f"[{np.nanmin(v) if v.size else 'nan'}, "
                         f"{np.nanmax(v) if v.size else 'nan'}]")


def speed_profile(rpm: Any, t_grid: NDArray[np.float64], *,
                  substeps: int = 8) -> SpeedProfile:
    """Build a :class:`SpeedProfile` from the ways :func:`simulate` accepts speed.

    Parameters
    ----------
    rpm : float, ndarray of shape (N,), or callable
        Constant speed; speed at the ticks ``t_grid`` (linear in between); or
        a function of time ``rpm(t)`` (vectorized or scalar), sampled at
        ``substeps`` points per tick and linear in between (the crank angle is
        then exact to O((dt/substeps)^2 * rpm'')).
    t_grid : ndarray, shape (N,)
        Controller ticks, s.
    substeps : int
        Samples per tick for a callable.

    Raises
    ------
    ValueError
        Wrong length, non-positive or non-finite speed.
    TypeError
        Anything else.
    """
    if isinstance(rpm, Real) and not isinstance(rpm, bool):
        v = np.array([check_number(rpm, "simulate: rpm", lo=0.0, lo_open=True)])
        return SpeedProfile(np.array([0.0]), v, True)
    n = t_grid.size
    if callable(rpm):
        dt = float(t_grid[1] - t_grid[0]) if n > 1 else 1.0
        tk = np.arange(n * substeps + 1, dtype=float) * (dt / substeps)
        vals = _eval_callable(rpm, tk, "rpm")
    elif isinstance(rpm, np.ndarray | list | tuple):
        vals = real_array(rpm, "simulate: rpm")
        if vals.ndim != 1 or vals.size != n:
            raise ValueError(f"simulate: rpm array must have shape ({n},) (one value per "
                             f"controller tick), got shape {vals.shape}")
        tk = np.asarray(t_grid, dtype=float)
    else:
        raise TypeError("simulate: rpm must be a number, an array on the tick grid or a "
                        f"callable of t, got {type(rpm).__name__}")
    _check_rpm_values(vals)
    if vals.size == 1 or np.all(vals == vals[0]):
        return SpeedProfile(np.array([0.0]), vals[:1].copy(), True)
    return SpeedProfile(tk, vals, False)


def _eval_callable(f: Callable[..., Any], t: NDArray[np.float64], what: str
                   ) -> NDArray[np.float64]:
    try:
        out = np.asarray(f(t), dtype=float)
        if out.shape == t.shape:
            return out
        if out.ndim == 0:
            return np.full(t.shape, float(out))
    except (TypeError, ValueError):
        pass
    out = np.array([float(np.asarray(f(float(ti)), dtype=float)) for ti in t])
    if out.shape != t.shape:  # pragma: no cover - defensive
        raise ValueError(f"simulate: {what}(t) must return one number per time")
    return out


def crank_event_times(profile: SpeedProfile, t_end: float, *, events_per_cycle: int,
                      offset: float = 0.0) -> NDArray[np.float64]:
    """Times of the cam-sensor events in ``[0, t_end]``.

    Events are evenly spaced in crank angle, ``720 / events_per_cycle`` °
    apart (an engine cycle is two crank revolutions), the first at crank angle
    ``offset`` (°, ``0 <= offset < 720 / events_per_cycle``; 0 puts an event at
    ``t = 0``).

    Notes
    -----
    Constant speed: ``t_j = (j + offset / dtheta) * 120 / (rpm * events_per_cycle)``.
    Varying speed: the crank angle of the piecewise-linear speed profile is
    piecewise quadratic, ``theta(t) = theta_i + 6 (v_i tau + s_i tau^2 / 2)``
    (rpm -> °/s is a factor 6); each event is the root
    ``tau = 2 d / (w + sqrt(w^2 + 2 a d))`` (``w = 6 v_i``, ``a = 6 s_i``,
    ``d`` the remaining angle), a form without cancellation.
    """
    events_per_cycle = check_integer(events_per_cycle, "simulate: events_per_cycle", lo=1)
    dtheta = 720.0 / events_per_cycle
    offset = check_number(offset, "simulate: event_offset", lo=0.0)
    if offset >= dtheta:
        raise ValueError(f"simulate: event_offset must be in [0, {dtheta}) crank degrees, "
                         f"got {offset!r}")
    if profile.constant:
        period = 120.0 / (float(profile.knot_rpm[0]) * int(events_per_cycle))
        frac = offset / dtheta
        nmax = int(np.floor(t_end / period - frac + 1e-9))
        return np.asarray((np.arange(nmax + 1) + frac) * period, dtype=float)
    tk, vk = profile.knot_times, profile.knot_rpm
    theta_k = profile.crank_angle(tk)
    theta_end = float(profile.crank_angle(np.array([t_end]))[0])
    j = np.arange(int(np.floor((theta_end - offset) / dtheta + 1e-9)) + 1)
    target = offset + j * dtheta
    i = np.clip(np.searchsorted(theta_k, target, side="right") - 1, 0, tk.size - 2)
    d = target - theta_k[i]
    w = _DEG_PER_S_PER_RPM * vk[i]
    a = _DEG_PER_S_PER_RPM * (vk[i + 1] - vk[i]) / (tk[i + 1] - tk[i])
    beyond = target > theta_k[-1]
    a = np.where(beyond, 0.0, a)
    i_eff = np.where(beyond, tk.size - 1, i)
    d = np.where(beyond, target - theta_k[-1], d)
    w = np.where(beyond, _DEG_PER_S_PER_RPM * vk[-1], w)
    tau = 2.0 * d / (w + np.sqrt(np.maximum(w * w + 2.0 * a * d, 0.0)))
    times = tk[i_eff] + tau
    out: NDArray[np.float64] = np.asarray(times[times <= t_end * (1 + 1e-15) + 1e-15],
                                          dtype=float)
    return out

"""Input checks shared by the metrics."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from vvtlab._validate import check_number, check_signal, real_array


def as_series(x: Any, name: str, func: str, n: int | None = None) -> NDArray[np.float64]:
    """A finite 1-D float array (length ``n`` if given); a ``(N, 1)`` column is one channel."""
    a = real_array(x, f"{func}: {name}")
    if a.ndim == 2 and 1 in a.shape:
        a = a.ravel()
    a = check_signal(a, f"{func}: {name} (one channel)", ndim=(1,), min_samples=0)
    if n is not None and a.size != n:
        raise ValueError(f"{func}: {name} must have the length of t ({n}), got {a.size}")
    return a


def as_time(t: Any, func: str, *, min_len: int = 2) -> NDArray[np.float64]:
    a = as_series(t, "t", func)
    if a.size < min_len:
        raise ValueError(f"{func}: t must have at least {min_len} samples, got {a.size}")
    if np.any(np.diff(a) <= 0):
        raise ValueError(f"{func}: t must be strictly increasing (seconds)")
    return a


def positive(v: Any, name: str, func: str, *, allow_zero: bool = False) -> float:
    """``v`` a finite number ``> 0`` (``>= 0`` with ``allow_zero``), checked as ``func: name``."""
    return check_number(v, f"{func}: {name}", lo=0.0, lo_open=not allow_zero)


def held_on_grid(times: Any, values: Any, t: Any, *, initial: float | None = None
                 ) -> NDArray[np.float64]:
    """Event samples held onto a tick grid: at each ``t_k`` the latest sample at or
    before it (the controller's view, docs/conventions.md "ceil" rule).

    Parameters
    ----------
    times, values : array (K,)
        Event times (s, increasing) and samples.
    t : array (N,)
        Tick grid, s.
    initial : float, optional
        Value before the first event (default: the first sample).

    Returns
    -------
    ndarray, shape (N,)
    """
    func = "held_on_grid"
    te = as_series(times, "times", func)
    ve = as_series(values, "values", func, te.size)
    tt = as_series(t, "t", func)
    if te.size == 0:
        raise ValueError(f"{func}: times must hold at least one event")
    if np.any(np.diff(te) <= 0):
        raise ValueError(f"{func}: times must be strictly increasing")
    idx = np.searchsorted(te, tt + 1e-9 * max(1e-3, float(np.median(np.diff(tt)))
                                              if tt.size > 1 else 1e-3), side="right") - 1
    first = float(ve[0]) if initial is None else float(initial)
    return np.where(idx >= 0, ve[np.maximum(idx, 0)], first)

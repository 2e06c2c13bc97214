"""Reference trajectories used in the thesis's experiments (thesis §3.6, §4.4, §4.6)."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from vvtlab._validate import check_number, check_positive

__all__ = ["REFERENCE_SPECS", "parse_reference", "si_hcci_transition", "sinusoid",
           "square_wave", "steps", "time_grid"]


def time_grid(duration: float, dt: float = 0.005) -> NDArray[np.float64]:
    """Uniform controller-tick grid ``0, dt, ..., < duration`` (s)."""
    duration = check_positive(duration, "time_grid: duration")
    dt = check_positive(dt, "time_grid: dt")
    n = int(np.floor(duration / dt + 1e-9))
    return np.asarray(np.arange(n) * dt, dtype=np.float64)


def steps(t: NDArray[np.float64], levels: Sequence[float],
          times: Sequence[float]) -> NDArray[np.float64]:
    """Piecewise-constant reference: ``levels[0]`` before ``times[0]``,
    ``levels[k+1]`` from ``times[k]`` on.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Time grid, s.
    levels : sequence of float, length K + 1
        Levels (e.g. °CA).
    times : sequence of float, length K
        Switching times, s, increasing.
    """
    lv = np.asarray(levels, dtype=float)
    tm = np.asarray(times, dtype=float)
    if lv.ndim != 1 or tm.ndim != 1 or lv.size != tm.size + 1:
        raise ValueError("steps: levels must have exactly one more entry than times, "
                         f"got {lv.size} levels and {tm.size} times")
    if tm.size and np.any(np.diff(tm) <= 0):
        raise ValueError("steps: times must be strictly increasing")
    idx = np.searchsorted(tm, np.asarray(t, dtype=float), side="right")
    return lv[idx]


def square_wave(t: NDArray[np.float64], low: float, high: float, period: float, *,
                start_high: bool = False, delay: float = 0.0) -> NDArray[np.float64]:
    """Square wave between ``low`` and ``high`` with the given period (s).

    The first half period (after ``delay``) is at ``low`` unless
    ``start_high``; before ``delay`` the reference is at the first level.
    The thesis's bench tests step between -20° and 0° (Table 3-4).
    """
    period = check_positive(period, "square_wave: period")
    tt = np.maximum(np.asarray(t, dtype=float) - delay, 0.0)
    phase = np.floor(tt / (period / 2.0)).astype(int) % 2
    lo_v = check_number(low, "square_wave: low")
    hi_v = check_number(high, "square_wave: high")
    first, second = (hi_v, lo_v) if start_high else (lo_v, hi_v)
    return np.where(phase == 0, first, second)


def sinusoid(t: NDArray[np.float64], *, amplitude: float, frequency: float,
             mean: float = 0.0, phase: float = 0.0) -> NDArray[np.float64]:
    """``mean + amplitude * sin(2 pi f t + phase)`` (thesis Table 4-5: 10° around 20°)."""
    frequency = check_positive(frequency, "sinusoid: frequency")
    return check_number(mean, "sinusoid: mean") + check_number(
        amplitude, "sinusoid: amplitude") * np.sin(
        2 * np.pi * frequency * np.asarray(t, dtype=float) + phase)


def si_hcci_transition(t: NDArray[np.float64], *, rpm: float, start: float = 0.0,
                       initial: float = 0.0, change: float = -40.0,
                       fractions: Sequence[float] = (0.5, 1.0 / 3.0, 1.0 / 6.0)
                       ) -> NDArray[np.float64]:
    """SI-HCCI transition reference (thesis §4.4).

    The phase moves by ``change`` (°CA; -40 is a 40° retard, the bench used
    -20) over ``len(fractions)`` engine cycles, a constant slope within each
    cycle, covering ``fractions[i]`` of the change in cycle ``i`` (50 %,
    33.3 %, 16.7 % in the thesis).

    Parameters
    ----------
    t : ndarray, shape (N,)
        Time grid, s.
    rpm : float
        Engine speed; one engine cycle lasts ``120 / rpm`` s.
    start : float
        Time the transition starts, s.
    initial : float
        Phase before the transition, °CA.
    change : float
        Total phase change, °CA.
    fractions : sequence of float
        Share of the change per cycle; must sum to 1.
    """
    rpm = check_positive(rpm, "si_hcci_transition: rpm")
    fr = np.asarray(fractions, dtype=float)
    if fr.ndim != 1 or fr.size == 0 or np.any(fr < 0) or abs(fr.sum() - 1.0) > 1e-9:
        raise ValueError("si_hcci_transition: fractions must be non-negative and sum to 1, "
                         f"got {list(fractions)!r}")
    cycle = 120.0 / rpm
    knots_t = start + cycle * np.arange(fr.size + 1)
    knots_y = initial + change * np.concatenate([[0.0], np.cumsum(fr)])
    return np.interp(np.asarray(t, dtype=float), knots_t, knots_y)


#: The reference strings :func:`parse_reference` (and ``vvtlab simulate --reference``)
#: accept.
REFERENCE_SPECS = (
    "'const:V', 'step:FROM,TO,TIME', 'square:LOW,HIGH,PERIOD', "
    "'sine:MEAN,AMPLITUDE,FREQ_HZ', 'hcci:INITIAL,CHANGE,START' (SI-HCCI transition over "
    "3 engine cycles), 'prbs:ORDER,AMPLITUDE[,OFFSET]' (inverse PRBS, repeated), or "
    "'file:PATH' (channel r of a record)")


def _spec_floats(body: str, n_min: int, n_max: int, kind: str) -> list[float]:
    try:
        vals = [float(v) for v in body.split(",")] if body.strip() else []
    except ValueError:
        raise ValueError(f"reference {kind}: expected numbers separated by commas, "
                         f"got {body!r}") from None
    if not n_min <= len(vals) <= n_max:
        want = str(n_min) if n_min == n_max else f"{n_min}..{n_max}"
        raise ValueError(f"reference {kind}: expected {want} numbers, got {len(vals)}")
    if not all(np.isfinite(vals)):
        raise ValueError(f"reference {kind}: numbers must be finite, got {body!r}")
    return vals


def _spec_at_least(value: float, low: float, what: str, kind: str, *, strict: bool) -> None:
    if value < low or (strict and value == low):
        raise ValueError(f"reference {kind}: {what} must be {'>' if strict else '>='} "
                         f"{low:g}, got {value:g}")


def parse_reference(spec: str, t: NDArray[np.float64], *, rpm: float = 1500.0,
                    read_file: Callable[[str], NDArray[np.float64]] | None = None
                    ) -> NDArray[np.float64]:
    """A reference on the tick grid ``t`` from a short string such as ``"square:-20,0,4"``.

    The one parser of reference strings: ``vvtlab simulate --reference`` and
    :func:`vvtlab.simulate` both use it.

    Parameters
    ----------
    spec : str
        ``'const:V'``, ``'step:FROM,TO,TIME'``, ``'square:LOW,HIGH,PERIOD'``,
        ``'sine:MEAN,AMPLITUDE,FREQ_HZ'``, ``'hcci:INITIAL,CHANGE,START'``
        (:func:`si_hcci_transition`), ``'prbs:ORDER,AMPLITUDE[,OFFSET]'``
        (:func:`vvtlab.signals.inverse_prbs`, repeated over ``t``) or
        ``'file:PATH'``; levels in °CA, times in s.
    t : ndarray, shape (N,)
        Tick grid, s (:func:`time_grid`).
    rpm : float
        Engine speed for ``hcci`` (cycle length ``120 / rpm`` s).
    read_file : callable, optional
        ``read_file(path) -> r`` for ``file:PATH`` (the fast channel ``r`` of a
        record; :func:`vvtlab.simulate` passes one built on
        :func:`vvtlab.read_record`).

    Returns
    -------
    ndarray, shape (N,)

    Raises
    ------
    ValueError
        Unknown kind or wrong numbers; the message starts with ``reference``.

    Examples
    --------
    >>> r = parse_reference("square:-20,0,4", time_grid(8.0))
    >>> float(r[0]), float(r[400]), r.size
    (-20.0, 0.0, 1600)
    """
    from vvtlab.signals._prbs import inverse_prbs

    if not isinstance(spec, str):
        raise TypeError(f"reference: expected a string such as 'square:-20,0,4', "
                        f"got {type(spec).__name__}")
    tt = np.asarray(t, dtype=float)
    kind, _, body = spec.partition(":")
    kind = kind.strip().lower()
    if kind == "const":
        (v,) = _spec_floats(body, 1, 1, kind)
        return np.full(tt.size, v)
    if kind == "step":
        a, b, ts = _spec_floats(body, 3, 3, kind)
        _spec_at_least(ts, 0.0, "TIME (s)", kind, strict=False)
        return steps(tt, [a, b], [ts])
    if kind == "square":
        lo, hi, per = _spec_floats(body, 3, 3, kind)
        _spec_at_least(per, 0.0, "PERIOD (s)", kind, strict=True)
        return square_wave(tt, lo, hi, per)
    if kind == "sine":
        mean, amp, f = _spec_floats(body, 3, 3, kind)
        _spec_at_least(f, 0.0, "FREQ_HZ", kind, strict=True)
        if tt.size > 1 and f >= 0.5 / float(tt[1] - tt[0]):
            raise ValueError(f"reference sine: FREQ_HZ {f:g} is at or above the Nyquist "
                             f"frequency {0.5 / float(tt[1] - tt[0]):g} Hz of the tick")
        return sinusoid(tt, amplitude=amp, frequency=f, mean=mean)
    if kind == "hcci":
        init, change, start = _spec_floats(body, 3, 3, kind)
        _spec_at_least(start, 0.0, "START (s)", kind, strict=False)
        return si_hcci_transition(tt, rpm=rpm, start=start, initial=init, change=change)
    if kind == "prbs":
        vals = _spec_floats(body, 2, 3, kind)
        order = int(vals[0])
        if order != vals[0]:
            raise ValueError(f"reference prbs: ORDER must be an integer, got {vals[0]}")
        one = inverse_prbs(order, amplitude=vals[1], offset=vals[2] if len(vals) > 2 else 0.0)
        return np.tile(one, int(np.ceil(tt.size / one.size)))[: tt.size]
    if kind == "file":
        if read_file is None:
            raise ValueError("reference file: no record reader given (read_file)")
        r = np.asarray(read_file(body), dtype=float)
        if r.size < tt.size:
            raise ValueError(f"reference file: {body} has {r.size} samples, the run needs "
                             f"{tt.size}")
        return r[: tt.size]
    raise ValueError(f"reference: unknown kind {kind!r}; expected {REFERENCE_SPECS}")

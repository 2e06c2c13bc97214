"""Closed-loop gain and phase lag from sinusoid tests (thesis Table 4-5)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vvtlab.metrics._common import as_series, as_time, positive

__all__ = ["SinusoidFit", "sinusoid_fit"]


@dataclass(frozen=True)
class SinusoidFit:
    """Least-squares fit of the fundamental to a sinusoid test.

    Attributes
    ----------
    frequency : float
        Test frequency, Hz.
    gain : float
        ``|Y1| / |R1|``: ratio of the fitted fundamental amplitudes.
    phase_lag : float
        ``arg R1 - arg Y1`` in degrees, wrapped to ``[-90, 270)`` (positive:
        the output lags; Table 4-5 prints lags up to 202°).
    amplitude_in, amplitude_out : float
        Fitted amplitudes of the reference and the output, °CA.
    offset_in, offset_out : float
        Fitted means, °CA.
    residual_rms : float
        RMS of the output's fit residual (harmonics, noise, quantization), °CA.
    t_start, t_end : float
        Window fitted, s (a whole number of periods).
    periods : int
        Number of periods in the window.
    """

    frequency: float
    gain: float
    phase_lag: float
    amplitude_in: float
    amplitude_out: float
    offset_in: float
    offset_out: float
    residual_rms: float
    t_start: float
    t_end: float
    periods: int


def _fit(tt: NDArray[np.float64], x: NDArray[np.float64], w: float
         ) -> tuple[complex, float, NDArray[np.float64]]:
    basis = np.column_stack([np.ones_like(tt), np.sin(w * tt), np.cos(w * tt)])
    coef, *_ = np.linalg.lstsq(basis, x, rcond=None)
    # x ~ c0 + a sin + b cos = c0 + Im{(a + j b) e^{j w t}}
    return complex(coef[1], coef[2]), float(coef[0]), x - basis @ coef


#: Share of the reference's RMS variation its fundamental at the test frequency must
#: carry (a sine: 1, a square wave at that frequency: 0.90).
MIN_FUNDAMENTAL_SHARE = 0.5


def _check_contains(tt: NDArray[np.float64], r: NDArray[np.float64], r1: complex, f: float,
                    func: str) -> None:
    """Refuse a frequency the reference does not oscillate at (the gain would be noise)."""
    dev = r - np.mean(r)
    rms = float(np.sqrt(np.mean(dev**2)))
    share = abs(r1) / (np.sqrt(2.0) * rms) if rms > 0 else 0.0
    if share >= MIN_FUNDAMENTAL_SHARE:
        return
    spec = np.abs(np.fft.rfft(dev))
    freqs = np.fft.rfftfreq(dev.size, d=float(np.median(np.diff(tt))))
    peak = float(freqs[int(np.argmax(spec[1:])) + 1]) if spec.size > 1 and rms > 0 else 0.0
    where = f"; its strongest component is near {peak:.3g} Hz" if peak > 0 else ""
    raise ValueError(f"{func}: r does not oscillate at {f:g} Hz (the fundamental carries "
                     f"{100 * share:.0f} % of its variation, at least "
                     f"{100 * MIN_FUNDAMENTAL_SHARE:.0f} % needed){where}")


def sinusoid_fit(t: Any, y: Any, r: Any, *, frequency: float,
                 t_start: float | None = None) -> SinusoidFit:
    """Gain and phase lag of ``y`` relative to ``r`` at ``frequency``.

    Parameters
    ----------
    t : array (N,)
        Time, s.
    y : array (N,)
        Output (cam phase), °CA.
    r : array (N,)
        Reference, °CA (a sinusoid at ``frequency``).
    frequency : float
        Hz.
    t_start : float, optional
        Start of the analysis window, s.  Default: skip the first period
        (transient) when the record holds at least two whole periods.  The
        window is then shortened at its start to a whole number of periods.

    Returns
    -------
    SinusoidFit

    Raises
    ------
    ValueError
        Less than one whole period in the window, bad lengths, a frequency at
        or above Nyquist, or a reference that does not oscillate at
        ``frequency`` (its fundamental carries less than
        ``MIN_FUNDAMENTAL_SHARE`` of its RMS variation).

    Notes
    -----
    Definition (SPEC §7, Table 4-5): each signal is fitted by least squares
    with ``c0 + a sin(2 pi f t) + b cos(2 pi f t)`` over a whole number of
    periods; the phasor is ``a + j b``; ``gain = |Y1|/|R1|``,
    ``lag = arg R1 - arg Y1``.  Harmonics and offsets do not bias the
    fundamental over whole periods.
    """
    func = "sinusoid_fit"
    tt = as_time(t, func, min_len=4)
    yy = as_series(y, "y", func, tt.size)
    rr = as_series(r, "r", func, tt.size)
    f = positive(frequency, "frequency", func)
    dt = float(np.median(np.diff(tt)))
    if f >= 0.5 / dt:
        raise ValueError(f"{func}: frequency {f:g} Hz is at or above the Nyquist frequency "
                         f"{0.5 / dt:g} Hz of samples every {dt:g} s")
    period = 1.0 / f
    span = tt[-1] - tt[0]
    if t_start is None:
        t0 = tt[0] + period if span >= 2 * period - 1e-9 else tt[0]
    else:
        t0 = float(t_start)
    n_per = int(np.floor((tt[-1] - t0) / period + 1e-9))
    if n_per < 1:
        raise ValueError(f"{func}: the window from t_start={t0} s to {tt[-1]} s holds less "
                         f"than one period of {period} s")
    t_begin = tt[-1] - n_per * period
    sel = tt >= t_begin - 1e-9 * period
    # one sample per period position: drop the duplicate end point of a closed window
    if np.isclose(tt[sel][-1] - tt[sel][0], n_per * period, rtol=0, atol=1e-9 * period):
        sel[np.nonzero(sel)[0][0]] = False
    w = 2 * np.pi * f
    r1, r0, _ = _fit(tt[sel], rr[sel], w)
    y1, y0, res = _fit(tt[sel], yy[sel], w)
    _check_contains(tt[sel], rr[sel], r1, f, func)
    lag = float(np.degrees(np.angle(r1) - np.angle(y1)))
    lag = (lag + 90.0) % 360.0 - 90.0
    return SinusoidFit(frequency=f, gain=abs(y1) / abs(r1), phase_lag=lag,
                       amplitude_in=abs(r1), amplitude_out=abs(y1), offset_in=r0,
                       offset_out=y0, residual_rms=float(np.sqrt(np.mean(res**2))),
                       t_start=float(tt[sel][0]), t_end=float(tt[-1]), periods=n_per)

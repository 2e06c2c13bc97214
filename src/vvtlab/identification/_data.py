"""Data checks shared by the estimators and the stages, and the Markov estimate type.

All estimators return the Markov parameters of the map from the input ``u`` (fast
grid, period ``dt``) to the output ``y`` as an array ``(L, p, m)`` with
``markov[0] = D`` and ``markov[k] = C A^(k-1) B`` (docs/conventions.md).

Multi-rate data: the output may be given only at some fast ticks
(``output_ticks``, integer indices into the fast grid, see :func:`event_ticks`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from vvtlab._validate import check_magnitude, check_positive, check_signal, real_array

__all__ = ["MarkovEstimate", "as_2d", "check_dt", "check_ticks", "event_ticks",
           "markov_frequency_response", "output_ratio"]


@dataclass(frozen=True)
class MarkovEstimate:
    """Estimated Markov parameters of ``u -> y``.

    Attributes
    ----------
    markov : ndarray, shape (L, p, m)
        ``markov[0] = D``, ``markov[k] = C A^(k-1) B``.
    method : str
        ``"prbs"``, ``"white"`` or ``"general"``.
    dt : float
        Fast (input) sample period, s.
    prbs_order : int or None
        PRBS order ``n`` (``"prbs"`` only).
    prbs_kind : str or None
        ``"inverse"`` or ``"plain"`` (``"prbs"`` only).
    period : int or None
        Input period in fast samples (``2m`` inverse, ``m`` plain).
    periods_used : float
        Number of steady-state input periods averaged (``"prbs"``; fractional when
        only the start-up transient was skipped); for the other methods the record
        length in periods of ``L`` samples.
    discarded : int
        Fast samples dropped at the start as transient.
    amplitude : float or None
        PRBS level ``a`` found in the data.
    input_offset : ndarray, shape (m,)
        Constant removed from the input (operating point).
    output_ratio : int or None
        Output period in fast ticks when the output is regular and slower
        than the input; ``None`` when single-rate or irregular.
    notes : tuple of str
        Warnings and choices made (e.g. ARX order).
    per_period : ndarray, shape (k, L, p, m), or None
        ``"prbs"``: the estimate of each of the ``k >= 2`` steady-state periods
        alone (whole periods after the skipped transient, a last partial period
        joining the last), when every period visits every residue; the spread
        gives the uncertainty band of the response.
    """

    markov: NDArray[np.float64]
    method: str
    dt: float
    prbs_order: int | None = None
    prbs_kind: str | None = None
    period: int | None = None
    periods_used: float = 0.0
    discarded: int = 0
    amplitude: float | None = None
    input_offset: NDArray[np.float64] = field(default_factory=lambda: np.zeros(1))
    output_ratio: int | None = None
    notes: tuple[str, ...] = ()
    per_period: NDArray[np.float64] | None = None


def as_2d(x: ArrayLike, name: str) -> NDArray[np.float64]:
    """``x`` as a finite float array ``(N, channels)``, time along axis 0."""
    try:
        arr = real_array(x, name)  # complex data refused, not cast to its real part
    except TypeError as exc:
        if type(x).__name__ not in ("Record", "TimeResponseData"):
            raise
        raise TypeError(f"{name} must be a numeric array, got {type(x).__name__} (identify takes "
                        "a Record or a TimeResponseData as its data, with input= and output= "
                        "naming the channels)") from exc
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2 or arr.shape[0] == 0 or arr.shape[1] == 0:
        raise ValueError(f"{name} must have shape (N,) or (N, channels) with N > 0, "
                         f"got shape {np.shape(x)}")
    if arr.shape[0] < arr.shape[1]:
        raise ValueError(f"{name} has shape {arr.shape}: fewer samples than channels, it "
                         f"looks transposed (python-control's (channels, N) layout); vvtlab "
                         f"takes time along axis 0, (N, channels): pass {name}.T")
    if not np.all(np.isfinite(arr)):
        bad = int(np.argmax(~np.all(np.isfinite(arr), axis=1)))
        raise ValueError(f"{name} contains NaN or Inf (first at sample {bad}); remove or "
                         "interpolate them before identification")
    check_magnitude(arr, name)  # the covariances and SVDs multiply two samples
    return arr


def check_dt(dt: float) -> float:
    """A positive, finite sample period in s."""
    return check_positive(dt, "dt", what="a positive sample period in s")


def check_ticks(ticks: ArrayLike | None, n_fast: int, n_out: int) -> NDArray[np.int64] | None:
    """Output ticks as int64 indices into the fast grid (None: the output is at every tick)."""
    if ticks is None:
        if n_out != n_fast:
            raise ValueError(f"y has {n_out} samples but u has {n_fast}; give output_times "
                             "(or output_ticks) when the output is sampled at its own rate")
        return None
    k = np.asarray(ticks)
    if k.ndim != 1 or k.shape[0] != n_out:
        raise ValueError(f"output_ticks must have shape ({n_out},) to match y, got {k.shape}")
    if not np.issubdtype(k.dtype, np.integer):
        if not np.all(np.isfinite(k)) or np.any(k != np.round(k)):
            raise ValueError("output_ticks must be integer indices into the fast grid")
        k = np.round(k)
    k = k.astype(np.int64)
    if np.any(np.diff(k) < 0):
        raise ValueError("output_ticks must be non-decreasing (event times strictly increasing)")
    if k.size and (k[0] < 0 or k[-1] >= n_fast):
        raise ValueError(f"output_ticks must lie in 0..{n_fast - 1} (the input's fast grid); "
                         f"got {k[0]}..{k[-1]}: output samples outside the input record")
    return k


def event_ticks(output_times: ArrayLike, *, dt: float, t0: float = 0.0,
                tol: float = 1e-9) -> NDArray[np.int64]:
    """Fast-grid tick at which each event-based output sample is used.

    Parameters
    ----------
    output_times : array_like, shape (K,)
        Event times in s, strictly increasing.
    dt : float
        Fast (controller) period, s.
    t0 : float, optional
        Time of fast tick 0, s.
    tol : float, optional
        Relative tolerance (fraction of ``dt``) within which an event counts as
        falling on a tick (protects against floating-point round-off).

    Returns
    -------
    ndarray of int64, shape (K,)
        ``ceil((t - t0) / dt)``: an event between two ticks is seen by the
        controller at the next tick at or after it (docs/conventions.md), and
        identification assigns it to that same tick, so the sample-and-hold
        delay becomes part of the identified fast-rate model (thesis Fig. 3-4).

    Raises
    ------
    ValueError
        If the times are not finite and strictly increasing, or ``dt <= 0``.

    Examples
    --------
    >>> from vvtlab.identification import event_ticks
    >>> event_ticks([0.0, 0.0166667, 0.0333333, 0.05], dt=0.005).tolist()
    [0, 4, 7, 10]
    """
    d = check_dt(dt)
    t = np.asarray(output_times, dtype=float)
    if t.ndim != 1 or t.size == 0:
        raise ValueError(f"output_times must have shape (K,) with K > 0, got {t.shape}")
    if not np.all(np.isfinite(t)):
        raise ValueError("output_times contains NaN or Inf")
    if t.size > 1 and np.any(np.diff(t) <= 0):
        raise ValueError("output_times must be strictly increasing (s)")
    x = (t - float(t0)) / d
    return np.ceil(x - tol).astype(np.int64)


def output_ratio(ticks: NDArray[np.int64] | None) -> int | None:
    """Output period in fast ticks for a regular slow output, else None."""
    if ticks is None or ticks.size < 2:
        return None
    d = np.diff(ticks)
    if np.all(d == d[0]) and d[0] > 1:
        return int(d[0])
    return None


def markov_frequency_response(markov: ArrayLike, frequencies: ArrayLike, *,
                              dt: float) -> NDArray[np.complex128]:
    """Frequency response of the FIR filter of Markov parameters, at ``frequencies`` in Hz.

    ``H(f) = sum_k markov[k] exp(-j 2 pi f k dt)``: the non-parametric response
    the data give before any realization (thesis ch. 2), the one the identified
    model's :func:`frequency_response_hz` is drawn against.

    Parameters
    ----------
    markov : array_like, shape (L,) or (L, ...)
        Markov parameters along axis 0, ``markov[0] = D``, ``markov[k] = C A^(k-1) B``
        (e.g. ``MarkovEstimate.markov``, shape ``(L, p, m)``); any trailing axes
        (outputs, inputs, PRBS periods) are kept.
    frequencies : array_like, shape (F,)
        Frequencies, Hz.
    dt : float
        Sample period of the Markov parameters, s.

    Returns
    -------
    ndarray of complex, shape (F,) + markov.shape[1:]
        The response, frequency along axis 0 (the layout of
        :func:`frequency_response_hz`).

    Raises
    ------
    ValueError
        Empty or non-finite ``markov`` or ``frequencies``, or ``dt <= 0``.

    Examples
    --------
    >>> import numpy as np
    >>> from vvtlab.identification import markov_frequency_response
    >>> h = markov_frequency_response([0.0, 1.0], [0.0, 25.0], dt=0.01)  # one-tick delay
    >>> np.round(h, 12).tolist()
    [(1+0j), -1j]
    """
    d = check_positive(dt, "markov_frequency_response: dt",
                       what="a positive sample period in s")
    m = check_signal(markov, "markov_frequency_response: markov", ndim=tuple(range(1, 8)))
    f = check_signal(np.atleast_1d(real_array(frequencies,
                                              "markov_frequency_response: frequencies")),
                     "markov_frequency_response: frequencies", ndim=(1,))
    z = np.exp(-2j * np.pi * np.outer(f, np.arange(m.shape[0])) * d)  # (F, L)
    return np.asarray(np.tensordot(z, m, axes=(1, 0)), dtype=np.complex128)

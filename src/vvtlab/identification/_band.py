"""Uncertainty band of an identified frequency response from per-period PRBS estimates."""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
from numpy.typing import NDArray
from scipy import stats

from vvtlab.identification._data import markov_frequency_response
from vvtlab.identification._lti import frequency_response_hz
from vvtlab.identification._markov_ls import markov_general

__all__ = ["ResponseBand"]


@dataclass(frozen=True)
class ResponseBand:
    """Band ``|G| ± c·se`` around the identified plant's magnitude (SISO).

    Attributes
    ----------
    frequency : ndarray
        Frequencies, Hz.
    magnitude : ndarray
        ``|G|`` of the identified plant there.
    lower, upper : ndarray
        ``max(|G| - t se, 0)`` and ``|G| + t se``, ``t`` = :attr:`factor`.
    std_error : ndarray
        Standard error of the mean of the ``k`` per-period plant responses,
        ``sqrt(sum |G_i - mean|^2 / (k (k - 1)))`` (absolute, in ``|G|`` units).
    mean_response : ndarray of complex
        Mean of the per-period (non-parametric) plant responses.
    periods : int
        ``k``, steady-state periods or record segments (each estimated alone).
    coverage : float
        ``c`` (:attr:`PrbsOptions.band_coverage`), the normal factor asked for.
    factor : float
        ``t``: the Student-t quantile (``k - 1`` degrees of freedom) of the two-sided
        probability of ``± c`` for a Gaussian.
    source : str
        Where the ``k`` estimates come from (see Notes).
    crossover : float
        Hz: the highest frequency where ``|K G| >= 1`` for a closed-loop setup, else
        (or without a crossing) where ``|G|`` falls to ``1/sqrt 2`` of its value at
        the lowest band frequency.

    Notes
    -----
    Per case (``source`` says which): (1) the exact periodic PRBS estimator with at
    least four steady periods: each period's own exact estimate
    (:attr:`MarkovEstimate.per_period`); (2) otherwise, for a SISO plant fitted from
    its own input (open loop, or the two-stage ``"command"`` route of the controller
    setup, any sampling): the output-error fit of the identified model repeated on
    each of four steady periods (or four equal segments), started from the
    whole-record model with its initial state fitted, and the spread of those models;
    (3) otherwise (formula route, compensator and general setups): the estimator's
    least-squares FIR fitted on each segment's output samples alone (the input is
    known over the whole record, so no segment loses its first lags), mapped through
    the setup's formula.  Fewer than four estimates are never used
    (:data:`MIN_ESTIMATES`).  Per-period/segment estimates are mapped through the setup's formula
    pointwise in frequency (controller setup ``G = H1 / ((1 - H1) K)``, compensator
    ``G = H2 / (1 - K H2)``, two-stage route ``G = T / S``).  Their spread is
    measurement noise and period-to-period disturbance; the band does not contain
    the bias of a too low model order or of folding.
    """

    frequency: NDArray[np.float64]
    magnitude: NDArray[np.float64]
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    std_error: NDArray[np.float64]
    mean_response: NDArray[np.complex128]
    periods: int
    coverage: float
    factor: float = float("nan")
    source: str = "steady PRBS periods, the exact estimate of each"
    crossover: float = float("nan")


def crossover(G: control.StateSpace, Kd: control.StateSpace | None, f: NDArray[np.float64]
              ) -> float:
    """Highest frequency (Hz, on ``f``) where ``|K G| >= 1``; without a crossing (or a
    controller), where ``|G|`` first falls below ``|G(f_0)| / sqrt 2`` (bandwidth)."""
    g = np.abs(frequency_response_hz(G, f)[:, 0, 0])
    if Kd is not None and Kd.ninputs == 1 and Kd.noutputs == 1:
        loop = g * np.abs(frequency_response_hz(Kd, f)[:, 0, 0])
        above = np.flatnonzero(loop >= 1.0)
        if above.size and above[-1] < f.size - 1:
            return float(f[above[-1]])
    below = np.flatnonzero(g < g[0] / np.sqrt(2.0))
    return float(f[below[0]]) if below.size else float(f[-1])


def t_factor(coverage: float, k: int) -> float:
    """Student-t factor (``k - 1`` dof) of the two-sided Gaussian probability of ``± c``."""
    prob = float(stats.norm.cdf(coverage))
    return float(stats.t.ppf(prob, max(k - 1, 1)))


def segment_markov(U: NDArray[np.float64], Y: NDArray[np.float64],
                   ticks: NDArray[np.int64] | None, bounds: list[tuple[int, int]],
                   length: int, dt: float) -> NDArray[np.float64] | None:
    """FIR least-squares Markov estimates ``(k, L, p, m)``, one per fast-tick segment
    ``[i0, i1)`` from the output samples inside it (``None`` when a segment has too few)."""
    tk = np.arange(U.shape[0]) if ticks is None else ticks
    out = []
    for i0, i1 in bounds:
        rows = np.flatnonzero((tk >= max(i0, length - 1)) & (tk < i1))
        if rows.size < 2 * (length * U.shape[1] + 1):
            return None
        est = markov_general(U, Y[rows], length, dt=dt, arx_order=length,
                             output_ticks=tk[rows])
        out.append(est.markov)
    return np.stack(out)


#: Fewest separate estimates a band is made of: with ``k`` estimates the Student-t factor
#: of a 95 % band is 14 for k = 2, 4.5 for k = 3 and 3.3 for k = 4; fewer than four make
#: any band too wide to judge a model by.
MIN_ESTIMATES = 4


def segments(N: int, discarded: int, period: int | None) -> tuple[list[tuple[int, int]], str]:
    """Steady PRBS periods when at least :data:`MIN_ESTIMATES`, else that many equal
    segments after the transient."""
    if period:
        k = (N - discarded) // period
        if k >= MIN_ESTIMATES:
            return ([(discarded + i * period, discarded + (i + 1) * period) for i in range(k)],
                    f"{k} steady PRBS periods, FIR least squares on each")
    k, n = MIN_ESTIMATES, (N - discarded) // MIN_ESTIMATES
    return ([(discarded + i * n, discarded + (i + 1) * n) for i in range(k)],
            f"{k} equal record segments, FIR least squares on each")


def model_band(model: control.StateSpace, models: list[control.StateSpace], *, dt: float,
               K: control.StateSpace | None, coverage: float, lowest: float, source: str,
               n_freq: int = 200) -> ResponseBand | None:
    """Band from ``k >= 2`` models fitted on separate periods or segments (their spread)."""
    k = len(models)
    if k < 2:
        return None
    f = np.logspace(np.log10(lowest), np.log10(0.45 / dt), n_freq)
    G = np.stack([frequency_response_hz(m, f)[:, 0, 0] for m in models])
    mean = G.mean(axis=0)
    se = np.sqrt(np.sum(np.abs(G - mean) ** 2, axis=0) / (k * (k - 1)))
    mag = np.abs(frequency_response_hz(model, f)[:, 0, 0])
    t = t_factor(coverage, k)
    return ResponseBand(frequency=f, magnitude=mag, lower=np.maximum(mag - t * se, 0.0),
                        upper=mag + t * se, std_error=se, mean_response=mean, periods=k,
                        coverage=float(coverage), factor=t, source=source,
                        crossover=crossover(model, K, f))


def response_band(model: control.StateSpace, per_period: NDArray[np.float64], *,
                  setup: str, dt: float, controller: control.StateSpace | None = None,
                  denominator: NDArray[np.float64] | None = None, coverage: float = 2.0,
                  n_freq: int = 200, source: str | None = None,
                  lowest: float | None = None) -> ResponseBand | None:
    """Band from per-period Markov estimates ``(k, L, 1, m)`` (``None`` when not SISO)."""
    if model.ninputs != 1 or model.noutputs != 1 or per_period.shape[0] < 2:
        return None
    k, L = per_period.shape[:2]
    f_lo = 1.0 / (L * dt) if lowest is None else lowest
    f = np.logspace(np.log10(f_lo), np.log10(0.45 / dt), n_freq)
    # per-period responses, lag axis first: (F, k, m) -> (k, m, F)
    H = markov_frequency_response(per_period[:, :, 0, :].swapaxes(0, 1), f,
                                  dt=dt).transpose(1, 2, 0)
    if setup == "command" and denominator is not None:
        S = markov_frequency_response(denominator[:, :, 0, 0].T, f, dt=dt).T  # (k, F)
        G = H[:, 0] / S
    elif setup == "controller" and controller is not None:
        Kf = frequency_response_hz(controller, f)[:, 0, 0]
        G = H[:, 0] / ((1.0 - H[:, 0]) * Kf[None, :])
    elif setup == "compensator" and controller is not None:
        Kf = frequency_response_hz(controller, f)[:, 0, 0]
        G = H[:, 0] / (1.0 - Kf[None, :] * H[:, 0])
    elif setup == "general" and H.shape[1] == 2:
        G = H[:, 1] / (1.0 - H[:, 0])
    elif setup == "open-loop":
        G = H[:, 0]
    else:
        return None
    mean = G.mean(axis=0)
    se = np.sqrt(np.sum(np.abs(G - mean) ** 2, axis=0) / (k * (k - 1)))
    mag = np.abs(frequency_response_hz(model, f)[:, 0, 0])
    t = t_factor(coverage, k)
    source = source or f"{k} steady PRBS periods, the exact estimate of each"
    fx = crossover(model, controller if setup in ("controller", "command") else None, f)
    return ResponseBand(frequency=f, magnitude=mag, lower=np.maximum(mag - t * se, 0.0),
                        upper=mag + t * se, std_error=se, mean_response=mean,
                        periods=int(k), coverage=float(coverage), factor=t, source=source,
                        crossover=fx)

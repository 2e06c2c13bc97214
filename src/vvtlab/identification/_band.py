"""Uncertainty band of an identified frequency response from per-period PRBS estimates."""

from __future__ import annotations

from dataclasses import dataclass, replace

import control
import numpy as np
from numpy.typing import NDArray
from scipy import stats

from vvtlab._validate import check_integer
from vvtlab.identification._data import markov_frequency_response
from vvtlab.identification._lti import frequency_response_hz
from vvtlab.identification._markov_ls import markov_general

__all__ = ["ResponseBand"]


@dataclass(frozen=True)
class ResponseBand:
    """Band ``|G| ± c·se`` around the identified plant's magnitude, per input/output pair.

    Attributes
    ----------
    frequency : ndarray, shape (F,)
        Frequencies, Hz.
    magnitude : ndarray, shape (F,) for a SISO plant, (F, p, m) for a MIMO one
        ``|G|`` of the identified plant there (``magnitude[:, i, j]``: output ``i``
        from input ``j``, the layout of :func:`frequency_response_hz`).
    lower, upper : ndarray, the shape of ``magnitude``
        ``max(|G| - t se, 0)`` and ``|G| + t se``, ``t`` = :attr:`factor`, pair by pair.
    std_error : ndarray, the shape of ``magnitude``
        Standard error of the mean of the ``k`` per-period plant responses,
        ``sqrt(sum |G_i - mean|^2 / (k (k - 1)))`` (absolute, in ``|G|`` units).
    mean_response : ndarray of complex, the shape of ``magnitude``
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
        the lowest band frequency.  NaN for a MIMO plant: a loop of several channels
        has no single crossover (its margins are the validation's business).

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

    A MIMO plant (:attr:`mimo`) gets the band of every input/output pair from the same
    per-period or per-segment Markov estimates ``(k, L, p, m)``, each mapped through
    the setup's formula as a matrix at every frequency (general ``G = (I - H1)^-1
    H2``, controller ``G = H1 (I - H1)^-1 K^-1``, compensator ``G = H2 (I - K
    H2)^-1``, two-stage ``G = T S^-1``, as :func:`open_loop_from_closed_loop`);
    the output-error route (2) is SISO only, so an open-loop MIMO record without
    four steady PRBS periods takes route (3).  :meth:`pair` gives one pair's band in
    the SISO layout.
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

    @property
    def mimo(self) -> bool:
        """Whether the arrays are ``(F, p, m)`` (a MIMO plant) rather than ``(F,)``."""
        return np.ndim(self.magnitude) == 3

    def pair(self, output: int, input: int) -> ResponseBand:
        """The band of output ``output`` from input ``input`` (0-based), arrays ``(F,)``.

        A SISO band gives itself back for ``(0, 0)``.

        Examples
        --------
        >>> import numpy as np
        >>> f = np.array([0.1, 1.0])
        >>> b = ResponseBand(frequency=f, magnitude=np.ones((2, 2, 1)),
        ...                  lower=np.zeros((2, 2, 1)), upper=2 * np.ones((2, 2, 1)),
        ...                  std_error=np.ones((2, 2, 1)),
        ...                  mean_response=np.ones((2, 2, 1), complex), periods=4,
        ...                  coverage=2.0)
        >>> b.pair(1, 0).magnitude.shape
        (2,)
        """
        p, m = (1, 1) if not self.mimo else np.shape(self.magnitude)[1:]
        i = check_integer(output, "ResponseBand.pair: output", lo=0, hi=p - 1)
        j = check_integer(input, "ResponseBand.pair: input", lo=0, hi=m - 1)
        if not self.mimo:
            return self
        return replace(self, magnitude=self.magnitude[:, i, j], lower=self.lower[:, i, j],
                       upper=self.upper[:, i, j], std_error=self.std_error[:, i, j],
                       mean_response=self.mean_response[:, i, j])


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
    """Band from per-period Markov estimates ``(k, L, p, m)`` (``None`` for fewer than
    two, or a setup without its formula's ingredients); MIMO: :func:`mimo_band`."""
    if per_period.shape[0] < 2:
        return None
    if model.ninputs != 1 or model.noutputs != 1:
        return mimo_band(model, per_period, setup=setup, dt=dt, controller=controller,
                         denominator=denominator, coverage=coverage, n_freq=n_freq,
                         source=source, lowest=lowest)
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


def _plant_responses(H: NDArray[np.complex128], setup: str, Kf: NDArray[np.complex128] | None,
                     S: NDArray[np.complex128] | None, p: int) -> NDArray[np.complex128] | None:
    """Plant responses ``(k, F, p, m)`` from the estimated map's ``H`` ``(k, F, p, mH)``
    by the setup's matrix formula at every frequency (``None`` without its ingredients)."""
    eye = np.eye(p)
    if setup == "open-loop":
        return H
    if setup == "general" and H.shape[-1] > p:
        return np.asarray(np.linalg.solve(eye - H[..., :p], H[..., p:]), dtype=complex)
    if setup == "command" and S is not None and S.shape[-2] == S.shape[-1]:
        return H @ np.linalg.inv(S)
    if setup == "controller" and Kf is not None and Kf.shape[-2] == Kf.shape[-1] == p:
        return H @ np.linalg.inv(eye - H) @ np.linalg.inv(Kf)[None]
    if setup == "compensator" and Kf is not None:
        KH = Kf[None] @ H
        return H @ np.linalg.inv(np.eye(KH.shape[-1]) - KH)
    return None


def mimo_band(model: control.StateSpace, per_period: NDArray[np.float64], *, setup: str,
              dt: float, controller: control.StateSpace | None = None,
              denominator: NDArray[np.float64] | None = None, coverage: float = 2.0,
              n_freq: int = 200, source: str | None = None,
              lowest: float | None = None) -> ResponseBand | None:
    """Per-pair band ``(F, p, m)`` of a MIMO plant from ``k >= 2`` Markov estimates
    ``(k, L, p, mH)`` of the estimated map (see :class:`ResponseBand`, Notes).

    Raises ``numpy.linalg.LinAlgError`` where the formula's matrix is singular at a
    band frequency (``identify`` reports it as the reason for no band).
    """
    k, L = per_period.shape[:2]
    if k < 2:
        return None
    f_lo = 1.0 / (L * dt) if lowest is None else lowest
    f = np.logspace(np.log10(f_lo), np.log10(0.45 / dt), n_freq)
    # (L, k, p, mH) -> (F, k, p, mH) -> (k, F, p, mH)
    H = markov_frequency_response(per_period.swapaxes(0, 1), f, dt=dt).swapaxes(0, 1)
    S = None
    if setup == "command" and denominator is not None:
        S = markov_frequency_response(denominator.swapaxes(0, 1), f, dt=dt).swapaxes(0, 1)
    Kf = frequency_response_hz(controller, f) if controller is not None else None
    G = _plant_responses(H, setup, Kf, S, model.noutputs)
    if G is None or G.shape[-1] != model.ninputs:
        return None
    mean = G.mean(axis=0)
    se = np.sqrt(np.sum(np.abs(G - mean) ** 2, axis=0) / (k * (k - 1)))
    mag = np.abs(frequency_response_hz(model, f))
    t = t_factor(coverage, k)
    source = source or f"{k} steady PRBS periods, the exact estimate of each"
    return ResponseBand(frequency=f, magnitude=mag, lower=np.maximum(mag - t * se, 0.0),
                        upper=mag + t * se, std_error=se, mean_response=mean,
                        periods=int(k), coverage=float(coverage), factor=t,
                        source=f"{source}; per input/output pair", crossover=float("nan"))

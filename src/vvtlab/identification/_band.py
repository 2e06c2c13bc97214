"""Uncertainty band of an identified frequency response from per-period PRBS estimates."""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
from numpy.typing import NDArray

from vvtlab.identification._data import markov_frequency_response
from vvtlab.identification._lti import frequency_response_hz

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
        ``max(|G| - c se, 0)`` and ``|G| + c se``.
    std_error : ndarray
        Standard error of the mean of the ``k`` per-period plant responses,
        ``sqrt(sum |G_i - mean|^2 / (k (k - 1)))`` (absolute, in ``|G|`` units).
    mean_response : ndarray of complex
        Mean of the per-period (non-parametric) plant responses.
    periods : int
        ``k``, steady-state periods (each estimated alone).
    coverage : float
        ``c`` (:attr:`PrbsOptions.band_coverage`).

    Notes
    -----
    Each steady-state PRBS period gives its own exact Markov estimate
    (:attr:`MarkovEstimate.per_period`); each is mapped through the setup's formula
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


def response_band(model: control.StateSpace, per_period: NDArray[np.float64], *,
                  setup: str, dt: float, controller: control.StateSpace | None = None,
                  denominator: NDArray[np.float64] | None = None, coverage: float = 2.0,
                  n_freq: int = 200) -> ResponseBand | None:
    """Band from per-period Markov estimates ``(k, L, 1, m)`` (``None`` when not SISO)."""
    if model.ninputs != 1 or model.noutputs != 1 or per_period.shape[0] < 2:
        return None
    k, L = per_period.shape[:2]
    f = np.logspace(np.log10(1.0 / (L * dt)), np.log10(0.45 / dt), n_freq)
    # per-period responses, lag axis first: (F, k, m) -> (k, m, F)
    H = markov_frequency_response(per_period[:, :, 0, :].swapaxes(0, 1), f,
                                  dt=dt).transpose(1, 2, 0)
    if setup == "command" and denominator is not None:
        S = markov_frequency_response(denominator[:, :L, 0, 0].T, f, dt=dt).T  # (k, F)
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
    return ResponseBand(frequency=f, magnitude=mag, lower=np.maximum(mag - coverage * se, 0.0),
                        upper=mag + coverage * se, std_error=se, mean_response=mean,
                        periods=int(k), coverage=float(coverage))

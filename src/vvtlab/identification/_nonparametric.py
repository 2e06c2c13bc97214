"""Nonparametric frequency-response estimate with coherence (Welch-averaged ETFE).

What MATLAB's ``tfestimate`` / ``spa`` / ``etfe`` and ControlSystemIdentification.jl's
``tfest(data)`` / ``coherence(data)`` give: the data's own frequency response, the
curve a parametric model is judged against (:meth:`Identification.plot` draws it).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from vvtlab._lazy import draw
from vvtlab._validate import check_choice, check_integer, check_number
from vvtlab.identification._data import as_2d, check_dt
from vvtlab.io import Summary, format_values

__all__ = ["FrequencyResponseEstimate", "estimate_frequency_response"]

Window = Literal["hann", "hamming", "boxcar"]
Detrend = Literal["constant", "linear", "none"]
WINDOWS = ("hann", "hamming", "boxcar")
#: A bin whose excitation cross-spectrum is below this fraction of the largest is
#: treated as not excited (rounding level of the DFT of an exactly zero harmonic).
UNEXCITED = 1e-10
DETRENDS = ("constant", "linear", "none")


@dataclass(frozen=True)
class FrequencyResponseEstimate:
    """Result of :func:`estimate_frequency_response`.

    Attributes
    ----------
    frequency : ndarray, shape (F,)
        Frequencies, Hz: the segment's DFT bins ``k / (segment dt)``, ``k >= 1``, up
        to the Nyquist frequency (the DC bin is left out: segments are detrended;
        so are bins the excitation does not reach, e.g. the even harmonics of an
        inverse PRBS analysed in whole periods).
    response : ndarray of complex, shape (F, p, m)
        Estimated frequency response ``G(e^{j 2 pi f dt})`` of ``u -> y``.
    coherence : ndarray, shape (F, p)
        Multiple coherence of each output with the excitation (the inputs, or
        ``reference``), 0..1: the fraction of the output's power explained
        linearly by it (ordinary magnitude-squared coherence for one input).
    dt : float
        Sample period, s.
    segment : int
        Samples per segment (frequency resolution ``1 / (segment dt)`` Hz).
    averages : int
        Number of segments averaged.
    window : str
        Segment window.
    excitation : str
        ``"input"`` (``H1 = S_uy / S_uu``) or ``"reference"`` (indirect closed-loop
        estimate ``S_ry / S_ru``).
    """

    frequency: NDArray[np.float64]
    response: NDArray[np.complex128]
    coherence: NDArray[np.float64]
    dt: float
    segment: int
    averages: int
    window: str
    excitation: str

    @property
    def magnitude_error(self) -> NDArray[np.float64]:
        """Normalized random error of ``|G|``, shape (F, p):
        ``sqrt((1 - C) / (2 n C))`` with ``C`` the coherence and ``n`` the averages
        (Bendat & Piersol, *Random Data*, 4th ed., eq. 9.90; exact for independent
        segments, optimistic by up to ~1.2x for 50 % overlapping Hann segments)."""
        c = np.clip(self.coherence, 1e-12, 1.0)
        return np.asarray(np.sqrt((1.0 - c) / (2.0 * self.averages * c)))

    def plot(self, **options: Any) -> Any:
        """Bode magnitude, phase and coherence (:func:`vvtlab.plotting.plot_frequency_estimate`;
        ``ax=`` three Axes, ``path=``, ``title=``, ``min_coherence=``); returns the Axes."""
        return draw("plot_frequency_estimate", self, **options)

    def _summary(self) -> Summary:
        f = self.frequency
        return Summary("FrequencyResponseEstimate", (
            ("frequencies", f"{f.size} from {f[0]:.4g} to {f[-1]:.4g} Hz"),
            ("shape (p, m)", f"{self.response.shape[1]} x {self.response.shape[2]}"),
            ("segments", f"{self.averages} of {self.segment} samples ({self.window})"),
            ("excitation", self.excitation),
            ("median coherence", format_values(np.median(self.coherence, axis=0)))))

    def __repr__(self) -> str:
        return self._summary().text()

    def _repr_html_(self) -> str:
        return self._summary().html()


def _spectra(a: NDArray[np.float64], b: NDArray[np.float64], fs: float, window: str,
             segment: int, overlap: int, detrend: Any
             ) -> tuple[NDArray[np.float64], NDArray[np.complex128]]:
    """``E[conj(A_j) B_k]`` for every column pair: ``(f, S)``, S shape (F, ja, kb)."""
    import scipy.signal as sig

    ja, kb = a.shape[1], b.shape[1]
    f: NDArray[np.float64] = np.zeros(0)
    out = []
    for j in range(ja):
        row = []
        for k in range(kb):
            f, s = sig.csd(a[:, j], b[:, k], fs=fs, window=window, nperseg=segment,
                           noverlap=overlap, detrend=detrend, scaling="density")
            row.append(s)
        out.append(np.stack(row, axis=-1))
    return f, np.stack(out, axis=1)


def estimate_frequency_response(u: ArrayLike, y: ArrayLike, *, dt: float,
                                segment: int | None = None, overlap: float = 0.5,
                                window: Window = "hann", detrend: Detrend = "constant",
                                reference: ArrayLike | None = None
                                ) -> FrequencyResponseEstimate:
    """Welch-averaged empirical transfer function estimate with coherence.

    Parameters
    ----------
    u : array_like, shape (N,) or (N, m)
        Input on the fast grid (``dt``).
    y : array_like, shape (N,) or (N, p)
        Output at the same samples.
    dt : float
        Sample period, s.
    segment : int, optional
        Samples per segment (frequency resolution ``1 / (segment dt)``).  Default
        ``2 N // 9``: eight segments with 50 % overlap (MATLAB ``tfestimate``).
        For periodic excitation (PRBS) a whole number of periods with
        ``window="boxcar"`` gives the exact response at the excited harmonics.
    overlap : float, optional
        Fraction of a segment shared with the next, ``0 <= overlap < 1``.
    window : {"hann", "hamming", "boxcar"}, optional
        Segment window.
    detrend : {"constant", "linear", "none"}, optional
        What is removed from each segment before its DFT.
    reference : array_like, shape (N,) or (N, m), optional
        Closed-loop data: an external excitation (the reference ``r``) uncorrelated
        with the noise.  The estimate is then ``S_ry S_ru^-1`` (indirect, unbiased by
        the feedback) instead of ``S_uy S_uu^-1`` (biased towards ``-1/K`` where the
        noise feeds back).

    Returns
    -------
    FrequencyResponseEstimate

    Raises
    ------
    ValueError
        Lengths that differ, a segment outside ``8 .. N``, an overlap outside
        ``[0, 1)``, fewer excitation channels in ``reference`` than inputs.

    Notes
    -----
    With ``S_xz(f) = E[conj(X(f)) Z(f)]`` the Welch-averaged cross spectra of
    windowed segments and ``x`` the excitation (``u``, or ``reference``), the
    estimate solves ``S_xy = S_xu G^T`` per frequency (the H1 estimator
    ``G = S_uy / S_uu`` for one input; L. Ljung, *System Identification*, 2nd ed.,
    §6.4; Bendat & Piersol eq. 9.57).  The multiple coherence
    ``C_i = S_xy,i^H S_xx^-1 S_xy,i / S_yy,ii`` is 1 for a noise-free linear map and
    falls where noise or nonlinearity dominates the output; the random error of
    ``|G|`` is then ``sqrt((1 - C) / (2 n C))`` for ``n`` averages
    (:attr:`FrequencyResponseEstimate.magnitude_error`).  The window's leakage
    biases the estimate where ``G`` changes within one bin (lightly damped modes):
    lengthen ``segment`` there.

    Examples
    --------
    >>> import numpy as np, scipy.signal as sig
    >>> from vvtlab.identification import estimate_frequency_response
    >>> u = np.random.default_rng(0).standard_normal(8192)
    >>> y = sig.lfilter([0.0, 0.5], [1.0, -0.5], u)  # G(z) = 0.5 / (z - 0.5)
    >>> est = estimate_frequency_response(u, y, dt=0.01)
    >>> z = np.exp(2j * np.pi * est.frequency * 0.01)
    >>> bool(np.max(np.abs(est.response[:, 0, 0] - 0.5 / (z - 0.5))) < 0.01)
    True
    >>> bool(est.coherence.min() > 0.99)
    True
    """
    d = check_dt(dt)
    U = as_2d(u, "estimate_frequency_response: u")
    Y = as_2d(y, "estimate_frequency_response: y")
    N = U.shape[0]
    if Y.shape[0] != N:
        raise ValueError(f"estimate_frequency_response: y has {Y.shape[0]} samples but u has "
                         f"{N}; they must be sampled together")
    check_choice(window, "estimate_frequency_response: window", WINDOWS)
    check_choice(detrend, "estimate_frequency_response: detrend", DETRENDS)
    seg = (max(8, 2 * N // 9) if segment is None else
           check_integer(segment, "estimate_frequency_response: segment", lo=8))
    if seg > N:
        raise ValueError(f"estimate_frequency_response: segment must be at most the record "
                         f"length {N}, got {seg}")
    ov = check_number(overlap, "estimate_frequency_response: overlap", lo=0.0, hi=1.0)
    if ov >= 1.0:
        raise ValueError(f"estimate_frequency_response: overlap must be < 1, got {ov}")
    nov = min(int(ov * seg), seg - 1)
    X = U
    excitation = "input"
    if reference is not None:
        X = as_2d(reference, "estimate_frequency_response: reference")
        if X.shape[0] != N:
            raise ValueError(f"estimate_frequency_response: reference has {X.shape[0]} "
                             f"samples but u has {N}")
        if X.shape[1] != U.shape[1]:
            raise ValueError(f"estimate_frequency_response: reference must have one channel "
                             f"per input ({U.shape[1]}), got {X.shape[1]}")
        excitation = "reference"
    dtr: Any = False if detrend == "none" else detrend
    fs = 1.0 / d
    f, Sxu = _spectra(X, U, fs, window, seg, nov, dtr)
    _, Sxy = _spectra(X, Y, fs, window, seg, nov, dtr)
    _, Syy = _spectra(Y, Y, fs, window, seg, nov, dtr)
    _, Sxx = _spectra(X, X, fs, window, seg, nov, dtr)
    # DC is detrended away; an unexcited bin (e.g. an even harmonic of an inverse PRBS
    # with whole-period segments) has no response to estimate: both are left out
    sv = np.linalg.svd(Sxu, compute_uv=False)
    keep = (f > 0) & (sv[:, -1] > UNEXCITED * max(float(sv[:, 0].max()), 1e-300))
    if not np.any(keep):
        raise ValueError("estimate_frequency_response: the excitation has no power at any "
                         "frequency (constant input?)")
    f, Sxu, Sxy, Syy, Sxx = f[keep], Sxu[keep], Sxy[keep], Syy[keep], Sxx[keep]
    # S_xy = S_xu G^T per frequency (x the excitation: u itself, or the reference)
    G = np.transpose(np.linalg.solve(Sxu, Sxy), (0, 2, 1))
    explained = np.einsum("fji,fjk,fki->fi", np.conj(Sxy), np.linalg.pinv(Sxx), Sxy).real
    power = np.real(np.einsum("fii->fi", Syy))
    coh = np.clip(np.divide(explained, power, out=np.zeros_like(explained),
                            where=power > 0), 0.0, 1.0)
    averages = 1 + (N - seg) // (seg - nov)
    return FrequencyResponseEstimate(frequency=np.asarray(f, dtype=float),
                                     response=np.asarray(G, dtype=complex),
                                     coherence=np.asarray(coh, dtype=float), dt=d,
                                     segment=seg, averages=int(averages), window=window,
                                     excitation=excitation)

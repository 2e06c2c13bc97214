"""Figures of identification results: the data's frequency response with coherence,
measured vs simulated output, residual correlations with their bands, and the
identified Bode plot with its band and the data estimate.

These back the ``.plot()`` methods of :class:`~vvtlab.identification.FrequencyResponseEstimate`,
:class:`~vvtlab.identification.Comparison`,
:class:`~vvtlab.identification.ResidualAnalysis` and
:class:`~vvtlab.identification.Identification`; matplotlib is imported lazily and no
backend is selected.  Each function takes ``ax=`` (or ``fig=``), returns the Figure and
saves it atomically when ``path`` is given.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from vvtlab.plotting._common import prepare_axes, save_figure

__all__ = ["plot_comparison", "plot_frequency_estimate", "plot_identification",
           "plot_residuals"]

Path = str | os.PathLike[str] | None


def _db(h: Any) -> Any:
    return 20 * np.log10(np.maximum(np.abs(h), 1e-300))


def _deg(h: Any) -> Any:
    return np.degrees(np.unwrap(np.angle(h)))


def plot_frequency_estimate(estimate: Any, *, output: int = 0, input: int = 0,
                            min_coherence: float | None = 0.5, path: Path = None,
                            title: str | None = None, ax: Any = None, fig: Any = None) -> Any:
    """Magnitude, phase and coherence of a nonparametric frequency-response estimate.

    Parameters
    ----------
    estimate : FrequencyResponseEstimate
        From :func:`vvtlab.identification.estimate_frequency_response`.
    output, input : int, optional
        The channel pair drawn (MIMO estimates).
    min_coherence : float or None, optional
        Frequencies with a lower coherence are drawn faded (the estimate is
        unreliable there); ``None`` draws all alike.
    path : path-like, optional
        Save the figure there.
    title : str, optional
        Figure title.
    ax : sequence of three matplotlib Axes, optional
        Magnitude, phase and coherence axes; or ``fig``, a Figure to add them to.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import numpy as np, scipy.signal as sig
    >>> from vvtlab.identification import estimate_frequency_response
    >>> from vvtlab.plotting import plot_frequency_estimate
    >>> u = np.random.default_rng(0).standard_normal(4096)
    >>> est = estimate_frequency_response(u, sig.lfilter([0, 0.5], [1, -0.5], u), dt=0.01)
    >>> len(plot_frequency_estimate(est).axes)
    3
    """
    f = np.asarray(estimate.frequency, dtype=float)
    h = np.asarray(estimate.response)[:, output, input]
    c = np.asarray(estimate.coherence)[:, output]
    fig, (a1, a2, a3) = prepare_axes(3, (7.5, 7.0), ax=ax, fig=fig,
                                     who="plot_frequency_estimate")
    good = np.ones(f.size, bool) if min_coherence is None else c >= float(min_coherence)
    mag, ph = _db(h), _deg(h)
    label = f"estimate ({estimate.averages} segments of {estimate.segment})"
    a1.semilogx(f, np.where(good, mag, np.nan), color="C0", label=label)
    a2.semilogx(f, np.where(good, ph, np.nan), color="C0")
    if not np.all(good):
        a1.semilogx(f, mag, color="C0", alpha=0.25, lw=0.8,
                    label=f"coherence < {min_coherence:g}")
        a2.semilogx(f, ph, color="C0", alpha=0.25, lw=0.8)
    err = np.asarray(estimate.magnitude_error)[:, output]
    lo = _db(np.abs(h) * np.maximum(1.0 - 2.0 * err, 1e-6))
    hi = _db(np.abs(h) * (1.0 + 2.0 * err))
    a1.fill_between(f, lo, hi, where=good, color="C0", alpha=0.2, lw=0,
                    label="±2 random errors (coherence)")
    a3.semilogx(f, c, color="C2")
    if min_coherence is not None:
        a3.axhline(float(min_coherence), color="0.5", ls=":", lw=0.8)
    a1.set_ylabel("magnitude, dB")
    a2.set_ylabel("phase, deg")
    a3.set_ylabel("coherence")
    a3.set_ylim(0.0, 1.05)
    a3.set_xlabel("frequency, Hz")
    for a in (a1, a2, a3):
        a.grid(True, which="both", alpha=0.3)
    a1.legend(fontsize=8)
    a1.set_title(title or f"Frequency-response estimate ({estimate.excitation} excitation)")
    save_figure(fig, path)
    return fig


def plot_comparison(comparison: Any, *, path: Path = None, title: str | None = None,
                    ax: Any = None, fig: Any = None) -> Any:
    """Measured against simulated (or predicted) output, one panel per output.

    Parameters
    ----------
    comparison : Comparison
        From :func:`vvtlab.identification.compare`.
    path : path-like, optional
        Save the figure there.
    title : str, optional
        Figure title.
    ax : matplotlib Axes, or a sequence of one per output, optional
        Where to draw; or ``fig``, a Figure to add them to.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import numpy as np, control
    >>> from vvtlab.identification import compare
    >>> from vvtlab.plotting import plot_comparison
    >>> g = control.ss(0.9, 1.0, 0.1, 0.0, 1.0)
    >>> u = np.random.default_rng(0).normal(size=200)
    >>> c = compare(g, u, control.forced_response(g, U=u).outputs, dt=1.0)
    >>> len(plot_comparison(c).axes)
    1
    """
    Y = np.asarray(comparison.measured, dtype=float)
    S = np.asarray(comparison.simulated, dtype=float)
    t = np.asarray(comparison.times, dtype=float)
    p = Y.shape[1]
    fig, axes = prepare_axes(p, (7.5, 2.6 + 1.6 * p), ax=ax, fig=fig, who="plot_comparison")
    what = "simulated" if comparison.horizon is None else f"{comparison.horizon}-step predicted"
    for i, a in enumerate(axes):
        a.plot(t, Y[:, i], color="0.3", lw=0.9, label="measured")
        a.plot(t, S[:, i], color="C1", lw=1.0,
               label=f"{what} (fit {float(comparison.fit[i]):.1f} %)")
        a.set_ylabel(f"output {i}" if p > 1 else "output")
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8, loc="upper right")
    axes[-1].set_xlabel("time, s")
    axes[0].set_title(title or "Measured and model output")
    save_figure(fig, path)
    return fig


def plot_residuals(analysis: Any, *, path: Path = None, title: str | None = None,
                   ax: Any = None, fig: Any = None) -> Any:
    """Residual autocorrelation and input-residual cross-correlation with 99 % bands.

    Parameters
    ----------
    analysis : ResidualAnalysis
        From :func:`vvtlab.identification.resid`.
    path : path-like, optional
        Save the figure there.
    title : str, optional
        Figure title.
    ax : sequence of two matplotlib Axes, optional
        Autocorrelation and cross-correlation axes; or ``fig``.

    Returns
    -------
    matplotlib.figure.Figure
        Top: ``r_e(k)``, ``k = 0 .. L``, with the white-residual band; bottom:
        ``r_eu(tau)``, ``tau = -L .. L``, with each pair's band (MATLAB ``resid``).

    Examples
    --------
    >>> import numpy as np, control
    >>> from vvtlab.identification import resid
    >>> from vvtlab.plotting import plot_residuals
    >>> g = control.ss(0.9, 1.0, 0.1, 0.0, 1.0)
    >>> rng = np.random.default_rng(0)
    >>> u = rng.normal(size=500)
    >>> y = np.ravel(control.forced_response(g, U=u).outputs) + 0.1 * rng.normal(size=500)
    >>> len(plot_residuals(resid(g, u, y, dt=1.0)).axes)
    2
    """
    auto = np.asarray(analysis.autocorrelation, dtype=float)
    cross = np.asarray(analysis.crosscorrelation, dtype=float)
    lags = np.asarray(analysis.lags)
    L = int(lags[-1])
    p, m = cross.shape[1], cross.shape[2]
    fig, (a1, a2) = prepare_axes(2, (7.5, 6.0), ax=ax, fig=fig, sharex=False,
                                 who="plot_residuals")
    for i in range(p):
        name = f"output {i}" if p > 1 else "residual"
        a1.stem(lags, auto[:, i], linefmt=f"C{i}-", markerfmt=f"C{i}o", basefmt=" ",
                label=name)
    b = float(analysis.auto_bound)
    a1.axhspan(-b, b, color="0.6", alpha=0.3, lw=0, label="99 % band (white)")
    verdict = "white" if analysis.white else "not white"
    a1.set_title(title or f"Residual analysis: {verdict}, "
                 f"{'independent of' if analysis.independent else 'correlated with'} "
                 "the input")
    a1.set_ylabel("autocorrelation")
    a1.set_xlabel("lag, samples")
    tau = np.arange(-L, L + 1)
    k = 0
    for i in range(p):
        for j in range(m):
            color = f"C{k}"
            name = f"e{i} vs u{j}" if p * m > 1 else "residual vs input"
            a2.plot(tau, cross[:, i, j], "o-", color=color, ms=3, lw=0.8, label=name)
            cb = float(analysis.cross_bound[i, j])
            a2.axhline(cb, color=color, ls="--", lw=0.8)
            a2.axhline(-cb, color=color, ls="--", lw=0.8)
            k += 1
    a2.set_ylabel("cross-correlation")
    a2.set_xlabel("lag tau, samples (e(t + tau) against u(t))")
    for a in (a1, a2):
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8, loc="upper right")
    save_figure(fig, path)
    return fig


def plot_identification(identification: Any, *, data: Any = None, f_min: float | None = None,
                        f_max: float | None = None, n: int = 400, path: Path = None,
                        title: str | None = None, ax: Any = None, fig: Any = None) -> Any:
    """Bode plot of an identified plant with its uncertainty band and the data's estimate.

    Parameters
    ----------
    identification : Identification
        From :func:`vvtlab.identify`; a MIMO plant draws every input/output pair
        (output ``i`` from input ``j`` labelled ``yi<-uj``, one colour each) with its
        band (:meth:`ResponseBand.pair`) on the same two charts.
    data : FrequencyResponseEstimate, optional
        The data's nonparametric estimate
        (:func:`vvtlab.identification.estimate_frequency_response`), drawn as points
        where its coherence is at least 0.5.
    f_min, f_max : float, optional
        Frequency range, Hz (default: from the data estimate's first bin, or 0.01 Hz,
        to the model's Nyquist frequency).
    n : int, optional
        Number of model frequencies.
    path : path-like, optional
        Save the figure there.
    title : str, optional
        Figure title.
    ax : sequence of two matplotlib Axes, optional
        Magnitude and phase axes; or ``fig``.

    Returns
    -------
    matplotlib.figure.Figure
        The identified plant (and its continuous equivalent when there is one), the
        per-period band of ``|G|`` (:attr:`Identification.band`) when there is one,
        and the data estimate.
    """
    from vvtlab.identification import frequency_response_hz

    model = identification.model
    p, m = model.noutputs, model.ninputs
    if data is not None and np.shape(data.response)[1:] != (p, m):
        raise ValueError(f"plot_identification: data must estimate the model's {p}x{m} "
                         f"response, got shape {np.shape(data.response)[1:]}")
    nyq = 0.5 / float(identification.dt)
    lo_default = 0.01
    if data is not None:
        lo_default = float(np.asarray(data.frequency)[0])
    fa = lo_default if f_min is None else float(f_min)
    fb = nyq * 0.999 if f_max is None else float(f_max)
    if not (0 < fa < fb):
        raise ValueError(f"plot_identification: need 0 < f_min < f_max, got {fa} and {fb}")
    f = np.logspace(np.log10(fa), np.log10(fb), n)
    fig, (a1, a2) = prepare_axes(2, (7.5, 6.0), ax=ax, fig=fig, who="plot_identification")
    H = frequency_response_hz(model, f)
    Hc = (frequency_response_hz(identification.continuous, f)
          if identification.continuous is not None else None)
    band = identification.band
    for k, (i, j) in enumerate((i, j) for i in range(p) for j in range(m)):
        # one colour per input/output pair; a SISO plant draws as before (C0, no pair tag)
        col, tag = f"C{k % 10}", ("" if p == m == 1 else f" y{i + 1}<-u{j + 1}")
        _draw_pair(a1, a2, f, H[:, i, j], None if Hc is None else Hc[:, i, j],
                   None if band is None else band.pair(i, j), data, i, j, col, tag,
                   identification.order)
    a1.set_ylabel("magnitude, dB")
    a2.set_ylabel("phase, deg")
    a2.set_xlabel("frequency, Hz")
    for a in (a1, a2):
        a.grid(True, which="both", alpha=0.3)
    a1.legend(fontsize=8)
    a1.set_title(title or f"Identified plant ({identification.setup} setup, "
                 f"{identification.method} estimator)")
    save_figure(fig, path)
    return fig


def _draw_pair(a1: Any, a2: Any, f: Any, h: Any, hc: Any, band: Any, data: Any, i: int,
               j: int, col: str, tag: str, order: int) -> None:
    """One input/output pair of :func:`plot_identification` on the magnitude and phase."""
    a1.semilogx(f, _db(h), color=col, label=f"identified{tag} (order {order})")
    a2.semilogx(f, _deg(h), color=col)
    if hc is not None:
        a1.semilogx(f, _db(hc), color=col, ls="--", lw=0.8, label=f"continuous (d2c){tag}")
    if band is not None:
        fbnd = np.asarray(band.frequency, dtype=float)
        sel = (fbnd >= f[0]) & (fbnd <= f[-1])
        a1.fill_between(fbnd[sel], _db(np.asarray(band.lower)[sel]),
                        _db(np.asarray(band.upper)[sel]), color=col, alpha=0.2, lw=0,
                        label=f"band{tag} ±{band.coverage:g} s.e. ({band.periods} periods)")
    if data is not None:
        fd = np.asarray(data.frequency, dtype=float)
        hd = np.asarray(data.response)[:, i, j]
        ok = (np.asarray(data.coherence)[:, i] >= 0.5) & (fd >= f[0]) & (fd <= f[-1])
        a1.semilogx(fd[ok], _db(hd[ok]), ".", color="C3" if not tag else col, ms=3,
                    label=f"data estimate{tag} (coherence ≥ 0.5)")
        ph = np.degrees(np.angle(hd))
        # the model's phase branch: the data's wrapped phase moved by whole turns
        ref = np.interp(fd, f, _deg(h))
        ph = ph + 360.0 * np.round((ref - ph) / 360.0)
        a2.semilogx(fd[ok], ph[ok], ".", color="C3" if not tag else col, ms=3)

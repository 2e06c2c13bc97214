"""Identification figures: Markov singular values, Bode and step comparisons.

matplotlib is imported lazily and no backend is selected; each function draws on the
caller's ``ax`` (or ``fig``) or on a new ``matplotlib.figure.Figure``, returns the
figure, and saves it atomically when ``path`` is given.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

import numpy as np

from vvtlab.plotting._common import prepare_axes, save_figure

__all__ = ["plot_bode_comparison", "plot_singular_values", "plot_step_comparison"]

_save = save_figure


def plot_singular_values(singular_values: Any, *, chosen: int | None = None,
                         suggested: int | None = None, max_shown: int = 30,
                         path: str | os.PathLike[str] | None = None,
                         title: str | None = None, ax: Any = None) -> Any:
    """Order-selection chart: sorted eigenvalues of the COVER data matrix (Fig. 3-13).

    Parameters
    ----------
    singular_values : array_like or Identification
        Decreasing values (or an :class:`~vvtlab.identification.Identification`,
        whose ``singular_values``, ``order`` and ``suggested_order`` are used).
    chosen, suggested : int, optional
        Orders to mark.
    max_shown : int, optional
        Number of values drawn.
    path : path-like, optional
        Save the figure there (PNG, SVG, PDF by extension).
    title : str, optional
        Figure title.
    ax : matplotlib.axes.Axes, optional
        Draw there (e.g. inline in a notebook) instead of on a new figure.

    Returns
    -------
    matplotlib.figure.Figure
        One dot per state on a log axis; the largest gap marks the suggested order.
    """
    if hasattr(singular_values, "singular_values"):
        ident = singular_values
        chosen = ident.order if chosen is None else chosen
        suggested = ident.suggested_order if suggested is None else suggested
        singular_values = ident.singular_values
    s = np.asarray(singular_values, dtype=float).ravel()
    if s.size == 0:
        raise ValueError("singular_values must not be empty")
    s = s[:max_shown]
    s = np.maximum(s / s[0], 1e-18) if s[0] > 0 else np.full_like(s, 1e-18)
    fig, (ax,) = prepare_axes(1, (6.5, 4.0), ax=ax, who="plot_singular_values")
    k = np.arange(1, s.size + 1)
    ax.semilogy(k, s, "o", color="C0", label="data-matrix eigenvalues (normalized)")
    if suggested is not None and 1 <= suggested <= s.size:
        ax.axvline(suggested + 0.5, color="C1", ls="--", label=f"largest gap: order {suggested}")
    if chosen is not None and 1 <= chosen <= s.size and chosen != suggested:
        ax.axvline(chosen + 0.5, color="C2", ls=":", label=f"chosen order {chosen}")
    ax.set_xlabel("state index")
    ax.set_ylabel("eigenvalue / largest")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title or "q-Markov COVER order selection")
    _save(fig, path)
    return fig


def _resp(model: Any, f: np.ndarray) -> np.ndarray:
    from vvtlab.identification import frequency_response_hz

    return frequency_response_hz(model, f)[:, 0, 0]


def plot_bode_comparison(models: Mapping[str, Any], *, f_min: float = 0.01,
                         f_max: float | None = None, n: int = 400,
                         path: str | os.PathLike[str] | None = None,
                         title: str | None = None, ax: Any = None, fig: Any = None,
                         band: Any = None) -> Any:
    """Bode magnitude and phase of several SISO models on one chart.

    Parameters
    ----------
    models : mapping of str to control.StateSpace / TransferFunction
        Label -> model (continuous or discrete; discrete ones are drawn up
        to their Nyquist frequency).
    f_min, f_max : float, optional
        Frequency range, Hz (``f_max`` defaults to the smallest Nyquist
        frequency, or 100 Hz).
    n : int, optional
        Number of frequencies.
    path : path-like, optional
        Save the figure there.
    title : str, optional
        Figure title.
    ax : sequence of two matplotlib Axes, optional
        Magnitude and phase axes to draw on; or ``fig``, a Figure to add them to.
    band : ResponseBand, optional
        Uncertainty band of the identified magnitude
        (:attr:`Identification.band`), shaded on the magnitude chart.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if not models:
        raise ValueError("models must hold at least one model")
    nyq = [0.5 / float(m.dt) for m in models.values() if m.dt]
    fmax = float(f_max) if f_max is not None else (min(nyq) * 0.999 if nyq else 100.0)
    if not (0 < f_min < fmax):
        raise ValueError(f"need 0 < f_min < f_max, got {f_min} and {fmax}")
    f = np.logspace(np.log10(f_min), np.log10(fmax), n)
    fig, (ax1, ax2) = prepare_axes(2, (7.5, 6.0), ax=ax, fig=fig, who="plot_bode_comparison")
    for label, mdl in models.items():
        if mdl.ninputs != 1 or mdl.noutputs != 1:
            raise ValueError(f"plot_bode_comparison: model {label!r} is not SISO")
        h = _resp(mdl, f)
        ax1.semilogx(f, 20 * np.log10(np.maximum(np.abs(h), 1e-300)), label=label)
        ax2.semilogx(f, np.degrees(np.unwrap(np.angle(h))), label=label)
    if band is not None and band.mimo:
        raise ValueError("plot_bode_comparison: band is a MIMO band (per input/output "
                         "pair); pass one pair, band.pair(output, input)")
    if band is not None:
        fb = np.asarray(band.frequency, dtype=float)
        sel = (fb >= f[0]) & (fb <= f[-1])
        lo = 20 * np.log10(np.maximum(np.asarray(band.lower, dtype=float)[sel], 1e-300))
        hi = 20 * np.log10(np.maximum(np.asarray(band.upper, dtype=float)[sel], 1e-300))
        ax1.fill_between(fb[sel], lo, hi, color="0.6", alpha=0.35, lw=0,
                         label=f"band ±{band.coverage:g} s.e. ({band.periods} periods)")
    ax1.set_ylabel("magnitude, dB")
    ax2.set_ylabel("phase, deg")
    ax2.set_xlabel("frequency, Hz")
    for a in (ax1, ax2):
        a.grid(True, which="both", alpha=0.3)
    ax1.legend(fontsize=8)
    ax1.set_title(title or "Bode comparison")
    _save(fig, path)
    return fig


def plot_step_comparison(models: Mapping[str, Any], *, t_final: float = 2.0,
                         path: str | os.PathLike[str] | None = None,
                         title: str | None = None, ax: Any = None) -> Any:
    """Unit-step responses of several SISO models on one chart.

    Parameters
    ----------
    models : mapping of str to control.StateSpace / TransferFunction
        Label -> model (continuous or discrete).
    t_final : float, optional
        Duration, s.
    path : path-like, optional
        Save the figure there.
    title : str, optional
        Figure title.
    ax : matplotlib.axes.Axes, optional
        Draw there (e.g. inline in a notebook) instead of on a new figure.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import control

    if not models:
        raise ValueError("models must hold at least one model")
    if not (np.isfinite(t_final) and t_final > 0):
        raise ValueError(f"t_final must be a positive duration in s, got {t_final!r}")
    fig, (ax,) = prepare_axes(1, (7.0, 4.0), ax=ax, who="plot_step_comparison")
    for label, mdl in models.items():
        if mdl.dt:
            t = np.arange(0.0, t_final + float(mdl.dt) / 2, float(mdl.dt))
            resp = control.step_response(mdl, T=t)
            ax.step(resp.time, np.asarray(resp.outputs).ravel(), where="post", label=label)
        else:
            t = np.linspace(0.0, t_final, 1000)
            resp = control.step_response(mdl, T=t)
            ax.plot(resp.time, np.asarray(resp.outputs).ravel(), label=label)
    ax.set_xlabel("time, s")
    ax.set_ylabel("step response")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title or "Step comparison")
    _save(fig, path)
    return fig

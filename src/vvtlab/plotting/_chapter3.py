"""Figures of the chapter-3 reproduction items (matplotlib imported lazily, no backend set).

Each function draws one figure from plain arrays (into ``fig=`` if given), saves it
atomically when ``path`` is given and returns the figure; the reproduction items
(:mod:`vvtlab.experiments._items.chapter3`) compute the data.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from vvtlab.plotting._common import new_figure, save_figure

__all__ = ["plot_bode_curves", "plot_order_selection", "plot_step_curves"]


def _figure(nrows: int, figsize: tuple[float, float], fig: Any = None) -> tuple[Any, Any]:
    fig = new_figure(figsize) if fig is None else fig
    axes = fig.subplots(nrows, 1, sharex=True, squeeze=False)[:, 0]
    return fig, axes


def _save(fig: Any, path: str | os.PathLike[str] | None) -> Any:
    save_figure(fig, path)
    return fig


def plot_bode_curves(frequencies: ArrayLike, curves: Mapping[str, ArrayLike], *,
                     path: str | os.PathLike[str] | None = None, title: str = "",
                     styles: Mapping[str, str] | None = None, fig: Any = None) -> Any:
    """Bode magnitude (dB) and phase (°) of several complex frequency responses.

    Parameters
    ----------
    frequencies : array_like, shape (F,)
        Frequencies, Hz.
    curves : mapping label -> array_like of complex, shape (F,)
        Frequency responses.
    path : path-like, optional
        Output file (PNG), written atomically.
    title : str
        Figure title.
    styles : mapping label -> matplotlib format string, optional
    fig : matplotlib.figure.Figure, optional
        Draw into this (empty) figure instead of a new one.

    Returns
    -------
    matplotlib.figure.Figure
    """
    f = np.asarray(frequencies, dtype=float)
    fig, (ax1, ax2) = _figure(2, (8.0, 6.0), fig)
    for label, h in curves.items():
        hh = np.asarray(h, dtype=complex).reshape(-1)
        fmt = (styles or {}).get(label, "-")
        ax1.semilogx(f, 20 * np.log10(np.maximum(np.abs(hh), 1e-300)), fmt, label=label)
        ax2.semilogx(f, np.degrees(np.unwrap(np.angle(hh))), fmt, label=label)
    ax1.set_ylabel("magnitude, dB")
    ax2.set_ylabel("phase, °")
    ax2.set_xlabel("frequency, Hz")
    ax1.grid(True, which="both", alpha=0.3)
    ax2.grid(True, which="both", alpha=0.3)
    ax1.legend(fontsize=8)
    if title:
        ax1.set_title(title)
    return _save(fig, path)


def plot_order_selection(values: Mapping[str, ArrayLike], *,
                         path: str | os.PathLike[str] | None = None, n_show: int = 10,
                         title: str = "", fig: Any = None) -> Any:
    """Data-matrix eigenvalues in decreasing order, one marker per state (thesis Fig. 3-13).

    Parameters
    ----------
    values : mapping label -> array_like, shape (k,)
        Eigenvalues of the COVER data matrix (decreasing).
    path : path-like, optional
        Output file (PNG).
    n_show : int
        How many to plot.
    title : str
    fig : matplotlib.figure.Figure, optional
        Draw into this (empty) figure instead of a new one.
    """
    fig, (ax,) = _figure(1, (7.0, 4.0), fig)
    for label, v in values.items():
        vv = np.asarray(v, dtype=float)[:n_show]
        ax.semilogy(np.arange(1, vv.size + 1), np.maximum(vv, 1e-300), "o-", label=label)
    ax.set_xlabel("state index")
    ax.set_ylabel("data-matrix eigenvalue")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    if title:
        ax.set_title(title)
    return _save(fig, path)


def plot_step_curves(t: ArrayLike, curves: Mapping[str, ArrayLike], *,
                     path: str | os.PathLike[str] | None = None, reference: ArrayLike | None = None,
                     commands: Mapping[str, ArrayLike] | None = None, title: str = "",
                     ylabel: str = "cam phase, °CA",
                     times: Mapping[str, ArrayLike] | None = None,
                     labels: Sequence[str] = (), fig: Any = None) -> Any:
    """Step responses (and optionally the commands) of several runs on one time axis.

    Parameters
    ----------
    t : array_like, shape (N,)
        Time, s (shared by every curve unless ``times`` gives one per label).
    curves : mapping label -> array_like, shape (N,)
        Responses.
    path : path-like, optional
        Output file (PNG).
    reference : array_like, shape (N,), optional
        Reference drawn in black.
    commands : mapping label -> array_like, optional
        Commands, drawn in a second panel (control effort, Fig. 3-24).
    title, ylabel : str
    times : mapping label -> array_like, optional
        Per-curve time vectors.
    labels : sequence of str
        Unused; reserved for ordering.
    fig : matplotlib.figure.Figure, optional
        Draw into this (empty) figure instead of a new one.
    """
    del labels
    tt = np.asarray(t, dtype=float)
    fig, axes = _figure(2 if commands else 1, (9.0, 6.0 if commands else 4.0), fig)
    ax = axes[0]
    if reference is not None:
        ax.step(tt, np.asarray(reference, dtype=float), where="post", color="k", lw=1,
                label="reference")
    for label, y in curves.items():
        tx = tt if times is None or label not in times else np.asarray(times[label], float)
        ax.plot(tx, np.asarray(y, dtype=float), lw=1.1, label=label)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    if title:
        ax.set_title(title)
    if commands:
        for label, u in commands.items():
            axes[1].plot(tt, np.asarray(u, dtype=float), lw=1.0, label=label)
        axes[1].set_ylabel("command, V")
        axes[1].grid(True, alpha=0.3)
        axes[1].legend(fontsize=8)
    axes[-1].set_xlabel("time, s")
    return _save(fig, path)

"""Comparison figures for judged claims: s-plane pole-zero maps and grouped metric bars.

matplotlib is imported lazily and no backend is selected; each function draws on the
caller's ``ax`` or on a new ``matplotlib.figure.Figure``, returns the figure, and saves it
atomically when ``path`` is given.  The data (poles, zeros, metric values) are computed
by the caller.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from vvtlab.plotting._common import prepare_axes, save_figure

__all__ = ["plot_metric_bars", "plot_pole_zero_map"]


def plot_pole_zero_map(maps: Mapping[str, tuple[ArrayLike, ArrayLike]], *,
                       circles: Mapping[str, float] | None = None,
                       limit: float | None = None,
                       path: str | os.PathLike[str] | None = None,
                       title: str | None = None, ax: Any = None) -> Any:
    """s-plane poles (×) and zeros (○) of several models on one chart.

    Parameters
    ----------
    maps : mapping label -> (poles, zeros)
        Continuous-time poles and zeros, rad/s (complex arrays).
    circles : mapping label -> float, optional
        Frequencies drawn as dashed circles ``|s| = r`` (rad/s), e.g. the
        engine-cycle frequency.
    limit : float, optional
        Half-width of the square shown, rad/s (default: fit every point).
    path : path-like, optional
        Save the figure there.
    title : str, optional
        Figure title.
    ax : matplotlib.axes.Axes, optional
        Draw there instead of on a new figure.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> fig = plot_pole_zero_map({"G": ([-1 + 2j, -1 - 2j], [3.0])}, circles={"1 rad/s": 1})
    >>> len(fig.axes)
    1
    """
    if not maps:
        raise ValueError("plot_pole_zero_map: maps must hold at least one model")
    fig, (ax,) = prepare_axes(1, (6.5, 6.0), ax=ax, who="plot_pole_zero_map")
    for k, (label, (poles, zeros)) in enumerate(maps.items()):
        p = np.asarray(poles, dtype=complex).ravel()
        z = np.asarray(zeros, dtype=complex).ravel()
        ax.plot(p.real, p.imag, "x", color=f"C{k}", ms=9, mew=2, label=f"{label}: poles")
        ax.plot(z.real, z.imag, "o", color=f"C{k}", mfc="none", ms=9, mew=1.5,
                label=f"{label}: zeros")
    th = np.linspace(0.0, 2 * np.pi, 361)
    for k, (label, r) in enumerate((circles or {}).items()):
        ax.plot(r * np.cos(th), r * np.sin(th), "--", color="0.4" if k == 0 else f"C{k + 5}",
                lw=1, label=label)
    ax.axhline(0.0, color="k", lw=0.5)
    ax.axvline(0.0, color="k", lw=0.5)
    if limit is not None:
        lim = float(limit)
        if not np.isfinite(lim) or lim <= 0:
            raise ValueError(f"plot_pole_zero_map: limit must be a positive number, got {limit!r}")
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
    ax.set_xlabel("real, rad/s")
    ax.set_ylabel("imaginary, rad/s")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title(title or "Pole-zero map")
    save_figure(fig, path)
    return fig


def plot_metric_bars(groups: Mapping[str, Mapping[str, float]], *, ylabel: str,
                     path: str | os.PathLike[str] | None = None,
                     title: str | None = None, ax: Any = None) -> Any:
    """Grouped bars: one group per condition, one bar per series (controller).

    Parameters
    ----------
    groups : mapping condition -> (mapping series -> value)
        Values to draw; a series missing from a group leaves its place empty, a
        NaN value (a step that never settled) is marked "n/a".
    ylabel : str
        Axis label (the metric and its unit).
    path : path-like, optional
        Save the figure there.
    title : str, optional
        Figure title.
    ax : matplotlib.axes.Axes, optional
        Draw there instead of on a new figure.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> fig = plot_metric_bars({"900 rpm": {"PI": 0.8, "OCC": 0.5}}, ylabel="effort, V")
    >>> len(fig.axes)
    1
    """
    if not groups:
        raise ValueError("plot_metric_bars: groups must hold at least one condition")
    series: list[str] = []
    for g in groups.values():
        series += [s for s in g if s not in series]
    fig, (ax,) = prepare_axes(1, (max(6.0, 1.6 * len(groups) + 2.0), 4.0), ax=ax,
                              who="plot_metric_bars")
    width = 0.8 / max(1, len(series))
    x = np.arange(len(groups), dtype=float)
    for k, name in enumerate(series):
        vals = np.array([float(g.get(name, np.nan)) for g in groups.values()])
        have = np.array([name in g for g in groups.values()])
        xs = x - 0.4 + (k + 0.5) * width
        ok = np.isfinite(vals)
        ax.bar(xs[ok], vals[ok], width=width, color=f"C{k}", label=name)
        for xi in xs[have & ~ok]:
            ax.text(xi, 0.0, "n/a", ha="center", va="bottom", fontsize=7, rotation=90)
    ax.set_xticks(x)
    ax.set_xticklabels(list(groups), fontsize=8)
    ax.set_ylabel(ylabel)
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title or ylabel)
    save_figure(fig, path)
    return fig

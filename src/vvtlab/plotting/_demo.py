"""Figures of the demo and reports: several closed-loop runs on one chart."""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

from vvtlab.plotting._common import prepare_axes, save_figure

__all__ = ["plot_runs"]


def plot_runs(runs: Mapping[str, Any], *, path: str | os.PathLike[str] | None = None,
              title: str | None = None, effort: bool = True, ax: Any = None,
              fig: Any = None) -> Any:
    """Overlay closed-loop runs (:class:`vvtlab.simulation.SimulationResult`).

    Parameters
    ----------
    runs : mapping of str to SimulationResult
        Label -> run; all single-channel.
    path : path-like, optional
        Save the figure there (written atomically).
    title : str, optional
        Figure title.
    effort : bool
        Add a lower panel with the applied command (control effort).
    ax : matplotlib Axes (or two with ``effort``), optional
        Axes to draw on; or ``fig``, a Figure to add them to.

    Returns
    -------
    matplotlib.figure.Figure
        Upper panel: reference and measured cam phase (°CA); lower panel:
        command (V).
    """
    if not runs:
        raise ValueError("runs must hold at least one simulation result")
    fig, axes = prepare_axes(2 if effort else 1, (8.0, 6.0 if effort else 3.8), ax=ax, fig=fig,
                             who="plot_runs")
    first = next(iter(runs.values()))
    axes[0].plot(first.time, first.reference, "k--", lw=1.0, label="reference")
    for label, res in runs.items():
        axes[0].plot(res.time, res.measured, lw=1.2, label=f"{label} (measured)")
        if effort:
            axes[1].plot(res.time, res.command, lw=1.0, label=label)
    axes[0].set_ylabel("cam phase, °CA")
    axes[0].legend(fontsize=8)
    axes[0].grid(True, alpha=0.3)
    if effort:
        axes[1].set_ylabel("command, V")
        axes[1].grid(True, alpha=0.3)
        axes[1].legend(fontsize=8)
    axes[-1].set_xlabel("time, s")
    axes[0].set_title(title or "closed-loop runs")
    save_figure(fig, path)
    return fig

"""Figures of simulation runs (matplotlib imported lazily; no backend is selected)."""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from vvtlab.plotting._common import prepare_axes, save_figure

__all__ = ["plot_simulation"]


def plot_simulation(result: Any, *, path: str | os.PathLike[str] | None = None,
                    title: str | None = None, show_events: bool = True, ax: Any = None,
                    fig: Any = None) -> Any:
    """Plot a :class:`vvtlab.simulation.SimulationResult`: phase and command.

    Parameters
    ----------
    result : SimulationResult
        A run from :func:`vvtlab.simulate`.
    path : path-like, optional
        Save the figure there (format from the extension, written atomically).
    title : str, optional
        Figure title.
    show_events : bool
        Mark the cam samples (crank events) on the phase panel.
    ax : sequence of two matplotlib Axes, optional
        Phase and command axes to draw on; or ``fig``, a Figure to add them to.

    Returns
    -------
    matplotlib.figure.Figure
        Upper panel: reference, measured (held, quantized) and true phase, °CA;
        lower panel: applied command (and the unsaturated controller output
        where it differs).
    """
    for attr in ("time", "reference", "measured", "phase", "command"):
        if not hasattr(result, attr):
            raise TypeError(f"plot_simulation: result must be a SimulationResult, "
                            f"got {type(result).__name__}")
    fig, (ax1, ax2) = prepare_axes(2, (9.0, 6.0), ax=ax, fig=fig, who="plot_simulation")
    t = np.asarray(result.time)

    def cols(a: Any) -> np.ndarray:
        a = np.asarray(a, dtype=float)
        return a[:, None] if a.ndim == 1 else a

    ph, me = cols(result.phase), cols(result.measured)
    for j in range(ph.shape[1]):
        sfx = "" if ph.shape[1] == 1 else f" {j + 1}"
        if result.closed_loop:
            ax1.step(t, cols(result.reference)[:, j], where="post", color="k", lw=1,
                     label=f"reference{sfx}")
        ax1.plot(t, ph[:, j], lw=1.2, label=f"true phase{sfx}")
        ax1.step(t, me[:, j], where="post", lw=0.8, alpha=0.8, label=f"measured{sfx}")
        if show_events and np.size(result.event_times) <= 2000:
            ev = cols(result.event_measured)
            ax1.plot(result.event_times, ev[:, j], ".", ms=2.5, color="0.4")
    ax1.set_ylabel("cam phase (°CA)")
    ax1.legend(loc="best", fontsize=8)
    ax1.grid(alpha=0.3)
    u, raw = cols(result.command), cols(result.controller_output)
    for j in range(u.shape[1]):
        sfx = "" if u.shape[1] == 1 else f" {j + 1}"
        ax2.step(t, u[:, j], where="post", lw=1, label=f"command{sfx}")
        if not np.allclose(raw[:, j], u[:, j]):
            ax2.step(t, raw[:, j], where="post", lw=0.6, ls=":",
                     label=f"unsaturated{sfx}")
    ax2.set_xlabel("time (s)")
    unit = str(getattr(result, "metadata", {}).get("command_unit") or "unknown unit")
    ax2.set_ylabel(f"command ({unit})")
    ax2.legend(loc="best", fontsize=8)
    ax2.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    save_figure(fig, path)
    return fig

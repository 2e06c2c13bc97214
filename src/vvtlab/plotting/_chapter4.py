"""Figures of the thesis's chapter 4 reproduction (EVVT); matplotlib imported lazily.

Each function draws one figure from plain data (simulation results, complex
frequency responses, tables) and, given ``path``, saves it atomically (format
from the extension).  They return the ``matplotlib.figure.Figure``; ``fig=`` (an
empty Figure, e.g. a notebook's) is drawn into instead of a new one.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from vvtlab.plotting._common import new_figure, save_figure

__all__ = ["plot_frequency_table", "plot_identified_bode", "plot_transitions",
           "plot_viscosity"]


def _figure(size: tuple[float, float], fig: Any = None) -> Any:
    return new_figure(size) if fig is None else fig


def _save(fig: Any, path: str | os.PathLike[str] | None, title: str | None) -> Any:
    if title:
        fig.suptitle(title)
    save_figure(fig, path, dpi=100)
    return fig


def plot_transitions(groups: Mapping[str, Mapping[str, Any]], *,
                     path: str | os.PathLike[str] | None = None,
                     title: str | None = None,
                     xlim: tuple[float, float] | None = None, fig: Any = None) -> Any:
    """Reference and true cam phase of several controllers, one panel per group.

    Parameters
    ----------
    groups : mapping ``panel title -> {controller name: SimulationResult}``
        Runs of :func:`vvtlab.simulate` on the same reference within a panel.
    path : path-like, optional
        Save the figure there.
    title : str, optional
    xlim : (float, float), optional
        Time window shown, s (default: the whole run).

    Returns
    -------
    matplotlib.figure.Figure
        One row per group: reference (black, steps) and each run's true phase (°CA)
        against time (s).
    """
    if not groups:
        raise ValueError("plot_transitions: groups must not be empty")
    fig = _figure((9.0, 2.8 * len(groups)), fig)
    axes = np.atleast_1d(fig.subplots(len(groups), 1))
    for ax, (name, runs) in zip(axes, groups.items(), strict=True):
        first = True
        for label, res in runs.items():
            for attr in ("time", "reference", "phase"):
                if not hasattr(res, attr):
                    raise TypeError(f"plot_transitions: {label!r} must be a SimulationResult, "
                                    f"got {type(res).__name__}")
            t = np.asarray(res.time)
            if first:
                ax.step(t, np.asarray(res.reference), where="post", color="k", lw=1,
                        label="reference")
                first = False
            ax.plot(t, np.asarray(res.phase), lw=1.2, label=label)
        ax.set_title(name, fontsize=10)
        if xlim is not None:
            ax.set_xlim(*xlim)
        ax.set_ylabel("cam phase (°CA)")
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time (s)")
    return _save(fig, path, title)


def plot_identified_bode(frequencies: Sequence[float] | np.ndarray,
                         curves: Mapping[str, Mapping[str, np.ndarray]], *,
                         path: str | os.PathLike[str] | None = None,
                         title: str | None = None, fig: Any = None) -> Any:
    """Bode magnitude and phase of several models, one column per operating point.

    Parameters
    ----------
    frequencies : array (F,)
        Hz.
    curves : mapping ``column title -> {label: complex response (F,)}``
    path, title : see :func:`plot_transitions`.

    Returns
    -------
    matplotlib.figure.Figure
        Upper row |G| (log scale), lower row phase (°, unwrapped).
    """
    f = np.asarray(frequencies, dtype=float)
    if f.ndim != 1 or f.size < 2:
        raise ValueError("plot_identified_bode: frequencies must be a 1-D array of >= 2 Hz values")
    fig = _figure((4.5 * max(len(curves), 1), 6.0), fig)
    axes = np.asarray(fig.subplots(2, len(curves), squeeze=False))
    for j, (name, lines) in enumerate(curves.items()):
        for label, g in lines.items():
            g = np.asarray(g, dtype=complex)
            if g.shape != f.shape:
                raise ValueError(f"plot_identified_bode: {label!r} must have shape {f.shape}")
            axes[0, j].loglog(f, np.abs(g), label=label)
            axes[1, j].semilogx(f, np.degrees(np.unwrap(np.angle(g))), label=label)
        axes[0, j].set_title(name, fontsize=10)
        axes[0, j].set_ylabel("|G| (°CA/rpm)")
        axes[1, j].set_ylabel("phase (°)")
        axes[1, j].set_xlabel("frequency (Hz)")
        for ax in axes[:, j]:
            ax.grid(alpha=0.3, which="both")
        axes[0, j].legend(fontsize=8)
    return _save(fig, path, title)


def plot_frequency_table(frequencies: Sequence[float],
                         got: Mapping[tuple[str, int], Sequence[tuple[float, float]]],
                         thesis: Mapping[tuple[str, int], Sequence[tuple[float, float]]], *,
                         path: str | os.PathLike[str] | None = None,
                         title: str | None = None, fig: Any = None) -> Any:
    """Closed-loop gain and phase lag per frequency: vvtlab (lines) vs thesis (markers).

    Parameters
    ----------
    frequencies : sequence of float, Hz
    got, thesis : mapping ``(controller, rpm) -> [(gain, lag °) per frequency]``
    path, title : see :func:`plot_transitions`.

    Returns
    -------
    matplotlib.figure.Figure
        Columns: engine speeds; rows: gain, phase lag.
    """
    f = np.asarray(frequencies, dtype=float)
    speeds = sorted({k[1] for k in got})
    fig = _figure((4.5 * max(len(speeds), 1), 6.0), fig)
    axes = np.asarray(fig.subplots(2, len(speeds), squeeze=False))
    for (name, rpm), vals in got.items():
        j = speeds.index(rpm)
        v = np.asarray(vals, dtype=float)
        if v.shape != (f.size, 2):
            raise ValueError(f"plot_frequency_table: {(name, rpm)!r} must be {f.size} pairs")
        line = axes[0, j].semilogx(f, v[:, 0], label=f"{name} vvtlab")[0]
        axes[1, j].semilogx(f, v[:, 1], color=line.get_color(), label=f"{name} vvtlab")
        if (name, rpm) in thesis:
            th = np.asarray(thesis[name, rpm], dtype=float)
            axes[0, j].semilogx(f, th[:, 0], "o", color=line.get_color(), mfc="none",
                                label=f"{name} thesis")
            axes[1, j].semilogx(f, th[:, 1], "o", color=line.get_color(), mfc="none",
                                label=f"{name} thesis")
    for j, rpm in enumerate(speeds):
        axes[0, j].set_title(f"{rpm} rpm", fontsize=10)
        axes[0, j].set_ylabel("gain")
        axes[1, j].set_ylabel("phase lag (°)")
        axes[1, j].set_xlabel("frequency (Hz)")
        for ax in axes[:, j]:
            ax.grid(alpha=0.3, which="both")
        axes[0, j].legend(fontsize=8)
    return _save(fig, path, title)


def plot_viscosity(runs: Mapping[str, Any], rpm_per_unit: float, *,
                   path: str | os.PathLike[str] | None = None,
                   title: str | None = None, fig: Any = None) -> Any:
    """Step response and motor speed above half engine speed per oil (thesis Fig. 4-14).

    Parameters
    ----------
    runs : mapping ``oil -> SimulationResult`` recorded with ``record_states=True``
        on :class:`vvtlab.plants.EVVTBench` (state column 1: speed difference, rpm).
    rpm_per_unit : float
        rpm per normalized unit of Fig. 4-14.
    path, title : see :func:`plot_transitions`.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = _figure((9.0, 6.0), fig)
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    first = True
    for oil, res in runs.items():
        if getattr(res, "states", None) is None:
            raise ValueError(f"plot_viscosity: run {oil!r} has no recorded states")
        t = np.asarray(res.time)
        if first:
            ax1.step(t, np.asarray(res.reference), where="post", color="k", lw=1,
                     label="reference")
            first = False
        ax1.plot(t, np.asarray(res.phase), label=oil)
        ax2.plot(t, np.asarray(res.states)[:, 1] / float(rpm_per_unit), label=oil)
    ax1.set_ylabel("cam phase (°CA)")
    ax2.set_ylabel("motor − half engine speed (units)")
    ax2.set_xlabel("time (s)")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    return _save(fig, path, title)

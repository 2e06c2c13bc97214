"""Figures of a calibration sweep: operating-map heat maps and robustness histograms.

They draw arrays the sweep computed (:mod:`vvtlab.sweep`); nothing is computed here.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from vvtlab.plotting._common import new_figure, save_figure

__all__ = ["plot_operating_map", "plot_robustness"]


def plot_operating_map(maps: Mapping[str, ArrayLike], *, rpms: Sequence[float],
                       pressures: Sequence[float], label: str = "", missing: str = "n/a",
                       path: str | os.PathLike[str] | None = None, title: str | None = None,
                       fig: Any = None) -> Any:
    """Heat maps of one metric over engine speed × oil pressure, one panel per controller.

    Parameters
    ----------
    maps : mapping of str to array (len(pressures), len(rpms))
        Controller -> metric values (NaN = missing or failed; drawn blank).
    rpms, pressures : sequence of float
        The grid's axes (columns: rpm, rows: psi).
    label : str
        Colour-bar label with the unit (e.g. ``"overshoot, °CA"``).
    missing : str
        Text of a NaN cell.
    path : path-like, optional
        Save the figure there (atomically).
    title : str, optional
        Figure title.
    fig : matplotlib Figure, optional
        Figure to draw into (a new one otherwise).

    Returns
    -------
    matplotlib.figure.Figure
        One shared colour scale, each cell annotated with its value.
    """
    if not maps:
        raise ValueError("maps must hold at least one controller's values")
    grids = {k: np.asarray(v, dtype=float) for k, v in maps.items()}
    shape = (len(pressures), len(rpms))
    for k, g in grids.items():
        if g.shape != shape:
            raise ValueError(f"maps[{k!r}] must have shape {shape} (pressures × rpms), "
                             f"got {g.shape}")
    if fig is None:
        fig = new_figure((3.2 + 2.6 * len(grids), 1.2 + 0.9 * len(pressures) + 1.0))
    axes = np.atleast_1d(fig.subplots(1, len(grids), squeeze=False)[0])
    finite = np.concatenate([g[np.isfinite(g)] for g in grids.values()])
    lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    image = None
    for ax, (name, g) in zip(axes, grids.items(), strict=True):
        image = ax.imshow(np.ma.masked_invalid(g), origin="lower", aspect="auto",
                          vmin=lo, vmax=hi if hi > lo else lo + 1e-9, cmap="viridis")
        ax.set_xticks(range(len(rpms)), [f"{r:g}" for r in rpms])
        ax.set_yticks(range(len(pressures)), [f"{p:g}" for p in pressures])
        ax.set_xlabel("engine speed, rpm")
        ax.set_ylabel("oil pressure, psi")
        ax.set_title(name)
        span = hi - lo if hi > lo else 1.0
        for (i, j), v in np.ndenumerate(g):
            light = np.isfinite(v) and (v - lo) / span > 0.6  # viridis is light at the top
            ax.text(j, i, missing if not np.isfinite(v) else f"{v:.3g}", ha="center",
                    va="center", fontsize=8, color="k" if light or not np.isfinite(v) else "w")
    fig.colorbar(image, ax=list(axes), label=label)
    fig.suptitle(title or label)
    save_figure(fig, path)
    return fig


def plot_robustness(overshoot: Mapping[str, ArrayLike], *, stable_share: Mapping[str, float],
                    inside_share: Mapping[str, float], bound: float,
                    path: str | os.PathLike[str] | None = None, title: str | None = None,
                    fig: Any = None) -> Any:
    """Overshoot histograms of perturbed plants, with the share stable and inside the bound.

    Parameters
    ----------
    overshoot : mapping of str to array
        Controller -> worst-step overshoot (°CA) of each perturbed plant that ran.
    stable_share, inside_share : mapping of str to float
        Controller -> fraction (0..1) of the plants stable, and stable within ``bound``.
    bound : float
        Overshoot bound, °CA (a dashed line).
    path, title, fig
        As :func:`plot_operating_map`.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if not overshoot:
        raise ValueError("overshoot must hold at least one controller's values")
    if fig is None:
        fig = new_figure((7.0, 3.8))
    ax = fig.subplots()
    data = {k: np.asarray(v, dtype=float) for k, v in overshoot.items()}
    finite = np.concatenate([v[np.isfinite(v)] for v in data.values()] + [np.array([bound])])
    bins = np.linspace(0.0, max(float(finite.max()), bound) * 1.05 + 1e-9, 31)
    for name, v in data.items():
        ax.hist(v[np.isfinite(v)], bins=bins, alpha=0.55,
                label=f"{name}: stable {100 * stable_share[name]:.1f} %, inside "
                      f"{100 * inside_share[name]:.1f} %")
    ax.axvline(bound, color="k", ls="--", lw=1.0, label=f"bound {bound:g} °CA")
    ax.set_xlabel("worst-step overshoot, °CA")
    ax.set_ylabel("perturbed plants")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    ax.set_title(title or "Robustness over perturbed plants")
    save_figure(fig, path)
    return fig

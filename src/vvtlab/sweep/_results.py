"""Reading a sweep's table: operating-map grids, robustness shares, an LPV schedule.

The computation lives here; :mod:`vvtlab.plotting` only draws what these return.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

import control
import numpy as np
from numpy.typing import NDArray

from vvtlab.design import GainScheduledController
from vvtlab.sweep._spec import SweepSpec

__all__ = ["HEATMAP_METRICS", "OperatingMap", "Robustness", "lpv_schedule",
           "operating_map", "robustness", "write_figures"]

#: Metrics drawn as heat maps: column -> label with unit.
HEATMAP_METRICS: Mapping[str, str] = MappingProxyType({
    "overshoot": "worst-step overshoot, °CA",
    "rise_time": "mean 10-90 % rise time, s",
    "settling_time": "mean settling time (±1 °CA), s",
    "effort_rms": "mean control effort RMS, V",
})


@dataclass(frozen=True)
class OperatingMap:
    """One metric over speed × pressure per controller (mean over the other axes).

    Attributes
    ----------
    metric : str
        The table column.
    rpms, pressures : tuple of float
        Grid axes.
    values : mapping of str to ndarray (len(pressures), len(rpms))
        Controller -> the mean of the metric over the rows at each cell (seeds,
        viscosities, ...); NaN where any such row failed or lacks the value.
    """

    metric: str
    rpms: tuple[float, ...]
    pressures: tuple[float, ...]
    values: Mapping[str, NDArray[np.float64]]


def operating_map(table: Any, metric: str) -> OperatingMap:
    """Aggregate ``metric`` of a sweep table into speed × pressure grids per controller."""
    if metric not in table.columns:
        raise ValueError(f"metric must be a column of the table, got {metric!r}")
    rpms = tuple(sorted(float(v) for v in table["rpm"].unique()))
    psis = tuple(sorted(float(v) for v in table["oil_psi"].unique()))
    values: dict[str, NDArray[np.float64]] = {}
    for ctrl in dict.fromkeys(table["controller"]):
        sub = table[table["controller"] == ctrl]
        grid = np.full((len(psis), len(rpms)), np.nan)
        for (r, p), g in sub.groupby(["rpm", "oil_psi"]):
            v = g[metric].to_numpy(dtype=float)
            grid[psis.index(float(p)), rpms.index(float(r))] = (
                float(v.mean()) if v.size and np.all(np.isfinite(v)) else np.nan)
        values[str(ctrl)] = grid
    return OperatingMap(metric=metric, rpms=rpms, pressures=psis,
                        values=MappingProxyType(values))


@dataclass(frozen=True)
class Robustness:
    """Robustness of one controller over the perturbed plants of a sweep.

    Attributes
    ----------
    controller : str
    plants : int
        Rows (perturbed plants) of this controller.
    failed : int
        Rows with an error (counted as neither stable nor inside).
    stable_share : float
        Share of plants whose closed loop is stable (``stable`` column).
    inside_share : float
        Share stable with the worst-step overshoot <= ``bound``.
    settled_share : float
        Share stable with every step settled (into ±1 °CA, thesis §3.6.5).
    bound : float
        Overshoot bound, °CA.
    overshoot : ndarray
        Worst-step overshoot of each plant that ran (°CA, NaN for failed rows).
    percentiles : mapping of int to float
        5, 50, 95 % percentiles of the overshoot of the stable plants (°CA).
    """

    controller: str
    plants: int
    failed: int
    stable_share: float
    inside_share: float
    settled_share: float
    bound: float
    overshoot: NDArray[np.float64]
    percentiles: Mapping[int, float]


def robustness(table: Any, *, bound: float) -> dict[str, Robustness]:
    """Per controller: shares stable, inside the overshoot bound and settled; overshoot spread."""
    out: dict[str, Robustness] = {}
    for ctrl in dict.fromkeys(table["controller"]):
        sub = table[table["controller"] == ctrl]
        stable = sub["stable"].to_numpy(dtype=bool) & (sub["error"] == "").to_numpy()
        os_ = sub["overshoot"].to_numpy(dtype=float)
        inside = stable & (os_ <= bound)
        settled = stable & (sub["n_unsettled"].to_numpy() == 0)
        ok = os_[stable & np.isfinite(os_)]
        pct = {q: float(np.percentile(ok, q)) if ok.size else float("nan")
               for q in (5, 50, 95)}
        out[str(ctrl)] = Robustness(
            controller=str(ctrl), plants=len(sub), failed=int((sub["error"] != "").sum()),
            stable_share=float(stable.mean()) if len(sub) else float("nan"),
            inside_share=float(inside.mean()) if len(sub) else float("nan"),
            settled_share=float(settled.mean()) if len(sub) else float("nan"), bound=bound,
            overshoot=os_, percentiles=MappingProxyType(pct))
    return out


def write_figures(table: Any, folder: Path, spec: SweepSpec) -> tuple[Path, ...]:
    """Heat maps of :data:`HEATMAP_METRICS` (a grid of more than one operating point) and,
    for a Monte Carlo sweep, the robustness histogram; returns the files written."""
    from vvtlab.plotting import plot_operating_map, plot_robustness

    files: list[Path] = []
    if len(spec.axes.rpm) * len(spec.axes.oil_psi) > 1:
        for metric, label in HEATMAP_METRICS.items():
            m = operating_map(table, metric)
            path = folder / f"map_{metric}.png"
            plot_operating_map(m.values, rpms=m.rpms, pressures=m.pressures, label=label,
                               path=path, missing="not in every run",
                               title=f"{spec.name}: {label} (mean over the runs of a cell)")
            files.append(path)
    if spec.monte_carlo is not None:
        bound = spec.monte_carlo.overshoot_bound
        rob = robustness(table, bound=bound)
        path = folder / "robustness.png"
        plot_robustness({k: r.overshoot for k, r in rob.items()},
                        stable_share={k: r.stable_share for k, r in rob.items()},
                        inside_share={k: r.inside_share for k, r in rob.items()}, bound=bound,
                        path=path, title=f"{spec.name}: {rob[next(iter(rob))].plants} "
                                         "perturbed plants")
        files.append(path)
    return tuple(files)


def lpv_schedule(table: Any, *, controller: str = "OCC", seed: int = 0,
                 ybar: float | None = None) -> GainScheduledController:
    """A gain-scheduled controller over the sweep's speed × pressure grid.

    Each grid point's controller is the one the sweep designed there (the discrete
    ``controller_tf`` of the row with that ``controller``, replicate ``seed`` and, if
    given, ``ybar``; other axes at their first value); the schedule interpolates
    their coefficients bilinearly (:class:`vvtlab.design.GainScheduledController`).
    Export it for an ECU with :func:`vvtlab.design.export_lpv_c`.

    Raises
    ------
    ValueError
        If a grid point is missing, failed, or the designs differ in order or tick.
    """
    sub = table[(table["controller"] == controller) & (table["seed"] == seed)]
    if ybar is not None:
        sub = sub[sub["ybar"] == ybar]
    for axis in ("viscosity", "gain", "time_constant", "delay", "quantization", "sample",
                 "ybar"):
        if len(sub):
            sub = sub[sub[axis] == sub[axis].iloc[0]]
    if not len(sub):
        raise ValueError(f"controller: the table has no rows of {controller!r} with seed "
                         f"{seed}" + ("" if ybar is None else f" and ybar {ybar:g}"))
    rpms = sorted(float(v) for v in sub["rpm"].unique())
    psis = sorted(float(v) for v in sub["oil_psi"].unique())
    ks: dict[tuple[float, float], control.StateSpace] = {}
    for row in sub.itertuples(index=False):
        key = (float(row.rpm), float(row.oil_psi))
        if row.error:
            raise ValueError(f"the design at {key[0]:g} rpm, {key[1]:g} psi failed: "
                             f"{row.error}")
        tf = json.loads(row.controller_tf)
        ks[key] = control.ss(control.tf(tf["num"], tf["den"], tf["dt"]))
    return GainScheduledController(rpms, psis, ks)

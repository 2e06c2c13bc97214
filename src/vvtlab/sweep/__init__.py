"""Calibration sweeps over the operating map and Monte Carlo robustness (issue 14).

A sweep is a declared grid (:class:`SweepSpec`: engine speed, oil pressure, oil
viscosity, controller, seed, OCC bound, plant perturbations, sensor quantization, or
Monte Carlo draws of the perturbations) and a per-point job built from the library's
own stages (:func:`run_point`: PRBS experiment on a virtual plant -> identification ->
OCC design and the PI baseline -> step test -> metrics). :func:`run_sweep` runs the
points on a local process pool or a ``dask.distributed`` cluster, streams each row to
disk, resumes an interrupted sweep and writes one tidy Parquet table plus figures.

Functions and classes
---------------------
SweepSpec, Axes, JobOptions, MonteCarlo, Point, load_spec, spec_from_dict, SpecError
    The declared sweep (frozen values; a TOML file for ``vvtlab sweep``).
MAX_POINTS, SweepTooLargeError
    The limit on a sweep's points (checked from the axis lengths, before any list).
point_seed
    A point's seed from the sweep seed and the point's plant coordinates.
run_point, point_plant, METRIC_COLUMNS
    The per-point job and its virtual plant.
run_sweep, SweepResult, read_points, scan_points, PointScan, sweep_table
    Running and collecting a sweep; a resume checks each point file it reuses.
operating_map, OperatingMap, robustness, Robustness, write_figures, HEATMAP_METRICS
    Heat-map grids and robustness shares computed from the table, and their figures.
lpv_schedule
    A gain-scheduled controller over the swept grid (export it with
    :func:`vvtlab.design.export_lpv_c`).
"""

from vvtlab.sweep._job import METRIC_COLUMNS, point_plant, run_point
from vvtlab.sweep._results import (
    HEATMAP_METRICS,
    OperatingMap,
    Robustness,
    lpv_schedule,
    operating_map,
    robustness,
    write_figures,
)
from vvtlab.sweep._run import (
    PointScan,
    SweepResult,
    read_points,
    run_sweep,
    scan_points,
    sweep_table,
)
from vvtlab.sweep._spec import (
    MAX_POINTS,
    Axes,
    JobOptions,
    MonteCarlo,
    Point,
    SpecError,
    SweepSpec,
    SweepTooLargeError,
    load_spec,
    point_seed,
    spec_from_dict,
)

__all__ = [
    "HEATMAP_METRICS",
    "MAX_POINTS",
    "METRIC_COLUMNS",
    "Axes",
    "JobOptions",
    "MonteCarlo",
    "OperatingMap",
    "Point",
    "PointScan",
    "Robustness",
    "SpecError",
    "SweepResult",
    "SweepSpec",
    "SweepTooLargeError",
    "load_spec",
    "lpv_schedule",
    "operating_map",
    "point_plant",
    "point_seed",
    "read_points",
    "robustness",
    "run_point",
    "run_sweep",
    "scan_points",
    "spec_from_dict",
    "sweep_table",
    "write_figures",
]

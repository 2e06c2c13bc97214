"""Running a sweep: a process pool here or a Dask cluster there, results streamed to disk.

Layout of the output folder::

    spec.json             the spec (a resumed sweep must continue the same one)
    points/<key>.json     one row per finished point, written atomically as it arrives
    results.parquet       the tidy table, one row per point, in grid order
    figures/*.png         heat maps and robustness histograms (:mod:`vvtlab.sweep._results`)

A point's file exists only once its row is complete, so an interrupted sweep (killed,
Ctrl-C, a lost cluster) resumes with ``resume=True`` by computing the points that have
no file. Rows are the same whatever ran them: the job is a pure function of the spec
and the point (seeded from them), and the table is built from the files, in grid order.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, get_args

from vvtlab.experiments import Progress
from vvtlab.io import atomic_path, atomic_write_text
from vvtlab.sweep._job import METRIC_COLUMNS, run_point
from vvtlab.sweep._spec import JobOptions, Point, SweepSpec

__all__ = ["Executor", "SweepResult", "read_points", "run_sweep", "sweep_table"]

Executor = Literal["local", "dask"]
_EXECUTORS: tuple[str, ...] = get_args(Executor)
_COORDS: tuple[str, ...] = tuple(Point.__dataclass_fields__)
COLUMNS: tuple[str, ...] = (*_COORDS, *METRIC_COLUMNS)


@dataclass(frozen=True)
class SweepResult:
    """What :func:`run_sweep` did.

    Attributes
    ----------
    out_dir, table_path : Path
        The output folder and ``results.parquet``.
    table : pandas.DataFrame
        One row per point (coordinates, then :data:`~vvtlab.sweep.METRIC_COLUMNS`).
    computed, reused, failed : int
        Points computed in this run, taken from an earlier run's files, and rows
        with an error.
    figures : tuple of Path
        Figures written.
    seconds : float
        Wall time.
    """

    out_dir: Path
    table_path: Path
    table: Any
    computed: int
    reused: int
    failed: int
    figures: tuple[Path, ...]
    seconds: float


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _local(job: JobOptions, seed: int, points: Sequence[Point],
           workers: int | None) -> Iterator[dict[str, Any]]:
    n = workers or _cores()
    with ProcessPoolExecutor(max_workers=max(1, min(n, len(points)))) as pool:
        futures = [pool.submit(run_point, job, seed, p) for p in points]
        try:
            for fut in as_completed(futures):
                yield fut.result()
        except BaseException:
            for f in futures:
                f.cancel()
            raise


def _dask(job: JobOptions, seed: int, points: Sequence[Point],
          scheduler: str) -> Iterator[dict[str, Any]]:
    try:
        from distributed import Client
        from distributed import as_completed as dask_completed
    except ImportError:  # pragma: no cover - depends on the environment
        raise ImportError("executor='dask' needs dask.distributed: pip install "
                          "'vvtlab[sweep]'") from None
    with Client(scheduler, timeout=30) as client:
        n = len(points)
        futures = client.map(run_point, [job] * n, [seed] * n, list(points), pure=False)
        try:
            for fut in dask_completed(futures):
                yield fut.result()
        finally:
            client.cancel(futures)


def _check_folder(out: Path, spec: SweepSpec, resume: bool) -> None:
    spec_text = json.dumps(spec.to_dict(), indent=1, sort_keys=True) + "\n"
    spec_path, points = out / "spec.json", out / "points"
    if spec_path.exists():
        if not resume:
            raise ValueError(f"out_dir: {out} already holds a sweep; pass resume=True "
                             "(--resume) to continue it, or choose another folder")
        if spec_path.read_text(encoding="utf-8") != spec_text:
            raise ValueError(f"resume: {out} holds a different sweep (its spec.json differs "
                             "from this spec); choose another folder")
    elif points.exists() and any(points.iterdir()):
        raise ValueError(f"out_dir: {points} holds point files but no spec.json")
    out.mkdir(parents=True, exist_ok=True)
    points.mkdir(exist_ok=True)
    if not spec_path.exists():
        atomic_write_text(spec_path, spec_text)


def read_points(out_dir: str | os.PathLike[str], spec: SweepSpec) -> dict[Point, dict[str, Any]]:
    """The finished rows in ``out_dir/points`` of the spec's points (missing ones left out)."""
    folder = Path(out_dir) / "points"
    rows: dict[Point, dict[str, Any]] = {}
    for p in spec.points():
        f = folder / f"{p.key}.json"
        if f.is_file():
            row = json.loads(f.read_text(encoding="utf-8"))
            if tuple(row) != COLUMNS:
                raise ValueError(f"{f}: not a point file of this vvtlab version (columns "
                                 "differ); rerun into another folder")
            rows[p] = row
    return rows


def sweep_table(rows: Sequence[dict[str, Any]]) -> Any:
    """The tidy table (pandas DataFrame) of rows, columns in :data:`COLUMNS` order."""
    import pandas as pd

    return pd.DataFrame.from_records(list(rows), columns=list(COLUMNS))


def run_sweep(spec: SweepSpec, out_dir: str | os.PathLike[str], *,
              executor: Executor = "local", scheduler: str | None = None,
              workers: int | None = None, resume: bool = False, progress: bool | None = None,
              figures: bool = True,
              on_row: Callable[[dict[str, Any]], None] | None = None) -> SweepResult:
    """Run every point of ``spec`` (or, resuming, those without a file) and write the table.

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    out_dir : path-like
        Output folder (module notes); created if needed.
    executor : {"local", "dask"}
        ``local``: a :class:`concurrent.futures.ProcessPoolExecutor` with ``workers``
        processes (default: the cores this process may use); ``dask``: the
        ``dask.distributed`` cluster at ``scheduler``.
    scheduler : str, optional
        Dask scheduler address (``tcp://host:8786``); required with ``executor="dask"``.
    workers : int, optional
        Local processes.
    resume : bool
        Continue the sweep already in ``out_dir`` (same spec): only missing points run.
    progress : bool, optional
        A progress bar on standard error (:class:`vvtlab.experiments.Progress`,
        tqdm): ``True`` always, ``False`` never, ``None`` (default) when
        standard error is a terminal.
    figures : bool
        Draw the heat maps / robustness histograms.
    on_row : callable, optional
        Called with each new row after its file is written.

    Returns
    -------
    SweepResult
    """
    start = time.perf_counter()
    if executor not in _EXECUTORS:
        raise ValueError(f"executor must be one of {list(_EXECUTORS)}, got {executor!r}")
    if executor == "dask" and not scheduler:
        raise ValueError("scheduler: executor='dask' needs a scheduler address "
                         "(e.g. tcp://127.0.0.1:8786)")
    if executor == "local" and scheduler:
        raise ValueError("scheduler: only used with executor='dask'")
    if workers is not None and (not isinstance(workers, int) or workers < 1):
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    out = Path(out_dir)
    _check_folder(out, spec, resume)
    done = read_points(out, spec)
    missing = [p for p in spec.points() if p not in done]
    if missing:
        rows = (_local(spec.job, spec.seed, missing, workers) if executor == "local"
                else _dask(spec.job, spec.seed, missing, scheduler or ""))
        with Progress(f"sweep {spec.name}", unit="point", enabled=progress) as bar:
            bar.start(len(missing))
            for row in rows:
                p = Point(**{k: row[k] for k in _COORDS})
                atomic_write_text(out / "points" / f"{p.key}.json",
                                  json.dumps(row) + "\n")
                if on_row is not None:
                    on_row(row)
                bar.advance()
    all_rows = read_points(out, spec)
    table = sweep_table([all_rows[p] for p in spec.points()])
    table_path = out / "results.parquet"
    with atomic_path(table_path) as tmp:
        table.to_parquet(tmp, index=False, engine="pyarrow")
    figs: tuple[Path, ...] = ()
    if figures:
        from vvtlab.sweep._results import write_figures

        figs = write_figures(table, out / "figures", spec)
    return SweepResult(out_dir=out, table_path=table_path, table=table,
                       computed=len(missing), reused=len(done),
                       failed=int((table["error"] != "").sum()), figures=figs,
                       seconds=time.perf_counter() - start)

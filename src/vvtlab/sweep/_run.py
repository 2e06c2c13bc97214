"""Running a sweep: a process pool here or a Dask cluster there, results streamed to disk.

Layout of the output folder::

    spec.json             the spec (a resumed sweep must continue the same one)
    points/<key>.json     one row per finished point, written atomically as it arrives
    results.parquet       the tidy table, one row per point, in grid order
    figures/*.png         heat maps and robustness histograms (:mod:`vvtlab.sweep._results`)

A point's file exists only once its row is complete, so an interrupted sweep (killed,
Ctrl-C, a lost cluster) resumes with ``resume=True`` by computing the points that have
no file. Rows are the same whatever ran them: the job is a pure function of the spec
and the point (seeded from them), and the table is built from the rows, in grid order.

A resumed sweep reuses a point file only when it checks out (:func:`scan_points`): JSON
of at most 1 MiB, this version's columns, the coordinates of the point its name is the
key of, the point's seed, and each column of its type; any other file (truncated,
``"stable": "yes"``, another point's file copied over it) is recomputed and named in
:attr:`SweepResult.recomputed`.
"""

from __future__ import annotations

import json
import os
import stat
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, get_args

from vvtlab._blas import one_blas_thread_for_this_process
from vvtlab._validate import one_line
from vvtlab.experiments import Progress
from vvtlab.io import atomic_path, atomic_write_text
from vvtlab.sweep._job import METRIC_COLUMNS, run_point
from vvtlab.sweep._spec import JobOptions, Point, SweepSpec, point_seed

__all__ = ["Executor", "PointScan", "SweepResult", "read_points", "run_sweep", "scan_points",
           "sweep_table"]

Executor = Literal["local", "dask"]
_EXECUTORS: tuple[str, ...] = get_args(Executor)
_COORDS: tuple[str, ...] = tuple(Point.__dataclass_fields__)
COLUMNS: tuple[str, ...] = (*_COORDS, *METRIC_COLUMNS)
#: Column types of a row (every other column is a float, NaN where it does not exist).
_INTS = frozenset(("seed", "sample", "point_seed", "order", "n_unsettled"))
_STRS = frozenset(("controller", "error", "warnings", "controller_tf"))
_BOOLS = frozenset(("occ_converged", "stable"))
#: Largest point file read back (a row is about 2 KB; its warnings are bounded).
_MAX_POINT_BYTES = 2**20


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
        Points computed in this run (including those recomputed), taken from an earlier
        run's files, and rows with an error.
    figures : tuple of Path
        Figures written.
    seconds : float
        Wall time.
    recomputed : tuple of (Path, str)
        Point files of an earlier run that did not check out, with the reason; each
        was computed again and replaced.
    estimated_seconds : float or None
        The run time estimated after the first points (printed with ``progress``), s;
        None when nothing was computed.
    """

    out_dir: Path
    table_path: Path
    table: Any
    computed: int
    reused: int
    failed: int
    figures: tuple[Path, ...]
    seconds: float
    recomputed: tuple[tuple[Path, str], ...] = ()
    estimated_seconds: float | None = None


@dataclass(frozen=True)
class PointScan:
    """The point files of a sweep folder, checked (:func:`scan_points`).

    Attributes
    ----------
    rows : dict of Point to dict
        The rows that check out, by point.
    rejected : tuple of (Path, str)
        Files that exist but do not check out, with the reason.
    """

    rows: dict[Point, dict[str, Any]]
    rejected: tuple[tuple[Path, str], ...]


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _local(job: JobOptions, seed: int, points: Sequence[Point],
           workers: int | None) -> Iterator[dict[str, Any]]:
    n = workers or _cores()
    # the workers are the sweep's own processes: one BLAS thread each for all their work
    # (two workers of two BLAS threads on 2 cores: the 80-point map took 9.4 s, not 5.6)
    with ProcessPoolExecutor(max_workers=max(1, min(n, len(points))),
                             initializer=one_blas_thread_for_this_process) as pool:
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
    for folder in (out, points):
        if folder.exists() and not folder.is_dir():
            raise ValueError(f"out_dir: {folder} is an existing file, expected a folder (a "
                             "sweep writes spec.json, points/ and results.parquet into "
                             "-o DIR); give a new or an existing folder")
    if spec_path.exists():
        if not resume:
            raise ValueError(f"out_dir: {out} already holds a sweep; pass resume=True "
                             "(--resume) to continue it, or choose another folder")
        try:
            same = spec_path.stat().st_size < _MAX_POINT_BYTES and \
                spec_path.read_bytes() == spec_text.encode("utf-8")
        except OSError as exc:
            raise ValueError(f"resume: {spec_path} cannot be read ({exc.strerror})") from None
        if not same:
            raise ValueError(f"resume: {out} holds a different sweep (its spec.json differs "
                             "from this spec); choose another folder")
    elif points.exists() and any(points.iterdir()):
        raise ValueError(f"out_dir: {points} holds point files but no spec.json")
    out.mkdir(parents=True, exist_ok=True)
    points.mkdir(exist_ok=True)
    if not spec_path.exists():
        atomic_write_text(spec_path, spec_text)


def _type_problem(row: dict[str, Any]) -> str | None:
    """The first column whose value is not of the column's type, as a message."""
    for k in COLUMNS:
        v = row[k]
        if k in _STRS:
            ok, want = isinstance(v, str), "a string"
        elif k in _BOOLS:
            ok, want = isinstance(v, bool), "true or false"
        elif k in _INTS:
            ok, want = isinstance(v, int) and not isinstance(v, bool), "an integer"
        else:
            ok, want = isinstance(v, int | float) and not isinstance(v, bool), "a number"
        if not ok:
            return f"column {k!r} must be {want}, got {one_line(repr(v), 60)}"
    return None


def _row_problem(f: Path, p: Point, sweep_seed: int) -> tuple[dict[str, Any] | None, str]:
    """``(row, "")`` for a file that checks out, else ``(None, why not)``."""
    try:
        st = os.lstat(f)
    except OSError as exc:
        return None, f"cannot be read ({exc.strerror})"
    if not stat.S_ISREG(st.st_mode):
        return None, "is not a regular file"
    if st.st_size > _MAX_POINT_BYTES:
        return None, f"is {st.st_size} bytes, more than a point file holds ({_MAX_POINT_BYTES})"
    try:
        row = json.loads(f.read_bytes().decode("utf-8"))
    except UnicodeDecodeError:
        return None, "is not UTF-8 text"
    except json.JSONDecodeError as exc:
        return None, f"is not valid JSON ({exc.msg} at line {exc.lineno} column {exc.colno})"
    except (ValueError, RecursionError) as exc:
        return None, f"is not valid JSON ({one_line(exc, 80)})"
    except OSError as exc:
        return None, f"cannot be read ({exc.strerror})"
    if not isinstance(row, dict):
        return None, f"holds a JSON {type(row).__name__}, not a point's row"
    if tuple(row) != COLUMNS:
        missing = [c for c in COLUMNS if c not in row]
        extra = [c for c in row if c not in COLUMNS]
        return None, ("its columns are not this vvtlab version's (" + (
            f"missing {missing[:3]}" if missing else f"unknown {one_line(extra[:3], 80)}"
            if extra else "order differs") + ")")
    bad = _type_problem(row)
    if bad is not None:
        return None, bad
    try:
        held = Point(**{k: row[k] for k in _COORDS})
    except (TypeError, ValueError) as exc:  # pragma: no cover - types checked above
        return None, f"coordinates do not form a point ({one_line(exc, 80)})"
    if held != p:
        return None, (f"holds the point of key {held.key} (rpm {held.rpm:g}, oil_psi "
                      f"{held.oil_psi:g}, {held.controller}, seed {held.seed}, sample "
                      f"{held.sample}), not the point its name is the key of")
    if row["point_seed"] != point_seed(sweep_seed, p):
        return None, (f"point_seed {row['point_seed']} is not this sweep's seed of the point "
                      f"({point_seed(sweep_seed, p)})")
    return row, ""


def scan_points(out_dir: str | os.PathLike[str], spec: SweepSpec) -> PointScan:
    """Check every point file of ``spec`` in ``out_dir/points`` (module notes).

    A file checks out when it is a regular file of at most 1 MiB holding a JSON object
    with this version's columns in order, each of its type (coordinates, integers,
    strings, booleans, numbers or NaN), the coordinates of the point whose key names
    the file, and that point's seed.  Missing files are simply not in ``rows``.
    """
    folder = Path(out_dir) / "points"
    rows: dict[Point, dict[str, Any]] = {}
    rejected: list[tuple[Path, str]] = []
    present = {e.name for e in os.scandir(folder)} if folder.is_dir() else set()
    for p in spec.points():
        name = f"{p.key}.json"
        if name not in present:
            continue
        row, why = _row_problem(folder / name, p, spec.seed)
        if row is None:
            rejected.append((folder / name, why))
        else:
            rows[p] = row
    return PointScan(rows=rows, rejected=tuple(rejected))


def read_points(out_dir: str | os.PathLike[str], spec: SweepSpec) -> dict[Point, dict[str, Any]]:
    """The finished rows in ``out_dir/points`` of the spec's points that check out
    (:func:`scan_points`; missing and rejected ones left out)."""
    return scan_points(out_dir, spec).rows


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
    scan = scan_points(out, spec)
    done = scan.rows
    bar = Progress(f"sweep {spec.name}", unit="point", enabled=progress)
    say = bar.write
    for f, why in scan.rejected:
        say(f"vvtlab sweep: {f} {why}: computing the point again")
        if f.is_symlink():  # the atomic writer replaces regular files only
            f.unlink()
    points = spec.points()
    missing = [p for p in points if p not in done]
    rows_by_point = dict(done)
    estimate: float | None = None
    if missing:
        parallel = (max(1, min(workers or _cores(), len(missing))) if executor == "local"
                    else 2)
        say(f"sweep {spec.name}: {len(points)} points, {len(missing)} to compute "
            f"({len(done)} reused) on {parallel if executor == 'local' else 'the dask'} "
            "worker(s); an estimate of the run time follows the first points")
        rows = (_local(spec.job, spec.seed, missing, workers) if executor == "local"
                else _dask(spec.job, spec.seed, missing, scheduler or ""))
        started = time.perf_counter()
        with bar:
            bar.start(len(missing))
            for n, row in enumerate(rows, start=1):
                p = Point(**{k: row[k] for k in _COORDS})
                atomic_write_text(out / "points" / f"{p.key}.json",
                                  json.dumps(row) + "\n")
                rows_by_point[p] = row
                if on_row is not None:
                    on_row(row)
                bar.advance()
                if estimate is None and (n >= min(parallel, len(missing))):
                    estimate = _estimate(time.perf_counter() - started, n, len(missing))
                    say(f"sweep {spec.name}: estimated run time {_duration(estimate)} for "
                        f"{len(missing)} points ({_duration((time.perf_counter() - started) / n)}"
                        f" per point from the first {n}, on this machine now)")
    table = sweep_table([rows_by_point[p] for p in points])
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
                       seconds=time.perf_counter() - start, recomputed=scan.rejected,
                       estimated_seconds=estimate)


def _estimate(elapsed: float, done: int, total: int) -> float:
    """Run time of ``total`` points at the throughput of the first ``done`` (s)."""
    return elapsed / max(done, 1) * total


def _duration(seconds: float) -> str:
    """``0.8 s``, ``12 min``, ``3.4 h``, ``2.1 days``."""
    if seconds < 60:
        return f"{seconds:.2g} s"
    if seconds < 3600:
        return f"{seconds / 60:.0f} min"
    if seconds < 86400:
        return f"{seconds / 3600:.1f} h"
    return f"{seconds / 86400:.1f} days"

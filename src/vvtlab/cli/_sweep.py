"""``vvtlab sweep``: a calibration sweep from a TOML spec (local processes or Dask)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from vvtlab._validate import one_line
from vvtlab.cli._main import CliError

#: Exit code of a sweep that completed with failed points (2 is bad input, 1 a bug).
FAILED_POINTS = 3


def register(sub: Any) -> argparse.ArgumentParser:
    p: argparse.ArgumentParser = sub.add_parser(
        "sweep", help="run a calibration sweep over the operating map (TOML spec)",
        description="Run every point of a sweep spec (operating map x controllers x seeds "
                    "x perturbations), streaming one file per point into DIR/points, then "
                    "write DIR/results.parquet and the figures. See README, 'Sweeps'. "
                    "Exit code 3 when the sweep completed but some points failed (their "
                    "errors are in the table's 'error' column).")
    p.add_argument("spec", help="sweep spec (TOML), e.g. examples/sweep_thesis_map.toml")
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="output folder")
    p.add_argument("--executor", choices=("local", "dask"), default="local",
                   help="local process pool (default) or a dask.distributed cluster")
    p.add_argument("--scheduler", metavar="ADDR",
                   help="Dask scheduler address (tcp://host:8786); needs --executor dask")
    p.add_argument("--workers", type=int, metavar="N",
                   help="local worker processes (default: the cores available)")
    p.add_argument("--resume", action="store_true",
                   help="continue the sweep in DIR: compute only the points without a file")
    p.add_argument("--no-figures", action="store_true", help="do not draw the figures")
    p.add_argument("--quiet", action="store_true",
                   help="no progress bar (shown on standard error when it is a terminal)")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    from vvtlab.sweep import load_spec, robustness, run_sweep

    if args.executor == "dask" and not args.scheduler:
        raise CliError("--scheduler: --executor dask needs a scheduler address")
    if args.executor == "local" and args.scheduler:
        raise CliError("--scheduler: only used with --executor dask")
    if args.workers is not None and args.workers < 1:
        raise CliError(f"--workers: expected a positive integer, got {args.workers}")
    spec = load_spec(args.spec)
    try:
        res = run_sweep(spec, args.output, executor=args.executor, scheduler=args.scheduler,
                        workers=args.workers, resume=args.resume,
                        progress=False if args.quiet else None, figures=not args.no_figures)
    except KeyboardInterrupt:
        print(f"vvtlab sweep: interrupted; the finished points are kept in "
              f"{args.output}/points: rerun with --resume to compute the rest",
              file=sys.stderr)
        return 130
    for path, why in res.recomputed:
        print(f"recomputed {path}: {why}")
    again = f"; {len(res.recomputed)} point file(s) recomputed" if res.recomputed else ""
    print(f"sweep {spec.name}: {len(res.table)} points ({res.computed} computed, "
          f"{res.reused} reused, {res.failed} failed{again}) in {res.seconds:.1f} s")
    print(f"table: {res.table_path}")
    for f in res.figures:
        print(f"figure: {f}")
    if spec.monte_carlo is not None:
        for r in robustness(res.table, bound=spec.monte_carlo.overshoot_bound).values():
            p = r.percentiles
            print(f"{r.controller}: {r.plants} plants, stable {100 * r.stable_share:.1f} %, "
                  f"stable and overshoot <= {r.bound:g} °CA {100 * r.inside_share:.1f} %, "
                  f"stable and settled {100 * r.settled_share:.1f} %, "
                  f"overshoot p5/p50/p95 {p[5]:.2f}/{p[50]:.2f}/{p[95]:.2f} °CA")
    if res.failed:
        first = res.table.loc[res.table["error"] != "", "error"].iloc[0]
        print(f"vvtlab sweep: error: {res.failed} of {len(res.table)} points failed (each "
              f"reason is in the table's 'error' column; the first: {one_line(first, 200)})",
              file=sys.stderr)
        return FAILED_POINTS
    return 0

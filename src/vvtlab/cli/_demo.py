"""``vvtlab demo``: the main job on the built-in virtual bench."""

from __future__ import annotations

import argparse
from typing import Any


def register(sub: Any) -> argparse.ArgumentParser:
    p: argparse.ArgumentParser = sub.add_parser(
        "demo", help="run the main job on the built-in virtual bench",
        description="Run the whole loop on the built-in virtual bench and write a report.")
    p.add_argument("-o", "--output", default="demo-output", help="output folder")
    p.add_argument("--quiet", action="store_true",
                   help="no progress bar (shown on standard error when it is a terminal)")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    from vvtlab.experiments import Progress, run_demo

    with Progress("vvtlab demo", enabled=False if args.quiet else None) as progress:
        result = run_demo(args.output, progress=progress)
    print(f"wrote {len(result.files)} files to {result.out_dir}:")
    for path in result.files:
        print(f"  {path}")
    print(f"report: {result.report} (and {result.html.name})")
    print(result.verdict)
    return 0

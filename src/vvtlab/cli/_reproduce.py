"""``vvtlab reproduce``: the thesis reproduction report."""

from __future__ import annotations

import argparse
from typing import Any


def register(sub: Any) -> argparse.ArgumentParser:
    p: argparse.ArgumentParser = sub.add_parser(
        "reproduce", help="reproduce the thesis's tables and equations side by side",
        description="Reproduce every item of the thesis checklist (docs/reproduction.md): "
                    "thesis number, "
                    "vvtlab number, verdict; writes report.md/html, summary.json, tables, "
                    "figures.")
    p.add_argument("chapter", choices=("chapter2", "chapter3", "chapter4", "all"))
    p.add_argument("-o", "--output", default="reproduction", help="output folder")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--seed", type=int, default=0, help="seed for simulated noise (default 0)")
    p.add_argument("--quiet", action="store_true",
                   help="no progress bar (shown on standard error when it is a terminal)")
    p.add_argument("--docs", metavar="DIR", default=None,
                   help="also publish the report as DIR/reproduction.md with its figures in "
                        "DIR/img/reproduction (used for the committed docs)")
    p.set_defaults(func=run)
    return p


#: Left in the output folder while a run is under way: a killed run leaves it behind.
MARKER = "INCOMPLETE.txt"


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from vvtlab.experiments import Progress, publish_reproduction, reproduce
    from vvtlab.io import atomic_write_text, check_output

    out = Path(args.output)
    if out.exists() and not out.is_dir():
        raise ValueError(f"-o: {out} exists and is not a directory")
    check_output(out / MARKER if out.is_dir() else out)
    out.mkdir(parents=True, exist_ok=True)
    marker = out / MARKER
    atomic_write_text(marker, "vvtlab reproduce has not finished writing this folder (it "
                      "is still running, or it was stopped); report.md and the figures here "
                      "may be missing or stale.\n")
    with Progress(f"vvtlab reproduce {args.chapter}", unit="item",
                  enabled=False if args.quiet else None) as progress:
        res = reproduce(args.chapter, out, figures=not args.no_figures, seed=args.seed,
                        progress=progress)
    marker.unlink()
    counts = ", ".join(f"{k} {v}" for k, v in res.counts.items())
    if args.docs:
        print(f"published {publish_reproduction(res, args.docs)}")
    print(f"{len(res.items)} items ({counts}) in {res.seconds:.0f} s; report: {res.report}")
    return 0

"""``vvtlab example``: sample files for rehearsing the README walkthrough."""

from __future__ import annotations

import argparse
from typing import Any


def register(sub: Any) -> argparse.ArgumentParser:
    p: argparse.ArgumentParser = sub.add_parser(
        "example", help="write a sample file (a bench log) to rehearse the walkthrough",
        description="Write a sample file.  'bench-log': what step 2 of the README's "
                    "walkthrough records on a bench, made on the virtual hydraulic bench "
                    "(1500 rpm, 60 psi): inverse PRBS of order 13, ±12 °CA around -14 °CA, "
                    "3 periods (245.7 s at 5 ms), closed loop with P = 0.1 V/° plus the "
                    "null-duty bias; channels r, u, rpm and the cam phase at its crank "
                    "events.  The format follows the suffix of -o (.mf4, .csv, .mat, .npz).")
    p.add_argument("kind", choices=("bench-log",), help="what to write")
    p.add_argument("-o", "--output", required=True, help="output file (.mf4, .csv, .mat, .npz)")
    p.add_argument("--rpm", type=float, default=1500.0, help="engine speed, rpm (1500)")
    p.add_argument("--oil-psi", type=float, default=60.0, help="oil pressure, psi (60)")
    p.add_argument("--seed", type=int, default=0, help="random seed (0)")
    p.add_argument("--quiet", action="store_true",
                   help="no progress bar (shown on standard error when it is a terminal)")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    from vvtlab.experiments import Progress, write_bench_log

    with Progress("vvtlab example bench-log", enabled=False if args.quiet else None) as bar:
        path = write_bench_log(args.output, rpm=args.rpm, oil_psi=args.oil_psi,
                               seed=args.seed, progress=bar)
    print(f"wrote a sample bench log ({args.rpm:g} rpm, {args.oil_psi:g} psi, P = 0.1 V/° "
          f"plus the null-duty bias) to {path}")
    return 0

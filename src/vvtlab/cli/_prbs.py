"""``vvtlab prbs``: write a (inverse) PRBS reference to CSV or NPZ."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from vvtlab.cli._common import finite_float, outputs_for


def register(sub: Any) -> argparse.ArgumentParser:
    p: argparse.ArgumentParser = sub.add_parser(
        "prbs", help="generate a PRBS / inverse PRBS excitation",
        description="Write a PRBS excitation as columns t,r (CSV) or arrays (NPZ), "
                    "chosen by the output file's extension.")
    p.add_argument("--order", type=int, required=True, help="PRBS order n (2..20)")
    p.add_argument("--amplitude", type=finite_float, required=True, help="level a > 0 (e.g. °CA)")
    p.add_argument("--periods", type=int, default=1, help="whole periods (default 1)")
    p.add_argument("--offset", type=finite_float, default=0.0, help="constant added (default 0)")
    p.add_argument("--dt", type=finite_float, default=0.005,
                   help="sample period, s (default 0.005)")
    p.add_argument("--kind", choices=("inverse", "plain"), default="inverse",
                   help="inverse PRBS (thesis eq. 2.5, default) or plain m-sequence")
    p.add_argument("--unit", default="degCA",
                   help="unit of the values, written to the record header (degCA for a "
                        "phase reference, the default; V for an open-loop command)")
    p.add_argument("-o", "--output", required=True, help="output file (.csv or .npz)")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    with outputs_for({"-o": args.output}):
        return _run(args)


def _run(args: argparse.Namespace) -> int:
    from vvtlab.io import Record, write_record
    from vvtlab.signals import inverse_prbs, prbs

    gen = inverse_prbs if args.kind == "inverse" else prbs
    if not (np.isfinite(args.dt) and args.dt > 0):
        raise ValueError(f"--dt must be a positive sample period in s, got {args.dt}")
    r = gen(args.order, amplitude=args.amplitude, periods=args.periods, offset=args.offset)
    rec = Record(dt=args.dt, fast={"r": r}, units={"r": args.unit},
                 metadata={"kind": f"{args.kind} PRBS", "order": str(args.order),
                           "amplitude": repr(args.amplitude), "periods": str(args.periods),
                           "offset": repr(args.offset)})
    write_record(Path(args.output), rec)
    print(f"wrote {len(r)} samples ({len(r) * args.dt:.3f} s at dt={args.dt} s) "
          f"to {args.output}")
    return 0

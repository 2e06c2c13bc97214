"""``vvtlab export``: a controller model file to C source or a discrete JSON model."""

from __future__ import annotations

import argparse
from typing import Any

from vvtlab.cli._common import finite_float, outputs_for
from vvtlab.design import export_controller
from vvtlab.io import load_model


def register(sub: Any) -> argparse.ArgumentParser:
    p: argparse.ArgumentParser = sub.add_parser(
        "export", help="export a controller as C code or a discrete JSON model",
        description="Discretize a controller model file (unless already discrete) and write "
                    "self-contained C (init + step, no allocation) or a JSON model file.")
    p.add_argument("controller", help="controller model file (JSON)")
    p.add_argument("--dt", type=finite_float, default=0.005,
                   help="controller tick, s (default 0.005)")
    p.add_argument("--method", choices=("tustin", "zoh"), default="tustin",
                   help="discretization (default tustin)")
    p.add_argument("--lang", choices=("c", "json"), default="c", help="output form")
    p.add_argument("--name", default="vvt_ctrl", help="C identifier prefix (default vvt_ctrl)")
    p.add_argument("-o", "--output", required=True, help="file to write")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    with outputs_for({"-o": args.output}, inputs=[args.controller]):
        k = load_model(args.controller)
        export_controller(k, args.output, lang=args.lang, dt=args.dt, method=args.method,
                          name=args.name, metadata={"source": str(args.controller)})
    print(f"wrote {args.lang} controller ({k.nstates} states, dt={args.dt} s, "
          f"{args.method if not k.isdtime() else 'already discrete'}) to {args.output}")
    return 0

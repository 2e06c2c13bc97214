"""``vvtlab export``: a controller model file to C (.h + .c), a JSON model or MATLAB .mat."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from vvtlab.cli._common import finite_float, outputs_for
from vvtlab.cli._main import CliError


def register(sub: Any) -> argparse.ArgumentParser:
    p: argparse.ArgumentParser = sub.add_parser(
        "export", help="export a controller as C code, a discrete JSON model or a .mat file",
        description="Discretize a controller model file (unless already discrete) and write "
                    "C (NAME.h + NAME.c: state struct, init + step, no allocation), a JSON "
                    "model file or a MATLAB .mat (A, B, C, D, Ts).")
    p.add_argument("controller", help="controller model file (JSON)")
    p.add_argument("--dt", type=finite_float, default=0.005,
                   help="controller tick, s (default 0.005)")
    p.add_argument("--method", choices=("tustin", "zoh"), default="tustin",
                   help="discretization (default tustin)")
    p.add_argument("--lang", choices=("c", "json", "mat"), default="c", help="output form")
    p.add_argument("--name", default="vvt_ctrl", help="C identifier prefix (default vvt_ctrl)")
    p.add_argument("--precision", choices=("double", "float"), default="double",
                   help="C arithmetic type (default double)")
    p.add_argument("--limits", metavar="LO,HI", default=None,
                   help="C only: clamp the output to [LO, HI] with anti-windup (the state "
                        "follows the clamped output)")
    p.add_argument("-o", "--output", required=True,
                   help="file to write (C: the .c file; its .h is written beside it)")
    p.set_defaults(func=run)
    return p


def _parse_limits(text: str | None) -> tuple[float, float] | None:
    if text is None:
        return None
    try:
        lo, hi = (float(x) for x in text.split(","))
    except ValueError as exc:
        raise CliError(f"--limits: expected LO,HI (two numbers), got {text!r}") from exc
    if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
        raise CliError(f"--limits: expected finite LO < HI, got {text!r}")
    return lo, hi


def run(args: argparse.Namespace) -> int:
    from vvtlab.design import export_controller
    from vvtlab.io import load_model

    limits = _parse_limits(args.limits)
    if args.lang != "c" and (limits is not None or args.precision != "double"):
        raise CliError("--limits and --precision apply to --lang c only")
    out = Path(args.output)
    want = {"c": ".c", "json": ".json", "mat": ".mat"}[args.lang]
    if out.suffix.lower() != want:
        raise CliError(f"-o: a --lang {args.lang} output must end in {want}, got {out.name!r}")
    outputs = {"-o": out, "-o (header)": out.with_suffix(".h") if args.lang == "c" else None}
    with outputs_for(outputs, inputs=[args.controller]):
        k = load_model(args.controller)
        export_controller(k, out, lang=args.lang, dt=args.dt, method=args.method,
                          name=args.name, precision=args.precision, limits=limits,
                          metadata={"source": str(args.controller)})
    files = f"{out.with_suffix('.h')} and {out}" if args.lang == "c" else str(out)
    print(f"wrote {args.lang} controller ({k.nstates} states, dt={args.dt} s, "
          f"{args.method if not k.isdtime() else 'already discrete'}"
          + (f", limits [{limits[0]}, {limits[1]}]" if limits else "") + f") to {files}")
    return 0

"""``vvtlab design``: OCC and baseline (P, PI, PD) controllers to a model file."""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from vvtlab.cli._common import finite_float, outputs_for


def _weight(text: str, name: str) -> Any:
    from vvtlab.design import parse_numbers

    vals = parse_numbers(text, name)
    return vals[0] if len(vals) == 1 else np.diag(vals)


def register(sub: Any) -> argparse.ArgumentParser:
    p: argparse.ArgumentParser = sub.add_parser(
        "design", help="design a controller (OCC, P, PI, PD) for a model file",
        description="Design a controller and write it (continuous, e -> u with e = r - y) "
                    "as a vvtlab model file.")
    kinds = p.add_subparsers(dest="kind", metavar="KIND")
    po = kinds.add_parser("occ", help="output-covariance-constrained design (thesis §3.3)")
    po.add_argument("model", help="plant model file (JSON, D = 0)")
    po.add_argument("--ybar", required=True,
                    help="output-variance bound(s), comma-separated, one per output")
    po.add_argument("--w", default="1", help="process-noise intensity W (scalar or diagonal)")
    po.add_argument("--v", default="0.01", help="measurement-noise intensity V")
    po.add_argument("--r", default="1", help="control weight R (e.g. 1,20 for multi-input)")
    po.add_argument("--integrator", choices=("none", "series", "multi-input"), default="none",
                    help="augmentation: none, series integrator (3.32), integral input (3.33)")
    po.add_argument("--kappa", type=finite_float, default=1.0, help="update exponent (default 1)")
    po.add_argument("--tol", type=finite_float, default=1e-8, help="convergence tolerance")
    po.add_argument("--max-iter", type=int, default=500, help="maximum iterations")
    po.add_argument("--continuous", action="store_true",
                    help="convert a discrete plant (e.g. from `vvtlab identify`) to continuous "
                         "time (zoh, matrix logarithm) and design there, as the thesis does")
    po.add_argument("--drop-feedthrough", action="store_true",
                    help="set the plant's D to zero (OCC's plant (3.13) is strictly proper; an "
                         "identified model carries a tiny D from the sampling)")
    po.add_argument("-o", "--output", required=True, help="controller model file to write")
    po.set_defaults(func=run_occ)
    for kind, helptext in (("p", "proportional"), ("pi", "proportional-integral"),
                           ("pd", "proportional-derivative, filtered")):
        pk = kinds.add_parser(kind, help=f"{helptext} controller")
        pk.add_argument("--kp", type=finite_float, required=True, help="proportional gain")
        if "i" in kind:
            pk.add_argument("--ki", type=finite_float, required=True, help="integral gain (1/s)")
        if "d" in kind:
            pk.add_argument("--kd", type=finite_float, required=True, help="derivative gain (s)")
            pk.add_argument("--tau", type=finite_float, default=0.005,
                            help="derivative-filter time constant, s (default 0.005)")
        pk.add_argument("-o", "--output", required=True, help="controller model file to write")
        pk.set_defaults(func=run_pid)

    def no_kind(args: argparse.Namespace) -> int:
        p.print_help()
        return 2

    p.set_defaults(func=no_kind)
    return p


def run_occ(args: argparse.Namespace) -> int:
    with outputs_for({"-o": args.output}, inputs=[args.model]):
        return _run_occ(args)


def _run_occ(args: argparse.Namespace) -> int:
    from vvtlab.cli._main import CliError
    from vvtlab.design import drop_feedthrough, occ, parse_numbers
    from vvtlab.io import load_model, load_model_metadata, save_model

    plant = load_model(args.model)
    notes = []
    if args.continuous and plant.dt:
        from vvtlab.identification import d2c

        plant = d2c(plant, method="zoh")
        notes.append("plant converted from discrete to continuous time (zoh, matrix logarithm)")
    D = np.asarray(plant.D, dtype=float)
    if np.any(D != 0.0):
        if not args.drop_feedthrough:
            raise CliError(f"{args.model}: the plant has a direct feedthrough D (max |D| = "
                           f"{np.abs(D).max():.3g}); OCC needs a strictly proper plant — pass "
                           "--drop-feedthrough to set D = 0 if it is negligible")
        notes.append(f"feedthrough dropped (max |D| = {np.abs(D).max():.3g})")
        plant = drop_feedthrough(plant)
    ybar = parse_numbers(args.ybar, "--ybar")
    d = occ(plant, ybar=ybar, W=_weight(args.w, "--w"), V=_weight(args.v, "--v"),
            R=_weight(args.r, "--r"), integrator=args.integrator, kappa=args.kappa,
            tol=args.tol, max_iter=args.max_iter)
    meta = {"created_by": "vvtlab design occ", "plant": str(args.model), "ybar": ybar,
            "W": args.w, "V": args.v, "R": args.r, "integrator": args.integrator,
            "q": d.q.tolist(), "Y": np.diag(d.Y).tolist(), "cost": d.cost,
            "iterations": d.iterations, "convention": "e -> u, e = r - y",
            "notes": notes, "domain": "discrete" if plant.dt else "continuous"}
    units = load_model_metadata(args.model).get("units")
    if isinstance(units, dict):  # e has the plant output's unit, u the plant input's
        meta["units"] = {"inputs": units.get("outputs"), "outputs": units.get("inputs")}
    save_model(args.output, d.controller, metadata=meta)
    for note in notes:
        print(f"note: {note}")
    print(f"OCC converged in {d.iterations} iterations: q = {d.q.tolist()}, "
          f"Y = {np.diag(d.Y).tolist()}, cost trace(RU) = {d.cost:.6g}; "
          f"{d.controller.nstates}-state controller written to {args.output}")
    return 0


def run_pid(args: argparse.Namespace) -> int:
    with outputs_for({"-o": args.output}):
        return _run_pid(args)


def _run_pid(args: argparse.Namespace) -> int:
    from vvtlab.design import pid_controller
    from vvtlab.io import save_model

    ki = getattr(args, "ki", 0.0)
    kd = getattr(args, "kd", 0.0)
    tau = getattr(args, "tau", 0.005)
    k = pid_controller(args.kp, ki, kd, tau=tau)
    meta = {"created_by": f"vvtlab design {args.kind}", "kp": args.kp, "ki": ki, "kd": kd,
            "tau": tau if kd else None, "convention": "e -> u, e = r - y"}
    save_model(args.output, k, metadata=meta)
    print(f"{args.kind.upper()} controller kp={args.kp:g} ki={ki:g} kd={kd:g} written to "
          f"{args.output}")
    return 0

"""``vvtlab simulate``: run a closed-loop (or open-loop) simulation, write a record."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from vvtlab.cli._common import (
    add_record_options,
    check_figure,
    finite_float,
    outputs_for,
    read_record_for,
)
from vvtlab.cli._main import CliError

__all__ = ["parse_reference", "register", "run"]


def _ref_help() -> str:
    from vvtlab.signals import REFERENCE_SPECS

    return f"reference (°CA; the command in open loop): {REFERENCE_SPECS}"


def parse_reference(spec: str, t: np.ndarray, *, rpm: float,
                    args: argparse.Namespace | None = None) -> np.ndarray:
    """Reference on the tick grid ``t`` from a CLI spec (``vvtlab.signals.parse_reference``
    with records read by ``vvtlab.read_record``, with ``--channel``/``--fast`` of ``args``);
    errors name ``--reference``."""
    from vvtlab.signals import parse_reference as parse

    opts = args if args is not None else argparse.Namespace()
    try:
        return parse(spec, t, rpm=rpm, read_file=lambda path: read_record_for(path, opts)["r"])
    except (ValueError, OSError, KeyError) as exc:
        msg = str(exc.args[0]) if isinstance(exc, KeyError) and exc.args else str(exc)
        raise CliError(f"--{msg}" if msg.startswith("reference") else f"--reference: {msg}"
                       ) from None


def _bias(spec: str | None, plant: Any, ref: np.ndarray) -> Any:
    """``--bias``: a command in the plant's unit, or ``null[:PHASE]``, the command that
    holds PHASE °CA (default: the mean reference) on plants that know it."""
    if spec is None:
        return None
    kind, _, body = spec.partition(":")
    if kind.strip().lower() != "null":
        try:
            return float(spec)
        except ValueError:
            raise CliError(f"--bias: expected a number or null[:PHASE], got {spec!r}") from None
    if not callable(getattr(plant, "null_duty", None)):
        raise CliError(f"--bias null: the plant {type(plant).__name__} has no null duty; "
                       "give the bias as a number")
    try:
        phase = float(body) if body.strip() else float(np.mean(ref))
    except ValueError:
        raise CliError(f"--bias null: PHASE must be a number in °CA, got {body!r}") from None
    return plant.null_duty(phase)


def _option(text: str) -> tuple[str, Any]:
    key, sep, val = text.partition("=")
    if not sep or not key.strip():
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    v: Any = val
    for conv in (int, float):
        try:
            v = conv(val)
            break
        except ValueError:
            continue
    return key.strip().replace("-", "_"), v


def register(sub: Any) -> argparse.ArgumentParser:
    p: argparse.ArgumentParser = sub.add_parser(
        "simulate", help="simulate a VVT control loop on a virtual plant",
        description="Multi-rate simulation: 5 ms controller ticks, cam phase sampled at "
                    "crank events, quantized and held.  Writes a record (.csv/.npz/.mat/"
                    ".mf4) with channels t, r, u, rpm, y, phase_true and the event "
                    "channel phase.")
    p.add_argument("--plant", required=True,
                   help="plant name: hydraulic-bench, engine-dyno, hil, evvt-bench, "
                        "evvt-model, evvt-linear, or one registered with "
                        "vvtlab.plants.register_plant (an unknown name lists them all)")
    p.add_argument("--rpm", type=finite_float, default=1500.0,
                   help="engine speed, rpm (default 1500)")
    p.add_argument("--oil-psi", type=finite_float, default=None, help="oil pressure, psi (plants "
                   "that take it)")
    p.add_argument("--plant-option", type=_option, action="append", default=[],
                   metavar="KEY=VALUE", help="further plant option (repeatable)")
    ctrl = p.add_mutually_exclusive_group(required=True)
    ctrl.add_argument("--controller", help="controller model file (JSON, e -> u)")
    ctrl.add_argument("--gain", type=finite_float, help="proportional controller gain")
    ctrl.add_argument("--open-loop", action="store_true",
                      help="no controller: the reference is the command")
    p.add_argument("--feedforward", default="none",
                   help="'none' (default), 'evvt[:TAU]' (4.32)-(4.33), or 'half-speed' (4.38)")
    p.add_argument("--reference", required=True, help=_ref_help())
    add_record_options(p, what="a file:PATH reference (its channel r: --channel r=NAME)")
    p.add_argument("--bias", default=None, metavar="V|null[:PHASE]",
                   help="constant command added to the controller's (the null-duty bias of "
                        "thesis §3.6.1): a number in the command's unit (V), or 'null' for "
                        "the hydraulic plants' null duty at PHASE °CA (default: the mean "
                        "reference), so the phase does not sit at a stop")
    p.add_argument("--duration", type=finite_float, required=True, help="run length, s")
    p.add_argument("--dt", type=finite_float, default=0.005, help="controller tick, s (0.005)")
    p.add_argument("--events-per-cycle", type=int, default=4,
                   help="cam samples per engine cycle (4)")
    p.add_argument("--quantization", type=finite_float, default=1.0,
                   help="measurement resolution, °CA (1; 0 = off)")
    p.add_argument("--initial-phase", type=finite_float, default=None, help="start phase, °CA")
    p.add_argument("--seed", type=int, default=0, help="random seed (0)")
    p.add_argument("-o", "--output", required=True, help="output record file")
    p.add_argument("--plot", default=None, help="also write a figure (e.g. run.png)")
    p.set_defaults(func=run)
    return p


def _feedforward(spec: str, dt: float) -> Any:
    kind, _, body = spec.partition(":")
    kind = kind.strip().lower()
    if kind in ("", "none"):
        return None
    from vvtlab import design

    if kind == "evvt":
        if body:
            try:
                tau = float(body)
            except ValueError:
                raise ValueError(f"--feedforward evvt: TAU must be a number in s, "
                                 f"got {body!r}") from None
            return design.EVVTFeedforward(tau=tau, dt=dt)
        return design.EVVTFeedforward(dt=dt)
    if kind == "half-speed":
        return design.HalfSpeedFeedforward(dt=dt)
    raise ValueError(f"--feedforward: expected none, evvt[:TAU] or half-speed, got {spec!r}")


def run(args: argparse.Namespace) -> int:
    check_figure(args.plot, "--plot")
    ref_file = args.reference.partition(":")[2] if args.reference.strip().lower().startswith(
        "file:") else None
    with outputs_for({"-o": args.output, "--plot": args.plot}, inputs=[args.controller, ref_file]):
        return _run(args)


def _run(args: argparse.Namespace) -> int:
    from vvtlab.io import load_model, write_record
    from vvtlab.plants import make_plant
    from vvtlab.signals import time_grid
    from vvtlab.simulation import simulate

    for name, val in (("--duration", args.duration), ("--dt", args.dt), ("--rpm", args.rpm)):
        if not (np.isfinite(val) and val > 0):
            raise ValueError(f"{name} must be a positive number, got {val}")
    out = Path(args.output)
    options = dict(args.plant_option)
    options["rpm"] = args.rpm
    if args.oil_psi is not None:
        options["oil_psi"] = args.oil_psi
    try:
        plant = make_plant(args.plant, **options)
    except ValueError as exc:
        raise CliError(f"--plant: {exc}") from None
    if args.controller:
        controller: Any = load_model(args.controller)
    elif args.gain is not None:
        controller = args.gain
    else:
        controller = None
    from vvtlab._validate import check_samples
    from vvtlab.simulation import MAX_TICKS

    check_samples(args.duration / args.dt, "simulate", f"--duration {args.duration:g} s at "
                  f"--dt {args.dt:g} s", limit=MAX_TICKS)
    t = time_grid(args.duration, args.dt)
    ref = parse_reference(args.reference, t, rpm=args.rpm, args=args)
    bias = _bias(args.bias, plant, ref)
    res = simulate(plant, controller, ref, duration=args.duration, dt=args.dt, rpm=args.rpm,
                   events_per_cycle=args.events_per_cycle, quantization=args.quantization,
                   feedforward=_feedforward(args.feedforward, args.dt), rng=args.seed,
                   initial_phase=args.initial_phase, bias=bias)
    rec = res.to_record()
    meta = dict(rec.metadata)
    meta.update({"created_by": "vvtlab simulate", "plant": args.plant,
                 "reference": args.reference, "controller_source":
                 args.controller or ("gain " + repr(args.gain) if args.gain is not None
                                     else "open loop"),
                 "feedforward": args.feedforward,
                 "bias": "" if bias is None else repr(np.asarray(bias).tolist()),
                 "oil_psi": "" if args.oil_psi is None else repr(args.oil_psi)})
    from vvtlab.io import Record

    rec = Record(dt=rec.dt, fast=rec.fast, events=rec.events, t0=rec.t0, units=rec.units,
                 metadata=meta)
    write_record(out, rec)
    msg = (f"simulated {args.duration:g} s of {args.plant} at {args.rpm:g} rpm: "
           f"{res.time.size} ticks, {res.event_times.size} cam events -> {out}")
    if args.plot:
        from vvtlab.plotting import plot_simulation

        plot_simulation(res, path=args.plot, title=f"{args.plant}, {args.rpm:g} rpm, "
                        f"{args.reference}")
        msg += f"; figure {args.plot}"
    print(msg)
    return 0

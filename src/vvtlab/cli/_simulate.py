"""``vvtlab simulate``: run a closed-loop (or open-loop) simulation, write a record."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from vvtlab.cli._common import check_figure, finite_float, outputs_for
from vvtlab.cli._main import CliError

__all__ = ["parse_reference", "register", "run"]

_REF_HELP = (
    "reference (°CA; the command in open loop): 'const:V', 'step:FROM,TO,TIME', "
    "'square:LOW,HIGH,PERIOD', 'sine:MEAN,AMPLITUDE,FREQ_HZ', "
    "'hcci:INITIAL,CHANGE,START' (SI-HCCI transition over 3 engine cycles), "
    "'prbs:ORDER,AMPLITUDE[,OFFSET]' (inverse PRBS), or 'file:PATH' (channel r of a record)")


def _floats(body: str, n_min: int, n_max: int, kind: str) -> list[float]:
    try:
        vals = [float(v) for v in body.split(",")] if body.strip() else []
    except ValueError:
        raise ValueError(f"--reference {kind}: expected numbers separated by commas, "
                         f"got {body!r}") from None
    if not n_min <= len(vals) <= n_max:
        want = str(n_min) if n_min == n_max else f"{n_min}..{n_max}"
        raise ValueError(f"--reference {kind}: expected {want} numbers, got {len(vals)}")
    if not all(np.isfinite(vals)):
        raise ValueError(f"--reference {kind}: numbers must be finite, got {body!r}")
    return vals


def _at_least(value: float, low: float, what: str, kind: str, *, strict: bool) -> None:
    if value < low or (strict and value == low):
        raise ValueError(f"--reference {kind}: {what} must be {'>' if strict else '>='} "
                         f"{low:g}, got {value:g}")


def parse_reference(spec: str, t: np.ndarray, *, rpm: float) -> np.ndarray:
    """Reference on the tick grid ``t`` from a CLI spec (see ``--reference``).

    Raises
    ------
    ValueError
        Unknown kind or wrong numbers (message names ``--reference``).
    """
    from vvtlab import signals

    kind, _, body = spec.partition(":")
    kind = kind.strip().lower()
    if kind == "const":
        (v,) = _floats(body, 1, 1, kind)
        return np.full(t.size, v)
    if kind == "step":
        a, b, ts = _floats(body, 3, 3, kind)
        _at_least(ts, 0.0, "TIME (s)", kind, strict=False)
        return signals.steps(t, [a, b], [ts])
    if kind == "square":
        lo, hi, per = _floats(body, 3, 3, kind)
        _at_least(per, 0.0, "PERIOD (s)", kind, strict=True)
        return signals.square_wave(t, lo, hi, per)
    if kind == "sine":
        mean, amp, f = _floats(body, 3, 3, kind)
        _at_least(f, 0.0, "FREQ_HZ", kind, strict=True)
        if t.size > 1 and f >= 0.5 / float(t[1] - t[0]):
            raise ValueError(f"--reference sine: FREQ_HZ {f:g} is at or above the Nyquist "
                             f"frequency {0.5 / float(t[1] - t[0]):g} Hz of the tick")
        return signals.sinusoid(t, amplitude=amp, frequency=f, mean=mean)
    if kind == "hcci":
        init, change, start = _floats(body, 3, 3, kind)
        _at_least(start, 0.0, "START (s)", kind, strict=False)
        return signals.si_hcci_transition(t, rpm=rpm, start=start, initial=init,
                                          change=change)
    if kind == "prbs":
        vals = _floats(body, 2, 3, kind)
        order = int(vals[0])
        if order != vals[0]:
            raise ValueError(f"--reference prbs: ORDER must be an integer, got {vals[0]}")
        one = signals.inverse_prbs(order, amplitude=vals[1],
                                   offset=vals[2] if len(vals) > 2 else 0.0)
        reps = int(np.ceil(t.size / one.size))
        return np.tile(one, reps)[: t.size]
    if kind == "file":
        from vvtlab.io import read_record

        rec = read_record(Path(body))
        if "r" not in rec.fast:
            raise ValueError(f"--reference file: {body} has no fast channel 'r'")
        r = np.asarray(rec.fast["r"], dtype=float)
        if r.size < t.size:
            raise ValueError(f"--reference file: {body} has {r.size} samples, the run needs "
                             f"{t.size}")
        return r[: t.size]
    raise ValueError(f"--reference: unknown kind {kind!r}; {_REF_HELP}")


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
    from vvtlab.plants import plant_names

    p.add_argument("--plant", required=True,
                   help=f"plant name: {', '.join(plant_names())}")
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
    p.add_argument("--reference", required=True, help=_REF_HELP)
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
    ref = parse_reference(args.reference, t, rpm=args.rpm)
    res = simulate(plant, controller, ref, duration=args.duration, dt=args.dt, rpm=args.rpm,
                   events_per_cycle=args.events_per_cycle, quantization=args.quantization,
                   feedforward=_feedforward(args.feedforward, args.dt), seed=args.seed,
                   initial_phase=args.initial_phase)
    rec = res.to_record()
    meta = dict(rec.metadata)
    meta.update({"created_by": "vvtlab simulate", "plant": args.plant,
                 "reference": args.reference, "controller_source":
                 args.controller or ("gain " + repr(args.gain) if args.gain is not None
                                     else "open loop"),
                 "feedforward": args.feedforward,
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

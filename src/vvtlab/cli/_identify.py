"""``vvtlab identify``: closed-loop multi-rate PRBS q-Markov COVER identification."""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from vvtlab._validate import check_integer
from vvtlab.cli._common import (
    add_record_options,
    finite_float,
    outputs_for,
    read_record_for,
    record_note,
)
from vvtlab.cli._main import CliError

PLOT_FILES = ("singular-values.png", "bode.png", "step.png")


def register(sub: Any) -> argparse.ArgumentParser:
    p: argparse.ArgumentParser = sub.add_parser(
        "identify", help="identify a plant model from (closed-loop, multi-rate) data",
        description="Markov parameters -> q-Markov COVER -> open-loop plant (thesis ch. 2-3). "
                    "DATA is a record (CSV, NPZ, .mat, .mf4) read by vvtlab.io.read_record; "
                    "the model is written as a vvtlab JSON model file.")
    p.add_argument("data", metavar="DATA", help="record file (.csv .npz .mat .mf4)")
    p.add_argument("--input", required=True, metavar="COL",
                   help="excitation column (reference r for the controller setup); "
                        "general setup: r1,r2")
    p.add_argument("--output", required=True, metavar="COL",
                   help="output column (a fast or an event channel, e.g. phase)")
    p.add_argument("--dt", type=finite_float, required=True, help="fast (input) period, s")
    p.add_argument("--output-time", metavar="COL", default=None,
                   help="column with the output's sample times, s (default: the event "
                        "channel's own times, or the fast grid)")
    add_record_options(p, what="DATA")
    p.add_argument("--markov", type=int, required=True, metavar="Q",
                   help="number of Markov parameters matched")
    p.add_argument("--order", required=True, metavar="N",
                   help="model order, or 'auto': singular-value gap plus the fit of the "
                        "recorded output, never an unstable model or one with the wrong DC "
                        "sign (scores printed)")
    p.add_argument("--setup", default="open-loop",
                   choices=("open-loop", "general", "controller", "compensator"))
    p.add_argument("--controller", metavar="SPEC", default=None,
                   help="loop controller: P:KP, PI:KP,KI or PI:kp=KP,ki=KI (KP + KI/s, "
                        "Tustin at --dt) or a model file")
    p.add_argument("--command", metavar="COL", default=None,
                   help="recorded command column (controller setup): checked against "
                        "K(r - y) from --controller and used to identify the plant")
    p.add_argument("--prbs-order", type=int, default=None, metavar="n",
                   help="PRBS order of the excitation (detected when omitted)")
    p.add_argument("--output-mode", default="samples", choices=("samples", "held"),
                   help="event output as slow samples (default) or held on the fast grid "
                        "(what the controller sees; includes the sample-and-hold delay)")
    p.add_argument("--no-feedthrough", action="store_true",
                   help="the map has no direct feedthrough: set the estimated M_0 to 0 so the "
                        "model is strictly proper (what OCC/LQG design needs)")
    p.add_argument("--method", default="auto", choices=("auto", "prbs", "white", "general"),
                   help="Markov estimator (default auto)")
    p.add_argument("--approach", default="a", choices=("a", "b"),
                   help="(a) solve in discrete time then d2c, (b) d2c then solve (§2.4.1)")
    p.add_argument("--no-cancel", action="store_true",
                   help="keep near-cancelling pole/zero pairs")
    p.add_argument("--cancel-tol", type=finite_float, default=0.05,
                   help="cancel pole/zero pairs within this band around s = 0, rad/s "
                        "(default 0.05; elsewhere pairs cancel within 10 %% of |Re p|)")
    p.add_argument("--arx-order", type=int, default=None,
                   help="ARX order / FIR length of the general estimator")
    p.add_argument("--compare", metavar="MODEL", default=None,
                   help="reference model file drawn in the --plots comparisons")
    p.add_argument("-o", "--output-model", required=True, metavar="MODEL.json",
                   help="model file to write")
    p.add_argument("--name", default="G",
                   help="model name stored in the file (python-control system name, "
                        "default G); its signals are named after the channels")
    p.add_argument("--plots", metavar="DIR", default=None,
                   help="write singular-values.png, bode.png and step.png there")
    p.add_argument("--quiet", action="store_true",
                   help="no progress bar (shown on standard error when it is a terminal)")
    p.set_defaults(func=run)
    return p


def parse_controller(spec: str) -> Any:
    """``--controller``: a model file, else :func:`vvtlab.design.parse_controller`'s spec."""
    path = Path(spec.strip())
    if path.is_file():
        from vvtlab.io import load_model

        return load_model(path)
    from vvtlab.design import parse_controller as from_spec

    try:
        return from_spec(spec, name="--controller")
    except ValueError as exc:
        why = ("a directory" if path.is_dir() else "not a regular file" if path.exists()
               else "no such file")
        raise CliError(f"{exc}; nor a model file ({why})") from None


def run(args: argparse.Namespace) -> int:
    if not (np.isfinite(args.dt) and args.dt > 0):
        raise CliError(f"--dt must be a positive sample period in s, got {args.dt}")
    if args.order.strip().lower() == "auto":
        order: int | None = None
    else:
        try:
            order = int(args.order)
        except ValueError as exc:
            raise CliError(f"--order must be an integer or 'auto', got {args.order!r}") from exc
    out = Path(args.output_model)
    if out.suffix.lower() != ".json":
        raise CliError(f"-o: the model file must end in .json, got {out.name!r}")
    inputs = [args.data, args.compare]
    if args.controller and Path(args.controller.strip()).is_file():
        inputs.append(args.controller.strip())
    from vvtlab.experiments import Progress

    with outputs_for({"-o": out}, inputs=inputs, folder=args.plots, folder_files=PLOT_FILES):
        with Progress("vvtlab identify", enabled=False if args.quiet else None) as progress:
            res, plots, caught, note = _identify(args, out, order, progress)
    if note:
        print(note)
    _print_result(res, args, out, plots, caught)
    return 0


def _identify(args: argparse.Namespace, out: Path, order: int | None,
              progress: Any) -> tuple[Any, list[str], list[warnings.WarningMessage], str | None]:
    """Read, identify, write; the summary is printed by the caller once the bar is gone."""
    from vvtlab import __version__
    from vvtlab.identification import identification_metadata, identify, label_identification
    from vvtlab.io import EventChannel, Record, save_model

    total = 3 if args.plots is None else 4
    progress(1, total, f"reading {args.data}")
    rec = read_record_for(args.data, args, dt=args.dt)
    note = record_note(rec, args.data)
    if not np.isclose(rec.dt, args.dt, rtol=1e-9, atol=0.0):
        raise CliError(f"--dt {args.dt} s differs from the record's fast period {rec.dt} s")
    in_cols, y, times = _channels(args, rec)
    controller = parse_controller(args.controller) if args.controller else None
    if args.command is not None and args.setup != "controller":
        raise CliError(f"--command: a recorded command is used by the controller setup, "
                       f"got --setup {args.setup}")
    if args.command is not None and args.command not in rec.fast:
        raise CliError(f"--command: {args.command!r} is not a fast channel of {args.data} "
                       f"(fast channels: {list(rec.fast)})")
    data = rec
    if times is not None and not (args.output in rec.events
                                  and np.array_equal(times, rec.sample_times(args.output))):
        # --output-time names another column: the output as an event channel at its times
        data = Record(dt=rec.dt, t0=rec.t0, fast=rec.fast, events={
            **{k: v for k, v in rec.events.items() if k != args.output},
            args.output: EventChannel(times, y)})
    check_integer(args.markov, "--markov", lo=2)  # the flag's name, not identify's q
    progress(2, total, f"identifying: {args.setup} setup, q = {args.markov}, order "
                       f"{'auto (scoring each candidate)' if order is None else order}")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RuntimeWarning)  # printed below as warnings
        res = identify(data, input=in_cols, output=args.output, dt=args.dt, q=args.markov,
                       order=order, setup=args.setup, controller=controller,
                       method=args.method, options=_options(args))
    res = label_identification(res, inputs=in_cols, outputs=[args.output], name=args.name)
    meta = identification_metadata(
        res, created_by=f"vvtlab identify (vvtlab {__version__})", data=os.fspath(args.data),
        inputs=in_cols, output=args.output,
        output_time=args.output_time or (args.output if times is not None else None),
        output_mode=args.output_mode, controller=args.controller, command=args.command,
        name=args.name, units=rec.units, time_column=args.time_column)
    progress(3, total, f"writing {out}")
    save_model(out, res.model, metadata=meta)
    plots: list[str] = []
    if args.plots is not None:
        progress(4, total, f"plots in {args.plots}")
        plots = _write_plots(Path(args.plots), res, args.compare)
    return res, plots, caught, note


def _options(args: argparse.Namespace) -> tuple[Any, ...]:
    """The option groups of :func:`vvtlab.identify` from the command line's flags (the
    flags keep their names; this is their one translation)."""
    from vvtlab.identification import CancelRule, LoopOptions, MarkovOptions, PrbsOptions

    groups: list[Any] = [
        PrbsOptions(prbs_order=args.prbs_order),
        MarkovOptions(arx_order=args.arx_order, output_mode=args.output_mode,
                      feedthrough=not args.no_feedthrough)]
    if args.setup != "open-loop":
        groups.append(LoopOptions(approach=args.approach, command=args.command,
                                  cancel=CancelRule(not args.no_cancel, tol=args.cancel_tol)))
    return tuple(groups)


def _channels(args: argparse.Namespace,
              rec: Any) -> tuple[list[str], Any, Any]:
    """``--input`` columns, the output and its sample times (or None)."""
    in_cols = [c.strip() for c in args.input.split(",") if c.strip()]
    if not in_cols:
        raise CliError(f"--input: expected a column name (or r1,r2), got {args.input!r}")
    for c in in_cols:
        if c not in rec.fast:
            raise CliError(f"--input: {c!r} is not a fast channel of {args.data} "
                           f"(fast channels: {list(rec.fast)})")
    if args.output not in rec.channels:
        raise CliError(f"--output: {args.output!r} is not a channel of {args.data} "
                       f"(channels: {list(rec.channels)})")
    y = rec[args.output]
    times = None
    if args.output_time is not None and args.output in rec.events \
            and args.output_time == f"{args.output}_t":
        times = rec.sample_times(args.output)  # the file column NAME_t of event channel NAME
    elif args.output_time is not None:
        if args.output_time not in rec.channels:
            raise CliError(f"--output-time: {args.output_time!r} is not a channel of "
                           f"{args.data}")
        times = np.asarray(rec[args.output_time], dtype=float)
        if times.shape != y.shape:
            raise CliError(f"--output-time: {args.output_time!r} has {times.size} samples, "
                           f"--output has {y.size}")
    elif args.output in rec.events:
        times = rec.sample_times(args.output)
    return in_cols, y, times


def _print_result(res: Any, args: argparse.Namespace, out: Path, plots: list[str],
                  caught: list[warnings.WarningMessage]) -> None:
    """The summary lines; notes that were warnings go to stderr."""
    from vvtlab.identification import dc_gain

    dc = dc_gain(res.model)
    print(f"identified {res.setup} ({res.method} estimator): q={res.q}, order {res.order} "
          f"(suggested {res.suggested_order}), plant states {res.model.nstates}")
    print(f"  DC gain {np.array2string(dc, precision=5)}"
          + (f", cancelled {len(res.cancelled)} pole/zero pair(s)" if res.cancelled else ""))
    if res.continuous is not None and res.continuous.nstates:
        poles = np.sort_complex(res.continuous.poles())
        print(f"  continuous poles {np.array2string(poles, precision=4)} rad/s")
    if res.band is not None:
        rel = np.median(res.band.std_error / np.maximum(res.band.magnitude, 1e-300))
        print(f"  uncertainty band of |G|: ±{res.band.factor:.2g} standard errors from "
              f"{res.band.source} (median s.e. {100 * rel:.2g} % of |G|)"
              + (", drawn in bode.png" if args.plots is not None else ""))
    if res.validation is not None:
        print(f"  validation on the record: {res.validation.reading}")
    if res.trust is not None:
        print(f"  {res.trust.reading()}")
    if res.order_choice is not None:
        held = "held-out " if res.order_choice.criterion == "validation" else ""
        for sc in res.order_choice.scores:
            print(f"  order {sc.order}: {held}fit {sc.fit:6.2f} %, AIC {sc.aic:.4g}, "
                  f"DC {sc.dc:.4g}, "
                  f"{'stable' if sc.stable else 'UNSTABLE'}"
                  + ("" if sc.dc_sign_ok else ", wrong DC sign"))
    alarms = {str(w.message).removeprefix("identify: ") for w in caught}
    for note in res.notes:
        if note in alarms:
            print(f"  WARNING: {note}", file=sys.stderr)
        else:
            print(f"  note: {note}")
    print(f"wrote {out}" + (f" and {len(plots)} plot(s) in {args.plots}" if plots else ""))


def _write_plots(folder: Path, res: Any, compare: str | None) -> list[str]:
    from vvtlab.io import load_model
    from vvtlab.plotting import (
        plot_bode_comparison,
        plot_singular_values,
        plot_step_comparison,
    )

    folder.mkdir(parents=True, exist_ok=True)
    written = []
    p = folder / "singular-values.png"
    plot_singular_values(res, path=p)
    written.append(str(p))
    if res.model.ninputs == 1 and res.model.noutputs == 1:
        models: dict[str, Any] = {"identified (discrete)": res.model}
        if res.continuous is not None:
            models["identified (continuous)"] = res.continuous
        if compare:
            models["reference"] = load_model(compare)
        p = folder / "bode.png"
        plot_bode_comparison(models, path=p, title="Identified open-loop plant",
                             band=res.band)
        written.append(str(p))
        p = folder / "step.png"
        plot_step_comparison(models, path=p, title="Identified open-loop plant: step")
        written.append(str(p))
    return written

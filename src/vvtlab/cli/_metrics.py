"""``vvtlab metrics``: step / tracking / sinusoid metrics of a recorded run."""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np

from vvtlab.cli._common import add_record_options, finite_float, read_record_for, record_note

__all__ = ["register", "run"]


def _dumps(obj: Any) -> str:
    """Strict JSON: NaN and infinities (an unsettled step) become null."""
    def clean(x: Any) -> Any:
        if isinstance(x, float | np.floating):
            return float(x) if np.isfinite(x) else None
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, list | tuple):
            return [clean(v) for v in x]
        if isinstance(x, np.integer):
            return int(x)
        return x

    return json.dumps(clean(obj), allow_nan=False)


def register(sub: Any) -> argparse.ArgumentParser:
    p: argparse.ArgumentParser = sub.add_parser(
        "metrics", help="step, end-of-cycle tracking and sinusoid metrics of a run",
        description="Metrics of a record written by 'vvtlab simulate' (or any record with "
                    "fast channels r and y, optionally u): step metrics per reference "
                    "transition, against the reference level by default (step = the "
                    "reference's change, overshoot °CA beyond it, 10-90 % rise with "
                    "interpolated crossings, settling into ±BAND °CA "
                    "and staying there, final error = final response - reference, control "
                    "effort RMS(u - u_final) and peak |u|, command chatter = peak-to-peak "
                    "and RMS of u - u_final over the last FINAL_WINDOW s of each step), "
                    "or with --cycles the error at the end of each engine cycle, or with "
                    "--sine-hz the closed-loop gain and phase lag.")
    p.add_argument("record", help="record file (.csv, .npz, .mat, .mf4)")
    p.add_argument("--signal", default="y",
                   help="output channel to assess: y (measured, default), phase_true, or "
                        "an event channel such as phase (held onto the tick grid)")
    p.add_argument("--band", type=finite_float, default=1.0, help="settling band, °CA (1)")
    p.add_argument("--final", choices=("reference", "response"), default="reference",
                   help="level the metrics refer to: the reference level (default) or the "
                        "final response (its mean over --final-window)")
    p.add_argument("--final-window", type=finite_float, default=0.25,
                   help="final window of each step, s (0.25): final value, steady "
                        "oscillation and command chatter are taken over it")
    p.add_argument("--skip-first", action="store_true", help="ignore the first transition")
    p.add_argument("--cycles", type=int, default=None,
                   help="report the error y - r at the end of N engine cycles instead")
    p.add_argument("--start", type=finite_float, default=None,
                   help="transition start for --cycles, s (default: first change of r)")
    p.add_argument("--sine-hz", type=finite_float, default=None,
                   help="report gain and phase lag at this frequency instead")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    add_record_options(p, what="the record (alias its channels r, y, u, rpm)")
    p.set_defaults(func=run)
    return p


def _num(x: float | None, fmt: str = ".3f", *, missing: str = "n/a") -> str:
    return missing if x is None or not np.isfinite(x) else format(x, fmt)


def run(args: argparse.Namespace) -> int:
    from vvtlab import metrics
    rec = read_record_for(Path(args.record), args)
    note = record_note(rec, args.record)
    if note and not args.json:
        print(note)
    if "r" not in rec.fast:
        raise ValueError(f"record: {args.record} has no fast channel 'r' "
                         f"(has {', '.join(rec.fast)})")
    t = rec.time
    if args.signal in rec.fast:
        y = np.asarray(rec.fast[args.signal], dtype=float)
    elif args.signal in rec.events:
        ev = rec.events[args.signal]
        y = metrics.held_on_grid(ev.times, ev.values, t)
    else:
        raise ValueError(f"--signal: {args.record} has no channel {args.signal!r} "
                         f"(fast: {', '.join(rec.fast)}; events: {', '.join(rec.events)})")
    r = np.asarray(rec.fast["r"], dtype=float)
    u = np.asarray(rec.fast["u"], dtype=float) if "u" in rec.fast else None
    if args.cycles is not None:
        if "rpm" not in rec.fast:
            raise ValueError("--cycles: the record has no rpm channel")
        rpm = float(np.median(rec.fast["rpm"]))
        ce = metrics.cycle_errors(t, y, r, rpm=rpm, start=args.start, n_cycles=args.cycles)
        if args.json:
            print(_dumps({"start": ce.start, "rpm": ce.rpm, "times": ce.times.tolist(),
                              "errors": ce.errors.tolist(), "mean_abs": ce.mean_abs}))
        else:
            print(f"end-of-cycle error y - r (°CA), {rpm:g} rpm, start {ce.start:g} s")
            for i, (tc, e) in enumerate(zip(ce.times, ce.errors, strict=True), 1):
                print(f"  cycle {i}: t = {tc:.4f} s  error {e:+.2f}")
            print(f"  mean |error| {ce.mean_abs:.2f}")
        return 0
    if args.sine_hz is not None:
        fit = metrics.sinusoid_fit(t, y, r, frequency=args.sine_hz)
        if args.json:
            print(_dumps({"frequency": fit.frequency, "gain": fit.gain,
                              "phase_lag_deg": fit.phase_lag, "periods": fit.periods}))
        else:
            print(f"{fit.frequency:g} Hz: gain {fit.gain:.3f}, phase lag "
                  f"{fit.phase_lag:.1f} deg ({fit.periods} periods fitted)")
        return 0
    rep = metrics.step_metrics(t, y, r, u=u, band=args.band, final=args.final,
                               final_window=args.final_window, skip_first=args.skip_first)
    if args.json:
        print(_dumps({"steps": [dataclasses.asdict(s) for s in rep.steps],
                      "advance": dataclasses.asdict(rep.advance),
                      "retard": dataclasses.asdict(rep.retard)}))
        return 0
    cu = rec.units.get("u") or "command units"
    header = ["t0 (s)", "dir", "step (°CA)", "overshoot (°CA)", "rise (s)", "settling (s)",
              "final error (°CA)", "osc (°CA)", f"effort RMS ({cu})", f"peak |u| ({cu})",
              f"chatter p-p ({cu})", f"chatter RMS ({cu})"]
    rows = [[f"{s.t_start:.3f}", s.direction, f"{s.step:.2f}", f"{s.overshoot:.2f}",
             _num(s.rise_time, missing="not reached"),
             _num(s.settling_time, missing="not settled"), _num(s.final_error, "+.2f"),
             f"{s.steady_oscillation:.1f}", _num(s.effort_rms), _num(s.peak_command),
             _num(s.command_ptp), _num(s.command_rms)] for s in rep.steps]
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
    for line in (header, *rows):
        print("  ".join(c.rjust(w) for c, w in zip(line, widths, strict=True)))
    for sm in (rep.advance, rep.retard):
        if sm.count:
            print(f"mean {sm.direction} ({sm.count}): overshoot {_num(sm.overshoot, '.2f')} °CA, "
                  f"rise {_num(sm.rise_time)} s, settling "
                  f"{_num(sm.settling_time, missing='n/a')} s"
                  + (f" ({sm.n_unsettled} not settled)" if sm.n_unsettled else "")
                  + f", |final error| {_num(sm.abs_final_error, '.2f')} °CA")
    return 0

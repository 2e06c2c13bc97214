"""``vvtlab metrics``: step / tracking / sinusoid metrics of a recorded run."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from vvtlab.cli._common import finite_float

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
                    "transition (overshoot ° beyond the final value, 10-90 %% rise, "
                    "settling into ±BAND °CA, control effort RMS(u - u_final) and peak |u|), "
                    "or with --cycles the error at the end of each engine cycle, or with "
                    "--sine-hz the closed-loop gain and phase lag.")
    p.add_argument("record", help="record file (.csv, .npz, .mat, .mf4)")
    p.add_argument("--signal", default="y",
                   help="output channel to assess: y (measured, default), phase_true, or "
                        "an event channel such as phase (held onto the tick grid)")
    p.add_argument("--band", type=finite_float, default=1.0, help="settling band, °CA (1)")
    p.add_argument("--final", choices=("response", "reference"), default="response",
                   help="final value: mean response over --final-window (default) or "
                        "the reference level")
    p.add_argument("--final-window", type=finite_float, default=0.25,
                   help="averaging window for final values, s (0.25)")
    p.add_argument("--skip-first", action="store_true", help="ignore the first transition")
    p.add_argument("--cycles", type=int, default=None,
                   help="report the error y - r at the end of N engine cycles instead")
    p.add_argument("--start", type=finite_float, default=None,
                   help="transition start for --cycles, s (default: first change of r)")
    p.add_argument("--sine-hz", type=finite_float, default=None,
                   help="report gain and phase lag at this frequency instead")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=run)
    return p


def _num(x: float, fmt: str = ".3f") -> str:
    return "nan" if not np.isfinite(x) else format(x, fmt)


def run(args: argparse.Namespace) -> int:
    from vvtlab import metrics
    from vvtlab.io import read_record

    rec = read_record(Path(args.record))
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
        print(_dumps({"steps": [s.__dict__ for s in rep.steps],
                          "advance": rep.advance.__dict__, "retard": rep.retard.__dict__}))
        return 0
    print(f"{'t0 (s)':>8} {'dir':>8} {'step':>7} {'overshoot':>9} {'rise (s)':>8} "
          f"{'settle (s)':>10} {'osc':>5} {'effort':>7} {'peak|u|':>7}")
    for s in rep.steps:
        print(f"{s.t_start:8.3f} {s.direction:>8} {s.step:7.2f} {s.overshoot:9.2f} "
              f"{_num(s.rise_time):>8} {_num(s.settling_time):>10} "
              f"{s.steady_oscillation:5.1f} {_num(s.effort_rms):>7} {_num(s.peak_command):>7}")
    for sm in (rep.advance, rep.retard):
        if sm.count:
            print(f"mean {sm.direction} ({sm.count}): overshoot {sm.overshoot:.2f}°, rise "
                  f"{_num(sm.rise_time)} s, settling {_num(sm.settling_time)} s"
                  + (f" ({sm.n_unsettled} unsettled)" if sm.n_unsettled else ""))
    return 0

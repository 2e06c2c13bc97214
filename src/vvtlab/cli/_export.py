"""``vvtlab export``: a model file to C (.h + .c), a JSON model, MATLAB .mat or an FMU."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from vvtlab._validate import one_line
from vvtlab.cli._common import finite_float, outputs_for
from vvtlab.cli._main import CliError

_SUFFIX = {"c": ".c", "json": ".json", "mat": ".mat", "fmu": ".fmu"}


def register(sub: Any) -> argparse.ArgumentParser:
    p: argparse.ArgumentParser = sub.add_parser(
        "export", help="export a controller or model as C code, a discrete JSON model, a "
                       ".mat file or an FMU (FMI 2.0 co-simulation)",
        description="Discretize a controller model file (unless already discrete) and write "
                    "C (NAME.h + NAME.c: state struct, init + step, no allocation; NAME is "
                    "the output file's name unless --name), a JSON model file, a MATLAB "
                    ".mat (A, B, C, D, Ts) or an FMU (FMI 2.0 co-simulation: the same C "
                    "code plus an FMI wrapper, compiled with the system C compiler cc). "
                    "The format follows the output's suffix unless --format is given.")
    p.add_argument("controller", nargs="?", default=None,
                   help="controller or identified model file (JSON), or a sweep's "
                        "results.parquet: the gain-scheduled controller over its rpm x oil "
                        "pressure grid (C or FMU; the FMU's inputs are e, rpm, oil_psi)")
    p.add_argument("--dt", type=finite_float, default=None,
                   help="sample time, s: required for a continuous controller (e.g. 0.005), "
                        "checked for a discrete one")
    p.add_argument("--method", choices=("tustin", "zoh"), default="tustin",
                   help="discretization (default tustin)")
    p.add_argument("--format", "--lang", dest="format", choices=tuple(_SUFFIX), default=None,
                   help="output form (default: from the suffix of -o: .c, .json, .mat, .fmu)")
    p.add_argument("--name", default=None,
                   help="C identifier prefix and include guard (C, FMU modelIdentifier); "
                        "default: the output file's name (k_f32.c -> k_f32)")
    p.add_argument("--precision", choices=("double", "float"), default="double",
                   help="C arithmetic type (default double; C only)")
    p.add_argument("--limits", metavar="LO,HI", default=None,
                   help="C and FMU: clamp the output to [LO, HI] with anti-windup (the state "
                        "follows the clamped output); tunable parameters in the FMU")
    p.add_argument("--role", choices=("auto", "controller", "model"), default="auto",
                   help="FMU: a controller (e -> u) or an identified model (u -> phase); "
                        "auto: a model if the file was written by identify")
    p.add_argument("--sources-only", action="store_true",
                   help="FMU: write the sources without a binary (no C compiler needed)")
    p.add_argument("--feedforward", metavar="evvt[:TAU]|half-speed", default=None,
                   help="FMU of a feedforward term instead of a file: 'evvt[:TAU]' "
                        "(4.32)-(4.33) or 'half-speed' (4.38), inputs r and rpm (at --dt, "
                        "default 0.005 s)")
    p.add_argument("--schedule-controller", default="OCC", metavar="NAME",
                   help="sweep table: whose designs to schedule (default OCC)")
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


def _format(args: argparse.Namespace, out: Path) -> str:
    by_suffix = {v: k for k, v in _SUFFIX.items()}.get(out.suffix.lower())
    if args.format is None:
        if by_suffix is None:
            raise CliError(f"-o: cannot tell the format from {out.name!r}: end it in .c, "
                           ".json, .mat or .fmu, or give --format")
        return by_suffix
    want = _SUFFIX[args.format]
    if out.suffix.lower() != want:
        raise CliError(f"-o: a --format {args.format} output must end in {want}, "
                       f"got {out.name!r}")
    return str(args.format)


def _units(meta: dict[str, Any], k: Any) -> dict[str, str]:
    """Units per signal name from a model file's ``metadata.units`` (identify, design occ)."""
    units = meta.get("units")
    out: dict[str, str] = {}
    if isinstance(units, dict):
        for key, labels in (("inputs", k.input_labels), ("outputs", k.output_labels)):
            vals = units.get(key)
            if isinstance(vals, list):
                out.update({lab: v for lab, v in zip(labels, vals, strict=False)
                            if isinstance(v, str) and v})
    return out


def _schedule(path: str, controller: str) -> Any:
    """The gain-scheduled controller of a sweep table (``vvtlab.sweep.lpv_schedule``)."""
    try:
        import pandas as pd

        from vvtlab.sweep import lpv_schedule
    except ImportError as exc:
        raise CliError(f"a sweep table needs the 'sweep' extra (pandas, pyarrow): {exc}"
                       ) from None
    try:
        table = pd.read_parquet(path)
    except (OSError, ValueError, ImportError) as exc:
        raise CliError(f"{path}: cannot be read as a sweep table ({one_line(exc, 200)})"
                       ) from None
    try:
        return lpv_schedule(table, controller=controller)
    except KeyError as exc:
        raise CliError(f"{path}: not a vvtlab sweep table (no column {exc})") from None
    except (ValueError, TypeError) as exc:
        raise CliError(f"{path}: {one_line(exc, 300)}") from None


def _what(args: argparse.Namespace) -> str:
    if args.feedforward is not None:
        if args.controller is not None:
            raise CliError("--feedforward replaces the model file: give one or the other")
        return "feedforward"
    if args.controller is None:
        raise CliError("give a model file (JSON), a sweep's results.parquet, or "
                       "--feedforward")
    return "schedule" if str(args.controller).lower().endswith(".parquet") else "model"


def run(args: argparse.Namespace) -> int:
    from vvtlab.design import c_name

    limits = _parse_limits(args.limits)
    out = Path(args.output)
    fmt = _format(args, out)
    what = _what(args)
    if fmt not in ("c", "fmu") and limits is not None:
        raise CliError("--limits applies to C and FMU outputs only")
    if fmt != "c" and args.precision != "double":
        raise CliError("--precision applies to C outputs only (an FMU computes in double)")
    if fmt != "fmu" and (args.sources_only or args.role != "auto"):
        raise CliError("--sources-only and --role apply to FMU outputs only")
    if what == "feedforward" and fmt != "fmu":
        raise CliError("--feedforward: only as an FMU (-o NAME.fmu)")
    if what == "schedule" and fmt not in ("c", "fmu"):
        raise CliError("a gain schedule exports as C or an FMU (-o NAME.c or NAME.fmu)")
    if what != "model" and (limits is not None or args.role != "auto"):
        raise CliError("--limits and --role apply to a controller or model file")
    if args.name is not None and c_name(args.name) != args.name:
        raise CliError(f"--name: must be a C identifier (letters, digits, _; not starting "
                       f"with a digit), got {args.name!r}")
    name = args.name if args.name is not None else c_name(out)
    outputs = {"-o": out, "-o (header)": out.with_suffix(".h") if fmt == "c" else None}
    with outputs_for(outputs, inputs=[args.controller]):
        if what == "model":
            return _run_model(args, out, fmt, name, limits)
        return _run_other(args, out, fmt, name, what)


def _run_other(args: argparse.Namespace, out: Path, fmt: str, name: str, what: str) -> int:
    from vvtlab.design import export_fmu, export_lpv_c
    from vvtlab.io import atomic_write_text

    if what == "feedforward":
        from vvtlab.cli._simulate import _feedforward

        dt = 0.005 if args.dt is None else args.dt
        try:
            model = _feedforward(args.feedforward, dt)
        except ValueError as exc:
            raise CliError(str(exc)) from None
        if model is None:
            raise CliError("--feedforward: 'none' has nothing to export")
        text = f"feedforward {args.feedforward}"
    else:
        model = _schedule(args.controller, args.schedule_controller)
        text = (f"gain-scheduled {args.schedule_controller} ({len(model.rpms)} rpm x "
                f"{len(model.pressures)} oil pressures, {model.n_states} states)")
    if fmt == "fmu":
        export_fmu(model, out, name=name, dt=args.dt, method=args.method,
                   binary=not args.sources_only)
        print("wrote FMU (FMI 2.0 co-simulation" + (", sources only" if args.sources_only
              else ", binary for this platform") + f") of the {text}, dt={model.dt} s, "
              f"C prefix {name}, to {out}")
    else:
        code = export_lpv_c(model, name=name, precision=args.precision,
                            header_name=out.with_suffix(".h").name)
        atomic_write_text(out.with_suffix(".h"), code.header)
        atomic_write_text(out, code.source)
        print(f"wrote C {text}, dt={model.dt} s, C prefix {name}, to "
              f"{out.with_suffix('.h')} and {out}")
    return 0


def _run_model(args: argparse.Namespace, out: Path, fmt: str, name: str,
               limits: tuple[float, float] | None) -> int:
    from vvtlab.design import export_controller, export_fmu
    from vvtlab.io import load_model, load_model_metadata

    k = load_model(args.controller)
    if not k.isdtime(strict=True) and args.dt is None:
        raise CliError(f"--dt: {args.controller} is a continuous model; give the sample "
                       "time to discretize it at, e.g. --dt 0.005")
    role = "controller"
    if fmt == "fmu":
        meta = load_model_metadata(args.controller)
        role = args.role
        if role == "auto":  # design writes its sign convention, identify its setup
            made_by = str(meta.get("created_by", ""))
            is_ctrl = str(meta.get("convention", "")).startswith("e -> u")
            role = "model" if not is_ctrl and ("setup" in meta or "markov" in meta
                                               or "identify" in made_by) else "controller"
        export_fmu(k, out, name=name, dt=args.dt, method=args.method,
                   role="model" if role == "model" else "controller",
                   limits=limits, units=_units(meta, k), binary=not args.sources_only)
    else:
        export_controller(k, out, lang=fmt, dt=args.dt, method=args.method,  # type: ignore[arg-type]
                          name=name, precision=args.precision, limits=limits,
                          metadata={"source": str(args.controller)})
    files = f"{out.with_suffix('.h')} and {out}" if fmt == "c" else str(out)
    what = ("FMU (FMI 2.0 co-simulation" + (", sources only" if args.sources_only else
                                           ", binary for this platform") + ") of the "
            if fmt == "fmu" else f"{fmt} ")
    dt_text = f"dt={args.dt} s" if args.dt is not None else f"dt={float(k.dt)} s"
    print(f"wrote {what}{role} ({k.nstates} states, {dt_text}, "
          f"{args.method if not k.isdtime(strict=True) else 'already discrete'}"
          + (f", limits [{limits[0]}, {limits[1]}]" if limits else "")
          + (f", C prefix {name}" if fmt in ("c", "fmu") else "") + f") to {files}")
    return 0

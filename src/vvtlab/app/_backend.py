"""The workbench's calls into vvtlab's library (identification, design, simulation).

The app computes nothing itself: this module only picks the library
function for each step, passes the user's settings and arranges the
results for the charts (:class:`IdentificationView`, :class:`DesignView`).
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:  # pragma: no cover
    from vvtlab.app._session import IdentifySettings, Workbench

__all__ = [
    "DesignView",
    "IdentificationView",
    "design_and_simulate",
    "design_available",
    "design_unavailable_reason",
    "export_controller",
    "identification_view",
    "identify",
    "metadata_number",
    "metadata_text",
    "save_identified",
]


def metadata_text(md: Mapping[str, str], key: str) -> str:
    """A metadata value as stripped text, "" when absent (records from elsewhere have none)."""
    value = md.get(key)
    return "" if value is None else str(value).strip()


def metadata_number(md: Mapping[str, str], key: str) -> float | None:
    """A positive finite number from the metadata, or None when absent or not one."""
    try:
        value = float(metadata_text(md, key))
    except ValueError:
        return None
    return value if math.isfinite(value) and value > 0 else None


def _lib(module: str, name: str) -> Any:
    """``module.name`` or None when that part of vvtlab is not there yet."""
    try:
        mod = importlib.import_module(module)
    except ImportError:
        return None
    return getattr(mod, name, None)


def _need(module: str, name: str) -> Any:
    func = _lib(module, name)
    if func is None:
        raise RuntimeError(f"{module}.{name} is not available in this vvtlab installation")
    return func


# ---- identification -----------------------------------------------------------------
def parse_controller(spec: str | None) -> Any:
    """The loop controller of a CLI-style spec (``P:0.5``, ``PI:0.2,0.1``).

    ``P:k`` is the gain ``k``; ``PI:kp,ki`` is ``kp + ki/s`` (continuous;
    :func:`vvtlab.identify` discretizes it with its default, Tustin), the
    same objects ``vvtlab identify --controller`` builds.
    """
    import control

    if not spec:
        return None
    kind, _, rest = spec.strip().partition(":")
    try:
        values = [float(v) for v in rest.split(",")] if rest else []
    except ValueError:
        values = []
    kind = kind.strip().upper()
    if kind == "P" and len(values) == 1:
        return values[0]
    if kind == "PI" and len(values) == 2:
        return control.tf([values[0], values[1]], [1.0, 0.0])
    raise ValueError(f"controller must be P:kp or PI:kp,ki (e.g. P:0.5, PI:0.2,0.1), "
                     f"got {spec!r}")


def identify(u: NDArray[np.float64], y: NDArray[np.float64], *, dt: float, t0: float,
             output_times: NDArray[np.float64] | None,
             settings: IdentifySettings) -> Any:
    """Call :func:`vvtlab.identify` with the workbench's settings."""
    func = _need("vvtlab.identification", "identify")
    kwargs: dict[str, Any] = {
        "dt": dt, "t0": t0, "markov": settings.markov, "order": settings.order,
        "setup": settings.setup, "method": settings.method,
        "output_times": output_times, "prbs_order": settings.prbs_order,
    }
    if settings.setup != "open-loop":
        kwargs["controller"] = parse_controller(settings.controller)
    return func(u, y, **kwargs)


def save_identified(path: Path, result: Any, settings: IdentifySettings, *,
                    source: str, event_output: bool = False) -> None:
    """Write the identified model with :func:`vvtlab.io.save_model` (CLI format)."""
    from vvtlab import __version__
    from vvtlab.identification import dc_gain
    from vvtlab.io import save_model

    # the same metadata fields as ``vvtlab identify`` writes
    metadata = {
        "created_by": f"vvtlab app (vvtlab {__version__})",
        "data": source,
        "input": list(settings.inputs), "output": settings.output,
        "output_time": settings.output if event_output else None,
        "dt": result.dt, "setup": result.setup, "method": result.method,
        "approach": result.approach, "markov": result.q, "order": result.order,
        "suggested_order": result.suggested_order,
        "prbs_order": result.estimate.prbs_order, "prbs_kind": result.estimate.prbs_kind,
        "periods_used": result.estimate.periods_used, "output_ratio": result.output_ratio,
        "controller": settings.controller if settings.setup != "open-loop" else None,
        "cancelled_pairs": [[repr(p), repr(z)] for p, z in result.cancelled],
        "singular_values": [float(x) for x in result.singular_values[:20]],
        "dc_gain": np.asarray(dc_gain(result.model)).tolist(),
        "model": "open-loop plant, discrete at the input rate (sampling delay lumped in)",
        "notes": list(result.notes),
    }
    save_model(path, result.model, metadata=metadata)


@dataclass(frozen=True)
class IdentificationView:
    """What the identification charts show (all numbers from the library)."""

    singular_values: NDArray[np.float64]
    order: int
    freq_hz: NDArray[np.float64]
    mag_model_db: NDArray[np.float64]
    phase_model_deg: NDArray[np.float64]
    mag_data_db: NDArray[np.float64]
    phase_data_deg: NDArray[np.float64]
    fit_time: NDArray[np.float64]
    fit_measured: NDArray[np.float64]
    fit_model: NDArray[np.float64]
    fit_percent: float
    summary: str
    #: what the Bode and fit charts show, e.g. "closed loop H: r → phase" or "plant: u → y"
    shown: str = ""


def _db(x: NDArray[np.complex128]) -> NDArray[np.float64]:
    return np.asarray(20.0 * np.log10(np.maximum(np.abs(x), 1e-300)))


def identification_view(bench: Workbench, settings: IdentifySettings,
                        result: Any = None) -> IdentificationView:
    """Arrange the identification result of ``bench`` for the charts.

    The identified map is the one whose Markov parameters came from the data:
    the closed-loop model ``H`` for a closed-loop setup, else the plant.  Its
    frequency response is drawn against the data's own: the FIR filter of
    all estimated Markov parameters (``result.estimate.markov``).  The
    time-domain fit simulates the identified map on the recorded input and
    compares it with the measured output at the ticks where each sample is
    used (:func:`vvtlab.identification.event_ticks`).
    """
    import control

    from vvtlab.identification import event_ticks, fit_percent, frequency_response

    if result is None:
        result = bench.result
    rec = bench.record
    assert result is not None and rec is not None
    dt = rec.dt
    fitted = result.closed_loop if result.closed_loop is not None else result.model
    shown = f"{settings.inputs[0]} → {settings.output}"
    shown = (f"closed loop H: {shown}" if result.closed_loop is not None
             else f"plant: {shown}")
    est = np.asarray(result.estimate.markov)[:, 0, 0]
    fir = control.tf(est.tolist(), [1.0] + [0.0] * (est.size - 1), dt)
    freq = np.logspace(-2, np.log10(0.98 * 0.5 / dt), 300)
    h_m = frequency_response(fitted, freq)[:, 0, 0]
    h_d = np.asarray(control.frequency_response(fir, 2 * np.pi * freq).complex).reshape(-1)
    u = bench.input_data(settings)
    y, times = bench.channel_data(settings.output)
    u_dev = (u - np.mean(u, axis=0)).T  # (m, N): every excitation drives the model
    sim = control.forced_response(fitted[0, :], T=rec.time, U=u_dev)
    yhat_fast = np.asarray(sim.outputs).reshape(-1)
    if times is None:
        t_fit, idx = rec.time, np.arange(rec.n_samples)
    else:
        idx = event_ticks(times, dt=dt, t0=rec.t0)
        keep = idx < rec.n_samples
        t_fit, idx, y = times[keep], idx[keep], y[keep]
    yhat = yhat_fast[idx]
    # compare deviations from the means (operating points are not modelled)
    y_dev = y - float(np.mean(y))
    yhat_dev = yhat - float(np.mean(yhat))
    fit_pct = float(fit_percent(y_dev, yhat_dev)[0])
    return IdentificationView(
        singular_values=np.asarray(result.singular_values, dtype=float),
        order=int(result.order),
        freq_hz=freq, mag_model_db=_db(h_m),
        phase_model_deg=np.degrees(np.unwrap(np.angle(h_m))),
        mag_data_db=_db(h_d), phase_data_deg=np.degrees(np.unwrap(np.angle(h_d))),
        fit_time=t_fit, fit_measured=y_dev, fit_model=yhat_dev, fit_percent=fit_pct,
        summary=_model_summary(result, settings, bench, fit_pct), shown=shown)


def _model_summary(result: Any, settings: IdentifySettings, bench: Workbench,
                   fit_pct: float) -> str:
    import control

    model = result.model
    poles = np.sort_complex(control.poles(model))
    dc = np.asarray(control.dcgain(model)).reshape(-1)
    cont = getattr(result, "continuous", None)
    lines = [
        f"**Identified plant** (discrete, dt = {model.dt:g} s): {model.nstates} states, "
        f"{settings.markov} Markov parameters, setup `{settings.setup}`",
        "",
        *(["The charts above show the closed loop H that the data measure; the plant "
           "below is computed from H and the loop's controller.", ""]
          if result.closed_loop is not None else []),
        f"- DC gain: {', '.join(f'{g:.5g}' for g in dc)}",
        "- poles (z): " + ", ".join(_fmt_c(p) for p in poles),
    ]
    if cont is not None:
        lines.append("- poles (s, rad/s): "
                     + ", ".join(_fmt_c(p) for p in np.sort_complex(control.poles(cont))))
    if result.closed_loop is not None:
        lines.append(f"- closed-loop model H: {result.closed_loop.nstates} states, "
                     f"suggested order (largest gap) {result.suggested_order}")
    for note in getattr(result, "notes", ()):
        lines.append(f"- note: {note}")
    which = "closed-loop model" if settings.setup != "open-loop" else "model"
    lines.append(f"- time-domain fit of the {which} to the data: {fit_pct:.2f} %")
    lines.append("")
    lines.append("Same model from the command line:")
    lines.append("")
    lines.append("```")
    lines.append(bench.cli_command(settings))
    lines.append("```")
    return "\n".join(lines)


def _num(x: float | None, unit: str, missing: str, fmt: str = ".3f") -> str:
    """A metric for the page; ``None`` (it did not happen) is said in words."""
    return missing if x is None or not np.isfinite(x) else f"{x:{fmt}}{unit}"


def _fmt_c(z: complex) -> str:
    z = complex(z)
    if abs(z.imag) < 1e-12:
        return f"{z.real:.6g}"
    return f"{z.real:.6g}{z.imag:+.6g}j"


# ---- design -------------------------------------------------------------------------
def design_available() -> bool:
    """True when vvtlab.design (OCC, PI, export) and vvtlab.simulate are installed."""
    return all(_lib(m, n) is not None for m, n in (
        ("vvtlab.design", "occ"), ("vvtlab.design", "pi_controller"),
        ("vvtlab.design", "export_controller"), ("vvtlab.simulation", "simulate")))


def design_unavailable_reason() -> str:
    return ("The design step needs vvtlab.occ, vvtlab.design.pi_controller, "
            "vvtlab.design.export_controller and vvtlab.simulate, which this installation "
            "does not have.")


def bench_names() -> list[str]:
    """Names of the registered virtual benches (:func:`vvtlab.plants.plant_names`)."""
    names = _lib("vvtlab.plants", "plant_names")
    return list(names()) if names is not None else []


@dataclass(frozen=True)
class DesignView:
    """Step responses of a designed controller and a summary."""

    controller: Any
    time: NDArray[np.float64]
    reference: NDArray[np.float64]
    model: NDArray[np.float64]
    bench: NDArray[np.float64]
    summary: str


def _floats(text: Any, name: str) -> list[float]:
    try:
        values = [float(v) for v in str(text).replace(";", ",").split(",") if v.strip()]
    except ValueError:
        values = []
    if not values or not all(np.isfinite(values)):
        raise ValueError(f"{name} must be a number or a comma-separated list of numbers, "
                         f"got {text!r}")
    return values


def _positive(value: Any, name: str) -> float:
    if value is None or not np.isfinite(float(value)) or float(value) <= 0:
        raise ValueError(f"{name} must be a positive number, got {value!r}")
    return float(value)


def design_and_simulate(bench: Workbench, kind: str, opts: dict[str, Any]) -> DesignView:
    """Design OCC or PI for the identified plant and simulate a closed-loop step.

    OCC (:func:`vvtlab.occ`) is designed on the identified continuous plant
    (``result.continuous``), or on the discrete one when no continuous
    equivalent exists; PI is :func:`vvtlab.design.pi_controller`.  The step
    response is shown twice: on the identified fast-rate model (single-rate
    loop with the controller discretized by Tustin at the record's tick —
    the model already lumps the sampling delay), and on the matching virtual
    bench with :func:`vvtlab.simulate` (crank-event sampling, quantization).
    """
    import control

    from vvtlab.design import discretize, occ, pi_controller
    from vvtlab.metrics import step_metrics
    from vvtlab.plants import make_plant
    from vvtlab.simulation import simulate

    result = bench.result
    rec = bench.record
    if result is None or rec is None:
        raise ValueError("no identified model yet: run the identification first")
    dt = rec.dt
    lines: list[str] = []
    if kind == "OCC":
        plant = result.continuous if result.continuous is not None else result.model
        d = np.asarray(plant.D, dtype=float)
        if np.any(d != 0):
            # OCC needs (A, B, C, 0).  A feedthrough that is only estimation noise
            # (the thesis's loops lump at least one tick of delay, so M_0 = 0) is
            # dropped, and the page says so; a real one is refused.
            dc = float(np.max(np.abs(np.asarray(control.dcgain(plant), dtype=float))))
            if float(np.max(np.abs(d))) > 1e-3 * max(dc, 1e-12):
                raise ValueError(f"OCC needs a strictly proper plant (D = 0); the identified "
                                 f"plant has D = {d.tolist()} — identify with a delay or "
                                 "another order")
            plant = control.ss(plant.A, plant.B, plant.C, np.zeros_like(d), plant.dt)
            lines.append(f"- identified D = {d.ravel().tolist()} (below 0.1 % of the DC "
                         "gain: estimation noise of M_0) set to 0 for the OCC design")
        ybar = _floats(opts.get("ybar"), "Ȳ")
        R = _floats(opts.get("R"), "R")
        W = _positive(opts.get("W"), "W")
        V = _positive(opts.get("V"), "V")
        integrator = str(opts.get("integrator") or "none")
        # Newton-accelerated weight update: the same fixed point and stopping rule as the
        # thesis's q <- (Y/ybar) q, in a handful of iterations where that update crawls
        # (a bound near the Kalman-filter floor: the example's Ȳ = 5 needs > 500).
        des = occ(plant, ybar=ybar, W=W, V=V, R=R if len(R) > 1 else R[0],
                  integrator=integrator, accelerate=True)  # type: ignore[arg-type]
        controller = des.controller
        lines[:0] = [f"**OCC controller** ({'continuous' if plant.dt == 0 else 'discrete'} "
                  f"design, integrator `{integrator}`): converged in {des.iterations} "
                  "iterations",
                  "",
                  f"- output weight Q = {np.diag(des.Q).tolist()}, Y = "
                  f"{np.diag(des.Y).tolist()} (Ȳ = {ybar}), active {des.active.tolist()}",
                  f"- control covariance U = {np.diag(des.U).tolist()}, cost trace(RU) = "
                  f"{des.cost:.6g}"]
    elif kind == "PI":
        kp = float(opts.get("kp") or 0.0)
        ki = float(opts.get("ki") or 0.0)
        controller = pi_controller(kp, ki)
        lines += [f"**PI controller** {kp:g} + {ki:g}/s", ""]
    else:
        raise ValueError(f"kind must be 'OCC' or 'PI', got {kind!r}")
    kd = discretize(controller, dt, method="tustin")
    lines.append(f"- controller (e → u, Tustin at {dt:g} s): "
                 f"{kd.nstates} states, poles {', '.join(_fmt_c(p) for p in kd.poles())}")
    step = float(opts.get("step") or 10.0)
    duration = 3.0
    n = round(duration / dt)
    t = np.arange(n, dtype=np.float64) * dt
    ref = np.where(t >= 0.5, step, 0.0)
    loop = control.feedback(result.model * kd, 1)
    model_y = np.asarray(control.forced_response(loop, T=t, U=ref).outputs).reshape(-1)
    md = rec.metadata
    bench_name = str(opts.get("bench") or md.get("bench") or "")
    rpm = _positive(opts.get("rpm") or metadata_number(md, "rpm") or 1500.0,
                    "engine speed (rpm)")
    bench_y = np.full(n, np.nan)
    bench_note = "not simulated (no bench chosen)"
    if bench_name:
        try:
            sim = simulate(make_plant(bench_name, rpm=rpm), controller, ref,
                           duration=duration, dt=dt, rpm=rpm,
                           quantization=metadata_number(md, "quantization_degCA") or 1.0,
                           rng=0)
            bench_y = np.asarray(sim.measured, dtype=float).reshape(-1)[:n]
        except (ValueError, TypeError, KeyError, ArithmeticError) as exc:
            bench_note = f"not simulated: {exc}"
    for label, y in (("identified model", model_y), (f"virtual bench `{bench_name}`", bench_y)):
        if not np.all(np.isfinite(y)):
            lines.append(f"- {label}: {bench_note}")
            continue
        rep = step_metrics(t, y, ref)
        m = rep.steps[0] if rep.steps else None
        if m is not None:
            lines.append(f"- {label}: overshoot {m.overshoot:.2f} °CA, 10–90 % rise "
                         f"{_num(m.rise_time, ' s', 'not reached')}, ±1 °CA settling "
                         f"{_num(m.settling_time, ' s', 'not settled')}, final error "
                         f"{_num(m.final_error, ' °CA', 'n/a', '+.2f')}")
    return DesignView(controller=controller, time=t, reference=ref, model=model_y,
                      bench=bench_y, summary="\n".join(lines))


def export_controller(bench: Workbench, path: Path, fmt: str) -> None:
    """Write the designed controller to ``path`` as JSON or C (Tustin at the record's tick)."""
    from vvtlab.design import export_controller as export

    if bench.design is None:
        raise ValueError("no controller designed yet: press 'Design and simulate' first")
    if fmt not in ("JSON", "C"):
        raise ValueError(f"fmt must be 'JSON' or 'C', got {fmt!r}")
    rec = bench.record
    dt = rec.dt if rec is not None else 0.005
    export(bench.design.controller, path, lang="json" if fmt == "JSON" else "c", dt=dt,
           method="tustin", metadata={"created_by": "vvtlab app", "source": bench.source})

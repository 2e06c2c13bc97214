"""The workbench's calls into vvtlab's library (identification, design, simulation).

The app computes nothing itself: this module only picks the library
function for each step, passes the user's settings and arranges the
results for the charts (:class:`IdentificationView`, :class:`DesignView`).
Every function takes plain values (a :class:`vvtlab.io.Record`, the
:class:`~vvtlab.app._settings.IdentifySettings`, the page's options, a result),
never the session, which calls them (:mod:`vvtlab.app._session`).
"""

from __future__ import annotations

import math
import shlex
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vvtlab._validate import check_number
from vvtlab.app._settings import IdentifySettings
from vvtlab.io import Record

__all__ = [
    "DesignView",
    "IdentificationView",
    "bench_names",
    "channel_data",
    "cli_command",
    "design_and_simulate",
    "export_controller",
    "identification_view",
    "identify",
    "input_data",
    "metadata_number",
    "metadata_text",
    "order_note",
    "save_identified",
    "settings_used",
    "ybar_suggestion",
]

#: The model name the app stores, as ``vvtlab identify --name`` defaults to.
MODEL_NAME = "G"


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


# ---- record and settings ----------------------------------------------------------
def channel_data(record: Record,
                 name: str) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    """Values of a channel and, for an event channel, its sample times."""
    if name in record.fast:
        return np.asarray(record.fast[name]), None
    if name in record.events:
        return np.asarray(record.events[name].values), np.asarray(record.events[name].times)
    raise ValueError(f"channel {name!r} is not in the record; it has {list(record.channels)}")


def input_data(record: Record, settings: IdentifySettings) -> NDArray[np.float64]:
    """The excitation: ``(N,)`` for one input, ``(N, 2)`` for the general setup."""
    cols = [channel_data(record, c)[0] for c in settings.inputs]
    return cols[0] if len(cols) == 1 else np.column_stack(cols)


def cli_command(record: Record, settings: IdentifySettings, *, data: str = "DATA.csv",
                output: str = "model.json", time_column: str | None = None) -> str:
    """The ``vvtlab identify`` command line with the same settings.

    An event channel's own sample times are used by both (the CLI's
    ``--output-time`` default).  ``time_column`` is the time column the
    record was read with when it is not ``t`` (``--time-column NAME``).
    """
    args = ["vvtlab", "identify", data]
    if time_column:
        args += ["--time-column", time_column]
    args += ["--input", settings.input, "--output", settings.output, "--dt", repr(record.dt)]
    args += ["--markov", str(settings.markov), "--order", str(settings.order),
             "--setup", settings.setup]
    if settings.controller and settings.setup != "open-loop":
        args += ["--controller", settings.controller]
    if settings.prbs_order:
        args += ["--prbs-order", str(settings.prbs_order)]
    if settings.method != "auto":
        args += ["--method", settings.method]
    args += ["-o", output]
    return shlex.join(args)


# ---- identification -----------------------------------------------------------------
def settings_used(result: Any, settings: IdentifySettings) -> IdentifySettings:
    """``settings`` with the order ``result`` was realized with (after ``auto_order``)."""
    import dataclasses

    order = int(result.order)
    return settings if order == settings.order else dataclasses.replace(settings, order=order)


def identify(record: Record, settings: IdentifySettings, *, auto_order: bool = False) -> Any:
    """:func:`vvtlab.identify` on ``record`` with the workbench's settings.

    The controller spec is read by :func:`vvtlab.design.parse_controller`
    (as ``vvtlab identify --controller``) and the models are labelled with
    the channel names (:func:`vvtlab.identification.label_identification`).
    ``auto_order`` identifies with ``order="auto"`` (the rule of ``vvtlab
    identify --order auto``: the singular-value-gap order when it fits as well
    as the best, the reason in ``result.order_choice``) instead of
    ``settings.order``.
    """
    from vvtlab.design import parse_controller
    from vvtlab.identification import PrbsOptions, label_identification
    from vvtlab.identification import identify as identify_model

    for name in settings.inputs:
        if name not in record.fast:
            raise ValueError(f"input must be a fast channel of the record "
                             f"({list(record.fast)}), got {name!r}")
    channel_data(record, settings.output)  # the channel is there (the workbench's message)
    controller = None
    if settings.setup != "open-loop" and settings.controller:
        controller = parse_controller(settings.controller)
    result = identify_model(record, input=list(settings.inputs), output=settings.output,
                            q=settings.markov, order="auto" if auto_order else settings.order,
                            setup=settings.setup, method=settings.method,  # type: ignore[arg-type]
                            options=PrbsOptions(prbs_order=settings.prbs_order),
                            controller=controller)
    return label_identification(result, inputs=list(settings.inputs),
                                outputs=[settings.output], name=MODEL_NAME)


def save_identified(path: Path, result: Any, settings: IdentifySettings, *, record: Record,
                    source: str) -> None:
    """Write the identified model with :func:`vvtlab.io.save_model` (CLI format).

    The metadata is :func:`vvtlab.identification.identification_metadata`'s,
    the same fields ``vvtlab identify`` writes.
    """
    from vvtlab import __version__
    from vvtlab.identification import identification_metadata
    from vvtlab.io import save_model

    metadata = identification_metadata(
        result, created_by=f"vvtlab app (vvtlab {__version__})", data=source,
        inputs=settings.inputs, output=settings.output,
        output_time=settings.output if settings.output in record.events else None,
        controller=settings.controller if settings.setup != "open-loop" else None,
        name=MODEL_NAME, units=record.units)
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
    #: why the model has its order, e.g. "order 1: the largest singular-value gap is after
    #: state 1" (the library's order choice) or the slider's order and the gap's suggestion
    order_note: str = ""


def _db(x: NDArray[np.complex128]) -> NDArray[np.float64]:
    return np.asarray(20.0 * np.log10(np.maximum(np.abs(x), 1e-300)))


def identification_view(record: Record, settings: IdentifySettings, result: Any, *,
                        command: str) -> IdentificationView:
    """Arrange an identification ``result`` of ``record`` for the charts.

    The identified map is the one whose Markov parameters came from the data:
    the closed-loop model ``H`` for a closed-loop setup, else the plant.  Its
    frequency response is drawn against the data's own: the FIR filter of
    all estimated Markov parameters (``result.estimate.markov``,
    :func:`vvtlab.identification.markov_frequency_response`).  The
    time-domain fit is :func:`vvtlab.identification.compare` of the identified
    map on the recorded input, means removed, at the ticks where each sample
    is used (:func:`vvtlab.identification.event_ticks`).  ``command`` is the
    equivalent ``vvtlab identify`` command line, shown in the summary.
    """
    from vvtlab.identification import compare, frequency_response_hz, markov_frequency_response

    dt = record.dt
    fitted = result.closed_loop if result.closed_loop is not None else result.model
    shown = f"{settings.inputs[0]} → {settings.output}"
    shown = (f"closed loop H: {shown}" if result.closed_loop is not None
             else f"plant: {shown}")
    freq = np.logspace(-2, np.log10(0.98 * 0.5 / dt), 300)
    h_m = frequency_response_hz(fitted, freq)[:, 0, 0]
    h_d = markov_frequency_response(result.estimate.markov, freq, dt=dt)[:, 0, 0]
    y, times = channel_data(record, settings.output)
    # deviations from the means (operating points are not modelled), at the ticks
    # where each sample is used; event samples past the record dropped
    fit = compare(fitted[0, :], input_data(record, settings), y, dt=dt, t0=record.t0,
                  output_times=times, remove_means=True, outside="drop")
    fit_pct = float(fit.fit[0])
    return IdentificationView(
        singular_values=np.asarray(result.singular_values, dtype=float),
        order=int(result.order),
        freq_hz=freq, mag_model_db=_db(h_m),
        phase_model_deg=np.degrees(np.unwrap(np.angle(h_m))),
        mag_data_db=_db(h_d), phase_data_deg=np.degrees(np.unwrap(np.angle(h_d))),
        fit_time=fit.times, fit_measured=fit.measured[:, 0], fit_model=fit.simulated[:, 0],
        fit_percent=fit_pct,
        summary=_model_summary(result, settings, fit_pct, command), shown=shown,
        order_note=order_note(result))


def order_note(result: Any) -> str:
    """Why the identified model has its order, in one line for the order slider."""
    choice = getattr(result, "order_choice", None)
    if choice is not None:
        return f"{choice.reason} (move the slider to try another order)"
    gap = int(result.suggested_order)
    if gap == int(result.order):
        return (f"order {result.order} (set on the slider): the largest singular-value gap "
                f"is after state {gap}")
    return (f"order {result.order} (set on the slider); the largest singular-value gap is "
            f"after state {gap}")


def _model_summary(result: Any, settings: IdentifySettings, fit_pct: float,
                   command: str) -> str:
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
    trust = getattr(result, "trust", None)
    if trust is not None:  # the library's verdict and its reasons, as the CLI prints them
        lines.append(f"- **evidence: {trust.reading()}**" if not trust.trusted
                     else f"- evidence: {trust.reading()}")
    validation = getattr(result, "validation", None)
    if validation is not None:
        lines.append(f"- validation on the record: {validation.reading}")
    for note in getattr(result, "notes", ()):
        lines.append(f"- note: {note}")
    which = "closed-loop model" if settings.setup != "open-loop" else "model"
    lines.append(f"- time-domain fit of the {which} to the data: {fit_pct:.2f} %")
    lines.append("")
    lines.append("Same model from the command line:")
    lines.append("")
    lines.append("```")
    lines.append(command)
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
def bench_names() -> list[str]:
    """Names of the registered virtual benches (:func:`vvtlab.plants.plant_names`)."""
    from vvtlab.plants import plant_names

    return list(plant_names())


@dataclass(frozen=True)
class DesignView:
    """Step responses of a designed controller and a summary."""

    controller: Any
    time: NDArray[np.float64]
    reference: NDArray[np.float64]
    model: NDArray[np.float64]
    bench: NDArray[np.float64]
    summary: str
    #: the loop on the identified model ends within the ±1 °CA band of the step
    reached: bool = True
    #: what to change when it does not ("" when it does)
    advice: str = ""


def _positive(value: Any, name: str) -> float:
    return check_number(value, name, lo=0.0, lo_open=True, what="a positive number")


def _occ_plant(result: Any) -> tuple[Any, list[str]]:
    """The plant OCC is designed on (continuous when there is one) and a note on ``D``."""
    from vvtlab.design import drop_feedthrough

    plant = result.continuous if result.continuous is not None else result.model
    d = np.asarray(plant.D, dtype=float)
    notes: list[str] = []
    if np.any(d != 0):
        # OCC needs (A, B, C, 0): a feedthrough below 0.1 % of the DC gain is estimation
        # noise of M_0 (the loops lump at least one tick of delay) and is dropped
        plant = drop_feedthrough(plant, rtol=1e-3)
        notes.append(f"- identified D = {d.ravel().tolist()} (below 0.1 % of the DC gain: "
                     "estimation noise of M_0) set to 0 for the OCC design")
    return plant, notes


def ybar_suggestion(result: Any, *, W: Any, V: Any, kp: Any = None, ki: Any = None) -> Any:
    """:func:`vvtlab.design.suggest_ybar` for the identified plant OCC is designed on.

    The PI ``kp + ki/s`` (the page's baseline fields, when given) is passed as
    the baseline whose output variance is reported beside the suggestion.
    """
    from vvtlab.design import pi_controller, suggest_ybar

    plant, _ = _occ_plant(result)
    baseline = None
    if kp is not None and ki is not None:
        baseline = pi_controller(check_number(kp, "kp"), check_number(ki, "ki"))
    return suggest_ybar(plant, W=_positive(W, "W"), V=_positive(V, "V"), baseline=baseline)


def _design_occ(result: Any, opts: Mapping[str, Any]) -> tuple[Any, list[str]]:
    """OCC on the identified plant (continuous when there is one) and its summary lines."""
    from vvtlab.design import occ, parse_numbers

    plant, notes = _occ_plant(result)
    ybar = parse_numbers(opts.get("ybar"), "Ȳ")
    R = parse_numbers(opts.get("R"), "R")
    W = _positive(opts.get("W"), "W")
    V = _positive(opts.get("V"), "V")
    integrator = str(opts.get("integrator") or "none")
    # Newton-accelerated weight update: the same fixed point and stopping rule as the
    # thesis's q <- (Y/ybar) q, in a handful of iterations where that update crawls
    # (a bound near the Kalman-filter floor: the example's Ȳ = 5 needs > 500).
    des = occ(plant, ybar=ybar, W=W, V=V, R=R if len(R) > 1 else R[0],
              integrator=integrator, accelerate=True)  # type: ignore[arg-type]
    lines = [f"**OCC controller** ({'continuous' if plant.dt == 0 else 'discrete'} "
             f"design, integrator `{integrator}`): converged in {des.iterations} iterations",
             "",
             f"- output weight Q = {np.diag(des.Q).tolist()}, Y = "
             f"{np.diag(des.Y).tolist()} (Ȳ = {ybar}), active {des.active.tolist()}",
             f"- control covariance U = {np.diag(des.U).tolist()}, cost trace(RU) = "
             f"{des.cost:.6g}", *notes]
    return des.controller, lines


def _design_pi(opts: Mapping[str, Any]) -> tuple[Any, list[str]]:
    from vvtlab.design import pi_controller

    kp = check_number(opts.get("kp") or 0.0, "kp")
    ki = check_number(opts.get("ki") or 0.0, "ki")
    return pi_controller(kp, ki), [f"**PI controller** {kp:g} + {ki:g}/s", ""]


#: Settling band of the step metrics, °CA (thesis Table 3-4, metrics.step_metrics' default).
_BAND = 1.0


def _step_metrics(t: NDArray[np.float64], y: NDArray[np.float64],
                  ref: NDArray[np.float64]) -> Any:
    """The first step's metrics (:func:`vvtlab.metrics.step_metrics`), None if not run."""
    from vvtlab.metrics import step_metrics

    if not np.all(np.isfinite(y)):
        return None
    rep = step_metrics(t, y, ref, band=_BAND)
    return rep.steps[0] if rep.steps else None


def _step_lines(label: str, t: NDArray[np.float64], y: NDArray[np.float64],
                ref: NDArray[np.float64], missing: str) -> list[str]:
    """The step metrics of one response as a summary line (``missing`` when not run)."""
    if not np.all(np.isfinite(y)):
        return [f"- {label}: {missing}"]
    m = _step_metrics(t, y, ref)
    if m is None:
        return []
    return [f"- {label}: overshoot {m.overshoot:.2f} °CA, 10–90 % rise "
            f"{_num(m.rise_time, ' s', 'not reached')}, ±1 °CA settling "
            f"{_num(m.settling_time, ' s', 'not settled')}, final error "
            f"{_num(m.final_error, ' °CA', 'n/a', '+.2f')}"]


def design_and_simulate(record: Record, result: Any, kind: str,
                        opts: Mapping[str, Any]) -> DesignView:
    """Design OCC or PI for the identified plant and simulate a closed-loop step.

    OCC (:func:`vvtlab.occ`) is designed on the identified continuous plant
    (``result.continuous``), or on the discrete one when no continuous
    equivalent exists; PI is :func:`vvtlab.design.pi_controller`.  The step
    response is shown twice: on the identified fast-rate model (single-rate
    loop with the controller discretized by Tustin at the record's tick —
    the model already lumps the sampling delay), and on the matching virtual
    bench with :func:`vvtlab.simulate` (crank-event sampling, quantization).
    ``opts`` holds the page's fields (``ybar``, ``W``, ``V``, ``R``,
    ``integrator``, ``kp``, ``ki``, ``step``, ``bench``, ``rpm``).
    """
    import control

    from vvtlab.design import discretize
    from vvtlab.plants import make_plant
    from vvtlab.simulation import simulate

    if kind == "OCC":
        controller, lines = _design_occ(result, opts)
    elif kind == "PI":
        controller, lines = _design_pi(opts)
    else:
        raise ValueError(f"kind must be 'OCC' or 'PI', got {kind!r}")
    dt = record.dt
    kd = discretize(controller, dt, method="tustin")
    lines.append(f"- controller (e → u, Tustin at {dt:g} s): "
                 f"{kd.nstates} states, poles {', '.join(_fmt_c(p) for p in kd.poles())}")
    step = check_number(opts.get("step") or 10.0, "step")
    duration = 3.0
    n = round(duration / dt)
    t = np.arange(n, dtype=np.float64) * dt
    ref = np.where(t >= 0.5, step, 0.0)
    loop = control.feedback(result.model * kd, 1)
    model_y = np.asarray(control.forced_response(loop, T=t, U=ref).outputs).reshape(-1)
    md = record.metadata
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
    lines += _step_lines("identified model", t, model_y, ref, bench_note)
    bench_label = f"virtual bench `{bench_name}`" if bench_name else "virtual bench"
    lines += _step_lines(bench_label, t, bench_y, ref, bench_note)
    advice = _reach_advice(result, kind, opts, _step_metrics(t, model_y, ref), duration)
    if advice:
        lines += ["", f"**The designed loop does not reach the reference.** {advice}"]
    return DesignView(controller=controller, time=t, reference=ref, model=model_y,
                      bench=bench_y, summary="\n".join(lines), reached=not advice,
                      advice=advice)


def _reach_advice(result: Any, kind: str, opts: Mapping[str, Any], m: Any,
                  duration: float) -> str:
    """What to change when the identified model's loop ends outside the ±1 °CA band."""
    err = None if m is None else m.final_error
    if err is not None and np.isfinite(err) and abs(err) <= _BAND:
        return ""
    where = ("the response is not finite" if err is None or not np.isfinite(err)
             else f"after {duration:g} s it is {err:+.2f} °CA from the step, outside the "
                  f"±{_BAND:g} °CA band")
    if kind == "PI":
        return f"On the identified model {where}: raise ki (integral action) or kp."
    target = ""
    try:
        hint = ybar_suggestion(result, W=opts.get("W"), V=opts.get("V"))
        if hint.ybar[0] < max(_ybar_value(opts)):
            target = (f", e.g. to {hint.ybar[0]:.3g} ({hint.factor:g} × this model's "
                      f"Kalman-filter floor "
                      f"{hint.floor[0]:.3g}, the output variance no controller beats)")
    except ValueError:
        pass
    return (f"On the identified model {where}: lower Ȳ{target} — a tighter output-variance "
            "bound makes OCC's controller faster — or lower the integrator's weight in R "
            "(its second entry) so that integral action costs less.")


def _ybar_value(opts: Mapping[str, Any]) -> list[float]:
    from vvtlab.design import parse_numbers

    return parse_numbers(opts.get("ybar"), "Ȳ")


def export_controller(controller: Any, path: Path, fmt: str, *, dt: float,
                      source: str) -> None:
    """Write ``controller`` to ``path`` as JSON or C (Tustin at the record's tick ``dt``)."""
    from vvtlab.design import export_controller as export

    if fmt not in ("JSON", "C"):
        raise ValueError(f"fmt must be 'JSON' or 'C', got {fmt!r}")
    export(controller, path, lang="json" if fmt == "JSON" else "c", dt=dt,
           method="tustin", metadata={"created_by": "vvtlab app", "source": source})

"""The workbench's calls into vvtlab's library (identification, design, simulation).

The app computes nothing itself: this module only picks the library
function for each step, passes the user's settings and arranges the
results for the charts (:class:`IdentificationView`, :class:`DesignView`).
"""

from __future__ import annotations

import importlib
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
    "save_identified",
]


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
def parse_controller(spec: str | None, dt: float) -> Any:
    """The controller object for a CLI-style spec, by the identification package's parser."""
    if not spec:
        return None
    parser = (_lib("vvtlab.identification", "parse_controller")
              or _lib("vvtlab.identification", "controller_from_spec"))
    if parser is None:
        raise RuntimeError("vvtlab.identification has no controller-spec parser")
    return parser(spec, dt=dt)


def identify(u: NDArray[np.float64], y: NDArray[np.float64], *, dt: float, t0: float,
             output_times: NDArray[np.float64] | None,
             settings: IdentifySettings) -> Any:
    """Call :func:`vvtlab.identify` with the workbench's settings."""
    func = _need("vvtlab.identification", "identify")
    kwargs: dict[str, Any] = {
        "dt": dt, "markov": settings.markov, "order": settings.order,
        "setup": settings.setup, "method": settings.method,
    }
    if output_times is not None:
        kwargs["output_times"] = np.asarray(output_times) - t0
    if settings.setup != "open-loop":
        kwargs["controller"] = parse_controller(settings.controller, dt)
    if settings.prbs_order:
        kwargs["prbs_order"] = settings.prbs_order
    return func(u, y, **kwargs)


def save_identified(path: Path, result: Any, settings: IdentifySettings, *,
                    source: str) -> None:
    """Write the identified model with :func:`vvtlab.io.save_model` (CLI format)."""
    from vvtlab.io import save_model

    metadata = {
        "created_by": "vvtlab app",
        "source": source,
        "input": settings.input, "output": settings.output,
        "markov": settings.markov, "order": settings.order,
        "setup": settings.setup, "controller": settings.controller,
        "prbs_order": settings.prbs_order, "method": settings.method,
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


def _db(x: NDArray[np.complex128]) -> NDArray[np.float64]:
    return np.asarray(20.0 * np.log10(np.maximum(np.abs(x), 1e-300)))


def identification_view(bench: Workbench, settings: IdentifySettings) -> IdentificationView:
    """Arrange the identification result of ``bench`` for the charts."""
    import control

    result = bench.result
    rec = bench.record
    assert result is not None and rec is not None
    dt = rec.dt
    # the map whose Markov parameters came from the data: H (closed loop) or G
    fitted = result.closed_loop if getattr(result, "closed_loop", None) is not None \
        else result.model
    markov = np.asarray(result.markov)
    fir = control.ss(control.tf(markov[:, 0, 0].tolist(),
                                [1.0] + [0.0] * (markov.shape[0] - 1), dt))
    nyq = 0.5 / dt
    freq = np.logspace(np.log10(0.01), np.log10(0.98 * nyq), 300)
    w = 2 * np.pi * freq
    fr_m = control.frequency_response(fitted[0, 0], w)
    fr_d = control.frequency_response(fir, w)
    h_m = np.asarray(fr_m.complex).reshape(-1)
    h_d = np.asarray(fr_d.complex).reshape(-1)
    u, _ = bench.channel_data(settings.input)
    y, times = bench.channel_data(settings.output)
    resp = control.forced_response(fitted[0, 0], T=rec.time, U=u)
    yhat_fast = np.asarray(resp.outputs).reshape(-1)
    if times is None:
        t_fit, idx = rec.time, np.arange(rec.n_samples)
    else:  # each event sample is seen at the next tick (docs/conventions.md, "ceil")
        idx = np.searchsorted(rec.time, times - 1e-9 * dt, side="left")
        keep = idx < rec.n_samples
        t_fit, idx, y = times[keep], idx[keep], y[keep]
    yhat = yhat_fast[idx]
    fit_pct = _fit_percent(y, yhat)
    summary = _model_summary(result, settings, bench, fit_pct)
    sv = np.asarray(result.singular_values, dtype=float)
    return IdentificationView(
        singular_values=sv, order=settings.order,
        freq_hz=freq, mag_model_db=_db(h_m),
        phase_model_deg=np.degrees(np.unwrap(np.angle(h_m))),
        mag_data_db=_db(h_d), phase_data_deg=np.degrees(np.unwrap(np.angle(h_d))),
        fit_time=t_fit, fit_measured=y, fit_model=yhat, fit_percent=fit_pct,
        summary=summary)


def _fit_percent(y: NDArray[np.float64], yhat: NDArray[np.float64]) -> float:
    func = _lib("vvtlab.identification", "fit_percent")
    if func is not None:
        return float(func(y, yhat))
    raise RuntimeError("vvtlab.identification.fit_percent is not available")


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
        f"- DC gain: {', '.join(f'{g:.5g}' for g in dc)}",
        "- poles (z): " + ", ".join(_fmt_c(p) for p in poles),
    ]
    if cont is not None:
        lines.append("- poles (s, rad/s): "
                     + ", ".join(_fmt_c(p) for p in np.sort_complex(control.poles(cont))))
    which = "closed-loop model" if settings.setup != "open-loop" else "model"
    lines.append(f"- time-domain fit of the {which} to the data: {fit_pct:.2f} %")
    lines.append("")
    lines.append("Same model from the command line:")
    lines.append("")
    lines.append("```")
    lines.append(bench.cli_command(settings))
    lines.append("```")
    return "\n".join(lines)


def _fmt_c(z: complex) -> str:
    z = complex(z)
    if abs(z.imag) < 1e-12:
        return f"{z.real:.6g}"
    return f"{z.real:.6g}{z.imag:+.6g}j"


# ---- design -------------------------------------------------------------------------
def design_available() -> bool:
    return _lib("vvtlab.design", "occ") is not None


def design_unavailable_reason() -> str:
    return ("The design step needs vvtlab.occ and the PI design from vvtlab.design, "
            "which this installation does not have yet.")


@dataclass(frozen=True)
class DesignView:
    """Step responses of a designed controller and a summary."""

    time: NDArray[np.float64]
    reference: NDArray[np.float64]
    model: NDArray[np.float64]
    bench: NDArray[np.float64]
    summary: str


def design_and_simulate(bench: Workbench, kind: str, opts: dict[str, Any]) -> DesignView:
    raise RuntimeError(design_unavailable_reason())


def export_controller(bench: Workbench, name: str, fmt: str) -> Path:
    raise RuntimeError(design_unavailable_reason())

"""The per-point job: the library's own stages, as ``vvtlab demo`` runs them.

``identify`` points (OCC): closed-loop PRBS experiment on the virtual plant (P = 0.1 V/°
plus the bias holding the PRBS centre) -> q-Markov COVER in the controller setup ->
multi-input OCC design -> step test; PI points (3.28) and ``thesis`` points (the printed
OCC (3.33)) only run the step test. The experiment runs with the point's seed and
the step test with the seed + 1, exactly as :func:`vvtlab.experiments.run_demo` does, so
a ``hydraulic-bench`` point with the demo's settings gives the demo's metrics.

Stability (``max_pole``, ``stable``) is judged from the closed loop at the controller
tick: the point's linear plant (for the bench, its small-signal model with the
low-pressure transport delay) sampled by zoh, delays as 3rd-order Padé, the controller
by Tustin, as the simulator runs it. The crank-event sampling of the cam sensor is
not in that model (it adds up to one event period of delay): the simulated step
metrics are the check that includes it.
"""

from __future__ import annotations

import json
import math
import warnings
from typing import Any

import control
import numpy as np
import scipy.linalg

from vvtlab._messages import error_message
from vvtlab._thesis_data import EQ_3_27, PRINTED_CONTROLLERS
from vvtlab.design import thesis_baseline
from vvtlab.experiments import demo_design, demo_identify
from vvtlab.identification import dc_gain
from vvtlab.metrics import StepReport, step_metrics
from vvtlab.plants import (
    HydraulicBench,
    HydraulicBenchParams,
    LinearPlant,
    hydraulic_bench_model,
    make_plant,
)
from vvtlab.signals import inverse_prbs, square_wave, time_grid
from vvtlab.simulation import simulate
from vvtlab.sweep._spec import JobOptions, Point, point_seed

__all__ = ["METRIC_COLUMNS", "point_plant", "run_point"]

#: Every result column of a row besides the coordinates (a failed point has them
#: all, NaN / -1 / "" / False).
METRIC_COLUMNS: tuple[str, ...] = (
    "point_seed", "error", "warnings", "order", "dc_gain", "q_star", "occ_converged", "max_pole",
    "stable", "overshoot", "rise_time", "settling_time", "abs_final_error", "effort_rms",
    "n_unsettled", "advance_overshoot", "advance_rise_time", "advance_settling_time",
    "retard_overshoot", "retard_rise_time", "retard_settling_time", "controller_tf")


def _blank(seed: int) -> dict[str, Any]:
    row: dict[str, Any] = dict.fromkeys(METRIC_COLUMNS, math.nan)
    row.update(point_seed=seed, error="", warnings="", order=-1, occ_converged=False, stable=False,
               n_unsettled=-1, controller_tf="")
    return row


def _linear_base(job: JobOptions, point: Point) -> control.TransferFunction:
    if job.plant == "eq3.27":
        num, den = EQ_3_27
        return control.tf(list(num), list(den))
    return hydraulic_bench_model(point.rpm, point.oil_psi)


def _perturbed(G: control.TransferFunction, point: Point) -> control.StateSpace:
    """Viscosity (flow gain / nu), gain (1 + g), time constants (1 + c), then the delay."""
    num = np.atleast_1d(np.squeeze(G.num[0][0])).astype(float)
    den = np.atleast_1d(np.squeeze(G.den[0][0])).astype(float)
    num = num / point.viscosity * (1.0 + point.gain)
    den = den.copy()
    den[-1] /= point.viscosity
    c = 1.0 + point.time_constant  # G(c s): coefficient of s^k times c^k
    num = num * c ** np.arange(num.size - 1, -1, -1)
    den = den * c ** np.arange(den.size - 1, -1, -1)
    return _with_delay(control.tf(num / den[0], den / den[0]), point.delay)


def _with_delay(G: control.TransferFunction, delay: float) -> control.StateSpace:
    """``G`` in series with a 3rd-order Padé delay, as a balanced state-space model
    (the product's canonical form is too ill-conditioned for an equilibrium solve)."""
    sys = control.ss(G)
    if delay > 0:
        sys = control.series(control.ss(control.tf(*control.pade(delay, 3))), sys)
    A, B, C, D = (np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))
    if A.size:
        _, (scale, _) = scipy.linalg.matrix_balance(A, permute=False, separate=True)
        A, B, C = A * (1.0 / scale)[:, None] * scale[None, :], B / scale[:, None], C * scale
    return control.ss(A, B, C, D)


def point_plant(job: JobOptions, point: Point) -> tuple[Any, control.StateSpace]:
    """A fresh virtual plant of the point and its linear model (for the stability check)."""
    if job.plant == "hydraulic-bench":
        if point.viscosity == 1.0:
            bench = make_plant("hydraulic-bench", rpm=point.rpm, oil_psi=point.oil_psi)
        else:
            d = HydraulicBenchParams()
            params = HydraulicBenchParams(
                adv_rate={k: v / point.viscosity for k, v in d.adv_rate.items()},
                ret_rate={k: v / point.viscosity for k, v in d.ret_rate.items()})
            bench = HydraulicBench(rpm=point.rpm, oil_psi=point.oil_psi, params=params)
        G = _with_delay(hydraulic_bench_model(point.rpm, point.oil_psi),
                        bench.phaser_params.transport_delay)
        return bench, G
    G = _perturbed(_linear_base(job, point), point)
    return LinearPlant(G, name=f"{job.plant} plant"), G


def _start(plant: Any, phase: float) -> tuple[float, dict[str, Any]]:
    """``(offset, simulate keywords)`` to start at rest at ``phase``.

    The bench starts at ``phase`` held by its null duty (the demo's way). A linear
    plant is a small-signal model about the null: it runs in deviations from rest
    (``offset = phase`` is taken off the reference), which by linearity is the same
    response, and for integer levels the same 1 °CA quantization grid.
    """
    if isinstance(plant, LinearPlant):
        return phase, {}
    return 0.0, {"bias": float(plant.null_duty(phase)), "initial_phase": phase}


def _identified_occ(job: JobOptions, point: Point, seed: int, row: dict[str, Any]) -> Any:
    """PRBS experiment -> COVER identification -> multi-input OCC: the point's own
    experiment, then the demo's stages 2 and 3 (:func:`~vvtlab.experiments.demo_identify`,
    :func:`~vvtlab.experiments.demo_design`) with the job's settings."""
    plant, _ = point_plant(job, point)
    r = inverse_prbs(job.prbs_order, amplitude=job.prbs_amplitude, periods=job.prbs_periods,
                     offset=job.prbs_center)
    offset, start = _start(plant, job.prbs_center)
    exp = simulate(plant, job.p_gain, r - offset, duration=r.size * job.dt, dt=job.dt,
                   rpm=point.rpm, rng=seed, quantization=point.quantization, **start,
                   events_per_cycle=job.events_per_cycle)
    ident = demo_identify(exp.to_record(), q=job.markov, order=job.order or None,
                          max_order=job.max_order, p_gain=job.p_gain,
                          prbs_order=job.prbs_order)
    row["order"] = int(ident.order)
    plant_model = ident.continuous
    if plant_model is None:  # pragma: no cover - demo_identify raises before
        raise ValueError("the identified model has no continuous-time equivalent")
    row["dc_gain"] = float(np.real(dc_gain(plant_model)).ravel()[0])
    design = demo_design(plant_model, ybar=point.ybar, W=job.W * np.eye(2), V=job.V,
                         R=np.diag(job.R))
    row["q_star"] = float(np.ravel(design.Q)[0])
    row["occ_converged"] = bool(design.converged)
    return design.controller


def _controller(job: JobOptions, point: Point, seed: int, row: dict[str, Any]) -> Any:
    if point.controller == "PI":
        return thesis_baseline("3.28")
    if job.design == "thesis":
        num, den, sign = PRINTED_CONTROLLERS["3.33"]
        return control.tf([sign * float(v) for v in num], [float(v) for v in den])
    return _identified_occ(job, point, seed, row)


def _mean(values: list[float | None]) -> float:
    return math.nan if any(v is None for v in values) or not values else \
        float(np.mean(np.asarray(values, dtype=float)))


def _step_columns(rep: StepReport) -> dict[str, Any]:
    steps = rep.steps
    out: dict[str, Any] = {
        "overshoot": float(max(s.overshoot for s in steps)) if steps else math.nan,
        "rise_time": _mean([s.rise_time for s in steps]),
        "settling_time": _mean([s.settling_time for s in steps]),
        "abs_final_error": _mean([None if s.final_error is None else abs(s.final_error)
                                  for s in steps]),
        "effort_rms": _mean([s.effort_rms for s in steps]),
        "n_unsettled": int(sum(s.settling_time is None for s in steps)),
    }
    for name, sm in (("advance", rep.advance), ("retard", rep.retard)):
        for attr in ("overshoot", "rise_time", "settling_time"):
            v = getattr(sm, attr)
            out[f"{name}_{attr}"] = math.nan if v is None else float(v)
    return out


def _discrete(K: Any, dt: float) -> control.TransferFunction:
    Kd = K if control.isdtime(K, strict=True) else control.sample_system(K, dt,
                                                                         method="tustin")
    return control.tf(Kd)


def _stability(G: control.StateSpace, Kd: control.TransferFunction,
               dt: float) -> float:
    Gd = control.sample_system(control.ss(G), dt, method="zoh")
    loop = control.feedback(Gd * control.ss(Kd), 1)
    return float(np.max(np.abs(control.poles(loop))))


def _run(job: JobOptions, point: Point, seed: int, row: dict[str, Any]) -> None:
    K = _controller(job, point, seed, row)
    Kd = _discrete(K, job.dt)
    row["controller_tf"] = json.dumps({"num": [float(v) for v in np.ravel(Kd.num[0][0])],
                                       "den": [float(v) for v in np.ravel(Kd.den[0][0])],
                                       "dt": job.dt})
    plant, G = point_plant(job, point)
    row["max_pole"] = _stability(G, Kd, job.dt)
    row["stable"] = bool(row["max_pole"] < 1.0)
    t = time_grid(job.step_duration, job.dt)
    ref = square_wave(t, job.step_low, job.step_high, job.step_period)
    offset, start = _start(plant, job.step_low)
    run = simulate(plant, K, ref - offset, duration=job.step_duration, dt=job.dt,
                   rpm=point.rpm, rng=seed + 1, quantization=point.quantization,
                   events_per_cycle=job.events_per_cycle, **start)
    if not np.all(np.isfinite(run.measured)):
        raise ValueError("the step test diverged (non-finite cam phase)")
    row.update(_step_columns(step_metrics(run.time, run.measured, run.reference,
                                          u=run.command)))


def run_point(job: JobOptions, sweep_seed: int, point: Point) -> dict[str, Any]:
    """Run one point; never raises for a numerical failure: the row carries ``error``.

    Parameters
    ----------
    job : JobOptions
        What the point runs.
    sweep_seed : int
        The sweep's seed (with the point's plant coordinates, :func:`point_seed`).
    point : Point
        The coordinates.

    Returns
    -------
    dict
        The point's coordinates and every column of :data:`METRIC_COLUMNS`; the
        warnings the stages gave (e.g. identification notes) are in ``warnings``.
    """
    seed = point_seed(sweep_seed, point)
    row = {**{k: getattr(point, k) for k in point.__dataclass_fields__}, **_blank(seed)}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            _run(job, point, seed, row)
        except Exception as exc:  # a failed point is a row with its error, never a stop
            row["error"] = f"{type(exc).__name__}: {error_message(exc)}"
    said = dict.fromkeys(f"{w.category.__name__}: {w.message}" for w in caught)
    row["warnings"] = "; ".join(said)
    return row

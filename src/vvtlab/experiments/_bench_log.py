"""A sample bench log for rehearsing the README walkthrough without a bench.

The log is what step 2 of "From a real bench to an ECU controller" asks a bench to
record, made on the virtual hydraulic bench: the inverse PRBS of step 1 (order 13,
±12 °CA around −14 °CA, 3 periods = 245.7 s at 5 ms), in closed loop with
P = 0.1 V/° plus the null-duty bias that holds −14 °CA (thesis §3.6.1), the cam
phase sampled at 4 crank events per engine cycle and quantized to 1 °CA.  Like a
real log it holds only what an ECU records: the reference ``r``, the command
``u`` and the engine speed ``rpm`` at 5 ms, and the event channel ``phase``.
"""

from __future__ import annotations

import os
from pathlib import Path

from vvtlab.experiments._progress import ProgressCallback, null_progress
from vvtlab.io import EventChannel, Record, check_record_format, write_record
from vvtlab.plants import make_plant
from vvtlab.signals import inverse_prbs
from vvtlab.simulation import simulate

__all__ = ["bench_log", "write_bench_log"]

DT = 0.005


def bench_log(*, rpm: float = 1500.0, oil_psi: float = 60.0, prbs_order: int = 13,
              amplitude: float = 12.0, offset: float = -14.0, periods: int = 3,
              gain: float = 0.1, seed: int = 0,
              progress: ProgressCallback = null_progress) -> Record:
    """The sample bench log (see the module docstring) as a :class:`vvtlab.Record`.

    Parameters
    ----------
    rpm, oil_psi : float
        Operating point of the virtual hydraulic bench (rpm, psi).
    prbs_order, amplitude, offset, periods
        The inverse PRBS: order, amplitude (°CA), centre (°CA), number of
        periods (3 = one transient period plus 4·m samples at 4 ticks per cam
        sample, so every residue of the period is sampled, thesis §3.2).
    gain : float
        The proportional controller, V/° (0.1 on the thesis's bench).
    seed : int
        Seed of the bench's disturbances and noise.
    progress : callable
        ``progress(step, total, message)`` before each stage
        (:class:`vvtlab.experiments.Progress` draws it).

    Returns
    -------
    Record
        Fast ``r`` (°CA), ``u`` (V), ``rpm``; event channel ``phase`` (°CA).

    Examples
    --------
    >>> rec = bench_log(prbs_order=7, periods=3)
    >>> sorted(rec.fast), list(rec.events), rec.units["u"]
    (['r', 'rpm', 'u'], ['phase'], 'V')
    """
    bench = make_plant("hydraulic-bench", rpm=rpm, oil_psi=oil_psi)
    r = inverse_prbs(prbs_order, amplitude=amplitude, periods=periods, offset=offset)
    null = float(bench.null_duty(offset))
    progress(1, 2, f"simulating {r.size * DT:.1f} s of the hydraulic bench in closed loop "
                   f"({rpm:g} rpm, {oil_psi:g} psi)")
    run = simulate(bench, gain, r, duration=r.size * DT, dt=DT, rpm=rpm, bias=null,
                   initial_phase=offset, rng=seed)
    full = run.to_record()
    fast = {k: full.fast[k] for k in ("r", "u", "rpm")}
    phase = full.events["phase"]
    progress(2, 2, "assembling the log")
    meta = {"created_by": "vvtlab example bench-log", "bench": "hydraulic-bench",
            "rpm": repr(float(rpm)), "oil_psi": repr(float(oil_psi)),
            "controller": f"P:{gain:g}", "bias_V": repr(null),
            "excitation": f"inverse PRBS order {prbs_order}, ±{amplitude:g} °CA around "
                          f"{offset:g} °CA, {periods} periods",
            "events_per_cycle": full.metadata.get("events_per_cycle", "4"),
            "quantization_degCA": full.metadata.get("quantization_degCA", "1.0"),
            "seed": str(seed)}
    return Record(dt=DT, fast=fast, events={"phase": EventChannel(phase.times, phase.values)},
                  units={k: full.units[k] for k in (*fast, "phase")}, metadata=meta)


def write_bench_log(path: str | os.PathLike[str], *,
                    progress: ProgressCallback = null_progress, **options: float) -> Path:
    """Write :func:`bench_log` to ``path``; the format follows the suffix (``.mf4``,
    ``.csv``, ``.mat``, ``.npz``), atomically.  ``progress`` sees the stages of
    :func:`bench_log` and then the writing (step 3 of 3).  A format whose optional
    dependency is missing (MDF4 without asammdf) is refused before the simulation starts."""
    check_record_format(path)

    def stages(step: int, total: int, message: str) -> None:
        progress(step, total + 1, message)

    rec = bench_log(progress=stages, **options)  # type: ignore[arg-type]
    progress(3, 3, f"writing {os.fspath(path)}")
    return write_record(path, rec)

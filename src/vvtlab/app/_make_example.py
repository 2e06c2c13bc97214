"""Generate the workbench's bundled example record (run once; the CSV is shipped).

Run ``python -m vvtlab.app._make_example`` from the repository root to
rewrite ``src/vvtlab/data/hil-1500rpm-prbs.csv``.  The record is the thesis's
HIL identification experiment (§3.4) on a virtual bench:

* plant: the HIL reference model, thesis eq. (3.25),
  ``G(s) = -0.01348 (s - 2000) / (s + 26.96)`` (°CA per V, DC gain 1);
* controller: proportional, ``u = 0.5 (r - y_held)`` (thesis §3.4, P = 0.5),
  updated every 5 ms with the command held in between (zero-order hold);
* engine speed 1500 rpm, cam phase sampled at 4 crank events per engine
  cycle (every 20 ms), with the crank events 2.5 ms after a controller tick,
  so each event is seen by the controller at the next tick (the ``ceil``
  rule of docs/conventions.md);
* excitation: inverse PRBS of order 10 (period 2046 ticks = 10.23 s),
  amplitude 5 °CA, three periods; measurement noise: white, 0.02 °CA rms,
  seed 7.

The plant is integrated exactly between ticks and events (matrix exponential
of the plant with the held command), so the record is exact up to the added
noise.  Columns: ``t, r, u, rpm`` on the 5 ms grid and the event channel
``phase`` (``phase_t`` holds its times).

This module is a data-generation script, not part of the running app (the
app only reads the CSV).  When :func:`vvtlab.simulate` exists it is the
better tool for new example records.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import scipy.linalg

from vvtlab.io import EventChannel, Record, write_record
from vvtlab.signals import inverse_prbs

__all__ = ["EXAMPLE_SETTINGS", "generate_example_record"]

#: Identification settings that suit the example (thesis Table 3-2 style).
EXAMPLE_SETTINGS: dict[str, str | int | float] = {
    "input": "r", "output": "phase", "setup": "controller", "controller": "P:0.5",
    "prbs_order": 10, "markov": 60, "order": 2, "dt": 0.005,
}


def _propagator(a: np.ndarray, b: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    n, m = b.shape
    big = np.zeros((n + m, n + m))
    big[:n, :n] = a * h
    big[:n, n:] = b * h
    e = scipy.linalg.expm(big)
    return e[:n, :n], e[:n, n:]


def generate_example_record(*, seed: int = 7, prbs_order: int = 10, periods: int = 3,
                            amplitude: float = 5.0, rpm: float = 1500.0,
                            kp: float = 0.5, noise: float = 0.02) -> Record:
    """The HIL closed-loop PRBS record described in the module docstring."""
    dt = 0.005
    # G(s) = -0.01348 (s - 2000) / (s + 26.96) = D + C (s - A)^-1 B
    d = -0.01348
    a = np.array([[-26.96]])
    b = np.array([[1.0]])
    c = np.array([[-0.01348 * (-2000.0) - d * 26.96]])  # residue of G at s = -26.96
    r = inverse_prbs(prbs_order, amplitude=amplitude, periods=periods)
    n = r.size
    event_period = 120.0 / (rpm * 4)
    event_offset = 0.0025
    phi, gam = _propagator(a, b, dt)
    phi_e, gam_e = _propagator(a, b, event_offset)
    ticks_per_event = round(event_period / dt)
    if abs(ticks_per_event * dt - event_period) > 1e-12:
        raise ValueError("generate_example_record: rpm must give an event period that is a "
                         f"multiple of 5 ms, got {event_period} s")
    rng = np.random.default_rng(seed)
    x = np.zeros((1, 1))
    y_held = 0.0
    u = np.zeros(n)
    ev_t: list[float] = []
    ev_y: list[float] = []
    pending: tuple[float, float] | None = None
    for k in range(n):
        if pending is not None:  # event in (t_{k-1}, t_k]: seen now (ceil rule)
            y_held = pending[1]
            pending = None
        u[k] = kp * (r[k] - y_held)
        if k % ticks_per_event == 0:  # a crank event 2.5 ms after this tick
            xe = phi_e @ x + gam_e * u[k]
            ye = float((c @ xe)[0, 0] + d * u[k]) + noise * float(rng.standard_normal())
            te = k * dt + event_offset
            ev_t.append(te)
            ev_y.append(ye)
            pending = (te, ye)
        x = phi @ x + gam * u[k]
    return Record(
        dt=dt,
        fast={"r": r, "u": u, "rpm": np.full(n, rpm)},
        events={"phase": EventChannel(np.array(ev_t), np.array(ev_y))},
        units={"r": "degCA", "u": "V", "rpm": "rpm", "phase": "degCA"},
        metadata={
            "description": "virtual HIL bench (thesis eq. 3.25), closed loop P = 0.5, "
                           f"{rpm:g} rpm, 4 events/cycle, inverse PRBS order {prbs_order}",
            "plant": "-0.01348 (s - 2000) / (s + 26.96)",
            "controller": f"P:{kp:g}",
            "prbs_order": str(prbs_order),
            "prbs_amplitude": repr(amplitude),
            "periods": str(periods),
            "rpm": repr(rpm),
            "events_per_cycle": "4",
            "noise_rms": repr(noise),
            "seed": str(seed),
            "generated_by": "python -m vvtlab.app._make_example",
        },
    )


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    out = Path(args[0]) if args else (Path(__file__).resolve().parents[1] / "data"
                                      / "hil-1500rpm-prbs.csv")
    write_record(out, generate_example_record())
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

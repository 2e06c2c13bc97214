"""What a notebook shows for a :class:`SimulationResult` (``__repr__`` / ``_repr_html_``)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from vvtlab.io import Summary, format_values

if TYPE_CHECKING:
    from vvtlab.simulation._simulate import SimulationResult

__all__ = ["simulation_summary"]


def simulation_summary(res: SimulationResult) -> Summary:
    """Length, loop, tracking error, command range and saturation of a run."""
    n = int(np.size(res.time))
    rows = [("run", f"{'closed' if res.closed_loop else 'open'} loop, {n} ticks at "
                    f"dt = {res.dt * 1e3:.6g} ms ({n * res.dt:.6g} s), "
                    f"{np.size(res.event_times)} cam events")]
    if res.closed_loop:
        err = np.asarray(res.error, dtype=float)
        rows.append(("tracking error", f"RMS {format_values(np.sqrt(np.mean(err**2, axis=0)))}, "
                                       f"max |e| {format_values(np.max(np.abs(err), axis=0))} °CA"))
    u = np.asarray(res.command, dtype=float)
    rows.append(("command range", f"{format_values(np.min(u, axis=0))} … "
                                  f"{format_values(np.max(u, axis=0))}"))
    raw = np.asarray(res.controller_output, dtype=float)
    sat = float(np.mean(np.any(np.abs(raw - u).reshape(n, -1) > 1e-12, axis=1))) if n else 0.0
    rows.append(("saturated", f"{100 * sat:.3g} % of the ticks"))
    rpm = np.asarray(res.rpm, dtype=float)
    if rpm.size:
        rows.append(("engine speed", f"{rpm.min():.6g} … {rpm.max():.6g} rpm"))
    meta = [f"{k}={v}" for k, v in list(res.metadata.items())[:4]]
    if meta:
        rows.append(("metadata", ", ".join(meta)))
    return Summary("SimulationResult", tuple(rows))

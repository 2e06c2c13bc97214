"""What a notebook shows for an :class:`OCCDesign` (its ``__repr__`` / ``_repr_html_``)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from vvtlab.io import Summary, format_values

if TYPE_CHECKING:
    from vvtlab.design._occ import OCCDesign

__all__ = ["occ_summary"]


def occ_summary(d: OCCDesign) -> Summary:
    """Convergence, bounds against achieved variances, weights, cost, controller poles."""
    k = d.controller
    y = np.diag(np.asarray(d.Y, dtype=float))
    status = "converged" if d.converged else "NOT converged"
    dom = f"discrete, dt = {float(k.dt) * 1e3:.6g} ms" if k.dt else "continuous"
    rows = [
        ("status", f"{status} in {d.iterations} LQG solve(s); integrator {d.integrator!r}"),
        ("output variance", f"{format_values(y)} ≤ ybar {format_values(d.ybar)}"),
        ("active bounds", f"{int(np.sum(d.active))} of {np.size(d.active)}"),
        ("weights q", format_values(d.q)),
        ("cost trace(RU)", f"{d.cost:.6g}"),
        ("controller", f"{', '.join(k.input_labels)} → {', '.join(k.output_labels)}, "
                       f"{k.nstates} states, {dom}"),
    ]
    if k.nstates:
        rows.append(("controller poles", format_values(np.sort_complex(k.poles()))))
    return Summary("OCCDesign", tuple(rows))

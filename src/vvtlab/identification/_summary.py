"""What a notebook shows for an :class:`Identification` (its ``__repr__`` / ``_repr_html_``)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import control
import numpy as np

from vvtlab.identification._lti import dc_gain, fit_percent
from vvtlab.io import Summary, format_values

if TYPE_CHECKING:
    from vvtlab.identification._identify import Identification

__all__ = ["identification_summary", "markov_fit"]


def _markov_of(sys: control.StateSpace, q: int) -> np.ndarray:
    A, B, C, D = (np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))
    out = [D]
    x = B
    for _ in range(1, q):
        out.append(C @ x)
        x = A @ x
    return np.asarray(out)


def markov_fit(res: Identification) -> float:
    """Fit (%) of the realized model's first ``q`` Markov parameters to the estimated ones
    (:func:`fit_percent` on the stacked parameters; 100 = matched exactly)."""
    realized = res.closed_loop if res.closed_loop is not None else res.model
    est = np.asarray(res.markov, dtype=float)
    if realized.dt == 0 or est.size < 2:
        return float("nan")
    mod = _markov_of(realized, est.shape[0])
    a, b = est.reshape(-1), mod.reshape(-1)
    if np.all(a == a[0]):
        return float("nan")
    return float(fit_percent(a, b)[0])


def _labels(sys: control.StateSpace) -> str:
    return f"{', '.join(sys.input_labels)} → {', '.join(sys.output_labels)}"


def _short(text: str, n: int = 90) -> str:
    return text if len(text) <= n else text[:n - 1] + "…"  # full text: .trust / .band


def identification_summary(res: Identification) -> Summary:
    """Setup, q, order, DC gain, poles and fit of an identification, in a few rows."""
    g = res.model
    rows = [
        ("setup", f"{res.setup}, {res.method} estimator, approach {res.approach}, "
                  f"dt = {res.dt * 1e3:.6g} ms"),
        ("q, order", f"q = {res.q}, order {res.order} (suggested {res.suggested_order})"),
        ("plant", f"{g.name}: {_labels(g)}, {g.nstates} states"),
        ("DC gain", format_values(dc_gain(g))),
    ]
    if res.continuous is not None and res.continuous.nstates:
        rows.append(("poles (s)", format_values(np.sort_complex(res.continuous.poles()))
                     + " rad/s"))
    elif g.nstates:
        rows.append(("poles (z)", format_values(np.sort_complex(g.poles()))))
    fit = markov_fit(res)
    if np.isfinite(fit):
        rows.append(("Markov fit", f"{fit:.2f} % of the {res.q} estimated parameters"))
    if res.cancelled:
        rows.append(("cancelled", f"{len(res.cancelled)} near pole/zero pair(s)"))
    if res.loop_method == "command":
        rows.append(("loop method", "command (plant from r -> y and r -> u)"))
    if res.order_choice is not None:
        c = res.order_choice
        f = next((sc.fit for sc in c.scores if sc.order == c.order), float("nan"))
        g = next((sc.fit for sc in c.scores if sc.order == c.suggested), None)
        where = "held-out fit" if c.criterion == "validation" else "in-sample fit"
        rows.append(("order choice", _short(
            f"{where} {f:.1f} % at order {c.order}; singular-value gap order "
            f"{c.suggested}" + (f" {g:.1f} %" if g is not None else " (not a candidate)")
            + ("; DC sign not checked" if c.dc_check else ""))))
    if res.validation is not None:
        v = res.validation
        rows.append(("validation", f"fit {v.fit:.1f} % on the record, input-driven error "
                                   f"{100 * v.error_share:.2g} % "
                                   f"({'passed' if v.passed else 'FAILED'})"))
    if res.band is not None:
        rows.append(("band", _short(f"±{res.band.factor:.2g} s.e., {res.band.source}")))
    if res.trust is not None:
        t = res.trust
        rows.append(("trust", "trusted" if t.trusted else _short(
            f"NOT trusted ({len(t.reasons)}): {t.reasons[0]}")))
    short = tuple(n if len(n) <= 100 else n[:99] + "…" for n in res.notes)  # full: .notes
    return Summary("Identification", tuple(rows), short)

"""Items eq3.31, eq3.32, eq3.33, eq3.40: the printed OCC designs, coefficient by
coefficient."""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import control
import numpy as np

from vvtlab._thesis_data import (
    PRINTED_CONTROLLERS,
)
from vvtlab.design import (
    THESIS_OCC,
    thesis_baseline,
    thesis_plant,
)
from vvtlab.experiments._checklist import (
    Claim,
    ItemContext,
    ItemResult,
    judge,
    reproduction_item,
)
from vvtlab.experiments._items.chapter3._common import (
    _F,
    _CoefCheck,
    _compare_printed,
    _fig,
    _step_linear,
    _thesis_design,
)

# ----------------------------------------------------------------------------- designs

def _figure_claims(dc31: float, os32: float, os_pi: float) -> dict[str, tuple[Claim, ...]]:
    """The Fig. 3-20 conclusions in the thesis column of (3.31) and (3.32), on the design
    plant (3.29) with vvtlab's (matching) controllers."""
    return {
        "3.31": (Claim("(3.31) steady-state error of the unit step on (3.29)", vvtlab=1 - dc31,
                       rule="at_least", bound=0.02,
                       reason="'leaves a steady-state error' (Fig. 3-20): more than 2 %, "
                              "the line width of the figure's normalized axis"),),
        "3.32": (Claim("(3.32) unit-step overshoot on (3.29), %", vvtlab=os32,
                       thesis=float("nan"), rule="at_least", bound=os_pi,
                       reason="'large overshoot' (Fig. 3-20): more than the PI (3.28)'s on "
                              f"the same plant ({os_pi:.0f} %)"),),
    }


_EQS = ("3.31", "3.32", "3.33", "3.40")


@dataclass(frozen=True)
class _DesignNumbers:
    """The printed OCC designs recomputed: per equation q*, iterations and the
    coefficient check; unit steps on the design plant (3.29) (OCC designs and the PI
    (3.28)); the closed-loop DC gain of (3.31) and the step overshoots (%)."""

    q: Mapping[str, float]
    iterations: Mapping[str, int]
    check: Mapping[str, _CoefCheck]
    t: _F
    steps: Mapping[str, _F]
    dc31: float
    overshoot: Mapping[str, float]


@functools.cache
def _designs_compute() -> _DesignNumbers:
    G = thesis_plant("3.29")
    t = np.linspace(0.0, 10.0, 4001)
    steps: dict[str, _F] = {}
    q, its, chk = {}, {}, {}
    for eq in _EQS:
        d = _thesis_design(eq)
        # the printed units are the design's for these four (output_scale 1)
        assert THESIS_OCC[eq].output_scale == 1.0
        num_p, den_p, sign = PRINTED_CONTROLLERS[eq]
        chk[eq] = _compare_printed(d.controller, num_p, den_p, sign=sign, label=f"({eq})")
        q[eq], its[eq] = float(np.asarray(d.q).ravel()[0]), d.iterations
        if eq != "3.40":
            steps[f"OCC ({eq})"] = _step_linear(G, d.controller, t)
    steps["PI (3.28)"] = _step_linear(G, thesis_baseline("3.28"), t)
    dc31 = float(np.real(control.dcgain(
        control.feedback(G * _thesis_design("3.31").controller, 1))))
    over = {k: max(0.0, 100 * (float(y.max()) - 1.0)) for k, y in steps.items()}
    return _DesignNumbers(q, its, chk, t, steps, dc31, over)


def _designs_claims(n: _DesignNumbers) -> dict[str, list[Claim]]:
    """Per equation: every printed coefficient, and Fig. 3-20's conclusions for (3.31)
    and (3.32)."""
    fig = _figure_claims(n.dc31, n.overshoot["OCC (3.32)"], n.overshoot["PI (3.28)"])
    return {eq: [*n.check[eq].claims, *fig.get(eq, ())] for eq in _EQS}



def _designs_texts(n: _DesignNumbers) -> dict[str, tuple[str, str, str]]:
    """(thesis, vvtlab, explanation) per equation."""
    w = {eq: n.check[eq].worst_pct for eq in _EQS}
    os32, os33, ospi = (n.overshoot[k] for k in ("OCC (3.32)", "OCC (3.33)", "PI (3.28)"))
    err31 = 100 * (1 - n.dc31)
    return {
        "3.31": ("(3.31) (194.8 s + 2701)/(s² + 131 s + 8582); leaves a steady-state error "
                 "(Fig. 3-20)",
                 f"every coefficient within {w['3.31']:.2f} %; closed-loop DC "
                 f"{n.dc31:.3f} (error {err31:.1f} %)",
                 "Design plant (3.29), W = 1, V = 0.01, R = 1, ybar = 50 (vvtlab's finding, "
                 "thesis §3.3 OCC: never printed; recovered as the round output variance), "
                 f"q* = {n.q['3.31']:.4g}, {n.iterations['3.31']} OCC iterations (κ = 1 from "
                 f"q = 1/ybar). Steady-state error of the linear loop: {err31:.1f} % "
                 "(Fig. 3-20's conclusion holds)."),
        "3.32": ("(3.32) -(239.9 s² + 2751 s + 1.1e4)/(s (s³ + 51.3 s² + 1305 s + 1.97e4)), "
                 "printed with u = -K e; large overshoot (Fig. 3-20)",
                 f"every coefficient within printed precision (worst {w['3.32']:.2f} %); "
                 f"linear step overshoot {os32:.0f} %",
                 "Series integrator (Fig. 3-21), ybar = 10 (found by vvtlab: the output "
                 "variance at the q* that reproduces the print). The thesis prints the "
                 "controller with u = -K e; vvtlab's e -> u controller is its negative, "
                 "compared with sign -1. 1.1e4 is printed with two digits. Unit-step overshoot "
                 f"on (3.29): {os32:.0f} % with oscillation vs {os33:.0f} % for (3.33) - the "
                 "thesis's negative example holds."),
        "3.33": ("(3.33) (84.5 s³ + 935.2 s² + 1164.5 s + 220)/(s⁴ + 122.2 s³ + 7464.7 s² + "
                 "3022 s)",
                 f"every coefficient within {w['3.33']:.2f} %; overshoot {os33:.0f} % vs PI "
                 f"(3.28) {ospi:.0f} % on (3.29)",
                 "Multi-input design (Fig. 3-22): integral input augmentation, W = I2, "
                 "V = 0.01, R = diag(1, 20), ybar = 200 (the output variance of the printed "
                 f"design; the thesis never prints Ȳ), q* = {n.q['3.33']:.4g}, "
                 f"{n.iterations['3.33']} iterations. Fig. 3-23's conclusion (less overshoot "
                 "than the PI at a similar response time) on the design plant: "
                 f"{os33:.0f} % vs {ospi:.0f} %."),
        "3.40": ("(3.40) (119.2 s³ + 1083 s² + 1503 s + 292.4)/(s⁴ + 265.8 s³ + 1.43e4 s² + "
                 "5281 s)",
                 f"every coefficient within {w['3.40']:.2f} %",
                 "Dyno nominal (3.35) as (3.37), multi-input augmentation (3.38), W = I2, "
                 "V = 0.01, R = diag(1, 20) (3.39), ybar = 500 (the output variance of the "
                 f"printed design), q* = {n.q['3.40']:.4g}, {n.iterations['3.40']} iterations. "
                 "(3.38) prints Cp without the trailing 0 of the integrator state (a slip, "
                 "see 'Slips in the thesis text')."),
    }


def _designs_render(n: _DesignNumbers, claims: Mapping[str, list[Claim]],
                    figures: tuple[str, ...]) -> list[ItemResult]:
    header = ("design", "coefficient", "thesis", "vvtlab", "difference", "verdict")
    extra = {"3.31": {"closed-loop DC gain (3.29)": n.dc31},
             "3.32": {"step overshoot % (3.29)": n.overshoot["OCC (3.32)"]},
             "3.33": {"step overshoot % (3.29)": n.overshoot["OCC (3.33)"],
                      "PI (3.28) step overshoot % (3.29)": n.overshoot["PI (3.28)"]},
             "3.40": {}}
    out = []
    for eq, (th, vv, ex) in _designs_texts(n).items():
        chk = n.check[eq]
        out.append(ItemResult(
            f"eq{eq}", thesis=th, vvtlab=vv, verdict=judge(claims[eq]),
            claims=tuple(claims[eq]),
            explanation=ex if chk.ok else ex + " Some coefficients differ beyond 0.5 % and "
            "beyond the printed precision (see table).",
            table=(header, *chk.rows), figures=figures if eq != "3.40" else (),
            values={**chk.values, **extra[eq], "worst coefficient difference %": chk.worst_pct,
                    "q*": n.q[eq], "iterations": n.iterations[eq]}))
    return out


def _designs_figures(ctx: ItemContext, n: _DesignNumbers) -> tuple[str, ...]:
    def draw(path: Any) -> None:
        from vvtlab.plotting import plot_step_curves

        plot_step_curves(n.t, dict(n.steps), path=path, reference=np.ones_like(n.t),
                         title="Unit steps on the design plant (3.29) (Fig. 3-20/3-23)",
                         ylabel="normalized phase")

    return _fig(ctx, "fig3-20_occ_steps.png", draw)


@reproduction_item("eq3.31", "eq3.32", "eq3.33", "eq3.40")
def item_eq3_31_3_32_3_33_3_40(ctx: ItemContext) -> Sequence[ItemResult]:
    """(3.31), (3.32), (3.33), (3.40): the printed OCC designs, coefficient by coefficient."""
    numbers = _designs_compute()
    return _designs_render(numbers, _designs_claims(numbers), _designs_figures(ctx, numbers))

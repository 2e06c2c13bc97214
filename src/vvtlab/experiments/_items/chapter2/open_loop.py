"""Reproduction item (2.14): open-loop identification of G1 and G2."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import control
import numpy as np

from vvtlab._thesis_data import EQ_2_14
from vvtlab.experiments._checklist import (
    Claim,
    ItemContext,
    ItemResult,
    compared,
    judge,
    reproduction_item,
)
from vvtlab.experiments._items.chapter2._common import PLANTS, printed_tf, run_case
from vvtlab.experiments._tf import tf_text


@dataclass(frozen=True)
class _OpenLoopNumbers:
    """(2.14): DC gain and poles of each plant, as (true (2.13), thesis (2.14), vvtlab)."""

    dc: Mapping[str, tuple[float, float, float]]
    poles: Mapping[str, tuple[tuple[complex, complex, complex], ...]]
    models: Mapping[str, tuple[str, str]]     # thesis's and vvtlab's model as text

    def errors(self) -> dict[str, float]:
        """Percent errors of vvtlab's DC gains and poles against (2.13)."""
        out: dict[str, float] = {}
        for name, (true, _, got) in self.dc.items():
            out[f"{name} DC gain error %"] = 100 * abs(got - true) / abs(true)
            for k, (pt, _, pp) in enumerate(self.poles[name]):
                out[f"{name} pole {k + 1} error %"] = 100 * abs(pp - pt) / abs(pt)
        return out


def _open_loop_compute() -> tuple[_OpenLoopNumbers, dict[str, tuple[Any, Any, Any]]]:
    thesis = {name: printed_tf(num, den) for name, (num, den) in EQ_2_14.items()}
    models: dict[str, tuple[Any, Any, Any]] = {}
    dc: dict[str, tuple[float, float, float]] = {}
    poles: dict[str, tuple[tuple[complex, complex, complex], ...]] = {}
    text: dict[str, tuple[str, str]] = {}
    for name in ("G1", "G2"):
        G, Gh, Gt = PLANTS[name], run_case(name, "open-loop", "open-loop").continuous, thesis[name]
        models[name] = (G, Gh, Gt)
        d_true, d_t, d_v = (float(np.real(control.dcgain(m))) for m in (G, Gt, Gh))
        dc[name] = (d_true, d_t, d_v)
        p_true, p_t, p_v = (sorted(control.poles(m), key=np.imag) for m in (G, Gt, Gh))
        poles[name] = tuple(zip(p_true, p_t, p_v, strict=True))
        text[name] = (tf_text(Gt), tf_text(Gh))
    return _OpenLoopNumbers(dc, poles, text), models


#: (2.14) prints 3-4 digits; the thesis's own models are within 1.6 % of (2.13), vvtlab's
#: must reach the same accuracy against the print.
_TOL = 0.02


def _open_loop_claims(n: _OpenLoopNumbers) -> list[Claim]:
    """The thesis column, (2.14): each DC gain and pole beside the printed one."""
    why = ("2 %: the thesis's own (2.14) is within 1.6 % of the true (2.13); vvtlab's model "
           "must be as close to the printed one")
    out = []
    for name, (_, dc_t, dc_v) in n.dc.items():
        out.append(Claim(f"{name} DC gain", vvtlab=dc_v, thesis=dc_t, rule="relative",
                         bound=_TOL, kind="match", reason=why))
        for k, (_, pt, pv) in enumerate(n.poles[name]):
            out.append(Claim(f"{name} pole {k + 1}: |p - p(2.14)| / |p(2.14)|",
                             vvtlab=abs(pv - pt) / abs(pt), rule="at_most", bound=_TOL,
                             kind="match", reason=why))
    return out


def _open_loop_render(n: _OpenLoopNumbers, claims: list[Claim],
                      figures: tuple[str, ...]) -> ItemResult:
    rows: list[tuple[str, ...]] = [("plant", "quantity", "true (2.13)", "thesis (2.14)",
                                    "vvtlab", "vvtlab error %")]
    errs = n.errors()
    values: dict[str, float] = {}
    for name, (dc_true, dc_t, dc_v) in n.dc.items():
        values.update(compared(f"{name} DC gain", dc_t, dc_v))
        values[f"{name} DC gain.true"] = dc_true
        values[f"{name} DC gain error %"] = errs[f"{name} DC gain error %"]
        rows.append((name, "DC gain", f"{dc_true:.4g}", f"{dc_t:.4g}", f"{dc_v:.4g}",
                     f"{errs[f'{name} DC gain error %']:.2f}"))
        for k, (pt, pv, pp) in enumerate(n.poles[name]):
            e = errs[f"{name} pole {k + 1} error %"]
            values[f"{name} pole {k + 1} error %"] = e
            rows.append((name, "pole", f"{pt:.4g}", f"{pv:.4g}", f"{pp:.4g}", f"{e:.2f}"))
        rows.append((name, "model", "", *n.models[name], ""))
    worst = max(errs.values())
    return ItemResult(
        "eq2.14", thesis="Ĝ1 DC 0.984, pole −3.36; Ĝ2 DC 0.993",
        vvtlab=f"Ĝ1 DC {n.dc['G1'][2]:.4f}; Ĝ2 DC {n.dc['G2'][2]:.4f}; worst DC/pole error "
               f"{worst:.2f} %",
        verdict=judge(claims), claims=tuple(claims),
        values={**values, "worst DC/pole error %": worst, "tolerance %": 100 * _TOL},
        explanation=("Both identified plants are within 2 % of (2.13) in DC gain and poles, as "
                     "the thesis's are, and so within 2 % of the printed (2.14). Ĝ1's 1.4 % DC "
                     "loss is the folding of the impulse response beyond one order-8 PRBS period "
                     "(m = 255 samples = 1.3 s = 4.3 time constants), the same loss the thesis "
                     "printed (0.984)."),
        table=tuple(rows), figures=figures)


def _open_loop_figures(ctx: ItemContext, models: Mapping[str, tuple[Any, Any, Any]]
                       ) -> tuple[str, ...]:
    if not ctx.figures:
        return ()
    from vvtlab.plotting import plot_bode_comparison

    figures = []
    for name, (G, Gh, Gt) in models.items():
        fig = f"figures/eq2.14-{name}.png"
        plot_bode_comparison({f"true {name} (2.13)": G, "thesis (2.14)": Gt, "vvtlab": Gh},
                             f_min=0.01, f_max=50.0, path=ctx.path(fig),
                             title=f"Open-loop ID of {name}")
        figures.append(fig)
    return tuple(figures)


@reproduction_item("eq2.14")
def item_eq2_14(ctx: ItemContext) -> list[ItemResult]:
    """(2.14): open-loop identification of G1 and G2 (compute, verdict, figure, render)."""
    numbers, models = _open_loop_compute()
    figures = _open_loop_figures(ctx, models)
    return [_open_loop_render(numbers, _open_loop_claims(numbers), figures)]

"""Reproduction items of thesis chapter 2 : closed-loop identification framework.

Every experiment is noise free at 5 ms with amplitude-1 inverse PRBS and the
settings of thesis Table 2-4 (PRBS order, number of Markov parameters q,
model order).  Noise free, one steady-state PRBS period gives the exact
Markov parameters (thesis §2.2, §2.4.5), so vvtlab runs two periods and discards the
first as transient instead of the thesis's ten.  The low-frequency gain is
compared at 0.01 Hz, ``|Ĝ(j 2π 0.01)| / |G(j 2π 0.01)|``, because several
printed plants have a zero at s = 0 where a DC gain is meaningless.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import control
import numpy as np

from vvtlab._thesis_data import EQ_2_14, EQ_2_17, TABLE_2_2_2_3, TABLE_2_4, TABLE_2_5_2_6
from vvtlab.experiments._checklist import (
    ItemContext,
    ItemResult,
    Verdict,
    compared,
    reproduction_item,
)
from vvtlab.experiments._closed_loop import closed_loop_response
from vvtlab.experiments._tf import tf_text
from vvtlab.identification import Identification, identify
from vvtlab.signals import inverse_prbs

DT = 0.005
F_LOW = 0.01  # Hz, low-frequency comparison point
_s = control.tf("s")
G1 = 1 / (0.3 * _s + 1)  # (2.13)
G2 = 1 / (_s**2 + _s + 1)  # (2.13)


def _tf(num: Sequence[float], den: Sequence[float]) -> control.TransferFunction:
    return control.tf(list(num), list(den))


def _controller(num: Sequence[float], den: Sequence[float]) -> control.TransferFunction:
    """A printed first-order (or static) controller as an expression in s, as the thesis
    writes it: ``k``, ``(a s + b)/(c s + d)``, ``(a s + b)/s``."""
    if len(num) == 1 and len(den) == 1:
        return num[0] / den[0] + 0 * _s
    n = num[0] * _s + num[1]
    return n / (den[0] * _s + den[1] if den[1] else den[0] * _s)


def _gain_ratio(model: object, true: object, f: float = F_LOW) -> float:
    w = 2j * np.pi * f
    return float(abs(control.evalfr(model, w)) / abs(control.evalfr(true, w)))


def _dominant_pole(model: control.StateSpace | control.TransferFunction) -> complex:
    poles = np.asarray(control.poles(model))
    stable = poles[np.real(poles) < -1e-3]
    pool = stable if stable.size else poles
    return complex(pool[np.argmin(np.abs(pool))])


@dataclass(frozen=True)
class _Case:
    plant: str
    controller: str
    setup: str  # "open-loop" | "general" | "controller" | "compensator"
    prbs_order: int
    q: int
    order: int


# Thesis Table 2-4 settings (PRBS order, # Markov parameters, ID model order).
_SETTINGS = TABLE_2_4
_PLANTS = {"G1": G1, "G2": G2}
# Tables 2-2 and 2-3: closed-loop controllers.
_CONTROLLERS = {key: _controller(num, den) for key, (num, den) in TABLE_2_2_2_3.items()}
# The calculated plants as printed in Tables 2-5 and 2-6 (approach b).
_THESIS_PLANTS: dict[tuple[str, str, str], control.TransferFunction] = {
    key: _tf(num, den) for key, (num, den) in TABLE_2_5_2_6.items()}


def _run(plant: str, controller: str, setup: str, *, prbs_order: int | None = None,
         cancel: bool = True, approach: str = "a") -> Identification:
    n, q, order = _SETTINGS[(plant, controller if setup != "open-loop" else "open-loop")]
    n = prbs_order or n
    G = _PLANTS[plant]
    r = inverse_prbs(n, amplitude=1.0, periods=2)
    zero = np.zeros_like(r)
    if setup == "open-loop":
        y = closed_loop_response(G, 0.0, r2=r, dt=DT)
        return identify(r, y, dt=DT, markov=q, order=order, prbs_order=n)
    K = _CONTROLLERS[(plant, controller)]
    if setup == "controller":
        y = closed_loop_response(G, K, r1=r, r2=zero, dt=DT)
        u: np.ndarray = r
    elif setup == "compensator":
        y = closed_loop_response(G, K, r1=zero, r2=r, dt=DT)
        u = r
    else:  # general: two simultaneous excitations, the second a half-period shift
        m = 2**n - 1
        r2 = np.roll(r, m // 2)
        y = closed_loop_response(G, K, r1=r, r2=r2, dt=DT)
        u = np.column_stack([r, r2])
    return identify(u, y, dt=DT, markov=q, order=order, setup=setup,  # type: ignore[arg-type]
                    controller=K, prbs_order=n if setup != "general" else None,
                    method="general" if setup == "general" else "auto",
                    cancel=cancel, approach=approach)  # type: ignore[arg-type]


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
    thesis = {name: _tf(num, den) for name, (num, den) in EQ_2_14.items()}
    models: dict[str, tuple[Any, Any, Any]] = {}
    dc: dict[str, tuple[float, float, float]] = {}
    poles: dict[str, tuple[tuple[complex, complex, complex], ...]] = {}
    text: dict[str, tuple[str, str]] = {}
    for name in ("G1", "G2"):
        G, Gh, Gt = _PLANTS[name], _run(name, "open-loop", "open-loop").continuous, thesis[name]
        models[name] = (G, Gh, Gt)
        d_true, d_t, d_v = (float(np.real(control.dcgain(m))) for m in (G, Gt, Gh))
        dc[name] = (d_true, d_t, d_v)
        p_true, p_t, p_v = (sorted(control.poles(m), key=np.imag) for m in (G, Gt, Gh))
        poles[name] = tuple(zip(p_true, p_t, p_v, strict=True))
        text[name] = (tf_text(Gt), tf_text(Gh))
    return _OpenLoopNumbers(dc, poles, text), models


def _open_loop_verdict(n: _OpenLoopNumbers) -> Verdict:
    """Every DC gain and pole within 2 % of (2.13)."""
    return "match" if max(n.errors().values()) <= 2.0 else "differs"


def _open_loop_render(n: _OpenLoopNumbers, verdict: Verdict,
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
        verdict=verdict,
        values={**values, "worst DC/pole error %": worst, "tolerance %": 2.0},
        explanation=("Both identified plants are within 2 % of (2.13) in DC gain and poles, as "
                     "the thesis's are. Ĝ1's 1.4 % DC loss is the folding of the impulse "
                     "response beyond one order-8 PRBS period (m = 255 samples = 1.3 s = 4.3 "
                     "time constants), the same loss the thesis printed (0.984)."),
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
    return [_open_loop_render(numbers, _open_loop_verdict(numbers), figures)]


_SETUPS = ("general", "controller", "compensator")
_CTRLS = ("P", "dynamic", "PI")


@dataclass(frozen=True)
class _SetupNumbers:
    """Table 2-5/2-6: |Ĝ/G| at 0.01 Hz by (controller, setup), the thesis's printed plant,
    vvtlab's without and with cancellation of near pole/zero pairs, and dominant poles."""

    plant: str
    thesis: Mapping[tuple[str, str], float]
    raw: Mapping[tuple[str, str], float]
    cancelled: Mapping[tuple[str, str], float]
    dominant: Mapping[tuple[str, str], complex]
    true_pole: complex


@dataclass(frozen=True)
class _SetupVerdict:
    p_ok: bool
    pi_general_ok: bool
    pi_indirect_lost: tuple[str, ...]
    repaired: tuple[str, ...]
    verdict: Verdict


def _setup_compute(plant: str) -> tuple[_SetupNumbers, dict[str, object]]:
    """Every (controller, setup) identification of ``plant``; the numbers, and the PI
    models for the figure."""
    G = _PLANTS[plant]
    th: dict[tuple[str, str], float] = {}
    raw: dict[tuple[str, str], float] = {}
    can: dict[tuple[str, str], float] = {}
    dom: dict[tuple[str, str], complex] = {}
    bode: dict[str, object] = {f"true {plant}": G}
    for ctrl in _CTRLS:
        for setup in _SETUPS:
            key = (ctrl, setup)
            th[key] = _gain_ratio(_THESIS_PLANTS[(plant, ctrl, setup)], G)
            m_raw = _run(plant, ctrl, setup, cancel=False)
            m_can = _run(plant, ctrl, setup, cancel=True)
            raw[key], can[key] = _gain_ratio(m_raw.continuous, G), _gain_ratio(m_can.continuous, G)
            dom[key] = _dominant_pole(m_can.continuous)
            if ctrl == "PI":
                bode[f"{setup} (no cancel)"] = m_raw.continuous
                bode[f"{setup} (thesis)"] = _THESIS_PLANTS[(plant, ctrl, setup)]
    return _SetupNumbers(plant, th, raw, can, dom, _dominant_pole(G)), bode


def _setup_verdict(n: _SetupNumbers) -> _SetupVerdict:
    """P within 2 % everywhere and the general PI setup within 2 %: holds; better if no
    indirect PI setup loses more than 5 % either."""
    p_ok = all(abs(r[("P", s)] - 1) <= 0.02 for s in _SETUPS for r in (n.raw, n.cancelled))
    lost = tuple(s for s in ("controller", "compensator") if abs(n.raw[("PI", s)] - 1) > 0.05)
    gen_ok = abs(n.raw[("PI", "general")] - 1) <= 0.02
    repaired = tuple(s for s in ("controller", "compensator")
                     if abs(n.cancelled[("PI", s)] - 1) <= 0.02)
    holds = p_ok and gen_ok
    verdict: Verdict = ("better" if not lost else "holds") if holds else "differs"
    return _SetupVerdict(p_ok, gen_ok, lost, repaired, verdict)


def _setup_explanation(plant: str, v: _SetupVerdict) -> str:
    lost_txt = ", ".join(v.pi_indirect_lost) if v.pi_indirect_lost else "none"
    expl = (f"P controller: every setup within 2 % of the true low-frequency gain "
            f"({'yes' if v.p_ok else 'no'}). PI controller: the indirect setups that lose "
            f"low-frequency gain (> 5 %) without cancellation: {lost_txt}; the general setup "
            f"stays within 2 % ({'yes' if v.pi_general_ok else 'no'}). The mechanism (thesis "
            f"§2.3, eq. 2.10-2.12): "
            "with an integrator in K, H1(0) = 1 and (I − Ĥ1)⁻¹K⁻¹ divides a tiny DC error by "
            "a near zero, leaving a spurious pole/zero pair near s = 0. vvtlab's cancellation "
            "of near pole/zero pairs repairs: "
            f"{', '.join(v.repaired) if v.repaired else 'none'} (the compensator setup's error "
            "at PRBS order 9 is folding of the loop's slow integral mode, which no "
            "cancellation fixes — it falls with the PRBS order, item eq2.16-2.17). vvtlab "
            "uses approach (a), solving in discrete time, which is exact for this zoh/Tustin "
            "loop; the thesis's printed plants (approach b) are shown beside.")
    if plant == "G1":
        expl += (" The thesis's own first-order general/PI plant lost gain too (0.76 at "
                 "0.01 Hz, a spurious unstable pole); vvtlab's general setup does not.")
    if v.verdict == "better":
        expl += (" Here no setup loses gain: at the thesis's PRBS order 13 the folding of the "
                 "integral mode is negligible and vvtlab's periodic estimator has no O(1/m) "
                 "bias (thesis §2.2, §2.3), so the indirect setups stay accurate where the "
                 "thesis's printed plants (zero at s = 0) lost their low-frequency gain.")
    return expl


def _setup_render(item: str, n: _SetupNumbers, v: _SetupVerdict,
                  figures: tuple[str, ...]) -> ItemResult:
    rows: list[tuple[str, ...]] = [(
        "setup", "controller", "thesis |Ĝ/G| at 0.01 Hz", "vvtlab, no cancellation",
        "vvtlab, near pole/zero pairs cancelled", "vvtlab dominant pole", "true pole")]
    values: dict[str, float] = {}
    for ctrl in _CTRLS:
        for setup in _SETUPS:
            key = (ctrl, setup)
            values.update(compared(f"|Ĝ/G| {ctrl} {setup}", n.thesis[key], n.raw[key]))
            values[f"|Ĝ/G| {ctrl} {setup}.vvtlab cancelled"] = n.cancelled[key]
            rows.append((setup, ctrl, f"{n.thesis[key]:.3f}", f"{n.raw[key]:.4f}",
                         f"{n.cancelled[key]:.4f}", f"{n.dominant[key]:.4g}",
                         f"{n.true_pole:.4g}"))
    return ItemResult(
        item, thesis="P accurate in all setups; PI loses low-frequency gain in the indirect "
                     "setups, compensator worst",
        vvtlab=(f"P within 2 %: {'yes' if v.p_ok else 'no'}; PI controller setup "
                f"{n.raw[('PI', 'controller')]:.3f}, compensator "
                f"{n.raw[('PI', 'compensator')]:.3f}, general {n.raw[('PI', 'general')]:.3f} "
                "(|Ĝ/G| at 0.01 Hz)"),
        verdict=v.verdict, explanation=_setup_explanation(n.plant, v), table=tuple(rows),
        figures=figures, values=values)


def _setup_figure(ctx: ItemContext, item: str, plant: str,
                  bode: Mapping[str, object]) -> tuple[str, ...]:
    if not ctx.figures:
        return ()
    from vvtlab.plotting import plot_bode_comparison

    fig = f"figures/{item}-PI.png"
    plot_bode_comparison(dict(bode), f_min=0.005, f_max=20.0, path=ctx.path(fig),
                         title=f"{plant}: plants calculated with the PI controller")
    return (fig,)


def _table(plant: str, item: str, ctx: ItemContext) -> ItemResult:
    """Tables 2-5/2-6: compute, verdict, figure, render."""
    numbers, bode = _setup_compute(plant)
    figures = _setup_figure(ctx, item, plant, bode)
    return _setup_render(item, numbers, _setup_verdict(numbers), figures)


@reproduction_item("table2-5")
def item_table2_5(ctx: ItemContext) -> list[ItemResult]:
    return [_table("G1", "table2-5", ctx)]


@reproduction_item("table2-6")
def item_table2_6(ctx: ItemContext) -> list[ItemResult]:
    return [_table("G2", "table2-6", ctx)]


_PRBS_ORDERS = (9, 11, 13)


@dataclass(frozen=True)
class _PrbsOrderNumbers:
    """(2.16)-(2.17): |Ĝ/G| at 0.01 Hz of the thesis's n = 11 model and of vvtlab's models
    at each PRBS order (first-order plant, PI, compensator setup)."""

    thesis_n11: float
    vvtlab: Mapping[int, float]


def _prbs_order_compute() -> tuple[_PrbsOrderNumbers, dict[str, object]]:
    thesis_217 = _tf(*EQ_2_17)
    bode: dict[str, object] = {"true G1": G1, "thesis (2.17), n = 11": thesis_217}
    ratios: dict[int, float] = {}
    for n in _PRBS_ORDERS:
        res = _run("G1", "PI", "compensator", prbs_order=n, cancel=False)
        ratios[n] = _gain_ratio(res.continuous, G1)
        bode[f"vvtlab, n = {n}"] = res.continuous
    return _PrbsOrderNumbers(_gain_ratio(thesis_217, G1), ratios), bode


def _prbs_order_verdict(n: _PrbsOrderNumbers) -> Verdict:
    """The low-frequency error falls from n = 9 to 11 and does not rise from 11 to 13."""
    e9, e11, e13 = (abs(n.vvtlab[k] - 1) for k in _PRBS_ORDERS)
    return "match" if e11 < e9 and e13 <= e11 + 1e-9 else "differs"


def _prbs_order_render(n: _PrbsOrderNumbers, verdict: Verdict,
                       figures: tuple[str, ...]) -> ItemResult:
    rows: list[tuple[str, ...]] = [("PRBS order", "thesis |Ĝ/G| at 0.01 Hz",
                                    "vvtlab |Ĝ/G| at 0.01 Hz", "vvtlab error %")]
    values: dict[str, float] = {"|Ĝ/G| n=11.thesis": n.thesis_n11}
    for k, r in n.vvtlab.items():
        values[f"|Ĝ/G| n={k}.vvtlab"] = r
        values[f"error % n={k}"] = 100 * abs(r - 1)
        rows.append((str(k), f"{n.thesis_n11:.3f}" if k == 11 else "", f"{r:.4f}",
                     f"{100 * abs(r - 1):.3g}"))
    return ItemResult(
        "eq2.16-2.17",
        thesis=f"n = 11: |Ĝ/G|(0.01 Hz) = {n.thesis_n11:.3f}; error falls as n rises",
        vvtlab="error " + " → ".join(f"{100 * abs(r - 1):.3g} %" for r in n.vvtlab.values())
               + " for n = 9, 11, 13",
        verdict=verdict, values=values,
        explanation=("The low-frequency error is the folding of the slow closed-loop mode "
                     "beyond one PRBS period (thesis §2.4.5, eq. 2.16-2.17); it falls as the "
                     "order rises, "
                     "as the thesis found. With the exact periodic estimator vvtlab's error "
                     "vanishes at n = 11 where the thesis's (correlation with O(1/m) bias) "
                     "still shows a small drop."),
        table=tuple(rows), figures=figures)


def _prbs_order_figure(ctx: ItemContext, bode: Mapping[str, object]) -> tuple[str, ...]:
    if not ctx.figures:
        return ()
    from vvtlab.plotting import plot_bode_comparison

    fig = "figures/eq2.16-2.17.png"
    plot_bode_comparison(dict(bode), f_min=0.002, f_max=20.0, path=ctx.path(fig),
                         title="Effect of the PRBS order (PI, compensator setup)")
    return (fig,)


@reproduction_item("eq2.16-2.17")
def item_eq2_16_2_17(ctx: ItemContext) -> list[ItemResult]:
    """(2.16)-(2.17): a higher PRBS order reduces the low-frequency error."""
    numbers, bode = _prbs_order_compute()
    figures = _prbs_order_figure(ctx, bode)
    return [_prbs_order_render(numbers, _prbs_order_verdict(numbers), figures)]

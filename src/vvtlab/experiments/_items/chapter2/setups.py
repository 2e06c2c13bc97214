"""Reproduction items Tables 2-5 and 2-6: P, dynamic and PI controllers in the three setups."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from vvtlab.experiments._checklist import (
    ItemContext,
    ItemResult,
    Verdict,
    compared,
    reproduction_item,
)
from vvtlab.experiments._items.chapter2._common import (
    PLANTS,
    THESIS_PLANTS,
    dominant_pole,
    gain_ratio,
    run_case,
)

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
    G = PLANTS[plant]
    th: dict[tuple[str, str], float] = {}
    raw: dict[tuple[str, str], float] = {}
    can: dict[tuple[str, str], float] = {}
    dom: dict[tuple[str, str], complex] = {}
    bode: dict[str, object] = {f"true {plant}": G}
    for ctrl in _CTRLS:
        for setup in _SETUPS:
            key = (ctrl, setup)
            th[key] = gain_ratio(THESIS_PLANTS[(plant, ctrl, setup)], G)
            m_raw = run_case(plant, ctrl, setup, cancel=False)
            m_can = run_case(plant, ctrl, setup, cancel=True)
            raw[key], can[key] = gain_ratio(m_raw.continuous, G), gain_ratio(m_can.continuous, G)
            dom[key] = dominant_pole(m_can.continuous)
            if ctrl == "PI":
                bode[f"{setup} (no cancel)"] = m_raw.continuous
                bode[f"{setup} (thesis)"] = THESIS_PLANTS[(plant, ctrl, setup)]
    return _SetupNumbers(plant, th, raw, can, dom, dominant_pole(G)), bode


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

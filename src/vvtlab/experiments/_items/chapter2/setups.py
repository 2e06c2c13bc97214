"""Reproduction items Tables 2-5 and 2-6: P, dynamic and PI controllers in the three setups."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import control
import numpy as np

from vvtlab._thesis_data import TABLE_2_5_2_6_CLOSED_LOOP
from vvtlab.experiments._checklist import (
    Claim,
    ClaimKind,
    ItemContext,
    ItemResult,
    compared,
    judge,
    reproduction_item,
)
from vvtlab.experiments._items.chapter2._common import (
    CONTROLLERS,
    PLANTS,
    THESIS_PLANTS,
    dominant_pole,
    gain_ratio,
    run_case,
)
from vvtlab.identification import frequency_response_hz

_SETUPS = ("general", "controller", "compensator")
_CTRLS = ("P", "dynamic", "PI")


#: The thesis's low-frequency range (Figs 2-6 to 2-10 start at 0.001 Hz), Hz.
_F_RANGE = np.logspace(-3, -2, 7)
#: A setup "loses" low-frequency gain when |Ĝ/G| falls more than 5 % below 1 somewhere in
#: that range; it "stays accurate" within 2 % (the accuracy of the P models, thesis's and
#: vvtlab's alike).
_LOST, _ACCURATE = 0.05, 0.02


@dataclass(frozen=True)
class _SetupNumbers:
    """Table 2-5/2-6: |Ĝ/G| at 0.01 Hz by (controller, setup), the thesis's printed plant,
    vvtlab's without and with cancellation of near pole/zero pairs, and dominant poles;
    over the thesis's range 0.001-0.01 Hz the smallest and the largest |Ĝ/G| (thesis's,
    vvtlab's uncancelled) and the rightmost pole (thesis's, vvtlab's uncancelled)."""

    plant: str
    thesis: Mapping[tuple[str, str], float]
    raw: Mapping[tuple[str, str], float]
    cancelled: Mapping[tuple[str, str], float]
    dominant: Mapping[tuple[str, str], complex]
    true_pole: complex
    thesis_range: Mapping[tuple[str, str], tuple[float, float]] = field(default_factory=dict)
    raw_range: Mapping[tuple[str, str], tuple[float, float]] = field(default_factory=dict)
    rightmost: Mapping[tuple[str, str], tuple[float, float]] = field(default_factory=dict)
    #: dynamic controller by setup: (thesis, vvtlab) |Ĝ/G - 1| at 0.001 Hz and the phase
    #: error (°) at the plant's corner frequency (Figs 2-5 / 2-8)
    dynamic_dc: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    dynamic_phase: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    #: the Ĥ columns (controller and compensator setups) by (controller, setup): (thesis,
    #: vvtlab) largest |Ĥ/H_true - 1| over 0.01-1 Hz
    closed_loop: Mapping[tuple[str, str], tuple[float, float]] = field(default_factory=dict)

    def worst(self, key: tuple[str, str], *, thesis: bool = False) -> float:
        """Largest |Ĝ/G - 1| over 0.001-0.01 Hz."""
        lo, hi = (self.thesis_range if thesis else self.raw_range)[key]
        return max(1.0 - lo, hi - 1.0)


def _span(model: object, G: object) -> tuple[float, float]:
    r = [gain_ratio(model, G, f) for f in _F_RANGE]
    return min(r), max(r)


def _rightmost(model: object) -> float:
    return float(np.max(np.real(control.poles(model))))


#: The corner frequency of each plant, rad/s: G1 = 1/(0.3 s + 1), G2 = 1/(s² + s + 1).
_CORNER = {"G1": 1.0 / 0.3, "G2": 1.0}


def _response_error(model: object, G: object, w: float) -> complex:
    return complex(control.evalfr(model, 1j * w)) / complex(control.evalfr(G, 1j * w))


#: The band of the Ĥ comparison, Hz (the thesis's Bode plots of Ĥ's plants start at 0.01
#: Hz; 1 Hz is past every closed loop's bandwidth).
_F_CL = np.logspace(-2, 0, 21)


def _closed_loop_errors(plant: str, ctrl: str, setup: str) -> tuple[float, float]:
    """Largest |Ĥ/H_true - 1| over :data:`_F_CL` of the printed Ĥ and of vvtlab's identified
    closed loop (no cancellation), H_true = GK/(1+GK) (controller setup) or G/(1+GK)
    (compensator setup, an excitation at the plant input)."""
    G = PLANTS[plant]
    K = CONTROLLERS[(plant, ctrl)]
    truth = control.feedback(G * K, 1) if setup == "controller" else control.feedback(G, K)
    num, den = TABLE_2_5_2_6_CLOSED_LOOP[(plant, ctrl, setup)]
    ident = run_case(plant, ctrl, setup, cancel=False).closed_loop
    t = frequency_response_hz(truth, _F_CL)[:, 0, 0]
    out = [float(np.max(np.abs(frequency_response_hz(m, _F_CL)[:, 0, 0] / t - 1)))
           for m in (control.tf(list(num), list(den)), ident)]
    return out[0], out[1]


def _setup_compute(plant: str) -> tuple[_SetupNumbers, dict[str, object]]:
    """Every (controller, setup) identification of ``plant``; the numbers, and the PI
    models for the figure."""
    G = PLANTS[plant]
    th, raw, can, dom = {}, {}, {}, {}
    th_rng, raw_rng, right = {}, {}, {}
    dyn_dc: dict[str, tuple[float, ...]] = {}
    cl_err: dict[tuple[str, str], tuple[float, float]] = {}
    dyn_ph: dict[str, tuple[float, ...]] = {}
    bode: dict[str, object] = {f"true {plant}": G}
    for ctrl in _CTRLS:
        for setup in _SETUPS:
            key = (ctrl, setup)
            printed = THESIS_PLANTS[(plant, ctrl, setup)]
            th[key], th_rng[key] = gain_ratio(printed, G), _span(printed, G)
            m_raw = run_case(plant, ctrl, setup, cancel=False).continuous
            m_can = run_case(plant, ctrl, setup, cancel=True).continuous
            raw[key], can[key] = gain_ratio(m_raw, G), gain_ratio(m_can, G)
            raw_rng[key], dom[key] = _span(m_raw, G), dominant_pole(m_can)
            right[key] = (_rightmost(printed), _rightmost(m_raw))
            if setup != "general":
                cl_err[key] = _closed_loop_errors(plant, ctrl, setup)
            if ctrl == "dynamic":
                w0 = 2 * np.pi * 0.001
                dyn_dc[setup] = tuple(abs(abs(_response_error(m, G, w0)) - 1)
                                      for m in (printed, m_raw))
                dyn_ph[setup] = tuple(abs(float(np.degrees(np.angle(
                    _response_error(m, G, _CORNER[plant]))))) for m in (printed, m_raw))
            if ctrl == "PI":
                bode[f"{setup} (no cancel)"] = m_raw
                bode[f"{setup} (thesis)"] = printed
    return _SetupNumbers(plant, th, raw, can, dom, dominant_pole(G), th_rng, raw_rng,
                         right, {k: (v[0], v[1]) for k, v in dyn_dc.items()},
                         {k: (v[0], v[1]) for k, v in dyn_ph.items()}, cl_err), bode


def _setup_claims(n: _SetupNumbers) -> list[Claim]:
    """The thesis column over the thesis's range 0.001-0.01 Hz, vvtlab uncancelled (the
    thesis's method): P accurate in every setup; PI loses low-frequency gain in every
    indirect setup where the thesis's own plant does, the compensator setup worst, with a
    spurious unstable pole; the general setup stays accurate — ``better`` where the
    thesis's own general plant lost gain and vvtlab's does not."""
    acc = (f"{100 * _ACCURATE:g} %: the accuracy of the P models (thesis's and vvtlab's "
           "alike) over the range")
    out = [Claim(f"P {s}: max |Ĝ/G - 1|, 0.001-0.01 Hz", vvtlab=n.worst(("P", s)),
                 thesis=n.worst(("P", s), thesis=True), rule="at_most", bound=_ACCURATE,
                 reason=acc) for s in _SETUPS]
    for s in ("controller", "compensator"):
        if n.thesis_range[("PI", s)][0] < 1 - _LOST:
            out.append(Claim(f"PI {s}: min |Ĝ/G|, 0.001-0.01 Hz (loses gain)",
                             vvtlab=n.raw_range[("PI", s)][0],
                             thesis=n.thesis_range[("PI", s)][0], rule="at_most",
                             bound=1 - _LOST,
                             reason=f"'loses gain': more than {100 * _LOST:g} % below 1 "
                                    "somewhere in the thesis's range, as the thesis's does"))
    out.append(Claim("PI: compensator's min |Ĝ/G| minus the controller setup's (worst)",
                     vvtlab=n.raw_range[("PI", "compensator")][0]
                     - n.raw_range[("PI", "controller")][0],
                     thesis=n.thesis_range[("PI", "compensator")][0]
                     - n.thesis_range[("PI", "controller")][0], rule="at_most", bound=0.0,
                     reason="'compensator worst': its smallest gain is the lowest"))
    out.append(Claim("PI compensator: rightmost pole, rad/s (spurious unstable pole)",
                     vvtlab=n.rightmost[("PI", "compensator")][1],
                     thesis=n.rightmost[("PI", "compensator")][0], rule="at_least",
                     bound=0.0, reason="the thesis's compensator/PI plant has a pole in the "
                                       "right half plane (eq. 2.10-2.12); so must vvtlab's"))
    out += _dynamic_claims(n)
    out += _closed_loop_claims(n)
    g_th, g_vv = n.worst(("PI", "general"), thesis=True), n.worst(("PI", "general"))
    kind: ClaimKind = "better" if g_th > _LOST else "holds"
    out.append(Claim("PI general: max |Ĝ/G - 1|, 0.001-0.01 Hz (stays accurate)", vvtlab=g_vv,
                     thesis=g_th, rule="at_most", bound=_ACCURATE, kind=kind,
                     reason=acc + ("; better: the thesis's own general plant loses "
                                   f"{100 * g_th:.0f} % there" if kind == "better" else "")))
    return out


def _dynamic_claims(n: _SetupNumbers) -> list[Claim]:
    """§2.4.3 (Fig. 2-5: 'only very small deviation of DC gain') and §2.4.4 (Fig. 2-8: the
    controller and compensator setups 'have slight error in DC gain, and phase shifts near
    corner frequency') with the first-order dynamic controller: vvtlab's errors against the
    thesis's own printed plants' — small, and ``better`` where the thesis's are larger."""
    setups = ("controller", "compensator")
    out = []
    for what, data, bound, unit in (("|Ĝ/G - 1| at 0.001 Hz", n.dynamic_dc, _ACCURATE, ""),
                                    ("phase error at the corner frequency",
                                     n.dynamic_phase, 2.0, ", °")):
        th = max(data[s][0] for s in setups)
        vv = max(data[s][1] for s in setups)
        kind: ClaimKind = "better" if th > bound else "holds"
        out.append(Claim(f"dynamic controller, controller/compensator setups: largest {what}"
                         + unit, vvtlab=vv, thesis=th, rule="at_most", bound=bound, kind=kind,
                         reason=(f"'similar frequency response to the original system' with a "
                                 f"'slight' error: within {bound:g}{unit.strip(', ') or ''} "
                                 "(the P models' accuracy"
                                 + (", item fig2-7-phase" if unit else "") + ")"
                                 + ("; better: the thesis's own printed plants err by "
                                    f"{th:.3g} there" if kind == "better" else ""))))
    return out


def _closed_loop_claims(n: _SetupNumbers) -> list[Claim]:
    """The Ĥ columns (identified closed loops, controller and compensator setups): within
    3 % of the true closed loop over 0.01-1 Hz for every controller but the PI in the
    compensator setup (the low-frequency fold of items eq2.16-2.17), which is judged
    against the thesis's own Ĥ there; ``better`` where the printed Ĥ is further off."""
    if not n.closed_loop:
        return []
    rest = [k for k in n.closed_loop if k != ("PI", "compensator")]
    th = max(n.closed_loop[k][0] for k in rest)
    vv = max(n.closed_loop[k][1] for k in rest)
    kind: ClaimKind = "better" if th > _CL_TOL else "holds"
    out = [Claim("Ĥ columns (controller, compensator setups; P, dynamic, PI but the "
                 "compensator PI): largest |Ĥ/H - 1|, 0.01-1 Hz", vvtlab=vv, thesis=th,
                 rule="at_most", bound=_CL_TOL, kind=kind,
                 reason=f"{100 * _CL_TOL:g} %: the print precision of the Ĥ columns (2-3 "
                        "digits, up to 2 % on a coefficient) and the 1 % error of the P "
                        "models" + (f"; better: the thesis's own Ĥ err by {th:.3g}"
                                    if kind == "better" else ""))]
    pc_th, pc_vv = n.closed_loop[("PI", "compensator")]
    out.append(Claim("Ĥ compensator/PI: largest |Ĥ/H - 1|, 0.01-1 Hz, at most the thesis's",
                     vvtlab=pc_vv, thesis=pc_th, rule="at_most", bound=pc_th,
                     kind="better",
                     reason="the low-frequency fold of the PI's slow mode (items "
                            "eq2.16-2.17) limits both; vvtlab's no worse than the printed Ĥ "
                            "(better where smaller, on the thesis's own metric)"))
    return out


#: Tolerance of the Ĥ columns against the true closed loop (see _closed_loop_claims).
_CL_TOL = 0.03


def _setup_explanation(plant: str, n: _SetupNumbers, claims: Sequence[Claim]) -> str:
    lost = [s for s in ("controller", "compensator") if n.raw_range[("PI", s)][0] < 1 - _LOST]
    rp = n.rightmost[("PI", "compensator")][1]
    expl = ("Judged over the thesis's low-frequency range 0.001-0.01 Hz on vvtlab's plants "
            "without cancellation (the thesis's method). P controller: every setup within 2 % "
            f"({'yes' if claims[0].passes and claims[1].passes and claims[2].passes else 'no'}"
            "). PI controller: the indirect setups that lose low-frequency gain (> 5 %): "
            f"{', '.join(lost) or 'none'}; the compensator setup's model has a pole at "
            f"{rp:+.4f} rad/s. The mechanism (thesis §2.3, eq. 2.10-2.12): with an integrator "
            "in K, H1(0) = 1 and (I − Ĥ1)⁻¹K⁻¹ divides a tiny DC error by a near zero, leaving "
            "a spurious pole/zero pair near s = 0 whose effect shows below 0.01 Hz. vvtlab's "
            "cancellation of near pole/zero pairs (not in the thesis) repairs: "
            + (", ".join(s for s in ("controller", "compensator")
                         if abs(n.cancelled[("PI", s)] - 1) <= _ACCURATE) or "none")
            + " (at 0.01 Hz; the compensator setup's error at low PRBS order is folding of the "
            "loop's slow integral mode, which no cancellation fixes — it falls with the PRBS "
            "order, item eq2.16-2.17). vvtlab uses approach (a), solving in discrete time; the "
            "thesis's printed plants (approach b) are shown beside.")
    if claims[-1].kind == "better":
        expl += (" Better: the thesis's own general/PI plant lost gain too ("
                 f"{n.thesis_range[('PI', 'general')][0]:.2f} at 0.001 Hz, a spurious unstable "
                 "pole); vvtlab's general setup stays within 2 % over the range.")
    return expl


#: What the thesis says of each plant (§2.4.3 first order: every setup loses gain with the
#: PI; §2.4.4 second order: only the general setup stays accurate).
_SETUP_THESIS = {
    "table2-5": "P accurate in all setups; with the PI the plants of all setups lose "
                "low-frequency gain (§2.4.3), compensator worst",
    "table2-6": "P accurate in all setups; with the PI only the general setup is accurate "
                "(§2.4.4), compensator worst",
}


def _setup_render(item: str, n: _SetupNumbers, claims: list[Claim],
                  figures: tuple[str, ...]) -> ItemResult:
    rows: list[tuple[str, ...]] = [(
        "setup", "controller", "thesis |Ĝ/G| at 0.01 Hz", "vvtlab, no cancellation",
        "vvtlab, near pole/zero pairs cancelled", "vvtlab dominant pole", "true pole",
        "min |Ĝ/G| 0.001-0.01 Hz thesis / vvtlab", "rightmost pole thesis / vvtlab")]
    values: dict[str, float] = {}
    for ctrl in _CTRLS:
        for setup in _SETUPS:
            key = (ctrl, setup)
            values.update(compared(f"|Ĝ/G| {ctrl} {setup}", n.thesis[key], n.raw[key]))
            values[f"|Ĝ/G| {ctrl} {setup}.vvtlab cancelled"] = n.cancelled[key]
            values[f"min |Ĝ/G| 0.001-0.01 Hz {ctrl} {setup}.thesis"] = n.thesis_range[key][0]
            values[f"min |Ĝ/G| 0.001-0.01 Hz {ctrl} {setup}.vvtlab"] = n.raw_range[key][0]
            rows.append((setup, ctrl, f"{n.thesis[key]:.3f}", f"{n.raw[key]:.4f}",
                         f"{n.cancelled[key]:.4f}", f"{n.dominant[key]:.4g}",
                         f"{n.true_pole:.4g}",
                         f"{n.thesis_range[key][0]:.3f} / {n.raw_range[key][0]:.3f}",
                         f"{n.rightmost[key][0]:+.4g} / {n.rightmost[key][1]:+.4g}"))
    return ItemResult(
        item, thesis=_SETUP_THESIS[item],
        vvtlab=("PI min |Ĝ/G| over 0.001-0.01 Hz: controller setup "
                f"{n.raw_range[('PI', 'controller')][0]:.3f}, compensator "
                f"{n.raw_range[('PI', 'compensator')][0]:.3f} (pole "
                f"{n.rightmost[('PI', 'compensator')][1]:+.4f} rad/s), general "
                f"{n.raw_range[('PI', 'general')][0]:.3f}; P within 2 %"),
        verdict=judge(claims), claims=tuple(claims),
        explanation=_setup_explanation(n.plant, n, claims), table=tuple(rows),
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
    return _setup_render(item, numbers, _setup_claims(numbers), figures)


@reproduction_item("table2-5")
def item_table2_5(ctx: ItemContext) -> list[ItemResult]:
    return [_table("G1", "table2-5", ctx)]


@reproduction_item("table2-6")
def item_table2_6(ctx: ItemContext) -> list[ItemResult]:
    return [_table("G2", "table2-6", ctx)]

"""Items fig2-7-phase and sec2.4.1-approach-b: the P-controller models' phase beyond the
PRBS band (Fig. 2-7) and approach (b) of §2.4.1 beside approach (a).

Both run the chapter-2 experiments of :mod:`._common` (Table 2-4 settings, noise free,
5 ms, amplitude-1 inverse PRBS) without cancellation of near pole/zero pairs, as the
thesis's printed plants (Tables 2-5/2-6) are uncancelled.
"""

from __future__ import annotations

import functools
import warnings
from collections.abc import Mapping
from dataclasses import dataclass

import control
import numpy as np
from numpy.typing import NDArray

from vvtlab.experiments._checklist import (
    Claim,
    ItemContext,
    ItemResult,
    compared,
    judge,
    reproduction_item,
)
from vvtlab.experiments._items.chapter2._common import (
    F_LOW,
    G2,
    PLANTS,
    THESIS_PLANTS,
    gain_ratio,
    run_case,
)
from vvtlab.identification import Identification, frequency_response_hz

__all__ = [
    "ApproachNumbers",
    "Fig27Numbers",
    "approach_claims",
    "approach_compute",
    "fig2_7_claims",
    "fig2_7_compute",
]

SETUPS = ("general", "controller", "compensator")
CONTROLLERS = ("P", "dynamic", "PI")
#: Fig. 2-7: "almost identical" is judged up to 1 Hz (six times the plant's 0.16 Hz corner,
#: where |G2| is already -31 dB); the phase shift at the PRBS band edge the thesis names.
F_BAND = 1.0
F_EDGE = 20.0
#: A phase error this large is visible on a Bode plot (the onset frequency's threshold).
PHASE_VISIBLE = 10.0
_F_GRID = np.logspace(-2, np.log10(99.0), 400)   # up to just below Nyquist (100 Hz)
_F_APPROACH = np.logspace(-2, 1, 61)             # 0.01-10 Hz, the Bode range of Fig. 2-4..2-9


@functools.cache
def _case(plant: str, ctrl: str, setup: str, approach: str,
          prbs_order: int | None = None) -> Identification:
    """One chapter-2 identification, uncancelled (cached: the two items share them)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return run_case(plant, ctrl, setup, prbs_order=prbs_order, cancel=False,
                        approach=approach)


def _ratio(model: object, true: object, f: NDArray[np.float64]) -> NDArray[np.complex128]:
    g = frequency_response_hz(control.ss(model), f)[:, 0, 0]
    return g / frequency_response_hz(control.ss(true), f)[:, 0, 0]


def _onset(f: NDArray[np.float64], phase_err: NDArray[np.float64]) -> float:
    """First frequency (Hz) where the phase error reaches :data:`PHASE_VISIBLE`, NaN if never."""
    hit = np.nonzero(phase_err >= PHASE_VISIBLE)[0]
    return float(f[hit[0]]) if hit.size else float("nan")


# ----------------------------------------------------------------------- fig2-7-phase

@dataclass(frozen=True)
class Fig27Numbers:
    """Fig. 2-7: second-order plant, P controller, per setup: the largest gain error (%) and
    phase error (°) up to :data:`F_BAND`, the phase error at :data:`F_EDGE`, the onset
    frequency of a visible phase error; for vvtlab's models and the thesis's printed
    plants (Table 2-6); plus vvtlab's controller setup at PRBS order 13 and the
    closed-loop feedthrough M_0 it identified at order 11."""

    gain_err: Mapping[str, float]
    phase_err: Mapping[str, float]
    phase_edge: Mapping[str, float]
    onset: Mapping[str, float]
    thesis_gain_err: Mapping[str, float]
    thesis_phase_err: Mapping[str, float]
    thesis_phase_edge: Mapping[str, float]
    thesis_onset: Mapping[str, float]
    phase_edge_n13: float
    feedthrough_n11: float


def _errors(model: object) -> tuple[float, float, float, float]:
    r = _ratio(model, G2, _F_GRID)
    ph = np.abs(np.degrees(np.angle(r)))
    band = _F_GRID <= F_BAND
    edge = float(np.abs(np.degrees(np.angle(_ratio(model, G2, np.array([F_EDGE]))[0]))))
    return (100 * float(np.max(np.abs(np.abs(r[band]) - 1))), float(np.max(ph[band])), edge,
            _onset(_F_GRID, ph))


def fig2_7_compute() -> Fig27Numbers:
    """The numbers of item fig2-7-phase, from vvtlab's identifications."""
    vv = {s: _errors(_case("G2", "P", s, "b").continuous) for s in SETUPS}
    th = {s: _errors(THESIS_PLANTS[("G2", "P", s)]) for s in SETUPS}
    n13 = _errors(_case("G2", "P", "controller", "b", 13).continuous)[2]
    d0 = float(np.asarray(_case("G2", "P", "controller", "b").markov)[0].item())
    def col(d: Mapping[str, tuple[float, ...]], i: int) -> dict[str, float]:
        return {s: d[s][i] for s in SETUPS}

    return Fig27Numbers(col(vv, 0), col(vv, 1), col(vv, 2), col(vv, 3), col(th, 0),
                        col(th, 1), col(th, 2), col(th, 3), n13, d0)


def fig2_7_claims(n: Fig27Numbers) -> tuple[Claim, ...]:
    """The claims of §2.4.4 on Fig. 2-7, judged from ``n``."""
    indirect = ("controller", "compensator")
    return (
        Claim(f"P models: largest gain error up to {F_BAND:g} Hz, % (worst setup)",
              vvtlab=max(n.gain_err.values()), thesis=max(n.thesis_gain_err.values()),
              rule="at_most", bound=2.0,
              reason="'almost identical frequency response': the 2 % accuracy bound of "
                     "Tables 2-5/2-6 ('P accurate in all setups')"),
        Claim(f"P models: largest phase error up to {F_BAND:g} Hz, ° (worst setup)",
              vvtlab=max(n.phase_err.values()), thesis=max(n.thesis_phase_err.values()),
              rule="at_most", bound=2.0,
              reason="2° is invisible on the thesis's Bode plot (phase spans 0..-180°)"),
        Claim(f"phase shift at the PRBS band edge {F_EDGE:g} Hz, ° (controller, "
              "compensator setups; smaller of the two)",
              vvtlab=min(n.phase_edge[s] for s in indirect),
              thesis=min(n.thesis_phase_edge[s] for s in indirect), rule="at_least",
              bound=PHASE_VISIBLE, reason="a 'certain phase shift' visible on a Bode plot"),
        Claim(f"phase error at {F_EDGE:g} Hz, controller setup, ° (vs the printed plant)",
              vvtlab=n.phase_edge["controller"], thesis=n.thesis_phase_edge["controller"],
              rule="relative", bound=0.10, kind="match",
              reason="the shift comes from the feedthrough printed as -1.7e-5 s² (two "
                     "digits, ±3 %) over |G2| ~ 1/ω²; 10 % allows the printing and the "
                     "estimator's O(1/m) bias the thesis's tool had"),
        Claim(f"general setup: phase error at {F_EDGE:g} Hz, °",
              vvtlab=n.phase_edge["general"], thesis=n.thesis_phase_edge["general"],
              rule="at_most", bound=1.0, kind="better",
              reason="the thesis's general-setup plant carries the same shift; vvtlab's "
                     "two-input least-squares estimate has no folded feedthrough (1° is "
                     "invisible on the plot)"),
    )


def _hz(f: float) -> str:
    return f"{f:.3g}" if np.isfinite(f) else "none below 99 Hz"


def _fig2_7_render(n: Fig27Numbers, claims: tuple[Claim, ...],
                   figures: tuple[str, ...]) -> ItemResult:
    rows: list[tuple[str, ...]] = [(
        "setup", f"gain error ≤ {F_BAND:g} Hz %: thesis / vvtlab",
        f"phase error ≤ {F_BAND:g} Hz °: thesis / vvtlab",
        f"phase error at {F_EDGE:g} Hz °: thesis / vvtlab",
        f"onset of a {PHASE_VISIBLE:g}° error, Hz: thesis / vvtlab")]
    values: dict[str, float] = {}
    for s in SETUPS:
        rows.append((s, f"{n.thesis_gain_err[s]:.2f} / {n.gain_err[s]:.2f}",
                     f"{n.thesis_phase_err[s]:.2f} / {n.phase_err[s]:.2f}",
                     f"{n.thesis_phase_edge[s]:.1f} / {n.phase_edge[s]:.1f}",
                     f"{_hz(n.thesis_onset[s])} / {_hz(n.onset[s])}"))
        values.update(compared(f"gain error % {s}", n.thesis_gain_err[s], n.gain_err[s]))
        values.update(compared(f"phase error deg {s}", n.thesis_phase_err[s], n.phase_err[s]))
        values.update(compared(f"phase error at 20 Hz deg {s}", n.thesis_phase_edge[s],
                               n.phase_edge[s]))
        values.update(compared(f"onset Hz {s}", n.thesis_onset[s], n.onset[s]))
    values["phase error at 20 Hz deg controller, PRBS order 13"] = n.phase_edge_n13
    values["closed-loop M_0 controller, PRBS order 11"] = n.feedthrough_n11
    rows.append(("controller, PRBS order 13", "", "", f" / {n.phase_edge_n13:.2f}", ""))
    expl = (
        "Second-order plant G2 = 1/(s²+s+1), P = 0.2, Table 2-4 settings (PRBS order 11, "
        "q = 60, order 2), approach (b), no cancellation; |Ĝ/G2| and ∠Ĝ/G2 on 0.01-99 Hz. "
        "Up to 1 Hz the three setups are within "
        f"{max(n.gain_err.values()):.2f} % and {max(n.phase_err.values()):.2f}° of G2, as the "
        "thesis's printed plants are. Beyond that the controller and compensator setups "
        f"shift in phase ({n.phase_edge['controller']:.1f}° at 20 Hz, a {PHASE_VISIBLE:g}° "
        f"error from {n.onset['controller']:.2g} Hz) just as the printed plants do "
        f"({n.thesis_phase_edge['controller']:.1f}°, from {n.thesis_onset['controller']:.2g} "
        "Hz). vvtlab finds the cause: one PRBS period (2047 × 5 ms = 10 s) is short for the "
        "loop's 0.5 1/s decay, so the folded impulse-response tail leaves a closed-loop "
        f"feedthrough M_0 = {n.feedthrough_n11:.2e} (truth 0), which becomes the plant's "
        "s² numerator term (the thesis printed −1.7e-5 s²) and dominates |G2| ~ 1/ω² above "
        "~10 Hz. With PRBS order 13 the shift is gone "
        f"({n.phase_edge_n13:.2f}° at 20 Hz): a longer PRBS period, not a faster one as the "
        "thesis suggests, removes it. vvtlab's general setup (two-input least squares) has "
        "no folded feedthrough, where the thesis's general-setup plant shows the same shift.")
    return ItemResult(
        "fig2-7-phase",
        thesis="P models almost identical to G2 in all three setups; a phase shift beyond the "
               f"PRBS band (~20 Hz): {n.thesis_phase_edge['controller']:.1f}° at 20 Hz in the "
               "printed plants",
        vvtlab=f"within {max(n.gain_err.values()):.2f} % / {max(n.phase_err.values()):.2f}° "
               f"up to 1 Hz; at 20 Hz {n.phase_edge['controller']:.1f}° (controller, "
               f"compensator), {n.phase_edge['general']:.2f}° (general)",
        verdict=judge(claims), explanation=expl, table=tuple(rows), figures=figures,
        values=values, claims=claims)


def _fig2_7_figure(ctx: ItemContext) -> tuple[str, ...]:
    if not ctx.figures:
        return ()
    from vvtlab.plotting import plot_bode_comparison

    models: dict[str, object] = {"true G2": G2}
    for s in SETUPS:
        models[f"vvtlab {s}"] = _case("G2", "P", s, "b").continuous
    models["thesis controller (Table 2-6)"] = THESIS_PLANTS[("G2", "P", "controller")]
    fig = "figures/fig2-7-phase.png"
    plot_bode_comparison(models, f_min=0.01, f_max=99.0, path=ctx.path(fig),
                         title="Second-order plant, P controller, all setups (Fig. 2-7)")
    return (fig,)


@reproduction_item("fig2-7-phase")
def item_fig2_7_phase(ctx: ItemContext) -> list[ItemResult]:
    """Fig. 2-7: P-controller models of G2, and their phase beyond the PRBS band."""
    numbers = fig2_7_compute()
    return [_fig2_7_render(numbers, fig2_7_claims(numbers), _fig2_7_figure(ctx))]


# ---------------------------------------------------------------- sec2.4.1-approach-b

Case = tuple[str, str, str]


@dataclass(frozen=True)
class ApproachNumbers:
    """§2.4.1 approaches, per (plant, controller, setup): |Ĝ/G| at 0.01 Hz of approach (a),
    approach (b) and the thesis's printed (approach b) plant, and the largest
    ``|Ĝ_a − Ĝ_b| / |G|`` over 0.01-10 Hz."""

    ratio_a: Mapping[Case, float]
    ratio_b: Mapping[Case, float]
    thesis: Mapping[Case, float]
    max_diff: Mapping[Case, float]


def approach_compute() -> ApproachNumbers:
    """The numbers of item sec2.4.1-approach-b (18 cases, both approaches)."""
    ra: dict[Case, float] = {}
    rb: dict[Case, float] = {}
    th: dict[Case, float] = {}
    dd: dict[Case, float] = {}
    for plant, G in PLANTS.items():
        g_true = frequency_response_hz(control.ss(G), _F_APPROACH)[:, 0, 0]
        for ctrl in CONTROLLERS:
            for setup in SETUPS:
                key = (plant, ctrl, setup)
                a = _case(plant, ctrl, setup, "a").continuous
                b = _case(plant, ctrl, setup, "b").continuous
                ra[key], rb[key] = gain_ratio(a, G), gain_ratio(b, G)
                th[key] = gain_ratio(THESIS_PLANTS[key], G)
                diff = (frequency_response_hz(a, _F_APPROACH) - frequency_response_hz(
                    b, _F_APPROACH))[:, 0, 0]
                dd[key] = float(np.max(np.abs(diff) / np.abs(g_true)))
    return ApproachNumbers(ra, rb, th, dd)


def approach_claims(n: ApproachNumbers) -> tuple[Claim, ...]:
    """§2.4.1 'both approaches provide almost identical models', and the printed (b) plants
    of the P controller against vvtlab's approach (b)."""
    claims = [
        Claim("largest |Ĝa − Ĝb|/|G| over 0.01-10 Hz, %, 18 cases",
              vvtlab=100 * max(n.max_diff.values()), rule="at_most", bound=2.0,
              reason="'almost identical models': the 2 % accuracy bound of Tables 2-5/2-6"),
        Claim(f"largest | |Ĝa/G| − |Ĝb/G| | at {F_LOW:g} Hz, %, 18 cases",
              vvtlab=100 * max(abs(n.ratio_a[k] - n.ratio_b[k]) for k in n.ratio_a),
              rule="at_most", bound=2.0,
              reason="the thesis's metric (low-frequency gain), same 2 % bound"),
    ]
    for plant in PLANTS:
        for setup in SETUPS:
            key = (plant, "P", setup)
            claims.append(Claim(
                f"{plant} P {setup}: |Ĝb/G| at {F_LOW:g} Hz vs the printed plant",
                vvtlab=n.ratio_b[key], thesis=n.thesis[key], rule="within", bound=0.02,
                kind="match",
                reason="both are approach (b) P-controller plants, which the thesis calls "
                       "accurate; 0.02 = the 2 % accuracy bound"))
    return tuple(claims)


def _approach_render(n: ApproachNumbers, claims: tuple[Claim, ...],
                     figures: tuple[str, ...]) -> ItemResult:
    rows: list[tuple[str, ...]] = [(
        "plant", "controller", "setup", f"thesis (b) |Ĝ/G| at {F_LOW:g} Hz",
        "vvtlab (a)", "vvtlab (b)", "max |Ĝa − Ĝb|/|G| 0.01-10 Hz %")]
    values: dict[str, float] = {}
    for key in n.ratio_a:
        plant, ctrl, setup = key
        label = f"{plant} {ctrl} {setup}"
        rows.append((plant, ctrl, setup, f"{n.thesis[key]:.3f}", f"{n.ratio_a[key]:.4f}",
                     f"{n.ratio_b[key]:.4f}", f"{100 * n.max_diff[key]:.3f}"))
        values.update(compared(f"|Ĝ/G| {label}", n.thesis[key], n.ratio_b[key]))
        values[f"|Ĝ/G| {label}.vvtlab approach a"] = n.ratio_a[key]
        values[f"max |Ĝa − Ĝb|/|G| % {label}"] = 100 * n.max_diff[key]
    worst = max(n.max_diff, key=lambda k: n.max_diff[k])
    expl = (
        "§2.4.1: (a) solve for the plant in discrete time, then d2c (zoh); (b) d2c the "
        "identified closed-loop model, then solve for the plant in continuous time with the "
        "continuous controller (the thesis's choice, Tables 2-5/2-6). vvtlab runs both on the "
        "same identified closed-loop models (Table 2-4 settings, no cancellation): they differ "
        f"by at most {100 * n.max_diff[worst]:.2f} % of |G| over 0.01-10 Hz ({' '.join(worst)}"
        "), so the thesis's 'almost identical models' holds. The remaining difference is the "
        "controller's discretization: (a) uses the Tustin controller the loop ran, (b) the "
        "continuous one, which matters most with the PI's integrator. Against the printed "
        "approach-(b) plants, the P-controller rows match within 2 %; the dynamic and PI rows "
        "differ because the printed plants carry the thesis estimator's low-frequency errors "
        "(items table2-5, table2-6, eq2.16-2.17), not because of the approach.")
    return ItemResult(
        "sec2.4.1-approach-b",
        thesis="approaches (a) and (b) give almost identical models; the tables print (b)",
        vvtlab=f"(a) vs (b): at most {100 * max(n.max_diff.values()):.2f} % of |G| apart over "
               "0.01-10 Hz in all 18 cases; P rows of (b) within "
               f"{max(abs(n.ratio_b[k] - n.thesis[k]) for k in n.ratio_b if k[1] == 'P'):.3f}"
               " of the printed plants",
        verdict=judge(claims), explanation=expl, table=tuple(rows), figures=figures,
        values=values, claims=claims)


def _approach_figure(ctx: ItemContext) -> tuple[str, ...]:
    if not ctx.figures:
        return ()
    from vvtlab.plotting import plot_bode_comparison

    key = ("G1", "PI", "controller")
    models: dict[str, object] = {"true G1": PLANTS["G1"],
                                 "vvtlab approach (a)": _case(*key, "a").continuous,
                                 "vvtlab approach (b)": _case(*key, "b").continuous,
                                 "thesis (Table 2-5, b)": THESIS_PLANTS[key]}
    fig = "figures/sec2.4.1-approach-b.png"
    plot_bode_comparison(models, f_min=0.002, f_max=20.0, path=ctx.path(fig),
                         title="Approaches (a) and (b): first-order plant, PI, controller setup")
    return (fig,)


@reproduction_item("sec2.4.1-approach-b")
def item_sec2_4_1_approach_b(ctx: ItemContext) -> list[ItemResult]:
    """§2.4.1: approach (b) beside approach (a), and against the printed plants."""
    numbers = approach_compute()
    return [_approach_render(numbers, approach_claims(numbers), _approach_figure(ctx))]

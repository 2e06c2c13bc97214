"""Item table4-4-eq4.39: closed-loop multi-rate identification on the virtual EVVT bench."""

from __future__ import annotations

import functools
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import control
import numpy as np
from numpy.typing import NDArray

from vvtlab._thesis_data import (
    EQ_4_39,
    TABLE_4_4,
)
from vvtlab.design import (
    HalfSpeedFeedforward,
)
from vvtlab.experiments._checklist import (
    Claim,
    ItemContext,
    ItemResult,
    judge,
    reproduction_item,
)
from vvtlab.experiments._items._shared import s_poles
from vvtlab.experiments._items.chapter4._common import (
    _F,
    DT,
)
from vvtlab.identification import (
    GeneralOptions,
    Identification,
    LoopOptions,
    MarkovOptions,
    frequency_response_hz,
    identify,
)
from vvtlab.io import Record
from vvtlab.plants import EVVTBench
from vvtlab.signals import inverse_prbs
from vvtlab.simulation import simulate

# ------------------------------------------------------------------ bench: Table 4-4

#: (4.39), °/(1000 rpm), thesis text.
G_439 = control.tf(list(EQ_4_39[0]), list(EQ_4_39[1]))
P_ID = 70.0            # identification P gain (§4.6.1), rpm/°
#: Comparison frequencies, Hz; the verdict uses 0.2-2 Hz, the band around the P = 70
#: loop's crossover (70 rpm/° x 0.07 °/(rpm s) = 4.9 rad/s = 0.8 Hz) that a design uses.
_F_ID = np.array([0.1, 0.2, 0.4, 0.8, 1.0, 1.5, 2.0])
_BAND = _F_ID >= 0.2
#: FIR length of the general multi-rate estimator, ticks (1.75 s: the P = 70 closed loop
#: settles in < 1 s); shorter than identify's default 500 to halve its run time.
ARX_ORDER = 350


@dataclass(frozen=True)
class _EVVTBenchID:
    rpm: int
    ident: Identification
    saturated: float
    f: _F
    g_id: NDArray[np.complex128]
    g_true: NDArray[np.complex128]
    g_439: NDArray[np.complex128]
    poles_true: NDArray[np.complex128]


#: Table 4-4 is the thesis's q-Markov COVER of the closed loop as it stands: vvtlab's
#: prediction-error refinement of general-input models (not in the thesis) is left out
#: here; at 1500 rpm it moves the fast closed-loop pole from z = +0.08 to -0.30, which has
#: no real zoh continuous equivalent for the OCC design of (4.43).
_THESIS_COVER = GeneralOptions(refine="none")


@functools.cache
def _bench_identification(rpm: int, seed: int) -> _EVVTBenchID:
    """Closed-loop multi-rate identification on the virtual bench, Table 4-4 settings."""
    _, n, q, order = TABLE_4_4[rpm]
    r = 20.0 + inverse_prbs(n, amplitude=10.0, periods=1)      # 81.91 s, 10° around 20°
    bench = EVVTBench()
    res = simulate(bench, P_ID, r, duration=r.size * DT, rpm=float(rpm),
                   feedforward=HalfSpeedFeedforward(), initial_phase=20.0, rng=seed)
    top = bench.top_speed
    sat = float(np.mean(np.abs(res.command) >= top - 1e-9))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        ident = identify(Record.from_arrays(r, res.event_measured, dt=DT,
                                            output_times=res.event_times),
                         input="u", output="y", q=q, order=order, setup="controller",
                         controller=P_ID, method="general",
                         options=(MarkovOptions(arx_order=ARX_ORDER), _THESIS_COVER,
                                  LoopOptions(loop_method="formula")))  # the thesis's (3.2)
    T = 120.0 / (rpm * 4)
    lin = bench.linear_model(float(rpm))
    # truth for a model that lumps the sampling: the bench's linear model times the mean
    # sample-and-hold delay T/2 of a cam sample every T seconds
    g_true = frequency_response_hz(lin, _F_ID)[:, 0, 0] * np.exp(-1j * np.pi * _F_ID * T)
    return _EVVTBenchID(rpm, ident, sat, _F_ID, frequency_response_hz(ident.model, _F_ID)[:, 0, 0],
                    g_true, frequency_response_hz(G_439, _F_ID)[:, 0, 0] / 1000.0,
                    np.sort_complex(np.asarray(control.ss(lin).poles(), dtype=complex)))


def _poles(model: control.StateSpace) -> NDArray[np.complex128]:
    """Continuous-time images of a discrete model's poles, the negative-real (lumped
    delay) ones left out, in :func:`numpy.sort_complex` order."""
    return s_poles(model, drop_negative_real=True, sort="complex")


def _cplx(z: Sequence[complex] | NDArray[np.complex128]) -> str:
    return ", ".join(f"{p.real:.2f}{p.imag:+.2f}j" if abs(p.imag) > 1e-6 else f"{p.real:.2f}"
                     for p in z)


def _table4_4_explanation(*, gerr: Any, i1: Any, ids: Any, p439: Any, p_ratio: Any, perr: Any,
                          slow: Any) -> str:
    """The explanation of item table4-4-eq4.39, from its numbers."""
    return (
        "Simulated experiment with Table 4-4's settings: P = 70 rpm/°, inverse PRBS order 13 "
        f"(10° around 20°) as the reference, one period ({2 * 8191 * DT:.2f} s; the thesis "
        "prints 81.88 s), feedforward half engine speed "
        "(4.38), cam phase 4×/cycle with 1 °CA resolution, controller setup G = Ĥ1 (1 − Ĥ1)⁻¹ "
        f"K⁻¹. The exact PRBS estimator would need {p_ratio[1500]} (1500 rpm) or "
        f"{p_ratio[1000]} (1000 rpm) periods of m = 8191 after the transient (one per output "
        "period in ticks) so that the slow samples visit every PRBS residue (thesis §3.2); with "
        "the thesis's one "
        "period vvtlab uses its general multi-rate least-squares Markov estimator. Conclusion "
        "(§4.6.1: the closed-loop multi-rate identification gives a 4th-order model of the "
        f"bench): the identified model follows the bench's true dynamics within "
        f"{100 * max(gerr.values()):.1f} % in gain and {max(perr.values()):.1f}° in phase over "
        "0.2–2 Hz, the band around the loop's crossover that a design uses (verdict: ≤ 10 % "
        "and ≤ 15°; truth: the bench's linear model with the mean sample-and-hold delay T/2). "
        "The numbers differ from (4.39) because the bench is a calibrated model: its "
        "phase-rate gain is 1.5× the mid-band gain fitted to (4.39) (vvtlab.plants EVVTBench "
        "KAPPA; the identified |G| is "
        f"{abs(ids[1500].g_id[i1] / ids[1500].g_439[i1]):.2f}× (4.39)'s at 1 Hz) and it has "
        "the integrator the kinematics (4.5) require where (4.39) has the unstable pair "
        f"{_cplx(p439[np.abs(p439) < 1.0][:1])} (and conjugate). "
        f"Slow poles (|s| < 1 rad/s) identified: 1000 rpm {_cplx(slow[1000]) or 'none'}, "
        f"1500 rpm {_cplx(slow[1500]) or 'none'}; at 1500 rpm, where the P = 70 command hits "
        f"the oil-viscosity speed cap {100 * ids[1500].saturated:.0f} % of the time, the "
        "integrator comes out as a slightly unstable real pole, as (4.39)'s low-frequency "
        "poles did, and the model is off at 0.1 Hz (table). Below the crossover the "
        "controller-setup formula divides by 1 − Ĥ1 → 0 (type-1 loop), so small errors of Ĥ1 "
        "become large errors of G there (thesis §2.3, eq. 2.11).")


_GAIN_TOL, _PHASE_TOL = 0.10, 15.0


def _table4_4_claims(gerr: dict[int, float], perr: dict[int, float],
                     phase_439: float, gain_439: float = 1.0) -> list[Claim]:
    """§4.6.1's conclusion — the closed-loop multi-rate identification gives a model of the
    bench — against the bench's known truth over 0.2-2 Hz (evidence); the bench's 1500 rpm
    dynamics are a fit of (4.39) (a calibration, checked apart)."""
    why_g = "10 %: the tolerance of every identification item of chapter 3 (ID_TOL)"
    why_p = ("15°: about the lag of one 20 ms output period (4 samples per cycle, 1500 rpm) "
             "at 2 Hz (14.4°); a larger error is not a sampling effect")
    out = []
    for rpm in sorted(gerr):
        out.append(Claim(f"{rpm} rpm: max ||G_id/G_true| - 1|, 0.2-2 Hz", vvtlab=gerr[rpm],
                         rule="at_most", bound=_GAIN_TOL, reason=why_g))
        out.append(Claim(f"{rpm} rpm: max |phase(G_id/G_true)|, 0.2-2 Hz, deg",
                         vvtlab=perr[rpm], rule="at_most", bound=_PHASE_TOL, reason=why_p))
    out.append(Claim("1500 rpm: bench phase minus (4.39)'s at 1 Hz, deg", vvtlab=phase_439,
                     thesis=0.0, rule="within", bound=_PHASE_TOL, calibrated=True,
                     reason="the bench's 1500 rpm governor is a fit of (4.39) over 0.4-4 Hz "
                            "(vvtlab.plants EVVTBench); its gain is not (KAPPA serves §4.7)"))
    out.append(Claim("1500 rpm: identified |G| / |(4.39)| at 1 Hz", vvtlab=gain_439,
                     thesis=1.0, rule="relative", bound=_GAIN_TOL,
                     reason="(4.39) is the thesis's identified 1500 rpm model: the same "
                            "experiment should give its gain, within " + why_g))
    return out


def _table4_4_figures(ctx: ItemContext, ids: dict[int, _EVVTBenchID]) -> tuple[str, ...]:
    """The identified models beside the bench's truth and (4.39), Bode."""
    figs: tuple[str, ...] = ()
    if ctx.figures:
        from vvtlab.plotting import plot_identified_bode

        name = "figures/table4-4-eq4.39.png"
        f = np.logspace(-1.3, 0.6, 60)
        curves = {}
        for rpm, b in ids.items():
            T = 120.0 / (rpm * 4)
            lin = EVVTBench().linear_model(float(rpm))
            curves[f"{rpm} rpm"] = {
                "identified": frequency_response_hz(b.ident.model, f)[:, 0, 0],
                "bench (true)": (frequency_response_hz(lin, f)[:, 0, 0]
                                 * np.exp(-1j * np.pi * f * T)),
                "(4.39)/1000": frequency_response_hz(G_439, f)[:, 0, 0] / 1000.0}
        plot_identified_bode(f, curves, path=ctx.path(name),
                             title="EVVT bench identification (Table 4-4) vs (4.39)")
        figs = (name,)
    return figs


@reproduction_item("table4-4-eq4.39")
def item_table4_4_eq4_39(ctx: ItemContext) -> Sequence[ItemResult]:
    """Table 4-4 / (4.39): closed-loop multi-rate identification on the EVVT bench."""
    ids = {rpm: _bench_identification(rpm, ctx.seed) for rpm in (1000, 1500)}
    table: list[tuple[str, ...]] = [("quantity", "thesis (Table 4-4, 4.39)", "vvtlab 1000 rpm",
                                     "vvtlab 1500 rpm")]
    table.append(("output sample period", "30 / 20 ms",
                  *[f"{120 / (r * 4) * 1e3:.0f} ms" for r in (1000, 1500)]))
    table.append(("PRBS order, length", "13, 81.88 s",
                  *[f"13, {2 * 8191 * DT:.2f} s" for _ in (1000, 1500)]))
    table.append(("Markov parameters, order", "100, 4",
                  *[f"{b.ident.q}, {b.ident.order}" for b in ids.values()]))
    table.append(("estimator", "multi-rate PRBS (Zhu 2000)",
                  *[f"{b.ident.method} (OKID/FIR least squares)" for b in ids.values()]))
    table.append(("identified poles, rad/s", "(4.39): " + _cplx(np.sort_complex(
        np.asarray(control.ss(G_439).poles(), dtype=complex))),
        *[_cplx(_poles(b.ident.model)) for b in ids.values()]))
    table.append(("bench's true poles, rad/s", "(unknown hardware)",
                  *[_cplx(b.poles_true) for b in ids.values()]))
    ratio = {r: b.g_id / b.g_true for r, b in ids.items()}
    gerr = {r: float(np.max(np.abs(np.abs(x[_BAND]) - 1))) for r, x in ratio.items()}
    perr = {r: float(np.max(np.abs(np.degrees(np.angle(x[_BAND]))))) for r, x in ratio.items()}
    table.append(("max | |G_id/G_true| − 1 |, 0.2–2 Hz", "—",
                  *[f"{100 * gerr[r]:.1f} %" for r in ids]))
    table.append(("max |phase(G_id/G_true)|, 0.2–2 Hz", "—", *[f"{perr[r]:.1f}°" for r in ids]))
    table.append(("G_id/G_true at 0.1 Hz: gain, phase", "—",
                  *[f"{abs(x[0]):.3f}, {np.degrees(np.angle(x[0])):+.1f}°"
                    for x in ratio.values()]))
    i1 = int(np.argmin(np.abs(_F_ID - 1.0)))
    table.append(("|G_id| / |(4.39)| at 1 Hz", "1",
                  *[f"{abs(b.g_id[i1] / b.g_439[i1]):.2f}" for b in ids.values()]))
    table.append(("command at the speed cap", "—", *[f"{100 * b.saturated:.1f} % of the time"
                                                      for b in ids.values()]))
    ph439 = float(np.degrees(np.angle(ids[1500].g_true[i1] / ids[1500].g_439[i1])))
    claims = _table4_4_claims(gerr, perr, ph439,
                              float(abs(ids[1500].g_id[i1] / ids[1500].g_439[i1])))
    slow = {r: [p for p in _poles(b.ident.model) if abs(p) < 1.0] for r, b in ids.items()}
    p_ratio = {r: round(120.0 / (r * 4) / DT) for r in ids}
    p439 = np.sort_complex(np.asarray(control.ss(G_439).poles(), dtype=complex))
    expl = _table4_4_explanation(gerr=gerr, i1=i1, ids=ids, p439=p439, p_ratio=p_ratio, perr=perr,
                                 slow=slow)
    figs = _table4_4_figures(ctx, ids)
    values: dict[str, float] = {}
    for rpm, b in ids.items():
        values.update({f"max gain error % 0.2-2 Hz {rpm} rpm": 100 * gerr[rpm],
                       f"max phase error deg 0.2-2 Hz {rpm} rpm": perr[rpm],
                       f"Markov parameters {rpm} rpm.vvtlab": b.ident.q,
                       f"Markov parameters {rpm} rpm.thesis": TABLE_4_4[rpm][2],
                       f"order {rpm} rpm.vvtlab": b.ident.order,
                       f"order {rpm} rpm.thesis": TABLE_4_4[rpm][3],
                       f"|G_id|/|(4.39)| 1 Hz {rpm} rpm": float(abs(b.g_id[i1] / b.g_439[i1])),
                       f"time at the speed cap % {rpm} rpm": 100 * b.saturated})
    values.update({"max gain error % tolerance": 100 * _GAIN_TOL,
                   "max phase error deg tolerance": _PHASE_TOL,
                   "bench phase minus (4.39) phase at 1 Hz, 1500 rpm, deg": ph439})
    return [ItemResult(
        "table4-4-eq4.39",
        thesis="4th-order model (4.39) from 81.88 s, P = 70, 100 Markov parameters",
        vvtlab=f"4th-order models within {100 * max(gerr.values()):.1f} % / "
               f"{max(perr.values()):.0f}° of the bench over 0.2–2 Hz; |G|/|(4.39)| at 1 Hz "
               f"{abs(ids[1000].g_id[i1] / ids[1000].g_439[i1]):.2f} (1000), "
               f"{abs(ids[1500].g_id[i1] / ids[1500].g_439[i1]):.2f} (1500)",
        verdict=judge(claims), claims=tuple(claims), explanation=expl, table=tuple(table),
        figures=figs, values=values)]



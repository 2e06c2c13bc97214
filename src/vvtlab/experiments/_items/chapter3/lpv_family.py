"""Item eq3.34-lpv: the LPV model (3.34) and Table 3-5 rebuilt from vvtlab's identified
hydraulic-bench family (the Fig. 3-19 family of :mod:`.bench_identification`).

The thesis (§3.7): the identified models' poles are "all very close", so one common
denominator serves every operating point; the DC gain is set by the operating point
(Table 3-5, by speed and pressure) and the zero by the oil pressure (3.34).  vvtlab
rebuilds each piece from its own six identified 2nd-order models (1000/1200/1500 rpm x
45/60 psi) and judges the structure with numbers.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import control
import numpy as np
from numpy.typing import NDArray

from vvtlab._thesis_data import EQ_3_27, TABLE_3_3, TABLE_3_5
from vvtlab.design import lpv_plant
from vvtlab.experiments._checklist import (
    Claim,
    ItemContext,
    ItemResult,
    compared,
    judge,
    reproduction_item,
)
from vvtlab.experiments._items.chapter3._common import _F, _bode_fig, _poles_text
from vvtlab.experiments._items.chapter3.bench_identification import _family
from vvtlab.experiments._tf import tf_coefficients
from vvtlab.identification import d2c, dc_gain, frequency_response_hz

__all__ = ["LpvNumbers", "common_pole_error", "lpv_claims", "lpv_compute"]

Point = tuple[float, float]   # (rpm, psi)
#: The band of the common-pole check: the step tests' (rise 0.2-0.4 s, crossover ≈ 1 Hz).
F_BAND: _F = np.logspace(np.log10(0.05), np.log10(2.0), 40)
#: (3.34)'s common DC gain, °/V: K = DC / LPV_BASE_DC is a Table 3-5 factor.
LPV_BASE_DC = float(np.real(control.dcgain(lpv_plant(1500.0, 45.0)))) / TABLE_3_5[45.0][1500.0]


def common_pole_error(dens: Mapping[Any, NDArray[np.float64]]) -> dict[Any, float]:
    """Largest relative error over :data:`F_BAND` of each model ``N_i / D_i`` when its
    denominator is replaced by the family's mean ``D̄`` with the DC gain kept:
    ``max |D_i(jω) D̄(0) / (D̄(jω) D_i(0)) − 1|`` (the numerator cancels).

    ``dens`` maps a label to continuous denominator coefficients (highest power first).
    """
    mean = np.mean(np.array(list(dens.values())), axis=0)
    s = 2j * np.pi * F_BAND
    out = {}
    for k, d in dens.items():
        ratio = np.polyval(d, s) * np.polyval(mean, 0) / (np.polyval(mean, s) * np.polyval(d, 0))
        out[k] = float(np.max(np.abs(ratio - 1)))
    return out


def _slow_zero(num: NDArray[np.float64]) -> float:
    """|s| of the slowest zero of a continuous numerator, rad/s (inf when it has none)."""
    z = np.roots(np.trim_zeros(num, "f"))
    return float(np.min(np.abs(z))) if z.size else float("inf")


@dataclass(frozen=True)
class LpvNumbers:
    """Per operating point (rpm, psi): vvtlab's identified DC gain (°/V), the bench
    linearization's, the continuous denominator (s² + a1 s + a0), the slowest zero's
    |s| (rad/s) and the common-pole error; the same common-pole error of the thesis's
    printed 2nd-order bench models (Table 3-3 1000/1500 rpm, (3.27)); the zeros of
    (3.34) in s (rad/s) at 45 and 60 psi."""

    dc: Mapping[Point, float]
    dc_linear: Mapping[Point, float]
    den: Mapping[Point, tuple[float, float]]
    slow_zero: Mapping[Point, float]
    common_error: Mapping[Point, float]
    thesis_common_error: float
    thesis_zero: Mapping[float, float]
    poles: Mapping[Point, str]


def lpv_compute(seed: int) -> LpvNumbers:
    """The numbers of item eq3.34-lpv from the (cached) identified family."""
    fam = _family(seed)
    dc, dcl, den, zero, poles = {}, {}, {}, {}, {}
    for key, b in sorted(fam.items()):
        num, d = tf_coefficients(d2c(b.second))
        dc[key] = float(dc_gain(b.second).item())
        dcl[key] = float(np.real(control.dcgain(b.true)))
        den[key] = (float(d[-2] / d[0]), float(d[-1] / d[0]))
        zero[key] = _slow_zero(np.asarray(num, dtype=float))
        poles[key] = _poles_text(np.roots(d))
    err = common_pole_error({k: np.array([1.0, *v]) for k, v in den.items()})
    printed = [TABLE_3_3["1000 rpm 2nd"][1], TABLE_3_3["1500 rpm 2nd"][1], EQ_3_27[1]]
    th_err = max(common_pole_error({i: np.array(d, dtype=float)
                                    for i, d in enumerate(printed)}).values())
    th_zero = {}
    for psi in (45.0, 60.0):
        zz = np.asarray(control.ss(lpv_plant(1500.0, psi)).zeros(), dtype=complex)
        th_zero[psi] = float(np.min(np.abs(np.log(zz) / 0.005)))
    return LpvNumbers(dc, dcl, den, zero, err, th_err, th_zero, poles)


def _spread(x: list[float]) -> float:
    """max/min − 1 of positive numbers."""
    return max(x) / min(x) - 1.0


def lpv_claims(n: LpvNumbers) -> tuple[Claim, ...]:
    """§3.7's structural claims and Table 3-5's gains, judged from ``n``."""
    at = {psi: [k for k in n.dc if k[1] == psi] for psi in (45.0, 60.0)}
    th_speed = {psi: _spread(list(TABLE_3_5[psi].values())) for psi in (45.0, 60.0)}
    z45 = [n.slow_zero[k] for k in at[45.0]]
    sep = min(n.slow_zero[k] for k in at[60.0]) / max(z45)
    claims = [
        Claim("poles all very close: largest error of the common-pole model, 0.05-2 Hz",
              vvtlab=max(n.common_error.values()), thesis=n.thesis_common_error,
              rule="at_most", bound=0.15,
              reason="one denominator for all points is 'very close' if it changes no "
                     "model's response by more than 15 % in the step tests' band (the bench "
                     "validation's 15 % criterion); thesis value: the same metric on its "
                     "printed Table 3-3 / (3.27) models"),
        Claim("zero set by oil pressure: slowest zero |s| 60 psi / 45 psi (smallest ratio)",
              vvtlab=sep, thesis=n.thesis_zero[60.0] / n.thesis_zero[45.0],
              rule="at_least", bound=1.25,
              reason="(3.34)'s zero moves by 52 % between 45 and 60 psi; 25 % separates the "
                     "pressures against the 20 % within-pressure bound below"),
        Claim("zero set by oil pressure: spread of the 45 psi zero over speed",
              vvtlab=_spread(z45), rule="at_most", bound=0.20,
              reason="(3.34) has one zero per pressure; within 20 % one zero places every "
                     "speed's, below the 25 % separation between pressures"),
    ]
    for psi in (45.0, 60.0):
        dcs = [n.dc[k] for k in at[psi]]
        claims.append(Claim(
            f"Table 3-5: gain varies little with speed at {psi:g} psi (max/min − 1)",
            vvtlab=_spread(dcs), thesis=th_speed[psi], rule="at_most", bound=0.10,
            calibrated=True,
            reason="Table 3-5 varies ≤ 6 % over 900-1800 rpm; 10 % allows the "
                   "identification's spread. Calibrated: the bench's small-signal gain "
                   + ("follows Table 3-5's 45 psi row" if psi == 45.0 else
                      "at 60 psi follows Table 3-3 (35.5 vs 45.4 °/V at 1000/1500 rpm), "
                      "which disagrees with Table 3-5")))
    for psi in (45.0, 60.0):
        claims.append(Claim(
            f"Table 3-5 gain K at 1500 rpm, {psi:g} psi (identified DC / {LPV_BASE_DC:.1f})",
            vvtlab=n.dc[(1500.0, psi)] / LPV_BASE_DC, thesis=TABLE_3_5[psi][1500.0],
            rule="relative", bound=0.10, kind="match",
            reason="Table 3-3 and Table 3-5 agree to 3 % at 1500 rpm, 60 psi; 10 % allows "
                   "the identification on a nonlinear bench"))
    ratios = [n.dc[(r, 60.0)] / n.dc[(r, 45.0)] for r in sorted({k[0] for k in n.dc})]
    claims.append(Claim(
        "Table 3-5: gain higher at 60 than at 45 psi (smallest DC ratio over speed)",
        vvtlab=min(ratios), thesis=min(TABLE_3_5[60.0][r] / TABLE_3_5[45.0][r]
                                       for r in TABLE_3_5[45.0]),
        rule="at_least", bound=1.10, calibrated=True,
        reason="Table 3-5's ratio is 1.36-1.37; 10 % is a clear rise. Calibrated: the "
               "bench's 45 and 60 psi gains come from (3.27)/Table 3-5 and Table 3-3"))
    return tuple(claims)


def _lpv_table(n: LpvNumbers) -> tuple[tuple[str, ...], ...]:
    rows: list[tuple[str, ...]] = [(
        "rpm", "psi", "vvtlab DC °/V", "K = DC/44.9", "Table 3-5 K", "bench linearization DC",
        "denominator s² + a1 s + a0", "poles rad/s", "common-pole error", "slowest zero |s|")]
    for (rpm, psi), d in n.dc.items():
        th = TABLE_3_5[psi].get(rpm)
        a1, a0 = n.den[(rpm, psi)]
        rows.append((f"{rpm:g}", f"{psi:g}", f"{d:.1f}", f"{d / LPV_BASE_DC:.2f}",
                     f"{th:.2f}" if th is not None else "", f"{n.dc_linear[(rpm, psi)]:.1f}",
                     f"s² + {a1:.3g} s + {a0:.3g}", n.poles[(rpm, psi)],
                     f"{100 * n.common_error[(rpm, psi)]:.1f} %",
                     f"{n.slow_zero[(rpm, psi)]:.3g}"))
    common = np.log(np.asarray(control.ss(lpv_plant(1500.0, 45.0)).poles(), dtype=complex))
    rows.append(("(3.34)", "45 / 60", "", "", "", "", "common: z² − 1.954698 z + 0.955255",
                 _poles_text(common / 0.005),
                 f"thesis's printed models: {100 * n.thesis_common_error:.0f} %",
                 f"{n.thesis_zero[45.0]:.3g} / {n.thesis_zero[60.0]:.3g}"))
    return tuple(rows)


def _lpv_values(n: LpvNumbers) -> dict[str, float]:
    values: dict[str, float] = {"common-pole error.thesis printed models":
                                n.thesis_common_error}
    for (rpm, psi), d in n.dc.items():
        p = f"{rpm:g} rpm {psi:g} psi"
        th = TABLE_3_5[psi].get(rpm)
        if th is not None:
            values.update(compared(f"K {p}", th, d / LPV_BASE_DC))
        else:
            values[f"K {p}.vvtlab"] = d / LPV_BASE_DC
        values.update({f"DC gain {p}.vvtlab": d, f"DC gain {p}.linearization":
                       n.dc_linear[(rpm, psi)], f"common-pole error {p}":
                       n.common_error[(rpm, psi)], f"slowest zero rad/s {p}":
                       n.slow_zero[(rpm, psi)], f"a1 {p}": n.den[(rpm, psi)][0],
                       f"a0 {p}": n.den[(rpm, psi)][1]})
    values.update({f"zero rad/s {psi:g} psi.thesis (3.34)": z
                   for psi, z in n.thesis_zero.items()})
    return values


def _lpv_explanation(n: LpvNumbers) -> str:
    e45 = max(common_pole_error({k: np.array([1.0, *v]) for k, v in n.den.items()
                                 if k[1] == 45.0}).values())
    z60 = min(v for k, v in n.slow_zero.items() if k[1] == 60.0)
    return (
        "vvtlab's six identified 2nd-order models of the Fig. 3-19 family (item fig3-19; "
        "zoh d2c) are put in the form of (3.34): a common denominator (the mean of the six), "
        "a zero and a gain per point (K = DC / 44.9 °/V, (3.34)'s common DC gain, so K reads "
        "as Table 3-5). The claims: the poles are not all close — the 45 psi models agree "
        f"(common-pole error ≤ {100 * e45:.1f} % with their own mean) but the 60 psi models "
        "have "
        "two real poles whose spread follows Table 3-3 (the bench's 60 psi calibration), and "
        "the thesis's own printed models (Table 3-3, (3.27)) are as far apart "
        f"({100 * n.thesis_common_error:.0f} % on the same metric). The zero does follow the "
        "pressure: the 45 psi models carry a right-half-plane zero near "
        f"{np.mean([v for k, v in n.slow_zero.items() if k[1] == 45.0]):.0f} rad/s (the "
        "bench's 20 ms low-pressure transport delay, calibrated on Table 3-4, not on (3.34)), "
        f"the 60 psi models none below {z60:.0f} rad/s; (3.34)'s zeros are left-half-plane "
        f"({n.thesis_zero[45.0]:.0f} / {n.thesis_zero[60.0]:.0f} rad/s). The gains: higher at "
        "60 psi (calibrated), nearly speed independent at 45 psi (calibrated on Table 3-5), "
        "speed dependent at 60 psi where the bench follows Table 3-3, which contradicts "
        "Table 3-5's 60 psi row; identified K sits below Table 3-5 by the hysteresis/dead-band "
        "loss measured in item table3-2-3-3. Table 3-5's 900 and 1800 rpm columns have no "
        "vvtlab model (a 4-per-cycle output period that is not a whole number of ticks).")


def _lpv_figure(ctx: ItemContext, seed: int) -> tuple[str, ...]:
    if not ctx.figures:
        return ()
    f = np.logspace(-2, np.log10(20.0), 150)
    curves = {f"vvtlab {rpm:g} rpm {psi:g} psi": frequency_response_hz(b.second, f)[:, 0, 0]
              for (rpm, psi), b in sorted(_family(seed).items())}
    for psi in (45.0, 60.0):
        curves[f"thesis (3.34) 1500 rpm {psi:g} psi"] = frequency_response_hz(
            lpv_plant(1500.0, psi), f)[:, 0, 0]
    return _bode_fig(ctx, "eq3.34-lpv.png", f, curves,
                     "LPV (3.34) vs vvtlab's identified family")


@reproduction_item("eq3.34-lpv")
def item_eq3_34_lpv(ctx: ItemContext) -> list[ItemResult]:
    """(3.34) / Table 3-5 rebuilt from vvtlab's identified family."""
    n = lpv_compute(ctx.seed)
    claims = lpv_claims(n)
    k45, k60 = (n.dc[(1500.0, p)] / LPV_BASE_DC for p in (45.0, 60.0))
    return [ItemResult(
        "eq3.34-lpv",
        thesis="poles all very close; gain by operating point (Table 3-5: 1500 rpm K 0.72 / "
               "0.98 at 45 / 60 psi), zero by oil pressure (3.34)",
        vvtlab=f"common-pole error up to {100 * max(n.common_error.values()):.0f} %; 1500 rpm "
               f"K {k45:.2f} / {k60:.2f}; slowest zero 45 psi ≈"
               f"{np.mean([v for k, v in n.slow_zero.items() if k[1] == 45.0]):.0f} rad/s, "
               f"60 psi ≥ {min(v for k, v in n.slow_zero.items() if k[1] == 60.0):.0f} rad/s",
        verdict=judge(claims), explanation=_lpv_explanation(n), table=_lpv_table(n),
        figures=_lpv_figure(ctx, ctx.seed), values=_lpv_values(n), claims=claims)]

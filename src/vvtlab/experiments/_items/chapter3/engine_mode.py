"""Items table3-3-engine-mode and fig3-15: the engine-cycle mode of the identified bench
models (Table 3-3) and the non-minimum-phase zeros of the 1000 rpm fourth-order plant
(Fig. 3-15), on the full-order open-loop plants of the Table 3-2 experiments that item
table3-2-3-3 runs (``bench_identification._table3_2_runs``, cached there).

The engine-cycle frequency of a four-stroke engine is ``rpm / 120`` Hz (8.33 Hz, 120 ms
per cycle at 1000 rpm; 12.5 Hz at 1500 rpm).  A mode's frequency is the natural frequency
``|s| / 2π`` of its s-plane pole (a discrete pole mapped by ``log(z) / dt``; poles near
``z = -1``, the Nyquist modes of the held slow output, have no s-plane image and are left
out).  Zeros are those of the zoh continuous equivalent when it exists.
"""

from __future__ import annotations

import functools
import itertools
import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from vvtlab._thesis_data import TABLE_3_3
from vvtlab.experiments._checklist import Claim, ItemContext, ItemResult, judge, reproduction_item
from vvtlab.experiments._items._shared import s_poles
from vvtlab.experiments._items.chapter3._common import DT, _fig, _poles_text
from vvtlab.experiments._items.chapter3.bench_identification import _table3_2_runs
from vvtlab.identification import Identification, qmarkov_cover, siso_zeros

__all__ = ["EngineModeNumbers", "engine_mode_claims", "engine_mode_numbers",
           "item_fig3_15", "item_table3_3_engine_mode", "nmp_claims"]

_SPEEDS = (1000.0, 1500.0)
_SCAN_ORDERS = range(2, 13)
#: Half a unit of the last printed digit of Table 3-3's 1000 rpm 4th-order numerator
#: (3.6e-4, -5.3, 586, -1.8e4, 2.1e6 as printed).
_NUM_1000_HALF_UNITS = (0.05e-4, 0.05, 0.5, 0.05e4, 0.05e6)
_MODE_TOL = 0.10
_ZERO_TOL = 0.15


def cycle_hz(rpm: float) -> float:
    """The engine-cycle frequency, Hz (two crank revolutions per cycle)."""
    return rpm / 120.0


def _nearest(roots: Sequence[complex] | np.ndarray, f0: float) -> complex | None:
    """The root whose natural frequency is nearest ``f0`` Hz on a log scale (None if none)."""
    r = [complex(x) for x in roots if abs(x) > 0]
    return min(r, key=lambda x: abs(math.log(abs(x) / (2 * math.pi * f0)))) if r else None


def _printed(rpm: float) -> tuple[np.ndarray, np.ndarray]:
    """Poles and zeros of Table 3-3's printed fourth-order model at ``rpm``, rad/s."""
    num, den = TABLE_3_3[f"{rpm:g} rpm 4th"]
    return np.roots(den), np.roots(num)


def _printed_pair_real_range() -> tuple[float, float]:
    """Range of the real part of the 1000 rpm printed model's near-cycle complex zero pair
    over every corner of its printed digits (half a unit either way)."""
    base = np.asarray(TABLE_3_3["1000 rpm 4th"][0], dtype=float)
    h = np.asarray(_NUM_1000_HALF_UNITS)
    f0 = 2 * math.pi * cycle_hz(1000.0)
    re = []
    for signs in itertools.product((-1.0, 1.0), repeat=h.size):
        z = np.roots(base + np.asarray(signs) * h)
        pair = _nearest([x for x in z if x.imag > 0], cycle_hz(1000.0))
        if pair is not None and abs(abs(pair) / f0 - 1) < 1.0:
            re.append(pair.real)
    return (min(re), max(re)) if re else (math.nan, math.nan)


@dataclass(frozen=True)
class EngineModeNumbers:
    """s-plane poles and zeros (rad/s) of vvtlab's full-order open-loop plants by rpm, whether
    the zeros are mapped from the discrete ones (no continuous model), the natural frequency
    (Hz) of the closed-loop COVER fit's mode nearest the cycle frequency at each order of
    :data:`_SCAN_ORDERS`, and the order realized."""

    poles: Mapping[float, tuple[complex, ...]]
    zeros: Mapping[float, tuple[complex, ...]]
    zeros_mapped: Mapping[float, bool]
    scan: Mapping[float, Mapping[int, float]]
    order: Mapping[float, int]

    def mode_hz(self, rpm: float) -> float:
        p = _nearest(self.poles[rpm], cycle_hz(rpm))
        return math.nan if p is None else abs(p) / (2 * math.pi)

    def nmp_pairs(self, rpm: float) -> tuple[complex, ...]:
        """Right-half-plane complex zeros, one of each pair (Im > 0)."""
        return tuple(z for z in self.zeros[rpm] if z.real > 0 and z.imag > 0)


def _zeros(ident: Identification) -> tuple[tuple[complex, ...], bool]:
    if ident.continuous is not None:
        return tuple(complex(z) for z in siso_zeros(ident.continuous)), False
    z = np.asarray(siso_zeros(ident.model), dtype=complex)
    z = z[(np.abs(z) > 0) & (np.abs(np.angle(z)) < 0.9 * np.pi)]
    return tuple(complex(x) for x in np.log(z) / DT), True


def _scan(ident: Identification, rpm: float) -> dict[int, float]:
    """Closed-loop COVER fits of the same Markov parameters at each scanned order: the
    natural frequency of the mode nearest the cycle frequency, Hz."""
    out: dict[int, float] = {}
    for order in _SCAN_ORDERS:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            fit = qmarkov_cover(ident.estimate.markov, ident.q, order, dt=DT)
        p = _nearest(s_poles(fit.model, drop_negative_real=True), cycle_hz(rpm))
        out[order] = math.nan if p is None else abs(p) / (2 * math.pi)
    return out


@functools.cache
def engine_mode_numbers(seed: int) -> EngineModeNumbers:
    """Poles, zeros and the order scan of the Table 3-2 identifications (once per process:
    items table3-3-engine-mode and fig3-15 share them)."""
    runs = dict(zip(_SPEEDS, _table3_2_runs(seed), strict=True))
    zs = {r: _zeros(b.ident) for r, b in runs.items()}
    return EngineModeNumbers(
        poles={r: tuple(complex(p) for p in s_poles(b.ident.model, drop_negative_real=True))
               for r, b in runs.items()},
        zeros={r: z[0] for r, z in zs.items()}, zeros_mapped={r: z[1] for r, z in zs.items()},
        scan={r: _scan(b.ident, r) for r, b in runs.items()},
        order={r: int(b.ident.order) for r, b in runs.items()})


def engine_mode_claims(n: EngineModeNumbers) -> tuple[Claim, ...]:
    """Table 3-3 / §3.6.1: a mode at the engine-cycle frequency at each speed."""
    out = []
    for rpm in _SPEEDS:
        fc = cycle_hz(rpm)
        th = _nearest(_printed(rpm)[0], fc)
        th_ratio = 1.0 if th is None else abs(th) / (2 * math.pi) / fc
        out.append(Claim(
            f"{rpm:g} rpm: the plant's mode nearest the engine-cycle frequency ({fc:.3g} Hz), "
            "f / f_cycle", vvtlab=n.mode_hz(rpm) / fc, thesis=th_ratio,
            rule="within", bound=_MODE_TOL,
            reason="§3.6.1: 'a dynamic mode at about 8 Hz, which corresponds to the engine "
                   "cycle (8.3 Hz)' / 'at around 12.5 Hz, equal to the engine cycle "
                   f"frequency': within {100 * _MODE_TOL:.0f} % of it (Table 3-3's printed "
                   "4th-order modes are within 2 %)"))
    return tuple(out)


def _nmp_deviation(pairs: Sequence[complex], rpm: float) -> float:
    z = _nearest(pairs, cycle_hz(rpm))
    return math.nan if z is None else abs(abs(z) / (2 * math.pi) / cycle_hz(rpm) - 1)


def nmp_claims(n: EngineModeNumbers) -> tuple[Claim, ...]:
    """Fig. 3-15: a non-minimum-phase zero pair near the cycle frequency at 1000 rpm."""
    pz = _printed(1000.0)[1]
    printed_pairs = [z for z in pz if z.imag > 0]
    pairs = n.nmp_pairs(1000.0)
    return (
        Claim("1000 rpm 4th-order plant: right-half-plane complex zero pairs", vvtlab=len(pairs),
              thesis=sum(z.real > 0 for z in printed_pairs), rule="at_least", bound=1,
              reason="§3.6.1 (Fig. 3-15): 'there exists a pair of non-minimal phase zeros' "
                     "(thesis column: Table 3-3's printed model, whose near-cycle pair prints "
                     "in the left half plane)"),
        Claim("1000 rpm: that pair's natural frequency, |f / f_cycle - 1|",
              vvtlab=_nmp_deviation(pairs, 1000.0),
              thesis=_nmp_deviation(printed_pairs, 1000.0), rule="at_most", bound=_ZERO_TOL,
              reason="'at the frequency close to engine cycle frequency': within "
                     f"{100 * _ZERO_TOL:.0f} % (Table 3-3's printed near-cycle zero pair is "
                     "14 % above it, 9.48 vs 8.33 Hz)"),
    )


def _hz(roots: Sequence[complex] | np.ndarray) -> str:
    return ", ".join(f"{abs(x) / (2 * math.pi):.3g}" for x in roots if x.imag >= 0) or "none"


def _scan_text(n: EngineModeNumbers, rpm: float) -> str:
    hits = [f"{k} ({f:.3g} Hz)" for k, f in n.scan[rpm].items()
            if abs(f / cycle_hz(rpm) - 1) <= _MODE_TOL]
    return ", ".join(hits) or f"none up to order {max(_SCAN_ORDERS)}"


def _engine_mode_rows(n: EngineModeNumbers) -> list[tuple[str, ...]]:
    rows: list[tuple[str, ...]] = [(
        "rpm", "engine cycle Hz", "thesis 4th-order poles rad/s (Table 3-3)",
        "thesis mode Hz", "vvtlab plant poles rad/s", "vvtlab mode frequencies Hz",
        "vvtlab nearest / cycle", "closed-loop fits (same data) with a mode within 10 %, "
        "order (Hz)")]
    for rpm in _SPEEDS:
        p_th = _printed(rpm)[0]
        rows.append((f"{rpm:g}", f"{cycle_hz(rpm):.3g}", _poles_text(np.sort_complex(p_th)),
                     _hz(p_th), _poles_text(np.asarray(n.poles[rpm])), _hz(n.poles[rpm]),
                     f"{n.mode_hz(rpm) / cycle_hz(rpm):.2f}", _scan_text(n, rpm)))
    return rows


def _engine_mode_values(n: EngineModeNumbers, claims: Sequence[Claim]) -> dict[str, float]:
    v: dict[str, float] = {}
    for rpm, c in zip(_SPEEDS, claims, strict=True):
        v[f"engine cycle Hz {rpm:g} rpm"] = cycle_hz(rpm)
        v[f"mode nearest the cycle Hz {rpm:g} rpm.vvtlab"] = n.mode_hz(rpm)
        v[f"mode nearest the cycle Hz {rpm:g} rpm.thesis"] = c.thesis * cycle_hz(rpm)
        v[f"order realized {rpm:g} rpm"] = n.order[rpm]
        v.update({f"closed-loop fit order {k}: mode nearest the cycle Hz {rpm:g} rpm": f
                  for k, f in n.scan[rpm].items()})
    return v


def _engine_mode_figure(ctx: ItemContext) -> tuple[str, ...]:
    import control

    runs = dict(zip(_SPEEDS, _table3_2_runs(ctx.seed), strict=True))
    models: dict[str, Any] = {}
    for rpm, b in runs.items():
        num, den = TABLE_3_3[f"{rpm:g} rpm 4th"]
        models[f"vvtlab order {b.ident.order}, {rpm:g} rpm"] = b.ident.model
        models[f"thesis Table 3-3 4th order, {rpm:g} rpm"] = control.tf(list(num), list(den))

    def draw(path: Any) -> None:
        from vvtlab.plotting import plot_bode_comparison

        plot_bode_comparison(models, f_min=0.1, f_max=40.0, path=path,
                             title="Full-order open-loop plants: the engine-cycle mode "
                                   "(8.3 / 12.5 Hz, Table 3-3)")

    return _fig(ctx, "table3-3_engine_mode.png", draw)


@reproduction_item("table3-3-engine-mode")
def item_table3_3_engine_mode(ctx: ItemContext) -> Sequence[ItemResult]:
    """Table 3-3: the engine-cycle mode of the identified 4th-order bench models."""
    n = engine_mode_numbers(ctx.seed)
    claims = engine_mode_claims(n)
    r = {rpm: n.mode_hz(rpm) for rpm in _SPEEDS}
    return [ItemResult(
        "table3-3-engine-mode",
        thesis="the 4th-order fits have a mode at the engine-cycle frequency (" + ", ".join(
            f"{c.thesis * cycle_hz(rpm):.3g} Hz at {rpm:g} rpm" for rpm, c in zip(
                _SPEEDS, claims, strict=True)) + " as printed in Table 3-3; cycle "
               + " / ".join(f"{cycle_hz(rpm):.3g}" for rpm in _SPEEDS) + " Hz), removed by "
               "pole-zero cancellation for the 2nd-order models",
        vvtlab="nearest mode " + ", ".join(
            f"{r[rpm]:.3g} Hz at {rpm:g} rpm ({r[rpm] / cycle_hz(rpm):.2f}× the cycle)"
            for rpm in _SPEEDS)
        + "; closed-loop fits with a mode within 10 %: " + "; ".join(
            f"{rpm:g} rpm {_scan_text(n, rpm)}" for rpm in _SPEEDS),
        verdict=judge(claims), claims=claims, values=_engine_mode_values(n, claims),
        table=tuple(_engine_mode_rows(n)), figures=_engine_mode_figure(ctx),
        explanation=(
            "Full-order open-loop plants of the Table 3-2 experiments (closed-loop order 4, "
            "(3.2), as the thesis). "
            + ("Both have a mode at the engine-cycle frequency." if judge(claims) != "differs"
               else "vvtlab's fourth-order plants have no mode at the engine-cycle frequency: "
               "their two states beyond the slow pair go to sampling modes of the held slow "
               "output (near z = -1 or at the hold's own frequencies), and the virtual "
               "bench's cam torque, an additive disturbance uncorrelated with the PRBS, is "
               "averaged out by the periodic cross-correlation.")
            + " The same Markov parameters fitted at closed-loop orders "
            + f"{min(_SCAN_ORDERS)}-{max(_SCAN_ORDERS)} (COVER, no plant step) give a mode "
              "within 10 % of the cycle at: "
            + "; ".join(f"{rpm:g} rpm {_scan_text(n, rpm)}" for rpm in _SPEEDS)
            + " - weak content near the cycle frequency that a fourth-order fit does not "
              "resolve (not judged: the thesis's claim is about its fourth-order models)."))]


def _fig3_15_figure(ctx: ItemContext, n: EngineModeNumbers) -> tuple[str, ...]:
    p_th, z_th = _printed(1000.0)
    maps: dict[str, tuple[Any, Any]] = {
        f"vvtlab order {n.order[1000.0]}": (n.poles[1000.0], n.zeros[1000.0]),
        "thesis Table 3-3 4th order": (p_th, z_th)}
    wc = 2 * math.pi * cycle_hz(1000.0)

    def draw(path: Any) -> None:
        from vvtlab.plotting import plot_pole_zero_map

        plot_pole_zero_map(maps, circles={"engine cycle 8.33 Hz": wc}, limit=6.5 * wc,
                           path=path, title="1000 rpm 4th-order plant (Fig. 3-15), s-plane")

    return _fig(ctx, "fig3-15_pole_zero.png", draw)


@reproduction_item("fig3-15")
def item_fig3_15(ctx: ItemContext) -> Sequence[ItemResult]:
    """Fig. 3-15: non-minimum-phase zeros near the engine-cycle frequency at 1000 rpm."""
    n = engine_mode_numbers(ctx.seed)
    claims = nmp_claims(n)
    lo, hi = _printed_pair_real_range()
    z_th = _printed(1000.0)[1]
    pairs = n.nmp_pairs(1000.0)
    how = "mapped by log(z)/dt" if n.zeros_mapped[1000.0] else "of the zoh continuous model"
    rows = [("model", "zeros rad/s", "zero frequencies Hz", "right-half-plane pairs Hz"),
            ("thesis Table 3-3, 1000 rpm 4th order", _poles_text(np.sort_complex(z_th)),
             _hz(z_th), _hz([z for z in z_th if z.real > 0 and z.imag > 0])),
            (f"vvtlab order {n.order[1000.0]} ({how})", _poles_text(np.asarray(n.zeros[1000.0])),
             _hz(n.zeros[1000.0]), _hz(pairs))]
    near = _nearest([z for z in z_th if z.imag > 0], cycle_hz(1000.0))
    values = {"printed near-cycle zero pair real part": math.nan if near is None else near.real,
              "printed near-cycle zero pair real part, min over the printed digits": lo,
              "printed near-cycle zero pair real part, max over the printed digits": hi,
              "right-half-plane zero pairs.vvtlab": len(pairs),
              **{f"right-half-plane zero pair {k + 1} Hz.vvtlab": abs(z) / (2 * math.pi)
                 for k, z in enumerate(pairs)}}
    return [ItemResult(
        "fig3-15",
        thesis="1000 rpm 4th-order plant: a pair of non-minimum-phase zeros near the "
               "engine-cycle frequency (8.33 Hz), removed with the mode",
        vvtlab=f"{len(pairs)} right-half-plane zero pair(s)"
               + (f" at {_hz(pairs)} Hz" if pairs else "") + f" (engine cycle "
               f"{cycle_hz(1000.0):.3g} Hz)",
        verdict=judge(claims), claims=claims, values=values, table=tuple(rows),
        figures=_fig3_15_figure(ctx, n),
        explanation=(
            f"Zeros {how} of vvtlab's 1000 rpm plant (closed-loop order 4, Table 3-2 "
            "settings, item table3-2-3-3). "
            + ("Its non-minimum-phase pair is near the engine-cycle frequency."
               if judge(claims) != "differs" else
               "Its right-half-plane zeros, if any, sit with its sampling mode, not near the "
               "engine-cycle frequency, which vvtlab's fits do not resolve (item "
               "table3-3-engine-mode).")
            + " Table 3-3's printed model does not settle the thesis's statement either: its "
              f"complex zero pair near the cycle frequency prints at real part "
              f"{values['printed near-cycle zero pair real part']:.2f} rad/s (left half "
              f"plane), and over the corners of its printed digits the real part spans "
              f"{lo:.2f} to {hi:.2f} rad/s, so the print cannot decide its half plane."))]

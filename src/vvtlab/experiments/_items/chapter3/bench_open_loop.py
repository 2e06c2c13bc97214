"""Items fig3-11 and fig3-12: the bench's open-loop static curve ('almost binary',
Fig. 3-11) and the identification accuracy over the number of Markov parameters
(Fig. 3-12), both claims of §3.5.2 / §3.6.1 that no other item judges (issue 23).

Fig. 3-11: constant open-loop commands 0-5 V in 0.1 V steps, 2 s each, swept up and then
down, on the virtual bench at two operating points; a level "ends at a stop" when the true
phase at its end is within 1 °CA of ±30 °CA.  Fig. 3-12: the Table 3-2 experiment at
1500 rpm (item table3-2-3-3, cached there) identified again at other q; the accuracy is
the largest |G_id / G_true - 1| over 0.05-3 Hz of the 2nd-order model against the bench's
linearization (its truth).
"""

from __future__ import annotations

import functools
import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from vvtlab.experiments._checklist import Claim, ItemContext, ItemResult, judge, reproduction_item
from vvtlab.experiments._items.chapter3._common import DT, _dominant
from vvtlab.experiments._items.chapter3.bench_identification import _table3_2_runs
from vvtlab.identification import LoopOptions, PrbsOptions, frequency_response_hz, identify
from vvtlab.io import Record
from vvtlab.plants import HydraulicBench
from vvtlab.simulation import simulate

__all__ = ["MarkovScan", "StaticCurve", "markov_scan", "static_curve"]

#: Operating points of the static curve (the thesis does not give Fig. 3-11's).
_POINTS = ((900.0, 45.0), (1500.0, 60.0))
_LEVELS = np.round(np.arange(0.0, 5.0 + 1e-9, 0.1), 10)
_HOLD = 2.0
#: Share of the levels that must end at a stop for "almost binary" (the plant test's bound,
#: tests/test_plants_hydraulic.py: more than 0.7).
_BINARY_SHARE = 0.7
#: q values scanned for Fig. 3-12 (Table 3-2 uses 60 at 1500 rpm).
_QS = (20, 40, 60, 90, 120)
_Q_TABLE = 60
_F_ACC = np.logspace(np.log10(0.05), np.log10(3.0), 40)
#: How close the thesis's q must come to the best of the scan: 5 points of relative error.
_Q_SLACK = 0.05


@dataclass(frozen=True)
class StaticCurve:
    """End-of-level true phase (°CA) of the up and down sweeps by operating point."""

    up: Mapping[tuple[float, float], tuple[float, ...]]
    down: Mapping[tuple[float, float], tuple[float, ...]]

    def at_stop_share(self, point: tuple[float, float]) -> float:
        ph = np.asarray(self.up[point] + self.down[point])
        return float(np.mean(np.abs(ph) >= 29.0))

    def hysteresis(self, point: tuple[float, float]) -> float:
        """Smallest (down - up) phase at the same command where both are off the stops
        (NaN if no level is off the stops in both sweeps)."""
        up, down = np.asarray(self.up[point]), np.asarray(self.down[point])
        mid = (np.abs(up) < 29.0) & (np.abs(down) < 29.0)
        return float(np.min(down[mid] - up[mid])) if mid.any() else math.nan


def _sweep(rpm: float, psi: float, levels: np.ndarray, seed: int) -> tuple[float, ...]:
    n = round(_HOLD / DT)
    u = np.repeat(levels, n)
    res = simulate(HydraulicBench(rpm=rpm, oil_psi=psi), None, u, duration=u.size * DT,
                   rpm=rpm, rng=seed, initial_phase=30.0 if levels[0] > 2.5 else -30.0)
    phase = np.asarray(res.phase, dtype=float).reshape(-1)
    return tuple(float(phase[(k + 1) * n - 1]) for k in range(levels.size))


@functools.cache
def static_curve(seed: int) -> StaticCurve:
    """Fig. 3-11's sweeps at :data:`_POINTS` (the down sweep starts at the advance stop)."""
    up = {p: _sweep(*p, _LEVELS, seed) for p in _POINTS}
    down = {p: _sweep(*p, _LEVELS[::-1], seed)[::-1] for p in _POINTS}
    return StaticCurve(up, down)


def static_curve_claims(c: StaticCurve) -> tuple[Claim, ...]:
    out = [Claim(f"Fig. 3-11, {rpm:g} rpm {psi:g} psi: share of the constant inputs ending "
                 "at a stop", vvtlab=c.at_stop_share((rpm, psi)), rule="at_least",
                 bound=_BINARY_SHARE,
                 reason="§3.5.2: 'the cam phase actuator behaves almost like a binary state': "
                        f"more than {_BINARY_SHARE:g} of the 51 levels (both sweeps) end "
                        "within 1 °CA of a stop (the bound of the bench's own plant test)")
           for rpm, psi in _POINTS]
    out += [Claim(f"Fig. 3-11, {rpm:g} rpm {psi:g} psi: hysteresis, down minus up sweep off "
                  "the stops, smallest, °CA", vvtlab=c.hysteresis((rpm, psi)),
                  rule="at_least", bound=1e-9,
                  reason="'due to the actuator hysteresis': at the same command the down "
                         "sweep sits above the up sweep wherever both are off the stops")
            for rpm, psi in _POINTS]
    return tuple(out)


@dataclass(frozen=True)
class MarkovScan:
    """Fig. 3-12: the accuracy (largest |G_id/G_true - 1| over 0.05-3 Hz) by q at 1500 rpm."""

    error: Mapping[int, float]


@functools.cache
def markov_scan(seed: int) -> MarkovScan:
    b = _table3_2_runs(seed)[1]
    g_true = frequency_response_hz(b.true, _F_ACC)[:, 0, 0]
    err = {}
    for q in _QS:
        if q == b.q:
            second = b.second
        else:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                idr = identify(Record.from_arrays(b.r, b.sim.event_measured, dt=DT,
                                                  output_times=b.sim.event_times),
                               input="u", output="y", q=q, order=4, setup="controller",
                               controller=0.1,
                               options=(PrbsOptions(prbs_order=b.prbs_order),
                                        LoopOptions(loop_method="formula")))
            second = _dominant(idr.model, 2)
        g = frequency_response_hz(second, _F_ACC)[:, 0, 0]
        err[q] = float(np.max(np.abs(g / g_true - 1)))
    return MarkovScan(err)


def markov_scan_claims(m: MarkovScan) -> tuple[Claim, ...]:
    best = min(m.error.values())
    return (
        Claim(f"Fig. 3-12 (1500 rpm): error at the thesis's q = {_Q_TABLE} minus the best of "
              f"q = {', '.join(str(q) for q in _QS)}", vvtlab=m.error[_Q_TABLE] - best,
              rule="at_most", bound=_Q_SLACK,
              reason="§3.6.1: 'the number of Markov parameters ... was used to optimize the "
                     "identification accuracy': the thesis's choice within "
                     f"{100 * _Q_SLACK:g} points of the best relative error of the scan"),
    )


@reproduction_item("fig3-11")
def item_fig3_11(ctx: ItemContext) -> Sequence[ItemResult]:
    """Fig. 3-11: the open-loop static curve of the virtual bench."""
    c = static_curve(ctx.seed)
    claims = static_curve_claims(c)
    rows: list[tuple[str, ...]] = [("command V", *(f"{rpm:g} rpm {psi:g} psi up / down °CA"
                                                   for rpm, psi in _POINTS))]
    for k, lv in enumerate(_LEVELS):
        rows.append((f"{lv:.1f}", *(f"{c.up[p][k]:.1f} / {c.down[p][k]:.1f}" for p in _POINTS)))
    values = {f"{p[0]:g} rpm {p[1]:g} psi: {w}": x for p in _POINTS
              for w, x in (("share at a stop", c.at_stop_share(p)),
                           ("hysteresis °CA", c.hysteresis(p)))}
    shares = ", ".join(f"{c.at_stop_share(p):.2f} at {p[0]:g} rpm {p[1]:g} psi"
                       for p in _POINTS)
    return [ItemResult(
        "fig3-11", thesis="open loop: the phaser behaves almost like a binary state (hysteresis, "
                          "cam load, oil pressure variations), hard to hold off the stops",
        vvtlab=f"share of constant inputs ending at a stop {shares}",
        verdict=judge(claims), claims=claims, values=values, table=tuple(rows),
        explanation=(
            "Constant open-loop commands 0-5 V in 0.1 V steps (2 % duty), 2 s each, swept up "
            "from the retard stop and down from the advance stop, true phase at the end of "
            f"each level; shares {shares}. The virtual bench's finite small-signal gain "
            "(31-45 °/V, Table 3-3 / (3.27), calibrated) forces a transition band of "
            "1.3-1.9 V where a constant command holds the phase off the stops; the "
            "hysteresis (solenoid play ±0.05 V) is a calibration target (Fig. 3-11)."))]


@reproduction_item("fig3-12")
def item_fig3_12(ctx: ItemContext) -> Sequence[ItemResult]:
    """Fig. 3-12: identification accuracy over the number of Markov parameters."""
    m = markov_scan(ctx.seed)
    claims = markov_scan_claims(m)
    best_q = min(m.error, key=lambda q: m.error[q])
    return [ItemResult(
        "fig3-12", thesis=f"q chosen to optimize the identification accuracy (Table 3-2: q = "
                          f"{_Q_TABLE} at 1500 rpm)",
        vvtlab="largest |G_id/G_true - 1| over 0.05-3 Hz by q: " + ", ".join(
            f"{q}: {e:.3f}" for q, e in m.error.items()) + f" (best q = {best_q})",
        verdict=judge(claims), claims=claims,
        values={f"error q = {q}": e for q, e in m.error.items()},
        table=(("q", "largest |G_id/G_true - 1|, 0.05-3 Hz"),
               *((str(q), f"{e:.4f}") for q, e in m.error.items())),
        explanation=(
            "The Table 3-2 experiment at 1500 rpm (PRBS order 13, P = 0.1 V/°, 60 psi) "
            "identified at each q of the scan (closed-loop order 4, the 2nd-order plant "
            "kept as item table3-2-3-3 does), scored against the bench's linearization. The "
            "thesis's Fig. 3-12 plots its own accuracy measure, which it does not define; "
            "vvtlab's is the relative frequency-response error over the band the "
            "validation of §3.6.2 uses. Shown, not judged: vvtlab's accuracy hardly depends "
            f"on q here (spread {max(m.error.values()) - min(m.error.values()):.4f} over the "
            "scan; the exact periodic multi-rate estimate recovers every Markov parameter "
            "from whole PRBS periods), so the thesis's choice of q matters less to vvtlab "
            "than to its tool."))]

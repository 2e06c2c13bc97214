"""Item fig3-30: validation of the dyno's nominal model (§3.8.3, Fig. 3-30).

The thesis: with P = 0.1 V/°, a 20° cam-phase step on the dyno and the nominal model
(3.35) simulated give normalized step responses that are "very similar"; the normalized
model's DC gain is smaller than the real system's.  vvtlab runs the same step on the
virtual dyno (both phasers, 1200 and 1500 rpm, motoring, the identification's 4 cam
samples per cycle, a constant bias at the null duty of the initial phase, as the P-only
identification loop has) and simulates its own nominal model (the coefficient mean of
its identified dyno models, as (3.35) is of the thesis's) in continuous time, as the
thesis did in MATLAB; the printed (3.35) is simulated beside it.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass

import control
import numpy as np

from vvtlab._thesis_data import EQ_3_35
from vvtlab.experiments._checklist import (
    Claim,
    ItemContext,
    ItemResult,
    judge,
    reproduction_item,
)
from vvtlab.experiments._items._shared import or_nan
from vvtlab.experiments._items.chapter3._common import _F, DT, _fig
from vvtlab.experiments._items.chapter3.dyno import _dyno_nominal
from vvtlab.metrics import step_metrics
from vvtlab.plants import EngineDyno
from vvtlab.signals import steps, time_grid
from vvtlab.simulation import simulate

__all__ = ["DynoValidation", "StepShape", "fig3_30_claims", "fig3_30_compute"]

KP = 0.1                  # V/°, §3.8.3
LOW, HIGH = -30.0, -10.0  # a 20° step inside the dyno's -40..0 °CA range
T_STEP = 0.5              # s
DURATION = 4.0            # s
PHASERS = ("intake", "exhaust")
SPEEDS = (1200.0, 1500.0)


@dataclass(frozen=True)
class StepShape:
    """One normalized P-loop step (response / 20°): where it ended, its peak overshoot
    beyond that end (fraction of it) and its 10-90 % rise time (s)."""

    final: float
    overshoot: float
    rise: float


@dataclass(frozen=True)
class DynoValidation:
    """Fig. 3-30: the normalized responses (time from the step), their shapes, and the
    largest normalized difference of each dyno response from each model's."""

    t: _F
    dyno: Mapping[str, _F]
    model: Mapping[str, _F]
    dyno_shape: Mapping[str, StepShape]
    model_shape: Mapping[str, StepShape]
    max_diff: Mapping[tuple[str, str], float]   # (dyno case, model) -> max |Δ|
    spread: float                               # largest max |Δ| between two dyno responses


def _shape(t: _F, y: _F) -> StepShape:
    """Shape of a normalized step response ``y`` (0 before the step at ``t = T_STEP``)."""
    ref = steps(t, [LOW, HIGH], [T_STEP])
    rep = step_metrics(t, LOW + 20.0 * y, ref, final="response", final_window=0.5)
    s = rep.steps[0]
    final = (s.final - LOW) / 20.0
    return StepShape(final, float(np.max(y) - final) / final, or_nan(s.rise_time))


def _nominal(seed: int) -> control.TransferFunction:
    """vvtlab's nominal dyno model: coefficient mean of its identified models (zoh d2c),
    the one item eq3.35 reports."""
    num, den = _dyno_nominal(seed)
    return control.tf(list(num), list(den))


def _model_step(g: control.TransferFunction, t: _F) -> _F:
    loop = control.feedback(KP * g, 1)
    y = np.zeros_like(t)
    after = t >= T_STEP
    y[after] = np.squeeze(control.step_response(loop, t[after] - T_STEP).outputs)
    return y


@functools.cache
def fig3_30_compute(seed: int) -> DynoValidation:
    """The numbers of item fig3-30 (dyno runs and model simulations from scratch)."""
    t = time_grid(DURATION, DT)
    ref = steps(t, [LOW, HIGH], [T_STEP])
    dyno: dict[str, _F] = {}
    for rpm in SPEEDS:
        plant = EngineDyno(rpm=rpm, combusting=False)
        res = simulate(plant, np.diag([KP, KP]), np.column_stack([ref, ref]),
                       duration=DURATION, rpm=rpm, events_per_cycle=4,
                       bias=plant.null_duty((LOW, LOW)), rng=seed,
                       initial_phase=np.array([LOW, LOW]))
        for j, ph in enumerate(PHASERS):
            dyno[f"{ph} {rpm:g} rpm"] = (np.asarray(res.phase[: t.size, j]) - LOW) / 20.0
    models = {"vvtlab nominal": _model_step(_nominal(seed), t),
              "thesis (3.35)": _model_step(control.tf(list(EQ_3_35[0]), list(EQ_3_35[1])), t)}
    diff = {(d, m): float(np.max(np.abs(yd - ym)))
            for d, yd in dyno.items() for m, ym in models.items()}
    keys = list(dyno)
    spread = max(float(np.max(np.abs(dyno[a] - dyno[b])))
                 for i, a in enumerate(keys) for b in keys[i + 1:])
    return DynoValidation(t, dyno, models, {k: _shape(t, y) for k, y in dyno.items()},
                          {k: _shape(t, y) for k, y in models.items()}, diff, spread)


def fig3_30_claims(n: DynoValidation) -> tuple[Claim, ...]:
    """Fig. 3-30's 'very similar transient response' and 'DC gain of the normalized model
    smaller', judged on vvtlab's nominal model against the four dyno responses."""
    m = n.model_shape["vvtlab nominal"]
    rise = max(abs(m.rise / d.rise - 1) for d in n.dyno_shape.values())
    over = max(abs(m.overshoot - d.overshoot) for d in n.dyno_shape.values())
    finals = [d.final for d in n.dyno_shape.values()]
    return (
        Claim("largest normalized difference, vvtlab nominal vs the dyno, relative to the "
              "largest difference between two dyno responses",
              vvtlab=max(v for (d, mm), v in n.max_diff.items() if mm == "vvtlab nominal")
              / n.spread, rule="at_most", bound=1.0,
              reason="one nominal model for two phasers at two speeds is 'very similar' if it "
                     "is no farther from each response than the responses are from each "
                     "other (pointwise differences are dominated by timing at the steep rise "
                     "and by the cyclic cam oscillation)"),
        Claim("10-90 % rise time, |model / dyno − 1| (worst response)", vvtlab=rise,
              rule="at_most", bound=0.30,
              reason="a 30 % rise difference is what a plot of normalized steps shows as "
                     "'similar'; the dyno's 4-per-cycle sampling alone moves rise by ~15 ms"),
        Claim("peak overshoot beyond the final value, |model − dyno| (fraction of the final)",
              vvtlab=over, rule="at_most", bound=0.15,
              reason="the same 15 % criterion, on the overshoot that dominates Fig. 3-30"),
        Claim("normalized model ends below the dyno (mean dyno final − model final)",
              vvtlab=float(np.mean(finals)) - m.final, rule="at_least", bound=0.0,
              reason="the thesis states only the sign ('the DC gain of the normalized model "
                     "is smaller than the real system')"),
        Claim("the printed (3.35) vs the dyno: largest normalized difference relative to the "
              "dyno responses' own",
              vvtlab=max(v for (d, mm), v in n.max_diff.items() if mm == "thesis (3.35)")
              / n.spread, rule="at_most", bound=1.0, calibrated=True,
              reason="calibrated: the virtual dyno's small-signal models are Table 3-9's, "
                     "whose mean is (3.35)"),
    )


def _fig3_30_table(n: DynoValidation) -> tuple[tuple[str, ...], ...]:
    rows: list[tuple[str, ...]] = [(
        "response", "normalized final", "peak overshoot (fraction of final)", "rise 10-90 % s",
        "max |Δ| vs vvtlab nominal", "max |Δ| vs (3.35)")]
    for k, s in n.dyno_shape.items():
        rows.append((f"dyno {k}", f"{s.final:.3f}", f"{s.overshoot:.3f}", f"{s.rise:.3f}",
                     f"{n.max_diff[(k, 'vvtlab nominal')]:.3f}",
                     f"{n.max_diff[(k, 'thesis (3.35)')]:.3f}"))
    for k, s in n.model_shape.items():
        rows.append((k, f"{s.final:.3f}", f"{s.overshoot:.3f}", f"{s.rise:.3f}", "", ""))
    return tuple(rows)


def _fig3_30_values(n: DynoValidation) -> dict[str, float]:
    values: dict[str, float] = {}
    for group, shapes in (("dyno", n.dyno_shape), ("model", n.model_shape)):
        for k, s in shapes.items():
            values.update({f"final {group} {k}": s.final, f"overshoot {group} {k}": s.overshoot,
                           f"rise s {group} {k}": s.rise})
    values.update({f"max |Δ| {d} vs {m}": v for (d, m), v in n.max_diff.items()})
    values["max |Δ| between two dyno responses"] = n.spread
    return values


@reproduction_item("fig3-30")
def item_fig3_30(ctx: ItemContext) -> list[ItemResult]:
    """Fig. 3-30: P = 0.1 V/° 20° steps, virtual dyno vs the nominal model."""
    n = fig3_30_compute(ctx.seed)
    claims = fig3_30_claims(n)
    m = n.model_shape["vvtlab nominal"]
    worst = max(v for (d, mm), v in n.max_diff.items() if mm == "vvtlab nominal")
    curves = {f"dyno {k}": y for k, y in n.dyno.items()} | dict(n.model)

    def draw(path: object) -> None:
        from vvtlab.plotting import plot_step_curves

        plot_step_curves(n.t, curves, path=path,  # type: ignore[arg-type]
                         reference=(steps(n.t, [LOW, HIGH], [T_STEP]) - LOW) / 20.0,
                         title="P = 0.1 V/°, 20° step: virtual dyno vs nominal model "
                               "(Fig. 3-30)", ylabel="normalized cam phase")

    over = [s.overshoot for s in n.dyno_shape.values()]
    expl = (
        "P = 0.1 V/°, a 20° step from −30 to −10 °CA (the dyno's −40..0 range), motoring, "
        "both phasers at 1200 and 1500 rpm (Table 3-9's points), cam phase 4×/cycle as in "
        "the identification, constant bias at the null duty of −30 °CA; true phase / 20°. "
        "vvtlab's nominal model (mean of its four identified models, item eq3.35) and the "
        "printed (3.35) closed with P = 0.1 in continuous time. Metrics: largest normalized "
        "difference over the 3.5 s after the step, 10-90 % rise to the own final value, peak "
        f"overshoot beyond it. vvtlab's nominal model: final {m.final:.3f}, overshoot "
        f"{m.overshoot:.2f}, rise {m.rise:.3f} s; largest difference from a dyno response "
        f"{worst:.3f}, against {n.spread:.3f} between two of the dyno's own responses "
        "(intake and exhaust differ: Table 3-9); an absolute 15 % pointwise bound would fail "
        "on the dyno's own responses, as timing at the steep rise and the cyclic cam "
        "oscillation dominate it. The P loop overshoots strongly in the model and on the "
        f"dyno ({100 * m.overshoot:.0f} % and {100 * min(over):.0f}-{100 * max(over):.0f} % "
        "of the final value). The thesis attributes "
        "the lower model DC to the PRBS length; on the virtual dyno the identified DC is "
        "lower by the spool hysteresis/dead-band loss (item table3-2-3-3). Every claim here "
        "is a calibration target (issue 23, vvtlab.plants CALIBRATION_TARGETS "
        "'dyno-push-on-cap'): the dyno's push-on cap (0.22 V) was tuned until they passed "
        "(margins 0.958 of 1.0 and 0.140 of 0.15), so the item is no evidence.")
    return [ItemResult(
        "fig3-30",
        thesis="normalized P = 0.1 steps of the dyno and the nominal model (3.35) very "
               "similar; the model's DC gain smaller",
        vvtlab=f"largest normalized difference {worst:.3f} (dyno responses among themselves "
               f"{n.spread:.3f}); final model {m.final:.3f} vs dyno "
               f"{min(s.final for s in n.dyno_shape.values()):.3f}.."
               f"{max(s.final for s in n.dyno_shape.values()):.3f}",
        verdict=judge(claims), explanation=expl, table=_fig3_30_table(n),
        figures=_fig(ctx, "fig3-30.png", draw), values=_fig3_30_values(n), claims=claims)]

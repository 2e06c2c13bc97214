"""Item eq3.26: HIL multi-rate identification at 1000/1500/2000 rpm (Fig. 3-3/3-4)."""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any

import control
import numpy as np

from vvtlab._thesis_data import (
    EQ_3_26,
)
from vvtlab.experiments._checklist import (
    Claim,
    ItemContext,
    ItemResult,
    compared,
    judge,
    reproduction_item,
)
from vvtlab.experiments._items.chapter3._common import (
    DT,
    _bode_fig,
    _pct,
)
from vvtlab.identification import (
    dc_gain,
    fit_percent,
    frequency_response,
    identify,
)
from vvtlab.plants import HILPlant, hil_reference_model
from vvtlab.signals import inverse_prbs
from vvtlab.simulation import simulate

# ----------------------------------------------------------------------------- (3.26) HIL

def _hil_claims(rpm: int, dc: float, dc_th: float, delay_ms: np.ndarray,
                max_delay_ms: float) -> list[Claim]:
    """(3.26) at one speed: the DC error against the truth 1.0 (the thesis's own is 11-28 %:
    SPEC §8 says vvtlab should do better), and the lumped phase lag a delay in
    [0, cam period + one tick] (Fig. 3-4)."""
    return [
        Claim(f"{rpm} rpm: |DC gain - 1| (truth 1.0)", vvtlab=abs(dc - 1.0),
              thesis=abs(dc_th - 1.0), rule="at_most", bound=0.05, kind="better",
              reason="5 %: under half the thesis's smallest DC error (10.7 % at 2000 rpm), "
                     "on the thesis's own metric at each of its speeds"),
        Claim(f"{rpm} rpm: smallest extra delay over 0.5-2 Hz, ms",
              vvtlab=float(np.min(delay_ms)), rule="at_least", bound=0.0,
              reason="the lag beyond (3.25) is the sampling-and-hold delay (Fig. 3-4): "
                     "not negative"),
        Claim(f"{rpm} rpm: largest extra delay over 0.5-2 Hz, ms",
              vvtlab=float(np.max(delay_ms)), rule="at_most", bound=max_delay_ms,
              reason="the sampling-and-hold delay is at most one cam period plus one 5 ms "
                     "tick"),
    ]


@reproduction_item("eq3.26")
def item_eq3_26(ctx: ItemContext) -> Sequence[ItemResult]:
    n, amp, q, order, kp = 11, 5.0, 60, 4, 0.5
    r = inverse_prbs(n, amplitude=amp, periods=4)
    g_true = control.ss(hil_reference_model())
    f_check = np.array([0.5, 1.0, 2.0])
    f_plot = np.logspace(-2, np.log10(40.0), 200)
    rows: list[tuple[str, ...]] = [("rpm", "thesis DC (3.26)", "vvtlab DC", "vvtlab DC error",
                                    "thesis |G/G0| @1 Hz", "vvtlab |G/G0| @1 Hz",
                                    "vvtlab extra delay @0.5/1/2 Hz, ms", "cam period, ms",
                                    "fit % of the PRBS response (Fig. 3-5)")]
    claims: list[Claim] = []
    curves: dict[str, Any] = {"true (3.25)": frequency_response(g_true, f_plot)[:, 0, 0]}
    dcs: list[float] = []
    values: dict[str, float] = {}
    for rpm in (1000, 1500, 2000):
        res = simulate(HILPlant(), kp, r, duration=r.size * DT, rpm=float(rpm),
                       events_per_cycle=4, quantization=0.0, rng=ctx.seed,
                       event_offset=10.0)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            idr = identify(r, res.event_measured, output_times=res.event_times, dt=DT,
                           markov=q, order=order, setup="controller", controller=kp,
                           prbs_order=n, loop_method="formula")  # the thesis's (3.2)
        dc = float(dc_gain(idr.model).item())
        dcs.append(dc)
        num, den = EQ_3_26[rpm]
        g_th = control.tf(list(num), list(den))
        dc_th = float(np.real(control.dcgain(g_th)))
        h_id = frequency_response(idr.model, f_check)[:, 0, 0]
        h_0 = frequency_response(g_true, f_check)[:, 0, 0]
        h_th = frequency_response(g_th, f_check)[:, 0, 0]
        lag = -(np.unwrap(np.angle(h_id)) - np.unwrap(np.angle(h_0)))
        delay_ms = 1e3 * lag / (2 * np.pi * f_check)
        cam = 120.0 / (rpm * 4)
        # Fig. 3-5: the identified closed-loop model H (fast rate, sampling delay lumped in)
        # driven by the PRBS, read at the tick at which each cam sample is seen, vs the
        # recorded samples, over the last (undiscarded) PRBS period
        assert idr.closed_loop is not None
        y_fast = np.asarray(control.forced_response(idr.closed_loop, U=r).outputs).ravel()
        tick = np.ceil(res.event_times / DT - 1e-9).astype(int)
        last = (tick >= r.size - 2 * (2**n - 1)) & (tick < r.size)
        fit = float(fit_percent(res.event_measured[last], y_fast[tick[last]])[0])
        values.update(compared(f"DC gain {rpm} rpm", dc_th, dc))
        values[f"DC gain {rpm} rpm.true"] = 1.0
        values.update(compared(f"|G/G0| 1 Hz {rpm} rpm", float(abs(h_th[1] / h_0[1])),
                               float(abs(h_id[1] / h_0[1]))))
        values.update({f"extra delay ms {f:g} Hz {rpm} rpm": float(dm)
                       for f, dm in zip(f_check, delay_ms, strict=True)})
        values[f"cam period ms {rpm} rpm"] = 1e3 * cam
        values[f"fit % {rpm} rpm"] = fit
        rows.append((str(rpm), f"{dc_th:.3f}", f"{dc:.3f}", _pct(dc, 1.0),
                     f"{abs(h_th[1] / h_0[1]):.3f}", f"{abs(h_id[1] / h_0[1]):.3f}",
                     " / ".join(f"{d:.1f}" for d in delay_ms), f"{1e3 * cam:.1f}",
                     f"{fit:.1f}"))
        claims += _hil_claims(rpm, dc, dc_th, delay_ms, 1e3 * (cam + DT))
        curves[f"vvtlab {rpm} rpm"] = frequency_response(idr.model, f_plot)[:, 0, 0]
        curves[f"thesis (3.26) {rpm} rpm"] = frequency_response(g_th, f_plot)[:, 0, 0]


    figs = _bode_fig(ctx, "eq3.26_hil_bode.png", f_plot, curves,
                     "HIL (3.25): identified open-loop plants (Fig. 3-3/3-4)")
    verdict = judge(claims)
    ok = verdict != "differs"
    return [ItemResult(
        "eq3.26",
        thesis="(3.26) DC gains 0.725 / 0.804 / 0.893 at 1000/1500/2000 rpm (truth 1.0)",
        vvtlab="DC gains " + " / ".join(f"{d:.3f}" for d in dcs)
               + f"; order {order}, q = {q}, PRBS n = {n}",
        verdict=verdict, claims=tuple(claims), values=values,
        explanation=(
            "Closed-loop multi-rate identification of the HIL model (3.25) with P = 0.5, "
            "cam phase at 4 crank events per cycle (20/15/10 ms output period, 5 ms input), "
            "controller setup (3.2). The thesis's own models (3.26) lose 11-28 % of the DC "
            "gain (its DC gains are computed from the printed coefficients); vvtlab's exact "
            "periodic PRBS estimator has no such bias and recovers DC within 5 % of 1.0 at "
            "every speed. The phase lag beyond (3.25) is a delay between 0 and one cam "
            "period plus one tick, the sampling-and-hold delay lumped into the model "
            "(Fig. 3-4)." if ok else
            "vvtlab's identified DC gain is not within 5 % of 1.0 (or not closer than the "
            "thesis's) at every speed, or the lumped delay is outside [0, cam period + 5 ms]; "
            "see the table."),
        table=tuple(rows), figures=figs)]



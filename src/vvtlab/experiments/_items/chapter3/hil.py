"""Item eq3.26: HIL multi-rate identification at 1000/1500/2000 rpm (Fig. 3-3/3-4)."""

from __future__ import annotations

import functools
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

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
    LoopOptions,
    PrbsOptions,
    dc_gain,
    fit_percent,
    frequency_response_hz,
    identify,
)
from vvtlab.io import Record
from vvtlab.plants import HILPlant, hil_reference_model
from vvtlab.signals import inverse_prbs
from vvtlab.simulation import simulate

# ----------------------------------------------------------------------------- (3.26) HIL

_PRBS_ORDER, _AMPLITUDE, _MARKOV, _ORDER, _KP = 11, 5.0, 60, 4, 0.5
_SPEEDS = (1000, 1500, 2000)
_F_CHECK = np.array([0.5, 1.0, 2.0])
_F_PLOT = np.logspace(-2, np.log10(40.0), 200)


@dataclass(frozen=True)
class _HilSpeed:
    """One speed of (3.26): vvtlab's and the thesis's DC gain, |G/G0| at 1 Hz, the extra
    delay at 0.5/1/2 Hz (ms), the cam period (ms), the Fig. 3-5 fit (%), and the
    frequency responses for the figure."""

    rpm: int
    dc: float
    dc_thesis: float
    ratio_1hz: float
    ratio_1hz_thesis: float
    delay_ms: tuple[float, float, float]
    cam_ms: float
    fit: float
    curve: np.ndarray
    curve_thesis: np.ndarray


@dataclass(frozen=True)
class _HilNumbers:
    speeds: tuple[_HilSpeed, ...]
    curve_true: np.ndarray


def _hil_speed(rpm: int, seed: int, r: np.ndarray, g_true: control.StateSpace) -> _HilSpeed:
    """The closed-loop multi-rate experiment and identification at one speed."""
    res = simulate(HILPlant(), _KP, r, duration=r.size * DT, rpm=float(rpm),
                   events_per_cycle=4, quantization=0.0, rng=seed, event_offset=10.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        idr = identify(Record.from_arrays(r, res.event_measured, dt=DT,
                                          output_times=res.event_times),
                       input="u", output="y", q=_MARKOV, order=_ORDER, setup="controller",
                       controller=_KP,
                       options=(PrbsOptions(prbs_order=_PRBS_ORDER),
                                LoopOptions(loop_method="formula")))  # the thesis's (3.2)
    num, den = EQ_3_26[rpm]
    g_th = control.tf(list(num), list(den))
    h_id, h_0, h_th = (frequency_response_hz(g, _F_CHECK)[:, 0, 0]
                       for g in (idr.model, g_true, g_th))
    lag = -(np.unwrap(np.angle(h_id)) - np.unwrap(np.angle(h_0)))
    delay = 1e3 * lag / (2 * np.pi * _F_CHECK)
    # Fig. 3-5: the identified closed-loop model H (fast rate, sampling delay lumped in)
    # driven by the PRBS, read at the tick at which each cam sample is seen, vs the
    # recorded samples, over the last (undiscarded) PRBS period
    assert idr.closed_loop is not None
    y_fast = np.asarray(control.forced_response(idr.closed_loop, U=r).outputs).ravel()
    tick = np.ceil(res.event_times / DT - 1e-9).astype(int)
    last = (tick >= r.size - 2 * (2**_PRBS_ORDER - 1)) & (tick < r.size)
    fit = float(fit_percent(res.event_measured[last], y_fast[tick[last]])[0])
    return _HilSpeed(rpm, float(dc_gain(idr.model).item()),
                     float(np.real(control.dcgain(g_th))), float(abs(h_id[1] / h_0[1])),
                     float(abs(h_th[1] / h_0[1])), (float(delay[0]), float(delay[1]),
                                                    float(delay[2])),
                     1e3 * 120.0 / (rpm * 4), fit,
                     frequency_response_hz(idr.model, _F_PLOT)[:, 0, 0],
                     frequency_response_hz(g_th, _F_PLOT)[:, 0, 0])


@functools.cache
def _hil_compute(seed: int) -> _HilNumbers:
    """(3.26) at 1000/1500/2000 rpm: P = 0.5, order-11 PRBS, 4 crank events per cycle."""
    r = inverse_prbs(_PRBS_ORDER, amplitude=_AMPLITUDE, periods=4)
    g_true = control.ss(hil_reference_model())
    return _HilNumbers(tuple(_hil_speed(rpm, seed, r, g_true) for rpm in _SPEEDS),
                       frequency_response_hz(g_true, _F_PLOT)[:, 0, 0])


def _hil_claims(n: _HilNumbers) -> list[Claim]:
    """(3.26) at each speed: the DC error against the truth 1.0 (the thesis's own is
    11-28 %: SPEC §8 says vvtlab should do better), and the lumped phase lag a delay in
    [0, cam period + one tick] (Fig. 3-4)."""
    out = []
    for sp in n.speeds:
        out += [
            Claim(f"{sp.rpm} rpm: |DC gain - 1| (truth 1.0)", vvtlab=abs(sp.dc - 1.0),
                  thesis=abs(sp.dc_thesis - 1.0), rule="at_most", bound=0.05, kind="better",
                  reason="5 %: under half the thesis's smallest DC error (10.7 % at 2000 "
                         "rpm), on the thesis's own metric at each of its speeds"),
            Claim(f"{sp.rpm} rpm: smallest extra delay over 0.5-2 Hz, ms",
                  vvtlab=min(sp.delay_ms), rule="at_least", bound=0.0,
                  reason="the lag beyond (3.25) is the sampling-and-hold delay (Fig. 3-4): "
                         "not negative"),
            Claim(f"{sp.rpm} rpm: largest extra delay over 0.5-2 Hz, ms",
                  vvtlab=max(sp.delay_ms), rule="at_most", bound=sp.cam_ms + 1e3 * DT,
                  reason="the sampling-and-hold delay is at most one cam period plus one "
                         "5 ms tick"),
        ]
    lo, hi = n.speeds[0], n.speeds[-1]
    out.append(Claim(f"mean extra delay over 0.5-2 Hz, {lo.rpm} rpm minus {hi.rpm} rpm, ms",
                     vvtlab=float(np.mean(lo.delay_ms) - np.mean(hi.delay_ms)),
                     rule="at_least", bound=0.0,
                     reason="Fig. 3-4: the identified models' delay rises with the cam period "
                            f"({lo.cam_ms:.0f} ms at {lo.rpm} rpm, {hi.cam_ms:.0f} ms at "
                            f"{hi.rpm} rpm): the slower speed's delay is not the smaller"))
    return out


def _hil_values(n: _HilNumbers) -> dict[str, float]:
    values: dict[str, float] = {}
    for sp in n.speeds:
        values.update(compared(f"DC gain {sp.rpm} rpm", sp.dc_thesis, sp.dc))
        values[f"DC gain {sp.rpm} rpm.true"] = 1.0
        values.update(compared(f"|G/G0| 1 Hz {sp.rpm} rpm", sp.ratio_1hz_thesis, sp.ratio_1hz))
        values.update({f"extra delay ms {f:g} Hz {sp.rpm} rpm": d
                       for f, d in zip(_F_CHECK, sp.delay_ms, strict=True)})
        values[f"cam period ms {sp.rpm} rpm"] = sp.cam_ms
        values[f"fit % {sp.rpm} rpm"] = sp.fit
    return values


_HIL_EXPLANATION = (
    "Closed-loop multi-rate identification of the HIL model (3.25) with P = 0.5, cam phase "
    "at 4 crank events per cycle (20/15/10 ms output period, 5 ms input), controller setup "
    "(3.2). The thesis's own models (3.26) lose 11-28 % of the DC gain (its DC gains are "
    "computed from the printed coefficients); vvtlab's exact periodic PRBS estimator has no "
    "such bias and recovers DC within 5 % of 1.0 at every speed. The phase lag beyond (3.25) "
    "is a delay between 0 and one cam period plus one tick, the sampling-and-hold delay "
    "lumped into the model (Fig. 3-4).")


def _hil_render(n: _HilNumbers, claims: list[Claim], figures: tuple[str, ...]) -> ItemResult:
    rows: list[tuple[str, ...]] = [("rpm", "thesis DC (3.26)", "vvtlab DC", "vvtlab DC error",
                                    "thesis |G/G0| @1 Hz", "vvtlab |G/G0| @1 Hz",
                                    "vvtlab extra delay @0.5/1/2 Hz, ms", "cam period, ms",
                                    "fit % of the PRBS response (Fig. 3-5)")]
    rows += [(str(sp.rpm), f"{sp.dc_thesis:.3f}", f"{sp.dc:.3f}", _pct(sp.dc, 1.0),
              f"{sp.ratio_1hz_thesis:.3f}", f"{sp.ratio_1hz:.3f}",
              " / ".join(f"{d:.1f}" for d in sp.delay_ms), f"{sp.cam_ms:.1f}", f"{sp.fit:.1f}")
             for sp in n.speeds]
    verdict = judge(claims)
    failed = "; ".join(c.name for c in claims if not c.passes)
    return ItemResult(
        "eq3.26",
        thesis="(3.26) DC gains 0.725 / 0.804 / 0.893 at 1000/1500/2000 rpm (truth 1.0)",
        vvtlab="DC gains " + " / ".join(f"{sp.dc:.3f}" for sp in n.speeds)
               + f"; order {_ORDER}, q = {_MARKOV}, PRBS n = {_PRBS_ORDER}",
        verdict=verdict, claims=tuple(claims), values=_hil_values(n),
        explanation=_HIL_EXPLANATION if verdict != "differs" else
        _HIL_EXPLANATION.split(" The thesis's own")[0] + f" Claims that fail: {failed}."
        + (" Fig. 3-4's models lag more at the longer cam period; vvtlab's extra delay "
           "falls with it instead (" + " / ".join(f"{np.mean(sp.delay_ms):.1f}"
                                                   for sp in n.speeds)
           + " ms mean over 0.5-2 Hz at " + " / ".join(str(sp.rpm) for sp in n.speeds)
           + " rpm): its multi-rate estimate models the 5 ms map at the event times, so "
           "the hold delay the thesis's models lumped is largely absent (unsure: why the "
           "residual grows with speed is open); the DC gains stay better than the "
           "thesis's at every speed." if any("extra delay" in c.name and "minus" in c.name
                                              and not c.passes for c in claims) else ""),
        table=tuple(rows), figures=figures)


def _hil_figures(ctx: ItemContext, n: _HilNumbers) -> tuple[str, ...]:
    curves: dict[str, np.ndarray] = {"true (3.25)": n.curve_true}
    for sp in n.speeds:
        curves[f"vvtlab {sp.rpm} rpm"] = sp.curve
        curves[f"thesis (3.26) {sp.rpm} rpm"] = sp.curve_thesis
    return _bode_fig(ctx, "eq3.26_hil_bode.png", _F_PLOT, curves,
                     "HIL (3.25): identified open-loop plants (Fig. 3-3/3-4)")


@reproduction_item("eq3.26")
def item_eq3_26(ctx: ItemContext) -> Sequence[ItemResult]:
    """(3.26): HIL multi-rate identification (compute, claims, figure, render)."""
    numbers = _hil_compute(ctx.seed)
    return [_hil_render(numbers, _hil_claims(numbers), _hil_figures(ctx, numbers))]

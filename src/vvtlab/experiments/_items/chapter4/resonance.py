"""Item fig4-13: the EVVT bench's closed-loop overshoot near 1 Hz at 1000 rpm, the
4th-order nominal model that misses it and the 7th-order identification that
reproduces it (§4.6.3, Fig. 4-13).

"Measured": the P = 80 sinusoid tests of item table4-5 on the virtual bench (the same
cached runs).  Models: the q-Markov COVER of the Table 4-4 closed-loop data at
1000 rpm (the cached experiment of item table4-4-eq4.39) realized at order 4 and 7
and turned into plants with (3.2), as the thesis's tool does (no refinement); vvtlab's
nominal 4th-order model (the 1500 rpm identification its OCC design uses) and the
printed (4.39); each closed with P = 80 at 5 ms.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass

import control
import numpy as np

from vvtlab._thesis_data import TABLE_4_5
from vvtlab.experiments._checklist import (
    Claim,
    ItemContext,
    ItemResult,
    compared,
    judge,
    reproduction_item,
)
from vvtlab.experiments._items.chapter4._common import _F, DT
from vvtlab.experiments._items.chapter4.bench_identification import (
    G_439,
    P_ID,
    _bench_identification,
)
from vvtlab.experiments._items.chapter4.bench_tests import _sine_test
from vvtlab.identification import frequency_response_hz, open_loop, qmarkov_cover
from vvtlab.plants import EVVTBench

__all__ = ["ResonanceNumbers", "cover_plant", "fig4_13_claims", "fig4_13_compute"]

P_TEST = 80.0                                # (4.40), rpm/°
FREQS: tuple[float, ...] = tuple(sorted(TABLE_4_5[1000]))   # Table 4-5's, Hz
PEAK_BAND = (0.8, 1.5)                       # "close to 1 Hz" (Table 4-5's peak rows)
MODELS = ("4th order 1000 rpm", "7th order 1000 rpm", "nominal 4th order (1500 rpm)",
          "thesis (4.39)")


@functools.cache
def cover_plant(rpm: int, order: int, seed: int) -> control.StateSpace:
    """The plant (°/rpm, 5 ms) from the COVER of order ``order`` of the Table 4-4
    closed-loop Markov parameters at ``rpm`` and the controller-setup formula (3.2)."""
    ident = _bench_identification(rpm, seed).ident
    cov = qmarkov_cover(ident.estimate.markov, ident.q, order, dt=DT)
    return open_loop(cov.model, "controller", P_ID).model


def closed_loop_gain(plant: control.StateSpace | control.TransferFunction,
                     f: tuple[float, ...]) -> tuple[_F, _F]:
    """Gain and phase lag (°, positive = lag) of ``plant`` closed with P = 80."""
    h = frequency_response_hz(control.feedback(P_TEST * plant, 1), list(f))[:, 0, 0]
    return np.abs(h), -np.degrees(np.unwrap(np.angle(h)))


@dataclass(frozen=True)
class ResonanceNumbers:
    """Closed-loop gains (and lags, °) at Table 4-5's frequencies at 1000 rpm: the
    virtual bench's sinusoid tests and each model of :data:`MODELS` closed with P = 80."""

    f: tuple[float, ...]
    measured: _F
    measured_lag: _F
    model: Mapping[str, _F]
    model_lag: Mapping[str, _F]

    def peak(self, gains: _F) -> float:
        """Largest gain in :data:`PEAK_BAND`."""
        f = np.asarray(self.f)
        return float(np.max(gains[(f >= PEAK_BAND[0]) & (f <= PEAK_BAND[1])]))

    def error(self, name: str) -> float:
        """Largest |model gain − measured gain| over the frequencies."""
        return float(np.max(np.abs(self.model[name] - self.measured)))


def fig4_13_compute(seed: int) -> ResonanceNumbers:
    """The numbers of item fig4-13 (cached experiments of table4-4-eq4.39 / table4-5)."""
    tests = [_sine_test("P", 1000, f, seed) for f in FREQS]
    plants = {MODELS[0]: cover_plant(1000, 4, seed), MODELS[1]: cover_plant(1000, 7, seed),
              MODELS[2]: cover_plant(1500, 4, seed),
              MODELS[3]: control.ss(G_439) * (1.0 / 1000.0)}  # °/(1000 rpm) -> °/rpm
    resp = {k: closed_loop_gain(p, FREQS) for k, p in plants.items()}
    return ResonanceNumbers(FREQS, np.array([g for g, _ in tests]),
                            np.array([lag for _, lag in tests]),
                            {k: v[0] for k, v in resp.items()},
                            {k: v[1] for k, v in resp.items()})


def fig4_13_claims(n: ResonanceNumbers) -> tuple[Claim, ...]:
    """§4.6.3 on Fig. 4-13, judged from ``n``."""
    peak_th = max(TABLE_4_5[1000][f][0] for f in FREQS if PEAK_BAND[0] <= f <= PEAK_BAND[1])
    m = n.peak(n.measured)
    return (
        Claim("the bench's closed loop (P = 80) overshoots near 1 Hz at 1000 rpm: peak gain",
              vvtlab=m, thesis=peak_th, rule="at_least", bound=1.1, calibrated=True,
              reason="calibrated: the virtual bench's 1000 rpm governor was set so that "
                     "this peak appears (docs/plants.md); 1.1 is a clear overshoot"),
        Claim("the printed 4th-order (4.39) does not show it: peak gain with P = 80",
              vvtlab=n.peak(n.model[MODELS[3]]), rule="at_most", bound=1.05,
              reason="'does not show similar behavior at 1 Hz': no gain above 1 + 5 % in "
                     "0.8-1.5 Hz"),
        Claim("vvtlab's nominal 4th-order model (1500 rpm) does not show it: peak gain",
              vvtlab=n.peak(n.model[MODELS[2]]), rule="at_most", bound=1.05,
              reason="the same criterion on vvtlab's design model"),
        Claim("the 7th-order 1000 rpm model reproduces the overshoot: |peak − bench peak|",
              vvtlab=abs(n.peak(n.model[MODELS[1]]) - m), rule="at_most", bound=0.10,
              reason="'able to be duplicated': within 0.1 of the measured peak, a third of "
                     "the overshoot"),
        Claim("the 7th order captures it better than the 4th at 1000 rpm: reduction of the "
              "largest gain error",
              vvtlab=n.error(MODELS[0]) - n.error(MODELS[1]), rule="at_least", bound=0.05,
              reason="the thesis needed the 7th order because its 4th-order (4.39) misses "
                     "the 1 Hz gain by more than 0.5; 0.05 is a visible improvement on "
                     "Fig. 4-13's gain plot"),
    )


def _fig4_13_table(n: ResonanceNumbers) -> tuple[tuple[str, ...], ...]:
    rows: list[tuple[str, ...]] = [("Hz", "thesis measured gain (Table 4-5, P)",
                                    "vvtlab bench gain", *[f"{k} gain" for k in MODELS],
                                    "vvtlab bench lag °", "7th order lag °")]
    for i, f in enumerate(n.f):
        rows.append((f"{f:g}", f"{TABLE_4_5[1000][f][0]:g}", f"{n.measured[i]:.3f}",
                     *[f"{n.model[k][i]:.3f}" for k in MODELS], f"{n.measured_lag[i]:.0f}",
                     f"{n.model_lag[MODELS[1]][i]:.0f}"))
    rows.append(("largest |gain − bench|", "", "", *[f"{n.error(k):.3f}" for k in MODELS],
                 "", ""))
    return tuple(rows)


def _fig4_13_values(n: ResonanceNumbers) -> dict[str, float]:
    values: dict[str, float] = {}
    for i, f in enumerate(n.f):
        values.update(compared(f"closed-loop gain {f:g} Hz", TABLE_4_5[1000][f][0],
                               float(n.measured[i])))
        values[f"closed-loop lag deg {f:g} Hz.vvtlab"] = float(n.measured_lag[i])
        for k in MODELS:
            values[f"closed-loop gain {f:g} Hz.{k}"] = float(n.model[k][i])
    for k in MODELS:
        values[f"peak gain 0.8-1.5 Hz.{k}"] = n.peak(n.model[k])
        values[f"largest gain error.{k}"] = n.error(k)
    values["peak gain 0.8-1.5 Hz.vvtlab"] = n.peak(n.measured)
    return values


def _fig4_13_figure(ctx: ItemContext, n: ResonanceNumbers) -> tuple[str, ...]:
    if not ctx.figures:
        return ()
    from vvtlab.plotting import plot_frequency_table

    got = {("virtual bench", 1000): list(zip(n.measured, n.measured_lag, strict=True))}
    for k in MODELS:
        got[(k, 1000)] = list(zip(n.model[k], n.model_lag[k], strict=True))
    thesis = {("virtual bench", 1000): [(TABLE_4_5[1000][f][0], TABLE_4_5[1000][f][2])
                                        for f in n.f]}
    name = "figures/fig4-13.png"
    (ctx.out_dir / "figures").mkdir(parents=True, exist_ok=True)
    plot_frequency_table(list(n.f), got, thesis, path=ctx.path(name),
                         title="Closed loop P = 80 at 1000 rpm: bench vs models (Fig. 4-13)")
    return (name,)


@reproduction_item("fig4-13")
def item_fig4_13(ctx: ItemContext) -> list[ItemResult]:
    """Fig. 4-13: the 1 Hz overshoot at 1000 rpm and the 7th-order identification."""
    n = fig4_13_compute(ctx.seed)
    claims = fig4_13_claims(n)
    p4, p7 = (n.peak(n.model[k]) for k in MODELS[:2])
    wn, zeta = EVVTBench().governor_at(1000.0)
    g439 = n.model[MODELS[3]]
    expl = (
        "Closed-loop gain with P = 80 at Table 4-5's frequencies, 1000 rpm. The virtual "
        f"bench peaks at {n.peak(n.measured):.2f} near 1 Hz (thesis 1.33) — a calibration: "
        f"its 1000 rpm speed governor (ω_n = {wn:.3g} rad/s, ζ = {zeta:.2g}) was chosen "
        "for this peak. "
        f"The printed (4.39) closed with P = 80 has {n.peak(n.model[MODELS[3]]):.2f} there "
        f"(its gain peaks at {np.max(g439):.2f} near "
        f"{n.f[int(np.argmax(g439))]:g} Hz instead), and vvtlab's nominal "
        f"1500 rpm model {n.peak(n.model[MODELS[2]]):.2f}: the nominal models miss the peak, "
        f"as the thesis says. The 7th-order COVER of the 1000 rpm data gives {p7:.3f}, but "
        f"the 4th-order one already gives {p4:.3f}: on the virtual bench the resonance is "
        "the governor's second-order mode in a third-order plant, which four states hold, so "
        "the 7th order adds nothing (largest gain errors "
        f"{n.error(MODELS[0]):.3f} vs {n.error(MODELS[1]):.3f}, at "
        f"{n.f[int(np.argmax(np.abs(n.model[MODELS[1]] - n.measured)))]:g} Hz; at 1.5 Hz the "
        "10° sinusoid needs 94 °/s, more than the speed cap allows at 1000 rpm). The "
        "thesis's need for seven states points to dynamics of the hardware the virtual "
        "bench does not have (the thesis leaves the physics open).")
    return [ItemResult(
        "fig4-13",
        thesis="1000 rpm closed loop overshoots near 1 Hz (1.33); the 4th-order (4.39) does "
               "not show it; a 7th-order 1000 rpm identification reproduces it",
        vvtlab=f"bench peak {n.peak(n.measured):.2f}; (4.39) "
               f"{n.peak(n.model[MODELS[3]]):.2f}, nominal 4th "
               f"{n.peak(n.model[MODELS[2]]):.2f}; 1000 rpm 4th {p4:.2f}, 7th {p7:.2f}",
        verdict=judge(claims), explanation=expl, table=_fig4_13_table(n),
        figures=_fig4_13_figure(ctx, n), values=_fig4_13_values(n), claims=claims)]

"""Items table3-8-3-9, eq3.35, table3-10-3-11: the engine dyno identification, its nominal
model (3.35) and the PI vs OCC step tests."""

from __future__ import annotations

import functools
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import control
import numpy as np

from vvtlab._thesis_data import (
    EQ_3_35,
    TABLE_3_9,
    TABLE_3_10_11,
)
from vvtlab.design import (
    thesis_baseline,
)
from vvtlab.experiments._checklist import (
    Claim,
    ItemContext,
    ItemResult,
    compared,
    judge,
    reproduction_item,
)
from vvtlab.experiments._items._shared import fmt_number, row_count_claim, s_poles
from vvtlab.experiments._items.chapter3._common import (
    _F,
    _STEP_DURATION,
    _UNSETTLED,
    DT,
    ID_TOL,
    ID_TOL_REASON,
    _bode_fig,
    _coefficient_mean,
    _dominant,
    _fig,
    _nominal_claims,
    _pct,
    _poles_text,
    _ratio,
    _step_reference,
    _step_values,
    _thesis_design,
)
from vvtlab.experiments._items.chapter3.bench_steps import _SIMILAR_WHY, _similar
from vvtlab.identification import (
    LoopOptions,
    PrbsOptions,
    dc_gain,
    frequency_response_hz,
    identify,
)
from vvtlab.io import Record
from vvtlab.metrics import StepReport, step_metrics
from vvtlab.plants import EngineDyno
from vvtlab.signals import inverse_prbs, time_grid
from vvtlab.simulation import SimulationResult, simulate

# ----------------------------------------------------------------------------- dyno ID

@functools.cache
def _dyno_models(seed: int) -> tuple[dict[tuple[str, float], control.StateSpace],
                                     dict[tuple[str, float], control.TransferFunction]]:
    """Table 3-8 experiment on the virtual dyno: vvtlab's 2nd-order models and the dyno's
    linearization, by (phaser, rpm)."""
    n, amp, kp, q, center = 13, 15.0, 0.1, 100, -20.0
    r = inverse_prbs(n, amplitude=amp, periods=4)
    models: dict[tuple[str, float], control.StateSpace] = {}
    truth: dict[tuple[str, float], control.TransferFunction] = {}
    for rpm in (1200.0, 1500.0):
        dyno = EngineDyno(rpm=rpm, combusting=False)
        bias = dyno.null_duty((center, center))
        R = np.column_stack([r + center, r + center])
        res = simulate(dyno, np.diag([kp, kp]), R, duration=r.size * DT, rpm=rpm,
                       events_per_cycle=4, bias=bias, rng=seed,
                       initial_phase=np.array([center, center]))
        for j, ph in enumerate(("intake", "exhaust")):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                idr = identify(Record.from_arrays(r, res.event_measured[:, j], dt=DT,
                                                  output_times=res.event_times),
                               input="u", output="y", q=q, order=3, setup="controller",
                               controller=kp,
                               options=(PrbsOptions(prbs_order=n),
                                        LoopOptions(loop_method="formula")))  # thesis's (3.2)
            models[(ph, rpm)] = _dominant(idr.model, 2)
            s = control.ss(dyno.small_signal_model())
            truth[(ph, rpm)] = control.tf(control.ss(s.A, s.B[:, j:j + 1], s.C[j:j + 1, :],
                                                     s.D[j:j + 1, j:j + 1]))
    return models, truth


#: Table 3-9's rows in the thesis's order (its subscripts, see 'Slips in the thesis text').
_DYNO_KEYS = (("intake", 1200.0), ("exhaust", 1200.0), ("intake", 1500.0),
              ("exhaust", 1500.0))
_F_DYNO = np.logspace(-2, np.log10(20.0), 150)


@dataclass(frozen=True)
class _DynoRow:
    """One Table 3-9 row: the thesis's DC gain and poles, vvtlab's identified DC gain and
    poles, the virtual dyno's linearization DC gain, and both frequency responses."""

    phaser: str
    rpm: float
    dc_thesis: float
    poles_thesis: np.ndarray
    dc: float
    poles: np.ndarray
    dc_linear: float
    curve: np.ndarray
    curve_thesis: np.ndarray


@dataclass(frozen=True)
class _DynoIDNumbers:
    rows: tuple[_DynoRow, ...]


def _table3_9_compute(seed: int) -> _DynoIDNumbers:
    """The numbers of item table3-8-3-9 (from the cached Table 3-8 experiment)."""
    models, truth = _dyno_models(seed)
    rows = []
    for key in _DYNO_KEYS:
        num, den = TABLE_3_9[key]
        g = control.tf(list(num), list(den))
        rows.append(_DynoRow(
            key[0], key[1], float(np.real(control.dcgain(g))),
            np.sort_complex(g.poles()[np.abs(g.poles()) < 1e3]),
            float(dc_gain(models[key]).item()), s_poles(models[key]),
            float(np.real(control.dcgain(truth[key]))),
            frequency_response_hz(models[key], _F_DYNO)[:, 0, 0],
            frequency_response_hz(g, _F_DYNO)[:, 0, 0]))
    return _DynoIDNumbers(tuple(rows))


def _table3_9_claims(where: str, thesis: float, identified: float,
                     linearization: float) -> list[Claim]:
    """One row of Table 3-9: the dyno's linearization is the row (a calibration); the
    identified DC gain against it within :data:`ID_TOL`."""
    return [Claim(f"{where}: dyno linearization DC °/V", vvtlab=linearization, thesis=thesis,
                  rule="relative", bound=0.01, kind="match", calibrated=True,
                  reason="the virtual dyno is calibrated to Table 3-9"),
            Claim(f"{where}: identified DC °/V", vvtlab=identified, thesis=thesis,
                  rule="relative", bound=ID_TOL,
                  reason=ID_TOL_REASON + "; Table 3-9 is the dyno's truth")]


#: Fig. 3-29's band: up to 2 Hz, where the identified models carry the phasers' dynamics.
_BAND_3_29 = _F_DYNO <= 2.0


def _intake_exhaust_gap(n: _DynoIDNumbers, *, thesis: bool) -> float:
    """Largest |G_intake / G_exhaust - 1| over 0.01-2 Hz at either speed (Fig. 3-29)."""
    by = {(r.phaser, r.rpm): (r.curve_thesis if thesis else r.curve) for r in n.rows}
    return float(max(np.max(np.abs(by[("intake", rpm)][_BAND_3_29]
                                   / by[("exhaust", rpm)][_BAND_3_29] - 1))
                     for rpm in {r.rpm for r in n.rows}))


def _table3_8_3_9_claims(n: _DynoIDNumbers) -> list[Claim]:
    """Every Table 3-9 row's claims, in the table's order, and Fig. 3-29's 'intake and
    exhaust very similar'."""
    out = [c for r in n.rows
           for c in _table3_9_claims(f"{r.phaser} {r.rpm:g} rpm", r.dc_thesis, r.dc,
                                     r.dc_linear)]
    th = _intake_exhaust_gap(n, thesis=True)
    out.append(Claim("Fig. 3-29: largest |G_intake / G_exhaust - 1|, 0.01-2 Hz, either speed",
                     vvtlab=_intake_exhaust_gap(n, thesis=False), thesis=th, rule="at_most",
                     bound=th + ID_TOL,
                     reason="'the responses of the intake and exhaust VVT systems are also "
                            "very similar': no further apart than Table 3-9's own rows, plus "
                            "the identification tolerance " + ID_TOL_REASON))
    return out


def _table3_8_3_9_values(n: _DynoIDNumbers) -> dict[str, float]:
    values: dict[str, float] = {}
    for r in n.rows:
        values.update(compared(f"DC gain {r.phaser} {r.rpm:g} rpm", r.dc_thesis, r.dc,
                               ID_TOL * r.dc_thesis))
        values[f"DC gain {r.phaser} {r.rpm:g} rpm.linearization"] = r.dc_linear
    return values


_TABLE3_9_EXPLANATION = (
    "Table 3-8 settings on the virtual dyno (motoring): PRBS order 13, magnitude 15 "
    "about -20 °CA, P = 0.1 V/°, 4 samples per cycle (25/20 ms), q = 100, 2nd-order "
    "open-loop models (closed-loop order 3, the z ≈ -1 sampling mode dropped). Both "
    "phasers are excited at once: the virtual dyno's two loops are independent, so "
    "this equals the thesis's separate runs. Table 3-9's row labels of rows 2 and 3 "
    "contradict their subscripts; vvtlab follows the subscripts (see 'Slips in the "
    "thesis text'). The "
    "virtual dyno is calibrated to Table 3-9, so the thesis's models are its truth; "
    "the conclusion checked is that the identified models stay close to each other "
    "and to Table 3-9 (DC within 10 %, the tolerance of every identification item; the "
    "linearization matching Table 3-9 is a calibration, no evidence): {holds} The "
    "identified DC gains were an acceptance constraint of the dyno calibration (round "
    "4: a push-on or void was kept only while they stayed within 10 % of Table 3-9), so "
    "they are calibration targets too, and so is Fig. 3-29's intake/exhaust gap: the "
    "item is no evidence for the thesis."
    " As on the bench, the identified DC gains come out below the linearization "
    "(hysteresis and dead band of the spool); the thesis notes the same direction "
    "(§3.8.3: its nominal model's DC gain is smaller than the real system's).")


def _table3_8_3_9_render(n: _DynoIDNumbers, claims: list[Claim],
                         figures: tuple[str, ...]) -> ItemResult:
    rows: list[tuple[str, ...]] = [("phaser", "rpm", "thesis DC °/V (Table 3-9)",
                                    "thesis poles rad/s", "vvtlab DC °/V", "vvtlab poles rad/s",
                                    "DC difference", "virtual dyno linearization DC °/V")]
    rows += [(r.phaser, f"{r.rpm:g}", f"{r.dc_thesis:.1f}", _poles_text(r.poles_thesis),
              f"{r.dc:.1f}", _poles_text(r.poles), _pct(r.dc, r.dc_thesis),
              f"{r.dc_linear:.1f}") for r in n.rows]
    verdict = judge(claims)
    return ItemResult(
        "table3-8-3-9",
        thesis="Table 3-9 DC 26.5 / 33.4 / 25.8 / 37.0 °/V (intake 1200, exhaust 1200, "
               "intake 1500, exhaust 1500; subscripts, a slip)",
        vvtlab="DC " + " / ".join(f"{r.dc:.1f}" for r in n.rows) + " °/V",
        verdict=verdict, claims=tuple(claims), values=_table3_8_3_9_values(n),
        explanation=_TABLE3_9_EXPLANATION.format(
            holds="it holds." if verdict != "differs" else
            "it does not hold in every row (see table)."),
        table=tuple(rows), figures=figures)


def _table3_8_3_9_figures(ctx: ItemContext, n: _DynoIDNumbers) -> tuple[str, ...]:
    curves: dict[str, Any] = {}
    for r in n.rows:
        curves[f"vvtlab {r.phaser} {r.rpm:g}"] = r.curve
        curves[f"thesis {r.phaser} {r.rpm:g}"] = r.curve_thesis
    return _bode_fig(ctx, "table3-9_dyno_bode.png", _F_DYNO, curves,
                     "Dyno intake/exhaust models (Fig. 3-29)")


@reproduction_item("table3-8-3-9")
def item_table3_8_3_9(ctx: ItemContext) -> Sequence[ItemResult]:
    """Tables 3-8/3-9: the dyno identification (compute, claims, figure, render)."""
    numbers = _table3_9_compute(ctx.seed)
    return [_table3_8_3_9_render(numbers, _table3_8_3_9_claims(numbers),
                                 _table3_8_3_9_figures(ctx, numbers))]


@functools.cache
def _dyno_nominal(seed: int) -> tuple[_F, _F]:
    """vvtlab's nominal dyno model (numerator, denominator, ``s²`` first): the coefficient
    mean of its four identified models, as (3.35) is of the thesis's (items eq3.35,
    fig3-30)."""
    return _coefficient_mean(_dyno_models(seed)[0].values())


@dataclass(frozen=True)
class _NominalDyno:
    """(3.35): vvtlab's coefficient mean and the mean of the printed Table 3-9 rows
    (numerator, denominator, ``s²`` first) and their DC gains."""

    num: _F
    den: _F
    num_printed: _F
    den_printed: _F
    dc: float
    dc_printed: float


def _eq3_35_compute(seed: int) -> _NominalDyno:
    """The numbers of item eq3.35 (the nominal model cached by :func:`_dyno_nominal`)."""
    num, den = _dyno_nominal(seed)
    # the thesis's own average of its four printed rows
    th_num = np.mean(np.array([v[0] for v in TABLE_3_9.values()]), axis=0)
    th_den = np.mean(np.array([v[1] for v in TABLE_3_9.values()]), axis=0)
    return _NominalDyno(num, den, th_num, th_den, float(num[-1] / den[-1]),
                        float(th_num[2] / th_den[2]))


_DC_335 = EQ_3_35[0][2] / EQ_3_35[1][2]


def _eq3_35_claims(n: _NominalDyno) -> list[Claim]:
    return _nominal_claims("(3.35)", EQ_3_35[1], n.den.tolist(), dc=(_DC_335, n.dc))


def _eq3_35_values(n: _NominalDyno) -> dict[str, float]:
    wn = float(np.sqrt(EQ_3_35[1][2]))
    return {**compared("DC gain", _DC_335, n.dc, ID_TOL * _DC_335),
            **compared("natural frequency rad/s", wn, float(np.sqrt(n.den[2])), ID_TOL * wn),
            "DC gain.mean of printed Table 3-9": n.dc_printed,
            **{f"{c}.{w}": x for c, i, j in (("num s^1", 0, 1), ("num s^0", 0, 2),
                                            ("den s^1", 1, 1), ("den s^0", 1, 2))
               for w, x in (("thesis", EQ_3_35[i][j]),
                            ("mean of printed Table 3-9", (n.num_printed, n.den_printed)[i][j]),
                            ("vvtlab", (n.num, n.den)[i][j]))}}


def _eq3_35_render(n: _NominalDyno, claims: list[Claim]) -> ItemResult:
    rows: list[tuple[str, ...]] = [("coefficient", "thesis (3.35)",
                                    "mean of the printed Table 3-9 rows",
                                    "vvtlab: mean of its 4 identified models",
                                    "vvtlab difference")]
    rows += [(c, f"{EQ_3_35[i][j]:g}", f"{(n.num_printed, n.den_printed)[i][j]:.4g}",
              f"{(n.num, n.den)[i][j]:.4g}", _pct((n.num, n.den)[i][j], EQ_3_35[i][j]))
             for c, i, j in (("num s^1", 0, 1), ("num s^0", 0, 2), ("den s^1", 1, 1),
                             ("den s^0", 1, 2))]
    rows.append(("DC gain °/V", f"{_DC_335:.2f}", f"{n.dc_printed:.2f}", f"{n.dc:.2f}",
                 _pct(n.dc, _DC_335)))
    return ItemResult(
        "eq3.35",
        thesis="(3.35) (0.003585 s² - 21.69 s + 900.4)/(s² + 6.928 s + 31.68), DC 28.4 °/V",
        vvtlab=f"mean of vvtlab's models: DC {n.dc:.1f} °/V, denominator s² + "
               f"{n.den[1]:.3g} s + {n.den[2]:.3g}",
        verdict=judge(claims), claims=tuple(claims), values=_eq3_35_values(n),
        explanation=(
            "The thesis averaged twelve identified models (three per phaser and speed) of "
            "which Table 3-9 prints four; the mean of the four printed rows reproduces "
            "(3.35)'s denominator to 0.2 % and its constant to 3.6 %. vvtlab averages the "
            "coefficients of its four identified models (zoh d2c). Conclusion checked: one "
            "nominal second-order model with this DC gain and bandwidth (DC, natural "
            "frequency and damping ratio within 10 %) represents both phasers at both speeds: "
            + ("holds." if judge(claims) != "differs" else "does not hold (see table).")),
        table=tuple(rows))


@reproduction_item("eq3.35")
def item_eq3_35(ctx: ItemContext) -> Sequence[ItemResult]:
    """(3.35): the nominal dyno model vs the mean of vvtlab's four models (compute,
    claims, render)."""
    numbers = _eq3_35_compute(ctx.seed)
    return [_eq3_35_render(numbers, _eq3_35_claims(numbers))]


# ----------------------------------------------------------------------------- dyno steps

def _table3_10_3_11_explanation(*, eff: Any, fin_err: Any, n_less: Any, n_rows: Any, n_tie: Any,
                                over_ok: Any, rise_similar: Any, settled: Any) -> str:
    """The explanation of item table3-10-3-11, from its numbers."""
    return (
        "PI (3.36) read as 0.07 + 0.01/s (printed '0.07 + 0.01s', a slip) vs OCC (3.40), "
        "Tustin at 5 ms, on the "
        "virtual dyno, -30 ↔ -10 °CA steps on both phasers (two each way), one cam sample "
        "per engine cycle, motoring (Table 3-10) and combusting (Table 3-11: larger cyclic "
        "cam torque and cycle-to-cycle variation). The command is offset by the null duty "
        "at mid travel (-20 °CA): the PI's 0.01/s integrator would need minutes to find "
        "it. The virtual dyno's PI overshoot is smaller than the thesis's 6-11° (its "
        "phasers are calibrated to the small-signal Table 3-9 and the bench's large-signal "
        "behaviour, not to the dyno's PI runs), so the numbers differ. The thesis's "
        "conclusion has two parts. Lower OCC overshoot (a row where OCC exceeds PI by no "
        "more than the 1 °CA resolution counts as a tie): "
        + ("holds" if over_ok else "does not hold") + f" (OCC lower in {n_less}/{n_rows}"
        + (f", tie in {n_tie}" if n_tie else "") + "). Similar rise time (OCC within "
        f"0.6-1.6× the PI's): {rise_similar}/{n_rows} rows"
        + ("." if rise_similar == n_rows else
           " - with one sample per engine cycle and 1 °CA resolution the virtual phasers "
           "reach ~90 % within 2-3 cycles but then creep, so the 10-90 % rise time of "
           "either controller can jump to ~1 s; the thesis's 'similar rise of 2-3 cycles' "
           "is not reproduced in every row.")
        + " Not part of the verdict: the thesis finds the two control efforts very "
        "similar on the dyno (Fig. 3-32); vvtlab's mean RMS of u - u_final over the step "
        f"windows is PI {eff['PI']:.3f} V, OCC {eff['OCC']:.3f} V. Settling (into ±1 °CA "
        "of the reference and staying there): " + ", ".join(
            f"{n} settled in {settled[n]}/{n_rows} rows (mean |final error| "
            f"{fin_err[n]:.2f} °CA)" for n in ("PI", "OCC"))
        + ("; the PI's 0.01/s integrator has not removed the offset of the mid-travel "
           "null duty within the 4 s steps, so its response stops short of the reference"
           if fin_err["PI"] > 1.0 else "") + ".")


def _pi_reading_text() -> str:
    """The (3.36) thesis inconsistency, both readings with their numbers."""
    r = _pi_readings_on_3_35()
    return (
        " (3.36) is a thesis inconsistency, not a dyno difference: on the thesis's own "
        f"linear model (3.35), 0.07 + 0.01/s as printed needs {r['as printed'][1]:.1f} s to "
        f"settle to ±1° after a 20° step (overshoot {r['as printed'][0]:.1f}°), while the "
        "thesis's PI settles in 0.5-2.9 s with 5.6-10.6° overshoot; read as 0.07 + 0.2/s it "
        f"gives {r['read as'][0]:.1f}° and {r['read as'][1]:.2f} s, the thesis's PI. vvtlab "
        "runs the printed reading on the dyno (no PI step settles), so the settling claims "
        "that involve the PI fail with this cause.")


def _settles_slower(occ: float | None, pi: float | None) -> int:
    """1 if the OCC settles later than the PI (an OCC that never settles is slower, a PI
    that never settles is not beaten)."""
    if pi is None:
        return 0
    return int(occ is None or occ > pi)


@dataclass(frozen=True)
class _DynoSteps:
    """Tables 3-10/3-11 on the virtual dyno: the step reports by (table, controller, rpm,
    cam), the time grid and reference, and the runs Fig. 3-31 shows."""

    reps: Mapping[tuple[str, str, float, str], StepReport]
    t: np.ndarray
    ref: np.ndarray
    shown: Mapping[str, SimulationResult]


@functools.cache
def _dyno_steps_compute(seed: int) -> _DynoSteps:
    """PI (3.36) vs OCC (3.40), -30 <-> -10 °CA on both phasers, motoring and combusting."""
    k_pi = control.ss(thesis_baseline("3.36"))
    k_occ = control.ss(_thesis_design("3.40").controller)
    t = time_grid(_STEP_DURATION, DT)
    ref = _step_reference(t, -30.0, -10.0)
    R = np.column_stack([ref, ref])
    reps: dict[tuple[str, str, float, str], StepReport] = {}
    shown: dict[str, SimulationResult] = {}
    for table, comb in (("3-10", False), ("3-11", True)):
        for rpm in (1200.0, 1800.0):
            for name, k in (("PI", k_pi), ("OCC", k_occ)):
                dyno = EngineDyno(rpm=rpm, combusting=comb)
                res = simulate(dyno, control.append(k, k), R, duration=_STEP_DURATION,
                               rpm=rpm, events_per_cycle=1, rng=seed,
                               initial_phase=np.array([-30.0, -30.0]),
                               bias=dyno.null_duty((-20.0, -20.0)))
                for j, cam in enumerate(("intake", "exhaust")):
                    reps[(table, name, rpm, cam)] = step_metrics(
                        t, res.measured[:, j], ref, u=res.command[:, j])
                if table == "3-11" and rpm == 1800.0:
                    shown[name] = res
    return _DynoSteps(reps, t, ref, shown)


@dataclass(frozen=True)
class _DynoCounts:
    """The rows of Tables 3-10/3-11 counted, vvtlab's and the thesis's."""

    rows: int
    less: int
    tie: int
    thesis_less: int
    rise_similar: int
    thesis_rise: int
    slower: int
    thesis_slower: int
    half: int
    thesis_half: int


def _dyno_counts(n: _DynoSteps) -> _DynoCounts:
    c = dict.fromkeys(("rows", "less", "tie", "thesis_less", "rise_similar", "thesis_rise",
                       "slower", "thesis_slower", "half", "thesis_half"), 0)
    for (table, direction, rpm, cam), th in TABLE_3_10_11.items():
        pi = getattr(n.reps[(table, "PI", rpm, cam)], direction)
        oc = getattr(n.reps[(table, "OCC", rpm, cam)], direction)
        c["rows"] += 1
        c["thesis_less"] += int(th[1] < th[0])
        c["rise_similar"] += _similar(_ratio(oc.rise_time, pi.rise_time))
        c["thesis_rise"] += _similar(th[5] / th[4])
        c["thesis_slower"] += int(th[3] > th[2])
        c["slower"] += _settles_slower(oc.settling_time, pi.settling_time)
        c["less"] += int(oc.overshoot < pi.overshoot)
        c["half"] += int(oc.overshoot < 0.5 * pi.overshoot)
        c["thesis_half"] += int(th[1] < 0.5 * th[0])
        c["tie"] += int(not oc.overshoot < pi.overshoot
                        and oc.overshoot - pi.overshoot <= 1.0)
    return _DynoCounts(**c)


#: The two readings of the dyno PI (3.36), printed "0.07 + 0.01s": the integral gain as
#: printed, and the one that gives the thesis's measured PI on its own model (3.35).
_PI_READINGS = {"as printed": 0.01, "read as": 0.2}


@functools.cache
def _pi_readings_on_3_35() -> dict[str, tuple[float, float]]:
    """(overshoot °CA, ±1 °CA settling s) of a 20° step of each reading of (3.36) on the
    thesis's nominal dyno model (3.35), continuous time, unit feedback (40 s horizon, 1 ms
    grid)."""
    g = control.tf(list(EQ_3_35[0]), list(EQ_3_35[1]))
    t = np.linspace(0.0, 40.0, 40001)
    out = {}
    for name, ki in _PI_READINGS.items():
        loop = control.feedback(g * control.tf([0.07, ki], [1.0, 0.0]), 1)
        y = 20.0 * np.asarray(control.step_response(loop, t).outputs).reshape(-1)
        outside = np.nonzero(np.abs(y - 20.0) > 1.0)[0]
        settle = float(t[outside[-1] + 1]) if outside.size else 0.0
        out[name] = (float(max(y.max() - 20.0, 0.0)), settle)
    return out


def _pi_reading_claims() -> list[Claim]:
    """(3.36) as printed cannot give the thesis's PI; the reading Ki = 0.2 does (SPEC §4.2)."""
    th_settle = max(v[2] for v in TABLE_3_10_11.values())
    th_os = min(v[0] for v in TABLE_3_10_11.values())
    r = _pi_readings_on_3_35()
    why = (f"the thesis's PI settles within {th_settle:g} s in every row of Tables 3-10/3-11; "
           "its own model (3.35) is the loop's small-signal plant")
    return [
        Claim("(3.36) as printed, 0.07 + 0.01/s, on (3.35): ±1 °CA settling of a 20° step, s",
              vvtlab=r["as printed"][1], thesis=th_settle, rule="at_most", bound=th_settle,
              reason=why),
        Claim("(3.36) read as 0.07 + 0.2/s on (3.35): ±1 °CA settling of a 20° step, s",
              vvtlab=r["read as"][1], thesis=th_settle, rule="at_most", bound=th_settle,
              reason=why),
        Claim("(3.36) read as 0.07 + 0.2/s on (3.35): overshoot of a 20° step, °CA",
              vvtlab=r["read as"][0], thesis=th_os, rule="at_least", bound=th_os,
              reason="the smallest PI overshoot of Tables 3-10/3-11 (the thesis's PI "
                     "overshoots 5.6-10.6°)"),
    ]


def _dyno_steps_claims(c: _DynoCounts) -> list[Claim]:
    """Tables 3-10/3-11: OCC overshoot below PI's (ties within the 1 °CA resolution a
    minority), similar rise, OCC settles slower — each by rows, against the thesis's; and
    the two readings of the PI (3.36) on the thesis's own model (3.35)."""
    return [*_pi_reading_claims(),
        row_count_claim("rows with OCC overshoot < PI (or within 1 °CA)", c.less + c.tie,
                        c.thesis_less, rows=c.rows),
        Claim("rows with OCC overshoot strictly < PI", vvtlab=c.less, thesis=c.thesis_less,
              rule="at_least", bound=c.rows // 2 + 1,
              reason="ties within the 1 °CA resolution must stay a minority"),
        row_count_claim("rows with OCC rise within 0.6-1.6x PI's", c.rise_similar,
                        c.thesis_rise, rows=c.rows, what=_SIMILAR_WHY),
        row_count_claim("rows where OCC settles slower than PI", c.slower, c.thesis_slower,
                        rows=c.rows),
        row_count_claim("rows with OCC overshoot below half the PI's", c.half, c.thesis_half,
                        rows=c.rows, what="§3.9: 'the OCC reduces the overshoot by more than "
                                          "50 % in most cases'"),
    ]


def _dyno_steps_table(n: _DynoSteps) -> tuple[list[tuple[str, ...]], dict[str, float]]:
    rows: list[tuple[str, ...]] = [(
        "table", "dir", "rpm", "cam", "overshoot PI thesis/vvtlab (°CA)",
        "overshoot OCC thesis/vvtlab (°CA)",
        "settling PI thesis/vvtlab (s)", "settling OCC thesis/vvtlab (s)",
        "rise PI thesis/vvtlab (s)", "rise OCC thesis/vvtlab (s)")]
    values: dict[str, float] = {}
    for (table, direction, rpm, cam), th in TABLE_3_10_11.items():
        pi = getattr(n.reps[(table, "PI", rpm, cam)], direction)
        oc = getattr(n.reps[(table, "OCC", rpm, cam)], direction)
        values.update(_step_values(
            f"Table {table} {direction} {rpm:g} rpm {cam}", ("PI", "OCC"), (pi, oc),
            dict(zip(("overshoot PI", "overshoot OCC", "settling PI", "settling OCC",
                      "rise PI", "rise OCC"), th, strict=True))))
        rows.append((table, direction, f"{rpm:g}", cam,
                     f"{th[0]:.2f} / {pi.overshoot:.1f}", f"{th[1]:.2f} / {oc.overshoot:.1f}",
                     f"{th[2]:.2f} / {fmt_number(pi.settling_time, 3, _UNSETTLED)}",
                     f"{th[3]:.2f} / {fmt_number(oc.settling_time, 3, _UNSETTLED)}",
                     f"{th[4]:.2f} / {fmt_number(pi.rise_time, 2)}",
                     f"{th[5]:.2f} / {fmt_number(oc.rise_time, 2)}"))
    return rows, values


def _dyno_steps_render(n: _DynoSteps, c: _DynoCounts, claims: list[Claim],
                       figures: tuple[str, ...]) -> ItemResult:
    rows, vsteps = _dyno_steps_table(n)

    def mean(n_: str, attr: str) -> float:
        return float(np.mean([getattr(getattr(n.reps[(tb, n_, rp, cm)], d), attr)
                              for (tb, d, rp, cm) in TABLE_3_10_11]))

    eff = {k: mean(k, "effort_rms") for k in ("PI", "OCC")}
    fin_err = {k: mean(k, "abs_final_error") for k in ("PI", "OCC")}
    settled = {k: sum(getattr(n.reps[(tb, k, rp, cm)], d).n_unsettled == 0
                      for (tb, d, rp, cm) in TABLE_3_10_11) for k in ("PI", "OCC")}
    return ItemResult(
        "table3-10-3-11",
        thesis=f"OCC overshoot < PI in {c.thesis_less}/16 rows (1.9-3.4° vs 5.6-10.6°), "
               "similar rise (2-3 cycles), OCC settles slower",
        vvtlab=f"OCC overshoot < PI in {c.less}/{c.rows} rows"
               + (f", within the 1 °CA resolution of PI in {c.tie}" if c.tie else "")
               + f"; OCC rise within 0.6-1.6× PI's in {c.rise_similar}/{c.rows}; OCC settles "
               f"slower in {c.slower}/{c.rows} (thesis {c.thesis_slower}/16)",
        verdict=judge(claims), claims=tuple(claims),
        values={**vsteps, "rows": c.rows, "rows OCC settles slower.vvtlab": c.slower,
                "rows OCC settles slower.thesis": c.thesis_slower,
                "rows OCC overshoot < PI.vvtlab": c.less,
                "rows OCC overshoot < PI.thesis": c.thesis_less,
                "rows OCC overshoot within 1 °CA of PI": c.tie,
                "rows OCC rise within 0.6-1.6x PI": c.rise_similar,
                **{f"mean effort rms {k}": e for k, e in eff.items()},
                **{f"rows settled {k}": float(x) for k, x in settled.items()},
                **{f"mean abs final error {k}": e for k, e in fin_err.items()},
                **{f"(3.36) {name} on (3.35) {m}": x
                   for name, v in _pi_readings_on_3_35().items()
                   for m, x in zip(("overshoot", "settling s"), v, strict=True)}},
        explanation=_table3_10_3_11_explanation(
            eff=eff, fin_err=fin_err, n_less=c.less, n_rows=c.rows, n_tie=c.tie,
            over_ok=claims[3].passes and claims[4].passes, rise_similar=c.rise_similar,
            settled=settled) + _pi_reading_text(),
        table=tuple(rows), figures=figures)


def _dyno_steps_figures(ctx: ItemContext, n: _DynoSteps) -> tuple[str, ...]:
    def draw(path: Any) -> None:
        from vvtlab.plotting import plot_step_curves

        curves = {f"{k} {cam}": n.shown[k].measured[:, j] for k in ("PI", "OCC")
                  for j, cam in enumerate(("intake", "exhaust"))}
        plot_step_curves(n.shown["PI"].time, curves, path=path, reference=n.ref,
                         title="Virtual dyno, 1800 rpm, combusting (Fig. 3-31)")

    return _fig(ctx, "table3-10-3-11_1800rpm_combusting.png", draw)


@reproduction_item("table3-10-3-11")
def item_table3_10_3_11(ctx: ItemContext) -> Sequence[ItemResult]:
    """Tables 3-10/3-11: dyno PI vs OCC (compute, claims, figure, render)."""
    numbers = _dyno_steps_compute(ctx.seed)
    counts = _dyno_counts(numbers)
    return [_dyno_steps_render(numbers, counts, _dyno_steps_claims(counts),
                               _dyno_steps_figures(ctx, numbers))]

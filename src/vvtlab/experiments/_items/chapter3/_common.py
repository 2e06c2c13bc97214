"""Helpers shared by the chapter 3 items: formatting, poles, figures, printed-coefficient
comparison, the step-test reference."""

from __future__ import annotations

import functools
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import control
import numpy as np
from numpy.typing import NDArray

from vvtlab.design import (
    OCCDesign,
    thesis_occ,
)
from vvtlab.experiments._checklist import Claim, compared
from vvtlab.experiments._items._shared import (
    bode_figure,
    coefficient_claims,
    coefficient_pairs,
    figure,
    or_nan,
    pct_text,
    poles_text,
    ratio,
    s_poles,
)
from vvtlab.experiments._tf import half_ulp, tf_coefficients
from vvtlab.identification import (
    d2c,
    remove_mode,
)
from vvtlab.signals import steps

DT = 0.005
_F = NDArray[np.float64]

# ----------------------------------------------------------------------------- helpers


#: Tolerance of an identified model's DC gain, natural frequency and damping against the
#: model it should recover, relative, with its reason (every identification item).
ID_TOL = 0.10
ID_TOL_REASON = ("10 %: the thesis accepts its models when their P-loop steps end at "
                 "'nearly the same level' as the plant's (Fig. 3-17/3-18); vvtlab holds that "
                 "validation to 10 % too")


#: How a table shows a step that never entered and stayed in the ±1 °CA band.
_UNSETTLED = "not settled"


def _step_values(where: str, names: Sequence[str], reps: Sequence[Any],
                 printed: Mapping[str, float]) -> dict[str, float]:
    """``values`` of one step-test row: ``"<metric> <controller> <where>"`` with the printed
    number (``printed["<metric> <controller>"]``, where there is one) beside vvtlab's."""
    out: dict[str, float] = {}
    for name, rep in zip(names, reps, strict=True):
        for metric, got in (("overshoot", rep.overshoot), ("settling", rep.settling_time),
                            ("rise", rep.rise_time)):
            key = f"{metric} {name} {where}"
            out[f"{key}.vvtlab"] = or_nan(got)
            if f"{metric} {name}" in printed:
                out[f"{key}.thesis"] = printed[f"{metric} {name}"]
    return out


def _dominant(model: control.StateSpace, n: int, *, f_min: float = 5.0) -> control.StateSpace:
    """Drop modes faster than ``f_min`` Hz (pole and nearest zero, :func:`remove_mode`, DC
    kept), fastest first, until ``n`` states remain: the engine-cycle / sampling modes of
    Table 3-3 (the bench's own dynamics are below 3 Hz)."""
    g = model
    while g.nstates > n:
        ps = s_poles(g)
        f_hz = float(np.abs(ps[-1])) / (2 * np.pi)
        if f_hz < f_min:
            break
        g = remove_mode(g, f_hz)
    return g


def _nominal_claims(label: str, printed: Sequence[float], mean: Sequence[float], *,
                   dc: tuple[float, float]) -> list[Claim]:
    """A nominal 2nd-order model against the mean of vvtlab's identified ones: DC gain,
    natural frequency and damping ratio of the denominators ``printed`` and ``mean``
    (``s² + a s + b``, highest first), each within :data:`ID_TOL`."""
    def shape(den: Sequence[float]) -> tuple[float, float]:
        wn = float(np.sqrt(den[2] / den[0]))
        return wn, float(den[1] / den[0]) / (2 * wn)

    (wn_t, z_t), (wn_v, z_v) = shape(printed), shape(mean)
    return [Claim(f"{label} DC gain °/V", vvtlab=dc[1], thesis=dc[0], rule="relative",
                  bound=ID_TOL, reason=ID_TOL_REASON),
            Claim(f"{label} natural frequency rad/s", vvtlab=wn_v, thesis=wn_t,
                  rule="relative", bound=ID_TOL, reason=ID_TOL_REASON),
            Claim(f"{label} damping ratio", vvtlab=z_v, thesis=z_t, rule="relative",
                  bound=ID_TOL, reason=ID_TOL_REASON)]


def _coefficient_mean(models: Iterable[Any]) -> tuple[_F, _F]:
    """The nominal model of a family as the thesis builds (3.35): the mean of the last
    three numerator and denominator coefficients (``s²``, ``s``, ``1``; a shorter numerator
    padded with leading zeros) of each discrete model's zoh :func:`d2c`."""
    nums, dens = [], []
    for m in models:
        nm, dn = tf_coefficients(d2c(m))
        nums.append(np.pad(nm, (3 - nm.size, 0)) if nm.size < 3 else nm[-3:])
        dens.append(dn[-3:])
    return np.mean(np.array(nums), axis=0), np.mean(np.array(dens), axis=0)


@dataclass(frozen=True)
class _CoefCheck:
    rows: list[tuple[str, ...]]
    ok: bool
    worst_pct: float
    n_printed_precision: int
    values: dict[str, float]
    claims: tuple[Claim, ...] = ()


def _compare_printed(k: control.StateSpace, num_printed: Sequence[str],
                     den_printed: Sequence[str], *, sign: int, label: str) -> _CoefCheck:
    """Each printed coefficient vs vvtlab's: match if within 0.5 % (design issue's
    tolerance) or, for coefficients printed with fewer digits, within half a unit of the
    last printed digit."""
    pairs, same, scale = coefficient_pairs(k, num_printed, den_printed, sign=sign)
    ok = same
    rows: list[tuple[str, ...]] = []
    worst = 0.0
    n_ulp = 0
    values: dict[str, float] = {}
    for name, got, printed in pairs:
        ref = float(printed)
        if ref == 0.0:
            good = abs(got) <= 1e-9 * scale
            values.update(compared(f"{label} {name}", ref, got, 1e-9 * scale))
            rows.append((label, name, printed, f"{got:.4g}", "exact 0" if good else "≠ 0",
                         "match" if good else "differs"))
            ok &= good
            continue
        err = abs(got - ref)
        rel = 100.0 * err / abs(ref)
        values.update(compared(f"{label} {name}", ref, got,
                               max(0.005 * abs(ref), half_ulp(printed) * (1 + 1e-9))))
        if err <= 0.005 * abs(ref):
            verdict = "match"
        elif err <= half_ulp(printed) * (1 + 1e-9):
            verdict = "match (printed precision)"
            n_ulp += 1
        else:
            verdict = "differs"
            ok = False
        worst = max(worst, rel)
        rows.append((label, name, printed, f"{got:.5g}", f"{rel:.2f} %", verdict))
    claims = coefficient_claims(label, pairs, scale=scale)
    if not same:
        claims.append(Claim(f"{label} coefficients beyond the print", vvtlab=0.0,
                            rule="at_least", bound=1.0, kind="match",
                            reason="vvtlab's controller has a different number of "
                                   "coefficients than the printed one"))
    return _CoefCheck(rows=rows, ok=bool(ok), worst_pct=worst, n_printed_precision=n_ulp,
                      values=values, claims=tuple(claims))


@functools.cache
def _thesis_design(eq: str) -> OCCDesign:
    """:func:`thesis_occ` once per process (the items share the printed designs)."""
    return thesis_occ(eq)


def _step_linear(G: control.StateSpace, K: control.StateSpace, t: _F) -> _F:
    T = control.feedback(G * K, 1)
    return np.asarray(np.squeeze(control.step_response(T, t).outputs), dtype=float)


#: The operating points of Tables 3-4, 3-6, 3-7.
_SPEEDS = (900.0, 1200.0, 1500.0, 1800.0)
_PRESSURES = (45.0, 60.0)


def _step_reference(t: _F, low: float, high: float) -> _F:
    """Two advance and two retard steps, 4 s each, after 2 s at ``low``."""
    return steps(t, [low, high, low, high, low], [2.0, 6.0, 10.0, 14.0])


_STEP_DURATION = 18.0


# Helpers that moved to vvtlab.experiments._items._shared, under their old names here for
# the items that import them from this module.
_ratio = ratio
_pct = pct_text
_fig = figure
_poles_text = poles_text
_bode_fig = bode_figure

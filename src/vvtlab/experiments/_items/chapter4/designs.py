"""Items eq4.37, eq4.43: vvtlab's OCC designs vs the printed controllers."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from vvtlab._thesis_data import (
    PRINTED_CONTROLLERS,
)
from vvtlab.design import (
    THESIS_OCC,
)
from vvtlab.experiments._checklist import (
    Claim,
    ItemContext,
    ItemResult,
    compared,
    judge,
    reproduction_item,
)
from vvtlab.experiments._items._shared import coefficient_claims
from vvtlab.experiments._items.chapter4._common import (
    _CoeffRow,
    _compare_coefficients,
    _controller,
    _design,
)
from vvtlab.experiments._tf import half_ulp


def _design_claims(eq: str, rows: Sequence[_CoeffRow], slip: dict[str, str], *,
                   converged: bool) -> list[Claim]:
    """Each printed coefficient within 0.5 % or half a unit of its last printed digit (a
    slip's coefficient against its corrected value); the OCC iteration converged."""
    def printed(r: _CoeffRow) -> str:
        why = slip.get(r.label, "")
        return why.split("=", 1)[1].strip() if "=" in why else r.printed

    pairs = [(r.label + (" (slip corrected)" if printed(r) != r.printed else ""), r.got,
              printed(r)) for r in rows]
    return [Claim("OCC iteration converged", vvtlab=float(converged), rule="at_least",
                  bound=1.0, kind="match", reason="a design that did not converge is no design"),
            *coefficient_claims(f"({eq})", pairs, scale=1.0)]


def _design_item(item_id: str, eq: str, num_printed: Sequence[str],
                 den_printed: Sequence[str], slip: dict[str, str]) -> ItemResult:
    setup = THESIS_OCC[eq]
    d = _design(eq)
    rows = _compare_coefficients(_controller(eq), num_printed, den_printed,
                                 setup.printed_sign)
    table: list[tuple[str, ...]] = [("coefficient", f"thesis ({eq})", "vvtlab", "difference %",
                                     "≤ 0.5 %", "within printed digits")]
    bad = []
    values: dict[str, float] = {}
    for r in rows:
        values.update(compared(f"({eq}) {r.label}", float(r.printed), r.got,
                               max(0.005 * abs(float(r.printed)),
                                   half_ulp(r.printed) * (1 + 1e-9))))
        table.append((r.label, r.printed, f"{r.got:.5g}", f"{100 * r.rel:.2f}",
                      "yes" if r.within_half_percent else "no",
                      "yes" if r.within_print else "no"))
        if not (r.within_half_percent or r.within_print) and r.label not in slip:
            bad.append(r.label)
    for label, why in slip.items():
        row = next(r for r in rows if r.label == label)
        corrected = why.split("=", 1)[1].strip() if "=" in why else ""
        if corrected:
            values[f"({eq}) {label}.corrected"] = float(corrected)
            values[f"({eq}) {label}.corrected tolerance"] = max(
                0.005 * abs(float(corrected)), half_ulp(corrected))
            ok = abs(row.got - float(corrected)) <= max(0.005 * abs(float(corrected)),
                                                        half_ulp(corrected))
            if not ok:
                bad.append(label)
    claims = _design_claims(eq, rows, slip, converged=d.converged)
    worst = max((r.rel for r in rows if r.label not in slip), default=0.0)
    n_print = sum(not r.within_half_percent and r.within_print for r in rows)
    q_star = float(np.asarray(d.q).ravel()[0])
    y_out = float(np.asarray(d.Y).ravel()[0])
    vv = (f"OCC iteration, Ȳ = {setup.ybar:g}: q* = {q_star:.4g}, Y = {y_out:.4g}, "
          f"{d.iterations} iterations; largest difference {100 * worst:.2f} % (see table)")
    expl = [f"Design plant ({setup.plant}) as printed, W = {setup.W}, V = {setup.V}, "
            f"R = {setup.R}; Ȳ = {setup.ybar:g} recovered as the round output variance of "
            "the printed design (OCC of §3.3; the thesis never prints Ȳ). "
            f"{n_print} coefficient(s) printed with too few digits for 0.5 % are matched "
            "to their last printed digit."]
    if setup.printed_sign < 0:
        expl.append("The thesis prints this controller with u = −K e (see 'Slips in the thesis "
                    "text'); the table "
                    "compares −K of vvtlab's e → u controller with the print.")
    for label, why in slip.items():
        expl.append(f"{label}: {why}.")
    if bad:
        expl.append("Not matched: " + ", ".join(bad) + ".")
    def poly(cs: Sequence[str]) -> str:
        n = len(cs) - 1
        out = []
        for i, c in enumerate(cs):
            mag = c.lstrip("-").replace("e+0", "e").replace("e+", "e")
            power = f"s^{n - i}" if n - i > 1 else "s" if n - i == 1 else ""
            term = power if mag == "1" and power else f"{mag} {power}".strip()
            sign = "−" if c.startswith("-") else "+"
            out.append((("−" if sign == "−" else "") if i == 0 else f"{sign} ") + term)
        return " ".join(out)

    num, den = (tuple(f"{r.got:.4g}" for r in rows if r.label.startswith(p))
                for p in ("num", "den"))
    printed = f"({poly(list(num_printed))})/({poly(list(den_printed))})"
    vv = f"({poly(list(num))})/({poly(list(den))}); " + vv
    return ItemResult(item_id, thesis=f"K = {printed}", vvtlab=vv,
                      verdict=judge(claims), claims=tuple(claims),
                      explanation=" ".join(expl), table=tuple(table),
                      values={**values, "q*": q_star, "Y": y_out, "iterations": d.iterations,
                              "converged": float(d.converged),
                              "worst coefficient difference %": 100 * worst})


# ---------------------------------------------------------------------------- (4.37)

@reproduction_item("eq4.37")
def item_eq4_37(ctx: ItemContext) -> Sequence[ItemResult]:
    """(4.37): OCC on the EVVT model (4.35), Dp = [0 0 0 1]^T, W = 2, V = 0.01, R = 1."""
    # Printed (4.37), thesis text: K = (-164 s^3 - 3.9e4 s^2 - 2.9e5 s - 2.8e4) /
    # (s^4 + 298.8 s^3 + 1.8e4 s^2 + 3.27e5 s + 3.25e4).
    num, den, _ = PRINTED_CONTROLLERS["4.37"]
    return [_design_item("eq4.37", "4.37", num, den, {})]


# ---------------------------------------------------------------------------- (4.43)

@reproduction_item("eq4.43")
def item_eq4_43(ctx: ItemContext) -> Sequence[ItemResult]:
    """(4.43): OCC on the bench nominal (4.41), W = 1, V = 0.01, R = 1, ×1000 units."""
    # Printed (4.43), thesis text: K = (6.35e4 s^3 + 8.465e5 s^2 + 1e7 s + 6.7e7) /
    # (s^4 + 147.6 s^3 + 6937 s^2 + 8.62e4 s + 8.17e4) rpm/°.
    slip = {"num s^0": "printed 6.7e7 is a slip for 6.7e6 (see 'Slips in the thesis text': the "
            "mantissa matches, "
                       "the exponent is one too large); compared with the corrected = 6.7e6"}
    num, den, _ = PRINTED_CONTROLLERS["4.43"]
    res = _design_item("eq4.43", "4.43", num, den, slip)
    extra = ("The model (4.39)/(4.41) is in °/(1000 rpm) and the printed controller in rpm/°: "
             "vvtlab's controller is multiplied by 1000. (4.41) prints B with five entries "
             "for a four-state model; B = [1 0 0 0]ᵀ is used (see 'Slips in the thesis text').")
    return [ItemResult(res.id, res.thesis, res.vvtlab, res.verdict,
                       res.explanation + " " + extra, res.table, values=res.values,
                       claims=res.claims)]



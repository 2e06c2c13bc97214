"""The reproduction checklist and its item registry (no dependency on the runner).

Item modules (:mod:`vvtlab.experiments._items`) import only this module, and the
runner (:mod:`vvtlab.experiments._reproduce`) imports it too, so items and runner do
not import each other: the runner loads the item package, whose modules register
their functions here with :func:`reproduction_item`.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType
from typing import Any, Literal, get_args

from vvtlab._validate import check_choice, check_real
from vvtlab.experiments._causes import CAUSES, Cause, cause_for
from vvtlab.plants import CALIBRATION_TARGETS, calibration_target_for

__all__ = ["CAUSES", "CHECKLIST", "Cause", "Claim", "ClaimKind", "ClaimRule", "ItemContext",
           "ItemFunction", "ItemResult", "Verdict", "calibration_check", "cause_check", "compared",
           "judge", "reproduction_item"]

Verdict = Literal["match", "better", "holds", "differs", "calibrated"]
_VERDICTS: tuple[str, ...] = get_args(Verdict)
ClaimRule = Literal["within", "relative", "at_most", "at_least"]
_RULES: tuple[str, ...] = get_args(ClaimRule)
ClaimKind = Literal["match", "holds", "better"]
_KINDS: tuple[str, ...] = get_args(ClaimKind)

#: The reproduction checklist (docs/reproduction.md), one entry per item: id -> (chapter, title).
CHECKLIST: dict[str, tuple[int, str]] = {
    "eq2.14": (2, "Open-loop IDs of G1 = 1/(0.3s+1) and G2 = 1/(s²+s+1), Table 2-4 settings"),
    "table2-5": (2, "First-order plant: P, dynamic, PI controllers × general, controller, "
                    "compensator setups"),
    "table2-6": (2, "Second-order plant: P, dynamic, PI controllers × three setups"),
    "eq2.16-2.17": (2, "Higher PRBS order reduces the low-frequency error (PI, compensator)"),
    "fig2-7-phase": (2, "Phase error of the P-controller models beyond the PRBS band, ~20 Hz "
                        "(Fig. 2-7)"),
    "sec2.4.1-approach-b": (2, "Approach (b) of §2.4.1 (plant calculated in continuous time) "
                               "beside approach (a)"),
    "eq3.26": (3, "HIL multi-rate identification at 1000/1500/2000 rpm (Fig. 3-3/3-4)"),
    "fig3-11": (3, "Open-loop static curve of the bench: almost binary (Fig. 3-11)"),
    "table3-2-3-3": (3, "Hydraulic bench identification, Tables 3-2/3-3"),
    "fig3-12": (3, "Identification accuracy over the number of Markov parameters "
                   "(Fig. 3-12)"),
    "fig3-13": (3, "Model-order selection from the data matrix at 1500 rpm (Fig. 3-13)"),
    "table3-3-engine-mode": (3, "The engine-cycle mode (~8 Hz) of the identified bench models "
                                "(Table 3-3)"),
    "fig3-15": (3, "Non-minimum-phase zeros near the engine-cycle frequency at 1000 rpm "
                   "(Fig. 3-15)"),
    "fig3-19": (3, "Identified model family over operating points (Fig. 3-19)"),
    "eq3.27": (3, "Nominal bench model (3.27)"),
    "eq3.34-lpv": (3, "LPV model (3.34) and Table 3-5 rebuilt from the identified family"),
    "eq3.31": (3, "OCC design (3.31) on plant (3.29)"),
    "eq3.32": (3, "OCC with a series integrator (3.32): overshoot (Fig. 3-20)"),
    "eq3.33": (3, "Multi-input OCC design (3.33)"),
    "table3-4": (3, "PI (3.28) vs OCC (3.33) on the bench, eight operating points"),
    "fig3-24-effort": (3, "Control effort of OCC vs PI (and LPV) on bench and dyno "
                          "(Figs 3-24, 3-26, 3-32)"),
    "table3-6-3-7": (3, "LPV design vs fixed designs (Tables 3-6, 3-7)"),
    "table3-6-3-7-settling": (3, "Settling times of OCC vs PI (Tables 3-4, 3-6/3-7, "
                                 "3-10/3-11)"),
    "table3-8-3-9": (3, "Engine dyno identification (Tables 3-8, 3-9)"),
    "eq3.35": (3, "Nominal dyno model (3.35)"),
    "fig3-30": (3, "Dyno nominal model validation: P = 0.1 V/° step, model vs dyno "
                   "(Fig. 3-30)"),
    "eq3.40": (3, "Multi-input OCC design for the dyno (3.40)"),
    "table3-10-3-11": (3, "Dyno PI vs OCC, motoring and combusting (Tables 3-10, 3-11)"),
    "sec3.6.5-oscillation": (3, "OCC's larger steady-state oscillation than PI's (§3.6.5)"),
    "eq4.37": (4, "EVVT OCC design (4.37)"),
    "table4-2": (4, "EVVT SI-HCCI transition tracking error per cycle, 1500/2000 rpm"),
    "table4-3": (4, "EVVT tracking error at 8 and 16 samples per cycle"),
    "sec4.4-max-error": (4, "EVVT maximum tracking error within 1.5° at 4 samples per cycle "
                            "(requirement of §4.8, on Table 4-2 of §4.4)"),
    "table4-4-eq4.39": (4, "EVVT bench closed-loop identification (Table 4-4, (4.39))"),
    "fig4-13": (4, "EVVT bench 7th-order identification with the 1 Hz resonance "
                   "(Fig. 4-13)"),
    "eq4.43": (4, "EVVT bench OCC design (4.43)"),
    "fig4-10-4-11": (4, "EVVT bench P = 80 vs OCC step responses (Fig. 4-10/4-11)"),
    "table4-5": (4, "EVVT closed-loop frequency response (Table 4-5)"),
    "sec4.7": (4, "Oil viscosity caps the EVVT motor speed (§4.7)"),
}


@dataclass(frozen=True)
class Claim:
    """One claim of an item's thesis column, judged from numbers alone.

    ``rule`` says how ``vvtlab`` is judged against ``bound``:

    ``"within"``
        ``|vvtlab - thesis| <= bound`` (an absolute tolerance).
    ``"relative"``
        ``|vvtlab - thesis| <= bound * |thesis|``.
    ``"at_most"`` / ``"at_least"``
        ``vvtlab <= bound`` / ``vvtlab >= bound`` (a count of rows, a ratio, a
        margin; ``thesis`` is then the thesis's own number for the same
        quantity, shown beside, or NaN).

    ``kind`` is what passing means: the numbers ``match`` the printed ones, the
    thesis's conclusion ``holds`` on the virtual hardware, or vvtlab is ``better``
    on the thesis's own metric over the thesis's own range.  ``reason`` says why
    the bound is what it is.  ``calibrated`` marks a number a virtual plant was
    tuned to reach: it is checked (a missed calibration fails) but it is not
    evidence for the thesis's claim; :class:`ItemResult` sets it (and ``quantity``, the
    key of :data:`vvtlab.plants.CALIBRATION_TARGETS`) for every claim the calibration
    registry lists, so no item can forget it.  ``cause`` names, from :data:`CAUSES`, why
    the claim fails where it does (empty for a claim that passes).  A NaN ``vvtlab``
    (never measured, never settled) fails every rule.

    Examples
    --------
    >>> c = Claim("OCC overshoot below PI's, rows of 16", vvtlab=15, rule="at_least",
    ...           bound=14, reason="the thesis: 16/16; two rows may tie within noise")
    >>> c.passes
    True
    >>> judge([c])
    'holds'
    """

    name: str
    vvtlab: float
    rule: ClaimRule
    bound: float
    reason: str
    thesis: float = float("nan")
    kind: ClaimKind = "holds"
    calibrated: bool = False
    cause: Cause | Literal[""] = ""
    quantity: str = ""

    def __post_init__(self) -> None:
        check_choice(self.rule, "Claim: rule", _RULES)
        check_choice(self.kind, "Claim: kind", _KINDS)
        if self.cause:
            check_choice(self.cause, "Claim: cause", CAUSES)
        if self.quantity:
            check_choice(self.quantity, "Claim: quantity", tuple(CALIBRATION_TARGETS))
            object.__setattr__(self, "calibrated", True)
        for arg in ("vvtlab", "bound", "thesis"):
            object.__setattr__(self, arg, check_real(getattr(self, arg), f"Claim: {arg}"))
        if self.rule in ("within", "relative") and not math.isfinite(self.thesis):
            raise ValueError(f"Claim: rule {self.rule!r} needs a finite thesis value "
                             f"({self.name!r})")
        if not math.isfinite(self.bound) or (self.rule in ("within", "relative")
                                             and self.bound < 0):
            raise ValueError(f"Claim: bound must be finite (and >= 0 for a tolerance), got "
                             f"{self.bound!r} ({self.name!r})")
        if not self.reason.strip():
            raise ValueError(f"Claim: reason must say why the bound is {self.bound!r} "
                             f"({self.name!r})")

    @property
    def passes(self) -> bool:
        """Whether ``vvtlab`` satisfies ``rule`` against ``bound`` (False for NaN)."""
        v, t, b = self.vvtlab, self.thesis, self.bound
        if not math.isfinite(v):
            return False
        if self.rule == "within":
            return abs(v - t) <= b
        if self.rule == "relative":
            return abs(v - t) <= b * abs(t)
        return v <= b if self.rule == "at_most" else v >= b

    def _edge(self) -> float:
        """The vvtlab value on the boundary of the passing set (the side above ``thesis``
        for ``within`` / ``relative``)."""
        if self.rule == "within":
            return self.thesis + self.bound
        if self.rule == "relative":
            return self.thesis + self.bound * abs(self.thesis)
        return self.bound

    def moved_outside(self) -> Claim:
        """This claim with ``vvtlab`` just outside its bound (so it fails): what a number
        that must make the verdict ``differs`` looks like.

        Examples
        --------
        >>> c = Claim("rows", vvtlab=16, rule="at_least", bound=15, reason="r")
        >>> c.moved_outside().passes, c.moved_outside().vvtlab < 15
        (False, True)
        """
        edge = self._edge()
        step = 1e-6 * max(1.0, abs(edge), abs(self.bound))
        return replace(self, vvtlab=edge - step if self.rule == "at_least" else edge + step)

    def moved_inside(self) -> Claim:
        """This claim with ``vvtlab`` on its passing side (the thesis's value for a
        tolerance, the bound itself for ``at_most`` / ``at_least``)."""
        inside = self.thesis if self.rule in ("within", "relative") else self.bound
        return replace(self, vvtlab=inside)

    def to_dict(self) -> dict[str, object]:
        """The claim as JSON-ready numbers and words (NaN as None), with ``passes``."""
        out: dict[str, object] = {}
        for k in ("name", "thesis", "vvtlab", "rule", "bound", "kind", "calibrated",
                  "quantity", "cause", "reason"):
            v = getattr(self, k)
            out[k] = None if (isinstance(v, float) and not math.isfinite(v)) or v == "" else v
        out["passes"] = self.passes
        return out

    @classmethod
    def from_dict(cls, d: Mapping[str, object]) -> Claim:
        """The inverse of :meth:`to_dict` (``passes`` is recomputed, not read)."""
        def num(k: str) -> float:
            v = d.get(k)
            return float("nan") if v is None else float(v)  # type: ignore[arg-type]

        return cls(str(d["name"]), vvtlab=num("vvtlab"), rule=d["rule"],  # type: ignore[arg-type]
                   bound=num("bound"), reason=str(d["reason"]), thesis=num("thesis"),
                   kind=d.get("kind", "holds"),  # type: ignore[arg-type]
                   calibrated=bool(d.get("calibrated", False)),
                   cause=d.get("cause") or "",  # type: ignore[arg-type]
                   quantity=str(d.get("quantity") or ""))


def judge(claims: Sequence[Claim]) -> Verdict:
    """An item's verdict from its claims (a pure function of their numbers).

    ``differs`` if any claim fails (a missed calibration target too);
    otherwise ``calibrated`` if every claim is a calibration target; ``better``
    if an evidence claim is of kind ``better``; ``match`` if every evidence
    claim is of kind ``match``; ``holds`` else.

    Examples
    --------
    >>> ok = Claim("DC gain", vvtlab=1.01, thesis=1.0, rule="relative", bound=0.02,
    ...            kind="match", reason="2 %: the identification's noise-free error")
    >>> judge([ok])
    'match'
    >>> judge([ok, Claim("rise s", vvtlab=0.5, rule="at_most", bound=0.3, reason="r")])
    'differs'
    """
    if not claims:
        raise ValueError("judge: claims must not be empty")
    if not all(c.passes for c in claims):
        return "differs"
    evidence = [c for c in claims if not c.calibrated]
    if not evidence:
        return "calibrated"
    if any(c.kind == "better" for c in evidence):
        return "better"
    return "match" if all(c.kind == "match" for c in evidence) else "holds"


@dataclass(frozen=True)
class ItemResult:
    """One reproduced item of the checklist.

    ``table`` is a header row followed by data rows (thesis vs vvtlab side by
    side); ``figures`` are file names relative to the output folder.
    ``values`` holds the item's numbers (what its verdict and its text are
    made of), named ``"<quantity>.thesis"``, ``"<quantity>.vvtlab"``,
    ``"<quantity>.tolerance"`` where a quantity has a printed counterpart
    (:func:`compared`), plain ``"<quantity>"`` otherwise; NaN is a number
    vvtlab could not measure (a step that never settled).  ``claims`` are the
    judged claims of the thesis column (:class:`Claim`); when given, ``verdict``
    must be :func:`judge` of them, so every verdict can be recomputed from the
    numbers in ``summary.json``.  Every claim the calibration registry lists
    (:data:`vvtlab.plants.CALIBRATION_TARGETS`) is flagged ``calibrated`` here, and the
    verdict is then judged again (an item whose evidence is all calibrated is
    ``calibrated``); a claim flagged calibrated that the registry does not list is an
    error (each calibration target is typed once, in the registry).
    """

    id: str
    thesis: str
    vvtlab: str
    verdict: Verdict
    explanation: str = ""
    table: tuple[tuple[str, ...], ...] = ()
    figures: tuple[str, ...] = ()
    seconds: float = 0.0
    values: Mapping[str, float] = field(default_factory=dict)
    claims: tuple[Claim, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "claims", tuple(self.claims))
        if self.claims and self.verdict != judge(self.claims):
            raise ValueError(f"ItemResult {self.id}: verdict {self.verdict!r} is not what its "
                             f"claims give ({judge(self.claims)!r})")
        if self.claims:
            flagged = _flag_calibrated(self.id, self.claims)
            object.__setattr__(self, "claims", flagged)
            object.__setattr__(self, "verdict", judge(flagged))
        if self.verdict not in _VERDICTS:
            raise ValueError(f"ItemResult: verdict must be one of {list(_VERDICTS)}, "
                             f"got {self.verdict!r}")
        if self.id not in CHECKLIST:
            raise ValueError(f"ItemResult: unknown checklist id {self.id!r}")
        vals: dict[str, float] = {}
        for k, v in self.values.items():
            if not isinstance(k, str):
                raise TypeError(f"ItemResult: values must map str to float, got the key {k!r}")
            vals[k] = check_real(v, f"ItemResult: values[{k!r}]")
        object.__setattr__(self, "values", MappingProxyType(vals))


def _flag_calibrated(item_id: str, claims: Sequence[Claim]) -> tuple[Claim, ...]:
    """``claims`` with every claim the calibration registry lists flagged calibrated, and
    every failing claim :data:`vvtlab.experiments._causes.CLAIM_CAUSES` lists given its
    cause."""
    out = []
    for c in claims:
        if not c.passes and not c.cause:
            listed = cause_for(item_id, c.name)
            if listed is not None:
                c = replace(c, cause=listed.cause)
        target = calibration_target_for(item_id, c.name)
        if target is not None:
            c = replace(c, calibrated=True, quantity=target.key)
        elif c.calibrated and not c.quantity:
            raise ValueError(f"ItemResult {item_id}: claim {c.name!r} is flagged calibrated "
                             "but no target of vvtlab.plants.CALIBRATION_TARGETS lists it; "
                             "register the target there")
        out.append(c)
    return tuple(out)


def calibration_check(summary: Sequence[Mapping[str, Any]]) -> list[str]:
    """What is wrong with the calibration flags of a reproduction's ``summary.json``.

    One line per problem: a claim on a registered quantity without the ``calibrated``
    flag, a claim flagged calibrated that neither a target lists nor names a registered
    ``quantity``, and a registered pattern that
    matches no claim of its item (a renamed claim).  Empty when all is well.

    Examples
    --------
    >>> entry = {"id": "fig3-19", "claims": [
    ...     {"name": "DC 60 psi > 45 psi, speeds of 3", "calibrated": False}]}
    >>> "not flagged calibrated" in calibration_check([entry])[0]
    True
    """
    problems = []
    names: dict[str, list[str]] = {}
    for e in summary:
        item = str(e["id"])
        claims: Sequence[Mapping[str, Any]] = e.get("claims") or []
        names[item] = [str(c["name"]) for c in claims]
        for c in claims:
            name = str(c["name"])
            target = calibration_target_for(item, name)
            flagged = bool(c.get("calibrated"))
            if target is not None and not flagged:
                problems.append(f"{item}: claim {name!r} tests the calibrated quantity "
                                f"{target.key!r} but is not flagged calibrated")
            elif target is None and flagged and not c.get("quantity"):
                problems.append(f"{item}: claim {name!r} is flagged calibrated but no "
                                "registered target lists it")
    for t in CALIBRATION_TARGETS.values():
        for item, pattern in t.claims:
            if item in names and not any(re.match(pattern, n) for n in names[item]):
                problems.append(f"{item}: the pattern {pattern!r} of target {t.key!r} "
                                "matches no claim")
    return problems


def cause_check(summary: Sequence[Mapping[str, Any]]) -> list[str]:
    """The failing claims of a reproduction's ``summary.json`` that name no cause of
    :data:`CAUSES` (one line each; empty when every failure is explained).

    Examples
    --------
    >>> cause_check([{"id": "eq3.27", "claims": [{"name": "x", "passes": False}]}])
    ["eq3.27: failing claim 'x' names no cause"]
    """
    return [f"{e['id']}: failing claim {c['name']!r} names no cause"
            for e in summary for c in (e.get("claims") or [])
            if not c.get("passes") and c.get("cause") not in CAUSES]


def compared(quantity: str, thesis: float, vvtlab: float,
             tolerance: float | None = None) -> dict[str, float]:
    """The values of one compared quantity: ``quantity.thesis``, ``.vvtlab`` and, where a
    verdict rule gives one, ``.tolerance`` (the largest ``|vvtlab - thesis|`` that matches).

    Examples
    --------
    >>> compared("DC gain", 0.725, 1.002)
    {'DC gain.thesis': 0.725, 'DC gain.vvtlab': 1.002}
    """
    out = {f"{quantity}.thesis": float(thesis), f"{quantity}.vvtlab": float(vvtlab)}
    if tolerance is not None:
        out[f"{quantity}.tolerance"] = float(tolerance)
    return out


@dataclass(frozen=True)
class ItemContext:
    """What an item function gets: where to put figures and tables."""

    out_dir: Path
    figures: bool = True
    seed: int = 0

    def path(self, name: str) -> Path:
        return self.out_dir / name


ItemFunction = Callable[[ItemContext], Sequence[ItemResult]]
_REGISTRY: dict[str, ItemFunction] = {}


def reproduction_item(*ids: str) -> Callable[[ItemFunction], ItemFunction]:
    """Register a function producing the items ``ids`` of :data:`CHECKLIST`."""
    for i in ids:
        if i not in CHECKLIST:
            raise ValueError(f"reproduction_item: unknown checklist id {i!r}")

    def deco(func: ItemFunction) -> ItemFunction:
        for i in ids:
            _REGISTRY[i] = func
        return func

    return deco

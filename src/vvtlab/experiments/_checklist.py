"""The reproduction checklist and its item registry (no dependency on the runner).

Item modules (:mod:`vvtlab.experiments._items`) import only this module, and the
runner (:mod:`vvtlab.experiments._reproduce`) imports it too, so items and runner do
not import each other: the runner loads the item package, whose modules register
their functions here with :func:`reproduction_item`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Literal, get_args

__all__ = ["CHECKLIST", "ItemContext", "ItemFunction", "ItemResult", "Verdict", "compared",
           "reproduction_item"]

Verdict = Literal["match", "better", "holds", "differs"]
_VERDICTS: tuple[str, ...] = get_args(Verdict)

#: The reproduction checklist (docs/reproduction.md), one entry per item: id -> (chapter, title).
CHECKLIST: dict[str, tuple[int, str]] = {
    "eq2.14": (2, "Open-loop IDs of G1 = 1/(0.3s+1) and G2 = 1/(s²+s+1), Table 2-4 settings"),
    "table2-5": (2, "First-order plant: P, dynamic, PI controllers × general, controller, "
                    "compensator setups"),
    "table2-6": (2, "Second-order plant: P, dynamic, PI controllers × three setups"),
    "eq2.16-2.17": (2, "Higher PRBS order reduces the low-frequency error (PI, compensator)"),
    "eq3.26": (3, "HIL multi-rate identification at 1000/1500/2000 rpm (Fig. 3-3/3-4)"),
    "table3-2-3-3": (3, "Hydraulic bench identification, Tables 3-2/3-3"),
    "fig3-19": (3, "Identified model family over operating points (Fig. 3-19)"),
    "eq3.27": (3, "Nominal bench model (3.27)"),
    "eq3.31": (3, "OCC design (3.31) on plant (3.29)"),
    "eq3.32": (3, "OCC with a series integrator (3.32): overshoot (Fig. 3-20)"),
    "eq3.33": (3, "Multi-input OCC design (3.33)"),
    "table3-4": (3, "PI (3.28) vs OCC (3.33) on the bench, eight operating points"),
    "table3-6-3-7": (3, "LPV design vs fixed designs (Tables 3-6, 3-7)"),
    "table3-8-3-9": (3, "Engine dyno identification (Tables 3-8, 3-9)"),
    "eq3.35": (3, "Nominal dyno model (3.35)"),
    "eq3.40": (3, "Multi-input OCC design for the dyno (3.40)"),
    "table3-10-3-11": (3, "Dyno PI vs OCC, motoring and combusting (Tables 3-10, 3-11)"),
    "eq4.37": (4, "EVVT OCC design (4.37)"),
    "table4-2": (4, "EVVT SI-HCCI transition tracking error per cycle, 1500/2000 rpm"),
    "table4-3": (4, "EVVT tracking error at 8 and 16 samples per cycle"),
    "table4-4-eq4.39": (4, "EVVT bench closed-loop identification (Table 4-4, (4.39))"),
    "eq4.43": (4, "EVVT bench OCC design (4.43)"),
    "fig4-10-4-11": (4, "EVVT bench P = 80 vs OCC step responses (Fig. 4-10/4-11)"),
    "table4-5": (4, "EVVT closed-loop frequency response (Table 4-5)"),
    "sec4.7": (4, "Oil viscosity caps the EVVT motor speed (§4.7)"),
}



@dataclass(frozen=True)
class ItemResult:
    """One reproduced item of the checklist.

    ``table`` is a header row followed by data rows (thesis vs vvtlab side by
    side); ``figures`` are file names relative to the output folder.
    ``values`` holds the item's numbers (what its verdict and its text are
    made of), named ``"<quantity>.thesis"``, ``"<quantity>.vvtlab"``,
    ``"<quantity>.tolerance"`` where a quantity has a printed counterpart
    (:func:`compared`), plain ``"<quantity>"`` otherwise; NaN is a number
    vvtlab could not measure (a step that never settled).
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

    def __post_init__(self) -> None:
        if self.verdict not in _VERDICTS:
            raise ValueError(f"ItemResult: verdict must be one of {list(_VERDICTS)}, "
                             f"got {self.verdict!r}")
        if self.id not in CHECKLIST:
            raise ValueError(f"ItemResult: unknown checklist id {self.id!r}")
        vals: dict[str, float] = {}
        for k, v in self.values.items():
            if not isinstance(k, str) or isinstance(v, bool) or not isinstance(
                    v, (int, float)):
                raise TypeError(f"ItemResult: values must map str to float, got {k!r}: {v!r}")
            vals[k] = float(v)
        object.__setattr__(self, "values", MappingProxyType(vals))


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

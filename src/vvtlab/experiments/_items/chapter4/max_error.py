"""Item sec4.4-max-error: the OCC with feedforward keeps the tracking error within 1.5°
at 4 samples per cycle (the requirement is stated in the conclusion §4.8; the errors are
Table 4-2's, §4.4).

Numbers: the Table 4-2 runs themselves (:func:`~.transitions.table4_2_numbers`,
cached, not rerun).  The thesis's evidence is Table 4-2, the error at the end of each
engine cycle, so the claim is judged on those four errors at both speeds; the largest
|phase - reference| within the four cycles is shown beside them (not judged: the
thesis prints no such number).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from vvtlab._thesis_data import TABLE_4_2
from vvtlab.experiments._checklist import (
    Claim,
    ItemContext,
    ItemResult,
    compared,
    judge,
    reproduction_item,
)
from vvtlab.experiments._items.chapter4.transitions import TIMING, table4_2_numbers

__all__ = ["MaxError", "max_error_claims", "max_error_numbers"]

#: The requirement stated in §4.8 (conclusion of chapter 4), °CA.
REQUIREMENT = 1.5
_SPEEDS = (1500, 2000)
_LOOP = "OCC w/ ff"


@dataclass(frozen=True)
class MaxError:
    """Largest |end-of-cycle error| of OCC w/ ff at 4 samples/cycle per speed (thesis
    timing and same tick), the thesis's own from Table 4-2, and the peak |error|."""

    end_of_cycle: dict[int, float]
    same_tick: dict[int, float]
    thesis: dict[int, float]
    peak: dict[int, float]


def max_error_numbers(seed: int = 0) -> MaxError:
    nums = table4_2_numbers(seed)
    return MaxError(
        {rpm: max(abs(e) for e in nums.runs[rpm, _LOOP].errors) for rpm in _SPEEDS},
        {rpm: max(abs(e) for e in nums.same_tick[rpm, _LOOP].errors) for rpm in _SPEEDS},
        {rpm: max(abs(e) for e in TABLE_4_2[rpm][_LOOP]) for rpm in _SPEEDS},
        {rpm: nums.runs[rpm, _LOOP].peak for rpm in _SPEEDS})


def max_error_claims(nums: MaxError) -> tuple[Claim, ...]:
    """At each speed: the largest end-of-cycle |error| of OCC w/ ff is at most 1.5°."""
    return tuple(Claim(f"OCC w/ ff max |end-of-cycle error| at 4 samples/cycle, {rpm} rpm (°)",
                       vvtlab=nums.end_of_cycle[rpm], thesis=nums.thesis[rpm], rule="at_most",
                       bound=REQUIREMENT,
                       reason="the thesis's requirement itself (§4.8: less than 1.5°), "
                              "no tolerance added; judged on Table 4-2's metric")
                 for rpm in _SPEEDS)


def _text(nums: MaxError, claims: Sequence[Claim]) -> str:
    fails = [rpm for rpm, c in zip(_SPEEDS, claims, strict=True) if not c.passes]
    verdict = ("holds at both speeds" if not fails else
               "fails at " + " and ".join(f"{r} rpm" for r in fails))
    return (
        f"Read on Table 4-2's metric (the error at the end of each of the 4 cycles of the "
        f"SI-HCCI transition), OCC w/ ff at 4 samples/cycle with the thesis's timing "
        f"({TIMING}): the requirement {verdict}. Largest |error|: " + ", ".join(
            f"{rpm} rpm {nums.end_of_cycle[rpm]:.2f}° (thesis {nums.thesis[rpm]:.1f}°, same "
            f"tick {nums.same_tick[rpm]:.2f}°)" for rpm in _SPEEDS) + ". "
        "At 2000 rpm the ramp of the first cycle is 4/3 as fast as at 1500 rpm and the loop "
        "(vvtlab's (4.37) design, τ = 0.005 s feedforward) ends it with a larger lag than the "
        f"print's ({nums.end_of_cycle[2000] - nums.thesis[2000]:+.2f}° from it: within "
        "table4-2's 1° tolerance for an entry, but the requirement has no tolerance). "
        "Between the cycle ends the "
        "error is larger (peak |phase − reference| " + ", ".join(
            f"{nums.peak[rpm]:.2f}° at {rpm} rpm" for rpm in _SPEEDS) + ", at the ramp "
        "corners); the thesis prints no such number, so it is shown, not judged.")


@reproduction_item("sec4.4-max-error")
def item_sec4_4_max_error(ctx: ItemContext) -> Sequence[ItemResult]:
    """§4.8's requirement on Table 4-2 (§4.4): maximum tracking error within 1.5° at 4
    samples per cycle."""
    nums = max_error_numbers(ctx.seed)
    claims = max_error_claims(nums)
    values: dict[str, float] = {"requirement": REQUIREMENT}
    rows: list[tuple[str, ...]] = [("rpm", "thesis max |e|", "vvtlab max |e|",
                                    "vvtlab same tick", "vvtlab peak in the cycles")]
    for rpm in _SPEEDS:
        values.update(compared(f"max |end-of-cycle error| {rpm} rpm", nums.thesis[rpm],
                               nums.end_of_cycle[rpm]))
        values[f"max |end-of-cycle error| {rpm} rpm, same tick"] = nums.same_tick[rpm]
        values[f"peak |error| {rpm} rpm"] = nums.peak[rpm]
        rows.append((str(rpm), f"{nums.thesis[rpm]:.1f}", f"{nums.end_of_cycle[rpm]:.2f}",
                     f"{nums.same_tick[rpm]:.2f}", f"{nums.peak[rpm]:.2f}"))
    return [ItemResult(
        "sec4.4-max-error",
        thesis=f"OCC w/ ff within {REQUIREMENT:g}° at 4 samples/cycle (Table 4-2: at most "
               + ", ".join(f"{nums.thesis[r]:.1f}° at {r} rpm" for r in _SPEEDS) + ")",
        vvtlab="max |end-of-cycle error| " + ", ".join(
            f"{nums.end_of_cycle[r]:.2f}° at {r} rpm" for r in _SPEEDS),
        verdict=judge(claims), explanation=_text(nums, claims), table=tuple(rows),
        values=values, claims=claims)]

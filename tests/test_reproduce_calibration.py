"""The calibration registry (issue 23): every claim on a quantity a virtual plant was tuned
to reach is flagged calibrated by construction, a planted unflagged one is caught, and
docs/plants.md carries the registry as it is."""

from __future__ import annotations

from pathlib import Path

import pytest

from vvtlab.experiments import Claim, ItemResult, judge
from vvtlab.experiments._checklist import calibration_check
from vvtlab.plants import CALIBRATION_TARGETS, calibration_markdown, plant_names

REPO = Path(__file__).resolve().parents[1]

# the three claims of item fig3-19, as that item names them: all three test quantities
# the hydraulic bench is built from (Table 3-3 at 60 psi, (3.27) at 45 psi, Table 3-5)
_FIG319 = ("DC 60 psi > 45 psi, speeds of 3",
           "natural-frequency spread over the family, max/min",
           "models whose pole pair is complex/real as the thesis's at that pressure")


def _claim(name: str, **kw: object) -> Claim:
    return Claim(name, vvtlab=3.0, rule="at_least", bound=3.0, reason="planted", **kw)


def test_a_planted_unflagged_claim_on_a_registered_quantity_is_reported() -> None:
    entry = {"id": "fig3-19", "claims": [_claim(n, calibrated=True).to_dict()
                                          for n in _FIG319]}
    assert calibration_check([entry]) == []
    # plant one: the spread claim without the flag (what an item author could forget)
    entry["claims"][1]["calibrated"] = False
    problems = calibration_check([entry])
    assert len(problems) == 1
    assert "natural-frequency spread" in problems[0]
    assert "hydraulic-60psi-model" in problems[0] and "not flagged" in problems[0]


def test_a_renamed_claim_leaves_its_registered_pattern_unmatched() -> None:
    entry = {"id": "fig3-19", "claims": [_claim(n, calibrated=True).to_dict()
                                          for n in _FIG319[:2]]}
    problems = calibration_check([entry])
    assert len(problems) == 1 and "matches no claim" in problems[0]


def test_item_result_flags_registered_claims_and_judges_again() -> None:
    claims = [_claim(n) for n in _FIG319]
    assert judge(claims) == "holds"   # as the item computes it, unflagged
    res = ItemResult("fig3-19", thesis="t", vvtlab="v", verdict=judge(claims), claims=claims)
    assert all(c.calibrated for c in res.claims)
    assert [c.quantity for c in res.claims] == ["hydraulic-gain-by-pressure",
                                                "hydraulic-60psi-model",
                                                "hydraulic-60psi-model"]
    assert res.verdict == "calibrated"
    # one evidence claim beside them keeps the item's own verdict
    extra = _claim("an evidence claim")
    res2 = ItemResult("fig3-19", thesis="t", vvtlab="v", verdict=judge([*claims, extra]),
                      claims=[*claims, extra])
    assert res2.verdict == "holds" and not res2.claims[-1].calibrated
    # a failing calibrated claim still makes the item differ
    bad = [_claim(_FIG319[0]).moved_outside(), *claims[1:]]
    assert ItemResult("fig3-19", thesis="t", vvtlab="v", verdict=judge(bad),
                      claims=bad).verdict == "differs"


def test_a_calibrated_flag_the_registry_does_not_list_is_an_error() -> None:
    c = _claim("a number tuned somewhere", calibrated=True)
    with pytest.raises(ValueError, match="CALIBRATION_TARGETS"):
        ItemResult("fig3-19", thesis="t", vvtlab="v", verdict=judge([c]), claims=[c])
    with pytest.raises(ValueError, match="Claim: quantity"):
        _claim("x", quantity="no-such-target")


def test_claim_cause_is_one_of_the_fixed_set_and_round_trips() -> None:
    c = _claim("x", cause="thesis inconsistency")
    back = Claim.from_dict(c.to_dict())
    assert back.cause == "thesis inconsistency" and back.to_dict() == c.to_dict()
    with pytest.raises(ValueError, match="Claim: cause"):
        _claim("x", cause="bad luck")


def test_registry_entries_name_real_plants_and_checklist_items() -> None:
    from vvtlab.experiments import CHECKLIST

    for t in CALIBRATION_TARGETS.values():
        assert t.plant in plant_names(), t.key
        assert t.quantity and t.source and t.parameter and t.round, t.key
        assert t.claims and all(item in CHECKLIST for item, _ in t.claims), t.key


def test_docs_plants_carries_the_registry() -> None:
    text = (REPO / "docs" / "plants.md").read_text(encoding="utf-8")
    begin, end = "<!-- calibration registry: begin -->", "<!-- calibration registry: end -->"
    assert begin in text and end in text
    block = text.split(begin, 1)[1].split(end, 1)[0].strip("\n") + "\n"
    assert block == calibration_markdown(), (
        "docs/plants.md's calibration table differs from vvtlab.plants.CALIBRATION_TARGETS; "
        "paste vvtlab.plants.calibration_markdown() between the markers")

"""Items table4-2, table4-3 (thesis timing) and sec4.4-max-error (issue 13).

The items are called directly (figures off); their simulations are cached, so the
three items cost one set of SI-HCCI runs (~1-2 s).
"""

from __future__ import annotations

import dataclasses
import math

import pytest

from vvtlab.experiments._checklist import Claim, ItemContext, judge
from vvtlab.experiments._items.chapter4 import max_error, transitions


@pytest.fixture(scope="module")
def items(tmp_path_factory):
    ctx = ItemContext(tmp_path_factory.mktemp("ch4c"), figures=False, seed=0)
    return {r.id: r for f in (transitions.item_table4_2, transitions.item_table4_3,
                              max_error.item_sec4_4_max_error) for r in f(ctx)}


def test_verdicts_are_their_claims(items) -> None:
    for r in items.values():
        assert r.claims and r.verdict == judge(r.claims)
        again = tuple(Claim.from_dict(c.to_dict()) for c in r.claims)
        assert judge(again) == r.verdict                   # recomputable from summary.json


def test_table4_2_with_thesis_timing_lands_on_spec_values(items) -> None:
    # SPEC §4.2 (verified on the linear model (4.35), sample used one tick after it is
    # taken): 1500 rpm PD +2.9 +2.0 +1.0 0.0, PD w/ ff +1.3 -0.6 -1.4 -1.5, OCC w/ ff
    # +0.2 -0.7 -0.8 -0.8.  The physics model with its cam torque is within 0.3° of them.
    spec = {"PD": (2.9, 2.0, 1.0, 0.0), "PD w/ ff": (1.3, -0.6, -1.4, -1.5),
            "OCC w/ ff": (0.2, -0.7, -0.8, -0.8)}
    nums = transitions.table4_2_numbers(0)
    for n, row in spec.items():
        got = nums.runs[1500, n].errors
        assert max(abs(a - b) for a, b in zip(got, row, strict=True)) <= 0.3, (n, got)
    # the same-tick loop is a different loop (issue 13: PD +4.2 +2.8 +1.4 0.0 there)
    assert nums.same_tick[1500, "PD"].errors[0] == pytest.approx(4.2, abs=0.1)
    v = items["table4-2"].values
    assert v["error OCC w/ ff 1500 rpm cycle 1.tolerance"] == transitions.ENTRY_TOL
    # the reason for the timing: the print is twice as close with it (0.42° vs 0.85°)
    assert (v["mean |vvtlab - thesis| entries"]
            < 0.6 * v["mean |vvtlab - thesis| entries, same tick"])


def test_table4_2_verdict_flips_when_the_pd_row_is_moved(items) -> None:
    r = items["table4-2"]
    failed = [c for c in r.claims if not c.passes]
    assert {c.name for c in failed} <= {f"error PD 2000 rpm cycle {i}" for i in range(1, 5)}
    fixed = [dataclasses.replace(c, vvtlab=c.thesis) if not c.passes else c for c in r.claims]
    assert judge(fixed) == "holds"                         # entries match, conclusion holds
    lowest = next(c for c in r.claims if c.name.startswith("OCC w/ ff mean |e|"))
    assert lowest.passes and judge([dataclasses.replace(lowest, vvtlab=0.01)]) == "differs"


def test_table4_3_trend_comes_back_with_thesis_timing(items) -> None:
    # issue 13: with one tick of delay OCC+ff 0.61 -> 0.42 -> 0.50 (thesis 0.80 -> 0.35 ->
    # 0.42); with the sample used at the same tick the trend is the opposite.
    v = items["table4-3"].values
    occ = [v[f"mean |e| OCC w/ ff {e}/cycle.vvtlab"] for e in (4, 8, 16)]
    assert occ == pytest.approx([0.61, 0.42, 0.50], abs=0.03)
    same = [v[f"mean |e| OCC w/ ff {e}/cycle, same tick"] for e in (4, 8, 16)]
    assert same[0] < same[1] < same[2]
    claims = {c.name: c for c in items["table4-3"].claims}
    for n in ("PD w/ ff", "OCC w/ ff"):
        assert claims[f"{n}: mean |e| at 8 minus at 4 samples/cycle (°)"].passes
        assert claims[f"{n}: fall of mean |e| from 8 to 16 samples/cycle (°)"].passes
    # the PD loop without feedforward is the reasoned difference
    assert not claims["PD: mean |e| at 8 minus at 4 samples/cycle (°)"].passes
    assert "PD loop without feedforward" in items["table4-3"].explanation


def test_sec4_4_uses_table4_2_runs_and_judges_the_requirement(items) -> None:
    nums = transitions.table4_2_numbers(0)
    misses = transitions.transition_run.cache_info().misses
    me = max_error.max_error_numbers(0)
    assert transitions.transition_run.cache_info().misses == misses   # cached, not rerun
    for rpm in (1500, 2000):
        runs = nums.runs[rpm, "OCC w/ ff"]
        assert me.end_of_cycle[rpm] == max(abs(e) for e in runs.errors)
    # thesis: Table 4-2's OCC w/ ff column peaks at 1.0° (1500) and 1.3° (2000)
    assert me.thesis == {1500: 1.0, 2000: 1.3}
    # issue 13: same-tick OCC+ff reaches +2.25° at 2000 rpm
    assert me.same_tick[2000] == pytest.approx(2.25, abs=0.02)
    r = items["sec4.4-max-error"]
    assert [c.bound for c in r.claims] == [1.5, 1.5]
    ok = dataclasses.replace(me, end_of_cycle={1500: 1.0, 2000: 1.4})
    assert judge(max_error.max_error_claims(ok)) == "holds"
    bad = dataclasses.replace(me, end_of_cycle={1500: 1.0, 2000: 1.6})
    assert judge(max_error.max_error_claims(bad)) == "differs"
    assert r.verdict == ("holds" if me.end_of_cycle[2000] <= 1.5 else "differs")
    assert math.isfinite(r.values["peak |error| 2000 rpm"])

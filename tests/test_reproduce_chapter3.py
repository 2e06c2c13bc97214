"""Thesis reproduction, chapter 3: summary.json has every item, verdicts are valid and
explained, and the identification/design items that must match do match (on the numbers).

One run of ``reproduce("chapter3")`` (module-scoped fixture, ~40 s on an idle 2-core
machine, up to ~100 s when the machine is shared); the numbers are read back from each
item's ``values`` in the summary.json the run wrote (issue 12), not from table text.
"""

from __future__ import annotations

import json

import pytest

from vvtlab.experiments import CHECKLIST, reproduce

CH3 = [i for i, (ch, _) in CHECKLIST.items() if ch == 3]
VERDICTS = {"match", "better", "holds", "differs", "calibrated"}


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory):
    out = tmp_path_factory.mktemp("chapter3")
    res = reproduce("chapter3", out, figures=False, seed=0)
    summary = json.loads((out / "summary.json").read_text())
    return out, res, {e["id"]: e for e in summary}


def _values(summary, item: str) -> dict[str, float]:
    return summary[item]["values"]


def test_summary_has_every_chapter3_item_with_a_valid_verdict(run):
    out, res, summary = run
    assert set(summary) == set(CH3)
    for item in CH3:
        e = summary[item]
        assert e["verdict"] in VERDICTS, item
        assert e["thesis"] and e["vvtlab"], item
        assert e["vvtlab"] != "error", (item, e["explanation"])
        assert e["values"], item
        if e["verdict"] == "differs":
            assert len(e["explanation"]) > 40, item
    assert (out / "report.md").is_file() and (out / "report.html").is_file()
    assert res.counts["differs"] == sum(e["verdict"] == "differs" for e in summary.values())


def test_printed_designs_match_coefficient_by_coefficient(run):
    _, _, summary = run
    # each printed coefficient of (3.31), (3.32), (3.33), (3.40) with vvtlab's and the
    # design tolerance (0.5 % or, for 2-digit prints such as 1.1e4, half a unit of the last
    # printed digit)
    for item in ("eq3.31", "eq3.32", "eq3.33", "eq3.40"):
        # (3.31), (3.32) also carry Fig. 3-20's conclusion (a judged claim): "holds"
        assert summary[item]["verdict"] == ("holds" if item in ("eq3.31", "eq3.32")
                                            else "match"), item
        assert all(c["passes"] for c in summary[item]["claims"]), item
        v = _values(summary, item)
        coefs = [k[:-len(".thesis")] for k in v if k.startswith("(") and k.endswith(".thesis")]
        assert len(coefs) >= 5
        for c in coefs:
            assert abs(v[f"{c}.vvtlab"] - v[f"{c}.thesis"]) <= v[f"{c}.tolerance"], (item, c)
    v = _values(summary, "eq3.32")
    # (3.32) as printed (u = -K e): numerator -(239.9 s² + 2751 s + 1.1e4); 1.1e4 is matched
    # to its printed digit (half a unit: 500), not to 0.5 %
    assert v["(3.32) num s^0.thesis"] == -1.1e4 and v["(3.32) num s^0.tolerance"] == \
        pytest.approx(500.0)
    assert _values(summary, "eq3.31")["(3.31) den s^0.thesis"] == 8582.0
    # Fig. 3-20: (3.32) overshoots much more than (3.33) on (3.29)
    assert v["step overshoot % (3.29)"] > _values(summary, "eq3.33")["step overshoot % (3.29)"]


def test_hil_dc_gains_better_than_thesis(run):
    _, _, summary = run
    # issue 23: Fig. 3-4's delay rising with the cam period is judged too and fails
    # (cause: identification); every DC-gain claim is still 'better'
    claims = summary["eq3.26"]["claims"]
    failing = [c for c in claims if not c["passes"]]
    assert [c["name"][:24] for c in failing] == ["mean extra delay over 0."]
    assert failing[0]["cause"] == "identification"
    assert all(c["passes"] and c["kind"] == "better" for c in claims if "DC gain" in c["name"])
    assert summary["eq3.26"]["verdict"] == "differs"
    v = _values(summary, "eq3.26")
    # (3.26): 768.6/1060.7, 1339/1664.5, 1911.6/2140.2 (printed coefficients)
    for rpm, printed in (("1000", 0.725), ("1500", 0.804), ("2000", 0.893)):
        thesis, ours = v[f"DC gain {rpm} rpm.thesis"], v[f"DC gain {rpm} rpm.vvtlab"]
        assert thesis == pytest.approx(printed, abs=1e-3)
        assert v[f"DC gain {rpm} rpm.true"] == 1.0   # truth (3.25): DC 1
        assert ours == pytest.approx(1.0, abs=0.05)
        assert abs(ours - 1) < abs(thesis - 1)


def test_bench_identification_method_recovers_the_linearized_bench(run):
    _, _, summary = run
    v = _values(summary, "table3-2-3-3")
    for key in ("1000 rpm", "1500 rpm"):
        truth = v[f"DC gain {key}.linearization"]
        # the virtual bench is calibrated to Table 3-3's 2nd-order rows (592.2/16.7,
        # 1582/34.82)
        assert truth == pytest.approx(v[f"DC gain 2nd order {key}.thesis"], rel=1e-3)
        # the ID method on the bench's linear model (no quantization): DC within 2 %
        assert v[f"DC gain {key}.linearization identified"] == pytest.approx(truth, rel=0.02)
        # the nonlinear virtual bench: lower DC gain, but within 20 %
        assert 0.8 * truth < v[f"DC gain 2nd order {key}.vvtlab"] <= 1.02 * truth


def test_bench_step_tests_occ_overshoot_below_pi(run):
    _, _, summary = run
    v = _values(summary, "table3-4")
    rows = [k[len("overshoot PI "):-len(".vvtlab")] for k in v
            if k.startswith("overshoot PI ") and k.endswith(".vvtlab")]
    assert len(rows) == 16 and v["rows"] == 16
    n_less = sum(v[f"overshoot OCC {r}.vvtlab"] < v[f"overshoot PI {r}.vvtlab"] for r in rows)
    assert n_less == v["rows OCC overshoot < PI.vvtlab"]
    # Table 3-4 as printed: the OCC overshoots less than the PI in 15 of 16 rows
    assert v["rows OCC overshoot < PI.thesis"] == 15 == sum(
        v[f"overshoot OCC {r}.thesis"] < v[f"overshoot PI {r}.thesis"] for r in rows)
    if summary["table3-4"]["verdict"] == "holds":
        assert n_less == 16


def test_dyno_rows_and_table_3_9_subscripts(run):
    _, _, summary = run
    v = _values(summary, "table3-8-3-9")
    # Table 3-9 as printed, keyed by subscript (SPEC §9): DC = n0 / a0
    expect = {("intake", "1200"): 911 / 34.4, ("exhaust", "1200"): 675 / 20.2,
              ("intake", "1500"): 1191 / 46.1, ("exhaust", "1500"): 954 / 25.8}
    for (phaser, rpm), dc in expect.items():
        assert v[f"DC gain {phaser} {rpm} rpm.thesis"] == pytest.approx(dc, rel=1e-9)
    v = _values(summary, "table3-10-3-11")
    assert v["rows"] == 16
    assert sum(k.startswith("overshoot PI ") and k.endswith(".thesis") for k in v) == 16
    assert summary["eq3.35"]["verdict"] in VERDICTS
    # (3.35) as printed: 900.4 / 31.68
    assert _values(summary, "eq3.35")["DC gain.thesis"] == pytest.approx(900.4 / 31.68)


def test_items_sharing_a_failing_experiment_each_report_the_error(monkeypatch, tmp_path):
    # the three bench-identification items share the PRBS runs; if they raise, every one
    # of them is reported (verdict differs with the error), the others are not hidden
    from vvtlab.experiments import _reproduce as rp
    from vvtlab.experiments._items.chapter3 import bench_identification

    def boom(*args, **kwargs):
        raise ValueError("simulated failure")

    bench = ("table3-2-3-3", "fig3-19", "eq3.27")
    rp._load_items()
    monkeypatch.setattr(bench_identification, "_bench_prbs", boom)
    monkeypatch.setattr(rp, "_REGISTRY", {i: rp._REGISTRY[i] for i in bench})
    res = reproduce("chapter3", tmp_path, figures=False)
    by_id = {r.id: r for r in res.items}
    assert set(by_id) == set(CH3)
    for i in bench:
        assert by_id[i].verdict == "differs" and "simulated failure" in by_id[i].explanation
    assert "not reproduce" in by_id["eq3.26"].explanation


def test_every_verdict_is_judged_from_claims_that_can_flip(run, claims_check):
    claims_check(list(run[2].values()))


def test_issue_13_chapter3_verdicts_read_as_the_numbers_say(run):
    _, _, summary = run

    def claim(item, start):
        return next(c for c in summary[item]["claims"] if c["name"].startswith(start))

    # Table 3-3: the engine-cycle mode and the order-selection gap (thesis: after state 1)
    t33 = summary["table3-2-3-3"]
    assert t33["verdict"] == "differs"
    assert not claim("table3-2-3-3", "full-order fits with an engine-cycle mode")["passes"]
    assert claim("table3-2-3-3", "1500 rpm: largest singular-value gap")["thesis"] == 1.0
    assert claim("table3-2-3-3", "1000 rpm: bench linearization")["calibrated"]
    # Fig. 3-19: the pressure ordering and the pole spread are built into the bench (its
    # 60 psi models are Table 3-3's, its 45 psi model (3.27)): all calibrated (issue 23)
    assert claim("fig3-19", "DC 60 psi > 45 psi")["calibrated"]
    assert claim("fig3-19", "natural-frequency spread")["calibrated"]
    assert summary["fig3-19"]["verdict"] == "calibrated"
    # (3.27): the identified DC gain is 13.7 % low, beyond the 10 % every identification
    # item uses (Fig. 3-17/3-18's validation), so the item differs
    dc = claim("eq3.27", "(3.27) DC gain")
    assert dc["bound"] == 0.1 and not dc["passes"] and summary["eq3.27"]["verdict"] == "differs"



def test_calibration_flags_follow_the_registry_and_each_failure_names_a_cause(run) -> None:
    # issue 23: every claim on a quantity of vvtlab.plants.CALIBRATION_TARGETS is flagged
    # (none else), and every failing claim names its cause
    from vvtlab.experiments._checklist import calibration_check, cause_check

    summary = list(run[2].values())
    assert calibration_check(summary) == [] and cause_check(summary) == []

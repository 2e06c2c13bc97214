"""Thesis reproduction, chapter 4 (issue 6): one run of ``reproduce("chapter4")``.

The run takes ~20-40 s on the 2-core CI machine (the bench identification of
Table 4-4 is most of it), so it runs once per module.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from vvtlab.experiments._reproduce import CHECKLIST, reproduce

CH4 = [i for i, (ch, _) in CHECKLIST.items() if ch == 4]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("chapter4")
    res = reproduce("chapter4", out, figures=False, seed=0)
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    return res, {e["id"]: e for e in summary}, out


def _values(summary, item_id):
    return summary[item_id]["values"]


def test_summary_has_every_chapter4_item_with_valid_verdicts(run):
    res, summary, out = run
    assert set(summary) == set(CH4)
    for item_id, e in summary.items():
        assert e["verdict"] in ("match", "better", "holds", "differs", "calibrated"), item_id
        assert e["vvtlab"] not in ("error", "not reproduced"), (item_id, e["explanation"])
        assert e["thesis"] and e["vvtlab"] and e["values"]
        if e["verdict"] == "differs":
            assert len(e["explanation"]) > 80, item_id
    # figures=False: nothing drawn
    assert not (out / "figures").exists()
    assert all(not r.figures for r in res.items)
    report = (out / "report.md").read_text(encoding="utf-8")
    for item_id in CH4:
        assert f"### {item_id}" in report


@pytest.mark.parametrize(("item_id", "slip"), [("eq4.37", ()), ("eq4.43", ("num s^0",))])
def test_design_items_match_printed_coefficients(run, item_id, slip):
    # Printed controllers (thesis text): (4.37) K = (-164 s^3 - 3.9e4 s^2 - 2.9e5 s - 2.8e4)/
    # (s^4 + 298.8 s^3 + 1.8e4 s^2 + 3.27e5 s + 3.25e4) (u = -K e); (4.43) K = (6.35e4 s^3 +
    # 8.465e5 s^2 + 1e7 s + 6.7e7)/(s^4 + 147.6 s^3 + 6937 s^2 + 8.62e4 s + 8.17e4), whose
    # constant is the SPEC §9 slip for 6.7e6.  Design tolerance: 0.5 % per coefficient, or
    # half a unit of the last printed digit where the print has fewer digits.
    _, summary, _ = run
    assert summary[item_id]["verdict"] == "match"
    v = _values(summary, item_id)
    eq = f"({item_id[2:]})"
    coefs = [k[len(eq) + 1:-len(".thesis")] for k in v if k.startswith(eq)
             and k.endswith(".thesis")]
    assert len(coefs) == 9
    for c in coefs:
        got = v[f"{eq} {c}.vvtlab"]
        if c in slip:
            ref, tol = v[f"{eq} {c}.corrected"], v[f"{eq} {c}.corrected tolerance"]
            assert abs(got - v[f"{eq} {c}.thesis"]) > v[f"{eq} {c}.tolerance"]   # the slip
        else:
            ref, tol = v[f"{eq} {c}.thesis"], v[f"{eq} {c}.tolerance"]
        assert abs(got - ref) <= tol, (c, got, ref)
    if slip:
        assert v["(4.43) num s^0.thesis"] == 6.7e7 and v["(4.43) num s^0.corrected"] == 6.7e6
        assert v["(4.43) num s^0.vvtlab"] == pytest.approx(6.67e6, rel=0.005)
    else:
        assert v["(4.37) num s^3.thesis"] == -164.0


def test_table_4_2_conclusion_and_reported_pd_row(run):
    _, summary, _ = run
    v = _values(summary, "table4-2")
    for rpm in ("1500", "2000"):
        m = {n: v[f"mean |e| {n} {rpm} rpm.vvtlab"] for n in ("PD", "PD w/ ff", "OCC w/ ff")}
        assert m["OCC w/ ff"] < m["PD w/ ff"] and m["OCC w/ ff"] < m["PD"]  # thesis §4.4
    # Table 4-2 as printed: PD cycle 1 +3.5° at 1500 rpm, +2.8° at 2000 rpm
    assert v["error PD 1500 rpm cycle 1.thesis"] == 3.5
    assert v["error PD 2000 rpm cycle 1.thesis"] == 2.8
    # the 2000 rpm PD row is the difference (thesis timing, 1° per entry), with its reason
    failed = {c["name"] for c in summary["table4-2"]["claims"] if not c["passes"]}
    assert failed <= {f"error PD 2000 rpm cycle {i}" for i in (1, 2, 3, 4)}
    assert summary["table4-2"]["verdict"] == ("differs" if failed else "holds")
    assert "The 2000 rpm PD row" in summary["table4-2"]["explanation"]
    # faster ramp, larger lag (type-1 loop)
    assert v["error PD 2000 rpm cycle 1.vvtlab"] > v["error PD 1500 rpm cycle 1.vvtlab"]


def test_fig_4_6_late_overshoot_and_settling_are_judged_and_can_fail(run):
    # thesis §4.4 on Fig. 4-6 (1500 rpm): "after the second cycle, [PD with feedforward]
    # has a larger overshoot with longer settling time than the PD controller without
    # feedforward".  Settling: ±1 °CA (Table 3-4's "5 % (within 1 degree)"), counted from
    # the end of cycle 2, on runs of LATE_CYCLES cycles; "later" = at least one 5 ms tick.
    import dataclasses

    from vvtlab.experiments import judge
    from vvtlab.experiments._items.chapter4 import transitions as tr

    _, summary, _ = run
    v = _values(summary, "table4-2")
    st = {n: v[f"Fig. 4-6 settling after cycle 2 {n} 1500 rpm"] for n in ("PD", "PD w/ ff")}
    os_ = {n: v[f"Fig. 4-6 overshoot after cycle 2 {n} 1500 rpm"] for n in ("PD", "PD w/ ff")}
    assert np.isfinite(list(st.values())).all()           # both settle within the run
    assert st["PD w/ ff"] > st["PD"] and os_["PD w/ ff"] > os_["PD"]
    claims = {c["name"]: c for c in summary["table4-2"]["claims"]}
    settle = claims["§4.4 (Fig. 4-6, 1500 rpm): ±1 °CA settling after cycle 2, PD w/ ff "
                    "minus PD, s"]
    assert settle["passes"] and settle["bound"] == tr.DT and settle["rule"] == "at_least"
    assert settle["vvtlab"] == pytest.approx(st["PD w/ ff"] - st["PD"])
    assert not settle["calibrated"]       # the EVVT physics model has no registered target
    # the extended runs are the table's runs made longer: the first 4 cycles agree
    nums = tr.table4_2_numbers(0)
    for n, late in nums.late.items():
        assert late.errors == nums.runs[1500, n].errors and late.peak == nums.runs[1500, n].peak
    name = settle["name"]

    def settling_claim(late):
        c = next(c for c in tr.table4_2_claims(dataclasses.replace(nums, late=late))
                 if c.name == name)
        return c.passes, judge([c])

    # the claim can fail: with the loops swapped PD w/ ff settles first ...
    swapped = {"PD": nums.late["PD w/ ff"], "PD w/ ff": nums.late["PD"]}
    assert settling_claim(swapped) == (False, "differs")
    # ... and on the table's own 4-cycle runs neither loop has settled (NaN fails)
    four = {n: nums.runs[1500, n] for n in ("PD", "PD w/ ff")}
    assert np.isnan(tr.late_settling(four["PD w/ ff"], 1500))
    assert settling_claim(four) == (False, "differs")


def test_table_4_3_verdict_is_explained(run):
    _, summary, _ = run
    v = _values(summary, "table4-3")
    means = {epc: v[f"mean |e| OCC w/ ff {epc}/cycle.vvtlab"] for epc in (4, 8, 16)}
    assert all(np.isfinite(list(means.values())))
    e = summary["table4-3"]
    assert means[8] < means[4]          # the thesis's trend, with the thesis's timing
    if e["verdict"] == "differs":
        assert "The PD loop without feedforward is where vvtlab differs" in e["explanation"]


def test_bench_identification_follows_the_bench(run):
    # Table 4-4 settings on the virtual bench; verdict rule: gain within 10 % and phase
    # within 15° of the bench's true response over 0.2-2 Hz at 1000 and 1500 rpm.
    _, summary, _ = run
    v = _values(summary, "table4-4-eq4.39")
    for rpm in (1000, 1500):
        assert v[f"max gain error % 0.2-2 Hz {rpm} rpm"] <= 10.0
        assert v[f"max phase error deg 0.2-2 Hz {rpm} rpm"] <= 15.0
        # Table 4-4: 100 Markov parameters, order 4
        q = f"Markov parameters {rpm} rpm"
        assert v[f"{q}.vvtlab"] == v[f"{q}.thesis"] == 100
        assert v[f"order {rpm} rpm.vvtlab"] == v[f"order {rpm} rpm.thesis"] == 4
    # issue 23: the identified gain against (4.39) itself is judged too; the bench's
    # phase-rate gain is 1.5x (4.39)'s (KAPPA serves §4.7), so that claim fails and the
    # item differs with that cause while the identification claims above hold
    claims = {c["name"]: c for c in summary["table4-4-eq4.39"]["claims"]}
    gap = claims["1500 rpm: identified |G| / |(4.39)| at 1 Hz"]
    assert not gap["passes"] and gap["cause"] == "bench model shortcoming"
    assert [c["name"] for c in claims.values() if not c["passes"]] == [gap["name"]]
    assert summary["table4-4-eq4.39"]["verdict"] == "differs"


def test_frequency_response_and_viscosity_numbers(run):
    _, summary, _ = run
    v = _values(summary, "table4-5")
    for rpm in (1000, 1500):
        for n in ("P", "OCC"):
            assert v[f"gain {n} {rpm} rpm 0.01 Hz.vvtlab"] == pytest.approx(1.0, abs=0.05)
            assert v[f"gain {n} {rpm} rpm 0.01 Hz.thesis"] == 1.0   # Table 4-5 as printed
    v = _values(summary, "sec4.7")
    rise = {oil: v[f"rise s {oil}.vvtlab"] for oil in ("SAE 5W20", "SAE 30")}
    # thesis §4.7: 0.30 s (5W20) vs 0.48 s (SAE 30)
    assert v["rise s SAE 30.thesis"] == 0.48 and v["rise s SAE 5W20.thesis"] == 0.30
    assert rise["SAE 30"] > 1.35 * rise["SAE 5W20"]
    assert rise["SAE 30"] == pytest.approx(0.48, rel=0.2)


def test_hardware_verdicts_state_their_claims(run):
    _, summary, _ = run
    for item_id in ("fig4-10-4-11", "table4-5", "sec4.7"):
        e = summary[item_id]
        v = _values(summary, item_id)
        n = int(v["claims"])
        ok = sum(c["passes"] for c in e["claims"])
        assert n >= 3 and n == len(e["claims"]) and v["claims holding"] == ok
        assert (e["verdict"] != "differs") == (ok == n), item_id
        assert e["explanation"].count("[holds") == ok
        assert e["explanation"].count("[DIFFERS") == n - ok


def test_chapter4_plots(tmp_path):
    from vvtlab.plants import EVVTBench
    from vvtlab.plotting._chapter4 import (
        plot_frequency_table,
        plot_identified_bode,
        plot_transitions,
        plot_viscosity,
    )
    from vvtlab.signals import steps, time_grid
    from vvtlab.simulation import simulate

    t = time_grid(0.5)
    r = steps(t, [10.0, 20.0], [0.1])
    res = simulate(EVVTBench(), 80.0, r, duration=0.5, rpm=1500.0, initial_phase=10.0,
                   feedforward=None, record_states=True)
    plot_transitions({"a": {"P": res}}, path=tmp_path / "t.png")
    f = np.array([0.1, 1.0])
    plot_identified_bode(f, {"x": {"g": np.array([1.0, 0.5j])}}, path=tmp_path / "b.png")
    plot_frequency_table([0.1, 1.0], {("P", 1000): [(1.0, 5.0), (0.9, 50.0)]},
                         {("P", 1000): [(1.0, 6.0), (1.1, 60.0)]}, path=tmp_path / "f.png")
    plot_viscosity({"SAE 30": res}, 20.0, path=tmp_path / "v.png")
    for n in ("t", "b", "f", "v"):
        assert (tmp_path / f"{n}.png").stat().st_size > 1000
    with pytest.raises(ValueError, match="groups"):
        plot_transitions({})
    with pytest.raises(TypeError, match="SimulationResult"):
        plot_transitions({"a": {"P": 3.0}})
    with pytest.raises(ValueError, match="frequencies"):
        plot_identified_bode([1.0], {})


def test_end_to_end_occ_from_identified_bench_model(run):
    # vvtlab's own pipeline (identify on the bench with Table 4-4 settings -> OCC with the
    # (4.43) settings -> bench): the thesis's conclusion "OCC overshoots less than P at
    # 1000 rpm" holds for it, with zero steady-state error (1 °CA resolution).
    v = _values(run[1], "fig4-10-4-11")
    for d in ("adv", "ret"):
        assert v[f"overshoot {d} OCC identified 1000 rpm"] < v[f"overshoot {d} P 1000 rpm"]
        for rpm in (1000, 1500):
            assert abs(v[f"final error {d} OCC identified {rpm} rpm"]) <= 1.0


def test_every_verdict_is_judged_from_claims_that_can_flip(run, claims_check):
    claims_check(list(run[1].values()))


def test_calibration_targets_are_claims_apart(run):
    _, summary, _ = run
    for item, start in (("sec4.7", "SAE 5W20 rise"), ("table4-5", "1000 rpm peak gain"),
                        ("table4-4-eq4.39", "1500 rpm: bench phase")):
        c = next(c for c in summary[item]["claims"] if c["name"].startswith(start))
        assert c["calibrated"], (item, start)
    # sec4.7's evidence: the SAE 30 rise follows from the cap alone (thesis 0.48 s)
    c = next(c for c in summary["sec4.7"]["claims"] if c["name"] == "SAE 30 rise s")
    assert not c["calibrated"] and c["thesis"] == 0.48



def test_calibration_flags_follow_the_registry_and_each_failure_names_a_cause(run) -> None:
    # issue 23: every claim on a quantity of vvtlab.plants.CALIBRATION_TARGETS is flagged
    # (none else), and every failing claim names its cause
    from vvtlab.experiments._checklist import calibration_check, cause_check

    summary = list(run[1].values())
    assert calibration_check(summary) == [] and cause_check(summary) == []

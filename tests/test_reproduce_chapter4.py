"""Thesis reproduction, chapter 4 (issue 6): one run of ``reproduce("chapter4")``.

The run takes ~20-40 s on the 2-core CI machine (the bench identification of
Table 4-4 is most of it), so it runs once per module.
"""

from __future__ import annotations

import csv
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


def _table(out, item_id):
    with open(out / "tables" / f"{item_id}.csv", encoding="utf-8", newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], rows[1:]


def _half_ulp(text: str) -> float:
    mant, _, exp = text.lower().partition("e")
    decimals = len(mant.split(".")[1]) if "." in mant else 0
    return 0.5 * 10.0 ** (int(exp or 0) - decimals)


def test_summary_has_every_chapter4_item_with_valid_verdicts(run):
    res, summary, out = run
    assert set(summary) == set(CH4)
    for item_id, e in summary.items():
        assert e["verdict"] in ("match", "better", "holds", "differs"), item_id
        assert e["vvtlab"] not in ("error", "not reproduced"), (item_id, e["explanation"])
        assert e["thesis"] and e["vvtlab"]
        if e["verdict"] == "differs":
            assert len(e["explanation"]) > 80, item_id
    # figures=False: nothing drawn
    assert not (out / "figures").exists()
    assert all(not r.figures for r in res.items)
    report = (out / "report.md").read_text(encoding="utf-8")
    for item_id in CH4:
        assert f"### {item_id}" in report


@pytest.mark.parametrize(("item_id", "slip"), [("eq4.37", {}),
                                               ("eq4.43", {"num s^0": "6.7e6"})])
def test_design_items_match_printed_coefficients(run, item_id, slip):
    # Printed controllers (thesis text): (4.37) K = (-164 s^3 - 3.9e4 s^2 - 2.9e5 s - 2.8e4)/
    # (s^4 + 298.8 s^3 + 1.8e4 s^2 + 3.27e5 s + 3.25e4) (u = -K e); (4.43) K = (6.35e4 s^3 +
    # 8.465e5 s^2 + 1e7 s + 6.7e7)/(s^4 + 147.6 s^3 + 6937 s^2 + 8.62e4 s + 8.17e4), whose
    # constant is the SPEC §9 slip for 6.7e6.  Design tolerance: 0.5 % per coefficient, or
    # half a unit of the last printed digit where the print has fewer digits.
    _, summary, out = run
    assert summary[item_id]["verdict"] == "match"
    header, rows = _table(out, item_id)
    assert header[:3] == ["coefficient", f"thesis ({item_id[2:]})", "vvtlab"]
    assert len(rows) == 9
    for label, printed, got, *_ in rows:
        ref = slip.get(label, printed)
        err = abs(float(got) - float(ref))
        # the CSV holds 5 significant digits of vvtlab's value
        assert err <= max(0.005 * abs(float(ref)), _half_ulp(ref)) + 1e-4 * abs(float(got)), (
            label, got, ref)
    if slip:
        const = next(r for r in rows if r[0] == "num s^0")
        assert float(const[2]) == pytest.approx(6.67e6, rel=0.005)  # not the printed 6.7e7


def test_table_4_2_conclusion_and_reported_pd_row(run):
    _, summary, out = run
    _, rows = _table(out, "table4-2")
    means = {r[0]: [float(x) for x in r[2:]] for r in rows if r[1] == "mean |e|"}
    for rpm in ("1500", "2000"):
        _, pd, _, pdff, _, occ = means[rpm]
        assert occ < pdff and occ < pd            # OCC w/ ff lowest (thesis §4.4)
    assert summary["table4-2"]["verdict"] == "holds"
    # the 2000 rpm PD row is reported as a difference with its reason
    assert "2000 rpm PD row differs" in summary["table4-2"]["explanation"]
    cyc1 = {r[0]: float(r[3]) for r in rows if r[1] == "1"}
    assert cyc1["2000"] > cyc1["1500"]           # faster ramp, larger lag (type-1 loop)


def test_table_4_3_verdict_is_explained(run):
    _, summary, out = run
    _, rows = _table(out, "table4-3")
    means = {r[0]: [float(x) for x in r[2:]] for r in rows if r[1] == "mean |e|"}
    assert set(means) == {"4", "8", "16"}
    e = summary["table4-3"]
    if e["verdict"] == "differs":
        assert "sampling delay" in e["explanation"]
    else:
        assert means["8"][5] < means["4"][5]


def test_bench_identification_follows_the_bench(run):
    # Table 4-4 settings on the virtual bench; verdict rule: gain within 10 % and phase
    # within 15° of the bench's true response over 0.2-2 Hz at 1000 and 1500 rpm.
    _, summary, out = run
    _, rows = _table(out, "table4-4-eq4.39")
    d = {r[0]: r[1:] for r in rows}
    gains = [float(x.rstrip(" %")) for x in d["max | |G_id/G_true| − 1 |, 0.2–2 Hz"][1:]]
    phases = [float(x.rstrip("°")) for x in d["max |phase(G_id/G_true)|, 0.2–2 Hz"][1:]]
    assert max(gains) <= 10.0 and max(phases) <= 15.0
    assert summary["table4-4-eq4.39"]["verdict"] == "holds"
    assert d["Markov parameters, order"][1:] == ["100, 4", "100, 4"]


def test_frequency_response_and_viscosity_numbers(run):
    out = run[2]
    _, rows = _table(out, "table4-5")
    for r in rows:
        if r[1] == "0.01":
            assert float(r[3]) == pytest.approx(1.0, abs=0.05)   # P gain at 0.01 Hz
            assert float(r[5]) == pytest.approx(1.0, abs=0.05)   # OCC gain
    _, rows = _table(out, "sec4.7")
    rise = {r[0]: float(r[2]) for r in rows[:2]}
    # thesis §4.7: 0.30 s (5W20) vs 0.48 s (SAE 30)
    assert rise["SAE 30"] > 1.35 * rise["SAE 5W20"]
    assert rise["SAE 30"] == pytest.approx(0.48, rel=0.2)


def test_hardware_verdicts_state_their_claims(run):
    _, summary, _ = run
    for item_id in ("fig4-10-4-11", "table4-5", "sec4.7"):
        e = summary[item_id]
        assert "[holds]" in e["explanation"] or "[DIFFERS]" in e["explanation"]
        assert (e["verdict"] == "holds") == ("[DIFFERS]" not in e["explanation"]), item_id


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
    _, rows = _table(run[2], "fig4-10-4-11")
    by = {(r[1], r[2]): r for r in rows if r[0].startswith("square")}
    p, occ_id = by["1000", "P"], by["1000", "OCC on vvtlab's identified model"]
    assert float(occ_id[3]) < float(p[3]) and float(occ_id[4]) < float(p[4])
    for rpm in ("1000", "1500"):
        adv, ret = (float(x) for x in by[rpm, "OCC on vvtlab's identified model"][8].split("/"))
        assert abs(adv) <= 1.0 and abs(ret) <= 1.0

"""Thesis reproduction, chapter 3: summary.json has every item, verdicts are valid and
explained, and the identification/design items that must match do match (on the numbers).

One run of ``reproduce("chapter3")`` (module-scoped fixture, ~40 s on an idle 2-core
machine, up to ~100 s when the machine is shared); the numbers are read back from the
``tables/*.csv`` files the run wrote, so the test checks what a reader sees.
"""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import pytest

from vvtlab.experiments import CHECKLIST, reproduce

CH3 = [i for i, (ch, _) in CHECKLIST.items() if ch == 3]
VERDICTS = {"match", "better", "holds", "differs"}


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory):
    out = tmp_path_factory.mktemp("chapter3")
    res = reproduce("chapter3", out, figures=False, seed=0)
    summary = json.loads((out / "summary.json").read_text())
    return out, res, {e["id"]: e for e in summary}


def _table(out: Path, item: str) -> list[dict[str, str]]:
    with open(out / "tables" / f"{item}.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def _num(text: str) -> float:
    return float(re.findall(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?", text)[0])


def _pair(text: str) -> tuple[float, float]:
    a, b = text.split(" / ")
    return _num(a), _num(b)


def test_summary_has_every_chapter3_item_with_a_valid_verdict(run):
    out, res, summary = run
    assert set(summary) == set(CH3)
    for item in CH3:
        e = summary[item]
        assert e["verdict"] in VERDICTS, item
        assert e["thesis"] and e["vvtlab"], item
        assert e["vvtlab"] != "error", (item, e["explanation"])
        if e["verdict"] == "differs":
            assert len(e["explanation"]) > 40, item
    assert (out / "report.md").is_file() and (out / "report.html").is_file()
    assert res.counts["differs"] == sum(e["verdict"] == "differs" for e in summary.values())


def test_printed_designs_match_coefficient_by_coefficient(run):
    out, _, summary = run
    # printed coefficients (thesis (3.31), (3.32), (3.33), (3.40)) are in each table's
    # "thesis" column; vvtlab's within 0.5 % or, for 2-digit prints such as 1.1e4, within
    # half a unit of the last printed digit
    for item in ("eq3.31", "eq3.32", "eq3.33", "eq3.40"):
        assert summary[item]["verdict"] == "match", item
        rows = _table(out, item)
        assert len(rows) >= 5
        for row in rows:
            ref, got = float(row["thesis"]), float(row["vvtlab"])
            if ref == 0.0:
                assert abs(got) < 1e-6, (item, row)
                continue
            mant, _, exp = row["thesis"].lower().partition("e")
            dec = len(mant.split(".")[1]) if "." in mant else 0
            half_ulp = 0.5 * 10.0 ** (int(exp or 0) - dec)
            # the table prints vvtlab's value to 5 significant digits
            assert abs(got - ref) <= max(0.005 * abs(ref), half_ulp) + 1e-4 * abs(ref), (
                item, row)


def test_hil_dc_gains_better_than_thesis(run):
    out, _, summary = run
    assert summary["eq3.26"]["verdict"] == "better"
    rows = _table(out, "eq3.26")
    assert [r["rpm"] for r in rows] == ["1000", "1500", "2000"]
    for r in rows:
        thesis, ours = float(r["thesis DC (3.26)"]), float(r["vvtlab DC"])
        # (3.26): 768.6/1060.7, 1339/1664.5, 1911.6/2140.2 (printed coefficients)
        assert thesis == pytest.approx({"1000": 0.725, "1500": 0.804, "2000": 0.893}[r["rpm"]],
                                       abs=1e-3)
        assert ours == pytest.approx(1.0, abs=0.05)  # truth (3.25): DC 1
        assert abs(ours - 1) < abs(thesis - 1)


def test_bench_identification_method_recovers_the_linearized_bench(run):
    out, _, _ = run
    rows = [r for r in _table(out, "table3-2-3-3") if "2nd order" in r["condition"]]
    assert len(rows) == 2
    for r in rows:
        truth = float(r["bench linearization DC °/V"])
        no_quant, _ = _pair(r["same experiment on the linearization: DC °/V without / with "
                              "1 °CA quantization"])
        # the ID method on the bench's linear model (no quantization): DC within 2 %
        assert no_quant == pytest.approx(truth, rel=0.02)
        # the nonlinear virtual bench: lower DC gain, but within 20 %
        assert 0.8 * truth < float(r["vvtlab DC °/V"]) <= 1.02 * truth


def test_bench_step_tests_occ_overshoot_below_pi(run):
    out, _, summary = run
    rows = _table(out, "table3-4")
    assert len(rows) == 16
    n_less = sum(_pair(r["overshoot OCC thesis/vvtlab (°CA)"])[1]
                 < _pair(r["overshoot PI thesis/vvtlab (°CA)"])[1] for r in rows)
    assert str(n_less) in summary["table3-4"]["vvtlab"]
    if summary["table3-4"]["verdict"] == "holds":
        assert n_less == 16


def test_dyno_rows_and_table_3_9_subscripts(run):
    out, _, summary = run
    rows = _table(out, "table3-8-3-9")
    # Table 3-9 as printed, keyed by subscript (SPEC §9): DC = n0 / a0
    expect = {("intake", "1200"): 911 / 34.4, ("exhaust", "1200"): 675 / 20.2,
              ("intake", "1500"): 1191 / 46.1, ("exhaust", "1500"): 954 / 25.8}
    for r in rows:
        assert float(r["thesis DC °/V (Table 3-9)"]) == pytest.approx(
            expect[(r["phaser"], r["rpm"])], abs=0.06)
    assert len(_table(out, "table3-10-3-11")) == 16
    assert summary["eq3.35"]["verdict"] in VERDICTS


def test_an_item_function_that_raises_reports_every_one_of_its_items(monkeypatch, tmp_path):
    from vvtlab.experiments import ItemContext
    from vvtlab.experiments._items import chapter3

    def boom(*args, **kwargs):
        raise ValueError("simulated failure")

    monkeypatch.setattr(chapter3, "_bench_prbs", boom)
    res = chapter3._bench_identification(ItemContext(out_dir=tmp_path, figures=False))
    assert [r.id for r in res] == ["table3-2-3-3", "fig3-19", "eq3.27"]
    assert all(r.verdict == "differs" and "simulated failure" in r.explanation for r in res)

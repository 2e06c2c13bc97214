"""``vvtlab reproduce chapter2`` end to end (issue 6): summary.json and the numbers."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from vvtlab.experiments import CHECKLIST, reproduce


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("chapter2")
    reproduce("chapter2", out, figures=False)
    return out


def _rows(out: Path, item: str) -> list[dict[str, str]]:
    with open(out / "tables" / f"{item}.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def test_summary_has_every_chapter2_item(run: Path) -> None:
    summary = json.loads((run / "summary.json").read_text())
    ids = [e["id"] for e in summary]
    assert ids == [i for i, (ch, _) in CHECKLIST.items() if ch == 2]
    for e in summary:
        assert e["verdict"] in {"match", "better", "holds", "differs"}
        assert e["thesis"] and e["vvtlab"]
        assert e["verdict"] != "differs", e
    assert (run / "report.md").read_text().count("### ") == len(ids)
    assert (run / "report.html").is_file()


def test_eq_2_14_dc_and_poles_within_2_percent(run: Path) -> None:
    # identification issue: DC gain and poles within 2 % of the true plant (2.13)
    for row in _rows(run, "eq2.14"):
        if row["quantity"] in ("DC gain", "pole"):
            assert float(row["vvtlab error %"]) <= 2.0, row


def test_table_2_5_pattern(run: Path) -> None:
    rows = {(r["setup"], r["controller"]): r for r in _rows(run, "table2-5")}
    for setup in ("general", "controller", "compensator"):
        # P controller: every setup recovers the plant (low-frequency gain within 2 %)
        assert abs(float(rows[(setup, "P")]["vvtlab, no cancellation"]) - 1) <= 0.02
    # PI: the indirect setups lose low-frequency gain (thesis §2.4.3), general stays accurate
    assert float(rows[("controller", "PI")]["vvtlab, no cancellation"]) < 0.95
    assert float(rows[("compensator", "PI")]["vvtlab, no cancellation"]) < 0.5
    assert abs(float(rows[("general", "PI")]["vvtlab, no cancellation"]) - 1) <= 0.02
    # cancellation of the near pole/zero pair repairs the controller setup (SPEC §3.4)
    assert abs(float(rows[("controller", "PI")]["vvtlab, near pole/zero pairs cancelled"]) - 1) \
        <= 0.02


def test_prbs_order_error_falls(run: Path) -> None:
    errs = [float(r["vvtlab error %"]) for r in _rows(run, "eq2.16-2.17")]
    assert errs[0] > 10 * errs[1] and errs[1] >= errs[2]

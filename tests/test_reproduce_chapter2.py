"""``vvtlab reproduce chapter2`` end to end (issue 6): summary.json and the numbers.

The numbers are read from each item's ``values`` in summary.json (issue 12), not from
the text or the table cells.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from vvtlab.experiments import CHECKLIST, reproduce


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    out = tmp_path_factory.mktemp("chapter2")
    reproduce("chapter2", out, figures=False)
    summary = json.loads((out / "summary.json").read_text())
    return out, {e["id"]: e for e in summary}


def _values(run: tuple[Path, dict[str, Any]], item: str) -> dict[str, float]:
    return run[1][item]["values"]


def test_summary_has_every_chapter2_item(run: tuple[Path, dict[str, Any]]) -> None:
    out, summary = run
    assert list(summary) == [i for i, (ch, _) in CHECKLIST.items() if ch == 2]
    for e in summary.values():
        assert e["verdict"] in {"match", "better", "holds", "differs", "calibrated"}
        assert e["thesis"] and e["vvtlab"]
        assert e["verdict"] != "differs", e
        assert e["values"], e["id"]
    assert (out / "report.md").read_text().count("### ") == len(summary)
    assert (out / "report.html").is_file()


def test_eq_2_14_dc_and_poles_within_2_percent(run: tuple[Path, dict[str, Any]]) -> None:
    # identification issue: DC gain and poles within 2 % of the true plant (2.13)
    v = _values(run, "eq2.14")
    errs = {k: x for k, x in v.items() if k.endswith(" error %")
            and not k.startswith("worst")}
    # G1: DC + 1 pole, G2: DC + 2 poles
    assert len(errs) == 5
    assert max(errs.values()) <= 2.0 and v["worst DC/pole error %"] == max(errs.values())
    assert v["G1 DC gain.true"] == pytest.approx(1.0) and v["G2 DC gain.true"] == \
        pytest.approx(1.0)
    # (2.14) as printed: Ĝ1 DC 0.984, Ĝ2 DC 0.993
    assert v["G1 DC gain.thesis"] == pytest.approx(0.984)
    assert v["G2 DC gain.thesis"] == pytest.approx(0.993)


def test_table_2_5_pattern(run: tuple[Path, dict[str, Any]]) -> None:
    v = _values(run, "table2-5")
    for setup in ("general", "controller", "compensator"):
        # P controller: every setup recovers the plant (low-frequency gain within 2 %)
        assert abs(v[f"|Ĝ/G| P {setup}.vvtlab"] - 1) <= 0.02
    # PI: the indirect setups lose low-frequency gain (thesis §2.4.3), general stays accurate
    assert v["|Ĝ/G| PI controller.vvtlab"] < 0.95
    assert v["|Ĝ/G| PI compensator.vvtlab"] < 0.5
    assert abs(v["|Ĝ/G| PI general.vvtlab"] - 1) <= 0.02
    # cancellation of the near pole/zero pair repairs the controller setup (SPEC §3.4)
    assert abs(v["|Ĝ/G| PI controller.vvtlab cancelled"] - 1) <= 0.02
    # the thesis's own first-order general/PI plant lost gain: Table 2-5's printed
    # (1.3e-4 s² + 3.34 s + 0.046)/(s² + 3.37 s − 0.19) over G1 at 0.01 Hz is 0.748
    assert v["|Ĝ/G| PI general.thesis"] == pytest.approx(0.748, abs=0.001)


def test_prbs_order_error_falls(run: tuple[Path, dict[str, Any]]) -> None:
    v = _values(run, "eq2.16-2.17")
    errs = [v[f"error % n={n}"] for n in (9, 11, 13)]
    assert errs[0] > 10 * errs[1] and errs[1] >= errs[2]


def test_table_2_6_reads_holds_over_the_thesis_range(run: tuple[Path, dict[str, Any]]) -> None:
    # issue 13: below 0.01 Hz vvtlab's uncancelled compensator/PI model of G2 loses gain
    # (0.327 at 0.001 Hz, issue 13's number) and has a spurious unstable pole (+0.0091 rad/s)
    e = run[1]["table2-6"]
    # issue 23: Fig. 2-8's dynamic-controller errors are judged too, and vvtlab's are far
    # below the thesis's printed plants' (DC 0.3 % vs 29 %, phase 0.02° vs 4.2°): 'better'
    assert e["verdict"] == "better"
    v = e["values"]
    assert v["min |Ĝ/G| 0.001-0.01 Hz PI compensator.vvtlab"] == pytest.approx(0.327, abs=0.01)
    pole = next(c for c in e["claims"] if "unstable pole" in c["name"])
    assert pole["vvtlab"] == pytest.approx(0.0091, abs=0.0005) and pole["passes"]
    assert "no setup loses gain" not in e["explanation"]
    # Table 2-5: the thesis's own general/PI plant lost 74 % over the range, vvtlab's none
    assert run[1]["table2-5"]["verdict"] == "better"


def test_eq_2_16_judges_the_n11_number(run: tuple[Path, dict[str, Any]]) -> None:
    e = run[1]["eq2.16-2.17"]
    n11 = next(c for c in e["claims"] if c["name"].startswith("n = 11"))
    # (2.17) over G1 at 0.01 Hz is 0.949 (thesis §2.4.5): error 0.051
    assert n11["thesis"] == pytest.approx(0.051, abs=0.001) and n11["kind"] == "better"
    assert e["verdict"] == "better"


def test_setup_claims_are_functions_of_the_numbers() -> None:
    # the claims of Tables 2-5/2-6 on made-up numbers (no identification run)
    from vvtlab.experiments._checklist import judge
    from vvtlab.experiments._items.chapter2.setups import _SETUPS, _setup_claims, _SetupNumbers

    def numbers(pi_comp_min: float, pi_general: float, pole: float,
                dyn_dc: float = 0.01) -> _SetupNumbers:
        keys = [(c, s) for c in ("P", "dynamic", "PI") for s in _SETUPS]
        ones = dict.fromkeys(keys, 1.0)
        th_rng = dict.fromkeys(keys, (1.0, 1.0))
        th_rng[("PI", "compensator")] = (0.1, 1.0)
        rng = dict.fromkeys(keys, (1.0, 1.0))
        rng[("PI", "compensator")] = (pi_comp_min, 1.0)
        rng[("PI", "general")] = (pi_general, 1.0)
        right = dict.fromkeys(keys, (-1.0, -1.0))
        right[("PI", "compensator")] = (0.02, pole)
        return _SetupNumbers("G2", thesis=ones, raw=ones, cancelled=dict(ones),
                             dominant=dict.fromkeys(keys, -1 + 0j), true_pole=-1 + 0j,
                             thesis_range=th_rng, raw_range=rng, rightmost=right,
                             dynamic_dc=dict.fromkeys(_SETUPS, (0.01, dyn_dc)),
                             dynamic_phase=dict.fromkeys(_SETUPS, (1.0, 0.5)))

    assert judge(_setup_claims(numbers(0.3, 1.0, 0.01))) == "holds"
    assert judge(_setup_claims(numbers(0.97, 1.0, 0.01))) == "differs"   # loses no gain
    assert judge(_setup_claims(numbers(0.3, 0.97, 0.01))) == "differs"   # general off 3 %
    assert judge(_setup_claims(numbers(0.3, 1.0, -0.01))) == "differs"   # no unstable pole
    # Fig. 2-8 (issue 23): a dynamic-controller DC error beyond 2 % is no 'slight' error
    assert judge(_setup_claims(numbers(0.3, 1.0, 0.01, dyn_dc=0.03))) == "differs"


def test_eq_2_14_and_eq_2_16_claims_are_functions_of_the_numbers() -> None:
    from vvtlab.experiments._checklist import judge
    from vvtlab.experiments._items.chapter2.open_loop import _open_loop_claims, _OpenLoopNumbers
    from vvtlab.experiments._items.chapter2.prbs_order import (
        _prbs_order_claims,
        _PrbsOrderNumbers,
    )

    def open_loop(dc: float) -> _OpenLoopNumbers:
        return _OpenLoopNumbers(dc={"G1": (1.0, 0.984, dc)},
                                poles={"G1": ((-3.333 + 0j, -3.36 + 0j, -3.333 + 0j),)},
                                models={"G1": ("", "")})

    assert judge(_open_loop_claims(open_loop(0.985))) == "match"       # 0.1 % off (2.14)
    assert judge(_open_loop_claims(open_loop(0.96))) == "differs"      # 2.4 %
    assert open_loop(0.97).errors()["G1 DC gain error %"] == pytest.approx(3.0)
    assert judge(_prbs_order_claims(_PrbsOrderNumbers(0.9, {9: 0.1, 11: 0.99, 13: 1.0}))) \
        == "better"
    # n = 11 worse than the thesis's own 0.9: the trend holds but the number is not better
    assert judge(_prbs_order_claims(_PrbsOrderNumbers(0.95, {9: 0.1, 11: 0.9, 13: 0.95}))) \
        == "differs"
    assert judge(_prbs_order_claims(_PrbsOrderNumbers(0.9, {9: 0.1, 11: 0.99, 13: 0.9}))) == \
        "differs"


def test_every_verdict_is_judged_from_claims_that_can_flip(run, claims_check) -> None:
    claims_check(list(run[1].values()))


def test_a_second_run_in_the_same_environment_writes_the_same_summary_bytes(
        run: tuple[Path, dict[str, Any]], tmp_path: Path) -> None:
    # reproducible means: the same code, libraries and CPU give the same summary.json, byte
    # for byte (seeded draws, ordered output, no time stamps).  Against a file stored from
    # another machine only the numbers' tolerances hold (docs/conventions.md, "Tests across
    # releases"), so the comparison is between two runs here.
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # the items' identify notes
        reproduce("chapter2", tmp_path, figures=False)
    assert (tmp_path / "summary.json").read_bytes() == (run[0] / "summary.json").read_bytes()


def test_calibration_flags_follow_the_registry_and_each_failure_names_a_cause(run) -> None:
    # issue 23: every claim on a quantity of vvtlab.plants.CALIBRATION_TARGETS is flagged
    # (none else), and every failing claim names its cause
    from vvtlab.experiments._checklist import calibration_check, cause_check

    summary = list(run[1].values())
    assert calibration_check(summary) == [] and cause_check(summary) == []

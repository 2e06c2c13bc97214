"""The claims issue 23 added, on made-up numbers (no experiment run): each verdict flips
when one number moves across its bound (Figs 3-11/3-12, §3.7, the Ĥ columns, (3.27)'s
destabilizing gain, (3.36)'s readings)."""

from __future__ import annotations

import dataclasses
import math

import pytest

from vvtlab.experiments import judge
from vvtlab.experiments._items.chapter3 import bench_open_loop, bench_steps, dyno
from vvtlab.experiments._items.chapter3.bench_identification import _destabilizing_gain


def test_static_curve_claims_flip() -> None:
    pts = bench_open_loop._POINTS
    binary = tuple([-30.0] * 20 + [-10.0, 0.0, 10.0] + [30.0] * 28)
    good = bench_open_loop.StaticCurve(up=dict.fromkeys(pts, binary),
                                       down=dict.fromkeys(pts, tuple(x + 2.0 if abs(x) < 29
                                                                     else x for x in binary)))
    assert judge(bench_open_loop.static_curve_claims(good)) != "differs"
    wide = tuple([-30.0] * 10 + [float(x) for x in range(-20, 20, 2)] + [30.0] * 21)
    bad = dataclasses.replace(good, up={**good.up, pts[0]: wide})
    assert judge(bench_open_loop.static_curve_claims(bad)) == "differs"
    # no hysteresis: the two sweeps equal
    flat = dataclasses.replace(good, down=dict(good.up))
    assert judge(bench_open_loop.static_curve_claims(flat)) == "differs"


def test_markov_scan_claims_flip() -> None:
    good = bench_open_loop.MarkovScan({20: 0.20, 40: 0.12, 60: 0.10, 90: 0.11, 120: 0.15})
    assert judge(bench_open_loop.markov_scan_claims(good)) != "differs"
    bad = bench_open_loop.MarkovScan({20: 0.20, 40: 0.05, 60: 0.12, 90: 0.11, 120: 0.15})
    assert judge(bench_open_loop.markov_scan_claims(bad)) == "differs"


def test_section_3_7_claims_flip() -> None:
    t = {(m, d, n): 1.0 for m in ("rise", "settling") for d in ("advance", "retard")
         for n in ("OCC", "PI", "LPV")}
    t[("rise", "retard", "OCC")] = t[("settling", "retard", "OCC")] = 1.2
    c = bench_steps._LpvCounts(16, 16, 16, 16, 16, 16, {}, {}, {}, {}, {}, timing=t,
                               thesis_timing=t)
    assert all(x.passes for x in bench_steps._section_3_7_claims(c))
    slow_lpv = dict(t)
    slow_lpv[("settling", "retard", "LPV")] = 1.7   # LPV/PI 1.7 > 1.6: not 'similar'
    bad = dataclasses.replace(c, timing=slow_lpv)
    assert not all(x.passes for x in bench_steps._section_3_7_claims(bad))


def test_destabilizing_gain_of_the_printed_3_27() -> None:
    # (3.27): s² + 7.615 s + 20.67 + k (0.0003 s² - 0.06 s + 647.2) loses stability where
    # its s coefficient 7.615 - 0.06 k changes sign, k = 126.9 (the grid: 0.1 %)
    k = _destabilizing_gain((0.0003, -0.06, 647.2), (1.0, 7.615, 20.67))
    assert k == pytest.approx(7.615 / 0.06, rel=2e-3)
    assert _destabilizing_gain((1.0,), (1.0, 1.0)) == math.inf   # minimum phase, 1st order


def test_3_36_readings_on_3_35() -> None:
    r = dyno._pi_readings_on_3_35()
    # SPEC §4.2: as printed 19.8 s to settle to ±1° after a 20° step; Ki = 0.2: 6.4°, 1.55 s
    assert r["as printed"][1] == pytest.approx(19.8, abs=0.1)
    assert r["read as"][0] == pytest.approx(6.4, abs=0.1)
    assert r["read as"][1] == pytest.approx(1.55, abs=0.02)
    claims = dyno._pi_reading_claims()
    assert [c.passes for c in claims] == [False, True, True]

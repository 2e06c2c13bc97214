"""New reproduction items of issue 13 (helper a): fig2-7-phase, sec2.4.1-approach-b,
eq3.34-lpv, fig3-30, fig4-13.

Each item is produced with claims and ``verdict == judge(claims)``; claim numbers are
recomputed independently where that is cheap; a perturbation of the item's numbers
(through its pure claims function) flips the verdict.  The experiments are cached per
process (functools.cache), so the module costs roughly one run of each item.
"""

from __future__ import annotations

import dataclasses
import warnings

import control
import numpy as np
import pytest

from vvtlab._thesis_data import EQ_3_35, EQ_4_39, TABLE_2_5_2_6, TABLE_3_5
from vvtlab.experiments._checklist import Claim, ItemContext, judge
from vvtlab.experiments._items.chapter2 import phase_and_approach as pa
from vvtlab.experiments._items.chapter2._common import G2, gain_ratio, run_case
from vvtlab.experiments._items.chapter3 import dyno_validation as dv
from vvtlab.experiments._items.chapter3 import lpv_family as lpv
from vvtlab.experiments._items.chapter4 import resonance as rs
from vvtlab.experiments._items.chapter4.bench_identification import _bench_identification

ITEMS = {"fig2-7-phase": pa.item_fig2_7_phase,
         "sec2.4.1-approach-b": pa.item_sec2_4_1_approach_b,
         "eq3.34-lpv": lpv.item_eq3_34_lpv, "fig3-30": dv.item_fig3_30,
         "fig4-13": rs.item_fig4_13}


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    out = tmp_path_factory.mktemp("new_items_a")
    ctx = ItemContext(out, figures=False, seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return {i: f(ctx) for i, f in ITEMS.items()}


@pytest.mark.parametrize("item_id", list(ITEMS))
def test_item_has_claims_and_its_verdict_is_judged(results, item_id):
    (r,) = results[item_id]
    assert r.id == item_id
    assert r.claims and r.verdict == judge(r.claims)
    assert r.values and r.table and not r.figures
    # the verdict can be recomputed from the JSON form of the claims
    assert judge([Claim.from_dict(c.to_dict()) for c in r.claims]) == r.verdict


def _phase_deg(model, f):
    w = 2j * np.pi * f
    return abs(np.degrees(np.angle(control.evalfr(model, w) / control.evalfr(G2, w))))


def test_fig2_7_numbers_recomputed():
    # Independent: the printed Table 2-6 controller-setup P plant and vvtlab's plant
    # evaluated with control.evalfr at 20 Hz.
    n = pa.fig2_7_compute()
    printed = control.tf(*map(list, TABLE_2_5_2_6[("G2", "P", "controller")]))
    assert n.thesis_phase_edge["controller"] == pytest.approx(_phase_deg(printed, 20.0),
                                                              rel=2e-3)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        m = run_case("G2", "P", "controller", cancel=False, approach="b").continuous
    assert n.phase_edge["controller"] == pytest.approx(_phase_deg(m, 20.0), rel=2e-3)
    assert n.phase_edge_n13 < 1.0 < n.phase_edge["controller"]


def test_fig2_7_verdict_flips_when_numbers_move():
    n = pa.fig2_7_compute()
    assert judge(pa.fig2_7_claims(n)) == "better"
    # the general setup with the thesis's phase shift: no longer better, not a failure either
    assert judge(pa.fig2_7_claims(dataclasses.replace(
        n, phase_edge={**n.phase_edge, "general": 0.5}))) == "better"
    assert judge(pa.fig2_7_claims(dataclasses.replace(
        n, phase_edge={**n.phase_edge, "general": 28.0}))) == "differs"
    # no phase shift in the controller setup: the thesis's claim fails
    assert judge(pa.fig2_7_claims(dataclasses.replace(
        n, phase_edge={**n.phase_edge, "controller": 5.0}))) == "differs"
    assert judge(pa.fig2_7_claims(dataclasses.replace(
        n, gain_err={**n.gain_err, "compensator": 2.5}))) == "differs"


def test_approach_numbers_recomputed_and_flip():
    n = pa.approach_compute()
    key = ("G1", "PI", "controller")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        b = run_case(*key, cancel=False, approach="b").continuous
    assert n.ratio_b[key] == pytest.approx(gain_ratio(b, control.tf([1], [0.3, 1])), rel=1e-9)
    assert judge(pa.approach_claims(n)) == "holds"
    moved = dataclasses.replace(n, max_diff={**n.max_diff, key: 0.05})
    assert judge(pa.approach_claims(moved)) == "differs"
    p_key = ("G2", "P", "general")
    moved = dataclasses.replace(n, ratio_b={**n.ratio_b, p_key: n.thesis[p_key] + 0.03})
    assert judge(pa.approach_claims(moved)) == "differs"


def test_lpv_numbers_recomputed():
    n = lpv.lpv_compute(0)
    # (3.34)'s common DC gain from the printed coefficients (thesis text)
    base = (0.0614708 - 0.0364564) / (1 - 1.954698 + 0.955255)
    assert lpv.LPV_BASE_DC == pytest.approx(base, rel=1e-6)
    # the common-pole error of the thesis's printed models, computed with control.tf
    dens = [(1.0, 11.63, 16.7), (1.0, 16.78, 34.82), (1.0, 7.615, 20.67)]
    mean = np.mean(np.array(dens), axis=0)
    f = lpv.F_BAND
    worst = 0.0
    for d in dens:
        g = control.tf([d[-1]], list(d))
        gc = control.tf([mean[-1]], list(mean))
        r = np.array([control.evalfr(gc, 2j * np.pi * x) / control.evalfr(g, 2j * np.pi * x)
                      for x in f])
        worst = max(worst, float(np.max(np.abs(r - 1))))
    assert n.thesis_common_error == pytest.approx(worst, rel=1e-9)
    assert n.thesis_zero[45.0] == pytest.approx(-np.log(0.0608905 / 0.0859049) / 0.005,
                                                rel=1e-6)


def test_lpv_verdict_flips_when_numbers_move():
    n = lpv.lpv_compute(0)
    assert judge(lpv.lpv_claims(n)) == "differs"
    # a family that has (3.34)'s structure and Table 3-5's gains passes
    dc = {k: TABLE_3_5[k[1]][1500.0] * lpv.LPV_BASE_DC for k in n.dc}
    ok = dataclasses.replace(n, dc=dc, common_error={k: 0.01 for k in n.dc})
    assert judge(lpv.lpv_claims(ok)) == "holds"
    # ... and fails again when its zeros stop following the pressure
    same_zero = dataclasses.replace(ok, slow_zero={k: 60.0 for k in n.dc})
    assert judge(lpv.lpv_claims(same_zero)) == "differs"


def test_fig3_30_numbers_recomputed_and_flip():
    n = dv.fig3_30_compute(0)
    # the P-loop final value of the printed (3.35): 0.1 DC / (1 + 0.1 DC)
    dc = EQ_3_35[0][2] / EQ_3_35[1][2]
    assert n.model_shape["thesis (3.35)"].final == pytest.approx(0.1 * dc / (1 + 0.1 * dc),
                                                                 abs=2e-3)
    assert judge(dv.fig3_30_claims(n)) == "holds"
    m = n.model_shape["vvtlab nominal"]
    higher = dataclasses.replace(n, model_shape={**n.model_shape, "vvtlab nominal":
                                                 dataclasses.replace(m, final=0.9)})
    assert judge(dv.fig3_30_claims(higher)) == "differs"
    slow = dataclasses.replace(n, model_shape={**n.model_shape, "vvtlab nominal":
                                               dataclasses.replace(m, rise=2 * m.rise)})
    assert judge(dv.fig3_30_claims(slow)) == "differs"


def test_fig4_13_numbers_recomputed_and_flip():
    n = rs.fig4_13_compute(0)
    # (4.39) as printed (thesis text, °/(1000 rpm)) closed with P = 80 at 1 Hz
    g = control.tf(list(EQ_4_39[0]), list(EQ_4_39[1])) / 1000.0
    t = control.feedback(80 * g, 1)
    i1 = n.f.index(1.0)
    assert n.model["thesis (4.39)"][i1] == pytest.approx(abs(control.evalfr(t, 2j * np.pi)),
                                                         rel=1e-9)
    # the COVER route of order 4 reproduces the Table 4-4 model's closed loop within 1 %
    ident = _bench_identification(1000, 0).ident
    ref, _ = rs.closed_loop_gain(ident.model, n.f)
    assert np.max(np.abs(n.model["4th order 1000 rpm"] / ref - 1)) < 0.01
    assert judge(rs.fig4_13_claims(n)) == "differs"
    # a 4th-order model that misses the peak (like the nominal) and a 7th that has it
    thesis_like = dataclasses.replace(n, model={**n.model, "4th order 1000 rpm":
                                                n.model["nominal 4th order (1500 rpm)"],
                                                "7th order 1000 rpm": n.measured})
    assert judge(rs.fig4_13_claims(thesis_like)) == "holds"

"""The chapter-3 items added for issue 13 (fig3-13, table3-3-engine-mode, fig3-15,
fig3-24-effort, table3-6-3-7-settling, sec3.6.5-oscillation): each is produced with claims,
its verdict is judge(claims), its numbers agree with an independent recomputation, and
its claims function gives both verdicts when the numbers move across the bounds.

The item functions run on the shared, cached experiments (the Table 3-2 identifications,
the bench and dyno step tests: ~10 s together on an idle machine).
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import control
import numpy as np
import pytest

from vvtlab._thesis_data import TABLE_3_3, TABLE_3_6_7_TS, TABLE_3_10_11
from vvtlab.experiments._checklist import Claim, ItemContext, judge
from vvtlab.experiments._items.chapter3 import (
    bench_orders,
    effort,
    engine_mode,
    oscillation,
    settling,
)
from vvtlab.experiments._items.chapter3.bench_identification import _table3_2_runs
from vvtlab.experiments._items.chapter3.bench_steps import _step_runs

ITEMS = {
    "fig3-13": bench_orders.item_fig3_13,
    "table3-3-engine-mode": engine_mode.item_table3_3_engine_mode,
    "fig3-15": engine_mode.item_fig3_15,
    "fig3-24-effort": effort.item_fig3_24_effort,
    "table3-6-3-7-settling": settling.item_table3_6_3_7_settling,
    "sec3.6.5-oscillation": oscillation.item_sec3_6_5_oscillation,
}


@pytest.fixture(scope="module")
def results(tmp_path_factory: pytest.TempPathFactory):
    ctx = ItemContext(out_dir=tmp_path_factory.mktemp("items_b"), figures=False, seed=0)
    out = {}
    for item_id, func in ITEMS.items():
        (res,) = func(ctx)
        assert res.id == item_id
        out[item_id] = res
    return out


def _claim(res, start: str) -> Claim:
    (c,) = [c for c in res.claims if c.name.startswith(start)]
    return c


@pytest.mark.parametrize("item_id", list(ITEMS))
def test_item_has_claims_and_its_verdict_is_judge(results, item_id: str) -> None:
    res = results[item_id]
    assert len(res.claims) >= 2
    assert res.verdict == judge(res.claims)
    assert res.values and res.table and len(res.explanation) > 80
    for c in res.claims:
        assert c.reason.strip()
        back = Claim.from_dict(c.to_dict())
        assert back.passes == c.passes


def test_registered_in_the_checklist_registry() -> None:
    from vvtlab.experiments import _reproduce as rp

    rp._load_items()
    for item_id, func in ITEMS.items():
        assert rp._REGISTRY[item_id] is func


def _data_matrix_eigenvalues(b) -> np.ndarray:
    """Eigenvalues of D_q = R_q(y) - H_q W H_q^T of one Table 3-2 run, from scratch (numpy and
    scipy's Toeplitz): R_i the held output's sample covariances after the first period, H_q
    the lower Toeplitz matrix of the estimated Markov parameters, W the PRBS variance."""
    from scipy.linalg import toeplitz

    q = b.ident.q
    y = np.asarray(b.sim.measured, dtype=float)[b.r.size // 4:]
    y = y - y.mean()
    r = np.array([y[i:] @ y[:y.size - i] / y.size for i in range(q)])
    m = np.asarray(b.ident.estimate.markov, dtype=float).reshape(-1)[:q]
    h = toeplitz(m, np.zeros(q))
    return np.sort(np.linalg.eigvalsh(toeplitz(r) - np.var(b.r) * h @ h.T))[::-1]


def test_fig3_13_gaps_recomputed_from_the_data_matrix(results) -> None:
    # issue 23: the diagram is judged with the covariances measured from the data (the
    # thesis's tool), recomputed here without vvtlab's realization code
    s = _data_matrix_eigenvalues(_table3_2_runs(0)[1])
    s = s[s > 0]   # the dots of a log-scale chart
    gaps = np.log10(s[:-1] / s[1:])
    res = results["fig3-13"]
    assert _claim(res, "1500 rpm: the diagram's largest").vvtlab == int(np.argmax(gaps)) + 1
    assert _claim(res, "1500 rpm: gap 4→5").vvtlab == pytest.approx(gaps[3] - gaps[1],
                                                                    rel=1e-6)
    # the thesis's reasoning: the largest gap after orders 2..6
    assert _claim(res, "1500 rpm: order by").vvtlab == int(np.argmax(gaps[1:6])) + 2


def _windows(t: np.ndarray, r: np.ndarray) -> list[tuple[int, int, float]]:
    """(first, end, step sign) of each transition of the square-wave reference."""
    ch = [*list(np.nonzero(np.diff(r) != 0)[0] + 1), t.size]
    return [(a, b, float(np.sign(r[a] - r[a - 1]))) for a, b in itertools.pairwise(ch)]


def test_effort_at_900rpm_45psi_recomputed_from_the_commands(results) -> None:
    # RMS of u - u_final (mean of the last 0.25 s) over each advance step, from the raw run
    _, shown = _step_runs(0)
    t = shown["PI"].time
    eff = {}
    for name in ("PI", "OCC"):
        u = np.asarray(shown[name].command, dtype=float)
        per = []
        for a, b, sgn in _windows(t, np.asarray(shown["ref"], dtype=float)):
            if sgn > 0:
                uu, tt = u[a:b], t[a:b]
                uf = uu[tt >= tt[-1] - 0.25 + 1e-12].mean()
                per.append(np.sqrt(np.mean((uu - uf) ** 2)))
        eff[name] = float(np.mean(per))
    got = _claim(results["fig3-24-effort"], "Fig. 3-24 (900 rpm, 45 psi) advance").vvtlab
    assert got == pytest.approx(eff["OCC"] / eff["PI"], rel=1e-9)


def test_settling_thesis_counts_from_the_printed_tables(results) -> None:
    res = results["table3-6-3-7-settling"]
    # Tables 3-6/3-7 as printed: OCC later than PI in every row (16/16)
    th36 = sum(v[3 * j] > v[3 * j + 1] for v in TABLE_3_6_7_TS.values() for j in (0, 1))
    assert th36 == 16 == _claim(res, "Tables 3-6/3-7: OCC settles later").thesis
    # Tables 3-10/3-11 as printed: OCC later in 15/16 (1200 rpm exhaust retard, motoring)
    th310 = sum(v[3] > v[2] for v in TABLE_3_10_11.values())
    assert th310 == 15 == _claim(res, "Tables 3-10/3-11: OCC settles later").thesis
    # vvtlab's dyno count from the step reports themselves (an unsettled step: infinite)
    from vvtlab.experiments._items.chapter3._step_claims import dyno_step_reports

    reps = dyno_step_reports(0)

    def ts(name: str, key: tuple) -> float:
        s = getattr(reps[(key[0], name, key[2], key[3])], key[1]).settling_time
        return math.inf if s is None else s

    n = sum(ts("OCC", k) > ts("PI", k) for k in TABLE_3_10_11)
    assert _claim(res, "Tables 3-10/3-11: OCC settles later").vvtlab == n


def test_command_chatter_recomputed_from_the_commands(results) -> None:
    _, shown = _step_runs(0)
    t = shown["PI"].time
    v = results["sec3.6.5-oscillation"].values
    for name in ("PI", "OCC"):
        u = np.asarray(shown[name].command, dtype=float)
        ptp = {1.0: [], -1.0: []}
        for a, b, sgn in _windows(t, np.asarray(shown["ref"], dtype=float)):
            tt = t[a:b]
            ptp[sgn].append(np.ptp(u[a:b][tt >= tt[-1] - 0.25 + 1e-12]))
        assert v[f"command ptp {name} 45 psi 900 rpm advance"] == pytest.approx(
            np.mean(ptp[1.0]), rel=1e-9)
        assert v[f"command ptp {name} 45 psi 900 rpm retard"] == pytest.approx(
            np.mean(ptp[-1.0]), rel=1e-9)


def test_engine_mode_and_zeros_recomputed(results) -> None:
    from vvtlab.identification import open_loop, qmarkov_cover_data

    # the printed 1000 rpm 4th-order model: a pair at 52.57 rad/s = 8.37 Hz (cycle 8.33 Hz)
    p = np.roots(TABLE_3_3["1000 rpm 4th"][1])
    f_th = np.abs(p[np.argmax(p.imag)]) / (2 * np.pi)
    res = results["table3-3-engine-mode"]
    c1000 = _claim(res, "1000 rpm, covariances from the data")
    assert c1000.thesis == pytest.approx(f_th / (1000 / 120), rel=1e-9)
    assert f_th == pytest.approx(8.366, abs=1e-3)
    # vvtlab's: eigenvalues of the data-covariance plant mapped by log(z)/dt, z = -1 modes
    # dropped; and (Fig. 3-15) its zeros by python-control's own computation
    for rpm, b in zip((1000.0, 1500.0), _table3_2_runs(0), strict=True):
        fit = qmarkov_cover_data(b.ident.estimate.markov, b.sim.measured[b.r.size // 4:],
                                 b.ident.q, 4, dt=0.005, W=float(np.var(b.r)))
        ol = open_loop(fit.model, "controller", 0.1)
        z = np.linalg.eigvals(np.asarray(ol.model.A))
        s = np.log(z[np.abs(np.angle(z)) < 0.9 * np.pi].astype(complex)) / 0.005
        f = np.abs(s) / (2 * np.pi)
        fc = rpm / 120
        best = f[np.argmin(np.abs(np.log(f / fc)))]
        assert _claim(res, f"{rpm:g} rpm, covariances").vvtlab == pytest.approx(best / fc,
                                                                                rel=1e-6)
        if rpm == 1000.0:
            zc = np.asarray(control.zeros(ol.continuous), dtype=complex)
            n_rhp = int(np.sum((zc.real > 0) & (zc.imag > 1e-9)))
            assert _claim(results["fig3-15"], "1000 rpm 4th-order plant").vvtlab == n_rhp


# ------------------------------------------------------------------ verdicts can flip

def _flips(claims_of, good, bad) -> None:
    """``good`` numbers give a passing verdict, ``bad`` (one number moved) 'differs'."""
    assert judge(claims_of(good)) != "differs"
    assert judge(claims_of(bad)) == "differs"


def test_effort_verdict_flips() -> None:
    real = effort.effort_numbers(0)
    level = {"PI": {"advance": 1.0, "retard": 1.0}, "OCC": {"advance": 0.6, "retard": 0.9},
             "LPV": {"advance": 0.8, "retard": 0.8}}
    good = dataclasses.replace(
        real, bench={k: level[k[0]][k[3]] for k in real.bench},
        dyno={k: 0.3 for k in real.dyno})
    bad = dataclasses.replace(good, dyno={k: 0.45 if k[0] == "OCC" else 0.3 for k in good.dyno})
    _flips(effort.effort_claims, good, bad)
    assert judge(effort.effort_claims(real)) == judge(
        [Claim.from_dict(c.to_dict()) for c in effort.effort_claims(real)])


def test_settling_verdict_flips() -> None:
    real = settling.settling_numbers(0)
    pi = {(p, r, d): settling._thesis_bench("3-4", "PI", (p, r, d))
          for (_, p, r, d) in real.bench}
    bench = {k: pi[k[1:]] * {"PI": 1.0, "OCC": 1.1, "LPV": 1.0}[k[0]] for k in real.bench}
    good = dataclasses.replace(real, bench=bench,
                               dyno={k: 1.0 if k[0] == "PI" else 2.0 for k in real.dyno})
    bad = dataclasses.replace(good, dyno={k: math.nan if k[0] == "PI" else 2.0
                                          for k in good.dyno})
    _flips(settling.settling_claims, good, bad)


def test_oscillation_verdict_flips() -> None:
    real = oscillation.oscillation_numbers(0)
    good = dataclasses.replace(
        real, bench_phase={k: 1.0 for k in real.bench_phase},
        bench_command={k: 0.6 if k[0] == "OCC" else 0.2 for k in real.bench_command},
        dyno_phase={k: 0.5 for k in real.dyno_phase})
    bad = dataclasses.replace(good, bench_command={k: 0.1 if k[0] == "OCC" else 0.2
                                                   for k in good.bench_command})
    _flips(oscillation.oscillation_claims, good, bad)


def test_order_selection_verdict_flips() -> None:
    real = bench_orders.order_numbers(0)
    tail = tuple(1e-4 * 0.98 ** k for k in range(20))
    thesis_like = (1.0, 0.01, 0.005, 0.004, 0.0005, 0.0004, *tail)
    good = dataclasses.replace(real, singular_values={**real.singular_values,
                                                      1500.0: thesis_like})
    # the 4th and 5th values close together: the gap 4→5 shrinks, the order moves to 5
    bad_sv = (1.0, 0.01, 0.005, 0.004, 0.0039, 0.0004, *tail)
    bad = dataclasses.replace(real, singular_values={**real.singular_values, 1500.0: bad_sv})
    _flips(bench_orders.order_claims, good, bad)


def test_engine_mode_and_nmp_verdicts_flip() -> None:
    real = engine_mode.engine_mode_numbers(0)
    d = engine_mode.data_cover_numbers(0)
    w = {r: 2 * np.pi * r / 120 for r in (1000.0, 1500.0)}
    mode = {r: (-0.01 + 1.01j * w[r], -0.01 - 1.01j * w[r]) for r in w}
    # without any pole within 20 % of the cycle frequency vs with a lightly damped pair at it
    bare = {r: tuple(p for p in d.poles[r] if abs(abs(p) / w[r] - 1) > 0.2) for r in w}
    good = dataclasses.replace(d, poles={r: bare[r] + mode[r] for r in w}, poles_no_cam=bare)
    _flips(lambda x: engine_mode.engine_mode_claims(real, x), good,
           dataclasses.replace(good, poles=bare))
    # ... and a mode that stays without the disturbance is not the thesis's cause
    _flips(lambda x: engine_mode.engine_mode_claims(real, x), good,
           dataclasses.replace(good, poles_no_cam=good.poles))
    z_good = {**d.zeros, 1000.0: (0.3 + 1.01j * w[1000.0], 0.3 - 1.01j * w[1000.0])}
    z_bad = {**d.zeros, 1000.0: (3.0 + 4.8j * w[1000.0], 3.0 - 4.8j * w[1000.0])}
    good_z = dataclasses.replace(good, zeros=z_good)
    _flips(engine_mode.nmp_claims, good_z, dataclasses.replace(good, zeros=z_bad))


# ------------------------------------------------------------------ the new figures

def test_comparison_figures_draw_and_refuse_bad_input(tmp_path) -> None:
    from vvtlab.plotting import plot_metric_bars, plot_pole_zero_map

    path = tmp_path / "pz.png"
    fig = plot_pole_zero_map({"G": ([-1 + 2j, -1 - 2j], [3.0])}, circles={"cycle": 2.0},
                             limit=5.0, path=path)
    assert path.stat().st_size > 0 and len(fig.axes) == 1
    assert fig.axes[0].get_xlim() == (-5.0, 5.0)
    path = tmp_path / "bars.png"
    fig = plot_metric_bars({"a": {"PI": 1.0, "OCC": math.nan}, "b": {"PI": 2.0}},
                           ylabel="effort, V", path=path)
    assert path.stat().st_size > 0
    # the NaN bar is marked, the missing one is not
    assert [t.get_text() for t in fig.axes[0].texts] == ["n/a"]
    with pytest.raises(ValueError, match="maps"):
        plot_pole_zero_map({})
    with pytest.raises(ValueError, match="limit"):
        plot_pole_zero_map({"G": ([-1.0], [])}, limit=-1.0)
    with pytest.raises(ValueError, match="groups"):
        plot_metric_bars({}, ylabel="x")

"""Notebook display: short reprs and HTML for the result types, plotting on the caller's axes,
and no matplotlib backend switching anywhere in vvtlab."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import control
import numpy as np
import pytest

import vvtlab as v
from vvtlab.identification import PrbsOptions
from vvtlab.io import EventChannel, Record, Summary, format_values
from vvtlab.plotting import (
    plot_bode_comparison,
    plot_runs,
    plot_simulation,
    plot_singular_values,
    plot_step_comparison,
)

SRC = Path(__file__).resolve().parents[1] / "src" / "vvtlab"
DT = 0.005


@pytest.fixture(scope="module")
def results():
    g = control.c2d(control.ss(control.tf([1.0], [1.0, 1.0, 1.0])), DT)
    r = v.inverse_prbs(11, periods=2)
    y = control.forced_response(g, U=r).outputs
    ident = v.identify(r, y, dt=DT, q=60, order=2, options=PrbsOptions(prbs_order=11))
    design = v.design.thesis_occ("3.33")
    sim = v.simulate(v.plants.make_plant("hil"), design.controller, 10.0, duration=0.5)
    rec = Record(dt=DT, t0=1234.5, fast={"r": r[:400], "u": r[:400]},
                 events={"phase": EventChannel(1234.5 + np.arange(50) * 0.04, np.zeros(50))},
                 units={"r": "degCA", "phase": "degCA"})
    return {"Record": rec, "Identification": ident, "OCCDesign": design,
            "SimulationResult": sim,
            "Comparison": v.compare(ident.model, r, y, dt=DT),
            "ResidualAnalysis": v.resid(ident.model, r, y, dt=DT)}


@pytest.mark.parametrize("kind", ["Record", "Identification", "OCCDesign", "SimulationResult",
                                  "Comparison", "ResidualAnalysis"])
def test_repr_is_short_and_html_is_a_table(results, kind):
    obj = results[kind]
    text = repr(obj)
    lines = text.splitlines()
    assert lines[0] == kind and 3 <= len(lines) <= 14, text
    assert all(len(ln) <= 120 for ln in lines), text
    html = obj._repr_html_()
    assert html.startswith("<div><strong>" + kind) and "<table>" in html
    assert html.count("<tr>") == sum(1 for ln in lines[1:] if not ln.startswith("  note:"))


def test_identification_repr_shows_the_engineers_numbers(results):
    res = results["Identification"]
    text = repr(res)
    assert f"q = {res.q}, order {res.order}" in text
    assert format_values(v.identification.dc_gain(res.model)) in text  # DC gain
    assert format_values(np.sort_complex(res.continuous.poles())) in text  # poles, rad/s
    assert "Markov fit" in text and "G: u → y" in text
    # the true plant 1/(s^2+s+1): DC gain 1 and poles -0.5 ± 0.866j, from the numbers shown
    assert "-0.5±0.866j" in text


def test_occ_repr_shows_bounds_and_cost(results):
    d = results["OCCDesign"]
    text = repr(d)
    assert "converged" in text and f"{d.cost:.6g}" in text
    assert f"ybar {format_values(d.ybar)}" in text and "e → u" in text


def test_summary_escapes_html():
    s = Summary("<b>", (("a<", "x & y"),), ("n>",))
    assert "<b>" not in s.html() and "&lt;b&gt;" in s.html()
    assert "x &amp; y" in s.html() and "n&gt;" in s.html()
    assert format_values([1.0, -1 + 2j, -1 - 2j]) == "[1, -1±2j]"


def test_plots_draw_on_the_callers_axes(results):
    from matplotlib.figure import Figure

    res, sim = results["Identification"], results["SimulationResult"]
    fig = Figure()
    ax = fig.subplots()
    assert plot_singular_values(res, ax=ax) is fig
    assert ax.lines[0].get_ydata()[0] == pytest.approx(1.0)  # the normalized eigenvalues
    fig2 = Figure()
    ax2 = fig2.subplots()
    assert plot_step_comparison({"G": res.model}, ax=ax2) is fig2 and len(ax2.lines) == 1
    fig3 = Figure()
    axes = fig3.subplots(2, 1)
    assert plot_bode_comparison({"G": res.model}, ax=axes) is fig3
    assert len(axes[0].lines) == 1 and len(axes[1].lines) == 1
    fig4 = Figure()
    assert plot_simulation(sim, fig=fig4) is fig4 and len(fig4.axes) == 2
    fig5 = Figure()
    ax5 = fig5.subplots()
    assert plot_runs({"occ": sim}, ax=ax5, effort=False) is fig5 and len(ax5.lines) == 2
    with pytest.raises(ValueError, match="2 matplotlib Axes"):
        plot_bode_comparison({"G": res.model}, ax=ax)
    with pytest.raises(ValueError, match="ax or fig"):
        plot_simulation(sim, ax=axes, fig=fig4)


def test_no_backend_selection_in_the_source():
    calls = []
    for path in SRC.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) \
                    and node.func.attr in ("use", "switch_backend"):
                base = node.func.value
                if isinstance(base, ast.Name) and base.id in ("matplotlib", "plt", "mpl"):
                    calls.append(str(path.relative_to(SRC)))
    assert not calls


def test_importing_and_plotting_keeps_the_backend(results):
    code = textwrap.dedent("""
        import matplotlib
        matplotlib.use("svg")
        import numpy as np, control
        import vvtlab, vvtlab.plotting as vp
        g = control.c2d(control.ss(control.tf([1.0], [1.0, 1.0])), 0.005)
        vp.plot_step_comparison({"g": g})
        print(matplotlib.get_backend())
    """)
    env = {k: val for k, val in os.environ.items() if k != "MPLBACKEND"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "svg"


def test_reproduction_figures_draw_into_the_callers_figure(results, tmp_path):
    from matplotlib.figure import Figure

    from vvtlab.plotting._chapter3 import plot_step_curves
    from vvtlab.plotting._chapter4 import plot_transitions

    sim = results["SimulationResult"]
    fig = Figure()
    assert plot_transitions({"hil": {"occ": sim}}, fig=fig) is fig and len(fig.axes) == 1
    fig2 = Figure()
    assert plot_step_curves(sim.time, {"occ": sim.phase}, path=tmp_path / "s.png",
                            fig=fig2) is fig2
    assert len(fig2.axes) == 1 and len(fig2.axes[0].lines) == 1
    assert (tmp_path / "s.png").read_bytes()[:4] == b"\x89PNG"

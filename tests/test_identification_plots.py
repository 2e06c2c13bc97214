"""Identification figures (vvtlab.plotting): singular values, Bode, step."""

from __future__ import annotations

import control
import numpy as np
import pytest

import vvtlab
from vvtlab.identification import PrbsOptions
from vvtlab.plotting import plot_bode_comparison, plot_singular_values, plot_step_comparison

DT = 0.005


@pytest.fixture(scope="module")
def ident():
    g = control.c2d(control.ss(control.tf([1.0], [1.0, 1.0, 1.0])), DT)
    r = vvtlab.inverse_prbs(11, periods=2)  # Table 2-4 setting for G2
    y = control.forced_response(g, U=r).outputs
    return vvtlab.identify(r, y, dt=DT, q=60, order=2, options=PrbsOptions(prbs_order=11)), g


def test_singular_value_chart_marks_orders(tmp_path, ident):
    res, _ = ident
    fig = plot_singular_values(res, path=tmp_path / "sv.png")
    ax = fig.axes[0]
    ys = ax.lines[0].get_ydata()
    assert ys[0] == pytest.approx(1.0) and np.all(np.diff(ys) <= 0)
    assert any("order 2" in t.get_text() for t in ax.get_legend().get_texts())
    assert (tmp_path / "sv.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(ValueError, match="must not be empty"):
        plot_singular_values([])


def test_bode_and_step_comparison(tmp_path, ident):
    res, g = ident
    models = {"true": g, "identified": res.model, "continuous": res.continuous}
    fig = plot_bode_comparison(models, path=tmp_path / "b.svg")
    assert len(fig.axes) == 2 and len(fig.axes[0].lines) == 3
    mag_true = fig.axes[0].lines[0].get_ydata()
    mag_id = fig.axes[0].lines[1].get_ydata()
    # linear magnitudes agree to 3 % of the peak ((2.14) quality: DC within 0.4 %)
    lin = np.abs(10 ** (mag_true / 20) - 10 ** (mag_id / 20))
    assert np.max(lin) < 0.03 * np.max(10 ** (mag_true / 20))
    assert (tmp_path / "b.svg").read_text().lstrip().startswith("<?xml")
    fig2 = plot_step_comparison(models, t_final=10.0, path=tmp_path / "s.png")
    assert len(fig2.axes[0].lines) == 3
    with pytest.raises(ValueError, match="at least one model"):
        plot_bode_comparison({})
    with pytest.raises(ValueError, match="t_final"):
        plot_step_comparison(models, t_final=-1.0)
    with pytest.raises(ValueError, match="not SISO"):
        plot_bode_comparison({"mimo": control.ss(np.eye(2) * 0.5, np.eye(2), np.eye(2),
                                                 np.zeros((2, 2)), DT)})


def test_bode_comparison_shades_the_per_period_band(tmp_path):
    g = control.c2d(control.ss(control.tf([1.0], [0.3, 1.0])), DT)
    r = vvtlab.inverse_prbs(9, periods=5)
    y = np.asarray(control.forced_response(g, U=r).outputs).ravel()
    y = y + 0.05 * np.random.default_rng(2).standard_normal(y.size)
    res = vvtlab.identify(r, y, dt=DT, q=60, order=1, options=PrbsOptions(prbs_order=9))
    assert res.band is not None and res.band.periods == 4
    fig = plot_bode_comparison({"identified": res.model}, band=res.band,
                               path=tmp_path / "band.png")
    polys = fig.axes[0].collections
    assert len(polys) == 1 and "4 periods" in polys[0].get_label()
    # the shaded region spans the band (dB) at the band's own frequencies
    verts = polys[0].get_paths()[0].vertices
    hi_db = 20 * np.log10(res.band.upper.max())
    assert verts[:, 1].max() == pytest.approx(hi_db, abs=1e-6)

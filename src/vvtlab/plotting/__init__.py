"""Figures (the only package that imports matplotlib, lazily; no backend is ever selected).

Computation stays in the library; these functions only draw results.  Each takes
``ax=`` (the Axes to draw on; a sequence of Axes, or ``fig=``, for multi-panel
figures), returns the ``matplotlib.figure.Figure`` and saves it atomically when
``path=`` is given — so they draw inline in a notebook as well as into files.
"""

from vvtlab.plotting._comparison import plot_metric_bars, plot_pole_zero_map
from vvtlab.plotting._demo import plot_runs
from vvtlab.plotting._identification import (
    plot_bode_comparison,
    plot_singular_values,
    plot_step_comparison,
)
from vvtlab.plotting._simulation import plot_simulation
from vvtlab.plotting._sweep import plot_operating_map, plot_robustness

__all__: list[str] = [
    "plot_bode_comparison",
    "plot_metric_bars",
    "plot_operating_map",
    "plot_pole_zero_map",
    "plot_robustness",
    "plot_runs",
    "plot_simulation",
    "plot_singular_values",
    "plot_step_comparison",
]

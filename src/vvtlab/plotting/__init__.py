"""Figures (the only package that imports matplotlib, lazily, Agg backend).

Computation stays in the library; these functions only draw results.
"""

from vvtlab.plotting._demo import plot_runs
from vvtlab.plotting._identification import (
    plot_bode_comparison,
    plot_singular_values,
    plot_step_comparison,
)
from vvtlab.plotting._simulation import plot_simulation

__all__: list[str] = [
    "plot_bode_comparison",
    "plot_runs",
    "plot_simulation",
    "plot_singular_values",
    "plot_step_comparison",
]

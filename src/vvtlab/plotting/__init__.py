"""vvtlab.plotting (under construction; see the issue that builds it)."""

from vvtlab.plotting._identification import (
    plot_bode_comparison,
    plot_singular_values,
    plot_step_comparison,
)
from vvtlab.plotting._simulation import plot_simulation

__all__: list[str] = [
    "plot_bode_comparison",
    "plot_simulation",
    "plot_singular_values",
    "plot_step_comparison",
]

"""Figures (the only package that imports matplotlib, lazily; no backend is ever selected).

Computation stays in the library; these functions only draw results.  Each takes
``ax=`` (the Axes to draw on; a sequence of Axes, or ``fig=``, for multi-panel
figures), returns the ``matplotlib.figure.Figure`` and saves it atomically when
``path=`` is given — so they draw inline in a notebook as well as into files.

The chapter figures of the thesis reproduction (``plot_bode_curves``,
``plot_order_selection``, ``plot_step_curves``; ``plot_transitions``,
``plot_identified_bode``, ``plot_frequency_table``, ``plot_viscosity``) draw
precomputed curves: frequency responses, step runs, tables of numbers.

``plot_frequency_estimate``, ``plot_comparison``, ``plot_residuals`` and
``plot_identification`` draw identification results; they back those results'
``.plot()`` methods (which return the Axes, resolved through ``vvtlab._lazy.draw`` so
that identification never imports plotting).
"""

from typing import TYPE_CHECKING

from vvtlab._lazy import lazy_exports

if TYPE_CHECKING:
    from vvtlab.plotting._chapter3 import (
        plot_bode_curves,
        plot_order_selection,
        plot_step_curves,
    )
    from vvtlab.plotting._chapter4 import (
        plot_frequency_table,
        plot_identified_bode,
        plot_transitions,
        plot_viscosity,
    )
    from vvtlab.plotting._comparison import plot_metric_bars, plot_pole_zero_map
    from vvtlab.plotting._demo import plot_runs
    from vvtlab.plotting._estimates import (
        plot_comparison,
        plot_frequency_estimate,
        plot_identification,
        plot_residuals,
    )
    from vvtlab.plotting._identification import (
        plot_bode_comparison,
        plot_singular_values,
        plot_step_comparison,
    )
    from vvtlab.plotting._simulation import plot_simulation
    from vvtlab.plotting._sweep import plot_operating_map, plot_robustness

__all__: list[str] = [
    "plot_bode_comparison",
    "plot_bode_curves",
    "plot_comparison",
    "plot_frequency_estimate",
    "plot_frequency_table",
    "plot_identification",
    "plot_identified_bode",
    "plot_metric_bars",
    "plot_operating_map",
    "plot_order_selection",
    "plot_pole_zero_map",
    "plot_residuals",
    "plot_robustness",
    "plot_runs",
    "plot_simulation",
    "plot_singular_values",
    "plot_step_comparison",
    "plot_step_curves",
    "plot_transitions",
    "plot_viscosity",
]

__getattr__, __dir__ = lazy_exports(__name__, {
    "vvtlab.plotting._chapter3": ("plot_bode_curves", "plot_order_selection",
                                  "plot_step_curves"),
    "vvtlab.plotting._chapter4": ("plot_frequency_table", "plot_identified_bode",
                                  "plot_transitions", "plot_viscosity"),
    "vvtlab.plotting._comparison": ("plot_metric_bars", "plot_pole_zero_map"),
    "vvtlab.plotting._demo": ("plot_runs",),
    "vvtlab.plotting._estimates": ("plot_comparison", "plot_frequency_estimate",
                                   "plot_identification", "plot_residuals"),
    "vvtlab.plotting._identification": ("plot_bode_comparison", "plot_singular_values",
                                        "plot_step_comparison"),
    "vvtlab.plotting._simulation": ("plot_simulation",),
    "vvtlab.plotting._sweep": ("plot_operating_map", "plot_robustness"),
})

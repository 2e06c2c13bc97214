"""vvtlab.plotting (under construction; see the issue that builds it)."""

from vvtlab.plotting._simulation import plot_simulation

__all__: list[str] = ["plot_simulation"]

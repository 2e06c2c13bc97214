"""Plants: the HIL reference model, virtual hydraulic and electric VVT benches,
the engine dyno.  Every plant satisfies :class:`Plant`.
"""

from vvtlab.plants._protocol import Plant

__all__ = ["Plant"]

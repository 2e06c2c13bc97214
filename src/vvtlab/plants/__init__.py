"""Plants: the HIL reference model, virtual hydraulic and electric VVT benches,
the engine dyno.  Every plant satisfies :class:`Plant`.
"""

from vvtlab.plants._hil import HILPlant, hil_reference_model
from vvtlab.plants._linear import LinearPlant
from vvtlab.plants._protocol import Plant
from vvtlab.plants._registry import make_plant, plant_names, register_plant

__all__ = [
    "HILPlant",
    "LinearPlant",
    "Plant",
    "hil_reference_model",
    "make_plant",
    "plant_names",
    "register_plant",
]


def _register_builtin() -> None:
    from vvtlab.plants._hil import _make_hil

    register_plant("hil", _make_hil, description="HIL reference model (3.25)")


_register_builtin()

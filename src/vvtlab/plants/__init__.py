"""Plants: the HIL reference model, virtual hydraulic and electric VVT benches,
the engine dyno.  Every plant satisfies :class:`Plant`.
"""

from vvtlab.plants._dyno import EngineDyno, EngineDynoParams, engine_dyno_model
from vvtlab.plants._evvt import CamTorque, EVVTLinear, EVVTModel, evvt_linear_model
from vvtlab.plants._evvt_bench import EVVTBench
from vvtlab.plants._hil import HILPlant, hil_reference_model
from vvtlab.plants._hydraulic import HydraulicBench, HydraulicBenchParams, hydraulic_bench_model
from vvtlab.plants._linear import LinearPlant
from vvtlab.plants._phaser import PhaserHardware
from vvtlab.plants._protocol import Plant
from vvtlab.plants._registry import make_plant, plant_names, register_plant

__all__ = [
    "CamTorque",
    "EVVTBench",
    "EVVTLinear",
    "EVVTModel",
    "EngineDyno",
    "EngineDynoParams",
    "HILPlant",
    "HydraulicBench",
    "HydraulicBenchParams",
    "LinearPlant",
    "PhaserHardware",
    "Plant",
    "engine_dyno_model",
    "evvt_linear_model",
    "hil_reference_model",
    "hydraulic_bench_model",
    "make_plant",
    "plant_names",
    "register_plant",
]


def _register_builtin() -> None:
    from vvtlab.plants._hil import _make_hil

    register_plant("hil", _make_hil, description="HIL reference model (3.25)")

    from vvtlab.plants._evvt import _make_evvt_linear, _make_evvt_model
    from vvtlab.plants._evvt_bench import _make_evvt_bench

    register_plant("evvt-model", _make_evvt_model,
                   description="electric VVT physics model with cam torque (4.1)-(4.31)")
    register_plant("evvt-linear", _make_evvt_linear,
                   description="electric VVT linear design model (4.35)")
    register_plant("evvt-bench", _make_evvt_bench,
                   description="virtual electric VVT bench with oil-viscosity speed cap (§4.5-4.7)")

    from vvtlab.plants._dyno import _make_engine_dyno
    from vvtlab.plants._hydraulic import _make_hydraulic_bench

    register_plant("hydraulic-bench", _make_hydraulic_bench,
                   description="virtual hydraulic VVT bench, 900-1800 rpm, 45-60 psi (§3.5-3.7)")
    register_plant("engine-dyno", _make_engine_dyno,
                   description="engine dyno, intake + exhaust hydraulic phasers (§3.8-3.9)")


_register_builtin()

"""Plants: the HIL reference model, virtual hydraulic and electric VVT benches,
the engine dyno.  Every plant satisfies :class:`Plant`.
"""

from vvtlab.plants._calibration import (
    CALIBRATION_TARGETS,
    CalibrationTarget,
    calibration_markdown,
    calibration_target_for,
)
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
    "CALIBRATION_TARGETS",
    "CalibrationTarget",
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
    "calibration_markdown",
    "calibration_target_for",
    "engine_dyno_model",
    "evvt_linear_model",
    "hil_reference_model",
    "hydraulic_bench_model",
    "make_plant",
    "plant_names",
    "register_plant",
]

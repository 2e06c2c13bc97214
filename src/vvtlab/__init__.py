"""vvtlab: closed-loop multi-rate identification and OCC control design for VVT actuators.

The pipeline (see ``docs/conventions.md``)::

    excite (inverse PRBS) -> record (multi-rate, closed loop) -> Markov parameters
      -> q-Markov COVER -> closed-loop model -> open-loop plant -> OCC / PI design
      -> multi-rate closed-loop simulation -> metrics and reports
"""

from vvtlab.design import OCCDesign, discretize, lqg, occ
from vvtlab.identification import Identification, compare, identify, resid
from vvtlab.io import EventChannel, Record, load_model, read_record, save_model, write_record
from vvtlab.signals import inverse_prbs, mseq, prbs
from vvtlab.simulation import SimulationResult, simulate

__version__ = "0.1.0"

__all__ = [
    "EventChannel",
    "Identification",
    "OCCDesign",
    "Record",
    "SimulationResult",
    "__version__",
    "compare",
    "discretize",
    "identify",
    "inverse_prbs",
    "load_model",
    "lqg",
    "mseq",
    "occ",
    "prbs",
    "read_record",
    "resid",
    "save_model",
    "simulate",
    "write_record",
]

"""vvtlab: closed-loop multi-rate identification and OCC control design for VVT actuators.

The pipeline (see ``docs/conventions.md``)::

    excite (inverse PRBS) -> record (multi-rate, closed loop) -> Markov parameters
      -> q-Markov COVER -> closed-loop model -> open-loop plant -> OCC / PI design
      -> multi-rate closed-loop simulation -> metrics and reports
"""

from vvtlab.design import OCCDesign, discretize, lqg, occ
from vvtlab.identification import (
    Identification,
    estimate_markov,
    identify,
    open_loop,
    qmarkov_cover,
)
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
    "discretize",
    "estimate_markov",
    "identify",
    "inverse_prbs",
    "load_model",
    "lqg",
    "mseq",
    "occ",
    "open_loop",
    "prbs",
    "qmarkov_cover",
    "read_record",
    "save_model",
    "simulate",
    "write_record",
]

"""vvtlab: closed-loop multi-rate identification and OCC control design for VVT actuators.

The pipeline (see ``docs/conventions.md``)::

    excite (inverse PRBS) -> record (multi-rate, closed loop) -> Markov parameters
      -> q-Markov COVER -> closed-loop model -> open-loop plant -> OCC / PI design
      -> multi-rate closed-loop simulation -> metrics and reports

The names below are imported on first use (``vvtlab._lazy``), so ``import vvtlab``
is fast; ``from vvtlab import identify`` works as usual.
"""

from typing import TYPE_CHECKING

from vvtlab._lazy import lazy_exports

if TYPE_CHECKING:
    from vvtlab.design import OCCDesign, discretize, lqg, occ
    from vvtlab.identification import (
        Identification,
        compare,
        estimate_markov,
        identify,
        open_loop,
        qmarkov_cover,
        resid,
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
    "compare",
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
    "resid",
    "save_model",
    "simulate",
    "write_record",
]

__getattr__, __dir__ = lazy_exports(__name__, {
    "vvtlab.design": ("OCCDesign", "discretize", "lqg", "occ"),
    "vvtlab.identification": ("Identification", "compare", "estimate_markov", "identify",
                              "open_loop", "qmarkov_cover", "resid"),
    "vvtlab.io": ("EventChannel", "Record", "load_model", "read_record", "save_model",
                  "write_record"),
    "vvtlab.signals": ("inverse_prbs", "mseq", "prbs"),
    "vvtlab.simulation": ("SimulationResult", "simulate"),
}, subpackages=("app", "cli", "design", "experiments", "identification", "io", "metrics",
                "plants", "plotting", "signals", "simulation"))

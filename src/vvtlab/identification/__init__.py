"""Closed-loop multi-rate PRBS q-Markov COVER identification (thesis ch. 2, §3.2, §3.4).

Entry point
-----------
identify, Identification
    Data -> Markov parameters -> q-Markov COVER -> open-loop plant -> d2c.

Markov parameters
-----------------
markov_prbs, markov_white, markov_general, MarkovEstimate, event_ticks
    Exact periodic (inverse) PRBS estimator, white-noise correlation,
    OKID / ARX least squares; multi-rate event-to-tick assignment.

Realization and closed loop
---------------------------
qmarkov_cover, CoverRealization, suggest_order
    q-Markov COVER with data-matrix eigenvalues and largest-gap order.
open_loop_from_closed_loop, as_controller
    General (2.10), controller (2.11 / 3.2) and compensator (2.12) setups.

Model tools
-----------
d2c, cancel_pole_zero, minimal_realization, remove_mode, balanced_truncation, siso_zeros,
dc_gain, frequency_response, fit_percent
"""

from vvtlab.identification._closedloop import as_controller, open_loop_from_closed_loop
from vvtlab.identification._cover import CoverRealization, qmarkov_cover, suggest_order
from vvtlab.identification._identify import Identification, identify
from vvtlab.identification._lti import (
    balanced_truncation,
    cancel_pole_zero,
    d2c,
    dc_gain,
    fit_percent,
    frequency_response,
    minimal_realization,
    remove_mode,
    siso_zeros,
)
from vvtlab.identification._markov import (
    MarkovEstimate,
    event_ticks,
    markov_general,
    markov_prbs,
    markov_white,
)

__all__ = [
    "CoverRealization",
    "Identification",
    "MarkovEstimate",
    "as_controller",
    "balanced_truncation",
    "cancel_pole_zero",
    "d2c",
    "dc_gain",
    "event_ticks",
    "fit_percent",
    "frequency_response",
    "identify",
    "markov_general",
    "markov_prbs",
    "markov_white",
    "minimal_realization",
    "open_loop_from_closed_loop",
    "qmarkov_cover",
    "remove_mode",
    "siso_zeros",
    "suggest_order",
]

"""Closed-loop multi-rate PRBS q-Markov COVER identification (thesis ch. 2, §3.2, §3.4).

Entry point
-----------
identify, Identification
    Data -> Markov parameters -> q-Markov COVER -> open-loop plant -> d2c; the data
    are arrays ``u, y`` with ``dt``, or a ``Record`` / ``control.TimeResponseData``
    with ``input=``, ``output=`` naming the channels (models carry the signal names:
    plant ``u -> phase``, controller ``e -> u``).
label_identification
    Rename the signals of a result.  ``identify_record`` was removed (a TypeError
    naming ``identify(data, input=..., output=...)``).
PrbsOptions, MarkovOptions, LoopOptions, CancelRule, OrderSelection, IdentifyOptions
    Option groups with named defaults (PRBS estimator, Markov estimate, closed loop to
    open loop, cancellation rule, order selection), given to ``identify(...,
    options=...)``; ``IdentifyOptions`` is the set a run used (``Identification.options``).
OrderChoice, OrderScore, ResponseBand
    Order selection report; uncertainty band (per-period PRBS estimates, record
    segments, or output-error refits on each period).
RecordValidation, TrustVerdict, TrustOptions
    The model simulated on its own record in the experiment's loop, the verdict and
    its thresholds (``Identification.validation`` / ``.trust``).
IdentificationError, ExcitationError, RecordTooShortError, OutputTimesError
    Named refusals: no excitation, too short a record (the minimum named), output
    times outside the input record.

Stages (callable one by one)
----------------------------
estimate_markov
    Markov parameters with the estimator chosen from the record (``notes`` say why).
markov_ratio, command_from_controller, held_output
    Two-stage closed loop: plant from ``r -> y`` and ``r -> u``.
open_loop, OpenLoop
    Setup formulas (2.10-2.12) and near pole/zero cancellation.

Markov parameters
-----------------
markov_prbs, markov_white, markov_general, MarkovEstimate, event_ticks
    Exact periodic (inverse) PRBS estimator, white-noise correlation,
    OKID / ARX least squares; multi-rate event-to-tick assignment.
markov_frequency_response
    Frequency response (Hz) of the FIR filter of Markov parameters.

Realization and closed loop
---------------------------
qmarkov_cover, CoverRealization, suggest_order, qmarkov_cover_data
    q-Markov COVER with data-matrix eigenvalues and largest-gap order; the output
    covariances formed from the Markov parameters or measured from the data.
open_loop_from_closed_loop, controller_statespace
    General (2.10), controller (2.11 / 3.2) and compensator (2.12) setups.

General inputs and validation
-----------------------------
GeneralOptions, default_arx_order
    Stability step and prediction-error refinement of ``method="general"``.
compare, Comparison, resid, ResidualAnalysis
    Fit % (simulation or one-step prediction) and residual tests on data.
estimate_frequency_response, FrequencyResponseEstimate
    Nonparametric (Welch-averaged ETFE) frequency response with coherence.
estimate_delay, DelayEstimate
    Dead time from the impulse response or the cross-correlation.
identification_metadata
    The model-file metadata of a result (what ``vvtlab identify`` and the app store).

Model tools
-----------
d2c, cancel_pole_zero, minimal_realization, remove_mode, balanced_truncation, siso_zeros,
dc_gain, frequency_response_hz, fit_percent

Choices made (and where they are documented)
--------------------------------------------
- Event samples between controller ticks go to the tick at or after them
  (``ceil``, :func:`event_ticks`); the identified fast-rate model lumps the
  sampling delay (thesis Fig. 3-4).
- Exact PRBS estimator: steady-state periods averaged after the measured start-up
  transient (only it is skipped by default, not a whole period); slow outputs
  are folded onto the residues of one period, which needs ``gcd(p, m) = 1``
  and enough periods (checked, :func:`markov_prbs`).  The inverse PRBS rejects
  an output offset (exactly unless every residue is seen in one half period
  only); the plain PRBS needs deviation data.
- Two simultaneous excitations (general setup): an inverse and a plain PRBS of
  one order (odd/even harmonics), or any inputs with the OKID estimator.
- ``order`` in :func:`identify` is the order of the realized model: the closed-loop
  model for the ``"formula"`` loop method (thesis Table 2-4; the plant comes out after
  the setup formula and the near pole/zero cancellation, SISO: origin band
  ``cancel_tol`` rad/s, or ``|s_p - s_z| <= cancel_rtol |Re s_p|``; MIMO: minimal
  realization only), the plant for ``"command"``.  ``order=None``/``"auto"``: scored
  candidates, stable and with the data's DC sign (:class:`OrderSelection`), the same
  rule in ``vvtlab identify --order auto`` and the demo.
- Event-sampled output in the controller setup: the ``"command"`` loop method (default)
  takes the plant from ``r -> y`` and ``r -> u`` (:func:`markov_ratio`), ``u`` the
  recorded command or ``K(r - y_held)``; the formula (3.2) mixes the sampled output
  with the held feedback (4 % DC error at 1000 rpm on the HIL loop).
- ``method="auto"`` (:func:`estimate_markov`): the exact periodic estimator where it is
  exact (PRBS, fast output or a regular slow output visiting every residue), the
  multi-rate FIR least squares otherwise (irregular tick spacing, missing residues).
- ``method="general"`` (:class:`GeneralOptions`): OKID order from the record length;
  a stable model unless the OKID Markov parameters grow (unstable COVER poles
  reflected, else a warning); simulation-error refinement (stable) or one-step
  prediction-error refinement in innovation form (unstable plant, gain in
  ``Identification.predictor_gain``); the deviation model (means removed).
- Evidence on every result (issue 21): ``validation`` simulates the model in the
  experiment's own loop (closed-loop setups through the known controller, holding the
  model output at the measured samples' ticks) and judges it by a model-error model
  (:class:`TrustOptions`); ``band`` per case (:class:`ResponseBand`: per-period exact
  estimates, output-error refits per period/segment, or per-segment FIR); ``trust``
  names each reason against the model, also as a ``RuntimeWarning``.
- Event-sampled output, two-stage route or open loop: ``MarkovOptions.event_estimator``
  ``"auto"`` refines the FIR/COVER model on the output samples (output error) and keeps
  it under one rule with the general refinement: never a lower validation fit, a new
  negative-real z-pole or a pole toward the unit circle only for more than
  ``keep_margin`` points.
- Refusals: :class:`ExcitationError`, :class:`RecordTooShortError` (names the
  minimum), :class:`OutputTimesError`.
- Continuous controllers are discretized by Tustin (``controller_discretization``)
  for approach (a); approach (b) solves with the continuous controller.
"""

import warnings
from typing import Any

from vvtlab.identification._band import ResponseBand
from vvtlab.identification._closedloop import controller_statespace, open_loop_from_closed_loop
from vvtlab.identification._cover import CoverRealization, qmarkov_cover, suggest_order
from vvtlab.identification._cover_data import qmarkov_cover_data
from vvtlab.identification._data import MarkovEstimate, event_ticks, markov_frequency_response
from vvtlab.identification._delay import DelayEstimate, estimate_delay
from vvtlab.identification._errors import (
    ExcitationError,
    IdentificationError,
    OutputTimesError,
    RecordTooShortError,
)
from vvtlab.identification._evidence import RecordValidation, TrustVerdict
from vvtlab.identification._general import GeneralOptions, default_arx_order
from vvtlab.identification._identify import Identification, identify
from vvtlab.identification._labels import label_identification
from vvtlab.identification._lti import (
    balanced_truncation,
    cancel_pole_zero,
    d2c,
    dc_gain,
    fit_percent,
    frequency_response_hz,
    minimal_realization,
    remove_mode,
    siso_zeros,
)
from vvtlab.identification._markov_ls import markov_general, markov_white
from vvtlab.identification._markov_prbs import markov_prbs
from vvtlab.identification._metadata import identification_metadata
from vvtlab.identification._nonparametric import (
    FrequencyResponseEstimate,
    estimate_frequency_response,
)
from vvtlab.identification._options import (
    CancelRule,
    IdentifyOptions,
    LoopOptions,
    MarkovOptions,
    OrderSelection,
    PrbsOptions,
    TrustOptions,
)
from vvtlab.identification._order import OrderChoice, OrderScore
from vvtlab.identification._record_input import identify_record  # noqa: F401 (removed: raises)
from vvtlab.identification._stages import (
    OpenLoop,
    command_from_controller,
    estimate_markov,
    held_output,
    markov_ratio,
    open_loop,
)
from vvtlab.identification._validation import Comparison, ResidualAnalysis, compare, resid

__all__ = [
    "CancelRule",
    "Comparison",
    "CoverRealization",
    "DelayEstimate",
    "ExcitationError",
    "FrequencyResponseEstimate",
    "GeneralOptions",
    "Identification",
    "IdentificationError",
    "IdentifyOptions",
    "LoopOptions",
    "MarkovEstimate",
    "MarkovOptions",
    "OpenLoop",
    "OrderChoice",
    "OrderScore",
    "OrderSelection",
    "OutputTimesError",
    "PrbsOptions",
    "RecordTooShortError",
    "RecordValidation",
    "ResidualAnalysis",
    "ResponseBand",
    "TrustOptions",
    "TrustVerdict",
    "balanced_truncation",
    "cancel_pole_zero",
    "command_from_controller",
    "compare",
    "controller_statespace",
    "d2c",
    "dc_gain",
    "default_arx_order",
    "estimate_delay",
    "estimate_frequency_response",
    "estimate_markov",
    "event_ticks",
    "fit_percent",
    "frequency_response_hz",
    "held_output",
    "identification_metadata",
    "identify",
    "label_identification",
    "markov_frequency_response",
    "markov_general",
    "markov_prbs",
    "markov_ratio",
    "markov_white",
    "minimal_realization",
    "open_loop",
    "open_loop_from_closed_loop",
    "qmarkov_cover",
    "qmarkov_cover_data",
    "remove_mode",
    "resid",
    "siso_zeros",
    "suggest_order",
]

#: Old names kept one release for callers (not in ``__all__``): each warns once used.
_DEPRECATED = {
    # identification.as_controller returned a StateSpace, simulation.as_controller a
    # (Controller, str) pair: one name, two meanings
    "as_controller": ("controller_statespace", controller_statespace),
    # python-control's frequency_response takes rad/s and returns (p, m, F); this one
    # takes Hz and returns (F, p, m)
    "frequency_response": ("frequency_response_hz", frequency_response_hz),
}


def __getattr__(name: str) -> Any:
    if name in _DEPRECATED:
        new, func = _DEPRECATED[name]
        warnings.warn(f"vvtlab.identification.{name} is deprecated, use {new}",
                      DeprecationWarning, stacklevel=2)
        return func
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

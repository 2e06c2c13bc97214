"""Why each failing reproduction claim fails: one cause from a fixed set, with its evidence.

Like the calibration registry (:data:`vvtlab.plants.CALIBRATION_TARGETS`), the causes are
typed once, here, by item id and a regular expression on the claim name; :class:`ItemResult`
sets the ``cause`` of every listed claim, ``summary.json`` carries it, and the report groups
the failing claims by cause.  A failing claim no entry lists has no cause, which the
chapter tests reject (a new failure must be explained before it is committed).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Literal, get_args

__all__ = ["CAUSES", "CLAIM_CAUSES", "Cause", "ClaimCause", "cause_for"]

#: Why a claim fails (the small fixed set every failing claim names one of).
Cause = Literal["bench model shortcoming", "thesis inconsistency", "identification",
                "timing/unprinted detail", "vvtlab defect"]
CAUSES: tuple[str, ...] = get_args(Cause)


@dataclass(frozen=True)
class ClaimCause:
    """The cause of the claims of ``item`` whose name matches ``pattern`` (``re.match``),
    and ``why`` (one sentence of evidence)."""

    item: str
    pattern: str
    cause: Cause
    why: str

    def __post_init__(self) -> None:
        if self.cause not in CAUSES:
            raise ValueError(f"ClaimCause: cause must be one of {list(CAUSES)}, got "
                             f"{self.cause!r}")
        re.compile(self.pattern)


_BENCH: Cause = "bench model shortcoming"
_THESIS: Cause = "thesis inconsistency"
_ID: Cause = "identification"
_DETAIL: Cause = "timing/unprinted detail"

_ENGINE_MODE_WHY = (
    "vvtlab's identify() forms the COVER output covariances from the estimated Markov "
    "parameters, so the bench's cyclic cam disturbance, uncorrelated with the PRBS, never "
    "reaches the fit; with the covariances measured from the data (the thesis's tool) the "
    "mode appears (item table3-3-engine-mode)")

CLAIM_CAUSES: tuple[ClaimCause, ...] = (
    ClaimCause("fig3-11", r"Fig\. 3-11, .*: share of the constant inputs", _BENCH,
               "the bench's small-signal gain (31 °/V at 45 psi, (3.27), calibrated) forces a "
               "1.9 V wide band of commands that hold the phase off the stops; the real "
               "bench's was narrower (hysteresis, cam load and pressure variations not "
               "resolved by the identified models)"),
    ClaimCause("table3-2-3-3", r"1500 rpm: identified 2nd-order DC of the bench", _BENCH,
               "the same experiment on the bench's linearization recovers its DC within "
               "0.1 %; the nonlinear bench (hysteresis, flow limits, 1 °CA quantization) "
               "gives a lower small-signal gain than the real one"),
    ClaimCause("table3-2-3-3", r"1500 rpm validation: advancing 10-90 % rise", _BENCH,
               "at the P = 0.1 step's amplitude the bench's advancing flow limit is barely "
               "reached; a lower advancing rate that shows the thesis's slower step pushes "
               "the P step out of its 15 % calibration band (docs/plants.md)"),
    ClaimCause("table3-2-3-3", r"full-order fits with an engine-cycle mode", _ID,
               _ENGINE_MODE_WHY),
    ClaimCause("table3-2-3-3", r"1500 rpm: largest singular-value gap", _ID,
               "vvtlab's default data matrix (covariances from the Markov parameters) has "
               "no dominant first-order gap at 1500 rpm; with the covariances measured from "
               "the data, as the thesis's tool forms them, the largest gap falls after state "
               "1 as in Fig. 3-13 (item fig3-13)"),
    ClaimCause("fig3-13", r"1500 rpm:", _BENCH,
               "with the covariances from the data the 1500 rpm diagram has the thesis's "
               "dominant first gap and the cam pair (eigenvalues 3-4), but the gap after the "
               "bench's second mode (2→3) exceeds the gap after the pair (4→5): the virtual "
               "bench's second pole is further from its cam disturbance than the real one's"),
    ClaimCause("fig3-15", r"1000 rpm 4th-order plant, covariances from the data: right-half",
               _ID, "vvtlab's near-cycle zero pair sits on the imaginary axis (|Re| < 1 % of "
               "|z|), its half plane set by the record's noise (right half plane at "
               "1500 rpm); the thesis's own printed pair is in the left half plane"),
    ClaimCause("eq3.27", r"\(3\.27\) (DC gain|damping ratio)", _BENCH,
               "the nonlinear bench's identified 45 psi models are lower in gain and damping "
               "than the (3.27) it is built from (its 20 ms low-pressure delay and the "
               "flow limits enter the small-signal fit)"),
    ClaimCause("eq3.34-lpv", r"poles all very close", _THESIS,
               "the thesis's own printed models, Table 3-3 at 60 psi and (3.27) at 45 psi, "
               "give a common-pole error of 0.46 (bound 0.15), so its 'poles all very "
               "close' does not hold for its own models either"),
    ClaimCause("eq3.34-lpv", r"Table 3-5: gain varies little with speed at 60 psi", _BENCH,
               "the bench's 60 psi models are Table 3-3's 1000 and 1500 rpm rows, whose DC "
               "gains differ by 28 %; Table 3-5 says 5 %"),
    ClaimCause("eq3.34-lpv", r"Table 3-5 gain K at 1500 rpm, 45 psi", _BENCH,
               "the identified 45 psi gain is low for the reason of item eq3.27"),
    ClaimCause("table3-4", r"rows with OCC settling within", _BENCH,
               "the virtual bench's OCC settles in 0.5-1.4 s (thesis ≈ 2 s): the bench has "
               "no slow final creep (stiction) that would not also spoil the small-signal "
               "fit (docs/plants.md, rounds 2-3)"),
    ClaimCause("fig3-24-effort", r"Fig\. 3-24 retard", _BENCH,
               "the OCC's higher gain turns the 1 °CA quantization into a steady command "
               "chatter, whose share of the effort differs from the real bench's"),
    ClaimCause("fig3-24-effort", r"Fig\. 3-32 dyno", _BENCH,
               "the OCC's command chatter on the 1 °CA quantized dyno phase dominates the RMS "
               "effort"),
    ClaimCause("table3-6-3-7-settling", r"Table 3-4: OCC settling", _BENCH,
               "as item table3-4: the virtual bench's OCC settles faster than the real one"),
    ClaimCause("table3-6-3-7-settling", r"Tables 3-6/3-7", _BENCH,
               "as item table3-4: the virtual bench's OCC settles faster than the real one"),
    ClaimCause("table3-6-3-7-settling", r"Tables 3-10/3-11: (OCC settles later|PI steps)",
               _THESIS,
               "(3.36) as printed, 0.07 + 0.01/s, needs 19.8 s to settle on the thesis's own "
               "model (3.35); the thesis's PI settles in 0.5-2.9 s (item table3-10-3-11)"),
    ClaimCause("table3-6-3-7", r"§3\.7 retard: mean settling", _BENCH,
               "as item table3-4: the virtual bench's OCC and LPV settle faster than its PI "
               "(no slow final creep), so the thesis's 'LPV ≈ PI, OCC slightly slower' "
               "settling is not reproduced"),
    ClaimCause("eq3.35", r"\(3\.35\) damping ratio", _BENCH,
               "the virtual dyno's identified models are less damped than Table 3-9, which "
               "they are built from (flow limits and quantization in the fit)"),
    ClaimCause("table3-10-3-11", r"rows where OCC settles slower", _THESIS,
               "(3.36) as printed, 0.07 + 0.01/s, needs 19.8 s to settle on (3.35), so no "
               "PI step settles; read as 0.07 + 0.2/s it gives the thesis's PI (6.4°, "
               "1.55 s on (3.35))"),
    ClaimCause("table3-10-3-11", r"\(3\.36\) as printed", _THESIS,
               "the printed integral gain cannot give the PI the thesis measured"),
    ClaimCause("eq3.26", r"mean extra delay over 0.5-2 Hz", _ID,
               "vvtlab's lumped delay falls with the cam period (about 1 / 4 / 6 ms at "
               "1000 / 1500 / 2000 rpm): its multi-rate estimate models the 5 ms map at the "
               "event times, so the hold delay the thesis's models lumped (half a cam "
               "sample, 15 / 10 / 7.5 ms) is largely absent; unsure: why the residual grows "
               "with speed is not explained this round"),
    ClaimCause("table3-10-3-11", r"rows with OCC overshoot below half", _BENCH,
               "the virtual dyno's PI overshoots less than the thesis's (its phasers are "
               "calibrated on Table 3-9 and the bench's large-signal behaviour)"),
    ClaimCause("table4-4-eq4.39", r"1500 rpm: identified \|G\| / \|\(4\.39\)\|", _BENCH,
               "the bench's phase-rate gain KAPPA is 1.5 × (4.39)'s mid-band gain so that "
               "§4.7's rise time and Table 4-5's roll-off come out; one gain cannot give "
               "(4.39) and §4.7 at once"),
    ClaimCause("table4-5", r"smallest vvtlab / thesis phase lag", _BENCH,
               "the thesis's low-frequency lags (21° at 0.1 Hz with gain 0.97) look like a "
               "nonlinearity (stiction, backlash) the bench does not model"),
    ClaimCause("table4-2", r"error PD 2000 rpm cycle", _THESIS,
               "the printed 2000 rpm PD row lags less than the 1500 rpm row for a ramp 4/3 "
               "as fast, which a type-1 loop (ramp lag = rate/(6·7)) cannot do"),
    ClaimCause("table4-3", r"PD: mean \|e\| at 8 minus at 4", _THESIS,
               "the thesis's PD error falls with faster sampling to 2.6°, below the "
               "continuous-time ramp lag of (4.34) on (4.35) (5.8°)"),
    ClaimCause("table4-3", r"error PD (8|16)/cycle", _THESIS,
               "below the continuous-time ramp lag of (4.34) on (4.35): the thesis's PD "
               "rows used another loop"),
    ClaimCause("sec4.4-max-error", r"OCC w/ ff max .* 2000 rpm", _DETAIL,
               "the feedforward filter is printed as 0.05 s and reproduces Table 4-2 only "
               "at 0.002-0.005 s; the 2000 rpm cycle-1 error depends on it"),
    ClaimCause("fig4-13", r"the 7th order captures it better", _BENCH,
               "the EVVT bench is a 3rd-order model, so a 4th-order identification already "
               "captures its 1 Hz peak"),
    ClaimCause("fig4-10-4-11", r"1500 rpm retard rise", _BENCH,
               "on the bench both controllers are capped by the motor's top speed"),
    ClaimCause("fig4-10-4-11", r"Fig\. 4-11: ±1 °CA settling", _BENCH,
               "the bench's governor and speed cap were calibrated on Table 4-5 and §4.7, not "
               "on Fig. 4-11; its OCC and P settle the 3-cycle transition 20-30 % apart"),
    ClaimCause("fig4-10-4-11", r"1000 rpm overshoot OCC minus P", _BENCH,
               "the bench's 1000 rpm governor was calibrated on Table 4-5's peak, not on "
               "Fig. 4-10's overshoots"),
)


def cause_for(item_id: str, claim_name: str) -> ClaimCause | None:
    """The listed cause of a claim, or None.

    Examples
    --------
    >>> cause_for("table4-2", "error PD 2000 rpm cycle 1").cause
    'thesis inconsistency'
    """
    for c in CLAIM_CAUSES:
        if c.item == item_id and re.match(c.pattern, claim_name):
            return c
    return None

"""The calibration registry: every number a virtual plant was tuned to reach, typed once.

A virtual bench is built from the thesis's own measurements (its small-signal models are
the thesis's printed models, its large-signal parameters were tuned until a table or a
figure came out).  A reproduction claim on such a quantity is *calibrated*: it must pass,
but it is no evidence for the thesis.  Each :class:`CalibrationTarget` names the quantity,
its thesis source, the plant and the parameter it fixed, the round that fixed it, and the
reproduction claims that test it (item id and a regular expression on the claim name).
The reproduction's judge (:mod:`vvtlab.experiments`) flags every matching claim
``calibrated`` automatically; docs/plants.md carries :func:`calibration_markdown`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from types import MappingProxyType

__all__ = ["CALIBRATION_TARGETS", "CalibrationTarget", "calibration_markdown",
           "calibration_target_for"]


@dataclass(frozen=True)
class CalibrationTarget:
    """One calibration target of a virtual plant.

    Parameters
    ----------
    key : str
        Short unique name (``"hydraulic-60psi-model"``).
    quantity : str
        The quantity the plant was tuned to reach.
    source : str
        Where the thesis prints it (table, equation, figure, section).
    plant : str
        The registered plant name (``vvtlab.plants.plant_names()``).
    parameter : str
        The plant parameter(s) it fixed.
    round : str
        The calibration round that fixed it (issue and commit).
    claims : tuple of (item id, regular expression)
        The reproduction claims on this quantity: an item of the checklist and a
        pattern matched (``re.match``) against the claim's name.

    Examples
    --------
    >>> t = CALIBRATION_TARGETS["dyno-small-signal"]
    >>> t.matches("table3-8-3-9", "intake 1200 rpm: dyno linearization DC °/V")
    True
    """

    key: str
    quantity: str
    source: str
    plant: str
    parameter: str
    round: str
    claims: tuple[tuple[str, str], ...]

    def __post_init__(self) -> None:
        for item, pattern in self.claims:
            re.compile(pattern)  # a broken pattern fails at import, not at judgement
            if not item:
                raise ValueError(f"CalibrationTarget {self.key}: claims need an item id")

    def matches(self, item_id: str, claim_name: str) -> bool:
        """Whether the claim ``claim_name`` of item ``item_id`` tests this quantity."""
        return any(item == item_id and re.match(p, claim_name) for item, p in self.claims)


_R1 = "round 1, the plants' first calibration (commit 9642f9f)"
_R4B = "round 4 of the bench calibration, issue 13 (commits 3b48ada, 6e14663, 6c3a7ee)"
_R4D = "round 4 of the dyno calibration, issue 13 (commits da67431, 5394a87)"
_EVVT = "the EVVT bench calibration (docs/plants.md, EVVTBench)"

_TARGETS = (
    CalibrationTarget(
        "hydraulic-60psi-model",
        "the bench's small-signal model at 60 psi: DC gain and poles of the 2nd-order rows "
        "(so the family's pole spread and pole type are built in)",
        "Table 3-3 (2nd order, 1000 and 1500 rpm, 60 psi)", "hydraulic-bench",
        "hydraulic_bench_model: the 60 psi coefficients b, a1, a0", _R1,
        (("table3-2-3-3", r"(1000|1500) rpm: bench linearization DC"),
         ("fig3-19", r"natural-frequency spread"),
         ("fig3-19", r"models whose pole pair is complex/real"))),
    CalibrationTarget(
        "hydraulic-45psi-model",
        "the bench's small-signal model at 45 psi: DC gain and natural frequency of (3.27)",
        "(3.27), a 45 psi model (SPEC §5)", "hydraulic-bench",
        "hydraulic_bench_model: the 45 psi coefficients (poles of (3.27))", _R1,
        (("eq3.27", r"bench linearization at 1000 rpm, 45 psi"),
         ("eq3.27", r"\(3\.27\) natural frequency"))),
    CalibrationTarget(
        "hydraulic-gain-by-pressure",
        "the bench's DC gain over speed and oil pressure (higher at 60 psi, nearly speed "
        "independent at 45 psi)",
        "Table 3-5 and (3.34)", "hydraulic-bench",
        "hydraulic_bench_model: DC × Table 3-5's speed profile, linear in pressure", _R1,
        (("fig3-19", r"DC 60 psi > 45 psi"),
         ("eq3.34-lpv", r"Table 3-5: gain varies little with speed"),
         ("eq3.34-lpv", r"Table 3-5: gain higher at 60 than at 45 psi"))),
    CalibrationTarget(
        "hydraulic-step-tests",
        "PI (3.28) vs OCC (3.33) step tests: OCC overshoot below PI's (and the OCC's 3-4° "
        "against the PI's 5-7°), OCC/PI rise ratio, PI settling ≈ 2 s",
        "Table 3-4 (and its rows repeated in Tables 3-6/3-7)", "hydraulic-bench",
        "void_gain, sag_gain (push-on), phaser.void_onset(_retard), phaser.sag_time, "
        "transport_delay, adv_rate, ret_rate", _R4B,
        (("table3-4", r"rows with OCC overshoot < PI"),
         ("table3-4", r"rows with OCC rise within"),
         ("table3-4", r"rows with OCC overshoot at most half"),
         ("table3-4", r"Fig\. 3-23 \(900 rpm, 45 psi\): OCC/PI rise"),
         ("table3-6-3-7", r"rows with PI overshoot above OCC"),
         ("table3-6-3-7", r"§3\.7 advance: mean rise OCC/PI"),
         ("table3-6-3-7", r"§3\.7 retard: mean rise OCC minus PI"),
         ("table3-6-3-7-settling", r"Table 3-4: PI mean settling"))),
    CalibrationTarget(
        "hydraulic-hysteresis",
        "the open-loop static curve's hysteresis (down sweep above the up sweep)",
        "Fig. 3-11", "hydraulic-bench", "phaser hysteresis (solenoid play ±0.05 V)", _R1,
        (("fig3-11", r"Fig\. 3-11, .*: hysteresis"),)),
    CalibrationTarget(
        "hydraulic-cam-ripple",
        "the cyclic cam disturbance: the steady phase oscillation of the closed loop "
        "(≈ 1 °CA) and the engine-cycle mode of the 4th-order fits (at the engine-cycle "
        "frequency by construction)",
        "Table 3-4 text, §3.6.5, Table 3-3 (8.3 / 12.5 Hz)", "hydraulic-bench",
        "cam_amplitude, cam_harmonics", _R1,
        (("sec3.6.5-oscillation", r"bench: (PI|OCC) steady phase oscillation"),
         ("table3-3-engine-mode", r"\d+ rpm, covariances from the data: the plant's mode"))),
    CalibrationTarget(
        "dyno-small-signal",
        "the dyno phasers' small-signal models (DC gains of Table 3-9), and the identified "
        "DC gains, an acceptance constraint of the dyno calibration",
        "Table 3-9 (subscripts as printed, SPEC §9)", "engine-dyno",
        "engine_dyno_model: Table 3-9's coefficients; void_gain, sag_gain accepted only "
        "while the identified DC stayed within 10 % of Table 3-9", _R4D,
        (("table3-8-3-9", r"(intake|exhaust) \d+ rpm: dyno linearization DC"),
         ("table3-8-3-9", r"(intake|exhaust) \d+ rpm: identified DC"),
         ("table3-8-3-9", r"Fig\. 3-29: largest \|G_intake / G_exhaust"))),
    CalibrationTarget(
        "dyno-push-on-cap",
        "the dyno's P = 0.1 V/° step against the nominal model (3.35): normalized "
        "difference, rise time, overshoot, final value",
        "Fig. 3-30", "engine-dyno",
        "phaser push-on cap 0.22 V and void 0.02 (tuned until Fig. 3-30's claims passed: "
        "margins 0.958 of 1.0 and 0.140 of 0.15)", _R4D,
        (("fig3-30", r"largest normalized difference"),
         ("fig3-30", r"10-90 % rise time"),
         ("fig3-30", r"peak overshoot beyond the final value"),
         ("fig3-30", r"normalized model ends below the dyno"),
         ("fig3-30", r"the printed \(3\.35\) vs the dyno"))),
    CalibrationTarget(
        "dyno-step-rise",
        "PI (3.36) vs OCC (3.40) on the dyno: OCC rise within 2-3 cycles, OCC/PI rise ratio",
        "Tables 3-10/3-11", "engine-dyno",
        "void_gain 0.05, sag_gain -0.02, onset 0.7 of the flow limit", _R4D,
        (("table3-10-3-11", r"rows with OCC rise within"),)),
    CalibrationTarget(
        "evvt-phase-rate-gain",
        "the EVVT bench's phase-rate gain: the 20° step rise with SAE 5W20 and the phase of "
        "(4.39) at 1 Hz",
        "§4.7 (0.30 s), (4.39)", "evvt-bench", "KAPPA (0.07 °CA/s per rpm)", _EVVT,
        (("sec4.7", r"SAE 5W20 rise"),
         ("table4-4-eq4.39", r"1500 rpm: bench phase minus \(4\.39\)'s at 1 Hz"))),
    CalibrationTarget(
        "evvt-top-speed",
        "the EVVT motor's top speed with each oil (50 / 30 units above half engine speed)",
        "§4.7", "evvt-bench", "top speed 750 + 50 / 750 + 30 units", _EVVT,
        (("sec4.7", r"SAE (5W20|30) peak speed difference"),)),
    CalibrationTarget(
        "evvt-governor-1000rpm",
        "the EVVT closed loop's 1 Hz peak at 1000 rpm and its roll-off to 2 Hz",
        "Table 4-5, Fig. 4-13", "evvt-bench",
        "governor ω_n = 13.0 rad/s, ζ = 0.70 at 1000 rpm", _EVVT,
        (("fig4-13", r"the bench's closed loop \(P = 80\) overshoots near 1 Hz"),
         ("table4-5", r"1000 rpm peak gain near 1 Hz"),
         ("table4-5", r"1500 rpm peak gain near 1 Hz minus"),
         ("table4-5", r"largest 2 Hz gain"))),
)

#: The registry: key -> :class:`CalibrationTarget` (read-only).
CALIBRATION_TARGETS = MappingProxyType({t.key: t for t in _TARGETS})
if len(CALIBRATION_TARGETS) != len(_TARGETS):  # pragma: no cover - a typing slip
    raise ValueError("calibration registry: duplicate key")


def calibration_target_for(item_id: str, claim_name: str) -> CalibrationTarget | None:
    """The registered target a reproduction claim tests, or None.

    Examples
    --------
    >>> calibration_target_for("fig3-19", "DC 60 psi > 45 psi, speeds of 3").key
    'hydraulic-gain-by-pressure'
    >>> calibration_target_for("eq3.33", "(3.33) num s^3") is None
    True
    """
    for t in _TARGETS:
        if t.matches(item_id, claim_name):
            return t
    return None


def calibration_markdown() -> str:
    """The registry as the Markdown table docs/plants.md carries (checked by a test)."""
    def cell(s: str) -> str:
        return s.replace("|", "\\|")

    lines = ["| key | quantity | thesis source | plant | parameter fixed | round | claims |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for t in _TARGETS:
        claims = "; ".join(f"{i}: `{p}`" for i, p in t.claims)
        lines.append("| " + " | ".join(cell(x) for x in (
            t.key, t.quantity, t.source, t.plant, t.parameter, t.round, claims)) + " |")
    return "\n".join(lines) + "\n"

"""Control design: LQG/H2, OCC, baselines, feedforward, LPV, discretization, export.

Functions and classes
---------------------
lqg, LQGDesign
    LQG (H2) controller, continuous or discrete, from scipy's Riccati solvers.
occ, OCCDesign, OCCHistory
    Output-covariance-constrained design (thesis §3.3), with the series-integrator
    (3.32) and multi-input integrator (3.33, 3.40) augmentations.
occ_problem, OCCProblem
    Stage 1 of occ (design plant, padded matrices, bounds, start weights), callable alone.
augment_series_integrator, augment_integral_input
    The augmented design plants.
thesis_plant, thesis_occ, thesis_controller, THESIS_OCC
    The printed design plants and settings: each thesis OCC design is one call.
pid_controller, p_controller, pi_controller, pd_controller, thesis_baseline
    Baselines with a documented derivative filter.
EVVTFeedforward, HalfSpeedFeedforward
    Feedforward terms (4.32)-(4.33) and (4.38), ``reset()`` / ``step(t, r, rpm)``.
lpv_plant, GainScheduledController, lpv_occ_schedule
    LPV family (3.34, Table 3-5) and gain scheduling over speed and oil pressure.
export_lpv_c, lpv_tables
    A gain schedule as C lookup tables with bilinear interpolation.
discretize, DiscreteController
    Tustin / zoh at the 5 ms tick; a stepping object.
export_c, export_json, export_mat, export_controller, CExport, anti_windup_gain, c_name
    C header + source (init + step, no allocation, float or double, optional output
    limits with anti-windup), JSON model form, MATLAB ``.mat`` (A, B, C, D, Ts); the C
    prefix derived from an output file's name.
export_fmu, fmu_files, write_fmu, FMUExport, FMUVariable, FMUBuildError, FMI2_HEADERS
    FMI 2.0 co-simulation FMU of a controller, a gain schedule, a feedforward term or an
    identified model: the C export plus an FMI wrapper, compiled by the system ``cc``.
DesignError, NotStabilizableError, NotDetectableError, RiccatiError,
OCCInfeasibleError, OCCNotConvergedError, OCCNoAuthorityError
    Named errors (all ``ValueError``).
OCCInactiveBoundWarning
    No OCC bound binds (the controller is nearly zero; ``OCCDesign.bounds_inactive``).
suggest_ybar, YbarSuggestion, baseline_output_covariance
    A default OCC bound from the plant (a multiple of its Kalman-filter floor), and the
    output variance a baseline (P/PI) loop reaches on it.
parse_controller, parse_numbers, drop_feedthrough
    Controllers (``P:KP``, ``PI:KP,KI``) and number lists from text, as the CLI and the
    app take them; a negligible feedthrough ``D`` dropped before OCC.

Sign convention: every controller returned maps ``e = r - y`` to ``u``.
"""

from vvtlab.design._baseline import (
    THESIS_BASELINES,
    p_controller,
    pd_controller,
    pi_controller,
    pid_controller,
    thesis_baseline,
)
from vvtlab.design._discrete import DiscreteController, discretize
from vvtlab.design._errors import (
    DesignError,
    NotDetectableError,
    NotStabilizableError,
    OCCInactiveBoundWarning,
    OCCInfeasibleError,
    OCCNoAuthorityError,
    OCCNotConvergedError,
    RiccatiError,
)
from vvtlab.design._export import (
    CExport,
    anti_windup_gain,
    c_name,
    export_c,
    export_controller,
    export_json,
    export_mat,
)
from vvtlab.design._feedforward import EVVTFeedforward, HalfSpeedFeedforward
from vvtlab.design._feedthrough import drop_feedthrough
from vvtlab.design._fmu import (
    FMI2_HEADERS,
    FMUBuildError,
    FMUExport,
    FMUVariable,
    export_fmu,
    fmu_files,
    write_fmu,
)
from vvtlab.design._lpv import (
    LPV_DENOMINATOR,
    LPV_GAINS,
    LPV_NUMERATORS,
    GainScheduledController,
    LPVSchedule,
    lpv_occ_schedule,
    lpv_plant,
)
from vvtlab.design._lpv_table import export_lpv_c, lpv_tables
from vvtlab.design._lqg import LQGDesign, closed_loop_covariance, lqg
from vvtlab.design._occ import (
    OCCDesign,
    OCCHistory,
    OCCProblem,
    augment_integral_input,
    augment_series_integrator,
    occ,
    occ_problem,
)
from vvtlab.design._spec import parse_controller, parse_numbers
from vvtlab.design._thesis import (
    THESIS_OCC,
    ThesisOCCSetup,
    thesis_controller,
    thesis_occ,
    thesis_plant,
)
from vvtlab.design._ybar import YbarSuggestion, baseline_output_covariance, suggest_ybar

__all__ = [
    "FMI2_HEADERS",
    "LPV_DENOMINATOR",
    "LPV_GAINS",
    "LPV_NUMERATORS",
    "THESIS_BASELINES",
    "THESIS_OCC",
    "CExport",
    "DesignError",
    "DiscreteController",
    "EVVTFeedforward",
    "FMUBuildError",
    "FMUExport",
    "FMUVariable",
    "GainScheduledController",
    "HalfSpeedFeedforward",
    "LPVSchedule",
    "LQGDesign",
    "NotDetectableError",
    "NotStabilizableError",
    "OCCDesign",
    "OCCHistory",
    "OCCInactiveBoundWarning",
    "OCCInfeasibleError",
    "OCCNoAuthorityError",
    "OCCNotConvergedError",
    "OCCProblem",
    "RiccatiError",
    "ThesisOCCSetup",
    "YbarSuggestion",
    "anti_windup_gain",
    "augment_integral_input",
    "augment_series_integrator",
    "baseline_output_covariance",
    "c_name",
    "closed_loop_covariance",
    "discretize",
    "drop_feedthrough",
    "export_c",
    "export_controller",
    "export_fmu",
    "export_json",
    "export_lpv_c",
    "export_mat",
    "fmu_files",
    "lpv_occ_schedule",
    "lpv_plant",
    "lpv_tables",
    "lqg",
    "occ",
    "occ_problem",
    "p_controller",
    "parse_controller",
    "parse_numbers",
    "pd_controller",
    "pi_controller",
    "pid_controller",
    "suggest_ybar",
    "thesis_baseline",
    "thesis_controller",
    "thesis_occ",
    "thesis_plant",
    "write_fmu",
]

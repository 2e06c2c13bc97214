"""Excitation and reference signals (thesis §2.2, §3.6, §4.4).

Functions
---------
mseq, mseq_period, prbs, inverse_prbs
    Maximum-length sequences and (inverse) PRBS.
time_grid, steps, square_wave, sinusoid, si_hcci_transition
    Reference trajectories of the thesis's experiments.
parse_reference, REFERENCE_SPECS
    A reference from a short string such as ``"square:-20,0,4"`` (the CLI's).
"""

from vvtlab.signals._prbs import MSEQ_TAPS, inverse_prbs, mseq, mseq_period, prbs
from vvtlab.signals._reference import (
    REFERENCE_SPECS,
    parse_reference,
    si_hcci_transition,
    sinusoid,
    square_wave,
    steps,
    time_grid,
)

__all__ = [
    "MSEQ_TAPS",
    "REFERENCE_SPECS",
    "inverse_prbs",
    "mseq",
    "mseq_period",
    "parse_reference",
    "prbs",
    "si_hcci_transition",
    "sinusoid",
    "square_wave",
    "steps",
    "time_grid",
]

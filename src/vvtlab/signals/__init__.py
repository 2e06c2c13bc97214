"""Excitation and reference signals (thesis §2.2, §4.4; SPEC §2, §6).

Functions
---------
mseq, mseq_period, prbs, inverse_prbs
    Maximum-length sequences and (inverse) PRBS.
time_grid, steps, square_wave, sinusoid, si_hcci_transition
    Reference trajectories of the thesis's experiments.
"""

from vvtlab.signals._prbs import MSEQ_TAPS, inverse_prbs, mseq, mseq_period, prbs
from vvtlab.signals._reference import (
    si_hcci_transition,
    sinusoid,
    square_wave,
    steps,
    time_grid,
)

__all__ = [
    "MSEQ_TAPS",
    "inverse_prbs",
    "mseq",
    "mseq_period",
    "prbs",
    "si_hcci_transition",
    "sinusoid",
    "square_wave",
    "steps",
    "time_grid",
]

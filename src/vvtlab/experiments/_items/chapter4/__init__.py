"""Reproduction items of thesis chapter 4: the electric VVT.

Design items (4.37), (4.43) run vvtlab's OCC iteration on the printed design
plants (4.35), (4.41) and compare every printed coefficient.  Simulation items
run vvtlab's own designs (not the printed controllers) on vvtlab's plants:

* Tables 4-2 / 4-3: the EVVT physics model (:class:`vvtlab.plants.EVVTModel`,
  default cam torque, shaft-speed governor), SI-HCCI transition (40° retard in
  3 cycles), no measurement quantization (the thesis's Simulink study states
  none), feedforward (4.32)-(4.33) with a 0.005 s derivative filter (§4.3.2;
  the printed 0.05 s is shown too), PD (4.34) with a 5 ms derivative filter.
* Table 4-4 / (4.39), Fig. 4-10/4-11, Table 4-5, §4.7: the virtual EVVT bench
  (:class:`vvtlab.plants.EVVTBench`, SAE 5W20 unless stated), cam phase
  sampled 4 times per cycle with 1 °CA resolution, feedforward half engine
  speed (4.38).  Step and sinusoid metrics use the true phase at the ticks.

The bench is a calibrated model, so its numbers are not predictions of the
thesis's hardware: where a number was a calibration target of the bench the
item says so.
"""

from vvtlab.experiments._items.chapter4 import (
    bench_identification,
    bench_tests,
    designs,
    max_error,
    transitions,
)
from vvtlab.experiments._items.chapter4 import resonance as resonance

__all__ = ["bench_identification", "bench_tests", "designs", "max_error", "transitions"]

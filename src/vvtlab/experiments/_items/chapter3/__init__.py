"""Reproduction items of thesis chapter 3; registered on import.

Every number on the vvtlab side is computed here from scratch: closed-loop
multi-rate PRBS experiments are simulated on the virtual plants
(:mod:`vvtlab.plants`) with :func:`vvtlab.simulation.simulate`, identified with
:func:`vvtlab.identification.identify`, controllers are designed with
:mod:`vvtlab.design`, and step tests are run on the virtual benches and scored
with :func:`vvtlab.metrics.step_metrics`.  The thesis's printed numbers are
copied from the thesis text (Z. Ren) with their table/equation number.

Choices not fixed by the thesis (documented in each item's explanation):

* HIL (3.26): order-11 inverse PRBS (Fig. 3-5 says "eleventh-order"), 5 °CA,
  4 periods (1 discarded), no quantization, crank events 10° off the ticks.
* Bench (Table 3-2): order 13, 12 °CA about -14 °CA, P = 0.1 V/°, a constant
  bias at the null duty of -14 °CA (a P-only loop needs one), 4 periods so that
  every PRBS residue is visited at 30 ms output sampling.  The family
  (Fig. 3-19) uses order 11 to keep the run short.
* Step tests: square-wave references, metrics on the measured (held,
  quantized) phase as the thesis's controller saw it; overshoot in ° beyond the
  reference level, 10-90 % rise (interpolated crossings), settling into ±1 °CA of the
  reference and staying there (the definitions of :func:`vvtlab.metrics.step_metrics`,
  the same as the demo's).
"""

from vvtlab.experiments._items.chapter3 import (
    bench_identification,
    bench_open_loop,
    bench_orders,
    bench_steps,
    designs,
    dyno,
    effort,
    engine_mode,
    hil,
    oscillation,
    settling,
)
from vvtlab.experiments._items.chapter3 import dyno_validation as dyno_validation
from vvtlab.experiments._items.chapter3 import lpv_family as lpv_family

__all__ = ["bench_identification", "bench_open_loop", "bench_orders", "bench_steps", "designs",
           "dyno", "effort", "engine_mode", "hil", "oscillation", "settling"]

"""Shared pieces of the chapter-3 items that judge step-test claims (effort, settling,
steady oscillation): the per-direction step summaries of the bench and dyno runs, and the
row-count claim rule.

The bench runs are those of items table3-4 / table3-6-3-7 (``bench_steps._step_runs``,
cached there).  The dyno runs of item table3-10-3-11 are not cached in their module, so
:func:`dyno_step_reports` repeats them once per process (same settings, same seed) and
caches them for the three items here.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from vvtlab.experiments._checklist import Claim
from vvtlab.experiments._items._shared import or_nan
from vvtlab.experiments._items.chapter3._common import (
    _PRESSURES,
    _SPEEDS,
)
from vvtlab.experiments._items.chapter3.bench_steps import _step_runs
from vvtlab.experiments._items.chapter3.dyno import _dyno_steps_compute
from vvtlab.metrics import StepReport, StepSummary

__all__ = ["BENCH_CONTROLLERS", "DIRECTIONS", "DYNO_ROWS", "ROW_SHARE", "BenchKey", "DynoKey",
           "bench_summaries", "dyno_step_reports", "dyno_summaries", "rows_claim",
           "summary_field"]

DIRECTIONS = ("advance", "retard")
BENCH_CONTROLLERS = ("PI", "OCC", "LPV")
#: (psi, rpm, direction): one row of Tables 3-4 / 3-6 / 3-7.
BenchKey = tuple[float, float, str]
#: (table, direction, rpm, cam): one row of Tables 3-10 / 3-11 (the keys of TABLE_3_10_11).
DynoKey = tuple[str, str, float, str]
DYNO_ROWS: tuple[DynoKey, ...] = tuple(
    (table, d, rpm, cam) for table in ("3-10", "3-11") for d in DIRECTIONS
    for rpm in (1200.0, 1800.0) for cam in ("intake", "exhaust"))

#: Share of a table's rows a "holds in every row" claim of the thesis must hold in on the
#: virtual hardware: 7 of 8 (14 of 16) - one row in eight may flip where the two numbers
#: compared are close (the 1 °CA resolution of the measured phase moves them by a sample).
ROW_SHARE = 7.0 / 8.0


def rows_claim(name: str, count: int, n_rows: int, *, thesis: float,
               what: str) -> Claim:
    """A row-count claim: ``count`` of ``n_rows`` rows at least :data:`ROW_SHARE` of them.

    ``thesis`` is the count in the thesis's own printed table (NaN if it prints none);
    ``what`` says what the thesis states, for the reason."""
    bound = math.ceil(ROW_SHARE * n_rows)
    return Claim(f"{name}, rows of {n_rows}", vvtlab=count, rule="at_least", bound=bound,
                 thesis=thesis,
                 reason=f"{what}; at least {bound} of {n_rows} rows (7/8: one row in eight may "
                        "flip where the two numbers are close, the 1 °CA resolution of the "
                        "measured phase moving a step's metrics by a sample)")


def bench_summaries(seed: int) -> dict[tuple[str, float, float, str], StepSummary]:
    """The bench step tests of Tables 3-4/3-6/3-7 as per-direction summaries, keyed by
    (controller, psi, rpm, direction)."""
    reps, _ = _step_runs(seed)
    return {(n, psi, rpm, d): getattr(reps[(n, psi, rpm)], d)
            for n in BENCH_CONTROLLERS for psi in _PRESSURES for rpm in _SPEEDS
            for d in DIRECTIONS}


def dyno_step_reports(seed: int) -> Mapping[tuple[str, str, float, str], StepReport]:
    """The dyno step tests of Tables 3-10/3-11 (item table3-10-3-11's own cached runs): PI
    (3.36) and OCC (3.40) on both phasers; reports by (table, controller, rpm, cam)."""
    return _dyno_steps_compute(seed).reps


def dyno_summaries(seed: int) -> dict[tuple[str, DynoKey], StepSummary]:
    """The dyno step tests as per-direction summaries, keyed by (controller, row)."""
    reps = dyno_step_reports(seed)
    return {(n, row): getattr(reps[(row[0], n, row[2], row[3])], row[1])
            for n in ("PI", "OCC") for row in DYNO_ROWS}


def summary_field(summaries: Mapping[Any, StepSummary], field: str) -> dict[Any, float]:
    """One field of every summary as a float (NaN where it is missing: a step that never
    settled, no command recorded)."""
    return {k: or_nan(getattr(s, field)) for k, s in summaries.items()}

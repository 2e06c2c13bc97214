"""Helpers shared by the chapter 4 items: the feedforward filters, vvtlab's (4.37)/(4.43)
designs in the printed units, printed-coefficient comparison."""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass

import control
import numpy as np
from numpy.typing import NDArray

from vvtlab.design import (
    THESIS_OCC,
    OCCDesign,
    thesis_occ,
)
from vvtlab.experiments._items._shared import coefficient_pairs
from vvtlab.experiments._tf import half_ulp, tf_coefficients

DT = 0.005
#: Feedforward derivative filter used for Tables 4-2/4-3 (§4.3.2), s.
TAU_FF = 0.005
#: The filter printed in (4.33), s.
TAU_FF_PRINTED = 0.05

_F = NDArray[np.float64]


@dataclass(frozen=True)
class _CoeffRow:
    label: str
    printed: str
    got: float
    rel: float
    within_half_percent: bool
    within_print: bool


def _compare_coefficients(k: control.StateSpace, num_printed: Sequence[str],
                          den_printed: Sequence[str], sign: int) -> list[_CoeffRow]:
    pairs, same, _ = coefficient_pairs(k, num_printed, den_printed, sign=sign)
    if not same:
        num, den = tf_coefficients(k)
        raise ValueError(f"controller has {num.size}/{den.size} coefficients, the print "
                         f"{len(num_printed)}/{len(den_printed)}")
    rows = []
    for label, got, printed in pairs:
        ref = float(printed)
        err = abs(float(got) - ref)
        rel = err / abs(ref)
        rows.append(_CoeffRow(label, printed, float(got), rel, rel <= 0.005,
                              err <= half_ulp(printed) * (1 + 1e-9)))
    return rows


@functools.cache
def _design(eq: str) -> OCCDesign:
    return thesis_occ(eq)


def _controller(eq: str) -> control.StateSpace:
    """vvtlab's OCC design for ``eq``, ``e -> u``, in the printed units."""
    k = _design(eq).controller
    scale = THESIS_OCC[eq].output_scale
    if scale == 1.0:
        return k
    return control.ss(k.A, k.B, scale * np.asarray(k.C), scale * np.asarray(k.D), k.dt)



"""The keep rule's tie: a candidate whose record fit equals the base's up to rounding."""

from __future__ import annotations

import control
import numpy as np

from vvtlab.identification._keep import FIT_TIE, keep_rival


def test_a_rounding_tie_keeps_the_candidate_and_a_real_loss_does_not() -> None:
    # the robot-arm order-7 case: a candidate with the base's poles and C has the base's
    # record fit in exact arithmetic; the computed gain was +0 or -1 ulp (1.4e-14) by
    # how the OKID least squares summed, and the kept model changed by 3 fit points
    g = control.ss([[0.5, 0.1], [0.0, -0.3]], [[1.0], [0.5]], [[1.0, 0.2]], [[0.0]], 1.0)
    base_fit = 97.581665122612151
    one_ulp = float(np.spacing(base_fit))
    for cand_fit in (base_fit, base_fit - one_ulp, base_fit - 100 * one_ulp):
        keep, why = keep_rival(g, base_fit, g, cand_fit, 2.0, "refined")
        assert keep, why
    # a loss beyond rounding is a loss (1e-6 points: 1000 FIT_TIE, still far below 0.1)
    keep, why = keep_rival(g, base_fit, g, base_fit - 1000 * FIT_TIE, 2.0, "refined")
    assert not keep and "is below" in why

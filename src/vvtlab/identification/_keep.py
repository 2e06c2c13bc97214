"""The keep rule of a refined or rival model (issue 21 point 4): what the data support."""

from __future__ import annotations

import control
import numpy as np

__all__: list[str] = []


#: A pole counts as negative real when its angle is within this of pi (rad) and it is
#: not at the origin: a z-pole on the negative real axis has no real continuous-time
#: equivalent (the zoh logarithm is complex), so d2c fails for the whole model.
NEG_REAL_ANGLE = 1e-6
#: A refinement moves the slowest pole "toward the unit circle" when the spectral
#: radius grows by more than this (1e-3 of the distance scale: at 5 ms a time constant
#: change from 1 s to 1.25 s at radius 0.995).
RADIUS_STEP = 1e-3
#: Fit gains (points) within this of zero are ties, which keep the candidate ("never when
#: its validation fit is lower").  A candidate with the base's poles and ``C`` (the start
#: kept off the negative real axis, not refined) has the base's record fit exactly, up to
#: rounding: on the robot arm at order 7 the gain came out +0 or -1.4e-14 (one ulp of
#: 97.58 %) depending on how the OKID least squares summed, and the model changed by 3
#: validation fit points.  1e-9 points is 1e5 ulps of a fit near 100 %, and far below
#: any gain the record supports (fits are reported to 0.1 point).
FIT_TIE = 1e-9


def negative_real_poles(G: control.StateSpace) -> int:
    """Number of z-poles on the negative real axis (not at the origin)."""
    if not G.nstates:
        return 0
    p = np.asarray(G.poles(), dtype=complex)
    return int(np.sum((np.abs(p) > 1e-9) & (np.abs(np.abs(np.angle(p)) - np.pi)
                                              <= NEG_REAL_ANGLE)))


def radius(G: control.StateSpace) -> float:
    return float(np.max(np.abs(G.poles()))) if G.nstates else 0.0


def keep_rival(base: control.StateSpace, base_fit: float, cand: control.StateSpace,
               cand_fit: float, margin: float, what: str) -> tuple[bool, str]:
    """Keep a refined/rival model ``cand`` over ``base`` only where the record supports it.

    Never when its validation fit is lower (by more than :data:`FIT_TIE`: rounding);
    a new negative-real z-pole (no continuous equivalent) or a pole moved toward the
    unit circle (spectral radius up by more than :data:`RADIUS_STEP`) only for a fit
    gain above ``margin`` points.  Returns (keep, why)."""
    gain = cand_fit - base_fit
    if not np.isfinite(cand_fit) or not (gain >= -FIT_TIE or not np.isfinite(base_fit)):
        return False, (f"the {what} model's validation fit {cand_fit:.1f} % is below "
                       f"{base_fit:.1f} %")
    nb, nc = negative_real_poles(base), negative_real_poles(cand)
    if nc > nb and not gain > margin:
        return False, (f"the {what} model adds {nc - nb} negative-real z-pole(s) (no "
                       f"continuous-time equivalent) for a fit gain of {gain:.2f} points, "
                       f"not more than {margin:g}")
    rb, rc = radius(base), radius(cand)
    if rc > rb + RADIUS_STEP and not gain > margin:
        return False, (f"the {what} model moves a pole toward the unit circle (radius "
                       f"{rb:.4f} -> {rc:.4f}) for a fit gain of {gain:.2f} points, not "
                       f"more than {margin:g}")
    bought = [x for x, on in ((f"a pole toward the unit circle ({rb:.4f} -> {rc:.4f})",
                               rc > rb + RADIUS_STEP),
                              (f"{nc - nb} new negative-real z-pole(s)", nc > nb)) if on]
    return True, (f"the {what} model's validation fit {cand_fit:.1f} % is at least "
                  f"{base_fit:.1f} %" + (f" (+{gain:.1f} points)" if gain > 0 else "")
                  + (f"; {' and '.join(bought)} bought more than {margin:g} points"
                     if bought else ""))

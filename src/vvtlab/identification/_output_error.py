"""Output-error plant fit for an event-sampled output (issue 21, ``event_estimator``).

The multi-rate FIR least squares (:func:`markov_general`) needs an FIR as long as the
plant's settling; a lightly damped mode (3 Hz, damping 0.05: 1 s decay) is cut off by
the default length and its COVER realization loses the DC gain.  This fit starts from
that model and minimizes the simulation error of the plant driven by the command on
the fast grid, read at the output samples' ticks (the ceil rule of
:func:`event_ticks`, so the model lumps the sampling delay as every vvtlab model does):
poles by Gauss-Newton in the block-companion parametrization, ``B``, the initial
state and the output offset (and drift) by least squares inside the residual
(:func:`vvtlab.identification._pem.refine`).  ``D = 0``: a sample taken at or before a
tick cannot depend on the command computed from it.
"""

from __future__ import annotations

import control
import numpy as np
from numpy.typing import NDArray

from vvtlab.identification import _pem
from vvtlab.identification._general import GeneralOptions, reflect_unstable

__all__: list[str] = []

F = NDArray[np.float64]


def output_error_fit(start: control.StateSpace, U: F, Y: F, ticks: NDArray[np.int64] | None,
                     options: GeneralOptions, *, feedthrough: bool = False
                     ) -> tuple[control.StateSpace, str]:
    """Refine ``start`` (discrete plant) on ``Y`` (K, p) at fast ticks ``ticks`` (every
    tick when None) from the fast-grid input ``U`` (N, m); means removed.  Returns
    (model, note)."""
    A, B, C, D = (np.asarray(M, dtype=float) for M in (start.A, start.B, start.C, start.D))
    A, nref = reflect_unstable(A, options.max_radius)
    Ud, Yd = U - U.mean(axis=0), Y - Y.mean(axis=0)
    fit = _pem.refine(A, C, Ud, Yd, ticks, criterion="simulation", D0=D, B0=B,
                      feedthrough=feedthrough, max_nfev=options.max_nfev,
                      regularization=options.regularization, drift=options.drift,
                      rest_weight=options.rest_weight)
    G = control.StateSpace(fit.A, fit.B, fit.C, fit.D, start.dt)
    rms = float(np.sqrt(fit.cost / max(Yd.size, 1)))
    n_out = Y.shape[0]
    note = (f"output-error fit on the {n_out} output samples at their ticks, started "
            f"from the FIR/COVER model ({fit.stop}, residual RMS {rms:.4g}"
            + (f"; {nref} unstable start pole(s) reflected" if nref else "") + ")")
    return G, note

"""The thesis's design plants and OCC settings, so each reproduction is one call."""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import control
import numpy as np

from vvtlab._thesis_data import DESIGN_PLANTS
from vvtlab._validate import check_choice
from vvtlab.design._occ import Integrator, OCCDesign, occ

__all__ = ["THESIS_OCC", "ThesisOCCSetup", "thesis_controller", "thesis_occ", "thesis_plant"]


def _ss(A: Any, B: Any, C: Any) -> control.StateSpace:
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float).reshape(A.shape[0], -1)
    C = np.asarray(C, dtype=float).reshape(-1, A.shape[0])
    return control.ss(A, B, C, np.zeros((C.shape[0], B.shape[1])))


#: The printed design plants (3.29), (3.37), (4.35), (4.41): vvtlab._thesis_data.
_PLANTS = DESIGN_PLANTS


def thesis_plant(eq: str) -> control.StateSpace:
    """A design plant exactly as printed in the thesis.

    Parameters
    ----------
    eq : {"3.29", "3.37", "4.35", "4.41"}
        Equation number: hydraulic bench nominal (3.29, from 3.27), dyno nominal
        (3.37, from 3.35), EVVT model (4.35), EVVT bench nominal (4.41, from 4.39;
        its ``B`` printed with five entries is taken as ``[1 0 0 0]^T``).

    Returns
    -------
    control.StateSpace
        Continuous time, ``D = 0``.
    """
    check_choice(eq, "thesis_plant: eq", sorted(_PLANTS))
    return _ss(*_PLANTS[eq])


@dataclass(frozen=True)
class ThesisOCCSetup:
    """Settings of one printed OCC design.

    Attributes
    ----------
    plant : str
        Equation of the design plant (see :func:`thesis_plant`).
    ybar : float
        Output-variance bound (never printed; SPEC §4.1 recovers it as the round
        output variance of the reproduced design).
    W, V, R : float or tuple
        Noise intensities and control weight as printed.
    Dp : tuple or None
        Disturbance input (None: the design plant's B).
    integrator : str
        Augmentation, see :func:`vvtlab.design.occ`.
    printed_sign : int
        +1 if the thesis prints the controller in the ``e -> u`` convention, -1 if
        it prints ``u = -K e`` (3.32, 4.37; SPEC §9).
    output_scale : float
        Factor from the design's controller units to the printed ones (1000 for
        4.43: the model is in °/(1000 rpm), the printed controller in rpm/°).
    note : str
    """

    plant: str
    ybar: float
    W: Any
    V: Any
    R: Any
    Dp: tuple[float, ...] | None = None
    integrator: Integrator = "none"
    printed_sign: int = 1
    output_scale: float = 1.0
    note: str = ""


THESIS_OCC: MappingProxyType[str, ThesisOCCSetup] = MappingProxyType({
    "3.31": ThesisOCCSetup("3.29", 50.0, 1.0, 0.01, 1.0,
                           note="hydraulic bench, direct OCC; leaves a steady-state error"),
    "3.32": ThesisOCCSetup("3.29", 10.0, 1.0, 0.01, 1.0, integrator="series", printed_sign=-1,
                           note="integrator in series (Fig. 3-21), Dp = augmented B; "
                                "ybar = 10 found by vvtlab (not in SPEC): Y(q*) = 10 for the "
                                "q* that reproduces the print. Printed with u = -K e."),
    "3.33": ThesisOCCSetup("3.29", 200.0, 1.0, 0.01, (1.0, 20.0), integrator="multi-input",
                           note="bench multi-input: K1 + K2/s, W = I2, R = diag(1, 20)"),
    "3.40": ThesisOCCSetup("3.37", 500.0, 1.0, 0.01, (1.0, 20.0), integrator="multi-input",
                           note="engine dyno multi-input (3.38)-(3.39)"),
    "4.37": ThesisOCCSetup("4.35", 70.0, 2.0, 0.01, 1.0, Dp=(0.0, 0.0, 0.0, 1.0),
                           printed_sign=-1,
                           note="EVVT model, cam-load disturbance Dp; printed with u = -K e"),
    "4.43": ThesisOCCSetup("4.41", 300.0, 1.0, 0.01, 1.0, output_scale=1000.0,
                           note="EVVT bench; x1000 from (1000 rpm)/° to rpm/°; the printed "
                                "constant 6.7e7 is a slip (the design gives 6.67e6)"),
})


def thesis_occ(eq: str, **overrides: Any) -> OCCDesign:
    """Run :func:`vvtlab.design.occ` with the settings of a printed thesis design.

    Parameters
    ----------
    eq : {"3.31", "3.32", "3.33", "3.40", "4.37", "4.43"}
        The printed controller's equation number.
    **overrides
        Keyword arguments passed on to :func:`occ` instead of the stored ones
        (e.g. ``kappa``, ``tol``, ``ybar``).

    Returns
    -------
    OCCDesign
        Its ``.controller`` is in vvtlab's ``e -> u`` convention and the design
        plant's units; :func:`thesis_controller` converts to the printed units.

    Examples
    --------
    >>> from vvtlab.design import thesis_occ
    >>> d = thesis_occ("3.31")
    >>> d.converged, round(float(d.Y[0, 0]), 6)
    (True, 50.0)
    """
    check_choice(eq, "thesis_occ: eq", sorted(THESIS_OCC))
    s = THESIS_OCC[eq]
    kw: dict[str, Any] = {"ybar": s.ybar, "W": s.W, "V": s.V,
                          "R": np.diag(s.R) if isinstance(s.R, tuple) else s.R,
                          "integrator": s.integrator}
    if s.Dp is not None:
        kw["Dp"] = np.asarray(s.Dp, dtype=float).reshape(-1, 1)
    kw.update(overrides)
    return occ(thesis_plant(s.plant), **kw)


def thesis_controller(eq: str, **overrides: Any) -> control.StateSpace:
    """The reproduced controller of a printed design, ``e -> u``, in the printed units.

    Only the unit change (``output_scale``) is applied; the sign stays vvtlab's
    ``e -> u`` convention, so (3.32) and (4.37) come out as the negative of the print.
    """
    d = thesis_occ(eq, **overrides)
    k = d.controller
    scale = THESIS_OCC[eq].output_scale
    if scale == 1.0:
        return k
    return control.ss(k.A, k.B, scale * np.asarray(k.C), scale * np.asarray(k.D), k.dt)

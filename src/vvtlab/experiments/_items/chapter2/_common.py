"""Shared pieces of the chapter-2 reproduction items: closed-loop identification framework.

Every experiment is noise free at 5 ms with amplitude-1 inverse PRBS and the
settings of thesis Table 2-4 (PRBS order, number of Markov parameters q,
model order).  Noise free, one steady-state PRBS period gives the exact
Markov parameters (thesis §2.2, §2.4.5), so vvtlab runs two periods and discards the
first as transient instead of the thesis's ten.  The low-frequency gain is
compared at 0.01 Hz, ``|Ĝ(j 2π 0.01)| / |G(j 2π 0.01)|``, because several
printed plants have a zero at s = 0 where a DC gain is meaningless.
"""

from __future__ import annotations

from collections.abc import Sequence

import control
import numpy as np

from vvtlab._thesis_data import TABLE_2_2_2_3, TABLE_2_4, TABLE_2_5_2_6
from vvtlab.experiments._closed_loop import closed_loop_response
from vvtlab.identification import Identification, LoopOptions, PrbsOptions, identify
from vvtlab.signals import inverse_prbs

__all__ = ["CONTROLLERS", "DT", "F_LOW", "G1", "G2", "PLANTS", "SETTINGS", "THESIS_PLANTS",
           "dominant_pole", "gain_ratio", "printed_tf", "run_case"]

DT = 0.005
F_LOW = 0.01  # Hz, low-frequency comparison point
_s = control.tf("s")
G1 = 1 / (0.3 * _s + 1)  # (2.13)
G2 = 1 / (_s**2 + _s + 1)  # (2.13)


def printed_tf(num: Sequence[float], den: Sequence[float]) -> control.TransferFunction:
    return control.tf(list(num), list(den))


def _controller(num: Sequence[float], den: Sequence[float]) -> control.TransferFunction:
    """A printed first-order (or static) controller as an expression in s, as the thesis
    writes it: ``k``, ``(a s + b)/(c s + d)``, ``(a s + b)/s``."""
    if len(num) == 1 and len(den) == 1:
        return num[0] / den[0] + 0 * _s
    n = num[0] * _s + num[1]
    return n / (den[0] * _s + den[1] if den[1] else den[0] * _s)


def gain_ratio(model: object, true: object, f: float = F_LOW) -> float:
    w = 2j * np.pi * f
    return float(abs(control.evalfr(model, w)) / abs(control.evalfr(true, w)))


def dominant_pole(model: control.StateSpace | control.TransferFunction) -> complex:
    poles = np.asarray(control.poles(model))
    stable = poles[np.real(poles) < -1e-3]
    pool = stable if stable.size else poles
    return complex(pool[np.argmin(np.abs(pool))])


# Thesis Table 2-4 settings (PRBS order, # Markov parameters, ID model order).
SETTINGS = TABLE_2_4
PLANTS = {"G1": G1, "G2": G2}
# Tables 2-2 and 2-3: closed-loop controllers.
CONTROLLERS = {key: _controller(num, den) for key, (num, den) in TABLE_2_2_2_3.items()}
# The calculated plants as printed in Tables 2-5 and 2-6 (approach b).
THESIS_PLANTS: dict[tuple[str, str, str], control.TransferFunction] = {
    key: printed_tf(num, den) for key, (num, den) in TABLE_2_5_2_6.items()}


def run_case(plant: str, controller: str, setup: str, *, prbs_order: int | None = None,
         cancel: bool = True, approach: str = "a") -> Identification:
    n, q, order = SETTINGS[(plant, controller if setup != "open-loop" else "open-loop")]
    n = prbs_order or n
    G = PLANTS[plant]
    r = inverse_prbs(n, amplitude=1.0, periods=2)
    zero = np.zeros_like(r)
    if setup == "open-loop":
        y = closed_loop_response(G, 0.0, r2=r, dt=DT)
        return identify(r, y, dt=DT, q=q, order=order, options=PrbsOptions(prbs_order=n))
    K = CONTROLLERS[(plant, controller)]
    if setup == "controller":
        y = closed_loop_response(G, K, r1=r, r2=zero, dt=DT)
        u: np.ndarray = r
    elif setup == "compensator":
        y = closed_loop_response(G, K, r1=zero, r2=r, dt=DT)
        u = r
    else:  # general: two simultaneous excitations, the second a half-period shift
        m = 2**n - 1
        r2 = np.roll(r, m // 2)
        y = closed_loop_response(G, K, r1=r, r2=r2, dt=DT)
        u = np.column_stack([r, r2])
    return identify(u, y, dt=DT, q=q, order=order, setup=setup,  # type: ignore[arg-type]
                    controller=K, method="general" if setup == "general" else "auto",
                    options=(PrbsOptions(prbs_order=n if setup != "general" else None),
                             LoopOptions(cancel=cancel, approach=approach)))  # type: ignore[arg-type]

"""DaISy flexible robot arm (real measured data): general-input estimator + COVER.

First 600 samples identify, samples 600..1023 validate.  The model is simulated
over the whole record from rest (the identification part is its warm-up; no
validation output is used) and the fit is computed on the validation part.
"""

from __future__ import annotations

from pathlib import Path

import control
import numpy as np
import pytest

from vvtlab.identification import MarkovOptions, fit_percent, identify

REPO = Path(__file__).resolve().parents[1]


def _robot_arm() -> np.ndarray:
    for shared in (REPO.parent / "shared", REPO / "shared"):
        f = shared / "data" / "daisy" / "robot-arm.csv"
        if f.is_file():
            return np.loadtxt(f, delimiter=",", skiprows=1)
    pytest.skip("DaISy robot-arm.csv not found in <repo>/../shared/data/daisy/ "
                "(CI keeps shared/ beside the clone)")


def validation_fit(order: int, *, q: int = 30, arx_order: int = 10) -> float:
    d = _robot_arm()
    u, y = d[:, 0], d[:, 1]
    ni = 600
    mu, my = u[:ni].mean(), y[:ni].mean()
    res = identify(u[:ni] - mu, y[:ni] - my, dt=1.0, q=q, order=order, method="general",
                   options=MarkovOptions(arx_order=arx_order))
    yh = np.asarray(control.forced_response(res.model, U=u - mu).outputs) + my
    return float(fit_percent(y[ni:], yh[ni:])[0])


def test_robot_arm_validation_fit_orders_4_6_8():
    fits = {n: validation_fit(n) for n in (4, 6, 8)}
    print("DaISy robot arm, validation fit % (q=30, ARX order 10):",
          {n: round(f, 1) for n, f in fits.items()})
    assert fits[6] > 85.0
    assert fits[8] > 85.0

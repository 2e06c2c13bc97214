"""Transfer-function coefficients and their printing, shared by the reports."""

from __future__ import annotations

from typing import Any

import control
import numpy as np
import scipy.signal as sps
from numpy.typing import NDArray

__all__ = ["half_ulp", "tf_coefficients", "tf_text"]

_F = NDArray[np.float64]


def tf_coefficients(sys: Any) -> tuple[_F, _F]:
    """Numerator and monic denominator of a SISO LTI model, highest power first.

    Leading numerator coefficients below 1e-9 of the largest are stripped
    (they are round-off of the state-space to polynomial conversion).
    """
    s = control.ss(sys)
    num, den = sps.ss2tf(np.asarray(s.A), np.asarray(s.B), np.asarray(s.C), np.asarray(s.D))
    num = np.atleast_2d(num)[0] / den[0]
    den = den / den[0]
    scale = float(np.abs(num).max()) if num.size else 0.0
    while num.size > 1 and abs(num[0]) <= 1e-9 * scale:
        num = num[1:]
    return np.asarray(num, dtype=np.float64), np.asarray(den, dtype=np.float64)


def half_ulp(text: str) -> float:
    """Half a unit in the last printed digit of a coefficient such as ``'1.1e4'``."""
    mant, _, exp = text.lower().partition("e")
    decimals = len(mant.split(".")[1]) if "." in mant else 0
    return 0.5 * 10.0 ** (int(exp or 0) - decimals)


def _poly(c: _F, var: str) -> str:
    deg = c.size - 1
    parts = []
    big = max(1.0, float(np.max(np.abs(c)))) if c.size else 1.0
    for i, x in enumerate(c):
        p = deg - i
        if abs(x) < 1e-12 * big:
            continue
        parts.append(f"{x:+.4g}" + ("" if p == 0 else f" {var}" if p == 1 else f" {var}^{p}"))
    return " ".join(parts) or "0"


def tf_text(sys: Any) -> str:
    """One-line ``(num) / (den)`` text of a SISO model (monic denominator)."""
    num, den = tf_coefficients(sys)
    var = "z" if control.isdtime(sys, strict=True) else "s"
    return f"({_poly(num, var)}) / ({_poly(den, var)})"

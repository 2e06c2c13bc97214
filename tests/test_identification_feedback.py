"""A closed-loop record identified as open loop: the direct term's warning (issue 22).

With the default feedthrough, an open-loop identification of a record taken under
feedback fits the model's direct term ``D`` to the loop (the input reacts to the same
sample's output, noise included) and the whole model moves: 24 % to 102 % ``|G|`` error
on a second-order plant under ``u = r - 1.5 y``, and the verdict was "trusted".  Now a
warning names the direct term's share and the remedy; the remedy itself is checked.
Seeds 11-12 here; the warning's docstring reports seed 7.
"""

from __future__ import annotations

import warnings

import control
import numpy as np
import pytest

from _daisy import identification_part
from vvtlab.identification import MarkovOptions, identify

A = np.array([1.0, -1.2, 0.5])
B = np.array([0.0, 0.2, 0.1])
G = control.ss(control.tf(B, A, 1.0))


def _loop(seed: int, noise: float, k: float, N: int = 3000) -> tuple[np.ndarray, np.ndarray]:
    """The plant B/A under ``u = r - k y_measured``, r and the output noise seeded white."""
    rng = np.random.default_rng(seed)
    r, e = rng.standard_normal(N), rng.standard_normal(N)
    x, u, y = np.zeros(N), np.zeros(N), np.zeros(N)
    for t in range(N):
        if t >= 2:
            x[t] = -A[1] * x[t - 1] - A[2] * x[t - 2] + B[1] * u[t - 1] + B[2] * u[t - 2]
        y[t] = x[t] + noise * e[t]
        u[t] = r[t] - k * y[t]
    return u, y


def _gain_error(model: control.StateSpace) -> float:
    z = np.exp(1j * np.linspace(0.01, 3.0, 100))
    return float(np.max(np.abs(model(z) - G(z))) / np.max(np.abs(G(z))))


def _identify(u: np.ndarray, y: np.ndarray, **kw):  # type: ignore[no-untyped-def]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = identify(u, y, dt=1.0, q=30, order=2, method="general", **kw)
    return res, [str(w.message) for w in caught if "direct term" in str(w.message)]


@pytest.mark.parametrize("seed", [11, 12])
def test_a_closed_loop_record_read_as_open_loop_is_warned_of(seed: int) -> None:
    u, y = _loop(seed, noise=1.0, k=1.5)
    res, warned = _identify(u, y)
    assert _gain_error(res.model) > 0.3  # the bias the warning is about
    assert len(warned) == 1 and "closed loop" in warned[0]
    assert "MarkovOptions(feedthrough=False)" in warned[0]
    assert any("direct term" in n for n in res.notes)
    # the remedy the warning names: no direct term, and the model close to the plant
    # (|G| error 3-8 % on seeds 11-20 but for seed 18's 30 %, against 97-107 % with the
    # direct term: the output noise here is about twice the plant output's spread)
    fixed, again = _identify(u, y, options=MarkovOptions(feedthrough=False))
    assert _gain_error(fixed.model) < 0.15 and not again


@pytest.mark.parametrize("noise", [0.05, 0.3, 1.0])
def test_an_open_loop_record_of_a_strictly_proper_plant_is_not_warned_of(noise: float) -> None:
    rng = np.random.default_rng(13)
    u = rng.standard_normal(3000)
    y = np.asarray(control.forced_response(G, U=u).outputs) + noise * rng.standard_normal(3000)
    res, warned = _identify(u, y)
    assert not warned
    assert _gain_error(res.model) < 0.1


def test_the_daisy_robot_arm_is_not_warned_of() -> None:
    """An accelerometer under a torque: a real, small feedthrough (1.3 % of the output at
    order 2), below the 5 % bound."""
    u, y = identification_part("robot-arm")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        identify(u, y, dt=1.0, q=40, order=2, method="general")
    assert not [w for w in caught if "direct term" in str(w.message)]

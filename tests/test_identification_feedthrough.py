"""``identify(..., feedthrough=False)``: a strictly proper model for LQG/OCC design."""

from __future__ import annotations

import control
import numpy as np
import pytest

import vvtlab as v
from vvtlab.identification import MarkovOptions, PrbsOptions


def _loop_data() -> tuple[np.ndarray, np.ndarray]:
    # first-order plant in a P loop, zoh at 5 ms: the closed loop r -> y has M_0 = 0
    G = control.sample_system(control.tf([1.0], [0.3, 1.0]), 0.005, method="zoh")
    H = control.feedback(0.5 * G, 1)
    r = v.inverse_prbs(9, periods=2)
    y = control.forced_response(H, T=np.arange(r.size) * 0.005, U=r).outputs
    rng = np.random.default_rng(7)
    return r, np.asarray(y).ravel() + 1e-3 * rng.standard_normal(r.size)


def test_feedthrough_false_gives_strictly_proper_models() -> None:
    r, y = _loop_data()
    kw = dict(dt=0.005, q=30, order=1, setup="controller", controller=0.5)
    prbs = PrbsOptions(prbs_order=9)
    with_d = v.identify(r, y, **kw, options=prbs)  # type: ignore[arg-type]
    no_d = v.identify(r, y, **kw,  # type: ignore[arg-type]
                      options=(prbs, MarkovOptions(feedthrough=False)))
    assert np.abs(with_d.estimate.markov[0]).max() > 0  # noise makes the estimate non-zero
    for sys in (no_d.model, no_d.closed_loop, no_d.continuous):
        assert sys is not None and np.all(np.asarray(sys.D) == 0.0)
    # everything but M_0 is the same estimate: DC gains agree closely
    dc = [float(np.real(control.dcgain(x.continuous))) for x in (with_d, no_d)]
    assert abs(dc[0] - dc[1]) < 1e-2 * abs(dc[0])
    assert any("feedthrough=False" in n for n in no_d.notes)
    # and the model goes straight into OCC, which needs D = 0 (thesis eq. 3.13)
    d = v.occ(no_d.continuous, ybar=0.5, W=1.0, V=0.01, R=1.0)
    assert d.converged


def test_feedthrough_must_be_a_bool() -> None:
    r, y = _loop_data()
    with pytest.raises(TypeError, match="feedthrough"):
        v.identify(r, y, dt=0.005, q=30, order=1, options=MarkovOptions(feedthrough="no"))  # type: ignore[arg-type]

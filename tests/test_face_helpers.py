"""Library helpers shared by the CLI and the app (issue 12, point 5): the controller-spec
parser, the number-list parser, dropping a negligible feedthrough, the model metadata."""

from __future__ import annotations

import control
import numpy as np
import pytest
from scipy.signal import lfilter

from vvtlab.design import drop_feedthrough, parse_controller, parse_numbers
from vvtlab.identification import PrbsOptions, dc_gain, identification_metadata, identify
from vvtlab.signals import prbs


@pytest.mark.parametrize("spec", ["PI:0.2,0.1", "pi:kp=0.2,ki=0.1", " PI : ki=0.1, kp=0.2 "])
def test_pi_spec_is_kp_plus_ki_over_s(spec: str) -> None:
    k = parse_controller(spec)
    assert isinstance(k, control.TransferFunction) and k.dt == 0
    # invariants: the pole at s = 0, the zero at -ki/kp, the high-frequency gain kp
    np.testing.assert_allclose(control.poles(k), [0.0])
    np.testing.assert_allclose(control.zeros(k), [-0.5])
    np.testing.assert_allclose(abs(complex(k(1e9j))), 0.2, rtol=1e-9)


def test_p_spec_is_a_float_gain() -> None:
    assert parse_controller("P:0.5") == parse_controller("p:kp=0.5") == 0.5
    assert isinstance(parse_controller("P:1"), float)


@pytest.mark.parametrize(("spec", "match"), [
    ("PI:0.2", "--controller: PI takes two gains"),
    ("P:1,2", "--controller: P takes one gain"),
    ("PI:kp=1,kd=2", "--controller: PI takes two gains"),
    ("PI:kp=1,0.1", "--controller: PI takes two gains"),
    ("P:inf", "--controller kp must be a finite number"),
    ("PID:1,2,3", "--controller must be P:KP, PI:KP,KI"),
    ("", "--controller must be P:KP"),
    ("0.5", "--controller must be P:KP"),
])
def test_bad_specs_name_the_argument(spec: str, match: str) -> None:
    with pytest.raises(ValueError, match=match) as err:
        parse_controller(spec, name="--controller")
    assert "\n" not in str(err.value)


def test_spec_must_be_text() -> None:
    with pytest.raises(TypeError, match="controller must be a text spec"):
        parse_controller(0.5)  # type: ignore[arg-type]


def test_parse_numbers() -> None:
    assert parse_numbers("1,20", "R") == [1.0, 20.0]
    assert parse_numbers("1; 20,", "R") == [1.0, 20.0]
    assert parse_numbers(6.0, "ybar") == [6.0]
    for bad, match in (("", "R must be a number or a comma-separated list"),
                       ("1,x", "R must be a number or a comma-separated list"),
                       ("1,nan", "R must be a finite number")):
        with pytest.raises(ValueError, match=match):
            parse_numbers(bad, "R")


def test_drop_feedthrough_keeps_the_dynamics() -> None:
    g = control.ss([[-2.0, 1.0], [0.0, -3.0]], [[0.0], [1.0]], [[1.0, 0.0]], [[1e-5]])
    h = drop_feedthrough(g, rtol=1e-3)
    assert np.array_equal(h.D, [[0.0]]) and h.dt == g.dt
    np.testing.assert_allclose(np.sort(control.poles(h)), np.sort(control.poles(g)))
    # the Markov parameters C A^k B are those of g; only M_0 = D changes
    for k in range(4):
        mk = h.C @ np.linalg.matrix_power(h.A, k) @ h.B
        np.testing.assert_allclose(mk, g.C @ np.linalg.matrix_power(g.A, k) @ g.B)
    # discrete plants keep their time base; a zero D returns the plant itself
    gd = control.ss([[0.5]], [[1.0]], [[1.0]], [[0.2]], 0.005)
    assert drop_feedthrough(gd).dt == 0.005 and np.all(drop_feedthrough(gd).D == 0)
    assert drop_feedthrough(h) is h


def test_drop_feedthrough_refuses_a_real_one() -> None:
    g = control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.5]])
    with pytest.raises(ValueError, match=r"max \|D\| = 0.5 is above rtol = 0.001"):
        drop_feedthrough(g, rtol=1e-3)
    assert np.all(drop_feedthrough(g).D == 0)  # no rtol: the caller decided
    with pytest.raises(ValueError, match="rtol must be a positive number"):
        drop_feedthrough(g, rtol=0.0)
    with pytest.raises(TypeError, match=r"plant must be a control\.StateSpace"):
        drop_feedthrough(control.tf([1.0], [1.0, 1.0]))  # type: ignore[arg-type]


def test_identification_metadata_reads_the_result() -> None:
    u = prbs(7, periods=3)
    y = lfilter([0.0, 0.5], [1.0, -0.5], u)  # y+ = 0.5 y + 0.5 u: DC gain 1 (exact data)
    res = identify(u, y, dt=0.005, q=20, order=1, options=PrbsOptions(prbs_order=7))
    md = identification_metadata(res, created_by="t", data="d.csv", inputs=("u",),
                                 output="y", controller=None, name="G",
                                 units={"u": "V", "y": "degCA"})
    assert md["dc_gain"] == dc_gain(res.model).tolist()
    assert abs(md["dc_gain"][0][0] - 1.0) < 1e-6
    assert (md["markov"], md["order"], md["setup"], md["prbs_order"]) == (20, 1, "open-loop", 7)
    assert md["input"] == ["u"] and md["output_time"] is None and md["output_mode"] is None
    # the units follow the model's signal names (identify names them u -> y)
    assert (res.model.input_labels, res.model.output_labels) == (["u"], ["y"])
    assert md["units"] == {"inputs": ["V"], "outputs": ["degCA"]}
    renamed = identification_metadata(res, created_by="t", data="d.csv", inputs=["u"],
                                       output="y", units={"r": "V"})
    assert renamed["units"] == {"inputs": [None], "outputs": [None]}
    timed = identification_metadata(res, created_by="t", data="d.csv", inputs=["u"],
                                     output="y", output_time="y", output_mode="held")
    assert timed["output_mode"] == "held" and "units" not in timed
    import json

    json.dumps(md)  # every field is JSON-ready

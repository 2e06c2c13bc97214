"""Export: generated C compiles and matches the Python discrete controller; JSON form."""

from __future__ import annotations

import json
import shutil
import subprocess

import control
import numpy as np
import pytest

from vvtlab.design import (
    DiscreteController,
    discretize,
    export_c,
    export_controller,
    export_json,
    pd_controller,
    pid_controller,
    thesis_occ,
)
from vvtlab.io import load_model, model_from_dict

GCC = shutil.which("gcc")
needs_gcc = pytest.mark.skipif(GCC is None, reason="gcc not installed")

HARNESS = r"""
#include <stdio.h>
#include "ctrl.c"
int main(void)
{
    NAME_state s;
    double e[NE], u[NU];
    int i;
    NAME_init(&s);
    for (;;) {
        for (i = 0; i < NE; ++i)
            if (scanf("%lf", &e[i]) != 1) return 0;
        NAME_step(&s, e, u);
        for (i = 0; i < NU; ++i) printf("%.17g%c", u[i], i + 1 < NU ? ' ' : '\n');
    }
}
"""


def _run_c(tmp_path, source: str, name: str, ne: int, nu: int, e: np.ndarray) -> np.ndarray:
    (tmp_path / "ctrl.c").write_text(source)
    main = HARNESS.replace("NAME_", f"{name}_").replace("NE", str(ne)).replace("NU", str(nu))
    (tmp_path / "main.c").write_text(main)
    exe = tmp_path / "prog"
    subprocess.run([GCC, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic",
                    "-o", str(exe), str(tmp_path / "main.c")], check=True, cwd=tmp_path,
                   capture_output=True, text=True)
    text = "\n".join(" ".join(repr(float(v)) for v in np.atleast_1d(row)) for row in e)
    out = subprocess.run([str(exe)], input=text + "\n", check=True, capture_output=True,
                         text=True).stdout
    return np.array([[float(v) for v in line.split()] for line in out.strip().splitlines()])


@needs_gcc
@pytest.mark.parametrize("method", ["tustin", "zoh"])
def test_exported_c_matches_python_occ_3_33(tmp_path, method):
    k = thesis_occ("3.33").controller
    src = export_c(k, dt=0.005, method=method, name="occ33")
    e = np.random.default_rng(42).normal(scale=5.0, size=500)
    u_c = _run_c(tmp_path, src, "occ33", 1, 1, e.reshape(-1, 1))[:, 0]
    u_py = DiscreteController(discretize(k, 0.005, method=method)).run(e)
    assert u_c.shape == u_py.shape
    assert np.max(np.abs(u_c - u_py)) <= 1e-12 * max(1.0, np.abs(u_py).max())


@needs_gcc
def test_exported_c_static_gain_and_mimo(tmp_path):
    # P controller: no states (no zero-size arrays in C)
    src = export_c(pid_controller(80.0), dt=0.005, name="p80")
    e = np.linspace(-2, 2, 9).reshape(-1, 1)
    np.testing.assert_array_equal(_run_c(tmp_path, src, "p80", 1, 1, e)[:, 0], 80.0 * e[:, 0])
    # a 2-in / 2-out discrete system
    rng = np.random.default_rng(5)
    A = 0.5 * rng.normal(size=(3, 3)) / 3
    mimo = control.ss(A, rng.normal(size=(3, 2)), rng.normal(size=(2, 3)),
                      rng.normal(size=(2, 2)), 0.005)
    src = export_c(mimo, name="mimo")
    e2 = rng.normal(size=(50, 2))
    u_c = _run_c(tmp_path, src, "mimo", 2, 2, e2)
    u_py = DiscreteController(mimo).run(e2)
    assert np.max(np.abs(u_c - u_py)) <= 1e-12 * max(1.0, np.abs(u_py).max())


def test_c_source_is_self_contained():
    src = export_c(pd_controller(7.0, 0.03), dt=0.005)
    assert "malloc" not in src and "#include" not in src
    assert "void vvt_ctrl_init(vvt_ctrl_state *s)" in src
    assert "double vvt_ctrl_step1(vvt_ctrl_state *s, double e)" in src


def test_json_form_round_trips_bit_for_bit(tmp_path):
    k = thesis_occ("3.31").controller
    kd = discretize(k, 0.005)
    data = export_json(k, dt=0.005)
    assert data["metadata"]["method"] == "tustin" and data["dt"] == 0.005
    back = model_from_dict(json.loads(json.dumps(data)))
    for name in "ABCD":
        np.testing.assert_array_equal(np.asarray(getattr(back, name)),
                                      np.asarray(getattr(kd, name)))
    path = export_controller(k, tmp_path / "k.json", lang="json", dt=0.005)
    assert load_model(path).dt == 0.005


def test_export_errors(tmp_path):
    k = pid_controller(1.0, 0.5)
    with pytest.raises(ValueError, match="name"):
        export_c(k, dt=0.005, name="1bad")
    with pytest.raises(ValueError, match="dt is required"):
        export_c(k)
    with pytest.raises(ValueError, match="not dt"):
        export_c(discretize(k, 0.005), dt=0.01)
    with pytest.raises(ValueError, match="lang"):
        export_controller(k, tmp_path / "k.x", lang="rust")  # type: ignore[arg-type]
    assert not (tmp_path / "k.x").exists()

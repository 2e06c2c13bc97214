"""Export: the C pair compiles, links from several translation units and matches the Python
discrete controller (double bit-close, float within 1e-5); output limits with anti-windup;
JSON and MATLAB forms; files honour the umask."""

from __future__ import annotations

import ctypes
import json
import os
import shutil
import stat
import subprocess
from pathlib import Path

import control
import numpy as np
import pytest
import scipy.io

from vvtlab.design import (
    DiscreteController,
    anti_windup_gain,
    discretize,
    export_c,
    export_controller,
    export_json,
    pd_controller,
    pi_controller,
    pid_controller,
    thesis_occ,
    thesis_plant,
)
from vvtlab.io import load_model, model_from_dict, save_model

GCC = shutil.which("gcc")
needs_gcc = pytest.mark.skipif(GCC is None, reason="gcc not installed")
CFLAGS = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic"]

HARNESS = r"""
#include <stdio.h>
#include "NAME.h"
int main(void)
{
    NAME_state s;
    NAME_real e[NAME_NE_], u[NAME_NU_];
    double v;
    int i;
    NAME_init(&s);
    for (;;) {
        for (i = 0; i < NAME_NE_; ++i) {
            if (scanf("%lf", &v) != 1) return 0;
            e[i] = (NAME_real)v;
        }
        NAME_step(&s, e, u);
        for (i = 0; i < NAME_NU_; ++i)
            printf("%.17g%c", (double)u[i], i + 1 < NAME_NU_ ? ' ' : '\n');
    }
}
"""


def _write(tmp_path: Path, k, name: str, **kw) -> Path:
    return export_controller(k, tmp_path / f"{name}.c", lang="c", name=name, **kw)


def _run_c(tmp_path: Path, k, name: str, e: np.ndarray, **kw) -> np.ndarray:
    cfile = _write(tmp_path, k, name, **kw)
    main = HARNESS.replace("NAME_NE_", f"{name.upper()}_NE").replace(
        "NAME_NU_", f"{name.upper()}_NU").replace("NAME", name)
    (tmp_path / "main.c").write_text(main)
    exe = tmp_path / "prog"
    subprocess.run([GCC, *CFLAGS, "-o", str(exe), "main.c", cfile.name], check=True,
                   cwd=tmp_path, capture_output=True, text=True)
    text = "\n".join(" ".join(repr(float(v)) for v in np.atleast_1d(row)) for row in e)
    out = subprocess.run([str(exe)], input=text + "\n", check=True, capture_output=True,
                         text=True).stdout
    return np.array([[float(v) for v in line.split()] for line in out.strip().splitlines()])


class _CController:
    """The exported controller loaded through ctypes (for closed-loop tests)."""

    def __init__(self, tmp_path: Path, k, name: str, **kw) -> None:
        cfile = _write(tmp_path, k, name, **kw)
        lib = tmp_path / f"lib{name}.so"
        subprocess.run([GCC, *CFLAGS, "-shared", "-fPIC", "-o", str(lib), cfile.name],
                       check=True, cwd=tmp_path, capture_output=True, text=True)
        self.lib = ctypes.CDLL(str(lib))
        # the state struct: x, and with limits lo, hi and the anti-windup switch
        self.state = (ctypes.c_double * (max(k.nstates, 1) + 2 * k.noutputs + 1))()
        self.e, self.u = ctypes.c_double * 1, ctypes.c_double * 1
        getattr(self.lib, f"{name}_init")(self.state)
        self.step_fn = getattr(self.lib, f"{name}_step")

    def step(self, e: float) -> float:
        u = self.u()
        self.step_fn(self.state, self.e(e), u)
        return float(u[0])


@needs_gcc
@pytest.mark.parametrize("method", ["tustin", "zoh"])
def test_exported_c_matches_python_occ_3_33(tmp_path, method):
    k = thesis_occ("3.33").controller
    e = np.random.default_rng(42).normal(scale=5.0, size=500)
    u_c = _run_c(tmp_path, k, "occ33", e.reshape(-1, 1), dt=0.005, method=method)[:, 0]
    u_py = DiscreteController(discretize(k, 0.005, method=method)).run(e)
    assert u_c.shape == u_py.shape
    assert np.max(np.abs(u_c - u_py)) <= 1e-12 * max(1.0, np.abs(u_py).max())


@needs_gcc
@pytest.mark.parametrize("eq", ["3.31", "3.33", "4.37"])
def test_float_variant_within_1e5_of_python(tmp_path, eq):
    k = thesis_occ(eq).controller
    e = np.random.default_rng(7).normal(scale=5.0, size=2000)
    u_c = _run_c(tmp_path, k, "kf", e.reshape(-1, 1), dt=0.005, precision="float")[:, 0]
    u_py = DiscreteController(discretize(k, 0.005)).run(e)
    scale = np.abs(u_py).max()
    err = np.max(np.abs(u_c - u_py)) / scale
    print(f"float {eq}: max error {err:.2e} of max |u| = {scale:.3g}")
    assert err <= 1e-5, f"float export: max error {err:.2e} of max |u| = {scale:.3g}"
    assert err > 0  # it really ran in single precision
    assert "typedef float kf_real;" in (tmp_path / "kf.h").read_text()


@needs_gcc
def test_header_links_from_two_translation_units(tmp_path):
    # two controllers, each header included from two .c files (and twice in one): links
    _write(tmp_path, thesis_occ("3.31").controller, "occ", dt=0.005)
    _write(tmp_path, pi_controller(0.2, 0.1), "pi", dt=0.005, precision="float",
           limits=(0.0, 5.0))
    (tmp_path / "a.c").write_text(
        '#include "occ.h"\n#include "occ.h"\n#include "pi.h"\n'
        "double a_tick(double e)\n{\n    static occ_state s;\n    return occ_step1(&s, e);\n}\n")
    (tmp_path / "main.c").write_text(
        '#include <stdio.h>\n#include "pi.h"\n#include "occ.h"\n'
        "double a_tick(double e);\n"
        "int main(void)\n{\n    pi_state p; occ_state o;\n    pi_init(&p); occ_init(&o);\n"
        '    printf("%g %g %g\\n", (double)pi_step1(&p, 1.0f), occ_step1(&o, 1.0), a_tick(1.0));'
        "\n    return 0;\n}\n")
    exe = tmp_path / "prog"
    subprocess.run([GCC, *CFLAGS, "-o", str(exe), "main.c", "a.c", "occ.c", "pi.c"],
                   check=True, cwd=tmp_path, capture_output=True, text=True)
    out = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout
    first = DiscreteController(discretize(pi_controller(0.2, 0.1), 0.005)).step(1.0)
    assert abs(float(out.split()[0]) - first) < 1e-6
    # the header compiles as C++ too (extern "C"), when g++ is present
    gxx = shutil.which("g++")
    if gxx is not None:
        (tmp_path / "b.cpp").write_text('#include "occ.h"\nint f() { occ_state s; occ_init(&s);'
                                        " return 0; }\n")
        subprocess.run([gxx, "-Wall", "-Werror", "-c", "b.cpp"], check=True, cwd=tmp_path,
                       capture_output=True, text=True)


@needs_gcc
def test_exported_c_static_gain_and_mimo(tmp_path):
    # P controller: no states (no zero-size arrays in C), with and without limits
    e = np.linspace(-2, 2, 9).reshape(-1, 1)
    np.testing.assert_array_equal(_run_c(tmp_path, pid_controller(80.0), "p80", e,
                                         dt=0.005)[:, 0], 80.0 * e[:, 0])
    np.testing.assert_array_equal(_run_c(tmp_path, pid_controller(80.0), "p80", e, dt=0.005,
                                         limits=(-50.0, 100.0))[:, 0],
                                  np.clip(80.0 * e[:, 0], -50.0, 100.0))
    # a 2-in / 2-out discrete system
    rng = np.random.default_rng(5)
    A = 0.5 * rng.normal(size=(3, 3)) / 3
    mimo = control.ss(A, rng.normal(size=(3, 2)), rng.normal(size=(2, 3)),
                      rng.normal(size=(2, 2)), 0.005)
    e2 = rng.normal(size=(50, 2))
    u_c = _run_c(tmp_path, mimo, "mimo", e2, dt=None)
    u_py = DiscreteController(mimo).run(e2)
    assert np.max(np.abs(u_c - u_py)) <= 1e-12 * max(1.0, np.abs(u_py).max())
    # per-output limits on the MIMO controller: the documented law, MIMO
    lo, hi = np.array([-0.5, -1.0]), np.array([0.5, 2.0])
    u_lim = _run_c(tmp_path, mimo, "mimo", e2, dt=None, limits=(lo, hi))
    A, B, C, D = (np.asarray(m) for m in (mimo.A, mimo.B, mimo.C, mimo.D))
    L, _ = anti_windup_gain(mimo)
    x, ref = np.zeros(3), []
    for ek in e2:
        vk = C @ x + D @ ek
        uk = np.clip(vk, lo, hi)
        x = A @ x + B @ ek + L @ (uk - vk)
        ref.append(uk)
    np.testing.assert_allclose(u_lim, np.array(ref), rtol=0, atol=1e-12)
    assert np.all(u_lim >= lo) and np.all(u_lim <= hi) and np.any(u_lim == hi)


def test_c_pair_is_self_contained():
    code = export_c(pd_controller(7.0, 0.03), dt=0.005)
    assert "#include" not in code.header and "malloc" not in code.source
    assert [ln for ln in code.source.splitlines() if ln.startswith("#include")] == \
        ['#include "vvt_ctrl.h"']
    assert "#ifndef VVT_CTRL_H" in code.header
    assert "void vvt_ctrl_init(vvt_ctrl_state *s);" in code.header
    assert "vvt_ctrl_real vvt_ctrl_step1(vvt_ctrl_state *s, vvt_ctrl_real e);" in code.header
    # coefficient arrays have internal linkage: no clash between two controllers
    assert all(ln.startswith("static const") for ln in code.source.splitlines()
               if ln.endswith("};"))


def _loop(step, g, r: np.ndarray):
    """Closed loop of the discrete SISO plant ``g`` with a controller ``step(e) -> u``."""
    A, B, C = (np.asarray(m, dtype=float) for m in (g.A, g.B, g.C))
    x, y, u = np.zeros(A.shape[0]), np.zeros(r.size), np.zeros(r.size)
    for i in range(r.size):
        y[i] = float((C @ x)[0])
        u[i] = step(r[i] - y[i])
        x = A @ x + B[:, 0] * u[i]
    return y, u


def _clamped_python(k, lo: float, hi: float, *, anti_windup: bool = True):
    """The documented law: v = Cx + De; u = clamp(v); x+ = Ax + Be + L(u - v)
    (``anti_windup=False``: L = 0, a plain clamp of the linear controller)."""
    A, B, C, D = (np.asarray(m, dtype=float) for m in (k.A, k.B, k.C, k.D))
    L = anti_windup_gain(k)[0] if anti_windup else np.zeros((A.shape[0], 1))
    x = np.zeros(A.shape[0])

    def step(e: float) -> float:
        nonlocal x
        v = float((C @ x)[0] + D[0, 0] * e)
        u = min(max(v, lo), hi)
        x = A @ x + B[:, 0] * e + L[:, 0] * (u - v)
        return u
    return step


def _settling_time(y: np.ndarray, target: float, band: float, dt: float = 0.005) -> float:
    out = np.flatnonzero(np.abs(y - target) > band)
    return 0.0 if out.size == 0 else (int(out[-1]) + 1) * dt


# Saturating step test: the first reference cannot be reached within the limits (the
# controller sits at the limit for the whole first half, where an integrator winds up),
# the second one can.  PI on 2/(0.2 s + 1): |u| <= 1 reaches |y| <= 2, r = 3 then 1.
# OCC (3.33, D = 0) on the thesis bench plant (3.29, DC gain 31.3 °CA/V): |u| <= 0.5 V
# reaches 15.7 °CA, r = 20 then 5 °CA.
SATURATING = {
    "pi": (lambda: discretize(pi_controller(1.0, 20.0), 0.005),
           lambda: control.c2d(control.ss(control.tf([2.0], [0.2, 1.0])), 0.005),
           1.0, (3.0, 1.0), 800, "conditioning", 1.0),
    "occ": (lambda: discretize(thesis_occ("3.33").controller, 0.005),
            lambda: control.c2d(thesis_plant("3.29"), 0.005),
            0.5, (20.0, 5.0), 2000, "observer", 2.0),
}


@needs_gcc
@pytest.mark.parametrize("design", sorted(SATURATING))
def test_clamped_controller_respects_limits_and_does_not_wind_up(tmp_path, design):
    make_k, make_g, lim, (r_high, r_low), half, scheme, settle_max = SATURATING[design]
    kd, g = make_k(), make_g()
    r = np.where(np.arange(2 * half) < half, r_high, r_low)
    c_ctrl = _CController(tmp_path, kd, "sat", dt=None, limits=(-lim, lim))
    y_c, u_c = _loop(c_ctrl.step, g, r)
    y_py, u_py = _loop(_clamped_python(kd, -lim, lim), g, r)
    y_nv, _ = _loop(_clamped_python(kd, -lim, lim, anti_windup=False), g, r)
    assert anti_windup_gain(kd)[1] == scheme
    # the C code is the documented law, and never leaves the limits
    assert np.max(np.abs(u_c - u_py)) < 1e-12 and np.max(np.abs(y_c - y_py)) < 1e-9
    assert np.all(u_c >= -lim) and np.all(u_c <= lim)
    assert np.sum(np.abs(u_c[:half]) >= lim) > half // 2  # it really saturated
    # recovery after the reachable step: within 5 % of the step, fast with anti-windup,
    # slow with the plain clamp (its state wound up during the saturated half)
    band = 0.05 * abs(r_high - r_low)
    t_aw = _settling_time(y_c[half:], r_low, band)
    t_naive = _settling_time(y_nv[half:], r_low, band)
    print(f"{design}: settling after the saturated half {t_aw:.3f} s (plain clamp {t_naive:.3f} s)")
    assert t_aw <= settle_max, (t_aw, t_naive)
    assert t_naive > 3.0 * t_aw, (t_aw, t_naive)


def test_anti_windup_gain_conditioning_makes_the_state_consistent():
    # Hanus conditioning: after a clamped tick the state equals the linear controller's
    # state driven by the error e' that gives exactly the clamped output
    kd = discretize(pi_controller(0.5, 10.0), 0.005)
    A, B, C, D = (np.asarray(m) for m in (kd.A, kd.B, kd.C, kd.D))
    L, scheme = anti_windup_gain(kd)
    assert scheme == "conditioning"
    x, e, u_sat = np.array([0.3]), 4.0, 1.0
    v = float((C @ x)[0] + D[0, 0] * e)
    e_prime = e + (u_sat - v) / D[0, 0]
    assert abs(float((C @ x)[0] + D[0, 0] * e_prime) - u_sat) < 1e-12
    np.testing.assert_allclose(A @ x + B[:, 0] * e + L[:, 0] * (u_sat - v),
                               A @ x + B[:, 0] * e_prime, rtol=1e-12)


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


def test_mat_export_holds_A_B_C_D_Ts(tmp_path):
    k = thesis_occ("3.33").controller
    kd = discretize(k, 0.005)
    path = export_controller(k, tmp_path / "k.mat", lang="mat", dt=0.005)
    m = scipy.io.loadmat(path)
    for name in "ABCD":
        np.testing.assert_array_equal(m[name], np.asarray(getattr(kd, name)))
    assert float(m["Ts"][0, 0]) == 0.005
    assert [str(x[0]) for x in m["InputName"].ravel()] == list(kd.input_labels)


def test_outputs_honour_the_umask(tmp_path):
    old = os.umask(0o022)
    try:
        c = export_controller(pi_controller(0.2, 0.1), tmp_path / "k.c", lang="c")
        m = save_model(tmp_path / "k.json", pi_controller(0.2, 0.1))
        os.umask(0o077)
        private = export_controller(pi_controller(0.2, 0.1), tmp_path / "p.mat", lang="mat")
    finally:
        os.umask(old)
    for p in (c, c.with_suffix(".h"), m):
        assert stat.S_IMODE(p.stat().st_mode) == 0o644, p
    assert stat.S_IMODE(private.stat().st_mode) == 0o600


def test_export_errors(tmp_path):
    k = pid_controller(1.0, 0.5)
    with pytest.raises(ValueError, match="name"):
        export_c(k, dt=0.005, name="1bad")
    with pytest.raises(ValueError, match="dt is required"):
        export_c(k)
    with pytest.raises(ValueError, match="not dt"):
        export_c(discretize(k, 0.005), dt=0.01)
    with pytest.raises(ValueError, match="precision"):
        export_c(k, dt=0.005, precision="half")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="limits"):
        export_c(k, dt=0.005, limits=(1.0, -1.0))
    with pytest.raises(ValueError, match="limits"):
        export_c(k, dt=0.005, limits=(0.0, [1.0, 2.0]))
    with pytest.raises(ValueError, match="lang"):
        export_controller(k, tmp_path / "k.x", lang="rust")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"\.c"):
        export_controller(k, tmp_path / "k.txt", lang="c")
    with pytest.raises(ValueError, match="lang='c' only"):
        export_controller(k, tmp_path / "k.json", lang="json", precision="float")
    assert sorted(os.listdir(tmp_path)) == []


def test_cli_export_c_pair_float_limits_and_mat(tmp_path, capsys):
    from vvtlab.cli import main

    kfile = tmp_path / "K.json"
    save_model(kfile, pi_controller(0.2, 0.1))
    assert main(["export", str(kfile), "--dt", "0.005", "--precision", "float", "--limits",
                 "0,5", "--name", "vvt_pi", "-o", str(tmp_path / "k.c")]) == 0
    assert "k.h and" in capsys.readouterr().out
    header = (tmp_path / "k.h").read_text()
    assert "typedef float vvt_pi_real;" in header and "clamp" in header
    assert '#include "k.h"' in (tmp_path / "k.c").read_text()
    assert main(["export", str(kfile), "--dt", "0.005", "--lang", "mat",
                 "-o", str(tmp_path / "k.mat")]) == 0
    assert float(scipy.io.loadmat(tmp_path / "k.mat")["Ts"][0, 0]) == 0.005
    assert main(["export", str(kfile), "--limits", "5", "-o", str(tmp_path / "x.c")]) == 2
    assert "--limits" in capsys.readouterr().err
    assert main(["export", str(kfile), "--lang", "mat", "--precision", "float",
                 "-o", str(tmp_path / "x.mat")]) == 2
    assert main(["export", str(kfile), "--lang", "mat", "-o", str(tmp_path / "x.json")]) == 2
    assert not any(p.name.startswith("x") for p in tmp_path.iterdir())


@needs_gcc
def test_walkthrough_controllers_link_into_one_binary(tmp_path, capsys):
    # issue 20: the README's two exports (k.c, then --precision float k_f32.c) get their
    # prefixes and include guards from the file names, so one program links both
    from vvtlab.cli import main

    kfile = tmp_path / "K.json"
    save_model(kfile, thesis_occ("3.33").controller)
    assert main(["export", str(kfile), "--dt", "0.005", "--method", "tustin", "--lang", "c",
                 "-o", str(tmp_path / "k.c")]) == 0
    assert main(["export", str(kfile), "--dt", "0.005", "--lang", "c", "--precision", "float",
                 "-o", str(tmp_path / "k_f32.c")]) == 0
    assert "C prefix k_f32" in capsys.readouterr().out
    assert "#ifndef K_H" in (tmp_path / "k.h").read_text()
    assert "#ifndef K_F32_H" in (tmp_path / "k_f32.h").read_text()
    (tmp_path / "main.c").write_text(
        '#include <stdio.h>\n#include "k.h"\n#include "k_f32.h"\n'
        "int main(void)\n{\n    k_state a; k_f32_state b; int i;\n"
        "    k_init(&a); k_f32_init(&b);\n"
        "    for (i = 0; i < 50; ++i)\n"
        '        printf("%.17g %.9g\\n", k_step1(&a, 1.0), (double)k_f32_step1(&b, 1.0f));\n'
        "    return 0;\n}\n")
    exe = tmp_path / "prog"
    for src in ("k.c", "k_f32.c", "main.c"):
        subprocess.run([GCC, *CFLAGS, "-c", src], check=True, cwd=tmp_path,
                       capture_output=True, text=True)
    subprocess.run([GCC, "-o", str(exe), "main.o", "k.o", "k_f32.o"], check=True,
                   cwd=tmp_path, capture_output=True, text=True)
    out = np.loadtxt(subprocess.run([str(exe)], check=True, capture_output=True,
                                    text=True).stdout.splitlines())
    ref = DiscreteController(discretize(thesis_occ("3.33").controller, 0.005)).run(np.ones(50))
    assert np.max(np.abs(out[:, 0] - ref)) <= 1e-12 * np.abs(ref).max()  # double: rounding
    assert np.max(np.abs(out[:, 1] - ref)) <= 1e-5 * np.abs(ref).max()  # float (see above)


def test_float_export_refuses_coefficients_outside_floats_normal_range(tmp_path, capsys):
    # issue 24: 1e45 would be written as an infinity, 1e-46 as zero; zero itself is fine
    from vvtlab.cli import main

    big = control.ss([[0.5, 1e45], [0.0, 0.2]], [[1.0], [0.0]], [[1.0, 0.0]], [[0.0]], 0.005)
    tiny = control.ss([[0.5]], [[1.0]], [[1e-46]], [[0.0]], 0.005)
    with pytest.raises(ValueError, match=r"^export_c: precision='float': coefficient "
                                         r"A\[0, 1\] = 1e\+45 is outside float's normal range"):
        export_c(big, precision="float")
    with pytest.raises(ValueError, match=r"coefficient C\[0, 0\] = 1e-46 .*zero or a subnormal"):
        export_c(tiny, precision="float")
    with pytest.raises(ValueError, match=r"coefficient LO\[0\] = -1e\+39"):
        export_c(pi_controller(0.2, 0.1), dt=0.005, precision="float", limits=(-1e39, 1.0))
    assert "1e+45" in export_c(big).source  # double holds it
    zero = control.ss([[0.0]], [[1.0]], [[0.0]], [[0.0]], 0.005)
    assert "typedef float" in export_c(zero, precision="float").header
    save_model(tmp_path / "big.json", big)
    assert main(["export", str(tmp_path / "big.json"), "--precision", "float",
                 "-o", str(tmp_path / "k.c")]) == 2
    assert "coefficient A[0, 1] = 1e+45" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["big.json"]

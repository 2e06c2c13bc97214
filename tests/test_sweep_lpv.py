"""LPV tables over the operating map exported as C (bilinear lookup tables), against the
Python schedule (:class:`vvtlab.design.GainScheduledController`) at and between grid points."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from vvtlab.design import GainScheduledController, export_lpv_c, lpv_occ_schedule, lpv_tables

GCC = shutil.which("gcc")
needs_gcc = pytest.mark.skipif(GCC is None, reason="gcc not installed")
CFLAGS = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic"]

# reads lines "c rpm psi" (print the interpolated coefficients), "s rpm psi" (schedule),
# "e value" (one tick: print u)
HARNESS = r"""
#include <stdio.h>
#include "NAME.h"
int main(void)
{
    NAME_state s;
    NAME_real num[UP_NX + 1], den[UP_NX + 1];
    char op;
    double a, b;
    int k;
    NAME_init(&s, RPM0, PSI0);
    while (scanf(" %c", &op) == 1) {
        if (op == 'e') {
            if (scanf("%lf", &a) != 1) return 1;
            printf("%.17g\n", (double)NAME_step(&s, (NAME_real)a));
        } else {
            if (scanf("%lf %lf", &a, &b) != 2) return 1;
            if (op == 's') NAME_schedule(&s, (NAME_real)a, (NAME_real)b);
            else {
                NAME_coefficients((NAME_real)a, (NAME_real)b, num, den);
                for (k = 0; k <= UP_NX; ++k) printf("%.17g %.17g ", (double)num[k],
                                                    (double)den[k]);
                printf("\n");
            }
        }
    }
    return 0;
}
"""


def _build(tmp_path: Path, sched: GainScheduledController, name: str, precision: str = "double"
           ) -> Path:
    c = export_lpv_c(sched, name=name, precision=precision)
    (tmp_path / c.header_name).write_text(c.header)
    (tmp_path / f"{name}.c").write_text(c.source)
    main = (HARNESS.replace("UP_NX", f"{name.upper()}_NX").replace("NAME", name)
            .replace("RPM0", repr(sched.rpms[0])).replace("PSI0", repr(sched.pressures[0])))
    (tmp_path / "main.c").write_text(main)
    exe = tmp_path / "prog"
    subprocess.run([GCC, *CFLAGS, "-o", str(exe), "main.c", f"{name}.c"], check=True,
                   cwd=tmp_path, capture_output=True, text=True)
    return exe


def _ops() -> list[tuple[float, float]]:
    # Table 3-5's grid points, points between them, and outside (held at the edge)
    grid = [(r, p) for r in (900.0, 1500.0, 1800.0) for p in (45.0, 60.0)]
    between = [(1000.0, 50.0), (1234.5, 59.9), (1650.0, 45.0), (1799.0, 52.5),
               (900.0, 47.0), (1500.0, 55.0)]
    outside = [(800.0, 40.0), (2000.0, 65.0)]
    return grid + between + outside


def _from_sweep(tmp: Path) -> GainScheduledController:
    # LPV from a sweep: OCC identified and designed at each point of a 3 x 2 grid (the
    # bench's small-signal model, short PRBS), scheduled over the grid
    from vvtlab.sweep import Axes, JobOptions, SweepSpec, lpv_schedule, run_sweep

    spec = SweepSpec(name="lpv", seed=4,
                     axes=Axes(rpm=(900.0, 1500.0, 1800.0), oil_psi=(45.0, 60.0),
                               controller=("OCC",)),
                     job=JobOptions(plant="linear", prbs_order=10, order=2,
                                    step_duration=4.0))
    res = run_sweep(spec, tmp / "sweep", workers=2, progress=False, figures=False)
    return lpv_schedule(res.table, controller="OCC")


@pytest.fixture(scope="module", params=["thesis-3.34", "sweep"])
def schedule(request: pytest.FixtureRequest,
             tmp_path_factory: pytest.TempPathFactory) -> GainScheduledController:
    if request.param == "sweep":
        return _from_sweep(tmp_path_factory.mktemp("lpv"))
    # the thesis's LPV scheduling (3.34, Table 3-5): discrete multi-input OCC at each grid
    # point, bound 20 (discrete variance, as tests/test_design_misc.py uses it)
    return lpv_occ_schedule(ybar=20.0).controller


@needs_gcc
def test_c_tables_match_the_python_schedule_at_and_between_grid_points(
        tmp_path: Path, schedule: GainScheduledController) -> None:
    exe = _build(tmp_path, schedule, "lpv_c")
    ops = _ops()
    text = "\n".join(f"c {r!r} {p!r}" for r, p in ops) + "\n"
    out = subprocess.run([str(exe)], input=text, capture_output=True, text=True,
                         check=True).stdout.strip().splitlines()
    assert len(out) == len(ops)
    for (r, p), line in zip(ops, out, strict=True):
        vals = np.array([float(v) for v in line.split()])
        num_c, den_c = vals[0::2], vals[1::2]
        num_py, den_py = schedule._coeffs(r, p)
        np.testing.assert_allclose(num_c, num_py, rtol=0, atol=1e-9)
        np.testing.assert_allclose(den_c, den_py, rtol=0, atol=1e-9)
    # at a grid point the table row is that point's design (interpolation is exact there)
    num, den = lpv_tables(schedule)
    np.testing.assert_array_equal(num[1, 1], schedule._coeffs(1500.0, 60.0)[0])
    np.testing.assert_array_equal(den[2, 0], schedule._coeffs(1800.0, 45.0)[1])
    # the LTI controller of an operating point carries the interpolated coefficients
    assert schedule.at(1000.0, 50.0).dt == schedule.dt


@needs_gcc
def test_c_schedule_runs_like_the_python_schedule_while_the_point_moves(
        tmp_path: Path, schedule: GainScheduledController) -> None:
    exe = _build(tmp_path, schedule, "lpv_run")
    rng = np.random.default_rng(14)
    e = [float(v) for v in rng.normal(0.0, 3.0, 600)]
    # the operating point moves every 50 ticks: grid points, between, outside
    ops = _ops()
    lines, expected = [], []
    schedule.schedule(*ops[0])
    schedule.reset()
    for k, ek in enumerate(e):
        if k % 50 == 0:
            r, p = ops[(k // 50) % len(ops)]
            lines.append(f"s {r!r} {p!r}")
            schedule.schedule(r, p)
        lines.append(f"e {ek!r}")
        expected.append(schedule.step(ek))
    out = subprocess.run([str(exe)], input="\n".join(lines) + "\n", capture_output=True,
                         text=True, check=True).stdout.split()
    u_c = np.array([float(v) for v in out])
    u_py = np.array(expected)
    assert np.max(np.abs(u_py)) > 0.1  # the controller does something
    np.testing.assert_allclose(u_c, u_py, rtol=0, atol=1e-9)


@needs_gcc
def test_float_export_compiles_and_stays_close(tmp_path: Path,
                                               schedule: GainScheduledController) -> None:
    exe = _build(tmp_path, schedule, "lpv_f", precision="float")
    text = "c 1234.5 50\n"
    out = subprocess.run([str(exe)], input=text, capture_output=True, text=True,
                         check=True).stdout.split()
    num_c = np.array([float(v) for v in out])[0::2]
    np.testing.assert_allclose(num_c, schedule._coeffs(1234.5, 50.0)[0], rtol=0, atol=1e-5)


def test_bad_arguments_name_themselves(schedule: GainScheduledController) -> None:
    with pytest.raises(ValueError, match="name must be a C identifier"):
        export_lpv_c(schedule, name="1bad")
    with pytest.raises(ValueError, match="precision must be one of"):
        export_lpv_c(schedule, precision="half")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="schedule must be a GainScheduledController"):
        export_lpv_c(object())  # type: ignore[arg-type]

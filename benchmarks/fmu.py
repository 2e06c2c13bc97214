"""FMU step cost per tick (issue 25): the exported FMU run through fmpy beside the
pure-Python controller.

Run:  .venv/bin/python benchmarks/fmu.py        (needs fmpy, the dev extra, and cc)

For the OCC controller of thesis eq. 3.33 (4 states, Tustin at 5 ms) and a PI, 20 000
ticks of a PRBS error, per tick:

- ``fmpy``: ``setReal(e)``, ``getReal(u)``, ``doStep(dt)`` on an ``FMU2Slave`` (three
  ctypes calls into the FMU's binary, fmpy's argument checks and status handling; the
  time includes loading and instantiating the FMU once);
- ``DiscreteController.step``: vvtlab.design's Python stepping object (numpy);
- ``simulate``'s stepper: ``LinearController.scalar_stepper()``, the generated float
  closure vvtlab.simulate runs a single-channel controller with;
- ``C, native``: the FMU's C code (the C export) looped in C, compiled by cc -O2 (what
  the FMU costs inside a tool that calls it without Python in between).

The largest difference between the FMU's and the Python controller's commands is
printed too (rounding: the same products in double). Times are best of 3 on whatever the
machine is doing at the time; on the shared 2-core development machine they were taken
under load.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
from _timing import best_of  # benchmarks/_timing.py (scripts run from this folder)
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from vvtlab.design import (
    DiscreteController,
    discretize,
    export_c,
    export_fmu,
    pi_controller,
    thesis_occ,
)
from vvtlab.signals import prbs
from vvtlab.simulation import LinearController

N = 20_000
DT = 0.005

C_LOOP = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <time.h>
#include "bench.h"
int main(void)
{
    static double e[%(n)d];
    bench_state s;
    double acc = 0.0, best = 1e30;
    int i, r;
    for (i = 0; i < %(n)d; ++i) e[i] = (i * 2654435761u %% 1000u) / 100.0 - 5.0;
    for (r = 0; r < 5; ++r) {
        struct timespec t0, t1;
        bench_init(&s);
        clock_gettime(CLOCK_MONOTONIC, &t0);
        for (i = 0; i < %(n)d; ++i) acc += bench_step1(&s, e[i]);
        clock_gettime(CLOCK_MONOTONIC, &t1);
        double dt = (t1.tv_sec - t0.tv_sec) + 1e-9 * (t1.tv_nsec - t0.tv_nsec);
        if (dt < best) best = dt;
    }
    printf("%%.9g %%g\n", best / %(n)d, acc);
    return 0;
}
"""


def _fmpy_run(path: Path, folder: Path, e: np.ndarray) -> np.ndarray:
    md = read_model_description(str(path))
    vr_e, vr_u = (next(v.valueReference for v in md.modelVariables if v.name == n)
                  for n in ("e", "u"))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path), unzipdir=str(folder)),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bench")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    out = np.empty(e.size)
    set_real, get_real, do_step = fmu.setReal, fmu.getReal, fmu.doStep
    t = 0.0
    for i, ek in enumerate(e):
        set_real([vr_e], [float(ek)])
        out[i] = get_real([vr_u])[0]
        do_step(t, DT)
        t += DT
    fmu.terminate()
    fmu.freeInstance()
    fmu.freeLibrary()
    return out


def _native(k, folder: Path) -> float | None:
    cc = shutil.which("cc")
    if cc is None:
        return None
    code = export_c(k, name="bench")
    (folder / "bench.h").write_text(code.header)
    (folder / "bench.c").write_text(code.source)
    (folder / "loop.c").write_text(C_LOOP % {"n": N})
    exe = folder / "loop"
    subprocess.run([cc, "-std=c99", "-O2", "-o", str(exe), "loop.c", "bench.c"], cwd=folder,
                   check=True, capture_output=True)
    return float(subprocess.run([str(exe)], check=True, capture_output=True,
                                text=True).stdout.split()[0])


def main() -> None:
    e = prbs(15, amplitude=5.0)[:N]
    print(f"{N} ticks of a PRBS error; time per tick (best of 3)")
    print(f"{'controller':>12} {'fmpy (FMU)':>12} {'Discrete.step':>14} {'simulate':>10} "
          f"{'C, native':>10} {'max |du|':>9}")
    for label, k in (("OCC 3.33", discretize(thesis_occ("3.33").controller, DT)),
                     ("PI", discretize(pi_controller(0.2, 5.0), DT))):
        with tempfile.TemporaryDirectory() as tmp:
            folder = Path(tmp)
            export_fmu(k, folder / "K.fmu")
            t_fmu, u_fmu = best_of(lambda f=folder: _fmpy_run(f / "K.fmu", f / "x", e), 3)

            def py(k=k) -> np.ndarray:
                c = DiscreteController(k)
                return np.array([c.step(v) for v in e])

            def sim(k=k) -> np.ndarray:
                lc = LinearController(k.A, k.B, k.C, k.D)
                step = lc.scalar_stepper()
                return np.array([step(float(v)) for v in e])

            t_py, u_py = best_of(py, 3)
            t_sim, u_sim = best_of(sim, 3)
            t_nat = _native(k, folder)
        du = max(np.max(np.abs(u_fmu - u_py)), np.max(np.abs(u_fmu - u_sim)))
        nat = f"{t_nat * 1e9:>8.0f}ns" if t_nat is not None else f"{'no cc':>10}"
        print(f"{label:>12} {t_fmu / N * 1e6:>10.2f}us {t_py / N * 1e6:>12.2f}us "
              f"{t_sim / N * 1e6:>8.2f}us {nat} {du:>9.1e}")
    print(f"\nmeasured {time.strftime('%Y-%m-%d %H:%M')} (load: see `uptime`)")


if __name__ == "__main__":
    main()

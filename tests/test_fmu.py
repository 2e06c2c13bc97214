"""FMU export (issue 25): FMI 2.0 co-simulation FMUs of every controller kind and of an
identified model, validated and run with fmpy (a test extra, never a runtime dependency).

Reference values: the Python objects the FMUs are exported from (DiscreteController,
GainScheduledController, EVVTFeedforward, the documented clamp law) and ``vvtlab
simulate``; the bound 1e-9 (relative to max(1, max |u|)) is the issue's: the FMU runs
the same double-precision products as the Python step, so the observed differences are
rounding (<= 1e-13 here), far below it."""

from __future__ import annotations

import copy
import ctypes
import functools
import os
import shutil
import subprocess
import zipfile
from pathlib import Path

import control
import numpy as np
import pytest

from vvtlab.design import (
    DiscreteController,
    EVVTFeedforward,
    FMUBuildError,
    GainScheduledController,
    HalfSpeedFeedforward,
    anti_windup_gain,
    discretize,
    export_c,
    export_fmu,
    fmu_files,
    lpv_occ_schedule,
    lqg,
    pd_controller,
    pi_controller,
    pid_controller,
    thesis_occ,
    thesis_plant,
)
from vvtlab.identification import PrbsOptions
from vvtlab.io import save_model
from vvtlab.signals import prbs

fmpy = pytest.importorskip("fmpy", reason="fmpy (the dev extra) validates and runs the FMUs")
from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

CC = shutil.which("cc")
needs_cc = pytest.mark.skipif(CC is None, reason="no system C compiler (cc)")
DT = 0.005
N = 1000
TOL = 1e-9  # issue 25; see the module docstring


class FMURunner:
    """An FMU run tick by tick through fmpy: set inputs, read outputs, doStep(dt)."""

    def __init__(self, path: Path, folder: Path, params: dict[str, float | bool] | None = None):
        self.md = read_model_description(str(path))
        self.dir = extract(str(path), unzipdir=str(folder))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.dt = float(self.md.defaultExperiment.stepSize)
        self.params = dict(params or {})
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName="test")
        self.fmu.instantiate()
        self.reset()

    def reset(self) -> None:
        self.fmu.reset()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        for name, value in self.params.items():
            if self.types[name] == "Boolean":
                self.fmu.setBoolean([self.vr[name]], [bool(value)])
            else:
                self.fmu.setReal([self.vr[name]], [float(value)])
        self.fmu.exitInitializationMode()
        self.t = 0.0

    def tick(self, inputs: dict[str, float], outputs: list[str]) -> list[float]:
        names = list(inputs)
        self.fmu.setReal([self.vr[n] for n in names], [float(inputs[n]) for n in names])
        out = self.fmu.getReal([self.vr[n] for n in outputs])
        self.fmu.doStep(currentCommunicationPoint=self.t, communicationStepSize=self.dt)
        self.t += self.dt
        return list(out)

    def run(self, inputs: dict[str, np.ndarray], output: str) -> np.ndarray:
        n = len(next(iter(inputs.values())))
        return np.array([self.tick({k: v[i] for k, v in inputs.items()}, [output])[0]
                         for i in range(n)])

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()
        self.fmu.freeLibrary()


class FMUController:
    """The simulator's Controller protocol (``reset()``, ``step(e) -> u``) over an FMU:
    the composition a test (or a user) makes; design and simulation stay independent."""

    def __init__(self, runner: FMURunner) -> None:
        self.runner = runner

    def reset(self) -> None:
        self.runner.reset()

    def step(self, e: np.ndarray) -> float:
        return self.runner.tick({"e": float(np.asarray(e).reshape(-1)[0])}, ["u"])[0]


def _signals() -> dict[str, np.ndarray]:
    """A step and a PRBS of 1000 ticks (°CA-sized errors)."""
    step = np.where(np.arange(N) < 10, 0.0, 5.0)
    p = prbs(7, amplitude=5.0, periods=8)[:N]
    return {"step": step, "prbs": p}


def _clamped(k: control.StateSpace, e: np.ndarray, lo: float, hi: float,
             anti_windup: bool = True) -> np.ndarray:
    """export_c's documented law: v = C x + D e; u = clamp(v); x+ = A x + B e + L (u - v)."""
    A, B, C, D = (np.asarray(m, dtype=float) for m in (k.A, k.B, k.C, k.D))
    L = anti_windup_gain(k)[0] if anti_windup else np.zeros((A.shape[0], 1))
    x, out = np.zeros(A.shape[0]), []
    for ek in e:
        v = float((C @ x)[0] + D[0, 0] * ek)
        u = min(max(v, lo), hi)
        x = A @ x + B[:, 0] * ek + L[:, 0] * (u - v)
        out.append(u)
    return np.array(out)


def _lpv() -> GainScheduledController:
    """A 3 x 2 schedule of filtered PIDs (2 states each), gains varying over the grid."""
    ks = {(r, p): discretize(pid_controller(0.02 * (1 + r / 1800) * p / 45, 0.4 + r / 3000,
                                            0.001 * p / 60, tau=0.01), DT)
          for r in (900.0, 1500.0, 1800.0) for p in (45.0, 60.0)}
    return GainScheduledController((900.0, 1500.0, 1800.0), (45.0, 60.0), ks)


@functools.cache
def _lpv_occ() -> GainScheduledController:
    """The thesis's LPV scheduling (3.34, Table 3-5): discrete multi-input OCC at each
    grid point, bound 20 (as tests/test_sweep_lpv.py uses it)."""
    return lpv_occ_schedule(ybar=20.0).controller


def _identified() -> control.StateSpace:
    """An identified model (q-Markov COVER of a PRBS response of the thesis bench plant)."""
    from vvtlab.identification import identify

    g = control.c2d(thesis_plant("3.29"), DT)
    u = prbs(8, amplitude=0.5, periods=3)
    y = DiscreteController(g).run(u)
    res = identify(u, y, dt=DT, q=40, order=2, options=PrbsOptions(prbs_order=8))
    m = res.model
    return control.ss(m.A, m.B, m.C, m.D, DT, inputs=["u"], outputs=["phase"])


# kind -> (model, export options, python reference: inputs dict -> u)
def _cases() -> dict[str, tuple]:
    occ = thesis_occ("3.33").controller
    g = control.c2d(thesis_plant("3.29"), DT)
    lq = lqg(g, Q=1.0, R=1.0, W=1.0, V=1.0).controller
    ev = EVVTFeedforward()
    hs = HalfSpeedFeedforward()

    def lti(k, **kw):
        kd = discretize(k, DT) if not k.isdtime(strict=True) else k
        return lambda ins: DiscreteController(kd).run(ins["e"])

    def ff_run(ff):
        def run(ins):
            ff.reset()
            return np.array([ff.step(i * DT, ins["r"][i], ins["rpm"][i])
                             for i in range(ins["r"].size)])
        return run

    def lpv_run(ins, s=None):
        s = _lpv() if s is None else s
        s.reset()
        out = []
        for i in range(ins["e"].size):
            s.schedule(ins["rpm"][i], ins["oil_psi"][i])
            out.append(s.step(ins["e"][i]))
        return np.array(out)

    pi = pi_controller(0.2, 5.0)
    return {
        "occ": (occ, {"dt": DT}, lti(occ)),
        "lqg": (lq, {}, lti(lq)),
        "p": (pid_controller(0.08), {"dt": DT}, lti(pid_controller(0.08))),
        "pi": (pi, {"dt": DT}, lti(pi)),
        "pd": (pd_controller(0.05, 0.002), {"dt": DT}, lti(pd_controller(0.05, 0.002))),
        "pi-limits": (pi, {"dt": DT, "limits": (-0.5, 0.5)},
                      lambda ins: _clamped(discretize(pi, DT), ins["e"], -0.5, 0.5)),
        "occ-limits": (occ, {"dt": DT, "limits": (-0.3, 0.3)},
                       lambda ins: _clamped(discretize(occ, DT), ins["e"], -0.3, 0.3)),
        "evvt-feedforward": (ev, {}, ff_run(EVVTFeedforward())),
        "half-speed-feedforward": (hs, {}, ff_run(HalfSpeedFeedforward())),
        "lpv": (_lpv(), {}, lpv_run),
        "lpv-occ-3.34": (None, {}, lambda ins: lpv_run(ins, copy.deepcopy(_lpv_occ()))),
        "identified-model": (None, {"role": "model"}, None),
    }


CASES = list(_cases())


def _inputs(kind: str, sig: np.ndarray) -> dict[str, np.ndarray]:
    t = np.arange(N) * DT
    rpm = 800.0 + 1100.0 * t / t[-1]        # crosses the grid and leaves it at both ends
    psi = 40.0 + 25.0 * (0.5 + 0.5 * np.sin(2 * np.pi * t / 2.0))
    if kind.endswith("feedforward"):
        return {"r": 4.0 * sig, "rpm": rpm}
    if kind.startswith("lpv"):
        return {"e": sig, "rpm": rpm, "oil_psi": psi}
    if kind == "identified-model":
        return {"u": 0.1 * sig}
    return {"e": sig}


@pytest.fixture(scope="module")
def identified() -> control.StateSpace:
    return _identified()


def _export(kind: str, path: Path, identified: control.StateSpace, **extra):
    model, opts, ref = _cases()[kind]
    if kind == "lpv-occ-3.34":
        model = _lpv_occ()
    if kind == "identified-model":
        model = identified
        kd = identified
        ref = lambda ins: DiscreteController(kd).run(ins["u"])  # noqa: E731
    return export_fmu(model, path, **opts, **extra), ref


@needs_cc
@pytest.mark.parametrize("kind", CASES)
def test_fmu_passes_fmpy_validation_and_equals_python_on_a_step_and_a_prbs(
        tmp_path, kind, identified):
    path = tmp_path / f"{kind.replace('-', '_')}.fmu"
    exp, ref = _export(kind, path, identified)
    problems = validate_fmu(str(path))
    print(f"{kind}: fmpy.validation.validate_fmu -> {problems}")
    assert problems == []
    out = exp.variables[[v.causality for v in exp.variables].index("output")].name
    runner = FMURunner(path, tmp_path / "x")
    try:
        assert runner.dt == DT and runner.md.fmiVersion == "2.0"
        for sig_name, sig in _signals().items():
            ins = _inputs(kind, sig)
            runner.reset()
            u_fmu = runner.run(ins, out)
            u_py = ref(ins)
            err = np.max(np.abs(u_fmu - u_py)) / max(1.0, np.abs(u_py).max())
            print(f"{kind} {sig_name}: max |u_fmu - u_py| / max(1, max|u|) = {err:.1e}")
            assert err <= TOL
            assert np.ptp(u_py) > 0  # the signal really moved the output
    finally:
        runner.close()


@needs_cc
def test_fmu_sources_are_the_c_export_and_cannot_drift(tmp_path):
    # the FMU's sources/K.c, K.h are export_c's text byte for byte, and its binary gives
    # bit-identical ticks to the C export's pair compiled alone (same compiler, flags)
    k = thesis_occ("3.33").controller
    exp = export_fmu(k, tmp_path / "K.fmu", dt=DT, limits=(-1.0, 1.0))
    code = export_c(k, dt=DT, name="K", limits=(-1.0, 1.0))
    assert exp.files["sources/K.c"] == code.source
    assert exp.files["sources/K.h"] == code.header
    with zipfile.ZipFile(tmp_path / "K.fmu") as zf:
        assert zf.read("sources/K.c").decode() == code.source
        assert zf.read("sources/K.h").decode() == code.header
        assert "binaries/linux64/K.so" in zf.namelist() or os.uname().sysname != "Linux"
    # the CLI's C export of the same file names is the same code
    from vvtlab.cli import main

    save_model(tmp_path / "ctrl.json", k)
    assert main(["export", str(tmp_path / "ctrl.json"), "--dt", "0.005", "--limits=-1,1",
                 "-o", str(tmp_path / "K.c")]) == 0
    assert (tmp_path / "K.c").read_text() == code.source
    assert (tmp_path / "K.h").read_text() == code.header
    lib = tmp_path / "libK.so"
    subprocess.run([CC, "-std=c99", "-O2", "-fPIC", "-shared", "-o", str(lib), "K.c"],
                   cwd=tmp_path, check=True, capture_output=True)
    c = ctypes.CDLL(str(lib))
    state = ctypes.create_string_buffer(256)
    c.K_init(state)
    c.K_step1.restype = ctypes.c_double
    c.K_step1.argtypes = [ctypes.c_void_p, ctypes.c_double]
    e = prbs(7, amplitude=20.0, periods=3)[:300]
    u_c = np.array([c.K_step1(state, float(v)) for v in e])
    runner = FMURunner(tmp_path / "K.fmu", tmp_path / "x")
    try:
        u_fmu = runner.run({"e": e}, "u")
    finally:
        runner.close()
    np.testing.assert_array_equal(u_fmu, u_c)
    assert np.any(np.abs(u_c) == 1.0)  # the limits were active


@needs_cc
def test_fmu_limits_and_anti_windup_are_tunable_parameters(tmp_path):
    pi = pi_controller(0.2, 5.0)
    exp = export_fmu(pi, tmp_path / "pi.fmu", dt=DT, limits=(-0.5, 0.5))
    byname = {v.name: v for v in exp.variables}
    assert byname["u_min"].causality == "parameter" and byname["u_min"].start == -0.5
    assert byname["anti_windup"].type == "Boolean" and byname["anti_windup"].start is True
    assert exp.anti_windup == "conditioning"
    e = _signals()["prbs"]
    kd = discretize(pi, DT)
    for params, lo, hi, aw in (({"u_min": -0.2, "u_max": 0.3}, -0.2, 0.3, True),
                               ({"anti_windup": False}, -0.5, 0.5, False)):
        runner = FMURunner(tmp_path / "pi.fmu", tmp_path / "x", params=params)
        try:
            u = runner.run({"e": e}, "u")
        finally:
            runner.close()
        np.testing.assert_allclose(u, _clamped(kd, e, lo, hi, anti_windup=aw), rtol=0,
                                   atol=1e-12)
        assert u.min() == lo and u.max() == hi


@needs_cc
def test_bench_controller_fmu_on_the_hydraulic_bench_equals_vvtlab_simulate(tmp_path):
    # vvtlab simulate with the JSON controller, and the same run in Python with the
    # controller's FMU (through fmpy) in the loop: the same record to 1e-9
    from vvtlab.cli import main
    from vvtlab.io import read_record
    from vvtlab.plants import make_plant
    from vvtlab.simulation import simulate

    # the controller file as `vvtlab design occ` writes it: continuous (simulate
    # discretizes it by Tustin at the tick, export by vvtlab's Tustin at --dt)
    save_model(tmp_path / "K.json", thesis_occ("3.33").controller)
    args = ["--plant", "hydraulic-bench", "--rpm", "1500", "--oil-psi", "60",
            "--reference", "square:-20,0,2", "--duration", "4", "--bias", "null"]
    assert main(["simulate", *args, "--controller", str(tmp_path / "K.json"),
                 "-o", str(tmp_path / "run.npz")]) == 0
    cli = read_record(tmp_path / "run.npz")
    assert main(["export", str(tmp_path / "K.json"), "--dt", "0.005",
                 "-o", str(tmp_path / "K.fmu")]) == 0
    plant = make_plant("hydraulic-bench", rpm=1500.0, oil_psi=60.0)
    runner = FMURunner(tmp_path / "K.fmu", tmp_path / "x")
    try:
        t = np.arange(round(4 / DT)) * DT
        from vvtlab.signals import parse_reference

        ref = parse_reference("square:-20,0,2", t, rpm=1500.0)
        res = simulate(plant, FMUController(runner), ref, duration=4.0, dt=DT, rpm=1500.0,
                       bias=plant.null_duty(float(np.mean(ref))), rng=0)
    finally:
        runner.close()
    rec = res.to_record()
    for ch in ("u", "y", "phase_true"):
        a, b = np.asarray(rec[ch], dtype=float), np.asarray(cli[ch], dtype=float)
        assert a.shape == b.shape
        err = np.max(np.abs(a - b))
        print(f"closed loop, channel {ch}: max |FMU - simulate| = {err:.1e}")
        assert err <= TOL * max(1.0, np.abs(b).max())
    assert np.ptp(np.asarray(cli["y"])) > 15  # the loop really followed the square wave


def test_guid_is_derived_from_the_content():
    k = thesis_occ("3.33").controller
    a = fmu_files(k, name="K", dt=DT)
    b = fmu_files(k, name="K", dt=DT)
    c = fmu_files(k, name="K", dt=DT, limits=(-1.0, 1.0))
    d = fmu_files(thesis_occ("3.31").controller, name="K", dt=DT)
    assert a.guid == b.guid and a.files == b.files
    assert len({a.guid, c.guid, d.guid}) == 3
    assert f'guid="{a.guid}"' in a.model_description
    assert f'#define K_FMI2_GUID "{a.guid}"' in a.files["sources/K_fmi2.c"]


def test_model_description_names_units_and_descriptions(identified):
    md = fmu_files(identified, name="G", role="model", units={"u": "V"}).model_description
    assert 'name="u" valueReference="0" causality="input"' in md
    assert 'name="phase" valueReference="1" causality="output"' in md
    assert '<Unit name="V"><BaseUnit kg="1" m="2" s="-3" A="-1"/></Unit>' in md
    assert 'unit="deg"' in md and 'stepSize="0.005"' in md
    assert 'canHandleVariableCommunicationStepSize="false"' in md
    lpv = fmu_files(_lpv(), name="L").model_description
    for var in ("e", "rpm", "oil_psi"):
        assert f'name="{var}"' in lpv
    assert 'unit="psi"' in lpv and "scheduling variable" in lpv


def test_fmu_bad_input(tmp_path, monkeypatch, capsys):
    from vvtlab.cli import main

    k = pi_controller(0.2, 5.0)
    with pytest.raises(ValueError, match=r"^export_fmu: dt is required.*--dt"):
        fmu_files(k, name="K")
    bad = control.ss([[np.nan]], [[1.0]], [[1.0]], [[0.0]], DT)
    with pytest.raises(ValueError, match=r"^export_fmu: controller matrix A contains NaN"):
        fmu_files(bad, name="K")
    with pytest.raises(ValueError, match="name must be a C identifier"):
        fmu_files(k, name="9K", dt=DT)
    with pytest.raises(ValueError, match="limits"):
        fmu_files(_lpv(), name="L", limits=(0.0, 1.0))
    same = control.ss([[0.5]], [[1.0]], [[1.0]], [[0.0]], DT, inputs=["x"], outputs=["x"])
    with pytest.raises(ValueError, match="input and output names must differ"):
        fmu_files(same, name="K")
    kfile = tmp_path / "K.json"
    save_model(kfile, k)
    before = sorted(os.listdir(tmp_path))
    # a continuous controller without a sample time: the CLI names --dt
    assert main(["export", str(kfile), "-o", str(tmp_path / "K.fmu")]) == 2
    assert "--dt" in capsys.readouterr().err
    # onto its input, through a symlink, into a FIFO: the refusals every output gets
    assert main(["export", str(kfile), "--dt", "0.005", "--format", "fmu",
                 "-o", str(kfile)]) == 2
    assert "must end in .fmu" in capsys.readouterr().err
    link = tmp_path / "L.fmu"
    link.symlink_to(tmp_path / "elsewhere.fmu")
    assert main(["export", str(kfile), "--dt", "0.005", "-o", str(link)]) == 2
    assert "symbolic link" in capsys.readouterr().err
    fifo = tmp_path / "F.fmu"
    os.mkfifo(fifo)
    assert main(["export", str(kfile), "--dt", "0.005", "-o", str(fifo)]) == 2
    assert "FIFO" in capsys.readouterr().err
    # no compiler: a named error before anything is written; a sources-only FMU works
    monkeypatch.setenv("CC", "vvtlab-no-such-compiler")
    with pytest.raises(FMUBuildError, match=r"no C compiler.*sources-only"):
        export_fmu(k, tmp_path / "K.fmu", dt=DT)
    assert main(["export", str(kfile), "--dt", "0.005", "-o", str(tmp_path / "K.fmu")]) == 2
    assert "no C compiler" in capsys.readouterr().err
    assert sorted(os.listdir(tmp_path)) == sorted([*before, "L.fmu", "F.fmu"])
    # a compiler that fails: all-or-nothing, no archive, no temporary file left
    monkeypatch.setenv("CC", "false")
    with pytest.raises(FMUBuildError, match="failed"):
        export_fmu(k, tmp_path / "K.fmu", dt=DT)
    assert sorted(os.listdir(tmp_path)) == sorted([*before, "L.fmu", "F.fmu"])
    assert main(["export", str(kfile), "--dt", "0.005", "--sources-only",
                 "-o", str(tmp_path / "K.fmu")]) == 0
    with zipfile.ZipFile(tmp_path / "K.fmu") as zf:
        names = zf.namelist()
    assert "modelDescription.xml" in names and "sources/K_fmi2.c" in names
    assert not any(n.startswith("binaries/") for n in names)


@needs_cc
def test_sources_only_fmu_builds_from_its_source_file_list(tmp_path, capsys):
    # what a user on another platform does: compile the files <SourceFiles> lists
    k = thesis_occ("3.31").controller
    export_fmu(k, tmp_path / "K.fmu", dt=DT, binary=False)
    md = read_model_description(str(tmp_path / "K.fmu"))
    src = tmp_path / "src"
    with zipfile.ZipFile(tmp_path / "K.fmu") as zf:
        zf.extractall(src)
    plat = src / "binaries" / "linux64"
    plat.mkdir(parents=True)
    listed = md.buildConfigurations[0].sourceFileSets[0].sourceFiles
    assert listed == ["K.c", "K_fmi2.c"]
    files = [str(src / "sources" / f) for f in listed]
    subprocess.run([CC, "-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", "-shared",
                    "-fPIC", "-o", str(plat / "K.so"), *files], check=True, capture_output=True,
                   text=True)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(src), modelIdentifier="K",
                    instanceName="k")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    e = _signals()["prbs"][:200]
    u = []
    for i, ek in enumerate(e):
        fmu.setReal([0], [ek])
        u.append(fmu.getReal([1])[0])
        fmu.doStep(i * DT, DT)
    # a step other than the sample time is refused (fixed communication step)
    capsys.readouterr()
    with pytest.raises(Exception):  # noqa: B017 (fmpy's own exception type and text)
        fmu.doStep(len(e) * DT, 2 * DT)
    assert "the communication step must equal the sample time 0.005 s" in \
        capsys.readouterr().out  # the FMU's message, through fmpy's logger
    fmu.terminate()
    fmu.freeInstance()
    fmu.freeLibrary()
    ref = DiscreteController(discretize(k, DT)).run(e)
    assert np.max(np.abs(np.array(u) - ref)) <= TOL * max(1.0, np.abs(ref).max())


@needs_cc
def test_cli_export_fmu_of_a_controller_and_an_identified_model(tmp_path, capsys, identified):
    from vvtlab.cli import main

    kfile, gfile = tmp_path / "K.json", tmp_path / "model.json"
    save_model(kfile, thesis_occ("3.33").controller,
               metadata={"units": {"inputs": ["degCA"], "outputs": ["V"]}})
    save_model(gfile, identified, metadata={"created_by": "vvtlab identify",
                                            "setup": "open-loop",
                                            "units": {"inputs": ["V"], "outputs": ["degCA"]}})
    assert main(["export", str(kfile), "--dt", "0.005", "-o", str(tmp_path / "K.fmu")]) == 0
    assert "FMU (FMI 2.0 co-simulation" in capsys.readouterr().out
    assert main(["export", str(gfile), "--format", "fmu", "-o", str(tmp_path / "G.fmu")]) == 0
    assert "model" in capsys.readouterr().out
    for name, unit_in, unit_out in (("K", "degCA", "V"), ("G", "V", "degCA")):
        assert validate_fmu(str(tmp_path / f"{name}.fmu")) == []
        md = read_model_description(str(tmp_path / f"{name}.fmu"))
        assert md.coSimulation.modelIdentifier == name
        ins = [v for v in md.modelVariables if v.causality == "input"]
        outs = [v for v in md.modelVariables if v.causality == "output"]
        assert [v.unit for v in ins] == [unit_in] and [v.unit for v in outs] == [unit_out]
    md = read_model_description(str(tmp_path / "G.fmu"))
    assert [v.name for v in md.modelVariables] == ["u", "phase"]
    assert "discrete model" in md.description


@needs_cc
def test_docs_fmu_page_python_blocks_run(tmp_path, monkeypatch, capsys):
    # docs/fmu.md: the fmpy code is tested, block after block in one namespace
    import re

    page = (Path(__file__).resolve().parents[1] / "docs" / "fmu.md").read_text("utf-8")
    blocks = re.findall(r"```python\n(.*?)```", page, flags=re.S)
    assert len(blocks) == 3
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    for block in blocks:
        exec(compile(block, "docs/fmu.md", "exec"), namespace)
    out = capsys.readouterr().out
    assert "[]" in out and "(the limit is 1.5)" in out
    run = namespace["run"]
    # the loop tracks: the phase ends within 2 °CA of the last level, held 2 s (the bound of
    # tests/test_workflow.py for the same walkthrough run with the JSON controller)
    assert abs(float(np.mean(run.phase[-40:])) - float(run.reference[-1])) < 2.0


@needs_cc
@pytest.mark.parametrize("name", ["vvt", "VVT", "fmi2", "K_fmi2"])
def test_mimo_fmu_with_identifiers_near_the_wrappers_own_names(tmp_path, name):
    # a 2-in / 2-out controller with python-control's default labels (u[0], y[1]: FMI
    # names need not be C identifiers), under prefixes close to the wrapper's and the FMI
    # headers' names: it compiles, validates and runs as DiscreteController does
    rng = np.random.default_rng(5)
    mimo = control.ss(0.5 * rng.normal(size=(3, 3)) / 3, rng.normal(size=(3, 2)),
                      rng.normal(size=(2, 3)), rng.normal(size=(2, 2)), DT)
    path = tmp_path / f"{name}.fmu"
    exp = export_fmu(mimo, path)
    assert [v.name for v in exp.variables] == ["u[0]", "u[1]", "y[0]", "y[1]"]
    assert validate_fmu(str(path)) == []
    e = rng.normal(size=(200, 2))
    runner = FMURunner(path, tmp_path / "x")
    try:
        y = np.array([runner.tick({"u[0]": a, "u[1]": b}, ["y[0]", "y[1]"]) for a, b in e])
    finally:
        runner.close()
    ref = DiscreteController(mimo).run(e)
    assert np.max(np.abs(y - ref)) <= TOL * max(1.0, np.abs(ref).max())


@needs_cc
@pytest.mark.parametrize("kind", ["p-limits", "pi-limits", "lpv", "evvt-feedforward",
                                  "half-speed-feedforward"])
def test_fmu_sources_compile_warning_free(tmp_path, kind):
    # C99, -Wall -Wextra -pedantic -Werror: the wrapper and the C export of each shape
    # (a static gain with limits has no state and no anti-windup switch)
    models = {"p-limits": (pid_controller(0.08), {"dt": DT, "limits": (-1.0, 1.0)}),
              "pi-limits": (pi_controller(0.2, 5.0), {"dt": DT, "limits": (-1.0, 1.0)}),
              "lpv": (_lpv(), {}), "evvt-feedforward": (EVVTFeedforward(), {}),
              "half-speed-feedforward": (HalfSpeedFeedforward(), {})}
    model, opts = models[kind]
    exp = fmu_files(model, name="k", **opts)
    for rel, text in exp.files.items():
        if rel.startswith("sources/"):
            (tmp_path / rel.removeprefix("sources/")).write_text(text)
    subprocess.run([CC, "-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", "-fPIC",
                    "-shared", "-o", "k.so", "k.c", "k_fmi2.c"], cwd=tmp_path, check=True,
                   capture_output=True, text=True)
    names = [v.name for v in exp.variables]
    assert ("anti_windup" in names) == (kind == "pi-limits")


def _sweep_table(path: Path) -> GainScheduledController:
    """A sweep's results.parquet holding the thesis LPV OCC designs at its 3 x 2 grid (the
    columns vvtlab.sweep.lpv_schedule reads), and the schedule it gives."""
    import json

    pd = pytest.importorskip("pandas")
    pytest.importorskip("pyarrow")
    from vvtlab.sweep import lpv_schedule

    s = _lpv_occ()
    rows = []
    for r in s.rpms:
        for p in s.pressures:
            tf = control.ss2tf(s.at(r, p))
            rows.append({"rpm": r, "oil_psi": p, "controller": "OCC", "seed": 0,
                         "viscosity": 1.0, "gain": 1.0, "time_constant": 1.0, "delay": 0.0,
                         "quantization": 1.0, "sample": 0, "ybar": 20.0, "error": "",
                         "controller_tf": json.dumps({"num": np.ravel(tf.num[0][0]).tolist(),
                                                      "den": np.ravel(tf.den[0][0]).tolist(),
                                                      "dt": DT})})
    table = pd.DataFrame(rows)
    table.to_parquet(path, index=False)
    return lpv_schedule(table, controller="OCC")


@needs_cc
def test_cli_export_fmu_of_a_sweep_schedule_and_a_feedforward(tmp_path, capsys):
    from vvtlab.cli import main

    schedule = _sweep_table(tmp_path / "results.parquet")
    assert main(["export", str(tmp_path / "results.parquet"), "-o",
                 str(tmp_path / "L.fmu")]) == 0
    assert "gain-scheduled OCC (3 rpm x 2 oil pressures" in capsys.readouterr().out
    assert main(["export", str(tmp_path / "results.parquet"), "-o",
                 str(tmp_path / "L.c")]) == 0
    assert (tmp_path / "L.h").is_file() and "L_schedule" in (tmp_path / "L.c").read_text()
    assert main(["export", "--feedforward", "evvt:0.005", "-o", str(tmp_path / "FF.fmu")]) == 0
    assert "feedforward evvt:0.005" in capsys.readouterr().out
    sig = _signals()["prbs"]
    for fmu, kind, out, ref in (
            ("L.fmu", "lpv", "u",
             lambda ins: _cases()["lpv"][2](ins, copy.deepcopy(schedule))),
            ("FF.fmu", "evvt-feedforward", "u_ff", _cases()["evvt-feedforward"][2])):
        assert validate_fmu(str(tmp_path / fmu)) == []
        ins = _inputs(kind, sig)
        runner = FMURunner(tmp_path / fmu, tmp_path / f"x_{kind}")
        try:
            u = runner.run(ins, out)
        finally:
            runner.close()
        u_py = ref(ins)
        assert np.max(np.abs(u - u_py)) <= TOL * max(1.0, np.abs(u_py).max())
    # what does not fit is refused by name, nothing written
    before = sorted(os.listdir(tmp_path))
    assert main(["export", "--feedforward", "evvt", "-o", str(tmp_path / "FF.c")]) == 2
    assert "only as an FMU" in capsys.readouterr().err
    assert main(["export", str(tmp_path / "results.parquet"), "--limits", "0,1",
                 "-o", str(tmp_path / "L2.fmu")]) == 2
    assert "--limits" in capsys.readouterr().err
    (tmp_path / "bad.parquet").write_bytes(b"not a parquet file")
    assert main(["export", str(tmp_path / "bad.parquet"), "-o", str(tmp_path / "B.fmu")]) == 2
    assert "cannot be read as a sweep table" in capsys.readouterr().err
    assert main(["export", "-o", str(tmp_path / "N.fmu")]) == 2
    assert "--feedforward" in capsys.readouterr().err
    assert sorted(os.listdir(tmp_path)) == sorted([*before, "bad.parquet"])


@needs_cc
def test_fmu_state_can_be_saved_and_restored(tmp_path):
    # canGetAndSetFMUstate="true": a saved state replays the same ticks
    export_fmu(thesis_occ("3.33").controller, tmp_path / "K.fmu", dt=DT, limits=(-1.0, 1.0))
    runner = FMURunner(tmp_path / "K.fmu", tmp_path / "x")
    e = _signals()["prbs"]
    try:
        runner.run({"e": e[:100]}, "u")
        saved = runner.fmu.getFMUstate()
        t_saved = runner.t
        first = runner.run({"e": e[100:200]}, "u")
        runner.fmu.setFMUstate(saved)
        runner.t = t_saved
        again = runner.run({"e": e[100:200]}, "u")
        runner.fmu.freeFMUstate(saved)
    finally:
        runner.close()
    np.testing.assert_array_equal(first, again)
    assert np.ptp(first) > 0


@needs_cc
def test_mimo_limits_are_one_parameter_pair_per_output(tmp_path):
    # per-output limits: y[1]'s pair clamps y[1] only (export_c's MIMO law, its state
    # kept consistent with both clamped outputs)
    rng = np.random.default_rng(5)
    mimo = control.ss(0.5 * rng.normal(size=(3, 3)) / 3, rng.normal(size=(3, 2)),
                      rng.normal(size=(2, 3)), rng.normal(size=(2, 2)), DT)
    lo, hi = np.array([-0.5, -1.0]), np.array([0.5, 2.0])
    exp = export_fmu(mimo, tmp_path / "M.fmu", limits=(lo, hi))
    starts = {v.name: v.start for v in exp.variables if v.causality == "parameter"}
    assert starts == {"y[0]_min": -0.5, "y[0]_max": 0.5, "y[1]_min": -1.0, "y[1]_max": 2.0,
                      "anti_windup": True}
    e = rng.normal(size=(200, 2))
    A, B, C, D = (np.asarray(m) for m in (mimo.A, mimo.B, mimo.C, mimo.D))
    L, _ = anti_windup_gain(mimo)
    for hi1 in (2.0, 0.3):
        runner = FMURunner(tmp_path / "M.fmu", tmp_path / "x", params={"y[1]_max": hi1})
        try:
            y = np.array([runner.tick({"u[0]": a, "u[1]": b}, ["y[0]", "y[1]"]) for a, b in e])
        finally:
            runner.close()
        h = np.array([hi[0], hi1])
        x, ref = np.zeros(3), []
        for ek in e:
            v = C @ x + D @ ek
            uk = np.clip(v, lo, h)
            x = A @ x + B @ ek + L @ (uk - v)
            ref.append(uk)
        np.testing.assert_allclose(y, np.array(ref), rtol=0, atol=1e-12)
        assert y[:, 1].max() == hi1 and y[:, 0].max() == 0.5

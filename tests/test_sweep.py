"""Issue 14: calibration sweeps over the operating map and Monte Carlo robustness.

What is reduced against the full map run (``examples/sweep_thesis_map.toml``, whose
numbers ``benchmarks/sweep.py`` prints): the map tests run the same 8 operating points
× OCC and PI × 5 seeds, each point's full chain (PRBS experiment -> identification ->
OCC design -> step test), but on the bench's small-signal model at the point
(``plant = "linear"``, the nonlinear bench costs ~5× more per point) with an inverse
PRBS of order 10 instead of 13 (30.7 s instead of 122.9 s of experiment), a fixed model
order 2 (the order the demo's rule picks on this bench) and 8 s of step test instead
of 10 s. The equality with ``run_demo`` is shown on the nonlinear bench with the demo's
full settings at three operating points.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from vvtlab._thesis_data import TABLE_3_4
from vvtlab.cli._main import main
from vvtlab.design import lpv_tables
from vvtlab.sweep import (
    Axes,
    JobOptions,
    MonteCarlo,
    Point,
    SpecError,
    SweepSpec,
    load_spec,
    lpv_schedule,
    point_seed,
    robustness,
    run_point,
    run_sweep,
    spec_from_dict,
    sweep_table,
)

ROOT = Path(__file__).resolve().parents[1]
REDUCED_MAP = """\
[sweep]
name = "thesis-map-reduced"
seed = 2010

[axes]
rpm = [900, 1200, 1500, 1800]
oil_psi = [45, 60]
controller = ["OCC", "PI"]
seeds = 5

[job]
plant = "linear"
prbs_order = 10
order = 2
step_duration = 8.0
"""


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src"), env.get("PYTHONPATH", "")])
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    env.setdefault("MPLBACKEND", "Agg")
    return env


@pytest.fixture(scope="module")
def map_spec(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("spec") / "map.toml"
    path.write_text(REDUCED_MAP)
    return path


@pytest.fixture(scope="module")
def map_run(map_spec: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, pd.DataFrame]:
    out = tmp_path_factory.mktemp("map") / "out"
    assert main(["sweep", str(map_spec), "-o", str(out), "--workers", "2", "--quiet"]) == 0
    return out, pd.read_parquet(out / "results.parquet")


# --- the thesis map from the CLI ---------------------------------------------------------

def test_thesis_map_sweep_runs_from_the_cli_and_writes_table_and_heat_maps(
        map_run: tuple[Path, pd.DataFrame], capsys: pytest.CaptureFixture[str]) -> None:
    out, table = map_run
    assert len(table) == 8 * 2 * 5
    assert (table["error"] == "").all(), table["error"].unique()
    assert set(zip(table["rpm"], table["oil_psi"], strict=True)) == {
        (r, p) for p, r in TABLE_3_4}  # Table 3-4's operating points
    assert table.groupby(["rpm", "oil_psi", "controller"]).size().eq(5).all()
    for metric in ("overshoot", "rise_time", "settling_time", "effort_rms"):
        png = out / "figures" / f"map_{metric}.png"
        assert png.stat().st_size > 10_000 and png.read_bytes()[:4] == b"\x89PNG"
    assert len(list((out / "points").glob("*.json"))) == 80
    # a calibration engineer's reading of the map (Table 3-4's ordering): on every
    # operating point OCC overshoots less than the PI baseline, mean over the seeds
    mean = table.groupby(["rpm", "oil_psi", "controller"])["overshoot"].mean().unstack()
    assert (mean["OCC"] < mean["PI"]).all(), mean
    # seeds differ (the bench's noise), controllers at one plant point share theirs
    seeds = table.groupby(["rpm", "oil_psi", "seed"])["point_seed"].nunique()
    assert seeds.eq(1).all() and table["point_seed"].nunique() == 40


def test_each_point_reruns_alone_identically(map_run: tuple[Path, pd.DataFrame],
                                             map_spec: Path) -> None:
    _, table = map_run
    spec = load_spec(map_spec)
    pts = spec.points()
    for i in (0, 17, 42, 79):  # any subset: a point's seed depends only on its coordinates
        alone = sweep_table([run_point(spec.job, spec.seed, pts[i])])
        pd.testing.assert_frame_equal(alone, table.iloc[[i]].reset_index(drop=True),
                                      check_exact=True)


def test_sweep_point_equals_run_demo_at_the_same_point(tmp_path: Path) -> None:
    # the demo's full settings (PRBS n = 13, q = 60, auto order, 10 s of steps) on the bench
    from vvtlab.experiments import run_demo

    spec = SweepSpec(name="demo-points", seed=3,
                     axes=Axes(rpm=(1200.0, 1500.0, 1800.0), oil_psi=(45.0, 60.0), seeds=1),
                     job=JobOptions())
    for rpm, psi in ((1200.0, 45.0), (1800.0, 60.0), (1500.0, 60.0)):
        rows = {p.controller: run_point(spec.job, spec.seed, p) for p in spec.points()
                if (p.rpm, p.oil_psi) == (rpm, psi)}
        seed = rows["OCC"]["point_seed"]
        assert rows["PI"]["point_seed"] == seed
        if (rpm, psi) == (1500.0, 60.0):
            # with this seed the demo's order rule picks 6 here and the chain fails: the
            # sweep's row carries the error the demo raises
            assert rows["OCC"]["error"].startswith("ValueError: demo_identify: the identified "
                                                   "model has no continuous-time equivalent")
            assert "RuntimeWarning: identify: no continuous model" in rows["OCC"]["warnings"]
            with pytest.warns(RuntimeWarning, match="identify: no continuous model"), \
                    pytest.raises(ValueError, match="no continuous"):
                run_demo(tmp_path / "demo-fails", rpm=rpm, oil_psi=psi, seed=seed,
                         figures=False)
            continue
        demo = run_demo(tmp_path / f"demo{rpm:g}", rpm=rpm, oil_psi=psi, seed=seed,
                        figures=False)
        assert rows["OCC"]["order"] == demo.order
        for name, key in (("OCC (vvtlab)", "OCC"), ("PI (3.28)", "PI")):
            rep, row = demo.metrics[name], rows[key]
            assert row["error"] == ""
            for d, sm in (("advance", rep.advance), ("retard", rep.retard)):
                for attr in ("overshoot", "rise_time", "settling_time"):
                    v = getattr(sm, attr)
                    got = row[f"{d}_{attr}"]
                    assert (np.isnan(got) if v is None else got == v), (rpm, psi, key, attr)
            assert row["overshoot"] == max(s.overshoot for s in rep.steps)
            assert row["effort_rms"] == float(np.mean([s.effort_rms for s in rep.steps]))


def test_sweep_pi_point_equals_the_simulate_and_metrics_commands(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # the same PI (3.28) point through the existing commands: vvtlab simulate (the
    # point's step-test seed is its seed + 1, as the demo's) -> vvtlab metrics --json
    from vvtlab.design import thesis_baseline
    from vvtlab.io import save_model

    spec = SweepSpec(name="cli-point", seed=3, axes=Axes(rpm=(1800.0,), oil_psi=(60.0,),
                                                         controller=("PI",)))
    (point,) = spec.points()
    row = run_point(spec.job, spec.seed, point)
    save_model(tmp_path / "pi.json", thesis_baseline("3.28"))
    assert main(["simulate", "--plant", "hydraulic-bench", "--rpm", "1800", "--oil-psi", "60",
                 "--controller", str(tmp_path / "pi.json"), "--reference", "square:-20,0,4",
                 "--bias", "null:-20", "--initial-phase", "-20", "--duration", "10",
                 "--seed", str(row["point_seed"] + 1), "-o", str(tmp_path / "run.npz")]) == 0
    capsys.readouterr()
    assert main(["metrics", str(tmp_path / "run.npz"), "--json"]) == 0
    steps = json.loads(capsys.readouterr().out)["steps"]
    assert len(steps) == 4
    assert row["overshoot"] == max(s["overshoot"] for s in steps)
    assert row["rise_time"] == float(np.mean([s["rise_time"] for s in steps]))
    assert row["settling_time"] == float(np.mean([s["settling_time"] for s in steps]))
    assert row["effort_rms"] == float(np.mean([s["effort_rms"] for s in steps]))
    adv = [s["overshoot"] for s in steps if s["direction"] == "advance"]
    assert row["advance_overshoot"] == pytest.approx(float(np.mean(adv)), rel=1e-15)


# --- executors, streaming, resume --------------------------------------------------------

def test_dask_local_cluster_gives_the_identical_table(
        map_run: tuple[Path, pd.DataFrame], map_spec: Path, tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    out_local, table = map_run
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        code = main(["sweep", str(map_spec), "-o", str(tmp_path / "dask"), "--executor",
                     "dask", "--scheduler", cluster.scheduler_address, "--quiet",
                     "--no-figures"])
    assert code == 0
    got = pd.read_parquet(tmp_path / "dask" / "results.parquet")
    pd.testing.assert_frame_equal(got, table, check_exact=True)
    assert (tmp_path / "dask" / "results.parquet").read_bytes() == \
        (out_local / "results.parquet").read_bytes()


def test_killed_sweep_resumes_with_only_the_missing_points(
        map_run: tuple[Path, pd.DataFrame], map_spec: Path, tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    _, table = map_run
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "vvtlab", "sweep", str(map_spec), "-o",
                             str(out), "--workers", "1", "--quiet", "--no-figures"],
                            env=_env(), start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    points = out / "points"

    def results() -> list[Path]:  # point files, not the atomic writer's temporaries
        return [f for f in points.glob("*.json") if not f.name.startswith(".")]

    # the loop returns as soon as 10 point files exist (the sweep's own progress); the
    # deadline only bounds a sweep that never gets there: 600 s, generous for a loaded
    # 2-core machine (issue 20), where a point can take several times its idle time
    deadline = time.monotonic() + 600
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if points.is_dir() and len(results()) >= 10:
                break
            time.sleep(0.02)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the sweep and its worker, at once
        proc.wait()
    assert proc.returncode == -signal.SIGKILL, proc.stderr.read() if proc.stderr else ""
    before = {f.name: (f.stat().st_mtime_ns, f.read_bytes()) for f in results()}
    assert 10 <= len(before) < 80
    assert not (out / "results.parquet").exists()
    for _, data in before.values():  # a point file is whole or absent (atomic writes)
        assert len(json.loads(data)) == len(table.columns)
    capsys.readouterr()
    assert main(["sweep", str(map_spec), "-o", str(out), "--resume", "--quiet",
                 "--no-figures", "--workers", "2"]) == 0
    said = capsys.readouterr().out
    assert f"({80 - len(before)} computed, {len(before)} reused, 0 failed)" in said
    assert len(results()) == 80
    assert not list(points.glob(".*"))  # a temporary the kill left behind is cleaned up
    for f in results():
        if f.name in before:  # finished points were not computed or written again
            assert (f.stat().st_mtime_ns, f.read_bytes()) == before[f.name]
    pd.testing.assert_frame_equal(pd.read_parquet(out / "results.parquet"), table,
                                  check_exact=True)


def test_rerun_without_resume_or_with_another_spec_is_refused(
        map_run: tuple[Path, pd.DataFrame], map_spec: Path, tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    out, _ = map_run
    assert main(["sweep", str(map_spec), "-o", str(out), "--quiet"]) == 2
    assert "already holds a sweep; pass resume=True (--resume)" in capsys.readouterr().err
    other = tmp_path / "other.toml"
    other.write_text(REDUCED_MAP.replace("seeds = 5", "seeds = 4"))
    assert main(["sweep", str(other), "-o", str(out), "--resume", "--quiet"]) == 2
    assert "holds a different sweep" in capsys.readouterr().err
    # a complete sweep resumed computes nothing and rewrites the same table
    assert main(["sweep", str(map_spec), "-o", str(out), "--resume", "--quiet",
                 "--no-figures"]) == 0
    assert "(0 computed, 80 reused, 0 failed)" in capsys.readouterr().out


# --- Monte Carlo robustness, failures ----------------------------------------------------

def test_monte_carlo_robustness_occ_3_33_against_pi_3_28(tmp_path: Path) -> None:
    spec = load_spec(ROOT / "examples" / "sweep_robustness.toml")
    assert spec.monte_carlo is not None and spec.monte_carlo.samples == 200
    res = run_sweep(spec, tmp_path / "mc", workers=2, progress=False)
    t = res.table
    assert len(t) == 400 and res.failed == 0
    occ, pi = t[t.controller == "OCC"], t[t.controller == "PI"]
    # the same 200 plants for both controllers (paired), drawn inside the declared ranges
    for col in ("gain", "time_constant", "delay", "point_seed"):
        np.testing.assert_array_equal(occ[col].to_numpy(), pi[col].to_numpy())
    assert occ["gain"].between(-0.2, 0.2).all() and occ["gain"].std() > 0.05
    assert occ["time_constant"].between(-0.3, 0.3).all()
    assert occ["delay"].between(0.0, 0.01).all() and occ["sample"].nunique() == 200
    rob = robustness(t, bound=5.0)
    for r in rob.values():
        assert r.plants == 200 and 0.0 <= r.inside_share <= r.stable_share <= 1.0
        assert r.overshoot.shape == (200,)
    # the thesis's comparison (Fig. 3-23, Table 3-4: OCC overshoots less than PI) holds
    # over the perturbed plants, not just at the nominal one
    assert rob["OCC"].percentiles[50] < rob["PI"].percentiles[50]
    assert rob["OCC"].inside_share > rob["PI"].inside_share
    assert (tmp_path / "mc" / "figures" / "robustness.png").stat().st_size > 10_000
    # stability is a property of the loop's poles: a far larger added delay destabilizes
    # the printed OCC loop, and the sweep says so
    bad = run_point(spec.job, spec.seed, Point(900.0, 45.0, 1.0, "OCC", 0, 200.0, 0.0,
                                                 0.0, 0.2, 1.0))
    assert not bad["stable"] and bad["max_pole"] > 1.0


def test_a_failed_design_is_a_row_with_its_error_and_the_sweep_completes(
        tmp_path: Path) -> None:
    spec = SweepSpec(name="fail", seed=1,
                     axes=Axes(rpm=(1500.0,), oil_psi=(45.0, 60.0), ybar=(200.0, 1e-4)),
                     job=JobOptions(plant="linear", prbs_order=10, order=2,
                                    step_duration=4.0))
    res = run_sweep(spec, tmp_path / "fail", workers=2, progress=False)
    t = res.table
    assert len(t) == 6 and res.failed == 2
    failed = t[t.error != ""]
    assert (failed.ybar == 1e-4).all() and (failed.controller == "OCC").all()
    assert failed.error.str.startswith("OCCInfeasibleError: ").all()
    assert failed.overshoot.isna().all() and (~failed.stable).all()
    ok = t[t.error == ""]
    assert ok.overshoot.notna().all() and ok.stable.all()
    assert len(res.figures) == 4  # the maps are drawn, the failed cells blank


def test_viscosity_and_perturbation_axes_change_the_plant_as_declared() -> None:
    job = JobOptions(plant="linear", design="thesis", step_duration=4.0)

    def pt(**kw: float) -> Point:
        base = dict(rpm=1500.0, oil_psi=60.0, viscosity=1.0, controller="PI", seed=0,
                    ybar=200.0, gain=0.0, time_constant=0.0, delay=0.0, quantization=0.0)
        return Point(**{**base, **kw})  # type: ignore[arg-type]

    from vvtlab.identification import dc_gain
    from vvtlab.sweep import point_plant

    def dc(p: Point) -> float:
        return float(np.real(dc_gain(point_plant(job, p)[1])).ravel()[0])

    base = dc(pt())
    assert dc(pt(gain=0.2)) == pytest.approx(1.2 * base, rel=1e-9)
    assert dc(pt(time_constant=0.3)) == pytest.approx(base, rel=1e-9)
    assert dc(pt(viscosity=2.0)) == pytest.approx(base, rel=1e-9)
    slow = run_point(job, 0, pt(time_constant=0.3))["rise_time"]
    cold = run_point(job, 0, pt(viscosity=2.0))["rise_time"]
    nominal = run_point(job, 0, pt())["rise_time"]
    assert slow > nominal and cold > nominal


# --- LPV from the sweep --------------------------------------------------------------

def test_lpv_schedule_from_the_sweep_reproduces_each_grid_design(
        map_run: tuple[Path, pd.DataFrame]) -> None:
    import control

    _, table = map_run
    sched = lpv_schedule(table, controller="OCC", seed=0)
    assert sched.rpms == (900.0, 1200.0, 1500.0, 1800.0) and sched.pressures == (45.0, 60.0)
    num, den = lpv_tables(sched)
    for row in table[(table.controller == "OCC") & (table.seed == 0)].itertuples():
        tf = json.loads(row.controller_tf)
        assert tf["dt"] == sched.dt == 0.005
        i, j = sched.rpms.index(row.rpm), sched.pressures.index(row.oil_psi)
        # the table row is the design at that point (transfer-function coefficients)
        np.testing.assert_allclose(den[i, j], np.array(tf["den"]) / tf["den"][0],
                                   rtol=0, atol=1e-9)
        np.testing.assert_allclose(num[i, j], np.pad(tf["num"], (den.shape[2]
                                                                 - len(tf["num"]), 0))
                                   / tf["den"][0], rtol=0, atol=1e-9)
        # and the schedule's controller there has the same poles
        np.testing.assert_allclose(np.sort_complex(control.poles(sched.at(row.rpm,
                                                                          row.oil_psi))),
                                   np.sort_complex(np.roots(tf["den"])), atol=1e-6)
    with pytest.raises(ValueError, match="no rows of 'LQG'"):
        lpv_schedule(table, controller="LQG")


# --- the spec ----------------------------------------------------------------------------

@pytest.mark.parametrize(("toml", "message"), [
    ("[axes]\nrpm = []\n", r"\[axes\].rpm must be a non-empty list of numbers"),
    ("[axes]\nrpm = ['fast']\n", r"\[axes\].rpm must be a non-empty list of numbers"),
    ("[axes]\ncontroller = ['LQR']\n", r"\[axes\].controller must be .*'OCC', 'PI'"),
    ("[axes]\nspeed = [900]\n", r"\[axes\].speed is not a known key"),
    ("[job]\nplant = 'dyno'\n", r"\[job\].plant must be one of"),
    ("[job]\nprbs_order = 1.5\n", r"\[job\].prbs_order must be an integer"),
    ("[axes]\noil_psi = [30]\n", r"\[axes\].oil_psi must be within 45..60 psi"),
    ("[monte_carlo]\ngain = [-0.2, 0.2]\n", r"\[monte_carlo\].samples is required"),
    ("[monte_carlo]\nsamples = 10\ngain = [0.2, -0.2]\n[job]\nplant = 'linear'\n",
     r"\[monte_carlo\].gain must be a range"),
    ("[monte_carlo]\nsamples = 10\n", r"perturb a linear plant"),
    ("[sweeps]\nname = 'x'\n", r"\[sweeps\] is not a known section"),
    ("[sweep]\nseed = -1\n", r"\[sweep\].seed must be an integer >= 0"),
    ("axes = 3\n", r"\[axes\] must be a table"),
])
def test_bad_specs_fail_with_one_line_naming_the_key(tmp_path: Path, toml: str, message: str,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(toml)
    with pytest.raises(SpecError, match=message):
        load_spec(path)
    assert main(["sweep", str(path), "-o", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("vvtlab sweep: error: [") and err.count("\n") == 1
    assert not (tmp_path / "out").exists()  # nothing half-written


def test_cli_and_api_choices_are_checked(tmp_path: Path, map_spec: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    spec = load_spec(map_spec)
    with pytest.raises(ValueError, match=r"executor must be one of \['local', 'dask'\]"):
        run_sweep(spec, tmp_path / "x", executor="spark")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="scheduler: executor='dask' needs"):
        run_sweep(spec, tmp_path / "x", executor="dask")
    assert main(["sweep", str(map_spec), "-o", str(tmp_path / "y"), "--executor",
                 "dask"]) == 2
    assert "--scheduler: --executor dask needs a scheduler address" in capsys.readouterr().err
    (tmp_path / "broken.toml").write_text("[axes\n")
    assert main(["sweep", str(tmp_path / "broken.toml"), "-o", str(tmp_path / "z")]) == 2
    assert "not valid TOML" in capsys.readouterr().err


def test_specs_are_frozen_values_and_the_example_map_is_the_thesis_map() -> None:
    spec = load_spec(ROOT / "examples" / "sweep_thesis_map.toml")
    assert len(spec.points()) == 80
    with pytest.raises(AttributeError):
        spec.seed = 1  # type: ignore[misc]
    assert spec == spec_from_dict({"sweep": {"name": "thesis-map", "seed": 2010},
                                   "axes": {"rpm": [900, 1200, 1500, 1800],
                                            "oil_psi": [45, 60], "seeds": 5},
                                   "job": {"prbs_order": 13}})
    p = spec.points()[0]
    assert point_seed(spec.seed, p) != point_seed(spec.seed + 1, p)
    assert MonteCarlo(samples=3, gain=(-0.2, 0.2)).draw(5, 2) == \
        MonteCarlo(samples=300, gain=(-0.2, 0.2)).draw(5, 2)


def test_readme_shows_the_example_spec_file() -> None:
    import re
    import tomllib

    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text[text.index("## Calibration sweeps"):]
    section = section[:section.index("\n## ", 5)]
    (block,) = re.findall(r"```toml\n(.*?)```", section, flags=re.S)
    assert spec_from_dict(tomllib.loads(block)) == load_spec(
        ROOT / "examples" / "sweep_thesis_map.toml")
    assert block == (ROOT / "examples" / "sweep_thesis_map.toml").read_text(encoding="utf-8")


def test_sweep_figures_refuse_arrays_of_the_wrong_shape() -> None:
    from vvtlab.plotting import plot_operating_map, plot_robustness

    with pytest.raises(ValueError, match=r"maps\['OCC'\] must have shape \(1, 2\)"):
        plot_operating_map({"OCC": np.zeros((2, 1))}, rpms=[900, 1500], pressures=[45])
    with pytest.raises(ValueError, match="overshoot must hold at least one"):
        plot_robustness({}, stable_share={}, inside_share={}, bound=5.0)

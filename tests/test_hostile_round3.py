"""Issue 24: hostile input round 3 (bounded sweeps, a resume that checks what it reuses,
numbers range-checked before float conversion, wide CSVs, permission bits kept, absurd
scales named).  One section per numbered point of the issue (point 7, the workbench's
concurrency, is tested in test_app; the float export of out-of-range coefficients in
test_export)."""

from __future__ import annotations

import json
import os
import shutil
import stat
import tracemalloc
import warnings
from pathlib import Path
from typing import Any

import control
import numpy as np
import pytest

from vvtlab.cli import main
from vvtlab.identification import PrbsOptions
from vvtlab.io import (
    ModelFileError,
    Record,
    RecordReadError,
    atomic_write_text,
    load_model,
    model_to_dict,
    read_record,
    save_model,
    write_record,
)
from vvtlab.sweep import (
    MAX_POINTS,
    SpecError,
    SweepTooLargeError,
    load_spec,
    run_sweep,
    scan_points,
    spec_from_dict,
)

# A sweep of cheap points: the printed PI (3.28) on the printed plant (3.27), one step of
# the 4 s square wave (4 s of simulation, ~0.1 s per point).
QUICK = {"sweep": {"name": "quick", "seed": 7},
         "axes": {"rpm": [1500], "oil_psi": [60], "controller": ["PI"], "seeds": 4},
         "job": {"plant": "eq3.27", "design": "thesis", "step_duration": 4.0}}


#: The printed design plant (3.27) as a state-space model (thesis eq. 3.27).
G327 = control.ss([[-7.62, -20.68], [1, 0]], [[1], [0]], [[-0.063, 647.39]], [[0]])


def _toml(d: dict[str, Any]) -> str:
    out = []
    for section, table in d.items():
        out.append(f"[{section}]")
        out += [f"{k} = {json.dumps(v)}" for k, v in table.items()]
    return "\n".join(out) + "\n"


# --- 1. the number of points is bounded, checked before any list is built -------------

def test_a_sweep_over_the_point_limit_is_refused_from_the_axis_lengths() -> None:
    huge = {"axes": {"rpm": list(range(1000, 2000)), "oil_psi": [45, 50, 55, 60],
                     "viscosity": [1 + i / 100 for i in range(100)], "seeds": 100000}}
    tracemalloc.start()
    try:
        with pytest.raises(SweepTooLargeError) as exc:
            spec_from_dict(huge)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    # 1000 x 4 x 100 x 100000 seeds x (OCC + PI) points; a list of them would be
    # terabytes, building even a million Points ~0.3 GB: the check is arithmetic
    assert exc.value.count == 1000 * 4 * 100 * 100000 * 2 and exc.value.limit == MAX_POINTS
    assert peak < 50 * 2**20
    msg = str(exc.value)
    assert "80000000000 points" in msg and f"limit of {MAX_POINTS}" in msg
    assert "1000 rpm x 4 oil_psi x 100 viscosity" in msg and "\n" not in msg
    with pytest.raises(SweepTooLargeError, match=r"1000000 \[monte_carlo\]\.samples"):
        spec_from_dict({"monte_carlo": {"samples": 1000000}, "job": {"plant": "linear"}})


@pytest.mark.parametrize("d", [
    {"axes": {"rpm": [900, 1200], "oil_psi": [45, 60], "ybar": [100, 200, 300]}},
    {"axes": {"controller": ["OCC"], "ybar": [50, 200], "quantization": [0, 1], "seeds": 3}},
    {"axes": {"controller": ["PI"], "ybar": [50, 200]}, "monte_carlo": {"samples": 7},
     "job": {"plant": "linear"}},
    {"axes": {"gain": [-0.1, 0.0, 0.1], "delay": [0.0, 0.01]}, "job": {"plant": "eq3.27"}},
])
def test_the_point_count_is_the_number_of_points(d: dict[str, Any]) -> None:
    spec = spec_from_dict(d)
    assert spec.n_points == len(spec.points())


def test_a_sweep_at_the_limit_is_accepted() -> None:
    spec = spec_from_dict({"axes": {"rpm": [1000.0 + i for i in range(500)],
                                    "seeds": MAX_POINTS // 1000}})
    assert spec.n_points == MAX_POINTS


def test_the_run_time_estimate_is_printed_after_the_first_point(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    seen: list[str] = []

    def on_row(_row: dict[str, Any]) -> None:  # what stderr held when each row arrived
        seen.append(capsys.readouterr().err)

    res = run_sweep(spec_from_dict(QUICK), tmp_path / "s", workers=1, figures=False,
                    on_row=on_row, progress=True)  # status lines go with the bar
    err = "".join(seen) + capsys.readouterr().err
    assert "4 points, 4 to compute (0 reused) on 1 worker(s)" in seen[0]
    # one worker: the estimate follows the first point, before the other three
    assert "estimated run time" in "".join(seen[:2])
    assert err.count("estimated run time") == 1
    assert res.estimated_seconds is not None and res.estimated_seconds > 0


# --- 2./3. a resume checks each point file it reuses ----------------------------------

def test_resume_recomputes_and_names_every_corrupt_or_mismatched_point_file(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = spec_from_dict(QUICK)
    out = tmp_path / "s"
    first = run_sweep(spec, out, workers=1, figures=False, progress=False)
    assert first.failed == 0
    files = [out / "points" / f"{p.key}.json" for p in spec.points()]
    truncated, typed, copied, victim = files
    truncated.write_bytes(truncated.read_bytes()[:40])
    typed.write_text(typed.read_text().replace('"stable": true', '"stable": "yes"'))
    shutil.copyfile(copied, victim)  # point C's file over point D's
    res = run_sweep(spec, out, workers=1, figures=False, progress=False, resume=True)
    why = {p.name: w for p, w in res.recomputed}
    assert set(why) == {truncated.name, typed.name, victim.name}
    assert why[truncated.name].startswith("is not valid JSON")
    assert why[typed.name] == "column 'stable' must be true or false, got 'yes'"
    assert f"holds the point of key {spec.points()[2].key}" in why[victim.name]
    assert (res.computed, res.reused) == (3, 1)
    # the table is the first run's, point for point (no point twice, none missing)
    assert res.table.equals(first.table)
    assert scan_points(out, spec).rejected == ()
    # the CLI names each file too
    victim.write_text("[]")
    spec_file = tmp_path / "quick.toml"
    spec_file.write_text(_toml(QUICK))
    capsys.readouterr()
    assert main(["sweep", str(spec_file), "-o", str(out), "--resume", "--quiet",
                 "--no-figures", "--workers", "1"]) == 0
    printed = capsys.readouterr().out
    assert f"recomputed {victim}: holds a JSON list, not a point's row" in printed


@pytest.mark.parametrize(("edit", "reason"), [
    (lambda row: {**row, "order": 1.5}, "column 'order' must be an integer, got 1.5"),
    (lambda row: {k: v for k, v in row.items() if k != "stable"}, "missing ['stable']"),
    (lambda row: {**row, "point_seed": row["point_seed"] + 1}, "is not this sweep's seed"),
    (lambda row: {**row, "rpm": 1501.0}, "not the point its name is the key of"),
])
def test_each_check_of_a_point_file(tmp_path: Path, edit: Any, reason: str) -> None:
    spec = spec_from_dict({**QUICK, "axes": {**QUICK["axes"], "seeds": 1}})
    out = tmp_path / "s"
    run_sweep(spec, out, workers=1, figures=False, progress=False)
    f = out / "points" / f"{spec.points()[0].key}.json"
    f.write_text(json.dumps(edit(json.loads(f.read_text()))))
    (path, why), = scan_points(out, spec).rejected
    assert path == f and reason in why


# --- 4. failed points exit non-zero; the CLI's one-line form for -o FILE and the seed --

def test_a_sweep_with_failed_points_exits_3_and_says_how_many(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = {**QUICK, "job": {**QUICK["job"], "step_duration": 1.0}}  # no transition in 1 s
    spec_file = tmp_path / "bad.toml"
    spec_file.write_text(_toml(bad))
    assert main(["sweep", str(spec_file), "-o", str(tmp_path / "s"), "--quiet",
                 "--no-figures", "--workers", "1"]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("vvtlab sweep: error: 4 of 4 points failed")
    assert "step_metrics: r has no transitions" in err[-1]


def test_sweep_output_onto_a_file_and_a_huge_seed_give_the_real_reason(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec_file = tmp_path / "q.toml"
    spec_file.write_text(_toml(QUICK))
    target = tmp_path / "afile"
    target.write_text("keep")
    assert main(["sweep", str(spec_file), "-o", str(target), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Errno" not in err
    assert f"out_dir: {target} is an existing file, expected a folder" in err
    assert target.read_text() == "keep"
    spec_file.write_text(_toml({**QUICK, "sweep": {"seed": 2**80}}))
    assert main(["sweep", str(spec_file), "-o", str(tmp_path / "s"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "[sweep].seed must be an integer >= 0 and at most 2**63 - 1" in err
    assert str(2**80) in err


# --- 5. numbers range-checked before float conversion (no OverflowError) ---------------

def _model_file(tmp_path: Path, **change: Any) -> Path:
    d = model_to_dict(control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]], 0.005))
    d.update(change)
    p = tmp_path / "m.json"
    p.write_text(json.dumps(d))  # json writes Python integers exactly, 400 digits too
    return p


def test_a_400_digit_integer_in_a_model_file_is_a_named_error(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    p = _model_file(tmp_path, dt=10**400)
    with pytest.raises(ModelFileError, match="integer of 401 digits"):
        load_model(p)
    with pytest.raises(ModelFileError, match="matrix A holds an integer beyond float's"):
        load_model(_model_file(tmp_path, A=[[10**400]]))
    # every command: a one-line named error, exit 2 (was "internal error ... a bug", exit 1)
    assert main(["export", str(_model_file(tmp_path, dt=10**400)), "--lang", "json",
                 "-o", str(tmp_path / "k.json")]) == 2
    assert main(["simulate", "--plant", "hil", "--controller", str(p), "--duration", "1",
                 "--reference", "const:1", "-o", str(tmp_path / "r.csv")]) == 2
    err = capsys.readouterr().err
    assert "internal error" not in err and err.count("integer of 401 digits") == 2


@pytest.mark.parametrize("check", [
    lambda: __import__("vvtlab._validate", fromlist=["x"]).check_number(10**400, "x"),
    lambda: __import__("vvtlab._validate", fromlist=["x"]).check_real(-10**400, "x"),
    lambda: __import__("vvtlab._validate", fromlist=["x"]).real_array([1, 10**400], "x"),
    lambda: Record(dt=10**400, fast={"r": np.zeros(3)}),
    lambda: Record(dt=0.005, fast={"r": [0, 10**400]}),
    lambda: spec_from_dict({"axes": {"rpm": [10**400]}}),
    lambda: spec_from_dict({"job": {"dt": 10**400}}),
    lambda: spec_from_dict({"monte_carlo": {"samples": 3, "gain": [0, 10**400]},
                            "job": {"plant": "linear"}}),
    lambda: spec_from_dict({"monte_carlo": {"samples": 3, "overshoot_bound": 10**400},
                            "job": {"plant": "linear"}}),
    lambda: __import__("vvtlab").inverse_prbs(6, offset=10**400),
    lambda: __import__("vvtlab").prbs(6, offset=-10**400),
    lambda: __import__("vvtlab.signals", fromlist=["x"]).square_wave(np.arange(3.0), 0,
                                                                      10**400, 1.0),
    lambda: __import__("vvtlab.design", fromlist=["x"]).occ(G327, ybar=10**400, W=1,
                                                             V=0.01, R=1),
    lambda: __import__("vvtlab.io", fromlist=["x"]).ReadLimits(memory_bytes=10**400),
])
def test_integers_beyond_float_range_are_value_errors(check: Any) -> None:
    with pytest.raises(ValueError, match=r"finite|beyond float|must be"):
        check()


def test_a_file_header_and_a_spec_file_with_huge_integers(tmp_path: Path,
                                                          monkeypatch: pytest.MonkeyPatch
                                                          ) -> None:
    p = tmp_path / "r.npz"
    head = {"format": "vvtlab-record", "version": 1, "dt": 0.005, "t0": 10**400,
            "fast": ["r"], "events": [], "units": {}, "metadata": {}}
    np.savez(p, t=np.arange(3) * 0.005, r=np.zeros(3), vvtlab_meta=np.array(json.dumps(head)))
    with pytest.raises(RecordReadError, match="'t0' must be a number"):
        read_record(p)
    spec = tmp_path / "s.toml"
    spec.write_text(f"[axes]\nrpm = [{10**400}]\n")
    with pytest.raises(SpecError, match=r"\[axes\].rpm must be a list of finite numbers"):
        load_spec(spec)
    spec.write_text("[axes]\nrpm = [" + "1" * 5000 + "]\n")  # beyond int()'s 4300 digits
    with pytest.raises(SpecError, match="not valid TOML"):
        load_spec(spec)
    from vvtlab.io._limits import limits_from_environment

    monkeypatch.setenv("VVTLAB_READ_MEMORY_MB", "1e400")
    with pytest.raises(ValueError, match="VVTLAB_READ_MEMORY_MB must be a finite number"):
        limits_from_environment()


# --- 6. wide CSVs: a linear duplicate check, a channel limit checked before parsing ------

class _Name(str):
    """A column name that counts its comparisons (a quadratic check makes ~n**2)."""

    compared = 0

    def __eq__(self, other: object) -> bool:
        _Name.compared += 1
        return str.__eq__(self, other)

    __hash__ = str.__hash__


def test_the_duplicate_name_check_is_linear() -> None:
    from vvtlab.io._csv import _check_names

    n = 3000  # the old check: 9e6 comparisons (seconds), this one about 3000
    names = [_Name("y") for _ in range(n)]  # distinct objects: no identity shortcut
    _Name.compared = 0
    with pytest.raises(RecordReadError, match=r"duplicate column name\(s\) \['y'\]"):
        _check_names(Path("wide.csv"), names)
    # a Counter compares each name with the one already in its bucket (about n); the old
    # names.count(h) per name compared n**2 times
    assert _Name.compared < 10 * n


def test_a_csv_wider_than_a_record_is_refused_before_its_body_is_parsed(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import pandas as pd

    from vvtlab.io import MAX_RECORD_CHANNELS

    p = tmp_path / "wide.csv"
    cols = MAX_RECORD_CHANNELS + 6
    p.write_text("t," + ",".join(f"c{i}" for i in range(cols - 1)) + "\n"
                 + "\n".join(",".join(["0.0"] * cols) for _ in range(5)) + "\n")

    def no_parse(*_a: object, **_k: object) -> None:
        raise AssertionError("the body was parsed")

    monkeypatch.setattr(pd, "read_csv", no_parse)
    with pytest.raises(RecordReadError, match=f"{cols} channels, more than a record holds "
                                              f"\\(at most {MAX_RECORD_CHANNELS}"):
        read_record(p)
    with pytest.raises(ValueError, match="more than a record holds"):
        Record(dt=0.005, fast={f"c{i}": np.zeros(2) for i in range(cols)})


def test_a_wide_csv_within_the_limit_reads(tmp_path: Path) -> None:
    p = tmp_path / "wide.csv"
    cols = 3000
    p.write_text("t," + ",".join(f"c{i}" for i in range(cols)) + "\n"
                 + "\n".join(f"{k * 0.005}," + ",".join([str(k)] * cols) for k in range(5))
                 + "\n")
    rec = read_record(p)
    assert len(rec.fast) == cols and rec["c2999"].tolist() == [0, 1, 2, 3, 4]


# --- 8. a replaced file keeps its permission bits ---------------------------------------

def _private(path: Path) -> Path:
    path.write_text("old")
    path.chmod(0o600)
    return path


def test_the_atomic_writer_keeps_the_replaced_files_mode(tmp_path: Path) -> None:
    for mode in (0o600, 0o640, 0o444):
        p = tmp_path / f"f{mode:o}.txt"
        p.write_text("old")
        p.chmod(mode)
        atomic_write_text(p, "new")
        assert stat.S_IMODE(p.stat().st_mode) == mode and p.read_text() == "new"
    fresh = tmp_path / "new.txt"
    old = os.umask(0o022)
    try:
        atomic_write_text(fresh, "x")
    finally:
        os.umask(old)
    assert stat.S_IMODE(fresh.stat().st_mode) == 0o644


def test_every_writing_command_keeps_a_private_targets_mode(tmp_path: Path) -> None:
    plant = tmp_path / "g.json"
    save_model(plant, control.ss([[-7.62, -20.68], [1, 0]], [[1], [0]], [[-0.063, 647.39]],
                                 [[0]]))
    k = _private(tmp_path / "k.json")
    assert main(["design", "pi", "--kp", "1", "--ki", "2", "-o", str(k)]) == 0
    occ = _private(tmp_path / "occ.json")
    assert main(["design", "occ", str(plant), "--ybar", "200", "-o", str(occ)]) == 0
    c = _private(tmp_path / "k.c")
    assert main(["export", str(k), "--dt", "0.005", "-o", str(c)]) == 0
    prbs = _private(tmp_path / "prbs.csv")
    assert main(["prbs", "--order", "6", "--amplitude", "1", "--periods", "4",
                 "-o", str(prbs)]) == 0
    run = _private(tmp_path / "run.csv")
    assert main(["simulate", "--plant", "hil", "--gain", "0.5", "--duration", "1",
                 "--reference", "square:-20,0,0.5", "-o", str(run)]) == 0
    from vvtlab.signals import inverse_prbs

    r = inverse_prbs(6, amplitude=1.0, periods=4)
    data = tmp_path / "d.csv"
    write_record(data, Record(dt=0.005, fast={"r": r, "y": np.convolve(r, [0, .5, .25])[
        : r.size]}))
    model = _private(tmp_path / "ident.json")
    assert main(["identify", str(data), "--input", "r", "--output", "y", "--dt", "0.005",
                 "--markov", "6", "--order", "2", "-o", str(model)]) == 0
    for p in (k, occ, c, prbs, run, model):
        assert stat.S_IMODE(p.stat().st_mode) == 0o600, p
        assert p.read_text() != "old", p


# --- 9. absurd scales get named errors; OCC names an inactive bound or no authority -----

def test_identify_refuses_an_absurd_scale() -> None:
    from vvtlab import identify
    from vvtlab.signals import inverse_prbs

    g = control.c2d(control.ss(control.tf([1], [0.3, 1])), 0.005)
    r = inverse_prbs(8, periods=2)
    y = control.forced_response(g, U=r).outputs
    with pytest.raises(ValueError, match=r"y is out of range: \|values\| up to \d\.\d+e\+299"):
        identify(r, 1e300 * y, dt=0.005, q=10, order=1, options=PrbsOptions(prbs_order=8))


def test_simulate_refuses_absurd_gains_and_names_a_diverging_loop() -> None:
    from vvtlab import simulate

    G = control.tf([1], [0.1, 1])
    with pytest.raises(ValueError, match=r"simulate: controller gain must be a number in "
                                         r"\[-1e\+150, 1e\+150\], got 1e\+300"):
        simulate(G, 1e300, "square:-20,0,4", duration=1, dt=0.005, rpm=1500)
    with pytest.raises(ValueError, match=r"LinearPlant: matrix [BC] is out of range"):
        simulate(control.tf([5e301], [0.1, 1]), 0.1, "square:-20,0,4", duration=1,
                 dt=0.005, rpm=1500)
    # within range but an unstable loop: it overflows, and says so
    with pytest.raises(ValueError, match="simulate: the loop diverged: the cam phase left "
                                         "float's range"):
        simulate(G, 1e100, "square:-20,0,4", duration=1, dt=0.005, rpm=1500)


def test_occ_names_a_plant_without_control_authority() -> None:
    from vvtlab.design import OCCNoAuthorityError, occ

    tiny = control.ss(G327.A, G327.B * 1e-300, G327.C, G327.D)
    for integrator, R in (("none", 1.0), ("multi-input", np.diag([1.0, 20.0]))):
        with pytest.raises(OCCNoAuthorityError, match="no control authority") as exc:
            occ(tiny, ybar=200, W=1, V=0.01, R=R, integrator=integrator)
        assert exc.value.gain_scale == pytest.approx(647.39e-300)


def test_occ_warns_when_no_bound_binds() -> None:
    from vvtlab.design import OCCInactiveBoundWarning, occ

    with pytest.warns(OCCInactiveBoundWarning, match="no bound binds"):
        d = occ(G327, ybar=1e300, W=1, V=0.01, R=1)
    assert d.bounds_inactive and not d.active.any()
    with warnings.catch_warnings():
        warnings.simplefilter("error", OCCInactiveBoundWarning)
        d = occ(G327, ybar=200, W=1, V=0.01, R=1)  # thesis (3.31)-like: the bound binds
    assert not d.bounds_inactive and d.Y[0, 0] == pytest.approx(200, rel=1e-6)


def test_record_refuses_complex_channels_like_the_readers() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no ComplexWarning: refused, not cast
        with pytest.raises(ValueError, match="fast channel 'r' must be real, got complex"):
            Record(dt=0.005, fast={"r": np.array([1 + 2j, 3])})
        with pytest.raises(ValueError, match="must be real, got complex"):
            Record(dt=0.005, fast={"u": np.zeros(2)},
                   events={"phase": (np.array([0.0, 1.0]), np.array([1j, 0]))})


@pytest.mark.parametrize(("t0", "dt", "n", "reason"), [
    (1e308, 0.005, 5, "not increasing in float64"),
    (1.7e9, 1e-7, 5, "not increasing in float64"),  # epoch seconds at 10 MHz: 2.4e-7 apart
    (1.7e308, 1e307, 10, "leaves float's range"),
])
def test_readers_refuse_a_derived_time_axis_that_is_not_increasing(
        tmp_path: Path, t0: float, dt: float, n: int, reason: str) -> None:
    p = tmp_path / "r.npz"
    head = {"format": "vvtlab-record", "version": 1, "dt": dt, "t0": t0, "fast": ["r"],
            "events": [], "units": {}, "metadata": {}}
    np.savez(p, t=np.zeros(n), r=np.zeros(n), vvtlab_meta=np.array(json.dumps(head)))
    with pytest.raises(RecordReadError, match=reason):
        read_record(p)
    with pytest.raises(ValueError, match=reason):
        Record(dt=dt, t0=t0, fast={"r": np.zeros(n)})
    # bench-log epoch stamps at 5 ms are fine (floats 2.4e-7 s apart)
    assert Record(dt=0.005, t0=1.7e9, fast={"r": np.zeros(n)}).n_samples == n


# --- found by the fuzz run: a parser that prints (asammdf prints the traceback of a -----
# corrupt MDF4 block to stdout, fuzz case mdf 6365 of seed 24) -------------------------

_NOISY = """import os, pandas
def _noisy(*args, **kwargs):  # as a C extension writes: on file descriptor 1 itself
    os.write(1, b"Traceback (most recent call last): a parser's own traceback")
    raise ValueError("the noisy parser gave up")
pandas.read_csv = _noisy
"""


def test_a_parser_that_prints_neither_reaches_stdout_nor_hides_its_error(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    import pandas as pd

    p = tmp_path / "run.csv"
    write_record(p, Record(dt=0.005, fast={"r": np.zeros(4)}))
    # in-process: the print is dropped, the error is the parser's
    def noisy(*_a: object, **_k: object) -> None:
        print("Traceback (most recent call last): a parser's own traceback")
        raise ValueError("the noisy parser gave up")

    with monkeypatch.context() as m:
        m.setattr(pd, "read_csv", noisy)
        with pytest.raises(RecordReadError, match="the noisy parser gave up"):
            read_record(p, isolate=False)
    assert capsys.readouterr().out == ""
    # in the isolated reader's child (a sitecustomize patches its pandas): what the parser
    # wrote to fd 1 went onto the reply channel, and the caller got "the reader returned
    # no usable answer" instead of the reason
    hook = tmp_path / "hook"
    hook.mkdir()
    (hook / "sitecustomize.py").write_text(_NOISY, encoding="utf-8")
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(
        x for x in (str(hook), os.environ.get("PYTHONPATH", "")) if x))
    with pytest.raises(RecordReadError, match="the noisy parser gave up"):
        read_record(p, isolate=True)

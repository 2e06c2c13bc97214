"""Issue 16, output safety: an output never destroys an input or a special file; the
outputs of one command appear together or not at all; killed runs leave nothing stale."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import control
import numpy as np
import pytest

from vvtlab.cli import main
from vvtlab.io import (
    OutputError,
    Record,
    atomic_write_text,
    check_output,
    output_group,
    save_model,
    write_record,
)
from vvtlab.io._atomic import clean_stale_temporaries


def _snapshot(folder: Path) -> dict[str, tuple[str, bytes | str]]:
    out: dict[str, tuple[str, bytes | str]] = {}
    for p in sorted(folder.iterdir()):
        if p.is_symlink():
            out[p.name] = ("link", os.readlink(p))
        elif p.is_fifo():
            out[p.name] = ("fifo", "")
        else:
            out[p.name] = ("file", p.read_bytes())
    return out


@pytest.fixture()
def plant_file(tmp_path: Path) -> Path:
    p = tmp_path / "m.json"
    save_model(p, control.ss(control.tf([1.0], [0.3, 1.0])))
    return p


def test_export_onto_its_own_input_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                               ) -> None:
    k = tmp_path / "K.json"
    assert main(["design", "pi", "--kp", "1", "--ki", "2", "-o", str(k)]) == 0
    before = _snapshot(tmp_path)
    capsys.readouterr()
    # The format follows the suffix (.json), so both reach the same-file (inode) check
    # (a --lang c onto a .json is refused by its suffix). Exit 2, one line, nothing touched.
    assert main(["export", str(k), "-o", str(k)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "same file as the input" in err
    assert main(["export", str(k), "--lang", "c", "-o", str(k)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "must end in .c" in err
    assert main(["export", str(k), "--lang", "json", "-o", str(k)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "same file as the input" in err
    assert _snapshot(tmp_path) == before


def test_design_occ_onto_its_plant_is_refused(tmp_path: Path, plant_file: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    before = _snapshot(tmp_path)
    assert main(["design", "occ", str(plant_file), "--ybar", "1", "-o", str(plant_file)]) == 2
    assert "same file as the input" in capsys.readouterr().err
    assert _snapshot(tmp_path) == before


def test_simulate_onto_its_reference_file_is_refused(tmp_path: Path) -> None:
    run = tmp_path / "run.csv"
    write_record(run, Record(dt=0.005, fast={"r": np.ones(400)}))
    before = _snapshot(tmp_path)
    assert main(["simulate", "--plant", "hil", "--gain", "0.5", "--duration", "1",
                 "--reference", f"file:{run}", "-o", str(run)]) == 2
    assert _snapshot(tmp_path) == before


def test_output_onto_a_fifo_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                       ) -> None:
    fifo = tmp_path / "k.json"
    os.mkfifo(fifo)
    assert main(["design", "pi", "--kp", "1", "--ki", "2", "-o", str(fifo)]) == 2
    assert "FIFO" in capsys.readouterr().err
    assert fifo.is_fifo() and [p.name for p in tmp_path.iterdir()] == ["k.json"]


def test_output_onto_a_symlink_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                          ) -> None:
    k = tmp_path / "K.json"
    assert main(["design", "pi", "--kp", "1", "--ki", "2", "-o", str(k)]) == 0
    victim = tmp_path / "victim.txt"
    victim.write_text("keep me")
    link = tmp_path / "out.c"
    link.symlink_to(victim)
    before = _snapshot(tmp_path)
    capsys.readouterr()
    assert main(["export", str(k), "-o", str(link)]) == 2
    assert "symbolic link" in capsys.readouterr().err
    assert _snapshot(tmp_path) == before


def test_devices_and_directories_are_refused(tmp_path: Path) -> None:
    with pytest.raises(OutputError, match="character device"):
        check_output("/dev/null")
    with pytest.raises(OutputError, match="directory"):
        check_output(tmp_path)
    with pytest.raises(OutputError, match="does not exist"):
        check_output(tmp_path / "no" / "x.csv")


def test_identify_with_unwritable_plots_writes_no_model(tmp_path: Path,
                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    from vvtlab.signals import inverse_prbs

    r = inverse_prbs(6, amplitude=1.0, periods=4)
    y = np.convolve(r, [0.0, 0.5, 0.25])[: r.size]
    data = tmp_path / "d.csv"
    write_record(data, Record(dt=0.005, fast={"r": r, "y": y}))
    model = tmp_path / "g.json"
    args = ["identify", str(data), "--input", "r", "--output", "y", "--dt", "0.005",
            "--markov", "6", "--order", "2", "-o", str(model)]
    # a plot name that is a directory: refused before the computation
    plots = tmp_path / "plots"
    (plots / "bode.png").mkdir(parents=True)
    assert main([*args, "--plots", str(plots)]) == 2
    assert not model.exists()
    # a plot that fails while being written: the model is not committed either
    import vvtlab.plotting as plotting

    def broken(*_a: object, **_k: object) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(plotting, "plot_step_comparison", broken)
    fresh = tmp_path / "fresh"
    assert main([*args, "--plots", str(fresh)]) == 2
    assert not model.exists() and not fresh.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.csv", "plots"]


def test_simulate_with_a_bad_plot_writes_no_record(tmp_path: Path) -> None:
    out = tmp_path / "r.csv"
    assert main(["simulate", "--plant", "hil", "--gain", "0.5", "--duration", "1",
                 "--reference", "const:1", "-o", str(out), "--plot",
                 str(tmp_path / "p.xyz")]) == 2
    assert list(tmp_path.iterdir()) == []


def test_output_group_commits_all_or_nothing(tmp_path: Path) -> None:
    with pytest.raises(RuntimeError):
        with output_group():
            atomic_write_text(tmp_path / "a.txt", "a")
            atomic_write_text(tmp_path / "b.txt", "b")
            raise RuntimeError("the third output failed")
    assert list(tmp_path.iterdir()) == []
    with output_group():
        atomic_write_text(tmp_path / "a.txt", "a")
        assert not (tmp_path / "a.txt").exists()  # not before the group ends
    assert (tmp_path / "a.txt").read_text() == "a"


def test_files_are_fsynced_before_the_rename(tmp_path: Path,
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[str] = []
    real_fsync, real_replace = os.fsync, os.replace
    monkeypatch.setattr(os, "fsync", lambda fd: (calls.append("fsync"), real_fsync(fd))[1])
    monkeypatch.setattr(os, "replace", lambda a, b: (calls.append("replace"),
                                                     real_replace(a, b))[1])
    atomic_write_text(tmp_path / "x.txt", "x")
    assert calls[:2] == ["fsync", "replace"]


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_stale_temporaries_of_killed_runs_are_cleaned(tmp_path: Path) -> None:
    dead = tmp_path / f".r.csv.{_dead_pid()}.abcdefgh.csv"
    alive = tmp_path / f".r.csv.{os.getppid()}.ijklmnop.csv"  # a running process's
    old = tmp_path / f".r.csv.{os.getppid()}.qrstuvwx.csv"
    other = tmp_path / ".hidden-user-file"
    for p in (dead, alive, old, other):
        p.write_text("partial")
    day = time.time() - 2 * 24 * 3600
    os.utime(old, (day, day))
    write_record(tmp_path / "r.csv", Record(dt=0.005, fast={"u": [1.0, 2.0]}))
    left = sorted(p.name for p in tmp_path.iterdir())
    assert left == sorted([alive.name, other.name, "r.csv"])
    assert clean_stale_temporaries(tmp_path) == []


def test_a_killed_reproduce_leaves_its_folder_marked(tmp_path: Path,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    import vvtlab.experiments as experiments

    def killed(*_a: object, **_k: object) -> None:
        (tmp_path / "out" / "figures").mkdir()
        raise KeyboardInterrupt

    monkeypatch.setattr(experiments, "reproduce", killed)
    assert main(["reproduce", "chapter2", "-o", str(tmp_path / "out"), "--quiet"]) == 130
    assert "has not finished" in (tmp_path / "out" / "INCOMPLETE.txt").read_text()

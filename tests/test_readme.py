"""The README's walkthrough "From a real bench to an ECU controller", read out of
README.md and run command by command as printed (issue 15): sample bench log ->
identify -> design -> simulate -> metrics -> C export, compiled by gcc; then the
section's Python block on the files the commands wrote."""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
SECTION = "## From a real bench to an ECU controller"


def _section() -> str:
    text = README.read_text(encoding="utf-8")
    start = text.index(SECTION)
    nxt = text.find("\n## ", start + len(SECTION))
    return text[start:nxt if nxt >= 0 else None]


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", _section(), flags=re.S)


def readme_commands() -> list[str]:
    """The commands of the section's sh block: comments dropped, continuation lines
    joined."""
    (block,) = _blocks("sh")
    commands: list[str] = []
    pending = ""
    for raw in block.splitlines():
        line = raw.strip()
        if not pending and (not line or line.startswith("#")):
            continue
        line = re.sub(r"\s+#.*$", "", line) if "#" in line else line
        if line.endswith("\\"):
            pending += line[:-1] + " "
            continue
        commands.append(pending + line)
        pending = ""
    assert not pending, "a continuation line ends the block"
    return commands


def test_the_walkthrough_has_the_steps_the_issue_asks_for() -> None:
    cmds = readme_commands()
    words = [shlex.split(c)[:2] for c in cmds]
    assert words[0] == ["vvtlab", "prbs"] and "--periods" in shlex.split(cmds[0])
    assert ["vvtlab", "example"] in words
    assert words[-1][0] == "gcc"
    assert all("--bias" in shlex.split(c) for c in cmds if shlex.split(c)[:2]
               == ["vvtlab", "simulate"])
    assert ".venv/bin" in _section()


_DEPENDENCY_NOTICE = re.compile(
    r"^(?P<path>\S+\.py):\d+: (Deprecation|PendingDeprecation|Future)Warning: ")


def _warnings_shown(stderr: str) -> list[str]:
    """Lines of ``stderr`` that are warnings: vvtlab's (``WARNING:``), gcc's on the exported
    C, and any Python warning -- except a dependency's notice about its own future
    (Deprecation/PendingDeprecation/FutureWarning reported at a file outside vvtlab, and the
    source line Python prints under it), which a newer release may add on its own
    (docs/conventions.md, "Tests across releases")."""
    shown, skip = [], False
    for line in stderr.splitlines():
        m = _DEPENDENCY_NOTICE.match(line)
        if m and "vvtlab" not in Path(m["path"]).parts:
            skip = True
            continue
        if skip and line.startswith(" "):
            skip = False
            continue
        skip = False
        if "warning" in line.lower():
            shown.append(line)
    return shown


def test_warnings_shown_keeps_ours_and_drops_a_dependencys_notice() -> None:
    pkg = "/venv/lib/python3.11/site-packages/pandas/io/x.py"
    ours = "/src/vvtlab/io/_csv.py"
    assert _warnings_shown(f"{pkg}:7: FutureWarning: renamed\n  warnings.warn(x)\n") == []
    assert _warnings_shown(f"{ours}:7: FutureWarning: renamed\n  warnings.warn(x)\n")
    assert _warnings_shown(f"{pkg}:7: RuntimeWarning: invalid value\n  y = a / b\n")
    assert _warnings_shown("  WARNING: the identified plant is unstable\n")
    assert _warnings_shown("k.c:3:5: warning: unused variable 'x'\n")


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc for the last step")
def test_readme_walkthrough_runs_as_printed(tmp_path: Path,
                                           monkeypatch: pytest.MonkeyPatch) -> None:
    env = dict(os.environ)
    for cmd in readme_commands():
        argv = shlex.split(cmd)
        if argv[0] == "vvtlab":
            argv = [sys.executable, "-m", "vvtlab", *argv[1:]]
        proc = subprocess.run(argv, cwd=tmp_path, env=env, capture_output=True, text=True,
                              timeout=600)
        assert proc.returncode == 0, f"{cmd}\n{proc.stdout}\n{proc.stderr}"
        assert not _warnings_shown(proc.stderr), f"{cmd}\n{proc.stderr}"
    for name in ("prbs.csv", "bench_log.mf4", "model.json", "K.json", "PI.json", "run.csv",
                 "run.png", "run_pi.csv", "k.c", "k.o", "model_u.json", "k_f32.h", "k_f32.o",
                 "K.fmu"):
        assert (tmp_path / name).is_file(), name

    import vvtlab as v
    from vvtlab.identification import dc_gain
    from vvtlab.io import load_model_metadata
    from vvtlab.plants import hydraulic_bench_model

    # the identified plant is the bench's (DC gain within 20 % of the bench's small-signal
    # model at 1500 rpm / 60 psi, as in test_demo) and the OCC loop tracks on the bench
    g = v.load_model(tmp_path / "model.json")
    dc = float(np.real(dc_gain(g)).ravel()[0])
    dc_true = float(np.real(dc_gain(hydraulic_bench_model(1500, 60))).ravel()[0])
    assert abs(dc / dc_true - 1) < 0.2
    # the logged-command route (G = T/S) identifies the same bench, to the same bound
    dc_u = float(np.real(dc_gain(v.load_model(tmp_path / "model_u.json"))).ravel()[0])
    assert abs(dc_u / dc_true - 1) < 0.2
    run = v.read_record(tmp_path / "run.csv")
    assert abs(run["y"][-40:].mean() - run["r"][-1]) <= 1.0
    assert run.units["u"] == "V"
    # units in the model files (issue 15)
    assert load_model_metadata(tmp_path / "model.json")["units"] == {
        "inputs": ["V"], "outputs": ["degCA"]}
    assert load_model_metadata(tmp_path / "K.json")["units"] == {
        "inputs": ["degCA"], "outputs": ["V"]}

    # the section's Python block, on the files the commands wrote
    (code,) = _blocks("python")
    monkeypatch.chdir(tmp_path)
    scope: dict[str, object] = {}
    exec(compile(code, str(README), "exec"), scope)
    assert scope["G"] is not None
    # issue 22: the deviations come from Record.detrend, the results draw themselves
    assert (tmp_path / "compare.png").is_file() and (tmp_path / "resid.png").is_file()


@pytest.mark.parametrize("suffix", [".csv", ".mat"])
def test_example_bench_log_by_suffix(tmp_path: Path, suffix: str) -> None:
    """``vvtlab example bench-log -o FILE`` picks the format by the suffix; the file
    holds what a bench records, with units, and equals the library's ``bench_log``."""
    import vvtlab as v
    from vvtlab.cli import main
    from vvtlab.experiments import bench_log

    path = tmp_path / f"bench_log{suffix}"
    assert main(["example", "bench-log", "-o", str(path)]) == 0
    rec = v.read_record(path)
    assert sorted(rec.fast) == ["r", "rpm", "u"] and list(rec.events) == ["phase"]
    assert rec.units["u"] == "V" and rec.units["phase"] == "degCA"
    ref = bench_log()
    np.testing.assert_array_equal(rec["r"], ref["r"])
    np.testing.assert_allclose(rec.events["phase"].times, ref.events["phase"].times)
    np.testing.assert_array_equal(rec.events["phase"].values, ref.events["phase"].values)
    # the phase follows the PRBS around −14 °CA (P = 0.1: ±6 °CA, 12 °CA peak to peak
    # at seed 0) and never reaches the −30 °CA stop
    ph = rec.events["phase"].values
    assert ph.min() > -25.0 and np.ptp(ph) >= 10.0 and abs(np.median(ph) + 14.0) <= 2.0

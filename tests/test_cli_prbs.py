"""``vvtlab prbs`` (issue 2)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from vvtlab.cli import main
from vvtlab.io import read_record


def test_writes_16382_rows_at_5ms(tmp_path: Path) -> None:
    out = tmp_path / "r.csv"
    assert main(["prbs", "--order", "13", "--amplitude", "12", "-o", str(out)]) == 0
    rec = read_record(out)
    assert rec.n_samples == 16382 and rec.dt == 0.005
    assert set(np.unique(rec["r"]).tolist()) == {-12.0, 12.0}
    data_rows = [ln for ln in out.read_text().splitlines() if ln and not ln.startswith("#")]
    assert data_rows[0] == "t,r" and len(data_rows) - 1 == 16382


def test_npz_and_plain(tmp_path: Path) -> None:
    out = tmp_path / "r.npz"
    assert main(["prbs", "--order", "5", "--amplitude", "1", "--kind", "plain",
                 "--periods", "2", "--offset", "-20", "-o", str(out)]) == 0
    assert read_record(out).n_samples == 62


@pytest.mark.parametrize(("args", "word"), [
    (["--order", "1", "--amplitude", "12"], "order"),
    (["--order", "13", "--amplitude", "-1"], "amplitude"),
    (["--order", "13", "--amplitude", "1", "--dt", "0"], "--dt"),
])
def test_bad_arguments_exit_2_and_write_nothing(tmp_path: Path, args: list[str], word: str,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "r.csv"
    assert main(["prbs", *args, "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert word in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


def test_console_script_exit_code(tmp_path: Path) -> None:
    proc = subprocess.run([sys.executable, "-m", "vvtlab.cli._main", "prbs", "--order", "1",
                           "--amplitude", "12", "-o", str(tmp_path / "r.csv")],
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 2 and "order" in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "r.csv").exists()


def test_every_command_has_help() -> None:
    from vvtlab.cli._main import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "subcommand")
    for name, p in sub.choices.items():  # type: ignore[attr-defined]
        assert p.format_help().strip(), name

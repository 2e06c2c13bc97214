"""A missing optional extra is reported before the work starts (issue 20, point 4)."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from typing import Any

import pytest

from vvtlab.cli import main
from vvtlab.io import check_record_format


@pytest.fixture
def no_asammdf(monkeypatch: pytest.MonkeyPatch) -> None:
    """Pretend asammdf (and pyarrow) are not installed, as after a bare ``pip install``."""
    real = importlib.util.find_spec

    def find_spec(name: str, *args: Any, **kwargs: Any) -> Any:
        if name.split(".")[0] in ("asammdf", "pyarrow"):
            return None
        return real(name, *args, **kwargs)

    monkeypatch.setattr(importlib.util, "find_spec", find_spec)


def test_record_format_names_the_missing_extra(no_asammdf: None) -> None:
    assert check_record_format("log.csv") == "csv"
    with pytest.raises(ValueError, match=r"writing MDF4 \(log.mf4\) needs asammdf.*"
                                         r"vvtlab\[mdf\]"):
        check_record_format("log.mf4")
    with pytest.raises(ValueError, match=r"reading Parquet .*needs pyarrow.*vvtlab\[parquet\]"):
        check_record_format("log.parquet", mode="read")


def test_example_bench_log_refuses_mf4_before_simulating(
        no_asammdf: None, monkeypatch: pytest.MonkeyPatch, tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    import vvtlab.experiments._bench_log as bench

    def no_simulation(**_: Any) -> Any:
        raise AssertionError("the bench log was simulated before the format was checked")

    monkeypatch.setattr(bench, "bench_log", no_simulation)
    out = tmp_path / "bench_log.mf4"
    assert main(["example", "bench-log", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "needs asammdf" in err and "vvtlab[mdf]" in err
    assert not out.exists()


def test_simulate_refuses_mf4_output_before_simulating(
        no_asammdf: None, monkeypatch: pytest.MonkeyPatch, tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    import vvtlab.cli._simulate as cli_sim

    def no_run(*_: Any, **__: Any) -> Any:
        raise AssertionError("the loop was simulated before the output format was checked")

    monkeypatch.setattr(cli_sim, "_run", no_run)
    out = tmp_path / "run.mf4"
    code = main(["simulate", "--plant", "hil", "--gain", "0.1", "--reference", "step:0,5",
                 "--duration", "1", "-o", str(out)])
    assert code == 2
    err = capsys.readouterr().err
    assert err.startswith("vvtlab simulate: error: -o:") and "needs asammdf" in err
    assert not out.exists()

"""`make docs`: the API reference site builds from the numpydoc docstrings with no warning."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("mkdocs")
pytest.importorskip("mkdocstrings")

REPO = Path(__file__).resolve().parents[1]


def test_site_builds_strict_with_identify_occ_simulate_pages(tmp_path):
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    run = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-f",
                          str(REPO / "mkdocs.yml"), "-d", str(tmp_path / "site")],
                         cwd=REPO, env=env, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr[-3000:]
    assert "WARNING" not in run.stderr
    pages = {name: (tmp_path / "site" / "api" / name / "index.html").read_text(encoding="utf-8")
             for name in ("identify", "occ", "simulate")}
    # rendered from the docstrings: signatures and numpydoc sections
    assert "LoopOptions" in pages["identify"] and "Parameters" in pages["identify"]
    assert "from_arrays" in pages["identify"]  # the record an event output comes in
    assert "output-covariance" in pages["occ"].lower() and "anti_windup_gain" in pages["occ"]
    assert "SimulationResult" in pages["simulate"] and "Parameters" in pages["simulate"]
    assert (tmp_path / "site" / "examples" / "python_control_interop.ipynb").is_file()

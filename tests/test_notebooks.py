"""The example notebooks (docs/examples) run top to bottom, as a user would run them."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

EXAMPLES = Path(__file__).resolve().parents[1] / "docs" / "examples"
NOTEBOOKS = sorted(p.name for p in EXAMPLES.glob("*.ipynb"))


def _execute(name: str, workdir: Path, monkeypatch: pytest.MonkeyPatch):
    # the kernel inherits this environment (PYTHONPATH included); without MPLBACKEND, as in
    # a user's Jupyter, so %matplotlib inline is the backend vvtlab must leave alone
    monkeypatch.delenv("MPLBACKEND", raising=False)
    nb = nbformat.read(EXAMPLES / name, as_version=4)
    # timeout (per cell) and startup_timeout (the kernel) stop a hang, they are no waits: a
    # cell returns as soon as it is done; generous for a loaded 2-core machine (issue 20)
    client = nbclient.NotebookClient(nb, timeout=600, startup_timeout=180, kernel_name="python3",
                                     resources={"metadata": {"path": str(workdir)}})
    client.execute()
    return nb


def _outputs(nb, mime: str) -> list[str]:
    found = []
    for cell in nb.cells:
        for out in cell.get("outputs", []):
            data = out.get("data", {})
            if mime in data:
                found.append(data[mime])
    return found


def test_there_are_three_example_notebooks():
    assert NOTEBOOKS == ["for_matlab_users.ipynb", "mdf4_to_c_controller.ipynb",
                         "python_control_interop.ipynb"]


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_runs(name, tmp_path, monkeypatch):
    if name.startswith("mdf4"):
        pytest.importorskip("asammdf")
    nb = _execute(name, tmp_path, monkeypatch)
    errors = [o for c in nb.cells for o in c.get("outputs", []) if o.get("output_type") == "error"]
    assert not errors
    assert _outputs(nb, "image/png"), "a figure drawn inline"
    if name.startswith("mdf4") and shutil.which("gcc"):
        assert (tmp_path / "vvt_occ.h").is_file() and (tmp_path / "vvt_occ.o").is_file()
    if name.startswith("python_control"):
        html = "\n".join(_outputs(nb, "text/html"))
        for kind in ("Record", "Identification", "OCCDesign", "SimulationResult"):
            assert f"<div><strong>{kind}</strong><table>" in html, kind
        first = nb.cells[1]["outputs"][0]["text"]
        assert "backend unchanged by importing vvtlab: " in first
        assert "inline" in first  # the notebook's own backend, not Agg
        last = nb.cells[-1]["outputs"][0]["data"]["text/plain"]
        assert "inline" in last

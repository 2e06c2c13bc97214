"""The import rules of docs/conventions.md, checked on the source (not by convention alone)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "vvtlab"

# package -> vvtlab packages it may import (besides itself)
ALLOWED: dict[str, set[str]] = {
    "signals": set(),
    "io": set(),
    "plants": {"signals", "io"},
    "identification": {"signals", "io"},
    "design": {"signals", "io"},
    "metrics": {"signals", "io"},
    "simulation": {"signals", "io", "plants", "metrics"},
    "plotting": {"signals", "io", "identification", "metrics", "simulation"},
    "experiments": {"signals", "io", "plants", "identification", "design", "simulation",
                    "metrics", "plotting"},
    "sweep": {"signals", "io", "plants", "identification", "design", "simulation",
              "metrics", "plotting", "experiments"},
    "cli": {"signals", "io", "plants", "identification", "design", "simulation", "metrics",
            "plotting", "experiments", "app", "sweep"},
    "app": {"signals", "io", "plants", "identification", "design", "simulation", "metrics",
            "plotting", "experiments", "sweep"},
}


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
        elif isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
    return names


@pytest.mark.parametrize("package", sorted(ALLOWED))
def test_imports_point_one_way(package: str) -> None:
    bad = []
    for path in sorted((SRC / package).rglob("*.py")):
        for name in _imports(path):
            parts = name.split(".")
            if parts[0] != "vvtlab":
                continue
            if len(parts) == 1:
                if package in ("cli", "app"):  # the top layers may use the public namespace
                    continue
                bad.append(f"{path.relative_to(SRC)} imports the top-level vvtlab")
                continue
            target = parts[1]
            if target not in (package, *ALLOWED[package]) and target in ALLOWED:
                bad.append(f"{path.relative_to(SRC)} imports vvtlab.{target}")
    assert not bad, "\n".join(bad)


def test_matplotlib_only_in_plotting() -> None:
    bad = [str(p.relative_to(SRC)) for p in SRC.rglob("*.py")
           if p.parent.name != "plotting"
           and any(n.split(".")[0] == "matplotlib" for n in _imports(p))]
    assert not bad


def test_every_subpackage_has_a_curated_namespace() -> None:
    import importlib

    for package in ALLOWED:
        mod = importlib.import_module(f"vvtlab.{package}")
        if package == "cli":
            continue
        assert isinstance(getattr(mod, "__all__", None), list), package
        for name in mod.__all__:
            assert hasattr(mod, name), f"vvtlab.{package}.{name}"


def test_thesis_data_is_data_only() -> None:
    # vvtlab/_thesis_data.py holds the thesis's printed tables and equations once; any layer
    # may import it, so it imports nothing (no vvtlab, no numpy/control), only the stdlib
    # pieces a literal table needs.
    names = _imports(SRC / "_thesis_data.py")
    assert names <= {"__future__", "types"}, names
    tree = ast.parse((SRC / "_thesis_data.py").read_text(encoding="utf-8"))
    defs = [n for n in tree.body if isinstance(n, (ast.FunctionDef, ast.ClassDef))]
    assert not defs, "data only: no functions or classes"

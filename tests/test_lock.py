"""The lock (requirements/constraints.txt) covers what pyproject.toml asks for (issue 20).

``make demo``, ``make test`` and ``.ci/run`` install with the lock as pip constraints,
so a dependency added to pyproject.toml without ``make lock`` would be installed at
whatever version the index serves that day: this test names it instead.
"""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

from packaging.requirements import Requirement
from packaging.utils import canonicalize_name
from packaging.version import Version

ROOT = Path(__file__).resolve().parents[1]
LOCK = ROOT / "requirements" / "constraints.txt"


def _locked() -> dict[str, Version]:
    pins: dict[str, Version] = {}
    for line in LOCK.read_text(encoding="utf-8").splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        m = re.fullmatch(r"([A-Za-z0-9._\-]+)(\[[^\]]*\])?==([^\s;]+)(\s*;.*)?", line)
        assert m is not None, f"{LOCK.name}: not an exact pin: {line!r}"
        pins[canonicalize_name(m.group(1))] = Version(m.group(3))
    return pins


def _requirements() -> list[tuple[str, Requirement]]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    reqs = [("dependencies", Requirement(r)) for r in project["dependencies"]]
    for extra, items in project.get("optional-dependencies", {}).items():
        reqs += [(f"[{extra}]", Requirement(r)) for r in items]
    return reqs


def test_every_dependency_is_pinned_within_its_specifier() -> None:
    pins = _locked()
    problems = []
    for where, req in _requirements():
        if req.marker is not None and not req.marker.evaluate({"python_version": "3.11"}):
            continue
        name = canonicalize_name(req.name)
        if name not in pins:
            problems.append(f"{req.name} ({where}) is not in the lock: run `make lock`")
        elif not req.specifier.contains(pins[name], prereleases=True):
            problems.append(f"{req.name} ({where}): locked {pins[name]} is outside {req.specifier}")
    assert not problems, "\n".join(problems)


def test_the_lock_is_used_by_every_install() -> None:
    makefile = (ROOT / "Makefile").read_text(encoding="utf-8")
    installs = [ln for ln in makefile.splitlines()
                if "pip install" in ln and "-e " in ln and "LATEST" not in ln]
    assert installs, "no pip install of the project in the Makefile"
    assert all("-c $(LOCK)" in ln for ln in installs), installs
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert "make test\n" in ci and "make test-latest" in ci

"""Shared fixtures: where ../shared lives (beside the repository, in CI too)."""

from __future__ import annotations

import os

# Small dense solves dominate the suite: BLAS threads only add contention on 2 cores.
# (Set before numpy is imported by the test modules; `make test` sets it too.)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MPLBACKEND", "Agg")

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def find_shared() -> Path | None:
    for cand in (REPO.parent / "shared", REPO / "shared"):
        if (cand / "SPEC.md").is_file():
            return cand
    return None


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    found = find_shared()
    if found is None:
        pytest.skip("../shared (SPEC, thesis, DaISy data) is not beside this checkout")
    return found

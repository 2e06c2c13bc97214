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


def check_claims(summary: list[dict]) -> None:
    """Every verdict of a reproduction's summary.json is judge() of its claims, recomputed
    from the JSON; each claim moved just outside its bound makes the verdict ``differs``;
    a differing item whose failing claims move inside changes its verdict (issue 13)."""
    from vvtlab.experiments import CHECKLIST, Claim, judge

    for e in summary:
        assert e["id"] in CHECKLIST
        claims = [Claim.from_dict(c) for c in e["claims"]]
        assert claims, f"{e['id']}: no claim"
        assert judge(claims) == e["verdict"], e["id"]
        assert [c.passes for c in claims] == [c["passes"] for c in e["claims"]], e["id"]
        for k, c in enumerate(claims):
            moved = [*claims[:k], c.moved_outside(), *claims[k + 1:]]
            assert judge(moved) == "differs", (e["id"], c.name)
        if e["verdict"] == "differs":
            fixed = [c if c.passes else c.moved_inside() for c in claims]
            assert all(c.passes for c in fixed), e["id"]
            assert judge(fixed) != "differs", e["id"]


@pytest.fixture(scope="session")
def claims_check():
    """:func:`check_claims`, for the chapter tests' reproduction runs."""
    return check_claims

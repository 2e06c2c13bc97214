"""JSON model files (docs/conventions.md)."""

from __future__ import annotations

import json
from pathlib import Path

import control
import numpy as np
import pytest

import vvtlab as v


def _random_ss(rng: np.random.Generator, n: int, m: int, p: int, dt: float) -> control.StateSpace:
    A = rng.normal(size=(n, n)) * 0.3
    return control.ss(A, rng.normal(size=(n, m)), rng.normal(size=(p, n)),
                      rng.normal(size=(p, m)), dt)


@pytest.mark.parametrize(("n", "m", "p", "dt"), [(1, 1, 1, 0.005), (4, 2, 2, 0.0),
                                                 (3, 1, 2, 0.02), (0, 1, 1, 0.005)])
def test_round_trip_bit_for_bit(tmp_path: Path, n: int, m: int, p: int, dt: float) -> None:
    rng = np.random.default_rng(n * 10 + m)
    g = _random_ss(rng, n, m, p, dt) if n else control.ss([], [], [], [[2.5]], dt)
    v.save_model(tmp_path / "g.json", g, metadata={"setup": "controller", "q": 60})
    back = v.load_model(tmp_path / "g.json")
    for name in "ABCD":
        assert np.array_equal(np.asarray(getattr(back, name)), np.asarray(getattr(g, name)))
    assert back.dt == g.dt
    meta = json.loads((tmp_path / "g.json").read_text())["metadata"]
    assert meta == {"setup": "controller", "q": 60}


def test_transfer_function_is_saved_as_state_space(tmp_path: Path) -> None:
    tf = control.tf([194.8, 2701], [1, 131, 8582])  # thesis (3.31), as printed
    v.save_model(tmp_path / "k.json", tf)
    back = v.load_model(tmp_path / "k.json")
    np.testing.assert_allclose(control.dcgain(back), 2701 / 8582, rtol=1e-12)


def test_bad_model_files(tmp_path: Path) -> None:
    p = tmp_path / "x.json"
    p.write_text("{not json")
    with pytest.raises(ValueError, match="not valid JSON"):
        v.load_model(p)
    p.write_text(json.dumps({"format": "other"}))
    with pytest.raises(ValueError, match="not a vvtlab model"):
        v.load_model(p)
    good = v.io.model_to_dict(control.ss([[0.5]], [[1.0]], [[1.0]], [[0.0]], 0.005))
    good["A"] = [[1.0, 2.0]]
    p.write_text(json.dumps(good))
    with pytest.raises(ValueError, match="matrix A has shape"):
        v.load_model(p)
    with pytest.raises(FileNotFoundError):
        v.load_model(tmp_path / "missing.json")

"""The shared DaISy records for the tests: one loader, the benchmark's.

``benchmarks/identification_general.py`` holds the one DaISy loader (and the plain ARX
reference); it is loaded here by path, so the tests and the benchmark read the records
the same way.  A record missing from ``../shared/data/daisy`` skips the test.
"""

from __future__ import annotations

import functools
import importlib.util
from pathlib import Path
from typing import Any

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]


@functools.cache
def reference() -> Any:
    """``benchmarks/identification_general.py`` as a module (``load_daisy``, ``arx``)."""
    path = REPO / "benchmarks" / "identification_general.py"
    spec = importlib.util.spec_from_file_location("vvtlab_bench_general", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def daisy(name: str) -> tuple[np.ndarray, np.ndarray]:
    """(u, y) of the whole DaISy record ``name``, or skip the test."""
    data = reference().load_daisy(name)
    if data is None:
        pytest.skip(f"DaISy {name}.csv not found in <repo>/../shared/data/daisy/")
    return data


def identification_part(name: str) -> tuple[np.ndarray, np.ndarray]:
    """The first 60 % of the record, its means removed (the benchmark's split)."""
    u, y = daisy(name)
    ni = int(0.6 * len(u))
    return u[:ni] - u[:ni].mean(), y[:ni] - y[:ni].mean()

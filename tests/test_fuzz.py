"""Issues 16, 24: byte-mutation fuzzing of every reader and the sweep spec (a small slice
of benchmarks/fuzz.py).

Each outcome must be a Record (a spec) or a named vvtlab error (RecordReadError /
ModelFileError / SpecError, one line), none taking the in-process reader over 15 s; a
case that crashes or hangs its parser must be contained by the isolated reader.
``make fuzz`` runs 3000 cases per format.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

CASES = 150  # per format: 1350 cases (9 formats), ~30 s on 2 cores


def _fuzz() -> Any:
    from test_hostile_inputs import _fuzz_module  # benchmarks/fuzz.py, loaded by path

    return _fuzz_module()


def test_every_mutated_file_is_a_record_or_a_named_error(tmp_path: Path,
                                                         capsys: pytest.CaptureFixture[str]
                                                         ) -> None:
    pytest.importorskip("asammdf")
    fuzz = _fuzz()
    counts = fuzz.run(fuzz.FORMATS, CASES, 7, folder=tmp_path)
    table = fuzz.report(counts)
    with capsys.disabled():
        print(f"\nfuzz, {CASES} cases per format (seed 7):\n{table}")
    assert set(counts) == set(fuzz.FORMATS)
    present = fuzz.base_files(tmp_path)  # an optional parser (h5py, pyarrow) may be missing
    assert {"csv", "npz", "mat", "matu", "mdf", "model", "spec"} <= set(present)
    for fmt, c in counts.items():
        if fmt not in present:
            continue
        assert fuzz.failures(c) == 0, f"{fmt}: {dict(c)}\n{table}"
        done = c["record"] + c["named"] + c["crash contained"] + c["timeout contained"]
        assert done + c["crash record"] == CASES, (fmt, dict(c))
        assert c["named"] > 0  # the mutations do break the files

"""Issue 16, hostile input: every reader and parser failure is a named one-line vvtlab error.

One test per traceback the issue lists.  Files are built in the test: written by
vvtlab's writers, then cut or patched at a stated place (or, for the parser
crashes, one seeded case of benchmarks/fuzz.py).
"""

from __future__ import annotations

import json
import os
import zipfile
from pathlib import Path
from typing import Any

import control
import numpy as np
import pytest

from vvtlab.io import (
    EventChannel,
    ModelFileError,
    ReadLimits,
    Record,
    RecordReadError,
    load_model,
    read_record,
    save_model,
    write_record,
)
from vvtlab.io._formats import read_direct

REC = Record(dt=0.005, fast={"r": np.linspace(0.0, 1.0, 200), "u": np.cos(np.arange(200.0))},
             events={"phase": EventChannel(np.arange(40) * 0.02 + 0.001, np.arange(40.0))})


def _one_line(exc: pytest.ExceptionInfo[BaseException], path: Path, reader: str) -> str:
    msg = str(exc.value)
    assert "\n" not in msg and len(msg) <= 400, msg
    assert str(path) in msg and f"({reader} reader)" in msg, msg
    assert ".tmp" not in msg
    return msg


def _written(tmp_path: Path, name: str) -> Path:
    p = tmp_path / name
    write_record(p, REC)
    return p


# ----------------------------------------------------------------------------- NPZ

def test_truncated_npz_is_a_named_error(tmp_path: Path) -> None:
    p = _written(tmp_path, "run.npz")
    p.write_bytes(p.read_bytes()[: p.stat().st_size // 2])  # zipfile.BadZipFile before
    with pytest.raises(RecordReadError) as exc:
        read_record(p)
    assert exc.value.reader == "npz" and exc.value.path == str(p)
    _one_line(exc, p, "npz")


def test_npz_complex_channel_is_refused(tmp_path: Path) -> None:
    p = tmp_path / "c.npz"
    np.savez(p, t=np.arange(4) * 0.005, u=np.arange(4) * (1 + 1j))
    with pytest.raises(RecordReadError, match="complex"):
        read_record(p)


def test_npz_declaring_more_than_the_memory_limit_is_refused(tmp_path: Path) -> None:
    p = tmp_path / "big.npz"
    np.savez_compressed(p, t=np.arange(3_000_000) * 0.005)  # 24 MB of data, 5 MB file
    with zipfile.ZipFile(p) as zf:
        assert sum(i.file_size for i in zf.infolist()) > 16 * 2**20
    with pytest.raises(RecordReadError, match="memory_bytes"):
        read_record(p, limits=ReadLimits(memory_bytes=16 * 2**20))


# ----------------------------------------------------------------------------- MAT

def test_mat_with_corrupt_compressed_data_is_a_named_error(tmp_path: Path) -> None:
    p = _written(tmp_path, "run.mat")
    data = bytearray(p.read_bytes())
    data[400:420] = b"\xff" * 20  # inside the first zlib stream: zlib.error before
    p.write_bytes(bytes(data))
    with pytest.raises(RecordReadError) as exc:
        read_record(p)
    _one_line(exc, p, "mat")


def test_mat73_unreadable_by_h5py_is_a_named_error(tmp_path: Path) -> None:
    h5py = pytest.importorskip("h5py")
    p = tmp_path / "log73.mat"
    with h5py.File(p, "w", userblock_size=512) as fh:
        fh.create_dataset("t", data=(np.arange(10) * 0.005)[None, :])
    with open(p, "r+b") as fh:
        fh.write(b"MATLAB 7.3 MAT-file, Platform: GLNXA64".ljust(116))
        fh.seek(124)
        fh.write(b"\x00\x02IM")
    p.write_bytes(p.read_bytes()[:700])  # the HDF5 superblock's objects are gone
    with pytest.raises(RecordReadError) as exc:  # RuntimeError/OSError from h5py before
        read_record(p)
    _one_line(exc, p, "mat")


# ----------------------------------------------------------------------------- MDF4

def test_mdf_with_broken_xml_comment_is_a_named_error(tmp_path: Path,
                                                      capfd: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("asammdf")
    p = _written(tmp_path, "run.mf4")
    data = p.read_bytes()
    k = data.index(b"<HDcomment>")
    p.write_bytes(data[:k] + b"<HDcomment><<" + data[k + 13:])  # ExpatError before
    for isolate in (False, True):
        with pytest.raises(RecordReadError) as exc:
            read_record(p, isolate=isolate)
        _one_line(exc, p, "mdf")
    err = capfd.readouterr().err
    assert "Exception ignored" not in err and "Traceback" not in err


def test_mdf_with_a_broken_block_id_is_a_named_error(tmp_path: Path,
                                                     capfd: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("asammdf")
    p = _written(tmp_path, "run.mf4")
    data = bytearray(p.read_bytes())
    k = data.index(b"##DG")
    data[k:k + 4] = b"##ZZ"  # MdfException before
    p.write_bytes(bytes(data))
    with pytest.raises(RecordReadError) as exc:
        read_record(p, isolate=False)
    _one_line(exc, p, "mdf")
    err = capfd.readouterr().err
    assert "Exception ignored" not in err and "Traceback" not in err


# ----------------------------------------------------------------------------- CSV

def test_csv_cell_longer_than_the_csv_module_limit(tmp_path: Path) -> None:
    p = tmp_path / "long.csv"
    p.write_text("t,u\n0," + "7" * 140_000 + "\n0.005,1\n")  # _csv.Error before
    with pytest.raises(RecordReadError, match="line 2, column 'u'") as exc:
        read_record(p)
    _one_line(exc, p, "csv")
    p.write_text("t,u\n0," + "x" * 140_000 + "\n0.005,1\n")
    with pytest.raises(RecordReadError, match="is not a number") as exc:
        read_record(p)
    _one_line(exc, p, "csv")


def test_non_utf8_csv_names_the_file_and_line(tmp_path: Path) -> None:
    p = tmp_path / "latin1.csv"
    p.write_bytes(b"t,u\n0,1\n0.005,2\xe9\n")  # UnicodeDecodeError without a name before
    with pytest.raises(RecordReadError, match="line 3 is not UTF-8") as exc:
        read_record(p)
    _one_line(exc, p, "csv")


def test_csv_reads_large_files_as_arrays(tmp_path: Path) -> None:
    n = 200_000
    rec = Record(dt=0.005, fast={f"c{i}": np.sin(np.arange(n) * (i + 1)) for i in range(4)})
    p = tmp_path / "big.csv"
    write_record(p, rec)
    import tracemalloc

    tracemalloc.start()
    back = read_record(p)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert back == rec
    # 5 columns x 200 000 float64 = 8 MB; Python float lists would take ~ 30 MB more
    assert peak < 4 * p.stat().st_size, (peak, p.stat().st_size)


def test_corrupt_vvtlab_header_names_the_field(tmp_path: Path) -> None:
    p = tmp_path / "h.csv"
    p.write_text('# {"format":"vvtlab-record","version":1,"fast":1,"events":[],"t0":0}\n'
                 "t,u\n0,1\n")
    with pytest.raises(RecordReadError, match="'dt' must be a number"):
        read_record(p)


# ----------------------------------------------------------------------------- files

def test_directory_fifo_and_symlink_loop_are_named(tmp_path: Path) -> None:
    d = tmp_path / "d.csv"
    d.mkdir()
    with pytest.raises(RecordReadError, match="is a directory"):
        read_record(d)
    f = tmp_path / "f.csv"
    os.mkfifo(f)
    with pytest.raises(RecordReadError, match="not a regular file"):
        read_record(f)
    loop = tmp_path / "loop.csv"
    loop.symlink_to(loop)
    with pytest.raises(RecordReadError, match="symbolic link loop"):
        read_record(loop)
    with pytest.raises(FileNotFoundError, match="no such file"):
        read_record(tmp_path / "missing.csv")


def test_messages_are_bounded(tmp_path: Path) -> None:
    p = tmp_path / "wide.csv"
    names = [f"channel_with_a_long_name_{i}" for i in range(3000)]
    row = ",".join("1" for _ in names)
    p.write_text("t," + ",".join(names) + f"\n0,{row}\n0.005,{row}\n")
    with pytest.raises(KeyError) as exc:
        read_record(p, dt=0.005, channels=["missing"])
    assert len(str(exc.value)) <= 402


# ----------------------------------------------------------------------------- isolation

def test_isolated_reader_turns_a_time_out_into_a_named_error(tmp_path: Path) -> None:
    p = _written(tmp_path, "run.mat")
    with pytest.raises(RecordReadError, match=r"longer than 0\.01 s") as exc:
        read_record(p, limits=ReadLimits(seconds=0.01))
    _one_line(exc, p, "mat")


def test_isolated_reader_turns_a_memory_overrun_into_a_named_error(tmp_path: Path) -> None:
    n = 400_000
    p = tmp_path / "big.csv"
    write_record(p, Record(dt=0.005, fast={f"c{i}": np.sin(np.arange(n) + i) for i in range(4)}))
    assert p.stat().st_size > 32 * 2**20  # the bytes alone do not fit in the limit
    with pytest.raises(RecordReadError, match=r"needs more memory than allowed.*= 32 MiB") as exc:
        read_record(p, isolate=True, limits=ReadLimits(memory_bytes=32 * 2**20))
    _one_line(exc, p, "csv")


def test_limits_are_settable_from_the_environment(tmp_path: Path,
                                                  monkeypatch: pytest.MonkeyPatch,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    from vvtlab.cli import main

    p = _written(tmp_path, "run.mat")
    monkeypatch.setenv("VVTLAB_READ_SECONDS", "0.01")
    assert main(["metrics", str(p)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "longer than 0.01 s (ReadLimits.seconds)" in err
    monkeypatch.setenv("VVTLAB_READ_FILE_MB", "0.001")
    with pytest.raises(RecordReadError, match=r"over ReadLimits\.file_bytes"):
        read_record(p)


def test_isolated_reader_round_trips_every_format(tmp_path: Path) -> None:
    for name in ("a.csv", "a.npz", "a.mat", "a.mf4"):
        if name.endswith(".mf4"):
            pytest.importorskip("asammdf")
        p = _written(tmp_path, name)
        assert read_record(p, isolate=True) == REC == read_record(p, isolate=False)


# (format, case) of benchmarks/fuzz.py (seed 1) and what the raw parser does with it
# (found by running scipy.io.loadmat / asammdf / h5py on the cases in a forked child)
RAW_FAILURES = [
    ("mat", 50, "IndexError"),
    ("matu", 240, "UnboundLocalError"),
    ("mat73", 9, "RuntimeError"),
    ("matu", 246, "signal"),  # SIGSEGV
    ("mdf", 10, "MdfException"),
    ("mdf", 213, "signal"),
    ("mdf", 291, "MemoryError"),  # asks for more than the 3 GiB address space given it
]

_RAW = """
import resource, sys
import numpy as np
resource.setrlimit(resource.RLIMIT_AS, (3 << 30, 3 << 30))
path, fmt = sys.argv[1], sys.argv[2]
try:
    if fmt == "mdf":
        import asammdf
        m = asammdf.MDF(path)
        for gi, g in enumerate(m.groups):
            for ci, ch in enumerate(g.channels):
                m.get(ch.name, group=gi, index=ci)
    elif fmt == "mat73":
        import h5py
        with h5py.File(path, "r") as fh:
            for k, ds in fh.items():
                np.asarray(ds[()])
    else:
        import scipy.io
        scipy.io.loadmat(path)
except BaseException as exc:
    print(type(exc).__name__)
"""


@pytest.mark.parametrize(("fmt", "case", "raw"), RAW_FAILURES)
def test_parser_failures_and_crashes_become_named_errors(tmp_path: Path, fmt: str, case: int,
                                                         raw: str) -> None:
    if fmt in ("mdf", "mat73"):
        pytest.importorskip("asammdf" if fmt == "mdf" else "h5py")
    fuzz: Any = _fuzz_module()
    base = fuzz.base_files(tmp_path)
    p = tmp_path / f"case{fuzz.EXT[fmt]}"
    p.write_bytes(fuzz.case_bytes(base, fmt, 1, case))
    got = raw_outcome(p, fmt)
    if raw == "signal" and got not in ("SIGSEGV", "SIGBUS"):
        skip_if_parser_fixed(p, fmt, case, got)
    # what happened before issue 16: a traceback, or a dead interpreter
    assert got in ("SIGSEGV", "SIGBUS") if raw.startswith("signal") else got == raw
    with pytest.raises(RecordReadError) as exc:
        read_record(p)
    msg = _one_line(exc, p, "mat" if fmt != "mdf" else "mdf")
    if raw == "signal":
        assert f"the reader crashed ({got})" in msg or "the reader crashed (SIG" in msg


def raw_outcome(path: Path, fmt: str) -> str:
    """What the raw parser does with ``path`` in a child: the exception's type name, the
    signal that killed it (``"SIGSEGV"``), or ``""`` when it reads the file."""
    import signal
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-c", _RAW, str(path), fmt], capture_output=True,
                          text=True, timeout=120)
    return (signal.Signals(-done.returncode).name if done.returncode < 0
            else done.stdout.strip())


def skip_if_parser_fixed(path: Path, fmt: str, case: int, got: str) -> None:
    """A crash case the installed parser no longer crashes on (asammdf 8.8.35 reads every
    one of the first 1000 MDF cases of seed 1, where 8.8.28 died of SIGSEGV on cases 213
    and 993): vvtlab must still give a record or a named error, but the crash path is
    not exercised by this file, so the test says so instead of passing."""
    try:
        read_record(path)
    except RecordReadError:
        pass
    pytest.skip(f"{fmt} fuzz case {case} no longer crashes the installed parser "
                f"({got or 'it reads the file'}); crash containment is exercised by the "
                "cases that still crash theirs")


def _fuzz_module() -> object:
    import importlib.util

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "fuzz.py"
    spec = importlib.util.spec_from_file_location("vvtlab_fuzz", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_direct_reader_wraps_everything(tmp_path: Path) -> None:
    p = tmp_path / "x.mat"
    p.write_bytes(b"MATLAB 5.0 MAT-file" + b"\x00" * 200)
    with pytest.raises(RecordReadError):
        read_direct(p, "mat")


# ----------------------------------------------------------------------------- model files

def _model_text(tmp_path: Path) -> tuple[Path, dict[str, object]]:
    p = tmp_path / "g.json"
    save_model(p, control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]], 0.005))
    return p, json.loads(p.read_text())


def test_deeply_nested_model_file_is_a_named_error(tmp_path: Path) -> None:
    p = tmp_path / "deep.json"
    p.write_text("[" * 200_000 + "]" * 200_000)  # RecursionError before
    with pytest.raises(ModelFileError, match="nested too deeply"):
        load_model(p)


def test_model_file_n_1e400_is_a_named_error(tmp_path: Path) -> None:
    p, _ = _model_text(tmp_path)
    p.write_text(p.read_text().replace('"n": 1', '"n": 1e400'))  # OverflowError before
    with pytest.raises(ModelFileError, match=r"shapes\.n must be an integer"):
        load_model(p)


@pytest.mark.parametrize(("field", "value", "match"), [
    ("dt", True, "dt must be 0"),
    ("dt", -1, "dt must be 0"),
    ("dt", "0.005", "dt must be 0"),
    ("n", 2.7, "shapes.n must be an integer"),
    ("n", 200_000, "shapes.n = 200000 is larger"),
    ("m", True, "shapes.m must be an integer"),
])
def test_model_file_fields_are_type_checked(tmp_path: Path, field: str, value: object,
                                            match: str) -> None:
    p, data = _model_text(tmp_path)
    if field == "dt":
        data["dt"] = value
    else:
        data["shapes"][field] = value  # type: ignore[index]
    p.write_text(json.dumps(data))
    with pytest.raises(ModelFileError, match=match):
        load_model(p)


def test_model_file_with_a_huge_integer_literal(tmp_path: Path) -> None:
    p, _ = _model_text(tmp_path)
    p.write_text(p.read_text().replace('"n": 1', '"n": ' + "1" * 140_000))  # ValueError
    with pytest.raises(ModelFileError, match="not valid JSON"):
        load_model(p)


def test_model_file_not_utf8_or_complex(tmp_path: Path) -> None:
    p, data = _model_text(tmp_path)
    p.write_bytes(b'{"format": "\xff"}')
    with pytest.raises(ModelFileError, match="UTF-8"):
        load_model(p)
    data["A"] = [["1j"]]
    p.write_text(json.dumps(data))
    with pytest.raises(ModelFileError, match="matrix A"):
        load_model(p)


@pytest.mark.parametrize("sig", ["SIGSEGV", "SIGBUS"])
def test_a_reader_killed_by_a_signal_is_a_named_error_whatever_the_parser_version(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, sig: str) -> None:
    # The fuzz cases above crash a given release of asammdf / scipy and stop crashing when
    # those get fixed; this one does not depend on any parser: a sitecustomize on the
    # child's PYTHONPATH kills the isolated reader with the signal at start-up, as a
    # crashing C parser would, and the caller must get a one-line RecordReadError.
    hook = tmp_path / "hook"
    hook.mkdir()
    (hook / "sitecustomize.py").write_text(
        f"import os, signal\nos.kill(os.getpid(), signal.{sig})\n", encoding="utf-8")
    p = tmp_path / "good.csv"
    write_record(p, REC)
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(
        x for x in (str(hook), os.environ.get("PYTHONPATH", "")) if x))
    with pytest.raises(RecordReadError, match=rf"the reader crashed \({sig}\)") as exc:
        read_record(p, isolate=True)
    assert "\n" not in str(exc.value) and "good.csv" in str(exc.value)
    monkeypatch.delenv("PYTHONPATH")
    assert read_record(p, isolate=True).fast["r"].size == REC.fast["r"].size  # child fine again

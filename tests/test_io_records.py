"""Record round trips (CSV, NPZ, .mat, MDF4) and input validation (issue 2)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vvtlab.io import EventChannel, Record, read_record, write_record

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
names = st.sampled_from(["r", "u", "rpm", "oil", "duty"])


@st.composite
def records(draw: st.DrawFn) -> Record:
    n = draw(st.integers(1, 40))
    chans = draw(st.lists(names, min_size=1, max_size=3, unique=True))
    fast = {c: np.array(draw(st.lists(finite, min_size=n, max_size=n))) for c in chans}
    events = {}
    if draw(st.booleans()):
        k = draw(st.integers(1, 15))
        gaps = draw(st.lists(st.floats(1e-4, 0.1), min_size=k, max_size=k))
        times = np.cumsum(gaps)
        vals = np.array(draw(st.lists(finite, min_size=k, max_size=k)))
        events["phase"] = EventChannel(times, vals)
    dt = draw(st.sampled_from([0.005, 0.001, 1.0, 0.1]))
    t0 = draw(st.sampled_from([0.0, 0.25, -1.0]))
    units = {c: "V" for c in chans[:1]}
    meta = {"rpm": "1500", "note": draw(st.text(max_size=10))}
    return Record(dt=dt, t0=t0, fast=fast, events=events, units=units, metadata=meta)


@pytest.mark.parametrize("ext", ["csv", "npz", "mat"])
@settings(max_examples=40, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(rec=records())
def test_round_trip_without_loss(tmp_path: Path, ext: str, rec: Record) -> None:
    path = tmp_path / f"rec.{ext}"
    write_record(path, rec)
    back = read_record(path, isolate=False)  # the readers themselves (isolation: see
    assert back == rec                       # test_hostile_inputs, one child per read)
    assert back.time.tolist() == rec.time.tolist()


def test_mdf4_round_trip(tmp_path: Path) -> None:
    pytest.importorskip("asammdf", reason="MDF4 needs the 'mdf' extra (asammdf)")
    rng = np.random.default_rng(1)
    rec = Record(dt=0.005, fast={"r": rng.normal(size=200), "u": rng.normal(size=200)},
                 events={"phase": EventChannel(np.arange(50) * 0.02 + 0.003, rng.normal(size=50))},
                 units={"r": "degCA", "u": "V", "phase": "degCA"}, metadata={"rpm": "1500"})
    write_record(tmp_path / "rec.mf4", rec)
    assert read_record(tmp_path / "rec.mf4") == rec


def test_mdf4_written_by_asammdf_is_read(tmp_path: Path) -> None:
    asammdf = pytest.importorskip("asammdf", reason="MDF4 needs the 'mdf' extra (asammdf)")
    t = np.arange(400) * 0.005
    te = np.arange(100) * 0.02 + 0.0011
    mdf = asammdf.MDF(version="4.10")
    mdf.append([asammdf.Signal(np.sin(t), t, name="duty", unit="V"),
                asammdf.Signal(np.cos(t), t, name="ref", unit="deg")])
    mdf.append([asammdf.Signal(2 * te, te, name="cam", unit="deg")])
    mdf.save(str(tmp_path / "bench.mf4"))
    mdf.close()
    # two uniform rasters (5 ms, 20 ms): the one with more channels, or dt=, or fast=
    rec = read_record(tmp_path / "bench.mf4")
    assert rec == read_record(tmp_path / "bench.mf4", dt=0.005)
    assert rec == read_record(tmp_path / "bench.mf4", fast="duty")
    assert rec.dt == 0.005 and rec.n_samples == 400
    with pytest.raises(ValueError, match=r"several uniform rasters.*5 ms: duty.*20 ms: cam"):
        read_record(tmp_path / "bench.mf4", channels=["duty", "cam"])
    np.testing.assert_array_equal(rec["duty"], np.sin(t))
    np.testing.assert_array_equal(rec.events["cam"].times, te)
    assert rec.units["cam"] == "deg"


def test_mat_v73_is_read_with_h5py(tmp_path: Path) -> None:
    h5py = pytest.importorskip("h5py", reason="MATLAB v7.3 files need h5py")
    path = tmp_path / "log73.mat"
    with h5py.File(path, "w", userblock_size=512) as fh:
        fh.create_dataset("t", data=(np.arange(10) * 0.005)[None, :])
        fh.create_dataset("u", data=np.arange(10.0)[None, :])
    with open(path, "r+b") as fh:  # the MATLAB 7.3 text header lives in the user block
        fh.write(b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created by vvtlab test".ljust(116))
        fh.seek(124)
        fh.write(b"\x00\x02IM")
    rec = read_record(path)
    assert rec.dt == pytest.approx(0.005) and rec["u"].tolist() == list(np.arange(10.0))


def test_daisy_files_read(shared_dir: Path) -> None:
    arm = read_record(shared_dir / "data" / "daisy" / "robot-arm.csv", dt=1.0)
    assert arm.n_samples == 1024 and set(arm.channels) == {"u", "y"}
    exch = read_record(shared_dir / "data" / "daisy" / "exchanger.csv", time_column="ts")
    assert exch.n_samples == 4000 and exch.dt == 1.0


# --------------------------------------------------------------------------- errors

def _csv(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "bad.csv"
    p.write_text(text)
    return p


def test_nan_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"column 'u'.*NaN"):
        read_record(_csv(tmp_path, "t,u\n0,1\n0.005,nan\n"))
    with pytest.raises(ValueError, match="NaN"):
        Record(dt=0.005, fast={"u": [1.0, np.nan]})


def test_non_increasing_times_are_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="not increasing"):
        read_record(_csv(tmp_path, "t,u\n0,1\n0.005,2\n0.005,3\n"))
    with pytest.raises(ValueError, match="strictly increasing"):
        EventChannel([0.0, 0.1, 0.1], [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="not uniform"):
        read_record(_csv(tmp_path, "t,u\n0,1\n0.005,2\n0.02,3\n"))


def test_length_mismatch_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="expected 3"):
        Record(dt=0.005, fast={"u": [1.0, 2.0, 3.0], "r": [1.0]})
    with pytest.raises(ValueError, match="empty cell"):
        read_record(_csv(tmp_path, "t,u,r\n0,1,1\n0.005,,2\n0.01,3,3\n"))
    with pytest.raises(ValueError, match="2 values but 3 times"):
        read_record(_csv(tmp_path, "t,u,y_t,y\n0,1,0.001,5\n0.005,2,0.002,6\n0.01,3,0.003,\n"))
    with pytest.raises(ValueError, match="fields"):
        read_record(_csv(tmp_path, "t,u\n0,1,2\n"))


def test_unknown_column_and_empty_file(tmp_path: Path) -> None:
    good = _csv(tmp_path, "t,u\n0,1\n0.005,2\n")
    with pytest.raises(KeyError, match="unknown column 'phase'"):
        read_record(good, channels=["phase"])
    with pytest.raises(KeyError, match="time column 'ts'"):
        read_record(good, time_column="ts")
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    with pytest.raises(ValueError, match="empty"):
        read_record(empty)
    with pytest.raises(ValueError, match="no data rows"):
        read_record(_csv(tmp_path, "t,u\n"))
    with pytest.raises(ValueError, match="pass dt="):
        read_record(_csv(tmp_path, "u\n1\n2\n"))
    with pytest.raises(FileNotFoundError):
        read_record(tmp_path / "missing.csv")
    with pytest.raises(ValueError, match="extension"):
        read_record(tmp_path / "x.xlsx")


def test_failed_write_leaves_no_file(tmp_path: Path) -> None:
    rec = Record(dt=0.005, fast={"bad name": [1.0, 2.0]})
    with pytest.raises(ValueError, match="MATLAB variable"):
        write_record(tmp_path / "x.mat", rec)
    assert list(tmp_path.iterdir()) == []
    # an existing file is not clobbered by a failed write
    (tmp_path / "x.mat").write_bytes(b"old")
    with pytest.raises(ValueError):
        write_record(tmp_path / "x.mat", rec)
    assert (tmp_path / "x.mat").read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["x.mat"]


def test_reserved_names() -> None:
    with pytest.raises(ValueError, match="reserved"):
        Record(dt=0.005, fast={"u_t": [1.0]})
    with pytest.raises(ValueError, match="dt"):
        Record(dt=0.0, fast={"u": [1.0]})


def test_csv_header_is_json_and_columns_are_plain(tmp_path: Path) -> None:
    rec = Record(dt=0.005, fast={"r": [1.0, 2.0]},
                 events={"phase": EventChannel([0.001], [3.0])})
    write_record(tmp_path / "a.csv", rec)
    lines = (tmp_path / "a.csv").read_text().splitlines()
    assert json.loads(lines[0][1:])["dt"] == 0.005
    assert lines[1] == "t,r,phase_t,phase"
    assert lines[3] == "0.005,2.0,,"

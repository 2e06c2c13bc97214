"""Bench logs in (issue 11, item 1): MDF4 as a calibration tool writes it, CSV from a
European PC, Parquet; read by channel name and identified from the CLI."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from vvtlab.io import EventChannel, Record, RecordReadError, read_record, write_record

T0 = 1234.5  # the log starts mid-measurement
DT = 0.005
PHASE = "VVT_phiCamInAct\\ETKC:1"
SETPOINT = "VVT_phiCamSetpoint\\ETKC:1"
DUTY = "VVT_dcCtlOut\\ETKC:1"
SPEED = "Epm_nEng\\ETKC:1"
CHANNELS = {"r": SETPOINT, "u": DUTY, "phase": f"{PHASE}@crank", "rpm": SPEED, "oil": "TOil_t"}


@pytest.fixture(scope="module")
def experiment() -> Record:
    """A closed-loop PRBS run on the HIL model (thesis §3.6.1 setting), shifted to T0."""
    import vvtlab as v
    from vvtlab.plants import make_plant

    r = v.inverse_prbs(8, amplitude=12.0, periods=3)
    run = v.simulate(make_plant("hil"), 0.5, r, duration=r.size * DT, dt=DT, rpm=1500.0,
                     rng=1).to_record()
    ph = run.events["phase"]
    return Record(dt=DT, t0=T0, fast={k: run.fast[k] for k in ("r", "u", "rpm")},
                  events={"phase": EventChannel(ph.times + T0, ph.values)},
                  units={"r": "degCA", "u": "V", "rpm": "rpm", "phase": "degCA"})


def _bench_mdf(path: Path, rec: Record, rng: np.random.Generator) -> None:
    """The run as INCA logs it: 5 ms (jittered), crank-synchronous, 1 ms and 100 ms groups."""
    from asammdf import MDF, Signal

    n = rec.n_samples
    t5 = rec.time + rng.uniform(-20e-6, 20e-6, n)  # ±20 µs task jitter
    raw_speed = np.round(rec["rpm"] / 0.5).astype(np.int16)  # int16, phys = 0.5 * raw
    mdf = MDF(version="4.10")
    mdf.append([Signal(rec["r"], t5, name=SETPOINT, unit="degCA"),
                Signal(rec["u"], t5, name=DUTY, unit="V"),
                Signal(raw_speed, t5, name=SPEED, unit="rpm",
                       conversion={"a": 0.5, "b": 0.0}),
                Signal(90.0 + 0.1 * rng.standard_normal(n), t5, name="TOil_t", unit="degC")],
               comment="5ms")
    ph = rec.events["phase"]
    mdf.append([Signal(ph.values, ph.times, name=PHASE, unit="degCA")], comment="crank")
    t1 = T0 + np.arange(5 * n) * 0.001
    current = np.sin(t1)
    current[17] = np.nan  # a sensor drop-out in a channel nobody asked for
    mdf.append([Signal(current, t1, name="VVT_iSol\\ETKC:1", unit="A"),
                Signal(14.0 + 0.0 * t1, t1, name="Bat_u\\ETKC:1", unit="V")], comment="1ms")
    t100 = T0 + np.arange(n // 20) * 0.1
    mdf.append([Signal(np.interp(t100, ph.times, ph.values), t100, name=PHASE, unit="degCA"),
                Signal(np.array([b"P1234-V07"] * t100.size), t100, name="ECU_swVersion",
                       encoding="utf-8")], comment="100ms")
    mdf.save(str(path), overwrite=True)
    mdf.close()


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory, experiment: Record) -> dict[str, Path]:
    pytest.importorskip("asammdf", reason="MDF4 needs the 'mdf' extra (asammdf)")
    d = tmp_path_factory.mktemp("bench")
    clean = write_record(d / "clean.mf4", experiment)
    bench = d / "bench.mf4"
    _bench_mdf(bench, experiment, np.random.default_rng(11))
    return {"clean": clean, "bench": bench}


def test_bench_mdf_reads_to_the_clean_record(files: dict[str, Path], experiment: Record) -> None:
    rec = read_record(files["bench"], channels=CHANNELS, fast="r")
    assert (rec.dt, rec.t0, rec.n_samples) == (DT, T0, experiment.n_samples)
    for name in ("r", "u", "rpm"):  # the int16 speed comes out in rpm (linear conversion)
        np.testing.assert_array_equal(rec.fast[name], experiment.fast[name])
    assert rec.events["phase"] == experiment.events["phase"]
    assert set(rec.fast) == {"r", "u", "rpm", "oil"}  # the '_t' channel, under its alias
    assert rec.units["rpm"] == "rpm" and rec.units["oil"] == "degC"
    dev = float(rec.metadata["snap_max_s"])
    assert 15e-6 < dev <= 20e-6 + 1e-9  # the jitter, snapped away and kept
    assert "largest deviation" in repr(rec) and f"{dev * 1e6:.3g} µs" in repr(rec)
    assert json.loads(rec.metadata["source_channels"])["phase"] == f"{PHASE}@crank"
    # the same by dt, by group index, and in the isolated reader
    by_index = {**CHANNELS, "phase": f"{PHASE}@1"}
    again = read_record(files["bench"], channels=by_index, dt=DT, isolate=False)
    assert Record(dt=again.dt, t0=again.t0, fast=again.fast, events=again.events,
                  units=again.units, metadata=rec.metadata) == rec


def test_a_1ms_raster_is_an_event_channel_unless_asked(files: dict[str, Path]) -> None:
    with pytest.raises(RecordReadError, match=r"several uniform rasters.*5 ms.*1ms.*pass fast="):
        read_record(files["bench"], channels={"r": SETPOINT, "ubat": "Bat_u"})
    with pytest.raises(RecordReadError, match=r"channel 'VVT_iSol\\ETKC:1@1ms': NaN .*"
                                              r"sample 17") as exc:
        read_record(files["bench"], channels={"r": SETPOINT, "i": "VVT_iSol\\ETKC:1@1ms"},
                    dt=DT)
    assert str(files["bench"]) in str(exc.value)
    chans = {"r": SETPOINT, "ubat": "Bat_u", "phase100": f"{PHASE}@100ms"}
    rec = read_record(files["bench"], channels=chans, dt=DT)
    assert list(rec.fast) == ["r"] and list(rec.events) == ["ubat", "phase100"]
    assert rec.metadata["snap_max_s"]
    asked = read_record(files["bench"], channels=chans, fast="ubat")
    assert (asked.dt, list(asked.fast), list(asked.events)) == (0.001, ["ubat"],
                                                                ["r", "phase100"])
    assert "snap_max_s" not in asked.metadata  # the 1 ms stamps are on their grid


def test_bench_mdf_errors_name_the_channel_and_the_file(files: dict[str, Path]) -> None:
    p = files["bench"]
    with pytest.raises(RecordReadError, match=r"'VVT_phiCamInAct\\ETKC:1' is in several "
                                              r"groups: group 1 'crank', group 3 '100ms'"):
        read_record(p, channels={"phase": PHASE}, dt=DT)
    with pytest.raises(RecordReadError, match=r"'ECU_swVersion'.*holds text"):
        read_record(p, channels={"v": "ECU_swVersion"}, dt=DT)
    with pytest.raises(RecordReadError, match=r"'TOil_t' is reserved.*channels=\{'toil'"):
        read_record(p, channels=["TOil_t"], dt=DT)
    with pytest.raises(KeyError, match="unknown channel 'VVT_nope'"):
        read_record(p, channels={"x": "VVT_nope"})
    with pytest.raises(KeyError, match="not in group '5ms'"):
        read_record(p, channels={"x": f"{PHASE}@5ms"})
    with pytest.raises(RecordReadError, match="'TOil_t' is reserved") as exc:
        read_record(p)  # every channel: the first problem is named, nothing dropped silently
    assert str(p) in str(exc.value) and "(mdf reader)" in str(exc.value)


def test_identified_from_the_cli_like_the_clean_file(files: dict[str, Path], tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    import control

    from vvtlab.cli import main
    from vvtlab.io import load_model

    common = ["--input", "r", "--output", "phase", "--dt", str(DT), "--setup", "controller",
              "--controller", "P:0.5", "--markov", "30", "--order", "2", "--prbs-order", "8"]
    assert main(["identify", str(files["clean"]), *common, "-o",
                 str(tmp_path / "clean.json")]) == 0, capsys.readouterr().err
    capsys.readouterr()
    chans = [a for k, v in CHANNELS.items() for a in ("--channel", f"{k}={v}")]
    assert main(["identify", str(files["bench"]), *common, *chans, "--fast", "r", "-o",
                 str(tmp_path / "bench.json")]) == 0, capsys.readouterr().err
    out = capsys.readouterr().out
    assert "snapped to the 5 ms grid (largest deviation" in out
    g_clean, g_bench = load_model(tmp_path / "clean.json"), load_model(tmp_path / "bench.json")
    assert g_bench.input_labels == g_clean.input_labels and g_bench.nstates == g_clean.nstates
    # invariants: Markov parameters and the frequency response, not state coordinates
    k = np.arange(40)
    m_clean = control.impulse_response(g_clean, T=k * DT).outputs
    m_bench = control.impulse_response(g_bench, T=k * DT).outputs
    np.testing.assert_allclose(m_bench, m_clean, rtol=0, atol=1e-9)
    w = np.logspace(-1, np.log10(np.pi / DT), 50)
    np.testing.assert_allclose(g_bench(np.exp(1j * w * DT)), g_clean(np.exp(1j * w * DT)),
                               rtol=1e-9, atol=1e-12)


# ----------------------------------------------------------------------------- CSV

def _table(rec: Record) -> list[list[str]]:
    """A foreign CSV's rows (no vvtlab header): t, fast channels, event pairs."""
    ev = rec.events["phase"]
    rows = [["t", *rec.fast, "phase_t", "phase"]]
    for i in range(rec.n_samples):
        cells = [repr(float(rec.time[i])), *(repr(float(v[i])) for v in rec.fast.values())]
        cells += [repr(float(ev.times[i])), repr(float(ev.values[i]))] if i < len(ev) \
            else ["", ""]
        rows.append(cells)
    return rows


def _write(path: Path, rows: list[list[str]], *, sep: str = ",", decimal: str = ".",
           newline: str = "\n", bom: bool = False) -> Path:
    text = newline.join(sep.join(c.replace(".", decimal) for c in r) for r in rows) + newline
    path.write_bytes((b"\xef\xbb\xbf" if bom else b"") + text.encode("utf-8"))
    return path


@pytest.fixture(scope="module")
def small() -> Record:
    rng = np.random.default_rng(5)
    n = 200
    return Record(dt=DT, t0=T0, fast={"r": rng.normal(size=n), "u": 1e3 * rng.normal(size=n)},
                  events={"phase": EventChannel(T0 + 0.0031 + 0.02 * np.arange(50),
                                                rng.normal(size=50))})


def test_european_csvs_read_like_the_clean_one(tmp_path: Path, small: Record) -> None:
    rows = _table(small)
    clean = read_record(_write(tmp_path / "clean.csv", rows))
    assert clean == small
    units = [rows[0], ["[s]", "[degCA]", "V", "s", "°CA"], *rows[1:]]
    variants = {
        "semicolon_comma.csv": _write(tmp_path / "a.csv", rows, sep=";", decimal=","),
        "tab.csv": _write(tmp_path / "b.csv", rows, sep="\t"),
        "units.csv": _write(tmp_path / "c.csv", units),
        "bom_crlf.csv": _write(tmp_path / "d.csv", rows, newline="\r\n", bom=True),
        "all.csv": _write(tmp_path / "e.csv", units, sep=";", decimal=",", newline="\r\n",
                          bom=True),
    }
    for name, p in variants.items():
        rec = read_record(p)
        bare = Record(dt=rec.dt, t0=rec.t0, fast=rec.fast, events=rec.events)
        assert bare == clean, name
    with_units = read_record(variants["all.csv"])
    assert dict(with_units.units) == {"r": "degCA", "u": "V", "phase": "°CA"}
    # the dialect can be given instead of detected
    given = read_record(variants["semicolon_comma.csv"], sep=";", decimal=",",
                        units_row=False)
    assert given == clean
    with pytest.raises(RecordReadError, match=r"line 2, column 't': '1234,5' is not a number"):
        read_record(variants["semicolon_comma.csv"], sep=";", decimal=".")


def test_csv_channels_aliases_and_jitter(tmp_path: Path, small: Record) -> None:
    rows = _table(small)
    rng = np.random.default_rng(3)
    for i in range(1, len(rows)):
        rows[i][0] = repr(float(rows[i][0]) + rng.uniform(-20e-6, 20e-6))
    rows[5][2] = "nan"  # an unrelated channel
    p = _write(tmp_path / "jitter.csv", rows)
    rec = read_record(p, channels={"ref": "r", "cam": "phase"})
    assert (rec.dt, rec.t0, list(rec.fast), list(rec.events)) == (DT, T0, ["ref"], ["cam"])
    np.testing.assert_array_equal(rec["ref"], small["r"])
    assert 10e-6 < float(rec.metadata["snap_max_s"]) <= 20e-6 + 1e-9
    with pytest.raises(RecordReadError, match=r"line 6, column 'u': NaN"):
        read_record(p)
    with pytest.raises(RecordReadError, match=r"not uniform|off the 5 ms grid"):
        read_record(p, channels=["r"], snap=0.001)


# ----------------------------------------------------------------------------- Parquet

def test_parquet_round_trip_and_foreign_frames(tmp_path: Path, small: Record) -> None:
    pytest.importorskip("pyarrow", reason="Parquet needs the 'parquet' extra (pyarrow)")
    rec = Record(dt=small.dt, t0=small.t0, fast=small.fast, events=small.events,
                 units={"r": "degCA"}, metadata={"rpm": "1500"})
    p = write_record(tmp_path / "run.parquet", rec)
    assert read_record(p) == rec == read_record(p, isolate=False)
    only = read_record(p, channels={"cam": "phase"}, isolate=False)
    assert list(only.events) == ["cam"] and only.events["cam"] == rec.events["phase"]
    # a frame from pandas, its time index a column 't'; a text column is skipped
    frame = rec.to_pandas()
    frame["note"] = "bench 3"
    frame.attrs = {}  # a foreign frame: no vvtlab attrs, the time index is read as 't'
    frame.to_parquet(tmp_path / "frame.parquet")
    back = read_record(tmp_path / "frame.parquet")
    assert (back.dt, back.t0, list(back.fast)) == (rec.dt, rec.t0, ["r", "u"])
    np.testing.assert_array_equal(back["u"], rec["u"])
    with pytest.raises(RecordReadError, match="column 'note' holds"):
        read_record(tmp_path / "frame.parquet", channels=["r", "note"])


# ----------------------------------------------------------------------------- CLI, isolation

def test_cli_metrics_and_simulate_read_aliased_channels(tmp_path: Path,
                                                        capsys: pytest.CaptureFixture[str]
                                                        ) -> None:
    from vvtlab.cli import main

    t = np.arange(400) * DT
    ref = np.where(t < 0.5, 0.0, 10.0)
    resp = np.where(t < 0.5, 0.0, 10.0 * (1 - np.exp(-(t - 0.5) / 0.05)))
    rows = [["t", "Sollwert", "Istwert", "Fehler_t"], ["s", "°KW", "°KW", "-"],
            *([repr(float(a)), repr(float(b)), repr(float(c)), "nan"]
              for a, b, c in zip(t, ref, resp, strict=True))]
    log = _write(tmp_path / "log.csv", rows, sep=";", decimal=",")
    args = ["metrics", str(log), "--channel", "r=Sollwert", "--channel", "y=Istwert",
            "--json"]
    assert main(args[:2]) == 2  # every column: the NaN column is named
    assert "column 'Fehler_t': NaN" in capsys.readouterr().err
    assert main(args) == 0, capsys.readouterr().err
    steps = json.loads(capsys.readouterr().out)["steps"]
    assert len(steps) == 1 and steps[0]["rise_time"] == pytest.approx(0.11, abs=0.006)
    out = tmp_path / "run.npz"
    assert main(["simulate", "--plant", "hil", "--gain", "0.5", "--reference",
                 f"file:{log}", "--channel", "r=Sollwert", "--duration", "2.0", "-o",
                 str(out)]) == 0, capsys.readouterr().err
    np.testing.assert_array_equal(read_record(out)["r"], ref)


def test_isolated_reader_takes_the_import_options(tmp_path: Path, small: Record) -> None:
    from vvtlab.io import read_record_isolated

    p = _write(tmp_path / "de.csv", _table(small), sep=";", decimal=",")
    opts = {"channels": {"ref": "r"}, "sep": ";", "decimal": ",", "snap": 0.1}
    assert read_record_isolated(p, **opts) == read_record(p, **opts, isolate=False)
    with pytest.raises(KeyError, match="unknown column 'nope'"):
        read_record_isolated(p, channels=["nope"])

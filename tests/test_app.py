"""Workbench logic without a browser: uploads, names, example, CLI options."""

from __future__ import annotations

import numpy as np
import pytest

from vvtlab.app import (
    IdentifySettings,
    UploadError,
    Workbench,
    example_file,
    generate_example_record,
    read_upload,
    safe_name,
)
from vvtlab.app._example import EXAMPLE_SETTINGS
from vvtlab.cli._main import main
from vvtlab.io import Record, read_record, write_record


def _csv_bytes(tmp_path, rec: Record) -> bytes:
    p = tmp_path / "src.csv"
    write_record(p, rec)
    return p.read_bytes()


def test_upload_round_trip_and_no_file_left(tmp_path):
    rec = Record(dt=0.005, fast={"r": np.arange(5.0), "u": np.ones(5)})
    work = tmp_path / "work"
    work.mkdir()
    got = read_upload(_csv_bytes(tmp_path, rec), "../../etc/passwd.csv", workdir=work)
    assert got == rec
    # the upload was staged under a server-chosen name and removed again
    assert list((work / ".uploads").iterdir()) == []
    assert not (tmp_path / "etc").exists()


@pytest.mark.parametrize("name", ["data.exe", "noext", "x.csv.sh", ""])
def test_upload_unknown_extension_refused(tmp_path, name):
    with pytest.raises(UploadError, match="expected one of"):
        read_upload(b"t,r\n0,1\n", name, workdir=tmp_path)


def test_upload_too_large_refused_before_writing(tmp_path):
    data = bytes(2048)
    with pytest.raises(UploadError, match=r"the file is 2\.0 kB, above the limit of 1\.0 kB"):
        read_upload(data, "big.csv", workdir=tmp_path, max_bytes=1000)
    assert not (tmp_path / ".uploads").exists()


@pytest.mark.parametrize(("name", "data"), [
    ("bad.csv", b"this is not,a record\n1,2,x\n"),
    ("bad.mat", b"\x00\x01garbage" * 100),
    ("bad.mf4", b"MDF     garbage" * 10),
    ("bad.npz", b"PK\x03\x04 not a zip"),
    ("empty.csv", b""),
])
def test_malformed_upload_gives_readable_error(tmp_path, name, data):
    with pytest.raises(UploadError) as info:
        read_upload(data, name, workdir=tmp_path)
    msg = str(info.value)
    assert "upload" in msg
    assert str(tmp_path) not in msg  # the server's staging path is not leaked
    assert not list(tmp_path.glob(".uploads/*"))  # nothing left behind


def test_safe_name_stays_a_bare_name():
    assert safe_name("../../x", default="m", suffix=".json") == "x.json"
    assert safe_name("/etc/passwd", default="m", suffix=".json") == "etc_passwd.json"
    assert safe_name("...", default="m", suffix=".json") == "m.json"
    assert safe_name("run 1.json", default="m", suffix=".json") == "run_1.json"
    assert "/" not in safe_name("a/b\\c", default="m", suffix=".c")


def test_example_is_simulated_reproducibly(tmp_path):
    # generated on first use into the working folder, identical on regeneration
    path = example_file(tmp_path)
    assert path.parent == tmp_path / "examples"
    shipped = read_record(path)
    assert shipped == generate_example_record()
    assert shipped.metadata["controller"] == EXAMPLE_SETTINGS["controller"]
    # 4 crank events per cycle at 1500 rpm: every 20 ms, 2.5 ms after a tick
    times = shipped.events["phase"].times
    assert np.allclose(np.diff(times), 0.02)
    assert np.isclose(times[0], 0.0025)
    # P = 0.5 loop: u = 0.5 (r - y_held) at every tick
    assert np.allclose(shipped["u"], 0.5 * (shipped["r"] - shipped["y"]))


def test_workbench_load_and_cli_command(tmp_path):
    wb = Workbench(tmp_path)
    with pytest.raises(ValueError, match="no record loaded"):
        wb.input_channels()
    wb.load_example()
    assert wb.input_channels()[:3] == ["r", "u", "rpm"]
    assert wb.output_channels()[0] == "phase"
    guess = wb.guess_settings()
    assert guess["setup"] == "controller" and guess["controller"] == "P:0.5"
    s = IdentifySettings(input="r", output="phase", markov=60, order=2, setup="controller",
                         controller="P:0.5", prbs_order=10)
    cmd = wb.cli_command(s, data="ex.csv", output="m.json")
    assert cmd == ("vvtlab identify ex.csv --input r --output phase --dt 0.005 "
                   "--markov 60 --order 2 --setup controller "
                   "--controller P:0.5 --prbs-order 10 -o m.json")
    with pytest.raises(ValueError, match="no identified model"):
        wb.save_model("m")


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"markov": 0}, "markov must be a positive integer"),
    ({"order": 60}, "order must be below"),
    ({"setup": "closed"}, "setup must be one of"),
    ({"method": "magic"}, "method must be one of"),
    ({"setup": "controller", "controller": None}, "controller: the 'controller' setup"),
    ({"setup": "general", "controller": "P:1"}, "needs the two excitations"),
    ({"input": "r1,r2"}, "setup takes one input channel"),
])
def test_settings_errors_name_the_argument(kwargs, match):
    base = {"input": "r", "output": "y", "markov": 60, "order": 2}
    base.update(kwargs)
    with pytest.raises(ValueError, match=match):
        IdentifySettings(**base)


def test_workbench_upload_error_keeps_previous_record(tmp_path):
    wb = Workbench(tmp_path)
    wb.load_example()
    before = wb.record
    with pytest.raises(UploadError):
        wb.load_upload(b"garbage", "x.csv")
    assert wb.record is before


def test_controller_spec_matches_the_cli():
    import control

    from vvtlab.app._backend import parse_controller
    from vvtlab.cli._identify import parse_controller as cli_parse

    assert parse_controller("P:0.5") == cli_parse("P:0.5") == 0.5
    a, b = parse_controller("PI:0.2,0.1"), cli_parse("PI:0.2,0.1")
    assert isinstance(a, control.TransferFunction) and isinstance(b, control.TransferFunction)
    assert np.array_equal(a.num[0][0], b.num[0][0]) and np.array_equal(a.den[0][0], b.den[0][0])
    with pytest.raises(ValueError, match="controller must be"):
        parse_controller("PID:1")


def test_cli_app_bad_arguments_exit_2(capsys, tmp_path):
    assert main(["app", "--port", "0"]) == 2
    assert "--port" in capsys.readouterr().err
    assert main(["app", "--max-upload-mb", "-1"]) == 2
    assert "--max-upload-mb" in capsys.readouterr().err
    assert main(["app", "--workdir", str(tmp_path / "missing")]) == 2
    assert "workdir does not exist" in capsys.readouterr().err


def test_dropper_refuses_oversized_upload_server_side():
    # a client that skips the browser's size check is cut off once its chunks pass the limit
    from types import SimpleNamespace

    pn = pytest.importorskip("panel")
    from vvtlab.app._ui import _limited_dropper

    refused: list[tuple[str, int]] = []
    d = _limited_dropper(pn)(max_bytes=10, on_refused=lambda n, s: refused.append((n, s)))

    def ev(chunk: int, total: int, data: bytes) -> SimpleNamespace:
        return SimpleNamespace(event_name="upload_event", data={
            "name": "a.csv", "chunk": chunk, "total_chunks": total, "data": data,
            "type": "application/octet-stream"})

    for k in (1, 2, 3):
        d._process_event(ev(k, 3, b"x" * 6))
    assert refused == [("a.csv", 12)]
    assert d.value == {} and d._file_buffer == {}
    d._process_event(ev(1, 1, b"t,r\n"))  # a small file afterwards is accepted
    assert d.value == {"a.csv": b"t,r\n"}


@pytest.mark.parametrize("suffix", [".csv", ".npz", ".mat", ".mf4"])
def test_upload_each_record_format(tmp_path, suffix):
    if suffix == ".mf4":
        pytest.importorskip("asammdf", reason="MDF4 needs the mdf extra (asammdf)")
    from vvtlab.io import EventChannel

    rec = Record(dt=0.005, fast={"r": np.arange(8.0), "u": np.linspace(0, 1, 8)},
                 events={"phase": EventChannel([0.0025, 0.0225], [1.0, 2.0])})
    src = tmp_path / f"src{suffix}"
    write_record(src, rec)
    work = tmp_path / "work"
    work.mkdir()
    got = read_upload(src.read_bytes(), f"bench run{suffix}", workdir=work)
    assert np.array_equal(got["r"], rec["r"]) and np.array_equal(got["phase"], rec["phase"])
    assert np.array_equal(got.sample_times("phase"), rec.sample_times("phase"))
    assert not list(work.glob(".uploads/*"))


def test_workbench_flow_matches_cli_in_process(tmp_path, capsys):
    # the same chain the browser test drives, without a browser (fast)
    import control

    from vvtlab.io import load_model

    wb = Workbench(tmp_path)
    wb.load_example()
    s = IdentifySettings(input="r", output="phase", markov=60, order=2, setup="controller",
                         controller="P:0.5", prbs_order=10)
    wb.identify(s)
    saved = wb.save_model("../../escape")
    assert saved == tmp_path / "models" / "escape.json"
    cli = tmp_path / "cli.json"
    data = tmp_path / "examples" / "hil-1500rpm-prbs.csv"
    argv = wb.cli_command(s, data=str(data), output=str(cli)).split()[1:]
    assert main(argv) == 0, capsys.readouterr().err
    a, b = load_model(saved), load_model(cli)
    for name in ("A", "B", "C", "D"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    # HIL plant (3.25) has DC gain 1; the identified plant lumps the sampling delay
    assert abs(float(control.dcgain(a)) - 1.0) < 0.05
    view = wb.design_controller("OCC", {"ybar": "5", "W": 1.0, "V": 0.01, "R": "1,20",
                                        "integrator": "multi-input", "step": 10.0,
                                        "bench": "hil", "rpm": 1500.0})
    assert "converged" in view.summary
    # the identified model predicts the bench it was identified on: same level at the end
    # (within the 0.1 °CA resolution) and a small mean gap over the step
    assert view.model[-1] > 9.0
    assert abs(view.model[-1] - view.bench[-1]) < 0.15
    assert float(np.mean(np.abs(view.model - view.bench))) < 0.25
    kj = wb.export_controller("k", "JSON")
    kc = wb.export_controller("k", "C")
    assert kj.parent == kc.parent == tmp_path / "controllers"
    assert load_model(kj).dt == 0.005 and "vvt_ctrl" in kc.read_text()


def test_create_app_builds_without_a_server(tmp_path):
    pytest.importorskip("panel")
    from vvtlab.app import create_app

    layout = create_app(tmp_path)
    assert hasattr(layout, "servable")  # a Panel layout: the same page in Jupyter


def test_upload_real_daisy_csv_with_its_own_time_column(tmp_path, shared_dir):
    # measured data (DaISy heat exchanger, KU Leuven): time column 'ts', input q, output th
    data = (shared_dir / "data" / "daisy" / "exchanger.csv").read_bytes()
    wb = Workbench(tmp_path)
    with pytest.raises(UploadError, match="no time column"):
        wb.load_upload(data, "exchanger.csv")
    rec = wb.load_upload(data, "exchanger.csv", time_column="ts")
    assert rec.dt == 1.0 and rec.n_samples == 4000
    guess = wb.guess_settings()
    assert (guess["input"], guess["output"], guess["setup"]) == ("q", "th", "open-loop")


def test_identification_runs_off_the_event_loop_with_progress(tmp_path):
    # "never freezes": while the page's identification runs, the server's event
    # loop keeps serving (here: a ticker coroutine) and the progress bar is shown
    import asyncio

    pytest.importorskip("panel")
    from vvtlab.app._ui import WorkbenchUI

    ui = WorkbenchUI(Workbench(tmp_path))
    ui.bench.load_example()
    ui._record_loaded()
    assert ui.order_slider.value == 2 and ui.output_sel.value == "phase"
    seen = {"ticks": 0, "progress": False}
    done = asyncio.Event()

    async def ticker() -> None:
        while not done.is_set():
            seen["ticks"] += 1
            seen["progress"] |= bool(ui.progress.visible and ui.progress.active)
            await asyncio.sleep(0.005)

    async def run() -> None:
        task = asyncio.create_task(ticker())
        await asyncio.sleep(0)
        await ui._on_identify()
        done.set()
        await task

    asyncio.run(run())
    assert "Identified: order 2" in ui.status.object
    assert seen["progress"] and seen["ticks"] >= 5
    assert not ui.progress.visible  # hidden again afterwards
    assert "2 states" in ui.model_info.object and not ui.save_button.disabled

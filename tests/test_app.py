"""Workbench logic without a browser: uploads, names, example, CLI options."""

from __future__ import annotations

import html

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
    ({"markov": 0}, "markov must be an integer >= 1"),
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


@pytest.mark.parametrize("spec", ["P:0.5", "PI:0.2,0.1", "pi:kp=0.2,ki=0.1", "PID:1"])
def test_cli_and_app_read_a_controller_spec_alike(tmp_path, monkeypatch, spec):
    """Both faces hand the spec to vvtlab.design.parse_controller and pass on its result."""
    import control

    import vvtlab.design
    import vvtlab.identification
    from vvtlab.app._backend import identify
    from vvtlab.cli._identify import parse_controller as cli_parse
    from vvtlab.cli._main import CliError

    real, seen = vvtlab.design.parse_controller, []
    monkeypatch.setattr(vvtlab.design, "parse_controller",
                        lambda s, **kw: seen.append(s) or real(s, **kw))
    got = {}

    def fake_identify(*_a, controller=None, **_k):
        got["controller"] = controller
        raise LookupError("stop here")

    monkeypatch.setattr(vvtlab.identification, "identify", fake_identify)
    wb = Workbench(tmp_path)
    wb.load_example()
    settings = IdentifySettings(input="r", output="phase", markov=60, order=2,
                                setup="controller", controller=spec)
    if spec == "PID:1":  # one message, the CLI adding only its argument name and the file
        with pytest.raises(ValueError, match="controller must be P:KP") as app_err:
            identify(wb.record, settings)
        with pytest.raises(CliError, match="--controller must be P:KP") as cli_err:
            cli_parse(spec)
        assert str(cli_err.value).startswith("--" + str(app_err.value))
        assert seen == [spec, spec]
        return
    with pytest.raises(LookupError):
        identify(wb.record, settings)
    cli_k, app_k = cli_parse(spec), got["controller"]
    assert seen == [spec, spec]
    assert type(cli_k) is type(app_k)
    if isinstance(cli_k, control.TransferFunction):
        assert np.array_equal(cli_k.num[0][0], app_k.num[0][0])
        assert np.array_equal(cli_k.den[0][0], app_k.den[0][0])
        assert np.array_equal(cli_k.num[0][0], [0.2, 0.1])  # kp + ki/s, kp = 0.2, ki = 0.1
    else:
        assert cli_k == app_k == 0.5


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
    from vvtlab.app._dropper import limited_dropper

    refused: list[tuple[str, int]] = []
    d = limited_dropper(pn)(max_bytes=10, on_refused=lambda n, s: refused.append((n, s)))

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
    # the same metadata (vvtlab.identification.identification_metadata) but for who wrote
    # the file and where the data came from
    from vvtlab.io import load_model_metadata

    ma, mb = load_model_metadata(saved), load_model_metadata(cli)
    assert ma.pop("created_by").startswith("vvtlab app")
    assert mb.pop("created_by").startswith("vvtlab identify")
    assert (ma.pop("data"), mb.pop("data")) == (wb.source, str(data))
    assert ma == mb
    # the plant u (V) -> phase (°CA), labelled after the channels as the CLI does
    assert ma["controller"] == "P:0.5" and ma["units"] == {"inputs": ["V"],
                                                           "outputs": ["degCA"]}
    # HIL plant (3.25) has DC gain 1; the identified plant lumps the sampling delay
    assert abs(float(control.dcgain(a)) - 1.0) < 0.05
    # Ȳ = 6 (the page's default): Ȳ = 5 sits within 10 % of this identified plant's OCC
    # floor (q ~ 1600) and that design destabilises the bench; 5.5 already tracks.
    view = wb.design_controller("OCC", {"ybar": "6", "W": 1.0, "V": 0.01, "R": "1,20",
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
    # the C prefix follows the file name (issue 20: two exports link into one binary)
    assert load_model(kj).dt == 0.005 and "void k_init(" in kc.read_text()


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


# ---- issue 15: any record read_record reads loads; errors on the page ------------------

def write_foreign_record(path, rec: Record) -> None:
    """Write ``rec`` as a file from elsewhere would be: no vvtlab header or metadata.

    ``.csv``: vvtlab's CSV with its ``#`` header line removed; ``.mf4``: written with
    asammdf directly (fast channels in one group, each event channel on its own times);
    ``.mat``: ``scipy.io.savemat`` of the columns ``t``, fast channels, ``NAME``/``NAME_t``.
    """
    from pathlib import Path

    path = Path(path)
    if path.suffix == ".csv":
        write_record(path, rec)
        lines = path.read_text().splitlines(keepends=True)
        assert lines[0].startswith("# ")
        path.write_text("".join(lines[1:]))
    elif path.suffix == ".mf4":
        from asammdf import MDF, Signal

        mdf = MDF(version="4.10")
        mdf.append([Signal(samples=v, timestamps=rec.time, name=n) for n, v in rec.fast.items()])
        for n, ch in rec.events.items():
            mdf.append([Signal(samples=ch.values, timestamps=ch.times, name=n)])
        mdf.save(str(path), overwrite=True)
        mdf.close()
    elif path.suffix == ".mat":
        import scipy.io

        cols = {"t": rec.time, **rec.fast}
        for n, ch in rec.events.items():
            cols[n], cols[f"{n}_t"] = ch.values, ch.times
        scipy.io.savemat(str(path), cols, oned_as="column")
    else:  # pragma: no cover - a test's typo
        raise ValueError(path.suffix)


@pytest.fixture(scope="module")
def example_record() -> Record:
    return generate_example_record()


def _ui(tmp_path):
    pytest.importorskip("panel")
    from vvtlab.app._ui import WorkbenchUI

    return WorkbenchUI(Workbench(tmp_path))


def _identify(ui) -> None:
    import asyncio

    asyncio.run(ui._on_identify())


@pytest.mark.parametrize("suffix", [".csv", ".mf4", ".mat"])
def test_record_without_vvtlab_metadata_loads_and_identifies(tmp_path, example_record, suffix):
    # the KeyError 'bench' of issue 15: the page stayed on "Reading the upload ..."
    if suffix == ".mf4":
        pytest.importorskip("asammdf", reason="MDF4 needs the mdf extra (asammdf)")
    src = tmp_path / f"bench log{suffix}"
    write_foreign_record(src, example_record)
    ui = _ui(tmp_path)
    ui.bench.load_upload(src.read_bytes(), src.name)
    assert ui.bench.record.metadata == {}  # really a file without vvtlab's header
    ui._record_loaded()
    assert ui.status.alert_type == "success", ui.status.object
    assert "does not say how it was recorded" in ui.status.object
    # channel lists, record plot, and the open-loop default left to the user
    assert ui.input_sel.value == "r" and ui.output_sel.value == "phase"
    assert ui.setup_sel.value == "open-loop" and ui.controller_in.value == ""
    assert len(ui.record_src.data["y"]) == example_record.n_samples
    assert np.array_equal(ui.record_src2.data["y"], example_record["phase"])
    _identify(ui)
    assert ui.status.object.startswith("Identified: order 2"), ui.status.object
    assert ui.bode_mag.title.text.startswith("Bode magnitude, plant: r → phase")


def test_odd_metadata_and_event_only_records_load(tmp_path):
    from vvtlab.io import EventChannel

    ui = _ui(tmp_path)
    odd = {"bench": "no-such-bench", "rpm": "fast", "prbs_order": "x", "controller": " ",
           "quantization_degCA": "fine"}
    ui.bench.record = Record(dt=0.005, fast={"r": np.arange(8.0), "y": np.ones(8)},
                             metadata=odd)
    ui._record_loaded()
    assert ui.status.alert_type == "success", ui.status.object
    assert ui.bench_sel.value == "" and ui.rpm_in.value == 1500.0 and ui.prbs_in.value == 0
    assert ui.setup_sel.value == "open-loop"
    # a record of event channels only: loads and says why it cannot be identified
    ui.bench.record = Record(dt=0.005, fast={},
                             events={"phase": EventChannel([0.0, 0.02], [1.0, 2.0])})
    ui._record_loaded()
    assert ui.status.alert_type == "warning" and "no fast" in ui.status.object
    assert list(ui.record_src2.data["y"]) == [1.0, 2.0]


def test_backend_error_is_the_cli_message_and_the_page_keeps_working(tmp_path, capsys,
                                                                     example_record):
    # 40 rows of the example: the record reads, identification refuses it
    src = tmp_path / "short.csv"
    write_foreign_record(src, Record(dt=example_record.dt,
                                     fast={n: v[:40] for n, v in example_record.fast.items()},
                                     events={}))
    ui = _ui(tmp_path)
    ui.bench.load_upload(src.read_bytes(), src.name)
    ui._record_loaded()
    ui.output_sel.value = "y"
    _identify(ui)
    page = ui.status.object
    assert ui.status.alert_type == "danger"
    argv = ["identify", str(src), "--input", "r", "--output", "y", "--dt", "0.005",
            "--markov", "60", "--order", "2", "--setup", "open-loop",
            "-o", str(tmp_path / "m.json")]
    assert main(argv) == 2
    cli = capsys.readouterr().err.strip()
    assert cli.startswith("vvtlab identify: error: ")
    assert html.unescape(page) == "identification failed: " + cli.split(": error: ", 1)[1]
    # the next action on the same page works
    ui.bench.load_example()
    ui._record_loaded()
    _identify(ui)
    assert ui.status.object.startswith("Identified: order 2")


def test_unexpected_exceptions_are_shown_not_raised(tmp_path, monkeypatch):
    import asyncio

    ui = _ui(tmp_path)
    ui.bench.load_example()
    ui._record_loaded()

    def boom(*_a, **_k):
        raise RuntimeError("solver\nexploded")

    monkeypatch.setattr(ui.bench, "compute_identification", boom)
    _identify(ui)
    assert ui.status.object == "identification failed: RuntimeError: solver exploded"
    monkeypatch.setattr(ui.bench, "record_summary", boom)  # fails in the next-tick step
    asyncio.run(ui._on_example())
    assert ui.status.object == "could not show the record: RuntimeError: solver exploded"
    monkeypatch.undo()
    asyncio.run(ui._on_example())
    assert ui.status.object.startswith("Loaded example")


def test_headings_say_what_is_plotted_and_the_bode_legend_is_outside(tmp_path):
    ui = _ui(tmp_path)
    ui.bench.load_example()
    ui._record_loaded()
    assert ui.setup_sel.value == "controller"  # guessed from the example's metadata
    _identify(ui)
    assert ui.bode_mag.title.text.startswith("Bode magnitude, closed loop H: r → phase")
    assert "closed loop H: r → phase" in ui.fit_fig.title.text
    assert "charts above show the closed loop H" in ui.model_info.object
    legends = [m for m in ui.bode_mag.below if type(m).__name__ == "Legend"]
    assert len(legends) == 1 and len(legends[0].items) == 2
    assert not [m for m in ui.bode_mag.center if type(m).__name__ == "Legend"]


def test_example_pi_defaults_track_the_step(tmp_path):
    # the page's PI defaults for the example (HIL, DC gain 1 °CA/V) reach a 10 °CA step;
    # the thesis's bench PI (3.28) offered for hydraulic-bench records does not here
    import control

    from vvtlab.app._session import PI_DEFAULTS
    from vvtlab.design import pi_controller, thesis_baseline

    ui = _ui(tmp_path)
    ui.bench.load_example()
    ui._record_loaded()
    _identify(ui)
    assert (ui.kp_in.value, ui.ki_in.value) == PI_DEFAULTS["hil"]
    opts = {"kp": ui.kp_in.value, "ki": ui.ki_in.value, "step": 10.0, "bench": "hil",
            "rpm": 1500.0}
    view = ui.bench.design_controller("PI", opts)
    t = view.time
    late = t >= 1.5  # step at 0.5 s; within 1 °CA of the target from 1 s after it
    assert np.all(np.abs(view.bench[late] - 10.0) <= 1.0)
    assert np.all(np.abs(view.model[late] - 10.0) <= 1.0)
    assert float(np.max(view.bench)) < 11.0  # and no large overshoot
    weak = ui.bench.design_controller("PI", {**opts, "kp": 0.2, "ki": 0.1})
    assert float(weak.bench[-1]) < 5.0  # (3.28) on this bench: 3 of 10 °CA after 3 s
    # and the page's metrics say so (measured against the reference, issue 15)
    assert "not settled" in weak.summary and "not settled" not in view.summary
    # hydraulic-bench records get (3.28) itself
    f = np.array([0.1, 1.0, 10.0])
    a = control.frequency_response(pi_controller(*PI_DEFAULTS["hydraulic-bench"]), 2 * np.pi * f)
    b = control.frequency_response(thesis_baseline("3.28"), 2 * np.pi * f)
    assert np.allclose(a.complex, b.complex)


def test_a_fresh_page_builds_no_chart_until_a_record_is_loaded(tmp_path):
    # the load point of issue 16: a page load is cheap because it holds only step 1
    pytest.importorskip("panel")
    from bokeh.document import Document
    from bokeh.models import Plot

    from vvtlab.app._ui import WorkbenchUI

    ui = WorkbenchUI(Workbench(tmp_path))
    doc = Document()
    ui.layout().server_doc(doc)
    assert not [m for m in doc.models if isinstance(m, Plot)]
    ui.bench.load_example()
    ui._record_loaded()
    assert len([m for m in doc.models if isinstance(m, Plot)]) == 6  # record, sv, bode x2, ...


# ---- issue 16: saved names never overwrite; staged uploads always removed ------------------

def _identified(tmp_path) -> Workbench:
    wb = Workbench(tmp_path)
    wb.load_example()
    wb.identify(IdentifySettings(input="r", output="phase", markov=20, order=2,
                                 setup="controller", controller="P:0.5", prbs_order=10))
    return wb


def test_names_that_sanitize_alike_get_distinct_files(tmp_path):
    from vvtlab.io import load_model_metadata

    wb = _identified(tmp_path)
    a = wb.save_model("a/b")
    b = wb.save_model("a\0b")
    assert (a.name, b.name) == ("a_b.json", "a_b-2.json")
    empty, dot, dotdot = wb.save_model(""), wb.save_model("."), wb.save_model("..")
    assert [p.name for p in (empty, dot, dotdot)] == ["model.json", "model-2.json",
                                                       "model-3.json"]
    paths = [a, b, empty, dot, dotdot]
    assert all(p.parent == tmp_path / "models" for p in paths)
    assert len({load_model_metadata(p)["output"] for p in paths}) == 1  # all real models
    assert sorted(p.name for p in (tmp_path / "models").iterdir()) == sorted(
        p.name for p in paths)
    # saving again under the same text updates that file, nothing else
    assert wb.save_model("a/b") == a and len(list((tmp_path / "models").iterdir())) == 5


def test_another_session_never_overwrites_and_unicode_is_kept(tmp_path):
    first = _identified(tmp_path).save_model("Öl-Messung été")
    before = first.read_bytes()
    assert first.name == "Öl-Messung_été.json"
    second = _identified(tmp_path).save_model("Öl-Messung été")  # a new page, same text
    assert second.name == "Öl-Messung_été-2.json"
    assert first.read_bytes() == before
    assert safe_name("Ωμέγα/日本", default="m", suffix=".c") == "Ωμέγα_日本.c"
    long = safe_name("é" * 200, default="m", suffix=".json")
    assert len(long.encode()) <= 130 and long.endswith(".json")


def test_controller_exports_never_overwrite(tmp_path):
    wb = _identified(tmp_path)
    wb.design_controller("PI", {"kp": 0.5, "ki": 10.0, "step": 10.0})
    c1 = wb.export_controller("k/1", "C")
    c2 = wb.export_controller("k:1", "C")
    j1 = wb.export_controller("k/1", "JSON")
    assert (c1.name, c2.name, j1.name) == ("k_1.c", "k_1-2.c", "k_1.json")
    # distinct files, distinct C symbols (issue 20): they link into one program
    assert "void k_1_init(" in c1.read_text() and "void k_1_2_init(" in c2.read_text()


def test_a_failed_save_leaves_no_file_and_gives_the_name_back(tmp_path, monkeypatch):
    from vvtlab.app import _backend

    wb = _identified(tmp_path)

    def fail(*_a, **_k):
        raise OSError("disk full")

    monkeypatch.setattr(_backend, "save_identified", fail)
    with pytest.raises(OSError, match="disk full"):
        wb.save_model("m")
    assert list((tmp_path / "models").iterdir()) == []
    monkeypatch.undo()
    assert wb.save_model("m").name == "m.json"


def _staged(work) -> list:
    return list((work / ".uploads").glob("*")) if (work / ".uploads").exists() else []


@pytest.mark.parametrize("raised", [RuntimeError("reader crashed"), MemoryError(),
                                    KeyboardInterrupt()])
def test_staged_upload_removed_whatever_the_reader_does(tmp_path, monkeypatch, raised):
    # every upload is parsed through _uploads._read_upload (the isolated reader's slot)
    from vvtlab.app import _uploads

    seen = []

    def reader(path, **kw):
        seen.append((path.is_file(), path.parent, kw["fmt"]))
        raise raised

    monkeypatch.setattr(_uploads, "_read_upload", reader)
    data = b"t,r\n0,1\n0.005,2\n"
    if isinstance(raised, Exception):
        with pytest.raises(UploadError, match=type(raised).__name__):
            read_upload(data, "x.csv", workdir=tmp_path)
    else:
        with pytest.raises(type(raised)):
            read_upload(data, "x.csv", workdir=tmp_path)
    assert seen == [(True, tmp_path / ".uploads", "csv")]
    assert _staged(tmp_path) == []


def test_staged_upload_removed_after_success_and_reader_error(tmp_path):
    good = b"t,r\n0,1\n0.005,2\n"
    assert read_upload(good, "x.csv", workdir=tmp_path)["r"].tolist() == [1.0, 2.0]
    assert _staged(tmp_path) == []
    with pytest.raises(UploadError, match="not a number"):
        read_upload(b"t,r\n0,x\n", "x.csv", workdir=tmp_path)
    assert _staged(tmp_path) == []


def test_stale_staged_uploads_are_removed_at_start(tmp_path):
    import os
    import time

    from vvtlab.app._uploads import remove_stale_uploads

    folder = tmp_path / ".uploads"
    folder.mkdir()
    old, fresh, other = folder / "upload-a.mf4", folder / "upload-b.mat", folder / "keep.txt"
    for p in (old, fresh, other):
        p.write_bytes(b"x")
    os.utime(old, (time.time() - 7200, time.time() - 7200))
    os.utime(other, (time.time() - 7200, time.time() - 7200))
    assert remove_stale_uploads(tmp_path) == [old]
    assert sorted(p.name for p in folder.iterdir()) == ["keep.txt", "upload-b.mat"]


def test_a_reader_that_crashes_is_a_message_and_the_next_upload_works(tmp_path, monkeypatch,
                                                                       example_record):
    # the upload path parses in a child process (read_record_isolated): make that child
    # die of SIGSEGV, as asammdf/scipy did on mutated files, and the page says so
    import asyncio

    from vvtlab.io import _isolate

    src = tmp_path / "bench log.mat"
    write_foreign_record(src, example_record)
    work = tmp_path / "work"
    work.mkdir()
    ui = _ui(work)
    crash = "import os, signal\nos.kill(os.getpid(), signal.SIGSEGV)\n"
    monkeypatch.setattr(_isolate, "_CHILD_CODE", crash + "{pkg!r}")
    asyncio.run(ui._read(src.name, src.read_bytes()))
    assert ui.status.alert_type == "danger"
    assert "the reader crashed (SIGSEGV)" in ui.status.object, ui.status.object
    assert "upload-" not in ui.status.object  # no staging name on the page
    assert _staged(work) == [] and ui.bench.record is None
    monkeypatch.undo()
    asyncio.run(ui._read(src.name, src.read_bytes()))
    assert ui.status.object.startswith("Loaded upload: bench log.mat"), ui.status.object
    assert _staged(work) == []


@pytest.mark.parametrize("setup", ["controller", "open-loop"])
def test_identification_charts_are_the_library_functions_output(example_record, setup):
    # the app computes no numbers of its own (issue 12 point 5): the Bode data are
    # frequency_response_hz / markov_frequency_response, the fit is compare(remove_means)
    from vvtlab.app import _backend
    from vvtlab.identification import compare, frequency_response_hz, markov_frequency_response

    out = "phase" if setup == "controller" else "y"  # an event and a fast output
    s = IdentifySettings(input="r", output=out, markov=60, order=2, setup=setup,
                         controller="P:0.5", prbs_order=10)
    rec = example_record
    res = _backend.identify(rec, s)
    view = _backend.identification_view(rec, s, res, command="vvtlab identify")
    fitted = res.closed_loop if res.closed_loop is not None else res.model
    f = view.freq_hz
    h_d = markov_frequency_response(res.estimate.markov, f, dt=rec.dt)[:, 0, 0]
    h_m = frequency_response_hz(fitted, f)[:, 0, 0]
    db = 20 * np.log10(np.abs(h_d))
    assert np.array_equal(view.mag_data_db, db)
    assert np.array_equal(view.phase_data_deg, np.degrees(np.unwrap(np.angle(h_d))))
    assert np.array_equal(view.mag_model_db, 20 * np.log10(np.abs(h_m)))
    y, times = _backend.channel_data(rec, out)
    c = compare(fitted[0, :], _backend.input_data(rec, s), y, dt=rec.dt, t0=rec.t0,
                output_times=times, remove_means=True, outside="drop")
    assert np.array_equal(view.fit_time, c.times)
    assert np.array_equal(view.fit_measured, c.measured[:, 0])
    assert np.array_equal(view.fit_model, c.simulated[:, 0])
    assert view.fit_percent == float(c.fit[0]) and f"{view.fit_percent:.2f} %" in view.summary


def test_identification_summary_carries_the_librarys_evidence(tmp_path):
    # issue 21: the workbench shows the trust verdict and the record validation the
    # library computed (its own words), not a second judgement of the page's
    wb = _identified(tmp_path)
    result = wb.result
    view = wb.identification_view(wb.settings)
    assert result.trust.reading() in view.summary
    assert result.validation.reading in view.summary

"""The workbench on a record vvtlab did not write (issue 20 point 7) and under many pages
(issue 24 point 7).

The record is ``benchmarks/app_load.py``'s foreign CSV (loaded by path, its one home): a
unit-gain plant ``G(s) = 1/(0.05 s + 1)`` in closed loop with ``P = 0.5`` at the 5 ms
tick, excited by an inverse PRBS (order 9, six periods), 6132 rows of ``time_s;r;u;y``
with ``;`` and a decimal comma.  The numbers the tests check are invariants of that
plant (its pole at -20 rad/s, its unit DC gain) or closed forms, never the app's output
copied back.  Speed is measured by the benchmark, not here.
"""

from __future__ import annotations

import asyncio
import contextlib
import html
import importlib.util
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import control
import numpy as np
import pytest

from vvtlab.app import Workbench, read_upload
from vvtlab.design import (
    DesignError,
    baseline_output_covariance,
    lqg,
    p_controller,
    pi_controller,
    suggest_ybar,
)

REPO = Path(__file__).resolve().parents[1]


def _bench_module():
    spec = importlib.util.spec_from_file_location("app_load", REPO / "benchmarks" / "app_load.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def foreign() -> bytes:
    return _bench_module().foreign_csv_bytes()


def _ui(tmp_path):
    pytest.importorskip("panel")
    from vvtlab.app._ui import WorkbenchUI

    return WorkbenchUI(Workbench(tmp_path))


def _loaded(tmp_path, data: bytes):
    """A page with the foreign CSV read (time column typed after the first refusal)."""
    ui = _ui(tmp_path)
    asyncio.run(ui._read("bench export.csv", data))
    assert "time column" in ui.status.object and ui.bench.record is None  # asks for it
    ui.upload_tcol.value = "time_s"  # the page reads the kept upload again
    asyncio.run(ui._on_read_options())
    assert ui.status.object.startswith("Loaded upload: bench export.csv"), ui.status.object
    ui.setup_sel.value = "controller"
    ui.controller_in.value = "P:0.5"
    return ui


# ---- the record and its reader -------------------------------------------------------------

def test_the_foreign_csv_is_what_the_issue_describes(foreign):
    text = foreign.decode("ascii")
    lines = text.splitlines()
    assert lines[0] == "time_s;r;u;y" and len(lines) == 1 + 6132
    assert ";" in lines[1] and "," in lines[1].split(";")[0]  # decimal comma
    assert 120_000 < len(foreign) < 150_000  # "about 135 kB" (issue 20)


def test_csv_uploads_are_parsed_in_process_and_mat_uploads_in_the_child(tmp_path, foreign,
                                                                          monkeypatch):
    # issue 20: the child's start-up was the 47 s; CSV and NPZ follow the library's own
    # isolate="auto" policy, the C-parsed formats that crashed (issue 16) stay isolated
    from vvtlab.io import Record, _isolate, write_record

    children = []
    real = _isolate._run_child

    def spy(path, kind, request, limits):
        children.append(kind)
        return real(path, kind, request, limits)

    monkeypatch.setattr(_isolate, "_run_child", spy)
    rec = read_upload(foreign, "x.csv", workdir=tmp_path, time_column="time_s")
    assert children == []
    assert rec.n_samples == 6132 and rec.dt == pytest.approx(0.005, rel=1e-12)
    assert list(rec.fast) == ["r", "u", "y"]
    assert set(np.unique(rec["r"])) == {-5.0, 5.0}  # the PRBS's two levels, read with ","
    pytest.importorskip("scipy.io")
    mat = tmp_path / "m.mat"
    write_record(mat, Record(dt=0.005, fast={"u": np.arange(4.0)}))
    assert read_upload(mat.read_bytes(), "m.mat", workdir=tmp_path)["u"].tolist() == [0, 1, 2, 3]
    assert children == ["mat"]


def test_an_upload_is_read_in_a_worker_thread_not_on_the_event_loop(tmp_path, foreign,
                                                                     monkeypatch):
    # issue 24: one upload must not hold the server's event loop (other sessions)
    ui = _ui(tmp_path)
    seen = []
    real = ui.bench.load_upload

    def load(*args, **kwargs):
        seen.append(threading.current_thread() is threading.main_thread())
        return real(*args, **kwargs)

    monkeypatch.setattr(ui.bench, "load_upload", load)
    ui.upload_tcol.value = "time_s"
    asyncio.run(ui._read("x.csv", foreign))
    assert seen == [False] and ui.bench.record is not None


# ---- the order slider ----------------------------------------------------------------------

def test_first_identification_takes_the_datas_order_and_the_slider_says_why(tmp_path, foreign):
    ui = _loaded(tmp_path, foreign)
    assert ui.order_slider.value == 2  # the widget's start value, before any model
    asyncio.run(ui._on_identify())
    assert ui.status.object.startswith("Identified: order 1"), ui.status.object
    assert ui.order_slider.value == 1
    assert ("order 1: the largest singular-value gap is after state 1"
            in html.unescape(ui.order_note.object)), ui.order_note.object
    plant = ui.bench.result.continuous
    assert plant.nstates == 1
    # G(s) = 1/(0.05 s + 1): pole -20 rad/s, DC gain 1 (2 %: PRBS noise of 6 periods with
    # the 0.01 measurement resolution; the gap order's fit is 99 %)
    assert control.poles(plant)[0].real == pytest.approx(-20.0, rel=0.02)
    assert float(np.real(control.dcgain(plant))) == pytest.approx(1.0, rel=0.02)
    assert "--order 1" in ui.model_info.object  # the command line repeats the model's order

    # once the user moves the slider, the slider's order is used and the gap still named
    ui.order_slider.value = 2
    asyncio.run(ui._on_order())
    assert ui.status.object.startswith("Identified: order 2"), ui.status.object
    note = html.unescape(ui.order_note.object)
    assert "order 2 (set on the slider)" in note and "gap is after state 1" in note
    asyncio.run(ui._on_identify())  # pressing Identify keeps the user's order
    assert ui.order_slider.value == 2 and ui.bench.result.order == 2


# ---- the OCC bound from the model ----------------------------------------------------------

def _kalman_floor_first_order(a: float, b: float, W: float, V: float) -> float:
    """Closed form of the filter ARE 0 = 2 a X - X^2 / V + b^2 W for x' = a x + b w, z = x + v."""
    return V * (a + np.sqrt(a * a + b * b * W / V))


def test_suggest_ybar_is_twice_the_kalman_floor_in_closed_form():
    G = control.ss([[-20.0]], [[20.0]], [[1.0]], [[0.0]])  # 1 / (0.05 s + 1)
    s = suggest_ybar(G, W=1.0, V=0.01, baseline=pi_controller(0.5, 10.0))
    floor = _kalman_floor_first_order(-20.0, 20.0, 1.0, 0.01)  # = 1.80998...
    assert s.floor[0] == pytest.approx(floor, rel=1e-9)  # an ARE solve against its root
    assert s.ybar[0] == pytest.approx(2.0 * floor, rel=1e-12) and s.factor == 2.0
    assert s.baseline is not None and s.baseline[0] > s.ybar[0]
    assert "Kalman-filter floor" in s.reason
    # the bound scales with the plant's gain squared, as every output variance does
    s10 = suggest_ybar(control.ss([[-20.0]], [[20.0]], [[10.0]], [[0.0]]), W=1.0, V=1.0)
    assert s10.floor[0] == pytest.approx(100 * floor, rel=1e-9)
    with pytest.raises(ValueError, match="suggest_ybar: factor"):
        suggest_ybar(G, W=1.0, V=0.01, factor=1.0)


def test_baseline_output_covariance_matches_closed_forms_and_lqg():
    # P loop on x' = -x + u + w, z = x + v, u = -k z: x' = -(1+k) x - k v + w, so the
    # variance is (W + k^2 V) / (2 (1 + k))
    G = control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    for k, W, V in ((1.0, 1.0, 0.01), (3.0, 2.0, 0.5)):
        Y = baseline_output_covariance(G, p_controller(k), W=W, V=V)
        assert Y[0, 0] == pytest.approx((W + k * k * V) / (2 * (1 + k)), rel=1e-10)
    # a strictly proper controller: the LQG design's own covariance (lqg solves the loop in
    # its measurement convention, here the controller is taken in e -> u form), continuous
    # and discrete
    plant = control.ss([[-7.62, -20.68], [1.0, 0.0]], [[1.0], [0.0]], [[-0.063, 647.39]],
                       [[0.0]])
    for p in (plant, control.sample_system(plant, 0.005)):
        d = lqg(p, Q=1.0, R=1.0, W=1.0, V=0.01)
        Y = baseline_output_covariance(p, d.controller, W=1.0, V=0.01)
        assert Y[0, 0] == pytest.approx(d.Y[0, 0], rel=1e-8)  # two Lyapunov solves
    with pytest.raises(DesignError, match="does not stabilize"):
        baseline_output_covariance(control.ss([[1.0]], [[1.0]], [[1.0]], [[0.0]]),
                                   p_controller(0.5), W=1.0, V=0.01)


def test_ybar_default_comes_from_the_model_and_the_page_says_when_the_step_is_missed(
        tmp_path, foreign):
    ui = _loaded(tmp_path, foreign)
    assert ui.ybar_in.value == 6.0  # the example's value, before any model
    asyncio.run(ui._on_identify())
    floor = _kalman_floor_first_order(-20.0, 20.0, 1.0, 0.01)  # the true plant's floor
    # the identified plant's floor, 2x: within 3 % of the true plant's (pole and gain
    # within 2 % each, the floor is smooth in them)
    assert ui.ybar_in.value == pytest.approx(2 * floor, rel=0.03)
    assert "Kalman-filter floor" in html.unescape(ui.ybar_note.object)
    asyncio.run(ui._on_design())
    assert ui.status.alert_type == "success", ui.status.object
    y = ui.step_src.data["model"]
    assert abs(y[-1] - 10.0) <= 1.0  # the loop ends in the ±1 °CA band of the 10 °CA step

    # the example's Ȳ = 6 on this plant: the loop ends short, and the page says what to do
    ui.ybar_in.value = 6.0
    asyncio.run(ui._on_design())
    assert abs(ui.step_src.data["model"][-1] - 10.0) > 1.0
    assert ui.status.alert_type == "warning"
    text = html.unescape(ui.status.object)
    assert "does not reach the reference" in text and "lower Ȳ, e.g. to" in text
    assert "does not reach the reference" in ui.design_info.object
    # a typed Ȳ is kept when the model is identified again
    asyncio.run(ui._on_identify())
    assert ui.ybar_in.value == 6.0 and "as typed" in ui.ybar_note.object


def test_the_examples_default_ybar_tracks_on_the_model_and_the_virtual_bench(tmp_path):
    # suggest_ybar's other plant: the HIL example (thesis eq. 3.25, P = 0.5), whose Ȳ was
    # tuned by hand to 6 before; the suggestion (2x its floor) must track on both loops
    ui = _ui(tmp_path)
    asyncio.run(ui._on_example())
    ui._record_loaded()
    asyncio.run(ui._on_identify())
    assert 4.0 < ui.ybar_in.value < 7.0  # 2 x the floor 2.69 of the identified plant
    asyncio.run(ui._on_design())
    assert ui.status.alert_type == "success", ui.status.object
    assert "virtual bench `hil`" in ui.design_info.object
    for y in (ui.step_src.data["model"], ui.step_src.data["bench"]):
        assert abs(y[-1] - 10.0) <= 1.0  # the ±1 °CA band of the 10 °CA step


def test_no_empty_markup_without_a_bench(tmp_path, foreign):
    ui = _loaded(tmp_path, foreign)
    asyncio.run(ui._on_identify())
    assert ui.bench_sel.value == ""  # a record from elsewhere names no bench
    asyncio.run(ui._on_design())
    info = ui.design_info.object
    assert "virtual bench: not simulated (no bench chosen)" in info
    for text in (info, ui.model_info.object, ui.record_info.object, ui.order_note.object,
                 ui.ybar_note.object):
        # an empty inline code span or parenthesis (a code fence ``` is not one)
        assert not re.search(r"(?<!`)`\s*`(?!`)|\(\s*\)", text), text


def test_the_cli_line_carries_the_time_column(tmp_path, foreign):
    ui = _loaded(tmp_path, foreign)
    asyncio.run(ui._on_identify())
    assert "vvtlab identify DATA.csv --time-column time_s --input r" in ui.model_info.object
    ui.bench.load_example()  # a record read with its own "t": no option
    ui._record_loaded()
    asyncio.run(ui._on_identify())
    assert "--time-column" not in ui.model_info.object


# ---- page builds in more than one process (issue 24) ---------------------------------------

def test_serve_workers_are_checked(capsys):
    from vvtlab.app import serve
    from vvtlab.cli._main import main

    with pytest.raises(ValueError, match="serve: workers"):
        serve(port=8050, workers=0, start=False)
    with pytest.raises(ValueError, match="needs start=True"):
        serve(port=8050, workers=2, start=False)
    assert main(["app", "--workers", "0"]) == 2
    assert "--workers must be in 1..64" in capsys.readouterr().err


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _children(pid: int) -> list[int]:
    out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(pid)], capture_output=True,
                         text=True, check=False).stdout
    return [int(p) for p in out.split()]


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    with contextlib.suppress(OSError):  # a zombie is gone for our purpose
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split()[2] != "Z"
    return True


@pytest.mark.slow
@pytest.mark.skipif(sys.platform != "linux", reason="worker processes are Linux-only")
def test_two_workers_serve_pages_and_end_with_their_parent(tmp_path):
    pytest.importorskip("panel")
    bench = _bench_module()
    port = _free_port()
    proc = subprocess.Popen(
        [sys.executable, "-c", "import sys; from vvtlab.cli import main; sys.exit(main())",
         "app", "--port", str(port), "--workdir", str(tmp_path), "--workers", "2"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        env={**os.environ, "PYTHONPATH": str(REPO / "src")})
    workers: list[int] = []
    try:
        bench._wait_port(port, proc, timeout=120.0)
        # the port listens once the parent binds it, before it forks the workers: wait for
        # both to exist (a loaded machine once saw one at the first look)
        end = time.monotonic() + 60.0
        workers = _children(proc.pid)
        while len(workers) < 2 and time.monotonic() < end and proc.poll() is None:
            time.sleep(0.1)
            workers = _children(proc.pid)
        assert len(workers) == 2, workers
        # page loads work whichever worker takes the HTML and the websocket
        _, times = asyncio.run(bench._parallel(port, 6))
        assert len(times) == 6
        proc.send_signal(signal.SIGKILL)  # nothing tells the workers: they watch the parent
        proc.wait(timeout=30)
        end = time.monotonic() + 60.0  # generous on a loaded machine; they poll every 0.5 s
        while any(_alive(w) for w in workers) and time.monotonic() < end:
            time.sleep(0.2)
        assert not any(_alive(w) for w in workers)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=30)
        for w in workers:
            with contextlib.suppress(ProcessLookupError):
                os.kill(w, signal.SIGKILL)

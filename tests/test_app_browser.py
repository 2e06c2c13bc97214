"""End-to-end test of the workbench in headless Chromium (Playwright).

The server is started as a subprocess (``vvtlab app``) on a free loopback
port in a temporary working folder and always stopped.  Debian's
``/usr/bin/chromium`` is driven through Playwright's ``executable_path``
(``playwright install`` is never used).  Without Playwright or Chromium the
tests skip and say why (``make test`` installs Chromium when it can).

Set ``VVTLAB_SCREENSHOTS=docs/img`` to write the step screenshots shown in
the README.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import shlex
import shutil
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TypeVar

import pytest

pytest.importorskip("panel", reason="the workbench needs Panel (pip install 'vvtlab[app]')")
sync_api = pytest.importorskip("playwright.sync_api",
                               reason="Playwright is not installed (pip install playwright)")

CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                  "--no-first-run", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync"]
SHOTS = os.environ.get("VVTLAB_SCREENSHOTS")
T = TypeVar("T")
#: Every wait below polls the page's or the server's own readiness (the status line's text,
#: a chart's data, a port accepting connections, an element appearing) and returns as soon
#: as it is there; DEADLINE only bounds how long a wait may take before it fails.  Why
#: 180 s: on a loaded 2-core machine an upload's status arrived just after 30 s (issue 20;
#: the isolated reader's start-up, a 135 kB CSV took 47 s to show), so 180 s is about 4x the
#: slowest seen, and a passing run never waits for it.
DEADLINE = 180.0


def _chromium() -> str | None:
    for cand in (os.environ.get("VVTLAB_CHROMIUM"), shutil.which("chromium"),
                 "/usr/bin/chromium"):
        if cand and Path(cand).is_file():
            return cand
    return None


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _wait_until(probe: Callable[[], T], what: str, timeout: float = DEADLINE) -> T:
    """``probe()`` once it is truthy, polled every 0.1 s; AssertionError naming ``what``
    and the last value after ``timeout`` s (DEADLINE: see its comment)."""
    end = time.monotonic() + timeout
    while True:
        got = probe()
        if got:
            return got
        if time.monotonic() >= end:
            raise AssertionError(f"{what}: not within {timeout:g} s; last: {got!r}")
        time.sleep(0.1)


def _wait_port(port: int, proc: subprocess.Popen[bytes], timeout: float = DEADLINE) -> None:
    """Until the server accepts a connection on ``port`` (or exits: an error at once)."""
    def listening() -> bool:
        if proc.poll() is not None:
            raise RuntimeError(f"vvtlab app exited early with code {proc.returncode}")
        with contextlib.suppress(OSError), socket.create_connection(("127.0.0.1", port), 0.5):
            return True
        return False

    _wait_until(listening, f"vvtlab app listening on port {port}", timeout)


@pytest.fixture(scope="module")
def session(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[object, str, Path]]:
    """(browser, url, workdir): the server starts while Chromium launches."""
    exe = _chromium()
    if exe is None:
        pytest.skip("Chromium not found (apt-get install chromium, or set VVTLAB_CHROMIUM); "
                    "the browser test needs it")
    work = tmp_path_factory.mktemp("workbench")
    port = _free_port()
    log = (work.parent / "server.log").open("wb")
    proc = subprocess.Popen(
        [sys.executable, "-c", "import sys; from vvtlab.cli import main; sys.exit(main())",
         "app", "--port", str(port), "--host", "127.0.0.1", "--workdir", str(work)],
        cwd=work, stdout=log, stderr=subprocess.STDOUT)
    try:
        with sync_api.sync_playwright() as pw:
            b = pw.chromium.launch(executable_path=exe, args=CHROMIUM_FLAGS, headless=True,
                                   timeout=DEADLINE * 1000)
            try:
                _wait_port(port, proc)
                yield b, f"http://127.0.0.1:{port}/", work
            finally:
                b.close()
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)
        log.close()


@pytest.fixture()
def server(session):
    return session[1], session[2]


@pytest.fixture()
def page(session):
    browser, url, _ = session
    ctx = browser.new_context(viewport={"width": 1300, "height": 1000})
    pg = ctx.new_page()
    pg.set_default_timeout(DEADLINE * 1000)  # every locator wait, click and goto
    pg.set_default_navigation_timeout(DEADLINE * 1000)
    pg.goto(url)
    pg.get_by_role("button", name="Load the virtual-bench example").wait_for()
    try:
        yield pg
    finally:
        ctx.close()


def _text(pg, selector: str) -> str:
    """Text of a Panel pane (its content lives in the element's shadow root)."""
    return str(pg.locator(selector).first.evaluate(
        "e => Array.from((e.shadowRoot || e).children)"
        ".filter(c => c.tagName !== 'STYLE' && c.tagName !== 'LINK')"
        ".map(c => c.innerText).join('\\n')"))


def _status(pg) -> str:
    return _text(pg, ".vvt-status")


def _wait_status(pg, text: str, timeout: float = DEADLINE) -> str:
    """The status line once it shows ``text``."""
    got = ""

    def shown() -> bool:
        nonlocal got
        got = _status(pg)
        return text in got

    try:
        _wait_until(shown, f"status showing {text!r}", timeout)
    except AssertionError:
        raise AssertionError(f"status never showed {text!r} within {timeout:g} s; "
                             f"last: {got!r}") from None
    return got


def _shot(pg, selector: str, name: str) -> None:
    if SHOTS:
        Path(SHOTS).mkdir(parents=True, exist_ok=True)
        pg.locator(selector).first.screenshot(path=str(Path(SHOTS) / name))


def _server_alive(pg, url: str) -> None:
    pg.goto(url)
    pg.get_by_role("button", name="Load the virtual-bench example").click()
    _wait_status(pg, "Loaded example")


def test_malformed_and_200mb_uploads_refused_and_server_keeps_serving(page, server, tmp_path):
    url, work = server
    upload = page.locator("input[type=file]").first
    bad = tmp_path / "broken.csv"
    bad.write_text("this is not,a record\n1,2,x\n")
    upload.set_input_files(str(bad))
    msg = _wait_status(page, "could not read the uploaded file")
    assert "csv" in msg
    _shot(page, ".vvt-step-load", "step1-bad-upload.png")
    assert not list(work.glob(".uploads/*"))  # staged copy removed
    assert not (work / "broken.csv").exists()  # the uploaded name is never a path

    big = tmp_path / "huge.csv"
    with big.open("wb") as fh:  # sparse 200 MB file
        fh.truncate(200_000_000)
    upload.set_input_files(str(big))
    # FilePond (Panel's FileDropper) checks the 100 MB limit before sending a byte
    page.get_by_text("File is too large", exact=True).wait_for()
    sub = page.locator(".filepond--file-status-sub").first.inner_text()
    assert re.fullmatch(r"Maximum file size is 100\s*MB", sub.strip()), sub
    size = page.locator(".filepond--file-info-sub").first.inner_text()
    assert size.strip() == "200 MB", size
    _shot(page, ".vvt-step-load", "step1-too-large.png")
    assert not list(work.glob(".uploads/*"))

    # the same page and a fresh one still work
    page.get_by_role("button", name="Load the virtual-bench example").click()
    _wait_status(page, "Loaded example")
    _server_alive(page, url)


def _chart_png(pg, selector: str) -> bytes:
    return bytes(pg.locator(selector).first.screenshot())


def _wait_text_change(pg, selector: str, old: str, timeout: float = DEADLINE) -> str:
    got = old

    def changed() -> bool:
        nonlocal got
        got = _text(pg, selector)
        return got != old

    _wait_until(changed, f"{selector} changing from {old!r}", timeout)
    return got


def _wait_chart_change(pg, selector: str, old: bytes, timeout: float = DEADLINE) -> bool:
    """True once the chart's pixels differ from ``old`` (the canvas repaints after the
    model text changes), False if they never do within ``timeout``."""
    with contextlib.suppress(AssertionError):
        return _wait_until(lambda: _chart_png(pg, selector) != old,
                           f"{selector} repainting", timeout)
    return False


def test_end_to_end_example_identify_save_matches_cli_design_export(page, server, tmp_path):
    import numpy as np

    from vvtlab.io import load_model

    _, work = server
    page.set_viewport_size({"width": 1300, "height": 2600})
    page.get_by_role("button", name="Load the virtual-bench example").click()
    _wait_status(page, "Loaded example")
    _shot(page, ".vvt-step-load", "step1-load.png")

    page.get_by_role("button", name="Identify", exact=True).click()
    _wait_status(page, "Identified: order 2")
    summary2 = _text(page, ".vvt-model")
    assert "2 states" in summary2
    bode2 = _chart_png(page, ".vvt-bode")
    sv2 = _chart_png(page, ".vvt-sv")

    # move the order control: keyboard on the slider handle (noUiSlider)
    handle = page.locator(".vvt-order .noUi-handle").first
    handle.focus()
    handle.press("ArrowRight")
    _wait_status(page, "Identified: order 3")
    summary3 = _wait_text_change(page, ".vvt-model", summary2)
    assert "3 states" in summary3 and summary3 != summary2
    assert _wait_chart_change(page, ".vvt-bode", bode2)  # identified curve changed
    assert _wait_chart_change(page, ".vvt-sv", sv2)  # kept/discarded split moved
    _shot(page, ".vvt-step-identify", "step2-identify.png")

    page.locator(".vvt-save-name input").first.fill("e2e model")
    page.get_by_role("button", name="Save model").click()
    _wait_status(page, "Saved the model")
    saved = work / "models" / "e2e_model.json"
    assert saved.is_file()

    # the page prints the equivalent command line; run it on the same record file
    cmd = summary3[summary3.index("vvtlab identify"):].splitlines()[0]
    argv = shlex.split(cmd)
    assert argv[:3] == ["vvtlab", "identify", "DATA.csv"] and argv[-2:] == ["-o", "model.json"]
    cli_out = tmp_path / "cli.json"
    argv = [str(work / "examples" / "hil-1500rpm-prbs.csv"), *argv[3:-1], str(cli_out)]
    proc = subprocess.run(
        [sys.executable, "-c", "import sys; from vvtlab.cli import main; sys.exit(main())",
         "identify", *argv], capture_output=True, text=True, timeout=DEADLINE)
    assert proc.returncode == 0, proc.stderr
    app_model, cli_model = load_model(saved), load_model(cli_out)
    assert app_model.dt == cli_model.dt == 0.005
    for name in ("A", "B", "C", "D"):  # identical matrices, bit for bit
        a, b = getattr(app_model, name), getattr(cli_model, name)
        assert a.shape == b.shape and np.array_equal(a, b), \
            (name, a.shape, b.shape, np.max(np.abs(a - b)) if a.shape == b.shape else None,
             json.loads(saved.read_text())["metadata"], json.loads(cli_out.read_text())["metadata"])
    assert app_model.nstates > 0

    # design OCC (defaults: Ȳ = 5, W = 1, V = 0.01, R = 1,20, multi-input) and export
    page.get_by_role("button", name="Design and simulate").click()
    _wait_status(page, "OCC controller designed")
    info = _text(page, ".vvt-design-info")
    assert "converged" in info and "virtual bench hil" in info
    _shot(page, ".vvt-step-design", "step3-design.png")
    page.get_by_role("button", name="Export controller").click()
    _wait_status(page, "Exported the controller")
    k = load_model(work / "controllers" / "controller.json")
    assert k.dt == 0.005


# ---- issue 15: the workbench with your own data ------------------------------------------

@pytest.fixture(scope="module")
def example_record():
    from vvtlab.app import generate_example_record

    return generate_example_record()


_POINTS_JS = ("() => { for (const d of Bokeh.documents) { const m = "
              "d.get_model_by_name('vvt-record-output'); if (m) return m.data.y.length; } "
              "return -1; }")


def _record_points(pg, want: int | None = None, timeout: float = DEADLINE) -> int:
    """Points of the record chart's output curve in the browser's own document, once the
    chart has some (or, with ``want``, exactly ``want``); the last count after ``timeout``."""
    n = -1

    def ready() -> bool:
        nonlocal n
        n = int(pg.evaluate(_POINTS_JS))
        return n > 0 if want is None else n == want

    with contextlib.suppress(AssertionError):
        _wait_until(ready, "record chart points", timeout)
    return n


def _upload(pg, path: Path) -> None:
    pg.locator("input[type=file]").first.set_input_files(str(path))


@pytest.mark.parametrize("suffix", [".csv", ".mf4", ".mat"])
def test_own_record_without_vvtlab_header_plots_and_identifies(page, server, tmp_path,
                                                                example_record, suffix):
    # plain CSV (the example without its '#' header line), MDF4 written by asammdf,
    # MATLAB .mat written by scipy: none carries vvtlab's metadata
    from test_app import write_foreign_record

    if suffix == ".mf4":
        pytest.importorskip("asammdf", reason="MDF4 needs the mdf extra (asammdf)")
    _, work = server
    src = tmp_path / f"bench-log{suffix}"
    write_foreign_record(src, example_record)
    _upload(page, src)
    msg = _wait_status(page, f"Loaded upload: {src.name}")
    assert "does not say how it was recorded" in msg
    assert _record_points(page) == example_record["phase"].size
    assert not list(work.glob(".uploads/*"))
    page.get_by_role("button", name="Identify", exact=True).click()
    _wait_status(page, "Identified: order 2")
    assert "Identified plant" in _text(page, ".vvt-model")


def test_backend_error_shows_the_cli_message_and_the_server_keeps_serving(
        page, server, tmp_path, example_record, capsys):
    from test_app import write_foreign_record
    from vvtlab.cli import main
    from vvtlab.io import Record

    url, _ = server
    src = tmp_path / "short.csv"  # 40 rows: the record reads, identification refuses it
    write_foreign_record(src, Record(dt=example_record.dt, fast={
        n: v[:40] for n, v in example_record.fast.items()}))
    _upload(page, src)
    _wait_status(page, "Loaded upload: short.csv")
    page.get_by_role("button", name="Identify", exact=True).click()
    shown = _wait_status(page, "identification failed: ")
    # the CLI on the same file with the page's settings (the guessed output phase_true)
    assert main(["identify", str(src), "--input", "r", "--output", "phase_true",
                 "--dt", "0.005", "--markov", "60", "--order", "2", "--setup", "open-loop",
                 "-o", str(tmp_path / "m.json")]) == 2
    cli = capsys.readouterr().err.strip()
    assert cli.startswith("vvtlab identify: error: ")
    assert shown.strip() == "identification failed: " + cli.split(": error: ", 1)[1]
    # the same page goes on working, and so does a new one
    page.get_by_role("button", name="Load the virtual-bench example").click()
    _wait_status(page, "Loaded example")
    page.get_by_role("button", name="Identify", exact=True).click()
    _wait_status(page, "Identified: order 2")
    _server_alive(page, url)


def test_upload_without_time_column_is_read_again_once_dt_is_given(page, server, tmp_path):
    # the hint says "enter dt": doing so reads the refused file again (no re-upload needed)
    src = tmp_path / "no-time.csv"
    src.write_text("r,y\n" + "".join(f"{k % 3},{k % 5}\n" for k in range(200)))
    _upload(page, src)
    _wait_status(page, "no time column 't'")
    page.locator(".vvt-dt input").first.fill("0.01")
    page.locator(".vvt-dt input").first.press("Enter")
    _wait_status(page, "Loaded upload: no-time.csv")
    assert _record_points(page) == 200
    # a new version under the same name (the page keeps dt): read, not ignored
    src.write_text("r,y\n" + "".join(f"{k % 3},{k % 5}\n" for k in range(150)))
    _upload(page, src)
    assert _record_points(page, want=150) == 150
    _wait_status(page, "Loaded upload: no-time.csv")


# The fuzz cases of issue 16 that kill their parser (benchmarks/fuzz.py, seed 1; checked
# against the raw parser in tests/test_hostile_inputs.py::RAW_FAILURES): a .mat that makes
# scipy.io.loadmat die of SIGSEGV and an MDF4 that makes asammdf die of SIGSEGV.
@pytest.mark.parametrize(("fmt", "case"), [("matu", 246), ("mdf", 213)])
def test_files_that_crash_their_parser_are_a_message_and_the_server_keeps_serving(
        page, server, tmp_path, fmt, case):
    from test_hostile_inputs import _fuzz_module, raw_outcome, skip_if_parser_fixed

    if fmt == "mdf":
        pytest.importorskip("asammdf", reason="MDF4 needs the mdf extra (asammdf)")
    url, work = server
    fuzz = _fuzz_module()
    src = tmp_path / f"mutated{fuzz.EXT[fmt]}"
    src.write_bytes(fuzz.case_bytes(fuzz.base_files(tmp_path), fmt, 1, case))
    got = raw_outcome(src, fmt)
    if got not in ("SIGSEGV", "SIGBUS"):  # fixed upstream in the installed parser
        skip_if_parser_fixed(src, fmt, case, got)
    _upload(page, src)
    msg = _wait_status(page, "could not read the uploaded file")
    assert src.name in msg or fuzz.EXT[fmt].lstrip(".") in msg, msg
    assert not list(work.glob(".uploads/*"))  # the staged upload is removed
    # the same page and a fresh one go on working: the server process survived
    page.get_by_role("button", name="Load the virtual-bench example").click()
    _wait_status(page, "Loaded example")
    _server_alive(page, url)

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
import os
import re
import shutil
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

pytest.importorskip("panel", reason="the workbench needs Panel (pip install 'vvtlab[app]')")
sync_api = pytest.importorskip("playwright.sync_api",
                               reason="Playwright is not installed (pip install playwright)")

CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                  "--no-first-run", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync"]
SHOTS = os.environ.get("VVTLAB_SCREENSHOTS")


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


def _wait_port(port: int, proc: subprocess.Popen[bytes], timeout: float = 60.0) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if proc.poll() is not None:
            raise RuntimeError(f"vvtlab app exited early with code {proc.returncode}")
        with contextlib.suppress(OSError), socket.create_connection(("127.0.0.1", port), 0.5):
            return
        time.sleep(0.2)
    raise RuntimeError(f"vvtlab app did not listen on port {port} within {timeout} s")


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, Path]]:
    work = tmp_path_factory.mktemp("workbench")
    port = _free_port()
    log = (work.parent / "server.log").open("wb")
    proc = subprocess.Popen(
        [sys.executable, "-c", "import sys; from vvtlab.cli import main; sys.exit(main())",
         "app", "--port", str(port), "--host", "127.0.0.1", "--workdir", str(work)],
        cwd=work, stdout=log, stderr=subprocess.STDOUT)
    try:
        _wait_port(port, proc)
        yield f"http://127.0.0.1:{port}/", work
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)
        log.close()


@pytest.fixture(scope="module")
def browser() -> Iterator[object]:
    exe = _chromium()
    if exe is None:
        pytest.skip("Chromium not found (apt-get install chromium, or set VVTLAB_CHROMIUM); "
                    "the browser test needs it")
    with sync_api.sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=exe, args=CHROMIUM_FLAGS, headless=True)
        try:
            yield b
        finally:
            b.close()


@pytest.fixture()
def page(browser, server):
    url, _ = server
    ctx = browser.new_context(viewport={"width": 1300, "height": 1000})
    pg = ctx.new_page()
    pg.set_default_timeout(30_000)
    pg.goto(url)
    pg.get_by_role("button", name="Load the virtual-bench example").wait_for()
    try:
        yield pg
    finally:
        ctx.close()


def _text(pg, selector: str) -> str:
    """Text of a Panel pane (its content lives in the element's shadow root)."""
    return str(pg.locator(selector).first.evaluate(
        "e => (e.shadowRoot ? e.shadowRoot.textContent : e.textContent) || ''"))


def _status(pg) -> str:
    return _text(pg, ".vvt-status")


def _wait_status(pg, text: str, timeout: float = 30.0) -> str:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        got = _status(pg)
        if text in got:
            return got
        time.sleep(0.1)
    raise AssertionError(f"status never showed {text!r}; last: {_status(pg)!r}")


def _shot(pg, selector: str, name: str) -> None:
    if SHOTS:
        Path(SHOTS).mkdir(parents=True, exist_ok=True)
        pg.locator(selector).first.screenshot(path=str(Path(SHOTS) / name))


def _server_alive(pg, url: str) -> None:
    pg.goto(url)
    pg.get_by_role("button", name="Load the virtual-bench example").click()
    _wait_status(pg, "Loaded example")


def test_malformed_upload_refused_and_server_keeps_serving(page, server, tmp_path):
    url, work = server
    bad = tmp_path / "broken.csv"
    bad.write_text("this is not,a record\n1,2,x\n")
    page.locator("input[type=file]").first.set_input_files(str(bad))
    msg = _wait_status(page, "could not read the uploaded file")
    assert "csv" in msg
    _shot(page, ".vvt-step-load", "step1-bad-upload.png")
    assert not list(work.glob(".uploads/*"))  # staged copy removed
    assert not (work / "broken.csv").exists()  # the uploaded name is never a path
    _server_alive(page, url)


def test_200mb_upload_refused_and_server_keeps_serving(page, server, tmp_path):
    url, work = server
    big = tmp_path / "huge.csv"
    with big.open("wb") as fh:  # sparse 200 MB file
        fh.truncate(200 * 1024 * 1024)
    page.locator("input[type=file]").first.set_input_files(str(big))
    # FilePond (Panel's FileDropper) checks the 100 MB limit before sending a byte
    page.get_by_text("File is too large", exact=True).wait_for()
    sub = page.locator(".filepond--file-status-sub").first.inner_text()
    assert re.fullmatch(r"Maximum file size is 100\s*MB", sub.strip()), sub
    _shot(page, ".vvt-step-load", "step1-too-large.png")
    assert not list(work.glob(".uploads/*"))
    _server_alive(page, url)

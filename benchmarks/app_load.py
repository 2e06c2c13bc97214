"""Workbench under load: 50 parallel page loads of ``vvtlab app`` (issue 16, item 5).

Run:  .venv/bin/python benchmarks/app_load.py [--loads 50]

Starts ``vvtlab app`` on a free loopback port in a temporary working folder
(always stopped afterwards) and times ``--loads`` page loads started at the
same moment.  A *page load* is what a browser does before it can draw the
page: GET the HTML (which carries the session token), open the Bokeh
websocket with that token and pull the session's document (PULL-DOC-REPLY).
JavaScript rendering in the browser is not included.

Printed side by side with the floor of the same stack: a Panel page holding
one Markdown pane, served by ``panel.serve`` with the same options.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import re
import socket
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

_TOKEN = re.compile(r'"token":"([^"]+)"')


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _wait_port(port: int, proc: subprocess.Popen[bytes], timeout: float = 120.0) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if proc.poll() is not None:
            raise RuntimeError(f"the server exited early with code {proc.returncode}")
        with contextlib.suppress(OSError), socket.create_connection(("127.0.0.1", port), 0.5):
            return
        time.sleep(0.2)
    raise RuntimeError(f"nothing listened on port {port} within {timeout} s")


async def _load(port: int) -> float:
    """One page load: HTML, websocket, document; returns its wall time (s)."""
    from bokeh.protocol import Protocol
    from bokeh.protocol.receiver import Receiver
    from tornado.httpclient import AsyncHTTPClient, HTTPRequest
    from tornado.websocket import websocket_connect

    t0 = time.perf_counter()
    AsyncHTTPClient.configure(None, max_clients=1000)  # all loads at once, none queued
    html = (await AsyncHTTPClient().fetch(f"http://127.0.0.1:{port}/", connect_timeout=300,
                                          request_timeout=300)).body.decode()
    m = _TOKEN.search(html)
    if m is None:
        raise RuntimeError("the page carries no session token")
    request = HTTPRequest(f"ws://127.0.0.1:{port}/ws", connect_timeout=300,
                          request_timeout=300)
    ws = await websocket_connect(request, subprotocols=["bokeh", m[1]],
                                 max_message_size=64 * 1024 * 1024)
    try:
        protocol = Protocol()
        receiver = Receiver(protocol)
        req = protocol.create("PULL-DOC-REQ")
        sent = False
        while True:
            frame = await ws.read_message()
            if frame is None:
                raise RuntimeError("the server closed the websocket before the document")
            msg = await receiver.consume(frame)
            if msg is None:
                continue
            if msg.msgtype == "ACK" and not sent:
                for part in (req.header_json, req.metadata_json, req.content_json):
                    await ws.write_message(part)
                sent = True
            elif msg.msgtype == "PULL-DOC-REPLY":
                if not msg.content.get("doc", {}).get("roots"):
                    raise RuntimeError("the pulled document has no roots")
                return time.perf_counter() - t0
    finally:
        ws.close()


async def _parallel(port: int, n: int) -> tuple[float, list[float]]:
    t0 = time.perf_counter()
    times = await asyncio.gather(*(_load(port) for _ in range(n)))
    return time.perf_counter() - t0, list(times)


def _measure(cmd: list[str], n: int, cwd: Path) -> tuple[float, float, list[float]]:
    port = _free_port()
    proc = subprocess.Popen([*cmd, "--port", str(port)], cwd=cwd,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        _wait_port(port, proc)
        single = asyncio.run(_parallel(port, 1))[0]  # warm-up (imports, example file)
        total, times = asyncio.run(_parallel(port, n))
        if proc.poll() is not None:
            raise RuntimeError(f"the server died under load (exit {proc.returncode})")
        return single, total, times
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=15)


_FLOOR = textwrap.dedent("""
    import sys, panel as pn
    port = int(sys.argv[sys.argv.index("--port") + 1])
    pn.serve({"/": lambda: pn.Column(pn.pane.Markdown("# hello"))}, port=port,
             address="127.0.0.1", show=False, title="floor",
             allow_websocket_origin=[f"127.0.0.1:{port}"], threaded=False)
""")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--loads", type=int, default=50, help="parallel page loads (50)")
    args = parser.parse_args()
    n = args.loads
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        app = [sys.executable, "-c", "import sys; from vvtlab.cli import main; sys.exit(main())",
               "app", "--host", "127.0.0.1", "--workdir", str(work)]
        floor = [sys.executable, "-c", _FLOOR]
        rows = [("vvtlab app", *_measure(app, n, work)),
                ("Panel, one Markdown pane", *_measure(floor, n, work))]
    print(f"{n} parallel page loads (HTML + websocket + document), loopback")
    print(f"{'server':<26} {'one load':>9} {'all ' + str(n):>9} {'median':>8} {'slowest':>8}")
    for name, single, total, times in rows:
        print(f"{name:<26} {single:>8.2f}s {total:>8.2f}s {statistics.median(times):>7.2f}s "
              f"{max(times):>7.2f}s")
    print(json.dumps({name: round(total, 3) for name, _, total, _ in rows}))


if __name__ == "__main__":
    main()

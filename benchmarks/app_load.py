"""Workbench under load: parallel page loads and uploads of ``vvtlab app`` (issues 16, 20, 24).

Run:  .venv/bin/python benchmarks/app_load.py [--loads 50] [--rounds 3] [--hogs 0]

Starts ``vvtlab app`` on a free loopback port in a temporary working folder
(always stopped afterwards; nothing listens beyond 127.0.0.1 and every wait
has a deadline, so the script stops by itself) and measures:

* **page loads**: ``--loads`` page loads started at the same moment.  A *page
  load* is what a browser does before it can draw the page: GET the HTML
  (which carries the session token), open the Bokeh websocket with that token
  and pull the session's document (PULL-DOC-REPLY).  JavaScript rendering in
  the browser is not included.  Printed side by side with the floor of the
  same stack: a Panel page holding one Markdown pane, served by
  ``panel.serve`` with the same options.
* **first contact** (issue 20): a foreign CSV (6132 rows, ``;`` separator,
  decimal comma, time column ``time_s``, a unit-gain plant's closed-loop PRBS
  record, about 135 kB) sent through the page's upload widget as a browser
  does (the FileDropper's ``upload_event`` chunks on the websocket), timed
  until the page's status says the record is loaded.
* **stall** (issue 24): while one session uploads a valid 15 MB CSV, another
  session's websocket is pinged (Bokeh's SERVER-INFO-REQ, answered on the
  server's event loop) every 50 ms; the longest reply is the longest time the
  upload held other sessions up.

Each measurement is repeated ``--rounds`` times (median and worst printed).
``--hogs N`` runs N busy-loop processes beside it (each stops itself after
the run's deadline) to measure on a loaded machine; the 1-minute load average
is printed with the results.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import os
import re
import socket
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

_TOKEN = re.compile(r'"token":"([^"]+)"')
#: Longest any single network wait may take (s): the script always ends.
_DEADLINE = 300.0
#: Chunk size of the page's FileDropper (vvtlab.app._ui), bytes.
_CHUNK = 4_000_000


# ---- the records uploaded ------------------------------------------------------------
def foreign_csv_bytes(*, tiles: int = 1) -> bytes:
    """A bench PC's CSV export that vvtlab did not write (the first contact of issue 20).

    A unit-gain plant ``G(s) = 1/(0.05 s + 1)`` in closed loop with ``P = 0.5``
    at the 5 ms tick (:func:`vvtlab.simulate`, measurement resolution 0.01),
    excited by an inverse PRBS of order 9, amplitude 5, six periods: 6132
    rows of ``time_s;r;u;y`` with ``;`` as separator and a decimal comma,
    about 135 kB.  ``tiles`` repeats the run end to end (the time going on):
    106 tiles give the valid 15 MB CSV of issue 24.
    """
    import control
    import numpy as np

    from vvtlab.signals import inverse_prbs
    from vvtlab.simulation import simulate

    dt = 0.005
    r = inverse_prbs(9, amplitude=5.0, periods=6)
    plant = control.sample_system(control.tf([1.0], [0.05, 1.0]), dt)
    res = simulate(plant, 0.5, r, duration=r.size * dt, dt=dt, quantization=0.01,
                   events_per_cycle=16, rng=0)
    u = np.asarray(res.command, dtype=float).reshape(-1)
    y = np.asarray(res.measured, dtype=float).reshape(-1)
    rows = []
    for k in range(tiles):
        t = (np.arange(r.size) + k * r.size) * dt
        block = np.column_stack([t, r, u, y])
        rows += [f"{a:.3f};{b:g};{c:.3f};{d:.3f}" for a, b, c, d in block]
    text = "time_s;r;u;y\n" + "\n".join(rows).replace(".", ",") + "\n"
    return text.encode("ascii")


# ---- a server under test --------------------------------------------------------------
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


@contextlib.contextmanager
def _server(cmd: list[str], cwd: Path) -> Iterator[tuple[int, subprocess.Popen[bytes]]]:
    port = _free_port()
    proc = subprocess.Popen([*cmd, "--port", str(port)], cwd=cwd,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        _wait_port(port, proc)
        yield port, proc
        if proc.poll() is not None:
            raise RuntimeError(f"the server died under load (exit {proc.returncode})")
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=15)


# ---- the Bokeh protocol, as a browser speaks it ---------------------------------------
class _Session:
    """One browser session: the page's HTML, its websocket and its document."""

    def __init__(self, ws: Any, receiver: Any, doc: dict[str, Any] | None) -> None:
        self.ws, self.receiver, self.doc = ws, receiver, doc

    async def send(self, msgtype: str, content: dict[str, Any],
                   buffers: dict[str, bytes] | None = None) -> None:
        """Send one message; ``buffers`` travel as binary frames, as a browser sends them."""
        header: dict[str, Any] = {"msgid": uuid.uuid4().hex, "msgtype": msgtype}
        if buffers:
            header["num_buffers"] = len(buffers)
        for part in (header, {}, content):
            await self.ws.write_message(json.dumps(part))
        for ref, payload in (buffers or {}).items():
            await self.ws.write_message(json.dumps({"id": ref}))
            await self.ws.write_message(payload, binary=True)

    async def frames(self) -> Any:
        """The decoded messages arriving (bytes frames joined to their message)."""
        while True:
            frame = await asyncio.wait_for(self.ws.read_message(), _DEADLINE)
            if frame is None:
                raise RuntimeError("the server closed the websocket")
            msg = await self.receiver.consume(frame)
            if msg is not None:
                yield msg

    def close(self) -> None:
        self.ws.close()


async def _open(port: int, *, pull: bool = True) -> _Session:
    from bokeh.protocol import Protocol
    from bokeh.protocol.receiver import Receiver
    from tornado.httpclient import AsyncHTTPClient, HTTPRequest
    from tornado.websocket import websocket_connect

    AsyncHTTPClient.configure(None, max_clients=1000)  # all loads at once, none queued
    html = (await AsyncHTTPClient().fetch(f"http://127.0.0.1:{port}/",
                                          connect_timeout=_DEADLINE,
                                          request_timeout=_DEADLINE)).body.decode()
    m = _TOKEN.search(html)
    if m is None:
        raise RuntimeError("the page carries no session token")
    request = HTTPRequest(f"ws://127.0.0.1:{port}/ws", connect_timeout=_DEADLINE,
                          request_timeout=_DEADLINE)
    ws = await websocket_connect(request, subprotocols=["bokeh", m[1]],
                                 max_message_size=256 * 1024 * 1024)
    session = _Session(ws, Receiver(Protocol()), None)
    async for msg in session.frames():
        if msg.msgtype == "ACK":
            break
    if pull:
        await session.send("PULL-DOC-REQ", {})
        async for msg in session.frames():
            if msg.msgtype == "PULL-DOC-REPLY":
                session.doc = msg.content.get("doc", {})
                if not session.doc.get("roots"):
                    raise RuntimeError("the pulled document has no roots")
                break
    return session


async def _load(port: int) -> float:
    """One page load: HTML, websocket, document; returns its wall time (s)."""
    t0 = time.perf_counter()
    session = await _open(port)
    session.close()
    return time.perf_counter() - t0


async def _parallel(port: int, n: int) -> tuple[float, list[float]]:
    t0 = time.perf_counter()
    times = await asyncio.gather(*(_load(port) for _ in range(n)))
    return time.perf_counter() - t0, list(times)


def _find(node: Any, test: Any) -> str | None:
    """The id of the first model in a document's JSON for which ``test(rep)`` holds."""
    if isinstance(node, dict):
        if node.get("type") == "object" and "id" in node and test(node):
            return str(node["id"])
        children = node.values()
    elif isinstance(node, list):
        children = node
    else:
        return None
    for child in children:
        found = _find(child, test)
        if found is not None:
            return found
    return None


def _typed(rep: dict[str, Any], name: str) -> bool:
    return str(rep.get("name", "")).endswith(name)


async def _upload(session: _Session, name: str, data: bytes, *,
                  time_column: str | None = None) -> tuple[float, str]:
    """Drop ``data`` on the page's upload widget; (seconds to the page's verdict, verdict)."""
    doc = session.doc
    dropper = _find(doc, lambda rep: _typed(rep, "FileDropper"))
    if dropper is None:
        raise RuntimeError("the page has no upload widget")
    if time_column is not None:
        tcol = _find(doc, lambda rep: _typed(rep, "TextInput") and "time column" in
                     json.dumps(rep.get("attributes", {}).get("title", "")))
        if tcol is None:
            raise RuntimeError("the page has no time-column field")
        await session.send("PATCH-DOC", {"events": [
            {"kind": "ModelChanged", "model": {"id": tcol}, "attr": "value",
             "new": time_column}]})
    chunks = [data[i:i + _CHUNK] for i in range(0, len(data), _CHUNK)]
    t0 = time.perf_counter()
    for k, chunk in enumerate(chunks, start=1):
        ref = f"upload-{k}"
        payload = {"type": "map", "entries": [
            ["name", name], ["chunk", k], ["total_chunks", len(chunks)],
            ["data", {"type": "bytes", "data": {"id": ref}}], ["type", "text/csv"]]}
        await session.send("PATCH-DOC", {"events": [{
            "kind": "MessageSent", "msg_type": "bokeh_event",
            "msg_data": {"type": "event", "name": "upload_event",
                         "values": {"model": {"id": dropper}, "data": payload}}}]},
            buffers={ref: chunk})
    async for msg in session.frames():
        if msg.msgtype != "PATCH-DOC":
            continue
        text = json.dumps(msg.content)
        for verdict in ("Loaded upload", "could not read", "upload refused"):
            if verdict in text:
                return time.perf_counter() - t0, verdict
    raise AssertionError("unreachable")  # pragma: no cover - frames() ends by raising


async def _drain(session: _Session, quiet: float = 2.0) -> None:
    """Read what the server still sends until it has been quiet for ``quiet`` seconds."""
    end = time.monotonic() + _DEADLINE
    while time.monotonic() < end:
        try:
            frame = await asyncio.wait_for(session.ws.read_message(), quiet)
        except TimeoutError:
            return
        if frame is None:
            return
        await session.receiver.consume(frame)


async def _ping(session: _Session) -> float:
    t0 = time.perf_counter()
    await session.send("SERVER-INFO-REQ", {})
    async for msg in session.frames():
        if msg.msgtype == "SERVER-INFO-REPLY":
            break
    return time.perf_counter() - t0


async def _stall(port: int, name: str, data: bytes, *,
                 time_column: str | None = None) -> tuple[float, float, float, str]:
    """Upload ``data`` in one session while other sessions keep asking the server.

    Another session's websocket is pinged every 50 ms, and a fresh page is
    loaded every 0.25 s (after the previous one), for as long as the upload
    is being handled.
    Returns (upload seconds, longest ping reply, longest page load beyond
    the median page load before the upload, the page's verdict).
    """
    before = sorted([await _load(port) for _ in range(5)])[2]
    uploader, other = await _open(port), await _open(port, pull=False)
    longest = {"ping": 0.0, "page": 0.0}
    done = asyncio.Event()

    async def ping() -> None:
        while not done.is_set():
            longest["ping"] = max(longest["ping"], await _ping(other))
            await asyncio.sleep(0.05)

    async def pages() -> None:  # a browser's pace, not back to back (that would be a load)
        while not done.is_set():
            longest["page"] = max(longest["page"], await _load(port) - before)
            await asyncio.sleep(0.25)

    tasks = [asyncio.create_task(ping()), asyncio.create_task(pages())]
    try:
        took, verdict = await _upload(uploader, name, data, time_column=time_column)
        await _drain(uploader)  # the charts' data follow the status line
    finally:
        done.set()
        await asyncio.wait_for(asyncio.gather(*tasks), _DEADLINE)
        uploader.close()
        other.close()
    return took, longest["ping"], longest["page"], verdict


# ---- load on the machine --------------------------------------------------------------
_HOG = "import time\nend = time.monotonic() + float({s})\nwhile time.monotonic() < end: pass\n"


@contextlib.contextmanager
def _hogs(n: int, seconds: float) -> Iterator[None]:
    """``n`` busy-loop processes, each ending by itself after ``seconds`` (or at exit)."""
    procs = [subprocess.Popen([sys.executable, "-c", _HOG.format(s=seconds)])
             for _ in range(n)]
    try:
        if procs:
            time.sleep(30)  # let the 1-minute load average see them
        yield
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            p.wait(timeout=15)


def _load_average() -> str:
    with contextlib.suppress(OSError, AttributeError):
        return "{:.2f} {:.2f} {:.2f}".format(*os.getloadavg())
    return "n/a"


_FLOOR = textwrap.dedent("""
    import sys, panel as pn
    port = int(sys.argv[sys.argv.index("--port") + 1])
    pn.serve({"/": lambda: pn.Column(pn.pane.Markdown("# hello"))}, port=port,
             address="127.0.0.1", show=False, title="floor",
             allow_websocket_origin=[f"127.0.0.1:{port}"], threaded=False)
""")


def _rounds(values: list[float]) -> str:
    return f"{statistics.median(values):>7.2f}s {max(values):>7.2f}s"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--loads", type=int, default=50, help="parallel page loads (50)")
    parser.add_argument("--rounds", type=int, default=3, help="repetitions (3)")
    parser.add_argument("--hogs", type=int, default=0,
                        help="busy-loop processes beside the measurement (0)")
    args = parser.parse_args()
    n, rounds = args.loads, max(1, args.rounds)
    foreign = foreign_csv_bytes()
    big = foreign_csv_bytes(tiles=106)
    apps = {f"vvtlab app --workers {w}": w for w in (1, 2)}
    floor_label = "Panel, one Markdown pane"
    loads: dict[str, list[float]] = {label: [] for label in (*apps, floor_label)}
    first: dict[str, list[float]] = {label: [] for label in apps}
    stalls: dict[str, list[tuple[float, float, float]]] = {label: [] for label in apps}
    verdicts: set[str] = set()
    with tempfile.TemporaryDirectory() as tmp, _hogs(args.hogs, 30 + 1200):
        work = Path(tmp)
        base = [sys.executable, "-c",
                "import sys; from vvtlab.cli import main; sys.exit(main())",
                "app", "--host", "127.0.0.1", "--workdir", str(work)]
        floor = [sys.executable, "-c", _FLOOR]
        before = _load_average()
        for _ in range(rounds):
            with _server(floor, work) as (port, _proc):
                asyncio.run(_parallel(port, 1))  # warm-up (imports)
                loads[floor_label].append(asyncio.run(_parallel(port, n))[0])
            for label, workers in apps.items():
                with _server([*base, "--workers", str(workers)], work) as (port, _proc):
                    asyncio.run(_parallel(port, 2 * workers))  # warm-up (each worker)
                    loads[label].append(asyncio.run(_parallel(port, n))[0])

                    async def contact(port: int = port) -> tuple[float, str]:
                        session = await _open(port)
                        try:
                            return await _upload(session, "bench-pc export.csv", foreign,
                                                 time_column="time_s")
                        finally:
                            session.close()

                    took, verdict = asyncio.run(contact())
                    first[label].append(took)
                    verdicts.add(verdict)
                    took, ping, page, verdict = asyncio.run(
                        _stall(port, "big.csv", big, time_column="time_s"))
                    stalls[label].append((took, ping, page))
                    verdicts.add(verdict)
        after = _load_average()
    print(f"load average (1, 5, 15 min) before {before}, after {after}; "
          f"{os.cpu_count()} CPUs; {args.hogs} busy-loop processes beside; {rounds} rounds")
    print(f"{'measurement':<64} {'median':>8} {'worst':>8}")
    for label, values in loads.items():
        print(f"{f'{n} parallel page loads, {label}':<64} {_rounds(values)}")
    for label in apps:
        print(f"{label}:")
        print(f"{f'  foreign CSV upload ({len(foreign) / 1e3:.0f} kB) to record shown':<64} "
              f"{_rounds(first[label])}")
        print(f"{f'  valid CSV upload ({len(big) / 1e6:.1f} MB) to record shown':<64} "
              f"{_rounds([s[0] for s in stalls[label]])}")
        print(f"{'    meanwhile: longest reply to another session (ping)':<64} "
              f"{_rounds([s[1] for s in stalls[label]])}")
        print(f"{'    meanwhile: longest page load beyond an idle one':<64} "
              f"{_rounds([s[2] for s in stalls[label]])}")
    print(f"page verdicts: {sorted(verdicts)}")
    print(json.dumps({"loads": loads, "first_contact": first,
                      "stalls": stalls, "load_average": after}))


if __name__ == "__main__":
    main()

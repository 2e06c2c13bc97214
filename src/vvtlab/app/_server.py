"""Serving the workbench: a local Bokeh/Panel server, loopback by default."""

from __future__ import annotations

import contextlib
import importlib
import os
import sys
import threading
import time
from pathlib import Path
from typing import Any

from vvtlab._validate import check_integer
from vvtlab.app._uploads import DEFAULT_MAX_UPLOAD_BYTES

__all__ = ["serve"]

_LOOPBACK = ("127.0.0.1", "localhost", "::1")


def _exit_with_parent(parent: int, period: float = 0.5) -> None:
    """In a forked worker: end this process once the serving parent is gone.

    Tornado's parent only waits for its workers; when it is killed (SIGTERM,
    SIGKILL) nothing tells them, and they would go on holding the port.
    """
    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(period)
        os._exit(0)

    threading.Thread(target=watch, name="vvtlab-parent-watch", daemon=True).start()


def serve(*, port: int = 8050, host: str = "127.0.0.1", workdir: str | os.PathLike[str] = ".",
          max_upload_bytes: int = DEFAULT_MAX_UPLOAD_BYTES, show: bool = False,
          start: bool = True, workers: int = 1) -> Any:
    """Serve the workbench at ``http://host:port/``.

    Parameters
    ----------
    port : int, optional
        TCP port (1..65535), default 8050.
    host : str, optional
        Address to bind; the loopback ``127.0.0.1`` by default, so the page is
        reachable from this machine only.  Give ``0.0.0.0`` deliberately to
        allow remote access.
    workdir : path-like, optional
        The only folder the server writes into (uploads are staged in
        ``workdir/.uploads`` and removed; models and controllers go to
        ``workdir/models`` and ``workdir/controllers``).
    max_upload_bytes : int, optional
        Uploads above this size are refused with a message on the page
        (default 100 MB).
    show : bool, optional
        Open a browser tab.
    start : bool, optional
        Block and run the server (default); ``False`` returns it unstarted.
    workers : int, optional
        Server processes sharing the port, each building the pages of its
        sessions (Bokeh's ``num_procs``, forked once the port is bound, with
        Panel's ``reuse_sessions`` so that a page's HTML costs no second page
        build in whichever process serves it; the workers end with their
        parent).  Default 1: one process, whose uploads and identifications
        run in worker threads off the event loop.  On the 2-core machine the
        workbench was measured on under other load, 2 workers were no faster
        for 50 parallel page loads and let a 15 MB upload hold other sessions
        up for up to 3 s instead of 0.4 s (``benchmarks/app_load.py``); more
        idle cores may change that.  More than 1 needs ``start=True`` and Linux.

    Returns
    -------
    panel.io.server.Server
        Only when ``start`` is false (otherwise this call blocks).

    Raises
    ------
    TypeError
        On a port, size limit or worker count that is not an integer.
    ValueError
        On a port outside 1..65535, an empty host, a non-positive size limit,
        or ``workers > 1`` without ``start`` or off Linux.
    FileNotFoundError
        If ``workdir`` does not exist.
    """
    check_integer(port, "serve: port", lo=1, hi=65535)
    if not isinstance(host, str) or not host.strip():
        raise ValueError(f"host must be a non-empty address, got {host!r}")
    check_integer(max_upload_bytes, "serve: max_upload_bytes", lo=1)
    check_integer(workers, "serve: workers", lo=1, hi=64)
    if workers > 1 and not start:
        raise ValueError("serve: workers > 1 needs start=True (the worker processes are "
                         f"forked from the serving process), got workers={workers}")
    if workers > 1 and sys.platform != "linux":
        raise ValueError(f"serve: workers > 1 is supported on Linux only, got workers={workers} "
                         f"on {sys.platform}")
    folder = Path(workdir).resolve()
    if not folder.is_dir():
        raise FileNotFoundError(f"workdir does not exist: {folder}")
    try:
        import panel as pn
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise ImportError("the workbench needs Panel: pip install 'vvtlab[app]'") from exc

    from vvtlab.app._ui import create_app
    from vvtlab.app._uploads import remove_stale_uploads

    remove_stale_uploads(folder)  # left only by a server that was killed mid-read
    # CSV uploads are parsed in-process by pandas: imported before the port opens, so
    # that the first upload (a newcomer's first contact) does not wait for it
    with contextlib.suppress(ImportError):
        importlib.import_module("pandas")

    def page() -> Any:
        return create_app(folder, max_upload_bytes=max_upload_bytes)

    origins = [f"{host}:{port}"]
    if host in _LOOPBACK:
        origins += [f"{h}:{port}" for h in ("127.0.0.1", "localhost")]
    # An upload travels in chunks of 4 MB (FileDropper); a message larger than
    # this limit closes only that browser session's connection.
    ws_limit = 16 * 1024 * 1024
    parent = os.getpid()
    if workers > 1:
        # the page's HTML is rendered from one kept session; the document is built
        # once, for the websocket, in whichever worker the browser's connection reaches
        pn.config.reuse_sessions = True
    if start:  # this process is the server's: its identifications run in worker threads
        from vvtlab._blas import one_blas_thread_for_this_process

        one_blas_thread_for_this_process()
    server = pn.serve(
        {"/": page}, port=port, address=host, show=False, start=False,
        title="vvtlab workbench", allow_websocket_origin=sorted(set(origins)),
        websocket_max_message_size=ws_limit, threaded=False, num_procs=workers)
    # with workers > 1 this runs in each forked worker; tornado numbers them 0, 1, ...
    from tornado.process import task_id

    first = task_id() in (None, 0)
    if workers > 1:
        _exit_with_parent(parent)
    if first:
        procs = f", {workers} worker processes" if workers > 1 else ""
        print(f"vvtlab app: serving http://{host}:{port}/ (working folder {folder}{procs}; "
              "Ctrl+C stops)", file=sys.stderr, flush=True)
    if not start:
        return server
    server.start()
    if show and first:
        server.io_loop.add_callback(server.show, "/")
    try:
        server.io_loop.start()
    except KeyboardInterrupt:  # pragma: no cover - interactive
        pass
    finally:
        server.stop()
    return None

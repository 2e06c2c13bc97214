"""Serving the workbench: a local Bokeh/Panel server, loopback by default."""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

from vvtlab._validate import check_integer
from vvtlab.app._uploads import DEFAULT_MAX_UPLOAD_BYTES

__all__ = ["serve"]

_LOOPBACK = ("127.0.0.1", "localhost", "::1")


def serve(*, port: int = 8050, host: str = "127.0.0.1", workdir: str | os.PathLike[str] = ".",
          max_upload_bytes: int = DEFAULT_MAX_UPLOAD_BYTES, show: bool = False,
          start: bool = True) -> Any:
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

    Returns
    -------
    panel.io.server.Server
        Only when ``start`` is false (otherwise this call blocks).

    Raises
    ------
    TypeError
        On a port or size limit that is not an integer.
    ValueError
        On a port outside 1..65535, an empty host or a non-positive size limit.
    FileNotFoundError
        If ``workdir`` does not exist.
    """
    check_integer(port, "serve: port", lo=1, hi=65535)
    if not isinstance(host, str) or not host.strip():
        raise ValueError(f"host must be a non-empty address, got {host!r}")
    check_integer(max_upload_bytes, "serve: max_upload_bytes", lo=1)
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

    def page() -> Any:
        return create_app(folder, max_upload_bytes=max_upload_bytes)

    origins = [f"{host}:{port}"]
    if host in _LOOPBACK:
        origins += [f"{h}:{port}" for h in ("127.0.0.1", "localhost")]
    # An upload travels in chunks of 4 MB (FileDropper); a message larger than
    # this limit closes only that browser session's connection.
    ws_limit = 16 * 1024 * 1024
    server = pn.serve(
        {"/": page}, port=port, address=host, show=show, start=False,
        title="vvtlab workbench", allow_websocket_origin=sorted(set(origins)),
        websocket_max_message_size=ws_limit, threaded=False)
    print(f"vvtlab app: serving http://{host}:{port}/ (working folder {folder}; "
          "Ctrl+C stops)", file=sys.stderr, flush=True)
    if not start:
        return server
    server.start()
    try:
        server.io_loop.start()
    except KeyboardInterrupt:  # pragma: no cover - interactive
        pass
    finally:
        server.stop()
    return None

"""``vvtlab app``: serve the identification and design workbench in the browser."""

from __future__ import annotations

import argparse
from typing import Any


def register(sub: Any) -> argparse.ArgumentParser:
    p: argparse.ArgumentParser = sub.add_parser(
        "app", help="serve the identification/design workbench as a local web page",
        description="Serve the browser workbench (load a record, identify with sliders for "
                    "the Markov count and the order, save the model, design OCC/PI, export). "
                    "Binds to the loopback address unless --host says otherwise; writes only "
                    "below --workdir.")
    p.add_argument("--port", type=int, default=8050, help="TCP port (default 8050)")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to bind (default 127.0.0.1: this machine only)")
    p.add_argument("--workdir", default=".",
                   help="folder the server writes models/controllers into (default: .)")
    p.add_argument("--max-upload-mb", type=float, default=100.0,
                   help="refuse uploads above this size in MB of 10^6 bytes (default 100)")
    p.add_argument("--workers", type=int, default=1,
                   help="server processes building pages concurrently, Linux only "
                        "(default 1; see docs/app.md)")
    p.add_argument("--show", action="store_true", help="open a browser tab")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    if not 0 < args.max_upload_mb <= 10_000:
        raise ValueError(f"--max-upload-mb must be in (0, 10000], got {args.max_upload_mb}")
    if not 1 <= args.port <= 65535:
        raise ValueError(f"--port must be in 1..65535, got {args.port}")
    if not 1 <= args.workers <= 64:
        raise ValueError(f"--workers must be in 1..64, got {args.workers}")
    try:
        import panel  # noqa: F401  (the optional 'app' extra)
    except ImportError as exc:
        raise ValueError("the workbench needs Panel: pip install 'vvtlab[app]' "
                         f"({exc})") from exc
    from vvtlab.app import serve

    serve(port=args.port, host=args.host, workdir=args.workdir,
          max_upload_bytes=int(args.max_upload_mb * 1_000_000), show=args.show,
          workers=args.workers)
    return 0

"""Browser workbench for identification and control design (the thesis's PRBS-GUI).

Start it with ``vvtlab app`` (see docs/app.md), or show it in a Jupyter
notebook with ``vvtlab.app.create_app()``.

Functions and classes
---------------------
serve
    Serve the workbench on a local port (loopback by default).
create_app
    The page for one session, as a Panel layout (needs ``vvtlab[app]``).
Workbench
    The page's state and actions without any web framework.
IdentifySettings
    The identification step's settings (mirrors ``vvtlab identify``).
read_upload, UploadError
    Safe reading of uploaded record files (size limit, server-chosen names).
example_file, generate_example_record
    The virtual-bench example record (HIL, thesis §3.4), simulated on first use.
"""

from vvtlab.app._example import example_file, generate_example_record
from vvtlab.app._server import serve
from vvtlab.app._session import Workbench, safe_name
from vvtlab.app._settings import IdentifySettings
from vvtlab.app._ui import create_app
from vvtlab.app._uploads import DEFAULT_MAX_UPLOAD_BYTES, UploadError, read_upload

__all__ = [
    "DEFAULT_MAX_UPLOAD_BYTES",
    "IdentifySettings",
    "UploadError",
    "Workbench",
    "create_app",
    "example_file",
    "generate_example_record",
    "read_upload",
    "safe_name",
    "serve",
]

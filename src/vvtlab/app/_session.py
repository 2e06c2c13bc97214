"""The workbench's state and actions, independent of any web framework.

:class:`Workbench` holds one user's record, settings and results and does
every step of the page by calling vvtlab's library functions; the Panel
front end (:mod:`vvtlab.app._ui`) only turns widget events into these calls
and results into charts.  Everything the workbench writes goes below its
``workdir``, under names the workbench makes itself.
"""

from __future__ import annotations

import contextlib
import os
import re
import sys
import unicodedata
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vvtlab.app import _backend
from vvtlab.app._backend import metadata_number, metadata_text
from vvtlab.app._example import EXAMPLE_NAME, example_file
from vvtlab.app._settings import PI_DEFAULTS, IdentifySettings
from vvtlab.app._uploads import DEFAULT_MAX_UPLOAD_BYTES, read_upload
from vvtlab.io import Record, read_record

__all__ = [
    "PI_DEFAULTS",
    "IdentifySettings",
    "Workbench",
    "safe_name",
]  # PI_DEFAULTS and IdentifySettings live in vvtlab.app._settings

#: Characters kept in a saved file's name besides letters and digits (of any script).
_KEEP = "_.-"
_MAX_NAME_BYTES = 120


def _name_char(c: str) -> bool:
    if not (c.isalnum() or c in _KEEP):
        return False
    try:
        c.encode(sys.getfilesystemencoding())
    except UnicodeEncodeError:  # e.g. an ASCII-only file system encoding
        return False
    return True


def safe_name(text: str, *, default: str, suffix: str) -> str:
    """A file name made from user text: letters, digits and ``_.-``, no leading dot.

    Letters and digits of any script are kept (NFC-normalized) when the file
    system's encoding can hold them; every other run of characters becomes
    one ``_``.  The result is a bare name (no folder part) ending in
    ``suffix``; it is always placed by the caller inside a folder the
    workbench owns.  Different texts can give the same name (``a/b`` and
    ``a:b``); :meth:`Workbench.save_model` gives such a collision a distinct
    name instead of overwriting.

    Examples
    --------
    >>> safe_name("../../Öl-Messung 1", default="model", suffix=".json")
    'Öl-Messung_1.json'
    >>> safe_name("..", default="model", suffix=".json")
    'model.json'
    """
    base = unicodedata.normalize("NFC", text.strip()) if isinstance(text, str) else ""
    if base.lower().endswith(suffix):
        base = base[: -len(suffix)]
    kept: list[str] = []
    for c in base:  # a run of other characters becomes one "_"
        if _name_char(c):
            kept.append(c)
        elif not kept or kept[-1] != "\0":
            kept.append("\0")
    base = "".join(kept).replace("\0", "_").strip("._-")[:64]
    while len(base.encode("utf-8")) > _MAX_NAME_BYTES:
        base = base[:-1]
    return (base.rstrip("._-") or default) + suffix


@dataclass
class Workbench:
    """One user's workbench session.

    Parameters
    ----------
    workdir : path-like
        Folder the session may write into (uploads are staged in
        ``workdir/.uploads``, models go to ``workdir/models``, controllers to
        ``workdir/controllers``).
    max_upload_bytes : int
        Uploads larger than this are refused.
    """

    workdir: Path
    max_upload_bytes: int = DEFAULT_MAX_UPLOAD_BYTES
    record: Record | None = None
    source: str = ""
    result: Any = None
    settings: IdentifySettings | None = None
    design: Any = None
    #: the time column the loaded record was read with ("" for ``t`` or none)
    time_column: str = ""
    #: (folder, suffix, typed name) -> the file this session saved under it
    _saved: dict[tuple[str, str, str], Path] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.workdir = Path(self.workdir).resolve()
        if not self.workdir.is_dir():
            raise FileNotFoundError(f"workdir does not exist: {self.workdir}")

    # ---- step 1: data ---------------------------------------------------
    def load_example(self) -> Record:
        """Load the virtual-bench example record (simulated on first use)."""
        self.record = read_record(example_file(self.workdir))
        self.source = f"example: {EXAMPLE_NAME}"
        self.time_column = ""
        self.result = None
        self.design = None
        return self.record

    def load_upload(self, data: bytes, filename: str, *, dt: float | None = None,
                    time_column: str | None = None) -> Record:
        """Load an uploaded record (see :func:`vvtlab.app._uploads.read_upload`)."""
        rec = read_upload(data, filename, workdir=self.workdir,
                          max_bytes=self.max_upload_bytes, dt=dt, time_column=time_column)
        self.record = rec
        self.time_column = time_column or ""
        shown = re.sub(r"[^\w .()-]", "_", os.path.basename(str(filename)))[:80]
        self.source = f"upload: {shown}"
        self.result = None
        self.design = None
        return rec

    def _need_record(self) -> Record:
        if self.record is None:
            raise ValueError("no record loaded: upload a file or load the example first")
        return self.record

    def input_channels(self) -> list[str]:
        """Channels on the fast grid (possible inputs)."""
        return list(self._need_record().fast)

    def output_channels(self) -> list[str]:
        """All channels (possible outputs), event channels first."""
        rec = self._need_record()
        return [*rec.events, *rec.fast]

    def record_summary(self) -> str:
        """Markdown description of the loaded record."""
        rec = self._need_record()
        lines = [f"**{self.source}** — {rec.n_samples} samples at dt = {rec.dt:g} s "
                 f"({rec.n_samples * rec.dt:.2f} s)", ""]
        for name in rec.fast:
            unit = rec.units.get(name, "")
            lines.append(f"- fast channel `{name}` {unit}")
        for name, ch in rec.events.items():
            unit = rec.units.get(name, "")
            period = float(np.mean(np.diff(ch.times))) if len(ch) > 1 else float("nan")
            lines.append(f"- event channel `{name}` {unit}: {len(ch)} samples, "
                         f"mean period {period * 1e3:.2f} ms")
        for key, value in rec.metadata.items():
            lines.append(f"- {key}: {value}")
        return "\n".join(lines)

    def guess_settings(self) -> dict[str, Any]:
        """Defaults for the widgets from the record's channels and metadata.

        Any record :func:`vvtlab.io.read_record` reads gives a guess: the
        metadata keys vvtlab writes (``controller``, ``prbs_order``,
        ``bench``, ``rpm``) are used when present and well-formed, never
        required.  ``"from_metadata"`` says whether the setup came from them
        (otherwise it is the open-loop default and the user's choice).
        """
        rec = self._need_record()
        md = rec.metadata
        ins = self.input_channels()
        outs = self.output_channels()
        # no fast channel (a record of event channels only): no input to offer
        inp = "r" if "r" in ins else (ins[0] if ins else "")
        # an event channel (cam phase) if any, else the last other fast channel
        others = [c for c in outs if c != inp]
        controller = metadata_text(md, "controller")
        prbs = metadata_text(md, "prbs_order")
        bench = metadata_text(md, "bench")
        return {
            "input": inp,
            "output": (list(rec.events) or others[-1:] or outs)[0],
            "setup": "controller" if controller else "open-loop",
            "from_metadata": bool(controller),
            "controller": controller,
            "prbs_order": int(prbs) if prbs.isdigit() and 2 <= int(prbs) <= 20 else None,
            "markov": 60,
            "order": 2,
            "bench": bench,
            "rpm": metadata_number(md, "rpm"),
            "pi": PI_DEFAULTS.get(bench),
        }

    # ---- step 2: identification -----------------------------------------
    def channel_data(self, name: str) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
        """Values of a channel and, for an event channel, its sample times."""
        return _backend.channel_data(self._need_record(), name)

    def input_data(self, settings: IdentifySettings) -> NDArray[np.float64]:
        """The excitation: ``(N,)`` for one input, ``(N, 2)`` for the general setup."""
        return _backend.input_data(self._need_record(), settings)

    def compute_identification(self, settings: IdentifySettings, *,
                               auto_order: bool = False) -> Any:
        """Run :func:`vvtlab.identify` on the loaded record; the session is not changed.

        ``auto_order``: the order is the library's choice (``order="auto"``,
        see :func:`vvtlab.app._backend.identify`), not ``settings.order``.
        Safe to call from a worker thread; :meth:`accept` then keeps the result.
        """
        return _backend.identify(self._need_record(), settings, auto_order=auto_order)

    def identification_view(self, settings: IdentifySettings,
                            result: Any = None) -> _backend.IdentificationView:
        """The charts' numbers for ``result`` (default: the session's model)."""
        result = self.result if result is None else result
        if result is None:
            raise ValueError("no identified model yet: run the identification first")
        settings = _backend.settings_used(result, settings)
        return _backend.identification_view(self._need_record(), settings, result,
                                            command=self.cli_command(settings))

    def accept(self, result: Any, settings: IdentifySettings) -> None:
        """Make ``result`` (identified with ``settings``) the session's model.

        The settings kept carry the order the model was realized with (the
        library's choice after ``auto_order``).
        """
        self.result = result
        self.settings = _backend.settings_used(result, settings)
        self.design = None

    def identify(self, settings: IdentifySettings) -> Any:
        """Identify a model with :func:`vvtlab.identify` and keep the result."""
        result = self.compute_identification(settings)
        self.accept(result, settings)
        return result

    def cli_command(self, settings: IdentifySettings, *, data: str = "DATA.csv",
                    output: str = "model.json") -> str:
        """The ``vvtlab identify`` command line with the same settings.

        An event channel's own sample times are used by both (the CLI's
        ``--output-time`` default); the time column the record was read with
        is passed as ``--time-column`` when it is not ``t``.
        """
        return _backend.cli_command(self._need_record(), settings, data=data, output=output,
                                    time_column=self.time_column or None)

    def _claim(self, folder_name: str, text: str, *, default: str, suffix: str) -> Path:
        """A new file in ``workdir/folder_name`` for the typed name; nothing is overwritten.

        The name is :func:`safe_name` of ``text``; when that file exists it
        gets ``-2``, ``-3``, ... (texts that sanitize alike, such as ``a/b``
        and ``a\\0b``, or a file of another session), unless this session
        saved it under the very same text (saving again updates it).  The
        file is created empty here (exclusively, so two sessions cannot
        claim the same name); the caller replaces it atomically.
        """
        folder = self.workdir / folder_name
        folder.mkdir(exist_ok=True)
        key = (folder_name, suffix, text if isinstance(text, str) else "")
        own = self._saved.get(key)
        if own is not None and own.is_file():
            return own
        name = safe_name(text, default=default, suffix=suffix)
        stem = name[: -len(suffix)]
        for k in range(1, 1000):
            path = folder / (name if k == 1 else f"{stem}-{k}{suffix}")
            try:
                os.close(os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644))
            except FileExistsError:
                continue
            self._saved[key] = path
            return path
        raise ValueError(f"name: {folder_name}/ already holds {name} and 998 numbered "
                         "variants of it; choose another name")

    def _write_claimed(self, folder_name: str, text: str, *, default: str, suffix: str,
                       write: Any) -> Path:
        """Claim a path (see :meth:`_claim`) and fill it with ``write(path)``."""
        text = text if isinstance(text, str) else ""
        key = (folder_name, suffix, text)
        existed = key in self._saved
        path = self._claim(folder_name, text, default=default, suffix=suffix)
        try:
            write(path)
        except BaseException:
            if not existed:  # give the reserved name back
                self._saved.pop(key, None)
                with contextlib.suppress(OSError):
                    if path.stat().st_size == 0:
                        path.unlink()
            raise
        return path

    def save_model(self, name: str) -> Path:
        """Save the identified model as ``workdir/models/<name>.json`` (CLI format).

        The name is made safe (:func:`safe_name`) and never overwrites another
        file (see :meth:`_claim`); the path written is returned.
        """
        if self.result is None or self.settings is None:
            raise ValueError("no identified model yet: run the identification first")
        rec = self._need_record()
        settings, result = self.settings, self.result

        def write(path: Path) -> None:
            _backend.save_identified(path, result, settings, record=rec, source=self.source)

        return self._write_claimed("models", name, default="model", suffix=".json",
                                   write=write)

    # ---- step 3: design ---------------------------------------------------
    def ybar_suggestion(self, *, W: Any, V: Any, kp: Any = None, ki: Any = None,
                        result: Any = None) -> Any:
        """The default OCC bound for the identified model (:func:`vvtlab.design.suggest_ybar`).

        ``result`` defaults to the session's model; the PI ``kp + ki/s`` is the
        baseline whose output variance is reported beside.
        """
        result = self.result if result is None else result
        if result is None:
            raise ValueError("no identified model yet: run the identification first")
        return _backend.ybar_suggestion(result, W=W, V=V, kp=kp, ki=ki)

    def design_controller(self, kind: str, opts: dict[str, Any]) -> Any:
        """Design OCC or PI for the identified plant and simulate a step (library calls)."""
        if self.result is None or self.record is None:
            raise ValueError("no identified model yet: run the identification first")
        view = _backend.design_and_simulate(self.record, self.result, kind, opts)
        self.design = view
        return view

    def export_controller(self, name: str, fmt: str) -> Path:
        """Export the designed controller to ``workdir/controllers`` (JSON or C).

        Names are handled as in :meth:`save_model` (safe, never overwriting).
        """
        if self.design is None:
            raise ValueError("no controller designed yet: press 'Design and simulate' first")
        if fmt not in ("JSON", "C"):
            raise ValueError(f"fmt must be 'JSON' or 'C', got {fmt!r}")
        suffix = ".json" if fmt == "JSON" else ".c"
        controller, dt = self.design.controller, self._need_record().dt
        return self._write_claimed(
            "controllers", name, default="controller", suffix=suffix,
            write=lambda path: _backend.export_controller(controller, path, fmt, dt=dt,
                                                          source=self.source))

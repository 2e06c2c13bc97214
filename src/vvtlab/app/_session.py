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
import shlex
import sys
import unicodedata
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from vvtlab.app._backend import metadata_number, metadata_text
from vvtlab.app._example import EXAMPLE_NAME, example_file
from vvtlab.app._uploads import DEFAULT_MAX_UPLOAD_BYTES, read_upload
from vvtlab.io import Record, read_record

__all__ = [
    "PI_DEFAULTS",
    "IdentifySettings",
    "Workbench",
    "safe_name",
]

Setup = Literal["open-loop", "controller", "compensator", "general"]
SETUPS: tuple[str, ...] = ("open-loop", "controller", "compensator", "general")
Method = Literal["auto", "prbs", "white", "general"]
METHODS: tuple[str, ...] = ("auto", "prbs", "white", "general")

#: PI gains (kp V/°CA, ki V/(°CA·s)) offered for a record of a known virtual bench.
#: ``hydraulic-bench``: the thesis's tuned bench baseline (3.28), 0.2 + 0.1/s.
#: ``hil``: the HIL model (3.25) has a DC gain of 1 °CA/V, about 45 times less than
#: the hydraulic bench, so (3.28) barely moves it (3 of 10 °CA after 3 s); 0.5 + 10/s
#: reaches a 10 °CA step in about 0.2 s without overshoot on the example record
#: (tests/test_app.py checks it on the virtual bench).
PI_DEFAULTS: dict[str, tuple[float, float]] = {
    "hil": (0.5, 10.0),
    "hydraulic-bench": (0.2, 0.1),
}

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


@dataclass(frozen=True)
class IdentifySettings:
    """What the identification step needs; mirrors ``vvtlab identify``'s options.

    Attributes
    ----------
    input, output : str
        Channel names (the output may be an event channel; its sample times
        are then passed as ``output_times``).
    markov : int
        Number of Markov parameters ``q``.
    order : int
        Model order ``n``.
    setup : str
        ``"open-loop"``, ``"controller"``, ``"compensator"`` or ``"general"``.
    controller : str or None
        Controller spec as the CLI takes it (``"P:0.5"``, ``"PI:0.2,0.1"``).
    prbs_order : int or None
        PRBS order ``n`` of the excitation, if known.
    method : str
        Markov estimator (``"auto"``, ``"prbs"``, ``"white"``, ``"general"``).
    """

    input: str
    output: str
    markov: int
    order: int
    setup: str = "open-loop"
    controller: str | None = None
    prbs_order: int | None = None
    method: str = "auto"

    @property
    def inputs(self) -> tuple[str, ...]:
        """Input channel names (``input`` is ``"r"`` or ``"r1,r2"`` as for the CLI)."""
        return tuple(c.strip() for c in self.input.split(",") if c.strip())

    def __post_init__(self) -> None:
        for name in ("markov", "order"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
                raise ValueError(f"{name} must be a positive integer, got {value!r}")
        if self.order >= self.markov:
            raise ValueError(f"order must be below the number of Markov parameters "
                             f"({self.markov}), got {self.order}")
        if self.setup not in SETUPS:
            raise ValueError(f"setup must be one of {SETUPS}, got {self.setup!r}")
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {self.method!r}")
        ins = self.inputs
        if self.setup == "general" and len(ins) != 2:
            raise ValueError("input: the 'general' setup needs the two excitations r1 and r2 "
                             f"(two input channels), got {list(ins)}")
        if self.setup != "general" and len(ins) != 1:
            raise ValueError(f"input: the {self.setup!r} setup takes one input channel, "
                             f"got {list(ins)}")
        if self.setup != "open-loop" and not self.controller:
            raise ValueError(f"controller: the {self.setup!r} setup needs the controller "
                             "used in the experiment (e.g. P:0.5 or PI:0.2,0.1)")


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
        self.result = None
        self.design = None
        return self.record

    def load_upload(self, data: bytes, filename: str, *, dt: float | None = None,
                    time_column: str | None = None) -> Record:
        """Load an uploaded record (see :func:`vvtlab.app._uploads.read_upload`)."""
        rec = read_upload(data, filename, workdir=self.workdir,
                          max_bytes=self.max_upload_bytes, dt=dt, time_column=time_column)
        self.record = rec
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
        rec = self._need_record()
        if name in rec.fast:
            return np.asarray(rec.fast[name]), None
        if name in rec.events:
            return np.asarray(rec.events[name].values), np.asarray(rec.events[name].times)
        raise ValueError(f"channel {name!r} is not in the record; it has {list(rec.channels)}")

    def input_data(self, settings: IdentifySettings) -> NDArray[np.float64]:
        """The excitation: ``(N,)`` for one input, ``(N, 2)`` for the general setup."""
        cols = [self.channel_data(c)[0] for c in settings.inputs]
        return cols[0] if len(cols) == 1 else np.column_stack(cols)

    def compute_identification(self, settings: IdentifySettings) -> Any:
        """Run :func:`vvtlab.identify` on the loaded record; the session is not changed.

        Safe to call from a worker thread; :meth:`accept` then keeps the result.
        """
        from vvtlab.app import _backend

        rec = self._need_record()
        for name in settings.inputs:
            if name not in rec.fast:
                raise ValueError(f"input must be a fast channel of the record "
                                 f"({list(rec.fast)}), got {name!r}")
        u = self.input_data(settings)
        y, times = self.channel_data(settings.output)
        return _backend.identify(u, y, dt=rec.dt, t0=rec.t0, output_times=times,
                                 settings=settings)

    def accept(self, result: Any, settings: IdentifySettings) -> None:
        """Make ``result`` (identified with ``settings``) the session's model."""
        self.result = result
        self.settings = settings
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
        ``--output-time`` default).
        """
        rec = self._need_record()
        args = ["vvtlab", "identify", data, "--input", settings.input,
                "--output", settings.output, "--dt", repr(rec.dt)]
        args += ["--markov", str(settings.markov), "--order", str(settings.order),
                 "--setup", settings.setup]
        if settings.controller and settings.setup != "open-loop":
            args += ["--controller", settings.controller]
        if settings.prbs_order:
            args += ["--prbs-order", str(settings.prbs_order)]
        if settings.method != "auto":
            args += ["--method", settings.method]
        args += ["-o", output]
        return shlex.join(args)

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
        from vvtlab.app import _backend

        if self.result is None or self.settings is None:
            raise ValueError("no identified model yet: run the identification first")
        rec = self._need_record()
        settings, result = self.settings, self.result

        def write(path: Path) -> None:
            _backend.save_identified(path, result, settings, source=self.source,
                                     event_output=settings.output in rec.events)

        return self._write_claimed("models", name, default="model", suffix=".json",
                                   write=write)

    # ---- step 3: design ---------------------------------------------------
    def design_controller(self, kind: str, opts: dict[str, Any]) -> Any:
        """Design OCC or PI for the identified plant and simulate a step (library calls)."""
        from vvtlab.app import _backend

        view = _backend.design_and_simulate(self, kind, opts)
        self.design = view
        return view

    def export_controller(self, name: str, fmt: str) -> Path:
        """Export the designed controller to ``workdir/controllers`` (JSON or C).

        Names are handled as in :meth:`save_model` (safe, never overwriting).
        """
        from vvtlab.app import _backend

        if self.design is None:
            raise ValueError("no controller designed yet: press 'Design and simulate' first")
        if fmt not in ("JSON", "C"):
            raise ValueError(f"fmt must be 'JSON' or 'C', got {fmt!r}")
        suffix = ".json" if fmt == "JSON" else ".c"
        return self._write_claimed(
            "controllers", name, default="controller", suffix=suffix,
            write=lambda path: _backend.export_controller(self, path, fmt))

"""Helpers shared by the sub-commands: option types and output checks (no numerics)."""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import re
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

from vvtlab.cli._main import CliError

__all__ = ["FIGURE_FORMATS", "add_record_options", "check_figure", "finite_float",
           "outputs_for", "read_record_for", "record_note"]

#: Figure formats matplotlib's Agg/PDF/SVG/PS back ends write.
FIGURE_FORMATS = ("png", "pdf", "svg", "svgz", "eps", "ps", "jpg", "jpeg", "tif", "tiff",
                  "webp", "pgf", "raw", "rgba")


def finite_float(text: str) -> float:
    """argparse type: a finite number (``nan``/``inf`` refused with one line)."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return v


def check_figure(path: str | None, option: str) -> None:
    """Refuse a figure name whose format matplotlib cannot write, before any work."""
    if path is None:
        return
    ext = Path(path).suffix.lower().lstrip(".")
    if ext not in FIGURE_FORMATS:
        raise CliError(f"{option}: cannot write a figure as {ext or 'a file without suffix'!r}"
                       f" ({path}); use one of {', '.join(FIGURE_FORMATS[:6])}, ...")


@contextlib.contextmanager
def outputs_for(files: Mapping[str, str | os.PathLike[str] | None], *,
                inputs: Sequence[str | os.PathLike[str] | None] = (),
                folder: str | os.PathLike[str] | None = None, folder_option: str = "--plots",
                folder_files: Sequence[str] = ()) -> Iterator[None]:
    """Check every output (``{option: path}``) before the work, then commit them together.

    Nothing is committed if the block fails.
    ``folder`` (e.g. ``--plots DIR``) may not exist yet: its parent must; if
    the command creates it and then fails, the empty folder is removed again.
    ``folder_files`` are the names the command writes there.
    """
    from vvtlab.io import (
        EXTRA_SUFFIXES,
        OutputError,
        check_output,
        check_record_format,
        output_group,
    )

    ins = [p for p in inputs if p is not None]
    planned = [(opt, Path(f)) for opt, f in files.items() if f is not None]
    made = None
    if folder is not None:
        d = Path(folder)
        if d.is_symlink() or (d.exists() and not d.is_dir()):
            raise CliError(f"{folder_option}: {folder} exists and is not a directory")
        if d.is_dir():
            planned += [(folder_option, d / name) for name in folder_files]
        else:
            planned.append((folder_option, d))  # its parent exists and is writable
            made = d
    seen: set[str] = set()
    for opt, target in planned:
        try:
            check_output(target, inputs=ins)
        except OutputError as exc:
            raise CliError(f"{opt}: {exc}") from None
        if target.suffix.lower() in EXTRA_SUFFIXES:  # a missing extra: said before the work
            try:
                check_record_format(target)
            except ValueError as exc:
                raise CliError(f"{opt}: {exc}") from None
        key = os.path.abspath(target)
        if key in seen:
            raise CliError(f"{opt}: {target} is given twice as an output")
        seen.add(key)
    try:
        with output_group():
            yield
    except BaseException:
        if made is not None:
            with contextlib.suppress(OSError):
                made.rmdir()
        raise


def _channel(text: str) -> tuple[str, str]:
    """argparse type of ``--channel``: ``ALIAS=NAME`` (or ``NAME``, keeping the name)."""
    alias, sep, name = text.partition("=")
    if not sep:
        name, _, _group = text.strip().rpartition("@") if "@" in text else ("", "", "")
        return (name or text.strip()), text.strip()
    if not alias.strip() or not name.strip():
        raise argparse.ArgumentTypeError(f"expected ALIAS=NAME (e.g. "
                                         f"phase=VVT_phiCamInAct\\ETKC:1), got {text!r}")
    return alias.strip(), name.strip()


def add_record_options(p: argparse.ArgumentParser, *, what: str = "the record") -> None:
    """``--channel ALIAS=NAME`` (repeatable) and ``--fast ALIAS`` for a command reading records."""
    p.add_argument("--channel", type=_channel, action="append", default=None,
                   metavar="ALIAS=NAME",
                   help=f"read only these channels of {what}, NAME (e.g. an INCA name "
                        "VVT_phiCamInAct\\ETKC:1, or NAME@GROUP when it is in several MDF4 "
                        "groups) under the name ALIAS; repeat for each channel")
    p.add_argument("--fast", metavar="ALIAS", default=None,
                   help="channel whose raster is the fast grid (default: the raster with "
                        "the fast period; other rasters become event channels)")
    p.add_argument("--time-column", metavar="NAME", default=None,
                   help=f"name of the time column (s) of {what} when it is a table (CSV, "
                        "Parquet) whose time column is not 't', e.g. time_s")


#: The library's advice for a table without a time column, in its keyword names.
_LIBRARY_TIME_HINT = re.compile(r"pass dt= \(the sample period in s\) or time_column=")


def read_record_for(path: str | os.PathLike[str], args: argparse.Namespace,
                    **options: Any) -> Any:
    """:func:`vvtlab.io.read_record` with the ``--channel`` / ``--fast`` /
    ``--time-column`` options of ``args``; errors about the time column name the option."""
    from vvtlab.io import read_record

    pairs = getattr(args, "channel", None) or []
    channels: dict[str, str] = {}
    for alias, name in pairs:
        if alias in channels:
            raise CliError(f"--channel: alias {alias!r} is given twice")
        channels[alias] = name
    time_column = getattr(args, "time_column", None)
    try:
        return read_record(path, channels=channels or None, fast=getattr(args, "fast", None),
                           time_column=time_column, **options)
    except KeyError as exc:
        msg = str(exc.args[0]) if exc.args else ""
        if time_column is not None and f"no time column {time_column!r}" in msg:
            raise CliError(f"--time-column: {msg}") from None
        raise
    except ValueError as exc:
        msg = str(exc)
        if _LIBRARY_TIME_HINT.search(msg) is None:
            raise
        raise CliError(_LIBRARY_TIME_HINT.sub("give its name with --time-column NAME", msg)
                       ) from None


def record_note(rec: Any, path: str | os.PathLike[str]) -> str | None:
    """A line about what reading did to the time stamps (``None`` if nothing)."""
    try:
        dev = float(rec.metadata.get("snap_max_s", "nan"))
    except ValueError:
        return None
    if not math.isfinite(dev):
        return None
    return (f"read {path}: fast time stamps snapped to the {rec.dt * 1e3:g} ms grid "
            f"(largest deviation {dev * 1e6:.3g} µs)")

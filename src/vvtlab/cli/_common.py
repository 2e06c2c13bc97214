"""Helpers shared by the sub-commands: option types and output checks (no numerics)."""

from __future__ import annotations

import argparse
import contextlib
import math
import os
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path

from vvtlab.cli._main import CliError

__all__ = ["FIGURE_FORMATS", "check_figure", "finite_float", "outputs_for"]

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
    from vvtlab.io import OutputError, check_output, output_group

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

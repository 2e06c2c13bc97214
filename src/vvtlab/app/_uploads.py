"""Safe handling of uploaded record files for the workbench.

An uploaded file arrives as bytes plus the name the browser reports.  The
name is used for exactly one thing: its extension picks the reader.  The
bytes are written to a fresh temporary file that the server names itself,
inside the server's working folder, read by :func:`_read_upload` (the one
call into a record reader) and deleted again, whatever happens.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
import time
from pathlib import Path, PurePosixPath, PureWindowsPath

from vvtlab._messages import INPUT_ERRORS, error_message
from vvtlab.io import Record

__all__ = [
    "DEFAULT_MAX_UPLOAD_BYTES",
    "STAGING_FOLDER",
    "UPLOAD_SUFFIXES",
    "UploadError",
    "format_size",
    "read_upload",
    "remove_stale_uploads",
    "upload_suffix",
]

#: Folder below the working folder where uploads are staged while they are read.
STAGING_FOLDER = ".uploads"
_STAGED_PREFIX = "upload-"
_READ_ERRORS: tuple[type[Exception], ...] = (*INPUT_ERRORS, EOFError)

#: Uploads above this size are refused (100 MB, decimal: the browser widget's unit).
DEFAULT_MAX_UPLOAD_BYTES: int = 100_000_000

#: File extensions the workbench accepts, mapped to the ``fmt`` of ``read_record``.
UPLOAD_SUFFIXES: dict[str, str] = {
    ".csv": "csv",
    ".npz": "npz",
    ".mat": "mat",
    ".mf4": "mdf",
    ".mdf": "mdf",
}


class UploadError(ValueError):
    """An upload the workbench refuses; the message is meant for the page."""


def format_size(n_bytes: int) -> str:
    """Human-readable size in decimal units (1 MB = 10**6 bytes, as the upload widget)."""
    if n_bytes >= 1_000_000:
        return f"{n_bytes / 1e6:.1f} MB"
    return f"{n_bytes / 1e3:.1f} kB"


def upload_suffix(filename: str) -> str:
    """The lower-case extension of an uploaded file's *name*, checked.

    Only the final component of the name (after any ``/`` or ``\\``) is
    looked at, and only its suffix is used.

    Raises
    ------
    UploadError
        If the name has no extension the workbench reads.
    """
    if not isinstance(filename, str):
        raise UploadError(f"upload: file name must be a string, got {type(filename).__name__}")
    base = PureWindowsPath(PurePosixPath(filename).name).name
    suffix = PurePosixPath(base).suffix.lower()
    if suffix not in UPLOAD_SUFFIXES:
        allowed = ", ".join(sorted(UPLOAD_SUFFIXES))
        raise UploadError(f"upload: {base!r} is not a record file the workbench reads; "
                          f"expected one of {allowed}")
    return suffix


def read_upload(data: bytes, filename: str, *, workdir: str | os.PathLike[str],
                max_bytes: int = DEFAULT_MAX_UPLOAD_BYTES, dt: float | None = None,
                time_column: str | None = None) -> Record:
    """Read an uploaded record file.

    Parameters
    ----------
    data : bytes
        The file's contents.
    filename : str
        The name the browser reported; only its extension is used (it picks
        the reader among :data:`UPLOAD_SUFFIXES`), never as a path.
    workdir : path-like
        The server's working folder.  The bytes go to a temporary file with a
        server-chosen name in ``workdir/.uploads`` that is removed afterwards.
    max_bytes : int, optional
        Size limit; larger uploads are refused before anything is written.
    dt : float, optional
        Fast-grid period, s, for files without a time column ``t``.
    time_column : str, optional
        Name of the fast grid's time column when it is not ``t``.

    Returns
    -------
    Record
        The record read by :func:`vvtlab.io.read_record`.

    Raises
    ------
    UploadError
        On a file above the size limit, an unknown extension, an empty file,
        or a file the reader rejects (the reader's message is included).
    """
    if isinstance(data, str):
        data = data.encode("utf-8")
    if not isinstance(data, bytes | bytearray | memoryview):
        raise UploadError(f"upload: data must be bytes, got {type(data).__name__}")
    size = len(data)
    if size > max_bytes:
        raise UploadError(f"upload refused: the file is {format_size(size)}, above the "
                          f"limit of {format_size(max_bytes)}")
    suffix = upload_suffix(filename)
    if size == 0:
        raise UploadError("upload: the file is empty")
    folder = Path(workdir) / STAGING_FOLDER
    folder.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=_STAGED_PREFIX, suffix=suffix, dir=folder)
    tmp_path = Path(tmp)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(bytes(data))
        try:
            return _read_upload(tmp_path, fmt=UPLOAD_SUFFIXES[suffix], dt=dt,
                                time_column=time_column or None)
        except _READ_ERRORS as exc:
            msg = error_message(exc).replace(str(tmp_path), "the uploaded file")
            raise UploadError(f"could not read the uploaded file as {suffix}: {msg}") from exc
        except Exception as exc:  # readers of binary formats raise many kinds of errors
            msg = error_message(exc).replace(str(tmp_path), "the uploaded file")
            raise UploadError(f"could not read the uploaded file as {suffix}: "
                              f"{type(exc).__name__}: {msg}") from exc
    finally:  # the staged copy goes, whatever happened (also on BaseException)
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()


def _read_upload(path: Path, *, fmt: str, dt: float | None,
                 time_column: str | None) -> Record:
    """Parse a staged upload: the one place the workbench calls a record reader.

    Every upload goes through here and nothing else in the app reads an
    uploaded file.  It is :func:`vvtlab.io.read_record` with the library's
    own isolation policy (``isolate="auto"``, :func:`vvtlab.io.default_isolation`):

    * ``.mat`` and MDF4 files are parsed by C extensions (scipy, asammdf) that
      a mutated file has crashed (SIGSEGV) or made allocate gigabytes, so they
      are parsed in a child process with memory and time limits; a crash, a
      hang or a memory overrun becomes a :class:`vvtlab.io.RecordReadError`
      and never takes the server down (issue 16);
    * CSV and NPZ are parsed in-process, in the page's worker thread, with
      their declared sizes bounded by the reader (no fuzz case of issue 16
      crashed or bloated them): the child's start-up (a fresh interpreter
      importing numpy and pandas, seconds on a loaded machine) was most of
      the 47 s a 135 kB CSV took to show (issue 20).

    The size limit (``max_bytes``) is checked before anything is written.
    """
    from vvtlab.io import read_record

    return read_record(path, fmt=fmt, dt=dt, time_column=time_column,  # type: ignore[arg-type]
                       isolate="auto")


def remove_stale_uploads(workdir: str | os.PathLike[str], *,
                         older_than: float = 3600.0) -> list[Path]:
    """Delete staged uploads older than ``older_than`` seconds (left by a killed server).

    A staged file is removed right after it is read; one can stay behind only
    when the process died in between.  Returns the removed paths.
    """
    folder = Path(workdir) / STAGING_FOLDER
    now = time.time()
    removed = []
    for path in folder.glob(f"{_STAGED_PREFIX}*"):
        with contextlib.suppress(OSError):
            if path.is_file() and now - path.stat().st_mtime > older_than:
                path.unlink()
                removed.append(path)
    return removed

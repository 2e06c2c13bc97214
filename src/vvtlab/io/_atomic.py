"""Safe file writes: checked targets, atomic renames, outputs committed together.

Every file vvtlab writes goes through :func:`atomic_path`: the target is
checked (:func:`check_output`: not an input, not a FIFO/device/directory, not
a symbolic link), the data goes to a hidden temporary file
``.NAME.PID.XXXXXXXX`` beside it, is fsync'ed and renamed onto the target.
The new file keeps the permission bits of the file it replaces (a private
``0600`` file stays private); a new file gets ``0666`` less the umask.
Inside an :func:`output_group` the renames wait until the group ends, so the
outputs of one command appear together or not at all.  Temporary files left
by a killed run (their pid is dead, or they are older than a day) are removed
on the next write to the same folder.
"""

from __future__ import annotations

import contextlib
import contextvars
import os
import re
import stat
import tempfile
import time
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path

from vvtlab.io._errors import OutputError

__all__ = ["atomic_path", "atomic_write_bytes", "atomic_write_text", "check_output",
           "check_outputs", "output_group"]

#: Temporary files without a live owner older than this (s) are removed.
STALE_AFTER = 24 * 3600.0
_TMP = re.compile(r"^\.(?P<name>.+)\.(?P<pid>\d+)\.[A-Za-z0-9_]{8}(\.[^.]*)?$")
_KIND = ((stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISCHR, "a character device"),
         (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"),
         (stat.S_ISDIR, "a directory"))


def _kind(mode: int) -> str | None:
    for test, name in _KIND:
        if test(mode):
            return name
    return None if stat.S_ISREG(mode) else "not a regular file"


def check_output(path: str | os.PathLike[str], *,
                 inputs: Iterable[str | os.PathLike[str] | None] = ()) -> Path:
    """Refuse an output path vvtlab must not replace; return it as a ``Path``.

    Refused (:class:`OutputError`, a ``ValueError``): a symbolic link (it would
    be replaced by a regular file, not written through), a FIFO, device,
    socket or directory, the same file (same inode) as one of ``inputs``, a
    missing or unwritable folder.  Call it for every output before the
    computation starts.
    """
    target = Path(path)
    try:
        st = os.lstat(target)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise OutputError(target, f"cannot be inspected ({exc.strerror})") from None
    if st is not None:
        if stat.S_ISLNK(st.st_mode):
            raise OutputError(target, f"is a symbolic link to {os.readlink(target)!r}; "
                              "vvtlab replaces files and would not write through it: give "
                              "the real file or remove the link")
        kind = _kind(st.st_mode)
        if kind is not None:
            raise OutputError(target, f"is {kind}; vvtlab only replaces regular files")
        for src in inputs:
            if src is None:
                continue
            with contextlib.suppress(OSError):
                s = os.stat(src)
                if (s.st_dev, s.st_ino) == (st.st_dev, st.st_ino):
                    raise OutputError(target, f"is the same file as the input {os.fspath(src)}"
                                      "; writing it would destroy the input")
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise OutputError(target, f"the folder {folder} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputError(target, f"the folder {folder} is not writable")
    return target


def check_outputs(outputs: Iterable[str | os.PathLike[str] | None], *,
                  inputs: Iterable[str | os.PathLike[str] | None] = ()) -> list[Path]:
    """:func:`check_output` for each output; two outputs may not be the same path."""
    ins = list(inputs)
    seen: dict[str, Path] = {}
    checked = []
    for out in outputs:
        if out is None:
            continue
        p = check_output(out, inputs=ins)
        key = os.path.abspath(p)
        if key in seen:
            raise OutputError(p, "is given twice as an output")
        seen[key] = p
        checked.append(p)
    return checked


def _pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # exists, owned by someone else
        return True
    return True


def clean_stale_temporaries(folder: str | os.PathLike[str], *,
                            older_than: float = STALE_AFTER) -> list[Path]:
    """Remove ``.NAME.PID.XXXXXXXX`` files of dead writers (or older than ``older_than`` s)."""
    removed = []
    now = time.time()
    with contextlib.suppress(OSError), os.scandir(folder) as it:
        for entry in it:
            m = _TMP.match(entry.name)
            if m is None or not entry.is_file(follow_symlinks=False):
                continue
            with contextlib.suppress(OSError):
                age = now - entry.stat(follow_symlinks=False).st_mtime
                if not _pid_alive(int(m.group("pid"))) or age > older_than:
                    os.unlink(entry.path)
                    removed.append(Path(entry.path))
    return removed


class _Group:
    """Temporary files waiting to be renamed onto their targets together."""

    def __init__(self) -> None:
        self.pending: list[tuple[Path, Path]] = []

    def commit(self) -> None:
        for tmp, target in self.pending:
            os.replace(tmp, target)
        for folder in {t.parent for _, t in self.pending}:
            _fsync(folder)
        self.pending.clear()

    def discard(self) -> None:
        for tmp, _ in self.pending:
            with contextlib.suppress(OSError):
                tmp.unlink()
        self.pending.clear()


_GROUP: contextvars.ContextVar[_Group | None] = contextvars.ContextVar("vvtlab_output_group",
                                                                     default=None)


@contextlib.contextmanager
def output_group() -> Iterator[None]:
    """Commit every :func:`atomic_path` write inside the block together, or none of them.

    Examples
    --------
    >>> import os, tempfile
    >>> d = tempfile.mkdtemp()
    >>> try:
    ...     with output_group():
    ...         atomic_write_text(os.path.join(d, "a.txt"), "a")
    ...         raise RuntimeError("the second output failed")
    ... except RuntimeError:
    ...     pass
    >>> os.listdir(d)
    []
    """
    outer = _GROUP.get()
    if outer is not None:  # nested: the outermost group commits
        yield
        return
    group = _Group()
    token = _GROUP.set(group)
    try:
        yield
        group.commit()
    except BaseException:
        group.discard()
        raise
    finally:
        _GROUP.reset(token)


def _fsync(path: Path) -> None:
    """Flush a file's (or a folder's entries') data to disk; best effort."""
    with contextlib.suppress(OSError):
        fd = os.open(path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _umask() -> int:
    mask = os.umask(0o022)  # the only portable way to read it is to set it
    os.umask(mask)
    return mask


def _mode_for(target: Path) -> int:
    """Permission bits of the file that replaces ``target``: those of the file it replaces
    (a 0600 private file stays 0600), else ``0666`` less the umask, as ``open`` would give."""
    try:
        return stat.S_IMODE(os.stat(target).st_mode)
    except OSError:  # no file there yet
        return 0o666 & ~_umask()


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str], *, suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; fsync and rename it onto ``path`` on success.

    The target is checked first (:func:`check_output`).  On any exception the
    temporary file is removed and ``path`` is untouched.  ``suffix`` defaults
    to the target's own suffix (some writers choose the format by extension).
    Inside :func:`output_group` the rename waits for the end of the group.
    """
    target = check_output(path)
    folder = target.parent if str(target.parent) else Path(".")
    mode = _mode_for(target)
    clean_stale_temporaries(folder)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.{os.getpid()}.",
                               suffix=suffix or target.suffix, dir=folder)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        os.chmod(tmp_path, mode)  # mkstemp made it 0600
        _fsync(tmp_path)
        group = _GROUP.get()
        if group is not None:
            group.pending.append((tmp_path, target))
        else:
            os.replace(tmp_path, target)
            _fsync(folder)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()
        raise


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_with(path: str | os.PathLike[str], writer: Callable[[Path], None]) -> None:
    """Call ``writer(tmp_path)`` and move the result onto ``path`` atomically."""
    with atomic_path(path) as tmp:
        writer(tmp)

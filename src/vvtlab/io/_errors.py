"""Named errors of :mod:`vvtlab.io`: a file that cannot be read, an output that is refused.

Each is a ``ValueError`` carrying the file (and, for records, the reader) so
the CLI and the workbench report it as bad input on one bounded line.
"""

from __future__ import annotations

import os

from vvtlab._validate import one_line

__all__ = ["ModelFileError", "OutputError", "RecordReadError"]


class RecordReadError(ValueError):
    """A record file could not be read.

    Attributes
    ----------
    path : str
        The file.
    reader : str
        The reader that failed (``"csv"``, ``"npz"``, ``"mat"``, ``"mdf"``).
    problem : str
        What was wrong, or what was expected (one line).
    """

    def __init__(self, path: str | os.PathLike[str], reader: str, problem: object) -> None:
        self.path = os.fspath(path)
        self.reader = reader
        self.problem = one_line(problem, 300)
        super().__init__(one_line(f"{self.path} ({reader} reader): {self.problem}"))

    def __reduce__(self) -> tuple[type, tuple[str, str, str]]:
        return (type(self), (self.path, self.reader, self.problem))


class ModelFileError(ValueError):
    """A model file could not be read (not JSON, wrong schema, wrong field types)."""

    def __init__(self, path: str | os.PathLike[str], problem: object) -> None:
        self.path = os.fspath(path)
        self.problem = one_line(problem, 300)
        super().__init__(one_line(f"{self.path}: {self.problem}"))

    def __reduce__(self) -> tuple[type, tuple[str, str]]:
        return (type(self), (self.path, self.problem))


class OutputError(ValueError):
    """An output path that vvtlab refuses to write (an input, a FIFO, a device, a symlink)."""

    def __init__(self, path: str | os.PathLike[str], problem: object) -> None:
        self.path = os.fspath(path)
        self.problem = one_line(problem, 300)
        super().__init__(one_line(f"output {self.path}: {self.problem}"))

    def __reduce__(self) -> tuple[type, tuple[str, str]]:
        return (type(self), (self.path, self.problem))

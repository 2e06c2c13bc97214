"""Limits for reading one record file (memory, time, size), and their environment variables."""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass
from typing import Any

__all__ = ["DEFAULT_LIMITS", "LIMIT_VARIABLES", "ReadLimits", "limits_from_environment"]


@dataclass(frozen=True)
class ReadLimits:
    """Limits for reading one record file.

    Parameters
    ----------
    memory_bytes : int
        Address space the reader may add to what its process holds at start
        (``RLIMIT_AS`` in the isolated child), default 2 GiB.  In-process
        readers use it to refuse files that declare more data than this.
    seconds : float
        Wall-clock time the isolated reader may take, default 60 s.
    file_bytes : int
        Largest file accepted, default 1 GiB.

    Examples
    --------
    >>> ReadLimits(memory_bytes=512 * 2**20).seconds
    60.0
    """

    memory_bytes: int = 2 * 1024**3
    seconds: float = 60.0
    file_bytes: int = 1024**3

    def __post_init__(self) -> None:
        from vvtlab._validate import check_integer, check_number

        # at most 2**62 bytes (beyond any machine, and within RLIMIT_AS and a float)
        check_integer(self.memory_bytes, "ReadLimits.memory_bytes", lo=16 * 2**20, hi=2**62)
        check_number(self.seconds, "ReadLimits.seconds", lo=0, lo_open=True)
        check_integer(self.file_bytes, "ReadLimits.file_bytes", lo=1, hi=2**62)


#: The built-in limits (2 GiB, 60 s, 1 GiB).
DEFAULT_LIMITS = ReadLimits()

#: Environment variables that override :data:`DEFAULT_LIMITS` (the CLI's way to set them).
LIMIT_VARIABLES = {"VVTLAB_READ_MEMORY_MB": "memory_bytes", "VVTLAB_READ_SECONDS": "seconds",
                   "VVTLAB_READ_FILE_MB": "file_bytes"}


def limits_from_environment() -> ReadLimits:
    """:data:`DEFAULT_LIMITS` with the ``VVTLAB_READ_*`` variables applied.

    Examples
    --------
    >>> import os
    >>> os.environ["VVTLAB_READ_SECONDS"] = "5"
    >>> limits_from_environment().seconds
    5.0
    >>> del os.environ["VVTLAB_READ_SECONDS"]
    """
    values: dict[str, Any] = {}
    for var, field in LIMIT_VARIABLES.items():
        text = os.environ.get(var)
        if not text:
            continue
        try:
            v = float(text)
        except ValueError:
            raise ValueError(f"{var} must be a number, got {text!r}") from None
        if not math.isfinite(v) or v <= 0:  # int(inf * 2**20) would overflow
            raise ValueError(f"{var} must be a finite number > 0, got {text!r}")
        values[field] = v if field == "seconds" else int(v * 2**20)
    return dataclasses.replace(DEFAULT_LIMITS, **values) if values else DEFAULT_LIMITS

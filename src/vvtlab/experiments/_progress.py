"""A minimal progress display for long experiments (stderr, no dependencies)."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import TextIO

__all__ = ["Progress", "ProgressCallback", "null_progress"]

#: ``callback(step, total, message)`` called before each step of an experiment.
ProgressCallback = Callable[[int, int, str], None]


def null_progress(step: int, total: int, message: str) -> None:
    """A progress callback that shows nothing."""


class Progress:
    """Print ``[k/n] message (elapsed s)`` lines to a stream."""

    def __init__(self, stream: TextIO | None = None) -> None:
        self._stream = stream if stream is not None else sys.stderr
        self._start = time.perf_counter()

    def __call__(self, step: int, total: int, message: str) -> None:
        elapsed = time.perf_counter() - self._start
        print(f"[{step}/{total}] {message}  ({elapsed:5.1f} s)", file=self._stream, flush=True)

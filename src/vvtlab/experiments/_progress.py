"""Progress of long work on standard error: one tqdm bar, the home of every progress display.

The demo, the thesis reproduction, the sample bench log, ``vvtlab identify``
and the sweep all show their progress through :class:`Progress`; nothing else
in vvtlab draws one.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from types import TracebackType
from typing import Any, TextIO

__all__ = ["Progress", "ProgressCallback", "null_progress"]

#: ``callback(step, total, message)`` called before each step of an experiment.
ProgressCallback = Callable[[int, int, str], None]


def null_progress(step: int, total: int, message: str) -> None:
    """A progress callback that shows nothing."""


class Progress:
    """A progress bar (tqdm) for long work, on standard error by default.

    Call it as a :data:`ProgressCallback`, ``progress(step, total, message)``
    before step ``step`` of ``total`` starts: the bar shows the steps done,
    the elapsed time, the estimate of the time left and ``message``; or count
    finished items with :meth:`advance` after :meth:`start` (the sweep's
    points).  Use it as a context manager, or call :meth:`close`: the bar is
    completed when the work ended normally, left where it stopped otherwise.

    Parameters
    ----------
    desc : str
        What is running, shown before the bar (e.g. ``"vvtlab demo"``).
    unit : str
        What is counted (``"step"``, ``"point"``).
    enabled : bool, optional
        ``True`` shows the bar whatever ``stream`` is, ``False`` never;
        ``None`` (default) only when ``stream`` is a terminal, so logs and
        pipes get no bar.
    stream : text stream, optional
        Where to draw (default: ``sys.stderr`` at the time of the call).

    Examples
    --------
    >>> import io
    >>> out = io.StringIO()
    >>> with Progress("job", enabled=True, stream=out) as progress:
    ...     progress(1, 2, "first half")
    ...     progress(2, 2, "second half")
    >>> "job" in out.getvalue() and "2/2" in out.getvalue()
    True
    >>> quiet = io.StringIO()
    >>> with Progress("job", stream=quiet) as progress:   # not a terminal: no bar
    ...     progress(1, 1, "all")
    >>> quiet.getvalue()
    ''
    """

    def __init__(self, desc: str = "", *, unit: str = "step", enabled: bool | None = None,
                 stream: TextIO | None = None) -> None:
        from vvtlab._validate import check_bool

        self._stream = stream if stream is not None else sys.stderr
        if enabled is None:
            isatty = getattr(self._stream, "isatty", None)
            enabled = bool(callable(isatty) and isatty())
        self.enabled = check_bool(enabled, "Progress: enabled")
        self.desc, self.unit = str(desc), str(unit)
        self._bar: Any = None

    def start(self, total: int) -> None:
        """Begin (or resize) the bar for ``total`` units."""
        if not self.enabled:
            return
        if self._bar is None:
            from tqdm import tqdm

            self._bar = tqdm(total=total, desc=self.desc or None, unit=self.unit,
                             file=self._stream, dynamic_ncols=True, leave=True)
        elif self._bar.total != total:
            self._bar.total = total

    def __call__(self, step: int, total: int, message: str) -> None:
        """Step ``step`` of ``total`` (1-based) starts now: ``step - 1`` are done."""
        if not self.enabled:
            return
        self.start(total)
        self._bar.n = max(0, min(int(step) - 1, int(total)))
        self._bar.set_postfix_str(message, refresh=False)
        self._bar.refresh()

    def advance(self, n: int = 1) -> None:
        """``n`` more units are done."""
        if self._bar is not None:
            self._bar.update(n)

    def write(self, text: str) -> None:
        """A status line on the bar's stream (above the bar while it is drawn), when enabled."""
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.write(text, file=self._stream)
        else:
            print(text, file=self._stream, flush=True)

    def close(self, *, complete: bool = True) -> None:
        """End the bar, filled up to its total when ``complete``."""
        if self._bar is None:
            return
        if complete and self._bar.total is not None:
            self._bar.n = self._bar.total
            self._bar.set_postfix_str("done", refresh=False)
            self._bar.refresh()
        self._bar.close()
        self._bar = None

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close(complete=exc_type is None)

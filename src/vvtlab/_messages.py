"""One-line error messages, shared by the two front ends (``vvtlab.cli``, ``vvtlab.app``).

The CLI prints ``vvtlab COMMAND: error: MESSAGE`` and exits with 2 for
:data:`INPUT_ERRORS`; the workbench shows the same ``MESSAGE`` on the page.
Both take it from :func:`error_message`, so they cannot drift apart.
"""

from __future__ import annotations

import re

__all__ = ["INPUT_ERRORS", "error_message"]

#: Exceptions that mean "bad input" (exit code 2 in the CLI, a message on the page).
INPUT_ERRORS: tuple[type[Exception], ...] = (ValueError, TypeError, OSError, KeyError)

_BREAKS = re.compile(r"\s*[\r\n]+\s*")


def error_message(exc: BaseException) -> str:
    """The one-line message for ``exc``: its text (a ``KeyError``'s key unquoted).

    Line breaks inside the text are joined with spaces, so the message stays
    on one line.

    Examples
    --------
    >>> error_message(ValueError("dt must be positive, got -1"))
    'dt must be positive, got -1'
    >>> error_message(KeyError("run.csv: unknown column 'y'"))
    "run.csv: unknown column 'y'"
    """
    text = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
    return _BREAKS.sub(" ", str(text)).strip()

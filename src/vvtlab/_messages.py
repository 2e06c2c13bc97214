"""One-line error messages, shared by the two front ends (``vvtlab.cli``, ``vvtlab.app``).

The CLI prints ``vvtlab COMMAND: error: MESSAGE`` and exits with 2 for
:data:`INPUT_ERRORS`; the workbench shows the same ``MESSAGE`` on the page.
Both take it from :func:`error_message`, so they cannot drift apart.
"""

from __future__ import annotations

import re

__all__ = ["INPUT_ERRORS", "error_message"]

#: Exceptions that mean bad input (named vvtlab errors are ``ValueError``s) or a
#: missing or unwritable file: exit code 2 in the CLI, a message on the page.
INPUT_ERRORS: tuple[type[Exception], ...] = (ValueError, TypeError, OSError, KeyError)

_TEMP_NAME = re.compile(r"\.([^/\s'\"]+?)\.\d+\.[A-Za-z0-9_]{8}(\.[A-Za-z0-9]+)?(?=$|[\s'\":)])")


def error_message(exc: BaseException) -> str:
    """The one-line, bounded message for ``exc``; temporary file names become their targets.

    A ``KeyError``'s key is shown unquoted; an exception without text gives
    its type's name.

    Examples
    --------
    >>> error_message(ValueError("dt must be positive,\\n got -1"))
    'dt must be positive, got -1'
    >>> error_message(KeyError("run.csv: unknown column 'y'"))
    "run.csv: unknown column 'y'"
    """
    from vvtlab._validate import one_line

    msg = str(exc.args[0]) if isinstance(exc, KeyError) and exc.args else str(exc)
    return one_line(_TEMP_NAME.sub(lambda m: m.group(1), msg) or type(exc).__name__)

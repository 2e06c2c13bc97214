"""``vvtlab`` console script: argument parsing and error reporting only.

Each sub-command lives in its own module ``vvtlab.cli._<name>`` exposing
``register(subparsers) -> argparse.ArgumentParser``; the parser's default
``func(args) -> int`` does the work by calling the library.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from typing import NoReturn

from vvtlab._messages import INPUT_ERRORS, error_message

__all__ = ["CliError", "main"]

#: Sub-command modules, in the order ``--help`` lists them.
COMMAND_MODULES: tuple[str, ...] = (
    # the pipeline, in order
    "vvtlab.cli._prbs",
    "vvtlab.cli._identify",
    "vvtlab.cli._design",
    "vvtlab.cli._export",
    "vvtlab.cli._simulate",
    "vvtlab.cli._metrics",
    # the whole loop, the thesis, the workbench
    "vvtlab.cli._demo",
    "vvtlab.cli._example",
    "vvtlab.cli._reproduce",
    "vvtlab.cli._app",
    "vvtlab.cli._sweep",
)


class CliError(Exception):
    """An error the CLI reports as a one-line message with exit code 2."""


#: Where an unexpected error (a bug) should be reported.
REPORT_HINT = "this is a bug in vvtlab; please report it with the command line that caused it"
_REPORTED: tuple[type[Exception], ...] = (CliError, *INPUT_ERRORS)


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error (no usage dump) pointing at ``--help``."""

    def error(self, message: str) -> NoReturn:
        from vvtlab._validate import one_line

        self.exit(2, f"{self.prog}: error: {one_line(message)} (see {self.prog} --help)\n")


def _message(exc: BaseException) -> str:
    """One bounded line (the workbench shows the same: :func:`vvtlab._messages.error_message`)."""
    return error_message(exc)


def build_parser() -> argparse.ArgumentParser:
    from vvtlab import __version__

    parser = _Parser(
        prog="vvtlab",
        description="Closed-loop multi-rate identification and OCC design for VVT actuators.",
    )
    parser.add_argument("--version", action="version", version=f"vvtlab {__version__}")
    sub = parser.add_subparsers(dest="subcommand", metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the process exit code (0 ok, 2 bad input)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    func = getattr(args, "func", None)
    if func is None:
        parser.print_help()
        return 2
    kind = getattr(args, "kind", None) if args.subcommand == "design" else None
    where = " ".join(x for x in ("vvtlab", args.subcommand, kind) if x)
    try:
        return int(func(args) or 0)
    except _REPORTED as exc:
        # bad input (named vvtlab errors are ValueErrors), missing or unwritable files
        print(f"{where}: error: {_message(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{where}: interrupted; nothing was written", file=sys.stderr)
        return 130
    except BaseException as exc:  # the guard: never a traceback
        if isinstance(exc, SystemExit):
            raise
        print(f"{where}: internal error: {type(exc).__name__}: {_message(exc)} "
              f"({REPORT_HINT})", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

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
    "vvtlab.cli._reproduce",
    "vvtlab.cli._app",
)


class CliError(Exception):
    """An error the CLI reports as a one-line message with exit code 2."""


_REPORTED: tuple[type[Exception], ...] = (CliError, *INPUT_ERRORS)


def build_parser() -> argparse.ArgumentParser:
    from vvtlab import __version__

    parser = argparse.ArgumentParser(
        prog="vvtlab",
        description="Closed-loop multi-rate identification and OCC design for VVT actuators.",
    )
    parser.add_argument("--version", action="version", version=f"vvtlab {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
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
    try:
        return int(func(args) or 0)
    except _REPORTED as exc:  # the workbench shows the same message
        print(f"vvtlab {args.command}: error: {error_message(exc)}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

"""Command-line interface (thin adapter over the library)."""

from vvtlab.cli._main import main

__all__ = ["main"]

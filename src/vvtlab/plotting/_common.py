"""Figure creation and atomic saving, shared by every plotting module."""

from __future__ import annotations

import os
from typing import Any

__all__ = ["new_figure", "save_figure"]


def new_figure(size: tuple[float, float]) -> Any:
    """A matplotlib ``Figure`` (Agg, constrained layout), not attached to pyplot."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    return Figure(figsize=size, constrained_layout=True)


def save_figure(fig: Any, path: str | os.PathLike[str] | None, *, dpi: int = 110) -> None:
    """Save ``fig`` to ``path`` atomically (format from the extension, PNG by default);
    the folder is created if needed.  ``None`` saves nothing."""
    if path is None:
        return
    from vvtlab.io import atomic_path

    target = os.fspath(path)
    folder = os.path.dirname(target)
    if folder:
        os.makedirs(folder, exist_ok=True)
    ext = os.path.splitext(target)[1].lstrip(".") or "png"
    with atomic_path(target) as tmp:
        fig.savefig(tmp, format=ext, dpi=dpi)

"""Figure creation, caller-supplied axes and atomic saving, shared by every plotting module.

No function here (or anywhere in vvtlab) selects a matplotlib backend: figures are
``matplotlib.figure.Figure`` objects not attached to pyplot, so importing or using
vvtlab leaves a notebook's inline backend (or any other) as it is.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

__all__ = ["new_figure", "prepare_axes", "save_figure"]


def new_figure(size: tuple[float, float]) -> Any:
    """A matplotlib ``Figure`` (constrained layout), not attached to pyplot."""
    from matplotlib.figure import Figure

    return Figure(figsize=size, constrained_layout=True)


def prepare_axes(n: int, size: tuple[float, float], *, ax: Any = None, fig: Any = None,
                 sharex: bool = True, who: str = "plot") -> tuple[Any, list[Any]]:
    """``(figure, [n axes])`` to draw on: the caller's ``ax`` (one Axes, or a sequence of
    ``n``), new subplots in the caller's ``fig``, or a new figure of ``size``."""
    if ax is not None and fig is not None:
        raise ValueError(f"{who}: give ax or fig, not both")
    if ax is not None:
        axes = [ax] if hasattr(ax, "plot") else list(np.ravel(np.asarray(ax, dtype=object)))
        if len(axes) != n or not all(hasattr(a, "plot") and hasattr(a, "figure")
                                     for a in axes):
            what = "a matplotlib Axes" if n == 1 else f"a sequence of {n} matplotlib Axes"
            raise ValueError(f"{who}: ax must be {what}, got {type(ax).__name__}")
        return axes[0].figure, axes
    if fig is not None:
        if not hasattr(fig, "subplots"):
            raise ValueError(f"{who}: fig must be a matplotlib Figure, got {type(fig).__name__}")
    else:
        fig = new_figure(size)
    grid = fig.subplots(n, 1, sharex=sharex, squeeze=False)
    return fig, list(grid[:, 0])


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

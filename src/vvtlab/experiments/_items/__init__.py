"""Reproduction items; each module registers its items on import."""

from vvtlab.experiments._items import chapter2, chapter3, chapter4

__all__ = ["chapter2", "chapter3", "chapter4"]

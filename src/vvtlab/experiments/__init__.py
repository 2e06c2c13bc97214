"""Experiments composing the pipeline: the demo and the thesis reproduction."""

from vvtlab.experiments._demo import DemoResult, run_demo
from vvtlab.experiments._progress import Progress, ProgressCallback, null_progress
from vvtlab.experiments._reproduce import (
    CHECKLIST,
    SLIPS,
    ItemContext,
    ItemResult,
    ReproductionResult,
    publish_reproduction,
    reproduce,
    reproduction_item,
)

__all__ = [
    "CHECKLIST",
    "SLIPS",
    "DemoResult",
    "ItemContext",
    "ItemResult",
    "Progress",
    "ProgressCallback",
    "ReproductionResult",
    "null_progress",
    "publish_reproduction",
    "reproduce",
    "reproduction_item",
    "run_demo",
]

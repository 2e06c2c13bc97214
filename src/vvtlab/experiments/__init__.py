"""Experiments composing the pipeline: the demo, the thesis reproduction and the
sample bench log of the README walkthrough."""

from vvtlab.experiments._bench_log import bench_log, write_bench_log
from vvtlab.experiments._demo import DemoResult, run_demo
from vvtlab.experiments._progress import Progress, ProgressCallback, null_progress
from vvtlab.experiments._reproduce import (
    CHECKLIST,
    SLIPS,
    Claim,
    ItemContext,
    ItemResult,
    ReproductionResult,
    judge,
    publish_reproduction,
    reproduce,
    reproduction_item,
)

__all__ = [
    "CHECKLIST",
    "SLIPS",
    "Claim",
    "DemoResult",
    "ItemContext",
    "ItemResult",
    "Progress",
    "ProgressCallback",
    "ReproductionResult",
    "bench_log",
    "judge",
    "null_progress",
    "publish_reproduction",
    "reproduce",
    "reproduction_item",
    "run_demo",
    "write_bench_log",
]

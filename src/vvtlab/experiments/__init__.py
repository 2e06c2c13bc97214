"""Experiments composing the pipeline: the demo, the thesis reproduction and the
sample bench log of the README walkthrough."""

from vvtlab.experiments._bench_log import bench_log, write_bench_log
from vvtlab.experiments._demo import (
    DemoExperiment,
    DemoResult,
    DemoStepTests,
    demo_design,
    demo_experiment,
    demo_identify,
    demo_step_tests,
    demo_verdict,
    run_demo,
    write_demo_report,
)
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
    "DemoExperiment",
    "DemoResult",
    "DemoStepTests",
    "ItemContext",
    "ItemResult",
    "Progress",
    "ProgressCallback",
    "ReproductionResult",
    "bench_log",
    "demo_design",
    "demo_experiment",
    "demo_identify",
    "demo_step_tests",
    "demo_verdict",
    "judge",
    "null_progress",
    "publish_reproduction",
    "reproduce",
    "reproduction_item",
    "run_demo",
    "write_bench_log",
    "write_demo_report",
]

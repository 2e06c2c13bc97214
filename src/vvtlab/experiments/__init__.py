"""Experiments composing the pipeline: the demo and the thesis reproduction."""

from vvtlab.experiments._demo import DemoResult, run_demo
from vvtlab.experiments._progress import Progress, ProgressCallback, null_progress

__all__ = ["DemoResult", "Progress", "ProgressCallback", "null_progress", "run_demo"]

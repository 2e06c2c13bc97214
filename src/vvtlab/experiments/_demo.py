"""The main job: ``vvtlab demo``."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vvtlab.experiments._progress import ProgressCallback, null_progress
from vvtlab.io import Record, atomic_write_text, write_record
from vvtlab.signals import inverse_prbs, mseq_period

__all__ = ["DemoResult", "run_demo"]


@dataclass(frozen=True)
class DemoResult:
    """What the demo produced."""

    out_dir: Path
    report: Path
    files: tuple[Path, ...]


def run_demo(out_dir: str | os.PathLike[str], *, order: int = 13, amplitude: float = 12.0,
             dt: float = 0.005, progress: ProgressCallback = null_progress) -> DemoResult:
    """Generate the thesis's bench excitation and report its properties.

    Parameters
    ----------
    out_dir : path-like
        Folder for the report and data (created if needed).
    order, amplitude, dt
        Inverse-PRBS order, level (°CA) and sample period (s).
    progress : callable, optional
        ``progress(step, total, message)``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    total = 2
    progress(1, total, f"inverse PRBS, order {order}, amplitude {amplitude}")
    u = inverse_prbs(order, amplitude=amplitude, periods=1)
    m = mseq_period(order)
    spec = np.fft.rfft(u)
    r = np.fft.irfft(spec * np.conj(spec), n=u.size) / u.size
    rec_path = write_record(out / "prbs.csv", Record(dt=dt, fast={"r": u},
                                                     units={"r": "degCA"}))
    progress(2, total, "report")
    lines = [
        "# vvtlab demo",
        "",
        f"Inverse PRBS of order {order} (thesis eq. 2.5): period 2m = {2 * m} samples "
        f"= {2 * m * dt:.3f} s at {dt * 1e3:g} ms.",
        "",
        "| property | thesis (2.7)-(2.8) | measured |",
        "| --- | --- | --- |",
        f"| mean | 0 | {u.mean():.3g} |",
        f"| R(0) | a² = {amplitude**2:g} | {r[0]:.6g} |",
        f"| R(m) | −a² = {-amplitude**2:g} | {r[m]:.6g} |",
        f"| R(2) (even lag) | −a²/m = {-amplitude**2 / m:.6g} | {r[2]:.6g} |",
        f"| R(1) (odd lag) | +a²/m = {amplitude**2 / m:.6g} | {r[1]:.6g} |",
        "",
    ]
    report = out / "report.md"
    atomic_write_text(report, "\n".join(lines))
    return DemoResult(out_dir=out, report=report, files=(report, rec_path))

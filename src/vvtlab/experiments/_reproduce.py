"""Thesis reproduction: every item of the reproduction checklist as a row, thesis vs vvtlab.

Each item is produced by a function registered with :func:`reproduction_item`;
it computes vvtlab's number from scratch (identification, design, simulation)
and compares it with the thesis's printed number.  Verdicts:

``match``
    every evidence claim compares vvtlab's number with a printed one, within a
    tolerance that says why.
``better``
    vvtlab is better than the thesis on the thesis's own metric over the
    thesis's own range (e.g. a DC gain error at every speed).
``holds``
    a hardware result: the numbers differ as simulated hardware must, but the
    thesis's *conclusion* holds (e.g. "OCC overshoot < PI in 15 of 16 rows").
``differs``
    some claim fails (a missed calibration target too); the explanation says why.
``calibrated``
    every claim is a number a virtual plant was tuned to reach: checked, but
    not evidence for the thesis.

An item judges its claims (:class:`Claim`, :func:`judge`): each verdict is a pure
function of the numbers ``summary.json`` carries.
"""

from __future__ import annotations

import json
import math
import os
import platform
import re
import shutil
import time
import traceback
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, get_args

from vvtlab._thesis_data import SLIPS as _PRINTED_SLIPS
from vvtlab.experiments._causes import CAUSES, cause_for
from vvtlab.experiments._checklist import (
    _REGISTRY,
    _VERDICTS,
    CHECKLIST,
    Claim,
    ItemContext,
    ItemFunction,
    ItemResult,
    Verdict,
    compared,
    judge,
    reproduction_item,
)
from vvtlab.experiments._progress import ProgressCallback, null_progress
from vvtlab.experiments._report import markdown_table, write_csv_table, write_report
from vvtlab.io import atomic_write_text

__all__ = ["CHECKLIST", "SLIPS", "Chapter", "Claim", "ItemContext", "ItemResult",
           "ReproductionResult",
           "Verdict", "compared", "judge", "publish_reproduction", "reproduce",
           "reproduction_item"]

Chapter = Literal["chapter2", "chapter3", "chapter4", "all"]
_CHAPTERS: tuple[str, ...] = get_args(Chapter)

#: Slips in the thesis text, listed in every reproduction report (vvtlab._thesis_data).
SLIPS: tuple[str, ...] = _PRINTED_SLIPS


@dataclass(frozen=True)
class ReproductionResult:
    """The outcome of :func:`reproduce`."""

    out_dir: Path
    items: tuple[ItemResult, ...]
    report: Path
    summary: Path
    seconds: float
    counts: dict[str, int] = field(default_factory=dict)
    cpu_seconds: float = 0.0
    machine: str = ""


def machine_description() -> str:
    """The machine a run used, in one line: OS, architecture, CPU model and count, Python,
    and the 1-minute load average at the call (a shared machine slows every number)."""
    model = platform.processor() or ""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.lower().startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        load = f", load average {os.getloadavg()[0]:.1f}"
    except (OSError, AttributeError):
        load = ""
    return (f"{platform.system()} {platform.machine()}, {os.cpu_count()} CPUs"
            + (f" ({model})" if model else "") + f", Python {platform.python_version()}"
            + load)


def _load_items() -> None:
    # item modules register themselves on import
    from vvtlab.experiments import _items  # noqa: F401


def reproduce(chapter: Chapter = "all", out_dir: str | os.PathLike[str] = "reproduction", *,
              figures: bool = True, progress: ProgressCallback = null_progress,
              seed: int = 0) -> ReproductionResult:
    """Run the thesis reproduction and write report, tables, figures and summary.json.

    Parameters
    ----------
    chapter : {"chapter2", "chapter3", "chapter4", "all"}
        Which part of the reproduction checklist to reproduce.
    out_dir : path-like
        Output folder (created): ``report.md``, ``report.html``,
        ``summary.json``, ``tables/*.csv``, ``figures/*.png``.
    figures : bool
        Draw PNG figures (needs matplotlib).
    progress : callable
        ``progress(step, total, message)``.
    seed : int
        Seed for every random draw (noise in simulated experiments).

    Returns
    -------
    ReproductionResult

    Notes
    -----
    An item that raises is reported with verdict ``differs`` and the error,
    so one failure never hides the rest; an item of the checklist with no
    implementation is reported the same way.
    """
    if chapter not in _CHAPTERS:
        raise ValueError(f"chapter must be one of {list(_CHAPTERS)}, got {chapter!r}")
    _load_items()
    start, cpu_start = time.perf_counter(), time.process_time()
    machine = machine_description()
    out = Path(out_dir)
    (out / "tables").mkdir(parents=True, exist_ok=True)
    if figures:
        (out / "figures").mkdir(parents=True, exist_ok=True)
    ctx = ItemContext(out_dir=out, figures=figures, seed=seed)
    wanted = [i for i, (ch, _) in CHECKLIST.items()
              if chapter == "all" or f"chapter{ch}" == chapter]
    results = _run_items(wanted, ctx, progress)
    items = tuple(results[i] for i in wanted if i in results)
    summary_path = _write_outputs(out, items)
    counts = {v: sum(r.verdict == v for r in items) for v in _VERDICTS}
    seconds, cpu = time.perf_counter() - start, time.process_time() - cpu_start
    md = _markdown(chapter, items, counts, seconds, cpu=cpu, machine=machine)
    report, _ = write_report(out, md, title="vvtlab thesis reproduction")
    return ReproductionResult(out_dir=out, items=items, report=report, summary=summary_path,
                              seconds=seconds, counts=counts, cpu_seconds=cpu,
                              machine=machine)


def _run_one(func: ItemFunction, ctx: ItemContext) -> tuple[list[ItemResult], float]:
    """One item function's results and its run time; a raise becomes a failing result
    for each of its ids (never hiding the other items)."""
    t0 = time.perf_counter()
    try:
        produced = list(func(ctx))
    except Exception as exc:  # report, never hide the other items
        tb = traceback.format_exception_only(type(exc), exc)[-1].strip()
        produced = [_missing(i, "error", f"vvtlab raised: {tb}")
                    for i, f in _REGISTRY.items() if f is func]
    return produced, time.perf_counter() - t0


def _run_items(wanted: Sequence[str], ctx: ItemContext,
               progress: ProgressCallback) -> dict[str, ItemResult]:
    """Every wanted item by id, each registered function run once."""
    results: dict[str, ItemResult] = {}
    done_funcs: set[int] = set()
    for k, item_id in enumerate(wanted, start=1):
        if item_id in results:
            continue
        progress(k, len(wanted), f"{item_id}: {CHECKLIST[item_id][1]}")
        func = _REGISTRY.get(item_id)
        if func is None:
            results[item_id] = _missing(item_id, "not reproduced",
                                        "vvtlab does not reproduce this item yet.")
            continue
        if id(func) in done_funcs:
            continue
        produced, secs = _run_one(func, ctx)
        done_funcs.add(id(func))
        for res in produced:
            if res.id in wanted:
                results[res.id] = ItemResult(**{**res.__dict__, "seconds": secs,
                                                "values": dict(res.values)})
        for i, f in _REGISTRY.items():
            if f is func and i in wanted and i not in results:
                results[i] = _missing(i, "not produced",
                                      "the item function returned no result for this id")
    return results


def _write_outputs(out: Path, items: Sequence[ItemResult]) -> Path:
    """The CSV tables and summary.json (every item's numbers and claims)."""
    for res in items:
        if len(res.table) > 1:
            write_csv_table(out / "tables" / f"{res.id}.csv", res.table[0], res.table[1:])
    summary_path = out / "summary.json"
    summary = [{"id": r.id, "title": CHECKLIST[r.id][1], "thesis": r.thesis, "vvtlab": r.vvtlab,
                "verdict": r.verdict, "explanation": r.explanation,
                "values": {k: (v if math.isfinite(v) else None) for k, v in r.values.items()},
                "claims": [c.to_dict() for c in r.claims]}
               for r in items]
    atomic_write_text(summary_path, json.dumps(summary, indent=1, ensure_ascii=False) + "\n")
    return summary_path


def _missing(item_id: str, what: str, why: str) -> ItemResult:
    """An item vvtlab could not produce: one failing claim, so its verdict is judge()'s
    like every other."""
    claim = Claim("vvtlab produces this item", vvtlab=0.0, rule="at_least", bound=1.0,
                  reason=why, cause="vvtlab defect")
    return ItemResult(item_id, thesis="(see thesis)", vvtlab=what, verdict=judge([claim]),
                      explanation=why, claims=(claim,))


_VERDICT_TEXT = (
    "Every item's verdict is computed from its claims (`summary.json` carries each claim's "
    "thesis value, vvtlab value, rule, bound and reason, so a reader can recompute it). A "
    "claim passes when vvtlab's number satisfies its rule against its bound: `within` "
    "(|vvtlab − thesis| ≤ bound), `relative` (|vvtlab − thesis| ≤ bound·|thesis|), "
    "`at_most`, `at_least` (a count of rows, a margin, a ratio); an unmeasured number (NaN) "
    "never passes. Each bound carries its reason. A claim that tests a number a virtual "
    "plant was tuned to reach is *calibrated*: it must pass, but it is no evidence. The "
    "five verdicts: **differs** — some claim fails (a missed calibration target too); "
    "**calibrated** — every claim passes and all are calibration targets; **better** — "
    "every claim passes and one evidence claim shows vvtlab better than the thesis on the "
    "thesis's own metric over the thesis's own range; **match** — every claim passes and "
    "every evidence claim compares vvtlab's number with a printed one; **holds** — every "
    "claim passes and the thesis's conclusion holds on the simulated hardware.")


def _headline(items: Sequence[ItemResult]) -> list[str]:
    """The verdict counts by chapter, and the calibrated items and claims listed apart."""
    chapters = sorted({CHECKLIST[r.id][0] for r in items})
    rows = [[v, *(sum(r.verdict == v and CHECKLIST[r.id][0] == ch for r in items)
                  for ch in chapters), sum(r.verdict == v for r in items)] for v in _VERDICTS]
    lines = [markdown_table(["verdict", *(f"chapter {ch}" for ch in chapters), "all"], rows),
             ""]
    cal = [r.id for r in items if r.verdict == "calibrated"]
    mixed = [(r.id, [c.name for c in r.claims if c.calibrated]) for r in items
             if r.verdict != "calibrated" and any(c.calibrated for c in r.claims)]
    lines += [f"Calibrated items (no evidence): {', '.join(cal) if cal else 'none'}.", ""]
    if mixed:
        lines += ["Calibrated claims inside other items (checked, not counted as evidence):",
                  ""] + [f"- {i}: {'; '.join(names)}" for i, names in mixed] + [""]
    return lines


def _causes_section(items: Sequence[ItemResult]) -> list[str]:
    """The failing claims grouped by their cause (a claim with none listed last)."""
    failing = [(r.id, c) for r in items for c in r.claims if not c.passes]
    if not failing:
        return []
    lines = ["## Why items differ", "",
             "Every failing claim names its cause, one of: " + ", ".join(CAUSES)
             + " (summary.json: each claim's `cause`).", ""]
    for cause in (*CAUSES, ""):
        group = [(i, c) for i, c in failing if c.cause == cause]
        if not group:
            continue
        lines += [f"### {cause or 'no cause named'} ({len(group)} "
                  f"claim{'' if len(group) == 1 else 's'})", ""]
        for i, c in group:
            listed = cause_for(i, c.name)
            lines.append(f"- [{i}](#{i.replace('.', '')}): {c.name}"
                         + (f" — {listed.why}" if listed is not None else ""))
        lines.append("")
    return lines


def _claims_table(r: ItemResult) -> list[str]:
    def num(x: float) -> str:
        return f"{x:.4g}" if math.isfinite(x) else "—"

    rows = [[c.name, num(c.thesis), num(c.vvtlab), c.rule.replace("_", " "), num(c.bound),
             c.kind + (", calibrated" if c.calibrated else ""),
             "yes" if c.passes else "**no**" + (f" ({c.cause})" if c.cause else ""),
             c.reason] for c in r.claims]
    return ["Claims:", "", markdown_table(["claim", "thesis", "vvtlab", "rule", "bound", "kind",
                                           "passes", "reason"], rows), ""]


def _markdown(chapter: str, items: Sequence[ItemResult], counts: dict[str, int],
              seconds: float, *, cpu: float = float("nan"), machine: str = "") -> str:
    lines = ["# vvtlab: thesis reproduction", "",
             f"Reproduction of Z. Ren's thesis ({chapter}), generated by "
             f"`vvtlab reproduce {chapter}` in {seconds:.0f} s wall time, {cpu:.0f} s CPU time"
             + (f", on {machine}" if machine else "") + ". Each row: the thesis's number, "
             "vvtlab's, and the verdict.", "", _VERDICT_TEXT, "",
             "Verdicts: " + ", ".join(f"{k}: {v}" for k, v in counts.items()), "",
             *_headline(items),
             markdown_table(["item", "thesis", "vvtlab", "verdict"],
                            [[f"[{r.id}](#{r.id.replace('.', '')})", r.thesis, r.vvtlab,
                              r.verdict] for r in items]), "", *_causes_section(items)]
    current = None
    for r in items:
        ch = CHECKLIST[r.id][0]
        if ch != current:
            lines += [f"## Chapter {ch}", ""]
            current = ch
        lines += [f"### {r.id}", "", f"*{CHECKLIST[r.id][1]}*", "",
                  f"- thesis: {r.thesis}", f"- vvtlab: {r.vvtlab}",
                  f"- verdict: **{r.verdict}**", ""]
        if r.explanation:
            lines += [r.explanation, ""]
        if r.claims:
            lines += _claims_table(r)
        if len(r.table) > 1:
            lines += [markdown_table(r.table[0], r.table[1:]), "",
                      f"(CSV: `tables/{r.id}.csv`)", ""]
        lines += [f"![{r.id}]({fig})" for fig in r.figures]
        if r.figures:
            lines.append("")
    lines += ["## Slips in the thesis text", ""] + [f"- {s}" for s in SLIPS] + [""]
    return "\n".join(lines)


def publish_reproduction(result: ReproductionResult, docs_dir: str | os.PathLike[str]) -> Path:
    """Copy a reproduction run into the documentation.

    Writes ``docs_dir/reproduction.md`` (the report, with figure links
    pointing to ``img/reproduction/``) and copies the figures there, so a
    reader sees the side-by-side without running anything.  Regenerate with
    ``make reproduction`` (``vvtlab reproduce all --docs docs``).
    """
    docs = Path(docs_dir)
    img = docs / "img" / "reproduction"
    img.mkdir(parents=True, exist_ok=True)
    text = result.report.read_text(encoding="utf-8")
    for fig in sorted((result.out_dir / "figures").glob("*.png")):
        shutil.copyfile(fig, img / fig.name)
    text = re.sub(r"\]\(figures/", "](img/reproduction/", text)
    text = re.sub(r"\(CSV: `tables/([^`]+)`\)", r"(CSV in the run folder: `tables/\1`)", text)
    header = ("<!-- generated by `make reproduction` (vvtlab reproduce all --docs docs); "
              "do not edit by hand -->\n")
    target = docs / "reproduction.md"
    atomic_write_text(target, header + text)
    return target

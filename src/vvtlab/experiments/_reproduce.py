"""Thesis reproduction: every item of the reproduction checklist as a row, thesis vs vvtlab.

Each item is produced by a function registered with :func:`reproduction_item`;
it computes vvtlab's number from scratch (identification, design, simulation)
and compares it with the thesis's printed number.  Verdicts:

``match``
    vvtlab's number agrees with the thesis's within the stated tolerance.
``better``
    vvtlab is closer to the truth than the thesis (e.g. a DC gain error).
``holds``
    a hardware result: the numbers differ as simulated hardware must, but the
    thesis's *conclusion* holds (e.g. "OCC overshoot < PI in 8/8 rows").
``differs``
    vvtlab disagrees; the explanation says why.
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
import re
import shutil
import time
import traceback
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, get_args

from vvtlab._thesis_data import SLIPS as _PRINTED_SLIPS
from vvtlab.experiments._checklist import (
    _REGISTRY,
    _VERDICTS,
    CHECKLIST,
    Claim,
    ItemContext,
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
    start = time.perf_counter()
    out = Path(out_dir)
    (out / "tables").mkdir(parents=True, exist_ok=True)
    if figures:
        (out / "figures").mkdir(parents=True, exist_ok=True)
    ctx = ItemContext(out_dir=out, figures=figures, seed=seed)
    wanted = [i for i, (ch, _) in CHECKLIST.items()
              if chapter == "all" or f"chapter{ch}" == chapter]
    results: dict[str, ItemResult] = {}
    done_funcs: set[int] = set()
    for k, item_id in enumerate(wanted, start=1):
        if item_id in results:
            continue
        progress(k, len(wanted), f"{item_id}: {CHECKLIST[item_id][1]}")
        func = _REGISTRY.get(item_id)
        if func is None:
            results[item_id] = ItemResult(item_id, thesis="(see thesis)",
                                          vvtlab="not reproduced", verdict="differs",
                                          explanation="vvtlab does not reproduce this item yet.")
            continue
        if id(func) in done_funcs:
            continue
        t0 = time.perf_counter()
        try:
            produced = list(func(ctx))
        except Exception as exc:  # report, never hide the other items
            tb = traceback.format_exception_only(type(exc), exc)[-1].strip()
            siblings = [i for i, f in _REGISTRY.items() if f is func]
            produced = [ItemResult(i, thesis="(see thesis)", vvtlab="error",
                                   verdict="differs", explanation=f"vvtlab raised: {tb}")
                        for i in siblings]
        done_funcs.add(id(func))
        secs = time.perf_counter() - t0
        for res in produced:
            if res.id in wanted:
                results[res.id] = ItemResult(**{**res.__dict__, "seconds": secs,
                                                "values": dict(res.values)})
        for i, f in _REGISTRY.items():
            if f is func and i in wanted and i not in results:
                results[i] = ItemResult(i, thesis="(see thesis)", vvtlab="not produced",
                                        verdict="differs",
                                        explanation="the item function returned no result "
                                                    "for this id")
    items = tuple(results[i] for i in wanted if i in results)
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
    counts = {v: sum(r.verdict == v for r in items) for v in _VERDICTS}
    seconds = time.perf_counter() - start
    md = _markdown(chapter, items, counts, seconds)
    report, _ = write_report(out, md, title="vvtlab thesis reproduction")
    return ReproductionResult(out_dir=out, items=items, report=report, summary=summary_path,
                              seconds=seconds, counts=counts)


def _markdown(chapter: str, items: Sequence[ItemResult], counts: dict[str, int],
              seconds: float) -> str:
    lines = ["# vvtlab: thesis reproduction", "",
             f"Reproduction of Z. Ren's thesis ({chapter}), generated by "
             f"`vvtlab reproduce {chapter}` in {seconds:.0f} s. Each row: the thesis's number, "
             "vvtlab's, and the verdict (match, better, holds — the thesis's conclusion holds "
             "on simulated hardware —, differs).", "",
             "Verdicts: " + ", ".join(f"{k}: {v}" for k, v in counts.items()), "",
             markdown_table(["item", "thesis", "vvtlab", "verdict"],
                            [[f"[{r.id}](#{r.id.replace('.', '')})", r.thesis, r.vvtlab,
                              r.verdict] for r in items]), ""]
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

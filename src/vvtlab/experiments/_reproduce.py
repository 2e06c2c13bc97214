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
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Literal, get_args

from vvtlab._thesis_data import SLIPS as _PRINTED_SLIPS
from vvtlab.experiments._progress import ProgressCallback, null_progress
from vvtlab.experiments._report import markdown_table, write_csv_table, write_report
from vvtlab.io import atomic_write_text

__all__ = ["CHECKLIST", "SLIPS", "Chapter", "ItemContext", "ItemResult", "ReproductionResult",
           "Verdict", "compared", "publish_reproduction", "reproduce", "reproduction_item"]

Verdict = Literal["match", "better", "holds", "differs"]
Chapter = Literal["chapter2", "chapter3", "chapter4", "all"]
_VERDICTS: tuple[str, ...] = get_args(Verdict)
_CHAPTERS: tuple[str, ...] = get_args(Chapter)

#: The reproduction checklist (docs/reproduction.md), one entry per item: id -> (chapter, title).
CHECKLIST: dict[str, tuple[int, str]] = {
    "eq2.14": (2, "Open-loop IDs of G1 = 1/(0.3s+1) and G2 = 1/(s²+s+1), Table 2-4 settings"),
    "table2-5": (2, "First-order plant: P, dynamic, PI controllers × general, controller, "
                    "compensator setups"),
    "table2-6": (2, "Second-order plant: P, dynamic, PI controllers × three setups"),
    "eq2.16-2.17": (2, "Higher PRBS order reduces the low-frequency error (PI, compensator)"),
    "eq3.26": (3, "HIL multi-rate identification at 1000/1500/2000 rpm (Fig. 3-3/3-4)"),
    "table3-2-3-3": (3, "Hydraulic bench identification, Tables 3-2/3-3"),
    "fig3-19": (3, "Identified model family over operating points (Fig. 3-19)"),
    "eq3.27": (3, "Nominal bench model (3.27)"),
    "eq3.31": (3, "OCC design (3.31) on plant (3.29)"),
    "eq3.32": (3, "OCC with a series integrator (3.32): overshoot (Fig. 3-20)"),
    "eq3.33": (3, "Multi-input OCC design (3.33)"),
    "table3-4": (3, "PI (3.28) vs OCC (3.33) on the bench, eight operating points"),
    "table3-6-3-7": (3, "LPV design vs fixed designs (Tables 3-6, 3-7)"),
    "table3-8-3-9": (3, "Engine dyno identification (Tables 3-8, 3-9)"),
    "eq3.35": (3, "Nominal dyno model (3.35)"),
    "eq3.40": (3, "Multi-input OCC design for the dyno (3.40)"),
    "table3-10-3-11": (3, "Dyno PI vs OCC, motoring and combusting (Tables 3-10, 3-11)"),
    "eq4.37": (4, "EVVT OCC design (4.37)"),
    "table4-2": (4, "EVVT SI-HCCI transition tracking error per cycle, 1500/2000 rpm"),
    "table4-3": (4, "EVVT tracking error at 8 and 16 samples per cycle"),
    "table4-4-eq4.39": (4, "EVVT bench closed-loop identification (Table 4-4, (4.39))"),
    "eq4.43": (4, "EVVT bench OCC design (4.43)"),
    "fig4-10-4-11": (4, "EVVT bench P = 80 vs OCC step responses (Fig. 4-10/4-11)"),
    "table4-5": (4, "EVVT closed-loop frequency response (Table 4-5)"),
    "sec4.7": (4, "Oil viscosity caps the EVVT motor speed (§4.7)"),
}

#: Slips in the thesis text, listed in every reproduction report (vvtlab._thesis_data).
SLIPS: tuple[str, ...] = _PRINTED_SLIPS


@dataclass(frozen=True)
class ItemResult:
    """One reproduced item of the checklist.

    ``table`` is a header row followed by data rows (thesis vs vvtlab side by
    side); ``figures`` are file names relative to the output folder.
    ``values`` holds the item's numbers (what its verdict and its text are
    made of), named ``"<quantity>.thesis"``, ``"<quantity>.vvtlab"``,
    ``"<quantity>.tolerance"`` where a quantity has a printed counterpart
    (:func:`compared`), plain ``"<quantity>"`` otherwise; NaN is a number
    vvtlab could not measure (a step that never settled).
    """

    id: str
    thesis: str
    vvtlab: str
    verdict: Verdict
    explanation: str = ""
    table: tuple[tuple[str, ...], ...] = ()
    figures: tuple[str, ...] = ()
    seconds: float = 0.0
    values: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.verdict not in _VERDICTS:
            raise ValueError(f"ItemResult: verdict must be one of {list(_VERDICTS)}, "
                             f"got {self.verdict!r}")
        if self.id not in CHECKLIST:
            raise ValueError(f"ItemResult: unknown checklist id {self.id!r}")
        vals: dict[str, float] = {}
        for k, v in self.values.items():
            if not isinstance(k, str) or isinstance(v, bool) or not isinstance(
                    v, (int, float)):
                raise TypeError(f"ItemResult: values must map str to float, got {k!r}: {v!r}")
            vals[k] = float(v)
        object.__setattr__(self, "values", MappingProxyType(vals))


def compared(quantity: str, thesis: float, vvtlab: float,
             tolerance: float | None = None) -> dict[str, float]:
    """The values of one compared quantity: ``quantity.thesis``, ``.vvtlab`` and, where a
    verdict rule gives one, ``.tolerance`` (the largest ``|vvtlab - thesis|`` that matches).

    Examples
    --------
    >>> compared("DC gain", 0.725, 1.002)
    {'DC gain.thesis': 0.725, 'DC gain.vvtlab': 1.002}
    """
    out = {f"{quantity}.thesis": float(thesis), f"{quantity}.vvtlab": float(vvtlab)}
    if tolerance is not None:
        out[f"{quantity}.tolerance"] = float(tolerance)
    return out


@dataclass(frozen=True)
class ItemContext:
    """What an item function gets: where to put figures and tables."""

    out_dir: Path
    figures: bool = True
    seed: int = 0

    def path(self, name: str) -> Path:
        return self.out_dir / name


ItemFunction = Callable[[ItemContext], Sequence[ItemResult]]
_REGISTRY: dict[str, ItemFunction] = {}


def reproduction_item(*ids: str) -> Callable[[ItemFunction], ItemFunction]:
    """Register a function producing the items ``ids`` of :data:`CHECKLIST`."""
    for i in ids:
        if i not in CHECKLIST:
            raise ValueError(f"reproduction_item: unknown checklist id {i!r}")

    def deco(func: ItemFunction) -> ItemFunction:
        for i in ids:
            _REGISTRY[i] = func
        return func

    return deco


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
                "values": {k: (v if math.isfinite(v) else None) for k, v in r.values.items()}}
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

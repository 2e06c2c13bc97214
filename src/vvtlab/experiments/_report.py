"""Report writing: Markdown, its HTML page (Python-Markdown), CSV tables."""

from __future__ import annotations

import csv
import html
import io
import os
from collections.abc import Sequence
from pathlib import Path

from vvtlab.io import atomic_write_text

__all__ = ["markdown_table", "markdown_to_html", "write_csv_table", "write_report"]


def _cell(x: object) -> str:
    if isinstance(x, float):
        return f"{x:.4g}"
    return str(x).replace("|", "\\|").replace("\n", " ")


def markdown_table(header: Sequence[object], rows: Sequence[Sequence[object]]) -> str:
    """A GitHub-flavoured Markdown table."""
    lines = ["| " + " | ".join(_cell(h) for h in header) + " |",
             "| " + " | ".join("---" for _ in header) + " |"]
    lines += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def write_csv_table(path: str | os.PathLike[str], header: Sequence[object],
                    rows: Sequence[Sequence[object]]) -> Path:
    """Write a table as CSV, atomically."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([str(h) for h in header])
    for row in rows:
        w.writerow([repr(c) if isinstance(c, float) else str(c) for c in row])
    atomic_write_text(path, buf.getvalue())
    return Path(path)


#: The page around the rendered report: standalone, no external resources.
_STYLE = ("body{font-family:sans-serif;max-width:60em;margin:2em auto;padding:0 1em}"
          "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;"
          "padding:.25em .5em;text-align:left}th{background:#eee}code{background:#f4f4f4}"
          "img{max-width:100%}")


def markdown_to_html(md: str, *, title: str = "vvtlab report") -> str:
    """Render a vvtlab report's Markdown as a standalone HTML page.

    The Markdown is converted by Python-Markdown (the ``markdown`` package)
    with its ``tables`` and ``fenced_code`` extensions: headings, paragraphs,
    lists, GitHub-style tables, code blocks, images and links, as the
    reports write them; the page adds a title and a small style sheet.

    Examples
    --------
    >>> page = markdown_to_html("# Result\\n\\n| a | b |\\n| --- | --- |\\n| 1 | 2 |\\n")
    >>> "<h1>Result</h1>" in page and "<th>a</th>" in page and "<td>2</td>" in page
    True
    """
    import markdown

    body = markdown.markdown(md, extensions=["tables", "fenced_code"], output_format="html")
    return (f"<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>{html.escape(title)}"
            f"</title><style>{_STYLE}</style></head><body>\n{body}\n</body></html>\n")


def write_report(folder: str | os.PathLike[str], markdown: str, *,
                 title: str = "vvtlab report") -> tuple[Path, Path]:
    """Write ``report.md`` and ``report.html`` into ``folder``."""
    out = Path(folder)
    md_path, html_path = out / "report.md", out / "report.html"
    atomic_write_text(md_path, markdown)
    atomic_write_text(html_path, markdown_to_html(markdown, title=title))
    return md_path, html_path

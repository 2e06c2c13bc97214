"""Issue 20.9: one progress mechanism (vvtlab.experiments.Progress, tqdm) for identify,
example bench-log, reproduce, the demo and the sweep; on standard error, only on a
terminal or when asked.  Reports' HTML by a maintained Markdown library."""

from __future__ import annotations

import io
import sys
import types
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
from scipy.signal import lfilter

from vvtlab.cli import main
from vvtlab.experiments import Progress, bench_log, write_bench_log
from vvtlab.experiments._report import markdown_table, markdown_to_html
from vvtlab.signals import prbs


class _Terminal(io.StringIO):
    """A stream that says it is a terminal (the tests never depend on a real one)."""

    def isatty(self) -> bool:
        return True


def test_progress_draws_on_a_terminal_or_when_asked_and_never_in_a_pipe():
    term = _Terminal()
    with Progress("job", stream=term) as p:
        p(1, 3, "reading")
        p(2, 3, "identifying")
    text = term.getvalue()
    assert text.startswith("\r") or "job" in text.splitlines()[0]
    assert "1/3" in text and "identifying" in text and "3/3" in text  # completed on exit
    pipe = io.StringIO()
    with Progress("job", stream=pipe) as p:
        p(1, 1, "x")
        p.start(5)
        p.advance(2)
    assert pipe.getvalue() == ""
    asked = io.StringIO()
    with Progress("job", unit="point", enabled=True, stream=asked) as p:
        p.start(4)
        p.advance()
    assert "4/4" in asked.getvalue() and "point" in asked.getvalue()
    off = _Terminal()
    with Progress("job", enabled=False, stream=off) as p:
        p(1, 1, "x")
    assert off.getvalue() == ""
    with pytest.raises(TypeError, match="Progress: enabled must be True or False"):
        Progress(enabled=1)  # type: ignore[arg-type]


def test_progress_left_where_it_stopped_when_the_work_fails():
    term = _Terminal()
    with pytest.raises(RuntimeError), Progress("job", stream=term) as p:
        p(2, 4, "second")
        raise RuntimeError("kaput")
    assert "1/4" in term.getvalue() and "4/4" not in term.getvalue()


def _fake_terminal(monkeypatch: pytest.MonkeyPatch) -> _Terminal:
    term = _Terminal()
    monkeypatch.setattr(sys, "stderr", term)
    return term


def _identification_csv(tmp_path: Path) -> Path:
    u = prbs(7, periods=3)
    y = lfilter([0.0, 0.5], [1.0, -0.5], u)
    rows = "\n".join(f"{k * 0.005!r},{float(a)!r},{float(b)!r}"
                     for k, (a, b) in enumerate(zip(u, y, strict=True)))
    path = tmp_path / "id.csv"
    path.write_text("t,u,y\n" + rows + "\n")
    return path


def test_identify_shows_progress_on_a_terminal_only(tmp_path, monkeypatch, capsys):
    data = _identification_csv(tmp_path)
    argv = ["identify", str(data), "--input", "u", "--output", "y", "--dt", "0.005",
            "--markov", "20", "--order", "auto", "--prbs-order", "7"]
    # capsys: standard error is not a terminal -> no bar
    assert main([*argv, "-o", str(tmp_path / "a.json")]) == 0
    assert "vvtlab identify" not in capsys.readouterr().err
    term = _fake_terminal(monkeypatch)
    assert main([*argv, "-o", str(tmp_path / "b.json")]) == 0
    bar = term.getvalue()
    assert "vvtlab identify" in bar and "identifying: open-loop setup, q = 20" in bar
    assert "3/3" in bar
    assert "wrote" in capsys.readouterr().out  # the summary still goes to stdout
    quiet = _fake_terminal(monkeypatch)
    assert main([*argv, "--quiet", "-o", str(tmp_path / "c.json")]) == 0
    assert quiet.getvalue() == ""


def test_bench_log_reports_its_stages(tmp_path):
    seen: list[tuple[int, int, str]] = []
    path = write_bench_log(tmp_path / "log.npz", prbs_order=5, periods=3,
                           progress=lambda k, n, m: seen.append((k, n, m)))
    assert path.is_file()
    assert [(k, n) for k, n, _ in seen] == [(1, 3), (2, 3), (3, 3)]
    assert seen[0][2].startswith("simulating") and seen[2][2] == f"writing {tmp_path / 'log.npz'}"
    assert bench_log(prbs_order=5, periods=3).n_samples > 0  # no progress: silent default


def test_example_and_reproduce_cli_draw_the_one_bar(tmp_path, monkeypatch, capsys):
    import vvtlab.experiments as ex

    real = ex.write_bench_log
    monkeypatch.setattr(ex, "write_bench_log",  # the CLI's wiring, on a short PRBS
                        lambda path, **kw: real(path, **{**kw, "prbs_order": 5}))
    term = _fake_terminal(monkeypatch)
    assert main(["example", "bench-log", "-o", str(tmp_path / "log.npz")]) == 0
    assert "vvtlab example bench-log" in term.getvalue() and "3/3" in term.getvalue()

    def reproduce(chapter, out, *, figures, seed, progress):
        for k in (1, 2):
            progress(k, 2, f"item {k}")
        return types.SimpleNamespace(items=[1, 2], counts={"match": 2}, seconds=0.0,
                                     report=Path(out) / "report.md")

    monkeypatch.setattr(ex, "reproduce", reproduce)
    term = _fake_terminal(monkeypatch)
    assert main(["reproduce", "chapter2", "-o", str(tmp_path / "rep")]) == 0
    assert "vvtlab reproduce chapter2" in term.getvalue() and "item 2" in term.getvalue()
    assert "2/2" in term.getvalue()
    capsys.readouterr()


class _Tags(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.tags: list[tuple[str, dict[str, str | None]]] = []
        self.text: dict[str, list[str]] = {}
        self._open: list[str] = []

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))
        self._open.append(tag)

    def handle_endtag(self, tag):
        if tag in self._open:
            self._open.remove(tag)

    def handle_data(self, data):
        if self._open and data.strip():
            self.text.setdefault(self._open[-1], []).append(data.strip())


def test_report_html_keeps_headings_tables_and_images():
    md = "\n".join([
        "# vvtlab demo", "", "## 4. Step tests", "",
        markdown_table(["controller", "rise (s)", "note"],
                       [["PI (3.28)", 0.19, "a | b"], ["OCC", 0.21, "*lower*"]]), "",
        "![steps](figures/steps.png)", "",
        "1. first", "2. second", "",
        "Overshoot < PI's & settling *later*.", ""])
    html = markdown_to_html(md, title="vvtlab demo")
    page = _Tags()
    page.feed(html)
    tags = [t for t, _ in page.tags]
    assert page.text["title"] == ["vvtlab demo"]
    assert page.text["h1"] == ["vvtlab demo"] and page.text["h2"] == ["4. Step tests"]
    assert tags.count("table") == 1 and tags.count("tr") == 3
    assert page.text["th"] == ["controller", "rise (s)", "note"]
    assert page.text["td"][:3] == ["PI (3.28)", "0.19", "a | b"]  # an escaped pipe stays text
    imgs = [a for t, a in page.tags if t == "img"]
    assert imgs == [{"alt": "steps", "src": "figures/steps.png"}]
    # what the old hand-written subset did not know: ordered lists, emphasis
    assert tags.count("ol") == 1 and page.text["li"] == ["first", "second"]
    assert "later" in page.text["em"]
    assert "<p>Overshoot &lt; PI's &amp; settling <em>later</em>.</p>" in html


def test_demo_report_html_has_its_tables_and_figures(tmp_path):
    """The demo's own report.html: every Markdown table and figure is in the page."""
    from vvtlab.experiments import run_demo

    res = run_demo(tmp_path / "d", figures=True)
    md = res.report.read_text()
    page = _Tags()
    page.feed(res.html.read_text())
    n_tables = sum(1 for line in md.splitlines() if line.startswith("| ---"))
    assert sum(1 for t, _ in page.tags if t == "table") == n_tables >= 4
    srcs = sorted(a["src"] for t, a in page.tags if t == "img")
    assert srcs == sorted(["figures/singular_values.png", "figures/bode.png",
                           "figures/steps.png"])
    assert all((res.out_dir / s).is_file() for s in srcs)
    assert np.isfinite(res.seconds)

"""The one ``identify`` entry point: one spelling per option, records and responses as
data, and vvtlab's own code on the new spellings (issue 22, point 3)."""

from __future__ import annotations

import ast
import json
from pathlib import Path

import control
import numpy as np
import pytest
import scipy.signal as sig

import vvtlab
from vvtlab.identification import (
    PrbsOptions,
    identify,
)
from vvtlab.io import EventChannel, Record

REPO = Path(__file__).resolve().parents[1]
DT = 0.005
#: identify's keywords that moved into ``options=`` (this release: they warn) or were
#: removed (last release's moved keywords and ``markov=``): no caller uses them.
MOVED = {"prbs_order", "output_times", "t0", "output_mode", "feedthrough", "command",
         "loop_method", "approach", "cancel", "controller_discretization", "prbs",
         "estimator", "general", "order_selection", "trust",
         "discard_periods", "output_offset", "arx_order", "n_markov", "cancel_tol",
         "cancel_rtol", "markov"}
#: Files that use the old spellings on purpose: the deprecation tests.
DEPRECATION_TESTS = {"tests/test_identify_signature.py"}


def _event_record():
    # a first-order plant in open loop, its output sampled every third tick between
    # ticks (an event channel), the excitation a fast channel
    r = vvtlab.inverse_prbs(8, periods=3)
    y = sig.lfilter([0, 0.1], [1, -0.9], r)
    ticks = np.arange(1, r.size, 3)
    times = ticks * DT - 0.0013  # assigned to the tick after (ceil rule)
    rec = Record(dt=DT, t0=0.0, fast={"r": r}, events={"phase": EventChannel(times,
                                                                                y[ticks])})
    return rec, r, y[ticks], times


def test_identify_on_a_record_with_an_event_output_equals_the_array_record():
    rec, r, ye, times = _event_record()
    kw = dict(q=10, order=1, options=PrbsOptions(prbs_order=8))
    a = identify(rec, input="r", output="phase", **kw)
    b = identify(Record.from_arrays(r, ye, dt=DT, output_times=times), input="u",
                 output="y", **kw)
    # the same computation on the same arrays: bit for bit
    np.testing.assert_array_equal(a.markov, b.markov)
    np.testing.assert_array_equal(np.asarray(a.model.A), np.asarray(b.model.A))
    assert a.output_ratio == b.output_ratio == 3
    assert a.model.input_labels == ["r"] and a.model.output_labels == ["phase"]
    assert b.model.input_labels == ["u"] and b.model.output_labels == ["y"]
    with pytest.raises(ValueError, match=r"^identify: dt: 0.01 s differs from the record"):
        identify(rec, input="r", output="phase", dt=0.01, **kw)
    with pytest.raises(ValueError, match=r"^identify: input: 'phase' is not a fast channel"):
        identify(rec, input="phase", output="phase", **kw)


def test_identify_on_a_time_response_equals_the_array_call():
    g = control.ss(control.tf([0, 0.1], [1, -0.9], DT), inputs="u", outputs="y")
    r = vvtlab.inverse_prbs(8, periods=2)
    resp = control.forced_response(g, T=2.0 + np.arange(r.size) * DT, U=r)
    a = identify(resp, q=10, order=1, options=PrbsOptions(prbs_order=8))
    b = identify(r, np.asarray(resp.outputs).ravel(), dt=DT, q=10, order=1,
                 options=PrbsOptions(prbs_order=8))
    np.testing.assert_array_equal(a.markov, b.markov)
    assert a.model.input_labels == ["u"] and a.model.output_labels == ["y"]


# ------------------------------------------------------- vvtlab's own code, new spellings


def _name(node: ast.Call) -> str:
    f = node.func
    return f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else ""


def _wrappers(tree: ast.AST) -> set[str]:
    """Functions of the file that hand their ``**kwargs`` on to identify (a test's
    ``_quiet(u, y, **kw)``): their calls are scanned as identify's."""
    out = set()
    for fn in ast.walk(tree):
        if isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef) and fn.args.kwarg:
            kw = fn.args.kwarg.arg
            if any(isinstance(c, ast.Call) and _name(c) == "identify" and any(
                    k.arg is None and isinstance(k.value, ast.Name) and k.value.id == kw
                    for k in c.keywords) for c in ast.walk(fn)):
                out.add(fn.name)
    return out


def _calls(tree: ast.AST) -> list[tuple[str, list[str], int]]:
    out = []
    names = {"identify", "identify_record"} | _wrappers(tree)
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            name = _name(node)
            if name in names:
                keys = [k.arg for k in node.keywords if k.arg]
                for k in node.keywords:  # **{"prbs_order": 7} / **dict(prbs_order=7)
                    v = k.value
                    if k.arg is None and isinstance(v, ast.Dict):
                        keys += [e.value for e in v.keys if isinstance(e, ast.Constant)]
                    elif k.arg is None and isinstance(v, ast.Call) and getattr(
                            v.func, "id", "") == "dict":
                        keys += [kw.arg for kw in v.keywords if kw.arg]
                out.append((name, keys, node.lineno))
    return out


def _sources() -> list[tuple[str, str]]:
    out = [(str(p.relative_to(REPO)), p.read_text(encoding="utf-8"))
           for d in ("src", "benchmarks", "tests", "examples")
           for p in sorted((REPO / d).rglob("*.py"))
           if str(p.relative_to(REPO)) not in DEPRECATION_TESTS]
    for nb in sorted([*(REPO / "docs").rglob("*.ipynb"), *(REPO / "examples").rglob("*.ipynb")]):
        cells = json.loads(nb.read_text(encoding="utf-8"))["cells"]
        out += [(f"{nb.relative_to(REPO)}[{i}]", "".join(c["source"]))
                for i, c in enumerate(cells) if c["cell_type"] == "code"]
    for md in [REPO / "README.md", *sorted((REPO / "docs").rglob("*.md"))]:
        text = md.read_text(encoding="utf-8")
        out += [(f"{md.relative_to(REPO)}[{i}]", block.split("\n", 1)[1])
                for i, block in enumerate(text.split("```python")[1:])
                for block in [block.split("```")[0]]]
    return out


def test_vvtlab_code_notebooks_and_docs_call_identify_with_the_new_spellings():
    # every call of identify / identify_record in src, tests, benchmarks, examples, the
    # notebooks and the python blocks of README and docs (the deprecation tests aside):
    # no moved or removed keyword, no identify_record, and no dict literal spliced in
    # with ``**`` that carries one
    bad = []
    n_calls = 0
    for where, text in _sources():
        try:
            tree = ast.parse(text)
        except SyntaxError:  # a docs block showing a fragment
            continue
        for name, keywords, line in _calls(tree):
            n_calls += 1
            old = sorted(MOVED & set(keywords))
            if name == "identify_record" or old:
                bad.append(f"{where}:{line}: {name} {old}")
    assert not bad, "\n".join(bad)
    assert n_calls > 120  # the scan sees the callers (147 today: CLI, experiments, tests, docs)


def test_a_representative_run_emits_no_deprecation_from_vvtlab(tmp_path):
    # the demo's identification and the CLI with the estimator options: warnings from
    # vvtlab's own modules as errors
    import warnings

    from vvtlab.cli import main

    rec, *_ = _event_record()
    data = tmp_path / "rec.npz"
    vvtlab.io.write_record(data, rec)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        warnings.filterwarnings("error", category=DeprecationWarning, module="vvtlab")
        assert main(["identify", str(data), "--input", "r", "--output", "phase", "--dt",
                     str(DT), "--markov", "10", "--order", "1", "--prbs-order", "8",
                     "--cancel-tol", "0.1", "--arx-order", "20",
                     "-o", str(tmp_path / "m.json")]) == 0

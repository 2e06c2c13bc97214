"""The import rules of docs/conventions.md, checked on the source (not by convention alone)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "vvtlab"

# package -> vvtlab packages it may import (besides itself)
ALLOWED: dict[str, set[str]] = {
    "signals": set(),
    "io": set(),
    "plants": {"signals", "io"},
    "identification": {"signals", "io"},
    "design": {"signals", "io"},
    "metrics": {"signals", "io"},
    "simulation": {"signals", "io", "plants", "metrics"},
    "plotting": {"signals", "io", "identification", "metrics", "simulation"},
    "experiments": {"signals", "io", "plants", "identification", "design", "simulation",
                    "metrics", "plotting"},
    "sweep": {"signals", "io", "plants", "identification", "design", "simulation",
              "metrics", "plotting", "experiments"},
    "cli": {"signals", "io", "plants", "identification", "design", "simulation", "metrics",
            "plotting", "experiments", "app", "sweep"},
    "app": {"signals", "io", "plants", "identification", "design", "simulation", "metrics",
            "plotting", "experiments", "sweep"},
}


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
        elif isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
    return names


@pytest.mark.parametrize("package", sorted(ALLOWED))
def test_imports_point_one_way(package: str) -> None:
    bad = []
    for path in sorted((SRC / package).rglob("*.py")):
        for name in _imports(path):
            parts = name.split(".")
            if parts[0] != "vvtlab":
                continue
            if len(parts) == 1:
                if package in ("cli", "app"):  # the top layers may use the public namespace
                    continue
                bad.append(f"{path.relative_to(SRC)} imports the top-level vvtlab")
                continue
            target = parts[1]
            if target not in (package, *ALLOWED[package]) and target in ALLOWED:
                bad.append(f"{path.relative_to(SRC)} imports vvtlab.{target}")
    assert not bad, "\n".join(bad)


def test_matplotlib_only_in_plotting() -> None:
    bad = [str(p.relative_to(SRC)) for p in SRC.rglob("*.py")
           if p.parent.name != "plotting"
           and any(n.split(".")[0] == "matplotlib" for n in _imports(p))]
    assert not bad


def test_every_subpackage_has_a_curated_namespace() -> None:
    import importlib

    for package in ALLOWED:
        mod = importlib.import_module(f"vvtlab.{package}")
        if package == "cli":
            continue
        assert isinstance(getattr(mod, "__all__", None), list), package
        for name in mod.__all__:
            assert hasattr(mod, name), f"vvtlab.{package}.{name}"


def test_thesis_data_is_data_only() -> None:
    # vvtlab/_thesis_data.py holds the thesis's printed tables and equations once; any layer
    # may import it, so it imports nothing (no vvtlab, no numpy/control), only the stdlib
    # pieces a literal table needs.
    names = _imports(SRC / "_thesis_data.py")
    assert names <= {"__future__", "types"}, names
    tree = ast.parse((SRC / "_thesis_data.py").read_text(encoding="utf-8"))
    defs = [n for n in tree.body if isinstance(n, (ast.FunctionDef, ast.ClassDef))]
    assert not defs, "data only: no functions or classes"


# --------------------------------------------------------------------------- module graph
# Every import in src, also the lazy ones inside functions; imports under
# ``if TYPE_CHECKING:`` are left out (they never run: the lazy ``__init__``s list their
# re-exports there for type checkers, and a type-only import cannot make a cycle at
# run time).


def _module_name(path: Path) -> str:
    rel = path.relative_to(SRC.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


_MODULES: dict[str, Path] = {_module_name(p): p for p in sorted(SRC.rglob("*.py"))}


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _import_nodes(tree: ast.AST) -> list[ast.Import | ast.ImportFrom]:
    """Import statements at any depth (functions, try blocks), not under TYPE_CHECKING."""
    out: list[ast.Import | ast.ImportFrom] = []

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            out.append(node)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return out


def _resolve(module: str, node: ast.ImportFrom) -> str | None:
    """Absolute module name of a (possibly relative) ``from ... import``."""
    if node.level == 0:
        return node.module
    pkg = _package_of(module)
    for _ in range(node.level - 1):
        pkg = pkg.rpartition(".")[0]
    return f"{pkg}.{node.module}" if node.module else pkg


def _targets(module: str) -> list[tuple[str, str | None]]:
    """(imported vvtlab module, imported name or None) for every import of ``module``."""
    tree = ast.parse(_MODULES[module].read_text(encoding="utf-8"))
    out: list[tuple[str, str | None]] = []
    for node in _import_nodes(tree):
        if isinstance(node, ast.Import):
            out += [(a.name, None) for a in node.names if a.name.split(".")[0] == "vvtlab"]
            continue
        base = _resolve(module, node)
        if base is None or base.split(".")[0] != "vvtlab":
            continue
        for a in node.names:
            sub = f"{base}.{a.name}"
            out.append((sub, None) if sub in _MODULES else (base, a.name))
    return out


def _owner(module: str) -> str | None:
    """The package that owns a private module: ``vvtlab.x`` for ``vvtlab.x._y.z``;
    None for a public module.  Top-level private modules (``vvtlab._validate``,
    ``vvtlab._thesis_data``) are owned by ``vvtlab``: every layer may import them."""
    parts = module.split(".")
    for i, part in enumerate(parts):
        if part.startswith("_"):
            return ".".join(parts[:i])
    return None


def _package_of(module: str) -> str:
    return module if _MODULES[module].name == "__init__.py" else module.rpartition(".")[0]


def _inside(module: str, package: str) -> bool:
    return module == package or module.startswith(package + ".")


#: Violations outside the ``valid`` branch's packages, fixed by other branches of issue 12
#: (the integrator empties this set after merging them).  Each entry is
#: "importer -> imported"; the test also fails when an entry is no longer needed.
_KNOWN_VIOLATIONS_TO_FIX_AT_MERGE: set[str] = set()


def _private_imports() -> set[str]:
    bad = set()
    for module in _MODULES:
        for target, name in _targets(module):
            owner = _owner(target)
            if owner is not None and not _inside(module, owner):
                bad.add(f"{module} -> {target}")
            elif name is not None and name.startswith("_") and not name.startswith("__") \
                    and not _inside(module, _package_of(target)):
                bad.add(f"{module} -> {target}.{name}")  # a private name of another package
    return bad


def test_no_import_of_another_packages_private_module() -> None:
    # vvtlab.x._y (or a private name of vvtlab.x) is imported only from inside vvtlab.x;
    # other packages use vvtlab.x's public namespace.
    bad = _private_imports()
    known = {k for k in _KNOWN_VIOLATIONS_TO_FIX_AT_MERGE if " -> " in k and "cycle" not in k}
    assert not (bad - known), "\n".join(sorted(bad - known))
    assert not (known - bad), f"allow-list entries no longer needed: {sorted(known - bad)}"


def _graph() -> dict[str, set[str]]:
    graph: dict[str, set[str]] = {m: set() for m in _MODULES}
    for module in _MODULES:
        for target, _ in _targets(module):
            while target not in _MODULES and "." in target:  # `import vvtlab.x.y` of a name
                target = target.rpartition(".")[0]
            if target in _MODULES and target != module:
                graph[module].add(target)
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph[child]))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                comp = []
                while True:
                    top = stack.pop()
                    on_stack.discard(top)
                    comp.append(top)
                    if top == node:
                        break
                if len(comp) > 1:
                    out.append(sorted(comp))
    return out


def test_cycle_finder_finds_a_cycle() -> None:
    # the checker itself: a -> b -> c -> a is one component, d hangs off it
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a", "d"}, "d": set()}) == [["a", "b", "c"]]


def test_no_import_cycle_between_modules() -> None:
    # A package __init__ re-exporting from its own modules is not a cycle by itself: an
    # edge goes to the module named in the import (``from vvtlab.x import f`` -> the
    # package vvtlab.x, ``from vvtlab.x._y import f`` -> vvtlab.x._y), not to the parents
    # Python imports first.
    cycles = {"cycle: " + " <-> ".join(c) for c in _cycles(_graph())}
    known = {k for k in _KNOWN_VIOLATIONS_TO_FIX_AT_MERGE if k.startswith("cycle: ")}
    assert not (cycles - known), "\n".join(sorted(cycles - known))
    assert not (known - cycles), f"allow-list entries no longer needed: {sorted(known - cycles)}"


@pytest.mark.parametrize(("importer", "summary"), [
    ("vvtlab.identification._identify", "vvtlab.identification._summary"),
    ("vvtlab.identification._identify", "vvtlab.identification._labels"),
    ("vvtlab.design._occ", "vvtlab.design._summary"),
    ("vvtlab.simulation._simulate", "vvtlab.simulation._summary"),
])
def test_cycles_inside_a_package_are_checked(importer: str, summary: str) -> None:
    # the module graph has the edges between modules of one package (also a lazy import
    # inside a method), so the cycle test above covers circles inside a package; the
    # circles issue 22 named (result module <-> its summary/labels helper) are gone: the
    # helper names the result type only under TYPE_CHECKING
    graph = _graph()
    assert summary in graph[importer]
    assert importer not in graph[summary]
    assert not [c for c in _cycles(graph) if importer in c or summary in c]

"""Data flows one way between the packages (docs: the layers of shared/design.md): every textop subpackage
imports in a fresh interpreter, none imports one that imports it back, and each imports only the layers it
sits on (the runtime never the tracker, the deploy layer neither of them)."""

from __future__ import annotations

import ast
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import textop

ROOT = Path(textop.__file__).parent
# Lowest first; a package may import those before it in this list (and the top-level textop modules).
LAYERS = ("geometry", "robot", "motion", "retarget", "data", "text", "generator", "baselines", "control", "tracker",
          "runtime", "eval", "cli")  # fmt: skip


def _packages() -> list[str]:
    return sorted(p.name for p in ROOT.iterdir() if (p / "__init__.py").is_file() or
                  (p.is_dir() and any(p.glob("*.py"))))  # fmt: skip


def _unit(name: str) -> str:
    """The node of the graph a dotted ``textop.x.y`` name belongs to: a subpackage, or a top-level module."""
    head = name.split(".")[1]
    return head if (ROOT / head).is_dir() else f"textop.{head}"


def import_graph() -> dict[str, dict[str, str]]:
    """{importer: {imported: first file that does it}} over every import statement, module-level or inside a
    function (a deferred import is still a dependency)."""
    graph: dict[str, dict[str, str]] = defaultdict(dict)
    for path in ROOT.rglob("*.py"):
        rel = path.relative_to(ROOT)
        me = rel.parts[0] if len(rel.parts) > 1 else f"textop.{rel.stem}"
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
            else:
                continue
            for name in names:
                if name.startswith("textop.") and (other := _unit(name)) != me:
                    graph[me].setdefault(other, str(rel))
    return graph


def test_every_subpackage_imports_in_a_fresh_interpreter():
    code = "import importlib, sys; [importlib.import_module('textop.' + p) for p in sys.argv[1:]]"
    subprocess.run([sys.executable, "-c", code, *_packages()], check=True)


def test_no_package_imports_one_that_imports_it_back():
    graph = import_graph()
    cycles = sorted(f"{a} ({graph[a][b]}) <-> {b} ({graph[b][a]})" for a in graph for b in graph[a]
                    if a in graph.get(b, {}) and a < b)  # fmt: skip
    assert not cycles, cycles


def test_each_package_imports_only_the_layers_below_it():
    assert set(LAYERS) == set(_packages()), "a new package: give it its place in LAYERS"
    graph = import_graph()
    upward = sorted(f"{a} imports {b} ({f})" for a, deps in graph.items() if a in LAYERS for b, f in deps.items()
                    if b in LAYERS and LAYERS.index(b) > LAYERS.index(a))  # fmt: skip
    assert not upward, upward


def _module_scope_imports() -> dict[str, set[str]]:
    """{module: textop modules it imports at module scope} (deferred imports inside functions break no load)."""
    files = {}
    for path in ROOT.rglob("*.py"):
        parts = ("textop",) + path.relative_to(ROOT).with_suffix("").parts
        files[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    graph = {}
    for name, path in files.items():
        deps = set()
        for node in ast.parse(path.read_text(), str(path)).body:
            if isinstance(node, ast.Import):
                deps |= {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                deps |= {node.module} | {f"{node.module}.{a.name}" for a in node.names}
        graph[name] = {d for d in deps if d in files and d != name}
    return graph


def test_no_module_imports_itself_back_at_module_scope():
    graph, done, path, cycles = _module_scope_imports(), set(), [], []

    def visit(m):
        path.append(m)
        for d in graph[m]:
            if d in path:
                cycles.append(" -> ".join(path[path.index(d) :] + [d]))
            elif d not in done:
                visit(d)
        path.pop()
        done.add(m)

    for m in graph:
        if m not in done:
            visit(m)
    assert not cycles, cycles

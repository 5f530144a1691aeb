"""docs/architecture.md kept true: every module's imports (read with ast, function-level and
type-checking ones too) go to its own layer or a lower one, no modules import each other in a
circle, and every module stands in a layer."""

from __future__ import annotations

import ast
import re
from functools import cache
from pathlib import Path

import pytest

from conftest import ROOT

SRC = ROOT / "src"
DOC = ROOT / "docs" / "architecture.md"


@cache
def layers() -> dict[str, tuple[int, str]]:
    """``{name: (layer number, layer name)}`` from the table of docs/architecture.md."""
    out: dict[str, tuple[int, str]] = {}
    for line in DOC.read_text(encoding="utf-8").splitlines():
        row = re.match(r"\|\s*(\d+)\s+([^|]+?)\s*\|([^|]*)\|", line)
        if row is None:
            continue
        for name in re.findall(r"`([\w.]+)`", row.group(3)):
            assert name not in out, f"{name!r} stands in two layers of {DOC.name}"
            out[name] = (int(row.group(1)), row.group(2))
    assert out, f"no layer table in {DOC.name}"
    return out


@cache
def modules() -> dict[str, Path]:
    """Every module of the package: ``{"voltarm.sim.loop": path}``."""
    out = {}
    for path in sorted((SRC / "voltarm").rglob("*.py")):
        parts = path.relative_to(SRC).with_suffix("").parts
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


def imports_in(source: str, package: str, known: set[str]) -> list[tuple[str, int]]:
    """The voltarm modules a source imports, with the line, wherever the import stands (in a
    function, under ``if TYPE_CHECKING``): ``from pkg import sub`` is an import of the module
    ``pkg.sub`` (one of ``known``), ``from pkg import thing`` of ``pkg``; ``package`` anchors the
    relative imports."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found += [(alias.name, node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                base = f"{anchor}.{base}" if base else anchor
            subs = [f"{base}.{a.name}" for a in node.names if f"{base}.{a.name}" in known]
            found += [(sub, node.lineno) for sub in subs]
            if len(subs) < len(node.names):
                found.append((base, node.lineno))
    return [(m, line) for m, line in found if m == "voltarm" or m.startswith("voltarm.")]


def imports_of(name: str) -> list[tuple[str, int]]:
    """The voltarm modules that the module ``name`` imports."""
    path = modules()[name]
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    return imports_in(path.read_text(encoding="utf-8"), package, set(modules()))


def layer_of(name: str) -> tuple[int, str] | None:
    """The layer of a module: its own row, else its nearest package's."""
    table, short = layers(), name.removeprefix("voltarm.") if name != "voltarm" else name
    while short:
        if short in table:
            return table[short]
        short = short.rpartition(".")[0]
    return None


def test_every_module_stands_in_a_layer() -> None:
    missing = [name for name in modules() if layer_of(name) is None]
    assert not missing, f"modules no layer of {DOC.name} names: {missing}"
    stale = [n for n in layers() if f"voltarm.{n}" not in modules() and n != "voltarm"]
    assert not stale, f"{DOC.name} names modules that do not exist: {stale}"


def test_no_import_runs_against_the_layers() -> None:
    against = []
    for name, path in modules().items():
        own = layer_of(name)
        assert own is not None
        for target, line in imports_of(name):
            theirs = layer_of(target)
            assert theirs is not None, f"{path}:{line} imports {target}, which is no module"
            if theirs[0] > own[0]:
                where = f"{path.relative_to(ROOT)}:{line}"
                against.append(f"{where}: {name} ({own[1]}) imports {target} ({theirs[1]})")
    assert not against, "imports against the layers:\n" + "\n".join(against)


def circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = [stack.pop()]
            while component[-1] != v:
                component.append(stack.pop())
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_no_modules_import_each_other_in_a_circle() -> None:
    graph = {name: {m for m, _ in imports_of(name) if m != name} for name in modules()}
    found = circles(graph)
    assert not found, "modules that import each other in a circle: " + "; ".join(
        " -> ".join(c) for c in found
    )


@pytest.mark.parametrize(
    "graph, expected",
    [
        ({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}, [["a", "b", "c"]]),
        ({"a": {"b"}, "b": set(), "c": {"b"}}, []),
    ],
)
def test_the_circle_finder_finds_circles(graph: dict[str, set[str]], expected: list) -> None:
    assert circles(graph) == expected


def test_the_import_reader_sees_every_kind_of_import() -> None:
    source = """
from typing import TYPE_CHECKING
import numpy
import voltarm.errors
from voltarm import status
from voltarm.sim import SimResult
from . import timing
from ..kernels import loop
if TYPE_CHECKING:
    from voltarm.plants import Plant
def late():
    from voltarm.analysis.metrics import summary
"""
    known = {"voltarm.status", "voltarm.sim.timing", "voltarm.kernels.loop", "voltarm.sim"}
    found = imports_in(source, "voltarm.sim", known)
    assert found == [
        ("voltarm.errors", 4), ("voltarm.status", 5), ("voltarm.sim", 6),
        ("voltarm.sim.timing", 7), ("voltarm.kernels.loop", 8), ("voltarm.plants", 10),
        ("voltarm.analysis.metrics", 12),
    ]  # fmt: skip
    assert layer_of("voltarm.analysis.loop_model") != layer_of("voltarm.analysis.metrics")
    assert layer_of("voltarm.sim.loop") == layer_of("voltarm.sim")

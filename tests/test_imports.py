"""No import cycles in ``step_framework`` or ``step_plugins``, and one layer per package.

Every ``.py`` file of both packages is parsed with :mod:`ast` (nothing is imported). An edge
A -> B is recorded for every ``import`` or ``from ... import`` statement in A's file that names
B, wherever the statement stands: at module level, inside a function or a method (lazy imports),
and under ``if TYPE_CHECKING:``. A lazy import still means A knows B, and a back-import only for
the type checker is still the two modules leaning on each other, so all of them count. Relative
imports are resolved against the importing module's package; ``from X import name`` counts as an
import of ``X.name`` when that is a module, else of ``X``. Packages map to their folders as
pyproject's ``[tool.setuptools.package-dir]`` says (``step_plugins`` lives in ``plugins/``).

A cycle (a strongly connected component of more than one module, or a module importing itself)
fails the test, naming the modules in order and the file:line of each import on the way round.
The fix is to move the shared piece down a floor, into a module both sides import; not to hide
the import in a function (that still counts).

Packages are checked too: each plugin package (``step_plugins.<name>``) and the core sit in one
layer of :data:`LAYERS`, and a package imports only packages of lower layers (the same edges,
lazy ones included). So the packages form no cycle, and a package added without a layer fails
until CONTRIBUTING.md's layer map and :data:`LAYERS` say where it goes.
"""

from __future__ import annotations

import ast
import tomllib
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: The layers, bottom to top: a package may import the packages of the layers below its own,
#: never its own layer's other packages, never a higher layer. CONTRIBUTING.md shows the same map.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("step_framework", "step_plugins"),
    ("step_plugins.sapien_env", "step_plugins.perception", "step_plugins.navigation", "step_plugins.planning",
     "step_plugins.recorder"),
    ("step_plugins.step_model",),
    ("step_plugins.vlm",),
    ("step_plugins.data",),
    ("step_plugins.learning", "step_plugins.lite"),
)


@dataclass(frozen=True)
class Module:
    name: str
    path: Path
    is_package: bool


#: module -> {imported module: line of the first import of it in the module's file}
Graph = dict[str, dict[str, int]]


def package_dirs(root: Path = ROOT) -> dict[str, Path]:
    """Top-level package -> its folder, from pyproject's ``[tool.setuptools.package-dir]``."""
    config = tomllib.loads((root / "pyproject.toml").read_text())
    return {package: root / folder for package, folder in config["tool"]["setuptools"]["package-dir"].items()}


def find_modules(packages: dict[str, Path]) -> dict[str, Module]:
    """Every module of the packages, by dotted name."""
    modules = {}
    for package, folder in packages.items():
        for path in sorted(folder.rglob("*.py")):
            parts = [package, *path.relative_to(folder).with_suffix("").parts]
            is_package = parts[-1] == "__init__"
            if is_package:
                parts.pop()
            modules[".".join(parts)] = Module(".".join(parts), path, is_package)
    return modules


def _known(name: str, modules: dict[str, Module]) -> str | None:
    """The longest known module that ``name`` is or lies inside (``pkg.mod.attr`` -> ``pkg.mod``)."""
    while name:
        if name in modules:
            return name
        name = name.rpartition(".")[0]
    return None


def _absolute(module: Module, node: ast.ImportFrom) -> str:
    """The absolute module a ``from`` import names (relative levels resolved)."""
    if not node.level:
        return node.module or ""
    base = module.name if module.is_package else module.name.rpartition(".")[0]
    for _ in range(node.level - 1):
        base = base.rpartition(".")[0]
    return f"{base}.{node.module}" if node.module else base


def imports_of(module: Module, modules: dict[str, Module]) -> dict[str, int]:
    """The known modules ``module`` imports anywhere in its file, with the line of each first import."""
    found: dict[str, int] = {}

    def add(target: str | None, line: int) -> None:
        if target is not None and target != module.name and target not in found:
            found[target] = line

    tree = ast.parse(module.path.read_text(encoding="utf-8"), filename=str(module.path))
    for node in sorted(ast.walk(tree), key=lambda n: getattr(n, "lineno", 0)):
        if isinstance(node, ast.Import):
            for alias in node.names:
                add(_known(alias.name, modules), node.lineno)
        elif isinstance(node, ast.ImportFrom):
            source = _absolute(module, node)
            for alias in node.names:
                submodule = f"{source}.{alias.name}"
                add(submodule if submodule in modules else _known(source, modules), node.lineno)
    return found


def import_graph(packages: dict[str, Path]) -> tuple[Graph, dict[str, Module]]:
    modules = find_modules(packages)
    return {name: imports_of(module, modules) for name, module in modules.items()}, modules


def strongly_connected(graph: Graph) -> list[list[str]]:
    """Tarjan's strongly connected components of ``graph`` (iterative, each sorted)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[list[str]] = []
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
                if child not in graph:
                    continue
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
                parent = work[-1][0]
                low[parent] = min(low[parent], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                components.append(sorted(component))
    return components


def find_cycles(graph: Graph) -> list[list[str]]:
    """One concrete cycle per tangle of ``graph``: [a, b, ..., a], shortest from the tangle's first
    module (sorted by name)."""
    cycles = []
    for component in strongly_connected(graph):
        start = component[0]
        if len(component) == 1 and start not in graph.get(start, {}):
            continue
        members = set(component)
        came_from: dict[str, str] = {}
        queue = deque([start])
        while queue:  # breadth first, inside the tangle, until an edge leads back to start
            node = queue.popleft()
            if start in graph.get(node, {}):
                path = [node]
                while path[-1] != start:
                    path.append(came_from[path[-1]])
                cycles.append([*reversed(path), start])
                break
            for child in sorted(graph.get(node, {})):
                if child in members and child not in came_from and child != start:
                    came_from[child] = node
                    queue.append(child)
    return sorted(cycles)


def describe(cycle: list[str], graph: Graph, modules: dict[str, Module] | None = None, root: Path = ROOT) -> str:
    """``a -> b (a.py:3) -> a (b.py:9)``: each step with the import that makes it."""
    text = cycle[0]
    for here, there in zip(cycle, cycle[1:]):
        where = f"line {graph[here][there]}"
        if modules is not None:
            path = modules[here].path
            where = f"{path.relative_to(root) if path.is_relative_to(root) else path}:{graph[here][there]}"
        text += f" -> {there} ({where})"
    return text


# --------------------------------------------------------------------------- the packages


@pytest.fixture(scope="module")
def graph_and_modules() -> tuple[Graph, dict[str, Module]]:
    return import_graph(package_dirs())


def test_the_packages_have_no_import_cycles(graph_and_modules):
    graph, modules = graph_and_modules
    cycles = [describe(cycle, graph, modules) for cycle in find_cycles(graph)]
    tangles = [", ".join(c) for c in strongly_connected(graph) if len(c) > 1]
    assert not cycles, (
        "import cycles (move the shared piece into a module both sides import):\n  " + "\n  ".join(cycles)
        + "\nmodules caught in them:\n  " + "\n  ".join(tangles)
    )


def test_the_walk_sees_both_packages_and_their_imports(graph_and_modules):
    graph, modules = graph_and_modules
    assert modules["step_plugins.sapien_env.splits"].path == ROOT / "plugins" / "sapien_env" / "splits.py"
    assert "step_framework.runner" in modules and "step_plugins" in modules
    assert "step_plugins.sapien_env.params" in graph["step_plugins.sapien_env.splits"]  # relative, module level
    assert "step_framework.types" in graph["step_plugins.sapien_env.splits"]  # absolute
    assert "step_plugins.vlm.qwen_vl" in graph["step_plugins.vlm.backends"]  # inside a function


def package_of(module: str) -> str:
    """The package a module belongs to for the layer rule: ``step_plugins.<name>`` or the top package."""
    parts = module.split(".")
    return ".".join(parts[:2]) if parts[0] == "step_plugins" and len(parts) > 1 else parts[0]


#: package -> {imported package: (importing module, line) of the first such import}
PackageGraph = dict[str, dict[str, tuple[str, int]]]


def package_graph(graph: Graph) -> PackageGraph:
    """The module graph collapsed to packages (an edge per package pair, with one import that makes it)."""
    packages: PackageGraph = {package_of(module): {} for module in graph}
    for module, targets in sorted(graph.items()):
        for target, line in sorted(targets.items(), key=lambda item: item[1]):
            here, there = package_of(module), package_of(target)
            if here != there:
                packages[here].setdefault(there, (module, line))
    return packages


def layer_violations(packages: PackageGraph, layers: tuple[tuple[str, ...], ...] = LAYERS) -> list[str]:
    """Every import of a package by one in the same or a lower layer, as ``a -> b (module:line)``."""
    level = {package: i for i, layer in enumerate(layers) for package in layer}
    found = []
    for here, targets in sorted(packages.items()):
        for there, (module, line) in sorted(targets.items()):
            if there in level and here in level and level[there] >= level[here]:
                kind = "same layer" if level[there] == level[here] else "higher layer"
                found.append(f"{here} -> {there} ({kind}; {module} line {line})")
    return found


def test_every_package_has_a_layer(graph_and_modules):
    graph, _ = graph_and_modules
    placed = {package for layer in LAYERS for package in layer}
    missing = sorted(set(package_graph(graph)) - placed)
    assert not missing, f"packages without a layer: {missing}; add each to LAYERS and to CONTRIBUTING.md's map"


def test_no_package_imports_its_own_layer_or_a_higher_one(graph_and_modules):
    graph, _ = graph_and_modules
    violations = layer_violations(package_graph(graph))
    assert not violations, (
        "imports that break the layers (move the shared piece into a lower package):\n  " + "\n  ".join(violations)
    )


def test_the_packages_form_no_cycle(graph_and_modules):
    graph, _ = graph_and_modules
    packages = {here: dict.fromkeys(targets, 1) for here, targets in package_graph(graph).items()}
    tangles = [component for component in strongly_connected(packages) if len(component) > 1]
    assert not tangles, f"packages that import one another: {tangles}"


def test_the_layer_rule_catches_a_lazy_upward_import_and_a_sibling_import():
    graph: Graph = {
        "step_plugins.low.a": {"step_framework.types": 1},
        "step_plugins.low.b": {"step_plugins.high.x": 7},  # a lazy import counts like any other
        "step_plugins.high.x": {"step_plugins.low.a": 2, "step_plugins.side.y": 3},
        "step_plugins.side.y": {},
        "step_framework.types": {},
    }
    layers = (("step_framework",), ("step_plugins.low",), ("step_plugins.high", "step_plugins.side"))
    assert package_graph(graph)["step_plugins.high"] == {
        "step_plugins.low": ("step_plugins.high.x", 2), "step_plugins.side": ("step_plugins.high.x", 3)}
    assert layer_violations(package_graph(graph), layers) == [
        "step_plugins.high -> step_plugins.side (same layer; step_plugins.high.x line 3)",
        "step_plugins.low -> step_plugins.high (higher layer; step_plugins.low.b line 7)",
    ]
    del graph["step_plugins.low.b"]["step_plugins.high.x"], graph["step_plugins.high.x"]["step_plugins.side.y"]
    assert layer_violations(package_graph(graph), layers) == []


# --------------------------------------------------------------------------- the finder itself


def test_the_cycle_finder_names_a_cycle_and_ignores_a_diamond():
    graph: Graph = {
        "p.a": {"p.b": 1},
        "p.b": {"p.c": 2, "p.d": 3},
        "p.c": {"p.a": 4},  # closes a -> b -> c -> a
        "p.d": {"p.e": 5},
        "p.e": {},
        "q.x": {"q.y": 1, "q.z": 1},  # a diamond is not a cycle
        "q.y": {"q.w": 1},
        "q.z": {"q.w": 1},
        "q.w": {},
    }
    assert find_cycles(graph) == [["p.a", "p.b", "p.c", "p.a"]]
    assert describe(["p.a", "p.b", "p.c", "p.a"], graph) == "p.a -> p.b (line 1) -> p.c (line 2) -> p.a (line 4)"
    assert find_cycles({"s": {"s": 1}}) == [["s", "s"]]
    assert find_cycles({k: {} for k in graph}) == []


def test_the_cycle_finder_gives_one_cycle_per_tangle():
    graph: Graph = {"a": {"b": 1}, "b": {"a": 1, "c": 1}, "c": {"b": 1}, "x": {"y": 1}, "y": {"x": 1}}
    assert find_cycles(graph) == [["a", "b", "a"], ["x", "y", "x"]]


def test_every_kind_of_import_is_an_edge_and_a_cycle_fails(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("from . import low\n")
    (pkg / "sub" / "low.py").write_text("import os\n\ndef later():\n    from ..top import thing\n")
    (pkg / "top.py").write_text(
        "from typing import TYPE_CHECKING\nimport pkg.sub.low as low\nfrom .sub import low as again\n"
        "if TYPE_CHECKING:\n    from pkg import other\nthing = 1\n"
    )
    (pkg / "other.py").write_text("from pkg.top import thing\n")
    graph, modules = import_graph({"pkg": pkg})
    assert graph["pkg.sub"] == {"pkg.sub.low": 1}
    assert graph["pkg.sub.low"] == {"pkg.top": 4}  # a function-level, two-dots relative import
    assert graph["pkg.top"] == {"pkg.sub.low": 2, "pkg.other": 5}  # `from .sub import low` is the module
    assert graph["pkg.other"] == {"pkg.top": 1}
    assert sorted(strongly_connected(graph)) == [["pkg"], ["pkg.other", "pkg.sub.low", "pkg.top"], ["pkg.sub"]]
    cycles = [describe(c, graph, modules, tmp_path) for c in find_cycles(graph)]
    assert cycles == ["pkg.other -> pkg.top (pkg/other.py:1) -> pkg.other (pkg/top.py:5)"]
    del graph["pkg.top"]["pkg.other"]
    assert [describe(c, graph, modules, tmp_path) for c in find_cycles(graph)] == [
        "pkg.sub.low -> pkg.top (pkg/sub/low.py:4) -> pkg.sub.low (pkg/top.py:2)"
    ]

"""The package's one-way flow, read from its source: every import goes from a stage to an earlier one.

Oracle: the source itself, parsed with `ast`. Every import counts, at module level and inside functions and
classes, absolute and relative, ``import a.b`` and ``from a import b``; only imports under
``if TYPE_CHECKING:`` are skipped (they never run). The stages, in order::

    models(1) -> trajectory(2) -> kinematics(3) -> dynamics(4) -> control(5) -> simulation(6)
    -> analysis(7) -> export(8) -> plotting(9) -> report(10) -> cli(11)

Rank 0 (foundations) holds the private modules ``smarthand._*`` and the general-purpose subpackage
``smarthand.learning``: they import no stage. The package root and ``smarthand.__main__`` may import anything.
A module may import its own stage or an earlier one, but no two modules may import each other, directly or
through others (a strongly connected component of the import graph, function-level edges included).
"""

from __future__ import annotations

import ast
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

import smarthand

SRC = Path(smarthand.__file__).resolve().parent

#: The stages in the order the data flows through them (rank = position + 1).
STAGES = (
    "models", "trajectory", "kinematics", "dynamics", "control", "simulation", "analysis", "export", "plotting",
    "report", "cli",
)  # fmt: skip
#: Subpackages of rank 0 besides the private ``_*`` modules: general-purpose code that knows no stage.
FOUNDATION_PACKAGES = ("learning",)
#: Stages that may draw: the only ones allowed to import Matplotlib.
DRAWING_STAGES = ("plotting", "report", "cli")


@dataclass(frozen=True)
class Edge:
    """``source`` imports ``target`` on line ``line`` of the source's file (``target`` may be external)."""

    source: str
    target: str
    line: int

    def __str__(self) -> str:
        return f"{self.source} -> {self.target} (line {self.line})"


def package_modules(root: Path) -> dict[str, Path]:
    """Every module of the package in directory `root`, by dotted name (a package by its own name)."""
    modules = {}
    for path in sorted(root.rglob("*.py")):
        parts = (root.name, *path.relative_to(root).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        modules[".".join(parts)] = path
    return modules


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _imports(tree: ast.AST):
    """Every ``Import``/``ImportFrom`` node, at any depth, except those under ``if TYPE_CHECKING:``."""
    stack = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            stack.extend(node.orelse)  # the `else:` branch runs
            continue
        stack.extend(ast.iter_child_nodes(node))


def _resolve(name: str, modules: dict[str, Path]) -> str:
    """The module an imported dotted name stands for: itself, or its longest prefix that is a module."""
    while name not in modules and "." in name:
        name = name.rsplit(".", 1)[0]
    return name


def import_edges(root: Path) -> list[Edge]:
    """Every import of every module of the package in `root`, internal targets resolved to modules."""
    modules = package_modules(root)
    package = root.name
    edges = []
    for source, path in modules.items():
        is_package = path.name == "__init__.py"
        for node in _imports(ast.parse(path.read_text(encoding="utf-8"), str(path))):
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            else:
                if node.level:  # relative: from the module's package, up `level - 1` packages
                    base = source.split(".")
                    base = base[: len(base) - node.level + (1 if is_package else 0)]
                    head = ".".join(base + ([node.module] if node.module else []))
                else:
                    head = node.module or ""
                # `from a import b`: the module a.b when it is one, else the module a
                targets = [
                    f"{head}.{alias.name}" if f"{head}.{alias.name}" in modules else head for alias in node.names
                ]
            for target in targets:
                internal = target == package or target.startswith(package + ".")
                edges.append(Edge(source, _resolve(target, modules) if internal else target, node.lineno))
    return sorted(set(edges), key=lambda e: (e.source, e.line, e.target))


def stage_of(module: str) -> str | None:
    """The stage (subpackage) a module belongs to, ``"foundation"``, ``"root"``, or None if it has none."""
    parts = module.split(".")
    if len(parts) == 1 or parts[1] == "__main__":
        return "root"
    if parts[1].startswith("_") or parts[1] in FOUNDATION_PACKAGES:
        return "foundation"
    return parts[1] if parts[1] in STAGES else None


def _rank(stage: str) -> int:
    return 0 if stage == "foundation" else STAGES.index(stage) + 1


def _strongly_connected(nodes: list[str], succ: dict[str, set[str]]) -> list[list[str]]:
    """Tarjan's strongly connected components (iterative), each sorted, in sorted order."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    components = []
    for start in nodes:
        if start in index:
            continue
        work = [(start, iter(sorted(succ.get(start, ()))))]
        index[start] = low[start] = len(index)
        stack.append(start)
        on_stack.add(start)
        while work:
            v, children = work[-1]
            for w in children:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(succ.get(w, ())))))
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    component = []
                    while True:
                        w = stack.pop()
                        on_stack.discard(w)
                        component.append(w)
                        if w == v:
                            break
                    components.append(sorted(component))
    return sorted(components)


def _a_cycle(component: list[str], lines: dict[tuple[str, str], int]) -> str:
    """The shortest cycle through the first module of a component, written edge by edge with lines."""
    members = set(component)
    start = component[0]
    parent: dict[str, str] = {}
    frontier = [start]
    while frontier:  # breadth first inside the component, until an edge leads back to `start`
        following = []
        for v in frontier:
            for w in sorted(t for (s, t) in lines if s == v and t in members):
                if w == start:
                    path = [v]
                    while path[-1] != start:
                        path.append(parent[path[-1]])
                    path = [*reversed(path), start]
                    return start + "".join(f" -> {b} (line {lines[a, b]})" for a, b in zip(path, path[1:]))
                if w not in parent:
                    parent[w] = v
                    following.append(w)
        frontier = following
    raise AssertionError(f"no cycle through {start} in {component}")  # a component always has one


def check_layering(root: Path) -> list[str]:
    """Every breach of the one-way flow in the package directory `root` (e.g. ``src/smarthand``), one line each.

    ``unstaged module: M`` (a subpackage that is neither a stage nor a foundation),
    ``upward import: A -> B (line N)`` (a stage importing a later stage),
    ``foundation imports a stage: A -> B (line N)``, and
    ``import cycle of k modules [..]: A -> B (line N) -> ... -> A (line M)``. An empty list: the flow is one-way.
    """
    modules = package_modules(root)
    edges = [e for e in import_edges(root) if e.target in modules and e.target != e.source]
    problems = [f"unstaged module: {m}" for m in modules if stage_of(m) is None]
    own_edges = [e for e in edges if e.source == root.name]
    # importing the root runs it: it ranks with the latest stage it imports itself
    root_rank = max(
        (_rank(stage_of(e.target)) for e in own_edges if stage_of(e.target) not in (None, "root")), default=0
    )

    def rank(module: str) -> int | None:
        stage = stage_of(module)
        if stage == "root":
            return root_rank if module == root.name else len(STAGES) + 1  # nothing may import __main__
        return None if stage is None else _rank(stage)

    for e in edges:
        src, dst = rank(e.source), rank(e.target)
        if stage_of(e.source) == "root" or src is None or dst is None:
            continue
        if src == 0 and dst > 0:
            problems.append(f"foundation imports a stage: {e}")
        elif dst > src:
            problems.append(f"upward import: {e}")
    lines: dict[tuple[str, str], int] = {}
    for e in edges:
        lines.setdefault((e.source, e.target), e.line)  # the first import of a pair
    succ: dict[str, set[str]] = {}
    for a, b in lines:
        succ.setdefault(a, set()).add(b)
    for component in _strongly_connected(sorted(modules), succ):
        if len(component) > 1:
            problems.append(f"import cycle of {len(component)} modules {component}: {_a_cycle(component, lines)}")
    return problems


# --- the real tree ---------------------------------------------------------------------------------------


def test_imports_flow_one_way():
    problems = check_layering(SRC)
    assert not problems, "the one-way flow is broken:\n  " + "\n  ".join(problems)


def test_numerics_never_import_matplotlib_in_the_source():
    # the package root runs whenever a stage is imported: it counts as numerics here
    drawing = [e for e in import_edges(SRC) if e.target.split(".")[0] == "matplotlib"]
    numeric = [str(e) for e in drawing if e.source != "smarthand.__main__" and stage_of(e.source) not in DRAWING_STAGES]
    assert not numeric


def _subpackages() -> list[str]:
    return [m for m, path in package_modules(SRC).items() if path.name == "__init__.py" and m != "smarthand"]


def test_the_source_has_subpackages():
    # the parametrizations below are read from the tree: make sure they are not empty
    assert {f"smarthand.{s}" for s in STAGES} <= set(_subpackages())


def test_numerics_do_not_import_matplotlib_when_run():
    numerics = [m for m in _subpackages() if stage_of(m) not in DRAWING_STAGES]
    assert "smarthand.simulation" in numerics and "smarthand.analysis" in numerics
    code = (
        f"import sys\nimport {', '.join(numerics)}\nprint(sorted(m for m in sys.modules if m.startswith('matplotlib')))"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]", proc.stdout


@pytest.mark.parametrize("name", _subpackages())
def test_subpackage_imports_first(name):
    # first in a fresh interpreter: an import cycle at module level shows up as an ImportError here
    proc = subprocess.run([sys.executable, "-c", f"import {name}"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


# --- the checker itself: breaches injected into a copy of the tree are found -------------------------------


@pytest.fixture
def tree(tmp_path) -> Path:
    """A copy of ``src/smarthand`` to break."""
    root = tmp_path / "smarthand"
    shutil.copytree(SRC, root, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    return root


def _append(path: Path, text: str) -> int:
    """Append `text` to a source file; the line number of its first line."""
    old = path.read_text(encoding="utf-8")
    old += "" if old.endswith("\n") else "\n"
    path.write_text(old + "\n\n" + text, encoding="utf-8")
    return old.count("\n") + 3


def _first_module(root: Path, stage: str) -> tuple[str, Path]:
    """The first module (not a package) of a stage in the tree at `root`."""
    return next(
        (m, p)
        for m, p in package_modules(root).items()
        if m.startswith(f"smarthand.{stage}.") and p.name != "__init__.py"
    )


def test_checker_finds_an_upward_function_level_import(tree):
    before = set(check_layering(tree))
    source, path = _first_module(tree, "control")
    target = _first_module(tree, "analysis")[0]
    package, leaf = target.rsplit(".", 1)
    line = _append(path, f"def f():\n    from {package} import {leaf}\n")
    new = set(check_layering(tree)) - before
    assert f"upward import: {source} -> {target} (line {line + 1})" in new, new


def test_checker_finds_a_cycle_within_one_stage(tree):
    before = set(check_layering(tree))
    (tree / "dynamics" / "cycle_a.py").write_text("from smarthand.dynamics import cycle_b\n\nX = 1\n")
    (tree / "dynamics" / "cycle_b.py").write_text("def f():\n    from smarthand.dynamics.cycle_a import X\n")
    new = set(check_layering(tree)) - before
    cycle = "smarthand.dynamics.cycle_a -> smarthand.dynamics.cycle_b (line 1) -> smarthand.dynamics.cycle_a (line 2)"
    members = "['smarthand.dynamics.cycle_a', 'smarthand.dynamics.cycle_b']"
    assert new == {f"import cycle of 2 modules {members}: {cycle}"}, new


def test_checker_finds_a_foundation_importing_a_stage_and_an_unstaged_subpackage(tree):
    before = set(check_layering(tree))
    (tree / "_helpers.py").write_text("import smarthand.models.finger\n")
    (tree / "exporters").mkdir()
    (tree / "exporters" / "__init__.py").write_text("")
    new = set(check_layering(tree)) - before
    assert new == {
        "foundation imports a stage: smarthand._helpers -> smarthand.models.finger (line 1)",
        "unstaged module: smarthand.exporters",
    }, new


def test_checker_reads_relative_imports_and_skips_type_checking(tmp_path):
    root = tmp_path / "smarthand"
    for package in ("", "models", "control", "cli"):
        (root / package).mkdir(exist_ok=True)
        (root / package / "__init__.py").write_text("")
    (root / "cli" / "main.py").write_text("")
    (root / "control" / "gains.py").write_text("")
    (root / "models" / "finger.py").write_text(
        "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n"
        "    from smarthand.cli import main\n"  # never runs: skipped
        "else:\n"
        "    from ..control import gains\n"  # runs: an upward relative import of a module
        "class Finger:\n"
        "    def plot(self):\n"
        "        from .. import cli\n"  # `from package import subpackage`: the subpackage
        "        import smarthand.cli.main.nothing\n"  # a name below a module: the module
    )
    assert import_edges(root) == [
        Edge("smarthand.models.finger", "typing", 1),
        Edge("smarthand.models.finger", "smarthand.control.gains", 5),
        Edge("smarthand.models.finger", "smarthand.cli", 8),
        Edge("smarthand.models.finger", "smarthand.cli.main", 9),
    ]
    assert check_layering(root) == [
        "upward import: smarthand.models.finger -> smarthand.control.gains (line 5)",
        "upward import: smarthand.models.finger -> smarthand.cli (line 8)",
        "upward import: smarthand.models.finger -> smarthand.cli.main (line 9)",
    ]

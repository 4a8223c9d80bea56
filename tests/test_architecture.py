"""The import graph of the lcpersona package: no import circle, and the interpreter's rooms
(docs/interpretation.md, Rooms) import one another in one direction only.

The graph is read from the source with :mod:`ast`, not by importing: every ``import`` and
``from ... import`` statement counts, at the top of a module or inside a function (a lazy import
is still a dependency, and a circle through one works only as long as nobody moves the import
up). Relative imports are resolved against the importing module's package. ``from p import x``
depends on ``p`` and, when ``x`` is a module of the package, on ``p.x``. Parent packages that an
import runs implicitly (``lcpersona/__init__.py`` for every ``lcpersona.*``) are not edges.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

import lcpersona

ROOT = Path(lcpersona.__file__).resolve().parent

#: The rooms of lcpersona.interpret and what each may import of the others (the dependency direction).
ROOMS: dict[str, set[str]] = {
    "rules": set(),
    "retrieval": set(),
    "model": {"rules", "retrieval"},
    "llm": {"rules", "retrieval", "model"},
    "feedback": {"rules", "retrieval", "model"},
    "accuracy": {"retrieval", "model"},
}


def modules(root: Path = ROOT) -> dict[str, Path]:
    """Dotted name -> file of every module of the package under ``root``."""
    out = {}
    for path in sorted(root.rglob("*.py")):
        parts = list(path.relative_to(root.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def _imported(name: str, path: Path, tree: ast.AST) -> Iterator[tuple[str, list[str]]]:
    """(base module, imported names) of each import statement anywhere in ``tree``."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, []
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                up = parts[: len(parts) - (node.level - 1)]
                base = ".".join([*up, base] if base else up)
            yield base, [a.name for a in node.names]


def import_graph(root: Path = ROOT) -> dict[str, set[str]]:
    """Module -> the package's modules it imports."""
    mods = modules(root)
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for name, path in mods.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for base, names in _imported(name, path, tree):
            for target in [base, *(f"{base}.{n}" for n in names)]:
                if target in mods and target != name:
                    graph[name].add(target)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """One circle (``[a, b, ..., a]``) in each strongly connected component of more than one module."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[set[str]] = []
    for start in sorted(graph):
        if start in index:
            continue
        # Tarjan's algorithm without recursion: (node, its successors still to visit)
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = len(index)
        stack.append(start)
        on_stack.add(start)
        while work:
            node, succ = work[-1]
            nxt = next(succ, None)
            if nxt is not None:
                if nxt not in index:
                    index[nxt] = low[nxt] = len(index)
                    stack.append(nxt)
                    on_stack.add(nxt)
                    work.append((nxt, iter(sorted(graph[nxt]))))
                elif nxt in on_stack:
                    low[node] = min(low[node], index[nxt])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                comp = set()
                while True:
                    m = stack.pop()
                    on_stack.discard(m)
                    comp.add(m)
                    if m == node:
                        break
                if len(comp) > 1:
                    components.append(comp)
    return [_circle_in(graph, comp) for comp in components]


def _circle_in(graph: dict[str, set[str]], comp: set[str]) -> list[str]:
    """A shortest circle through the component's first module (breadth-first, inside the component)."""
    first = min(comp)
    parent: dict[str, str] = {}
    frontier = [first]
    while frontier:
        nxt = []
        for node in frontier:
            for succ in sorted(graph[node] & comp):
                if succ == first:
                    path = [node]
                    while path[-1] != first:
                        path.append(parent[path[-1]])
                    return [first, *reversed(path[:-1]), first] if len(path) > 1 else [first, node, first]
                if succ not in parent:
                    parent[succ] = node
                    nxt.append(succ)
        frontier = nxt
    raise AssertionError(f"no circle in the component {sorted(comp)}")  # pragma: no cover


def _component(graph: dict[str, set[str]], start: str) -> set[str]:
    """The modules on a circle with ``start``: reachable from it and reaching it."""

    def reach(edges: dict[str, set[str]]) -> set[str]:
        seen, todo = {start}, [start]
        while todo:
            for nxt in edges[todo.pop()] - seen:
                seen.add(nxt)
                todo.append(nxt)
        return seen

    back: dict[str, set[str]] = {m: set() for m in graph}
    for m, targets in graph.items():
        for t in targets:
            back[t].add(m)
    return reach(graph) & reach(back)


def _room(module: str) -> str | None:
    parts = module.split(".")
    return parts[2] if len(parts) > 2 and parts[:2] == ["lcpersona", "interpret"] else None


def test_the_cycle_finder_finds_a_circle_through_a_lazy_import(tmp_path: Path) -> None:
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from pkg.sub import b\n")
    (pkg / "sub" / "b.py").write_text("from . import c\n")
    (pkg / "sub" / "c.py").write_text("def f():\n    from ..a import f\n")
    (pkg / "d.py").write_text("import pkg.a\n")
    graph = import_graph(pkg)
    assert graph["pkg.sub.c"] == {"pkg.a"}
    assert graph["pkg.sub.b"] == {"pkg.sub", "pkg.sub.c"}
    assert cycles(graph) == [["pkg.a", "pkg.sub.b", "pkg.sub.c", "pkg.a"]]


def test_no_import_circle_in_the_package() -> None:
    graph = import_graph()
    found = cycles(graph)
    lines = [f"{' -> '.join(c)}  (in a circle of {sorted(_component(graph, c[0]))})" for c in found]
    assert not found, "import circles (lazy imports included):\n" + "\n".join(lines)


def test_the_interpreter_rooms_import_in_one_direction() -> None:
    graph = import_graph()
    assert {r for m in graph if (r := _room(m))} == set(ROOMS), "a room was added or removed: update ROOMS and docs"
    wrong = sorted(
        f"{m} -> {t}"
        for m, targets in graph.items()
        for t in targets
        if (a := _room(m)) and (b := _room(t)) and a != b and b not in ROOMS[a]
    )
    assert not wrong, "imports against the rooms' direction (docs/interpretation.md, Rooms):\n" + "\n".join(wrong)


def _long_functions(path: Path, limit: int) -> list[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            first = min([node.lineno, *(d.lineno for d in node.decorator_list)])
            if (n := (node.end_lineno or node.lineno) - first + 1) > limit:
                out.append(f"{node.name}: {n} lines")
    return out


def test_the_cli_is_a_thin_layer_over_the_application() -> None:
    cli = ROOT / "cli.py"
    assert len(cli.read_text(encoding="utf-8").splitlines()) <= 500
    assert _long_functions(cli, 60) == []
    # the commands call the application layer; the orchestration (interpreters, tables, simulators,
    # runners) is not imported by the CLI itself
    graph = import_graph()
    direct = {t for t in graph["lcpersona.cli"] if not t.startswith(("lcpersona.app", "lcpersona.cli_support"))}
    assert direct <= {"lcpersona", "lcpersona.errors"}, sorted(direct)


def test_no_module_is_over_600_lines() -> None:
    long = {str(p.relative_to(ROOT)): n for p in ROOT.rglob("*.py") if (n := len(p.read_text().splitlines())) > 600}
    assert long == {}

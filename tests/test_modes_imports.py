"""No module cycles inside the `modes` package (issue 12, section 3): every import between
its modules, lazy ones inside functions included, read from the source with `ast`, forms a
graph without cycles (the package's __init__, which re-exports, left out). Before the
one-kernel refactor modes/solve.py and modes/permeable.py imported each other."""

from __future__ import annotations

import ast
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / "modes"


def _graph() -> dict[str, set[str]]:
    mods = {}
    for f in PKG.rglob("*.py"):
        parts = f.relative_to(PKG.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        mods[name] = f
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for m, f in mods.items():
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module:
                for a in node.names:
                    sub = f"{node.module}.{a.name}"
                    if sub in mods:
                        graph[m].add(sub)
                    elif node.module in mods:
                        graph[m].add(node.module)
            elif isinstance(node, ast.Import):
                graph[m].update(a.name for a in node.names if a.name in mods)
        graph[m].discard(m)
    graph.pop("modes")
    for deps in graph.values():
        deps.discard("modes")
    return graph


def test_no_import_cycle_between_modes_modules():
    graph = _graph()
    assert "modes.permeable" in graph and "modes.modes" not in graph
    assert "modes.permeable" in graph["modes.solve"]  # the arrow that must stay one way
    state: dict[str, int] = {}
    cycles = []

    def visit(m: str, path: list[str]) -> None:
        state[m] = 1
        for n in sorted(graph[m]):
            if state.get(n) == 1:
                cycles.append(path[path.index(n) :] + [n])
            elif n not in state:
                visit(n, path + [n])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])
    assert cycles == [], cycles

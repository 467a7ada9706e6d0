"""The import graph of the packages `modes`, `ibcheck` and `bicheck` (issue 12, "Arrows one
way"; issue 17: run-time imports too).

How the check works: every module file under modes/ and ibcheck/ is parsed with `ast` (nothing
is imported or executed). Every `import` / `from ... import` statement anywhere in the file
counts, including those inside functions (lazy imports), except under `if TYPE_CHECKING:`.
Relative imports are resolved against the module's package. `from pkg import name` is an edge
to the submodule pkg.name when that file exists, else to pkg itself (its __init__); `import
a.b.c` is an edge to a.b.c. Edges to modules outside the two packages are dropped. The test
then finds the strongly connected components of this directed graph (Tarjan); a component of
more than one module, or a module importing itself, is a cycle and fails the test with the
cycle's members. Package-level arrow: no module of `modes` may import a module of `ibcheck`
(or `bicheck`): `modes` reaches the solvers only through its registry, at run time.

Run-time edges (issue 17): a call `importlib.import_module("a.b")` with a literal name, and an
entry-point target "a.b:OBJ" (the solver registry's BUILTIN table and the entry points that
pyproject.toml declares, from the module that loads them, modes.solvers.registry) are edges
too, in `runtime_graph`; it must have no cycle either.
The two assertions that the tree does not meet yet are strict xfails (they turn into failures
the moment the tree meets them, so the marks get removed); any cycle beyond the known ones
fails now (test_no_new_cycle).
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = tuple(p for p in ("modes", "ibcheck", "bicheck") if (ROOT / p).is_dir())


def module_files() -> dict[str, Path]:
    """Dotted module name -> file, for every .py file of the two packages."""
    out = {}
    for pkg in PACKAGES:
        for f in sorted((ROOT / pkg).rglob("*.py")):
            parts = list(f.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = f
    return out


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _imports(tree: ast.AST) -> list[ast.Import | ast.ImportFrom]:
    """All import statements of a module (any depth), without `if TYPE_CHECKING:` bodies."""
    found: list[ast.Import | ast.ImportFrom] = []

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            found.append(node)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return found


def import_graph() -> dict[str, set[str]]:
    """Module -> the set of modules of the two packages it imports (see module docstring)."""
    files = module_files()
    graph: dict[str, set[str]] = {m: set() for m in files}
    for mod, f in files.items():
        is_pkg = f.name == "__init__.py"
        package = mod if is_pkg else mod.rpartition(".")[0]
        for node in _imports(ast.parse(f.read_text(), filename=str(f))):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            else:
                if node.level:
                    base = package.split(".")
                    base = base[: len(base) - (node.level - 1)]
                    src = ".".join(base + ([node.module] if node.module else []))
                else:
                    src = node.module or ""
                targets = [f"{src}.{a.name}" if f"{src}.{a.name}" in files else src
                           for a in node.names]  # fmt: skip
            for t in targets:
                while t and t not in files:  # import a.b.c of a non-module name: its package
                    t = t.rpartition(".")[0]
                if t and t.split(".")[0] in PACKAGES:
                    graph[mod].add(t)
    return graph


def _runtime_targets(tree: ast.AST) -> list[str]:
    """Module names a module imports at run time by name: importlib.import_module("x.y")
    literals and entry-point target strings "x.y:OBJ"."""
    out = []
    for node in ast.walk(tree):
        if (isinstance(node, ast.Call) and getattr(node.func, "attr", None) == "import_module"
                and node.args and isinstance(node.args[0], ast.Constant)
                and isinstance(node.args[0].value, str)):  # fmt: skip
            out.append(node.args[0].value)
        if isinstance(node, ast.Constant) and isinstance(node.value, str):
            head, colon, obj = node.value.partition(":")
            if colon and obj.isidentifier() and head.replace(".", "").replace("_", "").isalnum():
                out.append(head)
    return out


def entry_point_targets() -> list[str]:
    """The modules of the solver entry points pyproject.toml declares."""
    import tomllib

    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())
    eps = meta["project"].get("entry-points", {}).get("vesicle_modes.solvers", {})
    return [v.partition(":")[0] for v in eps.values()]


def runtime_graph() -> dict[str, set[str]]:
    """import_graph plus the run-time edges (module docstring)."""
    files = module_files()
    g = {m: set(ts) for m, ts in import_graph().items()}
    for mod, f in files.items():
        for t in _runtime_targets(ast.parse(f.read_text(), filename=str(f))):
            if t in files:
                g[mod].add(t)
    for t in entry_point_targets():
        if t in files:
            g["modes.solvers.registry"].add(t)
    return g


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with a cycle (Tarjan's algorithm, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    out: list[list[str]] = []
    counter = 0
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            v, it = work[-1]
            advanced = False
            for w in it:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                    advanced = True
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            if advanced:
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                if len(comp) > 1 or v in graph[v]:
                    out.append(sorted(comp))
    return out


def test_cycle_finder_finds_known_cycles() -> None:
    # the checker itself: a 3-cycle, a self-loop and an acyclic chain (so the real test can fail)
    g = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"d"}, "e": {"f"}, "f": set()}
    assert sorted(cycles(g)) == [["a", "b", "c"], ["d"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_parser_sees_lazy_relative_and_submodule_imports() -> None:
    src = "def f():\n    from . import geometry\n    import ibcheck.solve\n"
    tree = ast.parse(src)
    kinds = [type(n).__name__ for n in _imports(tree)]
    assert kinds == ["ImportFrom", "Import"]
    guarded = "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import ibcheck\n"
    assert [type(n).__name__ for n in _imports(ast.parse(guarded))] == ["ImportFrom"]


def test_graph_resolves_real_edges() -> None:
    g = import_graph()
    assert "modes.geometry" in g["ibcheck.extract"]  # from modes import geometry
    assert len(g) >= 20


# The dispatch-by-import-back cycles of issue 12 section 3, still in the tree when this test
# was written (each closed by a function-level import: modes/solve.py -> modes.permeable,
# ibcheck/solve.py -> ibcheck.permeable, ibcheck/result.py -> ibcheck.solve).
KNOWN_CYCLES: tuple[tuple[str, ...], ...] = ()  # both removed: one kernel, one Dynamics


def test_no_new_cycle() -> None:
    found = [tuple(c) for c in cycles(import_graph())]
    new = [c for c in found if c not in KNOWN_CYCLES]
    assert not new, "import cycles: " + "; ".join(" <-> ".join(c) for c in new)


def test_no_module_level_cycle() -> None:
    found = cycles(import_graph())
    assert not found, "import cycles: " + "; ".join(" <-> ".join(c) for c in found)


def test_modes_never_imports_ibcheck() -> None:
    # no module of modes imports a solver package, not even the CLI: the comparison
    # (modes/compare.py), the sweeps and the command line take solvers from the registry
    g = import_graph()
    bad = sorted(f"{m} -> {t}" for m, ts in g.items() if m.split(".")[0] == "modes"
                 for t in ts if t.split(".")[0] in ("ibcheck", "bicheck"))  # fmt: skip
    assert not bad, bad


def test_runtime_edges_are_seen_and_close_no_cycle() -> None:
    src = 'import importlib\nimportlib.import_module("ibcheck.solver")\nX = "bicheck.solver:S"\n'
    assert _runtime_targets(ast.parse(src)) == ["ibcheck.solver", "bicheck.solver"]
    g = runtime_graph()
    assert "ibcheck.solver" in g["modes.solvers.registry"]  # the registry loads the plugins
    assert set(entry_point_targets()) >= {"modes.solvers.linear", "ibcheck.solver"}
    found = cycles(g)
    assert not found, "run-time import cycles: " + "; ".join(" <-> ".join(c) for c in found)

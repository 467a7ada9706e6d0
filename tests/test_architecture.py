"""docs/architecture.md is the code's real layering (issue 17 item 6): its layer table lists
every module of the packages (a new module fails this test until it has a row), and every
static import of a module goes to its own layer or a lower one. The import graph is
tests/test_import_graph.py's (ast: lazy imports inside functions count, TYPE_CHECKING ones
do not)."""

from __future__ import annotations

import re
from pathlib import Path

from test_import_graph import import_graph, module_files

ROOT = Path(__file__).resolve().parents[1]


def layer_table() -> dict[str, int]:
    """Module name -> layer, from the rows `| N | what | `path`, ... |` of the table."""
    text = (ROOT / "docs" / "architecture.md").read_text()
    out: dict[str, int] = {}
    for line in text.splitlines():
        m = re.match(r"\|\s*(\d+)\s*\|[^|]*\|(.*)\|\s*$", line)
        if not m:
            continue
        for path in re.findall(r"`([\w/]+\.py)`", m.group(2)):
            parts = list(Path(path).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = int(m.group(1))
    return out


def test_the_table_parses():
    t = layer_table()
    assert t["modes.status"] == 0 and t["modes.cli"] == 7 and t["modes.solvers.registry"] == 4


def test_every_module_has_a_layer():
    missing = sorted(set(module_files()) - set(layer_table()))
    assert not missing, f"modules missing from docs/architecture.md's layer table: {missing}"
    stale = sorted(set(layer_table()) - set(module_files()))
    assert not stale, f"docs/architecture.md lists modules that do not exist: {stale}"


def test_imports_point_down_the_layers():
    layers = layer_table()
    up = sorted(f"{a} (layer {layers[a]}) -> {b} (layer {layers[b]})"
                for a, targets in import_graph().items() for b in targets
                if a in layers and b in layers and layers[b] > layers[a])  # fmt: skip
    assert not up, "imports that point up the layers of docs/architecture.md: " + "; ".join(up)

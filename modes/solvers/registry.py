"""The solver registry: every `Solver` installed, found through entry points.

A distribution declares its solvers in the entry-point group `vesicle_modes.solvers`
(pyproject.toml: `[project.entry-points."vesicle_modes.solvers"] NAME = "module:OBJECT"`),
OBJECT being a `modes.solvers.Solver`. This project declares its own ("linear", "ib", "bi")
the same way; `BUILTIN` names them too, so that a source checkout that was never installed (no
entry-point metadata) still finds them. Solvers are imported on first use only.
"""

from __future__ import annotations

import importlib
import importlib.util
from importlib.metadata import entry_points
from typing import Any

from modes.scene import Scene
from modes.solvers.protocol import Solver

GROUP = "vesicle_modes.solvers"
#: this repository's solvers (also declared as entry points in pyproject.toml)
BUILTIN: dict[str, str] = {
    "linear": "modes.solvers.linear:SOLVER",
    "ib": "ibcheck.solver:SOLVER",
    "bi": "bicheck.solver:SOLVER",
}
#: older names accepted on the command line and in sweep files
ALIASES: dict[str, str] = {"modes": "linear", "ibcheck": "ib", "bicheck": "bi"}
_LOADED: dict[str, Solver] = {}


def _targets() -> dict[str, str]:
    found = {ep.name: ep.value for ep in entry_points(group=GROUP)}
    out = {k: v for k, v in BUILTIN.items() if _importable(v)}
    out.update(found)
    return out


def _importable(target: str) -> bool:
    """Whether the top-level package of `target` is installed (looked up without importing
    it: a listing of names must not import every solver)."""
    top = target.partition(":")[0].split(".")[0]
    try:
        return importlib.util.find_spec(top) is not None
    except (ImportError, ValueError):
        return False


def names() -> list[str]:
    """The registered solver names (entry points and this repository's built-in ones)."""
    return sorted(_targets())


def canonical(name: str) -> str:
    """The registry name of `name` (an alias such as "ibcheck" -> "ib")."""
    if not isinstance(name, str):
        raise ValueError(f"solver must be a name, one of {names()}, got {name!r}")
    return ALIASES.get(name, name)


def get(name: str) -> Solver:
    """The solver registered as `name` (ValueError listing the names otherwise)."""
    key = canonical(name)
    if key in _LOADED:
        return _LOADED[key]
    targets = _targets()
    if key not in targets:
        raise ValueError(f"unknown solver {name!r}; registered: {sorted(targets)}")
    mod, _, attr = targets[key].partition(":")
    obj: Any = importlib.import_module(mod)
    for part in (attr or "SOLVER").split("."):
        obj = getattr(obj, part)
    if not isinstance(obj, Solver):
        raise TypeError(f"entry point {key!r} = {targets[key]!r} is not a modes.solvers.Solver")
    if obj.name != key:
        raise TypeError(f"entry point {key!r} names a solver called {obj.name!r}")
    _LOADED[key] = obj
    return obj


def solvers(kind: str | None = None) -> list[Solver]:
    """Every registered solver (of `kind`, "linear" or "nonlinear"), best rank first."""
    out = [get(n) for n in names()]
    if kind is not None:
        out = [s for s in out if s.kind == kind]
    return sorted(out, key=lambda s: (-s.rank, s.name))


def default_for(scene: Scene, kind: str = "nonlinear", exclude: tuple[str, ...] = ()) -> Solver:
    """The best-ranked registered solver of `kind` that accepts `scene` (ValueError with every
    solver's refusal when none does)."""
    why = []
    for s in solvers(kind):
        if s.name in exclude:
            continue
        r = s.refusal(scene)
        if r is None:
            return s
        why.append(r)
    raise ValueError(f"no registered {kind} solver accepts this scene: " + "; ".join(why))


def clear_cache() -> None:
    """Forget loaded solvers (tests that install a plugin)."""
    _LOADED.clear()

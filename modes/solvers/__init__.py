"""The solver-neutral layer: one result vocabulary (`SolverResult`), one status
(`modes.status.Status`), the `Solver` protocol with its `Plan`, and the registry that finds
solvers by entry points (docs/architecture.md "Solvers"). `compare`, `sweep` and `animate`
take their solvers from here.

Lazy like `modes` itself: `import modes.solvers` imports nothing heavy.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "SolverResult": "modes.solvers.result",
    "Capabilities": "modes.solvers.protocol",
    "Plan": "modes.solvers.protocol",
    "Solver": "modes.solvers.protocol",
    "get": "modes.solvers.registry",
    "names": "modes.solvers.registry",
    "solvers": "modes.solvers.registry",
    "default_for": "modes.solvers.registry",
    "canonical": "modes.solvers.registry",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'modes.solvers' has no attribute {name!r}")

"""bicheck: a boundary-integral solver for one 2D vesicle in free-space Stokes flow, the exact
deterministic reference beside `ibcheck` (docs/bicheck.md).

    import modes, bicheck
    res = bicheck.simulate(modes.thesis_scene(noise=False, M=32), N=96)

Imports are lazy: `import bicheck` loads neither numpy nor numba.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "simulate": "bicheck.solve",
    "resume": "bicheck.solve",
    "check": "bicheck.solve",
    "BISettings": "bicheck.settings",
    "BIResult": "bicheck.result",
    "SCHEMES": "bicheck.schemes",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'bicheck' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))

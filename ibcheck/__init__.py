"""ibcheck: a compact numba immersed-boundary solver for a 2D vesicle (docs/ibcheck.md).

Deterministic and stochastic (overdamped, fluctuation-dissipation on the discrete operators),
periodic box, steady Stokes by FFT, Peskin's 4-point kernel, springs + discrete bending,
permeation as a velocity term; explicit ("midpoint") and semi-implicit ("ros2", "trap") time
steppers (ibcheck.schemes.SCHEMES). It runs the same `modes.scene.Scene` as the Fourier-mode
model, in the same units.

Imports are lazy (PEP 562 module `__getattr__`, as in `modes`): `import ibcheck` costs only
this file, and `ibcheck.simulate`, `ibcheck.IBSettings`, ... import their submodule (numpy,
numba, scipy) on first use, so `ibcheck --help` and `--version` answer at once
(tests/test_cli_fast.py).
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"  # the distribution's (vesicle-modes), as modes.__version__

#: public name -> the submodule that defines it
_EXPORTS: dict[str, str] = {
    "IBResult": "ibcheck.result",
    "SCHEMES": "ibcheck.schemes",
    "IBSettings": "ibcheck.setup",
    "resume": "ibcheck.solve",
    "simulate": "ibcheck.solve",
    "simulate_permeable": "ibcheck.solve",
}

__all__ = ["SCHEMES", "IBResult", "IBSettings", "resume", "simulate", "simulate_permeable"]


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
        globals()[name] = value  # later look-ups skip this hook
        return value
    raise AttributeError(f"module 'ibcheck' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))

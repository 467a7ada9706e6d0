"""modes: the Fourier-mode model of a quasi-circular 2D vesicle in a time-varying flow.

Entry point: `simulate(scene, method, dt)`. Physics in docs/model.md.

Imports are lazy (PEP 562 module `__getattr__`): `import modes` costs only this file, and
`modes.simulate`, `modes.Scene`, `modes.diagnostics`, ... import their submodule (numpy,
numba, scipy, pandas) the first time they are used, so `modes --help` answers at once
(benchmarks/bench_cli.py).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

#: public name -> submodule that defines it
_EXPORTS: dict[str, str] = {
    "Custom": "modes.flows",
    "Periodic": "modes.flows",
    "Reversal": "modes.flows",
    "Steady": "modes.flows",
    "ThresholdReversal": "modes.flows",
    "SCHEMES": "modes.integrators",
    "get_scheme": "modes.integrators",
    "ExponentialDecay": "modes.osmosis",
    "PermeableSI": "modes.osmosis",
    "VantHoff": "modes.osmosis",
    "Ensemble": "modes.result",
    "Result": "modes.result",
    "Ellipse": "modes.scene",
    "Equilibrium": "modes.scene",
    "ExcessInP2": "modes.scene",
    "FromArray": "modes.scene",
    "ModelParams": "modes.scene",
    "Scene": "modes.scene",
    "SIParameters": "modes.scene",
    "default_scene": "modes.scene",
    "thesis_scene": "modes.scene",
    "simulate": "modes.solve",
    "simulate_ensemble": "modes.solve",
    "stable_dt": "modes.solve",
    "suggest_dt": "modes.solve",
}

#: submodules reachable as attributes (`modes.diagnostics.summarize(res)`)
_SUBMODULES = (
    "autotune",
    "bench",
    "cli",
    "compare",
    "diagnostics",
    "equation",
    "flows",
    "geometry",
    "integrators",
    "model",
    "noise",
    "osmosis",
    "permeable",
    "plotting",
    "result",
    "scene",
    "solve",
    "solvers",
    "status",
    "studies",
    "sweep",
    "warmup",
)

__all__ = [
    "Custom",
    "Ellipse",
    "Ensemble",
    "Equilibrium",
    "ExcessInP2",
    "ExponentialDecay",
    "FromArray",
    "ModelParams",
    "Periodic",
    "PermeableSI",
    "Result",
    "Reversal",
    "SCHEMES",
    "SIParameters",
    "Scene",
    "Steady",
    "ThresholdReversal",
    "VantHoff",
    "default_scene",
    "get_scheme",
    "simulate",
    "simulate_ensemble",
    "stable_dt",
    "suggest_dt",
    "thesis_scene",
]  # the names of _EXPORTS (tests/test_cli_fast.py)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
        globals()[name] = value  # later look-ups skip this hook
        return value
    if name in _SUBMODULES:
        return importlib.import_module(f"modes.{name}")
    raise AttributeError(f"module 'modes' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS) | set(_SUBMODULES))


if TYPE_CHECKING:  # static checkers and IDEs see the eager names
    from modes import diagnostics as diagnostics
    from modes.flows import Custom, Periodic, Reversal, Steady, ThresholdReversal
    from modes.integrators import SCHEMES, get_scheme
    from modes.osmosis import ExponentialDecay, PermeableSI, VantHoff
    from modes.result import Ensemble, Result
    from modes.scene import (
        Ellipse,
        Equilibrium,
        ExcessInP2,
        FromArray,
        ModelParams,
        Scene,
        SIParameters,
        default_scene,
        thesis_scene,
    )
    from modes.solve import simulate, simulate_ensemble, stable_dt, suggest_dt

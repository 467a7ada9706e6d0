"""modes: the Fourier-mode model of a quasi-circular 2D vesicle in a time-varying flow.

Entry point: `simulate(scene, method, dt)`. Physics in docs/model.md.
"""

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

__all__ = [
    "Custom",
    "Ellipse",
    "ExponentialDecay",
    "Ensemble",
    "Equilibrium",
    "ExcessInP2",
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
]
__version__ = "0.1.0"

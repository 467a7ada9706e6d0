"""Permeable membranes in the immersed-boundary solver (docs/ibcheck_permeable.md).

Permeation is a term of `ibcheck.dynamics.Dynamics` and a permeable scene runs through
`ibcheck.simulate` like any other (every scheme of ibcheck.schemes, checkpoints included).
This module keeps the names earlier code imported from it: the permeation kernels
(ibcheck/permeation.py), `make_stepper` (the run's Dynamics, ibcheck/setup.py) and
`simulate_permeable` (= ibcheck.simulate with permeation= and fluid=).
"""

from __future__ import annotations

from ibcheck.permeation import (
    PERMEATION,
    chord_frame,
    osmotic_pressure,
    osmotic_tension_scale,
    permeation_noise,
    permeation_velocity,
    polygon_area,
)
from ibcheck.setup import make_dynamics as make_stepper
from ibcheck.solve import simulate_permeable

__all__ = [
    "PERMEATION",
    "chord_frame",
    "make_stepper",
    "osmotic_pressure",
    "osmotic_tension_scale",
    "permeation_noise",
    "permeation_velocity",
    "polygon_area",
    "simulate_permeable",
]

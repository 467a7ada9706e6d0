"""Permeable membranes in the immersed-boundary solver (docs/ibcheck_permeable.md).

Permeation is a term of `ibcheck.dynamics.Dynamics` and a permeable scene runs through
`ibcheck.simulate` like any other (every scheme of ibcheck.schemes, checkpoints included).
This module keeps the names earlier code imported from it: the permeation kernels
(ibcheck/permeation.py), `make_stepper` (the run's Dynamics, ibcheck/setup.py, with a midpoint
`step`) and
`simulate_permeable` (= ibcheck.simulate with permeation= and fluid=).
"""

from __future__ import annotations

import functools

from ibcheck.permeation import (
    PERMEATION,
    chord_frame,
    osmotic_pressure,
    osmotic_tension_scale,
    permeation_noise,
    permeation_velocity,
    polygon_area,
)
from ibcheck.schemes import midpoint_step
from ibcheck.setup import make_dynamics
from ibcheck.solve import simulate_permeable


def make_stepper(scene, s, permeation: str = "normal", fluid: bool = True):  # noqa: ANN001, ANN201
    """`ibcheck.setup.make_dynamics` with a `step(X, Y, t, dt, chi_fn, rng)` method bound to
    the explicit midpoint rule (ibcheck/schemes.py), as earlier code used it."""
    dyn, X, Y, springs, delta0 = make_dynamics(scene, s, permeation, fluid)
    dyn.step = functools.partial(midpoint_step, dyn)
    return dyn, X, Y, springs, delta0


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

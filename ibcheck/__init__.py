"""ibcheck: a compact numba immersed-boundary solver for a 2D vesicle (docs/ibcheck.md).

Deterministic and stochastic (overdamped, fluctuation-dissipation on the discrete operators),
periodic box, steady Stokes by FFT, Peskin's 4-point kernel, springs + discrete bending,
permeation as a velocity term; explicit ("midpoint") and semi-implicit ("ros2") time steppers
(ibcheck.schemes.SCHEMES). It runs the same `modes.scene.Scene` as the Fourier-mode model, in
the same units.
"""

from ibcheck.result import IBResult
from ibcheck.schemes import SCHEMES
from ibcheck.setup import IBSettings
from ibcheck.solve import resume, simulate, simulate_permeable

__all__ = ["SCHEMES", "IBResult", "IBSettings", "resume", "simulate", "simulate_permeable"]

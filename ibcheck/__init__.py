"""ibcheck: a compact numba immersed-boundary solver for a 2D vesicle (docs/ibcheck.md).

Deterministic and stochastic (overdamped, fluctuation-dissipation on the discrete operators),
periodic box, steady Stokes by FFT, Peskin's 4-point kernel, springs + discrete bending.
It runs the same `modes.scene.Scene` as the Fourier-mode model, in the same units.
"""

from ibcheck.permeable import simulate_permeable as simulate_permeable
from ibcheck.result import IBResult
from ibcheck.solve import IBSettings, resume, simulate

__all__ = ["IBResult", "IBSettings", "resume", "simulate"]

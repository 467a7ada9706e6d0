"""Shape measurements of the membrane nodes (docs/ibcheck.md 5).

p_m uses `modes.geometry.modes_from_curve`, so `ibcheck` and `modes` share one normalization:
p_m = (1 / sqrt(2 pi)) int (r / R - 1) e^{-i m phi} dphi about the area centroid, R = sqrt(A/pi)
(docs/model.md "Shape"; thesis eq. 3.10). Tension is the spring tension of thesis eq. (A.12).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from modes import geometry


@dataclass(frozen=True)
class ShapeInfo:
    """One snapshot: modes p_m (m = 2..M), equal-area radius R, area, length, centroid,
    max local stretch |ds / dL - 1|, mean tension (A.12) in kappa / R0^2, inclination angle."""

    modes: np.ndarray
    R: float
    area: float
    length: float
    centroid: tuple[float, float]
    stretch: float
    tension: float
    angle: float


def measure(X: np.ndarray, Y: np.ndarray, M: int, dL: float, k_s: float) -> ShapeInfo:
    """Measure one closed curve of nodes (X, Y) with spring rest length dL and stiffness k_s."""
    p, R, c = geometry.modes_from_curve(X, Y, M)
    area, _, _ = geometry.polygon_area_centroid(X, Y)
    ds = np.hypot(np.roll(X, -1) - X, np.roll(Y, -1) - Y)
    length = float(ds.sum())
    # thesis eq. (A.12): sigma = k_s (L_s - N dL) / N, the mean spring tension
    tension = k_s * (length - X.size * dL) / X.size
    stretch = float(np.max(np.abs(ds / dL - 1.0)))
    return ShapeInfo(
        modes=p,
        R=R,
        area=abs(area),
        length=length,
        centroid=c,
        stretch=stretch,
        tension=float(tension),
        angle=geometry.inclination_angle(X, Y),
    )


def p2_modulus(X: np.ndarray, Y: np.ndarray) -> float:
    """|p_2| of the measured shape (threshold reversals, docs/model.md "Flow protocols")."""
    p, _, _ = geometry.modes_from_curve(X, Y, 3)
    return float(abs(p[0]))


def excess_length(length: float, R: float) -> float:
    """Delta = L / R - 2 pi of the measured polygon (docs/model.md "Shape")."""
    return length / R - 2.0 * math.pi

"""Shape measurements of the membrane nodes (docs/ibcheck.md 5).

p_m uses `modes.geometry.modes_from_curve`, so `ibcheck` and `modes` share one normalization:
p_m = (1 / sqrt(2 pi)) int (r / R - 1) e^{-i m phi} dphi about the area centroid, R = sqrt(A/pi)
(docs/model.md "Shape"; thesis eq. 3.10), of the smooth curve through the nodes (trigonometric
interpolation in the node index). The other measurements (area, length, R, centroid, stretch,
tension) are those of the node polygon, the solver's own state. Tension is the spring tension
of thesis eq. (A.12).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from modes import geometry


@dataclass(frozen=True)
class ShapeInfo:
    """One snapshot: modes p_m (m = 2..M) of the smooth curve through the nodes; and of the node
    polygon: equal-area radius R = sqrt(area / pi), area, length, area centroid, max local
    stretch |ds / dL - 1|, mean tension (A.12) in kappa / R0^2, inclination angle."""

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
    p = geometry.modes_from_curve(X, Y, M)[0]
    area, cx, cy = geometry.polygon_area_centroid(X, Y)
    ds = np.hypot(np.roll(X, -1) - X, np.roll(Y, -1) - Y)
    length = float(ds.sum())
    # thesis eq. (A.12): sigma = k_s (L_s - N dL) / N, the mean spring tension
    tension = k_s * (length - X.size * dL) / X.size
    stretch = float(np.max(np.abs(ds / dL - 1.0)))
    return ShapeInfo(
        modes=p,
        R=math.sqrt(abs(area) / math.pi),
        area=abs(area),
        length=length,
        centroid=(cx, cy),
        stretch=stretch,
        tension=float(tension),
        angle=geometry.inclination_angle(X, Y),
    )


def max_extractable_mode(N: int) -> int:
    """Largest m whose p_m `modes_from_curve` measures from N nodes within 0.5 %: N // 2 - 2.

    Measured (docs/ibcheck.md 5, `python benchmarks/bench_extract.py`): on r = 1 + eps cos m phi
    with nodes equally spaced in arclength the relative error is below 1e-8 for m <= N/8 (at
    slopes eps m <= 0.1), ~0.02 (eps m)^2 at m = N/4 and ~0.06 (eps m)^2 for
    N/3 <= m <= N/2 - 2 (6.3e-4 at slope 0.1, 5.5e-3 at 0.3): within 0.5 % up to N/2 - 2 while
    the mode's slope eps m = sqrt(2/pi) m |p_m| stays below ~0.28. Mode m needs the node
    frequencies m +- 1 below the Nyquist frequency N/2, hence N/2 - 2. This is the accuracy of
    the measurement only: the IB's own dynamics of m is accurate only where m h is small
    (docs/ibcheck.md 6, `ibcheck.autogrid`)."""
    if isinstance(N, bool) or not isinstance(N, (int, np.integer)) or N < 8:
        raise ValueError(f"N = {N!r} must be an integer number of nodes >= 8")
    return int(N) // 2 - 2


def p2_modulus(X: np.ndarray, Y: np.ndarray) -> float:
    """|p_2| of the measured shape (threshold reversals, docs/model.md "Flow protocols")."""
    p, _, _ = geometry.modes_from_curve(X, Y, 3)
    return float(abs(p[0]))


def excess_length(length: float, R: float) -> float:
    """Delta = L / R - 2 pi of the measured polygon (docs/model.md "Shape")."""
    return length / R - 2.0 * math.pi

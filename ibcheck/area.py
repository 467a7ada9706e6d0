"""The polygon's area under the stochastic IB step, and its projection (docs/ibcheck.md 4b).

The membrane polygon's area A(X) = (1/2) sum_i (x_i y_{i+1} - x_{i+1} y_i) is quadratic in
the nodes, so for any step X -> X + dX exactly

    A(X + dX) - A(X) = grad A(Xbar) . dX,   Xbar = X + dX / 2,

and the continuous IB changes it at the rate Phi(X; U) = grad A(X) . U(X): the discrete flux of
the interpolated velocity U = J(X) u through the polygon X itself, which is the IB's spatial
leakage (~1e-6 per tau deterministic, docs/ibcheck.md 6) for *every* grid field u, the thermal
one included. A scheme evaluates its stage velocities at stage points, not at Xbar, so with
noise the step adds a time-step bias to <dA> (derivation in docs/ibcheck.md 4b: for the
trapezoidal rule (kT dt^2 / 2) tr(H A (I + dt A / 2)^{-1} M) per step, H the area Hessian,
M the mobility, A = M K the stiffness). `project_area` removes it: the polygon is dilated about
its area centroid so that its area change is the step's quadrature of Phi.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def area_rate(X: np.ndarray, Y: np.ndarray, UX: np.ndarray, UY: np.ndarray) -> float:
    """Phi = grad A(X) . U: the rate of change of the polygon's area when its nodes move with
    velocity U (dA/dx_i = (y_{i+1} - y_{i-1}) / 2, dA/dy_i = (x_{i-1} - x_{i+1}) / 2)."""
    N = X.shape[0]
    s = 0.0
    for i in range(N):
        a = (i + 1) % N
        b = (i - 1) % N
        s += 0.5 * ((Y[a] - Y[b]) * UX[i] + (X[b] - X[a]) * UY[i])
    return s


@njit(cache=True)
def polygon_area(X: np.ndarray, Y: np.ndarray) -> float:
    """Shoelace area (counter-clockwise positive)."""
    N = X.shape[0]
    s = 0.0
    for i in range(N):
        j = (i + 1) % N
        s += X[i] * Y[j] - X[j] * Y[i]
    return 0.5 * s


def project_area(X: np.ndarray, Y: np.ndarray, target: float) -> tuple[np.ndarray, np.ndarray]:
    """The polygon (X, Y) dilated about its area centroid to area `target` (> 0)."""
    a = polygon_area(X, Y)
    if not (a > 0.0 and target > 0.0 and math.isfinite(target)):
        return X, Y
    cr = X * np.roll(Y, -1) - np.roll(X, -1) * Y
    cx = float(np.sum((X + np.roll(X, -1)) * cr)) / (6.0 * a)
    cy = float(np.sum((Y + np.roll(Y, -1)) * cr)) / (6.0 * a)
    s = math.sqrt(target / a)
    return cx + s * (X - cx), cy + s * (Y - cy)

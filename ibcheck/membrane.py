"""Membrane forces on the nodes of a closed curve or an open filament (docs/ibcheck.md 2).

Nodes X_i, edges e_i = X_{i+1} - X_i (closed: X_N = X_0).
- Springs, thesis eq. (A.7)-(A.8), (A.11): E_L = (k_s / 2) sum_i (|e_i| - dL)^2, so the nodal
  force is F_i = k_s (|e_i| - dL) t_i - k_s (|e_{i-1}| - dL) t_{i-1} (t = unit tangent). The
  spring tension T_i = k_s (|e_i| - dL) is the membrane tension sigma on edge i; its mean is
  eq. (A.12).
- Bending from the discrete energy, thesis eq. (A.9)-(A.10) / (2.23):
  E_b = (kappa / 2) sum_i H_i^2 l_i with H_i = theta_i / l_i, theta_i the turning angle at node
  i and l_i = (|e_{i-1}| + |e_i|) / 2 the node's arclength, i.e. E_b = (kappa/2) sum theta_i^2/l_i.
  The force is the exact gradient F = -dE_b/dX (its continuum limit is eq. A.10,
  (kappa H_ss + kappa H^3 / 2) n), derived in docs/ibcheck.md 2 and checked against finite
  differences in tests/test_ib_membrane.py.
All forces are nodal forces (force, not force density), as spreading (eq. 2.19) expects.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def _edge_terms(X, Y, closed):
    N = X.shape[0]
    ne = N if closed else N - 1
    ex = np.empty(ne)
    ey = np.empty(ne)
    le = np.empty(ne)
    for i in range(ne):
        j = (i + 1) % N
        ex[i] = X[j] - X[i]
        ey[i] = Y[j] - Y[i]
        le[i] = math.sqrt(ex[i] * ex[i] + ey[i] * ey[i])
    return ex, ey, le


@njit(cache=True)
def membrane_forces(
    X: np.ndarray, Y: np.ndarray, dL: float, k_s: float, kappa: float, closed: bool
) -> tuple[np.ndarray, np.ndarray]:
    """Nodal spring + bending forces, -d(E_L + E_b)/dX (thesis eq. A.7-A.11, 2.23).

    For an open chain (closed=False) the turning angles live on interior nodes only
    (H = 0 at the ends, thesis section 2.2.2)."""
    N = X.shape[0]
    ex, ey, le = _edge_terms(X, Y, closed)
    ne = ex.shape[0]
    # dE/de_i accumulated per edge
    gx = np.zeros(ne)
    gy = np.zeros(ne)
    for i in range(ne):
        ten = k_s * (le[i] - dL)
        gx[i] += ten * ex[i] / le[i]
        gy[i] += ten * ey[i] / le[i]
    if kappa != 0.0:
        # node i has incoming edge a = i-1 and outgoing edge b = i
        for i in range(N):
            if closed:
                a = (i - 1) % N
                b = i
            else:
                if i == 0 or i == N - 1:
                    continue
                a = i - 1
                b = i
            cr = ex[a] * ey[b] - ey[a] * ex[b]
            dt = ex[a] * ex[b] + ey[a] * ey[b]
            th = math.atan2(cr, dt)
            li = 0.5 * (le[a] + le[b])
            c1 = kappa * th / li  # dE/dtheta
            c2 = -0.5 * kappa * th * th / (li * li)  # dE/dl_i
            # dtheta/de_b = perp(e_b)/|e_b|^2, dtheta/de_a = -perp(e_a)/|e_a|^2, perp=(-y, x)
            gx[b] += c1 * (-ey[b]) / (le[b] * le[b]) + c2 * 0.5 * ex[b] / le[b]
            gy[b] += c1 * (ex[b]) / (le[b] * le[b]) + c2 * 0.5 * ey[b] / le[b]
            gx[a] += -c1 * (-ey[a]) / (le[a] * le[a]) + c2 * 0.5 * ex[a] / le[a]
            gy[a] += -c1 * (ex[a]) / (le[a] * le[a]) + c2 * 0.5 * ey[a] / le[a]
    # F_i = -dE/dX_i = dE/de_i - dE/de_{i-1}  (e_i = X_{i+1} - X_i)
    FX = np.zeros(N)
    FY = np.zeros(N)
    for i in range(ne):
        j = (i + 1) % N
        FX[i] += gx[i]
        FY[i] += gy[i]
        FX[j] -= gx[i]
        FY[j] -= gy[i]
    return FX, FY


@njit(cache=True)
def membrane_energy(
    X: np.ndarray, Y: np.ndarray, dL: float, k_s: float, kappa: float, closed: bool
) -> float:
    """E_L + E_b of membrane_forces (thesis eq. A.7, A.9)."""
    N = X.shape[0]
    ex, ey, le = _edge_terms(X, Y, closed)
    ne = ex.shape[0]
    e = 0.0
    for i in range(ne):
        e += 0.5 * k_s * (le[i] - dL) ** 2
    for i in range(N):
        if closed:
            a = (i - 1) % N
        else:
            if i == 0 or i == N - 1:
                continue
            a = i - 1
        b = i
        th = math.atan2(ex[a] * ey[b] - ey[a] * ex[b], ex[a] * ex[b] + ey[a] * ey[b])
        e += 0.5 * kappa * th * th / (0.5 * (le[a] + le[b]))
    return e


def edge_lengths(X: np.ndarray, Y: np.ndarray, closed: bool = True) -> np.ndarray:
    if closed:
        return np.hypot(np.roll(X, -1) - X, np.roll(Y, -1) - Y)
    return np.hypot(np.diff(X), np.diff(Y))

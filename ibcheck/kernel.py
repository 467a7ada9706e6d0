"""Peskin's 4-point delta kernel, spreading and interpolation (docs/ibcheck.md section 2).

The kernel is delta_h(x, y) = phi(x / h) phi(y / h) / h^2 with phi of thesis eq. (2.22)
(a = h, eq. 2.21). Spreading (eq. 2.19) puts a *nodal force* F_j (a force, i.e. the force
density times the node's arclength Delta s_j) on the grid as a force density,
f(x_m) = sum_j F_j delta_h(x_m - X_j); interpolation (eq. 2.20) is
U_j = sum_m u(x_m) delta_h(x_m - X_j) h^2. With these weights the two are adjoint,
<J u, F>_nodes = <u, S F>_grid with the grid inner product weighted by h^2.
Both touch 4 x 4 = 16 grid points per node: O(N) work, no dense matrices.
Grid point (i, j) sits at (i h, j h); the box is periodic with side n h.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def phi4(r: float) -> float:
    """Peskin's 4-point function phi(r) (thesis eq. 2.22), r in units of h."""
    r = abs(r)
    if r <= 1.0:
        return 0.125 * (3.0 - 2.0 * r + math.sqrt(max(1.0 + 4.0 * r - 4.0 * r * r, 0.0)))
    if r <= 2.0:
        return 0.125 * (5.0 - 2.0 * r - math.sqrt(max(-7.0 + 12.0 * r - 4.0 * r * r, 0.0)))
    return 0.0


@njit(cache=True)
def _weights(xh: float, w: np.ndarray) -> int:
    """Fill w[0..3] with phi(xh - i) for the 4 grid indices i0..i0+3 that can be nonzero;
    return i0 (not wrapped)."""
    i0 = int(math.floor(xh)) - 1
    for a in range(4):
        w[a] = phi4(xh - (i0 + a))
    return i0


@njit(cache=True)
def spread(
    X: np.ndarray, Y: np.ndarray, FX: np.ndarray, FY: np.ndarray, n: int, h: float
) -> np.ndarray:
    """Force density f[c, i, j] on the n x n grid from nodal forces (thesis eq. 2.19): the
    row-compact spread with every row kept (identity row map)."""
    return _spread_rows(X, Y, FX, FY, n, h, np.arange(n), n)


@njit(cache=True)
def interpolate(
    u: np.ndarray, X: np.ndarray, Y: np.ndarray, h: float
) -> tuple[np.ndarray, np.ndarray]:
    """Node velocities U_j = sum_m u(x_m) delta_h(x_m - X_j) h^2 (thesis eq. 2.20): the
    row-compact interpolation with every row kept (identity row map)."""
    n = u.shape[1]
    return _interpolate_rows(u, X, Y, n, h, np.arange(n))


@njit(cache=True)
def _touched_rows(X: np.ndarray, n: int, h: float) -> tuple[np.ndarray, np.ndarray]:
    """(rows, rowmap): the sorted x-indices touched by the 4-point stencils of the nodes X, and
    rowmap[i] = position of row i in `rows` (-1 if untouched)."""
    mask = np.zeros(n, np.bool_)
    for k in range(X.shape[0]):
        i0 = int(math.floor(X[k] / h)) - 1
        for a in range(4):
            mask[(i0 + a) % n] = True
    rowmap = np.full(n, -1, np.int64)
    cnt = 0
    for i in range(n):
        if mask[i]:
            rowmap[i] = cnt
            cnt += 1
    rows = np.empty(cnt, np.int64)
    for i in range(n):
        if mask[i]:
            rows[rowmap[i]] = i
    return rows, rowmap


@njit(cache=True)
def _spread_rows(
    X: np.ndarray,
    Y: np.ndarray,
    FX: np.ndarray,
    FY: np.ndarray,
    n: int,
    h: float,
    rowmap: np.ndarray,
    nr: int,
) -> np.ndarray:
    """`spread` onto the touched rows only: f_c (2, nr, n), f_c[:, rowmap[i]] = f[:, i]."""
    f = np.zeros((2, nr, n))
    wx = np.empty(4)
    wy = np.empty(4)
    inv_h2 = 1.0 / (h * h)
    for k in range(X.shape[0]):
        i0 = _weights(X[k] / h, wx)
        j0 = _weights(Y[k] / h, wy)
        for a in range(4):
            i = rowmap[(i0 + a) % n]
            for b in range(4):
                j = (j0 + b) % n
                wgt = wx[a] * wy[b] * inv_h2
                f[0, i, j] += FX[k] * wgt
                f[1, i, j] += FY[k] * wgt
    return f


@njit(cache=True)
def _interpolate_rows(
    uc: np.ndarray, X: np.ndarray, Y: np.ndarray, n: int, h: float, rowmap: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """`interpolate` from a row-compact grid velocity uc (2, nr, n), uc[:, rowmap[i]] = u[:, i]."""
    N = X.shape[0]
    UX = np.zeros(N)
    UY = np.zeros(N)
    wx = np.empty(4)
    wy = np.empty(4)
    for k in range(N):
        i0 = _weights(X[k] / h, wx)
        j0 = _weights(Y[k] / h, wy)
        sx = 0.0
        sy = 0.0
        for a in range(4):
            i = rowmap[(i0 + a) % n]
            for b in range(4):
                j = (j0 + b) % n
                wgt = wx[a] * wy[b]
                sx += uc[0, i, j] * wgt
                sy += uc[1, i, j] * wgt
        UX[k] = sx
        UY[k] = sy
    return UX, UY

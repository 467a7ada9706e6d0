"""Free-space Stokes layer potentials on a closed curve (docs/bicheck.md 2), viscosity 1
outside (eta_out = 1), as dense 2N x 2N matrices acting on [f_x (N), f_y (N)].

Single layer (the 2D Stokeslet, thesis eq. 3.8 with docs/model.md 4's Stokeslet sum):
    S[f](x) = (1 / 4 pi) int ( -log rho I + r r^T / rho^2 ) f(y) ds(y),   r = x - y, rho = |r|,
by Kress's product quadrature for the log singularity (spectral; docs/bicheck.md 2.1) and the
trapezoid rule for the smooth r r^T / rho^2 (diagonal limit t t^T).
Double layer (docs/bicheck.md 2.2; Rahimian, Veerapaneni & Biros 2010, eq. 2.3):
    D[u](x) = (1 / pi) int (r . n(y)) r r^T / rho^4 u(y) ds(y),
a smooth kernel on the curve (diagonal limit -(H / 2 pi) t t^T), trapezoid rule.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from numba import njit

from bicheck.geometry import Curve


@lru_cache(maxsize=16)
def kress_weights(N: int) -> np.ndarray:
    """Kress's weights R_d, d = (i - j) mod N, for N = 2n equispaced nodes (docs/bicheck.md
    2.1; Kress, Linear Integral Equations, 3rd ed., eq. 12.19):
        int_0^{2 pi} log(4 sin^2((t_i - tau)/2)) f(tau) dtau ~ sum_j R_{i-j} f(t_j),
        R_d = -(2 pi / n) sum_{m=1}^{n-1} cos(m t_d) / m - (pi / n^2) cos(n t_d),
    exact for trigonometric polynomials f of degree < n (and for cos n tau)."""
    if N % 2:
        raise ValueError(f"N must be even for Kress's quadrature, got {N}")
    n = N // 2
    td = 2.0 * math.pi * np.arange(N) / N
    m = np.arange(1, n)
    R = -(2.0 * math.pi / n) * (np.cos(np.outer(td, m)) / m).sum(axis=1)
    R -= (math.pi / n**2) * np.cos(n * td)
    R.setflags(write=False)
    return R


@njit(cache=True)
def _chord_squares_kernel(N, out):  # noqa: ANN001, ANN202
    for d in range(1, N):
        sn = 2.0 * math.sin(math.pi * d / N)
        out[d] = sn * sn


@lru_cache(maxsize=16)
def chord_squares(N: int) -> np.ndarray:
    """(2 sin(pi d / N))^2, d = 0..N-1 (d = 0: 1, unused): the squared chord |e^{i t_i} -
    e^{i t_j}|^2 of the log kernel's subtracted singularity (docs/bicheck.md 2.1), per N once
    (computed by the expression the single-layer kernel used per pair)."""
    out = np.ones(N)
    _chord_squares_kernel(N, out)
    out.setflags(write=False)
    return out


@njit(cache=True)
def _single_layer(x, y, sa, tx, ty, R, s2, out):  # noqa: ANN001, ANN202
    # the kernel (log and r r^T / rho^2 terms) is symmetric in (i, j): each pair once; s2 the
    # squared chords (chord_squares)
    N = x.size
    h = 2.0 * math.pi / N
    c = 1.0 / (4.0 * math.pi)
    for i in range(N):
        w = c * sa[i]
        lg = -0.5 * R[0] - h * math.log(sa[i])
        out[i, i] = w * (lg + h * tx[i] * tx[i])
        out[i, N + i] = w * h * tx[i] * ty[i]
        out[N + i, i] = w * h * tx[i] * ty[i]
        out[N + i, N + i] = w * (lg + h * ty[i] * ty[i])
        for j in range(i + 1, N):
            rx = x[i] - x[j]
            ry = y[i] - y[j]
            rho2 = rx * rx + ry * ry
            d = j - i
            lg = -0.5 * R[d] - h * 0.5 * math.log(rho2 / s2[d])
            kxx = lg + h * rx * rx / rho2
            kxy = h * rx * ry / rho2
            kyy = lg + h * ry * ry / rho2
            wj = c * sa[j]
            wi = c * sa[i]
            out[i, j] = wj * kxx
            out[i, N + j] = wj * kxy
            out[N + i, j] = wj * kxy
            out[N + i, N + j] = wj * kyy
            out[j, i] = wi * kxx
            out[j, N + i] = wi * kxy
            out[N + j, i] = wi * kxy
            out[N + j, N + i] = wi * kyy


@njit(cache=True)
def _double_layer(x, y, sa, tx, ty, H, out):  # noqa: ANN001, ANN202
    N = x.size
    h = 2.0 * math.pi / N
    for i in range(N):
        for j in range(N):
            w = sa[j] * h
            if i == j:
                k = -H[i] / (2.0 * math.pi) * w
                out[i, j] = k * tx[i] * tx[i]
                out[i, N + j] = k * tx[i] * ty[i]
                out[N + i, j] = k * tx[i] * ty[i]
                out[N + i, N + j] = k * ty[i] * ty[i]
            else:
                rx = x[i] - x[j]
                ry = y[i] - y[j]
                rho2 = rx * rx + ry * ry
                rn = rx * ty[j] - ry * tx[j]  # r . n(y), n = (t_y, -t_x)
                k = rn / (math.pi * rho2 * rho2) * w
                out[i, j] = k * rx * rx
                out[i, N + j] = k * rx * ry
                out[N + i, j] = k * rx * ry
                out[N + i, N + j] = k * ry * ry


def single_layer(c: Curve, out: np.ndarray | None = None) -> np.ndarray:
    """The 2N x 2N matrix of S on the curve c (docs/bicheck.md 2.1)."""
    N = c.N
    out = np.empty((2 * N, 2 * N)) if out is None else out
    _single_layer(c.x, c.y, c.sa, c.tx, c.ty, kress_weights(N), chord_squares(N), out)
    return out


def double_layer(c: Curve, out: np.ndarray | None = None) -> np.ndarray:
    """The 2N x 2N matrix of D on the curve c (docs/bicheck.md 2.2)."""
    N = c.N
    out = np.empty((2 * N, 2 * N)) if out is None else out
    _double_layer(c.x, c.y, c.sa, c.tx, c.ty, c.H, out)
    return out


@njit(cache=True)
def _sl_target(xt, yt, x, y, w, fx, fy, ux, uy):  # noqa: ANN001, ANN202
    c = 1.0 / (4.0 * math.pi)
    for i in range(xt.size):
        sx = 0.0
        sy = 0.0
        for j in range(x.size):
            rx = xt[i] - x[j]
            ry = yt[i] - y[j]
            rho2 = rx * rx + ry * ry
            rf = (rx * fx[j] + ry * fy[j]) / rho2
            lg = -0.5 * math.log(rho2)
            sx += w[j] * (lg * fx[j] + rf * rx)
            sy += w[j] * (lg * fy[j] + rf * ry)
        ux[i] = c * sx
        uy[i] = c * sy


def single_layer_at(c: Curve, fx: np.ndarray, fy: np.ndarray, xt: np.ndarray, yt: np.ndarray):  # noqa: ANN201
    """S[f] at targets off the curve (trapezoid rule; accurate away from it): the velocity
    field of a membrane force f inside and outside (docs/bicheck.md 2)."""
    xt = np.ascontiguousarray(xt, dtype=float).ravel()
    yt = np.ascontiguousarray(yt, dtype=float).ravel()
    ux, uy = np.empty_like(xt), np.empty_like(yt)
    _sl_target(xt, yt, c.x, c.y, c.weights, np.ascontiguousarray(fx, dtype=float),
               np.ascontiguousarray(fy, dtype=float), ux, uy)  # fmt: skip
    return ux, uy

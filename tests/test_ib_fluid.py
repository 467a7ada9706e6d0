"""FFT Stokes solver and the thermal velocity covariance (docs/ibcheck.md 1 and 4)."""

import math

import numpy as np

from ibcheck.fluid import PeriodicStokes
from ibcheck.kernel import interpolate, spread


def test_single_mode_shear_flow_is_exact() -> None:
    # -eta u'' = f for u = (sin(2 pi j y / L), 0): f = eta (2 pi j / L)^2 u, divergence free
    n, L, eta = 32, 3.0, 1.7
    s = PeriodicStokes(n, L, eta)
    y = np.arange(n) * s.h
    k = 2 * math.pi * 3 / L
    u = np.zeros((2, n, n))
    u[0] = np.sin(k * y)[None, :]
    f = eta * k * k * u
    assert np.allclose(s.solve(f), u, atol=1e-13)


def test_gradient_force_gives_no_flow_and_mean_is_removed() -> None:
    n, L = 32, 2.0
    s = PeriodicStokes(n, L)
    x = np.arange(n) * s.h
    p = np.sin(2 * math.pi * x / L)[:, None] * np.cos(4 * math.pi * x / L)[None, :]
    kx = 2 * math.pi / L
    f = np.zeros((2, n, n))
    f[0] = kx * np.cos(2 * math.pi * x / L)[:, None] * np.cos(4 * math.pi * x / L)[None, :]
    f[1] = -2 * kx * np.sin(2 * math.pi * x / L)[:, None] * np.sin(4 * math.pi * x / L)[None, :]
    assert np.max(np.abs(s.solve(f))) < 1e-13 * np.max(np.abs(p) + 1)
    assert np.max(np.abs(s.solve(np.ones((2, n, n))))) < 1e-14


def test_thermal_velocity_covariance_is_fdt() -> None:
    """<U_a U_b> of the interpolated thermal velocity u_th = sqrt(2 kT / (h^2 dt)) G^{1/2} xi
    must equal (2 kT / dt) M_ab, M = J G S from *deterministic* solves with unit forces.
    Sample size 3000: the relative std of a variance estimate is sqrt(2/3000) = 2.6 %;
    tolerance 12 % of the largest entry (about 4.6 sigma)."""
    n, L, kT, dt = 32, 4.0, 0.3, 1e-3
    s = PeriodicStokes(n, L)
    X = np.array([2.0, 2.13, 2.6])
    Y = np.array([2.0, 2.05, 1.7])
    M = np.zeros((6, 6))
    for j in range(6):
        F = np.zeros(6)
        F[j] = 1.0
        ux, uy = interpolate(s.solve(spread(X, Y, F[:3], F[3:], n, s.h)), X, Y, s.h)
        M[:, j] = np.r_[ux, uy]
    rng = np.random.default_rng(5)
    S = 3000
    U = np.empty((S, 6))
    amp = math.sqrt(2 * kT / (s.h**2 * dt))
    for k in range(S):
        w = s.ifft(s.apply_sqrtG(s.fft(rng.standard_normal((2, n, n))))) * amp
        ux, uy = interpolate(w, X, Y, s.h)
        U[k] = np.r_[ux, uy]
    C = U.T @ U / S
    target = 2 * kT / dt * M
    assert np.allclose(M, M.T, atol=1e-12 * np.abs(M).max())
    assert np.max(np.abs(C - target)) < 0.12 * np.abs(target).max()

"""Spring and discrete-bending forces (docs/ibcheck.md 2; thesis eq. A.7-A.11)."""

import numpy as np
import pytest

from ibcheck.membrane import membrane_energy, membrane_forces


@pytest.mark.parametrize("closed", [True, False])
def test_forces_are_minus_energy_gradient(closed: bool) -> None:
    rng = np.random.default_rng(2)
    N = 24
    t = np.linspace(0, 2 * np.pi, N, endpoint=False)
    X = np.cos(t) + 0.03 * rng.standard_normal(N)
    Y = np.sin(t) + 0.03 * rng.standard_normal(N)
    args = (0.27, 80.0, 1.3, closed)
    FX, FY = membrane_forces(X, Y, *args)
    eps = 1e-6
    for k in range(N):
        for arr, F in ((X, FX), (Y, FY)):
            save = arr[k]
            arr[k] = save + eps
            ep = membrane_energy(X, Y, *args)
            arr[k] = save - eps
            em = membrane_energy(X, Y, *args)
            arr[k] = save
            assert abs(-(ep - em) / (2 * eps) - F[k]) < 1e-6 * (1 + abs(F[k]))


def test_circle_bending_force_matches_continuum() -> None:
    # thesis eq. (A.10) on a circle of radius R: force density kappa H^3 / 2 = kappa / (2 R^3),
    # outward; the nodal force is that times the node arclength 2 pi R / N (error O(1/N^2)).
    R, kappa = 1.3, 2.0
    for N in (64, 256):
        t = np.linspace(0, 2 * np.pi, N, endpoint=False)
        X, Y = R * np.cos(t), R * np.sin(t)
        FX, FY = membrane_forces(X, Y, 1.0, 0.0, kappa, True)
        radial = FX * np.cos(t) + FY * np.sin(t)
        tang = -FX * np.sin(t) + FY * np.cos(t)
        expect = kappa / (2 * R**3) * 2 * np.pi * R / N
        assert np.allclose(radial, expect, rtol=20.0 / N**2)
        assert np.max(np.abs(tang)) < 1e-12 * expect * N


def test_stretched_polygon_spring_force() -> None:
    # a regular N-gon with edges longer than the rest length: tension T = k (e - dL) on every
    # edge, nodal force 2 T sin(pi / N) inward (thesis eq. A.8, A.11)
    N, R, k, dL = 40, 1.0, 500.0, 0.15
    t = np.linspace(0, 2 * np.pi, N, endpoint=False)
    X, Y = R * np.cos(t), R * np.sin(t)
    e = 2 * R * np.sin(np.pi / N)
    FX, FY = membrane_forces(X, Y, dL, k, 0.0, True)
    radial = FX * np.cos(t) + FY * np.sin(t)
    assert np.allclose(radial, -2 * k * (e - dL) * np.sin(np.pi / N), rtol=1e-12)

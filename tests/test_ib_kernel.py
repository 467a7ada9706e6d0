"""4-point kernel identities and the spread/interpolate adjointness (docs/ibcheck.md 2)."""

import numpy as np
import pytest

from ibcheck.kernel import interpolate, phi4, spread


@pytest.mark.parametrize("x", [0.0, 0.13, 0.5, 0.77, 1.0, 1.5, 2.999])
def test_phi4_moments(x: float) -> None:
    # Peskin (2002) conditions the 4-point function is built from: sum phi = 1 (also over even
    # and odd points separately, 1/2 each), sum (x - i) phi = 0, sum phi^2 = 3/8.
    i = np.arange(-4, 8)
    w = np.array([phi4(x - j) for j in i])
    assert abs(w.sum() - 1.0) < 1e-14
    assert abs(w[i % 2 == 0].sum() - 0.5) < 1e-14
    assert abs(np.sum((x - i) * w)) < 1e-14
    assert abs(np.sum(w**2) - 3.0 / 8.0) < 1e-14


def test_phi4_support_and_values() -> None:
    assert phi4(2.0) == 0.0 and phi4(2.5) == 0.0 and phi4(-3.0) == 0.0
    assert phi4(0.0) == pytest.approx(0.5)  # (3 + 1) / 8
    assert phi4(1.0) == pytest.approx(0.25)  # (3 - 2 + 1) / 8 = (5 - 2 - 1) / 8


def test_spread_conserves_force_and_moment() -> None:
    rng = np.random.default_rng(0)
    n, L = 32, 4.0
    h = L / n
    X, Y = rng.uniform(0.5, 3.5, 50), rng.uniform(0.5, 3.5, 50)
    FX, FY = rng.standard_normal(50), rng.standard_normal(50)
    f = spread(X, Y, FX, FY, n, h)
    assert abs(f[0].sum() * h * h - FX.sum()) < 1e-12
    assert abs(f[1].sum() * h * h - FY.sum()) < 1e-12
    # torque about the origin is carried exactly (first moments of the kernel vanish)
    xg = np.arange(n)[:, None] * h
    yg = np.arange(n)[None, :] * h
    torque = np.sum(xg * f[1] - yg * f[0]) * h * h
    assert abs(torque - np.sum(X * FY - Y * FX)) < 1e-11


def test_spread_interpolate_adjoint() -> None:
    rng = np.random.default_rng(1)
    n, L = 40, 5.0
    h = L / n
    X, Y = rng.uniform(-3, 8, 30), rng.uniform(-3, 8, 30)  # outside the box: periodic wrap
    FX, FY = rng.standard_normal(30), rng.standard_normal(30)
    u = rng.standard_normal((2, n, n))
    UX, UY = interpolate(u, X, Y, h)
    f = spread(X, Y, FX, FY, n, h)
    lhs = np.dot(UX, FX) + np.dot(UY, FY)
    rhs = np.sum(u * f) * h * h
    assert abs(lhs - rhs) < 1e-12 * max(1.0, abs(lhs))


def test_interpolation_of_linear_field_is_exact() -> None:
    # partition of unity + zero first moment => linear fields are interpolated exactly
    n, L = 32, 4.0
    h = L / n
    g = np.arange(n) * h
    u = np.zeros((2, n, n))
    u[0] = 0.3 + 0.7 * g[:, None] - 0.2 * g[None, :]
    X, Y = np.array([1.01, 2.3, 1.77]), np.array([1.5, 2.05, 2.9])
    UX, _ = interpolate(u, X, Y, h)
    assert np.allclose(UX, 0.3 + 0.7 * X - 0.2 * Y, atol=1e-13)


def test_row_compact_spread_and_interpolate_equal_the_full_grid() -> None:
    """The private row-compact kernels of the fused velocity (PeriodicStokes.velocity): the
    touched rows are exactly the nonzero rows of `spread` (brute force over the stencils), the
    compact grid holds those rows bit for bit, and interpolation from it equals `interpolate`."""
    from ibcheck.kernel import _interpolate_rows, _spread_rows, _touched_rows

    rng = np.random.default_rng(4)
    n, L, N = 40, 5.0, 60
    h = L / n
    X, Y = rng.uniform(-3, 8, N), rng.uniform(-3, 8, N)
    FX, FY = rng.standard_normal(N), rng.standard_normal(N)
    rows, rowmap = _touched_rows(X, n, h)
    brute = sorted({(int(np.floor(x / h)) - 1 + a) % n for x in X for a in range(4)})
    assert rows.tolist() == brute
    assert np.all(rowmap[rows] == np.arange(rows.size))
    assert np.all(rowmap[np.setdiff1d(np.arange(n), rows)] == -1)
    f = spread(X, Y, FX, FY, n, h)
    fc = _spread_rows(X, Y, FX, FY, n, h, rowmap, rows.size)
    assert np.array_equal(fc, f[:, rows])
    assert not np.any(f[:, np.setdiff1d(np.arange(n), rows)])
    u = rng.standard_normal((2, n, n))
    ref = interpolate(u, X, Y, h)
    got = _interpolate_rows(np.ascontiguousarray(u[:, rows]), X, Y, n, h, rowmap)
    assert np.array_equal(got[0], ref[0]) and np.array_equal(got[1], ref[1])

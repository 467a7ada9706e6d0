"""Geometry: the p_m normalization, ellipse spectra, excess length, curve <-> modes."""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from modes import geometry as g


def _ellipse_r(phi: float, ratio: float) -> float:
    a = 1 / math.sqrt(ratio)
    b = ratio * a
    return a * b / math.sqrt((b * math.cos(phi)) ** 2 + (a * math.sin(phi)) ** 2)


@pytest.mark.parametrize("ratio", [0.8, 0.4])
def test_ellipse_modes_match_quadrature(ratio):
    """FFT spectrum of the ellipse = adaptive quadrature of (1/sqrt(2pi)) int (r-1) cos(m phi)."""
    p = g.ellipse_modes(ratio, 12)
    for m in range(2, 13):
        ref = quad(lambda f, m=m: (_ellipse_r(f, ratio) - 1) * math.cos(m * f), 0, 2 * math.pi,
                   limit=400, epsabs=1e-13)[0] / math.sqrt(2 * math.pi)  # fmt: skip
        assert abs(p[m - 2] - ref) < 1e-10


def test_ellipse_08_published_numbers():
    """model.md section 2: |p_2| = 0.1390, |p_4| = 0.0116, quadratic Delta 0.0600, exact 0.0588
    (the note rounds: the quadratic Delta is 0.06005)."""
    p = g.ellipse_modes(0.8, 32)
    assert abs(abs(p[0]) - 0.1390) < 5e-5
    assert abs(abs(p[2]) - 0.0116) < 5e-5
    assert abs(g.excess_length(p) - 0.0600) < 1e-4
    assert abs(g.exact_excess_length(p) - 0.0588) < 2e-4


def test_exact_ellipse_excess_length_from_perimeter():
    """Exact Delta of the 0.8 ellipse from its perimeter (complete elliptic integral)."""
    from scipy.special import ellipe

    a = 1 / math.sqrt(0.8)
    b = 0.8 * a
    L = 4 * a * ellipe(1 - (b / a) ** 2)
    x = np.array([a * math.cos(t) for t in np.linspace(0, 2 * np.pi, 4096, endpoint=False)])
    y = np.array([b * math.sin(t) for t in np.linspace(0, 2 * np.pi, 4096, endpoint=False)])
    assert abs(g.polygon_length(x, y) - L) < 1e-5
    assert abs((L - 2 * math.pi) - 0.05868) < 1e-4  # the thesis's 0.0587 (section 3.2.2)


def test_quadratic_excess_length_converges_to_exact():
    """Delta_quad / Delta_exact -> 1 as the amplitude -> 0 (the error is higher order)."""
    rng = np.random.default_rng(1)
    base = (rng.standard_normal(7) + 1j * rng.standard_normal(7)) / np.arange(2, 9) ** 2
    errs = []
    for eps in [0.04, 0.02, 0.01]:
        p = eps * base
        errs.append(abs(g.excess_length(p) / g.exact_excess_length(p) - 1))
    assert errs[1] < 0.6 * errs[0] and errs[2] < 0.6 * errs[1]


def test_curve_roundtrip_and_centroid():
    """modes_from_curve recovers the modes of a shifted reconstructed curve."""
    p = np.zeros(11, complex)
    p[0], p[1], p[4] = 0.05, 0.02j, 0.01 - 0.005j
    x, y = g.shape_from_modes(p, 2048, center=(0.3, -0.2))
    q, R, (cx, cy) = g.modes_from_curve(x, y, 12)
    # the area of the reconstructed curve is pi R^2 only to quadratic order
    assert abs(R - 1) < 1e-3
    assert abs(cx - 0.3) < 2e-3 and abs(cy + 0.2) < 2e-3
    assert np.max(np.abs(q - p / R)) < 2e-3


def test_not_star_shaped_raises():
    t = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    r = 1 + 0.9 * np.cos(3 * t)
    # a curve that winds back: a limacon-like loop with r < 0 parts is not star-shaped
    x, y = r * np.cos(t) + 0.0, r * np.sin(t)
    x = np.concatenate([x, 0.2 * np.cos(t[::-1])])
    y = np.concatenate([y, 0.2 * np.sin(t[::-1])])
    with pytest.raises(ValueError):
        g.modes_from_curve(x, y, 8)


def test_inclination_of_rotated_ellipse():
    p = g.ellipse_modes(0.6, 16) * np.exp(-1j * np.arange(2, 17) * 0.3)
    x, y = g.shape_from_modes(p, 1024)
    assert abs(g.inclination_angle(x, y) - 0.3) < 1e-6

"""Spectral mode extraction from nodes (modes.geometry.modes_from_curve, docs/ibcheck.md 5).

Expected values are closed forms written here (r = 1 + eps cos m(phi - th): p_m = eps sqrt(pi/2)
e^{-i m th} / R, R = sqrt(1 + eps^2 / 2), centroid 0 for m >= 2) or adaptive quadrature of the
ellipse's r(phi) (scipy.integrate.quad), never the package's own functions. Nodes are placed
equally spaced in arclength, as the IB places them (inverse of a 2^16-point cumulative
arclength; the nodes lie exactly on the curve, their spacing is uniform to ~1e-9).
The linear-in-phi interpolation this replaced reads |p_m| low by ~sinc^2(m pi / N): 0.82 of
the true value at m = N/4 (bench_extract.json), so the m = N/4 cases fail with it.
"""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from ibcheck.extract import max_extractable_mode, measure
from modes.geometry import modes_from_curve


def arclength_nodes(rfun, N: int, start: float = 0.0) -> tuple[np.ndarray, np.ndarray]:  # noqa: ANN001
    phi = np.linspace(0.0, 2.0 * np.pi, 2**16 + 1)
    r = rfun(phi)
    ds = np.hypot(np.diff(r * np.cos(phi)), np.diff(r * np.sin(phi)))
    s = np.concatenate([[0.0], np.cumsum(ds)])
    pj = np.interp(np.mod((np.arange(N) / N + start) * s[-1], s[-1]), s, phi)
    rj = rfun(pj)
    return rj * np.cos(pj), rj * np.sin(pj)


def single_mode(N: int, m: int, eps: float, th: float = 0.3):  # noqa: ANN201
    x, y = arclength_nodes(lambda p: 1 + eps * np.cos(m * (p - th)), N)
    R = math.sqrt(1 + eps**2 / 2)  # A = (1/2) int r^2 dphi = pi (1 + eps^2 / 2)
    return x, y, eps * math.sqrt(math.pi / 2) / R * np.exp(-1j * m * th), R


@pytest.mark.parametrize("N", [64, 128])
@pytest.mark.parametrize("frac", [0, 8, 4])  # m = 2, 3, 5, N/8, N/4
def test_single_mode_exact_shape(N: int, frac: int) -> None:
    # slope eps m = 0.1 (a wrinkle of 6 degrees). Measured (bench_extract.json): relative
    # error < 1e-8 for m <= N/8, 2.2e-4 at m = N/4 (N = 64: 1.9e-4); target 0.5 %.
    for m in [2, 3, 5] if frac == 0 else [N // frac]:
        x, y, exact, R = single_mode(N, m, 0.1 / m)
        p, R_meas, c = modes_from_curve(x, y, m)
        err = abs(p[m - 2] / exact - 1)
        assert err < (5e-3 if m > N // 8 else 1e-8), (m, err)
        # area of the smooth curve: measured within 8e-9 (m = N/4), 1e-15 below
        assert abs(R_meas / R - 1) < 1e-7 and abs(c[0]) < 1e-10 and abs(c[1]) < 1e-10
        others = np.delete(p, m - 2)  # the other modes are zero (to the slope's O(eps^2))
        assert np.max(np.abs(others), initial=0.0) < 0.05 * abs(exact)


@pytest.mark.parametrize("N", [64, 128])
def test_mode_at_the_extraction_cap(N: int) -> None:
    # ibcheck.extract.max_extractable_mode(N) = N/2 - 2: within 0.5 % there at slope 0.1
    # (measured 6.3e-4 for N = 64 and 128, ~0.04 slope^2 + 2.5e-5).
    m = max_extractable_mode(N)
    assert m == N // 2 - 2
    x, y, exact, _ = single_mode(N, m, 0.1 / m)
    p = modes_from_curve(x, y, m)[0]
    assert abs(p[m - 2] / exact - 1) < 5e-3


@pytest.mark.parametrize("ratio", [0.8, 0.4])
@pytest.mark.parametrize("N", [64, 128])
def test_ellipse_spectrum_from_nodes(ratio: float, N: int) -> None:
    # semi-axes a, b = ratio a, ab = 1 (R = 1, centroid 0): quadrature of its r(phi). Measured
    # worst relative error for m <= N/4 (|p_m| > 1e-9): 1.5e-8 (0.8) and 5.5e-5 (0.4).
    a = 1 / math.sqrt(ratio)
    b = ratio * a

    def rf(p):  # noqa: ANN001, ANN202
        return a * b / np.sqrt((b * np.cos(p)) ** 2 + (a * np.sin(p)) ** 2)

    x, y = arclength_nodes(rf, N, start=0.1)  # first node off the axis: a complex phase-free test
    M = N // 4
    p, R, c = modes_from_curve(x, y, M)
    assert abs(R - 1) < 1e-7 and math.hypot(*c) < 1e-10  # measured 3.7e-9 (0.4, N = 64)
    for m in range(2, M + 1):
        ref = 0.0
        if m % 2 == 0:
            ref = quad(lambda f, m=m: (rf(f) - 1) * math.cos(m * f), 0, 2 * math.pi, limit=400,
                       epsabs=1e-14)[0] / math.sqrt(2 * math.pi)  # fmt: skip
        assert abs(p[m - 2] - ref) <= 5e-3 * abs(ref) + 1e-12, (m, p[m - 2], ref)


def test_shift_orientation_and_start_node() -> None:
    # the same curve shifted, traversed clockwise and started at another node: same p_m;
    # the centroid is the shift (closed form: centroid 0 before the shift)
    N, m = 96, 7
    x, y, exact, R = single_mode(N, m, 0.01)
    xs, ys = np.roll(x[::-1], 13) + 0.3, np.roll(y[::-1], 13) - 0.2
    p, Rm, (cx, cy) = modes_from_curve(xs, ys, 12)
    assert abs(p[m - 2] / exact - 1) < 1e-10
    assert abs(Rm - R) < 1e-12 and abs(cx - 0.3) < 1e-12 and abs(cy + 0.2) < 1e-12


def test_bad_input() -> None:
    x, y, _, _ = single_mode(32, 3, 0.01)
    with pytest.raises(ValueError, match="M = 16"):
        modes_from_curve(x, y, 16)  # N/2 - 1 = 15 is the most N = 32 nodes represent
    with pytest.raises(ValueError, match="n_phi"):
        modes_from_curve(x, y, 8, n_phi=16)
    with pytest.raises(ValueError, match="x and y"):
        modes_from_curve(x, y[:-1], 8)
    with pytest.raises(ValueError, match="N = "):
        max_extractable_mode(4)


def test_measure_keeps_polygon_quantities() -> None:
    # ShapeInfo's area, R and centroid are the node polygon's (shoelace, written here); its
    # modes are the smooth curve's
    x, y, exact, _ = single_mode(64, 4, 0.02)
    x = x + 0.5
    info = measure(x, y, 16, dL=0.1, k_s=1.0)
    xs, ys = np.roll(x, -1), np.roll(y, -1)
    cr = x * ys - xs * y
    A = 0.5 * cr.sum()
    assert info.area == pytest.approx(A, rel=1e-14)
    assert info.R == pytest.approx(math.sqrt(A / math.pi), rel=1e-14)
    assert info.centroid[0] == pytest.approx(np.sum((x + xs) * cr) / (6 * A), rel=1e-12)
    assert abs(info.modes[2] / exact - 1) < 1e-8

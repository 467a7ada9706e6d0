"""bicheck's layer potentials against exact solutions written here (docs/bicheck.md 2): Kress's
weights on the log kernel, the single layer on a circle (closed form), the interior and
exterior Stokes identities on an off-centre ellipse with exact flows (a linear flow, Stokeslets
inside and outside with their stresses), the double layer's rigid-motion identities, an
independent adaptive quadrature of the single layer; spectral convergence in N."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate

from bicheck import stokes
from bicheck.geometry import Curve, diff, equal_arclength_nodes
from modes import geometry as mg


def _circle(N: int) -> Curve:
    a = 2 * np.pi * np.arange(N) / N
    return Curve(np.cos(a), np.sin(a))


def _ellipse(N: int, ratio: float = 0.5, shift=(0.3, -0.2)) -> Curve:
    x, y = equal_arclength_nodes(mg.ellipse_modes(ratio, 60), N)
    return Curve(x + shift[0], y + shift[1])


def _v(c: Curve, fx, fy) -> np.ndarray:  # noqa: ANN001
    return np.concatenate([np.broadcast_to(fx, c.N), np.broadcast_to(fy, c.N)])


@pytest.mark.parametrize("N", [16, 32])
def test_kress_weights_integrate_the_log_kernel_exactly(N):
    # int_0^{2pi} log(4 sin^2((t - tau)/2)) e^{ik tau} dtau = -2 pi e^{ikt} / |k| (k != 0),
    # 0 (k = 0)
    R = stokes.kress_weights(N)
    t = 2 * np.pi * np.arange(N) / N
    d = (np.arange(N)[:, None] - np.arange(N)[None, :]) % N
    W = R[d]
    for k in range(0, N // 2):
        exact = -2 * np.pi * np.cos(k * t) / k if k else np.zeros(N)
        assert np.allclose(W @ np.cos(k * t), exact, atol=1e-12), k


def test_single_layer_on_the_unit_circle_in_closed_form():
    # unit circle: -log|x - y| = -log|2 sin((a - b)/2)| has eigenvalues pi / |k| (k != 0), 0
    # (k = 0); r r^T / rho^2 = (1/2)[[1 - cos(a + b), -sin(a + b)], [-sin(a + b), 1 + cos(a + b)]]
    N = 32
    c = _circle(N)
    S = stokes.single_layer(c)
    a = 2 * np.pi * np.arange(N) / N
    rng = np.random.default_rng(3)
    for _ in range(3):
        k = int(rng.integers(-6, 7))
        ph = rng.uniform(0, 2 * np.pi)
        fx, fy = np.cos(k * a + ph), 0.4 * np.sin(k * a - ph)

        # the log part on each component
        def logpart(f, kk):  # noqa: ANN001, ANN202
            return (np.pi / abs(kk)) * f if kk else 0.0 * f

        ux = logpart(fx, k)
        uy = logpart(fy, k)
        # the smooth part: (1/2) int M(a + b) f(b) db by an exact trapezoid rule (degree < N)
        b = a
        cs, sn = np.cos(a[:, None] + b[None, :]), np.sin(a[:, None] + b[None, :])
        h = 2 * np.pi / N
        ux = ux + 0.5 * h * ((1 - cs) @ fx - sn @ fy)
        uy = uy + 0.5 * h * (-sn @ fx + (1 + cs) @ fy)
        exact = np.concatenate([ux, uy]) / (4 * np.pi)
        assert np.allclose(S @ _v(c, fx, fy), exact, atol=1e-13)
    # and the three classical cases: S[n] = 0, S[t] = t / 2, S[const] = const / 4
    assert np.allclose(S @ _v(c, c.nx, c.ny), 0, atol=1e-14)
    assert np.allclose(S @ _v(c, c.tx, c.ty), 0.5 * _v(c, c.tx, c.ty), atol=1e-14)
    assert np.allclose(S @ _v(c, 1.0, 0.0), 0.25 * _v(c, 1.0, 0.0), atol=1e-14)


def _stokeslet(x, y, x0, y0, g):  # noqa: ANN001, ANN202
    """2D Stokeslet of force g at (x0, y0), viscosity 1: u = (1/4pi)(-log rho g + r (r.g)/rho^2),
    stress sigma = -(1/pi) r r (r.g) / rho^4 (Pozrikidis 1992, section 7.2)."""
    rx, ry = x - x0, y - y0
    r2 = rx * rx + ry * ry
    rg = rx * g[0] + ry * g[1]
    ux = (-0.5 * np.log(r2) * g[0] + rx * rg / r2) / (4 * np.pi)
    uy = (-0.5 * np.log(r2) * g[1] + ry * rg / r2) / (4 * np.pi)
    k = -rg / (np.pi * r2 * r2)
    return ux, uy, (k * rx * rx, k * rx * ry, k * ry * ry)


def _traction(c, sig):  # noqa: ANN001, ANN202
    sxx, sxy, syy = sig
    return sxx * c.nx + sxy * c.ny, sxy * c.nx + syy * c.ny


def _identity_errors(N: int) -> list[float]:
    c = _ellipse(N)
    S, D = stokes.single_layer(c), stokes.double_layer(c)
    errs = []
    # a flow regular inside (viscosity 1): S[sigma n] - D[u] = u / 2 on the curve
    E = (0.7, 0.4)
    u = _v(c, E[0] * c.x + E[1] * c.y, E[1] * c.x - E[0] * c.y)
    f = _v(c, *_traction(c, (2 * E[0], 2 * E[1], -2 * E[0])))
    errs.append(np.abs(S @ f - D @ u - 0.5 * u).max())
    ux, uy, sig = _stokeslet(c.x, c.y, 2.5, 1.0, (0.3, -1.0))  # source outside: regular inside
    u, f = _v(c, ux, uy), _v(c, *_traction(c, sig))
    errs.append(np.abs(S @ f - D @ u - 0.5 * u).max())
    # a flow regular outside and decaying: -S[sigma n] + D[u] = u / 2 on the curve
    ux, uy, sig = _stokeslet(c.x, c.y, 0.45, -0.1, (1.0, 0.5))  # source inside
    u, f = _v(c, ux, uy), _v(c, *_traction(c, sig))
    errs.append(np.abs(-S @ f + D @ u - 0.5 * u).max())
    return errs


def test_stokes_identities_on_an_ellipse_converge_spectrally():
    e = np.array([_identity_errors(N) for N in (16, 32, 64, 128)])
    assert np.all(e[-1] < 1e-12), e
    # spectral (exponential in N): the gain of each doubling grows, unlike an algebraic order
    for j in range(e.shape[1]):
        g1, g2 = e[0, j] / e[1, j], e[1, j] / e[2, j]
        assert g1 > 10 and g2 > 3 * g1, e[:, j]


def test_double_layer_rigid_motions_and_the_single_layer_pressure_null_space():
    c = _ellipse(128)
    S, D = stokes.single_layer(c), stokes.double_layer(c)
    for u in (_v(c, 1.0, 0.0), _v(c, 0.0, 1.0), _v(c, -c.y, c.x)):
        assert np.abs(D @ u + 0.5 * u).max() < 1e-12  # D[rigid] = -rigid / 2 on the curve
    assert np.abs(S @ _v(c, c.nx, c.ny)).max() < 1e-12  # a constant pressure moves nothing


def test_single_layer_against_an_independent_adaptive_quadrature():
    N = 96
    c = _ellipse(N, ratio=0.6)
    a = 2 * np.pi * np.arange(N) / N
    fx, fy = np.cos(2 * a) + 0.3, np.sin(3 * a)
    S = stokes.single_layer(c)
    u = S @ _v(c, fx, fy)
    # the curve and the density as trigonometric interpolants, integrated by scipy's adaptive
    # quad with the point of the log singularity as a break point
    zc = np.fft.fft(c.x + 1j * c.y) / N
    fc = np.fft.fft(fx + 1j * fy) / N
    k = np.fft.fftfreq(N, 1 / N)
    k[N // 2] = 0.0
    keep = np.abs(np.fft.fftfreq(N, 1 / N)) < N / 2

    def ev(coef, t, d=0):  # noqa: ANN001, ANN202
        return np.sum(coef[keep] * (1j * k[keep]) ** d * np.exp(1j * k[keep] * t))

    for i in (0, 7, 20):
        zi = c.x[i] + 1j * c.y[i]

        def integrand(t, comp, zi=zi):  # noqa: ANN001, ANN202
            z = ev(zc, t)
            sp = abs(ev(zc, t, 1))
            r = zi - z
            rho2 = abs(r) ** 2
            f = ev(fc, t)
            rf = (r.real * f.real + r.imag * f.imag) / rho2
            val = -0.5 * math.log(rho2) * f + rf * r
            return (val.real if comp == 0 else val.imag) * sp / (4 * np.pi)

        for comp in (0, 1):
            v = integrate.quad(integrand, a[i] - np.pi, a[i] + np.pi, args=(comp,),
                               points=[a[i]], limit=400, epsabs=1e-13, epsrel=1e-13)[0]  # fmt: skip
            assert abs(v - u[comp * N + i]) < 1e-10, (i, comp, v, u[comp * N + i])


def test_geometry_derivatives_area_length_curvature_of_an_ellipse():
    # semi-axes a, b: area pi a b, curvature a b / (a^2 sin^2 + b^2 cos^2)^(3/2) at parameter t
    N = 64
    t = 2 * np.pi * np.arange(N) / N
    A, B = 1.3, 0.7
    c = Curve(A * np.cos(t), B * np.sin(t))
    assert abs(c.area - np.pi * A * B) < 1e-13
    H = A * B / (A**2 * np.sin(t) ** 2 + B**2 * np.cos(t) ** 2) ** 1.5
    assert np.abs(c.H - H).max() < 1e-10
    L = 4 * A * integrate.quad(lambda s: math.sqrt(1 - (1 - B**2 / A**2) * math.sin(s) ** 2),
                               0, np.pi / 2, epsabs=1e-14)[0]  # fmt: skip
    assert abs(c.length - L) < 1e-12
    assert np.allclose(diff(np.sin(3 * t)), 3 * np.cos(3 * t), atol=1e-12)


def test_the_direct_fft_calls_are_scipy_fft_bit_for_bit():
    """bicheck.geometry.rfft_rows / irfft_rows (pocketfft called without scipy.fft's dispatch)
    give scipy.fft.rfft / irfft's numbers exactly (bit patterns), rows of N = 64 .. 512."""
    import scipy.fft as sfft

    from bicheck.geometry import irfft_rows, rfft_rows

    rng = np.random.default_rng(3)
    for N in (64, 80, 256, 512):
        for rows in (1, 2, 4):
            x = rng.standard_normal((rows, N))
            F = rfft_rows(x)
            assert np.array_equal(F.view(np.int64), sfft.rfft(x, axis=-1).view(np.int64))
            G = F * (1j * np.arange(N // 2 + 1))
            ref = sfft.irfft(G, n=N, axis=-1)
            assert np.array_equal(irfft_rows(G, N).view(np.int64), ref.view(np.int64))

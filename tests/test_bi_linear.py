"""bicheck against exact solutions and the linear model in its own limit (docs/bicheck.md 3, 8).

The expected values are written here from theory (docs/model.md 3-4, re-derived in
docs/bicheck.md 3): the Helfrich force identity, an inextensible circle in extensional flow,
and three nearly circular problems -- the two-mode exchange (p_2, p_3 of amplitude a, no
flow), the steady state in extensional flow (sigma = (1 + lam) chi / |p_2| - 5/2) and the
turning rate of an inclined ellipse (d theta / dt = -chi / (2 |p_2|) at 45 degrees) -- whose
relative difference to linear theory must fall like a^2 (fitted slope), at lam = 0.2, 1, 5.
The linear rates are written out here (A_m, Gamma_m of docs/model.md 3), not taken from modes.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from bicheck.geometry import Curve, equal_arclength_nodes
from bicheck.system import StepSystem, helfrich_tension, membrane_force
from modes import geometry as mg

LAMS = (0.2, 1.0, 5.0)
AMPS = (0.03, 0.01, 0.003)


def _lin_rate(m: int, lam: float, sigma: float) -> float:
    """tau d p_m / dt = -(A_m sigma + Gamma_m) p_m (docs/model.md 3; thesis eq. 3.27)."""
    return m * (sigma + m * m - 1.5) / (2.0 * (1.0 + lam))


def _lin_tension(p: dict[int, complex], lam: float, chi: float) -> float:
    """sigma from d Delta / dt = 0 with Delta = sum (m^2 - 1) |p_m|^2 (docs/model.md 4)."""
    num = 3.0 * chi * p.get(2, 0.0).real
    den = 0.0
    for m, q in p.items():
        w = (m * m - 1.0) * abs(q) ** 2
        num -= w * m * (m * m - 1.5) / (2 * (1 + lam))
        den += w * m / (2 * (1 + lam))
    return num / den


def _instant(p: np.ndarray, lam: float, chi: float, N: int = 64):  # noqa: ANN202
    """Instantaneous dp/dt (by a centred difference of the measured modes along the velocity)
    and the mean Helfrich tension of the shape with modes p (docs/bicheck.md 3)."""
    x, y = equal_arclength_nodes(p, N)
    X = np.concatenate([x, y])
    s = StepSystem(N, lam, 1.0)
    v, sv = s.instant(X, (1 + lam) * chi / math.sqrt(2 * math.pi))
    c = Curve(x, y)
    M = p.size + 1
    eps = 1e-6
    pp = mg.modes_from_curve(x + eps * v[:N], y + eps * v[N:], M)[0]
    pm = mg.modes_from_curve(x - eps * v[:N], y - eps * v[N:], M)[0]
    return mg.modes_from_curve(x, y, M)[0], (pp - pm) / (2 * eps), c.mean(helfrich_tension(sv, c))


def _slope(a, d) -> float:  # noqa: ANN001
    return float(np.polyfit(np.log(a), np.log(d), 1)[0])


def test_veerapaneni_force_with_shifted_tension_is_the_helfrich_force():
    # -kappa X_ssss + ((sigma_H - 3/2 H^2) X_s)_s = (H_ss + H^3/2 - sigma_H H) n + sigma_H,s t
    x, y = equal_arclength_nodes(mg.ellipse_modes(0.6, 40), 128)
    c = Curve(x, y)
    a = 2 * np.pi * np.arange(128) / 128
    sh = 3.0 + np.cos(a) + 0.5 * np.sin(3 * a)
    sv = sh - 1.5 * c.H**2
    ds = c.ds
    fx = -ds(ds(ds(ds(x)))) + ds(sv * c.tx)
    fy = -ds(ds(ds(ds(y)))) + ds(sv * c.ty)
    hx, hy = membrane_force(c, sh)
    assert np.abs(fx - hx).max() < 1e-8 * np.abs(hx).max()
    assert np.abs(fy - hy).max() < 1e-8 * np.abs(hy).max()
    assert np.allclose(helfrich_tension(sv, c), sh)


@pytest.mark.parametrize("lam", LAMS)
def test_inextensible_circle_in_extensional_flow(lam):
    # docs/model.md 4: u_n = 2 gdot cos 2phi / (1 + lam), u_t = -gdot sin 2phi / (1 + lam)
    # (inextensible), tension mode -2 gdot cos 2phi; the mean tension of a circle is free
    N = 48
    a = 2 * np.pi * np.arange(N) / N
    X = np.concatenate([np.cos(a), np.sin(a)])
    s = StepSystem(N, lam, 1.0)
    A, rhs = s.assemble_instant(s.operators(X), X, 1.0)
    sol = np.linalg.lstsq(A, rhs, rcond=1e-12)[0]
    c = Curve(X[:N], X[N:])
    v = sol[: 2 * N]
    un = v[:N] * c.nx + v[N:] * c.ny
    ut = v[:N] * c.tx + v[N:] * c.ty
    assert np.abs(un - 2 * np.cos(2 * a) / (1 + lam)).max() < 1e-10
    assert np.abs(ut + np.sin(2 * a) / (1 + lam)).max() < 1e-10
    sh = helfrich_tension(sol[2 * N :], c)
    mode2 = 2 * np.mean(sh * np.cos(2 * a))
    assert abs(mode2 + 2.0) < 1e-10
    assert np.abs(sh - np.mean(sh) + 2 * np.cos(2 * a)).max() < 1e-10


@pytest.mark.parametrize("lam", LAMS)
def test_two_mode_exchange_rates_approach_linear_theory_like_a_squared(lam):
    d2, d3, ds = [], [], []
    for a in AMPS:
        p = np.zeros(9, complex)
        p[0], p[1] = a, a * np.exp(0.7j)
        q, dq, sig = _instant(p, lam, 0.0)
        s_lin = _lin_tension({2: q[0], 3: q[1]}, lam, 0.0)  # -6.5 for |p_2| = |p_3|
        d2.append(
            abs(dq[0] + _lin_rate(2, lam, s_lin) * q[0]) / abs(_lin_rate(2, lam, s_lin) * q[0])
        )
        d3.append(
            abs(dq[1] + _lin_rate(3, lam, s_lin) * q[1]) / abs(_lin_rate(3, lam, s_lin) * q[1])
        )
        ds.append(abs(sig - s_lin) / abs(s_lin))
    for d in (d2, d3, ds):
        assert 1.8 < _slope(AMPS, d) < 2.3, (d, _slope(AMPS, d))
    assert d2[-1] < 1e-3 and d3[-1] < 1e-3 and ds[-1] < 1e-4


@pytest.mark.parametrize("lam", LAMS)
def test_steady_extensional_flow_tension_approaches_the_linear_law_like_a_squared(lam):
    # all excess in p_2 = a (aligned): linear steady state, sigma = (1 + lam) chi / a - 5/2
    dsig, drate = [], []
    for a in AMPS:
        chi = 8.0 * a  # so that the linear sigma is O(1): 8 (1 + lam) - 5/2
        p = np.zeros(9, complex)
        p[0] = a
        q, dq, sig = _instant(p, lam, chi)
        s_lin = (1 + lam) * chi / abs(q[0]) - 2.5
        dsig.append(abs(sig - s_lin) / abs(s_lin))
        drate.append(abs(dq[0]) / chi)  # steady: d p_2 / dt = 0 at linear order
    assert 1.8 < _slope(AMPS, dsig) < 2.3, dsig
    assert 1.8 < _slope(AMPS, drate) < 2.3, drate
    assert dsig[-1] < 1e-4


@pytest.mark.parametrize("lam", LAMS)
def test_turning_rate_of_an_inclined_ellipse_approaches_linear_theory_like_a_squared(lam):
    # p_2 = a e^{-2 i theta}, theta = 45 deg: linear sigma = -5/2, rate_2 = 0, d p_2/dt = chi,
    # so d theta / dt = -chi / (2 |p_2|)
    dth = []
    for a in AMPS:
        chi = 5.0 * a
        p = np.zeros(9, complex)
        p[0] = a * np.exp(-2j * math.pi / 4)
        q, dq, _ = _instant(p, lam, chi)
        rate = -0.5 * (np.conj(q[0]) * dq[0]).imag / abs(q[0]) ** 2  # d(-arg p_2 / 2)/dt
        lin = -chi / (2 * abs(q[0]))
        dth.append(abs(rate - lin) / abs(lin))
    assert 1.8 < _slope(AMPS, dth) < 2.3, dth
    assert dth[-1] < 1e-4


@pytest.mark.parametrize("lam", [0.1, 10.0])
def test_viscosity_ratio_only_rescales_time_in_the_small_amplitude_limit(lam):
    # docs/model.md 3-4 (issue 18 item 6): at a fixed strain rate gdot, every linear rate and
    # the flow forcing scale with 1 / s, s = (1 + lam) / 2, and the tension does not change: so
    # s dp/dt at lam equals dp/dt at lam = 1, sigma equal. bicheck's departure (the double
    # layer's nonlinear part, docs/bicheck.md 2.3) must vanish with the amplitude, at least
    # like a (the first nonlinear order; measured: faster, docs/bicheck.md 11)
    s = 0.5 * (1 + lam)
    amps = (0.1, 0.03, 0.01)
    dv, ds = [], []
    for a in amps:
        p = np.zeros(11, dtype=complex)
        p[0], p[1] = a, a * np.exp(0.7j)
        _, d1, s1 = _instant(p, 1.0, a, N=48)
        _, dl, sl = _instant(p, lam, a / s, N=48)  # chi = a / s: the same gdot
        dv.append(np.abs(s * dl - d1).max() / np.abs(d1).max())
        ds.append(abs(sl - s1) / abs(s1))
    assert _slope(amps, dv) >= 1.0, dv
    assert _slope(amps, ds) >= 1.0, ds
    assert dv[-1] < 1e-4 and ds[-1] < 1e-4, (dv, ds)

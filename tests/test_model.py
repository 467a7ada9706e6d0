"""Physics of the mode model: exact relaxation rates, steady state under flow, tension."""

import math

import numpy as np
import pytest

import modes
from modes.geometry import excess_length


def _rate(m: int, sigma: float, lam: float) -> float:
    # docs/model.md section 3, written out independently of modes.model
    return m * (m * m - 1.5 + sigma) / (2 * (1 + lam))


@pytest.mark.parametrize("lam", [1.0, 0.0, 4.0])
def test_fixed_tension_relaxation_is_exact_exponential(lam):
    """Without flow and at fixed tension every mode decays as exp(-rate_m t)."""
    s0 = 3.0
    p0 = np.zeros(7, complex)
    p0[[0, 1, 4]] = [1e-3, 2e-3j, -5e-4 + 5e-4j]
    sc = modes.Scene(params=modes.ModelParams(lam=lam, tension=s0),
                     shape=modes.FromArray(values=tuple(p0)), M=8, t_end=0.05)  # fmt: skip
    r = modes.simulate(sc, "rk4", 1e-5, save_every=500)
    for m in (2, 3, 6):
        exact = p0[m - 2] * np.exp(-_rate(m, s0, lam) * r.t)
        assert np.max(np.abs(r.mode(m) - exact)) < 1e-12


def test_constrained_relaxation_follows_rate_of_sigma():
    """With the length constraint, ln|p_m|(t) - ln|p_m|(0) = -int rate_m(sigma(t)) dt for the
    sigma(t) the run reports (two modes exchanging their excess length)."""
    p0 = np.zeros(5, complex)
    p0[0], p0[2] = 0.01, 0.004
    sc = modes.Scene(shape=modes.FromArray(values=tuple(p0)), M=6, t_end=1.5)
    r = modes.simulate(sc, "rk4", 1e-4, save_every=10)
    assert r.success
    from scipy.integrate import cumulative_trapezoid

    for m in (2, 4):
        lhs = np.log(np.abs(r.mode(m)) / abs(p0[m - 2]))
        rhs = -cumulative_trapezoid(_rate(m, r.sigma, 1.0), r.t, initial=0.0)
        assert np.max(np.abs(lhs - rhs)) < 1e-5
    # and the constraint holds
    assert r.delta_drift < 1e-9
    # the final tension is the one that stops p_2 (its rate vanishes: sigma -> 3/2 - 4)
    assert abs(r.sigma[-1] - (1.5 - 4)) < 1e-4


@pytest.mark.parametrize("lam,chi", [(1.0, 3.0), (0.5, 10.0), (3.0, 1.0)])
def test_steady_state_tension_under_steady_flow(lam, chi):
    """All excess in p_2 aligned with the flow stays put, with sigma = (1+lam) chi/|p_2| - 5/2."""
    delta = 0.06
    sc = modes.Scene(params=modes.ModelParams(lam=lam), shape=modes.ExcessInP2(delta=delta),
                     flow=modes.Steady(chi=chi), M=12, t_end=0.5)  # fmt: skip
    r = modes.simulate(sc, "rk2", 1e-4, save_every=100)
    p2 = math.sqrt(delta / 3)
    expected = (1 + lam) * chi / p2 - 2.5
    assert np.allclose(r.sigma, expected, rtol=1e-10)
    assert np.allclose(np.abs(r.mode(2)), p2, rtol=1e-10)


def test_tension_formula_three_chi():
    """sigma = (3 chi Re p_2 - sum (m^2-1) Gamma_m |p_m|^2) / sum (m^2-1) A_m |p_m|^2."""
    rng = np.random.default_rng(0)
    p = (rng.standard_normal(9) + 1j * rng.standard_normal(9)) * 0.01
    chi, lam = 2.5, 0.7
    m = np.arange(2, 11)
    num = 3 * chi * p[0].real - np.sum(
        (m**2 - 1) * m * (m**2 - 1.5) / (2 * (1 + lam)) * abs(p) ** 2
    )
    den = np.sum((m**2 - 1) * m / (2 * (1 + lam)) * abs(p) ** 2)
    assert abs(modes.model.tension(p, chi, lam) - num / den) < 1e-9 * abs(num / den)
    # and it makes d Delta/dt vanish: d/dt sum (m^2-1)|p|^2 = 2 Re sum (m^2-1) conj(p) f
    sig = num / den
    f = -(m * (m**2 - 1.5 + sig) / (2 * (1 + lam))) * p
    f[0] += chi
    assert abs(np.sum((m**2 - 1) * (np.conj(p) * f).real)) < 1e-12


def test_reversal_drives_tension_negative_and_grows_unstable_band():
    """After a reversal from the steady state, sigma ~ -(1+lam) chi/|p_2| - 5/2 and modes
    in the band m^2 < 3/2 - sigma grow, the others decay (docs/model.md 4)."""
    delta, chi = 0.06, 20.0
    p2 = math.sqrt(delta / 3)
    sc = modes.Scene(shape=modes.ExcessInP2(delta=delta, seed_amplitude=1e-7),
                     flow=modes.Reversal(chi=chi, t0=0.0), M=40, t_end=2e-4)  # fmt: skip
    r = modes.simulate(sc, "rk4", 2e-6, save_every=1)
    assert r.success
    predicted = -2 * chi / p2 - 2.5
    assert abs(r.sigma[1] - predicted) < 0.05 * abs(predicted)
    band = modes.model.unstable_band(float(r.sigma[1]), 40)
    grew = np.abs(r.p[5]) > np.abs(r.p[0])
    m = r.m
    assert np.all(grew[np.isin(m, band[1:])])  # every unstable mode but p_2 grows
    assert not np.any(grew[m > band[-1] + 1])  # every stable mode above the band decays


def test_excess_length_conserved_by_constraint():
    sc = modes.default_scene().replace(noise=False, M=32)
    r = modes.simulate(sc, "rk4", 2e-6, save_every=50)
    assert r.success
    assert np.max(np.abs(r.delta - excess_length(r.p[0]))) < 1e-10

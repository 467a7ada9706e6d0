"""Diagnostics: m* (thesis 3.2), t*, inclination (3.34-3.35), tension-peak periods."""

import math

import numpy as np

import modes
from modes import diagnostics as d


def test_dominant_mode_formula_and_floor():
    p = np.zeros(9, complex)  # m = 2..10
    p[0], p[4], p[8] = 0.01, 0.02j, 1e-6  # m = 2, 6 and 10 (below the floor)
    expect = (2 * 1e-4 + 6 * 4e-4) / (1e-4 + 4e-4)  # m = 10 excluded: N0 = 6
    assert math.isclose(d.dominant_mode(p, floor=1e-5), expect, rel_tol=1e-12)
    with_10 = (2 * 1e-4 + 6 * 4e-4 + 10 * 1e-12) / (1e-4 + 4e-4 + 1e-12)
    assert math.isclose(d.dominant_mode(p, floor=1e-7), with_10, rel_tol=1e-12)
    assert np.isnan(d.dominant_mode(np.zeros(4, complex)))


def test_t_star_is_min_p2_after_reversal():
    t = np.linspace(0, 1, 101)
    p = np.zeros((101, 3), complex)
    p[:, 0] = np.abs(t - 0.7) + 0.1 * (t < 0.2)  # a smaller value before the reversal
    ts, i = d.t_star(t, p, 0.3)
    assert math.isclose(ts, 0.7) and i == 70


def test_inclination_follows_p2_phase():
    """p_2 = |p_2| e^{-2 i theta} is an ellipse whose major axis is at theta."""
    for theta in (0.0, 0.3, -0.6, math.pi / 4):
        p = np.zeros(7, complex)
        p[0] = 0.1 * np.exp(-2j * theta)
        assert abs(d.inclination(p) - theta) < 1e-9


def test_tension_peak_periods():
    t = np.linspace(0, 10, 5001)
    sig = 100 * np.sin(2 * np.pi * t / 1.7) ** 3 + np.random.default_rng(0).normal(0, 1, t.size)
    per = d.tension_peak_periods(t, sig)
    assert per.size >= 4 and np.allclose(per, 1.7, atol=0.04)
    assert abs(np.mean(per) - 1.7) < 0.01


def test_summarize_reversal_run():
    """Reversed at t = 0 (a steady phase first would damp the 1e-6 seeds to round-off)."""
    sc = modes.Scene(shape=modes.ExcessInP2(delta=0.06, seed_amplitude=1e-6),
                     flow=modes.Reversal(chi=50.0, t0=0.0), M=32, t_end=0.01)  # fmt: skip
    r = modes.simulate(sc, "rk4", 2e-6, save_every=5)
    s = d.summarize(r)
    assert s.t_reversal == 0.0 and s.t_star > 0
    assert s.min_sigma < -2 * 50 / math.sqrt(0.02) * 0.9  # ~ -(1+lam) chi/|p_2| - 5/2
    assert 5 < s.m_star_at_t_star < 32

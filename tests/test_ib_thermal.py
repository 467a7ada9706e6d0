"""Thermal fluctuations: the Odijk filament (small size) and equipartition (slow, with a
short default-suite sibling).

Equipartition: the slow test runs 40 tau (m = 3..8 against Theta / E_m). Its default-suite
sibling `test_equipartition_high_modes_short_run` runs the same scene and grid for 1.5 tau
(12-30 s): the low modes are not equilibrated by then (p_2 gives up the initial excess at
a rate ~ (1/2)(5/2 + sigma) per tau, and the run-mean spring tension was -1.1 to +3.7 over
t in [0.5, 1.5] for seeds 1-5 against 13.6 over [2, 40]), so it tests only the modes m = 6..12,
which decorrelate in ~0.01 tau and are in equilibrium at the run's own tension, against the
polygon's discrete mode energy (the continuum E_m is 6-26 % off there at N = 64). A smaller
grid cannot replace it: at n = 20, N = 32, box 5 (h = R/4, the coarsest the kernel allows;
10 s for 5 tau) the polygon's node-scale softness biases m >= 5 by +34 % to +75 % (ratios
0.86, 0.95, 1.43, 1.34, 1.75 for m = 3..7 against the continuum E_m), and against the
discrete symbol (N/pi) sin(m pi / N), no small correction there, they are still 0.81-1.26 at
block standard errors of 12-30 %: the test would check the discretization, not
equipartition. Numbers: python benchmarks/ib_thermal_short.py --small
(results/ib_thermal_short.json).

Full curves: python benchmarks/ib_thermal.py (docs/ibcheck.md, "Thermal checks")."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from ibcheck import simulate
from ibcheck.filament import simulate_filament
from modes.scene import ExcessInP2, ModelParams, Scene


def test_filament_prefers_c_quarter() -> None:
    # 2D: one transverse direction, Odijk's constant c = 1/4 (docs/model.md "The filament
    # test"), predicted deficit L0 c Theta / sqrt(F) = 0.02 (c = 1/4) or 0.04 (c = 1/2).
    # One seed, t in [0.3, 2]: measured 0.0163. The std of the mean from spring and bending
    # fluctuations over ~15 slow relaxation times is ~0.003; the test (closer to 0.02 than to
    # 0.04, i.e. below 0.03) has a margin of about 4 standard errors.
    r = simulate_filament(Ns=20, L0=2.0, F=25.0, theta=0.2, n=32, box=4.0, dt=1e-4, t_end=2.0)
    d = r.L_hook - r.mean_length
    assert abs(d - r.odijk_deficit(0.25)) < abs(d - r.odijk_deficit(0.5))
    assert d > 0.0
    # the extensible-chain prediction (docs/ibcheck.md 6: equipartition sum of the 20-segment
    # chain, (F/lambda_L) <phi^2> per segment and the entropic stretch kT / (lambda_L dL)):
    # 0.0198; within 0.005 (~3 standard errors of a 2 tau run)
    Ns, ds, k = 20, 0.1, 2e4
    K = np.diag(np.full(Ns, 25.0 * ds))
    for i in range(Ns - 1):
        K[i : i + 2, i : i + 2] += np.array([[1, -1], [-1, 1]]) / ds
    chain = 0.5 * ds * 0.2 * np.trace(np.linalg.inv(K))
    full = chain * (1 + 2 * 25.0 / (k * ds)) - Ns * 0.2 / (k * ds)
    assert abs(d - full) < 0.005


def test_filament_without_noise_is_hookean() -> None:
    r = simulate_filament(Ns=20, theta=0.0, n=32, box=4.0, dt=1e-4, t_end=0.05, t_burn=0.0)
    assert abs(r.mean_length - r.L_hook) < 1e-9


def test_filament_bad_input() -> None:
    with pytest.raises(ValueError, match="Ns"):
        simulate_filament(Ns=2)
    with pytest.raises(ValueError, match="F"):
        simulate_filament(F=float("nan"))
    with pytest.raises(ValueError, match="box"):
        simulate_filament(box=2.1, n=16)


@pytest.mark.slow
def test_equipartition_m3_to_8() -> None:
    # <|p_m|^2> = Theta / E_m(sigma_bar) within 10 % for m = 3..8, sigma_bar from the mean
    # field Delta_band = sum_{m=2}^{12} (m^2 - 1) Theta / E_m(sigma_bar) with the measured
    # Delta_band = sum (m^2 - 1) <|p_m|^2> (measured ratios 0.97-1.02, sigma_bar = 11.4); and
    # with sigma the measured spring tension (13.6: ratios 1.01-1.09). 40 tau, decorrelation
    # ~0.1 tau (m = 3): block stderr 5-12 % (m = 3) down to 4 % (m = 8).
    # ib_thermal.json. The polygon's L/R - 2 pi is no substitute for Delta_band: it also holds
    # node-scale modes whose discrete energies are far below E_m (sigma_bar = 1.6 from it).
    th, M = 0.01, 12
    sc = Scene(
        params=ModelParams(theta=th), shape=ExcessInP2(delta=0.006), noise=True, t_end=40.0, M=M
    )
    r = simulate(sc, n=32, N=64, box=4.0, save_every=20, seed=1, M=M)
    sel = r.t >= 2.0
    P = np.mean(np.abs(r.modes[sel]) ** 2, axis=0)
    s = float(np.mean(r.tension[sel]))
    m = np.arange(2, M + 1)
    ratio = P / (th / ((m * m - 1) * (m * m - 1.5 + s)))
    assert np.all(np.abs(ratio[1:7] - 1) < 0.15), ratio
    dband = float(np.sum((m * m - 1) * P))
    sbar = brentq(lambda x: float(np.sum(th / (m * m - 1.5 + x)) - dband), -2.49, 1e4)
    ratio = P / (th / ((m * m - 1) * (m * m - 1.5 + sbar)))
    assert np.all(np.abs(ratio[1:7] - 1) < 0.10), ratio
    assert math.isfinite(s)


def test_equipartition_high_modes_short_run() -> None:
    """The default-suite sibling of test_equipartition_m3_to_8 (module docstring): the same
    scene (Theta = 0.01, Delta = 0.006 in p_2) and grid (n = 32, N = 64, box 4, the default
    dt = 0.5 dt_stable = 2.2e-4, 6879 steps), 1.5 tau, seed 1, saves every 10 steps, averages
    over t in [0.5, 1.5] (459 frames). Reference, written here: <|p_m|^2> = Theta / E_m^h,
    E_m^h = (m_h^2 - 1)(m_h^2 - 3/2 + sigma) with the polygon's discrete symbol
    m_h = (N / pi) sin(m pi / N) in place of m (docs/ibcheck.md 6: the node-scale softness
    that the continuum E_m of docs/model.md 5 misses by 6-26 % at m = 6..12 for N = 64), sigma
    the mean spring tension over the same frames. Modes m = 6..12 relax at (m/4)(m^2 - 3/2 +
    sigma) = 53 .. 430 per tau, so the 1 tau window holds ~50-430 independent samples each
    (block standard errors 9-19 % per mode). Measured mean ratio over m = 6..12, seeds 1-5:
    0.914, 0.879, 1.021, 0.994, 1.062 (mean 0.974, standard deviation 0.075; against the
    continuum E_m: 1.05, 1.02, 1.17, 1.14, 1.22). Asserted for seed 1: that mean within 20 %
    of 1 (2.7 standard deviations of a single run; a noise variance off by 25 % or more, e.g.
    a factor 2 from an Ito/Stratonovich or kT slip, fails), every mode within 45 % (a gross
    check: ~3 per-mode SE). 12-30 s on the 2-core machine (results/ib_thermal_short.json,
    `python benchmarks/ib_thermal_short.py`)."""
    th, M, N = 0.01, 12, 64
    sc = Scene(
        params=ModelParams(theta=th), shape=ExcessInP2(delta=0.006), noise=True, t_end=1.5, M=M
    )
    r = simulate(sc, n=32, N=N, box=4.0, save_every=10, seed=1, M=M)
    assert r.ok
    sel = r.t >= 0.5
    assert int(sel.sum()) >= 400
    P = np.mean(np.abs(r.modes[sel]) ** 2, axis=0)
    s = float(np.mean(r.tension[sel]))
    m = np.arange(2, M + 1)
    mh2 = ((N / math.pi) * np.sin(m * math.pi / N)) ** 2
    ratio = (P / (th / ((mh2 - 1) * (mh2 - 1.5 + s))))[4:]  # m = 6..12
    assert abs(float(np.mean(ratio)) - 1) < 0.20, ratio
    assert np.all(np.abs(ratio - 1) < 0.45), ratio

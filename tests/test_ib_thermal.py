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
    # The settings before issue 20 (LEGACY: grid draw, area not held), with which the numbers
    # above were measured: the area then drifts (+0.6 % over 40 tau, docs/ibcheck.md 4b) and
    # the tension with it. With the default area projection the tension stays at ~0.4
    # (springs) / 1.5 (mean field) and the low modes need 200 tau: that check is
    # benchmarks/ib_thermal_long.py (docs/ibcheck.md 3c, "Long runs"), not this test.
    from ibcheck.setup import LEGACY

    th, M = 0.01, 12
    sc = Scene(
        params=ModelParams(theta=th), shape=ExcessInP2(delta=0.006), noise=True, t_end=40.0, M=M
    )
    r = simulate(sc, n=32, N=64, box=4.0, save_every=20, seed=1, M=M, **LEGACY)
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


# --------------------------------------------------------------------------------------------
# The area under the stochastic step (issue 20; docs/ibcheck.md 4b)
# --------------------------------------------------------------------------------------------
def _phi4(r: np.ndarray) -> np.ndarray:
    """Peskin's 4-point function (thesis eq. 2.22), written here."""
    r = np.abs(r)
    out = np.zeros_like(r)
    a = r <= 1
    b = (r > 1) & (r <= 2)
    out[a] = (3 - 2 * r[a] + np.sqrt(np.maximum(1 + 4 * r[a] - 4 * r[a] ** 2, 0))) / 8
    out[b] = (5 - 2 * r[b] - np.sqrt(np.maximum(-7 + 12 * r[b] - 4 * r[b] ** 2, 0))) / 8
    return out


def _ib_mobility(X: np.ndarray, Y: np.ndarray, n: int, L: float) -> np.ndarray:
    """The IB mobility M = J G S (2N x 2N, unknowns (x_0..x_{N-1}, y_0..)) written here: the
    4-point kernel on the periodic n x n grid and the spectral Stokes symbol P / k^2 (eta =
    1, k = 0 dropped), column by column with numpy FFTs (docs/ibcheck.md 1-2)."""
    h = L / n
    g = np.arange(n) * h
    N = X.size

    def weights(P: np.ndarray) -> np.ndarray:  # (N, n): phi((g - P) / h) on the torus
        d = (g[None, :] - P[:, None] + 0.5 * L) % L - 0.5 * L
        return _phi4(d / h)

    wx, wy = weights(X), weights(Y)
    k = 2 * np.pi * np.fft.fftfreq(n, d=h)
    KX, KY = np.meshgrid(k, k, indexing="ij")
    k2 = KX**2 + KY**2
    k2[0, 0] = 1.0
    inv = 1.0 / k2
    inv[0, 0] = 0.0
    gxx, gxy, gyy = (1 - KX * KX / k2) * inv, -KX * KY / k2 * inv, (1 - KY * KY / k2) * inv
    M = np.empty((2 * N, 2 * N))
    for j in range(N):
        f = np.einsum("i,j->ij", wx[j], wy[j]) / h**2  # spread of a unit force at node j
        fh = np.fft.fft2(f)
        for comp in range(2):
            ux = np.fft.ifft2((gxx if comp == 0 else gxy) * fh).real
            uy = np.fft.ifft2((gxy if comp == 0 else gyy) * fh).real
            col = np.r_[np.einsum("ki,ij,kj->k", wx, ux, wy), np.einsum("ki,ij,kj->k", wx, uy, wy)]
            M[:, comp * N + j] = col
    return 0.5 * (M + M.T)


def test_trap_area_drift_is_the_predicted_time_step_bias_and_is_removed() -> None:
    """docs/ibcheck.md 4b. The polygon's area A is quadratic in the nodes, so a step changes it
    by grad A(Xbar) . dX exactly (Xbar the step's midpoint), while the continuous IB changes it
    only by its leakage (the flux of J u through the polygon, for every grid field u). The
    implicit trapezoidal rule evaluates its velocities at X and X_new, not at Xbar, and with
    noise that gives the per-tau bias b = (kT dt / 2) tr(H A (I + dt A / 2)^{-1} M) / A0
    (H the area Hessian, M the mobility, A = M K, K the stiffness; derivation in 4b), computed
    here from M, K, H written out in the test at the state of t = 0.3. Thermal scene
    (Theta = 0.01, n = 32, N = 64, box 4), trap at 3x the explicit stable step (dt = 1.3e-3),
    seed 2, t in [0.3, 1.0]. Measured (benchmarks/ib_area_drift.py): b = 7.6e-4 per tau
    predicted, 6.1-6.4e-4 measured; the IB's leakage adds a random walk of rms
    s = sqrt(2 kT grad A . M grad A T) / A0 = 1.2e-4 over 0.7 tau. Asserted: without the
    correction (area_correction="none", the step before issue 20) the drift exceeds the bound
    3 s and is within 3 s + 30 % of b T (the stage solves use the approximate stiffness C H_+,
    not M K); with "flux" (the time-step bias projected out) it is within 3 s; with the default
    "area" the area stays at A0 to 1e-12."""
    th, M = 0.01, 12
    sc = Scene(params=ModelParams(theta=th), shape=ExcessInP2(delta=0.006), noise=True,
               t_end=1.0, M=M)  # fmt: skip
    base = dict(n=32, N=64, box=4.0, seed=2, M=M, scheme="trap", save_every=1)
    dts = simulate(sc.replace(t_end=1e-9), n=32, N=64, box=4.0, dt=1e-9).info["dt_stable"]
    dt = 3.0 * dts
    runs = {c: simulate(sc, **base, dt=dt, area_correction=c) for c in ("none", "flux", "area")}
    r = runs["none"]
    assert r.ok, r.message
    i0 = int(np.argmin(np.abs(r.t - 0.3)))
    X, Y = r.X[i0], r.Y[i0]
    N = X.size
    A0 = float(r.area[0])
    # the stiffness K: central differences of the nodal forces of the run's springs + bending
    from ibcheck.membrane import membrane_forces

    dL, k_s = r.info["dL"], r.info["k_spring"]
    K = np.empty((2 * N, 2 * N))
    eps = 1e-7
    for j in range(2 * N):
        d = np.zeros(2 * N)
        d[j] = eps
        fp = np.r_[membrane_forces(X + d[:N], Y + d[N:], dL, k_s, 1.0, True)]
        fm = np.r_[membrane_forces(X - d[:N], Y - d[N:], dL, k_s, 1.0, True)]
        K[:, j] = -(fp - fm) / (2 * eps)
    K = 0.5 * (K + K.T)
    Mob = _ib_mobility(X, Y, 32, 4.0)
    H = np.zeros((2 * N, 2 * N))
    for i in range(N):
        H[i, N + (i + 1) % N] += 0.5
        H[i, N + (i - 1) % N] -= 0.5
    H = H + H.T
    A = Mob @ K
    dt_run = r.info["dt"]
    R = np.linalg.inv(np.eye(2 * N) + 0.5 * dt_run * A)
    b = 0.5 * th * dt_run * float(np.trace(H @ A @ R @ Mob)) / A0
    gA = H @ np.r_[X, Y]
    T = float(r.t[-1] - r.t[i0])
    s = math.sqrt(2 * th * float(gA @ Mob @ gA) * T) / A0
    assert 5e-4 < b < 1.2e-3 and s < 2.5e-4, (b, s)
    drift = {c: float(v.area[-1] - v.area[i0]) / A0 for c, v in runs.items()}
    assert drift["none"] > 3 * s, (drift, b * T, s)
    assert abs(drift["none"] - b * T) < 3 * s + 0.3 * b * T, (drift, b * T, s)
    assert abs(drift["flux"]) < 3 * s, (drift, s)
    assert np.max(np.abs(runs["area"].area / A0 - 1)) < 1e-12

"""Stochastic validation of the mode model's noisy schemes (docs/stochastic.md).

Every expected number here comes from an independent formula written in this file (numpy, from
docs/model.md), never from the code under test. Statistical tolerances are computed from the
sample size: the effective number of samples is n / tau_int with tau_int the integrated
autocorrelation time (Sokal's automatic window, estimated from the data), and the assertions
allow 4 standard errors (about 1 false failure in 16 000 per comparison) unless stated.
Sample sizes and tolerances are given in each test's docstring.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import modes
from modes import noise

LAM = 1.0


# --------------------------------------------------------------------------------------------
# independent formulas (docs/model.md sections 3-5), written here and not imported
# --------------------------------------------------------------------------------------------
def m_of(M: int) -> np.ndarray:
    return np.arange(2, M + 1, dtype=float)


def A_m(M: int) -> np.ndarray:
    return m_of(M) / (2 * (1 + LAM))


def Gamma_m(M: int) -> np.ndarray:
    m = m_of(M)
    return m * (m * m - 1.5) / (2 * (1 + LAM))


def E_m(M: int, sigma: float | np.ndarray) -> np.ndarray:
    m = m_of(M)
    return (m * m - 1) * (m * m - 1.5 + np.asarray(sigma, dtype=float)[..., None])


def w_m(M: int) -> np.ndarray:
    return m_of(M) ** 2 - 1


def noise_var_real(M: int, theta: float) -> np.ndarray:
    """Variance per unit time of each real component of b_m dW_m: b^2 / 2 = beta_m Theta."""
    m = m_of(M)
    return m / (2 * (1 + LAM) * (m * m - 1)) * theta


def iat(x: np.ndarray) -> float:
    """Integrated autocorrelation time of series x, shape (n_realizations, n_t): pooled
    autocorrelation about the grand mean, Sokal's window (smallest W with W >= 5 tau(W))."""
    x = np.asarray(x, dtype=float)
    x = x - x.mean()
    var = float(np.mean(x * x))
    n = x.shape[1]
    tau = 1.0
    for k in range(1, n):
        rho = float(np.mean(x[:, k:] * x[:, :-k])) / var
        tau += 2.0 * rho
        if k >= 5.0 * tau:
            break
    return max(tau, 1.0)


def mean_and_se(x: np.ndarray) -> tuple[float, float, float]:
    """(mean, standard error from n_eff = n / tau_int, tau_int) of x (n_real, n_t)."""
    tau = iat(x)
    n_eff = x.size / tau
    return float(x.mean()), float(x.std() / math.sqrt(n_eff)), tau


def fit_order(dts: list[float], errs: list[float]) -> float:
    return float(np.polyfit(np.log(dts), np.log(errs), 1)[0])


# --------------------------------------------------------------------------------------------
# 5. exponential-OU scheme: exact stationary variance at fixed tension, exact constraint
# --------------------------------------------------------------------------------------------
S0 = 5.0


def _fixed_scene(M: int = 16, theta: float = 0.1, t_end: float = 1.0) -> modes.Scene:
    return modes.Scene(
        params=modes.ModelParams(lam=LAM, theta=theta, tension=S0),
        shape=modes.ExcessInP2(delta=0.01),
        flow=modes.Steady(chi=0.0),
        M=M,
        t_end=t_end,
        noise=True,
    )


def _explicit_limit(M: int, sigma: float) -> float:
    return 2.0 / float(np.max(A_m(M) * sigma + Gamma_m(M)))


@pytest.mark.parametrize(("factor", "n_steps"), [(0.5, 400_000), (100.0, 40_000)])
def test_expou_stationary_variance_exact_fixed_tension(factor: float, n_steps: int) -> None:
    """Fixed tension s0 = 5, M = 16, Theta = 0.1, no flow: each mode is an Ornstein-Uhlenbeck
    process with <|p_m|^2> = Theta / E_m(s0). expou's increment is the exact OU transition, so
    the stationary variance is exact at any dt. dt = 0.5x and 100x the explicit limit
    2 / max_m(A_m s0 + Gamma_m); n_steps = 400 000 and 40 000, the first 1/10 discarded,
    every step kept. Assertion per mode: |mean|p_m|^2 E_m / Theta - 1| < 4 SE, SE from n_eff
    = n / tau_int (tau_int measured); additionally the SE must be < 3 % so the test has teeth."""
    M, theta = 16, 0.1
    dt = factor * _explicit_limit(M, S0)
    scene = _fixed_scene(M, theta, t_end=n_steps * dt)
    r = modes.simulate(scene, "expou", dt, seed=5)
    assert r.status == 0
    a2 = np.abs(r.p[n_steps // 10 :]) ** 2 * E_m(M, S0) / theta
    for k in range(M - 1):
        mean, se, _ = mean_and_se(a2[None, :, k])
        assert se < 0.03
        assert abs(mean - 1.0) < 4 * se, f"m={k + 2}: ratio {mean:.4f} +- {se:.4f}"


def test_expou_conserves_constraint_to_roundoff() -> None:
    """Constraint tension, noise on (M = 24, Theta = 0.05, Delta = 0.05), 20 000 steps at 20x
    the explicit limit: the tension projection holds Delta to |Delta - Delta0| / Delta0 < 1e-12
    at every saved step."""
    M, delta = 24, 0.05
    scene = modes.Scene(
        params=modes.ModelParams(lam=LAM, theta=0.05),
        shape=modes.Equilibrium(delta=delta),
        flow=modes.Steady(chi=2.0),
        M=M,
        t_end=1.0,
        noise=True,
    )
    dt = 20 * _explicit_limit(M, 0.0)
    scene = scene.replace(t_end=20_000 * dt)
    r = modes.simulate(scene, "expou", dt, seed=9)
    assert r.status == 0
    d = np.sum(w_m(M) * np.abs(r.p) ** 2, axis=1)
    assert float(np.max(np.abs(d / delta - 1))) < 1e-12
    assert float(np.std(np.abs(r.p[:, 0]))) > 1e-3  # the shape fluctuates


# --------------------------------------------------------------------------------------------
# 6. stability of the explicit stochastic schemes
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("method", ["em", "heun"])
def test_explicit_stochastic_schemes_report_instability(method: str) -> None:
    """Fixed tension s0 = 5, M = 16, noise on: the linear rates are known exactly, so the
    explicit limit is dt* = 2 / max_m(A_m s0 + Gamma_m) (computed here). At 1.2 dt* the run
    stops with status 1, finite arrays and a message naming dt* (4 significant digits);
    at 0.9 dt* the same 2000 steps succeed; expou at 1.2 dt* succeeds."""
    M = 16
    dt_star = _explicit_limit(M, S0)
    scene = _fixed_scene(M, t_end=2000 * 1.2 * dt_star)
    r = modes.simulate(scene, method, 1.2 * dt_star, seed=1)
    assert r.status == 1
    assert f"{dt_star:.4g}" in r.message and "stable" in r.message
    assert math.isclose(r.info["predicted_stable_dt"], dt_star, rel_tol=1e-12)
    for arr in (r.p, r.sigma, r.delta, r.t):
        assert np.all(np.isfinite(arr))
    ok = modes.simulate(scene.replace(t_end=2000 * 0.9 * dt_star), method, 0.9 * dt_star, seed=1)
    assert ok.status == 0
    assert modes.simulate(scene, "expou", 1.2 * dt_star, seed=1).status == 0


def test_constrained_instability_message() -> None:
    """Constraint tension, noise on, M = 16, Theta = 0.02: Heun at 3x the explicit limit of the
    mean-field tension blows up; the message names a stable dt equal to 2 / max rate at the
    largest tension the run reached (info['sigma_max']), recomputed here."""
    M = 16
    theta, delta = 0.02, 0.05
    sbar = noise.mean_field_tension(M, delta, theta)
    dt = 3 * _explicit_limit(M, max(sbar, 0.0))
    scene = modes.Scene(
        params=modes.ModelParams(lam=LAM, theta=theta),
        shape=modes.Equilibrium(delta=delta),
        M=M,
        flow=modes.Steady(chi=0.0),
        t_end=500 * dt,
        noise=True,
    )
    r = modes.simulate(scene, "heun", dt, seed=2)
    assert r.status == 1
    pred = _explicit_limit(M, r.info["sigma_max"])
    assert f"{pred:.4g}" in r.message
    assert np.all(np.isfinite(r.p)) and np.all(np.isfinite(r.delta))


# --------------------------------------------------------------------------------------------
# 2. Ito (Euler-Maruyama) vs Stratonovich (stochastic Heun) with the noisy tension
# --------------------------------------------------------------------------------------------
def em_delta_rate(p: np.ndarray, theta: float, dt: float = 0.0) -> np.ndarray:
    """E[Delta_{n+1} - Delta_n] / dt of Euler-Maruyama at state p, no flow (docs/stochastic.md
    section 2).

    The EM increment is dp = P (r), P the tension projection, r the raw increment; P makes
    sum w Re(conj(p) dp) = 0 exactly, so Delta_{n+1} - Delta_n = sum w |dp|^2 and
    E[.] / dt -> tr(W P C P^T), C = diag(beta_m Theta) per real component, in the real form
    y = (Re p, Im p): P = I - u v^T / (v . u), u = A y, v = w y. Expanded:
    tr(W C) - 2 sum(w u c v) / (v.u) + sum(w u^2) sum(c v^2) / (v.u)^2, plus the drift's own
    dt sum w |f|^2, f = -(A sigma + Gamma) p the deterministic drift (zero as dt -> 0)."""
    M = p.shape[-1] + 1
    y = np.concatenate([p.real, p.imag], axis=-1)
    a = np.tile(A_m(M), 2)
    w = np.tile(w_m(M), 2)
    c = np.tile(noise_var_real(M, theta), 2)
    u, v = a * y, w * y
    vu = np.sum(v * u, axis=-1)
    noise_part = (
        np.sum(w * c)
        - 2 * np.sum(w * u * c * v, axis=-1) / vu
        + np.sum(w * u * u, axis=-1) * np.sum(c * v * v, axis=-1) / vu**2
    )
    a2 = np.abs(p) ** 2
    sig = -np.sum(w_m(M) * Gamma_m(M) * a2, axis=-1) / np.sum(w_m(M) * A_m(M) * a2, axis=-1)
    f = -(A_m(M) * sig[..., None] + Gamma_m(M)) * p
    return noise_part + dt * np.sum(w_m(M) * np.abs(f) ** 2, axis=-1)


ITO_M, ITO_THETA, ITO_DELTA, ITO_T, ITO_R = 16, 0.01, 0.05, 0.02, 24
ITO_DTS = [2e-4, 1e-4, 5e-5]


def _ito_runs(method: str, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """ITO_R realizations from one equilibrium start; returns per-realization measured rate
    (Delta_T - Delta_0) / T and the predicted EM rate averaged over the saved states."""
    scene = modes.Scene(
        params=modes.ModelParams(lam=LAM, theta=ITO_THETA),
        shape=modes.Equilibrium(delta=ITO_DELTA, seed_rng=3),
        flow=modes.Steady(chi=0.0),
        M=ITO_M,
        t_end=ITO_T,
        noise=True,
    )
    ens = modes.simulate_ensemble(scene, ITO_R, method, dt, seed=77, save_every=5, progress=False)
    meas, pred = [], []
    for r in ens.results:
        assert r.status == 0, r.message
        meas.append((r.delta[-1] - r.delta[0]) / r.t[-1])
        pred.append(float(np.mean(em_delta_rate(r.p, ITO_THETA, dt))))
    return np.array(meas), np.array(pred)


def test_ito_drift_does_not_shrink_stratonovich_does() -> None:
    """Constraint tension, noise on: M = 16, Theta = 0.01, Delta0 = 0.05, no flow, T = 0.02 tau,
    24 realizations at dt = 2e-4, 1e-4, 5e-5 (the explicit limit is ~2e-3).

    EM: the measured drift rate (Delta_T - Delta_0) / T matches the predicted rate
    tr(W P C P^T) (em_delta_rate, averaged over each path) within 4 SE of the 24-realization
    mean of (measured - predicted) plus 1 % (the path average uses every 5th state), at every
    dt: it does not shrink with dt.
    Heun: its drift rate is positive (it adds |k1 - k2|_w^2 / 4 per step), at least 20x smaller
    than EM's at every dt, and shrinks with dt with a fitted order > 0.8 (measured ~1)."""
    em_rates, heun_rates = [], []
    for dt in ITO_DTS:
        meas, pred = _ito_runs("em", dt)
        diff = meas - pred
        se = diff.std(ddof=1) / math.sqrt(ITO_R)
        assert abs(diff.mean()) < 4 * se + 0.01 * pred.mean(), (dt, meas.mean(), pred.mean())
        em_rates.append(meas.mean())
        h, _ = _ito_runs("heun", dt)
        heun_rates.append(h.mean())
        assert np.all(h > 0)
    assert max(em_rates) / min(em_rates) < 1.1
    assert all(h < e / 20 for h, e in zip(heun_rates, em_rates, strict=True))
    assert fit_order(ITO_DTS, heun_rates) > 0.8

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
from typing import Any

import numpy as np
import pytest

import modes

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


def mean_field_tension(M: int, delta: float, theta: float) -> float:
    """sigma_bar with sum_m w_m Theta / E_m(sigma_bar) = Delta (docs/model.md 5), by bisection
    on this file's E_m: the left side falls from +inf at sigma -> -5/2 to 0."""

    def f(s: float) -> float:
        return float(np.sum(w_m(M) * theta / E_m(M, s))) - delta

    lo, hi = -2.5 + 1e-12, 1.0
    while f(hi) > 0:
        hi *= 4.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if f(mid) > 0 else (lo, mid)
    return 0.5 * (lo + hi)


def sample_constrained_boltzmann(
    M: int, delta: float, theta: float, n: int, rng: np.random.Generator, rel_width: float = 0.01
) -> np.ndarray:
    """|p_m|^2 of n exact draws (up to the 1 % shell) of the constrained Boltzmann law
    P(p) ~ exp(-sum E_m(0) |p_m|^2 / Theta) delta(Delta(p) - delta) (docs/model.md 5),
    written here: independent complex Gaussians at the mean-field tension (a factor
    exp(-sigma_bar Delta / Theta), constant on the constraint, so the conditional law is
    unchanged), kept when Delta is within rel_width of delta."""
    var = theta / E_m(M, mean_field_tension(M, delta, theta))
    out, got = [], 0
    while got < n:
        a2 = rng.exponential(var, size=(200_000, M - 1))
        keep = a2[np.abs(a2 @ w_m(M) - delta) <= rel_width * delta]
        out.append(keep)
        got += keep.shape[0]
    return np.concatenate(out)[:n]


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
    sbar = mean_field_tension(M, delta, theta)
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
    ens = modes.simulate_ensemble(
        scene,
        ITO_R,
        method,
        dt,
        seed=77,
        save_every=5,
        progress=False,
        project=False,
        drift_tol=None,
        fixman=False,
    )  # the unprojected schemes' drift; fixman=False: the uncorrected heun whose Delta drift
    # docs/stochastic.md 2 quotes (fixman=False is also what em always runs)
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


# --------------------------------------------------------------------------------------------
# 1. equipartition with stochastic Heun under the length constraint
# --------------------------------------------------------------------------------------------
EQ_M, EQ_THETA, EQ_DELTA = 20, 0.25, 0.05
EQ_R, EQ_T, EQ_BURN, EQ_DT, EQ_SAVE = 160, 0.15, 0.03, 2e-6, 100
EQ_N_CB = 40_000


def _mf_tension_of(delta: np.ndarray) -> np.ndarray:
    """sigma_bar(Delta) of the saved states by interpolation on a 40-point grid."""
    grid = np.linspace(float(delta.min()), float(delta.max()), 40)
    sg = [mean_field_tension(EQ_M, float(g), EQ_THETA) for g in grid]
    return np.interp(delta, grid, sg)


def equipartition_numbers(
    dt: float = EQ_DT, t_end: float = EQ_T, n_real: int = EQ_R
) -> dict[str, Any]:
    """The measurement of test_equipartition_stochastic_heun (its docstring says what), with
    n_real independent realizations (EQ_R = 160 there, EQ_R_SMALL in its sibling)."""
    M, theta, delta = EQ_M, EQ_THETA, EQ_DELTA
    rng = np.random.default_rng(2024)
    a2 = sample_constrained_boltzmann(M, delta, theta, EQ_N_CB, rng)
    sbar = mean_field_tension(M, delta, theta)
    cb = a2 * E_m(M, sbar) / theta
    wgt = np.sqrt(a2 @ (w_m(M) * A_m(M)))
    wn = wgt / wgt.mean()
    ref_cb = cb.mean(0)
    ref_surf = (cb * wn[:, None]).mean(0)
    se_cb = cb.std(0) / math.sqrt(EQ_N_CB)
    se_surf = (cb * wn[:, None]).std(0) / math.sqrt(EQ_N_CB)
    ph = rng.uniform(0, 2 * np.pi, (n_real, M - 1))
    p0 = np.sqrt(a2[-n_real:]) * np.exp(1j * ph)
    p0 *= np.sqrt(delta / (np.abs(p0) ** 2 @ w_m(M)))[:, None]
    ratios, drift = [], []
    for i in range(n_real):
        scene = modes.Scene(
            params=modes.ModelParams(lam=LAM, theta=theta),
            shape=modes.FromArray(values=tuple(p0[i])),
            flow=modes.Steady(chi=0.0),
            M=M,
            t_end=t_end,
            noise=True,
        )
        seed = np.random.SeedSequence([99, i])
        save = max(1, int(round(EQ_SAVE * EQ_DT / dt)))
        # the unprojected scheme, as documented (its Delta drift is divided out below);
        # fixman=False: this measures the law heun samples WITHOUT the metric drift (the
        # weighted law asserted below); the default run with the drift is tests/test_fixman.py
        r = modes.simulate(scene, "heun", dt, save_every=save, seed=seed, project=False,
                           drift_tol=0.05, fixman=False)  # fmt: skip
        assert r.status == 0, r.message
        keep = r.t > EQ_BURN
        e = E_m(M, _mf_tension_of(r.delta[keep]))
        ratios.append(np.mean(np.abs(r.p[keep]) ** 2 * e / theta, axis=0))
        drift.append(r.delta[-1] / delta - 1)
    ratios_arr = np.array(ratios)  # (R, M - 1): independent per-realization means
    return {
        "sbar": sbar,
        "heun": ratios_arr.mean(0),
        "se": ratios_arr.std(0, ddof=1) / math.sqrt(n_real),
        "cb": ref_cb,
        "se_cb": se_cb,
        "surf": ref_surf,
        "se_surf": se_surf,
        "drift": np.array(drift),
        "ratios": ratios_arr,
        "cb_draws": cb,
        "weights": wn,
    }


def _assert_equipartition(n: dict[str, Any], n_real: int) -> None:
    """Assertions (a)-(e) of test_equipartition_stochastic_heun on its measurement."""
    heun, se = n["heun"], n["se"]
    assert float(np.max(np.abs(n["drift"]))) < 0.05
    z_surf = (heun - n["surf"]) / np.hypot(se, n["se_surf"])
    assert np.all(np.abs(z_surf) < 4), np.round(z_surf, 2)
    assert np.all(np.abs(heun[1:] - 1) < 0.05 + 4 * se[1:]), np.round(heun, 3)
    assert abs(heun[0] - n["cb"][0]) < 4 * math.hypot(se[0], n["se_cb"][0]), heun[0]
    pooled = n["ratios"][:, 8:].mean(1)
    ref = (n["cb_draws"][:, 8:].mean(1)) * n["weights"]
    se_pool = math.hypot(pooled.std(ddof=1) / math.sqrt(n_real), ref.std() / math.sqrt(ref.size))
    assert abs(pooled.mean() - ref.mean()) < 4 * se_pool, (pooled.mean(), ref.mean())


EQ_R_SMALL = 40


def test_equipartition_stochastic_heun_small() -> None:
    """The default-suite sibling of test_equipartition_stochastic_heun (slow): the same scene,
    protocol, references and assertions (a)-(e), each at 4 combined standard errors, on 40
    independent realizations instead of 160 (a quarter of the cost; every SE twice as large,
    so the same false-alarm rate and half the resolving power: the 4-SE gap between the plain
    and the metric-weighted law that the 160 runs resolve is the slow test's)."""
    _assert_equipartition(equipartition_numbers(n_real=EQ_R_SMALL), EQ_R_SMALL)


@pytest.mark.slow
def test_equipartition_stochastic_heun() -> None:
    """Equipartition under the length constraint (docs/stochastic.md section 1).

    Scene: M = 20, Theta = 0.25, Delta = 0.05, lambda = 1, no flow; mean-field tension
    sigma_bar = 28.6 (the unconstrained Gaussian's relative Delta fluctuation is 0.29, so the
    lowest modes are only mildly non-Gaussian). Heun at dt = 2e-6 (1/470 of the explicit limit
    at sigma_bar: Heun's Delta grows by |k1 - k2|_w^2 / 4 >= 0 per step, 3 % over a run here),
    160 independent realizations of T = 0.15 tau (m = 2 relaxes at rate 15.5 / tau), each
    started from an exact draw of the constrained Boltzmann law (40 000 draws from
    sample_constrained_boltzmann, written in this file from docs/model.md 5 and not imported,
    uniform phases), the first 0.03 tau discarded, every 100th step kept. Each saved |p_m|^2
    is normalised by E_m(sigma_bar(Delta(t))) / Theta at its own Delta(t), which removes the
    slow Delta drift to first order.

    The continuous Stratonovich dynamics with the mu-orthogonal tension projection sample the
    constrained law *with the metric factor* |grad Delta|_mu ~ sqrt(sum w A |p|^2)
    (Ciccotti, Lelievre, Vanden-Eijnden 2008), not delta(Delta - delta) alone; the references
    are the sampler's draws, plain ("CB") and reweighted by that factor ("surface").
    Assertions: (a) every m = 2..20: |heun - surface| < 4 sqrt(SE_heun^2 + SE_ref^2), SE_heun
    from the spread of the 160 independent per-realization means, SE_ref from the draws;
    (b) m >= 3: |heun - 1| < 5 % + 4 SE_heun (mean field holds to 5 % up to statistics;
    measured deviations up to 6.6 % +- 1.8 %, the surface reference itself is 6 % off at m = 8);
    (c) m = 2 (where the exact constraint matters): |heun - CB| < 4 combined SE;
    (d) the Delta drift over a run is below 5 %; (e) pooled over m = 10..20 (the mean of the
    11 ratios per realization, independent across realizations), |heun - surface| < 4 SE.
    Measured (docs/stochastic.md): pooled heun 1.0411 +- 0.0041, surface 1.0388 +- 0.0018,
    CB 1.0235 +- 0.0015: the plain constrained law is 4 SE away, the metric-weighted one 0.5.
    Slow (27 s on an idle box, issue 21): its default-suite sibling is
    test_equipartition_stochastic_heun_small (the same assertions on 40 realizations)."""
    _assert_equipartition(equipartition_numbers(), EQ_R)


# --------------------------------------------------------------------------------------------
# 3. constraint drift order of stochastic Heun on the thesis's quasi-circular scene
# --------------------------------------------------------------------------------------------
def refine_path(xi_fine: np.ndarray, levels: int) -> list[np.ndarray]:
    """[xi at h, h/2, ..., h/2^levels] on one Brownian path: coarse = (fine[2j] + fine[2j+1])
    / sqrt(2) (the complex increment is sqrt(dt/2) (xi_0 + i xi_1))."""
    out = [xi_fine]
    for _ in range(levels):
        x = out[0]
        out.insert(0, (x[0::2] + x[1::2]) / math.sqrt(2.0))
    return out


def test_heun_constraint_drift_order_thesis_scene() -> None:
    """modes.thesis_scene(noise=True) with M = 32 (chi = 287, reversal at t0 = 4.37e-3 tau,
    t_end = t0 + 0.004 tau), stochastic Heun at dt = h, h/2, h/4, h/8 with h = 1e-5 s
    = 1.747e-7 tau (47 897 steps at h), on one Brownian path refined. Err = (max Delta -
    min Delta) / max Delta. The thesis's Table 3.1 has 4.2e-7 at h and order 2.0.
    Assertions: Err decreases; local order of the first pair > 1.7; fitted order over the four
    in [1.5, 2.2]; the local order falls from pair to pair (the noise-noise part of Heun's
    |k1 - k2|^2 / 4 is order 1 and takes over at small dt); Err(h) within 3x of 4.2e-7.
    Measured (docs/stochastic.md): 3.63e-7, 9.87e-8, 2.87e-8, 9.16e-9, orders 1.88, 1.78, 1.65."""
    scene = modes.thesis_scene(noise=True, M=32)
    h = float(modes.SIParameters().nondim_time(1e-5))
    n0 = int(round(scene.t_end / h))
    xi = np.random.default_rng(1).standard_normal((8 * n0, scene.M - 1, 2))
    errs = []
    for k, x in zip((1, 2, 4, 8), refine_path(xi, 3), strict=True):
        r = modes.simulate(
            scene,
            "heun",
            scene.t_end / (n0 * k),
            xi=x,
            progress=False,
            project=False,
            fixman=False,
        )  # the unprojected scheme's drift; fixman=False: the plain Heun scheme of the
        # thesis's Table 3.1 (and of the numbers quoted in the docstring)
        assert r.status == 0
        d = r.delta
        errs.append(float((d.max() - d.min()) / d.max()))
    e = np.array(errs)
    local = np.log2(e[:-1] / e[1:])
    assert np.all(np.diff(e) < 0)
    assert local[0] > 1.7
    assert 1.5 <= fit_order([1, 0.5, 0.25, 0.125], errs) <= 2.2
    assert np.all(np.diff(local) < 0)
    assert 4.2e-7 / 3 < e[0] < 3 * 4.2e-7

"""The metric (Fixman) drift of `fixman=True` (docs/stochastic.md 1; issue 10, "Equilibrium
law"): with it the constrained Stratonovich dynamics of stochastic Heun sample the plain
constrained Boltzmann law exp(-H/Theta) delta(Delta - Delta0), not the law weighted by
sqrt(sum w A |p|^2) that the projected dynamics sample without it.

The reference is computed here, independently of the package: an exact sampler of the
constrained law (independent complex Gaussians at the mean-field tension, which only reweights
along the constraint, accepted when Delta is within 1 % of Delta0), the mean-field tension by
a root of sum (m^2 - 1) Theta / E_m(sigma) = Delta written out below.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

import modes

M, THETA, DELTA, LAM = 20, 0.25, 0.05, 1.0
R, T_END, BURN, DT, SAVE = 160, 0.15, 0.03, 2e-6, 100
N_CB = 40_000
m = np.arange(2, M + 1, dtype=float)
W = m * m - 1.0
A = m / (2.0 * (1.0 + LAM))


def E(sig):
    return W * (m * m - 1.5 + np.asarray(sig)[..., None])


def sigma_mf(delta: float) -> float:
    return brentq(lambda s: float(np.sum(W * THETA / E(s))) - delta, -2.5 + 1e-12, 1e4,
                  xtol=1e-14)  # fmt: skip


def cb_draws(rng: np.random.Generator, n: int) -> np.ndarray:
    """|p_m|^2 of n exact draws of the constrained law (rejection on Delta within 1 %)."""
    var = THETA / E(sigma_mf(DELTA))
    out, got = [], 0
    while got < n:
        a2 = rng.exponential(var, size=(200_000, M - 1))
        keep = np.abs(a2 @ W - DELTA) <= 0.01 * DELTA
        out.append(a2[keep])
        got += int(keep.sum())
    return np.concatenate(out)[:n]


def test_fixman_heun_samples_the_plain_constrained_law():
    """Scene and protocol of docs/stochastic.md 1 (M = 20, Theta = 0.25, Delta = 0.05,
    lambda = 1, no flow): stochastic Heun with fixman=True, dt = 2e-6, 160 independent
    realizations of 0.15 tau started from exact draws of the constrained law, the first
    0.03 tau discarded, every 100th step kept, each |p_m|^2 normalised by
    E_m(sigma_mf(Delta(t))) / Theta at its own Delta(t) (Heun's Delta grows ~3 % per run).
    Pooled over m = 10..20 (the mean of the 11 ratios per realization; independent across
    realizations), SE from the 160 per-realization means and from the 40 000 draws.
    Asserted: |heun_fixman - plain| < 2 combined SE (the issue's criterion), and the
    metric-weighted law (plain reweighted by sqrt(sum w A |p|^2)) is > 2 SE away.
    Measured: 1.0260 +- 0.0041 against plain 1.0235 +- 0.0015 (z = 0.6) and weighted 1.0388
    (z = -2.8); without the drift Heun gives 1.0411 (docs/stochastic.md 1;
    benchmarks/fixman_check.py)."""
    rng = np.random.default_rng(2024)
    a2 = cb_draws(rng, N_CB)
    sbar = sigma_mf(DELTA)
    cb = (a2 * E(sbar) / THETA)[:, 8:].mean(1)  # pooled m = 10..20 per draw
    wgt = np.sqrt(a2 @ (W * A))
    surf = cb * wgt / wgt.mean()
    ph = rng.uniform(0, 2 * np.pi, (R, M - 1))
    p0 = np.sqrt(a2[-R:]) * np.exp(1j * ph)
    p0 *= np.sqrt(DELTA / (np.abs(p0) ** 2 @ W))[:, None]
    grid = np.linspace(0.95 * DELTA, 1.1 * DELTA, 40)
    sg = np.array([sigma_mf(g) for g in grid])
    pooled, drift = [], []
    for i in range(R):
        sc = modes.Scene(params=modes.ModelParams(lam=LAM, theta=THETA),
                         shape=modes.FromArray(values=tuple(p0[i])), flow=modes.Steady(chi=0.0),
                         M=M, t_end=T_END, noise=True)  # fmt: skip
        r = modes.simulate(sc, "heun", DT, save_every=SAVE, seed=np.random.SeedSequence([99, i]),
                           fixman=True, project=False, drift_tol=None)  # fmt: skip
        assert r.status == 0, r.message
        keep = r.t > BURN
        e = E(np.interp(r.delta[keep], grid, sg))
        pooled.append(np.mean((np.abs(r.p[keep]) ** 2 * e / THETA)[:, 8:]))
        drift.append(r.delta[-1] / DELTA - 1)
    pooled = np.array(pooled)
    assert max(drift) < 0.05
    se_h = pooled.std(ddof=1) / math.sqrt(R)
    z_cb = (pooled.mean() - cb.mean()) / math.hypot(se_h, cb.std() / math.sqrt(cb.size))
    z_surf = (pooled.mean() - surf.mean()) / math.hypot(se_h, surf.std() / math.sqrt(surf.size))
    assert abs(z_cb) < 2, (pooled.mean(), se_h, cb.mean(), z_cb)
    assert abs(z_surf) > 2, (pooled.mean(), surf.mean(), z_surf)


def test_fixman_heun_equals_sdeint_strat_with_the_same_drift():
    """heun and sdeint_strat with fixman=True on the same 500 x 7 x 2 normals (M = 8,
    Theta = 0.25): equal to 1e-10 of max |p| (measured 2e-15); the drift changed the path
    (by > 1e-5 against fixman=False)."""
    sc = modes.Scene(params=modes.ModelParams(lam=1.0, theta=0.25),
                     shape=modes.Equilibrium(delta=0.05), M=8, t_end=0.01, noise=True)  # fmt: skip
    n = 500
    xi = np.random.default_rng(0).standard_normal((n, 7, 2))
    kw = {"xi": xi, "project": False, "drift_tol": None}  # the unprojected schemes compared
    a = modes.simulate(sc, "heun", sc.t_end / n, fixman=True, **kw)
    b = modes.simulate(sc, "sdeint_strat", sc.t_end / n, fixman=True, **kw)
    c = modes.simulate(sc, "heun", sc.t_end / n, **kw)
    assert np.max(np.abs(a.p - b.p)) <= 1e-10 * np.max(np.abs(a.p))
    assert np.max(np.abs(a.p - c.p)) > 1e-5
    assert a.info["fixman"] and not c.info["fixman"]


def test_fixman_refused_where_it_does_not_apply():
    import pytest

    sc = modes.Scene(params=modes.ModelParams(theta=0.25), shape=modes.Equilibrium(delta=0.05),
                     M=8, t_end=0.01, noise=True)  # fmt: skip
    for method in ("em", "rk2", "expou"):
        with pytest.raises(ValueError, match="fixman"):
            modes.simulate(sc.replace(noise=method != "rk2"), method, 1e-4, fixman=True)
    with pytest.raises(ValueError, match="fixman"):
        modes.simulate(sc.replace(params=modes.ModelParams(theta=0.25, tension=2.0)), "heun",
                       1e-4, fixman=True)  # fmt: skip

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
import pytest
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


def _protocol(**run_kw) -> dict[str, float]:
    """The protocol of the docstrings below: 160 runs of the issue's scene from exact draws of
    the plain law, `modes.simulate(sc, "heun", DT, save_every=SAVE, seed=..., **run_kw)`;
    returns the pooled mean and its SE, the z-scores against the plain and the weighted law
    (combined SE), the largest relative Delta drift over a run and the runs' info flags."""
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
    pooled, drift, flags = [], [], set()
    for i in range(R):
        sc = modes.Scene(params=modes.ModelParams(lam=LAM, theta=THETA),
                         shape=modes.FromArray(values=tuple(p0[i])), flow=modes.Steady(chi=0.0),
                         M=M, t_end=T_END, noise=True)  # fmt: skip
        r = modes.simulate(sc, "heun", DT, save_every=SAVE, seed=np.random.SeedSequence([99, i]),
                           **run_kw)  # fmt: skip
        assert r.status == 0, r.message
        flags.add((r.info["fixman"], r.info["project"]))
        keep = r.t > BURN
        e = E(np.interp(r.delta[keep], grid, sg))
        pooled.append(np.mean((np.abs(r.p[keep]) ** 2 * e / THETA)[:, 8:]))
        drift.append(abs(r.delta[-1] / DELTA - 1))
    pooled = np.array(pooled)
    se_h = pooled.std(ddof=1) / math.sqrt(R)
    z_cb = (pooled.mean() - cb.mean()) / math.hypot(se_h, cb.std() / math.sqrt(cb.size))
    z_surf = (pooled.mean() - surf.mean()) / math.hypot(se_h, surf.std() / math.sqrt(surf.size))
    assert len(flags) == 1, flags  # every run had the same settings
    ((fx, proj),) = flags
    return {"mean": float(pooled.mean()), "se": se_h, "plain": float(cb.mean()),
            "weighted": float(surf.mean()), "z_cb": z_cb, "z_surf": z_surf,
            "drift": max(drift), "fixman": fx, "project": proj}  # fmt: skip


def test_default_heun_samples_the_plain_constrained_law():
    """The issue's criterion on the DEFAULT run (issue 10, "Equilibrium law: option, default
    on"): `modes.simulate(scene, "heun", dt, save_every=..., seed=...)` with no project and no
    fixman argument, i.e. projected heun with the Fixman drift (the run's info says both).
    Scene M = 20, Theta = 0.25, Delta = 0.05, lambda = 1, no flow; dt = 2e-6, 160 independent
    realizations of 0.15 tau started from exact draws of the plain constrained law, the first
    0.03 tau discarded, every 100th step kept (120 saved states per run), each |p_m|^2
    normalised by E_m(sigma_mf(Delta(t))) / Theta. Pooled over m = 10..20 (the mean of the 11
    ratios per realization; independent across realizations): SE from the 160
    per-realization means, the reference's SE from its 40 000 exact draws (sampler and
    mean-field root written in this file). Asserted: |default - plain| < 2 combined SE, and
    the metric-weighted law (what heun without the drift samples) is > 2 SE away.
    Measured: 1.0253 +- 0.0041 against plain 1.0235 +- 0.0015 (z = +0.4) and weighted 1.0388
    (z = -3.0); the same runs with fixman=False give 1.0404 (z = +3.9 vs plain):
    benchmarks/results/fixman_check.json, cases heunproj_fixman and heunproj. About 40 s."""
    n = _protocol()
    assert n["fixman"] is True and n["project"] is True  # what the default ran
    assert n["drift"] < 0.01  # projected: Delta held
    assert abs(n["z_cb"]) < 2, n
    assert abs(n["z_surf"]) > 2, n


@pytest.mark.slow
def test_fixman_heun_samples_the_plain_constrained_law():
    """Scene and protocol of docs/stochastic.md 1 (M = 20, Theta = 0.25, Delta = 0.05,
    lambda = 1, no flow): stochastic Heun with fixman=True and project=False (the unprojected
    scheme), dt = 2e-6, 160 independent realizations of 0.15 tau started from exact draws of
    the constrained law, the first 0.03 tau discarded, every 100th step kept, each |p_m|^2
    normalised by E_m(sigma_mf(Delta(t))) / Theta at its own Delta(t) (Heun's Delta grows ~3 %
    per run). Pooled over m = 10..20 (the mean of the 11 ratios per realization; independent
    across realizations), SE from the 160 per-realization means and from the 40 000 draws.
    Asserted: |heun_fixman - plain| < 2 combined SE (the issue's criterion), and the
    metric-weighted law (plain reweighted by sqrt(sum w A |p|^2)) is > 2 SE away.
    Measured: 1.0260 +- 0.0041 against plain 1.0235 +- 0.0015 (z = 0.6) and weighted 1.0388
    (z = -2.8); without the drift Heun gives 1.0411 (docs/stochastic.md 1;
    benchmarks/fixman_check.py). Slow (about 40 s): its default-suite sibling is
    test_default_heun_samples_the_plain_constrained_law, the same protocol and reference on
    the default (projected) run."""
    n = _protocol(fixman=True, project=False, drift_tol=None)
    assert n["fixman"] is True and n["project"] is False
    assert n["drift"] < 0.05
    assert abs(n["z_cb"]) < 2, n
    assert abs(n["z_surf"]) > 2, n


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
    c = modes.simulate(sc, "heun", sc.t_end / n, fixman=False, **kw)  # the uncorrected scheme
    assert np.max(np.abs(a.p - b.p)) <= 1e-10 * np.max(np.abs(a.p))
    assert np.max(np.abs(a.p - c.p)) > 1e-5
    assert a.info["fixman"] and not c.info["fixman"]


def test_fixman_refused_where_it_does_not_apply():
    sc = modes.Scene(params=modes.ModelParams(theta=0.25), shape=modes.Equilibrium(delta=0.05),
                     M=8, t_end=0.01, noise=True)  # fmt: skip
    for method in ("em", "rk2", "expou"):
        with pytest.raises(ValueError, match="fixman"):
            modes.simulate(sc.replace(noise=method != "rk2"), method, 1e-4, fixman=True)
    with pytest.raises(ValueError, match="fixman"):
        modes.simulate(sc.replace(params=modes.ModelParams(theta=0.25, tension=2.0)), "heun",
                       1e-4, fixman=True)  # fmt: skip


def test_fixman_none_is_on_exactly_where_it_applies():
    """The default (fixman=None): on for heun and sdeint_strat on an impermeable scene with
    noise and the length constraint, off for every other method, without noise, at fixed
    tension and on a permeable scene (Result.info["fixman"] and Result.summary().fixman say
    which ran); an explicit None equals the default; fixman=False is the uncorrected scheme;
    a non-bool is a TypeError naming the argument."""
    sc = modes.Scene(params=modes.ModelParams(lam=1.0, theta=0.25),
                     shape=modes.Equilibrium(delta=0.05), M=8, t_end=0.002, noise=True)  # fmt: skip
    n = 100
    xi = np.random.default_rng(1).standard_normal((n, 7, 2))
    kw = {"xi": xi, "drift_tol": None}
    for method, on in (("heun", True), ("sdeint_strat", True), ("em", False), ("expou", False),
                       ("sdeint_ito", False)):  # fmt: skip
        r = modes.simulate(sc, method, sc.t_end / n, **kw)
        assert r.info["fixman"] is on, method
        assert r.summary().fixman is on and r.summary().to_dict()["fixman"] is on
    d = modes.simulate(sc, "heun", sc.t_end / n, **kw)
    e = modes.simulate(sc, "heun", sc.t_end / n, fixman=None, **kw)
    off = modes.simulate(sc, "heun", sc.t_end / n, fixman=False, **kw)
    on = modes.simulate(sc, "heun", sc.t_end / n, fixman=True, **kw)
    assert np.array_equal(d.p, e.p) and np.array_equal(d.p, on.p)
    assert not off.info["fixman"] and np.max(np.abs(off.p - d.p)) > 1e-8
    for other in (sc.replace(noise=False),
                  sc.replace(params=modes.ModelParams(lam=1.0, theta=0.25, tension=2.0)),
                  sc.replace(params=modes.ModelParams(lam=1.0, theta=0.25, psi=0.01))):  # fmt: skip
        r = modes.simulate(other, "heun", other.t_end / n, **kw)
        assert r.info["fixman"] is False, other
    for m in ("rk2", "rk4"):
        assert modes.simulate(sc.replace(noise=False), m, 1e-4).info["fixman"] is False
    with pytest.raises(TypeError, match="fixman"):
        modes.simulate(sc, "heun", 1e-4, fixman="yes")


def test_cli_reports_fixman_and_no_fixman_turns_it_off(tmp_path, monkeypatch, capsys):
    """`modes run` with noise: summary.json says fixman true by default and false with
    --no-fixman; --fixman where it cannot apply (no noise) is a one-line error, exit 2."""
    import json

    from modes import cli

    monkeypatch.delenv(cli.T_END_ENV, raising=False)
    base = ["run", "--M", "8", "--noise", "--theta", "0.25", "--t-end", "0.002", "--dt", "2e-5",
            "--flow", "steady", "--chi", "0"]  # fmt: skip
    assert cli.main([*base, "--out", str(tmp_path / "a")]) == 0
    assert "Fixman (metric) drift on" in capsys.readouterr().out
    assert cli.main([*base, "--no-fixman", "--out", str(tmp_path / "b")]) == 0
    a = json.loads((tmp_path / "a" / "summary.json").read_text())
    b = json.loads((tmp_path / "b" / "summary.json").read_text())
    assert a["fixman"] is True and b["fixman"] is False
    capsys.readouterr()
    bad = ["run", "--M", "8", "--no-noise", "--t-end", "0.002", "--fixman", "--out",
           str(tmp_path / "c")]  # fmt: skip
    assert cli.main(bad) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("modes: error: --fixman") and "\n" not in err


def _five(t: float) -> float:
    return 5.0


@pytest.mark.parametrize("project", [False, True])
def test_fused_fixman_heun_is_the_stage_loop_bit_for_bit(project: bool):
    """The default noisy heun (Fixman drift on) runs on the fused kernel path; a tabulated
    flow (modes.Custom) runs the same scheme on the generic stage loop (`_one_step` with
    `_increment`, modes/_kernels.py). With chi = 5 both ways the saved arrays are equal as
    int64 bit patterns, with and without the drift (M = 12, Theta = 0.25, 500 steps)."""
    base = modes.Scene(params=modes.ModelParams(lam=1.0, theta=0.25),
                       shape=modes.Equilibrium(delta=0.05), M=12, t_end=0.01,
                       noise=True)  # fmt: skip
    for fx in (None, False):
        kw = {"seed": 3, "save_every": 7, "project": project, "drift_tol": None, "fixman": fx}
        a = modes.simulate(base.replace(flow=modes.Steady(chi=5.0)), "heun", 2e-5, **kw)
        b = modes.simulate(base.replace(flow=modes.Custom(func=_five)), "heun", 2e-5, **kw)
        assert a.info["fixman"] is b.info["fixman"] is (fx is None)
        for f in ("p", "sigma", "sigma_avg", "delta", "chi"):
            x, y = np.asarray(getattr(a, f)), np.asarray(getattr(b, f))
            if np.iscomplexobj(x):
                x, y = np.stack([x.real, x.imag], -1), np.stack([y.real, y.imag], -1)
            assert np.array_equal(x.view(np.int64), y.view(np.int64)), (fx, f)


def test_checkpoint_records_fixman(tmp_path):
    """A checkpoint stores the run's fixman setting: a run with the default drift is resumed
    bit-identically by the default, and refused (ValueError naming fixman) with fixman=False,
    as a checkpoint written before the default changed would be by a default run."""
    sc = modes.Scene(params=modes.ModelParams(lam=1.0, theta=0.25),
                     shape=modes.Equilibrium(delta=0.05), M=8, t_end=0.004, noise=True)  # fmt: skip
    ck = tmp_path / "ck.npz"
    kw = {"save_every": 10, "seed": 5, "drift_tol": None}
    full = modes.simulate(sc, "heun", 2e-5, checkpoint=ck, checkpoint_every=100, **kw)
    assert full.info["fixman"] and ck.exists()
    again = modes.simulate(sc, "heun", 2e-5, resume_from=ck, **kw)
    assert np.array_equal(again.p, full.p)
    with pytest.raises(ValueError, match="fixman"):
        modes.simulate(sc, "heun", 2e-5, resume_from=ck, fixman=False, **kw)

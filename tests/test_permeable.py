"""Permeable vesicle with shrinking R(t) (modes/permeable.py, modes/osmosis.py;
docs/permeable.md, docs/model.md section 6)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid

import modes
from modes.osmosis import ExponentialDecay, PermeableSI, VantHoff
from modes.permeable import length_ratio, mobility_factor, permeable_rates
from modes.result import Result
from modes.solve import simulate_permeable

PSI_THESIS = 2.795e-4  # psi_hat0 of the thesis's psi = 5e-6 m^3/(N s), R0 = 17.9 um


def _quiescent(psi=PSI_THESIS, Pi0=1e5, k=1e3, M=48, t_end=0.004, mobility="exact", seed=1e-4,
               noise=False, theta=0.0):  # fmt: skip
    return modes.Scene(
        params=modes.ModelParams(psi=psi, mobility=mobility, theta=theta),
        shape=modes.Ellipse(axis_ratio=0.8, seed_amplitude=seed, seed_rng=3),
        M=M, t_end=t_end, noise=noise, osmosis=ExponentialDecay(Pi0=Pi0, k=k),
    )  # fmt: skip


# ---- psi = 0 is the impermeable model, to round-off -----------------------------------------
@pytest.mark.parametrize(
    "method,noise",
    [
        ("rk2", False),
        ("rk4", False),
        ("etd2", False),
        ("euler", False),
        ("heun", True),
        ("em", True),
    ],
)
def test_psi_zero_reproduces_impermeable_kernel(method, noise):
    """The permeable kernel at psi = 0 (with an osmotic law present, which then has no effect)
    against modes.simulate's kernel, same scene, method, dt and Brownian increments."""
    sc = modes.thesis_scene(noise=noise, M=32).replace(osmosis=ExponentialDecay(Pi0=50.0))
    # the permeable kernel has no projection: compare with the unprojected impermeable one;
    # and no Fixman drift (not derived for permeable scenes): compare with fixman=False, which
    # the impermeable default is not for noisy heun since issue 10 (docs/stochastic.md 1)
    a = modes.simulate(sc, method, 4e-6, seed=7, save_every=40, project=False, drift_tol=None,
                       fixman=False)  # fmt: skip
    b = simulate_permeable(sc, method, 4e-6, seed=7, save_every=40)
    assert a.status == b.status == 0
    assert a.p.shape == b.p.shape
    scale = np.max(np.abs(a.p))
    assert np.max(np.abs(a.p - b.p)) <= 1e-13 * scale
    assert np.max(np.abs(a.sigma - b.sigma)) <= 1e-12 * np.max(np.abs(a.sigma))
    assert np.max(np.abs(a.sigma_avg - b.sigma_avg)) <= 1e-12 * np.max(np.abs(a.sigma_avg))
    assert np.all(b.R == 1.0)


def test_psi_positive_dispatches_and_differs():
    sc = _quiescent(t_end=0.001)
    r = modes.simulate(sc, "rk2", 2e-6, save_every=50)
    assert r.R is not None and r.info["permeable"]
    assert r.R[-1] < 0.995  # it shrank
    imp = modes.simulate(sc.replace(params=modes.ModelParams()), "rk2", 2e-6, save_every=50)
    assert imp.R is None and np.max(np.abs(imp.delta - imp.delta[0])) < 1e-7


# ---- length conservation to the scheme's order ---------------------------------------------
@pytest.mark.parametrize(
    "method,order,dts",
    [
        ("rk2", 2, (8e-6, 4e-6, 2e-6)),
        ("rk4", 4, (1.6e-5, 8e-6, 4e-6)),
        ("etd2", 2, (8e-6, 4e-6, 2e-6)),
    ],
)
def test_length_conserved_to_scheme_order_while_area_shrinks(method, order, dts):
    sc = _quiescent(M=32, t_end=0.004)
    errs = []
    for dt in dts:
        r = simulate_permeable(sc, method, dt, save_every=1000)
        assert r.status == 0, r.message
        assert r.area[-1] / r.area[0] < 0.97  # the area shrinks by > 3 %
        errs.append(np.max(np.abs(length_ratio(r) - 1.0)))
    slope = np.polyfit(np.log(dts), np.log(errs), 1)[0]
    # the constraint is imposed at every stage, so its drift is at least of the scheme's order
    assert slope > order - 0.3, (errs, slope)
    assert errs[-1] < 1e-7


# ---- additive vs exact mobility --------------------------------------------------------------
def test_additive_and_exact_agree_to_first_order_in_psi():
    """Quiescent (no flow forcing, whose factor differs at first order, docs/permeable.md 2),
    no osmotic pressure (R(t) moves by the bending and tension terms of drho/dt only, so
    psi is the one parameter): the two mobilities differ at O(psi^2) and so do the runs
    (fitted slope in [1.9, 2.1] over psi = 0.01..0.04; measured 1.997). With an osmotic
    drive Pi0 fixed, the drive itself scales with psi and the slope is about 3."""
    psis = np.array([0.01, 0.02, 0.04])
    diffs = []
    for psi in psis:
        kw = dict(psi=psi, Pi0=0.0, k=50.0, M=24, t_end=0.02, seed=1e-3)
        a = simulate_permeable(_quiescent(mobility="exact", **kw), "rk4", 2e-5, save_every=100)
        b = simulate_permeable(_quiescent(mobility="additive", **kw), "rk4", 2e-5,
                               save_every=100)  # fmt: skip
        assert a.status == b.status == 0
        diffs.append(np.max(np.abs(a.p - b.p)) + np.max(np.abs(a.R - b.R)))
    slope = np.polyfit(np.log(psis), np.log(diffs), 1)[0]
    assert 1.9 < slope < 2.1, (diffs, slope)
    # and the mobility factors themselves: F_exact - F_additive = O(psi^2)
    m = np.arange(2, 30)
    d1 = mobility_factor(m, 1e-4, 1.0, "exact") - mobility_factor(m, 1e-4, 1.0, "additive")
    d2 = mobility_factor(m, 2e-4, 1.0, "exact") - mobility_factor(m, 2e-4, 1.0, "additive")
    assert np.allclose(d2 / d1, 4.0, rtol=1e-3)


def test_exact_mobility_saturates_additive_does_not():
    """docs/model.md 6: for large psi the exact mobility tends to m^3/(2(1+lam)(m^2-1)), i.e.
    F_m -> m^2; the additive F_m = 1 + 2(1+lam)(m^2-1) psi / m grows without bound."""
    m = np.arange(2, 20).astype(float)
    for lam in (0.0, 1.0, 3.0):
        F = mobility_factor(m, 1e7, lam, "exact")
        assert np.allclose(F, m * m, rtol=1e-5)
        add = mobility_factor(m, 10.0, lam, "additive")
        assert np.allclose(add, 1 + 2 * (1 + lam) * (m * m - 1) * 10.0 / m)
    r = permeable_rates(8, 1.0, 0.0, 1.0, "exact")
    mm = np.arange(2, 9)
    assert np.allclose(r, mm**2 * (1 + 4 * mm) * (mm**2 - 1.5) / (4 * (mm + 4)))
    # the additive form is always the faster; at fixed m the ratio grows without bound with
    # psi (about 2 (1+lam) psi / m for large psi), at fixed psi it falls to 1 for large m
    ratio = permeable_rates(20, 1.0, 0.0, 1.0, "additive") / permeable_rates(20, 1.0, 0.0, 1.0,
                                                                           "exact")  # fmt: skip
    assert np.all(ratio > 1.0) and np.all(np.diff(ratio) < 0)
    big = [permeable_rates(4, 1.0, 0.0, s, "additive")[0] / permeable_rates(4, 1.0, 0.0, s,
                                                                           "exact")[0]
           for s in (1.0, 10.0, 100.0, 1e4)]  # fmt: skip
    assert np.all(np.diff(big) > 0)
    # m = 2: F_add / F_exact -> (1 + 4 * 3 psi / 2) / 2^2 = 1.5 psi (lam = 1)
    assert math.isclose(big[-1], 1.5e4, rel_tol=1e-3)


# ---- osmotic laws ----------------------------------------------------------------------------
def test_van_t_hoff_stops_at_osmotic_equilibrium():
    """Final area A0 c_in0 / c_out within 1 % (the bending pressure 1/2 - sigma shifts it by
    3 / c_out relative, here 3e-5)."""
    c_out, c_in0 = 1e5, 0.97e5
    sc = modes.Scene(params=modes.ModelParams(psi=PSI_THESIS), shape=modes.Ellipse(),
                     M=32, t_end=0.2, osmosis=VantHoff(c_out=c_out, c_in0=c_in0))  # fmt: skip
    r = modes.simulate(sc, "rk2", 5e-5, save_every=200)
    assert r.status == 0
    target = c_in0 / c_out
    assert abs(r.area[-1] / r.area[0] - target) < 0.01 * target
    assert abs(r.area[-1] - r.area[-2]) < 1e-5 * r.area[-1]  # it has stopped
    assert abs(r.Pi[-1]) < 1e-3 * c_out
    assert np.max(np.abs(length_ratio(r) - 1)) < 1e-8


def test_exponential_law_total_shrinkage():
    """tau0 drho/dt = -psi0 Pi + O(psi0 sigma): ln-free estimate rho_end ~ 1 - psi0 Pi0/k
    (with the bending and tension terms, within 10 % of the shrinkage)."""
    sc = _quiescent(t_end=0.01, M=48)
    r = modes.simulate(sc, "rk2", 1e-6, save_every=500)
    est = sc.params.psi * 1e5 / 1e3
    assert r.status == 0
    assert abs((1 - r.R[-1]) - est) < 0.1 * est
    assert np.all(np.diff(r.R) <= 1e-12)  # monotone shrinkage
    assert np.all(np.diff(r.area) <= 1e-12)


# ---- deflation excites the band m^2 - 3/2 + sigma < 0 ----------------------------------------
def test_deflation_excites_the_predicted_band():
    """Each mode is linear given sigma(t), rho(t): the modes that grow over the first
    0.2 ms are those with m^2 - 3/2 + <sigma> < 0 (<sigma> the rho^-3-weighted mean over the
    window; the mobility factor F_m and the kinematic term -R'/R move the edge by < 1 mode)."""
    sc = _quiescent(M=64, t_end=2e-4, seed=1e-5)
    r = simulate_permeable(sc, "rk2", 5e-7, save_every=1)
    assert r.status == 0
    assert r.sigma.min() < -(20**2 - 1.5)  # negative enough to excite up to m = 20
    w = r.R**-3
    sbar = np.trapezoid(w * r.sigma, r.t) / np.trapezoid(w, r.t)
    m = r.m
    grew = np.abs(r.p[-1]) > np.abs(r.p[0])
    predicted = m * m - 1.5 + sbar < 0
    edge = math.sqrt(1.5 - sbar)
    away = np.abs(m - edge) > 1.0
    assert np.array_equal(grew[away], predicted[away]), (edge, m[grew])
    # and the integrated linear growth matches each mode's amplitude (exact mode dynamics)
    lam = sc.params.lam
    for mm in (8, 16, 30):
        F = mobility_factor(mm, sc.params.psi / r.R, lam, "exact")
        rate = r.R**-3 * mm / (2 * (1 + lam)) * F * (mm * mm - 1.5 + r.sigma)
        g = np.gradient(np.log(r.R), r.t)
        pred = -cumulative_trapezoid(rate + g, r.t, initial=0.0)
        got = np.log(np.abs(r.mode(mm)) / abs(r.mode(mm)[0]))
        assert np.max(np.abs(got - pred)) < 2e-3 * max(1.0, np.max(np.abs(pred)))


# ---- stochastic ------------------------------------------------------------------------------
def test_stochastic_heun_permeable_keeps_length_and_converges():
    """Stochastic Heun on the permeable model (noise rho^-1 sqrt(2 beta F Theta0)): length kept
    to the scheme's accuracy on one path (halving dt on the same Brownian path reduces the
    length error by > 2x, the measured factor is 2.5), and R(t) of the two step sizes agree
    to 1e-6 (one path, 4000 steps)."""
    sc = _quiescent(M=32, t_end=0.002, seed=0.0, noise=True, theta=1.8e-3)
    n = 4000
    xi = np.random.default_rng(5).standard_normal((n, 31, 2))
    fine = simulate_permeable(sc, "heun", sc.t_end / n, xi=xi, save_every=n)
    # coarse path: sum pairs of increments (xi_c = (xi_1 + xi_2)/sqrt 2)
    xc = (xi[0::2] + xi[1::2]) / math.sqrt(2.0)
    coarse = simulate_permeable(sc, "heun", 2 * sc.t_end / n, xi=xc, save_every=n // 2)
    assert fine.status == coarse.status == 0
    ef = np.max(np.abs(length_ratio(fine) - 1))
    ec = np.max(np.abs(length_ratio(coarse) - 1))
    assert ef < 1e-6 and ec > 2 * ef
    assert abs(fine.R[-1] - coarse.R[-1]) < 1e-6
    assert fine.R[-1] < 0.996


# ---- failure and bad input -------------------------------------------------------------------
def test_explicit_blow_up_is_a_status_not_nan():
    sc = _quiescent(M=48, t_end=0.002)
    r = simulate_permeable(sc, "rk2", 2e-4)
    assert r.status == 1
    assert "predicted stable step" in r.message
    assert np.all(np.isfinite(r.p)) and np.all(np.isfinite(r.R))


def test_bad_input_names_the_argument():
    with pytest.raises(ValueError, match="psi"):
        modes.ModelParams(psi=-1e-3)
    with pytest.raises(ValueError, match="mobility"):
        modes.ModelParams(psi=1e-3, mobility="fast")
    with pytest.raises(ValueError, match="Pi0"):
        ExponentialDecay(Pi0=-1.0)
    with pytest.raises(ValueError, match="c_out"):
        VantHoff(c_out=0.0, c_in0=1.0)
    with pytest.raises(ValueError, match="c_out"):
        VantHoff(c_out=-2.0)
    with pytest.raises(ValueError, match="psi"):
        PermeableSI(psi=-1.0)
    with pytest.raises(ValueError, match="Pi0"):
        PermeableSI(Pi0=-3.0)
    with pytest.raises(ValueError, match="c_out"):
        PermeableSI(c_out=0.0)
    # a shrinkage the modes cannot hold: message names Pi0 and suggests more modes
    sc = _quiescent(Pi0=1e5, k=100.0, M=16, t_end=0.1)  # R -> 0.72 R0 needs Delta = 2.5
    with pytest.raises(ValueError, match=r"Pi0.*M >= \d+ modes"):
        modes.simulate(sc, "rk2", 1e-6)
    sc = _quiescent(Pi0=1e6, k=10.0, M=16, t_end=0.1)
    with pytest.raises(ValueError, match=r"Pi0.*radius would reach 0"):
        modes.simulate(sc, "rk2", 1e-6)
    sc = modes.Scene(params=modes.ModelParams(psi=1e-3), M=8, t_end=1.0,
                     osmosis=VantHoff(c_out=1e4, c_in0=5e3))  # fmt: skip
    with pytest.raises(ValueError, match=r"c_out.*M >= \d+ modes"):
        modes.simulate(sc, "rk2", 1e-5)
    with pytest.raises(ValueError, match="tension"):
        modes.simulate(_quiescent().replace(params=modes.ModelParams(psi=1e-3, tension=1.0)),
                       "rk2", 1e-6)  # fmt: skip


# ---- SI conversion and persistence -----------------------------------------------------------
def test_si_conversion_thesis_numbers():
    si = PermeableSI(psi=5e-6, F_p=2.0, k0=1e8)
    assert math.isclose(si.psi_hat, 1e-3 * 5e-6 / si.R0)
    assert math.isclose(si.psi_hat, 2.795e-4, rel_tol=1e-3)
    assert math.isclose(si.pressure_unit, 1.747e-5, rel_tol=1e-3)  # kappa / R0^3 [Pa]
    assert si.Pi0_hat == 2.0
    assert math.isclose(si.k_hat, 1e8 * 5e-6 * si.tau0)
    assert math.isclose(PermeableSI(Pi0=1.0).Pi0_hat, 1.0 / si.pressure_unit)
    v = PermeableSI(c_out=1.0, c_in0=0.9).law()  # mol/m^3 (1 mM)
    assert isinstance(v, VantHoff)
    assert math.isclose(v.c_out, 8.314462618 * 293.0 / si.pressure_unit, rel_tol=1e-6)
    assert math.isclose(v.equilibrium_rho() ** 2, 0.9)


def test_save_load_and_scene_round_trip(tmp_path):
    sc = _quiescent(t_end=5e-4, M=16)
    d = sc.to_dict()
    assert d["osmosis"] == {"Pi0": 1e5, "k": 1e3, "kind": "exponential"}
    assert modes.Scene.from_dict(d) == sc
    r = modes.simulate(sc, "rk4", 2e-6, save_every=25)
    r.save(tmp_path / "perm")
    q = Result.load(tmp_path / "perm")
    for k in ("R", "area", "Pi", "p", "sigma"):
        assert np.array_equal(getattr(q, k), getattr(r, k))
    assert q.scene == sc
    frame = r.series_frame()
    assert {"R", "area", "Pi"} <= set(frame.columns)


def test_equipartition_follows_R_at_osmotic_equilibrium():
    """Statistical: a permeable vesicle held by van 't Hoff at R = 0.9 R0 (c_in0/c_out = 0.81)
    with noise Theta0 = 0.01, psi = 0.01: <|p_m|^2> = Theta(R) / E_m = Theta0 rho / E_m
    (docs/permeable.md 2: noise rho^-1 sqrt(2 beta F Theta0)). Sample: one path, stochastic
    Heun dt = 5e-5, t = 0.2..2 tau0 saved every 20 steps (about 1000 correlation times per
    mode), pooled over m = 10..20 (relative standard error about 1 %). Tolerance: the pooled
    ratio to Theta0 rho / E_m within 0.03 of 1 (measured 0.997); the prediction without the
    rho factor (ratio 0.90) is excluded."""
    sc = modes.Scene(
        params=modes.ModelParams(psi=0.01, theta=0.01),
        shape=modes.Ellipse(axis_ratio=0.8),
        M=24,
        t_end=2.0,
        noise=True,
        osmosis=VantHoff(c_out=1e4, c_in0=0.81e4),
    )
    r = simulate_permeable(sc, "heun", 5e-5, seed=3, save_every=20)
    assert r.status == 0
    keep = r.t > 0.2
    rho = r.R[keep].mean()
    assert abs(rho - 0.9) < 1e-3
    sig = r.sigma_avg[keep].mean()
    m = r.m
    sel = (m >= 10) & (m <= 20)
    var = (np.abs(r.p[keep]) ** 2).mean(axis=0)
    E = (m * m - 1.0) * (m * m - 1.5 + sig)
    ratio = float(np.mean((var / (0.01 * rho / E))[sel]))
    assert abs(ratio - 1.0) < 0.03, ratio
    assert abs(ratio * rho - 1.0) > 0.07  # Theta0 / E_m (noise not following R) is excluded


@pytest.mark.parametrize("mobility", ["exact", "additive"])
def test_kernel_against_independent_scipy_reference(mobility):
    """The kernel (rk4, small dt) against scipy DOP853 on the equations written out here from
    docs/model.md 6 ("Units with a shrinking R", the exact rate and chi_psi), with sigma found
    numerically from d/dt [rho (2 pi + Delta)] = 0 (affine in sigma: two evaluations), not
    from the kernel's closed form. Steady flow, van 't Hoff, large psi so the permeable terms
    matter: agreement to 1e-10 (measured 2e-15; R falls to 0.970 exact, 0.972 additive)."""
    from scipy.integrate import solve_ivp

    lam, psi0, chi = 0.5, 0.05, 5.0
    law = VantHoff(c_out=200.0, c_in0=190.0)
    sc = modes.Scene(
        params=modes.ModelParams(lam=lam, psi=psi0, mobility=mobility),
        shape=modes.Ellipse(axis_ratio=0.85, seed_amplitude=1e-3),
        flow=modes.Steady(chi=chi),
        M=10,
        t_end=0.05,
        osmosis=law,
    )
    p0 = sc.initial_modes()
    m = sc.m.astype(float)
    nm = m.size

    def parts(rho, p, sig):
        ps = psi0 / rho
        if mobility == "exact":
            rate = m**2 * (1 + 2 * (1 + lam) * m * ps) * (m**2 - 1.5 + sig)
            rate = rate / (2 * (1 + lam) * (m + 2 * (1 + lam) * ps))
            force = chi * (1 + 2 * (1 + lam) * ps) / (1 + (1 + lam) * ps)
        else:
            beta = m / (2 * (1 + lam) * (m**2 - 1))
            rate = (beta + ps) * (m**2 - 1) * (m**2 - 1.5 + sig)
            force = chi
        drho = psi0 * (rho**-3 * (0.5 - sig) - (law.c_out - law.c_in0 / rho**2))
        dp = -(drho / rho) * p - rho**-3 * rate * p
        dp[0] += force
        dL = drho * (2 * np.pi + np.sum((m**2 - 1) * abs(p) ** 2)) + rho * 2 * np.sum(
            (m**2 - 1) * (np.conj(p) * dp).real
        )
        return drho, dp, dL

    def rhs(t, y):
        rho, p = y[0], y[1 : nm + 1] + 1j * y[nm + 1 :]
        l0, l1 = parts(rho, p, 0.0)[2], parts(rho, p, 1.0)[2]
        drho, dp, _ = parts(rho, p, -l0 / (l1 - l0))
        return np.concatenate([[drho], dp.real, dp.imag])

    y0 = np.concatenate([[1.0], p0.real, p0.imag])
    ref = solve_ivp(rhs, (0, sc.t_end), y0, method="DOP853", rtol=1e-12, atol=1e-14)
    r = simulate_permeable(sc, "rk4", 5e-6, save_every=10000)
    assert r.status == 0 and ref.success
    yr = ref.y[:, -1]
    assert abs(r.R[-1] - yr[0]) < 1e-10
    assert np.max(np.abs(r.p[-1] - (yr[1 : nm + 1] + 1j * yr[nm + 1 :]))) < 1e-10
    assert abs(r.R[-1] - 1.0) > 1e-3  # the permeable terms did something


# ---- the peers and expou on permeable scenes (one kernel, issue 12) --------------------------
def _noisy_permeable(M=8):
    return modes.Scene(
        params=modes.ModelParams(lam=1.0, psi=0.05, theta=0.01),
        shape=modes.Equilibrium(delta=0.06),
        flow=modes.Periodic(chi=5.0, period=0.02, waveform="sine"),
        M=M, t_end=0.02, noise=True, osmosis=ExponentialDecay(Pi0=50.0, k=20.0),
    )  # fmt: skip


@pytest.mark.parametrize(("ours", "peer"), [("heun", "sdeint_strat"), ("em", "sdeint_ito")])
def test_permeable_kernel_matches_sdeint_on_same_increments(ours, peer):
    """The kernel's permeable em / heun and sdeint.itoEuler / stratHeun on the state
    (Re p, Im p, rho) with the projected noise of modes.equation.Equation.noise_matrix, the same
    200 x 7 x 2 standard normals: p within 1e-10 of max |p| and R within 1e-12 (they sum in
    different orders; measured 2.8e-12 and 9e-14 relative in p). The noise acted: the
    deterministic run differs by > 1e3 times that."""
    sc = _noisy_permeable()
    n = 200
    xi = np.random.default_rng(1).standard_normal((n, 7, 2))
    a = modes.simulate(sc, ours, sc.t_end / n, xi=xi, save_every=20)
    b = modes.simulate(sc, peer, sc.t_end / n, xi=xi, save_every=20)
    assert a.status == b.status == 0
    assert a.R[-1] < 0.99 and b.R is not None
    err = float(np.max(np.abs(a.p - b.p)))
    assert err <= 1e-10 * float(np.max(np.abs(a.p)))
    assert float(np.max(np.abs(a.R - b.R))) <= 1e-12
    det = modes.simulate(sc.replace(noise=False), "rk2" if ours == "heun" else "euler",
                         sc.t_end / n, save_every=20)  # fmt: skip
    assert float(np.max(np.abs(a.p - det.p))) > 1e3 * err


def test_expou_and_projection_keep_the_length_exactly():
    """expou (always projected) and rk2 with project=True restore L = rho (2 pi + Delta) to
    L0 after every step (Newton to 1e-15): |L/L0 - 1| < 1e-13 over a noisy shrinking run, where
    unprojected heun drifts by > 1e-9; the projected runs still shrink as heun does
    (R at the end within 1e-3)."""
    sc = _noisy_permeable(M=12)
    n = 400
    xi = np.random.default_rng(2).standard_normal((n, 11, 2))
    ex = modes.simulate(sc, "expou", sc.t_end / n, xi=xi, save_every=10)
    he = modes.simulate(sc, "heun", sc.t_end / n, xi=xi, save_every=10)
    hp = modes.simulate(sc, "heun", sc.t_end / n, xi=xi, save_every=10, project=True)
    assert ex.status == he.status == hp.status == 0
    assert np.max(np.abs(length_ratio(ex) - 1)) < 1e-13
    assert np.max(np.abs(length_ratio(hp) - 1)) < 1e-13
    assert np.max(np.abs(length_ratio(he) - 1)) > 1e-9
    assert abs(ex.R[-1] - he.R[-1]) < 1e-3 and abs(hp.R[-1] - he.R[-1]) < 1e-4
    assert he.R[-1] < 0.99

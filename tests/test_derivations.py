"""The symbolic checks of docs/model.md (docs/derivations/check_linear_theory.py), and the
package's own coefficient functions compared with what sympy derives there.

The first test runs every check of the script (each raises AssertionError when its algebra
fails). The others take the script's sympy solutions -- the linearised Stokes problem on the
circle (`solve_circle`), the length constraint, the amplification factors of the explicit
schemes -- and evaluate them against modes.model, modes.permeable, the flow forcing, the
tension, the kernel's drift and the scheme registry, so a wrong coefficient in the package
fails here. sympy is a docs-only dependency: the module is skipped when it is missing.
"""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

sp = pytest.importorskip("sympy")

import modes  # noqa: E402
from modes import model  # noqa: E402
from modes.geometry import ellipse_modes  # noqa: E402
from modes.integrators import SCHEMES  # noqa: E402

_SCRIPT = Path(__file__).resolve().parents[1] / "docs" / "derivations" / "check_linear_theory.py"


def _load():
    spec = importlib.util.spec_from_file_location("check_linear_theory", _SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


D = _load()
LAMS = (0.25, 1.0, 4.0)
SIGMAS = (-60.0, -2.0, 0.0, 35.0)
M = 12


@pytest.mark.parametrize("check", D.CHECKS, ids=lambda f: f.__name__)
def test_derivation(check) -> None:
    detail = check()
    assert isinstance(detail, str) and detail


# ---- sympy results, derived once ----------------------------------------------------------
@pytest.fixture(scope="module")
def stokes() -> dict:
    """Mobility and tension part of the rate from the Stokes solution on the circle."""
    fm = sp.symbols("f_m", real=True)
    res = D.solve_circle(D.m, fm, perm=0)
    mob = sp.simplify(res["V"] / fm)  # normal velocity per unit normal force
    rate = sp.expand(mob * D.E(D.m))  # tau rate_m: f_m = -E_m p_m
    A = sp.simplify(sp.diff(rate, D.sig))
    G = sp.simplify(rate.subs(D.sig, 0))
    f = {k: sp.lambdify((D.m, D.lam), v, "numpy") for k, v in (("beta", mob), ("A", A),
                                                               ("Gamma", G))}  # fmt: skip
    rf = D.solve_circle(2, 0, flow=D.gd, perm=0)  # extensional flow u = gammadot (x, -y)
    forcing = sp.simplify(sp.sqrt(2 * sp.pi) * rf["V"] / 2 / D.gd)  # dp_2/dt per gammadot
    f["forcing"] = sp.lambdify(D.lam, forcing, "numpy")
    return f


def _m(M: int = M) -> np.ndarray:
    return np.arange(2, M + 1, dtype=float)


@pytest.mark.parametrize("lam", LAMS)
def test_model_coefficients_match_the_stokes_solution(stokes, lam) -> None:
    m = _m()
    np.testing.assert_allclose(model.beta_coef(M, lam), stokes["beta"](m, lam), rtol=1e-13)
    np.testing.assert_allclose(model.A_coef(M, lam), stokes["A"](m, lam), rtol=1e-13)
    np.testing.assert_allclose(model.Gamma_coef(M, lam), stokes["Gamma"](m, lam), rtol=1e-13)
    for s in SIGMAS:
        want = stokes["A"](m, lam) * s + stokes["Gamma"](m, lam)
        np.testing.assert_allclose(model.rates(M, lam, s), want, rtol=1e-12, atol=1e-12)
        # rate = beta_m E_m(sigma)
        np.testing.assert_allclose(model.beta_coef(M, lam) * model.elastic_coef(M, s), want,
                                   rtol=1e-12, atol=1e-12)  # fmt: skip


@pytest.mark.parametrize("lam", LAMS)
def test_noise_amplitude_gives_equipartition(stokes, lam) -> None:
    """Complex OU dp = -k p dt + b dW has <|p|^2> = b^2 / (2k) (check_ou_equipartition);
    with k = beta_m E_m, <|p|^2> = Theta / E_m needs b^2 = 2 beta_m Theta."""
    k, b, th, e = sp.symbols("k b Theta E", positive=True)
    bb = sp.solve(sp.Eq(b**2 / (2 * k), th / e), b)[0]
    theta = 3e-3
    c = model.Coefficients.build(M, lam, theta)
    want = [float(bb.subs({k: stokes["beta"](mm, lam) * 7.0, e: 7.0, th: theta})) for mm in _m()]
    np.testing.assert_allclose(c.b, want, rtol=1e-13)


@pytest.mark.parametrize("lam", LAMS)
def test_flow_forcing_matches_the_stokes_solution(stokes, lam) -> None:
    """chi = d p_2 / dt of the circle in u = gammadot (x, -y), in units of tau: the SI
    conversion (SIParameters.chi) and the kernel's drift (one Euler step at fixed tension)."""
    si = modes.SIParameters(strain_rate=3.0, eta_in=lam * 1e-3)
    assert si.chi == pytest.approx(stokes["forcing"](lam) * 3.0 * si.tau, rel=1e-13)
    chi, s = 2.5, 4.0
    p0 = np.array([0.1 + 0.02j, 0.03 - 0.01j, 0.004j])
    sc = modes.Scene(params=modes.ModelParams(lam=lam, tension=s),
                     shape=modes.FromArray(values=tuple(p0)), flow=modes.Steady(chi), M=4,
                     t_end=1e-9)  # fmt: skip
    r = modes.simulate(sc, "euler", 1e-9)
    dpdt = (r.p[-1] - p0) / r.dt
    m = _m(4)
    want = -(stokes["A"](m, lam) * s + stokes["Gamma"](m, lam)) * p0
    want[0] += chi  # chi is by definition the forcing of p_2 per tau (checked above)
    np.testing.assert_allclose(dpdt, want, rtol=1e-6)


def test_tension_matches_the_length_constraint(stokes) -> None:
    """sigma from d Delta / dt = 0 with the Stokes rates, solved by sympy, against
    modes.model.tension and the kernel's state tension, on random complex p (m = 2..5)."""
    ms = [2, 3, 4, 5]
    chi = sp.symbols("chi", real=True)
    x = {k: sp.Symbol(f"x{k}", real=True) for k in ms}
    y = {k: sp.Symbol(f"y{k}", real=True) for k in ms}
    lam = sp.Rational(3, 2)
    rate = {k: stokes_rate(k, lam) for k in ms}
    dp = {k: (chi if k == 2 else 0) - rate[k] * (x[k] + sp.I * y[k]) for k in ms}
    dD = sum((k**2 - 1) * 2 * sp.re((x[k] - sp.I * y[k]) * dp[k]) for k in ms)
    sol = sp.solve(sp.Eq(sp.expand(dD), 0), D.sig)[0]
    f = sp.lambdify([chi, *x.values(), *y.values()], sol, "numpy")
    rng = np.random.default_rng(4)
    for _ in range(5):
        p = rng.normal(size=4) * 0.1 + 1j * rng.normal(size=4) * 0.1
        c = float(rng.normal() * 10)
        want = f(c, *p.real, *p.imag)
        assert model.tension(p, c, 1.5) == pytest.approx(want, rel=1e-11)
    # steady state with all of Delta in p_2 (real, > 0)
    p2 = sp.symbols("p2", positive=True)
    ss = sp.solve(sp.Eq(chi - stokes_rate(2, lam) * p2, 0), D.sig)[0]
    assert model.steady_tension(3.0, 0.2, 1.5) == pytest.approx(float(ss.subs({chi: 3.0,
                                                                          p2: 0.2})))  # fmt: skip


def stokes_rate(k: int, lam: object) -> object:
    """tau rate_k(sigma) = (V / f) E_k from `solve_circle` at a given mode number."""
    fm = sp.symbols("f_m", real=True)
    res = D.solve_circle(k, fm, perm=0, lm=lam)
    return sp.expand(sp.simplify(res["V"] / fm) * D.E(k))


def test_unstable_band_and_fastest_mode() -> None:
    mm = sp.symbols("mm", positive=True)
    growth = -(D.A_(mm) * D.sig + D.Gam(mm)).subs(D.lam, 1)
    crit = sp.solve(sp.diff(growth, mm), mm)[0]
    for s in (-100.0, -30.0, -7.0):
        assert model.fastest_mode(s) == pytest.approx(float(crit.subs(D.sig, s)), rel=1e-13)
        band = [k for k in range(2, 40) if float(growth.subs({D.sig: s, mm: k})) > 0]
        np.testing.assert_array_equal(model.unstable_band(s), band)
    assert model.unstable_band(10.0).size == 0


@pytest.mark.parametrize("lam", (0.5, 1.0))
@pytest.mark.parametrize("psi", (0.01, 0.3, 2.0))
def test_permeable_mobility_matches_the_stokes_solution(lam, psi) -> None:
    """modes.permeable's exact mobility factor and rates against `solve_circle` with
    permeation psi_hat (normal velocity = fluid velocity + psi F_n), the additive law against
    its first-order series, and the flow-forcing factor of the permeable kernel."""
    from modes import permeable

    fm = sp.symbols("f_m", real=True)
    mob = sp.simplify(D.solve_circle(D.m, fm, perm=D.psih)["V"] / fm)
    f = sp.lambdify((D.m, D.lam, D.psih), mob, "numpy")
    first = sp.lambdify((D.m, D.lam, D.psih), sp.series(mob, D.psih, 0, 2).removeO(), "numpy")
    m = _m()
    for s in SIGMAS:
        e = model.elastic_coef(M, s)
        np.testing.assert_allclose(permeable.permeable_rates(M, lam, s, psi, "exact"),
                                   f(m, lam, psi) * e, rtol=1e-12, atol=1e-12)  # fmt: skip
        np.testing.assert_allclose(permeable.permeable_rates(M, lam, s, psi, "additive"),
                                   first(m, lam, psi) * e, rtol=1e-12, atol=1e-12)  # fmt: skip
    rf = D.solve_circle(2, 0, flow=D.gd, perm=D.psih)
    fac = sp.lambdify((D.lam, D.psih), sp.simplify(rf["V"] / (2 * D.gd / (1 + D.lam))))
    from modes import _kernels as K
    from modes.scene import ModelParams, Scene

    c = model.Coefficients.build(M, lam)
    sc = Scene(params=ModelParams(lam=lam, psi=psi, mobility="exact"), M=M)
    pm = permeable.kernel_data(sc, c, 0.06, 1.0, 2)  # the one kernel's permeation data
    got = K._pm_coefs(pm, 1.0, c.A, c.Gamma)  # its flow-forcing factor f_chi at rho = 1
    assert got == pytest.approx(fac(lam, psi), rel=1e-13)


def test_excess_length_weights_match_the_expansion() -> None:
    """Delta = L/R - 2 pi to second order (the script's series of the arc length at fixed
    area): its coefficients of |p_m|^2 are modes.model.weights, and m = 1 drops out."""
    ms = [1, 2, 3, 4]
    p, P, Q = D._shape(ms)
    c0 = sp.Symbol("c0")
    U0, U1 = sp.symbols("U0 U1")
    area = D._integrate_series(((1 + D.eps * U0 + D.eps**2 * c0) ** 2) / 2, 2, {U0: p})
    c0sol = sp.solve(sp.Eq(area, sp.pi), c0)[0]
    L = D._integrate_series(sp.sqrt((1 + D.eps * U0 + D.eps**2 * c0) ** 2 + D.eps**2 * U1**2),
                            2, {U0: p, U1: D._dphi(p)})  # fmt: skip
    delta = sp.expand(L.subs(c0, c0sol) - 2 * sp.pi)
    coef = [float(delta.coeff(D.eps, 2).coeff(P[k]).coeff(Q[k])) for k in ms]
    assert coef[0] == 0.0
    np.testing.assert_allclose(model.weights(4), coef[1:], rtol=1e-14)


def test_explicit_stability_intervals_match_the_registry() -> None:
    """|amplification| = 1 on the negative real axis: Euler 2, Heun 2, RK4 2.7853."""
    z = sp.symbols("z", positive=True)
    amp = {"euler": 1 - z, "rk2": 1 - z + z**2 / 2,
           "rk4": 1 - z + z**2 / 2 - z**3 / 6 + z**4 / 24}  # fmt: skip
    lim = {
        "euler": float(sp.solve(sp.Eq(amp["euler"], -1), z)[0]),
        "rk2": float(max(sp.solve(sp.Eq(amp["rk2"], 1), z))),
        "rk4": float(sp.nsolve(amp["rk4"] - 1, z, 2.8)),
    }
    for name, v in lim.items():
        assert SCHEMES[name].stability == pytest.approx(v, rel=1e-12), name
    assert SCHEMES["em"].stability == SCHEMES["euler"].stability
    assert SCHEMES["heun"].stability == SCHEMES["rk2"].stability


def test_ellipse_modes_and_si_groups_match_the_script() -> None:
    ap, _, _ = D.ellipse_spectrum(0.8, n=8192)
    np.testing.assert_allclose(np.abs(ellipse_modes(0.8, 16)), ap[2:17], atol=1e-12)
    g = D.si_groups()
    si = modes.SIParameters.from_area(D.SI["A"], kappa=D.SI["kappa"], eta_out=D.SI["eta"],
                                      strain_rate=D.SI["gammadot"], temperature=D.SI["T"],
                                      L_d=D.SI["L_d"])  # fmt: skip
    assert si.tau == pytest.approx(g["tau"], rel=1e-13)
    assert si.chi == pytest.approx(g["chi"], rel=1e-13)
    assert si.theta == pytest.approx(g["Theta"], rel=1e-13)
    assert math.isclose(si.radius, g["R"], rel_tol=1e-14)

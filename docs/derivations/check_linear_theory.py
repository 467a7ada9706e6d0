#!/usr/bin/env python
"""Symbolic (sympy) and small numeric checks of the formulas in docs/model.md.

Run:  python docs/derivations/check_linear_theory.py
Each check prints PASS/FAIL.  The functions ``check_*`` are importable; each returns a short
detail string and raises ``AssertionError`` on failure.  ``CHECKS`` lists them in the order of
docs/model.md.  sympy is a docs-only dependency (``pip install sympy``); numpy is used for the
numeric checks (ellipse spectra, SI numbers, optional Stokeslet sum).

Conventions (docs/model.md section 1): lengths in units of R, viscosity in units of eta_out
(inside lambda), force per membrane area in units of kappa/R^3, velocity in units R/tau =
kappa/(eta_out R^2), time in tau = eta_out R^3/kappa.
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np
import sympy as sp

# ----------------------------------------------------------------------------------------
# common symbols
# ----------------------------------------------------------------------------------------
r, phi = sp.symbols("r phi", positive=True)
m = sp.symbols("m", positive=True)  # mode number (|m| >= 2 where it matters)
lam = sp.symbols("lambda", positive=True)  # eta_in / eta_out
psih = sp.symbols("psihat", nonnegative=True)  # eta_out psi / R
sig = sp.symbols("sigma_hat", real=True)  # sigma R^2 / kappa
eps = sp.symbols("epsilon", positive=True)  # bookkeeping amplitude
gd = sp.symbols("gammadot", real=True)  # strain rate (units 1/tau)


def beta(mm, lm=lam):
    return sp.Abs(mm) / (2 * (1 + lm) * (mm**2 - 1))


def E(mm, s=sig):
    return (mm**2 - 1) * (mm**2 - sp.Rational(3, 2) + s)


def A_(mm, lm=lam):
    return sp.Abs(mm) / (2 * (1 + lm))


def Gam(mm, lm=lam):
    return sp.Abs(mm) * (mm**2 - sp.Rational(3, 2)) / (2 * (1 + lm))


def _zero(expr) -> bool:
    return sp.simplify(expr) == 0


# ----------------------------------------------------------------------------------------
# Laurent-polynomial machinery for the geometry (z = exp(i phi), d/dphi = i z d/dz)
# ----------------------------------------------------------------------------------------
zz = sp.symbols("z")


def _shape(modes):
    """p(z) = sum_m (P_m z^m + Q_m z^-m)/sqrt(2 pi) with Q_m standing for conj(P_m)."""
    P = {k: sp.Symbol(f"P{k}") for k in modes}
    Q = {k: sp.Symbol(f"Q{k}") for k in modes}
    p = sum((P[k] * zz**k + Q[k] * zz ** (-k)) for k in modes) / sp.sqrt(2 * sp.pi)
    return p, P, Q


def _dphi(f):
    return sp.expand(sp.I * zz * sp.diff(f, zz))


def _mean(f):
    """(1/2pi) int_0^2pi f dphi for a Laurent polynomial f in z: its z^0 coefficient."""
    f = sp.expand(f)
    tot = 0
    for t in sp.Add.make_args(f):
        c, k = t.as_coeff_exponent(zz)
        if k == 0:
            tot += t
    return sp.expand(tot)


def _integrate_series(integrand, order, subs):
    """integrand(U0=p, U1=p_phi, U2=p_phiphi, eps) -> eps-series to `order`, then substitute
    the Laurent polynomials and average over phi (times 2 pi)."""
    ser = sp.series(integrand, eps, 0, order + 1).removeO()
    ser = sp.expand(ser)
    return 2 * sp.pi * _mean(ser.subs(subs))


# ----------------------------------------------------------------------------------------
# Section 1: units and the SI example
# ----------------------------------------------------------------------------------------
SI = dict(
    kappa=1e-19,
    eta=1e-3,
    A=1.0053e-9,
    T=293.0,
    L_d=4e-4,
    gammadot=4.0,
    lam=1.0,
    kB=1.380649e-23,
    L=1.1345e-4,
)


def si_groups(p=SI):
    R = math.sqrt(p["A"] / math.pi)
    tau = p["eta"] * R**3 / p["kappa"]
    chi = math.sqrt(2 * math.pi) * p["gammadot"] * tau / (1 + p["lam"])
    Theta = p["kB"] * p["T"] * R / (p["kappa"] * p["L_d"])
    return dict(
        R=R,
        tau=tau,
        chi=chi,
        Theta=Theta,
        gdtau=p["gammadot"] * tau,
        Delta=p["L"] / R - 2 * math.pi,
    )


def check_si_numbers():
    g = si_groups()
    assert abs(g["R"] - 1.78885e-5) < 1e-9
    assert abs(g["tau"] - 57.243) < 0.01, g
    assert abs(g["chi"] - 286.97) < 0.05, g
    assert abs(g["Theta"] - 1.8091e-3) < 1e-6, g
    assert abs(g["Delta"] - 0.0588) < 5e-4, g
    # the thesis's R = sqrt(A/(2 pi)) (3.1) would give a very different Delta
    R2 = math.sqrt(SI["A"] / (2 * math.pi))
    assert SI["L"] / R2 - 2 * math.pi > 2.0
    return (
        f"R={g['R']:.5e} m, tau={g['tau']:.3f} s, gammadot*tau={g['gdtau']:.2f}, "
        f"chi={g['chi']:.2f}, Theta={g['Theta']:.4e}, L/R-2pi={g['Delta']:.4f}"
    )


def check_inertia_numbers(rho=1e3, L_C=4e-4):
    """Inertial (momentum-diffusion) times of the thesis's IB scene against tau."""
    g = si_groups()
    t_R = rho * g["R"] ** 2 / SI["eta"]
    t_box = rho * L_C**2 / SI["eta"]
    Re_R = rho * SI["gammadot"] * g["R"] ** 2 / SI["eta"]
    assert abs(t_R / g["tau"] - 5.59e-6) < 1e-8
    assert abs(g["tau"] / t_box - 357.8) < 0.5
    assert abs(Re_R - 1.28e-3) < 1e-5
    return (
        f"rho R^2/eta = {t_R:.2e} s = {t_R / g['tau']:.2e} tau; box rho L_C^2/eta = "
        f"{t_box:.3f} s = tau/{g['tau'] / t_box:.0f}; Re = rho gammadot R^2/eta = {Re_R:.2e}"
    )


# ----------------------------------------------------------------------------------------
# Section 2: area, length, excess length
# ----------------------------------------------------------------------------------------
def check_area_length():
    modes = [1, 2, 3]
    p, P, Q = _shape(modes)
    c0 = sp.Symbol("c0")  # p_0/sqrt(2pi), O(eps^2)
    P0, P1 = sp.symbols("U0 U1")
    # r = 1 + eps p + eps^2 c0   (R = 1, equal-area radius)
    area = _integrate_series(((1 + eps * P0 + eps**2 * c0) ** 2) / 2, 2, {P0: p})
    S2 = sum(P[k] * Q[k] for k in modes)  # sum_{m>=1} |p_m|^2
    # thesis (3.11): A = pi (1 + 2 p0/sqrt(2pi) + (1/2pi) sum_{m!=0}|p_m|^2)
    assert _zero(area - sp.pi * (1 + 2 * eps**2 * c0 + eps**2 * 2 * S2 / (2 * sp.pi)))
    c0sol = sp.solve(sp.Eq(area, sp.pi), c0)[0]
    # (3.12): p0/sqrt(2pi) = -(1/4pi) sum_{m!=0} |p_m|^2 = -(1/2pi) sum_{m>=1}
    assert _zero(c0sol + S2 / (2 * sp.pi))
    # length: sqrt(r^2 + r_phi^2)
    L = _integrate_series(
        sp.sqrt((1 + eps * P0 + eps**2 * c0) ** 2 + eps**2 * P1**2), 2, {P0: p, P1: _dphi(p)}
    )
    L = sp.expand(L.subs(c0, c0sol))
    Delta = sp.expand(L - 2 * sp.pi)
    target = eps**2 * sum((k**2 - 1) * P[k] * Q[k] for k in modes)
    assert _zero(Delta - target), Delta
    return (
        "area (3.11)-(3.12) and L/R - 2pi = sum_{m>=2}(m^2-1)|p_m|^2 + O(p^3) "
        "(m=1 drops out); (3.15)'s 1/(4pi) form equals (L/R-2pi)/(2pi)"
    )


def ellipse_spectrum(ratio, n=4096):
    """Exact ellipse r(phi) with axes 1, ratio; R = sqrt(ab). Returns |p_m| array, Delta's."""
    a, b = 1.0, ratio
    R = math.sqrt(a * b)
    ph = 2 * np.pi * np.arange(n) / n
    rr = a * b / np.sqrt((b * np.cos(ph)) ** 2 + (a * np.sin(ph)) ** 2)
    pp = rr / R - 1
    # p = sum p_m e^{i m phi}/sqrt(2pi)  =>  p_m = (1/sqrt(2pi)) int p e^{-i m phi} dphi
    pm = np.fft.fft(pp) * (2 * np.pi / n) / np.sqrt(2 * np.pi)
    mm = np.arange(n // 2)
    dq = float(np.sum((mm[2:] ** 2 - 1) * np.abs(pm[2 : n // 2]) ** 2))
    # exact perimeter (Ramanujan-free: direct quadrature of the parametrization)
    t = 2 * np.pi * np.arange(n) / n
    L = float(np.sum(np.sqrt((a * np.sin(t)) ** 2 + (b * np.cos(t)) ** 2)) * 2 * np.pi / n)
    return np.abs(pm[: n // 2]), dq, L / R - 2 * np.pi


def check_ellipse_spectra():
    ap, dq, dx = ellipse_spectrum(0.8)
    assert abs(ap[2] - 0.1390) < 5e-5 and abs(ap[4] - 0.0116) < 5e-5, ap[:6]
    assert ap[1] < 1e-12 and ap[3] < 1e-12 and ap[5] < 1e-12
    assert abs(dq - 0.0600) < 1e-4 and abs(dx - 0.05868) < 1e-5, (dq, dx)
    ap4, dq4, dx4 = ellipse_spectrum(0.4)
    assert abs(dx4 - 0.994) < 1e-3, dx4
    return (
        f"ratio 0.8: |p2|={ap[2]:.4f} |p4|={ap[4]:.4f} |p6|={ap[6]:.5f}, quadratic "
        f"Delta={dq:.4f}, exact L/R-2pi={dx:.4f}; ratio 0.4: exact {dx4:.4f}, "
        f"quadratic {dq4:.4f}"
    )


# ----------------------------------------------------------------------------------------
# Section 3: curvature, normal force, energy
# ----------------------------------------------------------------------------------------
def membrane_force_linear():
    """F_n = kappa H_ss + kappa H^3/2 - sigma H on r = 1 + eps cos(m phi) (R = 1, kappa = 1)."""
    mi = sp.symbols("mi", positive=True, integer=True)
    rr = 1 + eps * sp.cos(mi * phi)
    r1, r2 = sp.diff(rr, phi), sp.diff(rr, phi, 2)
    g = sp.sqrt(rr**2 + r1**2)  # ds/dphi
    H = (rr**2 + 2 * r1**2 - rr * r2) / g**3  # curvature, positive for a circle
    Hss = sp.diff(sp.diff(H, phi) / g, phi) / g
    Fn = Hss + H**3 / 2 - sig * H
    ser = sp.series(Fn, eps, 0, 2).removeO()
    F0 = sp.simplify(ser.subs(eps, 0))
    F1 = sp.simplify(sp.diff(ser, eps) / sp.cos(mi * phi))
    Hlin = sp.simplify(sp.diff(sp.series(H, eps, 0, 2).removeO(), eps) / sp.cos(mi * phi))
    return F0, F1.subs(mi, m), Hlin.subs(mi, m)


def check_normal_force():
    F0, F1, Hlin = membrane_force_linear()
    assert _zero(F0 - (sp.Rational(1, 2) - sig)), F0
    assert _zero(F1 + E(m)), F1
    assert _zero(Hlin - (m**2 - 1)), Hlin  # H = (1/R)(1 - p - p'')
    # origin of -3/2: the H^3/2 term alone contributes +(3/2)(m^2-1) at first order
    F1_b = sp.simplify(F1.subs(sig, 0) + (m**2 - 1) * m**2)
    assert _zero(F1_b - sp.Rational(3, 2) * (m**2 - 1))
    # the printed (3.16) numerator r^2 + 2r'^2 + r r'' would linearize to 1 - p + p''
    mi = sp.symbols("mi", positive=True, integer=True)
    rr = 1 + eps * sp.cos(mi * phi)
    r1, r2 = sp.diff(rr, phi), sp.diff(rr, phi, 2)
    Hp = (rr**2 + 2 * r1**2 + rr * r2) / (rr**2 + r1**2) ** sp.Rational(3, 2)
    Hp1 = sp.simplify(sp.diff(sp.series(Hp, eps, 0, 2).removeO(), eps) / sp.cos(mi * phi))
    assert _zero(Hp1 - (-1 - mi**2)), Hp1
    # tangential force (3.18)/(5.16): d sigma/ds of sigma_m e^{i m phi}/sqrt(2pi) on r = R
    sm, Rr = sp.symbols("sigma_m R", positive=True)
    Ft = sp.diff(sm * sp.exp(sp.I * mi * phi) / sp.sqrt(2 * sp.pi), phi) / Rr
    assert _zero(Ft - sp.I * mi * sm * sp.exp(sp.I * mi * phi) / (sp.sqrt(2 * sp.pi) * Rr))
    return (
        "F_n = (kappa/R^3)[(1/2 - sigma_hat) - E_m p_m], E_m=(m^2-1)(m^2-3/2+sigma_hat); "
        "kappa H_ss gives -(m^2-1)m^2, kappa H^3/2 gives +(3/2)(m^2-1), -sigma H gives "
        "-sigma_hat(m^2-1); printed (3.16) numerator (+r r'') would give 1 - p + p''; "
        "F_t = i m sigma_m e^{im phi}/sqrt(2pi) (units kappa/R^3)"
    )


def check_energy():
    modes = [2, 3]
    p, P, Q = _shape(modes)
    c0 = sp.Symbol("c0")
    P0, P1, P2 = sp.symbols("U0 U1 U2")
    S2 = sum(P[k] * Q[k] for k in modes)
    c0sol = -S2 / (2 * sp.pi)  # area constraint (check_area_length)
    rr = 1 + eps * P0 + eps**2 * c0
    r1 = eps * P1
    r2 = eps * P2
    g = sp.sqrt(rr**2 + r1**2)
    H = (rr**2 + 2 * r1**2 - rr * r2) / g**3
    W = _integrate_series(H**2 * g / 2 + sig * g, 2, {P0: p, P1: _dphi(p), P2: _dphi(_dphi(p))})
    W = sp.expand(W.subs(c0, c0sol))
    target = sp.pi + 2 * sp.pi * sig + eps**2 * sum(E(k) * P[k] * Q[k] for k in modes)
    assert _zero(W - target), sp.simplify(W - target)
    return (
        "(1/2)int H^2 ds + sigma L = pi + 2 pi sigma_hat + sum_{m>=2} E_m |p_m|^2 "
        "(units kappa/R), area held fixed; its gradient (Parseval) is -R^2 F_n"
    )


# ----------------------------------------------------------------------------------------
# Section 3/4/6: 2D Stokes flow inside/outside the unit circle
# ----------------------------------------------------------------------------------------
def _lap(F):
    return sp.diff(F, r, 2) + sp.diff(F, r) / r + sp.diff(F, phi, 2) / r**2


def stokes_fields(terms, eta, mm):
    """Stream function psi = sum c r^k sin(mm phi) (+ nothing else).

    u_r = (1/r) dpsi/dphi, u_phi = -dpsi/dr.  Pressure from grad p = eta lap u, i.e.
    dp/dr = (eta/r) d(lap psi)/dphi.  Returns u_r, u_phi, p, T_rr, T_rphi and the residuals
    of both momentum equations and of the continuity equation (all must vanish)."""
    psi = sum(c * r**k for c, k in terms) * sp.sin(mm * phi)
    ur = sp.diff(psi, phi) / r
    up = -sp.diff(psi, r)
    w = sp.expand(_lap(psi) / sp.sin(mm * phi))
    pr = 0
    for t in sp.Add.make_args(w):
        if t == 0:
            continue
        c, k = t.as_coeff_exponent(r)
        pr += eta * c * mm / k * r**k
    pr = pr * sp.cos(mm * phi)
    res = (
        sp.simplify(eta * (_lap(ur) - ur / r**2 - 2 / r**2 * sp.diff(up, phi)) - sp.diff(pr, r)),
        sp.simplify(
            eta * (_lap(up) - up / r**2 + 2 / r**2 * sp.diff(ur, phi)) - sp.diff(pr, phi) / r
        ),
        sp.simplify(sp.diff(r * ur, r) / r + sp.diff(up, phi) / r),
    )
    Trr = -pr + 2 * eta * sp.diff(ur, r)
    Trp = eta * (r * sp.diff(up / r, r) + sp.diff(ur, phi) / r)
    return ur, up, pr, Trr, Trp, res


def _on_circle(e, kind, mm):
    base = sp.cos(mm * phi) if kind == "c" else sp.sin(mm * phi)
    q = sp.simplify((e / base).subs(r, 1))
    assert sp.simplify(sp.diff(q, phi)) == 0, q
    return q


def solve_circle(mm, fn, flow=0, perm=psih, lm=lam):
    """Circle R = 1, viscosity lm inside, 1 outside.

    Membrane normal force fn cos(mm phi) (shape part, e.g. -E_m p) plus the force of a tension
    perturbation s cos(mm phi): normal -s cos(mm phi) (the -H sigma term, H = 1) and tangential
    d sigma/ds = -mm s sin(mm phi).  Far field: extensional flow psi = flow r^2 sin(2phi)/2,
    i.e. u = flow (x, -y) (only with mm = 2).  Membrane velocity = fluid velocity
    + perm * (normal force) n; local inextensibility: d v_phi/dphi + v_r = 0 at r = 1.
    Unknowns: 2 inner, 2 outer stream-function coefficients and s.
    Returns dict with s, normal membrane velocity V (coefficient of cos mm phi) and residuals."""
    a1, a2, b1, b2, s = sp.symbols("a1 a2 b1 b2 s")
    inner = stokes_fields([(a1, mm), (a2, mm + 2)], lm, mm)
    outer_terms = [(b1, -mm), (b2, 2 - mm)]
    if flow != 0:
        assert mm == 2
        outer_terms.append((flow / 2, 2))
    outer = stokes_fields(outer_terms, 1, mm)
    assert all(x == 0 for x in inner[5] + outer[5]), "Stokes equations not satisfied"
    uri, upi, _, Trri, Trpi, _ = inner
    uro, upo, _, Trro, Trpo, _ = outer
    Fn = fn - s
    eqs = [
        sp.Eq(_on_circle(uri, "c", mm), _on_circle(uro, "c", mm)),
        sp.Eq(_on_circle(upi, "s", mm), _on_circle(upo, "s", mm)),
        sp.Eq(_on_circle(Trri, "c", mm) - _on_circle(Trro, "c", mm), Fn),
        sp.Eq(_on_circle(Trpi, "s", mm) - _on_circle(Trpo, "s", mm), -mm * s),
        sp.Eq(mm * _on_circle(upi, "s", mm) + _on_circle(uri, "c", mm) + perm * Fn, 0),
    ]
    sol = sp.solve(eqs, [a1, a2, b1, b2, s], dict=True)
    assert len(sol) == 1
    sol = sol[0]
    V = sp.simplify((_on_circle(uri, "c", mm) + perm * Fn).subs(sol))
    return dict(s=sp.factor(sol[s]), V=sp.factor(V), sol=sol)


def check_stokes_mobility():
    fm = sp.symbols("f_m", real=True)
    res = solve_circle(m, fm, perm=0)
    assert _zero(res["s"]), res["s"]  # tension perturbation vanishes at linear order
    mob = sp.simplify(res["V"] / fm)
    assert _zero(mob - m / (2 * (1 + lam) * (m**2 - 1))), mob
    # with f_m = -E_m p_m: tau dp_m/dt = V = -beta_m E_m p_m = -(A_m sigma + Gamma_m) p_m
    assert _zero(beta(m) * E(m) - (A_(m) * sig + Gam(m)))
    # flat-membrane limit at lambda = 1: rate ~ m^3/4 = kappa k^3/(4 eta) with k = m/R
    assert sp.limit((A_(m, 1) * sig + Gam(m, 1)) / m**3, m, sp.oo) == sp.Rational(1, 4)
    return (
        "normal velocity = +|m|/(2(1+lambda)(m^2-1)) f_m (outward force -> outward "
        "motion), tension perturbation s_m = 0; beta_m E_m = A_m sigma_hat + Gamma_m; "
        "large m: kappa k^3/(4 eta) at lambda=1"
    )


def check_flow_forcing():
    res = solve_circle(2, 0, flow=gd, perm=0)
    assert _zero(res["V"] - 2 * gd / (1 + lam)), res["V"]
    assert _zero(res["s"] + 2 * gd), res["s"]  # tension mode -2 eta gammadot R cos 2phi
    # projection on p_{+-2}: R dp/dt = V cos 2phi, cos 2phi = (e^{2i phi}+e^{-2i phi})/2,
    # p = sum p_m e^{i m phi}/sqrt(2pi)  =>  dp_{+-2}/dt = sqrt(2pi) V/2
    forcing = sp.sqrt(2 * sp.pi) * res["V"] / 2
    assert _zero(forcing - sp.sqrt(2 * sp.pi) * gd / (1 + lam))
    # without inextensibility (a drop with uniform tension) the answer would differ:
    return (
        "u=gammadot(x,-y) on an inextensible circle: V = 2 gammadot R cos2phi/(1+lambda), "
        "sigma_2 = -2 eta gammadot R cos2phi; tau dp_{+-2}/dt = chi"
    )


def check_tension_formula():
    """d Delta/dt = 0 with modes 2..4 (complex) gives the section-4 tension."""
    chi = sp.symbols("chi", real=True)
    modes = [2, 3, 4]
    x = {k: sp.Symbol(f"x{k}", real=True) for k in modes}
    y = {k: sp.Symbol(f"y{k}", real=True) for k in modes}
    pm = {k: x[k] + sp.I * y[k] for k in modes}
    dp = {k: (chi if k == 2 else 0) - (A_(k) * sig + Gam(k)) * pm[k] for k in modes}
    dDelta = sum((k**2 - 1) * 2 * sp.re(sp.conjugate(pm[k]) * dp[k]) for k in modes)
    sol = sp.solve(sp.Eq(sp.expand(dDelta), 0), sig)[0]
    ab2 = {k: x[k] ** 2 + y[k] ** 2 for k in modes}
    target = (3 * chi * x[2] - sum((k**2 - 1) * Gam(k) * ab2[k] for k in modes)) / sum(
        (k**2 - 1) * A_(k) * ab2[k] for k in modes
    )
    assert _zero(sol - target)
    # thesis (3.28): sums over +-m double numerator and denominator: 6 chi Re p2 form
    Gbar_pm = 2 * sum((k**2 - 1) * Gam(k) * ab2[k] for k in modes)
    Abar_pm = 2 * sum((k**2 - 1) * A_(k) * ab2[k] for k in modes)
    assert _zero((6 * chi * x[2] - Gbar_pm) / Abar_pm - target)
    # steady state with all excess length in p2 (real, > 0)
    p2 = sp.symbols("p2", positive=True)
    sig_ss = sp.solve(sp.Eq(chi - (A_(2) * sig + Gam(2)) * p2, 0), sig)[0]
    assert _zero(sig_ss - ((1 + lam) * chi / p2 - sp.Rational(5, 2)))
    t_only2 = target.subs({x[3]: 0, y[3]: 0, x[4]: 0, y[4]: 0, y[2]: 0, x[2]: p2})
    assert _zero(t_only2 - sig_ss)
    # right after a reversal chi -> -chi with the same shape
    assert _zero(t_only2.subs(chi, -chi) - (-(1 + lam) * chi / p2 - sp.Rational(5, 2)))
    return (
        "sigma_hat = (3 chi Re p2 - sum (m^2-1)Gamma_m|p_m|^2)/sum (m^2-1)A_m|p_m|^2 "
        "(= thesis 3.28 with +-m sums); steady (1+lambda)chi/|p2| - 5/2; after reversal "
        "-(1+lambda)chi/|p2| - 5/2"
    )


def check_unstable_band():
    mm = sp.symbols("mm", positive=True)
    growth = -(A_(mm) * sig + Gam(mm))
    # growth > 0  <=>  m^2 < 3/2 - sigma
    assert _zero(sp.factor(growth) + mm * (mm**2 - sp.Rational(3, 2) + sig) / (2 * (1 + lam)))
    crit = sp.solve(sp.diff(growth, mm), mm)
    assert len(crit) == 1 and _zero(crit[0] - sp.sqrt((sp.Rational(3, 2) - sig) / 3)), crit
    assert _zero(sp.diff(growth, mm, 2).subs(mm, crit[0]) + 6 * crit[0] / (2 * (1 + lam)))
    # example: sigma = -100 -> band m < 10.1, continuous maximiser 5.83; best integer
    s_ex = -100
    g_int = {k: float(growth.subs({sig: s_ex, lam: 1, mm: k})) for k in range(2, 12)}
    best = max(g_int, key=g_int.get)
    mstar = float(crit[0].subs(sig, s_ex))
    assert best in (math.floor(mstar), math.ceil(mstar))
    return (
        f"unstable iff m^2 < 3/2 - sigma_hat; growth max at m = sqrt((3/2 - sigma_hat)/3) "
        f"exactly for continuous m (e.g. sigma_hat=-100: {mstar:.2f}, best integer {best})"
    )


# ----------------------------------------------------------------------------------------
# Section 5: noise
# ----------------------------------------------------------------------------------------
def check_ou_equipartition():
    k, b, h, Th, bt, Em = sp.symbols("k b h Theta beta E_m", positive=True)
    # complex OU: dp = -k p dt + b dW, E|dW|^2 = dt: stationary <|p|^2> = b^2/(2k)
    sstat = b**2 / (2 * k)
    assert _zero(sstat.subs({b: sp.sqrt(2 * bt * Th), k: bt * Em}) - Th / Em)
    # exact increment over h: variance of int_0^h e^{-k(h-s)} b dW(s)
    sv = sp.symbols("sv", positive=True)
    var = sp.integrate(sp.exp(-2 * k * (h - sv)) * b**2, (sv, 0, h))
    var = var.subs({b: sp.sqrt(2 * bt * Th), k: bt * Em})
    assert _zero(var - Th / Em * (1 - sp.exp(-2 * bt * Em * h)))
    # on the constraint surface sum E_m(sigma)|p|^2 = sum E_m(0)|p|^2 + sigma Delta
    x2, x3 = sp.symbols("x2 x3", positive=True)
    lhs = E(2) * x2 + E(3) * x3
    rhs = E(2, 0) * x2 + E(3, 0) * x3 + sig * (3 * x2 + 8 * x3)
    assert _zero(lhs - rhs)
    return (
        "<|p_m|^2> = Theta/E_m; exact OU increment variance Theta(1-e^{-2 beta E h})/E_m; "
        "sum E_m(sigma)|p_m|^2 = sum E_m(0)|p_m|^2 + sigma Delta"
    )


def ito_drift_rate_symbolic(modes=(2, 3)):
    """E[dDelta]/dt of one Ito Euler-Maruyama step with the noisy (projected) tension."""
    dt, Th = sp.symbols("dt Theta", positive=True)
    x = {k: sp.Symbol(f"x{k}", real=True) for k in modes}
    y = {k: sp.Symbol(f"y{k}", real=True) for k in modes}
    g1 = {k: sp.Symbol(f"g{k}a", real=True) for k in modes}
    g2 = {k: sp.Symbol(f"g{k}b", real=True) for k in modes}
    Am = {k: A_(k) for k in modes}
    bm = {k: sp.sqrt(2 * beta(k) * Th) for k in modes}
    ab2 = {k: x[k] ** 2 + y[k] ** 2 for k in modes}
    Abar = sum((k**2 - 1) * Am[k] * ab2[k] for k in modes)
    # noise increments xi = b sqrt(dt/2)(g1 + i g2), written as (real, imag) pairs
    xr = {k: bm[k] * sp.sqrt(dt / 2) * g1[k] for k in modes}
    xi = {k: bm[k] * sp.sqrt(dt / 2) * g2[k] for k in modes}
    # noisy tension increment from d Delta = 0 at first order: S = sum (m^2-1) Re(conj(p) xi)/Abar
    S = sum((k**2 - 1) * (x[k] * xr[k] + y[k] * xi[k]) for k in modes) / Abar
    # projected noise eta_m = xi_m - A_m p_m S ; second-order (Ito) change of Delta
    quad = sum(
        (k**2 - 1) * ((xr[k] - Am[k] * x[k] * S) ** 2 + (xi[k] - Am[k] * y[k] * S) ** 2)
        for k in modes
    )
    quad = sp.expand(quad)
    gs = [g1[k] for k in modes] + [g2[k] for k in modes]
    poly = sp.Poly(quad, *gs)
    expct = 0
    for mon, c in poly.terms():
        if all(e % 2 == 0 for e in mon) and sum(mon) == 2:
            expct += c  # E[g^2] = 1
        elif sum(mon) != 0 and any(e % 2 for e in mon):
            pass  # odd moments vanish
        else:
            assert sum(mon) in (0, 2)
            expct += c
    rate = sp.simplify(expct / dt)
    Qsum = sum((k**2 - 1) * Am[k] ** 2 * ab2[k] for k in modes)
    closed = Th * (2 * sum(Am[k] for k in modes) - Qsum / Abar)
    return rate, closed, x, y


def check_ito_drift():
    rate, closed, x, y = ito_drift_rate_symbolic()
    assert _zero(rate - closed), sp.simplify(rate - closed)
    assert not rate.has(sp.Symbol("dt", positive=True))
    return (
        "Ito-EM: E[dDelta]/dt = sum (m^2-1) E|projected noise|^2/dt = Theta[2 sum_m A_m - "
        "sum (m^2-1)A_m^2|p_m|^2 / sum (m^2-1)A_m|p_m|^2] > 0, independent of dt"
    )


def check_ito_drift_montecarlo(nsamp=200000, seed=1):
    """Numeric: one EM noise step on a fixed state, mean dDelta/dt vs the closed form."""
    rng = np.random.default_rng(seed)
    M = 8
    ms = np.arange(2, M + 1)
    lm, Th, dt = 1.0, 1e-3, 1e-4
    Am = ms / (2 * (1 + lm))
    bm = np.sqrt(2 * ms / (2 * (1 + lm) * (ms**2 - 1)) * Th)
    p = rng.normal(size=ms.size) * 0.05 + 1j * rng.normal(size=ms.size) * 0.05
    w = ms**2 - 1
    Abar = np.sum(w * Am * np.abs(p) ** 2)
    xi = (
        bm
        * np.sqrt(dt / 2)
        * (rng.normal(size=(nsamp, ms.size)) + 1j * rng.normal(size=(nsamp, ms.size)))
    )
    S = np.sum(w * np.real(np.conj(p) * xi), axis=1) / Abar
    pn = p + xi - Am * p * S[:, None]
    dD = np.sum(w * (np.abs(pn) ** 2 - np.abs(p) ** 2), axis=1)
    est = dD.mean() / dt
    err = dD.std() / math.sqrt(nsamp) / dt
    closed = Th * (2 * Am.sum() - np.sum(w * Am**2 * np.abs(p) ** 2) / Abar)
    assert abs(est - closed) < 5 * err + 1e-12, (est, closed, err)
    return f"M={M}: Monte-Carlo rate {est:.4e} +- {err:.1e}, closed form {closed:.4e}"


def _constrained_run(scheme, dt, T, npath=400, M=6, lam=1.0, Th=1e-3, seed=0):
    """Mode SDE with the noisy tension (projected noise), Ito EM or stochastic Heun."""
    rng = np.random.default_rng(seed)
    ms = np.arange(2, M + 1)
    w = ms**2 - 1
    A = ms / (2 * (1 + lam))
    G = ms * (ms**2 - 1.5) / (2 * (1 + lam))
    b = np.sqrt(2 * ms / (2 * (1 + lam) * (ms**2 - 1)) * Th)
    p = np.zeros((npath, ms.size), complex)
    p[:, 0], p[:, 1], p[:, 2] = 0.14, 0.03, 0.02j
    D0 = np.sum(w * np.abs(p) ** 2, 1)

    def inc(q, dW):
        out = -G * q * dt + b * dW
        sdt = np.sum(w * np.real(np.conj(q) * out), 1) / np.sum(w * A * np.abs(q) ** 2, 1)
        return out - A * q * sdt[:, None]

    for _ in range(int(round(T / dt))):
        dW = math.sqrt(dt / 2) * (rng.normal(size=p.shape) + 1j * rng.normal(size=p.shape))
        k1 = inc(p, dW)
        p = p + k1 if scheme == "em" else p + (k1 + inc(p + k1, dW)) / 2
    dD = np.sum(w * np.abs(p) ** 2, 1) - D0
    pr = np.array([0.14, 0.03, 0.02, 0.0, 0.0])
    pred = Th * (2 * A.sum() - np.sum(w * A**2 * pr**2) / np.sum(w * A * pr**2)) * T
    return float(dD.mean()), pred


def check_heun_vs_em():
    T = 0.04
    em1, pred = _constrained_run("em", 4e-4, T)
    em2, _ = _constrained_run("em", 1e-4, T)
    h1, _ = _constrained_run("heun", 4e-4, T)
    h2, _ = _constrained_run("heun", 1e-4, T)
    assert abs(em1 / pred - 1) < 0.05 and abs(em2 / pred - 1) < 0.05, (em1, em2, pred)
    assert abs(h1) < 1e-3 * abs(em1) and abs(h2) < abs(h1) / 3, (h1, h2)
    return (
        f"mean Delta drift over t=0.04 tau (M=6, Theta=1e-3): EM {em1:.2e} (dt=4e-4), "
        f"{em2:.2e} (dt=1e-4), predicted {pred:.2e}; stochastic Heun {h1:.1e}, {h2:.1e}"
    )


# ----------------------------------------------------------------------------------------
# Section 6: permeable membrane
# ----------------------------------------------------------------------------------------
def check_permeable():
    fm = sp.symbols("f_m", real=True)
    res = solve_circle(m, fm, perm=psih)
    mob = sp.simplify(res["V"] / fm)
    target = (
        m**2
        * (1 + 2 * (1 + lam) * m * psih)
        / (2 * (1 + lam) * (m + 2 * (1 + lam) * psih) * (m**2 - 1))
    )
    assert _zero(mob - target), mob
    # first order in psihat: beta_m + psihat
    ser = sp.series(mob, psih, 0, 2).removeO()
    assert _zero(ser - (beta(m) + psih))
    # large psihat: the mobility saturates at m^3/(2(1+lambda)(m^2-1))
    assert _zero(sp.limit(mob, psih, sp.oo) - m**3 / (2 * (1 + lam) * (m**2 - 1)))
    # tension perturbation is no longer zero
    assert _zero(res["s"] - 2 * fm * psih * (1 + lam) / (m + 2 * (1 + lam) * psih))
    # flow forcing with permeation (m = 2)
    rf = solve_circle(2, 0, flow=gd, perm=psih)
    fac = sp.simplify(rf["V"] / (2 * gd / (1 + lam)))
    assert _zero(fac - (1 + 2 * (1 + lam) * psih) / (1 + (1 + lam) * psih)), fac
    assert _zero(sp.series(fac, psih, 0, 2).removeO() - (1 + (1 + lam) * psih))
    return (
        "tau*rate_m = m^2(1+2(1+l)m psihat)(m^2-3/2+sigma)/(2(1+l)(m+2(1+l)psihat)) "
        "= (beta_m+psihat)E_m + O(psihat^2); sigma_m = 2(1+l)psihat f_m/(m+2(1+l)psihat); "
        "flow forcing multiplied by (1+2(1+l)psihat)/(1+(1+l)psihat) = 1+(1+l)psihat+..."
    )


def check_permeable_m0_and_length():
    # m = 0: area rate = int V_n ds = int u_n ds (=0, incompressible) + psi int F_n ds
    F0, _, _ = membrane_force_linear()
    Pih = sp.symbols("Pihat", real=True)
    Rdot = psih * (F0 - Pih)  # in units R/tau: dR/dt = psi[(kappa/R^3)(1/2-sigma)-Pi]
    assert _zero(Rdot - psih * (sp.Rational(1, 2) - sig - Pih))
    # length conservation d/dt[R(2pi+Delta)] = 0 with modes 2..3 (real amplitudes suffice)
    chi = sp.symbols("chi", real=True)
    x2, x3 = sp.symbols("x2 x3", real=True)
    modes = {2: x2, 3: x3}
    rho = Rdot  # tau R'/R
    dp = {
        k: (chi if k == 2 else 0) - rho * v - (beta(k) + psih) * E(k) * v for k, v in modes.items()
    }
    Delta = sum((k**2 - 1) * v**2 for k, v in modes.items())
    dDelta = sum((k**2 - 1) * 2 * v * dp[k] for k, v in modes.items())
    eq = sp.expand(rho * (2 * sp.pi + Delta) + dDelta)
    assert sp.degree(eq, sig) == 1  # affine in sigma: one linear equation
    sol = sp.solve(eq, sig)[0]
    B = sum((k**2 - 1) ** 2 * (beta(k) + psih) * v**2 for k, v in modes.items())
    G = sum(
        (k**2 - 1) ** 2 * (beta(k) + psih) * (k**2 - sp.Rational(3, 2)) * v**2
        for k, v in modes.items()
    )
    Pp = psih * (2 * sp.pi - Delta)
    closed = (Pp * (sp.Rational(1, 2) - Pih) + 6 * chi * x2 - 2 * G) / (Pp + 2 * B)
    assert _zero(sol - closed)
    # impermeable limit reduces to section 4
    s0 = closed.subs(psih, 0)
    t4 = (3 * chi * x2 - 3 * Gam(2) * x2**2 - 8 * Gam(3) * x3**2) / (
        3 * A_(2) * x2**2 + 8 * A_(3) * x3**2
    )
    assert _zero(s0 - t4)
    return (
        "dR/dt = psi[(kappa/R^3)(1/2-sigma_hat)-Pi]; length constraint is affine in "
        "sigma_hat; sigma_hat = [psihat(2pi-Delta)(1/2-Pihat)+6chi Re p2-2G]/"
        "[psihat(2pi-Delta)+2B] (real p_m shown; complex identical)"
    )


def check_flow_field_and_printed_518():
    """u = gammadot (x, -y): u_r = gammadot r cos2phi, u_phi = -gammadot r sin2phi, div = 0;
    the thesis's (5.18) with u_phi = +S r sin2phi/sqrt(2pi) is not divergence-free."""
    x, y = r * sp.cos(phi), r * sp.sin(phi)
    ux, uy = gd * x, -gd * y
    ur = sp.simplify(ux * sp.cos(phi) + uy * sp.sin(phi))
    up = sp.simplify(-ux * sp.sin(phi) + uy * sp.cos(phi))
    assert _zero(ur - gd * r * sp.cos(2 * phi)) and _zero(up + gd * r * sp.sin(2 * phi))
    div = lambda a, b: sp.simplify(sp.diff(r * a, r) / r + sp.diff(b, phi) / r)  # noqa: E731
    assert _zero(div(ur, up))
    S = sp.symbols("S")
    printed = div(S * r * sp.cos(2 * phi), S * r * sp.sin(2 * phi))
    assert _zero(printed - 4 * S * sp.cos(2 * phi))
    # stream function used in solve_circle: psi = gammadot r^2 sin(2phi)/2
    psi = gd * r**2 * sp.sin(2 * phi) / 2
    assert _zero(sp.diff(psi, phi) / r - ur) and _zero(-sp.diff(psi, r) - up)
    return (
        "u=gammadot(x,-y) is u_r = gammadot r cos2phi, u_phi = -gammadot r sin2phi; printed "
        "(5.18) has div u = 4 S cos2phi/sqrt(2pi) != 0"
    )


def check_rescaling_R0():
    """Mode equations with a shrinking R written in tau0 = eta R0^3/kappa units, rho = R/R0."""
    R0, Rt, kap, eta, psi, Pi, T, kB, c = sp.symbols(
        "R0 R kappa eta psi Pi Theta_d kBT c", positive=True
    )
    rho = Rt / R0
    tau0, tauR = eta * R0**3 / kap, eta * Rt**3 / kap
    # dimensional rates
    elastic = kap / (eta * Rt**3)  # times beta E
    perm = psi * kap / Rt**4  # times E   (R dp/dt = psi F_n^(1) = -psi kappa E p / R^3)
    Rdot = psi * (kap / Rt**3 * c - Pi)  # c = 1/2 - sigma_hat
    assert _zero(tau0 * elastic - rho**-3)
    assert _zero(tau0 * perm - (eta * psi / R0) * rho**-4)
    assert _zero(tau0 * Rdot / R0 - (eta * psi / R0) * (rho**-3 * c - Pi * R0**3 / kap))
    # noise: tau_R dp = sqrt(2 beta Theta_R) dW(t/tau_R), Theta_R = kT2d R/kappa
    ThR = T * Rt / kap
    Th0 = T * R0 / kap
    var_tau0 = 2 * ThR / tauR * tau0  # variance per unit tau0-time (per 2 beta)
    assert _zero(var_tau0 - 2 * Th0 * rho**-2)
    return (
        "tau0 dp_m = chi0 delta - tau0(R'/R)p - [rho^-3 beta_m + psihat0 rho^-4]E_m p + "
        "sqrt(2 beta_m Theta0) rho^-1 dW; tau0 d rho/dt = psihat0[rho^-3(1/2-sigma) - Pihat0]"
    )


# ----------------------------------------------------------------------------------------
# Section 7: stability of explicit schemes on y' = -k y
# ----------------------------------------------------------------------------------------
def check_explicit_stability():
    z = sp.symbols("z", positive=True)
    amp = {"euler": 1 - z, "heun": 1 - z + z**2 / 2, "rk4": 1 - z + z**2 / 2 - z**3 / 6 + z**4 / 24}
    lim = {}
    for name, a in amp.items():
        roots = [sp.N(x) for x in sp.solve(sp.Eq(a, -1), z) if x.is_real and x > 0]
        if name == "heun":  # 1 - z + z^2/2 >= 1/2 > -1: limit from a = 1
            roots = [sp.N(x) for x in sp.solve(sp.Eq(a, 1), z) if x.is_real and x > 0]
        if name == "rk4":
            roots = [sp.nsolve(a - 1, z, 2.8)]
        lim[name] = float(min(roots))
    assert abs(lim["euler"] - 2) < 1e-12 and abs(lim["heun"] - 2) < 1e-12
    assert abs(lim["rk4"] - 2.785293563) < 1e-8, lim
    return (
        f"real-axis stability: Euler {lim['euler']:.3f}, Heun {lim['heun']:.3f}, "
        f"RK4 {lim['rk4']:.4f}  (dt < limit/max rate)"
    )


# ----------------------------------------------------------------------------------------
# Section 9: IB kernel, springs, Odijk
# ----------------------------------------------------------------------------------------
def check_peskin_kernel():
    xs = sp.symbols("x", nonnegative=True)
    ph1 = lambda q: (3 - 2 * q + sp.sqrt(1 + 4 * q - 4 * q**2)) / 8  # noqa: E731
    ph2 = lambda q: (5 - 2 * q - sp.sqrt(-7 + 12 * q - 4 * q**2)) / 8  # noqa: E731
    # grid points at distances x, 1-x (inner branch) and 1+x, 2-x (outer branch), 0<=x<=1
    w = {-1: ph2(1 + xs), 0: ph1(xs), 1: ph1(1 - xs), 2: ph2(2 - xs)}
    d = {-1: -1 - xs, 0: -xs, 1: 1 - xs, 2: 2 - xs}
    vals = [sp.Rational(1, 7), sp.Rational(1, 3), sp.Rational(5, 8), sp.Rational(9, 10)]
    for v in vals:
        s0 = sp.nsimplify(sp.N(sum(w.values()).subs(xs, v), 30))
        s1 = sp.N(sum(d[k] * w[k] for k in w).subs(xs, v), 30)
        se = sp.N((w[0] + w[2]).subs(xs, v), 30)
        sq = sp.N(sum(ww**2 for ww in w.values()).subs(xs, v), 30)
        assert abs(s0 - 1) < 1e-25 and abs(s1) < 1e-25 and abs(se - sp.Rational(1, 2)) < 1e-25
        assert abs(sq - sp.Rational(3, 8)) < 1e-25
    return "Peskin 4-point (2.22): sum = 1, even/odd sums = 1/2, first moment 0, sum phi^2 = 3/8"


def check_springs():
    X = sp.symbols("X0:3 Y0:3", real=True)
    P = [sp.Matrix([X[i], X[3 + i]]) for i in range(3)]
    lL, dL = sp.symbols("lambda_L DeltaL", positive=True)
    ds = lambda a, b: sp.sqrt((b - a).dot(b - a))  # noqa: E731
    EL = lL / 2 * ((ds(P[0], P[1]) - dL) ** 2 + (ds(P[1], P[2]) - dL) ** 2)
    grad = sp.Matrix([sp.diff(EL, X[1]), sp.diff(EL, X[4])])
    FL = lambda i: lL * (ds(P[i], P[i + 1]) - dL) * (P[i + 1] - P[i]) / ds(P[i], P[i + 1])  # noqa
    diff = sp.simplify(-grad - (FL(1) - FL(0)))
    assert diff == sp.zeros(2, 1)
    return "(A.7)-(A.8): -dE_L/dX_i = F_[i],L - F_[i-1],L"


def check_odijk():
    q, kap, F, kT, Lc = sp.symbols("q kappa F kT L", positive=True)
    # one transverse direction: <y'^2> = int dq/(2pi) q^2 kT/(kappa q^4 + F q^2)
    yp2 = sp.integrate(kT / (kap * q**2 + F), (q, -sp.oo, sp.oo)) / (2 * sp.pi)
    assert _zero(yp2 - kT / (2 * sp.sqrt(kap * F)))
    short_2d = Lc * yp2 / 2  # L0 - <L_proj> = (1/2) int <y'^2> dx
    assert _zero(short_2d / (Lc * kT / sp.sqrt(kap * F)) - sp.Rational(1, 4))
    short_3d = 2 * short_2d  # two transverse directions
    assert _zero(short_3d / (Lc * kT / sp.sqrt(kap * F)) - sp.Rational(1, 2))
    return "Odijk: c = 1/4 with one transverse direction (2D), c = 1/2 with two (3D)"


# ----------------------------------------------------------------------------------------
# optional: direct 2D Stokeslet sum at lambda = 1 (section 4)
# ----------------------------------------------------------------------------------------
def stokeslet_flow_check(n=4000, delta=0.02, gdot=1.0):
    """lambda = 1: u(x) = u_inf + (1/4pi) int [-log|d| I + d d/|d|^2] f ds.

    Circle R = 1, force = tension mode s cos2phi: f = -s cos2phi n - 2 s sin2phi t (per length).
    Evaluate inside at r = 1 - k delta (k = 1, 2, 3) and extrapolate quadratically to r = 1
    (the velocity is continuous but its normal derivative jumps, so use one side only);
    pick s by inextensibility."""
    th = 2 * np.pi * (np.arange(n) + 0.5) / n
    ys = np.stack([np.cos(th), np.sin(th)], 1)
    nrm = ys.copy()
    tan = np.stack([-np.sin(th), np.cos(th)], 1)
    ds = 2 * np.pi / n

    def vel(force, pts):
        d = pts[:, None, :] - ys[None, :, :]
        d2 = np.sum(d**2, -1)
        fd = np.sum(d * force[None, :, :], -1)
        u = (-0.5 * np.log(d2))[..., None] * force[None, :, :] + d * (fd / d2)[..., None]
        return u.sum(1) * ds / (4 * np.pi)

    ne = 64
    pe = 2 * np.pi * np.arange(ne) / ne
    out = {}
    for key, force in {
        "s": -np.cos(2 * th)[:, None] * nrm - 2 * np.sin(2 * th)[:, None] * tan,
    }.items():
        acc = 0
        for k, wgt in ((1, 3.0), (2, -3.0), (3, 1.0)):
            pts = (1 - k * delta) * np.stack([np.cos(pe), np.sin(pe)], 1)
            acc = acc + wgt * vel(force, pts)
        out[key] = acc
    er = np.stack([np.cos(pe), np.sin(pe)], 1)
    ep = np.stack([-np.sin(pe), np.cos(pe)], 1)
    uinf = gdot * np.stack([np.cos(pe), -np.sin(pe)], 1)  # on r = 1
    ur_s = np.sum(out["s"] * er, 1)
    up_s = np.sum(out["s"] * ep, 1)
    ur_i = np.sum(uinf * er, 1)
    up_i = np.sum(uinf * ep, 1)
    c2, s2 = np.cos(2 * pe), np.sin(2 * pe)
    U = lambda v: 2 * np.mean(v * c2)  # noqa: E731
    Vv = lambda v: 2 * np.mean(v * s2)  # noqa: E731
    # inextensibility for mode 2: 2 V + U = 0 with total = inf + s * (tension response)
    s = -(2 * Vv(up_i) + U(ur_i)) / (2 * Vv(up_s) + U(ur_s))
    Vn = U(ur_i) + s * U(ur_s)
    return Vn, s


def check_stokeslet_flow():
    Vn, s = stokeslet_flow_check()
    assert abs(Vn - 1.0) < 2e-3 and abs(s + 2.0) < 4e-3, (Vn, s)
    return (
        f"lambda=1 Stokeslet sum: V/(gammadot R) = {Vn:.4f} (theory 2/(1+lambda) = 1), "
        f"tension mode {s:.4f} (theory -2)"
    )


CHECKS = [
    check_si_numbers,
    check_inertia_numbers,
    check_area_length,
    check_ellipse_spectra,
    check_normal_force,
    check_energy,
    check_stokes_mobility,
    check_flow_forcing,
    check_flow_field_and_printed_518,
    check_tension_formula,
    check_unstable_band,
    check_ou_equipartition,
    check_ito_drift,
    check_ito_drift_montecarlo,
    check_heun_vs_em,
    check_permeable,
    check_permeable_m0_and_length,
    check_rescaling_R0,
    check_explicit_stability,
    check_peskin_kernel,
    check_springs,
    check_odijk,
    check_stokeslet_flow,
]


def main() -> int:
    nfail = 0
    for chk in CHECKS:
        t0 = time.perf_counter()
        try:
            detail = chk()
            status = "PASS"
        except Exception as exc:  # report and continue
            detail = f"{type(exc).__name__}: {exc}"
            status = "FAIL"
            nfail += 1
        print(f"[{status}] {chk.__name__} ({time.perf_counter() - t0:.1f}s): {detail}")
    print(f"{len(CHECKS) - nfail}/{len(CHECKS)} checks passed")
    return 1 if nfail else 0


if __name__ == "__main__":
    sys.exit(main())

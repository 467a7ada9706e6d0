"""Permeable vesicle with a shrinking (or growing) radius R(t) under osmotic pressure.

Physics: docs/model.md section 6 (derivation, sympy-checked) and docs/permeable.md (the model
as implemented, SI conversion, measured numbers). Thesis (Wang 2019) chapter 5, eqs.
5.4, 5.9-5.10, 5.15-5.24; where the printed equations differ, docs/model.md 10 says why.

Units (docs/model.md 6, "Units with a shrinking R"): time in tau0 = eta_out R0^3 / kappa of
the initial equal-area radius R0; rho = R / R0; psi0 = eta_out psi / R0; Pi in kappa / R0^3;
sigma_hat = sigma R^2 / kappa in the *current* R (so E_m and the unstable band
m^2 - 3/2 + sigma_hat < 0 read as in the impermeable model). With psi = psi0 / rho:

    tau0 drho/dt = psi0 [rho^-3 (1/2 - sigma) - Pi]                   (m = 0; model.md 6)
    tau0 dp_m    = [chi0 f_chi delta_m2 - g p_m - rho^-3 A_m F_m (m^2 - 3/2 + sigma) p_m] dt
                   + rho^-1 sqrt(2 beta_m F_m Theta0) dW_m               (m >= 2)

with g = tau0 rho'/rho, A_m = m / (2(1+lam)) and the permeable mobility factor F_m(psi):
"exact"    F_m = (1 + c m)/(1 + c/m),  c = 2(1+lam) psi  (docs/model.md 6, exact linear rate),
           f_chi = (1 + c)/(1 + c/2)                       (docs/model.md 6, flow forcing);
"additive" F_m = 1 + c (m^2 - 1)/m, i.e. (beta_m + psi) E_m (thesis 5.19-5.20), f_chi = 1.
The noise uses the same mobility (fluctuation-dissipation with beta_m F_m; docs/permeable.md 2,
a modelling choice: the thesis's 5.24 gives no amplitude), so it follows R(t) as rho^-1.
The tension sigma solves the one linear equation d[rho (2 pi + Delta)] = 0 at every stage
(docs/model.md 6, "Length conservation"; replaces the thesis's 5.22-5.23).

At psi0 = 0 every formula reduces, operation by operation, to modes/_kernels.py, so a
psi = 0 run reproduces modes.simulate to round-off (tests/test_permeable.py).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from modes import _kernels as K
from modes.flows import Custom
from modes.geometry import excess_length
from modes.integrators import get_scheme
from modes.model import Coefficients
from modes.osmosis import LAW_EXP, LAW_NONE, LAW_VANTHOFF
from modes.result import Result
from modes.scene import Scene

TWO_PI = 2.0 * math.pi
METHODS = ("euler", "rk2", "rk4", "etd2", "em", "heun")
MAX_SLOPE = 0.3  # quasi-circular bound on the slope |r_phi / r| one mode may reach (docs 5)


# --------------------------------------------------------------------------------------------
# numba kernels
# --------------------------------------------------------------------------------------------
@njit(cache=True)
def _pi_at(lawc, lawp, t, rho):
    """Osmotic pressure Pi in kappa/R0^3 (docs/permeable.md 3; thesis 5.6, 5.9-5.10)."""
    if lawc == LAW_EXP:
        return lawp[0] * math.exp(-lawp[1] * t)
    if lawc == LAW_VANTHOFF:
        return lawp[0] - lawp[1] / (rho * rho)
    return 0.0


@njit(cache=True)
def _coefs(rho, psi0, lam, exact, mm, A, G, b, q, gam, bn):
    """Mode coefficients at radius rho (docs/model.md 6): q_m = rho^-3 A_m F_m (tension part),
    gam_m = rho^-3 Gamma_m F_m (bending part), bn_m = b_m sqrt(F_m) / rho (noise). Returns
    the flow-forcing factor f_chi. At psi0 = 0, rho = 1 these are A, Gamma, b exactly."""
    inv3 = 1.0 / (rho * rho * rho)
    c = 2.0 * (1.0 + lam) * (psi0 / rho)
    for k in range(q.shape[0]):
        m = mm[k]
        if exact:
            F = (1.0 + c * m) / (1.0 + c / m)
        else:
            F = 1.0 + c * (m * m - 1.0) / m
        q[k] = inv3 * A[k] * F
        gam[k] = inv3 * G[k] * F
        bn[k] = b[k] * math.sqrt(F) / rho
    if exact:
        return (1.0 + c) / (1.0 + 0.5 * c)
    return 1.0


@njit(cache=True)
def _increment(p, rho, t, chi, dt, psi0, lam, exact, mm, A, G, w, b, xr, has_noise, sq,
               lawc, lawp, q, gam, bn, out):  # fmt: skip
    """out = increment of p over dt; returns (sigma dt, increment of rho) (docs/model.md 6).

    Raw r_m = (chi f_chi delta_m2 - gam_m p_m) dt + bn_m dW_m; the tension impulse solves
    (drho/rho)(2 pi - Delta) + 2 sum w Re(conj(p) r) - 2 (sigma dt) sum w q |p|^2 = 0 with
    drho/rho = a0 - a1 sigma dt, a0 = psi0 (rho^-3/2 - Pi) dt / rho, a1 = psi0 rho^-4."""
    n = p.shape[0]
    fchi = _coefs(rho, psi0, lam, exact, mm, A, G, b, q, gam, bn)
    for k in range(n):
        out[k] = -gam[k] * p[k] * dt
    out[0] += chi * fchi * dt
    if has_noise:
        for k in range(n):
            out[k] += bn[k] * sq * (xr[k, 0] + 1j * xr[k, 1])
    num = 0.0
    den = 0.0
    dl = 0.0
    for k in range(n):
        pr = p[k].real
        pi = p[k].imag
        a2 = pr * pr + pi * pi
        num += w[k] * (pr * out[k].real + pi * out[k].imag)
        den += w[k] * q[k] * a2
        dl += w[k] * a2
    inv3 = 1.0 / (rho * rho * rho)
    pim = _pi_at(lawc, lawp, t, rho)
    a0 = psi0 * (0.5 * inv3 - pim) * dt / rho
    a1 = psi0 * inv3 / rho
    lev = TWO_PI - dl
    sdt = (a0 * lev + 2.0 * num) / (a1 * lev + 2.0 * den)
    gdt = a0 - a1 * sdt
    for k in range(n):
        out[k] -= q[k] * p[k] * sdt
    if gdt != 0.0:
        for k in range(n):
            out[k] -= gdt * p[k]
    return sdt, rho * gdt


@njit(cache=True)
def _tension(p, rho, t, chi, psi0, lam, exact, mm, A, G, w, b, lawc, lawp, q, gam, bn):
    """Deterministic tension of the state (docs/model.md 6, length conservation):
    sigma = [a0 (2 pi - Delta) + 2 (3 chi f_chi Re p_2 - sum w gam |p|^2)] /
            [a1 (2 pi - Delta) + 2 sum w q |p|^2]  (a0, a1 per unit time).
    Also returns g = tau0 rho'/rho."""
    fchi = _coefs(rho, psi0, lam, exact, mm, A, G, b, q, gam, bn)
    num = 3.0 * chi * fchi * p[0].real
    den = 0.0
    dl = 0.0
    for k in range(p.shape[0]):
        a2 = p[k].real * p[k].real + p[k].imag * p[k].imag
        num -= w[k] * gam[k] * a2
        den += w[k] * q[k] * a2
        dl += w[k] * a2
    inv3 = 1.0 / (rho * rho * rho)
    pim = _pi_at(lawc, lawp, t, rho)
    a0 = psi0 * (0.5 * inv3 - pim) / rho
    a1 = psi0 * inv3 / rho
    lev = TWO_PI - dl
    sig = (a0 * lev + 2.0 * num) / (a1 * lev + 2.0 * den)
    return sig, a0 - a1 * sig


@njit(cache=True)
def integrate_permeable(
    scheme, p, rs, n0, nsteps, dt, psi0, lam, exact, mm, A, G, w, b, xi, has_noise, lawc,
    lawp, code, fp, tab, st, save_every, n_total, save_p, save_t, save_sigma, save_savg,
    save_chi, save_delta, save_rho, save_pi, isave, rev, nrev, dmax,
):  # fmt: skip
    """Advance (p, rho = rs[0]) in place by nsteps steps (global steps n0..n0+nsteps-1).

    The step structure of every scheme is that of modes/_kernels.integrate_chunk with rho as
    one more (real) component whose linear part is zero. Returns (status, isave, nrev):
    status 0 ok, 1 blow-up (non-finite, Delta > dmax, rho outside (0, 10)); then p, rho hold
    the last good state and st[4] the time of failure."""
    n = p.shape[0]
    k1 = np.empty(n, np.complex128)
    k2 = np.empty(n, np.complex128)
    k3 = np.empty(n, np.complex128)
    k4 = np.empty(n, np.complex128)
    qq = np.empty(n, np.complex128)
    p_old = np.empty(n, np.complex128)
    q = np.empty(n)
    gam = np.empty(n)
    bn = np.empty(n)
    rt = np.empty(n)
    ex = np.empty(n)
    ph1 = np.empty(n)
    ph2 = np.empty(n)
    xr = np.zeros((n, 2))
    sq = math.sqrt(0.5 * dt)
    status = 0
    for j in range(nsteps):
        gstep = n0 + j
        t = gstep * dt
        sign = st[0]
        if code == K.THRESHOLD and st[2] == 0.0 and t >= fp[1] - 1e-9 * dt:
            st[0] = -st[0]
            sign = st[0]
            st[2] = 1.0
            if nrev < rev.shape[0]:
                rev[nrev] = t
            nrev += 1
        if has_noise:
            for k in range(n):
                xr[k, 0] = xi[j, k, 0]
                xr[k, 1] = xi[j, k, 1]
        for k in range(n):
            p_old[k] = p[k]
        rho = rs[0]
        rho_old = rho
        sdt = 0.0
        if scheme == K.EULER or scheme == K.EM:
            c0 = K._stage_chi(code, fp, tab, j, 0, t, 0.0, dt, sign)
            sdt, dr = _increment(p, rho, t, c0, dt, psi0, lam, exact, mm, A, G, w, b, xr,
                                 has_noise, sq, lawc, lawp, q, gam, bn, k1)  # fmt: skip
            for k in range(n):
                p[k] += k1[k]
            rho = rho + dr
        elif scheme == K.HEUN or scheme == K.SHEUN:
            c0 = K._stage_chi(code, fp, tab, j, 0, t, 0.0, dt, sign)
            c1 = K._stage_chi(code, fp, tab, j, 1, t, 1.0, dt, sign)
            s1, d1 = _increment(p, rho, t, c0, dt, psi0, lam, exact, mm, A, G, w, b, xr,
                                has_noise, sq, lawc, lawp, q, gam, bn, k1)  # fmt: skip
            for k in range(n):
                k3[k] = p[k] + k1[k]
            s2, d2 = _increment(k3, rho + d1, t + dt, c1, dt, psi0, lam, exact, mm, A, G, w,
                                b, xr, has_noise, sq, lawc, lawp, q, gam, bn, k2)  # fmt: skip
            for k in range(n):
                p[k] += 0.5 * (k1[k] + k2[k])
            rho = rho + 0.5 * (d1 + d2)
            sdt = 0.5 * (s1 + s2)
        elif scheme == K.RK4:
            c0 = K._stage_chi(code, fp, tab, j, 0, t, 0.0, dt, sign)
            ch = K._stage_chi(code, fp, tab, j, 1, t, 0.5, dt, sign)
            c1 = K._stage_chi(code, fp, tab, j, 2, t, 1.0, dt, sign)
            s1, d1 = _increment(p, rho, t, c0, dt, psi0, lam, exact, mm, A, G, w, b, xr,
                                False, sq, lawc, lawp, q, gam, bn, k1)  # fmt: skip
            for k in range(n):
                qq[k] = p[k] + 0.5 * k1[k]
            s2, d2 = _increment(qq, rho + 0.5 * d1, t + 0.5 * dt, ch, dt, psi0, lam, exact,
                                mm, A, G, w, b, xr, False, sq, lawc, lawp, q, gam, bn,
                                k2)  # fmt: skip
            for k in range(n):
                qq[k] = p[k] + 0.5 * k2[k]
            s3, d3 = _increment(qq, rho + 0.5 * d2, t + 0.5 * dt, ch, dt, psi0, lam, exact,
                                mm, A, G, w, b, xr, False, sq, lawc, lawp, q, gam, bn,
                                k3)  # fmt: skip
            for k in range(n):
                qq[k] = p[k] + k3[k]
            s4, d4 = _increment(qq, rho + d3, t + dt, c1, dt, psi0, lam, exact, mm, A, G, w,
                                b, xr, False, sq, lawc, lawp, q, gam, bn, k4)  # fmt: skip
            for k in range(n):
                p[k] += (k1[k] + 2.0 * k2[k] + 2.0 * k3[k] + k4[k]) / 6.0
            rho = rho + (d1 + 2.0 * d2 + 2.0 * d3 + d4) / 6.0
            sdt = (s1 + 2.0 * s2 + 2.0 * s3 + s4) / 6.0
        elif scheme == K.ETD2:
            # ETD2RK on the linear part frozen at the step's state: rate_m = q_m sigma_n +
            # gam_m + g_n (docs/permeable.md 2; docs/model.md 7 for the impermeable form);
            # rho has no linear part, so its update is Heun's.
            c0 = K._stage_chi(code, fp, tab, j, 0, t, 0.0, dt, sign)
            c1 = K._stage_chi(code, fp, tab, j, 1, t, 1.0, dt, sign)
            sig_n, g_n = _tension(p, rho, t, c0, psi0, lam, exact, mm, A, G, w, b, lawc,
                                  lawp, q, gam, bn)  # fmt: skip
            for k in range(n):
                rt[k] = q[k] * sig_n + gam[k] + g_n
                z = -rt[k] * dt
                ex[k] = math.exp(z)
                ph1[k], ph2[k] = K._phi12(z)
            s1, d1 = _increment(p, rho, t, c0, dt, psi0, lam, exact, mm, A, G, w, b, xr,
                                False, sq, lawc, lawp, q, gam, bn, k1)  # fmt: skip
            for k in range(n):
                k1[k] = k1[k] + rt[k] * dt * p[k]
                k3[k] = ex[k] * p[k] + ph1[k] * k1[k]
            s2, d2 = _increment(k3, rho + d1, t + dt, c1, dt, psi0, lam, exact, mm, A, G, w,
                                b, xr, False, sq, lawc, lawp, q, gam, bn, k2)  # fmt: skip
            for k in range(n):
                k2[k] = k2[k] + rt[k] * dt * k3[k]
                p[k] = k3[k] + ph2[k] * (k2[k] - k1[k])
            rho = rho + 0.5 * (d1 + d2)
            sdt = 0.5 * (s1 + s2)
        # ---- health check (numerical failure is a result, docs/model.md 7)
        bad = not (math.isfinite(rho) and 0.0 < rho < 10.0)
        dnow = 0.0
        if not bad:
            for k in range(n):
                a = p[k]
                if not (math.isfinite(a.real) and math.isfinite(a.imag)):
                    bad = True
                    break
                dnow += w[k] * (a.real * a.real + a.imag * a.imag)
        if not bad and dnow > dmax:
            bad = True
        if bad:
            for k in range(n):
                p[k] = p_old[k]
            rs[0] = rho_old
            status = 1
            st[4] = gstep * dt
            break
        rs[0] = rho
        st[3] += sdt
        if sdt / dt > st[6]:
            st[6] = sdt / dt
        tn = (gstep + 1) * dt
        if code == K.THRESHOLD and st[2] == 1.0:
            a2 = math.sqrt(p[0].real * p[0].real + p[0].imag * p[0].imag)
            if st[1] == 0.0 and a2 < fp[2]:
                st[1] = 1.0
            elif st[1] == 1.0 and a2 >= fp[2]:
                st[0] = -st[0]
                st[1] = 0.0
                if nrev < rev.shape[0]:
                    rev[nrev] = tn
                nrev += 1
        if (gstep + 1) % save_every == 0 or gstep + 1 == n_total:
            chi_now = K._chi(code, fp, tn - K._NUDGE * dt, st[0])
            if code == K.TABLE:
                chi_now = tab[j, tab.shape[1] - 1]
            for k in range(n):
                save_p[isave, k] = p[k]
            save_t[isave] = tn
            save_chi[isave] = chi_now
            sg, _g = _tension(p, rho, tn, chi_now, psi0, lam, exact, mm, A, G, w, b, lawc,
                              lawp, q, gam, bn)  # fmt: skip
            save_sigma[isave] = sg
            save_savg[isave] = st[3] / (((gstep + 1) - st[5]) * dt)
            save_delta[isave] = dnow
            save_rho[isave] = rho
            save_pi[isave] = _pi_at(lawc, lawp, tn, rho)
            st[3] = 0.0
            st[5] = gstep + 1
            isave += 1
    return status, isave, nrev


# --------------------------------------------------------------------------------------------
# Python layer
# --------------------------------------------------------------------------------------------
def mobility_factor(m: np.ndarray | int, psi: float, lam: float, mobility: str) -> np.ndarray:
    """F_m(psi_hat) with tau rate_m = A_m F_m (m^2 - 3/2 + sigma) (docs/model.md 6):
    exact (1 + c m)/(1 + c/m), additive 1 + c (m^2-1)/m, c = 2 (1 + lam) psi_hat."""
    m = np.asarray(m, dtype=float)
    c = 2.0 * (1.0 + lam) * psi
    if mobility == "exact":
        return (1.0 + c * m) / (1.0 + c / m)
    if mobility == "additive":
        return 1.0 + c * (m * m - 1.0) / m
    raise ValueError(f"mobility must be 'exact' or 'additive', got {mobility!r}")


def permeable_rates(M: int, lam: float, sigma: float, psi: float, mobility: str) -> np.ndarray:
    """tau rate_m = beta^psi_m E_m for m = 2..M in the current units (docs/model.md 6)."""
    m = np.arange(2, M + 1, dtype=float)
    return m / (2.0 * (1.0 + lam)) * mobility_factor(m, psi, lam, mobility) * (m * m - 1.5 + sigma)


def per_mode_excess(max_slope: float = MAX_SLOPE) -> float:
    """Largest Delta one mode can hold while its slope |r_phi/r| = 2 m |p_m| / sqrt(2 pi)
    stays below max_slope: (m^2 - 1)|p_m|^2 < (max_slope sqrt(2 pi) / 2)^2 for every m
    (docs/permeable.md 5; a quasi-circular guard, not physics)."""
    return (max_slope * math.sqrt(2.0 * math.pi) / 2.0) ** 2


def predicted_shrinkage(scene: Scene) -> tuple[float, float]:
    """(rho_min, Delta needed) for the scene's osmosis (docs/permeable.md 5): rho_min from
    tau0 drho/dt >= -psi0 Pi (the bending and tension terms dropped), bounded below by the
    van 't Hoff equilibrium; Delta needed = (2 pi + Delta0) / rho_min - 2 pi."""
    d0 = float(excess_length(scene.initial_modes()))
    law = scene.osmosis
    if law is None:
        return 1.0, d0
    rho = 1.0 - scene.params.psi * law.integral_bound(scene.t_end)
    eq = law.equilibrium_rho()
    if eq is not None:
        rho = max(rho, min(eq, 1.0))
    if rho <= 0.0:
        return rho, math.inf
    return rho, (TWO_PI + d0) / rho - TWO_PI


def check_resolvable(scene: Scene, max_slope: float = MAX_SLOPE) -> float:
    """Raise ValueError if the predicted shrinkage needs more excess length than the M - 1
    modes hold under the slope bound (docs/permeable.md 5). Returns the Delta needed."""
    rho, need = predicted_shrinkage(scene)
    cap = (scene.M - 1) * per_mode_excess(max_slope)
    if need > cap:
        m_need = math.ceil(need / per_mode_excess(max_slope)) + 1 if math.isfinite(need) else None
        law = scene.osmosis
        arg = "c_out" if law is not None and law.code == LAW_VANTHOFF else "Pi0"
        more = f"use M >= {m_need} modes" if m_need is not None else "the radius would reach 0"
        raise ValueError(
            f"osmosis ({arg} = {getattr(law, arg)!r}, psi = {scene.params.psi!r}) would shrink "
            f"R to {rho:.4g} R0, which needs Delta = {need:.4g}, more excess length than "
            f"M = {scene.M} modes resolve ({cap:.4g} at slope <= {max_slope} per mode): "
            f"{more}, or reduce {arg}, psi or t_end"
        )
    return need


def simulate_permeable(
    scene: Scene,
    method: str = "rk2",
    dt: float | None = None,
    *,
    save_every: int = 1,
    seed: int | np.random.SeedSequence | None = None,
    xi: np.ndarray | None = None,
    progress: bool | None = None,
    blowup: float = 4.0,
    max_slope: float = MAX_SLOPE,
) -> Result:
    """Integrate a permeable scene (docs/permeable.md; docs/model.md 6). psi may be 0 (then
    it is the impermeable model on this kernel, equal to modes.simulate to round-off).

    method: euler, rk2, rk4, etd2 (deterministic), em, heun (stochastic). dt in tau0 (None:
    modes.suggest_dt of the scene). Arguments as modes.simulate. blowup: a run whose Delta
    exceeds blowup * max(Delta0, predicted Delta needed) is stopped with status 1.
    max_slope: the quasi-circular bound of `check_resolvable`.

    The Result's t is in tau0, sigma in kappa / R(t)^2, delta = Delta(t) = L/R(t) - 2 pi, and
    R = R/R0, area = pi (R/R0)^2 (in R0^2), Pi (kappa / R0^3) are filled."""
    from modes.solve import run_chunks, suggest_dt

    if method not in METHODS:
        raise ValueError(f"method {method!r} has no permeable kernel; choose from {METHODS}")
    scheme = get_scheme(method)
    if dt is not None and (not math.isfinite(dt) or dt <= 0):
        raise ValueError(f"dt must be a finite number > 0, got {dt!r}")
    if int(save_every) != save_every or save_every < 1:
        raise ValueError(f"save_every must be an integer >= 1, got {save_every!r}")
    if scene.noise and scheme.kind != "stochastic":
        raise ValueError(f"method {method!r} is deterministic but the scene has noise on")
    if scene.params.tension is not None:
        raise ValueError("a permeable scene needs the length constraint: params.tension=None")
    p0 = scene.initial_modes()
    delta0 = float(excess_length(p0))
    if delta0 <= 0:
        raise ValueError("Delta (excess length) of the initial shape must be > 0")
    need = check_resolvable(scene, max_slope)
    if dt is None:
        dt = suggest_dt(scene.replace(params=scene.params.__class__(lam=scene.params.lam,
                                                                    theta=scene.params.theta)),
                        method)  # fmt: skip
    n_steps = max(1, int(round(scene.t_end / dt)))
    dt_used = scene.t_end / n_steps
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    seed_int = seed if isinstance(seed, int) else None

    par = scene.params
    coef = Coefficients.build(scene.M, par.lam, par.theta if scene.noise else 0)
    nm = scene.M - 1
    mm = scene.m.astype(float)
    has_noise = bool(scene.noise)
    exact = par.mobility == "exact"
    law = scene.osmosis
    lawc = LAW_NONE if law is None else law.code
    lawp = np.zeros(2) if law is None else law.kernel_params()
    flow = scene.flow
    fp = flow.kernel_params(delta0)
    if xi is not None:
        xi = np.ascontiguousarray(xi, dtype=np.float64)
        if xi.shape != (n_steps, nm, 2):
            raise ValueError(f"xi must have shape {(n_steps, nm, 2)}, got {xi.shape}")
    rng = np.random.Generator(np.random.PCG64(ss)) if has_noise and xi is None else None
    dmax = blowup * max(delta0, need)

    n_save = n_steps // save_every + (0 if n_steps % save_every == 0 else 1) + 1
    save_p = np.empty((n_save, nm), np.complex128)
    save_t, save_sigma, save_savg = np.empty(n_save), np.empty(n_save), np.empty(n_save)
    save_chi, save_delta = np.empty(n_save), np.empty(n_save)
    save_rho, save_pi = np.empty(n_save), np.empty(n_save)
    chi0 = flow.chi_at(0.0)
    tmp = [np.empty(nm) for _ in range(3)]
    sig0, _ = _tension(p0, 1.0, 0.0, chi0, par.psi, par.lam, exact, mm, coef.A, coef.Gamma,
                       coef.w, coef.b, lawc, lawp, *tmp)  # fmt: skip
    save_p[0], save_t[0], save_chi[0] = p0, 0.0, chi0
    save_sigma[0] = save_savg[0] = sig0
    save_delta[0], save_rho[0] = delta0, 1.0
    save_pi[0] = _pi_at(lawc, lawp, 0.0, 1.0)
    rev = np.zeros(10_000)
    st = np.array([1.0, 0.0, 0.0, 0.0, -1.0, 0.0, sig0])
    p = p0.copy()
    rs = np.array([1.0])

    def chunk_fn(n0: int, ns: int, x: np.ndarray, tab: np.ndarray, isave: int, nrev: int):
        return integrate_permeable(
            scheme.code, p, rs, n0, ns, dt_used, float(par.psi), float(par.lam), exact, mm,
            coef.A, coef.Gamma, coef.w, coef.b, x, has_noise, lawc, lawp, flow.code, fp, tab,
            st, int(save_every), n_steps, save_p, save_t, save_sigma, save_savg, save_chi,
            save_delta, save_rho, save_pi, isave, rev, nrev, dmax,
        )  # fmt: skip

    status, isave, nrev, wall = run_chunks(
        chunk_fn, n_steps, nm, has_noise, xi, rng, flow, scheme, dt_used, progress,
        f"{scene.name} [{method}, permeable]",
    )  # fmt: skip
    info: dict[str, Any] = {
        "n_steps": n_steps,
        "dt_requested": dt,
        "wall_time_s": wall,
        "delta0": delta0,
        "delta_needed": need,
        "permeable": True,
        "mobility": par.mobility,
        "units": "t in tau0, R in R0, area in R0^2, Pi in kappa/R0^3, sigma in kappa/R(t)^2",
    }
    if status == 0:
        message = "success"
    else:
        t_fail = float(st[4])
        rho_f = float(rs[0])
        sig_max = float(st[6])
        rate = float(np.max(permeable_rates(scene.M, par.lam, sig_max, par.psi / rho_f,
                                            par.mobility))) / rho_f**3  # fmt: skip
        info.update(t_fail=t_fail, sigma_max=sig_max, R_fail=rho_f)
        if scheme.explicit:
            pred = scheme.stability / max(rate, 1e-300)
            info["predicted_stable_dt"] = pred
            message = (
                f"numerical instability: explicit {method} blew up at t = {t_fail:.6g} tau0 "
                f"with dt = {dt_used:.4g} (R = {rho_f:.5g} R0); at the largest tension of the "
                f"run (sigma = {sig_max:.4g}) the largest linear rate is {rate:.4g}, so the "
                f"predicted stable step is dt < {scheme.stability:.4g}/rate = {pred:.4g}"
            )
        else:
            message = (
                f"amplitudes left the model's range at t = {t_fail:.6g} tau0 (Delta > "
                f"{dmax:.4g}, or R outside (0, 10) R0); R = {rho_f:.5g} R0"
            )
    reversal = list(rev[: min(nrev, rev.shape[0])]) + flow.known_reversals(scene.t_end)
    chi_saved = save_chi[:isave]
    if isinstance(flow, Custom):
        tt = np.maximum(save_t[:isave] - K._NUDGE * dt_used, 0.0)
        chi_saved = np.array([flow.chi_at(t) for t in tt])
    R = save_rho[:isave].copy()
    return Result(
        t=save_t[:isave].copy(), m=scene.m, p=save_p[:isave].copy(),
        sigma=save_sigma[:isave].copy(), sigma_avg=save_savg[:isave].copy(),
        chi=chi_saved.copy(), delta=save_delta[:isave].copy(),
        reversal_times=np.array(sorted(reversal)), status=int(status), message=message,
        scene=scene, method=method, dt=dt_used, save_every=int(save_every), seed=seed_int,
        info=info, R=R, area=math.pi * R * R, Pi=save_pi[:isave].copy(),
    )  # fmt: skip


def length_ratio(res: Result) -> np.ndarray:
    """L(t) / L(0) = R (2 pi + Delta) / (2 pi + Delta0) (conserved; docs/model.md 6)."""
    if res.R is None:
        raise ValueError("not a permeable result (R is None)")
    return res.R * (TWO_PI + res.delta) / (TWO_PI + res.delta[0])


__all__ = [
    "METHODS",
    "check_resolvable",
    "length_ratio",
    "mobility_factor",
    "per_mode_excess",
    "permeable_rates",
    "predicted_shrinkage",
    "simulate_permeable",
]

"""Private numba kernels of the mode model. They take arrays and write into `out` arrays.

State: complex p (length M - 1, m = 2..M) and, on a permeable scene, the radius ratio
rho = R / R0. Coefficients A, G (= Gamma), w (= m^2 - 1) and the noise amplitudes b
(docs/model.md sections 3-5). The flow protocol is (code, fp) as in modes/flows.py; `st` holds
the mutable protocol state [sign, armed, first_done, ...].

One kernel, `integrate_chunk`, serves every fixed-step scheme on both impermeable and
permeable scenes. Permeation is a compile-time option: the last argument `pm` is None on an
impermeable scene, and numba prunes every `pm is None` branch when it compiles that
specialization, so the impermeable kernel is today's operation for operation (bit-identical,
benchmarks/bitid_modes.py) and pays nothing per step for the option. On a permeable scene `pm`
is the tuple built by modes.permeable.kernel_data: (pmf, mm, wk, rs, save_rho, save_pi, b) with
the scalars pmf[PM_*], the mode numbers mm, work rows wk (q_m, gam_m, noise amplitude, frozen
rate), the state rs = [rho, rho at the step start], the saved R, Pi and the amplitudes b_m.

One increment function serves every scheme (docs/model.md 4 and 5): the raw increment
r = (chi delta_{m,2} - Gamma_m p_m) dt + b_m dW_m and the tension impulse
sigma dt = sum w Re(conj(p) r) / sum w A |p|^2 (so that d Delta = 0 to first order),
increment = r - A p (sigma dt). With dW = 0 this is dt times the deterministic drift.
With permeation (docs/model.md 6, docs/permeable.md 2) the coefficients are taken at the
stage's rho, A_m -> q_m = rho^-3 A_m F_m, Gamma_m -> rho^-3 Gamma_m F_m, b_m -> b_m sqrt(F_m) /
rho, the forcing is chi f_chi, the increment gains the dilation term -g p_m dt, rho gains
rho g dt (g = tau0 rho'/rho, the m = 0 law), and the tension impulse solves the one linear
equation d[rho (2 pi + Delta)] = 0 instead.

The default noisy heun (the Fixman drift and the projection, docs/stochastic.md 1 and 7) costs
about what the plain step costs (issue 22, docs/performance.md): the drift enters each stage
as a second tension-like impulse whose sum rides in the stage's pass (`_fixman_impulse`), and
the projection solves for its impulse from six moments of the state (one vectorized pass,
`_moments`) and scales the modes by a Taylor polynomial of exp (`_solve_projection`,
`_scale_modes`), with the Newton solve `_project` as the fallback. Both change the arithmetic
of those paths at round-off (benchmarks/bitid_fixman.py, bitid_modes.py); the plain paths
are operation for operation what they were.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from modes._threshold import amplitude as _th_amplitude
from modes._threshold import decide as _th_decide
from modes.osmosis import LAW_EXP, LAW_VANTHOFF

# flow codes (modes/flows.py)
STEADY, REVERSAL, THRESHOLD, SQUARE, SINE, TABLE = 0, 1, 2, 3, 4, 5
# scheme codes (modes/integrators)
EULER, HEUN, RK4, ETD2, EM, SHEUN, EXPOU = 0, 1, 2, 3, 4, 5, 6
# permeable scalars pmf[...] (modes/permeable.py kernel_data)
PM_PSI, PM_LAM, PM_EXACT, PM_LAWC, PM_LAWP0, PM_LAWP1, PM_L0, PM_DMAX, PM_SQ = range(9)
PM_SIZE = 9
TWO_PI = 2.0 * math.pi

_NUDGE = 1e-9  # stage times are taken inside the step (docs/model.md 8: piecewise protocols)
# Parts of a mode below _TINY are set to zero after each step. A deterministic run damps every
# mode it does not drive by tens of decades; left alone they become subnormal numbers, which
# made the arithmetic 5-7x slower (the thesis scene, rk2). 1e-150, so that squares in the
# tension sums stay normal too. A mode would have to grow by e^345 from there to reach 1
# (docs/numerics.md 1).
_TINY = 1e-150


@njit(cache=True)
def _chi(code, fp, t, sign):
    if code == STEADY:
        return fp[0]
    if code == REVERSAL:
        return fp[0] if t < fp[1] else -fp[0]
    if code == THRESHOLD:
        return sign * fp[0]
    if code == SQUARE:
        frac = (t / fp[1]) % 1.0
        return fp[0] if frac < 0.5 else -fp[0]
    if code == SINE:
        return fp[0] * math.sin(2.0 * math.pi * t / fp[1])
    return 0.0


@njit(cache=True)
def _stage_chi(code, fp, tab, j, s, t, c, dt, sign):
    if code == TABLE:
        return tab[j, s]
    cc = min(max(c, _NUDGE), 1.0 - _NUDGE)
    return _chi(code, fp, t + cc * dt, sign)


# --------------------------------------------------------------------------------------------
# permeation terms (docs/model.md 6, docs/permeable.md 2-3; thesis 5.4, 5.9-5.10, 5.15-5.24)
# --------------------------------------------------------------------------------------------
@njit(cache=True)
def _pi_at(lawc, lawp0, lawp1, t, rho):
    """Osmotic pressure Pi in kappa/R0^3 (docs/permeable.md 3; thesis 5.6, 5.9-5.10)."""
    if lawc == LAW_EXP:
        return lawp0 * math.exp(-lawp1 * t)
    if lawc == LAW_VANTHOFF:
        return lawp0 - lawp1 / (rho * rho)
    return 0.0


@njit(cache=True)
def _pm_pi(pm, t, rho):
    pmf = pm[0]
    return _pi_at(int(pmf[PM_LAWC]), pmf[PM_LAWP0], pmf[PM_LAWP1], t, rho)


@njit(cache=True)
def _pm_coefs(pm, rho, A, G):
    """Mode coefficients at radius rho into pm's work rows (docs/model.md 6):
    q_m = rho^-3 A_m F_m (tension part), gam_m = rho^-3 Gamma_m F_m (bending part),
    bn_m = b_m sqrt(F_m) / rho (noise amplitude). F_m(psi), psi = psi0/rho:
    exact (1 + c m)/(1 + c/m), additive 1 + c (m^2 - 1)/m, c = 2 (1 + lam) psi. Returns the
    flow-forcing factor f_chi ((1 + c)/(1 + c/2) exact, 1 additive). At psi0 = 0, rho = 1
    these are A, Gamma, b exactly."""
    pmf, mm, wk, b = pm[0], pm[1], pm[2], pm[6]
    exact = pmf[PM_EXACT] != 0.0
    inv3 = 1.0 / (rho * rho * rho)
    c = 2.0 * (1.0 + pmf[PM_LAM]) * (pmf[PM_PSI] / rho)
    for k in range(mm.shape[0]):
        m = mm[k]
        if exact:
            F = (1.0 + c * m) / (1.0 + c / m)
        else:
            F = 1.0 + c * (m * m - 1.0) / m
        wk[0, k] = inv3 * A[k] * F
        wk[1, k] = inv3 * G[k] * F
        wk[2, k] = b[k] * math.sqrt(F) / rho
    if exact:
        return (1.0 + c) / (1.0 + 0.5 * c)
    return 1.0


@njit(cache=True)
def _pm_a01(pm, t, rho, dl, dt):
    """(a0, a1, 2 pi - Delta) of the m = 0 law drho/rho = a0 - a1 sigma dt,
    a0 = psi0 (rho^-3/2 - Pi) dt / rho, a1 = psi0 rho^-4 (docs/model.md 6)."""
    psi0 = pm[0][PM_PSI]
    inv3 = 1.0 / (rho * rho * rho)
    a0 = psi0 * (0.5 * inv3 - _pm_pi(pm, t, rho)) * dt / rho
    a1 = psi0 * inv3 / rho
    return a0, a1, TWO_PI - dl


@njit(cache=True)
def _rho(pm):
    if pm is None:
        return 1.0
    return pm[3][0]


@njit(cache=True)
def _set_rho(pm, rho):
    if pm is not None:
        pm[3][0] = rho


@njit(cache=True)
def _mark_rho(pm):
    """Remember rho at the step start (rs[1]); `_restore_rho` goes back to it."""
    if pm is not None:
        pm[3][1] = pm[3][0]


@njit(cache=True)
def _restore_rho(pm):
    if pm is not None:
        pm[3][0] = pm[3][1]


# --------------------------------------------------------------------------------------------
# right-hand side
# --------------------------------------------------------------------------------------------
@njit(cache=True)
def _increment(p, rho, t, chi, dt, A, G, w, bdw, has_noise, fixed, sigma_fixed, pm, out, fx=None):
    """out = increment of p over dt (see module doc); returns (sigma*dt, increment of rho).
    Impermeable (pm None): real arithmetic, the first passes fused: the same operations per
    element in the same order as the complex form (a real times a complex compiles to a full
    complex multiplication), so the results are bit-identical and the step is ~1.2-1.5x
    faster (docs/performance.md). fx: the Fixman drift as `_heun_fused` applies it (the same
    operations, so the general stage loop and the fused path agree bit for bit). Permeable:
    the tension impulse solves
    (drho/rho)(2 pi - Delta) + 2 sum w Re(conj(p) r) - 2 (sigma dt) sum w q |p|^2 = 0 with
    drho/rho = (a0 - a1 sigma) dt (docs/permeable.md 2)."""
    n = p.shape[0]
    if pm is None:
        num = 0.0
        den = 0.0
        sa2 = 0.0
        for k in range(n):
            pr = p[k].real
            pi = p[k].imag
            g = -G[k]
            orr = g * pr * dt
            oi = g * pi * dt
            if k == 0:
                orr += chi * dt
            if has_noise:
                orr += bdw[k].real
                oi += bdw[k].imag
            out[k] = complex(orr, oi)
            if fx is not None:
                num += w[k] * (pr * orr + pi * oi)
                t = w[k] * A[k] * (pr * pr + pi * pi)
                den += t
                sa2 += t * A[k]
            elif not fixed:
                num += w[k] * (pr * orr + pi * oi)
                den += w[k] * A[k] * (pr * pr + pi * pi)
        if fx is not None:
            # the Fixman drift -(Theta/2) A_m^2 p_m / sum w A |p|^2 dt (docs/stochastic.md 1),
            # applied after the pass (`_fixman_impulse`): fxe = (Theta/2) dt / sum w A |p|^2
            fxe, sdt = _fixman_impulse(fx[0], dt, den, sa2, num, fixed, sigma_fixed)
            for k in range(n):
                cf = A[k] * (sdt + fxe * A[k])
                out[k] = complex(out[k].real - cf * p[k].real, out[k].imag - cf * p[k].imag)
            return sdt, 0.0
        if fixed:
            sdt = sigma_fixed * dt
        else:
            sdt = num / den
        for k in range(n):
            a = A[k]
            out[k] = complex(out[k].real - a * p[k].real * sdt, out[k].imag - a * p[k].imag * sdt)
        return sdt, 0.0
    fchi = _pm_coefs(pm, rho, A, G)
    wk = pm[2]
    num = 0.0
    den = 0.0
    dl = 0.0
    for k in range(n):
        pr = p[k].real
        pi = p[k].imag
        g = -wk[1, k]
        orr = g * pr * dt
        oi = g * pi * dt
        if k == 0:
            orr += chi * fchi * dt
        if has_noise:  # bdw holds the standard normals here, the amplitude is the stage's
            bs = wk[2, k] * pm[0][PM_SQ]
            orr += bs * bdw[k].real
            oi += bs * bdw[k].imag
        out[k] = complex(orr, oi)
        a2 = pr * pr + pi * pi
        num += w[k] * (pr * orr + pi * oi)
        den += w[k] * wk[0, k] * a2
        dl += w[k] * a2
    a0, a1, lev = _pm_a01(pm, t, rho, dl, dt)
    sdt = (a0 * lev + 2.0 * num) / (a1 * lev + 2.0 * den)
    gdt = a0 - a1 * sdt
    for k in range(n):
        a = wk[0, k]
        out[k] = complex(out[k].real - a * p[k].real * sdt, out[k].imag - a * p[k].imag * sdt)
    if gdt != 0.0:  # the dilation term -g p_m dt
        for k in range(n):
            out[k] = complex(out[k].real - gdt * p[k].real, out[k].imag - gdt * p[k].imag)
    return sdt, rho * gdt


@njit(cache=True)
def _tension_state(p, chi, A, G, w, fixed, sigma_fixed):
    """Deterministic tension of the state (docs/model.md 4)."""
    if fixed:
        return sigma_fixed
    num = 3.0 * chi * p[0].real
    den = 0.0
    for k in range(p.shape[0]):
        a2 = p[k].real * p[k].real + p[k].imag * p[k].imag
        num -= w[k] * G[k] * a2
        den += w[k] * A[k] * a2
    return num / den


@njit(cache=True)
def _tension_g(p, rho, t, chi, A, G, w, fixed, sigma_fixed, pm):
    """(sigma, g) of the state: the deterministic tension and g = tau0 rho'/rho. Impermeable:
    `_tension_state`, g = 0. Permeable (docs/model.md 6, length conservation):
    sigma = [a0 (2 pi - Delta) + 2 (3 chi f_chi Re p_2 - sum w gam |p|^2)] /
            [a1 (2 pi - Delta) + 2 sum w q |p|^2], g = a0 - a1 sigma.
    Leaves the coefficients at rho in pm's work rows."""
    if pm is None:
        return _tension_state(p, chi, A, G, w, fixed, sigma_fixed), 0.0
    fchi = _pm_coefs(pm, rho, A, G)
    wk = pm[2]
    num = 3.0 * chi * fchi * p[0].real
    den = 0.0
    dl = 0.0
    for k in range(p.shape[0]):
        a2 = p[k].real * p[k].real + p[k].imag * p[k].imag
        num -= w[k] * wk[1, k] * a2
        den += w[k] * wk[0, k] * a2
        dl += w[k] * a2
    a0, a1, lev = _pm_a01(pm, t, rho, dl, 1.0)
    sig = (a0 * lev + 2.0 * num) / (a1 * lev + 2.0 * den)
    return sig, a0 - a1 * sig


@njit(cache=True)
def _frozen_rates(sig_n, g_n, A, G, pm):
    """Permeable: wk[3] = q_m sigma_n + gam_m + g_n, the linear rate frozen at the step start
    (after `_tension_g`, which left q, gam at that state in wk). Impermeable: nothing."""
    if pm is not None:
        wk = pm[2]
        for k in range(wk.shape[1]):
            wk[3, k] = wk[0, k] * sig_n + wk[1, k] + g_n


@njit(cache=True)
def _delta(p, w):
    d = 0.0
    for k in range(p.shape[0]):
        d += w[k] * (p[k].real * p[k].real + p[k].imag * p[k].imag)
    return d


@njit(cache=True)
def _project(p, A, w, delta0):
    """Restore Delta(p) = delta0 by a tension impulse s: p_m <- p_m exp(-A_m s) (a 1D Newton
    solve; docs/model.md 7). Returns s."""
    n = p.shape[0]
    s = 0.0
    for _it in range(50):
        f = -delta0
        fp = 0.0
        for k in range(n):
            a2 = (p[k].real * p[k].real + p[k].imag * p[k].imag) * math.exp(-2.0 * A[k] * s)
            f += w[k] * a2
            fp -= 2.0 * w[k] * A[k] * a2
        ds = -f / fp
        s += ds
        if abs(ds) < 1e-15 * (1.0 + abs(s)):
            break
    for k in range(n):
        p[k] *= math.exp(-A[k] * s)
    return s


# The projection from moments (issue 22; docs/stochastic.md 7). The impulse s of `_project`
# solves F(s) = sum w |p|^2 exp(-2 A s) = delta0; with the moments mu_j = sum w A^j |p|^2,
# j < _NMOM, of the state F(s) = sum_j mu_j (-2 s)^j / j! up to a tail that is bounded by the
# last kept term: each term of mode k is the one before times 2 A_k |s| / (j + 1) <= y / (j + 1),
# y = 2 |s| max A, so tail <= term_J (y / (J + 1)) / (1 - y / (J + 1)). The series is used
# when that bound is below _PROJ_TOL delta0 and the modes are then scaled by the degree-5
# Taylor polynomial of exp(-A_k s), whose error is below _PROJ_TOL for A_k |s| <= _PROJ_XMAX;
# otherwise the exact Newton solve `_project` runs. Both errors are far below one rounding of
# a double (2^-53), so the result equals `_project`'s to round-off without an exp per mode.
_NMOM = 6
_PROJ_TOL = 2.0**-57
_PROJ_XMAX = (_PROJ_TOL * 720.0) ** (1.0 / 6.0)  # x^6 / 6! = _PROJ_TOL: 4.1e-3
_EXPC = (1.0, -1.0, 0.5, -1.0 / 6.0, 1.0 / 24.0, -1.0 / 120.0)  # exp(-x) to degree 5


@njit(cache=True, fastmath={"reassoc"})
def _moments(p, A, w, mom):
    """mom[j] = sum w A^j |p|^2, j < _NMOM. The one kernel allowed to reassociate its sums
    (fastmath "reassoc" only: NaN and inf propagate as usual), so that LLVM vectorizes them
    (several times faster than ordered sums); the order is then LLVM's, fixed for a
    compiled kernel (the same on the fused and the general path, both call this), and the
    moments differ from ordered sums by round-off only."""
    m0 = m1 = m2 = m3 = m4 = m5 = 0.0
    for k in range(p.shape[0]):
        pr = p[k].real
        pi = p[k].imag
        t = w[k] * (pr * pr + pi * pi)
        m0 += t
        a = A[k]
        t = t * a
        m1 += t
        t = t * a
        m2 += t
        t = t * a
        m3 += t
        t = t * a
        m4 += t
        t = t * a
        m5 += t
    mom[0] = m0
    mom[1] = m1
    mom[2] = m2
    mom[3] = m3
    mom[4] = m4
    mom[5] = m5


@njit(cache=True)
def _solve_projection(mom, delta0, amax):
    """The impulse s with sum_j c_j s^j = delta0, c_j = mom[j] (-2)^j / j!.
    Returns (s, Delta after the projection (delta0 to round-off), ok); ok False when the tail
    bound, the Taylor factor's range or the Newton convergence does not hold (or the moments
    are not finite): then the caller runs `_project`."""
    c0 = mom[0]
    c1 = -2.0 * mom[1]
    c2 = 2.0 * mom[2]
    c3 = (-4.0 / 3.0) * mom[3]
    c4 = (2.0 / 3.0) * mom[4]
    c5 = (-4.0 / 15.0) * mom[5]
    e = c0 - delta0
    # start: the series reversion of e + c1 s + c2 s^2 + c3 s^3 = 0 to third order in
    # u = -e / c1, relative error ~(2 A |s|)^3; then Newton steps on the degree-5 series, each
    # of which takes a relative error eps to ~2 A |s| eps^2: one step leaves below 1e-18 of s
    # at A |s| <= 1e-3, and a second runs when the first moved s by more than 1e-7 of itself
    r = 1.0 / c1
    u = -e * r
    g2 = c2 * r
    s = u * (1.0 + u * (-g2 + u * (2.0 * g2 * g2 - c3 * r)))
    for _it in range(2):
        f = e + s * (c1 + s * (c2 + s * (c3 + s * (c4 + s * c5))))
        fp = c1 + s * (2.0 * c2 + s * (3.0 * c3 + s * (4.0 * c4 + s * 5.0 * c5)))
        ds = f / fp
        s -= ds
        if not abs(ds) > 1e-7 * abs(s):  # (NaN: stops; rejected below)
            break
    x = amax * abs(s)
    y = 2.0 * x
    s2 = s * s
    tail = abs(c5) * (s2 * s2 * abs(s)) * (y / 6.0) / (1.0 - y / 6.0)
    ok = (math.isfinite(s) and math.isfinite(c5) and x <= _PROJ_XMAX and tail <= _PROJ_TOL * c0
          and abs(ds) <= 1e-7 * abs(s))  # fmt: skip
    return s, delta0, ok


@njit(cache=True)
def _scale_modes(p, A, s):
    """p_m <- p_m exp(-A_m s), exp by its degree-5 Taylor polynomial (A_m |s| <= _PROJ_XMAX)."""
    for k in range(p.shape[0]):
        x = A[k] * s
        f = _EXPC[0] + x * (
            _EXPC[1] + x * (_EXPC[2] + x * (_EXPC[3] + x * (_EXPC[4] + x * _EXPC[5])))
        )
        p[k] = complex(p[k].real * f, p[k].imag * f)


@njit(cache=True)
def _project_length(p, t, A, G, w, pm):
    """Permeable projection (docs/permeable.md 2): restore L = rho (2 pi + Delta) = L0 by a
    tension impulse s acting on the modes and on rho as the tension does in a step,
    p_m <- p_m exp(-q_m s), rho <- rho exp(-a1 s) (q, a1 at the current rho); 1D Newton on
    ln L(s) - ln L0. Returns s."""
    rho = pm[3][0]
    _pm_coefs(pm, rho, A, G)
    wk = pm[2]
    _a0, a1, _lev = _pm_a01(pm, t, rho, 0.0, 1.0)
    l0 = pm[0][PM_L0]
    n = p.shape[0]
    s = 0.0
    for _it in range(50):
        d = 0.0
        dd = 0.0
        for k in range(n):
            a2 = (p[k].real * p[k].real + p[k].imag * p[k].imag) * math.exp(-2.0 * wk[0, k] * s)
            d += w[k] * a2
            dd -= 2.0 * w[k] * wk[0, k] * a2
        f = math.log(rho) - a1 * s + math.log(TWO_PI + d) - math.log(l0)
        fp = -a1 + dd / (TWO_PI + d)
        ds = -f / fp
        s += ds
        if abs(ds) < 1e-15 * (1.0 + abs(s)):
            break
    for k in range(n):
        p[k] *= math.exp(-wk[0, k] * s)
    pm[3][0] = rho * math.exp(-a1 * s)
    return s


@njit(cache=True)
def _flush_tiny(p):
    """Set the parts of p below _TINY to zero (no subnormal arithmetic; see _TINY)."""
    for k in range(p.shape[0]):
        a = p[k]
        if abs(a.real) < _TINY or abs(a.imag) < _TINY:
            p[k] = complex(0.0 if abs(a.real) < _TINY else a.real,
                           0.0 if abs(a.imag) < _TINY else a.imag)  # fmt: skip


@njit(cache=True)
def _phi12(z):
    """phi1(z) = (e^z - 1)/z and phi2(z) = (e^z - 1 - z)/z^2, stable near z = 0."""
    if abs(z) < 1e-3:
        phi1 = 1.0 + z / 2.0 + z * z / 6.0 + z * z * z / 24.0
        phi2 = 0.5 + z / 6.0 + z * z / 24.0 + z * z * z / 120.0
    else:
        em1 = math.expm1(z)
        phi1 = em1 / z
        phi2 = (em1 - z) / (z * z)
    return phi1, phi2


@njit(cache=True)
def _one_step(scheme, p, t, dt, j, sign, code, fp, tab, A, G, w, bdw, has_noise, fixed,
              sigma_fixed, k1, k2, k3, k4, q, ex, ph1, ph2, pm, fx):  # fmt: skip
    """Advance p (in place; and rho, when pm is given) by one step of `scheme` from t to
    t + dt; returns sigma*dt, the tension impulse the step applied. bdw: this step's noise
    increments b dW (impermeable) or standard normals (permeable). rho is one more (real)
    component with no linear part: every scheme combines its stage increments as those of p
    (etd2 and expou: Heun's and the exponential Euler step of rho' = g rho)."""
    n = p.shape[0]
    rho = _rho(pm)
    sdt = 0.0
    if scheme == EULER or scheme == EM:
        c0 = _stage_chi(code, fp, tab, j, 0, t, 0.0, dt, sign)
        sdt, d1 = _increment(p, rho, t, c0, dt, A, G, w, bdw, has_noise, fixed, sigma_fixed,
                             pm, k1)  # fmt: skip
        for k in range(n):
            p[k] += k1[k]
        rho = rho + d1
    elif scheme == HEUN or scheme == SHEUN:
        c0 = _stage_chi(code, fp, tab, j, 0, t, 0.0, dt, sign)
        c1 = _stage_chi(code, fp, tab, j, 1, t, 1.0, dt, sign)
        s1, d1 = _increment(p, rho, t, c0, dt, A, G, w, bdw, has_noise, fixed, sigma_fixed,
                            pm, k1, fx)  # fmt: skip
        for k in range(n):
            q[k] = p[k] + k1[k]
        s2, d2 = _increment(q, rho + d1, t + dt, c1, dt, A, G, w, bdw, has_noise, fixed,
                            sigma_fixed, pm, k2, fx)  # fmt: skip
        for k in range(n):
            p[k] += 0.5 * (k1[k] + k2[k])
        rho = rho + 0.5 * (d1 + d2)
        sdt = 0.5 * (s1 + s2)
    elif scheme == RK4:
        c0 = _stage_chi(code, fp, tab, j, 0, t, 0.0, dt, sign)
        ch = _stage_chi(code, fp, tab, j, 1, t, 0.5, dt, sign)
        c1 = _stage_chi(code, fp, tab, j, 2, t, 1.0, dt, sign)
        s1, d1 = _increment(p, rho, t, c0, dt, A, G, w, bdw, False, fixed, sigma_fixed, pm,
                            k1)  # fmt: skip
        for k in range(n):
            q[k] = p[k] + 0.5 * k1[k]
        s2, d2 = _increment(q, rho + 0.5 * d1, t + 0.5 * dt, ch, dt, A, G, w, bdw, False,
                            fixed, sigma_fixed, pm, k2)  # fmt: skip
        for k in range(n):
            q[k] = p[k] + 0.5 * k2[k]
        s3, d3 = _increment(q, rho + 0.5 * d2, t + 0.5 * dt, ch, dt, A, G, w, bdw, False,
                            fixed, sigma_fixed, pm, k3)  # fmt: skip
        for k in range(n):
            q[k] = p[k] + k3[k]
        s4, d4 = _increment(q, rho + d3, t + dt, c1, dt, A, G, w, bdw, False, fixed,
                            sigma_fixed, pm, k4)  # fmt: skip
        for k in range(n):
            p[k] += (k1[k] + 2.0 * k2[k] + 2.0 * k3[k] + k4[k]) / 6.0
        rho = rho + (d1 + 2.0 * d2 + 2.0 * d3 + d4) / 6.0
        sdt = (s1 + 2.0 * s2 + 2.0 * s3 + s4) / 6.0
    elif scheme == ETD2:
        # ETD2RK (Cox-Matthews) on the linear part frozen at this step's tension:
        # L_m = -(A_m sigma_n + Gamma_m) (permeable: -(q_m sigma_n + gam_m + g_n));
        # remainder N(p) = f(p) - L p (docs/model.md 7, docs/permeable.md 2). rho has no
        # linear part, so its update is Heun's.
        c0 = _stage_chi(code, fp, tab, j, 0, t, 0.0, dt, sign)
        c1 = _stage_chi(code, fp, tab, j, 1, t, 1.0, dt, sign)
        if pm is None:  # (branches, not wrapper calls, on the impermeable path)
            sig_n, g_n = _tension_state(p, c0, A, G, w, fixed, sigma_fixed), 0.0
        else:
            sig_n, g_n = _tension_g(p, rho, t, c0, A, G, w, fixed, sigma_fixed, pm)
        _frozen_rates(sig_n, g_n, A, G, pm)
        for k in range(n):
            if pm is None:  # (a branch, not a call: pruned at compile time)
                rate = A[k] * sig_n + G[k]
            else:
                rate = pm[2][3, k]
            z = -rate * dt
            ex[k] = math.exp(z)
            ph1[k], ph2[k] = _phi12(z)
        s1, d1 = _increment(p, rho, t, c0, dt, A, G, w, bdw, False, fixed, sigma_fixed, pm,
                            k1)  # fmt: skip
        for k in range(n):
            # N dt = f dt - L p dt ; f dt = k1
            if pm is None:
                rate = A[k] * sig_n + G[k]
            else:
                rate = pm[2][3, k]
            k1[k] = k1[k] + rate * dt * p[k]
            q[k] = ex[k] * p[k] + ph1[k] * k1[k]
        s2, d2 = _increment(q, rho + d1, t + dt, c1, dt, A, G, w, bdw, False, fixed,
                            sigma_fixed, pm, k2)  # fmt: skip
        for k in range(n):
            if pm is None:
                rate = A[k] * sig_n + G[k]
            else:
                rate = pm[2][3, k]
            k2[k] = k2[k] + rate * dt * q[k]
            p[k] = q[k] + ph2[k] * (k2[k] - k1[k])
        rho = rho + 0.5 * (d1 + d2)
        sdt = 0.5 * (s1 + s2)
    elif scheme == EXPOU:
        # exponential Euler on the frozen-tension linear part, exact Ornstein-Uhlenbeck
        # noise increment of that part, then the tension projection (docs/model.md 7);
        # permeable: the rates, amplitudes and forcing at the step's rho, rho <- rho e^{g dt}
        c0 = _stage_chi(code, fp, tab, j, 0, t, 0.0, dt, sign)
        if pm is None:  # (branches, not wrapper calls, on the impermeable path)
            sig_n, g_n = _tension_state(p, c0, A, G, w, fixed, sigma_fixed), 0.0
        else:
            sig_n, g_n = _tension_g(p, rho, t, c0, A, G, w, fixed, sigma_fixed, pm)
        _frozen_rates(sig_n, g_n, A, G, pm)
        if pm is not None:
            c0 = c0 * _pm_coefs(pm, rho, A, G)  # the forcing chi f_chi
        for k in range(n):
            if pm is None:
                rate = A[k] * sig_n + G[k]
            else:
                rate = pm[2][3, k]
            z = -rate * dt
            e = math.exp(z)
            phi1, _ = _phi12(z)
            p[k] = e * p[k]
            if has_noise:
                x = 2.0 * rate * dt
                if abs(x) < 1e-8:
                    f = 1.0 - 0.5 * x
                else:
                    f = -math.expm1(-x) / x
                if pm is None:
                    p[k] += bdw[k] * math.sqrt(f)
                else:
                    p[k] += bdw[k] * (pm[2][2, k] * pm[0][PM_SQ] * math.sqrt(f))
            if k == 0:
                p[k] += phi1 * c0 * dt
        rho = rho * math.exp(g_n * dt)
        sdt = sig_n * dt
    _set_rho(pm, rho)
    return sdt


@njit(cache=True)
def _fixman_impulse(fx0, dt, den, sa2, num, fixed, sigma_fixed):
    """The Fixman drift of one stage, applied after the stage's pass (docs/stochastic.md 1):
    with den = sum w A |x|^2 (the tension sum's own denominator) and sa2 = sum w A^2 |x|^2 at
    the stage's base point x, the drift -(fx0 / den) A_m^2 x_m dt is the tension-like impulse
    fxe A_m^2 x_m, fxe = fx0 dt / den, which lowers the tension sum's numerator by fxe sa2.
    Returns (fxe, sigma dt = (num - fxe sa2) / den, or sigma_fixed dt). The stage's increment
    is then r_m - A_m (sigma dt + fxe A_m) x_m: algebraically the drift added to r_m first, as
    before issue 22, with the sum once instead of twice, no pass of its own and one division."""
    rd = 1.0 / den
    fxe = fx0 * dt * rd
    if fixed:
        return fxe, sigma_fixed * dt
    return fxe, (num - fxe * sa2) * rd


@njit(cache=True)
def _heun_fused(p, prev, xi, j, bsq, c0, c1, dt, A, G, w, has_noise, fixed, sigma_fixed,
                euler, r1r, r1i, r2r, r2i, qr, qi, fxon, fx0):  # fmt: skip
    """The hot path of euler/em and rk2/heun: the same operations in the same order as
    `_one_step` with `_increment` (docs/model.md 4-5), so bit-identical to it, fused into
    three passes over real and imaginary parts. The Fixman drift (fxon, fx0 = Theta/2,
    docs/stochastic.md 1) adds one sum per stage to the stage's pass (`_fixman_impulse`).
    Copies p into prev; returns (sigma*dt applied, Delta of the new state)."""
    n = p.shape[0]
    num = 0.0
    den = 0.0
    sa2 = 0.0
    if fxon:
        for k in range(n):
            pr = p[k].real
            pim = p[k].imag
            prev[k] = p[k]
            ar = -G[k] * pr * dt
            ai = -G[k] * pim * dt
            if k == 0:
                ar += c0 * dt
            if has_noise:
                ar += bsq[k] * xi[j, k, 0]
                ai += bsq[k] * xi[j, k, 1]
            r1r[k] = ar
            r1i[k] = ai
            num += w[k] * (pr * ar + pim * ai)
            t = w[k] * A[k] * (pr * pr + pim * pim)
            den += t
            sa2 += t * A[k]
        fxe1, s1 = _fixman_impulse(fx0, dt, den, sa2, num, fixed, sigma_fixed)
    else:
        fxe1 = 0.0
        for k in range(n):
            pr = p[k].real
            pim = p[k].imag
            prev[k] = p[k]
            ar = -G[k] * pr * dt
            ai = -G[k] * pim * dt
            if k == 0:
                ar += c0 * dt
            if has_noise:
                ar += bsq[k] * xi[j, k, 0]
                ai += bsq[k] * xi[j, k, 1]
            r1r[k] = ar
            r1i[k] = ai
            num += w[k] * (pr * ar + pim * ai)
            den += w[k] * A[k] * (pr * pr + pim * pim)
        s1 = sigma_fixed * dt if fixed else num / den
    dnow = 0.0
    if euler:
        for k in range(n):
            pr = prev[k].real
            pim = prev[k].imag
            nr = pr + (r1r[k] - A[k] * pr * s1)
            ni = pim + (r1i[k] - A[k] * pim * s1)
            if abs(nr) < _TINY:
                nr = 0.0
            if abs(ni) < _TINY:
                ni = 0.0
            p[k] = complex(nr, ni)
            dnow += w[k] * (nr * nr + ni * ni)
        return s1, dnow
    num = 0.0
    den = 0.0
    sa2 = 0.0
    if fxon:  # k1 = r1 - A (s1 + fxe1 A) p, the base point q = p + k1, the stage at q
        for k in range(n):
            pr = prev[k].real
            pim = prev[k].imag
            cf = A[k] * (s1 + fxe1 * A[k])
            k1r = r1r[k] - cf * pr
            k1i = r1i[k] - cf * pim
            r1r[k] = k1r
            r1i[k] = k1i
            xr = pr + k1r
            xq = pim + k1i
            qr[k] = xr
            qi[k] = xq
            br = -G[k] * xr * dt
            bi = -G[k] * xq * dt
            if k == 0:
                br += c1 * dt
            if has_noise:
                br += bsq[k] * xi[j, k, 0]
                bi += bsq[k] * xi[j, k, 1]
            r2r[k] = br
            r2i[k] = bi
            num += w[k] * (xr * br + xq * bi)
            t = w[k] * A[k] * (xr * xr + xq * xq)
            den += t
            sa2 += t * A[k]
        fxe2, s2 = _fixman_impulse(fx0, dt, den, sa2, num, fixed, sigma_fixed)
    else:
        fxe2 = 0.0
        for k in range(n):
            pr = prev[k].real
            pim = prev[k].imag
            k1r = r1r[k] - A[k] * pr * s1
            k1i = r1i[k] - A[k] * pim * s1
            r1r[k] = k1r
            r1i[k] = k1i
            xr = pr + k1r
            xq = pim + k1i
            qr[k] = xr
            qi[k] = xq
            br = -G[k] * xr * dt
            bi = -G[k] * xq * dt
            if k == 0:
                br += c1 * dt
            if has_noise:
                br += bsq[k] * xi[j, k, 0]
                bi += bsq[k] * xi[j, k, 1]
            r2r[k] = br
            r2i[k] = bi
            num += w[k] * (xr * br + xq * bi)
            den += w[k] * A[k] * (xr * xr + xq * xq)
        s2 = sigma_fixed * dt if fixed else num / den
    if fxon:
        for k in range(n):
            cf = A[k] * (s2 + fxe2 * A[k])
            k2r = r2r[k] - cf * qr[k]
            k2i = r2i[k] - cf * qi[k]
            nr = prev[k].real + 0.5 * (r1r[k] + k2r)
            ni = prev[k].imag + 0.5 * (r1i[k] + k2i)
            if abs(nr) < _TINY:
                nr = 0.0
            if abs(ni) < _TINY:
                ni = 0.0
            p[k] = complex(nr, ni)
            dnow += w[k] * (nr * nr + ni * ni)
        return 0.5 * (s1 + s2), dnow
    for k in range(n):
        k2r = r2r[k] - A[k] * qr[k] * s2
        k2i = r2i[k] - A[k] * qi[k] * s2
        nr = prev[k].real + 0.5 * (r1r[k] + k2r)
        ni = prev[k].imag + 0.5 * (r1i[k] + k2i)
        if abs(nr) < _TINY:
            nr = 0.0
        if abs(ni) < _TINY:
            ni = 0.0
        p[k] = complex(nr, ni)
        dnow += w[k] * (nr * nr + ni * ni)
    return 0.5 * (s1 + s2), dnow


@njit(cache=True)
def integrate_chunk(
    scheme,
    p,
    n0,
    nsteps,
    dt,
    A,
    G,
    w,
    b,
    xi,
    has_noise,
    fixed,
    sigma_fixed,
    project,
    delta0,
    code,
    fp,
    tab,
    st,
    save_every,
    n_total,
    save_p,
    save_t,
    save_sigma,
    save_savg,
    save_chi,
    save_delta,
    isave,
    rev,
    nrev,
    blowup,
    pm,
    fx,
):
    """Advance p (in place; and rho = pm[3][0] on a permeable scene) by nsteps steps, global
    step index n0..n0+nsteps-1.

    xi: (nsteps, n, 2) standard normals (ignored without noise). Saves at global steps that are
    multiples of save_every and at n_total. Returns (status, isave, nrev): status 0 ok,
    1 blow-up (non-finite, or Delta > blowup * delta0 with the constraint, or Delta > 100 at
    fixed tension; permeable: Delta > pmf[PM_DMAX] or rho outside (0, 10)); on blow-up p (and
    rho) hold the last finite state and st[4] the time of failure.

    pm: None (impermeable; numba prunes every permeable branch of this specialization) or
    the permeable data of modes.permeable.kernel_data (module doc).
    fx: None, or [Theta/2] for the Fixman drift of stochastic Heun (docs/stochastic.md 1;
    impermeable, constrained, noisy runs only; on the fused path too; ignored by euler/em).
    project: after each step, restore Delta = delta0 by a tension impulse (expou always):
    from the moments of the state (every scheme but expou, impermeable; module doc) or by
    the Newton solve `_project` (expou, and where the series does not hold).

    Threshold reversals (docs/model.md 8): when |p_2| crosses C_h upward during a step, a
    deterministic run locates the crossing by linear interpolation of |p_2| in the step and
    redoes the step in two parts, old flow up to the crossing and reversed flow after it, so
    the reversal time is not quantized to the grid. A stochastic run reverses at the end of
    the step (splitting dW would need a Brownian bridge draw).
    """
    n = p.shape[0]
    k1 = np.empty(n, np.complex128)
    k2 = np.empty(n, np.complex128)
    k3 = np.empty(n, np.complex128)
    k4 = np.empty(n, np.complex128)
    q = np.empty(n, np.complex128)
    prev = np.empty(n, np.complex128)
    bdw = np.zeros(n, np.complex128)
    ex = np.empty(n)
    ph1 = np.empty(n)
    ph2 = np.empty(n)
    sq = math.sqrt(0.5 * dt)
    bsq = b * sq
    r1r = np.empty(n)
    r1i = np.empty(n)
    r2r = np.empty(n)
    r2i = np.empty(n)
    qr = np.empty(n)
    qi = np.empty(n)
    fused = (scheme == EULER or scheme == EM or scheme == HEUN or scheme == SHEUN) and (
        code != TABLE
    )
    if pm is not None:
        fused = False
        pm[0][PM_SQ] = sq
    euler = scheme == EULER or scheme == EM
    # the Fixman drift (heun only, as `_one_step`; fused as well, `_heun_fused`)
    fxon = fx is not None and not euler
    fx0 = 0.0
    if fx is not None:
        fx0 = fx[0]
    # the projection from moments (`_solve_projection`; every scheme but expou, which keeps
    # the Newton solve `_project`)
    mproj = project and not fixed and scheme != EXPOU and pm is None
    mom = np.zeros(_NMOM)
    amax = 0.0
    for k in range(n):
        amax = max(amax, A[k])
    status = 0
    for j in range(nsteps):
        gstep = n0 + j
        t = gstep * dt
        # ---- threshold protocol: the first reversal at t_first (fp[1])
        if code == THRESHOLD and st[2] == 0.0 and t >= fp[1] - 1e-9 * dt:
            st[0] = -st[0]
            st[2] = 1.0
            rev[min(nrev, rev.shape[0] - 1)] = t  # the last slot always holds the latest
            nrev += 1
        sign = st[0]
        dnow = -1.0
        if fused:
            c0 = _stage_chi(code, fp, tab, j, 0, t, 0.0, dt, sign)
            c1 = _stage_chi(code, fp, tab, j, 1, t, 1.0, dt, sign)
            sdt, dnow = _heun_fused(p, prev, xi, j, bsq, c0, c1, dt, A, G, w, has_noise, fixed,
                                    sigma_fixed, euler, r1r, r1i, r2r, r2i, qr, qi, fxon,
                                    fx0)  # fmt: skip
        else:
            if has_noise:
                if pm is None:
                    for k in range(n):
                        bs = b[k] * sq
                        bdw[k] = complex(bs * xi[j, k, 0], bs * xi[j, k, 1])
                else:  # the amplitude depends on the stage's rho (`_increment`)
                    for k in range(n):
                        bdw[k] = complex(xi[j, k, 0], xi[j, k, 1])
            for k in range(n):
                prev[k] = p[k]
            _mark_rho(pm)
            sdt = _one_step(scheme, p, t, dt, j, sign, code, fp, tab, A, G, w, bdw, has_noise,
                            fixed, sigma_fixed, k1, k2, k3, k4, q, ex, ph1, ph2, pm,
                            fx)  # fmt: skip
            _flush_tiny(p)
        tn = (gstep + 1) * dt
        # ---- threshold protocol: reverse by the rule fp[3] (modes/_threshold.py: rearm,
        # rising or re; dwell fp[4]); st[1] = armed, rev[last slot] = last reversal time
        if code == THRESHOLD and st[2] == 1.0:
            a_old = _th_amplitude(int(fp[3]), prev[0].real, prev[0].imag)
            a_new = _th_amplitude(int(fp[3]), p[0].real, p[0].imag)
            theta = -1.0
            t_c = tn
            if not has_noise and a_new > a_old and a_old < fp[2] and a_new >= fp[2]:
                theta = (fp[2] - a_old) / (a_new - a_old)
                if theta > 1e-12 and theta < 1.0 - 1e-12:
                    t_c = t + theta * dt
                else:
                    theta = -1.0
            nr = min(nrev, rev.shape[0])
            t_last = rev[nr - 1] if nr > 0 else -1e300
            do_rev, st[1] = _th_decide(int(fp[3]), fp[2], fp[4], st[1], t_last, t_c, a_new,
                                       a_old)  # fmt: skip
            if do_rev:
                t_rev = tn
                if theta > 0.0:
                    for k in range(n):
                        p[k] = prev[k]
                    _restore_rho(pm)
                    sdt = _one_step(scheme, p, t, theta * dt, j, sign, code, fp, tab, A,
                                    G, w, bdw, has_noise, fixed, sigma_fixed, k1, k2, k3,
                                    k4, q, ex, ph1, ph2, pm, fx)  # fmt: skip
                    sdt += _one_step(scheme, p, t + theta * dt, (1.0 - theta) * dt, j,
                                     -sign, code, fp, tab, A, G, w, bdw, has_noise, fixed,
                                     sigma_fixed, k1, k2, k3, k4, q, ex, ph1, ph2,
                                     pm, fx)  # fmt: skip
                    t_rev = t_c
                    dnow = -1.0
                st[0] = -st[0]
                rev[min(nrev, rev.shape[0] - 1)] = t_rev
                nrev += 1
        # optional projection back onto the constraint (always for expou; docs/model.md 7;
        # permeable: onto the length L0, docs/permeable.md 2). From the moments of the new
        # state (`_moments`, `_solve_projection`) where the series holds, by the Newton solve
        # `_project` otherwise.
        resum = False
        if mproj:
            _moments(p, A, w, mom)
            s_p, d_p, ok = _solve_projection(mom, delta0, amax)
            if ok:
                _scale_modes(p, A, s_p)
                sdt += s_p
                dnow = d_p  # Delta of the projected state from the series: for the checks
                resum = True  # a save sums it from the state (`_delta`), as before
            elif math.isfinite(mom[0]):
                sdt += _project(p, A, w, delta0)
                dnow = -1.0
            else:
                dnow = mom[0]  # not finite: the health check below rolls the step back
        elif (project or scheme == EXPOU) and not fixed:
            if pm is None:
                sdt += _project(p, A, w, delta0)
            else:
                sdt += _project_length(p, tn, A, G, w, pm)
            dnow = -1.0
        # ---- health check (numerical failure is a result, docs/model.md 7): a NaN or inf in
        # any mode makes Delta non-finite
        if dnow < 0.0:
            dnow = _delta(p, w)
        bad = not math.isfinite(dnow)
        if pm is None:
            if not bad:
                if not fixed and dnow > blowup * delta0:
                    bad = True
                elif fixed and dnow > 100.0:
                    bad = True
        else:
            rho_n = _rho(pm)
            if not (math.isfinite(rho_n) and 0.0 < rho_n < 10.0) or dnow > pm[0][PM_DMAX]:
                bad = True
        if bad:
            for k in range(n):
                p[k] = prev[k]
            _restore_rho(pm)
            status = 1
            st[4] = gstep * dt
            break
        st[3] += sdt
        # largest tension applied so far (for the predicted stable step of explicit schemes)
        if has_noise:
            if gstep % 8 == 0:
                if pm is None:
                    sg = _tension_state(p, _chi(code, fp, t, st[0]), A, G, w, fixed,
                                        sigma_fixed)  # fmt: skip
                else:
                    sg, _g = _tension_g(p, _rho(pm), tn, _chi(code, fp, t, st[0]), A, G, w,
                                        fixed, sigma_fixed, pm)  # fmt: skip
                if sg > st[6]:
                    st[6] = sg
        elif sdt / dt > st[6]:
            st[6] = sdt / dt
        if (gstep + 1) % save_every == 0 or gstep + 1 == n_total:
            if resum:
                dnow = _delta(p, w)
            chi_now = _chi(code, fp, tn - _NUDGE * dt, st[0])
            if code == TABLE:
                chi_now = tab[j, tab.shape[1] - 1]
            for k in range(n):
                save_p[isave, k] = p[k]
            save_t[isave] = tn
            save_chi[isave] = chi_now
            if pm is None:
                save_sigma[isave] = _tension_state(p, chi_now, A, G, w, fixed, sigma_fixed)
            else:
                rho_n = _rho(pm)
                save_sigma[isave], _g = _tension_g(p, rho_n, tn, chi_now, A, G, w, fixed,
                                                   sigma_fixed, pm)  # fmt: skip
                pm[4][isave] = rho_n
                pm[5][isave] = _pm_pi(pm, tn, rho_n)
            nstep_int = (gstep + 1) - st[5]
            save_savg[isave] = st[3] / (nstep_int * dt)
            save_delta[isave] = dnow
            st[3] = 0.0
            st[5] = gstep + 1
            isave += 1
    return status, isave, nrev

"""Private numba kernels of the mode model. They take arrays and write into `out` arrays.

State: complex p (length M - 1, m = 2..M). Coefficients A, G (= Gamma), w (= m^2 - 1) and the
noise amplitudes b (docs/model.md sections 3-5). The flow protocol is (code, fp) as in
modes/flows.py; `st` holds the mutable protocol state [sign, armed, first_done].

One increment function serves every scheme (docs/model.md 4 and 5): the raw increment
r = (chi delta_{m,2} - Gamma_m p_m) dt + b_m dW_m and the tension impulse
sigma dt = sum w Re(conj(p) r) / sum w A |p|^2 (so that d Delta = 0 to first order),
increment = r - A p (sigma dt). With dW = 0 this is dt times the deterministic drift.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from modes._threshold import amplitude as _th_amplitude
from modes._threshold import decide as _th_decide

# flow codes (modes/flows.py)
STEADY, REVERSAL, THRESHOLD, SQUARE, SINE, TABLE = 0, 1, 2, 3, 4, 5
# scheme codes (modes/integrators)
EULER, HEUN, RK4, ETD2, EM, SHEUN, EXPOU = 0, 1, 2, 3, 4, 5, 6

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


@njit(cache=True)
def _increment(p, chi, dt, A, G, w, bdw, has_noise, fixed, sigma_fixed, out):
    """out = increment of p over dt (see module doc); returns the tension impulse sigma*dt.
    Real arithmetic, the first passes fused: the same operations per element in the same order
    as the complex form (a real times a complex compiles to a full complex multiplication),
    so the results are bit-identical and the step is ~1.2-1.5x faster (docs/performance.md)."""
    n = p.shape[0]
    num = 0.0
    den = 0.0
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
        if not fixed:
            num += w[k] * (pr * orr + pi * oi)
            den += w[k] * A[k] * (pr * pr + pi * pi)
    if fixed:
        sdt = sigma_fixed * dt
    else:
        sdt = num / den
    for k in range(n):
        a = A[k]
        out[k] = complex(out[k].real - a * p[k].real * sdt, out[k].imag - a * p[k].imag * sdt)
    return sdt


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
              sigma_fixed, k1, k2, k3, k4, q, ex, ph1, ph2):  # fmt: skip
    """Advance p (in place) by one step of `scheme` from t to t + dt; returns sigma*dt, the
    tension impulse the step applied. bdw: this step's noise increments b dW."""
    n = p.shape[0]
    sdt = 0.0
    if scheme == EULER or scheme == EM:
        c0 = _stage_chi(code, fp, tab, j, 0, t, 0.0, dt, sign)
        sdt = _increment(p, c0, dt, A, G, w, bdw, has_noise, fixed, sigma_fixed, k1)
        for k in range(n):
            p[k] += k1[k]
    elif scheme == HEUN or scheme == SHEUN:
        c0 = _stage_chi(code, fp, tab, j, 0, t, 0.0, dt, sign)
        c1 = _stage_chi(code, fp, tab, j, 1, t, 1.0, dt, sign)
        s1 = _increment(p, c0, dt, A, G, w, bdw, has_noise, fixed, sigma_fixed, k1)
        for k in range(n):
            q[k] = p[k] + k1[k]
        s2 = _increment(q, c1, dt, A, G, w, bdw, has_noise, fixed, sigma_fixed, k2)
        for k in range(n):
            p[k] += 0.5 * (k1[k] + k2[k])
        sdt = 0.5 * (s1 + s2)
    elif scheme == RK4:
        c0 = _stage_chi(code, fp, tab, j, 0, t, 0.0, dt, sign)
        ch = _stage_chi(code, fp, tab, j, 1, t, 0.5, dt, sign)
        c1 = _stage_chi(code, fp, tab, j, 2, t, 1.0, dt, sign)
        s1 = _increment(p, c0, dt, A, G, w, bdw, False, fixed, sigma_fixed, k1)
        for k in range(n):
            q[k] = p[k] + 0.5 * k1[k]
        s2 = _increment(q, ch, dt, A, G, w, bdw, False, fixed, sigma_fixed, k2)
        for k in range(n):
            q[k] = p[k] + 0.5 * k2[k]
        s3 = _increment(q, ch, dt, A, G, w, bdw, False, fixed, sigma_fixed, k3)
        for k in range(n):
            q[k] = p[k] + k3[k]
        s4 = _increment(q, c1, dt, A, G, w, bdw, False, fixed, sigma_fixed, k4)
        for k in range(n):
            p[k] += (k1[k] + 2.0 * k2[k] + 2.0 * k3[k] + k4[k]) / 6.0
        sdt = (s1 + 2.0 * s2 + 2.0 * s3 + s4) / 6.0
    elif scheme == ETD2:
        # ETD2RK (Cox-Matthews) on the linear part frozen at this step's tension:
        # L_m = -(A_m sigma_n + Gamma_m); remainder N(p) = f(p) - L p (docs/model.md 7).
        c0 = _stage_chi(code, fp, tab, j, 0, t, 0.0, dt, sign)
        c1 = _stage_chi(code, fp, tab, j, 1, t, 1.0, dt, sign)
        sig_n = _tension_state(p, c0, A, G, w, fixed, sigma_fixed)
        for k in range(n):
            z = -(A[k] * sig_n + G[k]) * dt
            ex[k] = math.exp(z)
            ph1[k], ph2[k] = _phi12(z)
        s1 = _increment(p, c0, dt, A, G, w, bdw, False, fixed, sigma_fixed, k1)
        for k in range(n):
            # N dt = f dt - L p dt ; f dt = k1
            k1[k] = k1[k] + (A[k] * sig_n + G[k]) * dt * p[k]
            q[k] = ex[k] * p[k] + ph1[k] * k1[k]
        s2 = _increment(q, c1, dt, A, G, w, bdw, False, fixed, sigma_fixed, k2)
        for k in range(n):
            k2[k] = k2[k] + (A[k] * sig_n + G[k]) * dt * q[k]
            p[k] = q[k] + ph2[k] * (k2[k] - k1[k])
        sdt = 0.5 * (s1 + s2)
    elif scheme == EXPOU:
        # exponential Euler on the frozen-tension linear part, exact Ornstein-Uhlenbeck
        # noise increment of that part, then the tension projection (docs/model.md 7)
        c0 = _stage_chi(code, fp, tab, j, 0, t, 0.0, dt, sign)
        sig_n = _tension_state(p, c0, A, G, w, fixed, sigma_fixed)
        for k in range(n):
            rate = A[k] * sig_n + G[k]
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
                p[k] += bdw[k] * math.sqrt(f)
            if k == 0:
                p[k] += phi1 * c0 * dt
        sdt = sig_n * dt
    return sdt


@njit(cache=True)
def _heun_fused(p, prev, xi, j, bsq, c0, c1, dt, A, G, w, has_noise, fixed, sigma_fixed,
                euler, r1r, r1i, r2r, r2i, qr, qi):  # fmt: skip
    """The hot path of euler/em and rk2/heun: the same operations in the same order as
    `_one_step` with `_increment` (docs/model.md 4-5), so bit-identical to it, fused into
    three passes over real and imaginary parts.
    Copies p into prev; returns (sigma*dt applied, Delta of the new state)."""
    n = p.shape[0]
    num = 0.0
    den = 0.0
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
):
    """Advance p (in place) by nsteps steps, global step index n0..n0+nsteps-1.

    xi: (nsteps, n, 2) standard normals (ignored without noise). Saves at global steps that are
    multiples of save_every and at n_total. Returns (status, isave, nrev): status 0 ok,
    1 blow-up (non-finite, or Delta > blowup * delta0 with the constraint, or Delta > 100 at
    fixed tension); on blow-up p holds the last finite state.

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
    euler = scheme == EULER or scheme == EM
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
                                    sigma_fixed, euler, r1r, r1i, r2r, r2i, qr, qi)  # fmt: skip
        else:
            if has_noise:
                for k in range(n):
                    bs = b[k] * sq
                    bdw[k] = complex(bs * xi[j, k, 0], bs * xi[j, k, 1])
            for k in range(n):
                prev[k] = p[k]
            sdt = _one_step(scheme, p, t, dt, j, sign, code, fp, tab, A, G, w, bdw, has_noise,
                            fixed, sigma_fixed, k1, k2, k3, k4, q, ex, ph1, ph2)  # fmt: skip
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
                    sdt = _one_step(scheme, p, t, theta * dt, j, sign, code, fp, tab, A,
                                    G, w, bdw, has_noise, fixed, sigma_fixed, k1, k2, k3,
                                    k4, q, ex, ph1, ph2)  # fmt: skip
                    sdt += _one_step(scheme, p, t + theta * dt, (1.0 - theta) * dt, j,
                                     -sign, code, fp, tab, A, G, w, bdw, has_noise, fixed,
                                     sigma_fixed, k1, k2, k3, k4, q, ex, ph1, ph2)  # fmt: skip
                    t_rev = t_c
                    dnow = -1.0
                st[0] = -st[0]
                rev[min(nrev, rev.shape[0] - 1)] = t_rev
                nrev += 1
        # optional projection back onto the constraint (always for expou; docs/model.md 7)
        if (project or scheme == EXPOU) and not fixed:
            sdt += _project(p, A, w, delta0)
            dnow = -1.0
        # ---- health check (numerical failure is a result, docs/model.md 7): a NaN or inf in
        # any mode makes Delta non-finite
        if dnow < 0.0:
            dnow = _delta(p, w)
        bad = not math.isfinite(dnow)
        if not bad:
            if not fixed and dnow > blowup * delta0:
                bad = True
            elif fixed and dnow > 100.0:
                bad = True
        if bad:
            for k in range(n):
                p[k] = prev[k]
            status = 1
            st[4] = gstep * dt
            break
        st[3] += sdt
        # largest tension applied so far (for the predicted stable step of explicit schemes)
        if has_noise:
            if gstep % 8 == 0:
                sg = _tension_state(p, _chi(code, fp, t, st[0]), A, G, w, fixed, sigma_fixed)
                if sg > st[6]:
                    st[6] = sg
        elif sdt / dt > st[6]:
            st[6] = sdt / dt
        if (gstep + 1) % save_every == 0 or gstep + 1 == n_total:
            chi_now = _chi(code, fp, tn - _NUDGE * dt, st[0])
            if code == TABLE:
                chi_now = tab[j, tab.shape[1] - 1]
            for k in range(n):
                save_p[isave, k] = p[k]
            save_t[isave] = tn
            save_chi[isave] = chi_now
            save_sigma[isave] = _tension_state(p, chi_now, A, G, w, fixed, sigma_fixed)
            nstep_int = (gstep + 1) - st[5]
            save_savg[isave] = st[3] / (nstep_int * dt)
            save_delta[isave] = dnow
            st[3] = 0.0
            st[5] = gstep + 1
            isave += 1
    return status, isave, nrev

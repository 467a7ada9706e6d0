"""Every registered scheme's order, measured on problems with a known solution.

Deterministic: fixed tension (no length constraint) and a sinusoidal forcing of p_2, so each
mode is a forced linear ODE with a closed-form solution. Stochastic schemes are run there with
the noise off (their deterministic order), and with additive noise against the exact
Ornstein-Uhlenbeck solution on the same Brownian path (their strong order).
"""

import math

import numpy as np
import pytest

import modes
from modes.integrators import SCHEMES
from modes.studies import fitted_order

LAM, S0, M, T, PERIOD, CHI = 1.0, 2.0, 4, 1.0, 0.7, 3.0
P0 = np.array([0.02, 0.01j, 0.005 - 0.003j])


def _k(m):
    return m * (m * m - 1.5 + S0) / (2 * (1 + LAM))


def _exact(t):
    out = np.empty(M - 1, complex)
    w = 2 * math.pi / PERIOD
    for i, m in enumerate(range(2, M + 1)):
        k = _k(m)
        out[i] = P0[i] * math.exp(-k * t)
        if m == 2:
            out[i] += (
                CHI
                * (k * math.sin(w * t) - w * math.cos(w * t) + w * math.exp(-k * t))
                / (k * k + w * w)
            )
    return out


def _scene(noise=False, theta=0.0):
    flow = modes.Periodic(chi=CHI, period=PERIOD, waveform="sine") if not noise else modes.Steady()
    return modes.Scene(
        params=modes.ModelParams(lam=LAM, theta=theta, tension=S0),
        shape=modes.FromArray(values=tuple(P0)),
        flow=flow,
        M=M,
        t_end=T,
        noise=noise,
    )


def test_the_equation_object_is_the_forced_linear_problem():
    """The drift every scheme integrates here (modes.equation.Equation, which the scipy and
    sdeint peers run and the kernels are tested against, tests/test_equation.py) is the forced
    linear equation of `_exact`: dp_m/dt = chi(t) delta_{m,2} - k_m p_m, at random states."""
    from modes.equation import Equation

    eq = Equation.of(_scene())
    k = np.array([_k(m) for m in range(2, M + 1)])
    rng = np.random.default_rng(3)
    for t in (0.0, 0.13, 0.51):
        p = rng.standard_normal(M - 1) + 1j * rng.standard_normal(M - 1)
        chi = CHI * math.sin(2 * math.pi * t / PERIOD)
        want = -k * p
        want[0] += chi
        np.testing.assert_allclose(eq.drift(p, _scene().flow.chi_at(t), 1.0, t)[0], want,
                                   rtol=1e-13, atol=1e-14)  # fmt: skip


FIXED = [s for s in SCHEMES.values() if s.order is not None]
ADAPTIVE = [s for s in SCHEMES.values() if s.order is None]
STOCH = [s for s in SCHEMES.values() if s.strong_order is not None]


@pytest.mark.parametrize("scheme", FIXED, ids=lambda s: s.name)
def test_deterministic_order(scheme):
    n = [40, 80, 160, 320] if scheme.code is not None else [40, 80, 160]
    dts, errs = [], []
    for k in n:
        r = modes.simulate(_scene(), scheme.name, T / k, save_every=k // 20)
        assert r.success, r.message
        ref = np.array([_exact(t) for t in r.t])
        errs.append(np.max(np.abs(r.p - ref)))  # max over the run and the modes
        dts.append(T / k)
    order = fitted_order(np.array(dts), np.array(errs))
    assert abs(order - scheme.order) < 0.25, (scheme.name, order, errs)


@pytest.mark.parametrize("scheme", ADAPTIVE, ids=lambda s: s.name)
def test_adaptive_reference_error_follows_tolerance(scheme):
    ref = _exact(T)
    errs = []
    for rtol in [1e-4, 1e-6, 1e-8]:
        r = modes.simulate(_scene(), scheme.name, rtol=rtol, atol=rtol * 1e-3)
        assert r.success, r.message
        errs.append(np.max(np.abs(r.p[-1] - ref)))
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 1e-7


@pytest.mark.parametrize("scheme", STOCH, ids=lambda s: s.name)
def test_strong_order_additive_noise(scheme):
    """Strong error E|p_dt(T) - p(T)| over 24 Brownian paths (no forcing, so the noise part
    dominates the error), p(T) the exact OU solution
    (variation of constants, the stochastic integral by the midpoint rule on a path of
    2^13 steps), at dt = T/16 .. T/128. Tolerance on the fitted order: 0.3."""
    theta = 1e-2
    sc = _scene(noise=True, theta=theta)
    nf = 2**13
    dtf = T / nf
    b = np.sqrt(2 * theta * np.arange(2, M + 1) / (2 * (1 + LAM) * (np.arange(2, M + 1) ** 2 - 1)))
    ks = np.array([_k(m) for m in range(2, M + 1)])
    rng = np.random.default_rng(7)
    levels = [16, 32, 64, 128] if scheme.code is not None else [16, 32, 64]
    errs = np.zeros(len(levels))
    n_paths = 24 if scheme.code is not None else 8
    for _ in range(n_paths):
        xi = rng.standard_normal((nf, M - 1, 2))
        dW = math.sqrt(dtf / 2) * (xi[..., 0] + 1j * xi[..., 1])  # (nf, M-1)
        tmid = (np.arange(nf) + 0.5) * dtf
        ref = P0 * np.exp(-ks * T) + np.sum(
            np.exp(-ks[None, :] * (T - tmid[:, None])) * b * dW, axis=0
        )
        for i, nc in enumerate(levels):
            r = nf // nc
            xc = xi.reshape(nc, r, M - 1, 2).sum(axis=1) / math.sqrt(r)
            res = modes.simulate(sc, scheme.name, T / nc, save_every=nc, xi=xc)
            errs[i] += np.mean(np.abs(res.p[-1] - ref)) / n_paths
    order = fitted_order(T / np.array(levels), errs)
    assert abs(order - scheme.strong_order) < 0.3, (scheme.name, order, errs)


# ---- permeable scenes: a shrinking vesicle --------------------------------------------------
# Every scheme of the registry on the permeable model (docs/permeable.md 2): lambda = 0.5,
# psi_hat0 = 0.05 (exact mobility), van 't Hoff c_out = 200, c_in0 = 190 (R falls from R0 to
# 0.993 R0 over the run, the oscillating flow tension modulating it), p_2 forced by
# chi(t) = 5 sin(2 pi t / 0.03), M = 6, t in [0, 0.05].
# No closed form: the reference is scipy DOP853 (rtol 1e-13) on the equations of docs/model.md
# 6 written out below, independently of the package, with the tension found numerically from
# d/dt [rho (2 pi + Delta)] = 0 (affine in sigma: two evaluations).
P_LAM, P_PSI, P_CHI, P_PERIOD, P_M, P_T = 0.5, 0.05, 5.0, 0.03, 6, 0.05
P_COUT, P_CIN = 200.0, 190.0


def _perm_scene():
    return modes.Scene(
        params=modes.ModelParams(lam=P_LAM, psi=P_PSI, mobility="exact"),
        shape=modes.Ellipse(axis_ratio=0.85, seed_amplitude=1e-3, seed_rng=1),
        flow=modes.Periodic(chi=P_CHI, period=P_PERIOD, waveform="sine"),
        M=P_M,
        t_end=P_T,
        osmosis=modes.VantHoff(c_out=P_COUT, c_in0=P_CIN),
    )


def _perm_rhs(t, y):
    """tau0 rho' = psi0 [rho^-3 (1/2 - sigma) - Pi], Pi = c_out - c_in0 / rho^2;
    tau0 p_m' = chi psi_factor delta_m2 - (rho'/rho) p_m - rho^-3 rate_m(psi0/rho, sigma) p_m,
    rate_m = m^2 (1 + 2(1+lam) m psi)(m^2 - 3/2 + sigma) / (2(1+lam)(m + 2(1+lam) psi)),
    chi factor (1 + 2(1+lam) psi)/(1 + (1+lam) psi) (docs/model.md 6)."""
    m = np.arange(2, P_M + 1, dtype=float)
    nm = m.size
    p = y[:nm] + 1j * y[nm : 2 * nm]
    rho = y[2 * nm]
    chi = P_CHI * math.sin(2 * math.pi * t / P_PERIOD)
    ps = P_PSI / rho
    c = 1 + P_LAM

    def parts(sig):
        rate = m**2 * (1 + 2 * c * m * ps) * (m**2 - 1.5 + sig) / (2 * c * (m + 2 * c * ps))
        drho = P_PSI * (rho**-3 * (0.5 - sig) - (P_COUT - P_CIN / rho**2))
        dp = -(drho / rho) * p - rho**-3 * rate * p
        dp[0] += chi * (1 + 2 * c * ps) / (1 + c * ps)
        dL = drho * (2 * np.pi + np.sum((m**2 - 1) * abs(p) ** 2)) + rho * 2 * np.sum(
            (m**2 - 1) * (np.conj(p) * dp).real
        )
        return drho, dp, dL

    l0, l1 = parts(0.0)[2], parts(1.0)[2]
    drho, dp, _ = parts(-l0 / (l1 - l0))
    return np.concatenate([dp.real, dp.imag, [drho]])


def _perm_reference(t_eval):
    from scipy.integrate import solve_ivp

    p0 = _perm_scene().initial_modes()
    y0 = np.concatenate([p0.real, p0.imag, [1.0]])
    sol = solve_ivp(_perm_rhs, (0, P_T), y0, method="DOP853", t_eval=t_eval, rtol=1e-13,
                    atol=1e-15)  # fmt: skip
    assert sol.success
    nm = P_M - 1
    return sol.y[:nm].T + 1j * sol.y[nm : 2 * nm].T, sol.y[2 * nm]


def test_the_equation_object_is_the_permeable_reference():
    """The permeable drift of modes.equation.Equation (what the peers integrate, and what the
    kernel's step equals, tests/test_equation.py) is `_perm_rhs`, the equations of
    docs/model.md 6 written out above with the tension found numerically, at random states
    (p, rho) and times: to 1e-11 relative."""
    from modes.equation import Equation

    sc = _perm_scene()
    eq = Equation.of(sc)
    rng = np.random.default_rng(5)
    nm = P_M - 1
    for t in (0.0, 0.011, 0.037):
        p = 0.05 * (rng.standard_normal(nm) + 1j * rng.standard_normal(nm))
        y = np.concatenate([p.real, p.imag, [0.97]])
        got = eq.drift_real(y, sc.flow.chi_at(t), t)[0]
        want = _perm_rhs(t, y)
        np.testing.assert_allclose(got, want, rtol=1e-11, atol=1e-11 * np.max(np.abs(want)))


PERM_FIXED = [(s, False) for s in FIXED] + [(SCHEMES["rk2"], True), (SCHEMES["euler"], True)]


@pytest.mark.parametrize(
    ("scheme", "project"), PERM_FIXED,
    ids=lambda v: v.name if hasattr(v, "name") else ("project" if v else "plain"),
)  # fmt: skip
def test_deterministic_order_permeable_shrinking_vesicle(scheme, project):
    """Declared order of every fixed-step scheme (stochastic ones with the noise off; with
    `project=True` the length projection onto L0) on the shrinking vesicle: error = max over
    20 saved times of |p - p_ref| + |R - R_ref|, dt = T/40 .. T/320 (T/40 .. T/160 for the
    python peers), fitted order within 0.25 of the declared one."""
    n = [40, 80, 160, 320] if scheme.code is not None else [40, 80, 160]
    sc = _perm_scene()
    dts, errs = [], []
    for k in n:
        r = modes.simulate(sc, scheme.name, P_T / k, save_every=k // 20, project=project)
        assert r.success, r.message
        assert r.R is not None and r.R[-1] < 0.995  # it shrinks (to 0.993 R0)
        pref, rref = _perm_reference(r.t)
        errs.append(np.max(np.abs(r.p - pref)) + np.max(np.abs(r.R - rref)))
        dts.append(P_T / k)
    order = fitted_order(np.array(dts), np.array(errs))
    assert abs(order - scheme.order) < 0.25, (scheme.name, order, errs)


@pytest.mark.parametrize("scheme", ADAPTIVE, ids=lambda s: s.name)
def test_adaptive_reference_permeable_follows_tolerance(scheme):
    """scipy BDF / Radau on the permeable model: the error at T against the independent
    reference falls with rtol and is below 1e-8 at rtol = 1e-9."""
    sc = _perm_scene()
    pref, rref = _perm_reference([P_T])
    errs = []
    for rtol in [1e-5, 1e-7, 1e-9]:
        r = modes.simulate(sc, scheme.name, rtol=rtol, atol=rtol * 1e-3)
        assert r.success, r.message
        errs.append(np.max(np.abs(r.p[-1] - pref[-1])) + abs(r.R[-1] - rref[-1]))
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 1e-8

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

"""The equation object (modes/equation.py, issue 17 item 5): the drift of the p_m equations
written once for the Python peers, held against the numba kernels' fused loops, which keep
their own copy of it (modes/_kernels.py `_increment`, `_heun_fused`), and against what the
length constraint demands of it (docs/model.md 4-6).

Kernel against equation: one step of the kernel through `modes.simulate` (t_end = dt, so
n_steps = 1; noise off, or its normals xi given as zeros, which adds b * 0 = 0 exactly), against
the same step written with the equation's drift f: Euler p0 + dt f(p0); Heun
p0 + dt/2 (f(p0) + f(p0 + dt f(p0))) (rk2, and heun with the Fixman drift, which the kernel
applies in heun only). Both sides sum in different orders (the kernel's sequential loops,
numpy's pairwise sums), so they agree to round-off, not bit for bit: tolerance 1e-14 of
max |p0| on the stepped state (measured: at most 1.2e-16 of it, the step itself moving p by
2.5e-3 to 1e-2 of it), 1e-12 relative on the tension and on R.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import modes
from modes.equation import Equation

DT = 1e-4
CHI = 4.0
M = 8


def _scene(kind: str) -> modes.Scene:
    ell = modes.Ellipse(axis_ratio=0.8, seed_amplitude=1e-2, seed_rng=3)
    base = {"shape": ell, "M": M, "t_end": DT, "flow": modes.Steady(chi=CHI)}
    if kind == "constrained":
        return modes.Scene(params=modes.ModelParams(lam=1.5), **base)
    if kind == "fixed":
        return modes.Scene(params=modes.ModelParams(lam=2.0, tension=3.0), **base)
    if kind in ("noise", "fixman"):
        return modes.Scene(params=modes.ModelParams(lam=1.0, theta=0.02), noise=True, **base)
    if kind == "perm_exact":
        return modes.Scene(params=modes.ModelParams(lam=0.5, psi=0.3, mobility="exact"),
                           osmosis=modes.VantHoff(c_out=200.0, c_in0=150.0), **base)  # fmt: skip
    if kind == "perm_additive":
        return modes.Scene(params=modes.ModelParams(lam=1.0, psi=0.2, mobility="additive"),
                           osmosis=modes.ExponentialDecay(Pi0=30.0, k=2.0), **base)  # fmt: skip
    raise AssertionError(kind)


# (scene kind, kernel method, its step written with the drift)
CASES = [
    ("constrained", "euler", "euler"),
    ("constrained", "rk2", "heun"),
    ("fixed", "euler", "euler"),
    ("fixed", "rk2", "heun"),
    ("noise", "em", "euler"),  # the noisy branch of the kernel, normals zero
    ("fixman", "heun", "heun"),  # the Fixman drift (the kernel applies it in heun only)
    ("perm_exact", "euler", "euler"),
    ("perm_exact", "rk2", "heun"),
    ("perm_additive", "euler", "euler"),
]


def _kernel_step(sc: modes.Scene, method: str) -> modes.Result:
    kw: dict = {"save_every": 1, "project": False, "drift_tol": None, "progress": False}
    if sc.noise:
        kw.update(xi=np.zeros((1, sc.M - 1, 2)), fixman=method == "heun")
    r = modes.simulate(sc, method, DT, **kw)
    assert r.status == 0 and r.p.shape == (2, sc.M - 1), r.message
    return r


@pytest.mark.parametrize(("kind", "method", "step"), CASES, ids=lambda v: str(v))
def test_kernel_step_is_the_equations_drift(kind: str, method: str, step: str) -> None:
    sc = _scene(kind)
    eq = Equation.of(sc, fixman=kind == "fixman")
    assert eq.fixman == (kind == "fixman") and (eq.permeation is not None) == sc.permeable
    r = _kernel_step(sc, method)
    p0 = sc.initial_modes()
    np.testing.assert_array_equal(r.p[0], p0)
    d1, g1, s1 = eq.drift(p0, CHI, 1.0, 0.0)
    if step == "euler":
        p1, rho1 = p0 + DT * d1, 1.0 + DT * g1
    else:
        d2, g2, _ = eq.drift(p0 + DT * d1, CHI, 1.0 + DT * g1, DT)
        p1, rho1 = p0 + 0.5 * DT * (d1 + d2), 1.0 + 0.5 * DT * (g1 + g2)
    scale = float(np.max(np.abs(p0)))
    err = float(np.max(np.abs(r.p[1] - p1)))
    assert err <= 1e-14 * scale, (kind, method, err, scale)
    # the step really moved p by the drift, far above the tolerance
    assert float(np.max(np.abs(r.p[1] - p0))) > 1e6 * 1e-14 * scale
    # the saved tension at t = 0 is the equation's tension of the state
    assert r.sigma[0] == pytest.approx(float(eq.tension(p0, CHI)), rel=1e-12)
    if step == "euler" and kind != "noise":
        # the tension the Euler step applied (sigma_avg: sigma dt / dt) is the drift's sigma
        assert r.sigma_avg[1] == pytest.approx(float(s1), rel=1e-12)
    if sc.permeable:
        assert r.R[1] == pytest.approx(rho1, rel=1e-12, abs=0)
        assert abs(r.R[1] - 1.0) > 1e-8  # R moved
    else:
        assert g1 == 0.0


def _random_state(nm: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return 0.05 * (rng.standard_normal(nm) + 1j * rng.standard_normal(nm))


@pytest.mark.parametrize("kind", ["constrained", "fixman", "perm_exact", "perm_additive"])
def test_drift_and_noise_keep_the_constraint(kind: str) -> None:
    """Theory (docs/model.md 4, 6; docs/stochastic.md 1): under the length constraint the
    drift (the Fixman drift included) and every column of the noise matrix are tangent to it,
    d Delta = sum (m^2 - 1) 2 Re(conj p_m dp_m) = 0 (impermeable), d[rho (2 pi + Delta)] = 0
    (permeable), at random states; to 1e-12 of the size of the terms."""
    sc = _noisy(_scene(kind))
    eq = Equation.of(sc, fixman=kind == "fixman")
    w = np.arange(2, M + 1) ** 2 - 1.0
    for seed in range(3):
        p = _random_state(M - 1, seed)
        rho = 0.9 if sc.permeable else 1.0
        dp, drho, _ = eq.drift(p, CHI, rho, 0.1)
        y = eq.state(p, rho)
        G = eq.noise_matrix(y, 0.1)
        assert G.shape == (y.size, 2 * (M - 1))
        delta = float(np.sum(w * np.abs(p) ** 2))
        grad = np.concatenate([2 * w * p.real, 2 * w * p.imag])  # d Delta / dy
        if sc.permeable:
            grad = np.concatenate([rho * grad, [2 * math.pi + delta]])  # d[rho (2pi + Delta)]
        dy = eq.state(dp, drho) if sc.permeable else eq.state(dp)
        size = float(np.max(np.abs(grad)) * np.max(np.abs(dy)))
        assert abs(grad @ dy) <= 1e-12 * size, (kind, grad @ dy, size)
        col = grad @ G
        assert np.max(np.abs(col)) <= 1e-12 * float(np.max(np.abs(grad)) * np.max(np.abs(G)))
        assert np.max(np.abs(G)) > 0  # the noise is on


def _noisy(sc: modes.Scene) -> modes.Scene:
    """The scene with noise on at Theta = 0.02 (the noise matrix's amplitude)."""
    return sc.replace(noise=True, params=dataclasses.replace(sc.params, theta=0.02))


def test_fixed_tension_drift_and_noise_are_the_linear_ones() -> None:
    """At a fixed tension s0 each mode is a forced linear equation (docs/model.md 4-5):
    dp_m/dt = chi delta_{m,2} - (A_m s0 + Gamma_m) p_m, noise diag(sqrt(2 beta_m Theta) / sqrt 2)
    for the real and imaginary parts; A, Gamma, beta written out here (docs/model.md 3)."""
    sc = _noisy(_scene("fixed"))
    eq = Equation.of(sc)
    lam, s0 = sc.params.lam, sc.params.tension
    m = np.arange(2, M + 1, dtype=float)
    rate = m * (m * m - 1.5 + s0) / (2 * (1 + lam))
    p = _random_state(M - 1, 7)
    want = -rate * p
    want[0] += CHI
    dp, _, sig = eq.drift(p, CHI)
    assert sig == s0
    np.testing.assert_allclose(dp, want, rtol=1e-13, atol=1e-15)
    b = np.sqrt(2 * m / (2 * (1 + lam) * (m * m - 1)) * 0.02) / math.sqrt(2)
    np.testing.assert_allclose(np.diag(eq.noise_matrix(eq.state(p))), np.r_[b, b], rtol=1e-14)


def test_equation_refuses_what_it_does_not_model() -> None:
    with pytest.raises(ValueError, match="length constraint"):
        Equation.of(_scene("fixed"), permeable=True)
    with pytest.raises(ValueError, match="Fixman"):
        Equation.of(_scene("fixed"), fixman=True)
    with pytest.raises(ValueError, match="Fixman"):
        Equation.of(_scene("perm_exact"), fixman=True)

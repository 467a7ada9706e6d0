"""The energy of the exact equilibrium reference (benchmarks/ib_equilibrium_reference.py,
docs/ibcheck.md 3c) is the IB's: its gradient against ibcheck's nodal force.

The energy is written again here (thesis eq. A.7, A.9; docs/ibcheck.md 2):
E = (k_s/2) sum_i (|e_i| - dL)^2 + (kappa/2) sum_i theta_i^2 / l_i, e_i = X_{i+1} - X_i,
theta_i the turning angle between e_{i-1} and e_i, l_i = (|e_{i-1}| + |e_i|) / 2, in a form
that takes complex arguments (theta = arctan(cross / dot), valid for |theta| < pi / 2), so its
gradient is the complex-step derivative Im E(q + i eps e_k) / eps, exact to round-off.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from ibcheck.membrane import membrane_forces

BENCH = Path(__file__).resolve().parent.parent / "benchmarks"


def _energy(q: np.ndarray, dL: float, ks: float, kappa: float) -> complex:
    N = q.size // 2
    x, y = q[:N], q[N:]
    ex, ey = np.roll(x, -1) - x, np.roll(y, -1) - y  # e_i
    le = np.sqrt(ex * ex + ey * ey)
    ax, ay, la = np.roll(ex, 1), np.roll(ey, 1), np.roll(le, 1)  # e_{i-1}
    th = np.arctan((ax * ey - ay * ex) / (ax * ex + ay * ey))
    return np.sum(0.5 * ks * (le - dL) ** 2) + np.sum(0.5 * kappa * th**2 / (0.5 * (la + le)))


def _grad(q: np.ndarray, dL: float, ks: float, kappa: float) -> np.ndarray:
    eps = 1e-30
    g = np.empty(q.size)
    for k in range(q.size):
        qc = q.astype(complex)
        qc[k] += 1j * eps
        g[k] = _energy(qc, dL, ks, kappa).imag / eps
    return g


def _bench():
    sys.path.insert(0, str(BENCH))
    path = BENCH / "ib_equilibrium_reference.py"
    spec = importlib.util.spec_from_file_location("ib_equilibrium_reference", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("ks", [1.15e5, 0.0])  # the thermal scene's springs; bending alone
def test_reference_energy_gradient_is_the_ib_force(ks: float) -> None:
    """At a random polygon (N = 64 about the unit circle, node noise 0.02, the scene's
    dL = 0.0983): -grad E of the energy written here equals ibcheck.membrane.membrane_forces
    within 1e-12 of max |F| (round-off; the complex step has no truncation error), and so does
    the benchmark's own analytic gradient; with k_s = 0 the bending part alone is checked on
    its own scale."""
    rng = np.random.default_rng(20)
    N, dL, kappa = 64, 0.0983, 1.0
    t = 2 * np.pi * np.arange(N) / N
    q = np.concatenate([np.cos(t), np.sin(t)]) + 0.02 * rng.standard_normal(2 * N)
    FX, FY = membrane_forces(q[:N].copy(), q[N:].copy(), dL, ks, kappa, True)
    F = np.concatenate([FX, FY])
    g = _grad(q, dL, ks, kappa)
    scale = np.max(np.abs(F))
    assert np.max(np.abs(-g - F)) < 1e-12 * scale
    ref = _bench()
    gb = np.empty(2 * N)
    E = ref.energy_grad(q, dL, ks, kappa, gb)
    assert np.max(np.abs(gb - g)) < 1e-12 * scale
    assert abs(E - _energy(q, dL, ks, kappa).real) < 1e-12 * abs(E)
    # the area constraint's gradient: central differences of the shoelace (quadratic, exact)
    ga = np.empty(2 * N)
    ref.area_grad(q, ga)
    I = np.eye(2 * N)
    fd = np.array([(ref.area(q + 1e-3 * I[k]) - ref.area(q - 1e-3 * I[k])) / 2e-3
                   for k in range(2 * N)])  # fmt: skip
    assert np.max(np.abs(ga - fd)) < 1e-10


@pytest.mark.slow
def test_constrained_hmc_samples_the_constrained_gaussian() -> None:
    """The sampler (RATTLE-constrained HMC of the benchmark) at low temperature, where the
    measure is the Gaussian of the constrained Hessian: N = 16 nodes on the unit circle,
    springs taut (k_s = 100, tension 5), kappa = 1, Theta = 1e-5, area held at the regular
    polygon's. Theory (written here): on the tangent space of {A = A0} without translations and
    rotation, the covariance is Theta (H + lam H_A)^-1, H the Hessian of the energy above
    (differences of its complex-step gradient), H_A the area's, lam = -grad E . grad A /
    |grad A|^2 the multiplier at the minimum (it moves the lowest pair's stiffness by 24 %:
    6.72 against 5.40). 40000 transitions, aligned (centroid, rotation) before projection;
    each of the 28 eigen-directions' variance within 6 % of Theta / w_k (about 5 standard
    errors of 1.2 %), the lowest pair's mean within 3 %. About 10 s (numba compile)."""
    import math

    ref = _bench()
    N, ks, kappa, T, kT = 16, 100.0, 1.0, 5.0, 1e-5
    dL = 2 * math.sin(math.pi / N) - T / ks
    t = 2 * np.pi * np.arange(N) / N
    q0 = np.concatenate([np.cos(t), np.sin(t)])
    x, y = q0[:N], q0[N:]
    A0 = 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    gA = np.concatenate(
        [0.5 * (np.roll(y, -1) - np.roll(y, 1)), 0.5 * (np.roll(x, 1) - np.roll(x, -1))]
    )
    HA = np.zeros((2 * N, 2 * N))
    for i in range(N):
        HA[i, N + (i + 1) % N] += 0.5
        HA[i, N + (i - 1) % N] -= 0.5
    HA = HA + HA.T
    g = _grad(q0, dL, ks, kappa)
    lam = -(g @ gA) / (gA @ gA)
    assert np.max(np.abs(g + lam * gA)) < 1e-9  # the regular polygon is the constrained minimum
    eps = 1e-6
    I = np.eye(2 * N)
    H = np.column_stack([(_grad(q0 + eps * I[k], dL, ks, kappa)
                          - _grad(q0 - eps * I[k], dL, ks, kappa)) / (2 * eps)
                         for k in range(2 * N)])  # fmt: skip
    H = 0.5 * (H + H.T)
    rot = np.concatenate([-y, x])
    B = np.column_stack([gA, np.r_[np.ones(N), np.zeros(N)], np.r_[np.zeros(N), np.ones(N)], rot])
    Tb = np.linalg.qr(B, mode="complete")[0][:, 4:]
    w0 = np.linalg.eigvalsh(Tb.T @ H @ Tb)
    H = H + lam * HA
    w, V = np.linalg.eigh(Tb.T @ H @ Tb)
    assert w0[0] < 0.85 * w[0]  # the multiplier's curvature matters (5.40 against 6.72)
    # the sampler
    _, Mi, Lc, q_ref = ref.mass_matrix(
        {"N": N, "dL": dL, "k_s": ks, "kappa": kappa, "theta": kT}, T
    )
    rng = np.random.default_rng(5)
    n = 40000
    q, st, out = q0.copy(), np.zeros(6), np.empty((n, 2 * N))
    hs = 0.5 * (1 + 0.2 * (rng.random(n) - 0.5))
    gr = ref.rotation_gauge(q_ref)
    z = rng.standard_normal((n, 2 * N))
    ref.hmc_block(q, Mi, Lc, gr, z, rng.random(n), hs, 4, dL, ks, kappa, kT, A0, out, st)
    assert st[0] / n > 0.7
    z = out[:, :N] + 1j * out[:, N:]
    z = z - z.mean(axis=1, keepdims=True)
    c = np.sum(z * (x - 1j * y), axis=1)
    z = z * np.conj(c / np.abs(c))[:, None]
    yk = (np.column_stack([z.real, z.imag]) - q0) @ Tb @ V
    r = yk.var(axis=0) / (kT / w)
    assert np.all(np.abs(r - 1) < 0.06), r
    assert abs(r[:2].mean() - 1) < 0.03, r[:2]

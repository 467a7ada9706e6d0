"""The exact equilibrium of the thermal IB scene, sampled without the IB (issue 20;
docs/ibcheck.md 3c, "The exact constrained reference").

The long thermal IB runs (benchmarks/ib_thermal_long.py) should sample, at equilibrium, the
Boltzmann distribution of their own node polygon with the area held (docs/ibcheck.md 3c):

    rho(X) dX  ~  exp(-E(X) / Theta) delta(A(X) - A0) dX,

E the spring + bending energy of ibcheck/membrane.py (thesis eq. A.7, A.9; written again
below, independently: E_L = (k_s/2) sum_i (|e_i| - dL)^2, E_b = (kappa/2) sum_i theta_i^2 / l_i,
e_i = X_{i+1} - X_i, theta_i the turning angle at node i, l_i = (|e_{i-1}| + |e_i|) / 2), A the
polygon's shoelace area, with the scene's N = 64, k_s, dL, kappa = 1, Theta = 0.01 and A0 taken
from the IB's own set-up (ibcheck.setup.make_dynamics). This file samples that measure with
constrained Hamiltonian Monte Carlo (RATTLE with the area as a holonomic constraint, solved
exactly: A is quadratic, so the Lagrange multiplier is the root of a quadratic; a per-step
reversibility check; Metropolis accept/reject, so no time-step bias), preconditioned by a
dense mass matrix, the Hessian of E at a regular N-gon under tension (near-diagonal in the
Fourier modes). The free rotation is fixed by a second, linear constraint, the gauge
sum_i q_ref,i x q_i = 0 (else the polygon turns and its stiff spring directions leave the fixed
mass matrix's). Constrained HMC with mass matrix M samples exp(-E/Theta) sigma_M (the surface
measure of the metric M) on the gauge-fixed set; the samples are reweighted by
det(C^T M^-1 C)^(-1/2) (q . q_ref), C = [grad A, gauge normal], to the delta measure above with
the rotations integrated out, and by |grad A| more to the Euclidean surface measure of
{A = A0}, so both are reported (docs/ibcheck.md 3c derives which one the IB samples).

The observable is the IB's own: p_m (m = 2..12) and the spring tension from
`ibcheck.extract.measure`, the function the IB calls at every save. Standard errors from
batch means (per chain 40 batches), effective sample sizes var(x) / se^2, two chains.
`report` sets the committed IB batch means (results/ib_thermal_long/*.json) against it.
Usage:

    python benchmarks/ib_equilibrium_reference.py run [--samples 400000] [--chains 2]
        [--seed 1] [--tension-ref 0 4]    # -> results/ib_equilibrium_reference.json
    python benchmarks/ib_equilibrium_reference.py report   # IB / exact, exact / mean field
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from numba import njit
from scipy.optimize import brentq

sys.path.insert(0, str(Path(__file__).parent))
from ib_si_thermal import THETA, thermal_case  # noqa: E402

from ibcheck import extract  # noqa: E402
from ibcheck.dynamics import KAPPA  # noqa: E402
from ibcheck.setup import IBSettings, make_dynamics  # noqa: E402
from modes.bench import machine_info  # noqa: E402

RES = Path(__file__).parent / "results"
OUT = RES / "ib_equilibrium_reference.json"
MMAX = 12


# ---- the scene --------------------------------------------------------------------------------
def scene_parameters(seed: int = 1) -> dict:
    """N, dL, k_s, kappa, Theta, A0 and the initial nodes of the thermal scene of
    benchmarks/ib_si_thermal.py, from the IB's own set-up (the parameters of the runs of
    benchmarks/ib_thermal_long.py)."""
    sc, base = thermal_case(200.0, seed)
    s = replace(IBSettings(), n=base["n"], N=base["N"], box=base["box"])
    dyn, X, Y, _, delta0 = make_dynamics(sc, s)
    return {"N": int(X.size), "dL": float(dyn.dL), "k_s": float(dyn.k_s), "kappa": KAPPA,
            "theta": float(dyn.kT), "A0": float(dyn.area_ref), "delta0_polygon": float(delta0),
            "X0": X.copy(), "Y0": Y.copy()}  # fmt: skip


# ---- energy, area (written here, independently of ibcheck/membrane.py) ---------------------
@njit(cache=True)
def energy_grad(q: np.ndarray, dL: float, ks: float, kappa: float, g: np.ndarray) -> float:
    """E(X) = (k_s/2) sum (|e_i| - dL)^2 + (kappa/2) sum theta_i^2 / l_i (thesis eq. A.7,
    A.9; docs/ibcheck.md 2) for q = (x_0..x_{N-1}, y_0..y_{N-1}); writes dE/dq into g."""
    N = q.size // 2
    ex = np.empty(N)
    ey = np.empty(N)
    le = np.empty(N)
    for i in range(N):
        j = i + 1 if i + 1 < N else 0
        ex[i] = q[j] - q[i]
        ey[i] = q[N + j] - q[N + i]
        le[i] = math.sqrt(ex[i] ** 2 + ey[i] ** 2)
    # dE/de_i (edge vectors)
    gx = np.empty(N)
    gy = np.empty(N)
    E = 0.0
    for i in range(N):
        s = le[i] - dL
        E += 0.5 * ks * s * s
        gx[i] = ks * s * ex[i] / le[i]
        gy[i] = ks * s * ey[i] / le[i]
    for i in range(N):
        a = i - 1 if i > 0 else N - 1  # incoming edge; outgoing edge is i
        cr = ex[a] * ey[i] - ey[a] * ex[i]
        dt = ex[a] * ex[i] + ey[a] * ey[i]
        th = math.atan2(cr, dt)
        lam = 0.5 * (le[a] + le[i])
        E += 0.5 * kappa * th * th / lam
        dth = kappa * th / lam  # dE/dtheta
        dlam = -0.5 * kappa * th * th / (lam * lam)  # dE/dl
        # theta = angle(e_i) - angle(e_a): d angle(e)/de = (-e_y, e_x) / |e|^2
        gx[i] += dth * (-ey[i]) / le[i] ** 2 + dlam * 0.5 * ex[i] / le[i]
        gy[i] += dth * ex[i] / le[i] ** 2 + dlam * 0.5 * ey[i] / le[i]
        gx[a] -= dth * (-ey[a]) / le[a] ** 2 - dlam * 0.5 * ex[a] / le[a]
        gy[a] -= dth * ex[a] / le[a] ** 2 - dlam * 0.5 * ey[a] / le[a]
    # e_i = X_{i+1} - X_i: dE/dX_i = dE/de_{i-1} - dE/de_i
    for i in range(N):
        a = i - 1 if i > 0 else N - 1
        g[i] = gx[a] - gx[i]
        g[N + i] = gy[a] - gy[i]
    return E


@njit(cache=True)
def area(q: np.ndarray) -> float:
    """Shoelace area (1/2) sum (x_i y_{i+1} - x_{i+1} y_i)."""
    N = q.size // 2
    s = 0.0
    for i in range(N):
        j = i + 1 if i + 1 < N else 0
        s += q[i] * q[N + j] - q[j] * q[N + i]
    return 0.5 * s


@njit(cache=True)
def area_grad(q: np.ndarray, g: np.ndarray) -> None:
    """dA/dx_i = (y_{i+1} - y_{i-1}) / 2, dA/dy_i = (x_{i-1} - x_{i+1}) / 2."""
    N = q.size // 2
    for i in range(N):
        j = i + 1 if i + 1 < N else 0
        k = i - 1 if i > 0 else N - 1
        g[i] = 0.5 * (q[N + j] - q[N + k])
        g[N + i] = 0.5 * (q[k] - q[j])


# ---- constrained HMC (RATTLE) -------------------------------------------------------------------
@njit(cache=True)
def _matvec(Mi: np.ndarray, v: np.ndarray, out: np.ndarray) -> None:
    n = v.size
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += Mi[i, j] * v[j]
        out[i] = s


@njit(cache=True)
def _near_root(a: float, b: float, c: float) -> tuple[float, float, bool]:
    """Roots of a s^2 + b s + c = 0: (the one nearest 0, the other, real?)."""
    disc = b * b - 4.0 * a * c
    if disc < 0.0:
        return 0.0, 0.0, False
    sq = math.sqrt(disc)
    t = -0.5 * (b + sq) if b >= 0.0 else -0.5 * (b - sq)
    if t == 0.0:
        return 0.0, 0.0, True
    s1 = c / t
    s2 = t / a if a != 0.0 else math.inf
    if abs(s1) <= abs(s2):
        return s1, s2, True
    return s2, s1, True


@njit(cache=True)
def _dot(a: np.ndarray, b: np.ndarray) -> float:
    s = 0.0
    for i in range(a.size):
        s += a[i] * b[i]
    return s


@njit(cache=True)
def _project(p: np.ndarray, gA: np.ndarray, dA: np.ndarray, gr: np.ndarray, dr: np.ndarray) -> None:
    """p -= C (C^T M^-1 C)^-1 C^T M^-1 p, C = [gA, gr], dA = M^-1 gA, dr = M^-1 gr: the
    momentum onto the cotangent space of {A = A0, gr . q = 0}; returns nothing."""
    a11, a12, a22 = _dot(dA, gA), _dot(dA, gr), _dot(dr, gr)
    b1, b2 = _dot(dA, p), _dot(dr, p)
    det = a11 * a22 - a12 * a12
    l1 = (a22 * b1 - a12 * b2) / det
    l2 = (a11 * b2 - a12 * b1) / det
    for i in range(p.size):
        p[i] -= l1 * gA[i] + l2 * gr[i]


@njit(cache=True)
def _solve_position(x: np.ndarray, dA: np.ndarray, gr: np.ndarray, dr: np.ndarray, A0: float,
                    e: np.ndarray, gx: np.ndarray) -> tuple[float, float, float, bool]:  # fmt: skip
    """Multipliers (s1, s2) with A(x + s1 dA + s2 dr) = A0 and gr . (x + s1 dA + s2 dr) = 0:
    s2 is linear in s1, and s1 a root of a quadratic (A is quadratic): the root nearest 0, the
    other root, real?. Overwrites x with x + s2(0) dr (the linear constraint met at s1 = 0)
    and e with the s1-direction dA - (gr.dA / gr.dr) dr."""
    grdr = _dot(gr, dr)
    c0 = _dot(gr, x) / grdr
    c1 = _dot(gr, dA) / grdr
    for i in range(x.size):
        x[i] -= c0 * dr[i]
        e[i] = dA[i] - c1 * dr[i]
    area_grad(x, gx)
    s1, s_other, real = _near_root(area(e), _dot(gx, e), area(x) - A0)
    return s1, s_other, c1, real


@njit(cache=True)
def hmc_block(
    q: np.ndarray, Mi: np.ndarray, Lc: np.ndarray, gr: np.ndarray, z: np.ndarray, u: np.ndarray,
    hs: np.ndarray, nsteps: int, dL: float, ks: float, kappa: float, theta: float, A0: float,
    out_q: np.ndarray, stats: np.ndarray,
) -> None:  # fmt: skip
    """len(u) constrained-HMC transitions from q (updated in place) for the density
    exp(-E/theta) sigma_M on {A = A0, gr . q = 0} (gr . q = 0: the rotation gauge, docs/ibcheck.md
    3c); z: the standard normals of the momenta (one row per transition), u: uniforms for
    accept/reject, hs: step per transition (nsteps RATTLE steps). out_q[k] = the state after
    transition k. stats += (accepted, sum min(dH^2, 1e4), reversibility rejections, non-real
    multiplier rejections, max |A - A0|, max |gr . q|)."""
    n = q.size
    p = np.empty(n)
    gU = np.empty(n)
    gA = np.empty(n)
    d = np.empty(n)
    x = np.empty(n)
    v = np.empty(n)
    qn = np.empty(n)
    pn = np.empty(n)
    gUn = np.empty(n)
    gAn = np.empty(n)
    dn = np.empty(n)
    gx = np.empty(n)
    e = np.empty(n)
    dr = np.empty(n)
    _matvec(Mi, gr, dr)
    for k in range(u.size):
        h = hs[k]
        U0 = energy_grad(q, dL, ks, kappa, gU) / theta
        for i in range(n):
            gU[i] /= theta
        area_grad(q, gA)
        _matvec(Mi, gA, d)
        # momentum ~ N(0, M) restricted to the cotangent space
        _matvec(Lc, z[k], p)
        _project(p, gA, d, gr, dr)
        _matvec(Mi, p, v)
        K0 = 0.5 * _dot(p, v)
        for i in range(n):
            qn[i] = q[i]
            pn[i] = p[i]
        ok = True
        Un = U0
        for _ in range(nsteps):
            # kick + drift; multipliers of grad A(q) and gr fix both constraints exactly
            for i in range(n):
                pn[i] -= 0.5 * h * gU[i]
            _matvec(Mi, pn, v)
            for i in range(n):
                x[i] = qn[i] + h * v[i]
            # x + s1 e + (linear part) : record the total multipliers on pn
            c0 = _dot(gr, x) / _dot(gr, dr)
            s1, _, c1, real = _solve_position(x, d, gr, dr, A0, e, gx)
            if not real:
                stats[3] += 1
                ok = False
                break
            for i in range(n):
                x[i] += s1 * e[i]
                # total displacement s1 d + s2 dr, s2 = -(c0 + s1 c1)
                pn[i] += (s1 * gA[i] - (c0 + s1 * c1) * gr[i]) / h
            Un = energy_grad(x, dL, ks, kappa, gUn) / theta
            for i in range(n):
                gUn[i] /= theta
            area_grad(x, gAn)
            _matvec(Mi, gAn, dn)
            for i in range(n):
                pn[i] -= 0.5 * h * gUn[i]
            # the momentum onto the cotangent space at x: pn -= nuA gAn + nur gr
            a11, a12, a22 = _dot(dn, gAn), _dot(dn, gr), _dot(dr, gr)
            b1, b2 = _dot(dn, pn), _dot(dr, pn)
            det = a11 * a22 - a12 * a12
            nuA = (a22 * b1 - a12 * b2) / det
            nur = (a11 * b2 - a12 * b1) / det
            for i in range(n):
                pn[i] -= nuA * gAn[i] + nur * gr[i]
            # reversibility: the reverse step starts at y = q + h (nuA dn + nur dr) and must
            # pick the root s1 = -h nuA (back to q), not the other one
            for i in range(n):
                v[i] = qn[i] + h * (nuA * dn[i] + nur * dr[i])
            r1, r2, _, real = _solve_position(v, dn, gr, dr, A0, e, gx)
            if (not real) or abs(r1 + h * nuA) > abs(r2 + h * nuA):
                stats[2] += 1
                ok = False
                break
            for i in range(n):
                qn[i] = x[i]
                gU[i] = gUn[i]
                gA[i] = gAn[i]
                d[i] = dn[i]
        if ok:
            _matvec(Mi, pn, v)
            dH = Un + 0.5 * _dot(pn, v) - U0 - K0
            stats[1] += min(dH * dH, 1e4)
            if math.log(u[k]) < -dH:
                stats[0] += 1
                for i in range(n):
                    q[i] = qn[i]
        stats[4] = max(stats[4], abs(area(q) - A0))
        stats[5] = max(stats[5], abs(_dot(gr, q)))
        for i in range(n):
            out_q[k, i] = q[i]


def hessian(q: np.ndarray, dL: float, ks: float, kappa: float, eps: float = 1e-7) -> np.ndarray:
    """d^2 E / dq^2 by central differences of the analytic gradient."""
    n = q.size
    H = np.empty((n, n))
    gp, gm = np.empty(n), np.empty(n)
    for j in range(n):
        qp, qm = q.copy(), q.copy()
        qp[j] += eps
        qm[j] -= eps
        energy_grad(qp, dL, ks, kappa, gp)
        energy_grad(qm, dL, ks, kappa, gm)
        H[:, j] = (gp - gm) / (2 * eps)
    return 0.5 * (H + H.T)


def mass_matrix(par: dict, tension: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(M, M^-1, L with L L^T = M, q_ref): the Hessian of E / Theta at the regular N-gon q_ref
    (centred at 0, node j at angle 2 pi j / N) whose springs carry `tension` (edge
    dL + tension / k_s), its three zero modes (translations, rotation) and any eigenvalue
    below the m = 2 pair's lifted to that pair's value."""
    N, dL, ks = par["N"], par["dL"], par["k_s"]
    a = dL + tension / ks
    rho = a / (2 * math.sin(math.pi / N))
    t = 2 * math.pi * np.arange(N) / N
    q = np.concatenate([rho * np.cos(t), rho * np.sin(t)])
    H = hessian(q, dL, ks, par["kappa"]) / par["theta"]
    w, V = np.linalg.eigh(H)
    floor = w[3]  # after the 3 zero modes: the lowest bending pair (m = 2)
    w = np.maximum(w, floor)
    M = (V * w) @ V.T
    Mi = (V / w) @ V.T
    L = V * np.sqrt(w)
    return M, Mi, L, q


def rotation_gauge(q_ref: np.ndarray) -> np.ndarray:
    """gr = G q_ref (G: each node's (x, y) -> (-y, x)): gr . q = sum_i q_ref_i x q_i = 0 fixes the
    polygon's orientation against q_ref (translation-free, q_ref centred)."""
    N = q_ref.size // 2
    return np.concatenate([-q_ref[N:], q_ref[:N]])


def gauged(q: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
    """q translated to centroid 0 (node mean) and rotated so that gr . q = 0, gr . q_ref > 0."""
    N = q.size // 2
    z = (q[:N] - q[:N].mean()) + 1j * (q[N:] - q[N:].mean())
    c = np.sum(z * (q_ref[:N] - 1j * q_ref[N:]))
    z = z * np.conj(c / abs(c))
    return np.concatenate([z.real, z.imag])


# ---- the run -------------------------------------------------------------------------------------
def observe(Q: np.ndarray, par: dict, Mi: np.ndarray, q_ref: np.ndarray) -> dict:
    """|p_m|^2 (m = 2..12) and the spring tension of every sample by ibcheck.extract.measure
    (the IB's own observable), and the weights from the sampled measure (exp(-E/Theta) sigma_M
    on {A = A0, gr . q = 0}) to the delta measure exp(-E/Theta) delta(A - A0) dX of the IB
    (rotations integrated out: det(C^T M^-1 C)^(-1/2) q . q_ref, C = [grad A, gr];
    docs/ibcheck.md 3c) and to the Euclidean surface measure of {A = A0} (that times |grad A|)."""
    N, n = par["N"], Q.shape[0]
    P = np.empty((n, MMAX - 1))
    ten = np.empty(n)
    w_delta = np.empty(n)
    w_surf = np.empty(n)
    g = np.empty(2 * N)
    gr = rotation_gauge(q_ref)
    dr = Mi @ gr
    for k in range(n):
        info = extract.measure(Q[k, :N], Q[k, N:], MMAX, par["dL"], par["k_s"])
        P[k] = np.abs(info.modes) ** 2
        ten[k] = info.tension
        area_grad(Q[k], g)
        dA = Mi @ g
        det = float(dA @ g) * float(dr @ gr) - float(dA @ gr) ** 2
        w_delta[k] = float(Q[k] @ q_ref) / math.sqrt(det)
        w_surf[k] = w_delta[k] * math.sqrt(float(g @ g))
    return {"P": P, "tension": ten, "w_delta": w_delta, "w_surf": w_surf}


def run_chain(par: dict, seed: int, samples: int, burn: int, h: float, nsteps: int,
              tension_ref: float, thin: int) -> dict:  # fmt: skip
    """One chain: `burn` transitions from the IB's initial nodes, then `samples` transitions of
    which every `thin`-th is observed (blocks of 1000 transitions, observed block by block)."""
    rng = np.random.default_rng(seed)
    _, Mi, Lc, q_ref = mass_matrix(par, tension_ref)
    gr = rotation_gauge(q_ref)
    N = par["N"]
    q = gauged(np.concatenate([par["X0"], par["Y0"]]), q_ref)
    stats = np.zeros(6)
    block = 1000
    parts = []
    cpu_hmc = cpu_obs = 0.0
    acc_blocks: list[float] = []
    acc_prev = 0.0
    total = burn + samples
    done = 0
    while done < total:
        m = min(block, total - done)
        z = rng.standard_normal((m, 2 * N))
        u = rng.random(m)
        hs = h * (1.0 + 0.2 * (rng.random(m) - 0.5))  # jittered step: no resonances
        out = np.empty((m, 2 * N))
        t0 = time.process_time()
        hmc_block(q, Mi, Lc, gr, z, u, hs, nsteps, par["dL"], par["k_s"], par["kappa"],
                  par["theta"], par["A0"], out, stats)  # fmt: skip
        t1 = time.process_time()
        k = np.arange(done, done + m)
        keep = (k >= burn) & ((k - burn) % thin == 0)
        if keep.any():
            parts.append(observe(out[keep], par, Mi, q_ref))
        acc_blocks.append(stats[0] - acc_prev)
        acc_prev = stats[0]
        cpu_hmc += t1 - t0
        cpu_obs += time.process_time() - t1
        done += m
    obs = {key: np.concatenate([o[key] for o in parts]) for key in parts[0]}
    obs.update(acceptance=stats[0] / total, rms_dH=math.sqrt(stats[1] / total),
               rejected_reversibility=int(stats[2]), rejected_multiplier=int(stats[3]),
               max_area_dev=float(stats[4]), max_gauge_dev=float(stats[5]),
               acceptance_per_1000=acc_blocks, cpu_hmc_s=cpu_hmc, cpu_extract_s=cpu_obs,
               transitions=total)  # fmt: skip
    return obs


def batch_stats(x: np.ndarray, w: np.ndarray, nb: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-batch weighted means of x (samples x k) with weights w: (nb x k)."""
    xb = np.array_split(x * w[:, None], nb)
    wb = np.array_split(w, nb)
    return np.array([a.sum(axis=0) / b.sum() for a, b in zip(xb, wb, strict=True)])


def mean_field_sigma(P: np.ndarray, m: np.ndarray, N: int) -> float:
    """sigma_bar_h of benchmarks/ib_thermal_long.py: the mean-field tension whose Gaussian
    band m = 2..12 carries the measured excess sum (m^2 - 1) <|p_m|^2> with the discrete
    symbol m_h (docs/ibcheck.md 3c; docs/model.md 5)."""
    dband = float(np.sum((m * m - 1) * P))
    mh2 = ((N / math.pi) * np.sin(m * math.pi / N)) ** 2
    return brentq(lambda x: float(np.sum(THETA * (m * m - 1) / ((mh2 - 1) * (mh2 - 1.5 + x))))
                  - dband, -2.4, 1e4)  # fmt: skip


def e_m_h(m: np.ndarray, N: int, sigma: float) -> np.ndarray:
    """E_m^h(sigma) = (m_h^2 - 1)(m_h^2 - 1.5 + sigma), m_h = (N/pi) sin(m pi / N)
    (docs/model.md 5 with the polygon's symbol, docs/ibcheck.md 3c)."""
    mh2 = ((N / math.pi) * np.sin(m * math.pi / N)) ** 2
    return (mh2 - 1) * (mh2 - 1.5 + sigma)


def run(samples: int, chains: int, seed: int, burn: int, h: float, nsteps: int,
        tension_ref: list[float], nb: int, thin: int) -> dict:  # fmt: skip
    par = scene_parameters()
    m = np.arange(2, MMAX + 1)
    per_chain = []
    t0 = time.perf_counter()
    for c in range(chains):
        tr = tension_ref[c % len(tension_ref)]
        r = run_chain(par, seed + c, samples, burn, h, nsteps, tr, thin)
        r["tension_ref"] = tr
        per_chain.append(r)
        print(f"chain {c}: acceptance {r['acceptance']:.3f}, rms dH {r['rms_dH']:.3f}, "
              f"cpu {r['cpu_hmc_s']:.0f} s + {r['cpu_extract_s']:.0f} s", flush=True)  # fmt: skip
    wall = time.perf_counter() - t0
    measures = {}
    for key in ("delta", "surf", "sigma_M"):
        B, Bt = [], []
        for r in per_chain:
            w = r["w_" + key] if key != "sigma_M" else np.ones(r["P"].shape[0])
            X = np.column_stack([r["P"], r["tension"]])
            b = batch_stats(X, w, nb)
            B.append(b[:, :-1])
            Bt.append(b[:, -1])
        B, Bt = np.concatenate(B), np.concatenate(Bt)
        mean = B.mean(axis=0)
        se = B.std(axis=0, ddof=1) / math.sqrt(B.shape[0])
        measures[key] = {"mean": mean, "se": se, "batches": B, "tension": float(Bt.mean()),
                         "tension_se": float(Bt.std(ddof=1) / math.sqrt(Bt.size))}  # fmt: skip
    Pall = np.concatenate([r["P"] for r in per_chain])
    var = Pall.var(axis=0, ddof=1)
    d = measures["delta"]
    ess = var / d["se"] ** 2
    # the delta measure (the IB's, docs/ibcheck.md 3c) against the surface measure: the
    # difference per batch (same samples, so the batch differences carry its error)
    diff = (measures["surf"]["batches"] - d["batches"]) / d["mean"]
    sbar = mean_field_sigma(d["mean"], m, par["N"])
    mf = THETA / e_m_h(m, par["N"], sbar)
    mf_spr = THETA / e_m_h(m, par["N"], d["tension"])
    out = {
        "what": "exact equilibrium <|p_m|^2> of the thermal IB scene's polygon, area held "
                "(docs/ibcheck.md 3c)",
        "command": "python benchmarks/ib_equilibrium_reference.py run " + " ".join(sys.argv[2:]),
        "parameters": {k: par[k] for k in ("N", "dL", "k_s", "kappa", "theta", "A0",
                                           "delta0_polygon")}
        | {"M_modes": MMAX, "scene": "benchmarks/ib_si_thermal.py thermal_case"},
        "sampler": {"method": "constrained HMC (RATTLE, area multiplier exact, linear "
                              "rotation gauge, per-step reversibility check), dense mass "
                              "matrix = Hessian at the regular N-gon under tension_ref",
                    "h": h, "h_jitter": 0.2, "steps_per_trajectory": nsteps,
                    "tension_ref_per_chain": tension_ref, "chains": chains, "seeds":
                    [seed + c for c in range(chains)], "burn_in": burn,
                    "transitions_per_chain": samples, "thin": thin,
                    "observed_per_chain": [int(r["P"].shape[0]) for r in per_chain],
                    "batches_per_chain": nb,
                    "start": "the IB's initial nodes"},
        "acceptance": [r["acceptance"] for r in per_chain],
        "rms_dH_clipped_at_100": [r["rms_dH"] for r in per_chain],
        "rejected_reversibility": [r["rejected_reversibility"] for r in per_chain],
        "rejected_multiplier": [r["rejected_multiplier"] for r in per_chain],
        "max_area_dev": [r["max_area_dev"] for r in per_chain],
        "max_gauge_dev": [r["max_gauge_dev"] for r in per_chain],
        "acceptance_per_1000": [r["acceptance_per_1000"] for r in per_chain],
        "m": m.tolist(),
        "mean_delta": d["mean"].tolist(), "stderr_delta": d["se"].tolist(),
        "ess_delta": ess.tolist(),
        "mean_surface": measures["surf"]["mean"].tolist(),
        "stderr_surface": measures["surf"]["se"].tolist(),
        "surface_minus_delta_rel": diff.mean(axis=0).tolist(),
        "surface_minus_delta_rel_se":
            (diff.std(axis=0, ddof=1) / math.sqrt(diff.shape[0])).tolist(),
        "mean_sigma_M_unweighted": measures["sigma_M"]["mean"].tolist(),
        "chain_means_delta": [batch_stats(r["P"], r["w_delta"], 1)[0].tolist() for r in per_chain],
        "chain_means_sigma_M_unweighted": [r["P"].mean(axis=0).tolist() for r in per_chain],
        "chain_tension_ref": [r["tension_ref"] for r in per_chain],
        "weight_rel_std_delta": [float(np.std(r["w_delta"]) / np.mean(r["w_delta"]))
                                 for r in per_chain],  # fmt: skip
        "tension_springs_mean": d["tension"], "tension_springs_se": d["tension_se"],
        "sigma_bar_h": sbar,
        "exact_over_mean_field_h": (d["mean"] / mf).tolist(),
        "exact_over_mean_field_h_se": (d["se"] / mf).tolist(),
        "exact_over_mean_field_h_springs_tension": (d["mean"] / mf_spr).tolist(),
        "batch_means_delta": d["batches"].tolist(),
        "cpu_hmc_s": [r["cpu_hmc_s"] for r in per_chain],
        "cpu_extract_s": [r["cpu_extract_s"] for r in per_chain],
        "wall_s": wall, "loadavg": os.getloadavg(), "machine": machine_info(),
    }  # fmt: skip
    return out


def leakage_ratio(ms: tuple[int, ...] = (3, 5, 8)) -> dict:
    """The IB's normal (area-changing) mobility against its shape mobility at the initial
    nodes: eps_0 = grad A . M grad A / |grad A|^2 (the uniform normal force of a pressure, which
    an exactly incompressible membrane would not move at all) over eps_m = f_m . M f_m / |f_m|^2
    for the normal force f_m = cos(m phi) grad A (docs/ibcheck.md 3c, the measure of the
    projected dynamics); M = J G S of ibcheck's periodic Stokes solve."""
    sc, base = thermal_case(200.0, 1)
    s = replace(IBSettings(), n=base["n"], N=base["N"], box=base["box"])
    dyn, X, Y, _, _ = make_dynamics(sc, s)
    g = np.empty(2 * X.size)
    area_grad(np.concatenate([X, Y]), g)
    N = X.size

    def mob(f: np.ndarray) -> float:
        UX, UY = dyn.mobility(X, Y, f[:N].copy(), f[N:].copy())
        return float(f @ np.concatenate([UX, UY])) / float(f @ f)

    e0 = mob(g)
    phi = np.arctan2(Y - Y.mean(), X - X.mean())
    out = {"eps_0": e0}
    for m in ms:
        em = mob(g * np.tile(np.cos(m * phi), 2))
        out[f"eps_{m}"] = em
        out[f"ratio_0_over_{m}"] = e0 / em
    return out


def report(ref_path: Path = OUT) -> dict:
    """IB / exact for m = 3..8 per scheme row of results/ib_thermal_long/*.json (the committed
    5-tau batch means, runs with the default settings pooled as in
    benchmarks/ib_thermal_long.py report), with the combined standard error; exact / mean
    field. Writes results/ib_equilibrium_reference_report.json."""
    ref = json.loads(ref_path.read_text())
    m = np.arange(2, MMAX + 1)
    N = ref["parameters"]["N"]
    Pe, se_e = np.array(ref["mean_delta"]), np.array(ref["stderr_delta"])
    groups: dict[tuple, list] = {}
    for p in sorted((RES / "ib_thermal_long").glob("*.json")):
        r = json.loads(p.read_text())
        if not r["legacy"]:
            groups.setdefault((r["scheme"], r["factor"]), []).append((p.name, r))
    rows = []
    for (scheme, factor), rs in sorted(groups.items()):
        Pb = np.concatenate([np.array(r["p2_batches"]).T for _, r in rs])  # (batches, modes)
        P = Pb.mean(axis=0)
        se = Pb.std(axis=0, ddof=1) / math.sqrt(Pb.shape[0])
        ratio = P / Pe
        rse = ratio * np.hypot(se / P, se_e / Pe)
        sbar = mean_field_sigma(P, m, N)
        ten = np.concatenate([np.array(r["tension_batches"]) for _, r in rs])
        rows.append({
            "scheme": scheme, "factor": factor, "files": [n for n, _ in rs],
            "seeds": [r["seed"] for _, r in rs], "batches": int(Pb.shape[0]),
            "ib_mean": P.tolist(), "ib_stderr": se.tolist(),
            "ib_over_exact_m3_8": ratio[1:7].tolist(), "ib_over_exact_m3_8_se": rse[1:7].tolist(),
            "ib_over_exact_m3_8_z": ((ratio[1:7] - 1) / rse[1:7]).tolist(),
            "ib_over_exact_m9_12": ratio[7:].tolist(), "ib_over_exact_m9_12_se": rse[7:].tolist(),
            "ib_over_exact_m2": float(ratio[0]), "ib_over_exact_m2_se": float(rse[0]),
            "ib_sigma_bar_h": sbar,
            "ib_over_mean_field_h_m3_8": (P / (THETA / e_m_h(m, N, sbar)))[1:7].tolist(),
            "ib_tension_springs": float(ten.mean()),
            "ib_tension_springs_se": float(ten.std(ddof=1) / math.sqrt(ten.size)),
        })  # fmt: skip
    ex_mf = np.array(ref["exact_over_mean_field_h"])
    ex_mf_se = np.array(ref["exact_over_mean_field_h_se"])
    out = {
        "what": "the committed long IB runs against the exact constrained reference "
                "(docs/ibcheck.md 3c)",
        "command": "python benchmarks/ib_equilibrium_reference.py report",
        "reference": "benchmarks/results/" + ref_path.name,
        "ib_runs": "benchmarks/results/ib_thermal_long/*.json (legacy runs excluded)",
        "m": m.tolist(), "exact_mean": Pe.tolist(), "exact_stderr": se_e.tolist(),
        "exact_sigma_bar_h": ref["sigma_bar_h"],
        "exact_tension_springs": ref["tension_springs_mean"],
        "exact_tension_springs_se": ref["tension_springs_se"],
        "exact_over_mean_field_h_m3_8": ex_mf[1:7].tolist(),
        "exact_over_mean_field_h_m3_8_se": ex_mf_se[1:7].tolist(),
        "surface_minus_delta_rel_m3_8": ref["surface_minus_delta_rel"][1:7],
        "surface_minus_delta_rel_m3_8_se": ref["surface_minus_delta_rel_se"][1:7],
        "leakage": leakage_ratio(),
        "rows": rows, "machine": machine_info(),
    }  # fmt: skip
    (RES / "ib_equilibrium_reference_report.json").write_text(json.dumps(out, indent=1))
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("what", choices=["run", "report"])
    ap.add_argument(
        "--samples", type=int, default=400000, help="transitions per chain after burn-in"
    )
    ap.add_argument("--thin", type=int, default=2, help="observe every thin-th transition")
    ap.add_argument("--burn", type=int, default=5000)
    ap.add_argument("--chains", type=int, default=2)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--h", type=float, default=0.06, help="RATTLE step (jittered +-10 %%)")
    ap.add_argument("--steps", type=int, default=40, help="RATTLE steps per transition")
    ap.add_argument("--tension-ref", type=float, nargs="+", default=[0.0, 4.0],
                    help="of the mass matrix, per chain (cycled)")  # fmt: skip
    ap.add_argument("--batches", type=int, default=40)
    ap.add_argument("--out", default=str(OUT))
    a = ap.parse_args(argv)
    if a.what == "run":
        out = run(
            a.samples, a.chains, a.seed, a.burn, a.h, a.steps, a.tension_ref, a.batches, a.thin
        )
        Path(a.out).write_text(json.dumps(out, indent=1))
        for k in (
            "acceptance",
            "rms_dH_clipped_at_100",
            "mean_delta",
            "stderr_delta",
            "ess_delta",
            "exact_over_mean_field_h",
            "surface_minus_delta_rel",
            "sigma_bar_h",
        ):
            print(k, np.round(out[k], 4) if not isinstance(out[k], float) else out[k])
    else:
        rep = report(Path(a.out))
        for r in rep["rows"]:
            print(r["scheme"], r["factor"], np.round(r["ib_over_exact_m3_8"], 3),
                  np.round(r["ib_over_exact_m3_8_se"], 3))  # fmt: skip
        print("exact / mean field m = 3..8", np.round(rep["exact_over_mean_field_h_m3_8"], 3))


if __name__ == "__main__":
    main()

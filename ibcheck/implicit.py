"""The implicit part of ibcheck's semi-implicit (Rosenbrock-W) step (docs/ibcheck.md 3b).

The overdamped IB dynamics is dX/dt = f(X, t) = M(X) F(X) + u_inf(X, t) (+ thermal velocity),
M = J G S the IB mobility, F = -grad E the spring + bending force. Its stiffness comes from
the Jacobian -M H (H the Hessian of E): the springs' stretching stiffness k_s and the bending
stiffness kappa / ds^3 at the node scale. The ROS2 W-method (ibcheck/schemes.py) needs only an
approximation A of M H that is cheap to invert; it is second order for *any* A
(Verwer et al. 1999), and stable at large dt when A captures the stiff part within a factor
(docs/ibcheck.md 3b: the ratio of true to approximate stiffness must stay below 4 gamma = 6.8).

A = C H_+ where
- H_+ is the positive part of the Hessian of E at X, exactly (no small-scale approximation):
  the Gauss-Newton terms of the springs, k_s grad l_e grad l_e^T, of the bending,
  (kappa / l_i) grad theta_i grad theta_i^T (thesis eq. A.7, A.9), and the tension term
  (T_e / l_e) n_e n_e^T of the stretched springs only (T_e > 0). Dropped: compressed springs'
  T_e < 0 term (the physical wrinkling instability, which must be resolved, not damped) and
  the second-derivative parts of theta and l (lower order at the node scale).
- C is the IB mobility as a Lagrangian-Fourier multiplier in the local (normal, tangent)
  frame of the nodes: C = Q^T F^H diag(mu_n(k), mu_t(k)) F Q, with mu measured at set-up by
  applying M to Fourier modes of normal and tangential nodal forces on the initial shape
  (`measure_mobility_symbol`). This is the small-scale decomposition of Hou & Shi (2008) with
  the discrete (kernel-filtered) mobility measured instead of the continuum 1 / (4 eta |k|).

The stage equation W k = b, W = I + g A (g = gamma dt), is solved as the symmetric positive
definite system (C^{-1} + g H_+) k = C^{-1} b by preconditioned conjugate gradients, with the
preconditioner Q^T F^H diag(1 / (1/mu + g s(k))) F Q, s(k) the Fourier symbols of H_+ for a
uniform polygon (s_t = k_s (2 sin(pi k / N))^2, s_n = kappa (2 sin)^4 / l^3 + T+ (2 sin)^2 / l).
Everything here is O(N log N) on the N nodes: no grid FFT.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy import fft as sfft

from ibcheck.membrane import _edge_terms
from ibcheck.permeation import chord_frame


def frame(X: np.ndarray, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(cos a, sin a) of the local tangent of the chord X_{i+1} - X_{i-1} (counter-clockwise
    nodes), from the chord frame of ibcheck/permeation.py; the outward normal is
    (sin a, -cos a)."""
    nx, ny, _ = chord_frame(X, Y)
    return -ny, nx


@njit(cache=True)
def hessian_plus(
    ex: np.ndarray,
    ey: np.ndarray,
    le: np.ndarray,
    VX: np.ndarray,
    VY: np.ndarray,
    dL: float,
    k_s: float,
    kappa: float,
    HX: np.ndarray,
    HY: np.ndarray,
) -> None:
    """HX, HY = H_+ V (module docstring) for a closed chain of nodes: Gauss-Newton spring and
    bending terms and the stretched springs' tension term (docs/ibcheck.md 3b). ex, ey, le: the
    edges of X (ibcheck.membrane._edge_terms), computed once per step by the caller, since
    every PCG iteration applies H_+ at the same X."""
    N = ex.shape[0]
    gx = np.zeros(N)
    gy = np.zeros(N)
    dex = np.empty(N)
    dey = np.empty(N)
    for i in range(N):
        j = (i + 1) % N
        dex[i] = VX[j] - VX[i]
        dey[i] = VY[j] - VY[i]
    for i in range(N):
        tx = ex[i] / le[i]
        ty = ey[i] / le[i]
        dl = tx * dex[i] + ty * dey[i]
        gx[i] += k_s * dl * tx
        gy[i] += k_s * dl * ty
        ten = k_s * (le[i] - dL)
        if ten > 0.0:
            # (T / l) n n^T: the tension's normal stiffness, stretched springs only
            dn = -ty * dex[i] + tx * dey[i]
            c = ten / le[i] * dn
            gx[i] += -c * ty
            gy[i] += c * tx
    if kappa != 0.0:
        for i in range(N):
            a = (i - 1) % N
            b = i
            la2 = le[a] * le[a]
            lb2 = le[b] * le[b]
            # dtheta = perp(e_b) . de_b / |e_b|^2 - perp(e_a) . de_a / |e_a|^2, perp = (-y, x)
            dth = (-ey[b] * dex[b] + ex[b] * dey[b]) / lb2
            dth -= (-ey[a] * dex[a] + ex[a] * dey[a]) / la2
            c = kappa / (0.5 * (le[a] + le[b])) * dth
            gx[b] += c * (-ey[b]) / lb2
            gy[b] += c * ex[b] / lb2
            gx[a] -= c * (-ey[a]) / la2
            gy[a] -= c * ex[a] / la2
    # (H V)_j = g_{j-1} - g_j   (E = (1/2) sum_e g_e . de_e, de_e = V_{e+1} - V_e)
    for j in range(N):
        a = (j - 1) % N
        HX[j] = gx[a] - gx[j]
        HY[j] = gy[a] - gy[j]


@njit(cache=True)
def to_frame(c: np.ndarray, s: np.ndarray, VX: np.ndarray, VY: np.ndarray, out: np.ndarray) -> None:
    """out[0] = normal, out[1] = tangential components of V (normal (s, -c), tangent (c, s))."""
    for i in range(c.shape[0]):
        out[0, i] = s[i] * VX[i] - c[i] * VY[i]
        out[1, i] = c[i] * VX[i] + s[i] * VY[i]


@njit(cache=True)
def from_frame(c: np.ndarray, s: np.ndarray, W: np.ndarray, VX: np.ndarray, VY: np.ndarray) -> None:
    """Inverse of to_frame."""
    for i in range(c.shape[0]):
        VX[i] = s[i] * W[0, i] + c[i] * W[1, i]
        VY[i] = -c[i] * W[0, i] + s[i] * W[1, i]


def stiffness_blocks(
    N: int, l: float, k_s: float, kappa: float, tension: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fourier symbols of H_+ for a regular N-gon of edge l with spring tension T (its positive
    part only), as Hermitian 2 x 2 blocks over (normal, tangential) per k = 0..N/2:
    (h_nn, h_nt, h_tt), h_tn = conj(h_nt) (docs/ibcheck.md 3b). Springs: the edge strain of a
    mode is D = 2 sin(dphi/2) cos(pi k/N) n_hat + 2i cos(dphi/2) sin(pi k/N) t_hat
    (dphi = 2 pi / N the turning per node), so k_s D^H D; bending kappa (2 sin(pi k/N))^4 / l^3
    on the normal part; tension T+ (2 sin(pi k/N))^2 / l on the normal part."""
    k = np.arange(N // 2 + 1)
    sk = np.sin(np.pi * k / N)
    ck = np.cos(np.pi * k / N)
    dphi = 2.0 * np.pi / N
    a = 2.0 * math.sin(0.5 * dphi) * ck
    b = 2j * math.cos(0.5 * dphi) * sk
    w2 = 4.0 * sk * sk
    h_nn = k_s * a * a + kappa * w2 * w2 / l**3 + max(tension, 0.0) * w2 / l
    h_nt = k_s * np.conj(a) * b
    h_tt = k_s * np.abs(b) ** 2
    return h_nn.astype(complex), h_nt, h_tt.astype(complex)


@dataclass
class MobilitySymbol:
    """The IB mobility as Hermitian 2 x 2 blocks over (normal, tangential) in the local-frame
    Lagrangian Fourier basis, k = 0..N/2: c[0] = mu_nn, c[1] = mu_nt, c[2] = mu_tn, c[3] = mu_tt
    (complex; exact for a rotation-invariant operator such as a circle's), measured on the
    set-up shape and kept positive definite (eigenvalues floored at `floor` x the median
    diagonal: the normal k = 0 mode, a change of area, has ~0 mobility)."""

    c: np.ndarray
    probes: np.ndarray

    @property
    def mu(self) -> np.ndarray:
        """The diagonal (mu_nn, mu_tt), real."""
        return np.vstack([self.c[0].real, self.c[3].real])


def measure_mobility_symbol(
    X: np.ndarray,
    Y: np.ndarray,
    apply_mobility,  # noqa: ANN001  (X, Y, FX, FY) -> (UX, UY)
    n_probe: int = 48,
    floor: float = 1e-3,
) -> MobilitySymbol:
    """Measure the 2 x 2 blocks by applying the IB mobility to the cos and sin modes of normal
    and tangential unit nodal forces at n_probe wavenumbers (log-spaced; all of 0..N/2 when
    there are fewer) and projecting the velocities back on the four modes; for an input of
    complex amplitude w e^{i theta k} the block maps (w_n, w_t) to the output amplitudes, so
    mu_ab = (1/2) [P(a cos -> b cos) + P(a sin -> b sin) + i (P(a sin -> b cos) - P(a cos ->
    b sin))] with P the projection coefficients; then symmetrized (M is symmetric), the
    diagonal interpolated linearly in log k between probes and the off-diagonal as a fraction
    of sqrt(mu_nn mu_tt) (docs/ibcheck.md 3b). Costs 4 n_probe mobility solves."""
    N = X.size
    kmax = N // 2
    if kmax + 1 <= n_probe:
        ks = np.arange(kmax + 1)
    else:
        ks = np.unique(
            np.concatenate([np.arange(4), np.round(np.geomspace(4, kmax, n_probe - 4)).astype(int)])
        )
    c, s = frame(X, Y)
    frames = ((s, -c), (c, s))  # normal, tangent
    j = np.arange(N)
    meas = np.zeros((4, ks.size), dtype=complex)
    for a, k in enumerate(ks):
        basis = {}
        for comp, (ux, uy) in enumerate(frames):
            for trig, name in ((np.cos, "c"), (np.sin, "s")):
                f = trig(2.0 * np.pi * k * j / N)
                basis[(comp, name)] = (f * ux, f * uy, float(np.dot(f, f)))
        out = {}
        for key, (FX, FY, nn) in basis.items():
            if nn < 1e-12:
                continue
            out[key] = apply_mobility(X, Y, FX, FY)

        def P(src, dst, out=out, basis=basis):  # noqa: ANN001, ANN202
            if src not in out or basis[dst][2] < 1e-12:
                return 0.0
            UX, UY = out[src]
            BX, BY, nn = basis[dst]
            return float(np.dot(BX, UX) + np.dot(BY, UY)) / nn

        for ia in range(2):
            for ib in range(2):
                re = P((ia, "c"), (ib, "c")) + P((ia, "s"), (ib, "s"))
                im = P((ia, "s"), (ib, "c")) - P((ia, "c"), (ib, "s"))
                if k == 0 or (N % 2 == 0 and k == kmax):  # a real mode: cos only
                    re, im = 2.0 * P((ia, "c"), (ib, "c")), 0.0
                # block entry [ib, ia]: input a -> output b
                meas[2 * ib + ia, a] = 0.5 * (re + 1j * im)
    # Hermitian part: mu_nt = conj(mu_tn)
    nt = 0.5 * (meas[1] + np.conj(meas[2]))
    dn, dt_ = meas[0].real, meas[3].real
    kk = np.arange(kmax + 1)
    lk = np.log(np.maximum(ks, 0.5))
    lkk = np.log(np.maximum(kk, 0.5))
    blocks = np.zeros((4, kmax + 1), dtype=complex)
    diag = []
    for v in (dn, dt_):
        d = np.exp(np.interp(lkk, lk, np.log(np.maximum(v, 1e-300))))
        diag.append(d)
    med = float(np.median(np.concatenate(diag)))
    fl = floor * med
    d0 = np.maximum(diag[0], fl)
    d1 = np.maximum(diag[1], fl)
    rho = nt / np.sqrt(np.maximum(dn, fl) * np.maximum(dt_, fl))
    rr = np.interp(lkk, lk, rho.real) + 1j * np.interp(lkk, lk, rho.imag)
    mag = np.abs(rr)
    rr = np.where(mag > 0.95, rr * 0.95 / np.maximum(mag, 1e-300), rr)  # keep it positive definite
    off = rr * np.sqrt(d0 * d1)
    blocks[0], blocks[1], blocks[2], blocks[3] = d0, off, np.conj(off), d1
    return MobilitySymbol(c=blocks, probes=np.vstack([ks, meas]))


def node_curvature(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """kappa_i = theta_i / l_i: the turning angle at node i over the mean length of its two
    edges (the discrete curvature of the bending energy, docs/ibcheck.md 2)."""
    ex, ey = np.roll(X, -1) - X, np.roll(Y, -1) - Y
    a = np.arctan2(ey, ex)
    th = np.angle(np.exp(1j * (a - np.roll(a, 1))))
    le = np.hypot(ex, ey)
    return th / (0.5 * (le + np.roll(le, 1)))


def curvature_change(X: np.ndarray, Y: np.ndarray, ref: np.ndarray, h: float) -> float:
    """The refresh criterion of the mobility symbol (docs/ibcheck.md 3b): h max_i |kappa_i -
    kappa_ref,i|, the largest change of the nodes' curvature since the symbol was measured, on
    the grid scale h (invariant under translation and rotation, which the local-frame symbol
    does not see)."""
    return float(h * np.max(np.abs(node_curvature(X, Y) - ref)))


def _inv2(b: np.ndarray) -> np.ndarray:
    """Inverse of per-k 2 x 2 blocks stored as (b00, b01, b10, b11)."""
    det = b[0] * b[3] - b[1] * b[2]
    return np.array([b[3] / det, -b[1] / det, -b[2] / det, b[0] / det])


class StageSolver:
    """Solves (I + g C H_+(X)) k = b for the stage vectors of the W-method (module docstring).

    `prepare(X, Y, g)` fixes the frame, H_+ and the preconditioner at X for one step;
    `solve(bx, by)` returns k. rtol: PCG relative residual in the C^{-1} norm; max_iter caps it
    (the count of the last solve is in `last_iters`). mode="diag" skips PCG and applies the
    preconditioner only (the pure small-scale decomposition)."""

    def __init__(
        self,
        mob: MobilitySymbol,
        dL: float,
        k_s: float,
        kappa: float,
        rtol: float = 1e-8,
        max_iter: int = 200,
        mode: str = "pcg",
    ) -> None:
        if mode not in ("pcg", "diag"):
            raise ValueError(f"mode must be 'pcg' or 'diag', got {mode!r}")
        self.mob, self.dL, self.k_s, self.kappa = mob, dL, k_s, kappa
        self.rtol, self.max_iter, self.mode = rtol, max_iter, mode
        self.inv_c = _inv2(mob.c)
        self.last_iters = 0
        self.total_iters = 0
        self.n_solves = 0
        self.failures = 0

    # ---- the operators --------------------------------------------------------------------
    def _blocks(self, VX: np.ndarray, VY: np.ndarray, p: np.ndarray) -> tuple:
        """Apply per-k 2 x 2 blocks p (local frame, Lagrangian Fourier) to a nodal vector."""
        N = VX.size
        W = np.empty((2, N))
        to_frame(self.c, self.s, VX, VY, W)
        Wh = sfft.rfft(W, axis=1)
        Oh = np.empty_like(Wh)
        Oh[0] = p[0] * Wh[0] + p[1] * Wh[1]
        Oh[1] = p[2] * Wh[0] + p[3] * Wh[1]
        W = sfft.irfft(Oh, n=N, axis=1)
        OX, OY = np.empty(N), np.empty(N)
        from_frame(self.c, self.s, W, OX, OY)
        return OX, OY

    def prepare(self, X: np.ndarray, Y: np.ndarray, g: float) -> None:
        self.X, self.Y, self.g = X, Y, g
        self.c, self.s = frame(X, Y)
        self.edges = _edge_terms(X, Y, True)
        le = np.hypot(np.roll(X, -1) - X, np.roll(Y, -1) - Y)
        lbar = float(le.mean())
        ten = self.k_s * (lbar - self.dL)
        h_nn, h_nt, h_tt = stiffness_blocks(X.size, lbar, self.k_s, self.kappa, ten)
        # preconditioner: the inverse of the 2 x 2 blocks C^{-1} + g H_circ per k
        ic = self.inv_c
        self.pre = _inv2(
            np.array(
                [ic[0] + g * h_nn, ic[1] + g * h_nt, ic[2] + g * np.conj(h_nt), ic[3] + g * h_tt]
            )
        )
        self.HX, self.HY = np.empty(X.size), np.empty(X.size)

    def _precondition(self, VX: np.ndarray, VY: np.ndarray) -> tuple:
        return self._blocks(VX, VY, self.pre)

    def _A(self, VX: np.ndarray, VY: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        AX, AY = self._blocks(VX, VY, self.inv_c)
        ex, ey, le = self.edges
        hessian_plus(ex, ey, le, VX, VY, self.dL, self.k_s, self.kappa, self.HX, self.HY)
        return AX + self.g * self.HX, AY + self.g * self.HY

    def solve(
        self, bx: np.ndarray, by: np.ndarray, rtol: float | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """k with (I + g C H_+) k = b (relative tolerance rtol, default self.rtol)."""
        rtol = self.rtol if rtol is None else rtol
        rx, ry = self._blocks(bx, by, self.inv_c)  # right-hand side C^{-1} b
        kx, ky = self._precondition(rx, ry)  # initial guess: the preconditioned rhs
        self.rz_rhs = float(np.dot(rx, kx) + np.dot(ry, ky))
        self.n_solves += 1
        if self.mode == "diag":
            self.last_iters = 0
            return kx, ky
        ax, ay = self._A(kx, ky)
        rx, ry = rx - ax, ry - ay
        zx, zy = self._precondition(rx, ry)
        px, py = zx.copy(), zy.copy()
        rz = float(np.dot(rx, zx) + np.dot(ry, zy))
        # stop when the preconditioned residual norm sqrt(r.Pr) is rtol times that of the
        # right-hand side C^{-1} b (P ~ A^{-1}: an energy-norm measure of the error in k)
        ref = rtol**2 * self.rz_rhs + 1e-300
        it = 0
        while it < self.max_iter:
            if rz <= ref:
                break
            qx, qy = self._A(px, py)
            alpha = rz / float(np.dot(px, qx) + np.dot(py, qy))
            kx += alpha * px
            ky += alpha * py
            rx -= alpha * qx
            ry -= alpha * qy
            zx, zy = self._precondition(rx, ry)
            rz_new = float(np.dot(rx, zx) + np.dot(ry, zy))
            beta = rz_new / rz
            rz = rz_new
            px = zx + beta * px
            py = zy + beta * py
            it += 1
        if it >= self.max_iter:
            self.failures += 1
        self.last_iters = it
        self.total_iters += it
        return kx, ky

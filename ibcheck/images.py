"""Periodic-image correction of the FFT Stokes solver (docs/ibcheck.md 10).

The periodic solver (ibcheck/fluid.py) gives node velocities U = sum_k G_per(X - X_k) F_k
(regularized by the kernel). In free space the same forces give sum_k G_free(X - X_k) F_k. The
difference H = G_per - G_free is the field of the periodic images (plus the k = 0 background
that the FFT solver removes); it is smooth within a distance L of the origin, so

    U_free(X_i) = U_per(X_i) - sum_k H(X_i - X_k) F_k,

and with H replaced by its Taylor polynomial about 0 (even degrees 2..P; odd degrees vanish
because H is even, degree 0 multiplies the zero net force) the sum is a polynomial in X_i whose
coefficients are force moments sum_k F_k (X_k - c)^gamma: O(N P^2) per call.

* `image_setup(box, eta, degree)` -> `ImageSetup`: once per run. The Taylor coefficients of H
  in the unit box come from the lattice sum in Fourier space minus the free-space integral
  (docs/ibcheck.md 10.2): d^alpha H_ij(0) = sum'_k (ik)^alpha P_ij(k) g(k) / (eta k^2) -
  int (ik)^alpha P_ij(k) g(k) / (eta k^2) d^2k / (2 pi)^2 with a Gaussian g(k) = exp(-s^2 k^2/4)
  and k = 0 excluded exactly as in the FFT solver, Richardson-extrapolated in s^2. They scale
  as L^-|alpha| with the box side L.
* `correction(X, Y, FX, FY, setup)` -> (UX, UY): -sum_k H_P(X_i - X_k) F_k at the nodes.
* `FreeSpaceStokes`: the free-space reference (docs/ibcheck.md 10.3), Hockney-Eastwood: the
  force density zero-padded to a 2n x 2n grid and convolved with the free-space grid Green's
  function of the same spectral symbol, obtained from periodic boxes K L and 2 K L by
  Richardson extrapolation in (1/K)^2 (the image field of a box K L is H_1(x / (K L))).
  About 4x the cost of the periodic solve.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numba import njit
from scipy import fft as sfft

from ibcheck.kernel import phi4

IMAGE_MODES = ("periodic", "corrected", "free")


def _monomials(degree: int) -> list[tuple[int, int]]:
    """All (a, b) with a + b <= degree, ordered by total degree."""
    return [(a, p - a) for p in range(degree + 1) for a in range(p, -1, -1)]


def _lattice_derivatives(degree: int, s: float, nmax: int) -> dict[tuple[int, int], np.ndarray]:
    """d_x^a d_y^b (H * g_s)_ij(0) in the unit box (eta = 1) for a + b even in [2, degree],
    as 2 x 2 arrays: Fourier lattice sum (k = 2 pi n, n != 0) minus the free-space integral,
    both with the Gaussian g_s(k) = exp(-s^2 k^2 / 4) (docs/ibcheck.md 10.2)."""
    n = np.arange(-nmax, nmax + 1, dtype=float)
    KX, KY = np.meshgrid(2 * math.pi * n, 2 * math.pi * n, indexing="ij")
    k2 = KX**2 + KY**2
    k2[nmax, nmax] = 1.0
    gk = np.exp(-0.25 * s * s * k2) / k2
    gk[nmax, nmax] = 0.0  # the FFT solver's k = 0 exclusion
    P = [[1.0 - KX * KX / k2, -KX * KY / k2], [-KX * KY / k2, 1.0 - KY * KY / k2]]
    th = 2 * math.pi * np.arange(256) / 256
    cx, cy = np.cos(th), np.sin(th)
    Pa = [[1.0 - cx * cx, -cx * cy], [-cx * cy, 1.0 - cy * cy]]
    out = {}
    for a, b in _monomials(degree):
        p = a + b
        if p < 2 or p % 2:
            continue
        sign = (-1.0) ** (p // 2)  # (i k)^alpha for |alpha| even
        mono = KX**a * KY**b * gk
        # radial int_0^inf k^(p-1) exp(-s^2 k^2/4) dk = 2^(p-1) Gamma(p/2) / s^p
        rad = 2.0 ** (p - 1) * math.gamma(p / 2) / s**p / (4 * math.pi**2)
        ang = cx**a * cy**b
        d = np.empty((2, 2))
        for i in range(2):
            for j in range(2):
                lattice = float(np.sum(mono * P[i][j]))
                integral = rad * float(np.mean(ang * Pa[i][j])) * 2 * math.pi
                d[i, j] = sign * (lattice - integral)
        out[(a, b)] = d
    return out


@lru_cache(maxsize=8)
def unit_taylor_coefficients(degree: int = 8) -> dict[tuple[int, int], np.ndarray]:
    """Taylor coefficients c_ab = d_x^a d_y^b H(0) / (a! b!) (2 x 2 arrays) of the image field
    H = G_per - G_free of the unit periodic box, eta = 1, a + b even in [2, degree]
    (docs/ibcheck.md 10.2). For a box of side L and viscosity eta divide by eta L^(a+b).
    Gaussian widths s = 1/24 and 1/(24 sqrt 2), Richardson in s^2 (the Gaussian smooths H by
    exp(s^2 lap / 4), so the s-dependence is s^2 d^alpha lap H / 4 + O(s^4))."""
    if int(degree) != degree or degree not in (2, 4, 6, 8):
        # degree 10 loses digits to the cancellation of sum and integral (~ s^-10)
        raise ValueError(f"degree must be 2, 4, 6 or 8, got {degree!r}")
    s1 = 1.0 / 24.0
    d1 = _lattice_derivatives(degree, s1, 160)
    d2 = _lattice_derivatives(degree, s1 / math.sqrt(2.0), 224)
    return {
        ab: (2.0 * d2[ab] - d1[ab]) / (math.factorial(ab[0]) * math.factorial(ab[1])) for ab in d1
    }


@dataclass(frozen=True)
class ImageSetup:
    """Once-per-run data of the image correction (docs/ibcheck.md 10): box side L, viscosity,
    Taylor degree, monomial exponents (ea, eb) and the linear map W from the force moments
    sum_k F_jk ((X_k - c)/L)^gamma to the velocity polynomial coefficients (factor -1/eta
    included)."""

    box: float
    eta: float
    degree: int
    ea: np.ndarray
    eb: np.ndarray
    W: np.ndarray


def image_setup(box: float, eta: float = 1.0, degree: int = 8) -> ImageSetup:
    """Build the ImageSetup for a periodic box of side `box` (in R0) and viscosity `eta`.
    degree: highest (even) Taylor degree of the image field kept (2: the stresslet's uniform
    image strain; 4, 6, 8 the next orders, docs/ibcheck.md 10.1; default 8: within 1 % of the
    free-space reference at box 4, 0.1 % at box 6)."""
    box, eta = float(box), float(eta)
    if not (math.isfinite(box) and box > 0):
        raise ValueError(f"box must be finite and > 0, got {box!r}")
    if not (math.isfinite(eta) and eta > 0):
        raise ValueError(f"eta must be finite and > 0, got {eta!r}")
    c = unit_taylor_coefficients(degree)
    mons = _monomials(degree)
    index = {m: q for q, m in enumerate(mons)}
    nm = len(mons)
    W = np.zeros((2 * nm, 2 * nm))
    # sum_k H(x - y_k) F_k with H(z) = sum_alpha c_alpha z^alpha and
    # (x - y)^alpha = sum_{beta + gamma = alpha} binom(alpha, beta) x^beta (-y)^gamma
    for alpha, ca in c.items():
        for bx in range(alpha[0] + 1):
            for by in range(alpha[1] + 1):
                beta, gamma = (bx, by), (alpha[0] - bx, alpha[1] - by)
                w = math.comb(alpha[0], bx) * math.comb(alpha[1], by) * (-1.0) ** sum(gamma)
                for i in range(2):
                    for j in range(2):
                        W[i * nm + index[beta], j * nm + index[gamma]] -= w * ca[i, j] / eta
    ea = np.array([m[0] for m in mons], dtype=np.int64)
    eb = np.array([m[1] for m in mons], dtype=np.int64)
    return ImageSetup(box=box, eta=eta, degree=int(degree), ea=ea, eb=eb, W=W)


@njit(cache=True)
def _correction_kernel(X, Y, FX, FY, L, W, ea, eb, P):  # noqa: ANN001, ANN202
    N = X.shape[0]
    nm = ea.shape[0]
    cx = 0.0
    cy = 0.0
    for k in range(N):
        cx += X[k]
        cy += Y[k]
    cx /= N
    cy /= N
    xs = (X - cx) / L
    ys = (Y - cy) / L
    mom = np.zeros(2 * nm)
    px = np.empty(P + 1)
    py = np.empty(P + 1)
    for k in range(N):
        px[0] = 1.0
        py[0] = 1.0
        for p in range(1, P + 1):
            px[p] = px[p - 1] * xs[k]
            py[p] = py[p - 1] * ys[k]
        for q in range(nm):
            v = px[ea[q]] * py[eb[q]]
            mom[q] += v * FX[k]
            mom[nm + q] += v * FY[k]
    B = np.zeros(2 * nm)
    for r in range(2 * nm):
        acc = 0.0
        for q in range(2 * nm):
            acc += W[r, q] * mom[q]
        B[r] = acc
    UX = np.empty(N)
    UY = np.empty(N)
    for k in range(N):
        px[0] = 1.0
        py[0] = 1.0
        for p in range(1, P + 1):
            px[p] = px[p - 1] * xs[k]
            py[p] = py[p - 1] * ys[k]
        ux = 0.0
        uy = 0.0
        for q in range(nm):
            v = px[ea[q]] * py[eb[q]]
            ux += B[q] * v
            uy += B[nm + q] * v
        UX[k] = ux
        UY[k] = uy
    return UX, UY


def correction(
    X: np.ndarray, Y: np.ndarray, FX: np.ndarray, FY: np.ndarray, setup: ImageSetup
) -> tuple[np.ndarray, np.ndarray]:
    """Velocity to add at the nodes (X, Y) to turn the periodic-box velocity of the nodal forces
    (FX, FY) into the free-space one: -sum_k H_P(X_i - X_k) F_k, H_P the Taylor polynomial of
    the image field (docs/ibcheck.md 10.1). Pure function; O(N) moments and evaluation about
    the node mean. F are the nodal forces that were spread (force, not density)."""
    a = [np.ascontiguousarray(v, dtype=np.float64) for v in (X, Y, FX, FY)]
    return _correction_kernel(*a, setup.box, setup.W, setup.ea, setup.eb, setup.degree)


class FreeSpaceStokes:
    """Free-space Stokes solve on the n x n grid of side L by zero padding to 2n x 2n
    (Hockney-Eastwood; docs/ibcheck.md 10.3). The grid Green's function is the free-space
    limit of the periodic solver's spectral one, (4 g_{2K} - g_K) / 3 with g_K the periodic
    response in a box K L at the same h (its image part is O((x / K L)^2) at leading order, so
    the extrapolation leaves O((x / K L)^4); an additive constant is irrelevant because the
    spread force sums to zero). The force must sit inside the n x n window (no wrap)."""

    def __init__(self, n: int, L: float, eta: float = 1.0, K: int = 4, workers: int = 1) -> None:
        if int(K) != K or K < 2:
            raise ValueError(f"K must be an integer >= 2, got {K!r}")
        self.n, self.L, self.eta, self.workers = int(n), float(L), float(eta), int(workers)
        self.h = self.L / self.n
        gK = self._periodic_green(int(K))
        g2K = self._periodic_green(2 * int(K))
        g = (4.0 * g2K - gK) / 3.0
        m = 2 * self.n
        self.ghat = sfft.rfft2(g, axes=(-2, -1), workers=self.workers) * self.h**2
        self.m = m

    def _periodic_green(self, K: int) -> np.ndarray:
        """Velocity (xx, xy, yy) at lags -n..n-1 (stored mod 2n) of a unit point force in the
        periodic box K L (same h), from the spectral symbol P / (eta k^2), k = 0 dropped."""
        M = K * self.n
        kx = 2 * math.pi * np.fft.fftfreq(M, d=self.h)
        ky = 2 * math.pi * np.fft.rfftfreq(M, d=self.h)
        KX, KY = np.meshgrid(kx, ky, indexing="ij")
        k2 = KX**2 + KY**2
        k2[0, 0] = 1.0
        inv = 1.0 / (self.eta * k2)
        inv[0, 0] = 0.0
        sym = np.stack([(1 - KX * KX / k2) * inv, -KX * KY / k2 * inv, (1 - KY * KY / k2) * inv])
        g = sfft.irfft2(sym, s=(M, M), axes=(-2, -1), workers=self.workers) / self.h**2
        n = self.n
        lags = np.r_[0:n, M - n : M]  # lags 0..n-1 and -n..-1, i.e. stored mod 2n
        return g[:, lags][:, :, lags]

    def solve(self, f: np.ndarray) -> np.ndarray:
        """Free-space velocity on the n x n grid for the force density f (2, n, n)."""
        n, m = self.n, self.m
        fp = np.zeros((2, m, m))
        fp[:, :n, :n] = f
        fh = sfft.rfft2(fp, axes=(-2, -1), workers=self.workers)
        gx, gxy, gy = self.ghat
        uh = np.stack([gx * fh[0] + gxy * fh[1], gxy * fh[0] + gy * fh[1]])
        u = sfft.irfft2(uh, s=(m, m), axes=(-2, -1), workers=self.workers)
        return u[:, :n, :n]


# --------------------------------------------------------------------------------------------
# The image correction with thermal noise (docs/ibcheck.md 10.8)
# --------------------------------------------------------------------------------------------
def _smooth_step(t: np.ndarray) -> np.ndarray:
    """C-infinity step: 0 for t <= 0, 1 for t >= 1."""
    t = np.clip(t, 0.0, 1.0)
    a = np.where(t > 0, np.exp(-1.0 / np.maximum(t, 1e-300)), 0.0)
    b = np.where(t < 1, np.exp(-1.0 / np.maximum(1.0 - t, 1e-300)), 0.0)
    return a / (a + b)


@njit(cache=True)
def _interp_fields(U: np.ndarray, X: np.ndarray, Y: np.ndarray, h: float) -> np.ndarray:
    """J U_q at the nodes for r real grid fields U (r, 2, n, n): out (r, 2, N)."""
    r, _, n, _ = U.shape
    N = X.shape[0]
    out = np.zeros((r, 2, N))
    wx = np.empty(4)
    wy = np.empty(4)
    for k in range(N):
        xh = X[k] / h
        yh = Y[k] / h
        i0 = int(math.floor(xh)) - 1
        j0 = int(math.floor(yh)) - 1
        for a in range(4):
            wx[a] = phi4(xh - (i0 + a))
            wy[a] = phi4(yh - (j0 + a))
        for a in range(4):
            i = (i0 + a) % n
            for b in range(4):
                j = (j0 + b) % n
                w = wx[a] * wy[b]
                for q in range(r):
                    out[q, 0, k] += U[q, 0, i, j] * w
                    out[q, 1, k] += U[q, 1, i, j] * w
    return out


class NoisyImageCorrection:
    """The periodic-image correction made fluctuation-dissipation consistent (docs/ibcheck.md
    10.8). The image field of the drift correction is a divergence-free polynomial, so its node
    matrix is K = B W B^T with B the node values of a basis of divergence-free polynomial
    fields (the curls of the stream-function monomials ((x - c)/rho)^a ((y - c)/rho)^b,
    1 <= a + b <= degree + 1) and W a constant matrix (fitted exactly, at set-up, to
    `correction` on a cloud of points). Each basis field is made a periodic, divergence-free grid
    field U_q = curl(w psi_q) with a smooth window w = 1 on the disc that holds the vesicle and
    its kernel support. Then with the grid noise u (covariance G, the unit of
    PeriodicStokes' draws), Y_q = G^{-1} U_q and Gamma = <U, Y> (grid inner products),

        u' = u - U C <Y, u>,   2 C - C Gamma C = W_g  (C = sum_j c_j (W_g Gamma)^{j-1} W_g,
                                                       c_j the series of 1 - sqrt(1 - x)),

    has covariance G - U W_g U^T exactly (W_g = h^2 W), so the node noise J u' has covariance
    (2 kT / dt) (M_per - K_J) with K_J = (J U) W_g (J U)^T / h^2, and the drift subtracts K_J F:
    drift mobility and noise covariance are the same matrix M_per - K_J, which equals the
    deterministic correction's M_per - K up to the kernel smoothing of the polynomial fields
    (measured; the smoothing docs/ibcheck.md 10.1 neglects). Needs the spectral radius of
    W_g Gamma below 1 (M_per - K_J positive in the window's metric): eigen-directions above
    MU_MAX are clipped to it in drift and noise alike (`clipped`, `clip_change`)."""

    MU_MAX = 0.9

    def __init__(self, fluid, setup: ImageSetup, X: np.ndarray, Y: np.ndarray,  # noqa: ANN001
                 degree: int | None = None) -> None:  # fmt: skip
        n, L, h = fluid.n, fluid.L, fluid.h
        self.fluid, self.setup = fluid, setup
        self.degree = int(setup.degree if degree is None else degree)
        self.n, self.L, self.h = n, L, h
        self.rebuilds = 0
        self._build(X, Y)
        self.c0 = self.c.copy()

    # ---- set-up -------------------------------------------------------------------------------
    def _build(self, X: np.ndarray, Y: np.ndarray, c: np.ndarray | None = None) -> None:
        n, L, h = self.n, self.L, self.h
        if c is None:
            c = np.array([float(np.mean(X)), float(np.mean(Y))])
        rmax = float(np.max(np.hypot(X - c[0], Y - c[1])))
        r1 = rmax + 4.0 * h  # the kernel's reach (2 h) and 2 h of drift before a rebuild
        r2 = 0.5 * L - h
        if r2 < r1 + 3.0 * h:
            raise ValueError(
                f"box = {L}: the noisy image correction needs its window radius {r1:.3g} "
                f"(vesicle + 4 h) + 3 h below L/2 - h = {r2:.3g}: use a larger box"
            )
        self.c, self.r1, self.r2, self.rho = c, r1, r2, r1
        g = np.arange(n) * h
        dx = (g - c[0] + 0.5 * L) % L - 0.5 * L
        dy = (g - c[1] + 0.5 * L) % L - 0.5 * L
        DX, DY = np.meshgrid(dx, dy, indexing="ij")
        w = 1.0 - _smooth_step((np.hypot(DX, DY) - r1) / (r2 - r1))
        # stream-function monomials of degree 2..degree+1 (velocity degree 1..degree); the
        # translations (psi = x, y) are fitted below but not carried: shape-irrelevant
        mons_all = [(a, p - a) for p in range(1, self.degree + 2) for a in range(p, -1, -1)]
        mons = mons_all[2:]
        self.mons = mons_all
        fl = self.fluid
        kx = 2.0 * math.pi * np.fft.fftfreq(n, d=h)
        ky = 2.0 * math.pi * np.fft.rfftfreq(n, d=h)
        KX, KY = np.meshgrid(kx, ky, indexing="ij")
        k2 = KX**2 + KY**2
        xr, yr = DX / self.rho, DY / self.rho
        r = len(mons)
        U = np.empty((r, 2, n, n))
        Uh = np.empty((r, 2, n, fl.m), dtype=complex)
        for q, (a, b) in enumerate(mons):
            ph = fl.fft(w * xr**a * yr**b)
            uh = np.stack([1j * KY * ph, -1j * KX * ph])  # curl psi = (d_y psi, -d_x psi)
            if n % 2 == 0:  # the Nyquist lines carry no derivative
                uh[:, n // 2, :] = 0.0
                uh[:, :, -1] = 0.0
            Uh[q] = uh
            U[q] = fl.ifft(uh)
        Yh = Uh * (fl.eta * k2)[None, None]  # G^{-1} of a divergence-free field: eta k^2
        wt = np.full(fl.m, 2.0)
        wt[0] = 1.0
        if n % 2 == 0:
            wt[-1] = 1.0
        self._wt = wt / (n * n)  # Parseval for rfft2: <a, b>_grid = sum wt Re(conj(a) b)
        self.U, self.Uh, self.Yh = U, Uh, Yh
        self._prepare_filter()
        Gam = np.einsum("paij,qaij,j->pq", Yh.conj(), Uh, self._wt).real
        self.Gamma = 0.5 * (Gam + Gam.T)
        # W: K = B W B^T on a cloud of points inside the window's flat part
        rng = np.random.default_rng(0)
        P = 400
        rad = (0.5 + 0.5 * rng.random(P)) * rmax
        ang = 2 * math.pi * rng.random(P)
        px, py = c[0] + rad * np.cos(ang), c[1] + rad * np.sin(ang)
        B = self._poly_fields(px, py)  # (2P, r + 2), translations first
        Kp = np.empty((2 * P, 2 * P))
        for j in range(2 * P):
            e = np.zeros(2 * P)
            e[j] = 1.0
            ux, uy = correction(px, py, e[:P].copy(), e[P:].copy(), self.setup)
            Kp[:, j] = -np.r_[ux, uy]
        Kp = 0.5 * (Kp + Kp.T)
        Bp = np.linalg.pinv(B, rcond=1e-12)
        W = Bp @ Kp @ Bp.T
        W = 0.5 * (W + W.T)
        self.fit_residual = float(np.max(np.abs(B @ W @ B.T - Kp)) / np.max(np.abs(Kp)))
        self.mons = mons
        # K = B W B^T; its translation rows and columns (a uniform image velocity, and the
        # response to a net force, zero for membrane forces) move the vesicle, not its shape:
        # kept out of drift and noise, so both carry K_s = B_s W_ss B_s^T (docs/ibcheck.md 10.8)
        self.Wg = h * h * W[2:, 2:]
        # in the frame of Gamma^{1/2}: Wt = Gamma^{1/2} Wg Gamma^{1/2} = Z mu Z^T; the noise
        # needs mu < 1 (G - U Wg U^T >= 0); directions with mu > MU_MAX (images that speed
        # the shape up more than the window's metric allows, e.g. the 45-degree strain at box
        # 6) are clipped to MU_MAX in the drift and the noise alike, so the two stay one matrix
        g, Vg = np.linalg.eigh(self.Gamma)
        g = np.maximum(g, 1e-14 * g.max())
        sq, isq = (Vg * np.sqrt(g)) @ Vg.T, (Vg / np.sqrt(g)) @ Vg.T
        mu, Z = np.linalg.eigh(sq @ self.Wg @ sq)
        self.mu_raw = mu.copy()
        mu_c = np.minimum(mu, self.MU_MAX)
        self.clipped = int(np.sum(mu > self.MU_MAX))
        Wg_full = self.Wg
        self.Wg = isq @ ((Z * mu_c) @ Z.T) @ isq
        self.Wg = 0.5 * (self.Wg + self.Wg.T)
        self.clip_change = float(np.max(np.abs(self.Wg - Wg_full)) / np.max(np.abs(Wg_full)))
        C = isq @ ((Z * (mu_c / (1.0 + np.sqrt(1.0 - mu_c)))) @ Z.T) @ isq
        self.C = 0.5 * (C + C.T)
        self.spectral_radius = float(np.max(mu))
        R = 2 * self.C - self.C @ self.Gamma @ self.C - self.Wg
        self.noise_residual = float(np.max(np.abs(R)) / np.max(np.abs(self.Wg)))

    def _poly_fields(self, px: np.ndarray, py: np.ndarray) -> np.ndarray:
        """The divergence-free polynomial fields curl psi_q at points (2P, r), exact."""
        xr, yr = (px - self.c[0]) / self.rho, (py - self.c[1]) / self.rho
        cols = []
        for a, b in self.mons:
            # psi = xr^a yr^b: d_y psi = b xr^a yr^(b-1) / rho, d_x psi = a xr^(a-1) yr^b / rho
            uy_ = b * xr**a * yr ** max(b - 1, 0) / self.rho if b > 0 else 0.0 * xr
            ux_ = a * xr ** max(a - 1, 0) * yr**b / self.rho if a > 0 else 0.0 * xr
            cols.append(np.r_[uy_, -ux_])
        return np.array(cols).T

    def check(self, X: np.ndarray, Y: np.ndarray) -> bool:
        """Rebuild the window when a node has come within 2 h of the edge of its flat part or
        the node mean has moved by more than 2 h from its centre (the new centre: the first
        centre plus the nearest multiple of 2 h to the node mean's offset). True if rebuilt."""
        rr = float(np.max(np.hypot(X - self.c[0], Y - self.c[1])))
        m = np.array([float(np.mean(X)), float(np.mean(Y))])
        if rr > self.r1 - 2.0 * self.h or float(np.max(np.abs(m - self.c))) > 2.0 * self.h:
            step = 2.0 * self.h
            self._build(X, Y, self.c0 + step * np.round((m - self.c0) / step))
            self.rebuilds += 1
            return True
        return False

    # ---- per step -----------------------------------------------------------------------------
    def filter(self, wh: np.ndarray | None) -> np.ndarray | None:
        """u' = u - U C <Y, u> for a transformed noise field wh (2, n, n//2+1), any scale."""
        if wh is None:
            return None
        s = self._Yw @ wh.reshape(-1).view(np.float64)
        return wh - ((self.C @ s) @ self._Uf).reshape(wh.shape)

    def _prepare_filter(self) -> None:
        """Flattened forms of Y (weighted, conjugated into a real dot product) and U."""
        r = self.Yh.shape[0]
        Yw = self.Yh * self._wt[None, None, None, :]
        # Re(conj(y) w) = y.re w.re + y.im w.im over interleaved (re, im) float views
        self._Yw = np.ascontiguousarray(Yw.reshape(r, -1)).view(np.float64).copy()
        self._Uf = np.ascontiguousarray(self.Uh.reshape(r, -1))

    def drift(
        self, X: np.ndarray, Y: np.ndarray, FX: np.ndarray, FY: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """-K_J F = -(J U) W_g (J U)^T F / h^2 at the nodes."""
        JU = _interp_fields(self.U, np.ascontiguousarray(X), np.ascontiguousarray(Y), self.h)
        m = JU[:, 0] @ FX + JU[:, 1] @ FY
        v = (self.Wg @ m) / (self.h * self.h)
        return -(v @ JU[:, 0]), -(v @ JU[:, 1])

    def matrix(self, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
        """K_J (2N x 2N, unknowns (x_0.., y_0..)) at the nodes."""
        JU = _interp_fields(self.U, np.ascontiguousarray(X), np.ascontiguousarray(Y), self.h)
        B = np.concatenate([JU[:, 0].T, JU[:, 1].T])
        return B @ self.Wg @ B.T / (self.h * self.h)

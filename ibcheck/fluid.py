"""Steady Stokes flow in a periodic box, solved exactly per Fourier mode (docs/ibcheck.md 1).

-eta lap u + grad p = f, div u = 0 on the n x n periodic grid of side L gives, per mode,
u_hat(k) = P(k) f_hat(k) / (eta |k|^2), P = I - k k^T / |k|^2, u_hat(0) = 0
(spectral symbol; the net force on a closed vesicle is zero, so dropping k = 0 only removes a
uniform drift). This replaces the thesis's rho du/dt form (eq. 2.16-2.17): at its parameters
the inertial time is ~1/200 of tau (docs/model.md, "Immersed-boundary model").

Thermal velocity (docs/ibcheck.md 4). The overdamped immersed-boundary dynamics
dX = J G S F dt + sqrt(2 kT) (J G S)^{1/2} dB needs a random grid velocity u_th whose
interpolation J u_th has covariance 2 kT M / dt with M = J G S = h^2 S^T G S. Because
J = h^2 S^T, it suffices that u_th has covariance (2 kT / (h^2 dt)) G with G the grid Stokes
operator (symbol P / (eta k^2)). A real symmetric square root of G has symbol P / (sqrt(eta) |k|),
so u_th = sqrt(2 kT / (h^2 dt)) G^{1/2} xi, xi i.i.d. N(0, 1) per grid point and component.
This is the same field as the Stokes solve of sqrt(2 kT eta / (h^2 dt)) div W for a white
(non-symmetric) stress W (thesis eq. 2.12-2.14 with kT_2D = kT), and is what
Atzberger-Kramer-Peskin 2007 / Delong et al. 2014 prescribe in the overdamped limit.

Fast paths (docs/performance.md IB): `PeriodicStokes.velocity` fuses spread -> rfft2 -> G (+ a
transformed noise field) -> irfft2 -> interpolate, transforming along y only the x-rows the
nodes touch (equal to the unfused composition to round-off; bit for bit at even n, measured).
`noise_hat` / `thermal_increments` draw G^{1/2} xi_hat directly in Fourier space with the
distribution of rfft2 of white noise (Hermitian pairs on the ky = 0 and n/2 columns, real
self-conjugate entries) and the 2D rank-1 form of P: one scalar Gaussian per wave vector, no
forward FFT (docs/performance.md IB 2 derives it).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit
from scipy import fft as sfft

from ibcheck.kernel import _interpolate_rows, _spread_rows, _touched_rows

SQRT2 = math.sqrt(2.0)


@njit(cache=True)
def _apply_G_add(
    gxx: np.ndarray, gxy: np.ndarray, gyy: np.ndarray, fh: np.ndarray, wh: np.ndarray, add: bool
) -> None:
    """In place fh <- G fh (+ wh): the products of `PeriodicStokes.apply_G` in one pass."""
    n, m = gxx.shape
    for i in range(n):
        for j in range(m):
            a = fh[0, i, j]
            b = fh[1, i, j]
            x = gxx[i, j] * a + gxy[i, j] * b
            y = gxy[i, j] * a + gyy[i, j] * b
            if add:
                x += wh[0, i, j]
                y += wh[1, i, j]
            fh[0, i, j] = x
            fh[1, i, j] = y


@njit(cache=True)
def _rank1_fill(
    tx: np.ndarray,
    ty: np.ndarray,
    z1: np.ndarray,
    z2: np.ndarray,
    c1: float,
    c2: float,
    out1: np.ndarray,
    out2: np.ndarray,
    two: bool,
) -> None:
    """out1 = c1 (tx, ty) z1 and, if two, out2 = c2 (tx, ty) (z1 + z2), in one pass."""
    n, m = tx.shape
    for i in range(n):
        for j in range(m):
            a = z1[i, j]
            out1[0, i, j] = (c1 * tx[i, j]) * a
            out1[1, i, j] = (c1 * ty[i, j]) * a
            if two:
                b = a + z2[i, j]
                out2[0, i, j] = (c2 * tx[i, j]) * b
                out2[1, i, j] = (c2 * ty[i, j]) * b


@njit(cache=True)
def _fill_normals(rng: np.random.Generator, a: np.ndarray, b: np.ndarray) -> None:
    """Fill the flat float arrays a, then b, with standard normals from rng, in order: the
    values and the generator state of `rng.standard_normal(a.size)` followed by
    `rng.standard_normal(b.size)` (numba's Generator support runs numpy's own ziggurat on the
    same bit generator; checked bit for bit in tests/test_ib_fluid.py), several times faster
    here than the numpy call (docs/ibcheck.md 8b)."""
    for i in range(a.size):
        a[i] = rng.standard_normal()
    for i in range(b.size):
        b[i] = rng.standard_normal()


@njit(cache=True)
def _hermitian_fix(col: np.ndarray) -> None:
    """In place on a 1-D column over kx: self-conjugate entries (kx = 0, n/2) real, times
    sqrt(2); entry n - kx = conj(entry kx) (`PeriodicStokes._hermitian_column`)."""
    n = col.shape[0]
    col[0] = col[0].real * math.sqrt(2.0)
    if n % 2 == 0:
        col[n // 2] = col[n // 2].real * math.sqrt(2.0)
    for k in range(1, (n - 1) // 2 + 1):
        col[n - k] = np.conj(col[k])


@njit(cache=True)
def _draw_increments(
    rng: np.random.Generator,
    tx: np.ndarray,
    ty: np.ndarray,
    c1: float,
    w1: np.ndarray,
    w2: np.ndarray,
    cols: np.ndarray,
    col1: np.ndarray,
    col2: np.ndarray,
) -> None:
    """The normals of two unit series z1, z2 (Re, Im ~ N(0, 1) per entry, drawn in the order
    (Re z1, Im z1, Re z2, Im z2) entry by entry, row-major) and, in the same pass,
    w1 = c1 (tx, ty) z1, w2 = (c1 / 2) (tx, ty) (z1 + z2) (`PeriodicStokes.thermal_increments`).
    The self-conjugate columns listed in `cols` are not written: their raw series go to
    col1[q], col2[q] (q = position in cols) for the Hermitian fix-up in Python."""
    n, m = tx.shape
    c2 = 0.5 * c1
    for i in range(n):
        for j in range(m):
            a = complex(rng.standard_normal(), rng.standard_normal())
            b = complex(rng.standard_normal(), rng.standard_normal())
            q = -1
            for r in range(cols.size):
                if cols[r] == j:
                    q = r
            if q >= 0:
                col1[q, i] = a
                col2[q, i] = b
                continue
            s = a + b
            w1[0, i, j] = (c1 * tx[i, j]) * a
            w1[1, i, j] = (c1 * ty[i, j]) * a
            w2[0, i, j] = (c2 * tx[i, j]) * s
            w2[1, i, j] = (c2 * ty[i, j]) * s


class PeriodicStokes:
    """FFT Stokes solver on an n x n periodic grid of side L (viscosity eta).

    Arrays are shaped (2, n, n): component, x index, y index; grid point (i, j) is (i h, j h).
    """

    def __init__(self, n: int, L: float, eta: float = 1.0, workers: int = 1) -> None:
        self.n = int(n)
        self.L = float(L)
        self.h = self.L / self.n
        self.eta = float(eta)
        self.workers = int(workers)
        kx = 2.0 * math.pi * np.fft.fftfreq(self.n, d=self.h)
        ky = 2.0 * math.pi * np.fft.rfftfreq(self.n, d=self.h)
        KX, KY = np.meshgrid(kx, ky, indexing="ij")
        k2 = KX**2 + KY**2
        k2[0, 0] = 1.0
        inv = 1.0 / (self.eta * k2)
        inv[0, 0] = 0.0
        # symbol of G = P / (eta k^2), stored as its three independent entries
        self.gxx = (1.0 - KX * KX / k2) * inv
        self.gxy = (-KX * KY / k2) * inv
        self.gyy = (1.0 - KY * KY / k2) * inv
        # symbol of G^{1/2} = P / (sqrt(eta) |k|) (P^2 = P)
        sq = np.sqrt(inv)
        self.sxx = (1.0 - KX * KX / k2) * sq
        self.sxy = (-KX * KY / k2) * sq
        self.syy = (1.0 - KY * KY / k2) * sq
        self.m = self.n // 2 + 1
        # rank-1 factor of G^{1/2} = t t^T / (sqrt(eta) |k|), t = (-ky, kx) / |k| (P = t t^T in
        # 2D): tx = t_x / (sqrt(eta) |k|), ty likewise; on the ky = 0 column G^{1/2} =
        # diag(0, sq), written t = (0, 1) (t's sign flips with kx there, which would break the
        # Hermitian pairing of the column). docs/performance.md IB 2.
        kk = np.sqrt(k2)
        self._tx = (-KY / kk) * sq
        self._ty = (KX / kk) * sq
        self._tx[:, 0] = 0.0
        self._ty[:, 0] = sq[:, 0]
        # columns ky of the rfft layout that are their own conjugate (0, and n/2 for even n)
        self._cself = [0] + ([self.n // 2] if self.n % 2 == 0 else [])

    def fft(self, f: np.ndarray) -> np.ndarray:
        return sfft.rfft2(f, axes=(-2, -1), workers=self.workers)

    def ifft(self, fh: np.ndarray) -> np.ndarray:
        return sfft.irfft2(fh, s=(self.n, self.n), axes=(-2, -1), workers=self.workers)

    def apply_G(self, fh: np.ndarray) -> np.ndarray:
        """u_hat = P f_hat / (eta k^2) for a transformed force density fh (2, n, n//2+1)."""
        out = np.empty_like(fh)
        out[0] = self.gxx * fh[0] + self.gxy * fh[1]
        out[1] = self.gxy * fh[0] + self.gyy * fh[1]
        return out

    def apply_sqrtG(self, xh: np.ndarray) -> np.ndarray:
        """G^{1/2} applied to a transformed field (symbol P / (sqrt(eta) |k|))."""
        out = np.empty_like(xh)
        out[0] = self.sxx * xh[0] + self.sxy * xh[1]
        out[1] = self.sxy * xh[0] + self.syy * xh[1]
        return out

    def solve(self, f: np.ndarray) -> np.ndarray:
        """Velocity on the grid for the force density f (2, n, n)."""
        return self.ifft(self.apply_G(self.fft(f)))

    # -----------------------------------------------------------------------------------------
    # Fused deterministic (+ noise) velocity: J G S F (+ J w), docs/performance.md IB 1
    # -----------------------------------------------------------------------------------------
    def velocity(
        self,
        X: np.ndarray,
        Y: np.ndarray,
        FX: np.ndarray | None,
        FY: np.ndarray | None,
        wh: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Node velocities J ifft(G fft(S F) + wh) in one pass (docs/ibcheck.md 1-2).

        Equal to round-off to `interpolate(ifft(apply_G(fft(spread(X, Y, FX, FY))) + wh), X, Y)`
        (tested to 1e-12 relative). wh: an optional transformed grid velocity (2, n, n//2+1)
        added to G f_hat before the inverse transform (the thermal velocity of
        `thermal_increments`); FX = FY = None gives J ifft(wh) alone. Speed: the force is
        spread onto the x-rows its stencils touch only; the y-transforms run on those rows, the
        x-transforms on all n//2+1 columns; the symbol product and the noise add are one numba
        pass; scipy.fft with `self.workers` threads."""
        n, h = self.n, self.h
        X = np.ascontiguousarray(X, dtype=float)
        Y = np.ascontiguousarray(Y, dtype=float)
        if X.ndim != 1 or Y.shape != X.shape:
            raise ValueError(f"X, Y must be 1-D of equal length, got {X.shape} and {Y.shape}")
        if wh is not None and wh.shape != (2, n, self.m):
            raise ValueError(f"wh must have shape (2, {n}, {self.m}), got {wh.shape}")
        rows, rowmap = _touched_rows(X, n, h)
        if FX is None or FY is None:
            if wh is None:
                raise ValueError("velocity needs forces FX, FY or a transformed field wh")
            uh = np.array(wh, dtype=complex)
        else:
            FX = np.ascontiguousarray(FX, dtype=float)
            FY = np.ascontiguousarray(FY, dtype=float)
            if FX.shape != X.shape or FY.shape != X.shape:
                raise ValueError(f"FX, FY must have the shape of X {X.shape}")
            fc = _spread_rows(X, Y, FX, FY, n, h, rowmap, rows.size)
            ah = sfft.rfft(fc, axis=-1, workers=self.workers)
            # the spectrum in the kept workspace (transformed in place below): a fresh
            # (2, n, n//2+1) array costs its page faults every call (docs/ibcheck.md 8b)
            fh = self.workspace(((2, n, self.m), np.complex128))[0]
            fh.fill(0.0)
            fh[:, rows] = ah
            uh = sfft.fft(fh, axis=-2, workers=self.workers, overwrite_x=True)
            if wh is None:
                _apply_G_add(self.gxx, self.gxy, self.gyy, uh, uh, False)
            else:
                _apply_G_add(self.gxx, self.gxy, self.gyy, uh, wh, True)
        uh = sfft.ifft(uh, axis=-2, workers=self.workers, overwrite_x=True)
        uc = sfft.irfft(uh[:, rows], n=n, axis=-1, workers=self.workers)
        return _interpolate_rows(uc, X, Y, n, h, rowmap)

    # -----------------------------------------------------------------------------------------
    # Noise drawn in Fourier space, docs/performance.md IB 2
    # -----------------------------------------------------------------------------------------
    def _hermitian_column(self, col: np.ndarray) -> None:
        """In place: a column over kx whose entries have Re, Im ~ N(0, s^2 / 2) becomes the
        distribution of the 1-D FFT of real white noise: self-conjugate kx real with variance
        s^2, col[n - kx] = conj(col[kx])."""
        if col.ndim == 1:
            _hermitian_fix(col)
        else:
            for c in col:  # (2, n): the two components of white_hat
                _hermitian_fix(c)

    def white_hat(self, rng: np.random.Generator, scale: float = 1.0) -> np.ndarray:
        """scale * (a draw distributed exactly as rfft2 of real white noise xi (2, n, n),
        xi i.i.d. N(0, 1)), complex (2, n, n//2+1), without the transform: entries of the
        columns 0 < ky < n/2 have independent Re, Im ~ N(0, n^2/2); in the columns ky = 0 and
        ky = n/2 the entry kx is conj of n - kx and the self-conjugate kx = 0, n/2 are real
        with variance n^2. Uses 2 n (n + 2) normals."""
        _check_rng(rng)
        return self._white_from_normals(rng.standard_normal((2, self.n, self.m, 2)), scale)

    def _white_from_normals(self, g: np.ndarray, scale: float) -> np.ndarray:
        """`white_hat` as a linear map of the standard normals g (2, n, n//2+1, 2)."""
        z = np.ascontiguousarray(g, dtype=float).view(np.complex128)[..., 0]
        z *= scale * self.n / SQRT2
        for c in self._cself:
            self._hermitian_column(z[:, :, c])
        return z

    def noise_hat(
        self, rng: np.random.Generator, scale: float = 1.0, out: np.ndarray | None = None
    ) -> np.ndarray:
        """scale * (a draw distributed exactly as apply_sqrtG(fft(xi)), xi i.i.d. N(0, 1) real
        (2, n, n)), Hermitian-consistent (irfft2 of it round-trips), complex (2, n, n//2+1).

        In 2D P(k) = t t^T with t = (-ky, kx) / |k|, so G^{1/2} xi_hat = t (t . xi_hat) / (sqrt(eta)
        |k|) needs one scalar Gaussian per wave vector: n (n + 2) + n normals instead of 2 n^2
        and no forward FFT. On the ky = n/2 column the real inverse transform keeps only the
        Hermitian part of apply_sqrtG(xi_hat), i.e. applies diag(sxx, syy) there; the draw
        reproduces that (two scalar series on that column). docs/performance.md IB 2.
        From a numpy Generator the normals (the same values, in the same order) are drawn by
        `_fill_normals` into scratch arrays kept on this object; out: a complex C-contiguous
        array (2, n, n//2+1) to fill and return instead of a new one."""
        _check_rng(rng)
        if isinstance(rng, np.random.Generator):
            g, g2 = self._normals_scratch(1)
            _fill_normals(rng, g.reshape(-1), np.empty(0) if g2 is None else g2.reshape(-1))
            g, g2 = g[0], None if g2 is None else g2[0]
        else:  # a Brownian path: only rng.standard_normal(shape)
            g = rng.standard_normal((self.n, self.m, 2))
            g2 = rng.standard_normal((self.n, 2)) if self.n % 2 == 0 else None
        return self._noise_from_normals(g, g2, scale, out)

    def _noise_from_normals(
        self, g: np.ndarray, g2: np.ndarray | None, scale: float, out: np.ndarray | None = None
    ) -> np.ndarray:
        """`noise_hat` as a linear map of the standard normals g (n, n//2+1, 2) and, for even
        n, g2 (n, 2) (the second series of the ky = n/2 column). g, g2 are overwritten; out:
        as `noise_hat`'s."""
        z, zb = self._unit_series(g, g2)
        if out is None:
            out = np.empty((2, self.n, self.m), dtype=complex)
        else:
            out = _check_out((out,), self.n, self.m, 1)[0]
        c = scale * self.n / SQRT2
        _rank1_fill(self._tx, self._ty, z, z, c, 0.0, out, out, False)
        self._nyquist_column(out, z, zb, c)
        return out

    def _unit_series(
        self, g: np.ndarray, g2: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """Complex views z of g (n, m, 2) and zb of g2 (n, 2) with Re, Im ~ N(0, 1), made the
        distribution of rfft2 of white noise of variance 2 / n^2 per point on the columns ky = 0
        and n/2 (Hermitian in kx, self-conjugate entries real with variance 2), in place."""
        z = np.ascontiguousarray(g, dtype=float).view(np.complex128)[..., 0]
        self._hermitian_column(z[:, 0])
        zb = None
        if self.n % 2 == 0:
            self._hermitian_column(z[:, self.m - 1])
            zb = np.ascontiguousarray(g2, dtype=float).view(np.complex128)[:, 0]
            self._hermitian_column(zb)
        return z, zb

    def _nyquist_column(
        self, out: np.ndarray, za: np.ndarray, zb: np.ndarray | None, c: float
    ) -> None:
        """The ky = n/2 column (even n): diag(sxx, syy) c (za, zb), the full symbol at the
        self-conjugate corner kx = n/2 (the Hermitian part of apply_sqrtG there)."""
        if zb is None:
            return
        n, m = self.n, self.m
        za = za[:, m - 1] if za.ndim == 2 else za
        out[0, :, m - 1] = (c * self.sxx[:, m - 1]) * za
        out[1, :, m - 1] = (c * self.syy[:, m - 1]) * zb
        k = n // 2
        out[0, k, m - 1] = c * (self.sxx[k, m - 1] * za[k] + self.sxy[k, m - 1] * zb[k])
        out[1, k, m - 1] = c * (self.sxy[k, m - 1] * za[k] + self.syy[k, m - 1] * zb[k])

    def increments_hat(
        self,
        rng: np.random.Generator,
        kT: float,
        dt: float,
        substeps: int = 1,
        out: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """(w1, w2) with the distribution of `thermal_increments` (docs/ibcheck.md 4: w1 from
        the first half step's Brownian increment B1, w2 from B1 + B2 over the whole step), each
        half-step increment the sum of `substeps` finer ones (IBSettings.noise_substeps), from
        the normals of `rng.standard_normal(shape)` calls: two blocks of unit series
        (n, n//2+1, 2) per substep and, for even n, the second series of the ky = n/2 column
        (n, 2). So any
        object with that method (a Brownian-path object) can stand in for the Generator. The
        default draw of the explicit midpoint rule (IBSettings.noise_draw = "fourier",
        docs/ibcheck.md 4): 2 n (n + 2) (+ 2 n) normals per step and no forward FFT, where the
        grid draw needs 4 n^2 normals and two forward rfft2 of two components.
        From a numpy Generator the normals (the same values, in the same order) are drawn by
        `_fill_normals` into scratch arrays kept on this object. out: two complex C-contiguous
        arrays (2, n, n//2+1) to fill and return instead of new ones (the solver keeps them
        across steps: no page faults of fresh arrays; docs/performance.md IB 2)."""
        n, m, K = self.n, self.m, int(substeps)
        if isinstance(rng, np.random.Generator):
            g, gb = self._normals_scratch(2 * K)
            _fill_normals(rng, g.reshape(-1), np.empty(0) if gb is None else gb.reshape(-1))
        else:  # a Brownian path: only rng.standard_normal(shape)
            g = rng.standard_normal((2 * K, n, m, 2))
            gb = rng.standard_normal((2 * K, n, 2)) if n % 2 == 0 else None
        if K == 1:
            a1, a2 = g[0], g[1]
            b1, b2 = (None, None) if gb is None else (gb[0], gb[1])
        else:  # the sum of K unit series, rescaled to a unit series
            r = 1.0 / math.sqrt(K)
            a1, a2 = g[:K].sum(axis=0) * r, g[K:].sum(axis=0) * r
            b1, b2 = (
                (None, None) if gb is None else (gb[:K].sum(axis=0) * r, gb[K:].sum(axis=0) * r)
            )
        z1, zb1 = self._unit_series(a1, b1)
        z2, zb2 = self._unit_series(a2, b2)
        c1 = math.sqrt(2.0 * kT) / self.h * math.sqrt(2.0 / dt) * n / SQRT2
        if out is None:
            w1 = np.empty((2, n, m), dtype=complex)
            w2 = np.empty((2, n, m), dtype=complex)
        else:
            w1, w2 = _check_out(out, n, m)
        _rank1_fill(self._tx, self._ty, z1, z2, c1, 0.5 * c1, w1, w2, True)
        if zb1 is not None and zb2 is not None:
            self._nyquist_column(w1, z1, zb1, c1)
            self._nyquist_column(w2, z1[:, m - 1] + z2[:, m - 1], zb1 + zb2, 0.5 * c1)
        return w1, w2

    def workspace(self, *specs: tuple[tuple[int, ...], Any]) -> list[np.ndarray]:
        """Views of one kept scratch array, one per (shape, dtype) in `specs`, side by side.
        Every call hands out the same memory again: the step's large transient arrays (the
        unit normals of `increments_hat` / `noise_hat`, the white noise of the grid draw,
        `velocity`'s spectrum) are never live at the same time, so one workspace serves them
        all without the page faults of fresh arrays and without raising a step's peak memory
        (docs/ibcheck.md 8b). A caller must be done with its views before the next call."""
        sizes = [-(-int(np.prod(sh)) * np.dtype(dt).itemsize // 64) * 64 for sh, dt in specs]
        ws = getattr(self, "_ws", None)
        if ws is None or ws.size < sum(sizes):
            ws = self._ws = np.empty(sum(sizes), dtype=np.uint8)
        out, off = [], 0
        for (sh, dt), nb in zip(specs, sizes, strict=True):
            k = int(np.prod(sh)) * np.dtype(dt).itemsize
            out.append(ws[off : off + k].view(dt).reshape(sh))
            off += nb
        return out

    def _normals_scratch(self, c: int) -> tuple[np.ndarray, np.ndarray | None]:
        """Workspace views for the unit normals of c unit series (`noise_hat`: 1,
        `increments_hat` with K substeps: 2K): (c, n, m, 2) and, for even n, (c, n, 2)."""
        n, m = self.n, self.m
        if n % 2:
            return self.workspace(((c, n, m, 2), np.float64))[0], None
        g, gb = self.workspace(((c, n, m, 2), np.float64), ((c, n, 2), np.float64))
        return g, gb

    def thermal_increments(
        self,
        rng: np.random.Generator,
        kT: float,
        dt: float,
        out: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> tuple[np.ndarray | None, np.ndarray | None]:
        """Transformed thermal grid velocities (w1, w2) of one midpoint step, distributed as
        `ibcheck.solve._Stepper.noise` (docs/ibcheck.md 4): with B1, B2 the white-noise
        Brownian increments over the two half steps (variance dt/2 per grid point and
        component) and amp = sqrt(2 kT) / h,
        w1 = amp G^{1/2} fft(B1) / (dt/2) (first half step),
        w2 = amp G^{1/2} fft(B1 + B2) / dt (whole step).
        Drawn as w1 = a T z1, w2 = (a / 2) T (z1 + z2) with T the map of `noise_hat`, z1, z2
        independent unit series (2 (n (n + 2) + n) normals) and a = amp sqrt(2 / dt); the
        normals are drawn from `rng` inside the numba pass that forms w1, w2
        (`_draw_increments`; numba's Generator support gives numpy's own normals, 15 % faster
        here and without the intermediate arrays). Returns (None, None) for kT = 0.
        out: two complex C-contiguous arrays (2, n, n//2+1) to fill and return instead of new
        ones (a caller that keeps them across steps saves the page faults of fresh arrays, ~30 %
        of the call at n = 256, docs/performance.md IB 3)."""
        if not (math.isfinite(kT) and kT >= 0.0):
            raise ValueError(f"kT must be finite and >= 0, got {kT}")
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt must be finite and > 0, got {dt}")
        if kT == 0.0:
            return None, None
        _check_rng(rng)
        n, m = self.n, self.m
        even = n % 2 == 0
        if out is None:
            w1 = np.empty((2, n, m), dtype=complex)
            w2 = np.empty((2, n, m), dtype=complex)
        else:
            w1, w2 = _check_out(out, n, m)
        amp = math.sqrt(2.0 * kT) / self.h
        c1 = amp * math.sqrt(2.0 / dt) * n / SQRT2
        cols = np.array(self._cself, dtype=np.int64)
        col1 = np.empty((cols.size, n), dtype=complex)
        col2 = np.empty((cols.size, n), dtype=complex)
        _draw_increments(rng, self._tx, self._ty, c1, w1, w2, cols, col1, col2)
        # ky = 0 column: unit series made Hermitian (as `_unit_series`), factor (0, sq)
        self._hermitian_column(col1[0])
        self._hermitian_column(col2[0])
        for c, w, z in ((c1, w1, col1[0]), (0.5 * c1, w2, col1[0] + col2[0])):
            w[0, :, 0] = (c * self._tx[:, 0]) * z
            w[1, :, 0] = (c * self._ty[:, 0]) * z
        if even:  # ky = n/2 column: two series per increment, `_nyquist_column`
            za1, za2 = col1[1], col2[1]
            self._hermitian_column(za1)
            self._hermitian_column(za2)
            zb1 = rng.standard_normal((n, 2)).view(np.complex128)[:, 0]
            zb2 = rng.standard_normal((n, 2)).view(np.complex128)[:, 0]
            self._hermitian_column(zb1)
            self._hermitian_column(zb2)
            self._nyquist_column(w1, za1, zb1, c1)
            self._nyquist_column(w2, za1 + za2, zb1 + zb2, 0.5 * c1)
        return w1, w2


def _check_out(out: object, n: int, m: int, count: int = 2) -> tuple[np.ndarray, ...]:
    """The `out` argument of the noise draws: `count` C-contiguous complex128 arrays of shape
    (2, n, m) that do not overlap (ValueError otherwise)."""
    msg = f"out must be {count} C-contiguous complex128 arrays of shape (2, {n}, {m})"
    if not isinstance(out, tuple | list) or len(out) != count:
        raise ValueError(msg)
    for w in out:
        if (
            not isinstance(w, np.ndarray)
            or w.shape != (2, n, m)
            or w.dtype != np.complex128
            or not w.flags.c_contiguous
        ):
            raise ValueError(msg)
    if count == 2 and np.shares_memory(out[0], out[1]):
        raise ValueError("out: the two arrays must not overlap")
    return tuple(out)


def _check_rng(rng: object) -> None:
    # a Brownian path (ibcheck.brownian.VirtualBrownianTree: standard_normal draws its
    # increments over the step) stands for a Generator in the numpy draws
    if not isinstance(rng, np.random.Generator) and not getattr(rng, "brownian_path", False):
        raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")

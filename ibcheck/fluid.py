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
"""

from __future__ import annotations

import math

import numpy as np
from scipy import fft as sfft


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

"""Geometry of a closed curve of N nodes, spectral in the parameter (docs/bicheck.md 1).

The curve is X(alpha), alpha_j = 2 pi j / N, j = 0..N-1, stored as two real arrays (x, y);
derivatives in alpha are exact for its trigonometric interpolant (FFT, the Nyquist mode dropped
from odd derivatives). Orientation counter-clockwise; t = X_alpha / |X_alpha| the unit tangent,
n = (t_y, -t_x) the outward normal, H = (x_a y_aa - y_a x_aa) / |X_a|^3 the curvature (H = 1/R
on a circle: the sign convention of the thesis's eq. 3.5 and docs/model.md 3), so that
X_ss = -H n, t_s = -H n, n_s = H t.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.fft as sfft

from modes import geometry as mgeo

try:  # the kernel scipy.fft.rfft / irfft call, without their dispatch (~6 us a call)
    from scipy.fft._pocketfft import pypocketfft as _pfft
except ImportError:  # another scipy layout: the public functions (the same numbers)
    _pfft = None


def rfft_rows(f: np.ndarray) -> np.ndarray:
    """scipy.fft.rfft(f, axis=-1) of a real C-contiguous float64 array, bit for bit: the same
    pocketfft call with the arguments scipy passes (backward norm, one worker)."""
    if _pfft is None or f.dtype != np.float64 or not f.flags.c_contiguous:
        return sfft.rfft(f, axis=-1)
    return _pfft.r2c(f, (f.ndim - 1,), True, 0, None, 1)


def irfft_rows(F: np.ndarray, n: int) -> np.ndarray:
    """scipy.fft.irfft(F, n=n, axis=-1) of a complex128 C-contiguous array with n // 2 + 1
    columns, bit for bit (the inverse's norm code is 2: 1/n)."""
    ok = F.dtype == np.complex128 and F.flags.c_contiguous and F.shape[-1] == n // 2 + 1
    if _pfft is None or not ok:
        return sfft.irfft(F, n=n, axis=-1)
    return _pfft.c2r(F, (F.ndim - 1,), n, False, 2, None, 1)


def wavenumbers(N: int) -> np.ndarray:
    """Integer wavenumbers of an N-point FFT (0, 1, .., N/2 - 1, -N/2, .., -1)."""
    return np.fft.fftfreq(N, 1.0 / N)


def diff(f: np.ndarray, order: int = 1, axis: int = -1) -> np.ndarray:
    """d^order f / d alpha^order of periodic samples (along `axis`) by FFT; the Nyquist
    coefficient of an even N is dropped for odd orders (its derivative is not real)."""
    N = f.shape[axis]
    k = np.arange(N // 2 + 1, dtype=float)
    ik = (1j * k) ** order
    if order % 2 == 1 and N % 2 == 0:
        ik[N // 2] = 0.0
    shape = [1] * f.ndim
    shape[axis] = k.size
    return sfft.irfft(sfft.rfft(f, axis=axis) * ik.reshape(shape), n=N, axis=axis)


def _diff12(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, ...]:
    """(x_a, y_a, x_aa, y_aa): `diff` of orders 1 and 2 of both coordinates in one forward and
    one inverse transform (the same numbers as four `diff` calls)."""
    N = x.size
    k, ik, F = _rows_spectrum(x, y)
    out = irfft_rows(np.concatenate([F * ik, F * (1j * k) ** 2]), N)
    return out[0], out[1], out[2], out[3]


def _rows_spectrum(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(k, i k with the Nyquist entry of an even N zeroed, the rfft of the rows x, y)."""
    N = x.size
    k = np.arange(N // 2 + 1, dtype=float)
    ik = 1j * k
    if N % 2 == 0:
        ik[N // 2] = 0.0
    return k, ik, rfft_rows(np.stack([x, y]))


def curve_area(x: np.ndarray, y: np.ndarray) -> float:
    """Curve(x, y).area without the rest of the curve's geometry: the first derivatives by the
    same transforms (the inverse of their two rows alone: each row of a pocketfft batch is its
    own transform, the same numbers)."""
    N = x.size
    _, ik, F = _rows_spectrum(x, y)
    xa, ya = irfft_rows(F * ik, N)
    return float(0.5 * np.sum(x * ya - y * xa) * 2.0 * math.pi / N)


def diff_matrix(N: int) -> np.ndarray:
    """The N x N matrix of `diff(., 1)` (a real antisymmetric circulant)."""
    return diff(np.eye(N), 1, axis=0)


@dataclass(frozen=True)
class Curve:
    """A closed curve and its spectral geometry (docs/bicheck.md 1)."""

    x: np.ndarray
    y: np.ndarray

    def __post_init__(self) -> None:
        x = np.ascontiguousarray(self.x, dtype=float)
        y = np.ascontiguousarray(self.y, dtype=float)
        if x.ndim != 1 or x.shape != y.shape:
            raise ValueError(f"x and y must be 1-d arrays of one length, got {x.shape}, {y.shape}")
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "y", y)
        xa, ya, xaa, yaa = _diff12(x, y)
        sa = np.hypot(xa, ya)
        object.__setattr__(self, "xa", xa)
        object.__setattr__(self, "ya", ya)
        object.__setattr__(self, "sa", sa)
        object.__setattr__(self, "tx", xa / sa)
        object.__setattr__(self, "ty", ya / sa)
        object.__setattr__(self, "H", (xa * yaa - ya * xaa) / sa**3)

    @property
    def N(self) -> int:
        return self.x.size

    @property
    def nx(self) -> np.ndarray:
        return self.ty

    @property
    def ny(self) -> np.ndarray:
        return -self.tx

    @property
    def weights(self) -> np.ndarray:
        """Arclength quadrature weights ds_j = |X_alpha| 2 pi / N (trapezoid rule, spectral)."""
        return self.sa * (2.0 * math.pi / self.N)

    @property
    def length(self) -> float:
        return float(np.sum(self.weights))

    @property
    def area(self) -> float:
        """A = (1/2) int (x y_a - y x_a) d alpha (positive counter-clockwise)."""
        return float(0.5 * np.sum(self.x * self.ya - self.y * self.xa) * 2.0 * math.pi / self.N)

    @property
    def centroid(self) -> tuple[float, float]:
        """Area centroid (1/A) int x dA = (1/2A) int x^2 y_a d alpha, similarly y."""
        h = 2.0 * math.pi / self.N
        a = self.area
        return (float(0.5 * np.sum(self.x**2 * self.ya) * h / a),
                float(-0.5 * np.sum(self.y**2 * self.xa) * h / a))  # fmt: skip

    def ds(self, f: np.ndarray) -> np.ndarray:
        """d f / ds = (d f / d alpha) / |X_alpha|."""
        return diff(f) / self.sa

    def spacing_error(self) -> float:
        """max |(|X_alpha|) / mean - 1|: the departure from equal arclength."""
        return float(np.max(np.abs(self.sa / np.mean(self.sa) - 1.0)))

    def mean(self, f: np.ndarray) -> float:
        """Arclength mean (1/L) int f ds."""
        w = self.weights
        return float(np.sum(f * w) / np.sum(w))


# ---------------------------------------------------------------------------------------------
# Initial nodes: equally spaced in arclength on the exact curve of the modes
# ---------------------------------------------------------------------------------------------
def _polar_series(p: np.ndarray, K: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """r(phi) of the modes (docs/model.md 2, with p_0 from the area) and dr/dphi on K uniform
    phi, plus phi."""
    phi = 2.0 * math.pi * np.arange(K) / K
    r = mgeo.radius_function(p, phi)
    m = mgeo.mode_numbers(p.size + 1)
    dr = 2.0 * np.real(np.exp(1j * np.outer(phi, m)) @ (1j * m * p)) / mgeo.SQRT2PI
    return phi, r, dr


def equal_arclength_nodes(p: np.ndarray, N: int) -> tuple[np.ndarray, np.ndarray]:
    """N nodes equally spaced in arclength on r(phi) = 1 + p(phi) (docs/model.md 2), scaled to
    area pi (R0 = 1) about its area centroid at the origin (docs/bicheck.md 1).

    The metric g(phi) = sqrt(r^2 + r_phi^2) is sampled on K >> M points and its antiderivative
    s(phi) = L phi / 2 pi + (periodic part) is a Fourier series; s(phi_j) = j L / N is solved by
    Newton's method on that series (spectrally accurate, not a polyline). Raises ValueError if
    r(phi) <= 0 somewhere (the modes do not describe a curve)."""
    p = np.asarray(p, dtype=np.complex128)
    M = p.size + 1
    K = max(8 * M, 4 * N, 512)
    K += K % 2
    phi, r, dr = _polar_series(p, K)
    if not np.all(r > 0.0):
        raise ValueError(
            f"initial shape: r(phi) = 1 + p(phi) reaches {r.min():.3g} <= 0, so the modes do not "
            "describe a closed simple curve (reduce the amplitudes)"
        )
    g = np.sqrt(r * r + dr * dr)
    gh = np.fft.rfft(g) / K  # g = gh0 + 2 Re sum_{k>=1} gh_k e^{ik phi}
    k = np.arange(gh.size)
    L = 2.0 * math.pi * gh[0].real

    kk, gk = k[1:-1], gh[1:-1]  # the Nyquist coefficient of this smooth g is round-off

    def s_of(ph: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        e = np.exp(1j * np.outer(ph, kk))
        s = gh[0].real * ph + 2.0 * np.real(e @ (gk / (1j * kk)))
        ds = gh[0].real + 2.0 * np.real(e @ gk)
        return s - 2.0 * np.real(np.sum(gk / (1j * kk))), ds

    target = L * np.arange(N) / N
    ph = 2.0 * math.pi * np.arange(N) / N
    for _ in range(50):
        s, ds = s_of(ph)
        step = (s - target) / ds
        ph = ph - step
        if np.max(np.abs(step)) < 1e-15:
            break
    rj = mgeo.radius_function(p, ph)
    x, y = rj * np.cos(ph), rj * np.sin(ph)
    c = Curve(x, y)
    cx, cy = c.centroid
    scale = math.sqrt(math.pi / c.area)
    return (x - cx) * scale, (y - cy) * scale


def self_intersects(x: np.ndarray, y: np.ndarray, upsample: int = 4) -> bool:
    """True if the closed curve through the nodes (trigonometric interpolant, sampled at
    upsample x N points) crosses itself: any two non-adjacent chords intersect."""
    N = x.size
    K = upsample * N
    z = mgeo._upsample_curve(x + 1j * y, K)[0]
    a = z
    b = np.roll(z, -1)
    ax, ay, bx, by = a.real, a.imag, b.real, b.imag
    for i in range(K):
        # chords j > i + 1 (and not the closing neighbour of chord 0)
        j = np.arange(i + 2, K if i > 0 else K - 1)
        if j.size == 0:
            continue
        d1 = _orient(ax[i], ay[i], bx[i], by[i], ax[j], ay[j])
        d2 = _orient(ax[i], ay[i], bx[i], by[i], bx[j], by[j])
        d3 = _orient(ax[j], ay[j], bx[j], by[j], ax[i], ay[i])
        d4 = _orient(ax[j], ay[j], bx[j], by[j], bx[i], by[i])
        if np.any((d1 * d2 < 0) & (d3 * d4 < 0)):
            return True
    return False


def _orient(ax, ay, bx, by, cx, cy):  # noqa: ANN001, ANN202
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)

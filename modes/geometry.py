"""Geometry of a nearly circular curve r = R (1 + p(phi)) in Fourier modes (docs/model.md 2).

Convention (thesis eq. 3.10): p(phi) = sum_m p_m exp(i m phi) / sqrt(2 pi), p_{-m} = conj(p_m),
so p_m = (1 / sqrt(2 pi)) int_0^{2 pi} (r / R - 1) exp(-i m phi) dphi with phi measured from the
x-axis about the area centroid. Arrays of modes hold m = 2..M (index k <-> m = k + 2); m = 1 is
a translation (zero about the centroid) and p_0 is fixed by the area (thesis eq. 3.12).
`ibcheck` extracts its p_m with `modes_from_curve` (spectral in the node index, docs/ibcheck.md
5), so both solvers share one normalization.
"""

from __future__ import annotations

import functools
import math

import numpy as np

SQRT2PI = math.sqrt(2.0 * math.pi)


def mode_numbers(M: int) -> np.ndarray:
    return np.arange(2, M + 1)


def excess_length(p: np.ndarray) -> np.ndarray | float:
    """Quadratic excess length Delta = L/R - 2 pi = sum_{m>=2} (m^2 - 1)|p_m|^2
    (docs/model.md 2; the thesis's eq. 3.15 with the 1/(4 pi) removed). Last axis = modes."""
    p = np.asarray(p)
    m = mode_numbers(p.shape[-1] + 1)
    return np.sum((m * m - 1.0) * np.abs(p) ** 2, axis=-1)


def p0_from_area(p: np.ndarray) -> np.ndarray | float:
    """p_0 = -(1 / (2 sqrt(2 pi))) sum_{m != 0} |p_m|^2 = -(1/sqrt(2 pi)) sum_{m>=2} |p_m|^2
    (thesis eq. 3.12, docs/model.md 2): keeps the area pi R^2 to quadratic order."""
    return -np.sum(np.abs(np.asarray(p)) ** 2, axis=-1) / SQRT2PI


def radius_function(p: np.ndarray, phi: np.ndarray, include_p0: bool = True) -> np.ndarray:
    """r(phi)/R = 1 + p(phi) from modes m = 2..M (and p_0 from the area)."""
    p = np.asarray(p, dtype=np.complex128)
    m = mode_numbers(p.shape[-1] + 1)
    e = np.exp(1j * np.multiply.outer(phi, m))  # (n_phi, n_m)
    val = 2.0 * np.real(e @ p[..., :, None])[..., 0] if p.ndim > 1 else 2.0 * np.real(e @ p)
    if include_p0:
        val = val + np.asarray(p0_from_area(p))[..., None] if p.ndim > 1 else val + p0_from_area(p)
    return 1.0 + val / SQRT2PI


def shape_from_modes(
    p: np.ndarray, n_phi: int = 512, R: float = 1.0, center: tuple[float, float] = (0.0, 0.0)
) -> tuple[np.ndarray, np.ndarray]:
    """Reconstruct the curve (x, y) at n_phi uniform angles from one set of modes."""
    phi = np.linspace(0.0, 2.0 * np.pi, n_phi, endpoint=False)
    r = R * radius_function(np.asarray(p), phi)
    return center[0] + r * np.cos(phi), center[1] + r * np.sin(phi)


def modes_from_polar(r_over_R_minus_1: np.ndarray, M: int) -> np.ndarray:
    """p_m, m = 2..M, from samples of r/R - 1 on a uniform phi grid starting at phi = 0
    (trapezoid rule = FFT, spectrally accurate for a smooth periodic r)."""
    f = np.asarray(r_over_R_minus_1, dtype=float)
    n = f.shape[-1]
    if M > n // 2 - 1:
        raise ValueError(f"M = {M} needs more than {2 * M + 2} angular samples, got {n}")
    c = np.fft.fft(f, axis=-1) * (SQRT2PI / n)  # c[m] = p_m
    return c[..., 2 : M + 1]


def ellipse_modes(axis_ratio: float, M: int, n_phi: int = 4096) -> np.ndarray:
    """Exact Fourier modes of an ellipse (semi-axes a along x, b = axis_ratio * a) of unit
    equal-area radius, R = sqrt(a b) = 1: r(phi) = a b / sqrt((b cos phi)^2 + (a sin phi)^2)
    sampled on a uniform grid and transformed (docs/model.md 2). Only even m are nonzero."""
    a = 1.0 / math.sqrt(axis_ratio)
    b = axis_ratio * a
    n_phi = max(n_phi, 4 * M + 8)
    phi = np.linspace(0.0, 2.0 * np.pi, n_phi, endpoint=False)
    r = a * b / np.sqrt((b * np.cos(phi)) ** 2 + (a * np.sin(phi)) ** 2)
    p = modes_from_polar(r - 1.0, M)
    m = mode_numbers(M)
    p[m % 2 == 1] = 0.0  # exactly zero by symmetry; remove round-off
    return p.real.astype(np.complex128)


#: the quasi-circular model keeps Delta to second order in p (docs/model.md 2); a shape whose
#: quadratic Delta differs from its curve's exact excess length by more than this fraction is
#: outside the model (the thesis ellipse b/a = 0.8: 2.3 %; b/a = 0.6: 12.6 %; p_3 = 0.6 alone:
#: 24 %; measured by `quasi_circular_error`)
QUASI_CIRCULAR_TOL = 0.2


def quasi_circular_error(p: np.ndarray) -> tuple[float, float, float]:
    """(min r/R, Delta quadratic, Delta of the curve) of the shape r = R(1 + p(phi)) (p_0 from
    the area), on max(4096, 8 M) angles by one inverse FFT (no (angles x modes) matrix, so any
    M is cheap): min r/R <= 0 means the polar curve is not star-shaped (not a shape); the
    relative difference of the two Delta is the model's neglected higher orders. Remembered
    for the last 64 mode vectors (by their bytes): every `simulate` checks its initial shape
    twice, and an ensemble or a sweep runs the same one many times (0.7 ms a call)."""
    p = np.ascontiguousarray(p, dtype=np.complex128)
    return _quasi_circular_error(p.tobytes(), p.shape)


@functools.lru_cache(maxsize=64)
def _quasi_circular_error(data: bytes, shape: tuple[int, ...]) -> tuple[float, float, float]:
    p = np.frombuffer(data, dtype=np.complex128).reshape(shape)
    M = p.shape[-1] + 1
    n = max(4096, 8 * M)
    c = np.zeros(n // 2 + 1, dtype=np.complex128)
    c[2 : M + 1] = p
    val = np.fft.irfft(c, n) * n + float(p0_from_area(p))  # p0 + 2 Re sum p_m e^{i m phi}
    r = 1.0 + val / SQRT2PI
    phi = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    x, y = r * np.cos(phi), r * np.sin(phi)
    area = 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    d_curve = polygon_length(x, y) / math.sqrt(max(area, 1e-300) / math.pi) - 2.0 * math.pi
    return float(r.min()), float(excess_length(p)), float(d_curve)


def polygon_area_centroid(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    """Signed area (positive counter-clockwise) and area centroid of a closed polygon."""
    xs, ys = np.roll(x, -1), np.roll(y, -1)
    cross = x * ys - xs * y
    area = 0.5 * np.sum(cross)
    cx = np.sum((x + xs) * cross) / (6.0 * area)
    cy = np.sum((y + ys) * cross) / (6.0 * area)
    return float(area), float(cx), float(cy)


def polygon_length(x: np.ndarray, y: np.ndarray) -> float:
    return float(np.sum(np.hypot(np.roll(x, -1) - x, np.roll(y, -1) - y)))


def _upsample_curve(z: np.ndarray, K: int) -> tuple[np.ndarray, np.ndarray]:
    """The trigonometric interpolant z(alpha) = sum_k c_k e^{i k alpha} of the N nodes
    z_j = x_j + i y_j at alpha_j = 2 pi j / N (|k| <= N/2, an even N's Nyquist coefficient split
    half and half between +-N/2 so x and y stay real), and its derivative dz/dalpha, on the K
    uniform points alpha = 2 pi l / K (K >= N), by a zero-padded FFT (docs/ibcheck.md 5)."""
    N = z.size
    c = np.fft.fft(z) / N
    k = np.fft.fftfreq(N, 1.0 / N)  # 0, 1, .., -1 (the Nyquist index N/2 carries -N/2)
    C = np.zeros(K, dtype=np.complex128)
    D = np.zeros(K, dtype=np.complex128)
    keep = np.abs(k) < N / 2
    C[k[keep].astype(np.int64) % K] = c[keep]
    D[k[keep].astype(np.int64) % K] = 1j * k[keep] * c[keep]
    if N % 2 == 0:  # cos(N alpha / 2) of the Nyquist coefficient: derivative -(N/2) sin
        h = N // 2
        C[h % K] += 0.5 * c[h]
        C[-h % K] += 0.5 * c[h]
        D[h % K] += 0.5j * h * c[h]
        D[-h % K] -= 0.5j * h * c[h]
    return np.fft.ifft(C) * K, np.fft.ifft(D) * K


def modes_from_curve(
    x: np.ndarray, y: np.ndarray, M: int, n_phi: int | None = None
) -> tuple[np.ndarray, float, tuple[float, float]]:
    """p_m (m = 2..M), R = sqrt(A / pi) and the area centroid of the smooth closed curve
    through the nodes (x, y), spectrally in the node index (docs/ibcheck.md 5).

    The nodes (roughly equally spaced in arclength, either orientation) are taken as samples
    of a smooth periodic parametrization z(alpha), alpha_j = 2 pi j / N, and z is its
    trigonometric interpolant, evaluated with dz/dalpha on n_phi (default 2N, at least N)
    uniform alpha by a zero-padded FFT. On that grid, by the trapezoid rule (spectrally
    accurate for these smooth periodic integrands):
    A = (1/2) int Im(conj(z) z') dalpha, centroid c = (1 / 3A) int z Im(conj(z) z') dalpha,
    and with w = z - c, r = |w|, e^{-i phi} = conj(w) / r, dphi/dalpha = Im(conj(w) w') / r^2,
    p_m = (1/sqrt(2 pi)) int (r/R - 1) e^{-i m phi} (dphi/dalpha) dalpha (docs/model.md 2,
    thesis eq. 3.10). A, R and c are those of the smooth curve, not of the node polygon (whose
    area is smaller by O(N^-2)). Raises ValueError if M > N/2 - 1 or if the curve is not
    star-shaped about its centroid (dphi/dalpha <= 0 somewhere)."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.ndim != 1 or x.shape != y.shape:
        raise ValueError(f"x and y must be 1-d arrays of one length, got {x.shape}, {y.shape}")
    N = x.size
    if M < 2 or M > N // 2 - 1:
        raise ValueError(f"M = {M} must be in [2, N/2 - 1] = [2, {N // 2 - 1}] for N = {N} nodes")
    K = N * 2 if n_phi is None else int(n_phi)
    if K < N:
        raise ValueError(f"n_phi = {n_phi} must be >= the number of nodes N = {N}")
    z, dz = _upsample_curve(x + 1j * y, K)
    da = 2.0 * np.pi / K
    jac = np.imag(np.conj(z) * dz)  # r^2 dphi/dalpha about the origin
    area = 0.5 * float(np.sum(jac)) * da
    if area < 0:  # clockwise: alpha -> -alpha flips the signs of dz and of the area
        dz, jac, area = -dz, -jac, -area
    c = complex(np.sum(z * jac) * da / (3.0 * area))
    R = math.sqrt(area / math.pi)
    w = z - c
    r = np.abs(w)
    dphi = np.imag(np.conj(w) * dz) / (r * r)
    if not np.all(dphi > 0.0) or abs(np.sum(dphi) * da - 2.0 * np.pi) > np.pi:
        raise ValueError("curve is not star-shaped about its area centroid")
    u = np.conj(w) / r  # e^{-i phi}
    g = ((r / R - 1.0) * dphi * (da / SQRT2PI)).astype(np.complex128)
    p = np.empty(M - 1, dtype=np.complex128)
    um = u * u
    for k in range(M - 1):  # p_m = sum g u^m, m = 2..M (powers by recurrence)
        p[k] = np.dot(g, um)
        um *= u
    return p, R, (c.real, c.imag)


def exact_excess_length(p: np.ndarray, n_phi: int = 2048) -> float:
    """L/R - 2 pi of the curve r(phi) = 1 + p(phi) reconstructed from the modes (not the
    quadratic Delta), with R = sqrt(A / pi) of that same curve: L = int sqrt(r^2 + r'^2) dphi
    and A = (1/2) int r^2 dphi by the trapezoid rule, spectrally accurate for this smooth
    periodic r (docs/model.md 2)."""
    p = np.asarray(p, dtype=np.complex128)
    m = mode_numbers(p.shape[-1] + 1)
    phi = np.linspace(0.0, 2.0 * np.pi, n_phi, endpoint=False)
    e = np.exp(1j * np.outer(phi, m))
    r = radius_function(p, phi)
    dr = 2.0 * np.real(e @ (1j * m * p)) / SQRT2PI
    dphi = 2.0 * np.pi / n_phi
    L = np.sum(np.sqrt(r * r + dr * dr)) * dphi
    A = 0.5 * np.sum(r * r) * dphi
    return float(L / math.sqrt(A / math.pi) - 2.0 * math.pi)


def gyration_tensor(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Gyration tensor of the membrane points (thesis eq. 3.34), points about their mean."""
    dx, dy = x - x.mean(), y - y.mean()
    return np.array([[np.mean(dx * dx), np.mean(dx * dy)], [np.mean(dx * dy), np.mean(dy * dy)]])


def inclination_angle(x: np.ndarray, y: np.ndarray) -> float:
    """Angle (radians, in (-pi/2, pi/2]) between x and the major eigenvector of the gyration
    tensor (thesis eq. 3.35)."""
    w, v = np.linalg.eigh(gyration_tensor(x, y))
    e = v[:, np.argmax(w)]
    ang = math.atan2(e[1], e[0])
    if ang <= -math.pi / 2:
        ang += math.pi
    elif ang > math.pi / 2:
        ang -= math.pi
    return ang

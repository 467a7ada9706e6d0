"""Periodic-image correction of the IB solver (ibcheck/images.py, docs/ibcheck.md 10).

Expected values come from theory (Stokes relations of the image field; linear rates of
docs/model.md 3-4 written here) or from a free-space reference written in this file (a plain
numpy spectral Stokes solve in boxes 4 L and 8 L, Richardson-extrapolated in (1/K)^2)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from ibcheck import IBSettings, images, simulate
from modes.scene import ExcessInP2, FromArray, Scene, Steady


# --------------------------------------------------------------------------------------------
# independent reference: Peskin 4-point kernel + spectral Stokes, plain numpy
# --------------------------------------------------------------------------------------------
def _phi(r: np.ndarray) -> np.ndarray:
    r = np.abs(r)
    a = 0.125 * (3 - 2 * r + np.sqrt(np.clip(1 + 4 * r - 4 * r * r, 0, None)))
    b = 0.125 * (5 - 2 * r - np.sqrt(np.clip(-7 + 12 * r - 4 * r * r, 0, None)))
    return np.where(r <= 1, a, np.where(r <= 2, b, 0.0))


def _weights(X: np.ndarray, h: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    i0 = np.floor(X / h).astype(int) - 1
    idx = i0[:, None] + np.arange(4)[None, :]
    return idx % n, _phi(X[:, None] / h - idx)


def _periodic_node_velocity(X, Y, FX, FY, L, n):  # noqa: ANN001, ANN202
    """u at the nodes from the periodic Stokes solve u_hat = P f_hat / k^2 (k = 0 dropped)."""
    h = L / n
    ix, wx = _weights(X, h, n)
    iy, wy = _weights(Y, h, n)
    f = np.zeros((2, n, n))
    w = wx[:, :, None] * wy[:, None, :] / h**2
    I, J = np.broadcast_arrays(ix[:, :, None], iy[:, None, :])
    np.add.at(f[0], (I, J), FX[:, None, None] * w)
    np.add.at(f[1], (I, J), FY[:, None, None] * w)
    k = 2 * np.pi * np.fft.fftfreq(n, d=h)
    KX, KY = np.meshgrid(k, k, indexing="ij")
    k2 = KX**2 + KY**2
    inv = np.zeros_like(k2)
    inv[k2 > 0] = 1.0 / k2[k2 > 0]  # k = 0 dropped
    fh = np.fft.fft2(f)
    kf = (KX * fh[0] + KY * fh[1]) * inv
    ux = np.real(np.fft.ifft2((fh[0] - KX * kf) * inv))
    uy = np.real(np.fft.ifft2((fh[1] - KY * kf) * inv))
    return (np.sum(ux[I, J] * wx[:, :, None] * wy[:, None, :], axis=(1, 2)),
            np.sum(uy[I, J] * wx[:, :, None] * wy[:, None, :], axis=(1, 2)))  # fmt: skip


def _test_vesicle(L: float, N: int = 64):  # noqa: ANN202
    """Nodes on a lumpy closed curve near the box centre and smooth forces of zero sum."""
    th = 2 * np.pi * np.arange(N) / N
    r = 1 + 0.1 * np.cos(2 * th) + 0.05 * np.sin(3 * th + 0.3) + 0.03 * np.cos(4 * th)
    X = L / 2 + r * np.cos(th) + 0.013
    Y = L / 2 + r * np.sin(th) - 0.021
    ds = 2 * np.pi / N
    FX = ds * (np.cos(2 * th) * np.cos(th) + 0.4 * np.sin(3 * th) - 0.2 * np.cos(5 * th + 1))
    FY = ds * (np.cos(2 * th) * np.sin(th) + 0.3 * np.cos(4 * th) + 0.25 * np.sin(2 * th))
    return X, Y, FX - FX.mean(), FY - FY.mean()


def _free_reference(X, Y, FX, FY, L, n):  # noqa: ANN001, ANN202
    """Free-space node velocity: boxes 4L and 8L (same h, vesicle at the centre), whose image
    part is H_1(x / K L) = O(K^-2) at leading order, extrapolated (4 u_8 - u_4) / 3."""
    u = {}
    for K in (4, 8):
        s = (K - 1) * L / 2
        u[K] = _periodic_node_velocity(X + s, Y + s, FX, FY, K * L, K * n)
    return tuple((4 * u[8][c] - u[4][c]) / 3 for c in range(2))


# --------------------------------------------------------------------------------------------
def test_image_field_obeys_stokes_relations() -> None:
    """Theory (docs/ibcheck.md 10.2): near 0 the image field H = G_per - G_free of the unit box
    solves -lap H + grad Pi = -I (the k = 0 background), div H = 0, with the image pressure
    Pi_j = -x_j / 2 (the square-symmetric harmonic quadratic vanishes), so the degree-2 part has
    lap H = I / 2; the degree >= 4 parts are biharmonic; square symmetry maps H_xx(x, y) to
    H_yy(y, x)."""
    c = images.unit_taylor_coefficients(8)

    def part(i: int, j: int, p: int) -> dict:
        return {ab: v[i, j] for ab, v in c.items() if sum(ab) == p}

    def d(poly: dict, axis: int) -> dict:
        out: dict = {}
        for (a, b), v in poly.items():
            e = (a, b)[axis]
            if e:
                key = (a - 1, b) if axis == 0 else (a, b - 1)
                out[key] = out.get(key, 0.0) + e * v
        return out

    def lap(poly: dict) -> dict:
        out = d(d(poly, 0), 0)
        for k, v in d(d(poly, 1), 1).items():
            out[k] = out.get(k, 0.0) + v
        return out

    def size(poly: dict) -> float:
        return max([abs(v) for v in poly.values()], default=0.0)

    for p in (2, 4, 6, 8):
        scale = max(size(part(i, j, p)) for i in range(2) for j in range(2))
        assert scale > 0
        for j in range(2):
            div = d(part(0, j, p), 0)
            for k, v in d(part(1, j, p), 1).items():
                div[k] = div.get(k, 0.0) + v
            assert size(div) < 1e-5 * scale * p  # degree 8 is good to ~1e-6 (cancellation)
        for i in range(2):
            for j in range(2):
                L1 = lap(part(i, j, p))
                if p == 2:
                    assert L1[(0, 0)] == pytest.approx(0.5 if i == j else 0.0, abs=1e-9)
                else:
                    assert size(lap(L1)) < 1e-6 * scale * p**4
        for (a, b), v in part(0, 0, p).items():
            assert v == pytest.approx(part(1, 1, p)[(b, a)], abs=1e-5 * scale)


@pytest.mark.parametrize("box", [4.0, 6.0])
def test_correction_matches_free_space_reference(box: float) -> None:
    """correction() = u_free - u_per at the nodes, u_free from the reference above. The
    Taylor truncation (degree 8) leaves ~1 % of the image velocity at box 4 (measured 0.95 %),
    ~0.1 % at box 6: tolerances 2 % and 0.5 %."""
    n = int(8 * box)  # h = R / 8
    X, Y, FX, FY = _test_vesicle(box)
    up = _periodic_node_velocity(X, Y, FX, FY, box, n)
    uf = _free_reference(X, Y, FX, FY, box, n)
    want = np.concatenate([uf[0] - up[0], uf[1] - up[1]])
    got = np.concatenate(images.correction(X, Y, FX, FY, images.image_setup(box)))
    scale = np.abs(want).max()
    assert scale > 0.02 * np.abs(np.concatenate(up)).max()  # the image part is not negligible
    tol = 0.02 if box == 4.0 else 0.005
    assert np.abs(got - want).max() < tol * scale
    # the leading (stresslet) order alone is much worse: the test can tell degrees apart
    lead = np.concatenate(images.correction(X, Y, FX, FY, images.image_setup(box, degree=2)))
    assert np.abs(lead - want).max() > 3 * np.abs(got - want).max()


def test_free_space_solver_matches_reference() -> None:
    """FreeSpaceStokes (Hockney, doubled grid) against the reference, box 6, h = R/8."""
    from ibcheck.kernel import interpolate, spread

    box, n = 6.0, 48
    X, Y, FX, FY = _test_vesicle(box)
    uf = _free_reference(X, Y, FX, FY, box, n)
    fs = images.FreeSpaceStokes(n, box)
    got = interpolate(fs.solve(spread(X, Y, FX, FY, n, box / n)), X, Y, box / n)
    scale = np.abs(np.concatenate(uf)).max()
    assert np.abs(np.concatenate(got) - np.concatenate(uf)).max() < 1e-4 * scale


def _rate_m2(phase: complex) -> float:
    s0 = 2.0
    T = 0.2 / (2 * (4 - 1.5 + s0) / 4)
    v = np.zeros(4, complex)
    v[0] = 1e-3 * phase
    sc = Scene(shape=FromArray(values=tuple(v)), M=5, t_end=T)
    r = simulate(sc, n=64, N=128, box=4.0, pretension=s0, save_every=5, images="corrected")
    sel = r.t >= 0.1 * T
    return -np.polyfit(r.t[sel], np.log(np.abs(r.modes[sel, 0])), 1)[0]


@pytest.mark.parametrize("phase", [1.0, -1j])
def test_p2_relaxation_rate_with_correction_box4(phase: complex) -> None:
    """Linear theory (docs/model.md 3, lambda = 1): rate_2 = 2 (4 - 3/2 + s0) / 4 = 2.25 at
    s0 = 2, for p_2 along the box axes (phase 1) and at 45 deg (phase -i). Box 4, h = R/16:
    the kernel-width error of m = 2 is about -1.7 % (docs/ibcheck.md 6, 10). Corrected within
    2.5 % (measured -1.3 % and -1.4 %); without the correction the image errors are -39 % and
    +5 % at box 4 (benchmarks/results/ib_images.json, h = R/32)."""
    rate = 2 * (4 - 1.5 + 2.0) / 4
    assert abs(_rate_m2(phase) / rate - 1) < 0.025


def _turn(images_mode: str) -> float:
    delta = 0.005
    sc = Scene(shape=ExcessInP2(delta=delta, angle=math.pi / 4), flow=Steady(chi=1.0),
               t_end=0.004 * math.sqrt(delta / 0.0587), M=8)  # fmt: skip
    r = simulate(sc, n=96, N=128, box=6.0, save_every=2, images=images_mode)
    rate = np.polyfit(r.t, np.unwrap(np.angle(r.modes[:, 0])), 2)[1]
    return rate / (1.0 / abs(r.modes[0, 0])) - 1  # theory chi / |p_2| (docs/model.md 4)


def test_turning_rate_with_correction_box6() -> None:
    """45-degree turning at small amplitude (Delta = 0.005, |p_2| = 0.041, where the linear
    theory's own amplitude error is < 0.1 %): d arg p_2 / dt = chi / |p_2|. Corrected within 1 %;
    periodic more than 4 % fast."""
    assert abs(_turn("corrected")) < 0.01
    assert _turn("periodic") > 0.04


def test_bad_input() -> None:
    with pytest.raises(ValueError, match="images"):
        IBSettings(images="mirror")
    sc = Scene(shape=ExcessInP2(delta=0.01), t_end=0.001)
    noisy = replace(sc, params=replace(sc.params, theta=0.01), noise=True)
    with pytest.raises(ValueError, match="images"):
        simulate(noisy, n=32, N=64, box=4.0, images="free")
    with pytest.raises(ValueError, match="box"):
        images.image_setup(-1.0)
    with pytest.raises(ValueError, match="degree"):
        images.image_setup(6.0, degree=10)
    with pytest.raises(ValueError, match="K"):
        images.FreeSpaceStokes(32, 4.0, K=1)


# --------------------------------------------------------------------------------------------
# the correction with thermal noise (docs/ibcheck.md 10.8)
# --------------------------------------------------------------------------------------------
def _zscore(samples: np.ndarray, C: np.ndarray) -> float:
    """Largest whitened deviation of the sample covariance (S, D) from C, in sampling stds."""
    S = samples.shape[0]
    lam, Q = np.linalg.eigh(C)
    pos = lam > 1e-10 * lam.max()
    Z = samples @ Q[:, pos] / np.sqrt(lam[pos])
    E = Z.T @ Z / S
    sd = np.sqrt((1.0 + np.eye(E.shape[0])) / S)
    return float(np.max(np.abs(E - np.eye(E.shape[0])) / sd))


def test_noisy_correction_covariance_is_the_corrected_mobility() -> None:
    """FDT with images="corrected" and noise: the node thermal velocity of one whole-step draw
    (the trap/ros2 form) must have the covariance (2 kT / dt) (M_per - K_d), where M_per is
    the periodic IB mobility (written here: `_periodic_node_velocity` on unit forces) and K_d
    the matrix of the drift's image correction in that run (its response to unit forces; it
    is the Taylor correction of 10.1 without its translations and up to the kernel smoothing
    of the image field, checked here within 5e-3 (measured 2.8e-3 at h = R/8) of the largest
    entry of `images.correction`'s matrix, both with translations projected out). And the midpoint
    rule's pair (w1, w2) the joint covariance [[2, 1], [1, 1]] (x) that. Circle-ish vesicle
    (ellipse 0.9), n = 48, box 6, N = 56, Theta = 0.05, dt = 1e-3 (no direction clipped at this
    grid: spectral radius 0.80 < 0.9); S = 2000 samples, whitened,
    every entry within 5.5 sampling stds (~6300 and ~25000 entries; false alarm ~1e-3; measured
    with seed 5: largest |z| 3.99 and 4.41), while the periodic noise fails that bound (the
    aligned m = 2 image is ~17 % of its mobility: z = 11.6 measured)."""
    from ibcheck.setup import make_dynamics
    from modes.scene import Ellipse, ModelParams

    sc = Scene(params=ModelParams(theta=0.05), shape=Ellipse(axis_ratio=0.9), noise=True,
               t_end=1e-3)  # fmt: skip
    s = IBSettings(n=48, N=56, box=6.0, images="corrected")
    dyn, X, Y, _, _ = make_dynamics(sc, s)
    assert dyn.nimg is not None
    N, L, n, kT, dt = X.size, 6.0, 48, 0.05, 1e-3
    Mp = np.empty((2 * N, 2 * N))
    Kd = np.empty((2 * N, 2 * N))
    Kt = np.empty((2 * N, 2 * N))
    for j in range(2 * N):
        e = np.zeros(2 * N)
        e[j] = 1.0
        Mp[:, j] = np.r_[_periodic_node_velocity(X, Y, e[:N], e[N:], L, n)]
        Kd[:, j] = -np.r_[dyn.nimg.drift(X, Y, e[:N].copy(), e[N:].copy())]
        Kt[:, j] = -np.r_[images.correction(X, Y, e[:N].copy(), e[N:].copy(), dyn.img)]
    Mp = 0.5 * (Mp + Mp.T)
    # the same shape dynamics: equal once the translations (a uniform image velocity, the
    # response to a net force) are projected out on both sides
    P = np.eye(2 * N) - np.kron(np.eye(2), np.full((N, N), 1.0 / N))
    assert np.max(np.abs(P @ (Kd - Kt) @ P)) < 5e-3 * np.max(np.abs(P @ Kt @ P))
    target = (2 * kT / dt) * (Mp - Kd)
    rng = np.random.default_rng(5)
    S = 2000
    V = np.empty((S, 2 * N))
    V2 = np.empty((S, 4 * N))
    for k in range(S):
        w = dyn.whole_step_noise(rng, dt)
        V[k] = np.r_[dyn.fluid.velocity(X, Y, None, None, w)]
        w1, w2 = dyn.grid_noise(rng, dt)
        V2[k] = np.concatenate([*dyn.fluid.velocity(X, Y, None, None, w1),
                                *dyn.fluid.velocity(X, Y, None, None, w2)])  # fmt: skip
    assert _zscore(V, target) < 5.5
    assert _zscore(V2, np.kron(np.array([[2.0, 1.0], [1.0, 1.0]]), target)) < 5.5
    assert _zscore(V, (2 * kT / dt) * Mp) > 5.5

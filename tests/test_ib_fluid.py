"""FFT Stokes solver and the thermal velocity covariance (docs/ibcheck.md 1 and 4)."""

import math

import numpy as np
import pytest

from ibcheck.fluid import PeriodicStokes
from ibcheck.kernel import interpolate, spread


def test_single_mode_shear_flow_is_exact() -> None:
    # -eta u'' = f for u = (sin(2 pi j y / L), 0): f = eta (2 pi j / L)^2 u, divergence free
    n, L, eta = 32, 3.0, 1.7
    s = PeriodicStokes(n, L, eta)
    y = np.arange(n) * s.h
    k = 2 * math.pi * 3 / L
    u = np.zeros((2, n, n))
    u[0] = np.sin(k * y)[None, :]
    f = eta * k * k * u
    assert np.allclose(s.solve(f), u, atol=1e-13)


def test_gradient_force_gives_no_flow_and_mean_is_removed() -> None:
    n, L = 32, 2.0
    s = PeriodicStokes(n, L)
    x = np.arange(n) * s.h
    p = np.sin(2 * math.pi * x / L)[:, None] * np.cos(4 * math.pi * x / L)[None, :]
    kx = 2 * math.pi / L
    f = np.zeros((2, n, n))
    f[0] = kx * np.cos(2 * math.pi * x / L)[:, None] * np.cos(4 * math.pi * x / L)[None, :]
    f[1] = -2 * kx * np.sin(2 * math.pi * x / L)[:, None] * np.sin(4 * math.pi * x / L)[None, :]
    assert np.max(np.abs(s.solve(f))) < 1e-13 * np.max(np.abs(p) + 1)
    assert np.max(np.abs(s.solve(np.ones((2, n, n))))) < 1e-14


def _three_node_mobility(s: PeriodicStokes) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Three nodes and their 6 x 6 mobility M = J G S from deterministic unit-force solves
    (spread / solve / interpolate): the reference of the thermal-velocity covariance tests."""
    X = np.array([2.0, 2.13, 2.6])
    Y = np.array([2.0, 2.05, 1.7])
    M = np.zeros((6, 6))
    for j in range(6):
        F = np.zeros(6)
        F[j] = 1.0
        ux, uy = interpolate(s.solve(spread(X, Y, F[:3], F[3:], s.n, s.h)), X, Y, s.h)
        M[:, j] = np.r_[ux, uy]
    return X, Y, M


def test_thermal_velocity_covariance_is_fdt() -> None:
    """<U_a U_b> of the interpolated thermal velocity u_th = sqrt(2 kT / (h^2 dt)) G^{1/2} xi
    must equal (2 kT / dt) M_ab, M = J G S from *deterministic* solves with unit forces.
    Sample size 3000: the relative std of a variance estimate is sqrt(2/3000) = 2.6 %;
    tolerance 12 % of the largest entry (about 4.6 sigma)."""
    n, L, kT, dt = 32, 4.0, 0.3, 1e-3
    s = PeriodicStokes(n, L)
    X, Y, M = _three_node_mobility(s)
    rng = np.random.default_rng(5)
    S = 3000
    U = np.empty((S, 6))
    amp = math.sqrt(2 * kT / (s.h**2 * dt))
    for k in range(S):
        w = s.ifft(s.apply_sqrtG(s.fft(rng.standard_normal((2, n, n))))) * amp
        ux, uy = interpolate(w, X, Y, s.h)
        U[k] = np.r_[ux, uy]
    C = U.T @ U / S
    target = 2 * kT / dt * M
    assert np.allclose(M, M.T, atol=1e-12 * np.abs(M).max())
    assert np.max(np.abs(C - target)) < 0.12 * np.abs(target).max()


# ---------------------------------------------------------------------------------------------
# Fused velocity and the Fourier-space thermal draws (docs/performance.md IB)
# ---------------------------------------------------------------------------------------------
def _nodes(kind: str, N: int, L: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    if kind == "ring":  # the thesis ellipse (axis ratio 0.8, area pi), centred
        th = np.linspace(0.0, 2 * math.pi, N, endpoint=False)
        return 0.5 * L + 1.118 * np.cos(th), 0.5 * L + 0.894 * np.sin(th)
    if kind == "wrap":  # across the periodic boundary and outside the box
        return rng.uniform(-1.5 * L, 2.5 * L, N), rng.uniform(-L, 2 * L, N)
    return rng.uniform(0.0, L, N), rng.uniform(0.0, L, N)


@pytest.mark.parametrize("n", [16, 33, 64])
@pytest.mark.parametrize("kind", ["ring", "wrap", "uniform"])
def test_fused_velocity_equals_spread_solve_interpolate(n: int, kind: str) -> None:
    """PeriodicStokes.velocity (row-pruned transforms, numba symbol product) against the
    composition of the public pieces: max relative difference below 1e-12 (measured: equal bit
    for bit at even n = 16, 64, 256; 2e-16 absolute at odd n = 33)."""
    rng = np.random.default_rng(n)
    L, N = 6.0, 3 * n
    X, Y = _nodes(kind, N, L, rng)
    FX, FY = rng.standard_normal(N), rng.standard_normal(N)
    for workers in (1, 2):
        s = PeriodicStokes(n, L, 1.3, workers=workers)
        ref = interpolate(s.solve(spread(X, Y, FX, FY, n, s.h)), X, Y, s.h)
        got = s.velocity(X, Y, FX, FY)
        scale = max(np.abs(ref[0]).max(), np.abs(ref[1]).max())
        assert max(np.abs(got[c] - ref[c]).max() for c in (0, 1)) < 1e-12 * scale
        # with a transformed noise field added before the inverse transform
        wh = s.fft(rng.standard_normal((2, n, n)))
        uh = s.apply_G(s.fft(spread(X, Y, FX, FY, n, s.h))) + wh
        ref = interpolate(s.ifft(uh), X, Y, s.h)
        got = s.velocity(X, Y, FX, FY, wh)
        scale = max(np.abs(ref[0]).max(), np.abs(ref[1]).max())
        assert max(np.abs(got[c] - ref[c]).max() for c in (0, 1)) < 1e-12 * scale
        # noise alone
        ref = interpolate(s.ifft(wh), X, Y, s.h)
        got = s.velocity(X, Y, None, None, wh)
        assert max(np.abs(got[c] - ref[c]).max() for c in (0, 1)) < 1e-12 * scale


def test_fused_velocity_bad_input() -> None:
    s = PeriodicStokes(16, 4.0)
    X = np.array([1.0, 2.0])
    with pytest.raises(ValueError, match="wh"):
        s.velocity(X, X, X, X, np.zeros((2, 16, 16), complex))
    with pytest.raises(ValueError, match="FX"):
        s.velocity(X, X, X[:1], X)
    with pytest.raises(ValueError, match="forces"):
        s.velocity(X, X, None, None)
    with pytest.raises(TypeError, match="rng"):
        s.noise_hat(np.random.RandomState(0))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="kT"):
        s.thermal_increments(np.random.default_rng(0), -1.0, 1e-3)
    with pytest.raises(ValueError, match="dt"):
        s.thermal_increments(np.random.default_rng(0), 1.0, 0.0)
    assert s.thermal_increments(np.random.default_rng(0), 0.0, 1e-3) == (None, None)
    buf = np.empty((2, 16, 9), complex)
    with pytest.raises(ValueError, match="out"):
        s.thermal_increments(np.random.default_rng(0), 1.0, 1e-3, out=(buf, buf))
    with pytest.raises(ValueError, match="out"):
        s.thermal_increments(np.random.default_rng(0), 1.0, 1e-3, out=(buf, buf[:, :8]))


def test_thermal_increments_out_buffers_give_the_same_draw() -> None:
    s = PeriodicStokes(12, 3.0)
    a = s.thermal_increments(np.random.default_rng(2), 0.4, 1e-3)
    out = (np.full((2, 12, 7), np.nan, complex), np.full((2, 12, 7), np.nan, complex))
    b = s.thermal_increments(np.random.default_rng(2), 0.4, 1e-3, out=out)
    assert b[0] is out[0] and b[1] is out[1]
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])


def _today_map(s: PeriodicStokes) -> np.ndarray:
    """The linear map xi -> irfft2(apply_sqrtG(rfft2(xi))) of today's construction, column by
    column from unit vectors (its covariance is A A^T)."""
    n = s.n
    D = 2 * n * n
    A = np.empty((D, D))
    for i in range(D):
        e = np.zeros(D)
        e[i] = 1.0
        A[:, i] = s.ifft(s.apply_sqrtG(s.fft(e.reshape(2, n, n)))).ravel()
    return A


@pytest.mark.parametrize("n", [6, 7, 8])
def test_noise_hat_covariance_is_exactly_todays(n: int) -> None:
    """The draw is a linear map B of standard normals; B B^T equals today's A A^T to round-off
    (1e-12 of the largest entry), including the Nyquist lines and odd n."""
    s = PeriodicStokes(n, 2.0, 1.3)
    A = _today_map(s)
    m = s.m
    n1 = 2 * n * m
    nz = n1 + (2 * n if n % 2 == 0 else 0)
    B = np.empty((2 * n * n, nz))
    for i in range(nz):
        z = np.zeros(nz)
        z[i] = 1.0
        g2 = z[n1:].reshape(n, 2) if n % 2 == 0 else None
        B[:, i] = s.ifft(s._noise_from_normals(z[:n1].reshape(n, m, 2), g2, 1.0)).ravel()
    C = A @ A.T
    assert np.max(np.abs(B @ B.T - C)) < 1e-12 * np.abs(C).max()
    # and the white draw: irfft2 of it is i.i.d. N(0, 1) exactly (covariance identity)
    W = np.empty((2 * n * n, 4 * n * m))
    for i in range(4 * n * m):
        z = np.zeros(4 * n * m)
        z[i] = 1.0
        W[:, i] = s.ifft(s._white_from_normals(z.reshape(2, n, m, 2), 1.0)).ravel()
    assert np.max(np.abs(W @ W.T - np.eye(2 * n * n))) < 1e-12


def _max_zscore(samples: np.ndarray, C: np.ndarray) -> float:
    """Whitened comparison of a zero-mean sample (S, D) with the covariance C: on the range of
    C (eigenpairs lam > 1e-10 max lam), Z = samples Q / sqrt(lam) must have covariance I, each
    entry of Z^T Z / S within its sampling std sqrt((1 + delta_ij) / S); returns the largest
    |entry - delta| / std. The sample's part in the null space of C must vanish (asserted)."""
    S = samples.shape[0]
    lam, Q = np.linalg.eigh(C)
    pos = lam > 1e-10 * lam.max()
    null = samples @ Q[:, ~pos]
    assert np.max(np.abs(null), initial=0.0) < 1e-8 * math.sqrt(lam.max())
    Z = samples @ Q[:, pos] / np.sqrt(lam[pos])
    E = Z.T @ Z / S
    sd = np.sqrt((1.0 + np.eye(E.shape[0])) / S)
    return float(np.max(np.abs(E - np.eye(E.shape[0])) / sd))


@pytest.mark.parametrize("n", [8, 9])
def test_noise_hat_sampled_covariance_matches_todays(n: int) -> None:
    """Public draws: the sampled covariance of irfft2(noise_hat(rng, scale)) / scale against the
    exact covariance of today's construction (A A^T from unit vectors), whitened on its range
    (`_max_zscore`). S = 6000 samples; every entry within 5.5 sampling stds (~2600 entries at
    n = 8: false-alarm probability ~1e-4; measured max 3.6-4.4 at S = 20000). A draw that used
    the rank-1 factor also on the ky = n/2 column, or dropped the Hermitian pairing of the ky = 0
    column, gives z >= 50 at S = 20000 (checked by hand; the first leaves a direction of the
    range empty, z = sqrt(S / 2) = 55 at S = 6000)."""
    s = PeriodicStokes(n, 3.0, 0.7)
    A = _today_map(s)
    rng = np.random.default_rng(11)
    S, scale = 6000, 2.5
    U = np.array([s.ifft(s.noise_hat(rng, scale)).ravel() / scale for _ in range(S)])
    assert _max_zscore(U, A @ A.T) < 5.5
    Wd = np.array([s.ifft(s.white_hat(rng, scale)).ravel() / scale for _ in range(S)])
    assert _max_zscore(Wd, np.eye(2 * n * n)) < 5.5


@pytest.mark.parametrize("n", [8, 9])
def test_thermal_increments_sampled_joint_covariance_matches_todays(n: int) -> None:
    """thermal_increments against today's _Stepper.noise written out here: w1 = amp G^{1/2}
    fft(B1) / (dt/2), w2 = amp G^{1/2} fft(B1 + B2) / dt, B1, B2 = sqrt(dt/2) xi1, xi2, so
    (irfft2 w1, irfft2 w2) has the joint covariance alpha^2 [[C, C/2], [C/2, C/2]],
    alpha = amp sqrt(2 / dt), C = A A^T of today's map. S = 5000 samples, whitened on its
    range, every entry within 5.5 sampling stds (~10^4 entries at n = 8: false alarm ~5e-4;
    a w2 with twice the variance scores ~70)."""
    s = PeriodicStokes(n, 3.0, 0.7)
    A = _today_map(s)
    kT, dt = 0.3, 1e-2
    alpha = math.sqrt(2 * kT) / s.h * math.sqrt(2 / dt)
    K = np.kron(np.array([[1.0, 0.5], [0.5, 0.5]]), A @ A.T)
    rng = np.random.default_rng(13)
    S = 5000
    U = np.empty((S, 4 * n * n))
    for k in range(S):
        w1, w2 = s.thermal_increments(rng, kT, dt)
        U[k] = np.r_[s.ifft(w1).ravel(), s.ifft(w2).ravel()] / alpha
    assert _max_zscore(U, K) < 5.5


@pytest.mark.parametrize(("n", "substeps"), [(6, 1), (7, 1), (6, 2)])
def test_increments_hat_sampled_joint_covariance_matches_the_grid_draw(
    n: int, substeps: int
) -> None:
    """increments_hat (the midpoint rule's default draw since issue 20, only rng.standard_normal
    calls) against the grid draw of Dynamics.grid_noise written out here: w1 = amp G^{1/2}
    fft(B1) / (dt/2), w2 = amp G^{1/2} fft(B1 + B2) / dt with B1, B2 = sqrt(dt/2) xi1, xi2, so
    (irfft2 w1, irfft2 w2) / alpha has the joint covariance [[C, C/2], [C/2, C/2]], alpha =
    amp sqrt(2 / dt), C = A A^T of the map xi -> irfft2(apply_sqrtG(rfft2(xi))); with substeps
    the half-step increment is a sum of finer ones, the same distribution. S = 5000 samples,
    every whitened entry within 5.5 sampling stds (as the thermal_increments test)."""
    s = PeriodicStokes(n, 3.0, 0.7)
    A = _today_map(s)
    kT, dt = 0.3, 1e-2
    alpha = math.sqrt(2 * kT) / s.h * math.sqrt(2 / dt)
    K = np.kron(np.array([[1.0, 0.5], [0.5, 0.5]]), A @ A.T)
    rng = np.random.default_rng(17)
    S = 5000
    U = np.empty((S, 4 * n * n))
    for k in range(S):
        w1, w2 = s.increments_hat(rng, kT, dt, substeps)
        U[k] = np.r_[s.ifft(w1).ravel(), s.ifft(w2).ravel()] / alpha
    assert _max_zscore(U, K) < 5.5
    back = [s.fft(s.ifft(w)) for w in (w1, w2)]  # Hermitian-consistent: irfft2 round-trips
    assert (
        max(np.max(np.abs(b - w)) for b, w in zip(back, (w1, w2), strict=True))
        < 1e-10 * abs(w1).max()
    )


def test_increments_hat_draws_only_through_standard_normal() -> None:
    """A duck-typed source of normals with only `standard_normal(shape)` (the Brownian-path
    object of the adaptive-step work) can stand in for the Generator."""

    class Normals:
        def __init__(self) -> None:
            self.g = np.random.default_rng(4)
            self.calls: list[tuple[int, ...]] = []

        def standard_normal(self, shape: tuple[int, ...]) -> np.ndarray:
            self.calls.append(tuple(shape))
            return self.g.standard_normal(shape)

    s = PeriodicStokes(8, 3.0)
    src = Normals()
    w1, w2 = s.increments_hat(src, 0.1, 1e-3)  # type: ignore[arg-type]
    assert src.calls == [(2, 8, 5, 2), (2, 8, 2)]
    w1b, w2b = s.increments_hat(np.random.default_rng(4), 0.1, 1e-3)
    assert np.array_equal(w1, w1b) and np.array_equal(w2, w2b)


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a).view(np.int64)


@pytest.mark.parametrize("n", [8, 9])
def test_generator_draws_are_numpys_standard_normal_stream(n: int) -> None:
    """From a numpy Generator the noise draws take their normals from numba's Generator support
    into kept scratch arrays (ibcheck.fluid._fill_normals, docs/performance.md IB 2); the
    reference here is numpy itself: a source that offers only `standard_normal(shape)` (the
    Brownian-path route, numpy's own normals in the same order). Bit for bit: the draws
    (increments_hat with 1 and 2 substeps, with and without out=, twice in a row to exercise
    the reused scratch; noise_hat with and without out=; the grid draw of Dynamics), and the
    generator state after them (the next normal)."""
    from ibcheck.dynamics import Dynamics
    from modes.scene import ModelParams, Scene

    class Normals:  # numpy's draws, without the Generator type
        brownian_path = True

        def __init__(self, seed: int) -> None:
            self.g = np.random.default_rng(seed)

        def standard_normal(self, shape: tuple[int, ...]) -> np.ndarray:
            return self.g.standard_normal(shape)

    s = PeriodicStokes(n, 3.0, 0.8)
    m = n // 2 + 1
    rng, ref = np.random.default_rng(11), Normals(11)
    out = (np.full((2, n, m), np.nan, complex), np.full((2, n, m), np.nan, complex))
    for K in (1, 2, 1):
        for o in (None, out):
            a = s.increments_hat(rng, 0.2, 1e-3, K, out=o)
            b = s.increments_hat(ref, 0.2, 1e-3, K)  # type: ignore[arg-type]
            assert all(np.array_equal(_bits(x), _bits(y)) for x, y in zip(a, b, strict=True))
            assert o is None or (a[0] is out[0] and a[1] is out[1])
    for o in (None, out[0], None):
        a1 = s.noise_hat(rng, 1.3, out=o)
        assert np.array_equal(_bits(a1), _bits(s.noise_hat(ref, 1.3)))  # type: ignore[arg-type]
    sc = Scene(params=ModelParams(theta=0.05), noise=True)
    dyn = Dynamics(sc, n, 3.0, 0.1, 10.0, noise_draw="grid")
    for _ in range(2):
        ga = dyn.grid_noise(rng, 1e-3)
        gb = dyn.grid_noise(ref, 1e-3)  # type: ignore[arg-type]
        assert all(np.array_equal(_bits(x), _bits(y)) for x, y in zip(ga, gb, strict=True))
    assert rng.standard_normal() == ref.g.standard_normal()


def test_workspace_views_are_disjoint_and_reused() -> None:
    """PeriodicStokes.workspace: the views of one call are side by side (no overlap), of the
    asked shapes and dtypes, C-contiguous and aligned; the next call hands out the same memory
    again (one workspace for the step's transient arrays), growing it when asked for more."""
    s = PeriodicStokes(8, 3.0)
    a, b = s.workspace(((2, 8, 5, 2), np.float64), ((2, 8, 2), np.float64))
    assert a.shape == (2, 8, 5, 2) and b.shape == (2, 8, 2) and a.dtype == b.dtype == np.float64
    assert not np.shares_memory(a, b)
    (c,) = s.workspace(((2, 8, 5), np.complex128))
    assert c.dtype == np.complex128 and np.shares_memory(a, c)
    (d,) = s.workspace(((4, 2, 8, 8), np.float64))
    assert d.shape == (4, 2, 8, 8) and np.shares_memory(d, s.workspace(((2, 8, 5), complex))[0])
    for v in (a, b, c, d):
        assert v.flags.c_contiguous and v.flags.aligned and v.flags.writeable


@pytest.mark.parametrize("n", [8, 9, 32])
def test_fourier_draws_are_hermitian_consistent(n: int) -> None:
    """irfft2 then rfft2 returns the draw (it is the transform of a real field): no part is lost
    to the real inverse transform's projection on the ky = 0 and ky = n/2 columns."""
    s = PeriodicStokes(n, 3.0)
    rng = np.random.default_rng(3)
    for draw in (
        s.noise_hat(rng, 1.7),
        s.white_hat(rng, 0.3),
        *s.thermal_increments(rng, 0.2, 1e-2),
    ):
        back = s.fft(s.ifft(draw))
        assert np.max(np.abs(back - draw)) < 1e-12 * np.abs(draw).max()


def test_thermal_increments_state_round_trip() -> None:
    """The numba pass draws from the caller's Generator (its bit generator state advances): a
    Generator restored from `bit_generator.state` after a draw reproduces the next draw bit for
    bit (what checkpoint / resume relies on, docs/ibcheck.md 7), and successive draws differ."""
    s = PeriodicStokes(16, 2.0)
    rng = np.random.default_rng(21)
    first = s.thermal_increments(rng, 0.5, 1e-3)
    state = rng.bit_generator.state
    a = s.thermal_increments(rng, 0.5, 1e-3)
    rng2 = np.random.default_rng()
    rng2.bit_generator.state = state
    b = s.thermal_increments(rng2, 0.5, 1e-3)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert not np.allclose(first[0], a[0])


def test_fourier_thermal_increments_fdt() -> None:
    """PeriodicStokes.thermal_increments (drawn in Fourier space) interpolated at 3 nodes by
    PeriodicStokes.velocity (noise only): the midpoint rule's first-half velocity
    U1 = J w1 (increment B1 over dt/2) and whole-step U2 = J w2 (B1 + B2 over dt) must have the
    joint covariance (2 kT / dt) [[2 M, M], [M, M]] (docs/ibcheck.md 4: Cov U2 = (2 kT / dt) M,
    U1 twice the variance, Cov(U1, U2) = Cov(U2)), M = J G S from deterministic unit-force
    solves (spread / solve / interpolate). S = 4000 samples: relative std of a variance
    estimate sqrt(2 / 4000) = 2.2 %; tolerance 12 % of the largest entry of each block."""
    n, L, kT, dt = 32, 4.0, 0.3, 1e-3
    s = PeriodicStokes(n, L)
    X, Y, M = _three_node_mobility(s)
    rng = np.random.default_rng(8)
    S = 4000
    U = np.empty((S, 12))
    for k in range(S):
        w1, w2 = s.thermal_increments(rng, kT, dt)
        U[k, :6] = np.r_[s.velocity(X, Y, None, None, w1)]
        U[k, 6:] = np.r_[s.velocity(X, Y, None, None, w2)]
    C = U.T @ U / S
    c = 2 * kT / dt
    for blk, target in (
        ((slice(0, 6), slice(0, 6)), 2 * c * M),
        ((slice(0, 6), slice(6, 12)), c * M),
        ((slice(6, 12), slice(6, 12)), c * M),
    ):
        assert np.max(np.abs(C[blk] - target)) < 0.12 * np.abs(target).max(), blk
